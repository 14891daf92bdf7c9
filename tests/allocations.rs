//! Nothing on the per-step path allocates once its workspace is made: a
//! counting global allocator proves it.

#![cfg(feature = "cli")]

mod common;
mod counting;

use common::seed_robot_at_start;
use counting::allocations;
use nalgebra::{Matrix3xX, Matrix6xX};
use trident::kinematics::{
    body_jacobian_into, manipulability_gradient_into, point_jacobian_into, spatial_jacobian_into,
};
use trident::{
    forward_kinematics, FrameId, JointId, KinData, ResolvedRateSettings, Resolver, StackedJacobian, State, Target,
    Twist, Unified, WristPartitioned,
};

#[test]
fn the_counter_sees_an_allocation() {
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 10]))) >= 1);
}

#[test]
fn kinematics_does_not_allocate() {
    let (model, frames, q) = seed_robot_at_start();
    let mut data = KinData::new(&model);
    let mut j6 = Matrix6xX::zeros(model.nq());
    let mut j3 = Matrix3xX::zeros(model.nq());
    let mut grad = vec![0.0; model.nq()];
    let mut stacked = StackedJacobian::new(&model, &frames);
    let n = allocations(|| {
        for _ in 0..10 {
            forward_kinematics(&model, &mut data, &q);
            for &f in &frames {
                spatial_jacobian_into(&model, &data, f, &mut j6);
                body_jacobian_into(&model, &data, f, &mut j6);
                point_jacobian_into(&model, &data, f, &mut j3);
                manipulability_gradient_into(&model, &data, f, &mut grad);
            }
            stacked.update(&data);
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn resolver_steps_do_not_allocate() {
    let (model, frames, q) = seed_robot_at_start();
    let mut data = KinData::new(&model);
    forward_kinematics(&model, &mut data, &q);
    let targets: Vec<Target> = frames
        .iter()
        .map(|&f| Target {
            frame: f,
            twist: Twist::new(0.01, 0.0, -0.01, 0.0, 0.05, 0.0),
            pose: Some(*data.frame_pose(f)),
        })
        .collect();
    let state = State::at_rest(q);
    let mut resolvers: Vec<Box<dyn Resolver>> = vec![
        Box::new(Unified::new(&model, &frames, ResolvedRateSettings::default())),
        Box::new(WristPartitioned::new(&model, &frames, ResolvedRateSettings::default()).unwrap()),
    ];
    for r in &mut resolvers {
        r.step(&model, &state, &targets, 0.01); // warm-up
        let n = allocations(|| {
            for _ in 0..10 {
                assert!(r.step(&model, &state, &targets, 0.01).status.is_solved());
            }
        });
        assert_eq!(n, 0, "{} allocated", r.name());
    }
}

#[test]
fn qp_steps_do_not_allocate() {
    use trident::resolve::qp::{FrameAxes, FrameTask, JointCentering, LevelOutcome, MinTorque, MinVelocity, Task};
    use trident::{LevelSpec, QpResolver, QpSettings, QpSolver};
    let (model, frames, q) = seed_robot_at_start();
    let tracking = || -> Vec<Box<dyn Task>> {
        frames.iter().map(|&f| Box::new(FrameTask::new(&model, f, FrameAxes::Full, 10.0)) as Box<dyn Task>).collect()
    };
    let ranked_levels = || {
        vec![
            LevelSpec::new(tracking()),
            LevelSpec::new(vec![Box::new(MinTorque)]),
            LevelSpec::new(vec![Box::new(JointCentering { gain: 1.0 })]),
            LevelSpec::new(vec![Box::new(MinVelocity)]),
        ]
    };
    let state = State::at_rest(q.clone());
    // A warm-up step at rest toward targets of `speed`, then five more
    // counted: whether the warm-up took the active-set method, the
    // allocations and the clarabel solves.
    let steady = |qp: &mut QpResolver, speed: f64| {
        let targets: Vec<Target> =
            frames.iter().map(|&f| Target { frame: f, twist: Twist::from_element(speed), pose: None }).collect();
        qp.step(&model, &state, &targets, 0.01);
        let active_set = qp.report().levels.iter().any(|l| l.outcome == LevelOutcome::ActiveSet);
        let mut solves = 0;
        let n = allocations(|| {
            for _ in 0..5 {
                qp.step(&model, &state, &targets, 0.01);
                let levels = &qp.report().levels;
                solves += levels.iter().filter(|l| matches!(l.outcome, LevelOutcome::Clarabel(_))).count();
            }
        });
        (active_set, n, solves)
    };
    let mut ranked = QpResolver::new(&model, ranked_levels(), QpSettings::default()).unwrap();
    let mut plain = QpResolver::new(&model, vec![LevelSpec::new(tracking())], QpSettings::default()).unwrap();
    // Slow targets and tracking alone take the dense path; the ranked goals
    // push joints against their acceleration bounds, so the active-set
    // method solves, from the last step's face and (no warm start) from the
    // cascade clamped.
    let cold = QpSettings { warm_start: false, ..QpSettings::default() };
    let mut cold = QpResolver::new(&model, ranked_levels(), cold).unwrap();
    for (ranked_goals, speed, binds) in [(false, 0.001, false), (true, 0.001, true), (true, 1.0, true)] {
        let qp = if ranked_goals { &mut ranked } else { &mut plain };
        let (active_set, n, solves) = steady(qp, speed);
        assert_eq!((active_set, solves), (binds, 0), "speed {speed}");
        assert_eq!(n, 0, "the QP step allocated (speed {speed})");
    }
    let (active_set, n, _) = steady(&mut cold, 1.0);
    assert!(active_set && n == 0, "without the warm start the QP step allocated {n} times");
    // clarabel, the last resort: version 0.11 rebuilds the nested maps of
    // its internal timers in every solve (up to three small allocations, not
    // avoidable through its API); everything trident owns allocates nothing.
    let reference = QpSettings { solver: QpSolver::Clarabel, ..QpSettings::default() };
    let mut reference = QpResolver::new(&model, ranked_levels(), reference).unwrap();
    let (_, n, solves) = steady(&mut reference, 1.0);
    assert!(solves > 0 && n <= 3 * solves, "the QP step allocated {n} times in {solves} clarabel solves");
    // A free joint adds its dynamics rows (M and h every step), and nothing
    // that allocates.
    plain.release(&model, JointId::new(4), 0.1).unwrap();
    for (speed, binds) in [(1e-5, false), (1.0, true)] {
        let (active_set, n, solves) = steady(&mut plain, speed);
        assert_eq!((active_set, solves), (binds, 0), "speed {speed}");
        assert_eq!(n, 0, "with a free joint the QP step allocated {n} times");
    }
}

/// Memory follows the pairs in influence, not the scene: the seed robot
/// among 20,000 balls (a few within reach, most far away) builds its QP and
/// steps in well under 200 MB, and a step allocates nothing.
#[test]
fn a_qp_among_twenty_thousand_obstacles_stays_small() {
    use counting::peak_bytes;
    use nalgebra::Vector3;
    use trident::geometry::Body;
    use trident::geometry::Shape;
    use trident::resolve::qp::{FrameAxes, FrameTask, MinVelocity, Task};
    use trident::{forward_kinematics, KinData, LevelSpec, QpResolver, QpSettings};
    let problem = common::seed_problem();
    let (model, frames, q) = seed_robot_at_start();
    let mut kin = KinData::new(&model);
    forward_kinematics(&model, &mut kin, &q);
    let mut world = problem.world.clone();
    let mut rng = common::Lcg(77);
    for k in 0..20_000 {
        // Every thousandth within 0.2 m of a tool, the rest anywhere in a 40 m cube.
        let center = if k % 1000 == 0 {
            let tip = kin.frame_pose(frames[k / 1000 % 2]).translation;
            tip + Vector3::new(rng.next(), rng.next(), rng.next()).normalize() * 0.2
        } else {
            Vector3::new(rng.next(), rng.next(), rng.next()) * 20.0 + Vector3::new(0.0, 0.0, 25.0)
        };
        world.bodies.push(Body {
            name: format!("ball{k}"),
            joint: None,
            shape: Shape::Sphere { center, radius: 0.05 },
        });
    }
    let targets: Vec<Target> =
        frames.iter().map(|&f| Target { frame: f, twist: Twist::from_element(0.05), pose: None }).collect();
    let state = State::at_rest(q.clone());
    let (bytes, mut qp) = peak_bytes(|| {
        let tracking: Vec<Box<dyn Task>> = frames
            .iter()
            .map(|&f| Box::new(FrameTask::new(&model, f, FrameAxes::Full, 10.0)) as Box<dyn Task>)
            .collect();
        let levels = vec![LevelSpec::new(tracking), LevelSpec::new(vec![Box::new(MinVelocity)])];
        let mut qp = QpResolver::with_world(&model, levels, QpSettings::default(), world).unwrap();
        qp.step(&model, &state, &targets, 0.01);
        qp
    });
    assert!(bytes < 200 << 20, "set-up and a step held {} MB", bytes >> 20);
    let near = qp.clearance().near().len();
    assert!(near > 0 && qp.report().dampers_dropped == 0, "{near} pairs in influence");
    let n = allocations(|| {
        for _ in 0..3 {
            qp.step(&model, &state, &targets, 0.01);
        }
    });
    assert_eq!(n, 0, "a step among 20,000 obstacles allocated");
    println!("20,000 obstacles: {} MB at set-up, {near} pairs in influence", bytes >> 20);
}

/// A model with mimic followers (problems/gripper.toml: five variables,
/// seven joints) folds them in without allocating: kinematics, the reduced
/// dynamics, and its QP step with the finger dampers in influence.
#[test]
fn a_mimic_gripper_steps_without_allocating() {
    use trident::dynamics::{mass_matrix_and_bias_into, DynData};
    let p = trident::load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/gripper.toml")).unwrap();
    let model = &p.model;
    assert_eq!((model.nq(), model.followers().len()), (5, 2));
    let frames: Vec<FrameId> =
        ["grasp", "left_finger", "right_finger", "thumb_tip"].iter().map(|f| model.frame_id(f).unwrap()).collect();
    // The fingers 2.1 cm apart: their pair is within influence (4 cm).
    let q = vec![0.01, 0.2, 0.0245, 0.1, 0.3];
    let mut data = KinData::new(model);
    let mut j6 = Matrix6xX::zeros(model.nq());
    let mut j3 = Matrix3xX::zeros(model.nq());
    let mut grad = vec![0.0; model.nq()];
    let mut stacked = StackedJacobian::new(model, &frames);
    let mut dyn_data = DynData::new(model);
    let mut mass = nalgebra::DMatrix::zeros(model.nq(), model.nq());
    let mut bias = vec![0.0; model.nq()];
    let qd = vec![0.01; model.nq()];
    let n = allocations(|| {
        for _ in 0..10 {
            forward_kinematics(model, &mut data, &q);
            for &f in &frames {
                spatial_jacobian_into(model, &data, f, &mut j6);
                body_jacobian_into(model, &data, f, &mut j6);
                point_jacobian_into(model, &data, f, &mut j3);
                manipulability_gradient_into(model, &data, f, &mut grad);
            }
            stacked.update(&data);
            mass_matrix_and_bias_into(model, &mut dyn_data, &q, &qd, &mut mass, &mut bias);
        }
    });
    assert_eq!(n, 0, "kinematics and dynamics allocated");
    let spec = p.resolver.as_ref().unwrap();
    let tracked = [model.frame_id("grasp").unwrap(), model.frame_id("left_finger").unwrap()];
    let mut qp = spec.as_qp().expect("a QP").build(model, &tracked, &p.world).unwrap();
    forward_kinematics(model, &mut data, &q);
    let targets: Vec<Target> = tracked
        .iter()
        .map(|&f| Target { frame: f, twist: Twist::new(0.0, -0.02, 0.01, 0.0, 0.0, 0.0), pose: None })
        .collect();
    let state = State::at_rest(q.clone());
    qp.step(model, &state, &targets, 0.01);
    assert!(!qp.clearance().near().is_empty(), "the finger pair is within influence");
    let n = allocations(|| {
        for _ in 0..5 {
            qp.step(model, &state, &targets, 0.01);
        }
    });
    assert_eq!(n, 0, "the QP step allocated");
}

/// The free-flying problem's step (the momentum held at level 1, the
/// momentum matrix written every step) allocates nothing; nor do the
/// momentum and the centre of mass themselves.
#[test]
fn a_free_flying_step_does_not_allocate() {
    use trident::dynamics::{center_of_mass, Momentum};
    let p = trident::load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/free_flying.toml")).unwrap();
    let model = &p.model;
    assert_eq!(model.floating_base(), Some(0..6));
    let tracked = [model.frame_id("E2").unwrap(), model.frame_id("E3").unwrap()];
    let mut qp = p.resolver.as_ref().unwrap().as_qp().expect("a QP").build(model, &tracked, &p.world).unwrap();
    let seed = p.start.seed.clone().unwrap();
    let targets: Vec<Target> = tracked
        .iter()
        .map(|&f| Target { frame: f, twist: Twist::new(0.01, 0.0, 0.0, 0.0, 0.0, 0.0), pose: None })
        .collect();
    let state = State::at_rest(seed.clone());
    qp.step(model, &state, &targets, 0.01);
    let (mut data, mut momentum) = (KinData::new(model), Momentum::new(model));
    let n = allocations(|| {
        for _ in 0..5 {
            qp.step(model, &state, &targets, 0.01);
            forward_kinematics(model, &mut data, &seed);
            momentum.update(model, &data);
            assert!(center_of_mass(model, &data).is_some());
        }
    });
    assert_eq!(n, 0, "the free-flying step allocated");
}
