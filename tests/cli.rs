//! The `trident` command line on the bundled problem: JSON shapes and content on success,
//! and for bad input exit status 2 with one `trident: error: ...` line on stderr and
//! nothing on stdout. Exit status 1 means a step failed or the IK did not converge,
//! with the result still printed.

#![cfg(feature = "cli")]

mod common;

use common::trident;

use std::path::{Path, PathBuf};

use serde_json::Value;

const PROBLEM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml");
const FRAMES: [&str; 4] = ["W2", "E2", "W3", "E3"];
/// The problem file's start.seed, away from both wrist singularities.
const SEED: &str = "0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57";
/// The paper's initial pose of E2, row-major.
const E2_START: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 0.5, 0.866_025_403_784_438_6, 0.76],
    [0.0, -0.866_025_403_784_438_6, 0.5, 1.66],
    [0.0, 0.0, 0.0, 1.0],
];
const E3_START: [[f64; 4]; 4] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 0.5, -0.866_025_403_784_438_6, -1.06],
    [0.0, 0.866_025_403_784_438_6, 0.5, 1.49],
    [0.0, 0.0, 0.0, 1.0],
];

/// Runs `args` with `--json`, expecting exit status `code` and a JSON document on stdout.
#[track_caller]
fn json_with_status(code: i32, args: &[&str]) -> Value {
    let out = trident(&[args, &["--json"]].concat());
    assert_eq!(out.code, code, "trident {args:?}\nstdout: {}\nstderr: {}", out.stdout, out.stderr);
    assert_eq!(out.stderr, "", "trident {args:?} wrote to stderr");
    serde_json::from_str(&out.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}", out.stdout))
}

#[track_caller]
fn json(args: &[&str]) -> Value {
    json_with_status(0, args)
}

/// Checks that `args` is refused as bad input and that the message holds each of `words`.
#[track_caller]
fn assert_bad_input(args: &[&str], words: &[&str]) -> String {
    let out = trident(args);
    assert_eq!(out.code, 2, "trident {args:?}\nstdout: {}\nstderr: {}", out.stdout, out.stderr);
    assert_eq!(out.stdout, "", "trident {args:?} wrote to stdout");
    let lines: Vec<&str> = out.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "trident {args:?}: expected one line on stderr, got\n{}", out.stderr);
    let message = lines[0].strip_prefix("trident: error: ").unwrap_or_else(|| panic!("no prefix: {}", lines[0]));
    for w in words {
        assert!(message.contains(w), "trident {args:?}: {message:?} lacks {w:?}");
    }
    message.to_string()
}

fn zeros(n: usize) -> String {
    vec!["0"; n].join(",")
}

/// FRAME=16 numbers of `pose`, row-major.
fn pose_arg(frame: &str, pose: &[[f64; 4]; 4]) -> String {
    let numbers: Vec<String> = pose.iter().flatten().map(|x| x.to_string()).collect();
    format!("{frame}={}", numbers.join(","))
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().expect("an array").iter().map(|x| x.as_f64().expect("a number")).collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().expect("an array of rows").iter().map(numbers).collect()
}

fn fk_pose(q: &str, frame: &str) -> Vec<Vec<f64>> {
    matrix(&json(&["fk", PROBLEM, "--q", q])["frames"][frame]["pose"])
}

#[track_caller]
fn assert_pose_near(got: &[Vec<f64>], want: &[[f64; 4]; 4], tol: f64) {
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        for (j, (a, b)) in g.iter().zip(w).enumerate() {
            assert!((a - b).abs() <= tol, "entry ({i}, {j}): {a} vs {b}\n{got:?}");
        }
    }
}

/// A problem file in its own directory under the system temp dir, removed on drop.
struct TempProblem {
    dir: PathBuf,
    path: PathBuf,
}

