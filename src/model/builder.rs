//! The validating builder: the only way to make a [`Model`].

use nalgebra::{SymmetricEigen, Vector3};
use thiserror::Error;

use super::{Coordinate, Frame, Inertia, Joint, JointId, JointKind, Limits, Model};
use crate::math::{so3, Se3, Twist};

/// Tolerance on |ω| = 1, |v| = 1 and ω·v = 0 for joint twists.
const UNIT_TOL: f64 = 1e-9;
/// Tolerance on the orthonormality of a frame's rotation.
const ROTATION_TOL: f64 = 1e-9;

/// How a joint's screw axis is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Screw {
    /// The unit twist (v, ω) in the space frame at the zero configuration.
    Twist(Twist),
    /// A direction and, for a revolute joint, a point on the axis; the
    /// direction is normalised (a zero direction is refused).
    Axis {
        /// Direction of the axis in the space frame (any non-zero length).
        axis: Vector3<f64>,
        /// A point on the axis in the space frame (m); unused for a prismatic joint.
        point: Vector3<f64>,
    },
}

/// One joint as given to the builder.
#[derive(Clone, Debug, PartialEq)]
pub struct JointDef {
    /// Joint name, unique in the model.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Name of the parent joint; `None` mounts the joint on the base.
    pub parent: Option<String>,
    /// The joint's screw axis at the zero configuration.
    pub screw: Screw,
    /// Position, velocity and acceleration limits.
    pub limits: Limits,
    /// Inertia of the link the joint moves.
    pub inertia: Inertia,
    /// The joint's own inertia about its axis, reflected through its drive
    /// (a motor's rotor times the gear ratio squared), kg·m² or kg; 0 for
    /// none. It adds to the mass matrix's diagonal (MuJoCo's `armature`).
    pub armature: f64,
}

/// One frame as given to the builder.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameDef {
    /// Frame name, unique in the model.
    pub name: String,
    /// Name of the joint whose link carries the frame; `None` for the base.
    pub joint: Option<String>,
    /// Pose at the zero configuration, in the space frame.
    pub pose0: Se3,
}

/// A mimic coupling as given to the builder: joint `joint` follows `leader`,
/// θ = multiplier · θ_leader + offset (URDF `<mimic>`). The follower loses
/// its coordinate; a follower of a follower follows the first leader through
/// the composed map.
#[derive(Clone, Debug, PartialEq)]
pub struct MimicDef {
    /// The following joint's name.
    pub joint: String,
    /// The name of the joint it follows.
    pub leader: String,
    /// dθ/dθ_leader; 0 holds the follower at `offset`.
    pub multiplier: f64,
    /// θ at θ_leader = 0 (rad or m).
    pub offset: f64,
}

/// A floating base as given to the builder: a 6-D root whose pose is six
/// coordinates, x, y, z along the axes of `frame`, then yaw, pitch and roll
/// about its z, y and x axes through its origin, so that the base moves
/// from where it is at zero by `frame` · ((x, y, z), R_z(yaw) R_y(pitch)
/// R_x(roll)) · `frame`⁻¹ (URDF's rpy; with the base at `frame` at zero,
/// its pose is `frame` · ((x, y, z), R)). They
/// become six joints, `{name}_x`, `{name}_y`, `{name}_z`, `{name}_yaw`,
/// `{name}_pitch` and `{name}_roll`, the model's joints 0..6, the last
/// carrying the base link (`inertia`) and what names it as its parent
/// ([`carrier`](Self::carrier)). With the base pose
/// among the variables, Jacobians, the mass matrix and the bias forces are
/// those of the floating robot in these coordinates; q̇ of the rotations is
/// the rates of the angles, not the angular velocity.
///
/// Like Drake's `RpyFloatingJoint` the chart is singular at a pitch of
/// ±π/2, where yaw and roll turn about one axis: [`FloatingBase::new`]
/// keeps the pitch 0.05 rad short of it.
#[derive(Clone, Debug, PartialEq)]
pub struct FloatingBase {
    /// The prefix of the six joints' names.
    pub name: String,
    /// The frame the coordinates are measured in, in the space frame at the
    /// zero configuration: x, y, z along its axes, the turns about its axes
    /// through its origin (usually the base link's pose at zero).
    pub frame: Se3,
    /// The base link's inertia, in the space frame at the zero configuration.
    pub inertia: Inertia,
    /// Limits of x, y, z (m, m/s), then yaw, pitch, roll (rad, rad/s).
    pub limits: [Limits; 6],
}

