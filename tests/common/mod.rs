//! Shared set-up for the integration tests: the seed robot at the paper's
//! initial configuration.

#![allow(dead_code)]

use nalgebra::Vector3;
use trident::{
    load_problem, solve_pose, FrameId, IkSettings, IkStatus, Inertia, JointDef, JointKind, Limits, Model, ModelBuilder,
    PoseTarget, Problem, Screw,
};

pub fn seed_problem() -> Problem {
    load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).expect("bundled problem loads")
}

/// The seed robot, its two end effectors and a configuration that reaches
/// the paper's initial poses (from the file's seed, away from the wrist
/// singularities).
pub fn seed_robot_at_start() -> (Model, [FrameId; 2], Vec<f64>) {
    let p = seed_problem();
    let targets: Vec<PoseTarget> = p.start.pose_targets();
    let sol = solve_pose(&p.model, &targets, p.start.seed.as_ref().unwrap(), &IkSettings::default());
    assert_eq!(sol.status, IkStatus::Converged);
    let e2 = p.model.frame_id("E2").unwrap();
    let e3 = p.model.frame_id("E3").unwrap();
    (p.model, [e2, e3], sol.q)
}

/// Position limits `lower`..`upper`, 1 rad/s, no acceleration bound.
pub fn limits(lower: f64, upper: f64) -> Limits {
    Limits { lower, upper, velocity: 1.0, acceleration: None }
}

/// The joint-velocity box of one step worked out here from the limits, dt
/// and the previous velocity, for a joint inside its limits whose bounds do
/// not conflict: toward a limit at distance d at most v_max, d/dt and the
/// speed s from which braking at a (a·dt a step, in whole steps) stops
/// within d, s²/(2a) + s·dt/2 = d; without an acceleration bound,
/// v_max·d/zone in place of braking; and within a·dt of the previous
/// velocity. `None` where the joint is outside or the bounds conflict.
pub fn joint_box_by_hand(l: &Limits, q: f64, qd_prev: f64, dt: f64, zone: f64) -> Option<(f64, f64)> {
    let toward = |d: f64| -> Option<f64> {
        if d < 0.0 {
            return None;
        }
        let slowest = match l.acceleration {
            // The positive root of s² + a·dt·s − 2·a·d = 0.
            Some(a) => (-a * dt + ((a * dt).powi(2) + 8.0 * a * d).sqrt()) / 2.0,
            None if zone > 0.0 => l.velocity * d / zone,
            None => f64::INFINITY,
        };
        Some(l.velocity.min(d / dt).min(slowest))
    };
    let (mut lo, mut hi) = (-toward(q - l.lower)?, toward(l.upper - q)?);
    if let Some(a) = l.acceleration {
        lo = lo.max(qd_prev - a * dt);
        hi = hi.min(qd_prev + a * dt);
    }
    (lo <= hi).then_some((lo, hi))
}

/// Three massless hinges: j0 about z through the origin on the base; on it,
/// j1 about y through (0.5, 0, 0) and j2 about z through (0, 0.5, 0), two
/// branches neither of which carries the other.
pub fn fork(limits: [Limits; 3]) -> Model {
    let hinge = |name: &str, parent: Option<&str>, axis: Vector3<f64>, point: Vector3<f64>, limits: Limits| JointDef {
        name: name.into(),
        kind: JointKind::Revolute,
        parent: parent.map(Into::into),
        screw: Screw::Axis { axis, point },
        limits,
        inertia: Inertia::zero(),
        armature: 0.0,
    };
    [
        hinge("j0", None, Vector3::z(), Vector3::zeros(), limits[0]),
        hinge("j1", Some("j0"), Vector3::y(), Vector3::new(0.5, 0.0, 0.0), limits[1]),
        hinge("j2", Some("j0"), Vector3::z(), Vector3::new(0.0, 0.5, 0.0), limits[2]),
    ]
    .into_iter()
    .fold(ModelBuilder::new("fork"), ModelBuilder::joint)
    .build()
    .expect("valid model")
}

/// A deterministic stream of numbers in [-1, 1).
pub struct Lcg(pub u64);

impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// What a run of the `trident` binary printed, and its exit status.
pub struct Output {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Runs the `trident` binary with `args`.
pub fn trident(args: &[&str]) -> Output {
    trident_at(std::path::Path::new("."), args)
}

/// Runs the `trident` binary with `args` from the folder `dir`.
pub fn trident_at(dir: &std::path::Path, args: &[&str]) -> Output {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trident"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("trident runs");
    Output {
        // None means killed by a signal, e.g. an abort: never acceptable.
        code: out.status.code().unwrap_or_else(|| panic!("trident {args:?} was killed: {:?}", out.status)),
        stdout: String::from_utf8(out.stdout).expect("stdout is UTF-8"),
        stderr: String::from_utf8(out.stderr).expect("stderr is UTF-8"),
    }
}

/// A folder of its own under the system temp dir, removed on drop.
pub struct Scratch(pub std::path::PathBuf);

impl Scratch {
    pub fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("trident-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp dir");
        Scratch(dir)
    }