impl TempProblem {
    fn new(tag: &str, text: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("trident-cli-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let path = dir.join("problem.toml");
        std::fs::write(&path, text).expect("write the problem");
        Self { dir, path }
    }

    fn path(&self) -> &str {
        self.path.to_str().expect("a UTF-8 temp path")
    }
}

impl Drop for TempProblem {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

// --- joints ----------------------------------------------------------------------------------------------------------

#[test]
fn joints_json_lists_joints_in_q_order_and_frames() {
    let v = json(&["joints", PROBLEM]);
    let joints = v["joints"].as_array().expect("joints");
    assert_eq!(joints.len(), 16);
    for (i, j) in joints.iter().enumerate() {
        let keys: Vec<&str> = j.as_object().expect("an object").keys().map(String::as_str).collect();
        assert_eq!(keys, ["name", "kind", "lower", "upper", "velocity"]);
        assert_eq!(j["name"], format!("j{i}"));
        assert_eq!(j["kind"], if i == 0 { "prismatic" } else { "revolute" });
        let (lower, upper, velocity) = (j["lower"].as_f64(), j["upper"].as_f64(), j["velocity"].as_f64());
        assert!(lower < upper && velocity > Some(0.0), "{j}");
    }
    assert_eq!((joints[0]["lower"].as_f64(), joints[0]["upper"].as_f64()), (Some(-1.0), Some(1.0)));
    assert_eq!(joints[0]["velocity"].as_f64(), Some(0.2));
    assert_eq!(joints[9]["upper"].as_f64(), Some(2.6));
    assert_eq!(v["frames"], serde_json::json!(FRAMES));
}

#[test]
fn joints_text_names_the_robot_and_its_branches() {
    let out = trident(&["joints", PROBLEM]);
    assert_eq!((out.code, out.stderr.as_str()), (0, ""));
    for w in ["trinal16 — 16 joints", "trunk:", "branch2:", "branch3:", "frames: W2, E2, W3, E3"] {
        assert!(out.stdout.contains(w), "{w:?} missing from\n{}", out.stdout);
    }
}

// --- fk --------------------------------------------------------------------------------------------------------------

#[test]
fn fk_at_zero_gives_the_zero_configuration_poses_and_twists() {
    let v = json(&["fk", PROBLEM, "--q", &zeros(16)]);
    let frames = v["frames"].as_object().expect("frames");
    assert_eq!(frames.keys().collect::<Vec<_>>(), FRAMES);
    for (name, f) in frames {
        let keys: Vec<&str> = f.as_object().expect("an object").keys().map(String::as_str).collect();
        assert_eq!(keys, ["pose", "jacobian"], "{name}");
        let pose = matrix(&f["pose"]);
        assert!(pose.len() == 4 && pose.iter().all(|r| r.len() == 4), "{name}: {pose:?}");
        let jac = matrix(&f["jacobian"]);
        assert!(jac.len() == 6 && jac.iter().all(|r| r.len() == 16), "{name}: {jac:?}");
    }

    let identity_at =
        |p: [f64; 3]| [[1.0, 0.0, 0.0, p[0]], [0.0, 1.0, 0.0, p[1]], [0.0, 0.0, 1.0, p[2]], [0.0, 0.0, 0.0, 1.0]];
    assert_pose_near(&matrix(&frames["E2"]["pose"]), &identity_at([0.0, -0.2, 2.14]), 1e-12);
    assert_pose_near(&matrix(&frames["E3"]["pose"]), &identity_at([0.0, -0.92, 1.36]), 1e-12);

    // At q = 0 the spatial Jacobian's column j is joint j's twist on the frame's path, else zero.
    let jac = matrix(&frames["E2"]["jacobian"]);
    let column = |j: usize| -> Vec<f64> { jac.iter().map(|row| row[j]).collect() };
    assert_eq!(column(0), [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(column(9), [0.0, 1.84, 0.2, 1.0, 0.0, 0.0]);
    for j in 11..16 {
        assert!(column(j).iter().all(|&x| x == 0.0), "E2 does not depend on joint {j}");
    }
}

// --- ik --------------------------------------------------------------------------------------------------------------

#[test]
fn ik_without_targets_reaches_the_start_poses() {
    let v = json(&["ik", PROBLEM]);
    let keys: Vec<&str> = v.as_object().expect("an object").keys().map(String::as_str).collect();
    assert_eq!(keys, ["q", "status", "residual", "iterations"]);
    assert_eq!(v["status"], "converged");
    assert!(v["residual"].as_f64().expect("residual") < 1e-9, "{v}");
    assert!(v["iterations"].as_u64().is_some(), "{v}");
    let q = numbers(&v["q"]);
    assert!(q.len() == 16 && q.iter().all(|x| x.is_finite()), "{q:?}");

    let q = q.iter().map(f64::to_string).collect::<Vec<_>>().join(",");
    assert_pose_near(&fk_pose(&q, "E2"), &E2_START, 1e-8);
    assert_pose_near(&fk_pose(&q, "E3"), &E3_START, 1e-8);
}

#[test]
fn ik_with_a_target_and_a_seed_reaches_the_target() {
    let v = json(&["ik", PROBLEM, "--target", &pose_arg("E2", &E2_START), "--q", SEED]);
    assert_eq!(v["status"], "converged");
    assert!(v["residual"].as_f64().expect("residual") < 1e-9, "{v}");
    let q = numbers(&v["q"]).iter().map(f64::to_string).collect::<Vec<_>>().join(",");
    assert_pose_near(&fk_pose(&q, "E2"), &E2_START, 1e-8);
}

#[test]
fn ik_with_an_unreachable_target_exits_1_and_prints_the_result() {
    let far = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 9.0], [0.0, 0.0, 0.0, 1.0]];
    let v = json_with_status(1, &["ik", PROBLEM, "--target", &pose_arg("E2", &far)]);
    let status = v["status"].as_str().expect("status");
    assert!(status == "stalled" || status == "max_iterations", "{v}");
    assert!(v["residual"].as_f64().expect("residual") > 1.0, "{v}");
    assert_eq!(numbers(&v["q"]).len(), 16);
}

// --- step ------------------------------------------------------------------------------------------------------------

#[test]
fn step_unified_tracks_a_small_twist() {
    let twist = [0.01, 0.0, -0.02, 0.0, 0.03, 0.0];
    let twist_arg = format!("E2={}", twist.map(|x| x.to_string()).join(","));
    let v = json(&["step", PROBLEM, "--q", SEED, "--twist", &twist_arg, "--resolver", "unified", "--dt", "0.01"]);
    let keys: Vec<&str> = v.as_object().expect("an object").keys().map(String::as_str).collect();
    assert_eq!(keys, ["qd", "status", "detail", "residual", "resolver"]);
    assert_eq!((v["status"].as_str(), v["resolver"].as_str()), (Some("solved"), Some("unified")));
    assert!(v["detail"].is_string() && v["residual"].as_f64().is_some_and(|r| r < 1e-9), "{v}");
    let qd = numbers(&v["qd"]);
    assert!(qd.len() == 16 && qd.iter().all(|x| x.is_finite()), "{qd:?}");

    // The joint velocities produce the twist: J_E2(q) qd = V.
    let jac = matrix(&json(&["fk", PROBLEM, "--q", SEED])["frames"]["E2"]["jacobian"]);
    for (row, want) in jac.iter().zip(twist) {
        let got: f64 = row.iter().zip(&qd).map(|(a, b)| a * b).sum();
        assert!((got - want).abs() < 1e-9, "J qd = {got}, want {want}");
    }
}

#[test]
fn step_wrist_with_a_target_is_solved() {
    let target = pose_arg("E2", &E2_START);
    let args =
        ["step", PROBLEM, "--q", SEED, "--twist", "E2=0,0,0,0,0,0.01", "--target", &target, "--resolver", "wrist"];
    let v = json(&args);
    assert_eq!((v["status"].as_str(), v["resolver"].as_str()), (Some("solved"), Some("wrist")));
    let qd = numbers(&v["qd"]);
    assert!(qd.len() == 16 && qd.iter().all(|x| x.is_finite()), "{qd:?}");

    // The wrist angles are solved in closed form for the orientation after
    // dt = 0.01 s: the target's, turned by ω dt = 1e-4 rad about z.
    let seed: Vec<f64> = SEED.split(',').map(|x| x.parse().unwrap()).collect();
    let next: Vec<String> = seed.iter().zip(&qd).map(|(q, v)| (q + v * 0.01).to_string()).collect();
    let (s, c) = 1e-4f64.sin_cos();
    let turn = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]];
    let reached = fk_pose(&next.join(","), "E2");
    for i in 0..3 {
        for j in 0..3 {
            let want: f64 = (0..3).map(|k| turn[i][k] * E2_START[k][j]).sum();
            assert!((reached[i][j] - want).abs() < 1e-9, "rotation ({i}, {j}): {} vs {want}", reached[i][j]);
        }
    }
}

