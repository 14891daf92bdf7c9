//! The QP resolver: hard limits, strict priorities and secondary goals.

#![cfg(feature = "cli")]

mod common;

use common::{joint_box_by_hand, seed_robot_at_start, Lcg};
use nalgebra::{DMatrix, DVector, Matrix6xX};
use trident::kinematics::spatial_jacobian_into;
use trident::resolve::qp::{
    FrameAxes, FrameTask, JointCentering, MinTorque, MinVelocity, PostureTask, RelativeTask, Task,
};
use trident::{
    forward_kinematics, FrameId, JointId, KinData, LevelSpec, Model, QpResolver, QpSettings, QpSolver,
    ResolvedRateSettings, Resolver, Se3, State, Status, Target, Twist, Unified,
};

fn tracking(model: &Model, frames: &[FrameId]) -> LevelSpec {
    LevelSpec::new(
        frames.iter().map(|&f| Box::new(FrameTask::new(model, f, FrameAxes::Full, 10.0)) as Box<dyn Task>).collect(),
    )
}

fn stacked_jacobian(model: &Model, q: &[f64], frames: &[FrameId]) -> DMatrix<f64> {
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q);
    let mut out = DMatrix::zeros(6 * frames.len(), model.nq());
    let mut j = Matrix6xX::zeros(model.nq());
    for (k, &f) in frames.iter().enumerate() {
        spatial_jacobian_into(model, &data, f, &mut j);
        out.view_mut((6 * k, 0), (6, model.nq())).copy_from(&j);
    }
    out
}

fn twists(rng: &mut Lcg, frames: &[FrameId], scale: f64) -> Vec<Target> {
    frames.iter().map(|&f| Target { frame: f, twist: Twist::from_fn(|_, _| scale * rng.next()), pose: None }).collect()
}

#[test]
fn free_motion_tracks_exactly_and_equals_the_unified_pseudo_inverse() {
    let (model, frames, q) = seed_robot_at_start();
    let mut qp = QpResolver::new(&model, vec![tracking(&model, &frames)], QpSettings::default()).unwrap();
    let mut unified = Unified::new(&model, &frames, ResolvedRateSettings::default());
    let mut rng = Lcg(3);
    let j = stacked_jacobian(&model, &q, &frames);
    for _ in 0..10 {
        let targets = twists(&mut rng, &frames, 0.05);
        // Already moving at the pseudo-inverse's speed, so no acceleration bound binds.
        let b = unified.step(&model, &State::at_rest(q.clone()), &targets, 0.01).clone();
        let state = State { q: q.clone(), qd: b.qd.clone() };
        let a = qp.step(&model, &state, &targets, 0.01).clone();
        assert_eq!(a.status, Status::Solved);
        assert!(!qp.report().used_qp, "nothing binds, so no QP is needed");
        let xd: Vec<f64> = targets.iter().flat_map(|t| t.twist.iter().copied()).collect();
        let err = (&j * DVector::from_column_slice(&a.qd) - DVector::from_column_slice(&xd)).amax();
        assert!(err < 1e-8, "task error {err}");
        let diff = a.qd.iter().zip(&b.qd).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(diff < 1e-9, "QP and unified differ by {diff}");
    }
}

/// min ½|J θ̇ − ẋ|² over the box by projected gradient: slow, simple and
/// independent of the resolver.
fn brute_force_box_least_squares(j: &DMatrix<f64>, xd: &DVector<f64>, lo: &[f64], hi: &[f64]) -> f64 {
    let h = j.transpose() * j;
    let step = 1.0 / h.symmetric_eigenvalues().max();
    let mut x = DVector::zeros(j.ncols());
    for _ in 0..200_000 {
        let g = j.transpose() * (j * &x - xd);
        x -= g * step;
        for i in 0..x.len() {
            x[i] = x[i].clamp(lo[i], hi[i]);
        }
    }
    0.5 * (j * &x - xd).norm_squared()
}

#[test]
fn fast_targets_keep_every_bound_and_degrade_to_the_least_error() {
    let (model, frames, q) = seed_robot_at_start();
    let mut qp = QpResolver::new(&model, vec![tracking(&model, &frames)], QpSettings::default()).unwrap();
    let j = stacked_jacobian(&model, &q, &frames);
    let mut rng = Lcg(5);
    let dt = 0.01;
    let mut unified = Unified::new(&model, &frames, ResolvedRateSettings::default());
    for trial in 0..4 {
        let targets = twists(&mut rng, &frames, 1.0); // far beyond the 0.6 rad/s limits
                                                      // At rest the acceleration bounds bind; moving at the (too fast)
                                                      // pseudo-inverse speed clipped to the limits, the velocity bounds do.
        let qd = if trial % 2 == 0 {
            vec![0.0; model.nq()]
        } else {
            let v = unified.step(&model, &State::at_rest(q.clone()), &targets, dt).qd.clone();
            v.iter().zip(model.joints()).map(|(x, j)| x.clamp(-j.limits.velocity, j.limits.velocity)).collect()
        };
        let state = State { q: q.clone(), qd: qd.clone() };
        let r = qp.step(&model, &state, &targets, dt).clone();
        assert!(matches!(r.status, Status::Degraded { level: 0, .. }), "{}", r.status);
        assert!(!qp.report().used_qp && !qp.report().active.is_empty());
        // The box from the limits, dt and the previous velocity, not the
        // resolver's: one too tight would pass a check against its own.
        let zone = QpSettings::default().limit_zone;
        let (lo, hi): (Vec<f64>, Vec<f64>) = model
            .joints()
            .iter()
            .enumerate()
            .map(|(k, joint)| joint_box_by_hand(&joint.limits, q[k], qd[k], dt, zone).expect("no conflict"))
            .unzip();
        for (k, joint) in model.joints().iter().enumerate() {
            let l = &joint.limits;
            assert!(r.qd[k].abs() <= l.velocity + 1e-9, "velocity bound of {}", joint.name);
            let next = q[k] + r.qd[k] * dt;
            assert!(l.lower - 1e-9 <= next && next <= l.upper + 1e-9, "position limit of {}", joint.name);
            if let Some(a) = l.acceleration {
                assert!((r.qd[k] - qd[k]).abs() <= a * dt + 1e-9, "acceleration bound of {}", joint.name);
            }
            assert!(lo[k] - 1e-9 <= r.qd[k] && r.qd[k] <= hi[k] + 1e-9, "braking bound of {}", joint.name);
        }
        let xd = DVector::from_iterator(12, targets.iter().flat_map(|t| t.twist.iter().copied()));
        let got = 0.5 * (&j * DVector::from_column_slice(&r.qd) - &xd).norm_squared();
        let best = brute_force_box_least_squares(&j, &xd, &lo, &hi);
        assert!(got <= best + 1e-6 * (1.0 + best), "QP error {got}, best {best}");
    }
}

