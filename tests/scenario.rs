//! Scenario primitives: continuity, twists as derivatives of poses, and
//! exact end poses.

use std::f64::consts::FRAC_PI_2;

use nalgebra::{Matrix3, Vector3};
use trident::math::so3;
use trident::scenario::{Motion, SegmentError, TimeScaling, Trajectory};
use trident::{FrameId, Se3, Twist};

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
fn poses_are_continuous_everywhere_and_at_every_join() {
    for scaling in [TimeScaling::Quintic, TimeScaling::Trapezoidal] {
        let traj = chain(scaling);
        for seg in traj.segments() {
            let t = seg.end_time();
            let (before, _, _) = traj.at(t - 1e-9);
            let (after, _, _) = traj.at(t + 1e-9);
            assert!(distance(&before, &after) < 1e-8, "pose jumps at t = {t}");
        }
        // Between the joins too: over a step h the pose moves no more than
        // the fastest twist (v, ω) of the chain carries it, |v| + √3 |ω| |p|
        // per entry, where a jump would move it by far more.
        let h = 1e-3;
        let samples: Vec<_> = (0..=(traj.duration() / h) as usize).map(|k| traj.at(k as f64 * h)).collect();
        let fastest = samples.iter().map(|(_, v, _)| v.amax()).fold(0.0, f64::max);
        let reach = samples.iter().map(|(g, _, _)| g.translation.norm()).fold(0.0, f64::max);
        let bound = 1.1 * fastest * h * (1.0 + 3f64.sqrt() * reach);
        let mut t = -h;
        while t < traj.duration() + h {
            let moved = distance(&traj.at(t).0, &traj.at(t + h).0);
            assert!(moved <= bound, "{scaling:?}: the pose moves {moved} from t = {t}, more than {bound}");
            t += h;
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
        assert!(matches!(err, SegmentError::Duration(x) if x.to_bits() == d.to_bits()), "{err:?}");
        assert!(err.to_string().contains("duration must be finite and positive"), "{err}");
    }
}

/// (s, ds/dτ, d²s/dτ²) of the trapezoid, derived here: ramps of a quarter
/// of T, a cruise at v = 4/(3T) between (its area, v·3T/4, is 1), the ramps'
/// acceleration v/(T/4) = 16/(3T²), so s = 1/6 at T/4 and 5/6 at 3T/4.
fn trapezoid(u: f64, t: f64) -> (f64, f64, f64) {
    let (v, a) = (4.0 / (3.0 * t), 16.0 / (3.0 * t * t));
    let tau = u * t;
    if u < 0.25 {
        (0.5 * a * tau * tau, a * tau, a)
    } else if u <= 0.75 {
        (1.0 / 6.0 + v * (tau - t / 4.0), v, 0.0)
    } else {
        let r = t - tau;
        (1.0 - 0.5 * a * r * r, a * r, -a)
    }
}

#[track_caller]
fn assert_scaling(got: (f64, f64, f64), want: (f64, f64, f64), what: &str) {
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-14 * (1.0 + y.abs());
    assert!(close(got.0, want.0) && close(got.1, want.1) && close(got.2, want.2), "{what}: {got:?}, want {want:?}");
}

#[test]
fn the_trapezoid_ramps_cruises_and_stops_as_its_closed_form_says() {
    let tr = TimeScaling::Trapezoidal;
    for t in [0.4, 2.5, 7.0] {
        let (v, a) = (4.0 / (3.0 * t), 16.0 / (3.0 * t * t));
        // The corners and the cruise, by hand.
        assert_scaling(tr.at(0.0, t), (0.0, 0.0, a), "start");
        assert_scaling(tr.at(t / 8.0, t), (1.0 / 24.0, v / 2.0, a), "mid-ramp");
        assert_scaling(tr.at(t / 2.0, t), (0.5, v, 0.0), "half way");
        assert_scaling(tr.at(7.0 * t / 8.0, t), (23.0 / 24.0, v / 2.0, -a), "mid-ramp down");
        assert_scaling(tr.at(t, t), (1.0, 0.0, -a), "end");
        // At a corner s and ṡ are continuous and s̈ steps: just before and after.
        for (corner, s, sd, before, after) in [(0.25, 1.0 / 6.0, v, a, 0.0), (0.75, 5.0 / 6.0, v, 0.0, -a)] {
            for (eps, sdd) in [(-1e-12, before), (1e-12, after)] {
                let got = tr.at((corner + eps) * t, t);
                assert!((got.0 - s).abs() < 1e-11 && (got.1 - sd).abs() < 1e-10 * v, "{corner}: {got:?}");
                let side = if eps < 0.0 { "before" } else { "after" };
                assert!((got.2 - sdd).abs() <= 1e-14 * a, "s̈ {side} {corner}: {}, want {sdd}", got.2);
            }
        }
        // Everywhere on a grid, against the closed form above.
        for k in 0..=64 {
            let u = f64::from(k) / 64.0 + 1e-3;
            assert_scaling(tr.at(u * t, t), trapezoid(u.min(1.0), t), &format!("u = {u}"));
        }
        // τ is clamped to [0, T].
        assert_eq!(tr.at(-1.0, t), tr.at(0.0, t));
        assert_eq!(tr.at(2.0 * t, t), tr.at(t, t));
    }
    // The corners themselves belong to the cruise, s̈ = 0 (for these T,
    // T/4 and 3T/4 are exact, so u is exactly 1/4 and 3/4).
    for t in [2.5, 7.0] {
        assert_eq!((tr.at(t / 4.0, t).2, tr.at(0.75 * t, t).2), (0.0, 0.0), "s̈ at the corners, T = {t}");
    }
}

#[test]
fn the_quintic_has_its_closed_form_values() {
    let q = TimeScaling::Quintic;
    for t in [0.4, 2.5, 7.0] {
        // u = 1/4: s = 10/64 − 15/256 + 6/1024, ṡ = 30 u²(1 − u)²/T, s̈ = 60 u(1 − u)(1 − 2u)/T².
        assert_scaling(q.at(t / 4.0, t), (106.0 / 1024.0, 270.0 / 256.0 / t, 5.625 / (t * t)), "u = 1/4");
        assert_scaling(q.at(t / 2.0, t), (0.5, 1.875 / t, 0.0), "u = 1/2");
        assert_scaling(q.at(0.75 * t, t), (918.0 / 1024.0, 270.0 / 256.0 / t, -5.625 / (t * t)), "u = 3/4");
        assert_scaling(q.at(0.0, t), (0.0, 0.0, 0.0), "start");
        assert_scaling(q.at(t, t), (1.0, 0.0, 0.0), "end");
        assert_eq!((q.at(-1.0, t), q.at(2.0 * t, t)), (q.at(0.0, t), q.at(t, t)));
    }
}

#[test]
fn segments_run_back_to_back_and_the_frame_holds_before_and_after_them() {
    let by = Vector3::new(0.2, -0.1, 0.3);
    let arc = Motion::Arc { point: Vector3::new(0.0, 0.5, 1.0), axis: Vector3::z(), angle: 0.8 };
    let traj = Trajectory::new(start())
        .then(Motion::Line { by }, 2.0, TimeScaling::Trapezoidal)
        .and_then(|t| t.then(arc, 1.5, TimeScaling::Trapezoidal))
        .unwrap();
    let segs = traj.segments();
    assert_eq!(segs.len(), 2);
    // Each starts when and where the one before ends.
    assert_eq!((segs[0].start_time, segs[0].end_time(), segs[0].start), (0.0, 2.0, start()));
    assert_eq!((segs[1].start_time, segs[1].end_time(), segs[1].start), (2.0, 3.5, segs[0].end()));
    assert_eq!((traj.duration(), traj.end_pose()), (3.5, segs[1].end()));
    let still = |g: Se3| (g, Twist::zeros(), Twist::zeros());
    // Before the start and from the end on, no twist and no rate, though
    // the trapezoid's ramps have a rate at both ends of a segment.
    assert_eq!(traj.at(-1.0), still(start()));
    assert_eq!(traj.at(0.0), still(start()));
    assert_eq!(traj.at(3.5), still(traj.end_pose()));
    assert_ne!(segs[1].at(3.5).2, Twist::zeros());
    // A join belongs to the segment that starts there: it ramps up from it.
    assert_eq!(traj.at(2.0), segs[1].at(2.0));
    assert_ne!(segs[0].at(2.0).2, segs[1].at(2.0).2);
    assert_eq!(Trajectory::new(start()).at(1.0), still(start()));
}

/// A walking scenario's phases: each switch's trajectories start where the
/// switch finds their frames and play their own segments; a switch ends
/// after its longest frame's segments, and the scenario with the last of
/// its trajectories and phases.
#[test]
fn a_switch_s_phase_starts_at_its_poses_and_ends_after_its_longest_frame() {
    use trident::scenario::{Scenario, Switch};
    let line = Motion::Line { by: Vector3::new(0.0, 0.3, 0.0) };
    let quintic = TimeScaling::Quintic;
    let switch = Switch {
        at: 2.5,
        base: FrameId::new(0),
        frames: vec![
            (FrameId::new(1), vec![(Motion::Hold, 1.0, quintic), (line, 2.0, quintic)]),
            (FrameId::new(2), vec![(line, 1.5, quintic)]),
        ],
    };
    assert_eq!(switch.end_time(), 5.5);
    let elsewhere = Se3::new(Matrix3::identity(), Vector3::new(1.0, 2.0, 3.0));
    let pose_of = |f: FrameId| if f == FrameId::new(1) { start() } else { elsewhere };
    let phase = switch.trajectories(pose_of).unwrap();
    assert_eq!(
        phase.iter().map(|(f, t)| (*f, t.duration())).collect::<Vec<_>>(),
        [(FrameId::new(1), 3.0), (FrameId::new(2), 1.5)]
    );
    assert!(distance(&phase[0].1.at(0.0).0, &start()) < 1e-15);
    let end = phase[1].1.end_pose();
    assert!((end.translation - Vector3::new(1.0, 2.3, 3.0)).norm() < 1e-15, "{:?}", end.translation);
    let mut scenario = Scenario {
        dt: 0.01,
        trajectories: vec![(FrameId::new(1), chain(quintic))],
        faults: Vec::new(),
        grasps: Vec::new(),
        switches: vec![switch.clone()],
    };
    // The chain takes 12.5 s, past the phase's end; a later switch outlasts it.
    assert_eq!(scenario.duration(), 12.5);
    scenario.switches.push(Switch { at: 11.0, ..switch });
    assert_eq!(scenario.duration(), 14.0);
    scenario.trajectories.clear();
    scenario.switches.truncate(1);
    assert_eq!(scenario.duration(), 5.5);
}
