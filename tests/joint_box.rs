//! The joint box, the hard limits on θ̇ of one step, against closed forms
//! derived here from the limits, dt and the previous velocity.
//!
//! The numbers are binary fractions (dt = 1/64, a·dt = 1/4, zone = 1/8) so
//! that every bound below is exact in floating point and compared with `==`:
//! a bound off by one rounding is a different formula.

use nalgebra::Vector3;
use trident::resolve::qp::MinVelocity;
use trident::{
    Inertia, JointDef, JointId, JointKind, LevelSpec, Limits, Model, ModelBuilder, QpResolver, QpSettings, Resolver,
    Screw, State, Status,
};

const DT: f64 = 1.0 / 64.0;
const ZONE: f64 = 1.0 / 8.0;

/// Independent prismatic joints on the base, one per set of limits, so each
/// joint's box depends on its own limits alone.
fn joints(limits: &[Limits]) -> Model {
    let mut b = ModelBuilder::new("slides");
    for (k, &l) in limits.iter().enumerate() {
        b = b.joint(JointDef {
            name: format!("s{k}"),
            kind: JointKind::Prismatic,
            parent: None,
            screw: Screw::Axis { axis: Vector3::x(), point: Vector3::zeros() },
            limits: l,
            inertia: Inertia::zero(),
            armature: 0.0,
        });
    }
    b.build().unwrap()
}

fn resolver(model: &Model, zone: f64) -> QpResolver {
    let settings = QpSettings { limit_zone: zone, ..QpSettings::default() };
    QpResolver::new(model, vec![LevelSpec::new(vec![Box::new(MinVelocity)])], settings).unwrap()
}

/// One step at (q, qd_prev): the box, and the answer, which must lie in it.
fn step(qp: &mut QpResolver, model: &Model, q: &[f64], qd: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let r = qp.step(model, &State { q: q.to_vec(), qd: qd.to_vec() }, &[], DT).clone();
    assert!(!matches!(r.status, Status::Failed(_)), "{}", r.status);
    let (lo, hi) = qp.bounds();
    for j in 0..model.nq() {
        assert!(
            lo[j] - 1e-9 <= r.qd[j] && r.qd[j] <= hi[j] + 1e-9,
            "joint {j}: {} outside [{}, {}]",
            r.qd[j],
            lo[j],
            hi[j]
        );
    }
    (lo.to_vec(), hi.to_vec())
}

fn limits(lower: f64, upper: f64, velocity: f64, acceleration: Option<f64>) -> Limits {
    Limits { lower, upper, velocity, acceleration }
}

/// Braking at a in whole steps from speed k·a·dt covers a·dt²·k(k+1)/2:
/// one step at each of the speeds k, k−1, …, 1 (times a·dt).
fn braking_distance(a: f64, k: u32) -> f64 {
    a * DT * DT * f64::from(k * (k + 1)) / 2.0
}

#[test]
fn a_joint_braking_at_its_acceleration_bound_stops_at_the_limit_in_whole_steps() {
    let a = 16.0; // a·dt = 1/4
    let model = joints(&[limits(-1.0, 1.0, 100.0, Some(a)), limits(-1.0, 1.0, 100.0, Some(a))]);
    let mut qp = resolver(&model, ZONE);
    let k0 = 6;
    // Joint 0 runs toward the upper limit, joint 1, mirrored, toward the lower
    // one, each arriving at the speed braking allowed one step before.
    let d = braking_distance(a, k0);
    let (mut q, mut qd) = (vec![1.0 - d, -1.0 + d], vec![f64::from(k0 + 1) * a * DT, -f64::from(k0 + 1) * a * DT]);
    for k in (0..=k0).rev() {
        let (lo, hi) = step(&mut qp, &model, &q, &qd);
        // Exactly the braking speed, and no slower than braking at a allows:
        // the box is that one speed.
        let speed = f64::from(k) * a * DT;
        assert_eq!((lo[0], hi[0]), (speed, speed), "toward the upper limit, {k} steps out");
        assert_eq!((lo[1], hi[1]), (-speed, -speed), "toward the lower limit, {k} steps out");
        assert!(qp.report().conflicts.braking.is_empty());
        for j in 0..2 {
            q[j] += hi[j] * DT;
        }
        qd.copy_from_slice(&hi);
        // After a step at speed k the joint is k − 1 steps out.
        assert_eq!((q[0], q[1]), (1.0 - braking_distance(a, k.saturating_sub(1)), -q[0]));
    }
    // At rest on the limits: it may leave them, within one step's acceleration, but not pass them.
    assert_eq!((q, &qd), (vec![1.0, -1.0], &vec![0.0, 0.0]));
    let (lo, hi) = step(&mut qp, &model, &[1.0, -1.0], &[0.0, 0.0]);
    assert_eq!((lo, hi), (vec![-a * DT, 0.0], vec![0.0, a * DT]));
}