    /// Writes `text` to the file `name` in the folder.
    pub fn file(&self, name: &str, text: &str) -> std::path::PathBuf {
        let path = self.0.join(name);
        std::fs::write(&path, text).expect("write a scratch file");
        path
    }

    /// The folder's path as a string, joined with `name`.
    pub fn path(&self, name: &str) -> String {
        self.0.join(name).to_str().expect("a UTF-8 temp dir").to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// How the tests run `trident` beyond its arguments.
#[derive(Default)]
pub struct Setting<'a> {
    /// Kill it, and fail, after this many seconds (default 300), so a hang
    /// cannot stall CI.
    pub seconds: Option<u64>,
    /// Where its standard output goes (default: a pipe the test reads).
    pub stdout: Option<std::process::Stdio>,
    /// Close the reading end of its standard output at once, as `| true` does.
    pub closed_stdout: bool,
    /// A shell line run first, in the same process (`ulimit`, `trap`).
    pub shell: Option<&'a str>,
    /// A command that runs `trident` (`setpriv` with its options).
    pub under: &'a [&'a str],
}

/// Runs `trident` with `args` as `setting` says.
pub fn trident_in(args: &[&str], setting: Setting<'_>) -> Output {
    use std::process::{Command, Stdio};
    let mut command = match setting.shell {
        Some(line) => {
            let mut c = Command::new("sh");
            c.arg("-c").arg(format!("{line}; exec \"$0\" \"$@\"")).arg(env!("CARGO_BIN_EXE_trident"));
            c
        }
        None => match setting.under {
            [program, options @ ..] => {
                let mut c = Command::new(program);
                c.args(options).arg(env!("CARGO_BIN_EXE_trident"));
                c
            }
            [] => Command::new(env!("CARGO_BIN_EXE_trident")),
        },
    };
    command.args(args).stdin(Stdio::null()).stdout(setting.stdout.unwrap_or(Stdio::piped())).stderr(Stdio::piped());
    let seconds = setting.seconds.unwrap_or(300);
    let mut child = command.spawn().expect("trident starts");
    if setting.closed_stdout {
        drop(child.stdout.take());
    }
    let pid = child.id();
    let (done, waited) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = done.send(child.wait_with_output());
    });
    let out = match waited.recv_timeout(std::time::Duration::from_secs(seconds)) {
        Ok(out) => out.expect("trident ran"),
        Err(_) => {
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
            panic!("trident {args:?} took more than {seconds} s");
        }
    };
    Output {
        code: out.status.code().unwrap_or_else(|| panic!("trident {args:?} was killed: {:?}", out.status)),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8(out.stderr).expect("stderr is UTF-8"),
    }
}

/// Runs `trident` with `args` as `| true` does: the reader of its standard
/// output has gone.
pub fn trident_into_closed_pipe(args: &[&str]) -> Output {
    trident_in(args, Setting { closed_stdout: true, ..Setting::default() })
}

/// Runs `trident` with `args` where no file can grow past `kib` KiB, as on
/// a full disk: writes past it fail (EFBIG) instead of raising SIGXFSZ.
pub fn trident_with_full_disk(args: &[&str], kib: u64) -> Output {
    let line = format!("trap '' XFSZ; ulimit -f {}", kib * 2);
    trident_in(args, Setting { shell: Some(&line), ..Setting::default() })
}

/// Checks that `out` is a refusal: exit status 2, nothing on standard
/// output, one `trident: error: ...` line holding each of `words`.
#[track_caller]
pub fn assert_one_line_error(out: &Output, words: &[&str]) -> String {
    assert_eq!(out.code, 2, "stdout: {}\nstderr: {}", out.stdout, out.stderr);
    let lines: Vec<&str> = out.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "expected one line on stderr, got\n{}", out.stderr);
    let message = lines[0].strip_prefix("trident: error: ").unwrap_or_else(|| panic!("no prefix: {}", lines[0]));
    for w in words {
        assert!(message.contains(w), "{message:?} lacks {w:?}");
    }
    message.to_string()
}

/// `result` is a problem-file error at `line` in `field` whose message has
/// each of `words`.
#[track_caller]
pub fn assert_refused(result: Result<Problem, trident::ProblemError>, line: usize, field: &str, words: &[&str]) {
    match result {
        Ok(_) => panic!("accepted"),
        Err(trident::ProblemError::Invalid { line: l, field: f, message, .. }) => {
            assert_eq!((l, f.as_str()), (line, field), "{message}");
            for w in words {
                assert!(message.contains(w), "{message:?} lacks {w:?}");
            }
        }
        Err(e) => panic!("not located: {e}"),
    }
}