#[test]
fn step_that_fails_exits_1_and_prints_the_result() {
    // Finite but absurd joint values: the kinematics overflow and the resolver reports it.
    let q = vec!["1e300"; 16].join(",");
    let v = json_with_status(1, &["step", PROBLEM, "--q", &q, "--twist", "E2=0,0,0,0,0,0.01"]);
    assert_eq!(v["status"], "failed");
    assert!(v["detail"].as_str().is_some_and(|d| !d.is_empty()), "{v}");
    assert!(numbers(&v["qd"]).iter().all(|x| x.is_finite()), "{v}");
}

// --- bad input -------------------------------------------------------------------------------------------------------

#[test]
fn missing_problem_file() {
    let missing = std::env::temp_dir().join(format!("trident-cli-none-{}.toml", std::process::id()));
    let missing = missing.to_str().expect("a UTF-8 temp path");
    for args in [vec!["joints", missing], vec!["fk", missing, "--q", "0"], vec!["ik", missing]] {
        assert_bad_input(&args, &[missing, "cannot read"]);
    }
}

#[test]
fn malformed_problem_file_is_located() {
    let file = TempProblem::new("malformed", "[robot]\nname = \"t\"\n[[robot.branch\n");
    let location = format!("{}:3:", file.path());
    assert_bad_input(&["joints", file.path()], &[&location, "(document)"]);
    assert_bad_input(&["ik", file.path()], &[&location]);
}

