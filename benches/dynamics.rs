//! Dynamics of the seed robot: the mass matrix M(θ) by the composite-rigid-
//! body algorithm and the bias torques h(θ, θ̇) by recursive Newton–Euler,
//! at the free-motion bench state of `benches/qp.rs`.
//! Run: `cargo bench --bench dynamics`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use trident::dynamics::{bias_into, mass_matrix_into, DynData};
use trident::experiment::bench::{Regime, SeedBench};

fn dynamics(c: &mut Criterion) {
    let seed = SeedBench::new();
    let m = &seed.model;
    let (state, _) = seed.bench_state(Regime::Free);
    let mut data = DynData::new(m);
    let mut mass = DMatrix::zeros(m.nq(), m.nq());
    let mut bias = vec![0.0; m.nq()];
    c.bench_function("mass_matrix/trinal16", |b| {
        b.iter(|| mass_matrix_into(m, &mut data, black_box(&state.q), &mut mass))
    });
    c.bench_function("bias/trinal16", |b| {
        b.iter(|| bias_into(m, &mut data, black_box(&state.q), black_box(&state.qd), &mut bias))
    });
}

criterion_group!(benches, dynamics);
criterion_main!(benches);
