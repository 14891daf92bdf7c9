//! The robot model: an immutable tree of 1-DoF joints and the frames attached
//! to it, built once through [`ModelBuilder`] and shared by every algorithm.
//!
//! Joints are stored parent before child (`parent[i] < i`), so one forward
//! loop visits the whole tree. Every joint is a twist in the space frame at
//! the zero configuration, so forward kinematics is the product of
//! exponentials along the path from the base.

mod builder;
pub mod reroot;
pub mod synthetic;

pub use builder::{FrameDef, JointDef, ModelBuilder, ModelError, Screw};
pub use reroot::{reroot, reroot_with_base, Rerooted};

use nalgebra::{Matrix3, Vector3};

use crate::math::{Se3, Twist};

/// Index of a joint in the model, equal to its coordinate in q.
pub type JointId = usize;
/// Index of a frame in the model.
pub type FrameId = usize;

/// The kind of a 1-DoF joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum JointKind {
    /// Rotation about the axis; the coordinate is an angle (rad).
    Revolute,
    /// Translation along the axis; the coordinate is a length (m).
    Prismatic,
}

impl JointKind {
    /// `"revolute"` or `"prismatic"`, as written in problem files.
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// Position limits (rad or m), velocity limit (rad/s or m/s) and an optional
/// acceleration limit (rad/s² or m/s²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Lower position limit (rad or m); may be −∞.
    pub lower: f64,
    /// Upper position limit (rad or m); may be +∞.
    pub upper: f64,
    /// Velocity limit, a bound on |q̇| (rad/s or m/s); finite and positive.
    pub velocity: f64,
    /// Acceleration limit, a bound on |q̈| (rad/s² or m/s²); `None` for none.
    pub acceleration: Option<f64>,
}

/// Inertia of the link a joint moves, in the space frame at the zero
/// configuration: mass (kg), centre of mass (m) and the rotational inertia
/// about the centre of mass (kg·m²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass (kg), non-negative.
    pub mass: f64,
    /// Centre of mass in the space frame at the zero configuration (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, axes of the space frame (kg·m²).
    pub rotational: Matrix3<f64>,
}

impl Inertia {
    /// A massless link.
    pub fn zero() -> Self {
        Self { mass: 0.0, com: Vector3::zeros(), rotational: Matrix3::zeros() }
    }
}

/// A validated joint of a [`Model`].
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Joint name, unique in the model.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// The joint this one is mounted on; `None` for the base.
    pub parent: Option<JointId>,
    /// Unit twist (v, ω) in the space frame at the zero configuration.
    pub twist: Twist,
    /// Position, velocity and acceleration limits.
    pub limits: Limits,
    /// Inertia of the link the joint moves.
    pub inertia: Inertia,
}

/// A validated frame of a [`Model`], rigidly attached to one link.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Frame name, unique in the model.
    pub name: String,
    /// The joint whose link carries the frame; `None` for a frame on the base.
    pub joint: Option<JointId>,
    /// Pose of the frame in the space frame at the zero configuration, g(0).
    pub pose0: Se3,
}

/// An immutable robot model. Make one with [`ModelBuilder`], from a problem
/// file with `load_problem` or from a URDF with `load_urdf` (feature
/// `problem`).
#[derive(Clone, Debug)]
pub struct Model {
    pub(crate) name: String,
    pub(crate) joints: Vec<Joint>,
    pub(crate) frames: Vec<Frame>,
    /// Per frame: the joints from the base to the frame, ascending.
    pub(crate) supports: Vec<Vec<JointId>>,
    /// Gravity acceleration in the space frame (m/s²); zero in orbit.
    pub(crate) gravity: Vector3<f64>,
}

/// Per frame: the joints from the base to the frame, ascending (parents come
/// before children, so walking up and reversing sorts them).
pub(crate) fn supports_of(joints: &[Joint], frames: &[Frame]) -> Vec<Vec<JointId>> {
    frames
        .iter()
        .map(|f| {
            let mut path = Vec::new();
            let mut j = f.joint;
            while let Some(i) = j {
                path.push(i);
                j = joints[i].parent;
            }
            path.reverse();
            path
        })
        .collect()
}

impl Model {
    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of joints, the length of q.
    pub fn nq(&self) -> usize {
        self.joints.len()
    }

    /// All joints, parent before child, indexed by [`JointId`].
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The joint `id`; panics if out of range.
    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id]
    }

    /// All frames, in the order given to the builder, indexed by [`FrameId`].
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// The frame `id`; panics if out of range.
    pub fn frame(&self, id: FrameId) -> &Frame {
        &self.frames[id]
    }

    /// Gravity acceleration in the space frame (m/s²); zero in orbit.
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// The joints on the path from the base to `frame`, in ascending order:
    /// the only columns of its Jacobian that can be non-zero.
    pub fn supports(&self, frame: FrameId) -> &[JointId] {
        &self.supports[frame]
    }

    /// The joint called `name`, if any.
    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The frame called `name`, if any.
    pub fn frame_id(&self, name: &str) -> Option<FrameId> {
        self.frames.iter().position(|f| f.name == name)
    }

    /// Looks a frame up by name, with an error that lists the valid names.
    pub fn find_frame(&self, name: &str) -> Result<FrameId, ModelError> {
        self.frame_id(name)
            .ok_or_else(|| ModelError::UnknownFrame { name: name.to_string(), known: self.frame_names().join(", ") })
    }

    /// The frame names, in [`FrameId`] order.
    pub fn frame_names(&self) -> Vec<&str> {
        self.frames.iter().map(|f| f.name.as_str()).collect()
    }

    /// Is `ancestor` on the path from the base to `joint` (or equal to it)?
    pub fn is_ancestor(&self, ancestor: JointId, joint: JointId) -> bool {
        let mut j = Some(joint);
        while let Some(i) = j {
            if i == ancestor {
                return true;
            }
            if i < ancestor {
                return false;
            }
            j = self.joints[i].parent;
        }
        false
    }

    /// The middle of each joint's range (0 for an unbounded side).
    pub fn mid_range(&self, j: JointId) -> f64 {
        let l = &self.joints[j].limits;
        if l.lower.is_finite() && l.upper.is_finite() {
            0.5 * (l.lower + l.upper)
        } else {
            0.0
        }
    }
}
