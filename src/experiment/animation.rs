//! `animation.html`: one self-contained page that plays a run in 3-D — the
//! links, each end effector's target and path, the obstacles, a time slider
//! and the metrics at the current time.
//!
//! The geometry is computed here (world-frame link shapes per frame: the
//! model's forward kinematics moved to the step's base pose, which a base
//! switch moves; target poses from the log) and embedded as one JSON blob;
//! the page (`animation.html` next to this file) only projects and draws it
//! on a 2-D canvas, so it needs neither WebGL nor anything fetched at view
//! time.
//!
//! The blob (`<script type="application/json" id="run">`), lengths in m, angles in rad:
//! - `robot`, `resolver`, `dt` (control period), `steps` (steps in the run),
//!   `safety` (the clearance d_s);
//! - `t`: the time of each frame;
//! - `links`: per drawn piece of a link (its shapes, and the rods that join
//!   each joint to the joints and frames its link carries, so the robot is in
//!   one piece) `name`, `joint` (the joint that moves it) and `parent` (that
//!   joint's parent, `null` at the root), `kind` (`capsule`, `sphere`: two
//!   points with `radius`; `box`: eight corners, corner i at the signs of bits
//!   0–2 of i), `group` (the index of the one end effector the link serves,
//!   −1 for the shared trunk) and `frames`: per frame, the points flattened;
//! - `obstacles`: `name`, `kind` and `points` as for links, and `radius`;
//! - `effectors`: per frame of the log (each tracked at some time) `name`,
//!   per frame `target` (position and the rotation's columns, 12 numbers;
//!   `null` while the frame is not tracked, as a walk's base), `actual`
//!   (position),
//!   `position_error`, `orientation_error`, `manipulability`;
//! - `min_clearance` and `status` per frame, the status being the worst of
//!   the steps since the previous frame, so decimation hides no failure.
//!
//! Non-finite numbers are written as `null`; the page skips what they touch.

use nalgebra::Vector3;
use serde_json::{json, Value};

use super::skeleton::sole_effector;
use super::RunLog;
use crate::geometry::{Shape, World};
use crate::kinematics::{forward_kinematics, KinData};
use crate::model::{FrameId, Model};

/// At most this many frames per second of run time and this many frames in
/// all (plus the last step), so the page stays small; the page interpolates
/// between frames.
const MAX_RATE: f64 = 25.0;
const MAX_FRAMES: usize = 1000;

/// The page, with `__RUN_DATA__` where the JSON goes.
const TEMPLATE: &str = include_str!("animation.html");

/// `animation.html` for the run `log` of `model` among `world`'s bodies.
pub fn animation(model: &Model, log: &RunLog, world: &World) -> String {
    let status = Statuses {
        severity: &|k| severity(log.steps[k].status.as_str()).expect("a status's own kind"),
        words: &|k| log.steps[k].status.to_string(),
    };
    page(model, log, world, &status)
}

/// What the page shows of the steps' statuses, by step index: how bad each
/// is ([`severity`]) and, for the worst of a frame's steps only, its words.
pub(super) struct Statuses<'a> {
    pub severity: &'a dyn Fn(usize) -> u8,
    pub words: &'a dyn Fn(usize) -> String,
}

/// The page of the run `log`, the steps' statuses told by `status` (a run
/// redrawn from its CSV has their words, not the statuses themselves).
pub(super) fn page(model: &Model, log: &RunLog, world: &World, status: &Statuses) -> String {
    let json = serde_json::to_string(&data(model, log, world, status)).expect("JSON serialises");
    // Inside <script>, only `</` could end the element early; `<\/` is the same JSON string.
    TEMPLATE.replacen("__RUN_DATA__", &json.replace("</", "<\\/"), 1)
}

