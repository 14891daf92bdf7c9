//! The QP's tasks one at a time: the rows A θ̇ ≈ b each writes, against the
//! closed form it stands for (frame Jacobians and reference twists, M/dt and
//! Lᵀ, each goal's formula), with its name, row count, pattern and needs.

#![cfg(feature = "cli")]

mod common;

use common::{fork, limits, seed_problem, Lcg};
use faer::{Mat, MatRef};
use nalgebra::{DMatrix, Matrix3xX, Matrix6xX, Vector3};
use trident::geometry::{Body, Clearance, ClearanceSettings, Shape, World};
use trident::kinematics::{manipulability, manipulability_gradient_into, point_jacobian_into, spatial_jacobian_into};
use trident::math::so3;
use trident::resolve::qp::{
    ClearanceObjective, Directional, FrameAxes, FrameTask, JointCentering, JointGoal, Manipulability, MinAcceleration,
    MinKineticEnergy, MinTorque, MinVelocity, Needs, PostureTask, RelativeTask, StartPosture, Task, TaskContext,
};
use trident::{forward_kinematics, FrameId, JointId, KinData, Model, Se3, StackedJacobian, Target, Twist};

/// Everything a task reads in a step, owned.
struct Step {
    model: Model,
    kin: KinData,
    stacked: StackedJacobian,
    q: Vec<f64>,
    qd_prev: Vec<f64>,
    dt: f64,
    targets: Vec<Target>,
    mass: DMatrix<f64>,
    bias: Vec<f64>,
    mass_factor: Mat<f64>,
    clearance: Clearance,
}

impl Step {
    /// The step at `q`, the frames `stacked` in the stacked Jacobian, no
    /// targets, dynamics and obstacles zero.
    fn new(model: Model, q: Vec<f64>, stacked: &[FrameId]) -> Self {
        let n = model.nq();
        let mut kin = KinData::new(&model);
        forward_kinematics(&model, &mut kin, &q);
        let mut jacobian = StackedJacobian::new(&model, stacked);
        jacobian.update(&kin);
        let clearance = Clearance::new(&model, World::default());
        Step {
            kin,
            stacked: jacobian,
            q,
            qd_prev: vec![0.0; n],
            dt: 0.01,
            targets: Vec::new(),
            mass: DMatrix::zeros(n, n),
            bias: vec![0.0; n],
            mass_factor: Mat::zeros(n, n),
            clearance,
            model,
        }
    }

    fn ctx(&self) -> TaskContext<'_> {
        TaskContext {
            model: &self.model,
            kin: &self.kin,
            stacked: &self.stacked,
            q: &self.q,
            qd_prev: &self.qd_prev,
            dt: self.dt,
            targets: &self.targets,
            mass: MatRef::from_column_major_slice(self.mass.as_slice(), self.mass.nrows(), self.mass.ncols()),
            bias: &self.bias,
            mass_factor: self.mass_factor.as_ref(),
            clearance: &self.clearance,
        }
    }

    /// The task's rows, written into a zeroed A and a b filled with `fill`.
    fn write(&self, task: &mut dyn Task, fill: f64) -> (DMatrix<f64>, Vec<f64>) {
        let (rows, n) = (task.rows(&self.model), self.model.nq());
        let mut a = Mat::<f64>::zeros(rows, n);
        let mut b = vec![fill; rows];
        task.write(&self.ctx(), a.as_mut(), &mut b);
        (DMatrix::from_fn(rows, n, |r, c| a[(r, c)]), b)
    }
}

/// The seed robot at a configuration well inside its limits.
fn seed_step(stacked: &[&str]) -> Step {
    let model = seed_problem().model;
    let mut rng = Lcg(11);
    let q = model.joints().iter().map(|j| 0.4 * rng.next() * j.limits.upper.min(1.0)).collect();
    let frames: Vec<FrameId> = stacked.iter().map(|f| model.frame_id(f).unwrap()).collect();
    Step::new(model, q, &frames)
}

