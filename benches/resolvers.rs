//! One step of each resolver on the seed robot, both end effectors tracked,
//! and position IK to the paper's initial poses.
//! Run: `cargo bench --bench resolvers`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use trident::{
    forward_kinematics, load_problem, solve_pose, IkSettings, KinData, PoseTarget, Resolver, State, Target, Twist,
    Unified, UnifiedSettings, WristPartitioned, WristSettings,
};

fn resolvers(c: &mut Criterion) {
    let p = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let m = &p.model;
    let poses: Vec<PoseTarget> = p.start.pose_targets();
    let seed = p.start.seed.clone().unwrap();
    let q = solve_pose(m, &poses, &seed, &IkSettings::default()).q;
    let frames: Vec<_> = poses.iter().map(|t| t.frame).collect();
    let mut data = KinData::new(m);
    forward_kinematics(m, &mut data, &q);
    let targets: Vec<Target> = frames
        .iter()
        .map(|&f| Target {
            frame: f,
            twist: Twist::new(0.01, 0.0, -0.01, 0.0, 0.05, 0.0),
            pose: Some(*data.frame_pose(f)),
        })
        .collect();
    let state = State::at_rest(q);

    let mut unified = Unified::new(m, &frames, UnifiedSettings::default());
    c.bench_function("step/unified/trinal16", |b| b.iter(|| black_box(unified.step(m, &state, &targets, 0.01).qd[0])));
    let mut wrist = WristPartitioned::new(m, &frames, WristSettings::default()).unwrap();
    c.bench_function("step/wrist/trinal16", |b| b.iter(|| black_box(wrist.step(m, &state, &targets, 0.01).qd[0])));
    c.bench_function("ik/paper_initial_poses", |b| {
        b.iter(|| black_box(solve_pose(m, &poses, &seed, &IkSettings::default())))
    });
}

criterion_group!(benches, resolvers);
criterion_main!(benches);