#[test]
fn lower_levels_never_worsen_higher_ones() {
    let (model, frames, q0) = seed_robot_at_start();
    let levels = || {
        vec![
            tracking(&model, &frames),
            LevelSpec::new(vec![Box::new(JointCentering { gain: 1.0 })]),
            LevelSpec::new(vec![Box::new(MinTorque)]),
            LevelSpec::new(vec![Box::new(MinVelocity)]),
        ]
    };
    let mut full = QpResolver::new(&model, levels(), QpSettings::default()).unwrap();
    let mut rng = Lcg(9);
    for trial in 0..12 {
        let q: Vec<f64> = q0.iter().map(|x| x + 0.2 * rng.next()).collect();
        let scale = if trial % 2 == 0 { 0.05 } else { 1.0 }; // free, then binding
        let targets = twists(&mut rng, &frames, scale);
        let state = State::at_rest(q.clone());
        full.step(&model, &state, &targets, 0.01);
        let residuals: Vec<f64> = full.report().levels.iter().map(|l| l.residual).collect();
        // Each prefix of the hierarchy alone: its last level's optimum.
        for k in 1..=3 {
            let mut prefix =
                QpResolver::new(&model, levels().into_iter().take(k).collect(), QpSettings::default()).unwrap();
            prefix.step(&model, &state, &targets, 0.01);
            let alone = prefix.report().levels[k - 1].residual;
            assert!(
                residuals[k - 1] <= alone + 1e-6 * (1.0 + alone),
                "trial {trial}: level {k} residual {} with lower levels, {alone} without",
                residuals[k - 1]
            );
        }
    }
}

/// A one-second run: E2 draws a line and turns while E3 holds its pose,
/// both with pose feedback. Returns the resolver's joint velocities per step
/// and the configurations.
fn run(
    model: &Model,
    resolver: &mut QpResolver,
    frames: &[FrameId],
    q0: &[f64],
    steps: usize,
) -> Vec<(Vec<f64>, Vec<f64>)> {
    let dt = 0.01;
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q0);
    let start: Vec<_> = frames.iter().map(|&f| *data.frame_pose(f)).collect();
    let motion = [Twist::new(0.03, -0.02, 0.02, 0.0, 0.0, 0.1), Twist::zeros()];
    let mut state = State::at_rest(q0.to_vec());
    let mut out = Vec::new();
    for k in 0..steps {
        let t = k as f64 * dt;
        let targets: Vec<Target> = frames
            .iter()
            .zip(&start)
            .zip(motion)
            .map(|((&frame, g0), v)| Target { frame, twist: v, pose: Some(Se3::exp(&(v * t)) * *g0) })
            .collect();
        let r = resolver.step(model, &state, &targets, dt);
        assert!(!matches!(r.status, Status::Failed(_)), "{}", r.status);
        let qd = r.qd.clone();
        out.push((state.q.clone(), qd.clone()));
        state.q = state.q.iter().zip(&qd).map(|(q, v)| q + v * dt).collect();
        state.qd = qd;
    }
    out
}

fn with_levels(model: &Model, frames: &[FrameId], below: Vec<Box<dyn Task>>) -> QpResolver {
    let mut levels = vec![tracking(model, frames)];
    levels.extend(below.into_iter().map(|t| LevelSpec::new(vec![t])));
    QpResolver::new(model, levels, QpSettings::default()).unwrap()
}

#[test]
fn torque_minimisation_lowers_rms_torque_against_minimum_norm() {
    use trident::dynamics::{inverse_dynamics_into, DynData};
    let (model, frames, q0) = seed_robot_at_start();
    let rms_torque = |path: &[(Vec<f64>, Vec<f64>)]| {
        let mut data = DynData::new(&model);
        let mut tau = vec![0.0; model.nq()];
        let mut sum = 0.0;
        for pair in path.windows(2) {
            let ((_, prev), (q, qd)) = (&pair[0], &pair[1]);
            let qdd: Vec<f64> = qd.iter().zip(prev).map(|(a, b)| (a - b) / 0.01).collect();
            inverse_dynamics_into(&model, &mut data, q, qd, &qdd, &mut tau);
            sum += tau.iter().map(|t| t * t).sum::<f64>();
        }
        (sum / (path.len() - 1) as f64).sqrt()
    };
    let plain = run(&model, &mut with_levels(&model, &frames, vec![Box::new(MinVelocity)]), &frames, &q0, 100);
    let torque = run(&model, &mut with_levels(&model, &frames, vec![Box::new(MinTorque)]), &frames, &q0, 100);
    // After the first 0.2 s, where the acceleration bounds shape both runs alike.
    let (a, b) = (rms_torque(&plain[20..]), rms_torque(&torque[20..]));
    assert!(b < 0.9 * a, "RMS torque {b} with torque minimisation, {a} with minimum norm");
}

