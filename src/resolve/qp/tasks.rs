//! Tasks and objectives: everything a level asks of θ̇ is a block of rows
//! A θ̇ ≈ b behind one small trait, so new goals plug in without touching
//! the solver.

use faer::MatMut;
use nalgebra::{Vector3, Vector6};

use crate::dynamics::{center_of_mass, Momentum};
use crate::kinematics::{manipulability, manipulability_gradient_into, KinData, StackedJacobian};
use crate::math::so3;
use crate::model::{FrameId, JointId, Model};
use crate::resolve::{reference_twist, Target};

/// What a task may read in a step: kinematics at θ, and the dynamics when a
/// task asked for them.
pub struct TaskContext<'a> {
    /// The robot.
    pub model: &'a Model,
    /// Forward kinematics at θ: every joint's and frame's pose.
    pub kin: &'a KinData,
    /// Spatial Jacobian of the resolver's frame tasks, stacked (faer sparse).
    pub stacked: &'a StackedJacobian,
    /// The configuration θ of this step.
    pub q: &'a [f64],
    /// Joint velocities of the previous step.
    pub qd_prev: &'a [f64],
    /// The control period (s).
    pub dt: f64,
    /// This step's targets (some frames may have none).
    pub targets: &'a [Target],
    /// M(θ), when some task needs dynamics (a view of the dynamics' own
    /// matrix, not a copy).
    pub mass: faer::MatRef<'a, f64>,
    /// h(θ, θ̇_prev) = C θ̇_prev + g, when some task needs dynamics.
    pub bias: &'a [f64],
    /// L with M = L Lᵀ in the lower triangle, when some task needs it.
    pub mass_factor: faer::MatRef<'a, f64>,
    /// Proximities and distance gradients of the watched pairs.
    pub clearance: &'a super::Clearance,
}

/// What a task needs computed before it writes its rows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Needs {
    /// M(θ) and h(θ, θ̇_prev) in [`TaskContext::mass`] and [`TaskContext::bias`].
    pub dynamics: bool,
    /// The Cholesky factor of M in [`TaskContext::mass_factor`].
    pub mass_factor: bool,
}

/// A block of rows A θ̇ ≈ b.
pub trait Task {
    /// A short name for reports: `E2`, `torque`, …
    fn name(&self) -> &str;
    /// How many rows it writes every step (a fixed number: the QP's pattern
    /// is made once).
    fn rows(&self, model: &Model) -> usize;
    /// Can entry (row, joint) be non-zero in any step? Fixes the QP's
    /// pattern. `joint` is a variable; its column is its index.
    fn pattern(&self, model: &Model, row: usize, joint: JointId) -> bool;
    /// Writes the rows into `a` (rows × nq, zeroed) and `b`.
    fn write(&mut self, ctx: &TaskContext<'_>, a: MatMut<'_, f64>, b: &mut [f64]);
    /// What the step must compute for it beyond kinematics. Default: nothing.
    fn needs(&self) -> Needs {
        Needs::default()
    }
    /// The frame whose target the task tracks, if any.
    fn frame(&self) -> Option<FrameId> {
        None
    }
    /// How many rows the levels below keep at the value this one reaches,
    /// when fewer than its own (a [`Directional`] goal keeps its rate
    /// along the goal only); `None`, the default, keeps every row.
    fn kept_rows(&self, _model: &Model) -> Option<usize> {
        None
    }
    /// Writes the kept rows (kept × nq, zeroed), after [`write`](Self::write).
    fn write_kept(&self, _kept: MatMut<'_, f64>) {}
}

/// Which part of a frame's motion a [`FrameTask`] tracks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FrameAxes {
    /// The whole spatial twist, V_ref = V_d + K·log(g_d g⁻¹).
    Full,
    /// Selected world axes of the frame origin's velocity (ṗ, feedback
    /// K(p_d − p)) and of its angular velocity (ω, feedback K·log(R_d Rᵀ)).
    Axes {
        /// Which of ṗ's x, y, z rows to track.
        position: [bool; 3],
        /// Which of ω's x, y, z rows to track.
        orientation: [bool; 3],
    },
}