/// A target near the frame's pose at the step, moving with `twist`.
fn target_near(step: &Step, frame: FrameId, offset: Twist, twist: Twist) -> Target {
    Target { frame, twist, pose: Some(Se3::exp(&offset) * *step.kin.frame_pose(frame)) }
}

/// A target off `frame`'s pose and moving.
fn moving_target(step: &Step, frame: FrameId) -> Target {
    target_near(
        step,
        frame,
        Twist::new(0.02, -0.01, 0.03, 0.05, -0.04, 0.02),
        Twist::new(0.1, 0.2, -0.3, 0.4, -0.5, 0.6),
    )
}

/// Another, different from [`moving_target`] in every component.
fn other_target(step: &Step, frame: FrameId) -> Target {
    target_near(step, frame, Twist::new(-0.03, 0.02, 0.01, 0.1, 0.0, -0.2), Twist::new(-1.0, 0.5, 0.25, 0.0, 1.0, -0.5))
}

fn fork_step() -> Step {
    let model = fork([limits(-1.0, 1.0); 3]);
    Step::new(model, vec![0.0; 3], &[])
}

fn identity(n: usize) -> DMatrix<f64> {
    DMatrix::identity(n, n)
}

/// A joint goal that asks for a fixed g.
struct Fixed(Vec<f64>);

impl JointGoal for Fixed {
    fn goal_name(&self) -> &'static str {
        "fixed"
    }
    fn target(&mut self, _ctx: &TaskContext<'_>, g: &mut [f64]) {
        g.copy_from_slice(&self.0);
    }
}

/// The kept row of a directional goal g, written into zeros.
fn kept_row(step: &Step, g: &[f64]) -> Vec<f64> {
    let mut task = Directional::new(&step.model, Fixed(g.to_vec()));
    step.write(&mut task, 0.0);
    let mut kept = Mat::<f64>::zeros(1, step.model.nq());
    task.write_kept(kept.as_mut());
    (0..step.model.nq()).map(|j| kept[(0, j)]).collect()
}

// ---------------------------------------------------------------- frame tasks

/// Full: A is the frame's spatial Jacobian and b = V_d + K log(g_d g⁻¹),
/// wherever the frame sits in the stacked Jacobian and whatever other
/// targets the step has.
#[test]
fn frame_task_full_rows_are_the_spatial_jacobian_and_the_reference_twist() {
    for stacked in [&["E2", "E3"][..], &["E3", "W2", "E2"]] {
        let mut step = seed_step(stacked);
        let (e2, e3) = (step.model.frame_id("E2").unwrap(), step.model.frame_id("E3").unwrap());
        let wanted = moving_target(&step, e2);
        let other = other_target(&step, e3);
        step.targets = vec![other, wanted];
        let mut task = FrameTask::new(&step.model, e2, FrameAxes::Full, 10.0);
        let (a, b) = step.write(&mut task, 0.0);
        let mut jacobian = Matrix6xX::zeros(step.model.nq());
        spatial_jacobian_into(&step.model, &step.kin, e2, &mut jacobian);
        assert_eq!(a, DMatrix::from_fn(6, step.model.nq(), |r, c| jacobian[(r, c)]), "stacked as {stacked:?}");
        let g = step.kin.frame_pose(e2);
        let v = wanted.twist + (wanted.pose.unwrap() * g.inverse()).log() * 10.0;
        for r in 0..6 {
            assert!((b[r] - v[r]).abs() < 1e-12, "row {r}: {} vs {}", b[r], v[r]);
        }
    }
}

/// Its name, rows, frame and pattern: the frame's, 6 rows in full, and
/// the columns of the joints on the frame's path.
#[test]
fn frame_task_describes_its_rows() {
    let step = seed_step(&["E2"]);
    let e2 = step.model.frame_id("E2").unwrap();
    assert_ne!(e2, FrameId::new(0), "a frame id other than the default");
    let task = FrameTask::new(&step.model, e2, FrameAxes::Full, 10.0);
    assert_eq!((task.name(), task.rows(&step.model), task.frame()), ("E2", 6, Some(e2)));
    let axes = FrameAxes::Axes { position: [true, false, true], orientation: [false, true, false] };
    assert_eq!(FrameTask::new(&step.model, e2, axes, 10.0).rows(&step.model), 3);
    let path = step.model.supports(e2);
    assert!(path.len() < step.model.nq(), "some joint does not move E2");
    for j in step.model.joint_ids() {
        assert_eq!(task.pattern(&step.model, 0, j), path.contains(&j), "joint {j:?}");
    }
}

