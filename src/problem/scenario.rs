//! The `[scenario]` table of a problem file: the control period and, per
//! frame, a chain of segments starting at the frame's `[start]` pose.
//!
//! ```toml
//! [scenario]
//! dt = 0.01                       # control period, s
//!
//! [[scenario.frame]]
//! frame = "E2"
//! segments = [
//!   { motion = "hold", duration = 1.0 },
//!   { motion = "line", by = [0.0, 0.05, 0.0], duration = 2.0 },
//!   { motion = "arc", point = [0.3, 0.76, 1.66], axis = [0, 0, 1], angle = 1.5708, duration = 8.0 },
//!   { motion = "screw", point = [..], axis = [..], angle = 6.0, distance = 0.05, duration = 3.0 },
//!   { motion = "to", pose = [[..4 rows..]], duration = 2.0, scaling = "trapezoidal" },
//! ]
//!
//! [[scenario.frame]]              # E3 holds what E2 holds: E2's segments,
//! frame = "E3"                    # keeping their start poses' relative pose
//! carried_by = "E2"
//!
//! [[scenario.fault]]              # QP only: j9 brakes and holds from 8 s on
//! joint = "j9"
//! at = 8.0
//!
//! [[scenario.fault]]              # j4 goes limp at 10 s: it swings freely,
//! joint = "j4"                    # with viscous damping (default 0)
//! at = 10.0
//! mode = "free"
//! damping = 0.5
//!
//! [[scenario.switch]]             # walking: at 5 s E2 has gripped a handhold
//! at = 5.0
//! base = "E2"                     # E2's link becomes the base
//! [[scenario.switch.frame]]       # the frames tracked from then on, each from
//! frame = "E1"                    # its pose at the switch (no start pose)
//! segments = [ { motion = "line", by = [0, 0, 0.1], duration = 2.0 } ]
//! ```
//! A frame tracked before a switch and not listed in it is no longer tracked.

use nalgebra::Vector3;
use serde::Deserialize;

use super::{pose_from_rows, FieldError};
use crate::math::Se3;
use crate::model::{FrameId, Model};
use crate::scenario::{Fault, FaultMode, Grasp, Motion, Scenario, Switch, TimeScaling, Trajectory};

/// A problem file's `[scenario]` table, as written; [`build`](Self::build)
/// checks it against the model and makes the [`Scenario`] a run plays.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// The control period, s: the time between two resolver steps.
    pub dt: f64,
    /// The `[[scenario.frame]]` tables: the frames tracked from the start,
    /// each with where it is written in the file (for errors).
    #[serde(default)]
    pub frame: Vec<toml::Spanned<FrameTrajectorySpec>>,
    /// Actuator faults: `{ joint = "j9", at = 8.0 }` locks j9 from 8 s on;
    /// with `mode = "free"` it swings freely instead.
    #[serde(default)]
    pub fault: Vec<toml::Spanned<FaultSpec>>,
    /// Base switches, in time order: `{ at = 5.0, base = "E2", frame = [..] }`.
    #[serde(default)]
    pub switch: Vec<toml::Spanned<SwitchSpec>>,
}

/// A `[[scenario.switch]]` table: a base switch while walking ([`Switch`]).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwitchSpec {
    /// Time of the switch, s; later than the switch before it, and than 0.
    pub at: f64,
    /// The frame whose link becomes the base (it has just gripped a handhold).
    pub base: String,
    /// The `[[scenario.switch.frame]]` tables: the frames tracked from `at`
    /// on, each along its segments from its pose at the switch.
    #[serde(default)]
    pub frame: Vec<FrameTrajectorySpec>,
}

/// A `[[scenario.fault]]` table: a joint's actuator failing during the run
/// ([`Fault`]). Only the QP resolver can play it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// The failing joint's name.
    pub joint: String,
    /// Time of the failure, s, ≥ 0.
    pub at: f64,
    /// What the joint does from `at` on. Default: it locks.
    #[serde(default)]
    pub mode: FaultModeSpec,
    /// Viscous damping of a free joint, N·m·s/rad (N·s/m if prismatic),
    /// finite and ≥ 0; default 0. Refused with `mode = "lock"`.
    pub damping: Option<f64>,
}

/// A fault's `mode` ([`FaultMode`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FaultModeSpec {
    /// `"lock"`: the joint brakes and holds still (the default).
    #[default]
    Lock,
    /// `"free"`: the joint goes limp and swings with the dynamics, under its
    /// viscous `damping` alone.
    Free,
}

