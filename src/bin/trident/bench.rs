//! The timing commands: bench-scaling and campaign.

use std::path::Path;
use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{json, Map, Value};

use trident::{load_problem_with, InputLimits};

use crate::output::{Bad, Output};

/// Refuses, before anything is built, a benchmark larger than a model may
/// be or than its recorded loop can hold.
pub fn bench_size(joints: usize, steps: usize, warmup: usize, limits: &InputLimits) -> Result<(), Bad> {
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
pub fn bench_scaling(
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
pub fn bench_workloads(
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
pub struct CampaignSize {
    pub scenarios: usize,
    pub steps: usize,
    pub seed: u64,
    pub clock: trident::experiment::bench::Clock,
}

/// `trident campaign`: random closed-loop scenarios on each robot, every
/// hard bound checked after every step; exit status 1 on any excess or failure.
pub fn campaign(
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
            None => Robot::from_problem(&load_problem_with(Path::new(name), limits)?)?,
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

/// The columns of [`times_row`].
pub const TIMES_HEADER: &str = " median µs     p99 µs     max µs  clarabel  degraded  failed";

/// One row of step times: median, p99 and max in µs, then the step counts.
pub fn times_row(t: &trident::experiment::bench::StepTimes) -> String {
    format!(
        "{:>10.1} {:>10.1} {:>10.1} {:>9} {:>9} {:>7}",
        t.median, t.p99, t.max, t.clarabel_steps, t.degraded, t.failed
    )
}
