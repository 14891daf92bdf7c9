//! A URDF robot reaching past an obstacle: the dual arm of
//! tests/urdf/dual_arm.urdf moves its left tool along a line that runs
//! through a sphere, and the QP's clearance dampers keep the forearm and
//! hand capsules off it.
//!
//! Run: `cargo run --release --example urdf_obstacles`

use trident::geometry::{Clearance, Shape};
use trident::nalgebra::Vector3;
use trident::resolve::qp::{FrameAxes, FrameTask, MinVelocity, Task};
use trident::{
    forward_kinematics, load_urdf, Body, ClearanceSettings, KinData, LevelSpec, QpResolver, QpSettings, Resolver,
    Shortfall, State, Status, Target, Twist, UrdfOptions, World,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/urdf/dual_arm.urdf");
    // Every link stays a frame (frames: None), so any link can be a target.
    let robot = load_urdf(path, &UrdfOptions::default())?;
    let model = &robot.model;
    let (left, right) = (model.find_frame("left_tool")?, model.find_frame("right_tool")?);

    // The URDF's only collision primitive is the torso's cylinder
    // (`UrdfLink::collisions`): give the arm capsules by hand, from one
    // link's origin to the next at the zero configuration, on the
    // joint that moves the first (the world's shapes are in the space frame
    // at q = 0 and ride on their joint's product of exponentials).
    let link = |name: &str| robot.links.iter().find(|l| l.name == name).expect("a link of dual_arm.urdf");
    let capsule = |from: &str, to: &str| Body {
        name: from.into(),
        joint: link(from).joint,
        shape: Shape::Capsule { a: link(from).pose0.translation, b: link(to).pose0.translation, radius: 0.03 },
    };
    // The seed of tests/urdf/dual_arm.toml: both arms bent, away from limits.
    let q0 = vec![0.3, 0.4, 0.5, 0.2, -1.2, 0.3, 0.4, 0.01, 0.01, -0.4, -0.5, -0.2, -1.1, -0.3, 0.5];
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, &q0);
    let (g_left, g_right) = (*data.frame_pose(left), *data.frame_pose(right));

    // The line: 24 cm along x; the obstacle sits on it, 1 cm above, halfway.
    let line = Vector3::new(0.24, 0.0, 0.0);
    let obstacle =
        Shape::Sphere { center: g_left.translation + line / 2.0 + Vector3::new(0.0, 0.0, 0.01), radius: 0.04 };
    let settings = ClearanceSettings { influence: 0.12, safety: 0.03, ..ClearanceSettings::default() };
    let world = World {
        bodies: vec![
            capsule("left_forearm", "left_wrist"),
            capsule("left_hand", "left_tool"),
            Body { name: "ball".into(), joint: None, shape: obstacle },
        ],
        settings,
        ..World::default()
    };

    // Level 1: the left tool's position and the right tool's full pose;
    // level 2: the least joint speed. The dampers are hard constraints on
    // every level, so tracking gives way near the ball, never clearance.
    let position = FrameAxes::Axes { position: [true; 3], orientation: [false; 3] };
    let tracking: Vec<Box<dyn Task>> = vec![
        Box::new(FrameTask::new(model, left, position, 10.0)),
        Box::new(FrameTask::new(model, right, FrameAxes::Full, 10.0)),
    ];
    let levels = vec![LevelSpec::new(tracking), LevelSpec::new(vec![Box::new(MinVelocity)])];
    let mut qp = QpResolver::with_world(model, levels, QpSettings::default(), world.clone())?;
    // An independent check of the distances, on the same bodies.
    let mut check = Clearance::new(model, world);

    let (dt, steps, duration) = (0.01, 300, 2.0);
    let mut state = State::at_rest(q0);
    let (mut degraded, mut closest) = (0, f64::INFINITY);
    println!("{:>5} {:>12} {:>14}  status", "t [s]", "tool [mm]", "clearance [mm]");
    for k in 1..=steps {
        let t = k as f64 * dt;
        let s = (t / duration).min(1.0); // the line for 2 s, then hold
        let mut goal = g_left;
        goal.translation += line * s;
        let v = if t < duration { line / duration } else { Vector3::zeros() };
        let targets = [
            Target { frame: left, twist: Twist::new(v.x, v.y, v.z, 0.0, 0.0, 0.0), pose: Some(goal) },
            Target { frame: right, twist: Twist::zeros(), pose: Some(g_right) },
        ];
        // The result borrows the resolver: copy what outlives the next call.
        let result = qp.step(model, &state, &targets, dt);
        let status = result.status;
        // Within influence (12 cm) the dampers cap the speed toward the ball,
        // so the tool lags its target and level 1 is Degraded by the hard
        // constraints (Limits: the box and the dampers), until it is past.
        match status {
            Status::Solved => {}
            Status::Degraded { level: 0, cause: Shortfall::Limits, .. } => degraded += 1,
            other => panic!("step {k}: {other:?}"),
        }
        for (q, v) in state.q.iter_mut().zip(&result.qd) {
            *q += v * dt;
        }
        state.qd.copy_from_slice(&result.qd);
        // The report is of this step, at q before integration.
        assert!(qp.report().min_clearance >= settings.safety - 1e-4);

        forward_kinematics(model, &mut data, &state.q);
        check.update(model, &data);
        let d = check.min_distance();
        closest = closest.min(d);
        // The damper's promise, after integration: never below d_s.
        assert!(d >= settings.safety - 1e-4, "t = {t:.2} s: clearance {d} below the safety distance");
        let err = (data.frame_pose(left).translation - goal.translation).norm() * 1e3;
        if k % 25 == 0 {
            println!("{t:>5.2} {err:>12.2} {:>14.2}  {}", d * 1e3, status.as_str());
        }
    }
    // `data` holds the last step's configuration.
    let end = (data.frame_pose(left).translation - (g_left.translation + line)).norm();
    // The ball was in the way (some steps gave way) and the tool got past it.
    assert!(degraded > 0, "the obstacle never constrained the tool");
    assert!(end < 1e-3, "the tool ended {:.1} mm from its target", end * 1e3);
    println!(
        "{degraded} degraded steps; closest approach {:.1} mm (safety {:.0} mm)",
        closest * 1e3,
        settings.safety * 1e3
    );
    Ok(())
}
