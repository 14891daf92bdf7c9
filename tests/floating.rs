//! A floating base (six coordinates of the base's pose before every joint),
//! the robot's momentum and centre of mass: the kinematics against the
//! fixed robot carried by the base's pose in closed form, the momentum
//! matrix against the links' momenta from finite differences of their poses,
//! the centre of mass's Jacobian against finite differences, the base's rows
//! of the mass matrix against the momentum (CRBA against its own
//! definition), and a free-flying robot whose QP holds its momentum against
//! the generalized Jacobian of Umetani and Yoshida.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Rotation3, Vector3, Vector6};
use trident::dynamics::{center_of_mass, mass_matrix_into, DynData, Momentum};
use trident::math::so3;
use trident::model::reroot;
use trident::resolve::qp::{FrameAxes, FrameTask, HoldCenterOfMass, HoldMomentum, MinVelocity, Task};
use trident::{
    forward_kinematics, FloatingBase, FrameDef, FrameId, Inertia, JointDef, JointId, JointKind, KinData, LevelSpec,
    Limits, MimicDef, Model, ModelBuilder, ModelError, QpResolver, QpSettings, Resolver, Screw, Se3, State, Status,
    Target, Twist,
};

/// Central differences' step and tolerance (relative to 1 + the scale).
const EPS: f64 = 1e-6;
const FD_TOL: f64 = 1e-6;

fn rigid(mass: f64, com: Vector3<f64>, moments: [f64; 3]) -> Inertia {
    Inertia { mass, com, rotational: Matrix3::from_diagonal(&Vector3::from(moments)) }
}

/// Two three-joint arms on a 100 kg body, each with a tool frame, mounted
/// on joint `base` (`None`: on the world), as is the deck frame.
fn arms(base: Option<&str>) -> ModelBuilder {
    let limits = Limits { lower: -3.0, upper: 3.0, velocity: 2.0, acceleration: None };
    let mut builder = ModelBuilder::new("two arms");
    for (side, y) in [("l", 0.4), ("r", -0.4)] {
        let axes = [Vector3::z(), Vector3::y(), Vector3::y()];
        for (k, axis) in axes.iter().enumerate() {
            let point = Vector3::new(0.3 * k as f64, y, 0.5);
            builder = builder.joint(JointDef {
                name: format!("{side}{k}"),
                kind: JointKind::Revolute,
                parent: if k > 0 { Some(format!("{side}{}", k - 1)) } else { base.map(Into::into) },
                screw: Screw::Axis { axis: *axis, point },
                limits,
                inertia: rigid(8.0 - 2.0 * k as f64, point + Vector3::new(0.15, 0.02, 0.01), [0.1, 0.2, 0.15]),
                armature: 0.0,
            });
        }
        builder = builder.frame(FrameDef {
            name: format!("tool_{side}"),
            joint: Some(format!("{side}2")),
            pose0: Se3::from_translation(Vector3::new(0.9, y, 0.5)),
        });
    }
    builder.frame(FrameDef {
        name: "deck".into(),
        joint: base.map(Into::into),
        pose0: Se3::from_translation(Vector3::new(0.0, 0.0, 0.5)),
    })
}

fn body() -> Inertia {
    rigid(100.0, Vector3::new(0.05, 0.0, 0.2), [8.0, 10.0, 12.0])
}

/// The base frame of the floating model: turned and moved, so that the
/// coordinates' axes are not the space frame's.
fn base_frame() -> Se3 {
    Se3::new(*Rotation3::from_euler_angles(0.3, -0.2, 0.9).matrix(), Vector3::new(0.2, -0.1, 0.3))
}

fn floating() -> Model {
    arms(Some("base_roll"))
        .floating_base(FloatingBase::new("base", base_frame(), body(), 1.0, 1.0))
        .build()
        .expect("valid model")
}

