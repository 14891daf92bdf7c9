//! The QP step on synthetic trees (`trident::model::synthetic`) of 16, 32,
//! 64 and 128 joints with 2, 4, 8 and 16 end effectors, each tracked by a
//! 6-D frame task at level 1, at the peak speed of a free motion.
//! Combinations with fewer than 6 joints per branch are not built.
//! Run: `cargo bench --bench scaling`; `trident bench-scaling` prints the
//! same table with the 99th percentile and the fitted exponent.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use trident::experiment::bench::{scaling_motion, scaling_qp, trajectory, DT, TREE_SEED};
use trident::model::synthetic::{tree, TreeShape};
use trident::Resolver;

fn scaling(c: &mut Criterion) {
    for joints in [16, 32, 64, 128] {
        for effectors in [2, 4, 8, 16] {
            let Some(shape) = TreeShape::for_size(joints, effectors) else { continue };
            let m = tree(shape, TREE_SEED);
            let mut qp = scaling_qp(&m);
            let motion = scaling_motion(&m);
            let steps = (motion.peak() / DT).round() as usize;
            let (state, targets) = trajectory(&m, &mut qp, &vec![0.0; m.nq()], &motion, steps + 1).pop().unwrap();
            c.bench_function(&format!("scaling/qp_step/{joints}_joints/{effectors}_effectors"), |b| {
                b.iter(|| black_box(qp.step(&m, &state, &targets, DT).qd[0]))
            });
        }
    }
}

criterion_group!(benches, scaling);
criterion_main!(benches);