/// Track a frame's target (pose and twist); inactive (zero rows) in a step
/// with no target for the frame.
pub struct FrameTask {
    name: String,
    frame: FrameId,
    axes: FrameAxes,
    gain: f64,
    /// Per row: 0..6 index into (ṗ or v, ω) and whether it is a point row.
    rows: Vec<(usize, bool)>,
}

impl FrameTask {
    /// Tracks `frame` with pose feedback gain `gain` (1/s).
    pub fn new(model: &Model, frame: FrameId, axes: FrameAxes, gain: f64) -> Self {
        let rows = match axes {
            FrameAxes::Full => (0..6).map(|r| (r, false)).collect(),
            FrameAxes::Axes { position, orientation } => (0..3)
                .filter(|&i| position[i])
                .map(|i| (i, true))
                .chain((0..3).filter(|&i| orientation[i]).map(|i| (3 + i, false)))
                .collect(),
        };
        Self { name: model.frame(frame).name.clone(), frame, axes, gain, rows }
    }
}

impl Task for FrameTask {
    fn name(&self) -> &str {
        &self.name
    }
    fn rows(&self, _model: &Model) -> usize {
        self.rows.len()
    }
    fn pattern(&self, model: &Model, _row: usize, joint: JointId) -> bool {
        model.supports(self.frame).contains(&joint)
    }
    fn frame(&self) -> Option<FrameId> {
        Some(self.frame)
    }
    fn write(&mut self, ctx: &TaskContext<'_>, mut a: MatMut<'_, f64>, b: &mut [f64]) {
        let Some(target) = ctx.targets.iter().find(|t| t.frame == self.frame) else {
            return; // no target this step: the frame is free
        };
        let g = ctx.kin.frame_pose(self.frame);
        let p = g.translation;
        // The spatial Jacobian's columns are the twists of the joints that
        // support the frame; the others stay zero (`a` comes zeroed). A
        // mimic follower's twist adds to its variable's column.
        for &j in ctx.model.path(self.frame) {
            let c = ctx.model.coordinate(j);
            let tw = ctx.kin.joint_twist[j.index()].as_slice();
            let w = nalgebra::Vector3::new(tw[3], tw[4], tw[5]);
            let point = nalgebra::Vector3::new(tw[0], tw[1], tw[2]) + w.cross(&p);
            for (r, &(k, is_point)) in self.rows.iter().enumerate() {
                a[(r, c.variable.index())] += c.multiplier * if is_point { point[k] } else { tw[k] };
            }
        }
        match self.axes {
            FrameAxes::Full => {
                let v = reference_twist(target, g, self.gain);
                for (r, &(k, _)) in self.rows.iter().enumerate() {
                    b[r] = v[k];
                }
            }
            FrameAxes::Axes { .. } => {
                let (v, w) = (target.twist.fixed_rows::<3>(0), target.twist.fixed_rows::<3>(3));
                let (mut pd, mut wd) = (v + w.cross(&p), w.into_owned());
                if let Some(gd) = target.pose {
                    // The target's point velocity at its own origin, plus feedback.
                    pd = v + w.cross(&gd.translation) + (gd.translation - p) * self.gain;
                    wd += so3::log(&(gd.rotation * g.rotation.transpose())) * self.gain;
                }
                for (r, &(k, is_point)) in self.rows.iter().enumerate() {
                    b[r] = if is_point { pd[k] } else { wd[k - 3] };
                }
            }
        }
    }
}

/// Track the pose of one frame in another's, g_rel = g_ref⁻¹ g, as when two
/// hands hold one rigid object: the rows are
/// Ad(g_ref⁻¹)(J − J_ref) θ̇ = V_rel,d + K log(g_rel,d g_rel⁻¹), in the
/// reference frame. The target relative pose and twist come from both
/// frames' targets when both have one (a carried object's grasp), else the
/// task holds the relative pose of its first step.
pub struct RelativeTask {
    name: String,
    frame: FrameId,
    reference: FrameId,
    gain: f64,
    /// Per joint of the tree: +1 if it moves only `frame`, −1 only
    /// `reference`, 0 both or neither (the shared trunk moves them alike:
    /// its columns cancel).
    signs: Vec<f64>,
    /// Per variable: whether any joint of its moves one frame only.
    moves: Vec<bool>,
    held: Option<crate::math::Se3>,
}

