//! Forward kinematics by the product of exponentials.

use crate::math::{Se3, Twist};
use crate::model::{FrameId, JointId, Model};

/// Per-configuration workspace, sized once from the model.
#[derive(Clone, Debug)]
pub struct KinData {
    /// Per joint: Π exp(ξ̂_k θ_k) over the path from the base through the
    /// joint itself.
    pub(crate) joint_prefix: Vec<Se3>,
    /// Per joint: its current spatial twist Ad(prefix of its parent) ξ_j, the
    /// joint's column in the spatial Jacobian of every frame it supports.
    pub(crate) joint_twist: Vec<Twist>,
    /// Per frame: g(θ) = prefix of its joint · g(0).
    pub(crate) frame_pose: Vec<Se3>,
}

impl KinData {
    /// A workspace sized for `model`, holding the zero configuration.
    pub fn new(model: &Model) -> Self {
        Self {
            joint_prefix: vec![Se3::identity(); model.tree_joints().len()],
            joint_twist: model.tree_joints().iter().map(|j| j.twist).collect(),
            frame_pose: model.frames().iter().map(|f| f.pose0).collect(),
        }
    }

    /// Pose of a frame in the space frame, from the last [`forward_kinematics`].
    pub fn frame_pose(&self, frame: FrameId) -> &Se3 {
        &self.frame_pose[frame.index()]
    }

    /// The current spatial twist of joint `j`: its spatial Jacobian column,
    /// or, for a mimic follower, its part of its variable's column (times
    /// the multiplier).
    pub fn joint_twist(&self, j: JointId) -> &Twist {
        &self.joint_twist[j.index()]
    }

    /// Π exp(ξ̂_k θ_k) from the base through joint `j`.
    pub fn joint_prefix(&self, j: JointId) -> &Se3 {
        &self.joint_prefix[j.index()]
    }

    /// Π exp(ξ̂_k θ_k) from the base through the parent of the frame's link:
    /// the motion that carries the frame, g(θ) g(0)⁻¹.
    pub fn frame_prefix(&self, model: &Model, frame: FrameId) -> Se3 {
        model.frame(frame).joint.map_or_else(Se3::identity, |j| self.joint_prefix[j.index()])
    }
}

/// Computes every joint's prefix product and spatial twist and every frame's
/// pose at configuration `q`; a mimic follower at the angle its coordinate
/// gives.
///
/// # Panics
/// If `q.len() != model.nq()` (a programmer error). Any finite `q` is valid;
/// limits are not checked here.
#[track_caller]
pub fn forward_kinematics(model: &Model, data: &mut KinData, q: &[f64]) {
    assert_eq!(q.len(), model.nq(), "q has {} entries, the model {} joints", q.len(), model.nq());
    let joints = model.tree_joints();
    for &id in model.tree_order() {
        let j = id.index();
        let joint = &joints[j];
        let e = Se3::exp_joint(&joint.twist, model.coordinate(id).angle(q));
        match joint.parent {
            None => {
                data.joint_twist[j] = joint.twist;
                data.joint_prefix[j] = e;
            }
            Some(p) => {
                // Parent before child: data for p is already current.
                let parent = data.joint_prefix[p.index()];
                data.joint_twist[j] = parent.act_twist(&joint.twist);
                data.joint_prefix[j] = parent * e;
            }
        }
    }
    for (f, frame) in model.frames().iter().enumerate() {
        data.frame_pose[f] = match frame.joint {
            None => frame.pose0,
            Some(j) => data.joint_prefix[j.index()] * frame.pose0,
        };
    }
}
