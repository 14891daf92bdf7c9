//! A closed-loop planner on the seed robot: E2 follows a 6 cm line while
//! E3 holds its pose, with the least joint torque below the tracking.
//!
//! Run: `cargo run --release --example planner_loop`

use trident::nalgebra::Vector3;
use trident::resolve::qp::{FrameAxes, FrameTask, MinTorque, Task};
use trident::scenario::{Motion, TimeScaling, Trajectory};
use trident::{
    forward_kinematics, load_problem, solve_pose, IkSettings, IkStatus, KinData, LevelSpec, QpResolver, QpSettings,
    Resolver, State, Status, Target, Twist,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let problem = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml"))?;
    let model = &problem.model;
    let (e2, e3) = (model.find_frame("E2")?, model.find_frame("E3")?);

    // Position IK to the file's start poses; the seed keeps it away from the
    // wrist singularities, so it must converge.
    let seed = problem.start.seed.as_deref().ok_or("trinal16.toml has a seed")?;
    let start = solve_pose(model, &problem.start.pose_targets(), seed, &IkSettings::default());
    assert_eq!(start.status, IkStatus::Converged, "IK to the start poses");

    // Level 1: both end effectors' full poses (12 rows of 16 joints); level 2
    // spends the 4 directions left on the least torque.
    let tracking: Vec<Box<dyn Task>> = vec![
        Box::new(FrameTask::new(model, e2, FrameAxes::Full, 10.0)),
        Box::new(FrameTask::new(model, e3, FrameAxes::Full, 10.0)),
    ];
    let levels = vec![LevelSpec::new(tracking), LevelSpec::new(vec![Box::new(MinTorque)])];
    let mut qp = QpResolver::new(model, levels, QpSettings::default())?;

    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, &start.q);
    let (g2, g3) = (*data.frame_pose(e2), *data.frame_pose(e3));

    // 2.5 s at 100 Hz: E2 moves 6 cm along (1, 0, −1)/√2, E3 holds. The
    // line starts and ends at rest (quintic time scaling): the joints'
    // acceleration limits (1.5 rad/s², 0.015 rad/s a step) could not jump to
    // a constant speed, and the first step would be Degraded { cause: Limits }.
    let (dt, steps) = (0.01, 250);
    let duration = steps as f64 * dt;
    let line = Vector3::new(1.0, 0.0, -1.0).normalize() * 0.06;
    let path = Trajectory::new(g2).then(Motion::Line { by: line }, duration, TimeScaling::Quintic)?;
    let mut state = State::at_rest(start.q.clone());
    println!("{:>5} {:>10} {:>10}  status", "t [s]", "E2 [mm]", "E3 [mm]");
    for k in 1..=steps {
        let t = k as f64 * dt;
        // The pose wanted at the end of this step, and the feed-forward
        // spatial twist.
        let (goal2, twist, _) = path.at(t);
        let targets = [
            Target { frame: e2, twist, pose: Some(goal2) },
            Target { frame: e3, twist: Twist::zeros(), pose: Some(g3) },
        ];
        let result = qp.step(model, &state, &targets, dt);
        // Solved is the norm here; a Degraded step is the QP saying it could
        // not meet a level, which on this short line would be a library bug.
        assert_eq!(result.status, Status::Solved, "step {k} at t = {t:.2} s");

        // Explicit Euler, as the resolver's position bounds assume.
        for (q, v) in state.q.iter_mut().zip(&result.qd) {
            *q += v * dt;
        }
        state.qd.copy_from_slice(&result.qd);
        for (j, joint) in model.joints().iter().enumerate() {
            let (q, l) = (state.q[j], &joint.limits);
            assert!(l.lower <= q && q <= l.upper, "{} = {q} left [{}, {}]", joint.name, l.lower, l.upper);
            assert!(result.qd[j].abs() <= l.velocity * (1.0 + 1e-9), "{} too fast", joint.name);
        }

        forward_kinematics(model, &mut data, &state.q);
        let err2 = (data.frame_pose(e2).translation - goal2.translation).norm() * 1e3;
        let err3 = (data.frame_pose(e3).translation - g3.translation).norm() * 1e3;
        // The feedback keeps both within a fraction of a millimetre.
        assert!(err2 < 0.5 && err3 < 0.5, "t = {t:.2} s: E2 {err2:.3} mm, E3 {err3:.3} mm");
        if k % 50 == 0 {
            println!("{t:>5.2} {err2:>10.4} {err3:>10.4}  {}", result.status.as_str());
        }
    }

    // E2 is at the end of its line, 6 cm from where it started.
    let moved = data.frame_pose(e2).translation - g2.translation;
    assert!((moved - line).norm() < 5e-4);
    println!("E2 moved {:.1} mm; every step solved, every joint within its limits", moved.norm() * 1e3);
    Ok(())
}
