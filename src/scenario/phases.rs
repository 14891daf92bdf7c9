//! Base switches: the phases of a walking scenario.

use super::{Motion, SegmentError, TimeScaling, Trajectory};
use crate::math::Se3;
use crate::model::FrameId;

/// One segment as written: the motion, its duration (s) and its scaling.
pub type SegmentSpec = (Motion, f64, TimeScaling);

/// At time `at` (s) the link of frame `base` becomes the base (it has just
/// gripped a handhold) and the old base link is let go; from then on the
/// frames in `frames` are tracked, each along its segments from its pose at
/// the switch.
#[derive(Clone, Debug, PartialEq)]
pub struct Switch {
    /// Time of the switch (s).
    pub at: f64,
    /// The frame whose link becomes the base.
    pub base: FrameId,
    /// Per tracked frame: its segments (motion, duration in s, scaling).
    pub frames: Vec<(FrameId, Vec<SegmentSpec>)>,
}

impl Switch {
    /// The trajectories of the phase, from the poses `pose_of(frame)` at the
    /// switch; their time 0 is `at`.
    /// Fails only if a motion is not finite from that pose.
    pub fn trajectories(&self, pose_of: impl Fn(FrameId) -> Se3) -> Result<Vec<(FrameId, Trajectory)>, SegmentError> {
        self.frames
            .iter()
            .map(|(frame, segments)| {
                let traj = segments
                    .iter()
                    .try_fold(Trajectory::new(pose_of(*frame)), |traj, &(motion, d, s)| traj.then(motion, d, s))?;
                Ok((*frame, traj))
            })
            .collect()
    }

    /// When the phase's last trajectory ends.
    pub fn end_time(&self) -> f64 {
        self.at + self.frames.iter().map(|(_, s)| s.iter().map(|(_, d, _)| d).sum::<f64>()).fold(0.0, f64::max)
    }
}