#[test]
fn invalid_problem_file_is_located() {
    let text =
        std::fs::read_to_string(PROBLEM).expect("the bundled problem").replacen("velocity = 0.2", "velocity = 0", 1);
    let file = TempProblem::new("invalid", &text);
    let message = assert_bad_input(&["joints", file.path()], &["robot.branch[0].joint[0].velocity", "`j0`"]);
    assert!(message.starts_with(&format!("{}:", file.path())), "{message}");
}

#[test]
fn unknown_frame_lists_the_frames() {
    let known = "frames are W2, E2, W3, E3";
    assert_bad_input(&["step", PROBLEM, "--q", SEED, "--twist", "E4=0,0,0,0,0,0"], &["unknown frame `E4`", known]);
    let target = pose_arg("E4", &E2_START);
    assert_bad_input(&["ik", PROBLEM, "--target", &target], &["unknown frame `E4`", known]);
    assert_bad_input(&["step", PROBLEM, "--q", SEED, "--target", &target], &["unknown frame `E4`", known]);
}

#[test]
fn q_with_the_wrong_count() {
    let fifteen = zeros(15);
    assert_bad_input(&["fk", PROBLEM, "--q", &fifteen], &["--q", "expected 16 numbers, got 15"]);
    assert_bad_input(&["ik", PROBLEM, "--q", &fifteen], &["--q", "expected 16 numbers, got 15"]);
    let args = ["step", PROBLEM, "--q", &fifteen, "--twist", "E2=0,0,0,0,0,0"];
    assert_bad_input(&args, &["--q", "expected 16 numbers, got 15"]);
    assert_bad_input(&["fk", PROBLEM, "--q", &zeros(17)], &["expected 16 numbers, got 17"]);
}

