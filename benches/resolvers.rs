//! One step of the paper's two resolvers on the seed robot, both end
//! effectors tracked, free and with limits binding (the workloads of
//! `trident::experiment::bench`), and position IK to the paper's initial poses.
//! Run: `cargo bench --bench resolvers`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use trident::experiment::bench::{Method, Regime, SeedBench, Workload, DT};
use trident::{load_problem, solve_pose, IkSettings, PoseTarget};

fn resolvers(c: &mut Criterion) {
    let seed = SeedBench::new();
    let m = &seed.model;
    for regime in Regime::ALL {
        let (state, targets) = seed.bench_state(regime);
        for method in [Method::Unified, Method::Wrist] {
            let w = Workload { method, regime };
            let mut r = seed.resolver(w);
            let name = format!("step/{}", w.name());
            eprintln!("{name}: {}", r.step(m, &state, &targets, DT).status);
            c.bench_function(&name, |b| b.iter(|| black_box(r.step(m, &state, &targets, DT).qd[0])));
        }
    }

    let p = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let poses: Vec<PoseTarget> = p.start.pose_targets();
    let start = p.start.seed.clone().unwrap();
    c.bench_function("ik/paper_initial_poses", |b| {
        b.iter(|| black_box(solve_pose(&p.model, &poses, &start, &IkSettings::default())))
    });
}

criterion_group!(benches, resolvers);
criterion_main!(benches);
