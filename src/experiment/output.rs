//! Writing a run: `trajectory.csv`, SVG plots and `summary.json`, each
//! atomically (a temporary file renamed into place), so an interrupted run
//! never leaves a half-written file behind, and a failed write (a full disk)
//! leaves no temporary file either.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

use super::{Metrics, RunLog};
use crate::geometry::World;
use crate::math::so3;
use crate::model::Model;

/// An I/O error that names the file or folder it happened to.
pub(crate) fn naming(path: &Path) -> impl Fn(io::Error) -> io::Error + Copy + '_ {
    move |e| io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

/// A temporary name beside `path`, `.NAME.PID.NANOS.tmp`: unique to this
/// process and moment, and hidden. A sweep removes what a killed run left
/// under such names.
pub(crate) fn temporary_beside(path: &Path) -> PathBuf {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
    let name = path.file_name().map_or("out".into(), |n| n.to_string_lossy());
    path.with_file_name(format!(".{name}.{}.{nanos}.tmp", std::process::id()))
}

/// Writes `content` to `path` atomically (see [`write_atomically_with`]).
pub(crate) fn write_atomically(path: &Path, content: &str) -> io::Result<()> {
    write_atomically_with(path, |w| w.write_all(content.as_bytes()))
}

/// Writes `path` by way of a temporary file beside it, which `fill` writes
/// through a buffer, and which is synced to disk and renamed into place, so
/// `path` is whole or absent even after a crash. The temporary name is unique
/// to this process and moment, so shards on several machines sharing a folder
/// never write the same one, and it is created new: a link planted under that
/// name is not followed. On any error the temporary file is removed, and the
/// error names `path`.
pub(crate) fn write_atomically_with(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let tmp = temporary_beside(path);
    let named = naming(path);
    let file = OpenOptions::new().write(true).create_new(true).open(&tmp).map_err(named)?;
    let written = (|| {
        let mut buffer = BufWriter::with_capacity(1 << 16, file);
        fill(&mut buffer)?;
        let file: File = buffer.into_inner().map_err(io::IntoInnerError::into_error)?;
        file.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    written.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        named(e)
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
    std::fs::create_dir_all(dir).map_err(naming(dir))?;
    write_atomically_with(&dir.join("trajectory.csv"), |csv| trajectory_csv(csv, model, log))?;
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

/// `trajectory.csv`: a row per step, written as it goes.
fn trajectory_csv(csv: &mut dyn Write, model: &Model, log: &RunLog) -> io::Result<()> {
    write!(csv, "t")?;
    for j in model.joints() {
        write!(csv, ",q_{}", j.name)?;
    }
    for j in model.joints() {
        write!(csv, ",qd_{}", j.name)?;
    }
    // Where the model's base is (a base switch moves it), so that q says where
    // every link is: position and rotation vector.
    write!(csv, ",base_x,base_y,base_z,base_rx,base_ry,base_rz")?;
    // Each frame's target pose likewise (empty while it is not tracked), so
    // that the snapshots can be redrawn from the file.
    for f in &log.frames {
        write!(csv, ",target_x_{f},target_y_{f},target_z_{f},target_rx_{f},target_ry_{f},target_rz_{f}")?;
    }
    for f in &log.frames {
        write!(csv, ",position_error_{f},orientation_error_{f}")?;
    }
    for j in model.joints() {
        write!(csv, ",tau_{}", j.name)?;
    }
    for f in &log.frames {
        write!(csv, ",manipulability_{f}")?;
    }
    for g in &log.grasps {
        let g = g.replace(' ', "_");
        write!(csv, ",grasp_position_error_{g},grasp_orientation_error_{g}")?;
    }
    writeln!(csv, ",min_clearance,status,detail,step_us")?;
    for s in &log.steps {
        write!(csv, "{}", s.t)?;
        for x in s.q.iter().chain(&s.qd) {
            write!(csv, ",{x}")?;
        }
        for x in s.base.translation.iter().chain(&so3::log(&s.base.rotation)) {
            write!(csv, ",{x}")?;
        }
        for target in &s.target {
            match target {
                Some(g) => {
                    for x in g.translation.iter().chain(&so3::log(&g.rotation)) {
                        write!(csv, ",{x}")?;
                    }
                }
                None => write!(csv, ",,,,,,")?,
            }
        }
        for (p, o) in s.position_error.iter().zip(&s.orientation_error) {
            write!(csv, ",{p},{o}")?;
        }
        for x in s.torque.iter().chain(&s.manipulability) {
            write!(csv, ",{x}")?;
        }
        for (p, o) in s.grasp_position_error.iter().zip(&s.grasp_orientation_error) {
            write!(csv, ",{p},{o}")?;
        }
        let clearance = if s.min_clearance.is_finite() { s.min_clearance.to_string() } else { String::new() };
        // The detail says why a step was degraded or failed; it may hold commas.
        let detail = if s.status.is_solved() { String::new() } else { format!("\"{}\"", s.status) };
        writeln!(csv, ",{clearance},{},{detail},{:.1}", s.status.as_str(), s.step_us)?;
    }
    Ok(())
}

/// The machine the run was on: cores and CPU model where the OS says.
fn machine() -> serde_json::Value {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let cpu = std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
        s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
    });
    serde_json::json!({"os": std::env::consts::OS, "arch": std::env::consts::ARCH, "cores": cores, "cpu": cpu})
}