impl FloatingBase {
    /// The pitch limit of [`FloatingBase::new`]: 0.05 rad short of the
    /// chart's singularity at π/2.
    pub const PITCH_LIMIT: f64 = std::f64::consts::FRAC_PI_2 - 0.05;

    /// A base at `frame` carrying `inertia`, free but for the speed
    /// limits, `linear` (m/s) on each of x, y, z and `angular` (rad/s) on
    /// each angle's rate, and the pitch within ±[`PITCH_LIMIT`](Self::PITCH_LIMIT).
    pub fn new(name: impl Into<String>, frame: Se3, inertia: Inertia, linear: f64, angular: f64) -> Self {
        let free = |velocity| Limits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, velocity, acceleration: None };
        let pitch = Limits { lower: -Self::PITCH_LIMIT, upper: Self::PITCH_LIMIT, ..free(angular) };
        Self {
            name: name.into(),
            frame,
            inertia,
            limits: [free(linear), free(linear), free(linear), free(angular), pitch, free(angular)],
        }
    }

    /// The suffixes of the six joints' names, in joint order.
    pub const COORDINATES: [&'static str; 6] = ["x", "y", "z", "yaw", "pitch", "roll"];

    /// The name of the last joint, `{name}_roll`, the one that carries the
    /// base link: what joints and frames on the base name as their parent.
    pub fn carrier(&self) -> String {
        format!("{}_{}", self.name, Self::COORDINATES[5])
    }

    /// The six joints as the builder adds them, each on the one before, the
    /// last carrying the base link.
    pub fn joints(&self) -> Vec<JointDef> {
        let r = self.frame.rotation;
        let axes = [r.column(0), r.column(1), r.column(2), r.column(2), r.column(1), r.column(0)];
        let mut defs: Vec<JointDef> = Vec::with_capacity(6);
        for (k, (suffix, axis)) in Self::COORDINATES.iter().zip(axes).enumerate() {
            defs.push(JointDef {
                name: format!("{}_{suffix}", self.name),
                kind: if k < 3 { JointKind::Prismatic } else { JointKind::Revolute },
                parent: defs.last().map(|d| d.name.clone()),
                screw: Screw::Axis { axis: axis.into_owned(), point: self.frame.translation },
                limits: self.limits[k],
                inertia: if k == 5 { self.inertia } else { Inertia::zero() },
                armature: 0.0,
            });
        }
        defs
    }
}