impl RelativeTask {
    /// Tracks `frame`'s pose in `reference`'s with pose feedback `gain` (1/s).
    pub fn new(model: &Model, frame: FrameId, reference: FrameId, gain: f64) -> Self {
        let name = format!("{} in {}", model.frame(frame).name, model.frame(reference).name);
        let (on, on_ref) = (model.path(frame), model.path(reference));
        let signs: Vec<f64> = model
            .tree_joint_ids()
            .map(|j| match (on.contains(&j), on_ref.contains(&j)) {
                (true, false) => 1.0,
                (false, true) => -1.0,
                _ => 0.0,
            })
            .collect();
        let mut moves = vec![false; model.nq()];
        for (j, &s) in model.tree_joint_ids().zip(&signs) {
            moves[model.coordinate(j).variable.index()] |= s != 0.0;
        }
        Self { name, frame, reference, gain, signs, moves, held: None }
    }
}

impl Task for RelativeTask {
    fn name(&self) -> &str {
        &self.name
    }
    fn rows(&self, _model: &Model) -> usize {
        6
    }
    fn pattern(&self, _model: &Model, _row: usize, joint: JointId) -> bool {
        self.moves[joint.index()]
    }
    fn frame(&self) -> Option<FrameId> {
        Some(self.frame)
    }
    fn write(&mut self, ctx: &TaskContext<'_>, mut a: MatMut<'_, f64>, b: &mut [f64]) {
        let inv = ctx.kin.frame_pose(self.reference).inverse();
        let rel = inv * *ctx.kin.frame_pose(self.frame);
        for (j, _) in self.moves.iter().enumerate().filter(|(_, &m)| m) {
            for r in 0..6 {
                a[(r, j)] = 0.0;
            }
        }
        for (j, &sign) in ctx.model.tree_joint_ids().zip(&self.signs).filter(|(_, &s)| s != 0.0) {
            let c = ctx.model.coordinate(j);
            let col = inv.act_twist(ctx.kin.joint_twist(j)) * (sign * c.multiplier);
            for r in 0..6 {
                a[(r, c.variable.index())] += col[r];
            }
        }
        let find = |f: FrameId| ctx.targets.iter().find(|t| t.frame == f);
        let wanted = match (find(self.frame), find(self.reference)) {
            (Some(&Target { pose: Some(g), twist, .. }), Some(&Target { pose: Some(g_ref), twist: twist_ref, .. })) => {
                let inv_ref = g_ref.inverse();
                Target { frame: self.frame, twist: inv_ref.act_twist(&(twist - twist_ref)), pose: Some(inv_ref * g) }
            }
            _ => {
                let held = *self.held.get_or_insert(rel);
                Target { frame: self.frame, twist: Default::default(), pose: Some(held) }
            }
        };
        let v = reference_twist(&wanted, &rel, self.gain);
        b.copy_from_slice(v.as_slice());
    }
}

/// θ̇ ≈ K (q_ref − q): hold or reach a posture.
pub struct PostureTask {
    /// The posture to reach, one value per joint (rad or m).
    pub q_ref: Vec<f64>,
    /// K (1/s).
    pub gain: f64,
}

/// θ̇ ≈ K (q₀ − q) with q₀ the configuration of its first step: hold the
/// posture a run starts from.
pub struct StartPosture {
    /// Towards q₀, which the first step sets.
    posture: PostureTask,
    started: bool,
}

impl StartPosture {
    /// Holds the posture of the first step with gain K (1/s).
    pub fn new(model: &Model, gain: f64) -> Self {
        Self { posture: PostureTask { q_ref: vec![0.0; model.nq()], gain }, started: false }
    }
}

/// θ̇ ≈ −K (q − mid): move joints toward the middle of their ranges.
pub struct JointCentering {
    /// K (1/s).
    pub gain: f64,
}

/// θ̇ ≈ 0: the least joint speed.
pub struct MinVelocity;

/// θ̇ ≈ θ̇_prev: the least joint acceleration (smoothness).
pub struct MinAcceleration;

/// τ ≈ 0 with τ = M (θ̇ − θ̇_prev)/dt + h(θ, θ̇_prev): the least joint torque.
pub struct MinTorque;

