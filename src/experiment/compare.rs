//! Comparisons: the same scenario once per resolver variant, one table of
//! their metrics and overlaid curves.
//!
//! ```toml
//! [[compare]]
//! name = "unified (Eq. 7)"
//! resolver = { kind = "unified", gain = 50.0 }
//!
//! [[compare]]
//! name = "QP, torque first"
//! resolver = { kind = "qp", gain = 50.0, level = [{ tasks = ["E2", "E3"] }, { tasks = ["torque"] }] }
//! ```
//! Without a `[[compare]]` list the variants are [`default_variants`].

use std::fmt::Write as _;
use std::path::Path;

use serde_json::{json, Map, Value as Json};
use toml::Spanned;

use super::error::CompareError;
use super::output::{write_atomically, write_run};
use super::play::prepare;
use super::plots::{chart, Series};
use super::{table, Metrics, RunLog};
use crate::problem::resolver::{LevelEntry, QpSpec, ResolverKind, ResolverSpec, TaskEntry};
use crate::problem::{Problem, Variant};
use crate::resolve::qp::Mode;
use crate::resolve::DEFAULT_GAIN;

/// The default comparison on `problem`'s scenario, at its `[resolver]` gain:
/// the paper's two methods, the QP tracking only, the QP with each secondary
/// goal (torque, manipulability, clearance) ranked first in turn below
/// tracking, and that first ranking again as one weighted QP.
pub fn default_variants(problem: &Problem) -> Vec<Variant> {
    let frames = problem.scenario.iter().flat_map(|s| &s.trajectories).map(|&(f, _)| &problem.model.frame(f).name);
    let tracking: Vec<TaskEntry> = frames.map(|f| TaskEntry::Name(f.clone())).collect();
    let gain = problem.resolver.as_ref().map_or(DEFAULT_GAIN, ResolverSpec::gain);
    // The QP's levels: tracking, then one goal per level.
    let qp = |goals: &[&str], weights: Option<[f64; 4]>| {
        let levels =
            std::iter::once(tracking.clone()).chain(goals.iter().map(|g| vec![TaskEntry::Name(g.to_string())]));
        let levels = levels
            .enumerate()
            .map(|(k, tasks)| Spanned::new(0..0, LevelEntry { weight: weights.map(|w| w[k]), required: None, tasks }))
            .collect();
        let mut s = QpSpec { gain, levels, ..QpSpec::default() };
        if weights.is_some() {
            s.settings.mode = Mode::Weighted;
        }
        ResolverSpec::Qp(s)
    };
    let paper = |kind: ResolverKind| ResolverSpec::of_kind(kind).with_gain(gain);
    let variant = |name: &str, resolver: ResolverSpec| Variant { name: name.to_string(), resolver };
    vec![
        variant("unified (Eq. 7)", paper(ResolverKind::Unified)),
        variant("wrist (Eqs. 8-15)", paper(ResolverKind::Wrist)),
        variant("QP tracking", qp(&[], None)),
        variant("QP torque first", qp(&["torque", "manipulability", "clearance"], None)),
        variant("QP manipulability first", qp(&["manipulability", "torque", "clearance"], None)),
        variant("QP clearance first", qp(&["clearance", "torque", "manipulability"], None)),
        // Weights a thousandfold apart stand in for the ranks.
        variant(
            "QP torque first, weighted",
            qp(&["torque", "manipulability", "clearance"], Some([1.0, 1e-3, 1e-6, 1e-9])),
        ),
    ]
}

/// One variant's run.
pub struct VariantRun {
    /// The variant's name, as the table's row and the plots' legend show it.
    pub name: String,
    /// The run's metrics, as its `summary.json` has them.
    pub metrics: Metrics,
    /// Every step of the run.
    pub log: RunLog,
}

