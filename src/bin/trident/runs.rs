//! The commands that play a problem and write its folder: run (and
//! sweeps), index and plot.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::Value;

use trident::experiment::{default_variants, prepare, Sweep, SweepOptions, Violations};
use trident::{load_problem_with, InputLimits, Problem};

use crate::output::{complain, Bad, Output};

/// Plays the scenario from the IK of the start poses and writes the run.
pub fn run_problem(stdout: &mut Output, p: &Problem, out: &Path) -> Result<ExitCode, Bad> {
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
pub fn run_sweep_cli(stdout: &mut Output, sweep: &Sweep, out: &Path, options: SweepOptions) -> Result<ExitCode, Bad> {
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
pub fn left_out(folders: &[(PathBuf, String)]) -> ExitCode {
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
pub fn plot(stdout: &mut Output, dir: &Path, problem: Option<PathBuf>, limits: &InputLimits) -> Result<ExitCode, Bad> {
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
    let written = trident::experiment::replot(dir, &p.model, &p.world)
        .map_err(|e| Bad(format!("cannot redraw the plots: {e}")))?;
    for path in written {
        say!(stdout, "{}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `runs/<problem file name>`.
pub fn default_out(problem: &Path) -> PathBuf {
    PathBuf::from("runs").join(problem.file_stem().unwrap_or("run".as_ref()))
}

/// `trident compare`: the problem's variants (or the default ones) run and
/// tabulated side by side.
pub fn compare(
    stdout: &mut Output,
    problem: &Path,
    out: Option<PathBuf>,
    limits: &InputLimits,
) -> Result<ExitCode, Bad> {
    let p = load_problem_with(problem, limits)?;
    let out = out.unwrap_or_else(|| default_out(problem));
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

/// `trident index`: the sweep folder's complete cases gathered into its
/// sweep.csv.
pub fn index(stdout: &mut Output, dir: &Path) -> Result<ExitCode, Bad> {
    let index = trident::experiment::index(dir).map_err(|e| Bad(format!("index: {e}")))?;
    say!(stdout, "{} complete cases indexed in {}", index.rows, dir.join("sweep.csv").display());
    Ok(left_out(&index.left_out))
}
