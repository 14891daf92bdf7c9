//! Writing a run: `trajectory.csv`, SVG plots and `summary.json`, each
//! atomically (a temporary file renamed into place), so an interrupted run
//! never leaves a half-written file behind.

use std::fmt::Write as _;
use std::io;
use std::path::Path;

use super::{Metrics, RunLog};
use crate::math::so3;
use crate::model::Model;
use crate::resolve::qp::World;

/// Writes `content` to `path` by way of a temporary file beside it and a
/// rename. The temporary name is unique to this process and moment, so
/// shards on several machines sharing a folder never write the same one.
pub(crate) fn write_atomically(path: &Path, content: &str) -> io::Result<()> {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let name = path.file_name().map_or("out".into(), |n| n.to_string_lossy());
    let tmp = path.with_file_name(format!(".{name}.{}.{nanos}.tmp", std::process::id()));
    std::fs::write(&tmp, content)?;
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// Writes the run `log` among `world`'s bodies into `dir` (created
/// if needed): the trajectory, the plots, the snapshots, the animation and
/// the summary, last, so a folder with `summary.json` is complete. Returns
/// the metrics.
pub fn write_run(
    dir: &Path,
    model: &Model,
    log: &RunLog,
    world: &World,
    settings: serde_json::Value,
) -> io::Result<Metrics> {
    std::fs::create_dir_all(dir)?;
    let mut csv = String::from("t");
    for j in model.joints() {
        write!(csv, ",q_{}", j.name).ok();
    }
    for j in model.joints() {
        write!(csv, ",qd_{}", j.name).ok();
    }
    // Where the model's base is (a base switch moves it), so that q says where
    // every link is: position and rotation vector.
    csv.push_str(",base_x,base_y,base_z,base_rx,base_ry,base_rz");
    for f in &log.frames {
        write!(csv, ",position_error_{f},orientation_error_{f}").ok();
    }
    for j in model.joints() {
        write!(csv, ",tau_{}", j.name).ok();
    }
    for f in &log.frames {
        write!(csv, ",manipulability_{f}").ok();
    }
    for g in &log.grasps {
        let g = g.replace(' ', "_");
        write!(csv, ",grasp_position_error_{g},grasp_orientation_error_{g}").ok();
    }
    csv.push_str(",min_clearance,status,detail,step_us\n");
    for s in &log.steps {
        write!(csv, "{}", s.t).ok();
        for x in s.q.iter().chain(&s.qd) {
            write!(csv, ",{x}").ok();
        }
        for x in s.base.translation.iter().chain(&so3::log(&s.base.rotation)) {
            write!(csv, ",{x}").ok();
        }
        for (p, o) in s.position_error.iter().zip(&s.orientation_error) {
            write!(csv, ",{p},{o}").ok();
        }
        for x in s.torque.iter().chain(&s.manipulability) {
            write!(csv, ",{x}").ok();
        }
        for (p, o) in s.grasp_position_error.iter().zip(&s.grasp_orientation_error) {
            write!(csv, ",{p},{o}").ok();
        }
        let clearance = if s.min_clearance.is_finite() { s.min_clearance.to_string() } else { String::new() };
        // The detail says why a step was degraded or failed; it may hold commas.
        let detail = if s.status.is_solved() { String::new() } else { format!("\"{}\"", s.status) };
        writeln!(csv, ",{clearance},{},{detail},{:.1}", s.status.as_str(), s.step_us).ok();
    }
    write_atomically(&dir.join("trajectory.csv"), &csv)?;
    for (name, svg) in super::plots::plots(model, log, world.settings.safety) {
        write_atomically(&dir.join(name), &svg)?;
    }
    write_atomically(&dir.join("snapshots.svg"), &super::snapshots(model, log, world))?;
    write_atomically(&dir.join("animation.html"), &super::animation(model, log, world))?;
    let metrics = Metrics::of(model, log);
    let summary = serde_json::json!({
        "metrics": metrics,
        "settings": settings,
        "resolver": log.resolver,
        "stopped": log.stopped,
        "version": env!("CARGO_PKG_VERSION"),
        "machine": machine(),
    });
    write_atomically(&dir.join("summary.json"), &serde_json::to_string_pretty(&summary).expect("JSON serialises"))?;
    Ok(metrics)
}

/// The machine the run was on: cores and CPU model where the OS says.
fn machine() -> serde_json::Value {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let cpu = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
    });
    serde_json::json!({"os": std::env::consts::OS, "arch": std::env::consts::ARCH, "cores": cores, "cpu": cpu})
}
