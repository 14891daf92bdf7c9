//! The robot model: an immutable tree of 1-DoF joints and the frames attached
//! to it, built once through [`ModelBuilder`] and shared by every algorithm.
//!
//! Every joint is a twist in the space frame at the zero configuration, so
//! forward kinematics is the product of exponentials along the path from the
//! base.
//!
//! A joint is either a *variable*, one coordinate of q, or a *mimic follower*
//! whose angle is θ = multiplier · q_leader + offset (URDF `<mimic>`): it has
//! no coordinate of its own, as in pinocchio's `mimic=True` models. The nq
//! variables come first (a variable's [`JointId`] index is its coordinate
//! in q), the followers after them; [`Model::tree_order`] visits every
//! joint parent before child. Without followers the joints are stored
//! parent before child (`parent[i] < i`) and the tree order is 0..nq.

mod builder;
pub mod reroot;
pub mod synthetic;

#[cfg(feature = "problem")]
pub(crate) use builder::check_inertia;
pub use builder::{FloatingBase, FrameDef, JointDef, MimicDef, ModelBuilder, ModelError, Screw};
pub use reroot::{reroot, reroot_with_base, Rerooted};

use nalgebra::{Matrix3, Vector3};

use crate::math::{Se3, Twist};

/// Index of a joint in the model: for a variable (below [`Model::nq`]) its
/// coordinate in q; the mimic followers come after the variables. A type of
/// its own so that a frame's index cannot be passed for a joint's:
///
/// ```compile_fail
/// fn lock(_joint: trident::JointId) {}
/// lock(trident::FrameId::new(0));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct JointId(usize);

impl JointId {
    /// The joint at `index` in [`Model::tree_joints`].
    pub const fn new(index: usize) -> Self {
        Self(index)
    }

    /// The joint's index in [`Model::tree_joints`]: for a variable, its
    /// coordinate in q and its column in a Jacobian.
    pub const fn index(self) -> usize {
        self.0
    }
}

/// Index of a frame in the model, in [`Model::frames`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct FrameId(usize);

impl FrameId {
    /// The frame at `index` in [`Model::frames`].
    pub const fn new(index: usize) -> Self {
        Self(index)
    }

    /// The frame's index in [`Model::frames`].
    pub const fn index(self) -> usize {
        self.0
    }
}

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

    /// The unit twist (v, ω) of a joint of this kind along the unit `axis`:
    /// a rotation about the line through `point`, or a translation (which
    /// has no line, so `point` is not used).
    pub fn unit_twist(self, axis: &Vector3<f64>, point: &Vector3<f64>) -> Twist {
        match self {
            JointKind::Revolute => {
                let v = -axis.cross(point);
                Twist::new(v.x, v.y, v.z, axis.x, axis.y, axis.z)
            }
            JointKind::Prismatic => Twist::new(axis.x, axis.y, axis.z, 0.0, 0.0, 0.0),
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

    /// The symmetric rotational inertia of its six entries [ixx, iyy, izz,
    /// ixy, ixz, iyz], in the order problem files and MJCF's `fullinertia`
    /// write them.
    pub fn tensor(i: [f64; 6]) -> Matrix3<f64> {
        Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2])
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
    /// The drive's inertia reflected to the joint, on the mass matrix's
    /// diagonal ([`JointDef::armature`](crate::JointDef::armature)).
    pub armature: f64,
}

/// How a joint's angle follows q: θ = multiplier · q_variable + offset.
/// A variable follows itself (multiplier 1, offset 0); a mimic follower its
/// leader, through a chain of mimics composed into one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coordinate {
    /// The variable the joint moves with; its index is its coordinate in q.
    pub variable: JointId,
    /// dθ/dq_variable.
    pub multiplier: f64,
    /// θ at q_variable = 0 (rad or m).
    pub offset: f64,
}

impl Coordinate {
    /// A variable's own coordinate.
    pub fn own(variable: JointId) -> Self {
        Self { variable, multiplier: 1.0, offset: 0.0 }
    }

    /// The joint's angle (rad) or length (m) at `q`.
    pub fn angle(&self, q: &[f64]) -> f64 {
        self.multiplier * q[self.variable.index()] + self.offset
    }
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
    /// The variables (0..nq), then the mimic followers.
    pub(crate) joints: Vec<Joint>,
    /// Number of variables: the length of q.
    pub(crate) nv: usize,
    /// Per joint: how its angle follows q.
    pub(crate) coordinates: Vec<Coordinate>,
    /// Every joint, parent before child.
    pub(crate) order: Vec<JointId>,
    pub(crate) frames: Vec<Frame>,
    /// Per frame: the variables that move it, ascending.
    pub(crate) supports: Vec<Vec<JointId>>,
    /// Per frame: the joints from the base to the frame, base first.
    pub(crate) paths: Vec<Vec<JointId>>,
    /// Gravity acceleration in the space frame (m/s²); zero in orbit.
    pub(crate) gravity: Vector3<f64>,
    /// Joints 0..6 are a floating base's coordinates ([`FloatingBase`]).
    pub(crate) floating: bool,
}