/// A `[[scenario.frame]]` (or `[[scenario.switch.frame]]`) table: one frame's
/// target trajectory, its segments played one after the other.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameTrajectorySpec {
    /// The tracked frame's name.
    pub frame: String,
    /// The segments, in time order, the first from the frame's `start.pose`
    /// (after a switch: from its pose at the switch).
    #[serde(default)]
    pub segments: Vec<SegmentSpec>,
    /// Instead of segments: the frame holds what `carried_by`'s frame holds,
    /// rigidly, keeping the relative pose of their start poses (a grasp).
    pub carried_by: Option<String>,
}

/// One segment of a frame's trajectory, `{ motion = "..", duration = .., .. }`:
/// a [`Motion`] from where the segment before it ended. Each motion needs its
/// own keys (see [`MotionKind`]) and refuses the others'.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// What the frame does.
    pub motion: MotionKind,
    /// How long it takes, s, finite and positive.
    pub duration: f64,
    /// How the progress runs from 0 to 1 over `duration`. Default quintic.
    #[serde(default)]
    pub scaling: TimeScaling,
    /// `line`: the displacement, m, in the space frame.
    pub by: Option<[f64; 3]>,
    /// `arc`, `screw`: a point on the axis, m, in the space frame.
    pub point: Option<[f64; 3]>,
    /// `arc`, `screw`: the axis direction in the space frame, finite and
    /// non-zero (normalised when used).
    pub axis: Option<[f64; 3]>,
    /// `arc`, `screw`: the angle turned, rad, right-handed about `axis`.
    pub angle: Option<f64>,
    /// `screw`: the advance along `axis`, m.
    pub distance: Option<f64>,
    /// `to`: the pose to reach, in the space frame, as the 4 rows of its
    /// homogeneous matrix.
    pub pose: Option<[[f64; 4]; 4]>,
}

/// A segment's `motion`, the primitive of [`Motion`] it makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotionKind {
    /// `"hold"`: stay put.
    Hold,
    /// `"line"`: translate by `by`, orientation fixed.
    Line,
    /// `"arc"`: turn by `angle` about the axis through `point` along `axis`,
    /// as a door handle about its hinge.
    Arc,
    /// `"screw"`: an arc while advancing `distance` along the axis, as when
    /// drawing out a bolt.
    Screw,
    /// `"to"`: move to `pose` along the constant screw between the poses.
    To,
}

impl MotionKind {
    /// The motion as a problem file spells it (`"line"`, `"arc"`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            MotionKind::Hold => "hold",
            MotionKind::Line => "line",
            MotionKind::Arc => "arc",
            MotionKind::Screw => "screw",
            MotionKind::To => "to",
        }
    }
}

