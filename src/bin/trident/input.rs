//! What the command line gives: the problem file, numbers, poses and
//! targets.

use std::path::Path;
use trident::problem::pose_from_rows;

use trident::{load_problem_with, FrameId, InputLimits, Model, Problem, Se3, Target, Twist};

use crate::output::Bad;

/// A problem file, or a URDF in the order `--joint-order` gives.
pub fn load(path: &Path, joint_order: Option<String>, limits: &InputLimits) -> Result<Problem, Bad> {
    let Some(order) = joint_order else { return Ok(load_problem_with(path, limits)?) };
    if !path.extension().is_some_and(|e| e.eq_ignore_ascii_case("urdf")) {
        return Err(Bad("--joint-order applies to a .urdf file; a problem file gives `joint_order` in [robot]".into()));
    }
    let joint_order = Some(order.split(',').map(|s| s.trim().to_string()).collect());
    let options = trident::UrdfOptions { joint_order, ..Default::default() };
    Ok(trident::problem::load_urdf_problem_with(path, &options, limits)?)
}

/// The index of `frame`'s target, added at rest if it is new.
pub fn target_entry(targets: &mut Vec<Target>, frame: FrameId) -> usize {
    targets.iter().position(|t| t.frame == frame).unwrap_or_else(|| {
        targets.push(Target { frame, twist: Twist::zeros(), pose: None });
        targets.len() - 1
    })
}

/// `FRAME=numbers` split at the `=`.
pub fn split_frame<'a>(flag: &str, arg: &'a str) -> Result<(&'a str, &'a str), Bad> {
    arg.split_once('=').ok_or_else(|| Bad(format!("{flag} `{arg}`: expected FRAME=numbers")))
}

/// `FRAME=16 numbers`, a pose as a row-major 4 × 4 matrix.
pub fn parse_pose(m: &Model, flag: &str, arg: &str) -> Result<(FrameId, Se3), Bad> {
    let (name, values) = split_frame(flag, arg)?;
    let frame = m.find_frame(name)?;
    let v = parse_numbers(&format!("{flag} {name}"), values, Some(16))?;
    let rows = [0, 1, 2, 3].map(|i| [v[4 * i], v[4 * i + 1], v[4 * i + 2], v[4 * i + 3]]);
    let pose = pose_from_rows(&rows).map_err(|e| Bad(format!("{flag} {name}: {e}")))?;
    Ok((frame, pose))
}

/// Comma-separated finite numbers, `count` of them when given.
pub fn parse_numbers(what: &str, s: &str, count: Option<usize>) -> Result<Vec<f64>, Bad> {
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
