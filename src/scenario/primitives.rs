//! Primitive motions, segments and the chained trajectory of one frame.

use nalgebra::Vector3;
use thiserror::Error;

use super::TimeScaling;
use crate::math::{Se3, Twist};

/// What a segment does, relative to where it starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    /// Stay put.
    Hold,
    /// Translate by `by` (m, space frame), orientation fixed.
    Line {
        /// Displacement in the space frame (m).
        by: Vector3<f64>,
    },
    /// Turn by `angle` (rad) about the axis through `point` along `axis`
    /// (unit), the frame riding along, as a door handle about its hinge.
    Arc {
        /// A point on the axis, in the space frame (m).
        point: Vector3<f64>,
        /// Axis direction in the space frame (normalised when used).
        axis: Vector3<f64>,
        /// Rotation angle (rad), right-handed about `axis`.
        angle: f64,
    },
    /// Turn by `angle` about the axis through `point` along `axis` while
    /// advancing `distance` (m) along it, as when drawing out a bolt.
    Screw {
        /// A point on the axis, in the space frame (m).
        point: Vector3<f64>,
        /// Axis direction in the space frame (normalised when used).
        axis: Vector3<f64>,
        /// Rotation angle (rad), right-handed about `axis`.
        angle: f64,
        /// Advance along `axis` (m).
        distance: f64,
    },
    /// Move to the pose `to` along the constant screw between the poses.
    To {
        /// The pose to reach, in the space frame.
        to: Se3,
    },
}

impl Motion {
    /// The screw ξ swept by the whole segment from `start`.
    pub fn screw(&self, start: &Se3) -> Twist {
        let rotation = |point: Vector3<f64>, axis: Vector3<f64>, angle: f64, distance: f64| {
            let w = axis.normalize();
            let v = -w.cross(&point) * angle + w * distance;
            let w = w * angle;
            Twist::new(v.x, v.y, v.z, w.x, w.y, w.z)
        };
        match *self {
            Motion::Hold => Twist::zeros(),
            Motion::Line { by } => Twist::new(by.x, by.y, by.z, 0.0, 0.0, 0.0),
            Motion::Arc { point, axis, angle } => rotation(point, axis, angle, 0.0),
            Motion::Screw { point, axis, angle, distance } => rotation(point, axis, angle, distance),
            Motion::To { to } => (to * start.inverse()).log(),
        }
    }
}

/// One timed segment of a frame's trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Time the segment starts (s), from the trajectory's time 0.
    pub start_time: f64,
    /// Duration (s), finite and positive.
    pub duration: f64,
    /// Pose at the start, in the space frame.
    pub start: Se3,
    /// The spatial screw ξ = (v, ω) swept over the whole segment:
    /// g(t) = exp(ξ̂ s(t)) g_start (m, rad).
    pub screw: Twist,
    /// The time scaling s(t).
    pub scaling: TimeScaling,
}

impl Segment {
    /// Time the segment ends (s).
    pub fn end_time(&self) -> f64 {
        self.start_time + self.duration
    }

    /// Pose, spatial twist and twist rate at time `t` (clamped to the segment).
    pub fn at(&self, t: f64) -> (Se3, Twist, Twist) {
        let (s, ds, dds) = self.scaling.at(t - self.start_time, self.duration);
        (Se3::exp(&(self.screw * s)) * self.start, self.screw * ds, self.screw * dds)
    }

    /// Pose at the end, exp(ξ̂) g_start.
    pub fn end(&self) -> Se3 {
        Se3::exp(&self.screw) * self.start
    }
}

/// The segments of one frame, back to back from time 0; before the first and
/// after the last the frame holds still.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    start: Se3,
    segments: Vec<Segment>,
}

/// Why a segment cannot be appended.
#[derive(Clone, Copy, Debug, PartialEq, Error)]
pub enum SegmentError {
    /// The duration (s) is not finite and positive.
    #[error("a segment's duration must be finite and positive, got {0}")]
    Duration(f64),
    /// The motion's screw from the start pose is not finite (a NaN or
    /// infinite value, or a zero axis).
    #[error("the motion has a non-finite value")]
    NotFinite,
}

impl Trajectory {
    /// An empty trajectory holding `start`.
    pub fn new(start: Se3) -> Self {
        Self { start, segments: Vec::new() }
    }

    /// Appends `motion` over `duration` (s, > 0, finite), starting where the
    /// trajectory ends.
    pub fn then(mut self, motion: Motion, duration: f64, scaling: TimeScaling) -> Result<Self, SegmentError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(SegmentError::Duration(duration));
        }
        let start = self.end_pose();
        let screw = motion.screw(&start);
        if !screw.iter().all(|x| x.is_finite()) {
            return Err(SegmentError::NotFinite);
        }
        let start_time = self.duration();
        self.segments.push(Segment { start_time, duration, start, screw, scaling });
        Ok(self)
    }

    /// The segments, in time order.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Time at which the last segment ends.
    pub fn duration(&self) -> f64 {
        self.segments.last().map_or(0.0, Segment::end_time)
    }

    /// Pose after the last segment (the start pose if there is none).
    pub fn end_pose(&self) -> Se3 {
        self.segments.last().map_or(self.start, Segment::end)
    }

    /// Pose, spatial twist and twist rate at time `t`.
    pub fn at(&self, t: f64) -> (Se3, Twist, Twist) {
        let hold = |g: Se3| (g, Twist::zeros(), Twist::zeros());
        if t <= 0.0 || self.segments.is_empty() {
            return hold(self.start);
        }
        // Segments are few; a linear search keeps this allocation-free.
        match self.segments.iter().find(|s| t < s.end_time()) {
            Some(s) => s.at(t),
            None => hold(self.end_pose()),
        }
    }
}
