//! The synthetic trees of the scaling bench: the shape rule, valid and
//! deterministic models, frames at the branch tips, full-rank tasks, and a
//! free-motion loop that the dense cascade alone solves.

#![cfg(feature = "cli")]

use nalgebra::{DMatrix, Matrix6xX};
use trident::dynamics::{mass_matrix_into, DynData};
use trident::experiment::bench::{fit_exponent, scaling_motion, scaling_qp, time_steps, trajectory, TREE_SEED};
use trident::kinematics::spatial_jacobian_into;
use trident::model::synthetic::{tree, TreeShape};
use trident::{forward_kinematics, FrameId, JointId, JointKind, KinData, Model};

mod common;
use common::Lcg;

const JOINTS: [usize; 4] = [16, 32, 64, 128];
const EFFECTORS: [usize; 4] = [2, 4, 8, 16];

fn shape(trunk: usize, branches: usize, joints_per_branch: usize) -> TreeShape {
    TreeShape { trunk, branches, joints_per_branch }
}

/// Every shape of the scaling table that can be built.
fn buildable() -> Vec<TreeShape> {
    JOINTS.iter().flat_map(|&n| EFFECTORS.iter().filter_map(move |&k| TreeShape::for_size(n, k))).collect()
}

fn random_q(model: &Model, rng: &mut Lcg) -> Vec<f64> {
    (0..model.nq()).map(|_| rng.next()).collect()
}

#[test]
fn the_shape_rule_puts_four_joints_or_more_in_the_trunk_and_six_or_more_in_each_branch() {
    assert_eq!(TreeShape::for_size(16, 2), Some(shape(4, 2, 6)));
    assert_eq!(TreeShape::for_size(32, 4), Some(shape(4, 4, 7)));
    assert_eq!(TreeShape::for_size(64, 8), Some(shape(8, 8, 7)));
    assert_eq!(TreeShape::for_size(128, 16), Some(shape(16, 16, 7)));
    for (n, k) in [(16, 4), (16, 8), (16, 16), (32, 8), (32, 16), (64, 16)] {
        assert_eq!(TreeShape::for_size(n, k), None, "{n} joints, {k} effectors");
    }
    assert_eq!(TreeShape::for_size(16, 0), None);
    assert_eq!(TreeShape::for_size(3, 1), None);
    let shapes = buildable();
    assert_eq!(shapes.len(), 10);
    for s in shapes {
        assert!(s.trunk >= 4 && s.joints_per_branch >= 6, "{s:?}");
        assert!(JOINTS.contains(&s.joints()), "{s:?}");
    }
}

#[test]
fn a_tree_has_unit_twists_a_prismatic_track_and_branches_on_the_trunk_end() {
    let s = shape(5, 3, 7);
    let m = tree(s, 7);
    assert_eq!(m.nq(), s.joints());
    for (i, j) in m.joints().iter().enumerate() {
        let (v, w) = (j.twist.fixed_rows::<3>(0), j.twist.fixed_rows::<3>(3));
        match j.kind {
            JointKind::Prismatic => {
                assert_eq!(i, 0, "only the first trunk joint slides");
                assert!((v.norm() - 1.0).abs() < 1e-12 && w.norm() == 0.0, "{}", j.name);
            }
            JointKind::Revolute => {
                assert!((w.norm() - 1.0).abs() < 1e-12 && w.dot(&v).abs() < 1e-12, "{}", j.name);
            }
        }
        let expected_parent = match i {
            0 => None,
            i if i < s.trunk => Some(i - 1),
            i if (i - s.trunk) % s.joints_per_branch == 0 => Some(s.trunk - 1),
            i => Some(i - 1),
        };
        assert_eq!(j.parent, expected_parent.map(JointId::new), "{}", j.name);
        assert!(j.inertia.mass > 0.0);
        let moments = j.inertia.rotational.symmetric_eigenvalues();
        assert!(moments.iter().all(|&e| e > 0.0), "{}: {moments:?}", j.name);
    }
    assert_eq!(m.joint(JointId::new(1)).limits.upper, 2.8);
    assert_eq!(m.joint(JointId::new(1)).limits.acceleration, Some(2.0));
}

#[test]
fn each_branch_ends_in_its_end_effector() {
    let s = shape(4, 4, 6);
    let m = tree(s, 3);
    assert_eq!(m.frame_names(), ["E1", "E2", "E3", "E4"]);
    for (b, frame) in m.frames().iter().enumerate() {
        let last = JointId::new(s.trunk + (b + 1) * s.joints_per_branch - 1);
        assert_eq!(frame.joint, Some(last), "{}", frame.name);
        assert!(m.joints().iter().all(|j| j.parent != Some(last)), "{} is on a leaf", frame.name);
        assert_eq!(m.supports(FrameId::new(b)).len(), s.trunk + s.joints_per_branch);
        // The last link is a rod from its joint's axis to the tip: the far
        // end of the rod through the tip and the centre of mass is on the axis.
        let joint = m.joint(last);
        let on_axis = joint.inertia.com * 2.0 - frame.pose0.translation;
        let (v, w) = (joint.twist.fixed_rows::<3>(0), joint.twist.fixed_rows::<3>(3));
        assert!((v + w.cross(&on_axis)).norm() < 1e-12, "{}", frame.name);
        let length = (frame.pose0.translation - on_axis).norm();
        assert!((0.1..=0.3).contains(&length), "{}: last link {length} m", frame.name);
    }
}

