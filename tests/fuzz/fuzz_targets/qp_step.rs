//! A short run of `QpResolver::step` on the seed robot, with its levels,
//! obstacles, locked and limp joints, states, targets and dt all taken from
//! the input, NaN, infinity and huge values included: every step returns
//! finite joint velocities of the right length, within the velocity limits
//! of every driven joint unless it failed, and never panics.
#![no_main]

use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use trident::experiment::bench::SeedBench;
use trident::{JointId, Mode, QpResolver, QpSettings, Resolver, Se3, State, Status, Target, Twist};

fn seed() -> &'static SeedBench {
    static SEED: OnceLock<SeedBench> = OnceLock::new();
    SEED.get_or_init(SeedBench::new)
}

/// The input as numbers: a tag byte chooses a raw f64 (any bits: NaN,
/// infinity, subnormals) or, more often, a small value in [-scale, scale].
struct Numbers<'a>(&'a [u8]);

impl Numbers<'_> {
    fn byte(&mut self) -> u8 {
        let (&b, rest) = self.0.split_first().unwrap_or((&0, &[]));
        self.0 = rest;
        b
    }

    fn number(&mut self, scale: f64) -> f64 {
        if self.byte() % 8 == 0 {
            f64::from_le_bytes(std::array::from_fn(|_| self.byte()))
        } else {
            let v = i16::from_le_bytes([self.byte(), self.byte()]);
            f64::from(v) / 32768.0 * scale
        }
    }

    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

fuzz_target!(|data: &[u8]| {
    let bench = seed();
    let (m, n) = (&bench.model, bench.model.nq());
    let mut input = Numbers(data);
    let config = input.byte();
    let obstacles = [0, 2, 4, 16][usize::from(config & 3)];
    let secondary = usize::from(config >> 2 & 3);
    let settings = QpSettings {
        mode: if config & 16 != 0 { Mode::Weighted } else { Mode::Strict },
        warm_start: config & 32 == 0,
        ..QpSettings::default()
    };
    let world = if obstacles == 0 { Default::default() } else { bench.obstacles(&bench.q_start, obstacles) };
    let Ok(mut qp) = QpResolver::with_world(m, bench.levels(secondary), settings, world) else { return };
    let faults = input.byte();
    let mut free = vec![false; n];
    if faults & 1 != 0 {
        qp.lock(JointId::new(usize::from(input.byte()) % n));
    }
    if faults & 2 != 0 {
        let j = usize::from(input.byte()) % n;
        let damping = input.number(2.0);
        free[j] = qp.release(m, JointId::new(j), damping).is_ok();
    }
    let mut state = State::at_rest(bench.q_start.clone());
    for _ in 0..4 {
        if input.is_empty() {
            break;
        }
        // Either on from the last step, or a state of the input's own.
        if input.byte() & 1 != 0 {
            state.q = bench.q_start.iter().map(|q| q + input.number(3.0)).collect();
            state.qd = (0..n).map(|_| input.number(2.0)).collect();
        }
        let targets: Vec<Target> = bench
            .frames
            .iter()
            .map(|&frame| {
                let twist = Twist::from_fn(|_, _| input.number(1.0));
                let pose = (input.byte() & 1 != 0).then(|| Se3::exp(&Twist::from_fn(|_, _| input.number(2.0))));
                Target { frame, twist, pose }
            })
            .collect();
        let dt = if input.byte() & 3 == 0 { input.number(1.0) } else { 0.001 + input.number(0.05).abs() };
        let result = qp.step(m, &state, &targets, dt).clone();
        assert_eq!(result.qd.len(), n);
        assert!(result.qd.iter().all(|v| v.is_finite()), "non-finite qd {:?} ({})", result.qd, result.status);
        if !matches!(result.status, Status::Failed(_)) {
            for (j, joint) in m.joints().iter().enumerate().filter(|&(j, _)| !free[j]) {
                let v = joint.limits.velocity;
                assert!(
                    result.qd[j].abs() <= v * (1.0 + 1e-6) + 1e-9,
                    "joint {j}: |{}| > {v} ({})",
                    result.qd[j],
                    result.status
                );
            }
        }
        state.q = state.q.iter().zip(&result.qd).map(|(q, v)| q + v * dt).collect();
        state.qd = result.qd;
    }
});