/// A reproducible configuration: base coordinates (pitch within its
/// limits) and arm angles.
fn configuration(k: usize) -> Vec<f64> {
    (0..12).map(|i| (0.37 * (k * 12 + i) as f64 + 0.11).sin() * if i == 4 { 1.2 } else { 1.5 }).collect()
}

fn velocity(k: usize) -> Vec<f64> {
    (0..12).map(|i| (0.53 * (k * 12 + i) as f64 + 0.7).cos()).collect()
}

#[test]
fn the_base_comes_first_and_carries_what_the_base_carried() {
    let model = floating();
    assert_eq!(model.floating_base(), Some(0..6));
    assert_eq!(model.nq(), 12);
    let names: Vec<&str> = model.joints().iter().take(6).map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["base_x", "base_y", "base_z", "base_yaw", "base_pitch", "base_roll"]);
    for k in 0..6 {
        let j = JointId::new(k);
        assert_eq!(model.joint(j).parent, k.checked_sub(1).map(JointId::new));
        let kind = if k < 3 { JointKind::Prismatic } else { JointKind::Revolute };
        assert_eq!(model.joint(j).kind, kind);
    }
    assert_eq!(model.joint(JointId::new(5)).inertia, body());
    let l0 = model.joint_id("l0").unwrap();
    assert_eq!(model.joint(l0).parent, Some(JointId::new(5)));
    assert_eq!(model.frame(model.frame_id("deck").unwrap()).joint, Some(JointId::new(5)));
    let pitch = model.joint(JointId::new(4)).limits;
    assert_eq!((pitch.lower, pitch.upper), (-FloatingBase::PITCH_LIMIT, FloatingBase::PITCH_LIMIT));
    assert_eq!(model.joint(JointId::new(0)).limits.lower, f64::NEG_INFINITY);
    assert_eq!(arms(None).build().unwrap().floating_base(), None);
    // What names no parent stays on the world, as a scene's fixed parts do.
    let base = FloatingBase::new("base", Se3::identity(), body(), 1.0, 1.0);
    assert_eq!(base.carrier(), "base_roll");
    let scene = arms(None).floating_base(base).build().unwrap();
    assert_eq!(scene.joint(scene.joint_id("l0").unwrap()).parent, None);
    assert_eq!(scene.frame(scene.frame_id("deck").unwrap()).joint, None);
    // A floating body alone is a model of six joints.
    let alone = ModelBuilder::new("alone").floating_base(FloatingBase::new("b", Se3::identity(), body(), 1.0, 1.0));
    assert_eq!(alone.build().unwrap().nq(), 6);
    assert!(matches!(ModelBuilder::new("none").build(), Err(ModelError::Empty)));
}

#[test]
fn a_floating_model_is_not_rerooted_and_its_base_does_not_mimic() {
    let model = floating();
    let err = reroot(&model, &[0.0; 12], FrameId::new(0)).expect_err("refused");
    assert!(matches!(err, ModelError::FloatingBase { .. }), "{err}");
    let mimic = MimicDef { joint: "base_yaw".into(), leader: "l0".into(), multiplier: 1.0, offset: 0.0 };
    let base = FloatingBase::new("base", Se3::identity(), body(), 1.0, 1.0);
    let err = arms(Some("base_roll")).floating_base(base).mimic(mimic).build();
    assert!(matches!(err, Err(ModelError::Mimic { ref joint, .. }) if joint == "base_yaw"), "{err:?}");
}

