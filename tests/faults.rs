//! Actuator faults in scenarios: a joint locked, or let swing freely,
//! part-way through a run.

#![cfg(feature = "experiment")]

use trident::experiment::{prepare, PrepareError};
use trident::scenario::FaultMode;
use trident::{load_problem, parse_problem, JointId};

const FAULTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet_faults.toml");
const SWING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet_swing.toml");

#[test]
fn a_locked_joint_holds_from_its_fault_on_and_the_task_carries_on() {
    let p = load_problem(FAULTS).expect("the bundled fault scenario loads");
    let faults = p.scenario.as_ref().unwrap().faults.clone();
    assert_eq!(faults.len(), 3);
    let mut prepared = prepare(&p, None).expect("it can run");
    let log = prepared.play(&p, &mut |_, _| {});
    for f in &faults {
        let from = log.steps.iter().position(|s| s.t >= f.at - 1e-9).unwrap();
        let j = f.joint.index();
        let held = log.steps[from].q[j];
        assert!(log.steps[..from].iter().any(|s| s.qd[j] != 0.0), "joint {j} moved before");
        for s in &log.steps[from..] {
            assert_eq!((s.q[j], s.qd[j]), (held, 0.0), "joint {j} at t = {}", s.t);
        }
    }
    // One spare degree of freedom is left after the three faults: enough here.
    let m = trident::experiment::Metrics::of(&p.model, &log);
    for (name, f) in &m.frames {
        assert!(f["max_position_error"].as_f64().unwrap() < 1e-4, "{name}: {f}");
        assert!(f["max_orientation_error"].as_f64().unwrap() < 1e-4, "{name}: {f}");
    }
    assert_eq!((m.violations.position.count, m.violations.velocity.count), (0, 0));
    assert!(m.violations.acceleration.count <= faults.len(), "only the brakes themselves: {:?}", m.violations);
}

#[test]
fn faults_need_the_qp_and_a_known_joint() {
    let with = |resolver: &str, fault: &str| {
        format!("include = {FAULTS:?}\n{resolver}\n[scenario]\ndt = 0.01\n[[scenario.fault]]\n{fault}\n")
    };
    let path = std::path::Path::new("faults.toml");
    let p = parse_problem(&with("[resolver]\nkind = \"unified\"", "joint = \"j3\"\nat = 1.0"), path).unwrap();
    let err = prepare(&p, None).err().expect("the unified resolver cannot lock joints");
    assert!(matches!(&err, PrepareError::FaultsNeedQp { file } if file == path), "{err:?}");
    assert!(err.to_string().contains("only the QP resolver"), "{err}");

    let err = parse_problem(&with("", "joint = \"j99\"\nat = 1.0"), path).unwrap_err().to_string();
    assert!(err.starts_with("faults.toml:6:1: scenario.fault[0].joint: no joint `j99`"), "{err}");
    let err = parse_problem(&with("", "joint = \"j3\"\nat = -1.0"), path).unwrap_err().to_string();
    assert!(err.contains("scenario.fault[0].at: must be a finite time"), "{err}");
    let err = parse_problem(&with("", "joint = \"j3\"\nat = 1.0\ndamping = 0.5"), path).unwrap_err().to_string();
    assert!(err.contains("scenario.fault[0].damping: damping is for a joint that swings freely"), "{err}");
    let free = "joint = \"j3\"\nat = 1.0\nmode = \"free\"\ndamping = -1.0";
    let err = parse_problem(&with("", free), path).unwrap_err().to_string();
    assert!(err.contains("scenario.fault[0].damping: must be finite and ≥ 0, got -1"), "{err}");
    let err = parse_problem(&with("", "joint = \"j3\"\nat = 1.0\nmode = \"limp\""), path).unwrap_err().to_string();
    assert!(err.contains("unknown variant `limp`"), "{err}");
}

/// A 1 kg point-like mass 1 m out on a horizontal hinge, under gravity; the
/// hinge's only task is the least velocity, which a free joint cannot obey.
fn pendulum() -> trident::Model {
    use nalgebra::{Matrix3, Vector3};
    use trident::{Inertia, JointDef, JointKind, Limits, ModelBuilder, Screw};
    ModelBuilder::new("pendulum")
        .gravity(Vector3::new(0.0, 0.0, -9.81))
        .joint(JointDef {
            name: "hinge".into(),
            kind: JointKind::Revolute,
            parent: None,
            screw: Screw::Axis { axis: -Vector3::y(), point: Vector3::zeros() },
            limits: Limits { lower: -4.0, upper: 1.0, velocity: 10.0, acceleration: Some(1.0) },
            inertia: Inertia { mass: 1.0, com: Vector3::x(), rotational: Matrix3::identity() * 1e-6 },
            armature: 0.0,
        })
        .build()
        .unwrap()
}

