//! One step of the QP resolver on the seed robot, next to the dense damped
//! least-squares step of the same size. Run: `cargo bench --bench qp`.
//!
//! Workloads: both frame tasks only; tasks + 3 strict secondary levels
//! (torque, manipulability, joint centring) in free motion; the same while
//! velocity limits bind; and with 4 obstacles near branch 2.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use trident::geometry::Shape;
use trident::resolve::qp::{
    Body, ClearanceSettings, FrameAxes, FrameTask, JointCentering, Manipulability, MinTorque, Task, World,
};
use trident::{
    forward_kinematics, load_problem, solve_pose, IkSettings, KinData, LevelSpec, Model, PinvSettings, PoseTarget,
    QpResolver, QpSettings, Resolver, Se3, State, Target, Twist, Unified, UnifiedSettings,
};

fn levels(model: &Model, frames: &[usize], secondary: bool) -> Vec<LevelSpec> {
    let tracking: Vec<Box<dyn Task>> =
        frames.iter().map(|&f| Box::new(FrameTask::new(model, f, FrameAxes::Full, 10.0)) as Box<dyn Task>).collect();
    let mut out = vec![LevelSpec::new(tracking)];
    if secondary {
        out.push(LevelSpec::new(vec![Box::new(MinTorque)]));
        out.push(LevelSpec::new(vec![Box::new(Manipulability::new(model, frames.to_vec(), 0.5))]));
        out.push(LevelSpec::new(vec![Box::new(JointCentering { gain: 0.2 })]));
    }
    out
}

/// Four balls around branch 2's wrist, within the dampers' influence.
fn obstacles(model: &Model, q: &[f64]) -> World {
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q);
    let e2 = data.frame_pose(model.frame_id("E2").unwrap()).translation;
    let mut bodies = vec![Body {
        name: "tool2".into(),
        joint: Some(10),
        shape: Shape::Capsule { a: Vector3::new(0.0, -0.2, 1.84), b: Vector3::new(0.0, -0.2, 2.14), radius: 0.04 },
    }];
    for (k, d) in [Vector3::x(), -Vector3::x(), Vector3::y(), Vector3::z()].into_iter().enumerate() {
        bodies.push(Body {
            name: format!("ball{k}"),
            joint: None,
            shape: Shape::Sphere { center: e2 + d * 0.2, radius: 0.05 },
        });
    }
    World { bodies, settings: ClearanceSettings::default() }
}

/// The state after 1 s of smooth motion (E2 along a line and turning, E3
/// holding), and the targets of the next step.
fn moving_state(
    model: &Model,
    resolver: &mut dyn Resolver,
    frames: &[usize],
    q0: &[f64],
    speed: f64,
) -> (State, Vec<Target>) {
    let dt = 0.01;
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q0);
    let start: Vec<Se3> = frames.iter().map(|&f| *data.frame_pose(f)).collect();
    let motion = [Twist::new(0.03, -0.02, 0.02, 0.0, 0.0, 0.1) * speed, Twist::zeros()];
    let targets_at = |t: f64| -> Vec<Target> {
        frames
            .iter()
            .zip(&start)
            .zip(motion)
            .map(|((&frame, g0), v)| Target { frame, twist: v, pose: Some(Se3::exp(&(v * t)) * *g0) })
            .collect()
    };
    let mut state = State::at_rest(q0.to_vec());
    for k in 0..100 {
        let qd = resolver.step(model, &state, &targets_at(k as f64 * dt), dt).qd.clone();
        state.q = state.q.iter().zip(&qd).map(|(q, v)| q + v * dt).collect();
        state.qd = qd;
    }
    (state, targets_at(1.0))
}

fn qp(c: &mut Criterion) {
    let p = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let m = &p.model;
    let poses: Vec<PoseTarget> = p.start.pose_targets();
    let q0 = solve_pose(m, &poses, p.start.seed.as_ref().unwrap(), &IkSettings::default()).q;
    let frames: Vec<usize> = poses.iter().map(|t| t.frame).collect();

    let settings =
        UnifiedSettings { pinv: PinvSettings { damping: 0.01, ..PinvSettings::default() }, ..Default::default() };
    let mut dls = Unified::new(m, &frames, settings);
    let (state, targets) = moving_state(m, &mut dls, &frames, &q0, 1.0);
    c.bench_function("step/dense_dls/trinal16", |b| b.iter(|| black_box(dls.step(m, &state, &targets, 0.01).qd[0])));

    let cases: [(&str, bool, f64, bool); 4] = [
        ("step/qp/tasks_only/free", false, 1.0, false),
        ("step/qp/3_levels/free", true, 1.0, false),
        ("step/qp/3_levels/velocity_limits_bind", true, 30.0, false),
        ("step/qp/3_levels/4_obstacles", true, 1.0, true),
    ];
    for (name, secondary, speed, with_obstacles) in cases {
        let world = if with_obstacles { obstacles(m, &q0) } else { World::default() };
        let mut r = QpResolver::with_world(m, levels(m, &frames, secondary), QpSettings::default(), world).unwrap();
        // Free motion: the state the unconstrained minimum-norm motion reaches;
        // binding: the state the QP itself reaches while held at its limits.
        let (state, targets) = if speed > 1.0 {
            moving_state(m, &mut r, &frames, &q0, speed)
        } else {
            moving_state(m, &mut Unified::new(m, &frames, UnifiedSettings::default()), &frames, &q0, speed)
        };
        let status = r.step(m, &state, &targets, 0.01).status;
        let solvers: Vec<String> = r.report().levels.iter().map(|l| format!("{:?}", l.outcome)).collect();
        eprintln!("{name}: {status}; levels solved by {}", solvers.join(", "));
        c.bench_function(name, |b| b.iter(|| black_box(r.step(m, &state, &targets, 0.01).qd[0])));
    }
}

criterion_group!(benches, qp);
criterion_main!(benches);