impl ScenarioSpec {
    /// Builds the trajectories, each from its frame's start pose in `starts`,
    /// with the grasps, the faults in time order and the switches. The error
    /// names the field at fault (`scenario.frame[1].segments[2].axis`) and the
    /// table it is in: a non-positive `dt` or duration, an unknown frame or
    /// joint, a frame without a start pose or with two trajectories, a motion
    /// missing a key, a switch out of time order.
    pub fn build(&self, model: &Model, starts: &[(FrameId, Se3)]) -> Result<Scenario, FieldError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(FieldError::new("scenario.dt", format!("must be finite and positive, got {}", self.dt), None));
        }
        let mut trajectories: Vec<(FrameId, Trajectory)> = Vec::new();
        let mut grasps = Vec::new();
        for (k, entry) in self.frame.iter().enumerate() {
            let (span, entry) = (Some(entry.span()), entry.get_ref());
            let err =
                |field: String, msg: String| FieldError::new(format!("scenario.frame[{k}].{field}"), msg, span.clone());
            let frame = model.find_frame(&entry.frame).map_err(|e| err("frame".into(), e.to_string()))?;
            if trajectories.iter().any(|(f, _)| *f == frame) {
                return Err(err("frame".into(), format!("frame `{}` has two trajectories", entry.frame)));
            }
            let start = starts.iter().find(|(f, _)| *f == frame).map(|(_, g)| *g).ok_or_else(|| {
                err(
                    "frame".into(),
                    format!("frame `{}` needs a start pose: add start.pose.{}", entry.frame, entry.frame),
                )
            })?;
            // A carried frame follows its carrier's segments from its own
            // start; the spatial screws are the same, the `to` poses moved by
            // the grasp.
            let (segments_of, grasp) = match &entry.carried_by {
                None if entry.segments.is_empty() => {
                    return Err(err("segments".into(), "give `segments` or `carried_by`".into()));
                }
                None => (entry, None),
                Some(_) if !entry.segments.is_empty() => {
                    return Err(err("carried_by".into(), "give either `segments` or `carried_by`, not both".into()));
                }
                Some(name) => {
                    let by = self.frame.iter().map(|f| f.get_ref()).find(|f| &f.frame == name);
                    let by = by.filter(|f| f.carried_by.is_none()).ok_or_else(|| {
                        err("carried_by".into(), format!("`{name}` is not a frame of this scenario with segments"))
                    })?;
                    let carrier = model.find_frame(name).map_err(|e| err("carried_by".into(), e.to_string()))?;
                    let carrier_start = starts.iter().find(|(f, _)| *f == carrier).map(|(_, g)| *g);
                    let carrier_start = carrier_start
                        .ok_or_else(|| err("carried_by".into(), format!("`{name}` needs a start pose")))?;
                    let relative = carrier_start.inverse() * start;
                    (by, Some(Grasp { frame, carrier, relative }))
                }
            };
            let mut motions = segments(segments_of, &err)?;
            if let Some(g) = grasp {
                for (motion, _, _) in &mut motions {
                    if let Motion::To { to } = motion {
                        *to = *to * g.relative; // where the carried frame is when the carrier is at `to`
                    }
                }
            }
            let traj = chain(Trajectory::new(start), &motions, &err)?;
            trajectories.push((frame, traj));
            grasps.extend(grasp);
        }
        let mut faults = Vec::new();
        for (k, fault) in self.fault.iter().enumerate() {
            let (span, f) = (Some(fault.span()), fault.get_ref());
            let joint = model.joint_id(&f.joint).ok_or_else(|| {
                let known: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
                let msg = format!("no joint `{}`; joints are {}", f.joint, known.join(", "));
                FieldError::new(format!("scenario.fault[{k}].joint"), msg, span.clone())
            })?;
            if !(f.at.is_finite() && f.at >= 0.0) {
                let msg = format!("must be a finite time ≥ 0 s, got {}", f.at);
                return Err(FieldError::new(format!("scenario.fault[{k}].at"), msg, span));
            }
            let mode = match (f.mode, f.damping) {
                (FaultModeSpec::Lock, None) => FaultMode::Lock,
                (FaultModeSpec::Lock, Some(_)) => {
                    let msg = "damping is for a joint that swings freely: add mode = \"free\"".to_string();
                    return Err(FieldError::new(format!("scenario.fault[{k}].damping"), msg, span));
                }
                (FaultModeSpec::Free, damping) => {
                    let damping = damping.unwrap_or(0.0);
                    if !(damping.is_finite() && damping >= 0.0) {
                        let msg = format!("must be finite and ≥ 0, got {damping}");
                        return Err(FieldError::new(format!("scenario.fault[{k}].damping"), msg, span));
                    }
                    FaultMode::Free { damping }
                }
            };
            faults.push(Fault { joint, at: f.at, mode });
        }
        faults.sort_by(|a, b| a.at.total_cmp(&b.at));
        let mut switches: Vec<Switch> = Vec::new();
        for (k, switch) in self.switch.iter().enumerate() {
            let (span, sw) = (Some(switch.span()), switch.get_ref());
            let err = |field: String, msg: String| {
                FieldError::new(format!("scenario.switch[{k}].{field}"), msg, span.clone())
            };
            let after = switches.last().map_or(0.0, |s| s.at);
            if !(sw.at.is_finite() && sw.at > after) {
                return Err(err("at".into(), format!("must be a finite time after {after} s, got {}", sw.at)));
            }
            let base = model.find_frame(&sw.base).map_err(|e| err("base".into(), e.to_string()))?;
            let mut frames = Vec::new();
            for (i, entry) in sw.frame.iter().enumerate() {
                let err = |field: String, msg: String| err(format!("frame[{i}].{field}"), msg);
                let frame = model.find_frame(&entry.frame).map_err(|e| err("frame".into(), e.to_string()))?;
                if frame == base {
                    return Err(err("frame".into(), format!("`{}` is the base from this switch on", entry.frame)));
                }
                if frames.iter().any(|(f, _)| *f == frame) {
                    return Err(err("frame".into(), format!("frame `{}` has two trajectories", entry.frame)));
                }
                // After a switch a frame moves along segments of its own; a
                // carried frame's grasp is not re-made there.
                if entry.carried_by.is_some() {
                    let msg = "a frame tracked after a switch takes `segments`, not `carried_by`".to_string();
                    return Err(err("carried_by".into(), msg));
                }
                if entry.segments.is_empty() {
                    return Err(err("segments".into(), "give the frame's `segments` from the switch on".into()));
                }
                let segs = segments(entry, &err)?;
                // The start pose is only known at the switch; any pose checks the segments.
                chain(Trajectory::new(Se3::identity()), &segs, &err)?;
                frames.push((frame, segs));
            }
            switches.push(Switch { at: sw.at, base, frames });
        }
        Ok(Scenario { dt: self.dt, trajectories, faults, grasps, switches })
    }
}

