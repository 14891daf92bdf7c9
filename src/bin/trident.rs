//! The trident command line. Exit status: 0 on success, 1 when a step failed
//! or the IK did not converge (the result is still printed), 2 on bad input
//! or output that cannot be written, with one line on standard error saying
//! what is wrong. A closed standard output (a reader that has gone, as with
//! `| head`) is not an error: printing stops quietly, the command finishes
//! what it writes to files, and the status is what it would have been.

use std::fmt;
use std::io::{self, BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use nalgebra::Matrix6xX;
use serde_json::{json, Map, Value};

use nalgebra::DMatrix;
use trident::dynamics::{bias_into, gravity_into, mass_matrix_into, DynData};
use trident::experiment::{default_variants, prepare, Sweep, SweepOptions, Violations};
use trident::kinematics::spatial_jacobian_into;
use trident::problem::pose_from_rows;
use trident::problem::resolver::{ResolverKind, ResolverSpec};
use trident::{
    forward_kinematics, load_problem_with, solve_pose, FrameId, IkSettings, IkStatus, InputLimits, KinData, Model,
    PoseTarget, Problem, QpResolver, Se3, State, Status, StepResult, Target, Twist,
};

#[derive(Parser)]
#[command(name = "trident", version, about = "Redundancy resolution for tree-structured manipulators",
          after_help = EXAMPLE_TRIDENT)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// The largest problem file, include or URDF read, in MiB.
    #[arg(long, global = true, default_value_t = InputLimits::default().file_bytes / trident::problem::input::MIB,
          value_parser = clap::value_parser!(u64).range(1..=1 << 20))]
    max_file_mib: u64,
}