#[test]
fn q_with_nan_or_inf() {
    for bad in ["nan", "NaN", "inf", "-inf", "infinity"] {
        let q = format!("{},{bad}", zeros(15));
        assert_bad_input(&["fk", PROBLEM, "--q", &q], &["--q", "number 16", "not finite"]);
        assert_bad_input(&["ik", PROBLEM, "--q", &q], &["--q", "number 16", "not finite"]);
        assert_bad_input(&["step", PROBLEM, "--q", &q, "--twist", "E2=0,0,0,0,0,0"], &["--q", "not finite"]);
    }
}

#[test]
fn q_with_a_non_number() {
    let q = format!("0.1,x,{}", zeros(14));
    assert_bad_input(&["fk", PROBLEM, "--q", &q], &["--q", "`x`", "number 2", "not a number"]);
    assert_bad_input(&["fk", PROBLEM, "--q", ""], &["--q", "not a number"]);
    assert_bad_input(&["fk", PROBLEM, "--q", &format!("{},", zeros(16))], &["--q", "number 17", "not a number"]);
}

#[test]
fn dt_not_positive() {
    for (dt, words) in [
        ("0", &["--dt must be positive", "got 0"][..]),
        ("-1", &["--dt must be positive", "got -1"]),
        ("-0", &["--dt must be positive"]),
        ("nan", &["--dt", "not finite"]),
        ("inf", &["--dt", "not finite"]),
        ("soon", &["--dt", "not a number"]),
        ("0.01,0.02", &["--dt", "expected 1 numbers, got 2"]),
    ] {
        assert_bad_input(&["step", PROBLEM, "--q", SEED, "--twist", "E2=0,0,0,0,0,0.01", "--dt", dt], words);
    }
}

#[test]
fn twist_without_equals_or_with_the_wrong_count() {
    let step = |twist: &str| ["step", PROBLEM, "--q", SEED, "--twist", twist].map(String::from);
    let run = |twist: &str, words: &[&str]| {
        let args = step(twist);
        assert_bad_input(&args.iter().map(String::as_str).collect::<Vec<_>>(), words)
    };
    run("E2", &["--twist `E2`", "expected FRAME=numbers"]);
    run("E2:0,0,0,0,0,0", &["expected FRAME=numbers"]);
    run("E2=0,0,0,0,0", &["--twist E2", "expected 6 numbers, got 5"]);
    run("E2=0,0,0,0,0,nan", &["--twist E2", "not finite"]);
}

#[test]
fn target_pose_that_is_not_a_rigid_motion() {
    let mut stretched = E2_START;
    stretched[1][1] = 2.0;
    let arg = pose_arg("E2", &stretched);
    let words = ["--target E2", "not orthonormal"];
    assert_bad_input(&["ik", PROBLEM, "--target", &arg], &words);
    assert_bad_input(&["step", PROBLEM, "--q", SEED, "--twist", "E2=0,0,0,0,0,0", "--target", &arg], &words);

    let mut reflected = E2_START;
    reflected[0][0] = -1.0;
    assert_bad_input(&["ik", PROBLEM, "--target", &pose_arg("E2", &reflected)], &["--target E2", "determinant 1"]);

    let mut skewed = E2_START;
    skewed[3][2] = 1.0;
    assert_bad_input(&["ik", PROBLEM, "--target", &pose_arg("E2", &skewed)], &["--target E2", "bottom row"]);

    let short = format!("E2={}", zeros(12));
    assert_bad_input(&["ik", PROBLEM, "--target", &short], &["--target E2", "expected 16 numbers, got 12"]);
}