#[test]
fn a_joint_may_brake_at_its_acceleration_bound_and_close_in_reaches_the_limit_in_one_step() {
    // Joint 0, at the braking speed 3 steps out, may keep it or brake by a·dt.
    // Joint 1, with a bound so large that braking is no limit, may cover the
    // distance to the limit in this step and no more.
    let (a, large) = (16.0, 1.0e6);
    let near = 1.0 / 1024.0;
    let model = joints(&[limits(-1.0, 1.0, 100.0, Some(a)), limits(-1.0, 1.0, 100.0, Some(large))]);
    let mut qp = resolver(&model, ZONE);
    let (lo, hi) = step(&mut qp, &model, &[1.0 - braking_distance(a, 3), 1.0 - near], &[3.0 * a * DT, 0.0]);
    assert_eq!((lo[0], hi[0]), (2.0 * a * DT, 3.0 * a * DT));
    assert_eq!((lo[1], hi[1]), (-100.0, near / DT));
}

#[test]
fn without_an_acceleration_bound_a_joint_slows_down_linearly_in_the_zone() {
    let v = 1.0;
    let model = joints(&[
        limits(-1.0, 1.0, v, None),
        limits(-1.0, 1.0, v, None),
        limits(-1.0, 1.0, v, None),
        limits(-1.0, 1.0, v, None),
    ]);
    let mut qp = resolver(&model, ZONE);
    // A quarter and three quarters into the zone at either end, and outside it.
    let q = [1.0 - ZONE / 4.0, -1.0 + 3.0 * ZONE / 4.0, 1.0 - 2.0 * ZONE, 0.0];
    let (lo, hi) = step(&mut qp, &model, &q, &[0.0; 4]);
    assert_eq!(hi, vec![v / 4.0, v, v, v]);
    assert_eq!(lo, vec![-v, -3.0 * v / 4.0, -v, -v]);
}

#[test]
fn with_no_zone_the_speed_toward_a_limit_is_what_reaches_it_in_one_step() {
    let v = 1.0;
    let model = joints(&[limits(-1.0, 1.0, v, None), limits(-1.0, 1.0, v, None)]);
    // A zone of zero, or less, turns the slow-down off.
    for zone in [0.0, -ZONE] {
        let mut qp = resolver(&model, zone);
        let q = [1.0 - 1.0 / 512.0, -1.0 + 1.0 / 32.0];
        let (lo, hi) = step(&mut qp, &model, &q, &[0.0; 2]);
        assert_eq!(hi, vec![(1.0 / 512.0) / DT, v], "zone {zone}");
        assert_eq!(lo, vec![-v, -v], "zone {zone}: 1/32 away is more than a step at v");
        let (lo, hi) = step(&mut qp, &model, &[1.0, -1.0], &[0.0; 2]);
        assert_eq!((lo, hi), (vec![-v, 0.0], vec![0.0, v]), "zone {zone}: on the limits");
    }
}

#[test]
fn a_joint_past_its_limit_returns_at_its_velocity_limit_or_in_one_step() {
    let v = 1.0;
    let model = joints(&[
        limits(-1.0, 1.0, v, None),
        limits(-1.0, 1.0, v, None),
        limits(-1.0, 1.0, v, None),
        limits(-1.0, 1.0, v, None),
    ]);
    let mut qp = resolver(&model, ZONE);
    // Far past the upper and the lower limit, then just past each: one
    // step at v would not bring the first two back, the last two need less.
    let past = 1.0 / 256.0;
    let q = [1.5, -1.5, 1.0 + past, -1.0 - past];
    let (lo, hi) = step(&mut qp, &model, &q, &[0.0; 4]);
    assert_eq!(hi, vec![-v, v, -past / DT, v]);
    assert_eq!(lo, vec![-v, v, -v, past / DT]);
    // The answer moves them back.
    let qd = &qp.step(&model, &State::at_rest(q.to_vec()), &[], DT).qd;
    assert!(qd[0] < 0.0 && qd[1] > 0.0 && qd[2] < 0.0 && qd[3] > 0.0, "{qd:?}");
}