#[derive(Subcommand)]
enum Command {
    /// List the joints (in q order) and frames of a problem's robot.
    #[command(after_help = EXAMPLE_JOINTS)]
    Joints {
        problem: PathBuf,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Poses and spatial Jacobians of frames at q.
    #[command(after_help = EXAMPLE_FK)]
    Fk {
        problem: PathBuf,
        /// Joint positions, comma-separated, in joint order.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// A frame (for a URDF, any link) to print; repeatable. Default: every
        /// frame of a problem file, the leaf links of a URDF.
        #[arg(long = "frame")]
        frames: Vec<String>,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// The collision bodies placed at q (link shapes, a URDF's collision
    /// primitives, obstacles), the watched pairs and their distances, and
    /// what the import skipped (meshes).
    #[command(after_help = EXAMPLE_BODIES)]
    Bodies {
        problem: PathBuf,
        /// Joint positions, comma-separated, in joint order. Default: zero.
        #[arg(long, allow_hyphen_values = true)]
        q: Option<String>,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Position inverse kinematics: q at which frames reach target poses.
    #[command(after_help = EXAMPLE_IK)]
    Ik {
        problem: PathBuf,
        /// FRAME=16 numbers of the 4x4 pose, row-major; repeatable. Default:
        /// the problem's [start] poses.
        #[arg(long = "target", allow_hyphen_values = true)]
        targets: Vec<String>,
        /// Seed configuration. Default: the problem's start.seed, else zero.
        #[arg(long, allow_hyphen_values = true)]
        q: Option<String>,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Play the problem's [scenario] and write trajectory.csv, plots and
    /// summary.json; with a [sweep], every case not yet complete, then sweep.csv.
    #[command(after_help = EXAMPLE_RUN)]
    Run {
        problem: PathBuf,
        /// Output folder. Default: runs/<problem name>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Sweep: run only every N-th case, starting at the K-th (1 ≤ K ≤ N).
        #[arg(long, value_name = "K/N", value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
        /// Sweep: cases run at once. Default: one per core.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        jobs: Option<u16>,
    },
    /// Rebuild DIR/sweep.csv from the complete case folders in DIR.
    #[command(after_help = EXAMPLE_INDEX)]
    Index {
        /// A sweep's folder, as `trident run SWEEP --out DIR` writes it.
        dir: PathBuf,
    },
    /// Redraw the plots of a run (joints, tracking, manipulability, torque,
    /// clearance .svg) from RUN_DIR/trajectory.csv, without rerunning it; the
    /// robot and the safety distance come from the problem that
    /// RUN_DIR/summary.json names, or --problem.
    #[command(after_help = EXAMPLE_PLOT)]
    Plot {
        run_dir: PathBuf,
        /// The run's problem file. Default: the one summary.json names.
        #[arg(long)]
        problem: Option<PathBuf>,
    },
    /// Play the problem's [scenario] once per [[compare]] variant (default:
    /// the paper's two methods and the QP with each goal ranked first) and
    /// print one table; writes compare.md, compare.csv, overlaid plots and
    /// each variant's run.
    #[command(after_help = EXAMPLE_COMPARE)]
    Compare {
        problem: PathBuf,
        /// Output folder. Default: runs/<problem name>.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Mass matrix, bias and gravity torques at q, q̇.
    #[command(after_help = EXAMPLE_DYN)]
    Dyn {
        problem: PathBuf,
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// Joint velocities; default zero.
        #[arg(long, allow_hyphen_values = true)]
        qd: Option<String>,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// One velocity step of a resolver.
    #[command(after_help = EXAMPLE_STEP)]
    Step {
        problem: PathBuf,
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// FRAME=6 numbers of a spatial twist (v, ω); repeatable.
        #[arg(long = "twist", allow_hyphen_values = true)]
        twists: Vec<String>,
        /// FRAME=16 numbers of the current target pose (row-major); repeatable.
        /// Adds pose feedback; the wrist resolver needs it.
        #[arg(long = "target", allow_hyphen_values = true)]
        targets: Vec<String>,
        /// Default: the problem's [resolver] kind, else unified.
        #[arg(long, value_enum)]
        resolver: Option<ResolverArg>,
        /// Joint velocities of the previous step (for acceleration bounds and
        /// torque); default zero.
        #[arg(long, allow_hyphen_values = true)]
        qd: Option<String>,
        /// Control period (s).
        #[arg(long, default_value = "0.01", allow_hyphen_values = true)]
        dt: String,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// A closed-loop campaign against the QP resolver: random scenarios near
    /// the limits on each robot (random goals below its levels, faults,
    /// wandering targets), every hard constraint checked after every step,
    /// and the step times. Exits 1 if a step failed or broke a constraint
    /// beyond 1e-9 outside a conflict it reported.
    #[command(after_help = EXAMPLE_CAMPAIGN)]
    Campaign {
        /// Problem files, and synthetic trees as tree:JOINTSxEFFECTORS.
        /// Default: problems/trinal16.toml, problems/cabinet_compare.toml,
        /// problems/carry.toml, tree:32x4 and tree:64x8.
        robots: Vec<String>,
        /// Scenarios per robot.
        #[arg(long, default_value_t = 100)]
        scenarios: usize,
        /// Steps per scenario.
        #[arg(long, default_value_t = 200)]
        steps: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// What a step's time is: wall-clock, or the thread's CPU time.
        #[arg(long, value_enum, default_value = "wall")]
        clock: ClockArg,
        #[arg(long)]
        json: bool,
    },
    /// Time the QP step on synthetic trees (a trunk and a branch per end
    /// effector) of each size: median and p99 per step, and the fitted
    /// exponent of the time in the number of joints. With --workloads, every
    /// resolver on the seed robot instead, free and with limits binding.
    #[command(after_help = EXAMPLE_BENCH_SCALING)]
    BenchScaling {
        /// Joint counts, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "16,32,64,128")]
        joints: Vec<usize>,
        /// End-effector counts, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "2,4,8,16")]
        effectors: Vec<usize>,
        /// Steps timed per case, after the warm-up.
        #[arg(long, default_value_t = 2000)]
        steps: usize,
        /// Steps run before timing starts.
        #[arg(long, default_value_t = 200)]
        warmup: usize,
        /// Time the seed robot's workloads instead of the synthetic trees.
        #[arg(long)]
        workloads: bool,
        /// What a step's time is: wall-clock, or the thread's CPU time
        /// (which leaves out the time other processes held the core).
        #[arg(long, value_enum, default_value = "wall")]
        clock: ClockArg,
        #[arg(long)]
        json: bool,
    },
}

// Examples for each command's --help, on the files in the repository's
// problems/ folder (run from its root). tests/cli_guide.rs runs the quick ones.
const EXAMPLE_TRIDENT: &str = "\
Examples (from the repository's root):
  trident joints problems/trinal16.toml      the seed robot's joints and frames
  trident ik problems/trinal16.toml          q at the paper's initial poses
  trident run problems/cabinet.toml          the paper's task; writes runs/cabinet/
  trident fk --help                          each command's options and an example";
const EXAMPLE_JOINTS: &str = "\
Examples:
  trident joints problems/trinal16.toml
  trident joints problems/trinal16.urdf --json";
const EXAMPLE_FK: &str = "\
Example: E2's pose and spatial Jacobian at the file's start.seed
  trident fk problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 --frame E2";
const EXAMPLE_BODIES: &str = "\
Example: the dual arm's collision primitives at zero, its watched pairs, the mesh it skips
  trident bodies tests/urdf/dual_arm.urdf";
const EXAMPLE_IK: &str = "\
Examples:
  trident ik problems/trinal16.toml      the file's [start] poses from its start.seed
  trident ik problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 \\
    --target E2=1,0,0,0,0,0.5,0.8660254037844386,0.76,0,-0.8660254037844386,0.5,1.66,0,0,0,1";
const EXAMPLE_RUN: &str = "\
Examples:
  trident run problems/cabinet.toml      the paper's task; writes runs/cabinet/
  trident run problems/cabinet_fault_sweep.toml --out runs/faults --shard 1/4
                                         a quarter of a sweep's cases (then trident index runs/faults)";
const EXAMPLE_INDEX: &str = "\
Example: after the shards of a sweep, all writing into runs/faults
  trident run problems/cabinet_fault_sweep.toml --out runs/faults --shard 1/2
  trident run problems/cabinet_fault_sweep.toml --out runs/faults --shard 2/2
  trident index runs/faults";
const EXAMPLE_PLOT: &str = "\
Example: the paper's task, then its plots drawn again from its trajectory.csv
  trident run problems/cabinet.toml --out runs/cabinet
  trident plot runs/cabinet";
const EXAMPLE_COMPARE: &str = "\
Example: the paper's task with the variants of the file's [[compare]]
  trident compare problems/cabinet_compare.toml --out runs/compare";
const EXAMPLE_DYN: &str = "\
Example: at the file's start.seed, every joint moving at 0.1
  trident dyn problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 \\
    --qd 0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1";
const EXAMPLE_STEP: &str = "\
Examples: E2 moving at 1 cm/s along x and turning at 0.1 rad/s about z, E3 held
  trident step problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 \\
    --twist E2=0.01,0,0,0,0,0.1 --twist E3=0,0,0,0,0,0 --resolver unified
The QP from rest is degraded: an acceleration bound a lets a joint gain only a·dt of
speed in one step. Give the previous step's --qd (moving already), or a smaller twist:
  trident step problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 \\
    --twist E2=0.001,0,0,0,0,0.01 --twist E3=0,0,0,0,0,0 --resolver qp";
const EXAMPLE_CAMPAIGN: &str = "\
Example: 10 random scenarios of 100 steps on the seed robot and a 16-joint tree
  trident campaign problems/trinal16.toml tree:16x2 --scenarios 10 --steps 100";
const EXAMPLE_BENCH_SCALING: &str = "\
Examples:
  trident bench-scaling --joints 16,32 --effectors 2 --steps 500
  trident bench-scaling --workloads --clock cpu";

#[derive(Clone, Copy, ValueEnum)]
enum ClockArg {
    Wall,
    Cpu,
}

impl From<ClockArg> for trident::experiment::bench::Clock {
    fn from(c: ClockArg) -> Self {
        match c {
            ClockArg::Wall => trident::experiment::bench::Clock::Wall,
            ClockArg::Cpu => trident::experiment::bench::Clock::Cpu,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum ResolverArg {
    /// The paper's unified pseudo-inverse (Eq. 7).
    Unified,
    /// The paper's simplified wrist-partitioned IK (Eqs. 8–15).
    Wrist,
    /// The QP resolver: hard limits and ranked secondary goals.
    Qp,
}

/// Bad input: printed as one line, exit status 2.
struct Bad(String);

impl<E: std::fmt::Display> From<E> for Bad {
    fn from(e: E) -> Self {
        Bad(e.to_string())
    }
}

/// Standard output through one buffer. The first write error is kept and
/// every later write skipped, so a long output fails once and says so once,
/// at the end, in `finish`.
struct Output {
    buffer: BufWriter<io::Stdout>,
    error: Option<io::Error>,
}

/// A line of text on standard output.
macro_rules! say {
    ($stdout:expr, $($arg:tt)*) => { $stdout.line(format_args!($($arg)*)) };
}

impl Output {
    fn new() -> Self {
        Self { buffer: BufWriter::with_capacity(1 << 16, io::stdout()), error: None }
    }

    fn line(&mut self, args: fmt::Arguments<'_>) {
        let _ = self.write_fmt(args).and_then(|()| self.write_all(b"\n"));
    }

    fn text(&mut self, text: &str) {
        let _ = self.write_all(text.as_bytes());
    }

    /// `v` pretty-printed, written as it is serialised rather than built as
    /// one string first.
    fn json(&mut self, v: &Value) {
        let _ =
            serde_json::to_writer_pretty(&mut *self, v).map_err(io::Error::from).and_then(|()| self.write_all(b"\n"));
    }

    /// Writes what is buffered, before a long computation whose report it is.
    fn show(&mut self) {
        let _ = self.flush();
    }

    /// The reader has gone: a command whose product is this output can stop.
    fn closed(&self) -> bool {
        self.error.as_ref().is_some_and(|e| e.kind() == io::ErrorKind::BrokenPipe)
    }

    /// Flushes; the write error to report, if any (a closed pipe is none).
    fn finish(mut self) -> Option<io::Error> {
        let _ = self.flush();
        self.error.filter(|e| e.kind() != io::ErrorKind::BrokenPipe)
    }
}

impl Output {
    /// `op` on the buffer unless an earlier write failed; its error is kept.
    fn guarded<T>(&mut self, op: impl FnOnce(&mut BufWriter<io::Stdout>) -> io::Result<T>) -> io::Result<T> {
        if let Some(e) = &self.error {
            return Err(e.kind().into());
        }
        op(&mut self.buffer).inspect_err(|e| self.error = Some(io::Error::new(e.kind(), e.to_string())))
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.guarded(|b| b.write(buf))
    }

    fn flush(&mut self) -> io::Result<()> {
        self.guarded(BufWriter::flush)
    }
}

/// One line on standard error. A standard error that cannot be written is
/// ignored: there is nowhere left to say so.
fn complain(args: fmt::Arguments<'_>) {
    let _ = writeln!(io::stderr().lock(), "trident: {args}");
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print(); // --help, --version
            return ExitCode::SUCCESS;
        }
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            // `trident` alone: the usage and the commands, not an error line.
            let _ = write!(io::stderr().lock(), "{}", e.render());
            return ExitCode::from(2);
        }
        Err(e) => {
            complain(format_args!("error: {}", usage_error(&e.render().to_string(), &command_path(std::env::args()))));
            return ExitCode::from(2);
        }
    };
    let limits = InputLimits { file_bytes: cli.max_file_mib * trident::problem::input::MIB, ..InputLimits::default() };
    let mut stdout = Output::new();
    let code = match run(cli.command, &limits, &mut stdout) {
        Ok(code) => code,
        Err(Bad(msg)) => {
            complain(format_args!("error: {msg}"));
            ExitCode::from(2)
        }
    };
    match stdout.finish() {
        Some(e) => {
            complain(format_args!("error: cannot write standard output: {e}"));
            ExitCode::from(2)
        }
        None => code,
    }
}

/// clap's report of a bad command line as one line: what is wrong with the
/// arguments it names (clap puts them on the lines after the first, as in
/// `the following required arguments were not provided:` then `--q <Q>`),
/// its tips, and the usage of the command.
fn usage_error(text: &str, help: &str) -> String {
    let mut what = Vec::new();
    let mut usage = None;
    for paragraph in text.split("\n\n") {
        let paragraph = paragraph.trim();
        if let Some(u) = paragraph.strip_prefix("Usage: ") {
            usage = Some(u.split_whitespace().collect::<Vec<_>>().join(" "));
        } else if !paragraph.is_empty() && !paragraph.starts_with("For more information") {
            what.push(paragraph.lines().map(str::trim).collect::<Vec<_>>().join(" "));
        }
    }
    let what = what.join("; ");
    let what = what.strip_prefix("error: ").unwrap_or(&what);
    let what = if what.is_empty() { "bad arguments" } else { what };
    match usage {
        Some(usage) => format!("{what} (usage: {usage}; see {help} --help)"),
        None => format!("{what} (see {help} --help)"),
    }
}

/// `trident COMMAND` for the command the arguments name, else `trident`.
fn command_path(args: impl IntoIterator<Item = String>) -> String {
    use clap::CommandFactory;
    let cli = Cli::command();
    let named = args.into_iter().skip(1).find_map(|a| cli.find_subcommand(&a).map(|c| c.get_name().to_string()));
    named.map_or("trident".into(), |c| format!("trident {c}"))
}

fn run(command: Command, limits: &InputLimits, stdout: &mut Output) -> Result<ExitCode, Bad> {
    let open = |path: &std::path::Path, joint_order: Option<String>| load(path, joint_order, limits);
    match command {
        Command::Joints { problem, joint_order, json } => joints(stdout, &open(&problem, joint_order)?, json),
        Command::Fk { problem, q, frames, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            let q = parse_numbers("--q", &q, Some(p.model.nq()))?;
            let frames = match frames.len() {
                0 => p.tips.clone(),
                _ => frames.iter().map(|f| p.model.find_frame(f)).collect::<Result<_, _>>()?,
            };
            fk(stdout, &p.model, &q, &frames, json)
        }
        Command::Bodies { problem, q, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            let q = match q {
                Some(q) => parse_numbers("--q", &q, Some(p.model.nq()))?,
                None => vec![0.0; p.model.nq()],
            };
            bodies(stdout, &p, &q, json)
        }
        Command::Ik { problem, targets, q, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            ik(stdout, &p, &targets, q.as_deref(), json)
        }
        Command::Run { problem, out, shard, jobs } => {
            let p = load_problem_with(&problem, limits)?;
            let out = out.unwrap_or_else(|| default_out(&problem));
            match Sweep::load_with(&problem, limits)? {
                Some(sweep) => run_sweep_cli(stdout, &sweep, &out, SweepOptions { shard, jobs: jobs.map(usize::from) }),
                None if shard.is_some() => Err(Bad(format!("{}: --shard needs a [sweep]", problem.display()))),
                None => run_problem(stdout, &p, &out),
            }
        }
        Command::Compare { problem, out } => {
            let p = load_problem_with(&problem, limits)?;
            let out = out.unwrap_or_else(|| default_out(&problem));
            let variants = if p.compare.is_empty() { default_variants(&p) } else { p.compare.clone() };
            let runs = trident::experiment::compare(&p, &variants, &out)?;
            say!(
                stdout,
                "{} on {}: {} variants, written to {}\n",
                p.model.name(),
                problem.display(),
                runs.len(),
                out.display()
            );
            stdout.text(&trident::experiment::markdown(&runs));
            Ok(ExitCode::SUCCESS)
        }
        Command::Plot { run_dir, problem } => plot(stdout, &run_dir, problem, limits),
        Command::Index { dir } => {
            let index = trident::experiment::index(&dir).map_err(|e| Bad(format!("index: {e}")))?;
            say!(stdout, "{} complete cases indexed in {}", index.rows, dir.join("sweep.csv").display());
            Ok(left_out(&index.left_out))
        }
        Command::Dyn { problem, q, qd, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            let q = parse_numbers("--q", &q, Some(p.model.nq()))?;
            let qd = match qd {
                Some(s) => parse_numbers("--qd", &s, Some(p.model.nq()))?,
                None => vec![0.0; p.model.nq()],
            };
            dynamics(stdout, &p.model, &q, &qd, json)
        }
        Command::Step { problem, q, qd, twists, targets, resolver, dt, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            let input = StepInput { q: &q, qd: qd.as_deref(), twists: &twists, poses: &targets, dt: &dt };
            step(stdout, &p, input, resolver, json)
        }
        Command::Campaign { robots, scenarios, steps, seed, clock, json } => {
            let size = CampaignSize { scenarios, steps, seed, clock: clock.into() };
            campaign(stdout, robots, size, limits, json)
        }
        Command::BenchScaling { joints, effectors, steps, warmup, workloads, clock, json } => {
            if steps == 0 {
                return Err(Bad("--steps must be at least 1".into()));
            }
            let largest = if workloads { 16 } else { joints.iter().copied().max().unwrap_or(0) };
            bench_size(largest, steps, warmup, limits)?;
            if workloads {
                bench_workloads(stdout, steps, warmup, clock.into(), json)
            } else {
                bench_scaling(stdout, &joints, &effectors, steps, warmup, clock.into(), json)
            }
        }
    }
}

/// A problem file, or a URDF in the order `--joint-order` gives.
fn load(path: &std::path::Path, joint_order: Option<String>, limits: &InputLimits) -> Result<Problem, Bad> {
    let Some(order) = joint_order else { return Ok(load_problem_with(path, limits)?) };
    if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("urdf")) {
        return Err(Bad("--joint-order applies to a .urdf file; a problem file gives `joint_order` in [robot]".into()));
    }
    let joint_order = Some(order.split(',').map(|s| s.trim().to_string()).collect());
    let options = trident::UrdfOptions { joint_order, ..Default::default() };
    Ok(trident::problem::load_urdf_problem_with(path, &options, limits)?)
}

fn joints(stdout: &mut Output, p: &Problem, json: bool) -> Result<ExitCode, Bad> {
    let m = &p.model;
    if json {
        let joints: Vec<Value> = m
            .joints()
            .iter()
            .map(|j| {
                json!({"name": j.name, "kind": j.kind.as_str(), "lower": j.limits.lower,
                       "upper": j.limits.upper, "velocity": j.limits.velocity})
            })
            .collect();
        let followers = followers_json(m);
        stdout.json(&json!({"joints": joints, "followers": followers, "frames": m.frame_names()}));
    } else {
        let followers = m.followers().len();
        match followers {
            0 => say!(stdout, "{} — {} joints", m.name(), m.nq()),
            1 => say!(stdout, "{} — {} joints and 1 mimic follower", m.name(), m.nq()),
            _ => say!(stdout, "{} — {} joints and {followers} mimic followers", m.name(), m.nq()),
        }
        for b in &p.branches {
            say!(stdout, "{}:", b.name);
            for &i in &b.joints {
                let j = m.joint(i);
                let l = &j.limits;
                say!(
                    stdout,
                    "  q[{i:>2}] {:<8} {:<9} [{:>7.3}, {:>7.3}]  |v| ≤ {}",
                    j.name,
                    j.kind.as_str(),
                    l.lower,
                    l.upper,
                    l.velocity
                );
            }
        }
        if followers > 0 {
            say!(stdout, "mimic followers (no coordinate of their own):");
        }
        for f in m.nq()..m.tree_joints().len() {
            let c = m.coordinate(f);
            let leader = &m.joint(c.variable).name;
            say!(stdout, "  {} = {} × {leader} + {}", m.joint(f).name, c.multiplier, c.offset);
        }
        say!(stdout, "frames: {}", m.frame_names().join(", "));
    }
    Ok(ExitCode::SUCCESS)
}

/// The names of the variables, in q order: the Jacobian's columns and the
/// mass matrix's rows.
fn variables_json(m: &Model) -> Value {
    json!(m.joints().iter().map(|j| j.name.as_str()).collect::<Vec<_>>())
}

/// The mimic followers, which have no coordinate: θ = multiplier · q[variable] + offset.
fn followers_json(m: &Model) -> Value {
    let followers: Vec<Value> = (m.nq()..m.tree_joints().len())
        .map(|f| {
            let c = m.coordinate(f);
            json!({"name": m.joint(f).name, "variable": m.joint(c.variable).name,
                   "multiplier": c.multiplier, "offset": c.offset})
        })
        .collect();
    json!(followers)
}

fn fk(stdout: &mut Output, m: &Model, q: &[f64], shown: &[FrameId], json: bool) -> Result<ExitCode, Bad> {
    let mut data = KinData::new(m);
    forward_kinematics(m, &mut data, q);
    let finite = |g: &Se3| g.rotation.iter().chain(g.translation.iter()).all(|x| x.is_finite());
    if !(0..m.frames().len()).all(|f| finite(data.frame_pose(f))) {
        return Err(Bad("--q is too large: forward kinematics overflowed".into()));
    }
    let mut jac = Matrix6xX::zeros(m.nq());
    let mut frames = Map::new();
    for &f in shown {
        let frame = m.frame(f);
        spatial_jacobian_into(m, &data, f, &mut jac);
        let pose = data.frame_pose(f).to_matrix();
        if json {
            let rows: Vec<Vec<f64>> = (0..4).map(|i| (0..4).map(|j| pose[(i, j)]).collect()).collect();
            let jrows: Vec<Vec<f64>> = (0..6).map(|i| jac.row(i).iter().copied().collect()).collect();
            frames.insert(frame.name.clone(), json!({"pose": rows, "jacobian": jrows}));
        } else {
            fk_text(stdout, m, f, &pose, &jac);
        }
    }
    if json {
        stdout.json(&json!({ "frames": frames, "variables": variables_json(m), "followers": followers_json(m) }));
    }
    Ok(ExitCode::SUCCESS)
}

/// Each body placed at q, then each watched pair's distance, then the notes.
fn bodies(stdout: &mut Output, p: &Problem, q: &[f64], json: bool) -> Result<ExitCode, Bad> {
    use trident::geometry::{Clearance, Shape};
    let m = &p.model;
    let mut data = KinData::new(m);
    forward_kinematics(m, &mut data, q);
    if !(0..m.nq()).all(|j| data.joint_prefix(j).translation.iter().all(|x| x.is_finite())) {
        return Err(Bad("--q is too large: forward kinematics overflowed".into()));
    }
    let mut clearance = Clearance::new(m, p.world.clone());
    clearance.update(m, &data);
    let placed = |i: usize| {
        let body = &p.world.bodies[i];
        body.joint.map_or(body.shape, |j| body.shape.transformed(data.joint_prefix(j)))
    };
    let v = |x: &nalgebra::Vector3<f64>| vec![x[0], x[1], x[2]];
    let mut listed = Vec::new();
    for (i, b) in p.world.bodies.iter().enumerate() {
        let shape = placed(i);
        let kind = if i < p.robot_bodies { "robot" } else { "obstacle" };
        let joint = b.joint.map(|j| m.joint(j).name.as_str());
        if json {
            let shape = match shape {
                Shape::Sphere { center, radius } => json!({"sphere": {"center": v(&center), "radius": radius}}),
                Shape::Capsule { a, b, radius } => json!({"capsule": {"a": v(&a), "b": v(&b), "radius": radius}}),
                Shape::Box { pose, half_extents } => {
                    let g = pose.to_matrix();
                    let rows: Vec<Vec<f64>> = (0..4).map(|i| (0..4).map(|j| g[(i, j)]).collect()).collect();
                    json!({"box": {"pose": rows, "half_extents": v(&half_extents)}})
                }
            };
            listed.push(json!({"name": b.name, "kind": kind, "joint": joint, "shape": shape}));
        } else {
            let on = joint.map_or("fixed".to_string(), |j| format!("on {j}"));
            let shape = match shape {
                Shape::Sphere { center: c, radius } => {
                    format!("sphere centre [{:.6}, {:.6}, {:.6}] radius {radius}", c[0], c[1], c[2])
                }
                Shape::Capsule { a, b, radius } => format!(
                    "capsule [{:.6}, {:.6}, {:.6}] to [{:.6}, {:.6}, {:.6}] radius {radius}",
                    a[0], a[1], a[2], b[0], b[1], b[2]
                ),
                Shape::Box { pose, half_extents: h } => {
                    let c = pose.translation;
                    format!(
                        "box centre [{:.6}, {:.6}, {:.6}] half extents [{}, {}, {}]",
                        c[0], c[1], c[2], h[0], h[1], h[2]
                    )
                }
            };
            say!(stdout, "{} ({kind}, {on}): {shape}", b.name);
        }
    }
    let pairs: Vec<(&str, &str, f64)> = clearance
        .watched()
        .map(|k| {
            let ((a, b), (i, j)) = (clearance.pair_names(k), clearance.pair_bodies(k));
            (a, b, trident::geometry::proximity(&placed(i), &placed(j)).distance)
        })
        .collect();
    if json {
        let pairs: Vec<Value> = pairs.iter().map(|(a, b, d)| json!({"a": a, "b": b, "distance": d})).collect();
        stdout.json(&json!({"bodies": listed, "pairs": pairs, "skipped": p.notes}));
    } else {
        say!(stdout, "{} watched pairs (distance at q, m):", pairs.len());
        for (a, b, d) in &pairs {
            say!(stdout, "  {a} – {b}: {d:.6}");
        }
        for note in &p.notes {
            say!(stdout, "note: {note}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// A frame's pose, then its spatial Jacobian: a column per joint that moves
/// the frame (the others are zero), rows v then ω.
fn fk_text(stdout: &mut Output, m: &Model, f: FrameId, pose: &nalgebra::Matrix4<f64>, jac: &Matrix6xX<f64>) {
    let name = &m.frame(f).name;
    let pad = " ".repeat(name.chars().count());
    let p = pose.fixed_view::<3, 1>(0, 3);
    say!(stdout, "{name} position [{:.6}, {:.6}, {:.6}] m", p[0], p[1], p[2]);
    for i in 0..3 {
        let label = if i == 0 { "rotation" } else { "" };
        say!(stdout, "{pad} {label:<8} [{:>9.6} {:>9.6} {:>9.6}]", pose[(i, 0)], pose[(i, 1)], pose[(i, 2)]);
    }
    let joints = m.supports(f);
    let names: Vec<&str> = joints.iter().map(|&j| m.joint(j).name.as_str()).collect();
    let width = names.iter().map(|n| n.chars().count()).max().unwrap_or(0).max(8);
    let others = m.nq() - joints.len();
    say!(stdout, "{pad} spatial Jacobian (rows v, ω per unit q̇; the columns of the {others} other joints are zero):");
    say!(stdout, "{pad}     {}", names.iter().map(|n| format!("{n:>width$}")).collect::<Vec<_>>().join(" "));
    for (i, row) in ["v_x", "v_y", "v_z", "ω_x", "ω_y", "ω_z"].iter().enumerate() {
        let cells: Vec<String> = joints.iter().map(|&j| format!("{:>width$.4}", jac[(i, j)])).collect();
        say!(stdout, "{pad} {row} {}", cells.join(" "));
    }
}

fn ik(stdout: &mut Output, p: &Problem, targets: &[String], seed: Option<&str>, json: bool) -> Result<ExitCode, Bad> {
    let m = &p.model;
    let targets: Vec<PoseTarget> = if targets.is_empty() {
        if p.start.poses.is_empty() {
            return Err(Bad(format!("{}: no --target given and the problem has no [start] poses", p.path.display())));
        }
        p.start.pose_targets()
    } else {
        targets
            .iter()
            .map(|t| {
                let (frame, pose) = parse_pose(m, "--target", t)?;
                Ok(PoseTarget { frame, pose })
            })
            .collect::<Result<_, Bad>>()?
    };
    let seed = match seed {
        Some(s) => parse_numbers("--q", s, Some(m.nq()))?,
        None => p.start.seed.clone().unwrap_or_else(|| vec![0.0; m.nq()]),
    };
    let sol = solve_pose(m, &targets, &seed, &IkSettings::default());
    if json {
        stdout.json(&json!({"q": sol.q, "status": sol.status.as_str(), "residual": finite_or_null(sol.residual),
                           "iterations": sol.iterations}));
    } else {
        say!(stdout, "status   {} after {} iterations", sol.status.as_str(), sol.iterations);
        say!(stdout, "residual {} (largest position m / orientation rad error)", number(sol.residual));
        say!(stdout, "q        {}", join(&sol.q));
    }
    Ok(if sol.status == IkStatus::Converged { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

/// The raw text of a `step` command's inputs.
struct StepInput<'a> {
    q: &'a str,
    qd: Option<&'a str>,
    twists: &'a [String],
    poses: &'a [String],
    dt: &'a str,
}

fn step(
    stdout: &mut Output,
    p: &Problem,
    input: StepInput<'_>,
    kind: Option<ResolverArg>,
    json: bool,
) -> Result<ExitCode, Bad> {
    let m = &p.model;
    let q = parse_numbers("--q", input.q, Some(m.nq()))?;
    let qd = match input.qd {
        Some(s) => parse_numbers("--qd", s, Some(m.nq()))?,
        None => vec![0.0; m.nq()],
    };
    let dt = parse_numbers("--dt", input.dt, Some(1))?[0];
    if dt <= 0.0 {
        return Err(Bad(format!("--dt must be positive, got {dt}")));
    }
    let mut targets: Vec<Target> = Vec::new();
    for t in input.twists {
        let (name, values) = split_frame("--twist", t)?;
        let frame = m.find_frame(name)?;
        let v = parse_numbers(&format!("--twist {name}"), values, Some(6))?;
        let i = target_entry(&mut targets, frame);
        targets[i].twist = Twist::from_row_slice(&v);
    }
    for t in input.poses {
        let (frame, pose) = parse_pose(m, "--target", t)?;
        let i = target_entry(&mut targets, frame);
        targets[i].pose = Some(pose);
    }
    if targets.is_empty() {
        return Err(Bad("give at least one --twist or --target".into()));
    }
    let mut spec = p.resolver.clone().unwrap_or_else(|| ResolverSpec::of_kind(ResolverKind::Unified));
    if let Some(kind) = kind {
        let kind = match kind {
            ResolverArg::Unified => ResolverKind::Unified,
            ResolverArg::Wrist => ResolverKind::Wrist,
            ResolverArg::Qp => ResolverKind::Qp,
        };
        if kind != spec.kind {
            spec = ResolverSpec::of_kind(kind);
        }
    }
    if spec.kind == ResolverKind::Wrist {
        if let Some(t) = targets.iter().find(|t| t.pose.is_none()) {
            let name = &m.frame(t.frame).name;
            return Err(Bad(format!("the wrist resolver needs --target {name}=POSE as well as its twist")));
        }
    }
    let frames: Vec<FrameId> = targets.iter().map(|t| t.frame).collect();
    let state = State { q, qd };
    let mut out = Map::new();
    let mut resolver = spec.build(m, &frames, &p.world).map_err(|e| Bad(format!("{}: {e}", p.path.display())))?;
    let result = resolver.step(m, &state, &targets, dt).clone();
    step_json(m, &mut out, resolver.name(), &result);
    if let Some(qp) = resolver.as_qp() {
        qp_json(m, qp, &mut out);
    }
    let status = result.status;
    if json {
        stdout.json(&Value::Object(out));
    } else {
        say!(stdout, "status   {}", out["detail"].as_str().unwrap_or_default());
        say!(stdout, "qd       {}", join(&qd_of(&out)));
        if let Some(levels) = out.get("levels").and_then(Value::as_array) {
            for (k, l) in levels.iter().enumerate() {
                say!(
                    stdout,
                    "level {} {} residual {} ({})",
                    k + 1,
                    l["tasks"],
                    l["residual"].as_f64().map_or("null".into(), number),
                    l["solver"].as_str().unwrap_or_default()
                );
            }
        }
    }
    Ok(if matches!(status, Status::Failed(_)) { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

fn qd_of(out: &Map<String, Value>) -> Vec<f64> {
    out["qd"].as_array().map(|a| a.iter().filter_map(Value::as_f64).collect()).unwrap_or_default()
}

fn step_json(m: &Model, out: &mut Map<String, Value>, resolver: &str, result: &StepResult) {
    out.insert("qd".into(), json!(result.qd));
    out.insert("status".into(), json!(result.status.as_str()));
    out.insert("detail".into(), json!(result.status.named(m).to_string()));
    out.insert("residual".into(), finite_or_null(result.residual));
    out.insert("resolver".into(), json!(resolver));
}

/// The QP's levels and active bounds.
fn qp_json(m: &Model, qp: &QpResolver, out: &mut Map<String, Value>) {
    let report = qp.report();
    let mut residuals = report.task_residuals.iter();
    let levels: Vec<Value> = qp
        .level_names()
        .into_iter()
        .zip(&report.levels)
        .map(|(tasks, l)| {
            let per_task: Map<String, Value> =
                tasks.iter().map(|t| (t.clone(), finite_or_null(*residuals.next().unwrap_or(&f64::NAN)))).collect();
            let solver = l.outcome.describe();
            json!({"tasks": tasks, "residual": finite_or_null(l.residual), "task_residuals": per_task,
                   "iterations": l.iterations, "solver": solver, "micros": l.micros})
        })
        .collect();
    let active: Vec<Value> = report
        .active
        .iter()
        .map(|a| json!({"joint": m.joint(a.joint).name, "bound": if a.upper { "upper" } else { "lower" }}))
        .collect();
    out.insert("levels".into(), json!(levels));
    out.insert("active".into(), json!(active));
    let conflicts = &report.conflicts;
    let names = |joints: &[usize]| joints.iter().map(|&j| m.joint(j).name.clone()).collect::<Vec<_>>();
    let dampers: Vec<Value> = conflicts
        .dampers
        .iter()
        .map(|&(p, excess)| {
            let (a, b) = qp.clearance().pair_names(p);
            json!({"pair": [a, b], "excess": excess})
        })
        .collect();
    out.insert(
        "conflicts".into(),
        json!({"braking": names(&conflicts.braking), "outside": names(&conflicts.outside),
               "released": names(&conflicts.released),
               "dampers": dampers, "free_residual": conflicts.free_residual}),
    );
    out.insert("used_qp".into(), json!(report.used_qp));
    out.insert("failed_level".into(), json!(report.failed_level.map(|k| k + 1)));
    out.insert("min_clearance".into(), finite_or_null(report.min_clearance));
    out.insert("micros".into(), json!(report.micros));
}

/// Plays the scenario from the IK of the start poses and writes the run.
fn run_problem(stdout: &mut Output, p: &Problem, out: &std::path::Path) -> Result<ExitCode, Bad> {
    let m = &p.model;
    let mut prepared = prepare(p, None)?;
    let scenario = prepared.scenario;
    let bar = ProgressBar::new(0).with_style(
        ProgressStyle::with_template("{bar:40} {percent:>3}% of the run, about {eta} to go").expect("valid template"),
    );
    let log = prepared.play(p, &mut |k, total| {
        if k % 256 == 0 || k == total {
            bar.set_length(total as u64);
            bar.set_position(k as u64);
        }
    });
    bar.finish_and_clear();
    let metrics = trident::experiment::write_run(out, m, &log, &p.world, prepared.settings(p))
        .map_err(|e| Bad(format!("cannot write the run: {e}")))?;
    say!(
        stdout,
        "{} with the {} resolver: {} steps of {} s, written to {}",
        m.name(),
        log.resolver,
        metrics.steps.total,
        scenario.dt,
        out.display()
    );
    say!(
        stdout,
        "{:<6} {:>12} {:>12} {:>12} {:>12} {:>10}",
        "frame",
        "max pos m",
        "rms pos m",
        "max rot rad",
        "rms rot rad",
        "min manip"
    );
    for (name, f) in &metrics.frames {
        let g = |k: &str| f[k].as_f64().unwrap_or(f64::NAN);
        say!(
            stdout,
            "{name:<6} {:>12.3e} {:>12.3e} {:>12.3e} {:>12.3e} {:>10.4}",
            g("max_position_error"),
            g("rms_position_error"),
            g("max_orientation_error"),
            g("rms_orientation_error"),
            g("min_manipulability")
        );
    }
    for (name, g) in &metrics.grasps {
        let (p, o) = (g["max_position_error"].as_f64(), g["max_orientation_error"].as_f64());
        let (p, o) = (p.unwrap_or(f64::NAN), o.unwrap_or(f64::NAN));
        say!(stdout, "grasp {name}: held to {p:.3e} m and {o:.3e} rad at worst");
    }
    let line = |v: &Violations| {
        let (p, s, a) = (&v.position, &v.velocity, &v.acceleration);
        format!(
            "position {} (worst {:.2e}), velocity {} (worst {:.2e}), acceleration {} (worst {:.2e})",
            p.count, p.worst, s.count, s.worst, a.count, a.worst
        )
    };
    say!(stdout, "limit violations: {}", line(&metrics.violations));
    if let Some(free) = &metrics.free_joints {
        say!(stdout, "free joints past their limits (no actuator holds them): {}", line(free));
    }
    say!(
        stdout,
        "torque peak {:.3} rms {:.3}; min clearance {}; steps degraded {} failed {} clarabel {}; step time median {:.1} µs p99 {:.1} µs",
        metrics.torque.peak,
        metrics.torque.rms,
        metrics.min_clearance.map_or("none".into(), |d| format!("{d:.4} m")),
        metrics.steps.degraded,
        metrics.steps.failed,
        metrics.steps.clarabel,
        metrics.step_time_us.median,
        metrics.step_time_us.p99
    );
    if let Some(why) = &log.stopped {
        complain(format_args!("the run stopped early: {why}"));
    }
    Ok(if metrics.steps.failed > 0 || log.stopped.is_some() { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// Runs the sweep's cases not yet complete and says what it did.
fn run_sweep_cli(
    stdout: &mut Output,
    sweep: &Sweep,
    out: &std::path::Path,
    options: SweepOptions,
) -> Result<ExitCode, Bad> {
    let shard = options.shard.map_or(String::new(), |(k, n)| format!(" (shard {k}/{n})"));
    say!(stdout, "sweep of {} cases{shard} into {}", sweep.len(), out.display());
    stdout.show();
    let done = trident::experiment::run_sweep(sweep, out, options)?;
    say!(
        stdout,
        "{} cases: {} run, {} already complete, {} could not be written; {} complete cases in {}",
        done.cases,
        done.ran,
        done.skipped,
        done.failed.len(),
        done.indexed,
        out.join("sweep.csv").display()
    );
    for (case, why) in &done.failed {
        complain(format_args!("case {case}: {why}"));
    }
    let code = left_out(&done.left_out);
    Ok(if done.failed.is_empty() { code } else { ExitCode::from(1) })
}

/// Reports the folders an index left out; exit status 1 if there are any.
fn left_out(folders: &[(PathBuf, String)]) -> ExitCode {
    for (folder, why) in folders {
        complain(format_args!("{} is not indexed: {why}", folder.display()));
    }
    if folders.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// `trident plot`: the plots of the run in `dir` redrawn from its
/// trajectory.csv, for the problem `problem` or the one its summary.json names.
fn plot(
    stdout: &mut Output,
    dir: &std::path::Path,
    problem: Option<PathBuf>,
    limits: &InputLimits,
) -> Result<ExitCode, Bad> {
    let problem = match problem {
        Some(p) => p,
        None => {
            let path = dir.join("summary.json");
            let text = std::fs::read_to_string(&path).map_err(|e| Bad(format!("{}: {e}", path.display())))?;
            let summary: Value = serde_json::from_str(&text).map_err(|e| Bad(format!("{}: {e}", path.display())))?;
            let named = summary["settings"]["problem"].as_str().map(PathBuf::from);
            named.ok_or_else(|| Bad(format!("{}: names no problem; give --problem", path.display())))?
        }
    };
    let p = load_problem_with(&problem, limits)?;
    let written = trident::experiment::replot(dir, &p.model, p.world.settings.safety)
        .map_err(|e| Bad(format!("cannot redraw the plots: {e}")))?;
    for path in written {
        say!(stdout, "{}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `runs/<problem file name>`.
fn default_out(problem: &std::path::Path) -> PathBuf {
    PathBuf::from("runs").join(problem.file_stem().unwrap_or("run".as_ref()))
}

/// `K/N` with 1 ≤ K ≤ N.
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{s}` is not K/N with 1 ≤ K ≤ N");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if (1..=n).contains(&k) {
        Ok((k, n))
    } else {
        Err(bad())
    }
}

fn dynamics(stdout: &mut Output, m: &Model, q: &[f64], qd: &[f64], json: bool) -> Result<ExitCode, Bad> {
    let n = m.nq();
    let mut data = DynData::new(m);
    let mut mass = DMatrix::zeros(n, n);
    let mut bias = vec![0.0; n];
    let mut gravity = vec![0.0; n];
    mass_matrix_into(m, &mut data, q, &mut mass);
    bias_into(m, &mut data, q, qd, &mut bias);
    gravity_into(m, &mut data, q, &mut gravity);
    if !mass.iter().chain(&bias).chain(&gravity).all(|x| x.is_finite()) {
        return Err(Bad("q or qd is too large: the dynamics overflowed".into()));
    }
    if json {
        let rows: Vec<Vec<f64>> = (0..n).map(|i| mass.row(i).iter().copied().collect()).collect();
        stdout.json(&json!({"mass_matrix": rows, "bias": bias, "gravity": gravity,
                            "variables": variables_json(m), "followers": followers_json(m)}));
    } else {
        say!(stdout, "mass matrix (kg m^2, kg m, kg):");
        for i in 0..n {
            say!(stdout, "  {}", (0..n).map(|j| format!("{:>9.4}", mass[(i, j)])).collect::<Vec<_>>().join(" "));
        }
        say!(stdout, "bias    {}", join(&bias));
        say!(stdout, "gravity {}", join(&gravity));
    }
    Ok(ExitCode::SUCCESS)
}

/// The index of `frame`'s target, added at rest if it is new.
fn target_entry(targets: &mut Vec<Target>, frame: FrameId) -> usize {
    targets.iter().position(|t| t.frame == frame).unwrap_or_else(|| {
        targets.push(Target { frame, twist: Twist::zeros(), pose: None });
        targets.len() - 1
    })
}

fn split_frame<'a>(flag: &str, arg: &'a str) -> Result<(&'a str, &'a str), Bad> {
    arg.split_once('=').ok_or_else(|| Bad(format!("{flag} `{arg}`: expected FRAME=numbers")))
}

fn parse_pose(m: &Model, flag: &str, arg: &str) -> Result<(FrameId, Se3), Bad> {
    let (name, values) = split_frame(flag, arg)?;
    let frame = m.find_frame(name)?;
    let v = parse_numbers(&format!("{flag} {name}"), values, Some(16))?;
    let rows = [0, 1, 2, 3].map(|i| [v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]]);
    let pose = pose_from_rows(&rows).map_err(|e| Bad(format!("{flag} {name}: {e}")))?;
    Ok((frame, pose))
}

/// Comma-separated finite numbers, `count` of them when given.
fn parse_numbers(what: &str, s: &str, count: Option<usize>) -> Result<Vec<f64>, Bad> {
    let mut out = Vec::new();
    for (i, part) in s.split(',').enumerate() {
        let part = part.trim();
        let x: f64 = part.parse().map_err(|_| Bad(format!("{what}: `{part}` (number {}) is not a number", i + 1)))?;
        if !x.is_finite() {
            return Err(Bad(format!("{what}: number {} is {x}, not finite", i + 1)));
        }
        out.push(x);
    }
    if let Some(n) = count {
        if out.len() != n {
            return Err(Bad(format!("{what}: expected {n} numbers, got {}", out.len())));
        }
    }
    Ok(out)
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// A number in text as JSON has it: `null` when it is not finite.
fn number(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "null".into()
    }
}

fn join(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.6}")).collect::<Vec<_>>().join(",")
}

/// Refuses, before anything is built, a benchmark larger than a model may
/// be or than its recorded loop can hold.
fn bench_size(joints: usize, steps: usize, warmup: usize, limits: &InputLimits) -> Result<(), Bad> {
    if joints > limits.joints {
        return Err(Bad(format!("--joints {joints}: more than the {} joints a model may have", limits.joints)));
    }
    let joint_steps = (steps as f64 + warmup as f64) * joints as f64;
    if joint_steps > limits.joint_steps as f64 {
        return Err(Bad(format!(
            "--steps {steps} and --warmup {warmup} on {joints} joints make {joint_steps:.3e} joint-steps to record, \
             more than the limit of {:.0e}",
            limits.joint_steps as f64
        )));
    }
    Ok(())
}

/// The scaling table: the QP step on a synthetic tree per size.
fn bench_scaling(
    stdout: &mut Output,
    joints: &[usize],
    effectors: &[usize],
    steps: usize,
    warmup: usize,
    clock: trident::experiment::bench::Clock,
    json: bool,
) -> Result<ExitCode, Bad> {
    use trident::experiment::bench;
    use trident::model::synthetic;
    if !json {
        say!(
            stdout,
            "QP step on synthetic trees: level 1 tracks each end effector's pose (6 rows each), free motion; \
             {steps} steps of {} s after {warmup} of warm-up",
            bench::DT
        );
        say!(stdout, "{:>6} {:>9}  {:<12} {}", "joints", "effectors", "trunk+k×m", TIMES_HEADER);
    }
    // Size by size, each row shown as it is measured; a reader that has gone ends the work.
    let mut rows = Vec::new();
    'sizes: for &n in joints {
        for &k in effectors {
            if stdout.closed() {
                break 'sizes;
            }
            let r = bench::scaling(&[n], &[k], warmup, steps, clock).remove(0);
            if !json {
                match (r.shape, r.times) {
                    (Some(s), Some(t)) => {
                        let shape = format!("{}+{}×{}", s.trunk, s.branches, s.joints_per_branch);
                        say!(stdout, "{:>6} {:>9}  {shape:<12} {}", r.joints, r.effectors, times_row(&t));
                    }
                    _ => say!(
                        stdout,
                        "{:>6} {:>9}  skipped: fewer than {} joints per branch with a trunk of {}",
                        r.joints,
                        r.effectors,
                        synthetic::MIN_BRANCH,
                        synthetic::MIN_TRUNK
                    ),
                }
                stdout.show();
            }
            rows.push(r);
        }
    }
    let (each, all) = bench::scaling_exponents(&rows);
    let failed = rows.iter().filter_map(|r| r.times).any(|t| t.failed > 0);
    if json {
        let rows: Vec<Value> = rows
            .iter()
            .map(|r| {
                let shape = r.shape.map(
                    |s| json!({"trunk": s.trunk, "branches": s.branches, "joints_per_branch": s.joints_per_branch}),
                );
                json!({"joints": r.joints, "effectors": r.effectors, "shape": shape, "step_us": r.times})
            })
            .collect();
        let each: Map<String, Value> = each.iter().map(|(k, e)| (k.to_string(), json!(e))).collect();
        stdout.json(&json!({"steps": steps, "warmup": warmup, "rows": rows,
                           "exponent": {"per_effector_count": each, "pooled": all}}));
    } else {
        say!(stdout, "exponent of the median step time in the number of joints (least squares, log-log):");
        for (k, e) in &each {
            say!(stdout, "  {k:>2} end effectors: {e:.2}");
        }
        match all {
            Some(e) => say!(stdout, "  all counts (one slope, an intercept per count): {e:.2}"),
            None => say!(stdout, "  none: it needs two sizes with the same end-effector count"),
        }
    }
    Ok(if failed { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// Every resolver on the seed robot, at the states of its regime's reference loop.
fn bench_workloads(
    stdout: &mut Output,
    steps: usize,
    warmup: usize,
    clock: trident::experiment::bench::Clock,
    json: bool,
) -> Result<ExitCode, Bad> {
    use trident::experiment::bench::{self, StepTimes, Workload};
    if !json {
        say!(
            stdout,
            "every resolver on the seed robot at the states of each regime's reference loop \
             (free: Eq. 7; binding: the QP tracking only); {steps} steps of {} s after {warmup} of warm-up",
            bench::DT
        );
        say!(stdout, "{:<46} {}", "workload", TIMES_HEADER);
    }
    let seed = bench::SeedBench::new();
    let mut timed: Vec<(Workload, StepTimes)> = Vec::new();
    'regimes: for regime in bench::Regime::ALL {
        let loop_steps = seed.trajectory(regime, warmup + steps);
        for w in Workload::all().into_iter().filter(|w| w.regime == regime) {
            // Each row shown as it is measured; a reader that has gone ends the work.
            if stdout.closed() {
                break 'regimes;
            }
            let t = seed.time(w, &loop_steps, warmup, clock);
            if !json {
                say!(stdout, "{:<46} {}", w.name(), times_row(&t));
                stdout.show();
            }
            timed.push((w, t));
        }
    }
    let median = |w: Workload| timed.iter().find(|(v, _)| *v == w).map(|(_, t)| t.median);
    let dls = Workload { method: bench::Method::DenseDls, regime: bench::Regime::Free };
    let ratio = median(Workload::full(bench::Regime::Free)).zip(median(dls)).map(|(qp, dls)| qp / dls);
    let failed = timed.iter().any(|(_, t)| t.failed > 0);
    if json {
        let rows: Vec<Value> = timed.iter().map(|(w, t)| json!({"workload": w.name(), "step_us": t})).collect();
        stdout.json(&json!({"steps": steps, "warmup": warmup, "workloads": rows, "full_free_over_dense_dls": ratio}));
    } else if let Some(r) = ratio {
        say!(stdout, "full QP workload (both tasks, 3 strict levels, limits, 4 obstacles), free: median {r:.1}× the dense DLS step's");
    }
    Ok(if failed { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// How much `trident campaign` runs, and what it times with.
struct CampaignSize {
    scenarios: usize,
    steps: usize,
    seed: u64,
    clock: trident::experiment::bench::Clock,
}

fn campaign(
    stdout: &mut Output,
    robots: Vec<String>,
    size: CampaignSize,
    limits: &InputLimits,
    json: bool,
) -> Result<ExitCode, Bad> {
    let CampaignSize { scenarios, steps, seed, clock } = size;
    use trident::experiment::campaign::{campaign, Robot};
    const DEFAULT: [&str; 5] =
        ["problems/trinal16.toml", "problems/cabinet_compare.toml", "problems/carry.toml", "tree:32x4", "tree:64x8"];
    let names: Vec<String> = if robots.is_empty() { DEFAULT.map(String::from).to_vec() } else { robots };
    let mut built = Vec::new();
    for name in &names {
        let robot = match name.strip_prefix("tree:") {
            Some(size) => {
                let parsed = size.split_once('x').and_then(|(j, e)| Some((j.parse().ok()?, e.parse().ok()?)));
                let (joints, effectors) =
                    parsed.ok_or_else(|| Bad(format!("`{name}`: a tree is tree:JOINTSxEFFECTORS, e.g. tree:64x8")))?;
                Robot::tree(joints, effectors)
                    .ok_or_else(|| Bad(format!("`{name}`: too few joints for a 6-joint branch per end effector")))?
            }
            None => Robot::from_problem(&load_problem_with(std::path::Path::new(name), limits)?)?,
        };
        built.push(robot);
    }
    let total = (built.len() * scenarios) as u64;
    let bar = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} scenarios, about {eta} to go").expect("valid template"),
    );
    let mut reports = Vec::new();
    for robot in &built {
        let done = bar.position();
        reports.push(campaign(robot, scenarios, steps, seed, clock, &mut |k| bar.set_position(done + k as u64))?);
    }
    bar.finish_and_clear();
    let clean = reports.iter().all(|r| r.failed == 0 && r.excess.none());
    if json {
        stdout.json(&json!({"scenarios": scenarios, "steps": steps, "seed": seed, "robots": reports}));
    } else {
        say!(stdout, "{scenarios} scenarios of {steps} steps per robot, seed {seed}");
        say!(
            stdout,
            "{:<18} {:>6} {:>8} {:>6} {:>8} {:>9} {:>8} {:>10} {:>11} {:>10} {:>9} {:>9}",
            "robot",
            "joints",
            "steps",
            "failed",
            "degraded",
            "conflicts",
            "clarabel",
            "excess",
            "iterations",
            "median µs",
            "p99 µs",
            "max µs"
        );
        for r in &reports {
            let (_, worst) = r.excess.worst();
            let worst = if worst == 0.0 { "0".to_string() } else { format!("{worst:.1e}") };
            say!(
                stdout,
                "{:<18} {:>6} {:>8} {:>6} {:>8} {:>9} {:>8} {:>10} {:>11} {:>10.1} {:>9.1} {:>9.1}",
                r.robot,
                r.joints,
                r.steps,
                r.failed,
                r.degraded,
                r.conflicts,
                r.clarabel,
                worst,
                format!("{:.1}/{}", r.iterations_mean, r.iterations_max),
                r.times.median,
                r.times.p99,
                r.times.max
            );
        }
        for r in &reports {
            let incidents = [
                ("first failure", &r.first_failure),
                ("worst excess", &r.worst_excess),
                ("first clarabel step", &r.first_clarabel),
                ("slowest step", &r.slowest),
            ];
            for (kind, incident) in incidents {
                if let Some(i) = incident {
                    say!(
                        stdout,
                        "{}: {kind} in scenario {} at step {}: {} (alone: --scenarios 1 --steps {steps} --seed {})",
                        r.robot,
                        i.scenario,
                        i.step,
                        i.what,
                        i.seed
                    );
                }
            }
        }
    }
    Ok(if clean { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

const TIMES_HEADER: &str = " median µs     p99 µs     max µs  clarabel  degraded  failed";

fn times_row(t: &trident::experiment::bench::StepTimes) -> String {
    format!("{:>10.1} {:>10.1} {:>10.1} {:>9} {:>9} {:>7}", t.median, t.p99, t.max, t.qp_steps, t.degraded, t.failed)
}