#[test]
fn manipulability_objective_raises_the_minimum_manipulability() {
    use trident::kinematics::manipulability;
    use trident::resolve::qp::Manipulability;
    let (model, frames, q0) = seed_robot_at_start();
    let min_w = |path: &[(Vec<f64>, Vec<f64>)]| {
        let mut data = KinData::new(&model);
        path.iter()
            .map(|(q, _)| {
                forward_kinematics(&model, &mut data, q);
                frames.iter().map(|&f| manipulability(&model, &data, f)).fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min)
    };
    let plain = run(&model, &mut with_levels(&model, &frames, vec![Box::new(MinVelocity)]), &frames, &q0, 100);
    let goal = Manipulability::new(&model, frames.to_vec(), 2.0);
    let raised = run(&model, &mut with_levels(&model, &frames, vec![Box::new(goal)]), &frames, &q0, 100);
    let (a, b) = (min_w(&plain), min_w(&raised));
    assert!(b > a * 1.001, "minimum manipulability {b} with the objective, {a} without");
}

#[test]
fn joint_centering_moves_joints_toward_the_middle_of_their_ranges() {
    let (model, frames, q0) = seed_robot_at_start();
    let off_centre = |q: &[f64]| -> f64 {
        model
            .joints()
            .iter()
            .enumerate()
            .map(|(j, joint)| {
                let l = &joint.limits;
                ((q[j] - model.mid_range(JointId::new(j))) / (l.upper - l.lower)).powi(2)
            })
            .sum()
    };
    let plain = run(&model, &mut with_levels(&model, &frames, vec![Box::new(MinVelocity)]), &frames, &q0, 100);
    let centred =
        run(&model, &mut with_levels(&model, &frames, vec![Box::new(JointCentering { gain: 1.0 })]), &frames, &q0, 100);
    let (a, b) = (off_centre(&plain.last().unwrap().0), off_centre(&centred.last().unwrap().0));
    assert!(b < a && b < off_centre(&q0), "{b} with centring, {a} without, {} at the start", off_centre(&q0));
}

#[test]
fn swapping_two_levels_favours_the_one_ranked_higher() {
    let (model, frames, q0) = seed_robot_at_start();
    let targets: Vec<Target> = frames.iter().map(|&f| Target { frame: f, twist: Twist::zeros(), pose: None }).collect();
    let state = State { q: q0.clone(), qd: vec![0.0; model.nq()] };
    let residuals = |below: Vec<Box<dyn Task>>| {
        let mut r = with_levels(&model, &frames, below);
        r.step(&model, &state, &targets, 0.01);
        r.report().levels.iter().map(|l| l.residual).collect::<Vec<_>>()
    };
    let centring_first = residuals(vec![Box::new(JointCentering { gain: 1.0 }), Box::new(MinVelocity)]);
    let velocity_first = residuals(vec![Box::new(MinVelocity), Box::new(JointCentering { gain: 1.0 })]);
    // [tracking, centring, velocity] against [tracking, velocity, centring].
    assert!(centring_first[1] < velocity_first[2], "centring ranked higher is met better");
    assert!(velocity_first[1] < centring_first[2], "minimum velocity ranked higher is met better");
}

#[test]
fn a_locked_joint_never_moves_and_the_task_is_still_tracked() {
    let (model, frames, q0) = seed_robot_at_start();
    let mut resolver = with_levels(&model, &frames, vec![Box::new(MinVelocity)]);
    resolver.lock(JointId::new(1)); // trunk
    resolver.lock(JointId::new(7)); // branch 2 arm
    let path = run(&model, &mut resolver, &frames, &q0, 100);
    for (q, qd) in &path {
        assert_eq!(qd[1], 0.0);
        assert_eq!(qd[7], 0.0);
        assert_eq!(q[1], q0[1]);
        assert_eq!(q[7], q0[7]);
    }
    assert!(resolver.report().levels[0].residual < 1e-6, "{}", resolver.report().levels[0].residual);
    // Free motion: the dense cascade of the joints that remain is exact, so
    // the QP solver is never needed.
    assert!(!resolver.report().used_qp);
}

#[test]
fn clearance_keeps_a_branch_driven_at_an_obstacle_outside_the_safety_distance() {
    use nalgebra::Vector3;
    use trident::geometry::Shape;
    use trident::geometry::{Body, ClearanceSettings, World};
    let (model, frames, q0) = seed_robot_at_start();
    let mut data = KinData::new(&model);
    forward_kinematics(&model, &mut data, &q0);
    let e2 = data.frame_pose(frames[0]).translation;
    // The tool link of branch 2 (wrist centre to tool point) and a ball 0.4 m
    // ahead of E2 on its path.
    let tool = Shape::Capsule { a: Vector3::new(0.0, -0.2, 1.84), b: Vector3::new(0.0, -0.2, 2.14), radius: 0.04 };
    let direction = Vector3::new(1.0, 0.0, 0.0);
    let ball = Shape::Sphere { center: e2 + direction * 0.4, radius: 0.1 };
    let settings = ClearanceSettings { influence: 0.15, safety: 0.05, speed: 0.2, ..ClearanceSettings::default() };
    let world = World {
        bodies: vec![
            Body { name: "tool2".into(), joint: Some(JointId::new(10)), shape: tool },
            Body { name: "ball".into(), joint: None, shape: ball },
        ],
        settings,
        ..World::default()
    };
    let mut resolver =
        QpResolver::with_world(&model, vec![tracking(&model, &frames)], QpSettings::default(), world).unwrap();
    assert_eq!(resolver.clearance().len(), 1);
    let dt = 0.01;
    let start: Vec<_> = frames.iter().map(|&f| *data.frame_pose(f)).collect();
    let speed = Twist::new(0.1, 0.0, 0.0, 0.0, 0.0, 0.0); // E2 straight at the ball
    let mut state = State::at_rest(q0.clone());
    let mut closest = f64::INFINITY;
    let mut degraded = 0;
    for k in 0..500 {
        let t = k as f64 * dt;
        let targets = [
            Target { frame: frames[0], twist: speed, pose: Some(Se3::exp(&(speed * t)) * start[0]) },
            Target { frame: frames[1], twist: Twist::zeros(), pose: Some(start[1]) },
        ];
        let r = resolver.step(&model, &state, &targets, dt).clone();
        assert!(!matches!(r.status, Status::Failed(_)), "{}", r.status);
        degraded += matches!(r.status, Status::Degraded { .. }) as usize;
        closest = closest.min(resolver.report().min_clearance);
        state.q = state.q.iter().zip(&r.qd).map(|(q, v)| q + v * dt).collect();
        state.qd = r.qd;
    }
    // The tool stops outside d_s: the target runs on, so tracking degrades.
    assert!(closest >= settings.safety - 1e-6, "closest approach {closest}");
    assert!(closest < settings.influence, "the damper was never engaged ({closest})");
    assert!(degraded > 0, "the obstacle should have stopped the tool");
}

#[test]
fn a_frame_without_a_target_is_free_and_does_not_degrade_the_step() {
    let (model, frames, q) = seed_robot_at_start();
    let mut qp = QpResolver::new(&model, vec![tracking(&model, &frames)], QpSettings::default()).unwrap();
    let mut rng = Lcg(21);
    let both = twists(&mut rng, &frames, 0.01);
    let state = State { q: q.clone(), qd: vec![0.0; model.nq()] };
    qp.step(&model, &state, &both, 0.01);
    // Only E2 now: E3's rows must not keep last step's twist.
    let one = [both[0]];
    let r = qp.step(&model, &state, &one, 0.01).clone();
    let j = stacked_jacobian(&model, &q, &frames[..1]);
    let err = (&j * DVector::from_column_slice(&r.qd) - DVector::from_column_slice(one[0].twist.as_slice())).amax();
    assert!(err < 1e-8 && r.status == Status::Solved, "{} with error {err}", r.status);
}

#[test]
fn weighted_mode_with_a_heavy_first_level_approaches_strict() {
    use trident::Mode;
    let (model, frames, q0) = seed_robot_at_start();
    let levels = |w: f64| {
        let mut l = vec![tracking(&model, &frames), LevelSpec::new(vec![Box::new(JointCentering { gain: 1.0 })])];
        l[0].weight = w;
        l
    };
    let targets = twists(&mut Lcg(4), &frames, 0.02);
    let state = State { q: q0.clone(), qd: vec![0.0; model.nq()] };
    let mut strict = QpResolver::new(&model, levels(1.0), QpSettings::default()).unwrap();
    let a = strict.step(&model, &state, &targets, 0.01).qd.clone();
    let weighted = |w: f64| {
        let settings = QpSettings { mode: Mode::Weighted, ..QpSettings::default() };
        let mut r = QpResolver::new(&model, levels(w), settings).unwrap();
        let b = r.step(&model, &state, &targets, 0.01).qd.clone();
        a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
    };
    let (near, far) = (weighted(1e6), weighted(1.0));
    assert!(near < 1e-3 && near < far / 10.0, "weighted differs from strict by {near} (w = 1e6) and {far} (w = 1)");
}

#[test]
fn a_step_does_not_depend_on_the_steps_before_it() {
    // Regression: the cascade's SVD buffer once leaked the last step's
    // null-space basis into this one, so lower levels moved higher ones.
    // E3 held in E2's frame first: its rows have zero columns (the shared
    // trunk), the shape that showed it.
    let (model, frames, q0) = seed_robot_at_start();
    let levels = || {
        vec![
            LevelSpec::new(vec![Box::new(RelativeTask::new(&model, frames[1], frames[0], 10.0))]),
            LevelSpec::new(vec![Box::new(FrameTask::new(&model, frames[0], FrameAxes::Full, 10.0))]),
            LevelSpec::new(vec![Box::new(MinVelocity)]),
        ]
    };
    let mut warm = QpResolver::new(&model, levels(), QpSettings::default()).unwrap();
    // A run: E2 moves, E3 is carried; each step against a fresh resolver.
    let mut kin = KinData::new(&model);
    forward_kinematics(&model, &mut kin, &q0);
    let (g2, g3) = (*kin.frame_pose(frames[0]), *kin.frame_pose(frames[1]));
    let twist = Twist::new(0.0, 0.02, 0.01, 0.0, 0.0, 0.05);
    let mut state = State::at_rest(q0.clone());
    for step in 0..60 {
        let t = step as f64 * 0.01;
        let motion = Se3::exp(&(twist * t));
        let targets: Vec<Target> = [(frames[0], g2), (frames[1], g3)]
            .iter()
            .map(|&(frame, g)| Target { frame, twist, pose: Some(motion * g) })
            .collect();
        let qd = warm.step(&model, &state, &targets, 0.01).qd.clone();
        let mut fresh = QpResolver::new(&model, levels(), QpSettings::default()).unwrap();
        let expected = fresh.step(&model, &state, &targets, 0.01).qd.clone();
        let gap = qd.iter().zip(&expected).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(gap < 1e-12, "step {step}: warm and fresh steps differ by {gap:.3e}");
        state.q = state.q.iter().zip(&qd).map(|(q, v)| q + v * 0.01).collect();
        state.qd = qd;
    }
}

#[test]
fn a_free_joint_feels_no_torque_even_when_bounds_bind() {
    use trident::dynamics::{bias_into, mass_matrix_into, DynData};
    let (model, frames, q) = seed_robot_at_start();
    let n = model.nq();
    let free = [4, 12]; // a trunk joint and one of branch 3's
    let mut rng = Lcg(11);
    let dt = 0.01;
    let (mut dynamics, mut mass, mut bias) = (DynData::new(&model), DMatrix::zeros(n, n), vec![0.0; n]);
    // clarabel decides the first trials, the active-set method the rest.
    let levels = || vec![tracking(&model, &frames), LevelSpec::new(vec![Box::new(MinVelocity)])];
    let cold = QpSettings { solver: QpSolver::Clarabel, ..QpSettings::default() };
    let mut qp = QpResolver::new(&model, levels(), cold).unwrap();
    for j in free {
        qp.release(&model, JointId::new(j), 0.2).unwrap();
    }
    for trial in 0..12 {
        if trial == 6 {
            qp = QpResolver::new(&model, levels(), QpSettings::default()).unwrap();
            for j in free {
                qp.release(&model, JointId::new(j), 0.2).unwrap();
            }
        }
        // Slow targets from rest (the dense path), then moving with targets
        // far beyond the limits.
        let slow = trial % 6 < 2;
        let targets = twists(&mut rng, &frames, if slow { 1e-5 } else { 1.0 });
        let speed = if slow { 0.0 } else { 0.3 };
        let qd: Vec<f64> = (0..n).map(|k| speed * model.joint(JointId::new(k)).limits.velocity * rng.next()).collect();
        let state = State { q: q.clone(), qd: qd.clone() };
        let r = qp.step(&model, &state, &targets, dt).clone();
        assert!(!matches!(r.status, Status::Failed(_)), "{}", r.status);
        assert_eq!(qp.report().used_qp, trial < 6, "trial {trial}");
        mass_matrix_into(&model, &mut dynamics, &q, &mut mass);
        bias_into(&model, &mut dynamics, &q, &qd, &mut bias);
        for j in free {
            // τ_j = M_j· q̈ + h_j = −d θ̇_j
            let tau: f64 = (0..n).map(|c| mass[(j, c)] * (r.qd[c] - qd[c]) / dt).sum::<f64>() + bias[j];
            let scale: f64 = (0..n).map(|c| (mass[(j, c)] * (r.qd[c] - qd[c]) / dt).abs()).sum::<f64>();
            assert!((tau + 0.2 * r.qd[j]).abs() <= 1e-5 * (1.0 + scale), "trial {trial}, joint {j}: τ = {tau}");
        }
        // The driven joints keep every bound.
        for k in (0..n).filter(|k| !free.contains(k)) {
            let l = &model.joint(JointId::new(k)).limits;
            assert!(r.qd[k].abs() <= l.velocity + 1e-9, "velocity bound of joint {k}");
            if let Some(a) = l.acceleration {
                assert!((r.qd[k] - qd[k]).abs() <= a * dt + 1e-9, "acceleration bound of joint {k}");
            }
        }
    }
    // Locked again, a joint holds still and its row is gone.
    qp.lock(JointId::new(4));
    let r = qp.step(&model, &State::at_rest(q.clone()), &twists(&mut rng, &frames, 0.01), dt);
    assert_eq!(r.qd[4], 0.0);
    assert!(!qp.is_free(JointId::new(4)) && qp.is_free(JointId::new(12)));
}

#[test]
fn the_active_set_method_answers_what_clarabel_answers_where_bounds_bind() {
    use trident::experiment::bench::{Regime, SeedBench, DT};
    use trident::resolve::qp::LevelOutcome;
    let seed = SeedBench::new();
    let m = &seed.model;
    for regime in [Regime::VelocityLimitsBind, Regime::PositionLimitsBind] {
        let world = || seed.obstacles(&seed.start(regime).0, 4);
        // clarabel's levels keep the ones above within a band (1e-7 by
        // default), which lets a lower level gain a little at their cost;
        // the active-set method holds them exactly, so compare with a narrow
        // band.
        let build = |solver| {
            let settings = QpSettings { solver, level_tolerance: 1e-9, ..QpSettings::default() };
            QpResolver::with_world(m, seed.levels(2), settings, world()).unwrap()
        };
        let (mut warm, mut cold) = (build(QpSolver::ActiveSet), build(QpSolver::Clarabel));
        let mut certified = 0;
        let steps = seed.trajectory(regime, 300);
        for (k, (state, targets)) in steps.iter().enumerate() {
            let ours = warm.step(m, state, targets, DT).status;
            let theirs = cold.step(m, state, targets, DT).status;
            assert!(cold.report().used_qp && !warm.report().used_qp, "{regime:?} step {k}");
            assert!(!matches!(ours, Status::Failed(_)), "{regime:?} step {k}: {ours}");
            if matches!(theirs, Status::Failed(_)) {
                println!("{regime:?} step {k}: {ours}; clarabel {theirs}, {:?}", warm.report().conflicts);
                continue;
            }
            if warm.report().levels.iter().all(|l| l.outcome == LevelOutcome::ActiveSet) {
                certified += 1;
            }
            // Lexicographically no worse than clarabel: at the first level
            // where it is better, even by a hair, the rest may differ (a
            // lower level can gain much where clarabel, within its
            // tolerance, gives up a little of a higher one); it is never
            // worse by more than clarabel's tolerance.
            for (level, (w, c)) in warm.report().levels.iter().zip(&cold.report().levels).enumerate() {
                let (w, c) = (w.error, c.error);
                if w < c - 1e-12 * (1.0 + c) {
                    break;
                }
                assert!(
                    w <= c + 1e-7 * (1.0 + c),
                    "{regime:?} step {k}, level {level}: warm start {w:.9e}, clarabel {c:.9e}"
                );
            }
        }
        assert!(certified > steps.len() / 3, "{regime:?}: {certified} of {} steps by the active set", steps.len());
    }
}

/// The seed robot without acceleration bounds or capsules, tracking both
/// tools and then minimising torque: the problem of the first reproducer
/// of the solver's issue, written to a temporary file.
fn torque_problem(extra: &str) -> std::path::PathBuf {
    let seed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    // No acceleration bounds and no collision bodies (`capsule = {..}` on one
    // line, or a `capsules = [..]` list over several).
    let mut in_list = false;
    let kept: Vec<&str> = seed
        .lines()
        .filter(|l| {
            in_list |= l.starts_with("capsules = [");
            let dropped = in_list || l.contains("acceleration") || l.starts_with("capsule =");
            in_list &= l.trim() != "]";
            !dropped
        })
        .collect();
    assert!(!kept.iter().any(|l| l.contains("capsule") && !l.starts_with('#')), "a collision body is left");
    let text = format!(
        "{}\n[resolver]\nkind = \"qp\"\n{extra}\n[[resolver.level]]\ntasks = [\"E2\", \"E3\"]\n[[resolver.level]]\ntasks = [\"torque\"]\n",
        kept.join("\n")
    );
    let name = format!("trident-torque-{}-{}.toml", std::process::id(), extra.len());
    let path = std::env::temp_dir().join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Regression (the solver issue's first reproducer): clarabel found the
/// torque optimum but moved level 1 outside its band, the answer was
/// rejected and level 1's θ̇ returned with `failed_level: 2`, status
/// `solved`, torque 447 where 236 is reachable. The active-set method
/// solves both levels and the status says so.
#[test]
fn a_lower_level_is_solved_not_silently_dropped() {
    let step = |extra: &str| {
        let path = torque_problem(extra);
        let args = [
            "step",
            path.to_str().unwrap(),
            "--q",
            "0.363,-1.87,-2.64,-0.515,-1.88,-0.477,2.16,-1.19,-0.815,0.491,1.15,-0.674,0.424,-1.91,-0.933,-2.74",
            "--qd",
            "-0.0447,0.0156,-0.124,0.188,0.258,-0.143,-0.195,-0.235,-0.431,0.455,-0.459,-0.249,0.284,-0.486,-0.475,0.459",
            "--twist",
            "E2=0.142,0.0844,-0.146,0.0953,-0.0359,0.261",
            "--twist",
            "E3=0.185,-0.0475,-0.431,0.189,-0.00237,0.281",
            "--resolver",
            "qp",
            "--dt",
            "0.01",
            "--json",
        ];
        let out = common::trident(&args);
        std::fs::remove_file(&path).ok();
        assert_eq!(out.code, 0, "{}", out.stderr);
        serde_json::from_str::<serde_json::Value>(&out.stdout).unwrap()
    };
    let v = step("");
    assert_eq!(v["status"], "solved", "{v}");
    assert_eq!((v["used_qp"].as_bool(), v["failed_level"].as_u64()), (Some(false), None), "{v}");
    let levels = v["levels"].as_array().unwrap();
    assert!(levels.iter().all(|l| l["solver"] == "active set"), "{v}");
    assert!(levels[0]["residual"].as_f64().unwrap() < 1e-9, "{v}");
    let torque = levels[1]["residual"].as_f64().unwrap();
    assert!(torque < 236.0, "torque residual {torque}: 236 is reachable within level 1");
    // clarabel on every level (`solver = "clarabel"`), the reference: the
    // exact hierarchy's torque is no worse than the banded one's.
    let reference = step("solver = \"clarabel\"");
    assert_eq!(reference["used_qp"].as_bool(), Some(true), "{reference}");
    let levels = reference["levels"].as_array().unwrap();
    assert!(levels.iter().all(|l| l["solver"].as_str().is_some_and(|s| s.contains("clarabel"))), "{reference}");
    let banded = levels[1]["residual"].as_f64().unwrap();
    assert!(torque <= banded * (1.0 + 1e-6), "active set {torque}, clarabel {banded}");
}

/// Regression (the solver issue's third reproducer): from rest with
/// twists of 1e6, clarabel failed level 1 for a numerical reason, and the
/// step rebuilt the box without acceleration bounds, every joint jumping to
/// its velocity limit. Nothing conflicts here: every joint keeps its
/// acceleration bound, and the status says the limits keep the task unmet.
#[test]
fn a_numerical_failure_never_widens_the_box() {
    let (model, frames, _) = seed_robot_at_start();
    let levels = vec![tracking(&model, &frames)];
    let mut qp = QpResolver::new(&model, levels, QpSettings::default()).unwrap();
    let targets = [
        Target { frame: frames[0], twist: Twist::from_element(1e6), pose: None },
        Target { frame: frames[1], twist: Twist::new(-1e6, 0.0, 0.0, 0.0, 0.0, 1e6), pose: None },
    ];
    let dt = 0.01;
    let r = qp.step(&model, &State::at_rest(vec![0.0; model.nq()]), &targets, dt).clone();
    assert!(matches!(r.status, Status::Degraded { level: 0, cause: trident::Shortfall::Limits, .. }), "{}", r.status);
    assert!(!qp.report().used_qp && qp.report().conflicts == Default::default(), "{:?}", qp.report().conflicts);
    for (j, joint) in model.joints().iter().enumerate() {
        let a = joint.limits.acceleration.expect("the seed robot's joints have acceleration bounds");
        assert!(r.qd[j].abs() <= a * dt + 1e-12, "{}: θ̇ {} beyond a·dt = {}", joint.name, r.qd[j], a * dt);
    }
}

/// A robot switched on past a limit (the case that makes a plain QP
/// infeasible): the joint heads back as fast as its acceleration and
/// velocity bounds allow, the status says so, the other joints track what
/// they can, and once back inside it stays inside.
#[test]
fn a_joint_that_starts_past_its_limit_comes_back_within_its_bounds() {
    let (model, frames, q0) = seed_robot_at_start();
    let j = 3; // an arm joint of the trunk, ±2.8 rad, 0.6 rad/s, 1.5 rad/s²
    let l = model.joint(JointId::new(j)).limits;
    let mut q = q0.clone();
    q[j] = l.upper + 0.05;
    let mut qd = vec![0.0; model.nq()];
    qd[j] = 0.3; // and still moving outward
    let mut state = State { q, qd };
    let mut qp = with_levels(&model, &frames, vec![Box::new(MinVelocity)]);
    let targets: Vec<Target> = frames.iter().map(|&f| Target { frame: f, twist: Twist::zeros(), pose: None }).collect();
    let dt = 0.01;
    let mut inside_at = None;
    for step in 0..200 {
        let was_outside = state.q[j] > l.upper;
        let r = qp.step(&model, &state, &targets, dt).clone();
        let report = qp.report();
        if was_outside {
            assert!(
                report.conflicts.outside.contains(&JointId::new(j)) || r.qd[j] <= 0.0,
                "step {step}: {:?}",
                report.conflicts
            );
            if report.conflicts.outside.contains(&JointId::new(j)) {
                assert!(
                    matches!(r.status, Status::Degraded { cause: trident::Shortfall::OutsideLimits, .. }),
                    "{}",
                    r.status
                );
            }
        }
        for (k, joint) in model.joints().iter().enumerate() {
            let lk = &joint.limits;
            assert!(r.qd[k].abs() <= lk.velocity + 1e-12, "step {step}: joint {k} beyond its velocity limit");
            let accel = (r.qd[k] - state.qd[k]).abs();
            assert!(accel <= lk.acceleration.unwrap() * dt + 1e-12, "step {step}: joint {k} accelerates {accel}");
        }
        state.q = state.q.iter().zip(&r.qd).map(|(q, v)| q + v * dt).collect();
        state.qd = r.qd;
        if inside_at.is_none() && state.q[j] <= l.upper {
            inside_at = Some(step);
        }
        if inside_at.is_some() {
            assert!(state.q[j] <= l.upper + 1e-9, "step {step}: back outside at {}", state.q[j]);
        }
    }
    // From 0.3 rad/s outward at 1.5 rad/s², turning takes 0.2 s and adds
    // 0.03 rad; the 0.08 rad back at 1.5 rad/s² take √(2·0.08/1.5) = 0.33 s.
    let back = inside_at.expect("the joint came back inside");
    assert!((50..=56).contains(&back), "back inside after {back} steps, not about 53");
}

/// The gradient objectives' directional form keeps one row for the levels
/// below, its rate along the gradient, so a level below still has the other
/// directions: under the full form of manipulability a centring level
/// changes nothing (no direction is left), under the directional form it
/// centres, and the manipulability rate stays what the level reached.
#[test]
fn a_directional_objective_leaves_a_level_below_its_freedom() {
    use trident::resolve::qp::{Directional, Manipulability};
    let (model, frames, q0) = seed_robot_at_start();
    let state = State::at_rest(q0.clone());
    let targets: Vec<Target> = frames
        .iter()
        .map(|&f| Target { frame: f, twist: Twist::new(0.0, 0.0, 0.0, 0.0, 0.0, 1e-3), pose: None })
        .collect();
    // Gains small enough for the step from rest to stay inside the
    // acceleration bounds.
    let step = |directional: bool, centring: bool| {
        let manip = Manipulability::new(&model, frames.to_vec(), 1e-3);
        let mut below: Vec<Box<dyn Task>> =
            if directional { vec![Box::new(Directional::new(&model, manip))] } else { vec![Box::new(manip)] };
        if centring {
            below.push(Box::new(JointCentering { gain: 1e-3 }));
        }
        let mut qp = with_levels(&model, &frames, below);
        let r = qp.step(&model, &state, &targets, 0.01).clone();
        assert!(r.status.is_solved() && qp.report().active.is_empty(), "{}", r.status);
        r.qd
    };
    let gap = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let off_centre = |qd: &[f64]| {
        (0..model.nq()).map(|j| (qd[j] + 1e-3 * (q0[j] - model.mid_range(JointId::new(j)))).powi(2)).sum::<f64>().sqrt()
    };
    let (full, full_centred) = (step(false, false), step(false, true));
    assert!(gap(&full, &full_centred) < 1e-12, "under the full form centring moved θ̇ by {}", gap(&full, &full_centred));
    let (directional, centred) = (step(true, false), step(true, true));
    assert!(gap(&directional, &full) < 1e-12, "alone, both forms give the same step");
    assert!(off_centre(&centred) < 0.99 * off_centre(&directional), "centring did not centre");
    // The rate along the gradient step (full − the tracking part) is kept.
    let tracking_only = {
        let mut qp = with_levels(&model, &frames, vec![]);
        qp.step(&model, &state, &targets, 0.01).qd.clone()
    };
    let g: Vec<f64> = full.iter().zip(&tracking_only).map(|(a, b)| a - b).collect();
    let rate = |qd: &[f64]| qd.iter().zip(&g).map(|(a, b)| a * b).sum::<f64>();
    assert!((rate(&centred) - rate(&directional)).abs() < 1e-12 * (1.0 + rate(&directional).abs()));
}

/// Regression (scenario 8423 of the 10,000-scenario campaign on the seed
/// robot): in the dampers' feasibility phase the face left the slacks' rows
/// only rounding residue, whose rank was judged against itself; the step
/// became non-finite, clarabel took over and failed level 1.
#[test]
fn a_campaign_scenario_whose_face_kept_only_rounding_is_solved() {
    let problem = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml");
    let args = ["campaign", problem, "--scenarios", "1", "--steps", "200", "--seed", "12918019501084677874", "--json"];
    let out = common::trident(&args);
    assert_eq!(out.code, 0, "{}{}", out.stdout, out.stderr);
    let v: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let r = &v["robots"][0];
    assert_eq!((r["failed"].as_u64(), r["clarabel"].as_u64()), (Some(0), Some(0)), "{r}");
    assert!(r["conflicts"].as_u64().unwrap() > 0, "the scenario no longer reaches a conflict: {r}");
}

/// A resolver built from a problem file is a `dyn Resolver`; `as_qp` hands
/// back the QP behind it, whose report is that of the step just taken, and
/// nothing for the pseudo-inverse resolvers.
#[test]
fn a_resolver_from_a_problem_file_gives_its_qp_report() {
    let seed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let text = format!(
        "{seed}\n[resolver]\nkind = \"qp\"\n[[resolver.level]]\ntasks = [\"E2\"]\n[[resolver.level]]\ntasks = [\"min_velocity\"]\n"
    );
    let p = trident::parse_problem(&text, "as_qp.toml".as_ref()).unwrap();
    let e2 = p.model.frame_id("E2").unwrap();
    let mut resolver = p.resolver.as_ref().unwrap().build(&p.model, &[e2], &p.world).unwrap();
    let (_, _, q) = seed_robot_at_start();
    let state = State { q, qd: vec![0.0; p.model.nq()] };
    let twist = Twist::new(0.01, 0.0, 0.0, 0.0, 0.0, 0.0);
    let result = resolver.step(&p.model, &state, &[Target { frame: e2, twist, pose: None }], 0.01).clone();
    assert_eq!(result.status, Status::Solved);
    let qp = resolver.as_qp().expect("a QP resolver");
    assert_eq!(qp.level_names(), vec![vec!["E2".to_string()], vec!["min_velocity".to_string()]]);
    let report = qp.report();
    assert_eq!(report.levels.len(), 2);
    assert!(report.levels[0].residual < 1e-9, "{:?}", report.levels[0]);
    assert_eq!(report.task_residuals.len(), 2);

    let unified = trident::problem::resolver::ResolverSpec::of_kind(trident::problem::resolver::ResolverKind::Unified);
    assert!(unified.build(&p.model, &[e2], &p.world).unwrap().as_qp().is_none());
}

/// A level below the first is judged only when it is required. E3 is held
/// at level 1 and E2 asked at level 2 for 10 m/s, which the joints' speeds
/// cannot give: the answer sits on bounds ("limits"). A posture at level 2,
/// slow enough that no bound is reached, has 16 rows where level 1 leaves
/// 4 directions: nothing is active and the level above is the cause
/// ("priority"). Unrequired, both steps are solved with the same θ̇.
#[test]
fn a_required_level_below_the_first_degrades_the_step_that_falls_short_of_it() {
    use trident::Shortfall;
    let (model, [e2, e3], q) = seed_robot_at_start();
    let n = model.nq();
    let state = State::at_rest(q.clone());
    let e2_fast = [
        Target { frame: e3, twist: Twist::zeros(), pose: None },
        Target { frame: e2, twist: Twist::new(10.0, 0.0, 0.0, 0.0, 0.0, 0.0), pose: None },
    ];
    let held = [Target { frame: e3, twist: Twist::zeros(), pose: None }];
    let far: Vec<f64> = q.iter().map(|x| x + 0.1).collect();
    type Below<'a> = Box<dyn Fn() -> Box<dyn Task> + 'a>;
    let cases: [(Below<'_>, &[Target], Shortfall); 2] = [
        (Box::new(|| Box::new(FrameTask::new(&model, e2, FrameAxes::Full, 10.0))), &e2_fast, Shortfall::Limits),
        (Box::new(|| Box::new(PostureTask { q_ref: far.clone(), gain: 1e-3 })), &held, Shortfall::Priority),
    ];
    for (below, targets, cause) in cases {
        let step = |required: bool| {
            let level2 = LevelSpec::new(vec![below()]);
            let levels = vec![tracking(&model, &[e3]), if required { level2.required() } else { level2 }];
            let mut qp = QpResolver::new(&model, levels, QpSettings::default()).unwrap();
            let r = qp.step(&model, &state, targets, 0.01).clone();
            (r, qp.report().clone())
        };
        let (judged, report) = step(true);
        let Status::Degraded { level: 1, residual, cause: got } = judged.status else {
            panic!("{cause:?}: {}", judged.status)
        };
        assert_eq!(got, cause, "{}", judged.status);
        assert!(residual > 1e-6 && residual == report.levels[1].residual, "{residual} {:?}", report.levels[1]);
        assert_eq!(report.active.is_empty(), cause == Shortfall::Priority, "{:?}", report.active);
        let (free, _) = step(false);
        assert_eq!(free.status, Status::Solved);
        assert_eq!(free.qd, judged.qd, "the flag judges the step, it does not change it");
        assert!(judged.qd.len() == n && report.levels[0].residual < 1e-9);
    }
}

/// One joint about or along z, with no inertia of its own: M is its armature.
fn one_joint(kind: trident::JointKind, limits: trident::Limits, armature: f64) -> Model {
    use nalgebra::Vector3;
    use trident::{Inertia, JointDef, ModelBuilder, Screw};
    ModelBuilder::new("one joint")
        .joint(JointDef {
            name: "j".into(),
            kind,
            parent: None,
            screw: Screw::Axis { axis: Vector3::z(), point: Vector3::zeros() },
            limits,
            inertia: Inertia::zero(),
            armature,
        })
        .build()
        .unwrap()
}

/// The kinetic-energy task reads the Cholesky factor L of M = L Lᵀ, which
/// exists only where M is positive definite. A joint with no inertia and no
/// armature has M = 0: the step fails as numerical rather than solving
/// against a factor that is not one. With an armature (M = 1) it is solved.
#[test]
fn a_kinetic_energy_level_fails_the_step_where_the_mass_matrix_has_no_factor() {
    use trident::resolve::qp::MinKineticEnergy;
    use trident::resolve::Failure;
    use trident::JointKind;
    for (armature, want) in [(0.0, Status::Failed(Failure::Numerical)), (1.0, Status::Solved)] {
        let model = one_joint(JointKind::Revolute, common::limits(-1.0, 1.0), armature);
        let levels = vec![LevelSpec::new(vec![Box::new(MinKineticEnergy)])];
        let mut qp = QpResolver::new(&model, levels, QpSettings::default()).unwrap();
        let r = qp.step(&model, &State::at_rest(vec![0.0]), &[], 0.01).clone();
        assert_eq!(r.status, want, "armature {armature}");
        assert_eq!(r.qd, [0.0]);
    }
}

/// A level is met when |A θ̇ − b|∞ ≤ (task_tolerance + 2 level_tolerance) ·
/// max(1, |b|∞): relative to its rows' size. clarabel's ½ ε |θ̇|² leaves a
/// posture of b = 1000 short by about ε b = 1e-6, beyond the absolute
/// 2.1e-7 but well within 2.1e-7 · 1000, so the step is solved.
#[test]
fn a_level_is_met_to_a_tolerance_scaled_by_its_largest_target() {
    use trident::{JointKind, Limits};
    let limits = Limits { lower: -1e6, upper: 1e6, velocity: 1e4, acceleration: None };
    let model = one_joint(JointKind::Prismatic, limits, 1.0);
    let settings = QpSettings { solver: QpSolver::Clarabel, ..QpSettings::default() };
    let tolerance = settings.task_tolerance + 2.0 * settings.level_tolerance;
    let levels = vec![LevelSpec::new(vec![Box::new(PostureTask { q_ref: vec![1000.0], gain: 1.0 })])];
    let mut qp = QpResolver::new(&model, levels, settings).unwrap();
    let r = qp.step(&model, &State::at_rest(vec![0.0]), &[], 0.01).clone();
    let residual = qp.report().levels[0].residual;
    assert!(residual > tolerance && residual < 1000.0 * tolerance, "{residual}");
    assert_eq!(r.status, Status::Solved);
}