/// Every frame of the floating robot is the fixed robot's frame carried by
/// the base's pose: frame · (x, y, z) · R_z R_y R_x · frame⁻¹.
#[test]
fn kinematics_is_the_fixed_robot_carried_by_the_base_pose() {
    let (model, fixed) = (floating(), arms(None).build().unwrap());
    let (mut kin, mut fixed_kin) = (KinData::new(&model), KinData::new(&fixed));
    for k in 0..20 {
        let q = configuration(k);
        forward_kinematics(&model, &mut kin, &q);
        forward_kinematics(&fixed, &mut fixed_kin, &q[6..]);
        let [x, y, z, yaw, pitch, roll] = [q[0], q[1], q[2], q[3], q[4], q[5]];
        let turn = *Rotation3::from_euler_angles(roll, pitch, yaw).matrix(); // R_z(yaw) R_y(pitch) R_x(roll)
        let carried = base_frame() * Se3::new(turn, Vector3::new(x, y, z)) * base_frame().inverse();
        for (f, frame) in fixed.frame_ids().zip(fixed.frames()) {
            let g = kin.frame_pose(model.frame_id(&frame.name).unwrap());
            let want = carried * *fixed_kin.frame_pose(f);
            assert!((g.to_matrix() - want.to_matrix()).abs().max() < 1e-12, "frame {} at case {k}", frame.name);
        }
    }
}

/// The momentum of every link from its pose's central difference along q̇:
/// m ċ linear, and m c × ċ + R I Rᵀ ω about the space origin.
fn momentum_by_differences(model: &Model, q: &[f64], qd: &[f64]) -> Vector6<f64> {
    let moved = |s: f64| {
        let q: Vec<f64> = q.iter().zip(qd).map(|(q, v)| q + s * v).collect();
        let mut kin = KinData::new(model);
        forward_kinematics(model, &mut kin, &q);
        kin
    };
    let (ahead, behind, here) = (moved(EPS), moved(-EPS), moved(0.0));
    let mut h = Vector6::zeros();
    for (j, joint) in model.tree_joint_ids().zip(model.tree_joints()) {
        let i = &joint.inertia;
        let com = |kin: &KinData| kin.joint_prefix(j).transform_point(&i.com);
        let c_dot = (com(&ahead) - com(&behind)) / (2.0 * EPS);
        let turn = ahead.joint_prefix(j).rotation * behind.joint_prefix(j).rotation.transpose();
        let omega = so3::log(&turn) / (2.0 * EPS);
        let r = here.joint_prefix(j).rotation;
        let linear = c_dot * i.mass;
        let angular = com(&here).cross(&linear) + r * i.rotational * r.transpose() * omega;
        h += Vector6::new(linear.x, linear.y, linear.z, angular.x, angular.y, angular.z);
    }
    h
}

#[test]
fn the_momentum_matrix_is_the_links_momentum() {
    let model = floating();
    let (mut kin, mut momentum) = (KinData::new(&model), Momentum::new(&model));
    assert_eq!(momentum.mass(), 100.0 + 2.0 * (8.0 + 6.0 + 4.0));
    for k in 0..20 {
        let (q, qd) = (configuration(k), velocity(k));
        forward_kinematics(&model, &mut kin, &q);
        momentum.update(&model, &kin);
        let h = momentum.matrix() * DVector::from_column_slice(&qd);
        let want = momentum_by_differences(&model, &q, &qd);
        assert!((h - want).abs().max() < FD_TOL * (1.0 + want.abs().max()), "case {k}: {h} against {want}");
    }
}

/// The same with mimic joints (the gripper fixture, multipliers −1 and
/// −1.5): a follower's link moves with its leader's coordinate, times the
/// multiplier, on a fixed base under gravity.
#[cfg(feature = "problem")]
#[test]
fn the_momentum_matrix_of_a_mimic_gripper_is_its_links_momentum() {
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/urdf/gripper.urdf");
    let model = trident::load_urdf(urdf, &trident::UrdfOptions::default()).unwrap().model;
    assert_eq!(model.followers().len(), 2);
    let (mut kin, mut momentum) = (KinData::new(&model), Momentum::new(&model));
    for k in 0..10 {
        let q: Vec<f64> = (0..model.nq()).map(|i| 0.02 + 0.1 * ((k * 7 + i) as f64).sin()).collect();
        let qd: Vec<f64> = (0..model.nq()).map(|i| ((k * 3 + i) as f64).cos()).collect();
        forward_kinematics(&model, &mut kin, &q);
        momentum.update(&model, &kin);
        let h = momentum.matrix() * DVector::from_column_slice(&qd);
        let want = momentum_by_differences(&model, &q, &qd);
        assert!((h - want).abs().max() < FD_TOL * (1.0 + want.abs().max()), "case {k}: {h} against {want}");
    }
}