/// Why a model was refused. Each error names the joint or frame and the
/// field at fault; [`ModelError::joint`] or [`ModelError::frame`] gives the
/// name alone, [`ModelError::field`] the field alone.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ModelError {
    /// Two joints have the same name.
    #[error("joint `{joint}`: the name is used twice")]
    DuplicateJoint {
        /// The repeated joint name.
        joint: String,
    },
    /// Two frames have the same name.
    #[error("frame `{frame}`: the name is used twice")]
    DuplicateFrame {
        /// The repeated frame name.
        frame: String,
    },
    /// A joint names a parent that is not a joint of the model.
    #[error("joint `{joint}`: unknown parent `{parent}`; joints are {known}")]
    UnknownParent {
        /// The joint at fault.
        joint: String,
        /// The parent name it gave.
        parent: String,
        /// The model's joint names, comma-separated.
        known: String,
    },
    /// A joint's parent is listed after it; joints must come parent first.
    #[error("joint `{joint}`: its parent `{parent}` comes after it; list a parent before its children")]
    ParentAfterChild {
        /// The joint at fault.
        joint: String,
        /// Its parent, listed later.
        parent: String,
    },
    /// A frame is mounted on a joint that is not in the model.
    #[error("frame `{frame}`: unknown joint `{parent}`; joints are {known}")]
    UnknownFrameJoint {
        /// The frame at fault.
        frame: String,
        /// The joint name it gave.
        parent: String,
        /// The model's joint names, comma-separated.
        known: String,
    },
    /// A frame looked up by name (e.g. [`Model::find_frame`]) does not exist.
    #[error("unknown frame `{name}`; frames are {known}")]
    UnknownFrame {
        /// The name asked for.
        name: String,
        /// The model's frame names, comma-separated.
        known: String,
    },
    /// A screw value is NaN or infinite, or a position limit is NaN
    /// (an infinite limit is allowed: that side is unbounded).
    #[error("joint `{joint}`: {field} has a non-finite value")]
    NonFinite {
        /// The joint at fault.
        joint: String,
        /// `twist`, `axis`, `point`, `lower` or `upper`.
        field: &'static str,
    },
    /// The screw axis has zero length (|axis|, |ω| of a revolute or |v| of a
    /// prismatic twist below 1e-12).
    #[error("joint `{joint}`: zero axis")]
    ZeroAxis {
        /// The joint at fault.
        joint: String,
        /// `axis` or `twist`, as the screw was given.
        field: &'static str,
    },
    /// A given twist is not unit: |ω| ≠ 1 (revolute) or |v| ≠ 1 (prismatic),
    /// beyond 1e-9.
    #[error("joint `{joint}`: {what} must have unit length, |{what}| = {norm}")]
    NonUnit {
        /// The joint at fault.
        joint: String,
        /// `ω` or `v`.
        what: &'static str,
        /// The norm found.
        norm: f64,
    },
    /// A given revolute twist has non-zero pitch: |ω·v| > 1e-9.
    #[error("joint `{joint}`: a revolute twist needs v = −ω × q (zero pitch), but ω·v = {pitch}")]
    Pitch {
        /// The joint at fault.
        joint: String,
        /// ω·v (m).
        pitch: f64,
    },
    /// A given prismatic twist has a non-zero ω.
    #[error("joint `{joint}`: a prismatic twist has ω = 0, but |ω| = {norm}")]
    PrismaticRotates {
        /// The joint at fault.
        joint: String,
        /// |ω| found.
        norm: f64,
    },
    /// The lower position limit exceeds the upper.
    #[error("joint `{joint}`: lower limit {lower} exceeds upper limit {upper}")]
    LimitOrder {
        /// The joint at fault.
        joint: String,
        /// Lower limit given (rad or m).
        lower: f64,
        /// Upper limit given (rad or m).
        upper: f64,
    },
    /// The position limits admit no position: a lower limit of +∞ or an
    /// upper limit of −∞.
    #[error("joint `{joint}`: limits [{lower}, {upper}] admit no position")]
    NoPosition {
        /// The joint at fault.
        joint: String,
        /// Lower limit given (rad or m).
        lower: f64,
        /// Upper limit given (rad or m).
        upper: f64,
    },
    /// A velocity or acceleration limit is not finite and positive.
    #[error("joint `{joint}`: {field} must be finite and positive, got {value}")]
    NonPositive {
        /// The joint at fault.
        joint: String,
        /// `velocity` or `acceleration`.
        field: &'static str,
        /// The value given (rad/s, m/s, rad/s² or m/s²).
        value: f64,
    },
    /// The link inertia is not that of a rigid body: negative or non-finite
    /// mass, non-finite values, an asymmetric tensor or principal moments
    /// that are negative or break the triangle inequality.
    #[error("joint `{joint}`: {reason}")]
    BadInertia {
        /// The joint at fault.
        joint: String,
        /// What is wrong, in words.
        reason: String,
    },
    /// A joint's armature is negative or not finite.
    #[error("joint `{joint}`: armature must be finite and non-negative, got {value}")]
    BadArmature {
        /// The joint at fault.
        joint: String,
        /// The value given (kg·m² or kg).
        value: f64,
    },
    /// A frame's rotation is not orthonormal with determinant 1 (tolerance 1e-9).
    #[error("frame `{frame}`: the rotation is not orthonormal with determinant 1")]
    BadRotation {
        /// The frame at fault.
        frame: String,
    },
    /// A frame's position is NaN or infinite.
    #[error("frame `{frame}`: the position has a non-finite value")]
    BadPosition {
        /// The frame at fault.
        frame: String,
    },
    /// The gravity vector is NaN or infinite.
    #[error("gravity {gravity:?} has a non-finite value")]
    NonFiniteGravity {
        /// The gravity given, in the space frame (m/s²).
        gravity: [f64; 3],
    },
    /// A mimic coupling does not fit: an unknown leader, a cycle of
    /// mimics, a joint that mimics twice, a non-finite multiplier or offset,
    /// or limits that leave the leader no position; or an operation the
    /// coupled model does not offer (re-rooting).
    #[error("joint `{joint}`: {reason}")]
    Mimic {
        /// The following joint at fault.
        joint: String,
        /// What is wrong, in words.
        reason: String,
    },
    /// An operation a model with a floating base does not offer
    /// (re-rooting: its base already moves).
    #[error("the floating base: {reason}")]
    FloatingBase {
        /// What is wrong, in words.
        reason: String,
    },
    /// The builder was given no joints.
    #[error("the model has no joints")]
    Empty,
}

