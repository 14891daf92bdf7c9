//! `trident plot RUN_DIR`: the figures of a run redrawn from its
//! `trajectory.csv`, without rerunning it.
//!
//! The CSV holds every number the plots, the snapshots and the animation
//! draw (its floats are written in Rust's shortest round-trip form, so they
//! read back exactly and the figures come out as the run wrote them), and
//! each step's status in words, which is what the animation shows of it. A
//! CSV written before it held the targets leaves the snapshots and the
//! animation as they are.

use std::io;
use std::path::{Path, PathBuf};

use nalgebra::Vector3;

use super::output::{naming, write_atomically};
use super::{RunLog, StepRecord};
use crate::geometry::World;
use crate::math::{so3, Se3};
use crate::model::Model;
use crate::problem::resolver::ResolverKind;
use crate::resolve::Status;

fn bad(path: &Path, message: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidData, format!("{}: {message}", path.display()))
}

/// A run as its `trajectory.csv` records it.
pub struct Recorded {
    /// The steps' times, q, q̇, base pose, targets, errors, torques,
    /// manipulability, grasp errors and clearance. Not recorded, so left
    /// empty: the resolver's name, the free spans, and the targets of a CSV
    /// written without them; each step's `status` reads as solved, its words
    /// being in `statuses`.
    pub log: RunLog,
    /// Each step's status as the CSV writes it: how bad (0 solved, 1
    /// degraded, 2 failed) and its words (`solved`, or the status in full).
    pub statuses: Vec<(u8, String)>,
}

/// The run in `dir` of `model`, as far as `trajectory.csv` records it.
/// `grasps` are the grasps' names (`E3 in E2`); the CSV writes their
/// spaces as `_`, and a column no name matches keeps the CSV's spelling.
pub fn read_trajectory(dir: &Path, model: &Model, grasps: &[String]) -> io::Result<Recorded> {
    let path = dir.join("trajectory.csv");
    let text = std::fs::read_to_string(&path).map_err(naming(&path))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().ok_or_else(|| bad(&path, "empty".into()))?.split(',').collect();
    let optional = |name: &str| header.iter().position(|h| *h == name);
    let column =
        |name: &str| -> io::Result<usize> { optional(name).ok_or_else(|| bad(&path, format!("no column `{name}`"))) };
    let joints: Vec<usize> =
        model.joints().iter().map(|j| column(&format!("q_{}", j.name))).collect::<io::Result<_>>()?;
    let speeds: Vec<usize> =
        model.joints().iter().map(|j| column(&format!("qd_{}", j.name))).collect::<io::Result<_>>()?;
    let torques: Vec<usize> =
        model.joints().iter().map(|j| column(&format!("tau_{}", j.name))).collect::<io::Result<_>>()?;
    let frames: Vec<String> =
        header.iter().filter_map(|h| h.strip_prefix("position_error_")).map(str::to_string).collect();
    let grasp_columns: Vec<&str> = header.iter().filter_map(|h| h.strip_prefix("grasp_position_error_")).collect();
    let grasp_names: Vec<String> = grasp_columns
        .iter()
        .map(|c| grasps.iter().find(|g| g.replace(' ', "_") == *c).cloned().unwrap_or_else(|| c.to_string()))
        .collect();
    let per_frame =
        |prefix: &str| -> io::Result<Vec<usize>> { frames.iter().map(|f| column(&format!("{prefix}{f}"))).collect() };
    let per_grasp = |prefix: &str| -> io::Result<Vec<usize>> {
        grasp_columns.iter().map(|g| column(&format!("{prefix}{g}"))).collect()
    };
    let (position, orientation, manipulability) =
        (per_frame("position_error_")?, per_frame("orientation_error_")?, per_frame("manipulability_")?);
    let (grasp_position, grasp_orientation) =
        (per_grasp("grasp_position_error_")?, per_grasp("grasp_orientation_error_")?);
    let base: Vec<usize> = ["base_x", "base_y", "base_z", "base_rx", "base_ry", "base_rz"]
        .iter()
        .map(|c| column(c))
        .collect::<io::Result<_>>()?;
    // Each frame's target pose, where the CSV has them (a run of this version).
    let targets: Option<Vec<Vec<usize>>> = frames
        .iter()
        .map(|f| {
            let axes = ["x", "y", "z", "rx", "ry", "rz"];
            axes.iter().map(|a| optional(&format!("target_{a}_{f}"))).collect()
        })
        .collect();
    let (t, clearance) = (column("t")?, column("min_clearance")?);
    // The quoted detail, which may hold commas, comes after every column read here but step_us.
    let numeric = clearance + 1;
    let (mut steps, mut statuses) = (Vec::new(), Vec::new());
    for (k, line) in lines.enumerate() {
        if line.is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.splitn(numeric + 1, ',').collect();
        let number = |c: usize| -> io::Result<f64> {
            let field = fields.get(c).copied().unwrap_or("");
            field
                .parse()
                .map_err(|_| bad(&path, format!("row {}: `{field}` in `{}` is not a number", k + 2, header[c])))
        };
        let numbers = |cs: &[usize]| cs.iter().map(|&c| number(c)).collect::<io::Result<Vec<f64>>>();
        let b = numbers(&base)?;
        let target = match &targets {
            Some(columns) => columns
                .iter()
                .map(|cs| match fields.get(cs[0]).copied() {
                    Some("") | None => Ok(None),
                    Some(_) => numbers(cs).map(|g| Some(pose(&g))),
                })
                .collect::<io::Result<Vec<_>>>()?,
            None => vec![None; frames.len()],
        };
        let min_clearance = match fields.get(clearance).copied() {
            Some("") | None => f64::INFINITY,
            Some(_) => number(clearance)?,
        };
        // The status, the detail (quoted when not empty) and step_us, the last column.
        let rest = fields.get(numeric).copied().unwrap_or("");
        let (kind, rest) = rest.split_once(',').unwrap_or((rest, ""));
        let (detail, step_us) = rest.rsplit_once(',').unwrap_or(("", rest));
        let Some(severity) = super::animation::severity(kind) else {
            return Err(bad(&path, format!("row {}: `{kind}` is not a status", k + 2)));
        };
        let words = detail.strip_prefix('"').and_then(|d| d.strip_suffix('"')).unwrap_or(kind);
        statuses.push((severity, words.to_string()));
        let step_us = step_us.parse().unwrap_or(f64::NAN);
        steps.push(StepRecord {
            t: number(t)?,
            q: numbers(&joints)?,
            qd: numbers(&speeds)?,
            position_error: numbers(&position)?,
            orientation_error: numbers(&orientation)?,
            torque: numbers(&torques)?,
            manipulability: numbers(&manipulability)?,
            grasp_position_error: numbers(&grasp_position)?,
            grasp_orientation_error: numbers(&grasp_orientation)?,
            min_clearance,
            base: pose(&b),
            target,
            status: Status::Solved,
            clarabel: false,
            step_us,
        });
    }
    let dt = if steps.len() > 1 { steps[1].t - steps[0].t } else { f64::NAN };
    let log = RunLog { resolver: "", dt, frames, grasps: grasp_names, stopped: None, free: Vec::new(), steps };
    Ok(Recorded { log, statuses })
}