/// Axes: the selected rows of the origin's velocity ṗ = v + ω × p and of ω,
/// and b from the target's point velocity at its own origin plus feedback.
#[test]
fn frame_task_axes_rows_are_point_and_angular_velocity() {
    let mut step = seed_step(&["E3", "E2"]);
    let e2 = step.model.frame_id("E2").unwrap();
    let (n, gain) = (step.model.nq(), 4.0);
    let axes = FrameAxes::Axes { position: [true, false, true], orientation: [true, false, true] };
    let mut task = FrameTask::new(&step.model, e2, axes, gain);
    let target = moving_target(&step, e2);
    let (mut point, mut spatial) = (Matrix3xX::zeros(n), Matrix6xX::zeros(n));
    point_jacobian_into(&step.model, &step.kin, e2, &mut point);
    spatial_jacobian_into(&step.model, &step.kin, e2, &mut spatial);
    let expected_a = DMatrix::from_fn(4, n, |r, c| [point[(0, c)], point[(2, c)], spatial[(3, c)], spatial[(5, c)]][r]);
    let g = *step.kin.frame_pose(e2);
    let (v, w) = (target.twist.fixed_rows::<3>(0).into_owned(), target.twist.fixed_rows::<3>(3).into_owned());
    let gd = target.pose.unwrap();
    // With a pose: the target's own origin moves at v + ω × p_d, and the
    // errors in position and rotation feed back.
    let pd = v + w.cross(&gd.translation) + (gd.translation - g.translation) * gain;
    let wd = w + so3::log(&(gd.rotation * g.rotation.transpose())) * gain;
    // A twist alone: the frame's origin is to move as the target twist says.
    let pd_free = v + w.cross(&g.translation);
    for (target, pd, wd) in [(target, pd, wd), (Target { pose: None, ..target }, pd_free, w)] {
        step.targets = vec![target];
        let (a, b) = step.write(&mut task, 0.0);
        assert!((&a - &expected_a).amax() < 1e-12, "A = {a}, expected {expected_a}");
        let expected_b = [pd.x, pd.z, wd.x, wd.z];
        for r in 0..4 {
            assert!((b[r] - expected_b[r]).abs() < 1e-12, "row {r}: {} vs {}", b[r], expected_b[r]);
        }
    }
}

/// With no target for its frame (only another frame's) the task writes
/// nothing: the frame is free this step.
#[test]
fn frame_task_without_its_target_writes_nothing() {
    let mut step = seed_step(&["E2", "E3"]);
    let (e2, e3) = (step.model.frame_id("E2").unwrap(), step.model.frame_id("E3").unwrap());
    step.targets = vec![target_near(
        &step,
        e3,
        Twist::new(0.1, 0.0, 0.0, 0.0, 0.2, 0.0),
        Twist::new(0.5, 0.0, 0.0, 0.0, 0.0, 1.0),
    )];
    let (a, b) = step.write(&mut FrameTask::new(&step.model, e2, FrameAxes::Full, 10.0), 0.0);
    assert_eq!(a.amax(), 0.0);
    assert_eq!(b, vec![0.0; 6]);
}

// ---------------------------------------------------------------- relative task