impl Model {
    /// A model of validated parts: `joints` the variables (`nv` of them), then
    /// the followers, with each joint's coordinate; joints and frames refer
    /// to joints by index in `joints`.
    pub(crate) fn assemble(
        name: String,
        joints: Vec<Joint>,
        nv: usize,
        coordinates: Vec<Coordinate>,
        frames: Vec<Frame>,
        gravity: Vector3<f64>,
        floating: bool,
    ) -> Self {
        // Parents before children. Without followers the stored order is;
        // with them, depth first from the base joints, children in index order.
        let n = joints.len();
        let order: Vec<JointId> = if nv == n {
            (0..n).map(JointId).collect()
        } else {
            let mut order = Vec::with_capacity(n);
            let mut stack: Vec<JointId> = (0..n).rev().filter(|&j| joints[j].parent.is_none()).map(JointId).collect();
            while let Some(j) = stack.pop() {
                order.push(j);
                stack.extend((0..n).rev().filter(|&c| joints[c].parent == Some(j)).map(JointId));
            }
            order
        };
        let paths: Vec<Vec<JointId>> = frames
            .iter()
            .map(|f| {
                let mut path = Vec::new();
                let mut j = f.joint;
                while let Some(i) = j {
                    path.push(i);
                    j = joints[i.0].parent;
                }
                path.reverse();
                path
            })
            .collect();
        let supports = paths
            .iter()
            .map(|path| {
                let mut vars: Vec<JointId> = path.iter().map(|&j| coordinates[j.0].variable).collect();
                vars.sort_unstable();
                vars.dedup();
                vars
            })
            .collect();
        Self { name, joints, nv, coordinates, order, frames, supports, paths, gravity, floating }
    }
}

impl Model {
    /// The model's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of variables, the length of q: the joints less the mimic
    /// followers.
    pub fn nq(&self) -> usize {
        self.nv
    }

    /// The variables, indexed by [`JointId`] = coordinate in q. Without
    /// mimic followers, every joint, parent before child.
    pub fn joints(&self) -> &[Joint] {
        &self.joints[..self.nv]
    }

    /// The joint `id`, a variable or a follower; panics if out of range.
    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }

    /// The variables' ids, `0..nq()` in order, as [`joints`](Self::joints)
    /// lists them.
    pub fn joint_ids(&self) -> impl ExactSizeIterator<Item = JointId> + DoubleEndedIterator + Clone {
        (0..self.nv).map(JointId)
    }

    /// Every joint's id, the variables then the followers, as
    /// [`tree_joints`](Self::tree_joints) lists them.
    pub fn tree_joint_ids(&self) -> impl ExactSizeIterator<Item = JointId> + DoubleEndedIterator + Clone {
        (0..self.joints.len()).map(JointId)
    }

    /// Every joint of the tree: the variables, then the mimic followers.
    pub fn tree_joints(&self) -> &[Joint] {
        &self.joints
    }

    /// The mimic followers: joints `nq()..`, which have no coordinate of
    /// their own.
    pub fn followers(&self) -> &[Joint] {
        &self.joints[self.nv..]
    }

    /// How joint `id`'s angle follows q; panics if out of range.
    pub fn coordinate(&self, id: JointId) -> &Coordinate {
        &self.coordinates[id.0]
    }

    /// Every joint of the tree, parent before child.
    pub fn tree_order(&self) -> &[JointId] {
        &self.order
    }

    /// All frames, in the order given to the builder, indexed by [`FrameId`].
    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// The frame `id`; panics if out of range.
    pub fn frame(&self, id: FrameId) -> &Frame {
        &self.frames[id.0]
    }

    /// The frames' ids, in order, as [`frames`](Self::frames) lists them.
    pub fn frame_ids(&self) -> impl ExactSizeIterator<Item = FrameId> + DoubleEndedIterator + Clone {
        (0..self.frames.len()).map(FrameId)
    }

    /// Gravity acceleration in the space frame (m/s²); zero in orbit.
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// The floating base's coordinates in q, 0..6 (x, y, z, yaw, pitch,
    /// roll: see [`FloatingBase`]), which are also its joints' indices;
    /// `None` for a fixed base. Coordinates rather than [`JointId`]s, as a
    /// range of them could not be iterated.
    pub fn floating_base(&self) -> Option<std::ops::Range<usize>> {
        self.floating.then_some(0..6)
    }

    /// The variables that move `frame`, in ascending order: the only columns
    /// of its Jacobian that can be non-zero. Without followers, the joints
    /// on the path from the base to the frame.
    pub fn supports(&self, frame: FrameId) -> &[JointId] {
        &self.supports[frame.0]
    }

    /// Every joint (variables and followers) on the path from the base to
    /// `frame`, base first. A variable's Jacobian column is the sum of
    /// multiplier × twist over the joints of the path that follow it.
    pub fn path(&self, frame: FrameId) -> &[JointId] {
        &self.paths[frame.0]
    }

    /// The variable called `name`, if any (a follower has no coordinate:
    /// see [`tree_joint_id`](Self::tree_joint_id)).
    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joints().iter().position(|j| j.name == name).map(JointId)
    }

    /// The joint called `name`, variable or follower, if any.
    pub fn tree_joint_id(&self, name: &str) -> Option<JointId> {
        self.joints.iter().position(|j| j.name == name).map(JointId)
    }

    /// The frame called `name`, if any.
    pub fn frame_id(&self, name: &str) -> Option<FrameId> {
        self.frames.iter().position(|f| f.name == name).map(FrameId)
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
            // Without followers parents come first: nothing below can match.
            if i < ancestor && self.nv == self.joints.len() {
                return false;
            }
            j = self.joints[i.0].parent;
        }
        false
    }

    /// The middle of joint `j`'s range (0 for an unbounded side).
    pub fn mid_range(&self, j: JointId) -> f64 {
        let l = &self.joints[j.0].limits;
        if l.lower.is_finite() && l.upper.is_finite() {
            0.5 * (l.lower + l.upper)
        } else {
            0.0
        }
    }
}