/// Lᵀ θ̇ ≈ 0 with M = L Lᵀ: the least kinetic energy ½ θ̇ᵀ M θ̇.
pub struct MinKineticEnergy;

/// θ̇ ≈ K ∇ log w_min: raise the smallest manipulability among the given
/// frames (the one nearest a singularity), so that one frame's gain cannot
/// pay for another's loss.
pub struct Manipulability {
    /// The frames whose least manipulability is raised.
    pub frames: Vec<FrameId>,
    /// K, the step along the gradient of log w.
    pub gain: f64,
    /// Scratch for one frame's gradient.
    grad: Vec<f64>,
}

impl Manipulability {
    /// Raises the least manipulability of `frames` with gain `gain`.
    pub fn new(model: &Model, frames: Vec<FrameId>, gain: f64) -> Self {
        Self { frames, gain, grad: vec![0.0; model.nq()] }
    }
}

fn identity_rows(mut a: MatMut<'_, f64>) {
    for j in 0..a.ncols() {
        a[(j, j)] = 1.0;
    }
}

macro_rules! per_joint_task {
    ($ty:ty, $name:expr) => {
        impl JointGoal for $ty {
            fn goal_name(&self) -> &'static str {
                $name
            }
            fn target(&mut self, ctx: &TaskContext<'_>, b: &mut [f64]) {
                self.goal(ctx, b)
            }
        }

        /// The full form: θ̇ ≈ g, one row per joint.
        impl Task for $ty {
            fn name(&self) -> &str {
                $name
            }
            fn rows(&self, model: &Model) -> usize {
                model.nq()
            }
            fn pattern(&self, _model: &Model, row: usize, joint: JointId) -> bool {
                row == joint.index()
            }
            fn write(&mut self, ctx: &TaskContext<'_>, a: MatMut<'_, f64>, b: &mut [f64]) {
                identity_rows(a);
                self.goal(ctx, b);
            }
        }
    };
}

/// A goal for every joint's velocity, θ̇ ≈ g (a gradient step on some
/// criterion, a posture): as a [`Task`] it is the full form, n rows that take
/// every direction the levels above leave; wrapped in [`Directional`], one
/// row along g.
pub trait JointGoal {
    /// The name of the goal for reports.
    fn goal_name(&self) -> &'static str;
    /// Writes g (one entry per joint) into `g`.
    fn target(&mut self, ctx: &TaskContext<'_>, g: &mut [f64]);
}

/// The directional form of a [`JointGoal`]: the level asks θ̇ ≈ g as the
/// full form does, but the levels below keep only the rate along g that it
/// reached, the one row ĝᵀθ̇, and have the other n − 1 directions to
/// themselves. (The full form keeps all n rows, so nothing is left below
/// it.) With g = 0 nothing is kept.
pub struct Directional<G> {
    /// The goal whose step g is asked for.
    pub goal: G,
    g: Vec<f64>,
}

impl<G: JointGoal> Directional<G> {
    /// The directional form of `goal`.
    pub fn new(model: &Model, goal: G) -> Self {
        Self { goal, g: vec![0.0; model.nq()] }
    }
}

impl<G: JointGoal> Task for Directional<G> {
    fn name(&self) -> &str {
        self.goal.goal_name()
    }
    fn rows(&self, model: &Model) -> usize {
        model.nq()
    }
    fn pattern(&self, _model: &Model, row: usize, joint: JointId) -> bool {
        row == joint.index()
    }
    fn write(&mut self, ctx: &TaskContext<'_>, a: MatMut<'_, f64>, b: &mut [f64]) {
        identity_rows(a);
        self.goal.target(ctx, &mut self.g);
        b.copy_from_slice(&self.g);
    }
    fn kept_rows(&self, _model: &Model) -> Option<usize> {
        Some(1)
    }
    fn write_kept(&self, mut kept: MatMut<'_, f64>) {
        let norm = self.g.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > 0.0 && norm.is_finite() {
            for (j, gj) in self.g.iter().enumerate() {
                kept[(0, j)] = gj / norm;
            }
        }
    }
}

impl PostureTask {
    fn goal(&mut self, ctx: &TaskContext<'_>, b: &mut [f64]) {
        for ((bj, r), q) in b.iter_mut().zip(&self.q_ref).zip(ctx.q) {
            *bj = self.gain * (r - q);
        }
    }
}

impl StartPosture {
    fn goal(&mut self, ctx: &TaskContext<'_>, b: &mut [f64]) {
        if !self.started {
            self.posture.q_ref.copy_from_slice(ctx.q);
            self.started = true;
        }
        self.posture.goal(ctx, b);
    }
}

impl JointCentering {
    fn goal(&mut self, ctx: &TaskContext<'_>, b: &mut [f64]) {
        for (j, joint) in ctx.model.joint_ids().zip(ctx.model.joints()) {
            let l = &joint.limits;
            b[j.index()] = if l.lower.is_finite() && l.upper.is_finite() {
                -self.gain * (ctx.q[j.index()] - ctx.model.mid_range(j))
            } else {
                0.0
            };
        }
    }
}

impl MinVelocity {
    fn goal(&mut self, _ctx: &TaskContext<'_>, b: &mut [f64]) {
        b.fill(0.0);
    }
}

impl MinAcceleration {
    fn goal(&mut self, ctx: &TaskContext<'_>, b: &mut [f64]) {
        b.copy_from_slice(ctx.qd_prev);
    }
}

impl Manipulability {
    fn goal(&mut self, ctx: &TaskContext<'_>, b: &mut [f64]) {
        b.fill(0.0);
        // The frame nearest a singularity sets the direction.
        let Some((f, w)) =
            self.frames.iter().map(|&f| (f, manipulability(ctx.model, ctx.kin, f))).min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return;
        };
        if w <= 0.0 {
            return; // at a singularity the gradient is not defined
        }
        manipulability_gradient_into(ctx.model, ctx.kin, f, &mut self.grad);
        for (bj, g) in b.iter_mut().zip(self.grad.iter()) {
            *bj = self.gain * g / w; // ∇ log w: the same gain serves any scale
        }
    }
}