#[test]
fn wrist_resolver_needs_a_target_pose() {
    let args = ["step", PROBLEM, "--q", SEED, "--twist", "E2=0,0,0,0,0,0.01", "--resolver", "wrist"];
    assert_bad_input(&args, &["wrist resolver needs --target E2="]);
}

#[test]
fn step_needs_a_twist_or_a_target() {
    assert_bad_input(&["step", PROBLEM, "--q", SEED], &["at least one --twist or --target"]);
}

#[test]
fn usage_errors_exit_2_without_stdout() {
    let cases: [&[&str]; 4] = [
        &["step", PROBLEM, "--q", SEED, "--twist", "E2=0,0,0,0,0,0", "--resolver", "spherical"],
        &["fk", PROBLEM],
        &["fk", PROBLEM, "--q", SEED, "--tool", "E2"],
        &["teleport", PROBLEM],
    ];
    for args in cases {
        // The help of the command named, or of trident when none is.
        let command = if args[0] == "teleport" { "trident".to_string() } else { format!("trident {}", args[0]) };
        assert_bad_input(args, &[&format!("see {command} --help)")]);
    }
}

#[test]
fn a_directory_is_not_a_problem_file() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    assert_bad_input(&["joints", dir.to_str().expect("a UTF-8 path")], &["cannot read"]);
}

#[test]
fn step_qp_reports_levels_active_bounds_and_clearance() {
    let twist = "E2=0.01,0,0,0,0,0.1";
    // From rest the acceleration bounds (at most 2 rad/s² · 0.01 s) bind.
    let v = json(&["step", PROBLEM, "--q", SEED, "--twist", twist, "--resolver", "qp", "--dt", "0.01"]);
    assert_eq!(v["resolver"].as_str(), Some("qp"));
    assert_eq!(v["status"].as_str(), Some("degraded"), "{v}");
    let levels = v["levels"].as_array().expect("levels");
    assert_eq!(levels.len(), 1);
    assert_eq!(levels[0]["tasks"], serde_json::json!(["E2"]));
    // The task's residual is |J q̇ − V|∞, recomputed from fk's Jacobian; a
    // one-task level's residual is its task's. Degraded: it is not zero.
    let (twist_values, qd) = ([0.01, 0.0, 0.0, 0.0, 0.0, 0.1], numbers(&v["qd"]));
    let jac = matrix(&json(&["fk", PROBLEM, "--q", SEED])["frames"]["E2"]["jacobian"]);
    let worst = jac
        .iter()
        .zip(twist_values)
        .map(|(row, want)| (row.iter().zip(&qd).map(|(a, b)| a * b).sum::<f64>() - want).abs())
        .fold(0.0, f64::max);
    let reported = levels[0]["task_residuals"]["E2"].as_f64().unwrap();
    assert!(worst > 1e-3 && (reported - worst).abs() <= 1e-9 * worst, "reported {reported}, recomputed {worst}");
    assert_eq!(levels[0]["residual"].as_f64(), Some(reported));
    // Bounds bind: the active-set method decides, without clarabel.
    assert_eq!(levels[0]["solver"].as_str(), Some("active set"), "{v}");
    assert_eq!(v["used_qp"].as_bool(), Some(false), "{v}");
    assert!(!v["active"].as_array().unwrap().is_empty(), "{v}");
    assert!(v["min_clearance"].as_f64().is_some_and(|d| d > 0.0), "the seed robot's links have capsules");
    assert!(qd.iter().all(|x| x.abs() <= 0.02 + 1e-9), "acceleration bound broken: {qd:?}");

    // Already moving at the unified resolver's speed, nothing binds: solved, no QP.
    let moving = numbers(&json(&["step", PROBLEM, "--q", SEED, "--twist", twist, "--resolver", "unified"])["qd"]);
    let qd_arg = moving.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
    let v = json(&["step", PROBLEM, "--q", SEED, "--qd", &qd_arg, "--twist", twist, "--resolver", "qp"]);
    assert_eq!((v["status"].as_str(), v["used_qp"].as_bool()), (Some("solved"), Some(false)), "{v}");
}