/// `traj` followed by `segments`, an error naming the segment at fault.
fn chain(
    traj: Trajectory,
    segments: &[(Motion, f64, TimeScaling)],
    err: &dyn Fn(String, String) -> FieldError,
) -> Result<Trajectory, FieldError> {
    segments.iter().enumerate().try_fold(traj, |traj, (i, &(motion, d, s))| {
        traj.then(motion, d, s).map_err(|m| err(format!("segments[{i}].duration"), m.to_string()))
    })
}

/// The motions of a frame's segments, checked.
fn segments(
    entry: &FrameTrajectorySpec,
    err: &dyn Fn(String, String) -> FieldError,
) -> Result<Vec<(Motion, f64, TimeScaling)>, FieldError> {
    let mut out = Vec::with_capacity(entry.segments.len());
    for (i, seg) in entry.segments.iter().enumerate() {
        let field = |name: &str| format!("segments[{i}].{name}");
        // Each value finite where it is read: a NaN would only surface as
        // the segment's motion, with no key to blame.
        let need3 = |v: Option<[f64; 3]>, name: &str| match v {
            None => Err(err(field(name), format!("motion `{}` needs `{name}`", seg.motion.as_str()))),
            Some(v) if !v.iter().all(|x| x.is_finite()) => Err(err(field(name), format!("must be finite, got {v:?}"))),
            Some(v) => Ok(Vector3::from(v)),
        };
        let need = |v: Option<f64>, name: &str| match v {
            None => Err(err(field(name), format!("motion `{}` needs `{name}`", seg.motion.as_str()))),
            Some(v) if !v.is_finite() => Err(err(field(name), format!("must be finite, got {v}"))),
            Some(v) => Ok(v),
        };
        // A key of another motion would be ignored in silence: a typo's
        // `by` on an arc, say, or a screw's `distance` on an arc.
        let given = [
            ("by", seg.by.is_some()),
            ("point", seg.point.is_some()),
            ("axis", seg.axis.is_some()),
            ("angle", seg.angle.is_some()),
            ("distance", seg.distance.is_some()),
            ("pose", seg.pose.is_some()),
        ];
        let takes: &[&str] = match seg.motion {
            MotionKind::Hold => &[],
            MotionKind::Line => &["by"],
            MotionKind::Arc => &["point", "axis", "angle"],
            MotionKind::Screw => &["point", "axis", "angle", "distance"],
            MotionKind::To => &["pose"],
        };
        if let Some((name, _)) = given.iter().find(|(name, given)| *given && !takes.contains(name)) {
            let takes = if takes.is_empty() { "no other key".to_string() } else { takes.join(", ") };
            let motion = seg.motion.as_str();
            let msg = format!("motion `{motion}` does not take `{name}` (it takes {takes}, with duration and scaling)");
            return Err(err(field(name), msg));
        }
        let motion = match seg.motion {
            MotionKind::Hold => Motion::Hold,
            MotionKind::Line => Motion::Line { by: need3(seg.by, "by")? },
            MotionKind::Arc => Motion::Arc {
                point: need3(seg.point, "point")?,
                axis: need3(seg.axis, "axis")?,
                angle: need(seg.angle, "angle")?,
            },
            MotionKind::Screw => Motion::Screw {
                point: need3(seg.point, "point")?,
                axis: need3(seg.axis, "axis")?,
                angle: need(seg.angle, "angle")?,
                distance: need(seg.distance, "distance")?,
            },
            MotionKind::To => {
                let rows = seg.pose.ok_or_else(|| err(field("pose"), "motion `to` needs `pose`".into()))?;
                Motion::To { to: pose_from_rows(&rows).map_err(|m| err(field("pose"), m))? }
            }
        };
        if let Motion::Arc { axis, .. } | Motion::Screw { axis, .. } = motion {
            if !(axis.iter().all(|x| x.is_finite()) && axis.norm() > 1e-12) {
                return Err(err(field("axis"), "the axis must be finite and non-zero".into()));
            }
        }
        if !(seg.duration.is_finite() && seg.duration > 0.0) {
            let msg = format!("a segment's duration must be finite and positive, got {}", seg.duration);
            return Err(err(field("duration"), msg));
        }
        out.push((motion, seg.duration, seg.scaling));
    }
    Ok(out)
}
