//! The benches' workloads on the seed robot are what their names say: at
//! each regime's bench state the free QP workloads are solved in closed
//! form, in the binding ones bounds bind and the active-set method decides, the obstacles are within the dampers'
//! influence, and no resolver fails.

#![cfg(feature = "experiment")]

use trident::experiment::bench::{Method, Regime, SeedBench, Workload, DT};
use trident::geometry::ClearanceSettings;
use trident::resolve::qp::LevelOutcome;
use trident::{Resolver, Status};

#[test]
fn each_bench_state_binds_what_its_regime_says() {
    let seed = SeedBench::new();
    let m = &seed.model;
    let influence = ClearanceSettings::default().influence;
    for regime in Regime::ALL {
        let (state, targets) = seed.bench_state(regime);
        for w in Workload::all().into_iter().filter(|w| w.regime == regime) {
            let Method::Qp { secondary, obstacles } = w.method else {
                let status = seed.resolver(w).step(m, &state, &targets, DT).status;
                assert!(!matches!(status, Status::Failed(_)), "{}: {status}", w.name());
                continue;
            };
            let mut qp = seed.qp(secondary, obstacles, regime);
            let status = qp.step(m, &state, &targets, DT).status;
            let report = qp.report();
            match regime {
                Regime::Free => assert!(status.is_solved() && !report.used_qp, "{}: {status}", w.name()),
                // Bounds bind: the active-set method decides.
                _ => {
                    let active_set = report.levels.iter().all(|l| l.outcome == LevelOutcome::ActiveSet);
                    assert!(active_set && !report.used_qp, "{}: {:?}", w.name(), report.levels);
                    assert!(!report.active.is_empty() && !matches!(status, Status::Failed(_)), "{}: {status}", w.name())
                }
            }
            if obstacles > 0 {
                assert!(report.min_clearance < influence, "{}: nearest {}", w.name(), report.min_clearance);
            }
        }
    }
}

#[test]
fn velocity_limits_bind_at_full_speed_and_the_wrist_rolls_start_near_a_limit() {
    let seed = SeedBench::new();
    let m = &seed.model;
    let (state, targets) = seed.bench_state(Regime::VelocityLimitsBind);
    let mut qp = seed.qp(3, 0, Regime::VelocityLimitsBind);
    qp.step(m, &state, &targets, DT);
    let at_speed = qp.report().active.iter().filter(|a| {
        let (lo, hi) = qp.bounds();
        let bound = if a.upper { hi[a.joint.index()] } else { lo[a.joint.index()] };
        bound.abs() == m.joint(a.joint).limits.velocity
    });
    assert!(at_speed.count() >= 2, "active: {:?}", qp.report().active);

    let (q, _) = seed.start(Regime::PositionLimitsBind);
    for &f in &seed.frames {
        let j = m.frame(f).joint.unwrap();
        let l = &m.joint(j).limits;
        let d = (q[j.index()] - l.lower).min(l.upper - q[j.index()]);
        assert!((d - 0.02).abs() < 1e-12, "{}: {d} rad from a limit", m.joint(j).name);
    }
}