#[test]
fn the_com_jacobian_is_the_derivative_of_the_com() {
    let model = floating();
    let (mut kin, mut momentum) = (KinData::new(&model), Momentum::new(&model));
    let com_at = |q: &[f64]| {
        let mut kin = KinData::new(&model);
        forward_kinematics(&model, &mut kin, q);
        center_of_mass(&model, &kin).unwrap()
    };
    for k in 0..20 {
        let (q, qd) = (configuration(k), velocity(k));
        forward_kinematics(&model, &mut kin, &q);
        momentum.update(&model, &kin);
        let rate = momentum.matrix().fixed_rows::<3>(0) * DVector::from_column_slice(&qd) / momentum.mass();
        let step = |s: f64| q.iter().zip(&qd).map(|(q, v)| q + s * v).collect::<Vec<_>>();
        let want = (com_at(&step(EPS)) - com_at(&step(-EPS))) / (2.0 * EPS);
        assert!((rate - want).norm() < FD_TOL * (1.0 + want.norm()), "case {k}");
    }
    // The centre of mass itself: the links' masses at their centres.
    forward_kinematics(&model, &mut kin, &[0.0; 12]);
    let weighted = model.tree_joints().iter().map(|j| j.inertia.com * j.inertia.mass).sum::<Vector3<f64>>();
    let total = model.tree_joints().iter().map(|j| j.inertia.mass).sum::<f64>();
    assert!((center_of_mass(&model, &kin).unwrap() - weighted / total).norm() < 1e-15);
    let massless = ModelBuilder::new("massless")
        .joint(JointDef {
            name: "j".into(),
            kind: JointKind::Revolute,
            parent: None,
            screw: Screw::Axis { axis: Vector3::z(), point: Vector3::zeros() },
            limits: Limits { lower: -1.0, upper: 1.0, velocity: 1.0, acceleration: None },
            inertia: Inertia::zero(),
            armature: 0.0,
        })
        .build()
        .unwrap();
    assert_eq!(center_of_mass(&massless, &KinData::new(&massless)), None);
    assert!(HoldCenterOfMass::new(&massless, 1.0).is_none());
}

/// A joint's row of M q̇ is its generalized momentum: its twist against
/// the momentum of what it carries, which for a base coordinate is the
/// whole robot. So M's first six rows are ξ_kᵀ A.
#[test]
fn the_base_rows_of_the_mass_matrix_are_the_momentum() {
    let model = floating();
    let (mut kin, mut momentum, mut data) = (KinData::new(&model), Momentum::new(&model), DynData::new(&model));
    let mut m = DMatrix::zeros(12, 12);
    for k in 0..20 {
        let q = configuration(k);
        forward_kinematics(&model, &mut kin, &q);
        momentum.update(&model, &kin);
        mass_matrix_into(&model, &mut data, &q, &mut m);
        for b in 0..6 {
            let row = kin.joint_twist(JointId::new(b)).transpose() * momentum.matrix();
            let scale = 1.0 + m.row(b).abs().max();
            assert!((m.row(b) - row).abs().max() < 1e-10 * scale, "row {b} at case {k}");
        }
    }
}

/// In orbit, from rest, with the momentum held at level 1 and a tool
/// moving at level 2: each step's base rates are those of the generalized
/// Jacobian, q̇_b = −A_b⁻¹ A_a q̇_a, and the momentum is zero. The centre
/// of mass then moves only by the explicit Euler step's error: halving dt
/// halves its drift.
#[test]
fn a_free_flying_robot_holds_its_momentum() {
    let (coarse, fine) = (free_flight(0.01), free_flight(0.005));
    assert!(coarse < 1e-5, "the centre of mass drifted {coarse} m");
    assert!((1.8..2.2).contains(&(coarse / fine)), "drift {coarse} m at dt = 0.01 s, {fine} m at 0.005 s");
}

