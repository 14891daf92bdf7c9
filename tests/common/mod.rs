//! Shared set-up for the integration tests: the seed robot at the paper's
//! initial configuration.

#![allow(dead_code)]

use trident::{load_problem, solve_pose, FrameId, IkSettings, IkStatus, Model, PoseTarget, Problem};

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
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trident")).args(args).output().expect("trident runs");
    Output {
        // None means killed by a signal, e.g. an abort: never acceptable.
        code: out.status.code().unwrap_or_else(|| panic!("trident {args:?} was killed: {:?}", out.status)),
        stdout: String::from_utf8(out.stdout).expect("stdout is UTF-8"),
        stderr: String::from_utf8(out.stderr).expect("stderr is UTF-8"),
    }
}