/// Runs `problem`'s scenario once per variant, one after the other (so their
/// step times do not disturb each other), writes each run into
/// `out/<variant>/` (the name in lower case, other characters as `-`) and
/// the comparison as `out/compare.md`, `compare.csv` and `compare-*.svg`.
/// Every variant is prepared before any runs; the error is the problem's
/// lack of a scenario, the variant that cannot be prepared, or the file that
/// cannot be written.
pub fn compare(problem: &Problem, variants: &[Variant], out: &Path) -> Result<Vec<VariantRun>, CompareError> {
    // The file's fault, not a variant's: said before any variant is named.
    let file = || problem.path.clone();
    if problem.scenario.is_none() {
        return Err(CompareError::NoScenario { file: file() });
    }
    // Each variant writes the folder its name's slug gives: two slugs alike
    // would overwrite one run with the other.
    for (k, v) in variants.iter().enumerate() {
        let folder = slug(&v.name);
        if folder.is_empty() {
            return Err(CompareError::Unnamed { file: file(), variant: v.name.clone() });
        }
        if let Some(w) = variants[..k].iter().find(|w| slug(&w.name) == folder) {
            let (first, second) = (w.name.clone(), v.name.clone());
            return Err(CompareError::SameFolder { file: file(), first, second, folder });
        }
    }
    let mut prepared = Vec::new();
    for v in variants {
        let prepared_one = prepare(problem, Some(&v.resolver));
        prepared.push(
            prepared_one
                .map_err(|source| CompareError::Variant { variant: v.name.clone(), source: Box::new(source) })?,
        );
    }
    let mut runs = Vec::new();
    for (v, p) in variants.iter().zip(&mut prepared) {
        let log = p.play(problem, &mut |_, _| {});
        let mut settings = p.settings(problem);
        settings["variant"] = json!(v.name);
        let dir = out.join(slug(&v.name));
        let metrics = write_run(&dir, &problem.model, &log, &problem.world, settings).map_err(CompareError::Write)?;
        runs.push(VariantRun { name: v.name.clone(), metrics, log });
    }
    write_atomically(&out.join("compare.md"), &markdown(&runs)).map_err(CompareError::Write)?;
    let rows: Vec<Map<String, Json>> = runs
        .iter()
        .map(|r| {
            let mut row = Map::new();
            row.insert("variant".into(), json!(r.name));
            table::flatten("", &serde_json::to_value(&r.metrics).expect("metrics serialise"), &mut row);
            row
        })
        .collect();
    write_atomically(&out.join("compare.csv"), &table::csv(&rows)).map_err(CompareError::Write)?;
    for (name, svg) in overlays(&runs, problem.world.settings.safety) {
        write_atomically(&out.join(name), &svg).map_err(CompareError::Write)?;
    }
    Ok(runs)
}

/// A folder name: lower case, runs of other characters as one `-`.
fn slug(name: &str) -> String {
    let mut s = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            s.push(c.to_ascii_lowercase());
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    s.trim_matches('-').to_string()
}

/// The comparison as a Markdown table, a row per variant.
pub fn markdown(runs: &[VariantRun]) -> String {
    let frames: Vec<String> = runs.first().map(|r| r.log.frames.clone()).unwrap_or_default();
    let mut md = String::from("| variant |");
    for f in &frames {
        write!(md, " {f} max / rms pos (m) | {f} max / rms rot (rad) | {f} min manip |").ok();
    }
    md.push_str(" violations pos / vel / acc | peak / rms torque | min clearance (m) | degraded / failed | step median / p99 (µs) |\n|---|");
    md.push_str(&"---|".repeat(3 * frames.len() + 5));
    md.push('\n');
    for r in runs {
        let m = &r.metrics;
        write!(md, "| {} |", r.name).ok();
        for f in &frames {
            let g = |k: &str| m.frames.get(f).and_then(|x| x[k].as_f64()).unwrap_or(f64::NAN);
            write!(
                md,
                " {:.1e} / {:.1e} | {:.1e} / {:.1e} | {:.3} |",
                g("max_position_error"),
                g("rms_position_error"),
                g("max_orientation_error"),
                g("rms_orientation_error"),
                g("min_manipulability")
            )
            .ok();
        }
        let v = &m.violations;
        let clearance = m.min_clearance.map_or("none".into(), |d| format!("{d:.3}"));
        writeln!(
            md,
            " {} / {} / {} | {:.3} / {:.3} | {clearance} | {} / {} | {:.0} / {:.0} |",
            v.position.count,
            v.velocity.count,
            v.acceleration.count,
            m.torque.peak,
            m.torque.rms,
            m.steps.degraded,
            m.steps.failed,
            m.step_time_us.median,
            m.step_time_us.p99
        )
        .ok();
    }
    md
}

/// The main curves of every variant overlaid: the worst tracking error, the
/// smallest manipulability, the torque norm and the closest clearance.
fn overlays(runs: &[VariantRun], safety: f64) -> Vec<(&'static str, String)> {
    let curves = |value: &dyn Fn(&super::StepRecord) -> f64| -> Vec<Series> {
        runs.iter()
            .map(|r| {
                (r.name.clone(), r.log.steps.iter().map(|s| (s.t, value(s))).filter(|p| p.1.is_finite()).collect())
            })
            .collect()
    };
    let worst = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let least = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    vec![
        ("compare-tracking.svg", chart("Worst position error", "m", &curves(&|s| worst(&s.position_error)), &[])),
        (
            "compare-manipulability.svg",
            chart("Smallest manipulability", "w", &curves(&|s| least(&s.manipulability)), &[]),
        ),
        (
            "compare-torque.svg",
            chart("Torque norm", "N·m", &curves(&|s| s.torque.iter().map(|t| t * t).sum::<f64>().sqrt()), &[]),
        ),
        ("compare-clearance.svg", chart("Closest clearance", "m", &curves(&|s| s.min_clearance), &[safety])),
    ]
}