/// The indices of the steps (`n` of them, `dt` apart) drawn as frames: evenly
/// spaced, and the last.
fn frame_steps(n: usize, dt: f64) -> Vec<usize> {
    if n == 0 {
        return Vec::new();
    }
    // The 1e-9 keeps a rounding error (1/(25 dt) = 17.000000000000004 for dt = 1/425 s) from adding a step.
    let by_rate = if dt.is_finite() && dt > 0.0 { (1.0 / (MAX_RATE * dt) - 1e-9).ceil() } else { 1.0 };
    let stride = (by_rate.max(1.0) as usize).max((n - 1).div_ceil(MAX_FRAMES)).max(1);
    let mut out: Vec<usize> = (0..n).step_by(stride).collect();
    if out.last() != Some(&(n - 1)) {
        out.push(n - 1);
    }
    out
}

/// `x` to `digits` decimals; `None` (JSON null) when not finite. A value
/// that rounds to zero is 0, not −0: the sign of 1e-17 is rounding's.
fn round(x: f64, digits: i32) -> Option<f64> {
    let scale = 10f64.powi(digits);
    x.is_finite().then(|| (x * scale).round() / scale + 0.0)
}

/// `x` to three significant digits, for errors spanning many decades.
fn significant(x: f64) -> Option<f64> {
    x.is_finite().then(|| format!("{x:.2e}").parse().expect("a formatted float parses"))
}

/// Positions to the millimetre, flattened.
fn points(ps: &[Vector3<f64>]) -> Vec<Option<f64>> {
    ps.iter().flat_map(|p| p.iter().map(|&x| round(x, 3))).collect()
}

/// A shape's kind, its points (see the module comment) and its radius.
fn shape_points(shape: &Shape) -> (&'static str, Vec<Vector3<f64>>, f64) {
    match *shape {
        Shape::Capsule { a, b, radius } => ("capsule", vec![a, b], radius),
        Shape::Sphere { center, radius } => ("sphere", vec![center, center], radius),
        Shape::Box { pose, half_extents: h } => {
            let corner = |i: usize| {
                let s = |bit: usize| if i >> bit & 1 == 1 { 1.0 } else { -1.0 };
                pose.transform_point(&Vector3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z))
            };
            ("box", (0..8).map(corner).collect(), 0.0)
        }
    }
}

/// How bad a status of kind `kind` ([`Status::as_str`](crate::resolve::Status::as_str)) is, to keep the
/// worst of several steps; `None` for a word that is no kind.
pub(super) fn severity(kind: &str) -> Option<u8> {
    ["solved", "degraded", "failed"].iter().position(|k| *k == kind).map(|i| i as u8)
}