impl ModelError {
    /// The joint the error is about, if it is about a joint.
    pub fn joint(&self) -> Option<&str> {
        use ModelError::*;
        match self {
            DuplicateJoint { joint }
            | UnknownParent { joint, .. }
            | ParentAfterChild { joint, .. }
            | NonFinite { joint, .. }
            | ZeroAxis { joint, .. }
            | NonUnit { joint, .. }
            | Pitch { joint, .. }
            | PrismaticRotates { joint, .. }
            | LimitOrder { joint, .. }
            | NoPosition { joint, .. }
            | NonPositive { joint, .. }
            | BadInertia { joint, .. }
            | BadArmature { joint, .. }
            | Mimic { joint, .. } => Some(joint),
            DuplicateFrame { .. }
            | UnknownFrameJoint { .. }
            | BadRotation { .. }
            | BadPosition { .. }
            | UnknownFrame { .. }
            | NonFiniteGravity { .. }
            | FloatingBase { .. }
            | Empty => None,
        }
    }

    /// The frame the error is about, if it is about a frame.
    pub fn frame(&self) -> Option<&str> {
        use ModelError::*;
        match self {
            DuplicateFrame { frame }
            | UnknownFrameJoint { frame, .. }
            | BadRotation { frame }
            | BadPosition { frame } => Some(frame),
            UnknownFrame { name, .. } => Some(name),
            // Errors of a joint or of the whole model; `joint` lists every variant.
            _ => None,
        }
    }

    /// The field at fault: of the joint or frame definition, or, for an error
    /// of the whole model, `gravity` or `branch` (where joints are written).
    pub fn field(&self) -> &'static str {
        use ModelError::*;
        match self {
            DuplicateJoint { .. } | DuplicateFrame { .. } | UnknownFrame { .. } => "name",
            UnknownParent { .. } | ParentAfterChild { .. } => "parent",
            UnknownFrameJoint { .. } => "joint",
            NonFinite { field, .. } | NonPositive { field, .. } | ZeroAxis { field, .. } => field,
            NonUnit { .. } | Pitch { .. } | PrismaticRotates { .. } => "twist",
            LimitOrder { .. } => "lower",
            NoPosition { lower, .. } => {
                if *lower == f64::INFINITY {
                    "lower"
                } else {
                    "upper"
                }
            }
            BadInertia { .. } => "inertia",
            BadArmature { .. } => "armature",
            Mimic { .. } => "mimic",
            BadRotation { .. } => "rotation",
            BadPosition { .. } => "position",
            NonFiniteGravity { .. } => "gravity",
            FloatingBase { .. } => "floating_base",
            Empty => "branch",
        }
    }
}

