//! Actuator faults in scenarios: a joint locked part-way through a run.

use trident::experiment::prepare;
use trident::{load_problem, parse_problem};

const FAULTS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet_faults.toml");

#[test]
fn a_locked_joint_holds_from_its_fault_on_and_the_task_carries_on() {
    let p = load_problem(FAULTS).expect("the bundled fault scenario loads");
    let faults = p.scenario.as_ref().unwrap().faults.clone();
    assert_eq!(faults.len(), 3);
    let mut prepared = prepare(&p, None).expect("it can run");
    let log = prepared.play(&p, &mut |_, _| {});
    for f in &faults {
        let from = log.steps.iter().position(|s| s.t >= f.at - 1e-9).unwrap();
        let held = log.steps[from].q[f.joint];
        assert!(log.steps[..from].iter().any(|s| s.qd[f.joint] != 0.0), "joint {} moved before", f.joint);
        for s in &log.steps[from..] {
            assert_eq!((s.q[f.joint], s.qd[f.joint]), (held, 0.0), "joint {} at t = {}", f.joint, s.t);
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
    assert!(err.contains("only the QP resolver"), "{err}");

    let err = parse_problem(&with("", "joint = \"j99\"\nat = 1.0"), path).unwrap_err().to_string();
    assert!(err.starts_with("faults.toml:6:1: scenario.fault[0].joint: no joint `j99`"), "{err}");
    let err = parse_problem(&with("", "joint = \"j3\"\nat = -1.0"), path).unwrap_err().to_string();
    assert!(err.contains("scenario.fault[0].at: must be a finite time"), "{err}");
}
