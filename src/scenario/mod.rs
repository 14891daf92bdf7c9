//! Scenario targets: timed poses and twists per frame, chained from
//! primitive motions with continuous time scaling.
//!
//! Every primitive is a constant screw ξ (spatial, (v, ω)) swept with a
//! scaling s(t) from 0 to 1: g(t) = exp(ξ̂ s(t)) g_start, so the spatial twist
//! is V(t) = ξ ṡ(t) and its rate ξ s̈(t). A straight line is a pure
//! translation, an arc a rotation about an axis line, a screw motion both at
//! once, a move to a pose the screw log(g_end g_start⁻¹). Segments chain: each
//! starts where the previous one ended, so poses are continuous, and with
//! quintic scaling so are twists and twist rates.

mod phases;
mod primitives;
mod scaling;

pub use phases::Switch;
pub use primitives::{Motion, Segment, SegmentError, Trajectory};
pub use scaling::TimeScaling;

use crate::math::Se3;
use crate::model::{FrameId, JointId};

/// A joint's actuator failing at time `at` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// The joint whose actuator fails.
    pub joint: JointId,
    /// Time of the failure (s).
    pub at: f64,
    /// Locked or limp.
    pub mode: FaultMode,
}

/// What a failed actuator does to its joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FaultMode {
    /// It brakes and holds the joint still.
    Lock,
    /// It goes limp: no torque but viscous `damping` acts on the joint.
    Free {
        /// Viscous damping on the joint (N·m·s/rad or N·s/m).
        damping: f64,
    },
}

/// A scenario ready to run: the period and each frame's trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Control period (s).
    pub dt: f64,
    /// Per frame tracked from the start: its trajectory, time 0 at the start.
    pub trajectories: Vec<(FrameId, Trajectory)>,
    /// Actuator faults, in time order.
    pub faults: Vec<Fault>,
    /// Frames held rigidly by others.
    pub grasps: Vec<Grasp>,
    /// Base switches, in time order (empty: the base never changes).
    pub switches: Vec<Switch>,
}

/// A frame carried rigidly by another: its pose in the carrier's frame stays
/// `relative` (from their start poses).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grasp {
    /// The frame carried.
    pub frame: FrameId,
    /// The frame that carries it.
    pub carrier: FrameId,
    /// Pose of `frame` in `carrier`'s frame, g_carrier⁻¹ g_frame at the start.
    pub relative: Se3,
}

impl Scenario {
    /// The time at which the last trajectory ends.
    pub fn duration(&self) -> f64 {
        let phases = self.switches.iter().map(Switch::end_time);
        self.trajectories.iter().map(|(_, t)| t.duration()).chain(phases).fold(0.0, f64::max)
    }
}