/// Collects joints and frames, then validates them all in [`build`](Self::build).
///
/// # Example
/// ```
/// use nalgebra::Vector3;
/// use trident::{Inertia, JointDef, JointKind, Limits, ModelBuilder, Screw, Se3, FrameDef};
///
/// let limits = Limits { lower: -3.0, upper: 3.0, velocity: 1.0, acceleration: None };
/// let revolute = |name: &str, parent: Option<&str>, x: f64| JointDef {
///     name: name.into(),
///     kind: JointKind::Revolute,
///     parent: parent.map(Into::into),
///     screw: Screw::Axis { axis: Vector3::z(), point: Vector3::new(x, 0.0, 0.0) },
///     limits,
///     inertia: Inertia::zero(),
///     armature: 0.0,
/// };
/// let model = ModelBuilder::new("planar 2R")
///     .joint(revolute("shoulder", None, 0.0))
///     .joint(revolute("elbow", Some("shoulder"), 1.0))
///     .frame(FrameDef {
///         name: "tool".into(),
///         joint: Some("elbow".into()),
///         pose0: Se3::from_translation(Vector3::new(2.0, 0.0, 0.0)),
///     })
///     .build()?;
/// assert_eq!(model.nq(), 2);
/// let tool = model.find_frame("tool")?;
/// let support: Vec<&str> = model.supports(tool).iter().map(|&j| model.joint(j).name.as_str()).collect();
/// assert_eq!(support, ["shoulder", "elbow"]);
/// # Ok::<(), trident::ModelError>(())
/// ```
#[derive(Clone, Debug, Default)]
pub struct ModelBuilder {
    name: String,
    gravity: Vector3<f64>,
    joints: Vec<JointDef>,
    frames: Vec<FrameDef>,
    mimics: Vec<MimicDef>,
    base: Option<FloatingBase>,
}

impl ModelBuilder {
    /// An empty builder for a model called `name`, with zero gravity.
    pub fn new(name: impl Into<String>) -> Self {
        Self { name: name.into(), ..Self::default() }
    }

    /// Gravity in the space frame (m/s²). Zero by default (in orbit).
    pub fn gravity(mut self, g: Vector3<f64>) -> Self {
        self.gravity = g;
        self
    }

    /// Adds a joint; its parent, if any, must already have been added.
    pub fn joint(mut self, joint: JointDef) -> Self {
        self.joints.push(joint);
        self
    }

    /// Couples joint `mimic.joint` to its leader; both are checked only in
    /// [`build`](Self::build).
    pub fn mimic(mut self, mimic: MimicDef) -> Self {
        self.mimics.push(mimic);
        self
    }

    /// Makes the base float: see [`FloatingBase`]. Its six joints come first
    /// in the model; a joint or frame rides on the base by naming its last
    /// joint, [`FloatingBase::carrier`], as its parent, and those given
    /// without one stay on the world (a scene's fixed parts).
    pub fn floating_base(mut self, base: FloatingBase) -> Self {
        self.base = Some(base);
        self
    }

    /// Adds a frame; it is checked against the joints only in [`build`](Self::build).
    pub fn frame(mut self, frame: FrameDef) -> Self {
        self.frames.push(frame);
        self
    }