/// θ̇ ≈ K Σ ∇d_p · (d_i − d_p)/(d_i − d_s) over the pairs within influence:
/// move away from what is near, beyond what the hard damper requires.
pub struct ClearanceObjective {
    /// K, the scale of the step away from near bodies.
    pub gain: f64,
}

impl ClearanceObjective {
    fn goal(&mut self, ctx: &TaskContext<'_>, b: &mut [f64]) {
        b.fill(0.0);
        let s = *ctx.clearance.settings();
        for (i, near) in ctx.clearance.near().iter().enumerate() {
            let weight = self.gain * (s.influence - near.proximity.distance) / (s.influence - s.safety);
            for (j, bj) in b.iter_mut().enumerate() {
                *bj += weight * ctx.clearance.gradient[(i, j)];
            }
        }
    }
}

per_joint_task!(ClearanceObjective, "clearance");
per_joint_task!(PostureTask, "posture");
per_joint_task!(StartPosture, "posture");
per_joint_task!(JointCentering, "joint_centering");
per_joint_task!(MinVelocity, "min_velocity");
per_joint_task!(MinAcceleration, "min_acceleration");
per_joint_task!(Manipulability, "manipulability");

impl Task for MinTorque {
    fn name(&self) -> &str {
        "torque"
    }
    fn rows(&self, model: &Model) -> usize {
        model.nq()
    }
    fn pattern(&self, model: &Model, row: usize, joint: JointId) -> bool {
        // M_ij ≠ 0 only when one joint is an ancestor of the other.
        let row = JointId::new(row);
        model.is_ancestor(row, joint) || model.is_ancestor(joint, row)
    }
    fn needs(&self) -> Needs {
        Needs { dynamics: true, mass_factor: false }
    }
    fn write(&mut self, ctx: &TaskContext<'_>, mut a: MatMut<'_, f64>, b: &mut [f64]) {
        let n = ctx.model.nq();
        for i in 0..n {
            let mut m_qd = 0.0;
            for j in 0..n {
                a[(i, j)] = ctx.mass[(i, j)] / ctx.dt;
                m_qd += ctx.mass[(i, j)] * ctx.qd_prev[j];
            }
            b[i] = m_qd / ctx.dt - ctx.bias[i];
        }
    }
}