/// Both frames with targets: the wanted relative pose is g_ref,d⁻¹ g_d and
/// its twist Ad(g_ref,d⁻¹)(V_d − V_ref,d); the columns are Ad(g_ref⁻¹) of
/// the joint twists, + for the frame's own joints, − for the reference's.
#[test]
fn relative_task_follows_both_targets() {
    let mut step = seed_step(&[]);
    let (e2, e3) = (step.model.frame_id("E2").unwrap(), step.model.frame_id("E3").unwrap());
    let own = moving_target(&step, e3);
    let reference = other_target(&step, e2);
    // The reference's target first: finding by the wrong frame swaps them.
    step.targets = vec![reference, own];
    let gain = 10.0;
    let mut task = RelativeTask::new(&step.model, e3, e2, gain);
    assert_eq!((task.name(), task.rows(&step.model), task.frame()), ("E3 in E2", 6, Some(e3)));
    let (a, b) = step.write(&mut task, 0.0);

    let inv = step.kin.frame_pose(e2).inverse();
    let rel = inv * *step.kin.frame_pose(e3);
    let (on, on_ref) = (step.model.supports(e3), step.model.supports(e2));
    for id in step.model.joint_ids() {
        let j = id.index();
        let sign = match (on.contains(&id), on_ref.contains(&id)) {
            (true, false) => 1.0,
            (false, true) => -1.0,
            _ => 0.0,
        };
        assert_eq!(task.pattern(&step.model, 0, id), sign != 0.0, "joint {j}");
        let col = inv.act_twist(step.kin.joint_twist(id)) * sign;
        for r in 0..6 {
            assert!((a[(r, j)] - col[r]).abs() < 1e-12, "joint {j} row {r}: {} vs {}", a[(r, j)], col[r]);
        }
    }
    assert!(on.iter().any(|j| on_ref.contains(j)), "a shared trunk, whose columns cancel");
    let inv_ref = reference.pose.unwrap().inverse();
    let wanted_twist = inv_ref.act_twist(&(own.twist - reference.twist));
    let wanted_pose = inv_ref * own.pose.unwrap();
    let v = wanted_twist + (wanted_pose * rel.inverse()).log() * gain;
    for r in 0..6 {
        assert!((b[r] - v[r]).abs() < 1e-12, "row {r}: {} vs {}", b[r], v[r]);
    }
}

// ---------------------------------------------------------------- joint goals

/// Posture: A = I and b = K (q_ref − q); no frame, every row kept, no
/// dynamics.
#[test]
fn posture_pulls_toward_its_reference() {
    let mut step = fork_step();
    step.q = vec![0.5, -0.25, 0.75];
    let mut task = PostureTask { q_ref: vec![1.0, 0.5, -0.25], gain: 2.0 };
    let (a, b) = step.write(&mut task, f64::NAN);
    assert_eq!(a, identity(3));
    assert_eq!(b, vec![1.0, 1.5, -2.0]);
    assert_eq!((task.name(), task.rows(&step.model), task.frame()), ("posture", 3, None));
    assert_eq!((task.kept_rows(&step.model), task.needs()), (None, Needs::default()));
}

/// The start's posture: its first step sets q₀ (b = 0 there), every later
/// step pulls back toward it, b = K (q₀ − q), with A = I.
#[test]
fn start_posture_holds_the_configuration_of_its_first_step() {
    let mut step = fork_step();
    step.q = vec![0.5, -0.25, 0.75];
    let mut task = StartPosture::new(&step.model, 2.0);
    let (a, b) = step.write(&mut task, f64::NAN);
    assert_eq!((a, b), (identity(3), vec![0.0; 3]));
    step.q = vec![1.0, 0.5, -0.25];
    let (a, b) = step.write(&mut task, f64::NAN);
    assert_eq!((a, b), (identity(3), vec![-1.0, -1.5, 2.0]));
    assert_eq!((task.name(), task.rows(&step.model), task.frame()), ("posture", 3, None));
}

/// Joint centring: b = −K (q − mid) for a joint bounded on both sides, and
/// 0 for a joint with an unbounded side.
#[test]
fn joint_centering_leaves_half_bounded_joints_alone() {
    let model = fork([limits(-1.0, 2.0), limits(f64::NEG_INFINITY, 1.0), limits(-1.0, f64::INFINITY)]);
    // On the bounded joint mid = 0.5, so q − mid = 0.5 and b = −4 · 0.5.
    let step = Step::new(model, vec![1.0, 0.5, -0.75], &[]);
    let (a, b) = step.write(&mut JointCentering { gain: 4.0 }, f64::NAN);
    assert_eq!(a, identity(3));
    assert_eq!(b, vec![-2.0, 0.0, 0.0]);
}

