//! Scenario primitives: continuity, twists as derivatives of poses, and
//! exact end poses.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Matrix3, Vector3};
use trident::math::so3;
use trident::scenario::{Motion, TimeScaling, Trajectory};
use trident::{Se3, Twist};

fn start() -> Se3 {
    Se3::new(so3::exp(&Vector3::new(0.3, -0.2, 0.5)), Vector3::new(0.4, -0.7, 1.2))
}

/// A door-and-bolt-like chain of every primitive.
fn chain(scaling: TimeScaling) -> Trajectory {
    let hinge = Vector3::new(0.0, 0.5, 1.0);
    Trajectory::new(start())
        .then(Motion::Hold, 1.0, scaling)
        .and_then(|t| t.then(Motion::Line { by: Vector3::new(0.1, 0.0, -0.05) }, 2.0, scaling))
        .and_then(|t| t.then(Motion::Arc { point: hinge, axis: Vector3::z(), angle: FRAC_PI_2 }, 4.0, scaling))
        .and_then(|t| {
            let screw = Motion::Screw { point: hinge, axis: Vector3::x(), angle: 3.0, distance: 0.08 };
            t.then(screw, 3.0, scaling)
        })
        .and_then(|t| t.then(Motion::To { to: start() }, 2.5, scaling))
        .unwrap()
}

fn distance(a: &Se3, b: &Se3) -> f64 {
    (a.to_matrix() - b.to_matrix()).amax()
}

#[test]
fn poses_are_continuous_at_every_join() {
    for scaling in [TimeScaling::Quintic, TimeScaling::Trapezoidal] {
        let traj = chain(scaling);
        for seg in traj.segments() {
            let t = seg.end_time();
            let (before, _, _) = traj.at(t - 1e-9);
            let (after, _, _) = traj.at(t + 1e-9);
            assert!(distance(&before, &after) < 1e-8, "pose jumps at t = {t}");
        }
    }
}

#[test]
fn quintic_twists_and_their_rates_are_continuous_and_vanish_at_joins() {
    let traj = chain(TimeScaling::Quintic);
    for seg in traj.segments() {
        for t in [seg.start_time, seg.end_time()] {
            let (_, v, a) = traj.at(t);
            assert!(v.amax() < 1e-12 && a.amax() < 1e-9, "twist {v} or rate {a} at the join t = {t}");
        }
    }
}

#[test]
fn the_twist_is_the_derivative_of_the_pose_and_the_rate_that_of_the_twist() {
    for scaling in [TimeScaling::Quintic, TimeScaling::Trapezoidal] {
        let traj = chain(scaling);
        let h = 1e-5;
        let mut t = 0.05;
        while t < traj.duration() {
            let (g, v, a) = traj.at(t);
            let (gp, vp, _) = traj.at(t + h);
            let (gm, vm, _) = traj.at(t - h);
            // Spatial twist: ġ g⁻¹, by central differences on the group.
            let fd = (gp * gm.inverse()).log() / (2.0 * h);
            assert!((fd - v).amax() < 1e-7 * (1.0 + v.amax()), "{scaling:?} t = {t}: {fd} against {v}");
            // The trapezoid's acceleration steps, so skip its corners.
            let near_corner = |t: f64| {
                traj.segments()
                    .iter()
                    .any(|s| [0.25, 0.75].iter().any(|f| (t - s.start_time - f * s.duration).abs() < 2.0 * h))
            };
            if scaling == TimeScaling::Quintic || !near_corner(t) {
                let rate = (vp - vm) / (2.0 * h);
                assert!((rate - a).amax() < 1e-5 * (1.0 + a.amax()), "{scaling:?} t = {t}: rate {rate} against {a}");
            }
            let _ = g;
            t += 0.173;
        }
    }
}

#[test]
fn a_line_and_an_arc_reach_their_end_poses_exactly() {
    let by = Vector3::new(0.3, -0.1, 0.2);
    let line = Trajectory::new(start()).then(Motion::Line { by }, 2.0, TimeScaling::Quintic).unwrap();
    let end = line.at(2.0).0;
    assert!((end.translation - (start().translation + by)).amax() < 1e-15);
    assert!((end.rotation - start().rotation).amax() < 1e-15);

    // A handle 0.6 m from a vertical hinge turns a quarter: it swings about
    // the hinge and turns with the door.
    let hinge = Vector3::new(0.2, 0.3, 0.0);
    let handle = Se3::new(Matrix3::identity(), hinge + Vector3::new(0.6, 0.0, 1.0));
    let arc = Motion::Arc { point: hinge, axis: Vector3::z(), angle: FRAC_PI_2 };
    let door = Trajectory::new(handle).then(arc, 4.0, TimeScaling::Quintic).unwrap();
    let end = door.at(4.0).0;
    assert!((end.translation - (hinge + Vector3::new(0.0, 0.6, 1.0))).amax() < 1e-14);
    assert!((end.rotation - so3::exp(&(Vector3::z() * FRAC_PI_2))).amax() < 1e-14);
    // On the way the handle keeps its distance from the hinge and its height.
    for k in 0..=20 {
        let p = door.at(0.2 * k as f64).0.translation - hinge;
        assert!((p.xy().norm() - 0.6).abs() < 1e-14 && (p.z - 1.0).abs() < 1e-14);
    }
}

#[test]
fn a_screw_advances_and_turns_and_a_move_to_a_pose_arrives() {
    let bolt = Se3::from_translation(Vector3::new(0.0, -1.0, 1.5));
    let axis = -Vector3::y();
    let screw = Motion::Screw { point: bolt.translation, axis, angle: 6.0, distance: 0.05 };
    let drawn = Trajectory::new(bolt).then(screw, 3.0, TimeScaling::Quintic).unwrap();
    let end = drawn.end_pose();
    assert!((end.translation - (bolt.translation + axis * 0.05)).amax() < 1e-14);
    assert!((so3::log(&end.rotation) - axis * (6.0 - std::f64::consts::TAU)).amax() < 1e-12);

    let to = Se3::new(so3::exp(&Vector3::new(-0.4, 0.1, 0.9)), Vector3::new(1.0, 2.0, -0.5));
    let moved = Trajectory::new(start()).then(Motion::To { to }, 1.5, TimeScaling::Trapezoidal).unwrap();
    assert!(distance(&moved.at(1.5).0, &to) < 1e-12);
    assert_eq!(moved.at(10.0), (moved.end_pose(), Twist::zeros(), Twist::zeros()));
}

#[test]
fn a_segment_needs_a_finite_positive_duration() {
    for d in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let err = Trajectory::new(start()).then(Motion::Hold, d, TimeScaling::Quintic).unwrap_err();
        assert!(err.contains("duration"), "{err}");
    }
}