/// Swings the pendulum freed with `damping` from angle `q0` at rest for
/// `duration` s at 1 kHz; the times at which θ̇ turns from positive to
/// negative (the upper turning points, interpolated) and the angles there.
fn swing(damping: f64, q0: f64, duration: f64) -> Vec<(f64, f64)> {
    use trident::resolve::qp::{LevelSpec, MinVelocity, QpResolver, QpSettings};
    use trident::resolve::{Resolver, State};
    let model = pendulum();
    let mut qp = QpResolver::new(&model, vec![LevelSpec::new(vec![Box::new(MinVelocity)])], QpSettings::default())
        .expect("builds");
    qp.release(&model, JointId::new(0), damping).expect("a joint can be freed");
    let dt = 1e-3;
    let mut state = State::at_rest(vec![q0]);
    let mut turns = Vec::new();
    for k in 0..(duration / dt) as usize {
        let qd = qp.step(&model, &state, &[], dt).qd[0];
        assert!(qp.report().levels.iter().all(|l| l.residual.is_finite()));
        if state.qd[0] > 0.0 && qd <= 0.0 {
            let s = state.qd[0] / (state.qd[0] - qd);
            turns.push(((k as f64 + s) * dt, state.q[0] + s * qd * dt));
        }
        state.q[0] += qd * dt;
        state.qd[0] = qd;
    }
    turns
}

/// K(k), the complete elliptic integral of the first kind, by the
/// arithmetic-geometric mean.
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    while (a - b).abs() > 1e-15 {
        (a, b) = ((a + b) / 2.0, (a * b).sqrt());
    }
    std::f64::consts::PI / (2.0 * a)
}

#[test]
fn a_free_joint_swings_as_a_pendulum_with_the_closed_form_period() {
    // Released level, it swings down through a quarter turn and up the other
    // side: amplitude θ₀ = π/2, period 4 √(I / m g l) K(sin(θ₀/2)).
    let inertia = 1.0 + 1e-6;
    let period = 4.0 * (inertia / 9.81f64).sqrt() * elliptic_k((std::f64::consts::PI / 4.0).sin());
    let turns = swing(0.0, 0.0, 2.2 * period);
    assert_eq!(turns.len(), 2, "{turns:?}");
    let measured = turns[1].0 - turns[0].0;
    assert!((measured / period - 1.0).abs() < 1e-4, "period {measured} s, closed form {period} s");
    // No energy is lost: it comes back to level, each time.
    for (t, q) in turns {
        assert!(q.abs() < 1e-3, "at t = {t}: {q}");
    }
}

#[test]
fn a_free_joints_damping_decays_its_swing_at_the_closed_form_rate() {
    // Small swings about hanging down: amplitude ∝ exp(−d t / 2I).
    let (damping, inertia, hanging) = (0.1, 1.0 + 1e-6, -std::f64::consts::FRAC_PI_2);
    let turns = swing(damping, hanging + 0.05, 10.0);
    assert!(turns.len() >= 3, "{turns:?}");
    let rate = damping / (2.0 * inertia);
    for w in turns.windows(2) {
        let ((t0, q0), (t1, q1)) = (w[0], w[1]);
        let expected = (-rate * (t1 - t0)).exp();
        let ratio = (q1 - hanging) / (q0 - hanging);
        assert!((ratio / expected - 1.0).abs() < 2e-3, "ratio {ratio}, closed form {expected}");
    }
}

#[test]
fn a_free_joint_feels_no_torque_and_the_task_carries_on() {
    let p = load_problem(SWING).expect("the bundled free-swing scenario loads");
    let faults = p.scenario.as_ref().unwrap().faults.clone();
    assert!(faults.iter().all(|f| matches!(f.mode, FaultMode::Free { .. })));
    let mut prepared = prepare(&p, None).expect("it can run");
    let log = prepared.play(&p, &mut |_, _| {});
    let peak = log.steps.iter().flat_map(|s| &s.torque).fold(0.0f64, |m, t| m.max(t.abs()));
    for f in &faults {
        let from = log.steps.iter().position(|s| s.t >= f.at - 1e-9).unwrap();
        let after = &log.steps[from..];
        // Only the damping acts on it (τ = −d θ̇), and it does move.
        let FaultMode::Free { damping } = f.mode else { unreachable!() };
        let j = f.joint.index();
        for s in after {
            let tau = s.torque[j] + damping * s.qd[j];
            assert!(tau.abs() <= 1e-6 * peak, "joint {j} at t = {}: τ = {tau}", s.t);
        }
        let swing = after.iter().map(|s| (s.q[j] - after[0].q[j]).abs()).fold(0.0, f64::max);
        // (Locked, it would stay put exactly.)
        assert!(swing > 1e-5, "joint {j} stayed put ({swing} rad)");
        // Before its fault the joint was driven, not free: torque acted on it.
        assert!(log.steps[..from].iter().any(|s| s.torque[j].abs() > 1e-6 * peak));
    }
    let m = trident::experiment::Metrics::of(&p.model, &log);
    for (name, f) in &m.frames {
        assert!(f["max_position_error"].as_f64().unwrap() < 1e-4, "{name}: {f}");
    }
    assert_eq!(m.steps.failed, 0);
}