/// Least speed asks θ̇ = 0; least acceleration asks the last step's θ̇.
#[test]
fn min_velocity_and_min_acceleration_ask_zero_and_the_last_velocity() {
    let mut step = fork_step();
    step.qd_prev = vec![0.5, -0.25, 0.125];
    let (a, b) = step.write(&mut MinVelocity, f64::NAN);
    assert_eq!((a, b), (identity(3), vec![0.0; 3]));
    let (a, b) = step.write(&mut MinAcceleration, f64::NAN);
    assert_eq!((a, b), (identity(3), vec![0.5, -0.25, 0.125]));
}

/// Manipulability: b = K ∇w / w of the frame with the smallest w.
#[test]
fn manipulability_follows_the_log_gradient_of_the_weakest_frame() {
    let step = seed_step(&[]);
    let frames = vec![step.model.frame_id("E2").unwrap(), step.model.frame_id("E3").unwrap()];
    let w: Vec<f64> = frames.iter().map(|&f| manipulability(&step.model, &step.kin, f)).collect();
    let weakest = if w[0] < w[1] { 0 } else { 1 };
    assert!(w[weakest] > 0.0 && (w[weakest] - 1.0).abs() > 0.1, "w = {w:?}");
    let mut grad = vec![0.0; step.model.nq()];
    manipulability_gradient_into(&step.model, &step.kin, frames[weakest], &mut grad);
    let gain = 0.5;
    let (a, b) = step.write(&mut Manipulability::new(&step.model, frames, gain), f64::NAN);
    assert_eq!(a, identity(step.model.nq()));
    for (j, (b, g)) in b.iter().zip(&grad).enumerate() {
        let expected = gain * g / w[weakest];
        assert!((b - expected).abs() <= 1e-12 * (1.0 + expected.abs()), "joint {j}: {b} vs {expected}");
    }
    assert!(grad.iter().any(|g| g.abs() > 1e-3), "a gradient to follow");
}

/// Clearance: b = K Σ ∇d_p (d_i − d_p)/(d_i − d_s) over the near pairs.
#[test]
fn clearance_objective_weights_each_near_pair_by_its_depth_in_influence() {
    let mut step = fork_step();
    let sphere = |x: f64, y: f64| Shape::Sphere { center: Vector3::new(x, y, 0.0), radius: 0.125 };
    let bodies = vec![
        Body { name: "tip".into(), joint: Some(JointId::new(2)), shape: sphere(1.0, 0.0) },
        Body { name: "ahead".into(), joint: None, shape: sphere(1.5, 0.0) },
        Body { name: "beside".into(), joint: None, shape: sphere(1.0, 0.625) },
    ];
    let settings = ClearanceSettings { influence: 0.5, safety: 0.125, speed: 0.25, max_dampers: 8 };
    step.clearance = Clearance::new(&step.model, World { bodies, settings, ..World::default() });
    step.clearance.update(&step.model, &step.kin);
    let near = step.clearance.near();
    assert_eq!(near.len(), 2);
    let gain = 3.0;
    let (a, b) = step.write(&mut ClearanceObjective { gain }, f64::NAN);
    assert_eq!(a, identity(3));
    for (j, b) in b.iter().enumerate() {
        let expected: f64 = near
            .iter()
            .enumerate()
            .map(|(i, n)| gain * (0.5 - n.proximity.distance) / (0.5 - 0.125) * step.clearance.gradient[(i, j)])
            .sum();
        assert!((b - expected).abs() < 1e-12, "joint {j}: {b} vs {expected}");
    }
    let depth = |i: usize| near[i].proximity.distance;
    assert!((depth(0) - depth(1)).abs() > 0.1, "two pairs at different depths");
    assert!((0..2).all(|i| step.clearance.gradient[(i, 2)].abs() > 0.1), "joint 2 moves the tip toward both");
}

// ---------------------------------------------------------------- the directional form