#[test]
fn the_same_seed_gives_the_same_tree_and_another_seed_another() {
    let s = shape(4, 2, 6);
    let twists = |m: &Model| m.joints().iter().map(|j| j.twist).collect::<Vec<_>>();
    assert_eq!(twists(&tree(s, 11)), twists(&tree(s, 11)));
    assert_ne!(twists(&tree(s, 11)), twists(&tree(s, 12)));
}

#[test]
fn forward_kinematics_at_zero_gives_each_frames_zero_pose() {
    for s in buildable() {
        let m = tree(s, TREE_SEED);
        let mut data = KinData::new(&m);
        forward_kinematics(&m, &mut data, &vec![0.0; m.nq()]);
        for (f, frame) in m.frame_ids().zip(m.frames()) {
            let g = data.frame_pose(f);
            assert!((g.rotation - frame.pose0.rotation).amax() < 1e-12, "{s:?} {}", frame.name);
            assert!((g.translation - frame.pose0.translation).amax() < 1e-12, "{s:?} {}", frame.name);
        }
    }
}

#[test]
fn every_end_effector_has_a_full_rank_jacobian_and_all_of_them_together_too() {
    let mut rng = Lcg(5);
    for s in buildable() {
        let m = tree(s, TREE_SEED);
        let q = random_q(&m, &mut rng);
        let mut data = KinData::new(&m);
        forward_kinematics(&m, &mut data, &q);
        let k = m.frames().len();
        let mut stacked = DMatrix::zeros(6 * k, m.nq());
        let mut jac = Matrix6xX::zeros(m.nq());
        for f in 0..k {
            spatial_jacobian_into(&m, &data, FrameId::new(f), &mut jac);
            let sv = jac.clone().svd(false, false).singular_values;
            assert!(sv.min() > 1e-3 * sv.max(), "{s:?} E{}: singular values {sv:?}", f + 1);
            stacked.view_mut((6 * f, 0), (6, m.nq())).copy_from(&jac);
        }
        let sv = stacked.svd(false, false).singular_values;
        assert!(sv.min() > 1e-4 * sv.max(), "{s:?}, all effectors: σ_min/σ_max = {}", sv.min() / sv.max());
    }
}

#[test]
fn the_mass_matrix_is_positive_definite() {
    let mut rng = Lcg(9);
    for s in [shape(4, 2, 6), shape(16, 16, 7)] {
        let m = tree(s, TREE_SEED);
        let mut data = DynData::new(&m);
        let mut mass = DMatrix::zeros(m.nq(), m.nq());
        mass_matrix_into(&m, &mut data, &random_q(&m, &mut rng), &mut mass);
        assert!((&mass - mass.transpose()).amax() < 1e-9 * mass.amax());
        assert!(mass.cholesky().is_some(), "{s:?}");
    }
}

/// The scaling bench times free motion: every step solved by the dense
/// cascade, without clarabel (here on the smallest tree and the two with
/// the shortest branches, the worst conditioned).
#[test]
fn the_scaling_loop_tracks_every_end_effector_in_free_motion() {
    for s in [shape(4, 2, 6), shape(8, 8, 7), shape(16, 16, 7)] {
        let m = tree(s, TREE_SEED);
        let mut qp = scaling_qp(&m);
        let q0 = vec![0.0; m.nq()];
        // Out to the turn-around, through the peak speed.
        let steps = trajectory(&m, &mut qp, &q0, &scaling_motion(&m), 200);
        let t = time_steps(&m, &mut qp, &steps, 0, trident::experiment::bench::Clock::Wall);
        assert_eq!((t.failed, t.degraded, t.clarabel_steps), (0, 0, 0), "{s:?}");
        assert!(t.median > 0.0 && t.median <= t.p99 && t.p99 <= t.max);
    }
}

#[test]
fn the_exponent_fit_recovers_a_power_law() {
    let law = |c: f64, e: f64| JOINTS.iter().map(|&n| (n as f64, c * (n as f64).powf(e))).collect::<Vec<_>>();
    assert!((fit_exponent(&[law(3.0, 1.5)]).unwrap() - 1.5).abs() < 1e-12);
    // One slope, an intercept per group.
    let e = fit_exponent(&[law(3.0, 0.8), law(50.0, 0.8), vec![(64.0, 7.0)]]).unwrap();
    assert!((e - 0.8).abs() < 1e-12, "{e}");
    assert_eq!(fit_exponent(&[vec![(16.0, 1.0)], vec![(32.0, 2.0)]]), None);
}