/// Redraws the figures of the run in `dir` of `model` among `world`'s bodies
/// (the plots of joints, tracking, manipulability, torque and clearance with
/// the world's safety distance, the snapshots and the animation) from its
/// `trajectory.csv`, and returns the files written. The grasps' and the
/// resolver's names come from `summary.json` if it is there. A CSV that
/// records no target (one written before it held them) leaves the snapshots
/// and the animation as they are.
pub fn replot(dir: &Path, model: &Model, world: &World) -> io::Result<Vec<PathBuf>> {
    let summary: serde_json::Value = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|s| serde_json::from_str(&s).ok())
        .unwrap_or_default();
    let grasps: Vec<String> =
        summary["metrics"]["grasps"].as_object().map(|m| m.keys().cloned().collect()).unwrap_or_default();
    let Recorded { mut log, statuses } = read_trajectory(dir, model, &grasps)?;
    let resolver = summary["settings"]["resolver"].as_str();
    log.resolver = [ResolverKind::Unified, ResolverKind::Wrist, ResolverKind::Qp]
        .into_iter()
        .map(ResolverKind::as_str)
        .find(|&name| Some(name) == resolver)
        .unwrap_or("");
    let mut figures = super::plots::plots(model, &log, world.settings.safety);
    if log.steps.iter().flat_map(|s| &s.target).any(Option::is_some) {
        figures.push(("snapshots.svg", super::snapshots(model, &log, world)));
        let status = super::animation::Statuses { severity: &|k| statuses[k].0, words: &|k| statuses[k].1.clone() };
        figures.push(("animation.html", super::animation::page(model, &log, world, &status)));
    }
    let mut written = Vec::new();
    for (name, svg) in figures {
        let path = dir.join(name);
        write_atomically(&path, &svg)?;
        written.push(path);
    }
    Ok(written)
}

/// A pose from its position and rotation vector, as the CSV writes it.
fn pose(g: &[f64]) -> Se3 {
    Se3::new(so3::exp(&Vector3::new(g[3], g[4], g[5])), Vector3::new(g[0], g[1], g[2]))
}