#[test]
fn dyn_prints_a_symmetric_mass_matrix_and_zero_gravity_in_orbit() {
    let v = json(&["dyn", PROBLEM, "--q", SEED, "--qd", &vec!["0.1"; 16].join(",")]);
    let m = matrix(&v["mass_matrix"]);
    assert_eq!(m.len(), 16);
    for (i, row) in m.iter().enumerate() {
        assert!(row[i] > 0.0);
        for (j, x) in row.iter().enumerate() {
            assert!((x - m[j][i]).abs() < 1e-12);
        }
    }
    assert!(numbers(&v["gravity"]).iter().all(|&g| g == 0.0), "the seed robot works in orbit");
    assert!(numbers(&v["bias"]).iter().any(|&h| h != 0.0), "moving joints have Coriolis terms");
    // j0, the guide track, slides the whole robot along y: its column of the
    // momentum matrix is the total mass along y, and its moment c × m e_y.
    let (a, c, mass) = (matrix(&v["momentum_matrix"]), numbers(&v["center_of_mass"]), v["mass"].as_f64().unwrap());
    assert_eq!((a.len(), a[0].len()), (6, 16));
    assert_eq!(mass, 63.0, "the links' masses in trinal16.toml");
    let want = [0.0, mass, 0.0, -c[2] * mass, 0.0, c[0] * mass];
    for (r, w) in want.iter().enumerate() {
        assert!((a[r][0] - w).abs() < 1e-12 * mass, "row {r}: {} against {w}", a[r][0]);
    }
    assert_bad_input(&["dyn", PROBLEM, "--q", SEED, "--qd", "1,2"], &["--qd", "16"]);
}

#[test]
fn campaign_runs_closed_loop_scenarios_and_finds_every_bound_held() {
    let v = json(&["campaign", PROBLEM, "tree:16x2", "--scenarios", "2", "--steps", "20", "--seed", "7"]);
    let robots = v["robots"].as_array().expect("robots");
    assert_eq!(robots.len(), 2, "{v}");
    assert_eq!((robots[0]["robot"].as_str(), robots[1]["robot"].as_str()), (Some("trinal16"), Some("tree 16x2")));
    for r in robots {
        assert_eq!((r["steps"].as_u64(), r["failed"].as_u64()), (Some(40), Some(0)), "{r}");
        assert_eq!(r["times"]["steps"].as_u64(), Some(40), "{r}");
        for (bound, excess) in r["excess"].as_object().expect("excess per bound") {
            assert_eq!(excess.as_f64(), Some(0.0), "{bound} exceeded: {r}");
        }
        assert!(r["iterations_max"].as_u64().is_some_and(|k| k > 0), "the QP never ran: {r}");
        // The slowest step is the one the times' maximum comes from.
        let slowest = &r["slowest"];
        let max = r["times"]["max"].as_f64().expect("max step time");
        assert_eq!(
            slowest["what"].as_str().and_then(|w| w.split(' ').next()),
            Some(format!("{max:.0}").as_str()),
            "{r}"
        );
        assert!(
            slowest["scenario"].as_u64().is_some_and(|k| k < 2) && slowest["step"].as_u64().is_some_and(|k| k < 20)
        );
        assert_eq!(r["first_clarabel"].is_null(), r["clarabel"].as_u64() == Some(0), "{r}");
    }
    // The seed robot has capsules and obstacles; its clearance is measured and kept.
    assert!(robots[0]["min_clearance"].as_f64().is_some_and(|d| d > 0.0), "{v}");
    assert!(robots[1]["min_clearance"].is_null());
}