    /// Validates every joint and frame and makes the model; the first fault
    /// found is returned as a [`ModelError`].
    pub fn build(mut self) -> Result<Model, ModelError> {
        let floating = self.base.is_some();
        if let Some(base) = self.base.take() {
            let base_joints = base.joints();
            if let Some(m) =
                self.mimics.iter().find(|m| base_joints.iter().any(|d| d.name == m.joint || d.name == m.leader))
            {
                let reason = format!(
                    "the floating base's coordinates cannot mimic or be mimicked (`{}` mimics `{}`)",
                    m.joint, m.leader
                );
                return Err(ModelError::Mimic { joint: m.joint.clone(), reason });
            }
            self.joints.splice(0..0, base_joints);
        }
        if self.joints.is_empty() {
            return Err(ModelError::Empty);
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(ModelError::NonFiniteGravity { gravity: self.gravity.into() });
        }
        let known = self.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ");
        let mut joints: Vec<Joint> = Vec::with_capacity(self.joints.len());
        for (i, def) in self.joints.iter().enumerate() {
            if self.joints[..i].iter().any(|j| j.name == def.name) {
                return Err(ModelError::DuplicateJoint { joint: def.name.clone() });
            }
            let parent = match &def.parent {
                None => None,
                Some(p) => match self.joints.iter().position(|j| &j.name == p) {
                    // Builder order until `couple` lays the joints out.
                    Some(k) if k < i => Some(JointId::new(k)),
                    Some(_) => return Err(ModelError::ParentAfterChild { joint: def.name.clone(), parent: p.clone() }),
                    None => {
                        return Err(ModelError::UnknownParent {
                            joint: def.name.clone(),
                            parent: p.clone(),
                            known: known.clone(),
                        })
                    }
                },
            };
            joints.push(Joint {
                name: def.name.clone(),
                kind: def.kind,
                parent,
                twist: joint_twist(def)?,
                limits: check_limits(&def.name, &def.limits)?,
                inertia: check_inertia(&def.name, &def.inertia)?,
                armature: check_armature(&def.name, def.armature)?,
            });
        }

        let mut frames: Vec<Frame> = Vec::with_capacity(self.frames.len());
        for (i, def) in self.frames.iter().enumerate() {
            if self.frames[..i].iter().any(|f| f.name == def.name) {
                return Err(ModelError::DuplicateFrame { frame: def.name.clone() });
            }
            let joint = match &def.joint {
                None => None,
                Some(p) => Some(joints.iter().position(|j| &j.name == p).map(JointId::new).ok_or_else(|| {
                    ModelError::UnknownFrameJoint { frame: def.name.clone(), parent: p.clone(), known: known.clone() }
                })?),
            };
            if !so3::is_rotation(&def.pose0.rotation, ROTATION_TOL) {
                return Err(ModelError::BadRotation { frame: def.name.clone() });
            }
            if !def.pose0.translation.iter().all(|x| x.is_finite()) {
                return Err(ModelError::BadPosition { frame: def.name.clone() });
            }
            frames.push(Frame { name: def.name.clone(), joint, pose0: def.pose0 });
        }

        let coupled = couple(joints, &self.mimics)?;
        let (joints, nv, coordinates, new_of_old) = coupled;
        for f in &mut frames {
            f.joint = f.joint.map(|j| new_of_old[j.index()]);
        }
        Ok(Model::assemble(self.name, joints, nv, coordinates, frames, self.gravity, floating))
    }
}