/// The tool's centre slides 5 cm along x in 1 s, steps of `dt`: how far the centre
/// of mass drifts (m), after every step's momentum and base rates checked.
fn free_flight(dt: f64) -> f64 {
    let model = floating();
    let tool = model.frame_id("tool_l").unwrap();
    // The tool's position: with the base's six rates spent on the momentum,
    // the two arms' six joints could not turn it as well.
    let position = FrameAxes::Axes { position: [true; 3], orientation: [false; 3] };
    let levels = vec![
        LevelSpec::new(vec![Box::new(HoldMomentum::new(&model)) as Box<dyn Task>]),
        LevelSpec::new(vec![Box::new(FrameTask::new(&model, tool, position, 5.0))]),
        LevelSpec::new(vec![Box::new(MinVelocity)]),
    ];
    let mut qp = QpResolver::new(&model, levels, QpSettings::default()).expect("valid QP");
    let mut q = configuration(3);
    q[..6].fill(0.0);
    let mut state = State::at_rest(q);
    let (mut kin, mut momentum) = (KinData::new(&model), Momentum::new(&model));
    forward_kinematics(&model, &mut kin, &state.q);
    let (start, com0) = (*kin.frame_pose(tool), center_of_mass(&model, &kin).unwrap());
    let steps = (1.0 / dt).round() as usize;
    for step in 0..steps {
        let t = (step + 1) as f64 * dt;
        let pose = Se3::new(start.rotation, start.translation + Vector3::x() * 0.05 * t);
        // A translation's spatial twist is (ṗ, 0).
        let targets = [Target { frame: tool, twist: Twist::new(0.05, 0.0, 0.0, 0.0, 0.0, 0.0), pose: Some(pose) }];
        let result = qp.step(&model, &state, &targets, dt);
        assert_eq!(result.status, Status::Solved, "step {step}");
        forward_kinematics(&model, &mut kin, &state.q);
        momentum.update(&model, &kin);
        let a = momentum.matrix();
        let qd = DVector::from_column_slice(&result.qd);
        let h = a * &qd;
        assert!(h.abs().max() < 1e-9 * (1.0 + a.abs().max() * qd.abs().max()), "step {step}: momentum {h}");
        let a_base = Matrix6::from_fn(|r, c| a[(r, c)]);
        let arm = DVector::from_column_slice(&result.qd[6..]);
        let reaction = -a_base.lu().solve(&(a.columns(6, 6) * arm)).expect("the base's momentum matrix is regular");
        let base = Vector6::from_column_slice(&result.qd[..6]);
        assert!((base - reaction).abs().max() < 1e-9 * (1.0 + reaction.abs().max()), "step {step}: base {base}");
        for (x, v) in state.q.iter_mut().zip(&result.qd) {
            *x += v * dt;
        }
        state.qd.copy_from_slice(&result.qd);
    }
    forward_kinematics(&model, &mut kin, &state.q);
    let moved = state.q[..6].iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(moved > 1e-3, "the base moves in reaction: {:?}", &state.q[..6]);
    let tool_err = (kin.frame_pose(tool).translation - (start.translation + Vector3::x() * 0.05)).norm();
    assert!(tool_err < 1e-3, "the tool is {tool_err} m from the end of its line");
    (center_of_mass(&model, &kin).unwrap() - com0).norm()
}