/// The free step of a tree, which the QP solves through the normal
/// equations block by block, is the pseudo-inverse's answer: along the
/// scaling loop, on trees of up to 128 joints and 16 end effectors, the QP's
/// θ̇ equals the unified resolver's J⁺ẋ (from nalgebra's SVD) to 1e-9.
#[test]
fn the_free_step_on_every_tree_is_the_pseudo_inverse() {
    use trident::{ResolvedRateSettings, Resolver, State, Status, Target, Unified};
    for s in [shape(4, 2, 6), shape(8, 8, 7), shape(4, 4, 31), shape(16, 16, 7)] {
        let m = tree(s, TREE_SEED);
        let mut qp = scaling_qp(&m);
        let motion = scaling_motion(&m);
        let mut unified = Unified::new(&m, motion.frames(), ResolvedRateSettings::default());
        let steps = trajectory(&m, &mut qp, &vec![0.0; m.nq()], &motion, 200);
        for (state, targets) in steps.iter().step_by(10) {
            // Velocities alone (no pose feedback), from the pseudo-inverse's
            // own speed so that no acceleration bound binds.
            let twists: Vec<Target> = targets.iter().map(|t| Target { pose: None, ..*t }).collect();
            let b = unified.step(&m, &State::at_rest(state.q.clone()), &twists, 0.01).clone();
            let a = qp.step(&m, &State { q: state.q.clone(), qd: b.qd.clone() }, &twists, 0.01);
            assert_eq!(a.status, Status::Solved, "{s:?}");
            let size = b.qd.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let diff = a.qd.iter().zip(&b.qd).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
            assert!(diff <= 1e-9 * size, "{s:?}: QP and pseudo-inverse differ by {diff} of {size}");
            assert!(!qp.report().used_qp, "{s:?}: nothing binds");
        }
    }
}

/// Below tracking, a goal for every joint (here least acceleration, rows
/// θ̇ ≈ θ̇_prev) is met by the point of the tracking solutions nearest it,
/// t + J⁺(ẋ − J t) with t = θ̇_prev, from nalgebra's SVD; so is least
/// velocity (t = 0: J⁺ẋ). The QP gets there without a null-space basis.
#[test]
fn a_joint_goal_below_tracking_is_the_nearest_tracking_solution() {
    use trident::resolve::qp::{FrameAxes, FrameTask, MinAcceleration, MinVelocity, Task};
    use trident::{LevelSpec, QpResolver, QpSettings, Resolver, State, Status, Target};
    for s in [shape(4, 2, 6), shape(8, 8, 7), shape(4, 4, 15)] {
        let m = tree(s, TREE_SEED);
        let n = m.nq();
        let frames: Vec<FrameId> = m.frame_ids().collect();
        let tracking = || {
            LevelSpec::new(
                frames
                    .iter()
                    .map(|&f| Box::new(FrameTask::new(&m, f, FrameAxes::Full, 10.0)) as Box<dyn Task>)
                    .collect(),
            )
        };
        let mut rng = Lcg(17);
        let q = random_q(&m, &mut rng);
        let j = {
            let mut data = KinData::new(&m);
            forward_kinematics(&m, &mut data, &q);
            let mut out = DMatrix::zeros(6 * frames.len(), n);
            let mut jf = Matrix6xX::zeros(n);
            for (k, &f) in frames.iter().enumerate() {
                spatial_jacobian_into(&m, &data, f, &mut jf);
                out.view_mut((6 * k, 0), (6, n)).copy_from(&jf);
            }
            out
        };
        let pinv = j.clone().pseudo_inverse(1e-12).unwrap();
        let targets: Vec<Target> = frames
            .iter()
            .map(|&f| Target { frame: f, twist: nalgebra::Vector6::from_fn(|_, _| 0.05 * rng.next()), pose: None })
            .collect();
        let xd =
            nalgebra::DVector::from_iterator(6 * frames.len(), targets.iter().flat_map(|t| t.twist.iter().copied()));
        for acceleration in [true, false] {
            let lower: Box<dyn Task> = if acceleration { Box::new(MinAcceleration) } else { Box::new(MinVelocity) };
            let mut qp =
                QpResolver::new(&m, vec![tracking(), LevelSpec::new(vec![lower])], QpSettings::default()).unwrap();
            // Moving already at the pseudo-inverse's speed plus a little, so
            // that no acceleration bound binds.
            let qd: Vec<f64> = (&pinv * &xd).iter().map(|v| v + 1e-3 * rng.next()).collect();
            let t = nalgebra::DVector::from_iterator(n, qd.iter().map(|&v| if acceleration { v } else { 0.0 }));
            let want = &t + &pinv * (&xd - &j * &t);
            let got = qp.step(&m, &State { q: q.clone(), qd }, &targets, 0.01);
            assert_eq!(got.status, Status::Solved, "{s:?}");
            let size = want.amax();
            let diff = got.qd.iter().zip(want.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(diff <= 1e-9 * size, "{s:?}, acceleration {acceleration}: off by {diff} of {size}");
            assert!(!qp.report().used_qp);
        }
    }
}