/// The joints (in builder order) laid out as a coupled model: the variables
/// first, each with the limits its followers impose intersected into its
/// own, then the followers; with each joint's coordinate and, per builder
/// index, the new index.
#[allow(clippy::type_complexity)]
fn couple(
    mut joints: Vec<Joint>,
    mimics: &[MimicDef],
) -> Result<(Vec<Joint>, usize, Vec<Coordinate>, Vec<JointId>), ModelError> {
    let n = joints.len();
    // Per joint (builder index): the leader it directly follows.
    let mut follows: Vec<Option<(usize, f64, f64)>> = vec![None; n];
    let known = || joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ");
    for m in mimics {
        let fail = |reason: String| ModelError::Mimic { joint: m.joint.clone(), reason };
        let Some(f) = joints.iter().position(|j| j.name == m.joint) else {
            return Err(fail(format!("is not a joint of the model, so it cannot mimic; joints are {}", known())));
        };
        let Some(l) = joints.iter().position(|j| j.name == m.leader) else {
            return Err(fail(format!("mimics unknown joint `{}`; joints are {}", m.leader, known())));
        };
        for (field, value) in [("multiplier", m.multiplier), ("offset", m.offset)] {
            if !value.is_finite() {
                return Err(fail(format!("the mimic {field} must be finite, got {value}")));
            }
        }
        if follows[f].is_some() {
            return Err(fail("mimics twice".into()));
        }
        follows[f] = Some((l, m.multiplier, m.offset));
    }
    // Each follower's map to the variable at the end of its chain, composed:
    // θ = m₁(m₂ θ₂ + o₂) + o₁.
    let mut root: Vec<(usize, f64, f64)> = (0..n).map(|j| (j, 1.0, 0.0)).collect();
    for j in 0..n {
        let (mut at, mut multiplier, mut offset) = (j, 1.0, 0.0);
        let mut steps = 0;
        while let Some((l, m, o)) = follows[at] {
            offset += multiplier * o;
            multiplier *= m;
            at = l;
            steps += 1;
            if steps > n {
                let name = joints[j].name.clone();
                return Err(ModelError::Mimic {
                    joint: name,
                    reason: "mimics itself through a cycle of mimics".into(),
                });
            }
        }
        root[j] = (at, multiplier, offset);
    }
    // A follower's limits bound its variable: θ_lo ≤ m q + o ≤ θ_hi.
    for j in (0..n).filter(|&j| follows[j].is_some()) {
        let (v, m, o) = root[j];
        let own = joints[j].limits;
        let fail = |reason: String| ModelError::Mimic { joint: joints[j].name.clone(), reason };
        let mut bound = joints[v].limits;
        if m == 0.0 {
            if o < own.lower || o > own.upper {
                return Err(fail(format!(
                    "multiplier 0 holds it at offset {o}, outside its limits [{}, {}]",
                    own.lower, own.upper
                )));
            }
        } else {
            let (a, b) = ((own.lower - o) / m, (own.upper - o) / m);
            let (lo, hi) = if m > 0.0 { (a, b) } else { (b, a) };
            bound.lower = bound.lower.max(lo);
            bound.upper = bound.upper.min(hi);
            bound.velocity = bound.velocity.min(own.velocity / m.abs());
            bound.acceleration = match (bound.acceleration, own.acceleration) {
                (Some(x), Some(y)) => Some(x.min(y / m.abs())),
                (x, None) => x,
                // A tiny multiplier makes the follower's bound infinite: none.
                (None, Some(y)) => Some(y / m.abs()).filter(|a| a.is_finite()),
            };
            if bound.lower > bound.upper {
                return Err(fail(format!(
                    "its limits [{}, {}] through multiplier {m} and offset {o} leave `{}` no position within \
                     [{}, {}]",
                    own.lower, own.upper, joints[v].name, joints[v].limits.lower, joints[v].limits.upper
                )));
            }
        }
        joints[v].limits = bound;
    }
    // Variables first, then followers, each in builder order.
    let mut old_of_new: Vec<usize> = (0..n).filter(|&j| follows[j].is_none()).collect();
    let nv = old_of_new.len();
    old_of_new.extend((0..n).filter(|&j| follows[j].is_some()));
    let mut new_of_old = vec![JointId::new(0); n];
    for (k, &o) in old_of_new.iter().enumerate() {
        new_of_old[o] = JointId::new(k);
    }
    let coordinates = old_of_new
        .iter()
        .map(|&o| {
            let (v, multiplier, offset) = root[o];
            Coordinate { variable: new_of_old[v], multiplier, offset }
        })
        .collect();
    let mut slots: Vec<Option<Joint>> = joints.into_iter().map(Some).collect();
    let laid_out = old_of_new
        .iter()
        .map(|&o| {
            let mut joint = slots[o].take().expect("each joint is laid out once");
            joint.parent = joint.parent.map(|p| new_of_old[p.index()]);
            joint
        })
        .collect();
    Ok((laid_out, nv, coordinates, new_of_old))
}