fn data(model: &Model, log: &RunLog, world: &World, statuses: &Statuses) -> Value {
    let frames = frame_steps(log.steps.len(), log.dt);
    let links = super::skeleton::pieces(model, world);
    let effector_ids: Vec<FrameId> =
        log.frames.iter().map(|name| model.frame_id(name).expect("the log's frames are the model's")).collect();
    let mut kin = KinData::new(model);
    let mut link_frames = vec![Vec::with_capacity(frames.len()); links.len()];
    let mut targets = vec![Vec::with_capacity(frames.len()); effector_ids.len()];
    let mut actual = vec![Vec::with_capacity(frames.len()); effector_ids.len()];
    let (mut status, mut clearance) = (Vec::new(), Vec::new());
    let mut previous = None;
    for &k in &frames {
        let step = &log.steps[k];
        forward_kinematics(model, &mut kin, &step.q);
        for (piece, out) in links.iter().zip(&mut link_frames) {
            out.push(points(&shape_points(&piece.shape.transformed(&(step.base * *kin.joint_prefix(piece.joint)))).1));
        }
        for (e, &frame) in effector_ids.iter().enumerate() {
            targets[e].push(step.target.get(e).copied().flatten().map(|g| {
                let r = g.rotation;
                points(&[g.translation, r.column(0).into_owned(), r.column(1).into_owned(), r.column(2).into_owned()])
            }));
            actual[e].push(points(&[(step.base * *kin.frame_pose(frame)).translation]));
        }
        let since = previous.map_or(k, |p: usize| p + 1);
        let worst = (since..=k).max_by_key(|&i| (statuses.severity)(i)).expect("k ≥ since");
        status.push((statuses.words)(worst));
        clearance.push(round(step.min_clearance, 4));
        previous = Some(k);
    }
    let per_effector = |e: usize, field: fn(&super::StepRecord) -> &Vec<f64>| -> Vec<Option<f64>> {
        frames.iter().map(|&k| field(&log.steps[k]).get(e).copied().and_then(significant)).collect()
    };
    let effectors: Vec<Value> = effector_ids
        .iter()
        .enumerate()
        .map(|(e, &frame)| {
            json!({
                "name": model.frame(frame).name,
                "target": targets[e],
                "actual": actual[e],
                "position_error": per_effector(e, |s| &s.position_error),
                "orientation_error": per_effector(e, |s| &s.orientation_error),
                "manipulability": per_effector(e, |s| &s.manipulability),
            })
        })
        .collect();
    // A link belongs to the one end effector it moves; a link that moves
    // several (or none) is the trunk.
    let group = |joint| sole_effector(model, &effector_ids, joint).map_or(-1, |e| e as i64);
    let links: Vec<Value> = links
        .iter()
        .zip(link_frames)
        .map(|(piece, frames)| {
            let (kind, _, radius) = shape_points(&piece.shape);
            let joint = model.joint(piece.joint);
            json!({"name": piece.name, "joint": joint.name, "parent": joint.parent.map(|p| &model.joint(p).name),
                   "kind": kind, "radius": round(radius, 4), "group": group(piece.joint), "frames": frames})
        })
        .collect();
    let obstacles: Vec<Value> = world
        .bodies
        .iter()
        .filter(|b| b.joint.is_none())
        .map(|b| {
            let (kind, ps, radius) = shape_points(&b.shape);
            json!({"name": b.name, "kind": kind, "radius": round(radius, 4), "points": points(&ps)})
        })
        .collect();
    json!({
        "robot": model.name(),
        "resolver": log.resolver,
        "dt": round(log.dt, 9),
        "steps": log.steps.len(),
        "safety": round(world.settings.safety, 4),
        "t": frames.iter().map(|&k| round(log.steps[k].t, 6)).collect::<Vec<_>>(),
        "links": links,
        "obstacles": obstacles,
        "effectors": effectors,
        "min_clearance": clearance,
        "status": status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_at_most_25_hz_and_1000_and_end_at_the_last_step() {
        // 100 Hz for 20 s: every fourth step, the last included.
        let f = frame_steps(2001, 0.01);
        assert_eq!((f.len(), f[1], *f.last().unwrap()), (501, 4, 2000));
        assert_eq!(frame_steps(19, 1.0 / 425.0), vec![0, 17, 18]);
        // 1 kHz for 100 s: the frame count bounds it.
        let f = frame_steps(100_001, 0.001);
        assert!(f.len() <= MAX_FRAMES + 1 && *f.last().unwrap() == 100_000, "{}", f.len());
        // Slower than 25 Hz, and a last step off the stride.
        assert_eq!(frame_steps(4, 0.1), vec![0, 1, 2, 3]);
        assert_eq!(frame_steps(6, 0.01), vec![0, 4, 5]);
        assert!(frame_steps(0, 0.01).is_empty());
        assert_eq!(frame_steps(3, f64::NAN), vec![0, 1, 2]);
    }

    #[test]
    fn non_finite_numbers_become_null_and_others_are_rounded() {
        assert_eq!((round(f64::NAN, 3), round(f64::INFINITY, 3), round(1.23456, 3)), (None, None, Some(1.235)));
        assert!(round(-1e-17, 3).unwrap().is_sign_positive() && round(-0.0, 3).unwrap().is_sign_positive());
        assert_eq!(round(-0.0006, 3), Some(-0.001));
        assert_eq!((significant(1.23456e-5), significant(f64::NEG_INFINITY)), (Some(1.23e-5), None));
    }
}