impl Task for MinKineticEnergy {
    fn name(&self) -> &str {
        "kinetic_energy"
    }
    fn rows(&self, model: &Model) -> usize {
        model.nq()
    }
    fn pattern(&self, _model: &Model, row: usize, joint: JointId) -> bool {
        // Lᵀ is upper triangular; with parents first, the factor fills in.
        joint.index() >= row
    }
    fn needs(&self) -> Needs {
        Needs { dynamics: true, mass_factor: true }
    }
    fn write(&mut self, ctx: &TaskContext<'_>, mut a: MatMut<'_, f64>, b: &mut [f64]) {
        let n = ctx.model.nq();
        for i in 0..n {
            for j in i..n {
                a[(i, j)] = ctx.mass_factor[(j, i)];
            }
        }
        b.fill(0.0);
    }
}

/// A(θ) θ̇ ≈ h₀: keep the spatial momentum of the first step, h₀ =
/// A(θ₀) θ̇_prev (zero from rest). A free-floating robot conserves it, so
/// at a strict level above the arms' tracking it gives the base the
/// reaction the generalized Jacobian of Umetani and Yoshida gives it; its
/// six rows are linear and angular momentum about the space origin
/// ([`Momentum`]).
pub struct HoldMomentum {
    momentum: Momentum,
    start: Option<Vector6<f64>>,
}

impl HoldMomentum {
    /// Holds the momentum of the first step.
    pub fn new(model: &Model) -> Self {
        Self { momentum: Momentum::new(model), start: None }
    }
}

impl Task for HoldMomentum {
    fn name(&self) -> &str {
        "momentum"
    }
    fn rows(&self, _model: &Model) -> usize {
        6
    }
    fn pattern(&self, _model: &Model, _row: usize, joint: JointId) -> bool {
        self.momentum.moves_mass(joint)
    }
    fn write(&mut self, ctx: &TaskContext<'_>, mut a: MatMut<'_, f64>, b: &mut [f64]) {
        self.momentum.update(ctx.model, ctx.kin);
        let m = self.momentum.matrix();
        let h0 =
            *self.start.get_or_insert_with(|| m * nalgebra::DVectorView::from_slice(ctx.qd_prev, ctx.qd_prev.len()));
        for (r, br) in b.iter_mut().enumerate() {
            for j in 0..m.ncols() {
                a[(r, j)] = m[(r, j)];
            }
            *br = h0[r];
        }
    }
}

/// J_c θ̇ ≈ K (c₀ − c): hold the centre of mass where the first step has it,
/// c₀ ([`center_of_mass`]), with J_c the first three rows of the momentum
/// matrix over the total mass.
pub struct HoldCenterOfMass {
    momentum: Momentum,
    gain: f64,
    start: Option<Vector3<f64>>,
}

impl HoldCenterOfMass {
    /// Holds the first step's centre of mass with gain K (1/s); `None` for a
    /// massless model, which has none.
    pub fn new(model: &Model, gain: f64) -> Option<Self> {
        let momentum = Momentum::new(model);
        (momentum.mass() > 0.0).then_some(Self { momentum, gain, start: None })
    }
}

impl Task for HoldCenterOfMass {
    fn name(&self) -> &str {
        "com"
    }
    fn rows(&self, _model: &Model) -> usize {
        3
    }
    fn pattern(&self, _model: &Model, _row: usize, joint: JointId) -> bool {
        self.momentum.moves_mass(joint)
    }
    fn write(&mut self, ctx: &TaskContext<'_>, mut a: MatMut<'_, f64>, b: &mut [f64]) {
        self.momentum.update(ctx.model, ctx.kin);
        let c = center_of_mass(ctx.model, ctx.kin).expect("a model with mass has a centre of mass");
        let c0 = *self.start.get_or_insert(c);
        let (m, mass) = (self.momentum.matrix(), self.momentum.mass());
        for (r, br) in b.iter_mut().enumerate() {
            for j in 0..m.ncols() {
                a[(r, j)] = m[(r, j)] / mass;
            }
            *br = self.gain * (c0[r] - c[r]);
        }
    }
}