#[test]
fn past_one_limit_with_the_other_slowing_it_the_box_is_the_midpoint() {
    // Past the lower limit by 1/32, so the way back is at v = 1; the upper
    // limit, 5/128 away, in its zone, allows at most 5/16: the box collapses
    // to the one speed halfway between.
    let model = joints(&[limits(0.0, 1.0 / 128.0, 1.0, None)]);
    let mut qp = resolver(&model, ZONE);
    let (lo, hi) = step(&mut qp, &model, &[-1.0 / 32.0], &[0.0]);
    let mid = 0.5 * (1.0 + 5.0 / 16.0);
    assert_eq!((lo, hi), (vec![mid], vec![mid]));
}

#[test]
fn the_acceleration_bound_keeps_the_speed_within_a_dt_of_the_last() {
    let a = 16.0;
    let model = joints(&[limits(-1.0, 1.0, 2.0, Some(a)), limits(-1.0, 1.0, 2.0, Some(a))]);
    let mut qp = resolver(&model, ZONE);
    // Far from both limits, joint 0 at rest, joint 1 at its velocity limit.
    let (lo, hi) = step(&mut qp, &model, &[0.0, 0.0], &[0.0, 2.0]);
    assert_eq!((lo, hi), (vec![-a * DT, 2.0 - a * DT], vec![a * DT, 2.0]));
    assert!(qp.report().conflicts.braking.is_empty());
}

#[test]
fn past_a_limit_from_rest_the_acceleration_bound_wins_on_the_way_back() {
    let a = 16.0; // a·dt = 1/4, short of the velocity limit 1
    let model =
        joints(&[limits(-1.0, 1.0, 1.0, Some(a)), limits(-1.0, 1.0, 1.0, Some(a)), limits(-1.0, 1.0, 1.0, Some(a))]);
    let mut qp = resolver(&model, ZONE);
    // Joints 0 and 1 far past the lower and the upper limit, at rest: the
    // position limit asks for v back, the acceleration bound allows a·dt, and
    // the acceleration bound wins (a robot switched on past a limit must not
    // jerk). Joint 2 is free to move.
    let (lo, hi) = step(&mut qp, &model, &[-1.5, 1.5, 0.0], &[0.0; 3]);
    assert_eq!((lo, hi), (vec![a * DT, -a * DT, -a * DT], vec![a * DT, -a * DT, a * DT]));
    let conflicts = &qp.report().conflicts;
    assert_eq!((conflicts.outside.as_slice(), conflicts.braking.len()), (&[0, 1].map(JointId::new)[..], 0));
}

#[test]
fn on_a_limit_and_moving_into_it_a_joint_stops_there_though_it_brakes_harder_than_a() {
    let a = 16.0; // a·dt = 1/4: from 1 it can only slow to 3/4 this step
    let model = joints(&[limits(-1.0, 1.0, 2.0, Some(a)), limits(-1.0, 1.0, 2.0, Some(a))]);
    let mut qp = resolver(&model, ZONE);
    // Exactly on the lower and the upper limit, each heading into it at 1:
    // the limit wins, not the acceleration bound (it is not past the limit).
    let (lo, hi) = step(&mut qp, &model, &[-1.0, 1.0], &[-1.0, 1.0]);
    assert_eq!((lo, hi), (vec![0.0, 0.0], vec![0.0, 0.0]));
    let conflicts = &qp.report().conflicts;
    assert_eq!((conflicts.braking.as_slice(), conflicts.outside.len()), (&[0, 1].map(JointId::new)[..], 0));
}

#[test]
fn a_locked_joint_is_held_at_zero_speed() {
    let model = joints(&[limits(-1.0, 1.0, 1.0, Some(16.0)), limits(-1.0, 1.0, 1.0, None)]);
    let mut qp = resolver(&model, ZONE);
    qp.lock(JointId::new(0));
    // Moving and past a limit make no difference to a locked joint.
    let (lo, hi) = step(&mut qp, &model, &[1.5, 0.0], &[0.5, 0.0]);
    assert_eq!((lo, hi), (vec![0.0, -1.0], vec![0.0, 1.0]));
}
