//! One step of the QP resolver on the seed robot, next to the dense damped
//! least-squares step of the same size, at the bench states of
//! `trident::experiment::bench` (free motion, velocity limits binding, a joint at its
//! position limit). Run: `cargo bench --bench qp`.
//!
//! Workloads: both frame tasks, then 0, 1, 2 or 3 strict secondary levels
//! (torque, manipulability, joint centring); with 3 levels, 0, 4 or 16
//! obstacles near the tools. The full workload (tasks, 3 levels, limits,
//! 4 obstacles) runs free and binding. `trident bench-scaling --workloads`
//! times the same workloads step by step, with the 99th percentile.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use trident::experiment::bench::{Method, Regime, SeedBench, Workload, DT};
use trident::Resolver;

fn qp(c: &mut Criterion) {
    let seed = SeedBench::new();
    let m = &seed.model;
    let states = Regime::ALL.map(|regime| seed.bench_state(regime));
    for w in Workload::all() {
        let (state, targets) = &states[Regime::ALL.iter().position(|&r| r == w.regime).unwrap()];
        let name = format!("step/{}", w.name());
        let mut r: Box<dyn Resolver> = match w.method {
            Method::DenseDls => seed.resolver(w),
            Method::Qp { secondary, obstacles } => {
                // What the bench is about: how each level was solved, and what binds.
                let mut qp = seed.qp(secondary, obstacles, w.regime);
                let status = qp.step(m, state, targets, DT).status;
                let report = qp.report();
                let solvers: Vec<String> = report.levels.iter().map(|l| l.outcome.describe()).collect();
                eprintln!(
                    "{name}: {status}; levels solved by {}; {} bounds and {} dampers active, nearest obstacle {:.3} m",
                    solvers.join(", "),
                    report.active.len(),
                    report.active_clearance.len(),
                    report.min_clearance
                );
                Box::new(qp)
            }
            Method::Unified | Method::Wrist => continue, // benches/resolvers.rs
        };
        c.bench_function(&name, |b| b.iter(|| black_box(r.step(m, state, targets, DT).qd[0])));
    }
}

criterion_group!(benches, qp);
criterion_main!(benches);
