//! Forward kinematics and Jacobians of the seed robot.
//! Run: `cargo bench --bench kinematics`.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Matrix6xX;
use trident::kinematics::{manipulability_gradient_into, spatial_jacobian_into};
use trident::{forward_kinematics, load_problem, KinData, StackedJacobian};

fn kinematics(c: &mut Criterion) {
    let p = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let m = &p.model;
    let frames = [m.frame_id("E2").unwrap(), m.frame_id("E3").unwrap()];
    let q: Vec<f64> = (0..m.nq()).map(|i| 0.1 * i as f64 - 0.7).collect();
    let mut data = KinData::new(m);
    let mut stacked = StackedJacobian::new(m, &frames);
    let mut jac = Matrix6xX::zeros(m.nq());
    let mut grad = vec![0.0; m.nq()];

    c.bench_function("fk/trinal16", |b| b.iter(|| forward_kinematics(m, &mut data, black_box(&q))));
    c.bench_function("fk+stacked_jacobian/trinal16", |b| {
        b.iter(|| {
            forward_kinematics(m, &mut data, black_box(&q));
            stacked.update(&data);
            black_box(stacked.matrix());
        })
    });
    c.bench_function("fk+dense_jacobians/trinal16", |b| {
        b.iter(|| {
            forward_kinematics(m, &mut data, black_box(&q));
            for &f in &frames {
                spatial_jacobian_into(m, &data, f, &mut jac);
                black_box(&jac);
            }
        })
    });
    forward_kinematics(m, &mut data, &q);
    c.bench_function("manipulability_gradient/E2", |b| {
        b.iter(|| black_box(manipulability_gradient_into(m, &data, frames[0], &mut grad)))
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);