/// Directional: the level asks θ̇ ≈ g in full, under the goal's name, and
/// keeps one row, ĝ.
#[test]
fn directional_goal_asks_g_and_keeps_its_direction() {
    let step = fork_step();
    let mut task = Directional::new(&step.model, Fixed(vec![0.75, 0.0, -1.0]));
    let (a, b) = step.write(&mut task, f64::NAN);
    assert_eq!((a, b), (identity(3), vec![0.75, 0.0, -1.0]));
    assert_eq!((task.name(), task.rows(&step.model), task.kept_rows(&step.model)), ("fixed", 3, Some(1)));
    assert!(task.pattern(&step.model, 1, JointId::new(1)) && !task.pattern(&step.model, 0, JointId::new(1)));
    let kept = kept_row(&step, &[0.75, 0.0, -1.0]);
    let expected = [0.6, 0.0, -0.8];
    for j in 0..3 {
        assert!((kept[j] - expected[j]).abs() < 1e-15, "{kept:?}");
    }
}

/// A zero or non-finite g has no direction: nothing is kept.
#[test]
fn directional_goal_without_a_direction_keeps_nothing() {
    let step = fork_step();
    assert_eq!(kept_row(&step, &[0.0; 3]), vec![0.0; 3]);
    assert_eq!(kept_row(&step, &[f64::INFINITY, 1.0, 0.0]), vec![0.0; 3]);
}

/// The full forms keep every row.
#[test]
fn full_joint_goals_keep_every_row() {
    let model = fork([limits(-1.0, 1.0); 3]);
    assert_eq!(MinVelocity.kept_rows(&model), None);
    assert_eq!(MinVelocity.frame(), None);
    assert!(MinVelocity.pattern(&model, 2, JointId::new(2)) && !MinVelocity.pattern(&model, 2, JointId::new(1)));
}

// ---------------------------------------------------------------- dynamics tasks

/// Least torque: τ = M (θ̇ − θ̇_prev)/dt + h ≈ 0, so A = M/dt and
/// b = M θ̇_prev/dt − h; its pattern is M's, the joints on one path.
#[test]
fn min_torque_rows_are_the_torque_of_the_step() {
    let mut step = fork_step();
    step.mass = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, -0.25, 0.5, 1.0, 0.0, -0.25, 0.0, 0.75]);
    step.qd_prev = vec![0.5, -0.25, 1.0];
    step.bias = vec![1.5, -0.75, 0.125];
    step.dt = 0.25;
    let mut task = MinTorque;
    let (a, b) = step.write(&mut task, f64::NAN);
    assert_eq!(a, &step.mass * 4.0);
    // M θ̇_prev = (0.625, 0, 0.625).
    assert_eq!(b, vec![1.0, 0.75, 2.375]);
    assert_eq!((task.name(), task.rows(&step.model)), ("torque", 3));
    assert_eq!(task.needs(), Needs { dynamics: true, mass_factor: false });
    let pattern: Vec<bool> = (0..9).map(|k| task.pattern(&step.model, k / 3, JointId::new(k % 3))).collect();
    assert_eq!(pattern, [true, true, true, true, true, false, true, false, true]);
}

/// Least kinetic energy: A = Lᵀ (upper triangular), b = 0.
#[test]
fn min_kinetic_energy_rows_are_the_transposed_factor() {
    let mut step = fork_step();
    let l = [[1.5, 0.0, 0.0], [0.5, 1.0, 0.0], [-0.25, 0.125, 0.75]];
    step.mass_factor = Mat::from_fn(3, 3, |i, j| l[i][j]);
    let mut task = MinKineticEnergy;
    let (a, b) = step.write(&mut task, f64::NAN);
    assert_eq!(a, DMatrix::from_fn(3, 3, |i, j| l[j][i]));
    assert_eq!(b, vec![0.0; 3]);
    assert_eq!((task.name(), task.rows(&step.model)), ("kinetic_energy", 3));
    assert_eq!(task.needs(), Needs { dynamics: true, mass_factor: true });
    let pattern: Vec<bool> = (0..9).map(|k| task.pattern(&step.model, k / 3, JointId::new(k % 3))).collect();
    assert_eq!(pattern, [true, true, true, false, true, true, false, false, true]);
}