/// The centre of mass held at level 1 (gain 1/s) while a tool reaches 4 cm
/// at level 2: every step's rows are J_c q̇ = K (c₀ − c), the centre of mass
/// ends within the Euler step's error of where it started, and the tool
/// still gets there.
#[test]
fn the_centre_of_mass_is_held_while_a_tool_reaches() {
    let model = floating();
    let tool = model.frame_id("tool_r").unwrap();
    let position = FrameAxes::Axes { position: [true; 3], orientation: [false; 3] };
    let levels = vec![
        LevelSpec::new(vec![Box::new(HoldCenterOfMass::new(&model, 1.0).unwrap()) as Box<dyn Task>]),
        LevelSpec::new(vec![Box::new(FrameTask::new(&model, tool, position, 5.0))]),
        LevelSpec::new(vec![Box::new(MinVelocity)]),
    ];
    let mut qp = QpResolver::new(&model, levels, QpSettings::default()).expect("valid QP");
    let mut state = State::at_rest(configuration(5));
    let (mut kin, mut momentum) = (KinData::new(&model), Momentum::new(&model));
    forward_kinematics(&model, &mut kin, &state.q);
    let (start, com0) = (kin.frame_pose(tool).translation, center_of_mass(&model, &kin).unwrap());
    let dt = 0.01;
    for step in 0..100 {
        let t = (step + 1) as f64 * dt;
        let pose = Se3::new(kin.frame_pose(tool).rotation, start + Vector3::z() * 0.04 * t);
        let targets = [Target { frame: tool, twist: Twist::new(0.0, 0.0, 0.04, 0.0, 0.0, 0.0), pose: Some(pose) }];
        let result = qp.step(&model, &state, &targets, dt);
        assert_eq!(result.status, Status::Solved, "step {step}");
        momentum.update(&model, &kin);
        let c = center_of_mass(&model, &kin).unwrap();
        let rate = momentum.matrix().fixed_rows::<3>(0) * DVector::from_column_slice(&result.qd) / momentum.mass();
        assert!((rate - (com0 - c)).norm() < 1e-9, "step {step}: the centre of mass moves at {rate}");
        for (x, v) in state.q.iter_mut().zip(&result.qd) {
            *x += v * dt;
        }
        state.qd.copy_from_slice(&result.qd);
        forward_kinematics(&model, &mut kin, &state.q);
    }
    let drift = (center_of_mass(&model, &kin).unwrap() - com0).norm();
    assert!(drift < 1e-5, "the centre of mass drifted {drift} m");
    let reach = (kin.frame_pose(tool).translation - (start + Vector3::z() * 0.04)).norm();
    assert!(reach < 1e-3, "the tool is {reach} m short");
}

/// A variable moves mass when its link or one below it has some: a massless
/// tip is no column of the momentum matrix's pattern, a massless link
/// carrying a massive one is.
#[test]
fn only_joints_that_move_mass_are_in_the_momentum_pattern() {
    let limits = Limits { lower: -1.0, upper: 1.0, velocity: 1.0, acceleration: None };
    let joint = |name: &str, parent: Option<&str>, mass: f64| JointDef {
        name: name.into(),
        kind: JointKind::Revolute,
        parent: parent.map(Into::into),
        screw: Screw::Axis { axis: Vector3::z(), point: Vector3::zeros() },
        limits,
        inertia: rigid(mass, Vector3::x(), [0.1, 0.1, 0.1]),
        armature: 0.0,
    };
    let model = ModelBuilder::new("chain")
        .joint(joint("a", None, 0.0))
        .joint(joint("b", Some("a"), 2.0))
        .joint(joint("tip", Some("b"), 0.0))
        .build()
        .unwrap();
    let momentum = Momentum::new(&model);
    let moves: Vec<bool> = (0..3).map(|k| momentum.moves_mass(JointId::new(k))).collect();
    assert_eq!(moves, [true, true, false]);
    let hold = HoldMomentum::new(&model);
    assert!((0..6).all(|r| hold.pattern(&model, r, JointId::new(1)) && !hold.pattern(&model, r, JointId::new(2))));
    let com = HoldCenterOfMass::new(&model, 1.0).unwrap();
    assert!((0..3).all(|r| com.pattern(&model, r, JointId::new(0)) && !com.pattern(&model, r, JointId::new(2))));
    // Their names in reports, as problem files write them.
    assert_eq!((hold.name(), com.name(), hold.rows(&model), com.rows(&model)), ("momentum", "com", 6, 3));
}