fn joint_twist(def: &JointDef) -> Result<Twist, ModelError> {
    let name = || def.name.clone();
    let twist = match def.screw {
        Screw::Twist(t) => {
            if !t.iter().all(|x| x.is_finite()) {
                return Err(ModelError::NonFinite { joint: name(), field: "twist" });
            }
            t
        }
        Screw::Axis { axis, point } => {
            if !axis.iter().all(|x| x.is_finite()) {
                return Err(ModelError::NonFinite { joint: name(), field: "axis" });
            }
            if !point.iter().all(|x| x.is_finite()) {
                return Err(ModelError::NonFinite { joint: name(), field: "point" });
            }
            let n = axis.norm();
            if n < 1e-12 {
                return Err(ModelError::ZeroAxis { joint: name(), field: "axis" });
            }
            def.kind.unit_twist(&(axis / n), &point)
        }
    };
    // Only a given twist can fail from here on: one made from an axis is unit.
    let v = twist.fixed_rows::<3>(0);
    let w = twist.fixed_rows::<3>(3);
    match def.kind {
        JointKind::Revolute => {
            let n = w.norm();
            if n < 1e-12 {
                return Err(ModelError::ZeroAxis { joint: name(), field: "twist" });
            }
            if (n - 1.0).abs() > UNIT_TOL {
                return Err(ModelError::NonUnit { joint: name(), what: "ω", norm: n });
            }
            let pitch = w.dot(&v);
            if pitch.abs() > UNIT_TOL {
                return Err(ModelError::Pitch { joint: name(), pitch });
            }
        }
        JointKind::Prismatic => {
            if w.norm() > 0.0 {
                return Err(ModelError::PrismaticRotates { joint: name(), norm: w.norm() });
            }
            let n = v.norm();
            if n < 1e-12 {
                return Err(ModelError::ZeroAxis { joint: name(), field: "twist" });
            }
            if (n - 1.0).abs() > UNIT_TOL {
                return Err(ModelError::NonUnit { joint: name(), what: "v", norm: n });
            }
        }
    }
    Ok(twist)
}

fn check_limits(joint: &str, l: &Limits) -> Result<Limits, ModelError> {
    if l.lower.is_nan() || l.upper.is_nan() {
        let field = if l.lower.is_nan() { "lower" } else { "upper" };
        return Err(ModelError::NonFinite { joint: joint.into(), field });
    }
    if l.lower > l.upper {
        return Err(ModelError::LimitOrder { joint: joint.into(), lower: l.lower, upper: l.upper });
    }
    if l.lower == f64::INFINITY || l.upper == f64::NEG_INFINITY {
        return Err(ModelError::NoPosition { joint: joint.into(), lower: l.lower, upper: l.upper });
    }
    if !(l.velocity.is_finite() && l.velocity > 0.0) {
        return Err(ModelError::NonPositive { joint: joint.into(), field: "velocity", value: l.velocity });
    }
    if let Some(a) = l.acceleration {
        if !(a.is_finite() && a > 0.0) {
            return Err(ModelError::NonPositive { joint: joint.into(), field: "acceleration", value: a });
        }
    }
    Ok(*l)
}

fn check_armature(joint: &str, armature: f64) -> Result<f64, ModelError> {
    if armature.is_finite() && armature >= 0.0 {
        Ok(armature)
    } else {
        Err(ModelError::BadArmature { joint: joint.into(), value: armature })
    }
}

pub(crate) fn check_inertia(joint: &str, i: &Inertia) -> Result<Inertia, ModelError> {
    let bad = |reason: String| Err(ModelError::BadInertia { joint: joint.into(), reason });
    if !(i.mass.is_finite() && i.mass >= 0.0) {
        return bad(format!("mass must be finite and non-negative, got {}", i.mass));
    }
    if !i.com.iter().chain(i.rotational.iter()).all(|x| x.is_finite()) {
        return bad("centre of mass or inertia tensor has a non-finite value".into());
    }
    let r = &i.rotational;
    if (r - r.transpose()).amax() > 1e-12 * (1.0 + r.amax()) {
        return bad("inertia tensor is not symmetric".into());
    }
    let eig = SymmetricEigen::new(*r).eigenvalues;
    let scale = 1e-12 * (1.0 + r.amax());
    let (a, b, c) = (eig[0], eig[1], eig[2]);
    if eig.iter().any(|&e| e < -scale) || a + b < c - scale || b + c < a - scale || a + c < b - scale {
        return bad(format!(
            "principal moments {a}, {b}, {c} are not those of a rigid body (non-negative, triangle inequality)"
        ));
    }
    Ok(*i)
}
