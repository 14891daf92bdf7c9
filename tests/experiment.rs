//! `trident run`: a scenario played with a resolver, written as
//! trajectory.csv and summary.json.

#![cfg(feature = "cli")]

use std::path::{Path, PathBuf};
use std::process::Command;

const SCENARIO: &str = r#"
[scenario]
dt = 0.01

[[scenario.frame]]
frame = "E2"
segments = [
  { motion = "hold", duration = 0.3 },
  { motion = "line", by = [0.05, 0.0, 0.0], duration = 1.5 },
]

[[scenario.frame]]
frame = "E3"
segments = [{ motion = "arc", point = [0.0, -1.06, 1.2], axis = [0.0, 0.0, 1.0], angle = 0.3, duration = 1.8 }]
"#;

/// The seed robot with the scenario above and `extra` appended, in a fresh
/// temporary folder.
fn problem(name: &str, extra: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("trident-experiment-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let robot = include_str!("../problems/trinal16.toml");
    let file = dir.join("problem.toml");
    std::fs::write(&file, format!("{robot}\n{SCENARIO}\n{extra}")).unwrap();
    (file, dir.join("out"))
}

fn run(file: &Path, out: &Path) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_trident"))
        .args(["run", file.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    (o.status.code().unwrap(), String::from_utf8(o.stdout).unwrap(), String::from_utf8(o.stderr).unwrap())
}

fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn the_qp_run_tracks_both_frames_within_every_limit() {
    let (file, out) = problem("qp", "");
    let (code, stdout, stderr) = run(&file, &out);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let summary = summary(&out);
    let m = &summary["metrics"];
    for frame in ["E2", "E3"] {
        for key in ["max_position_error", "rms_position_error", "max_orientation_error", "rms_orientation_error"] {
            let v = m["frames"][frame][key].as_f64().unwrap();
            assert!(v < 1e-3, "{frame} {key} = {v}");
        }
        assert!(m["frames"][frame]["min_manipulability"].as_f64().unwrap() > 0.0);
    }
    for kind in ["position", "velocity", "acceleration"] {
        assert_eq!(m["violations"][kind]["count"], 0, "{kind} violations: {}", m["violations"]);
    }
    assert_eq!(m["steps"]["total"], 181);
    assert_eq!((m["steps"]["degraded"].as_u64(), m["steps"]["failed"].as_u64()), (Some(0), Some(0)));
    assert_eq!(m["steps"]["clarabel"].as_u64(), Some(0), "the active-set method needed its last resort");
    assert!(m["torque"]["rms"].as_f64().unwrap() > 0.0 && m["min_clearance"].as_f64().unwrap() > 0.0);
    assert!(m["step_time_us"]["median"].as_f64().unwrap() <= m["step_time_us"]["p99"].as_f64().unwrap());
    assert_eq!(summary["resolver"], "qp");
    // One CSV row per step, a header naming every column, nothing half-written.
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.starts_with("t,q_j0,") && header.ends_with(",min_clearance,status,detail,step_us"));
    assert_eq!(csv.lines().count(), 182);
    let columns = header.split(',').count();
    assert!(csv.lines().all(|l| l.split(',').count() == columns));
    assert!(std::fs::read_dir(&out).unwrap().all(|e| !e.unwrap().file_name().to_string_lossy().ends_with(".tmp")));
}

/// The violations of each kind (position after integration, velocity,
/// acceleration from the step before, from rest), counted here from
/// trajectory.csv and the problem's limits, over steps × joints.
fn recount(file: &Path, out: &Path, dt: f64) -> [usize; 3] {
    let model = trident::load_problem(file).unwrap().model;
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: String| header.iter().position(|h| *h == name).unwrap();
    let mut counts = [0; 3];
    let mut before = vec![0.0; model.nq()];
    for line in lines {
        let row: Vec<f64> = line.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
        for (j, joint) in model.joints().iter().enumerate() {
            let (q, qd) = (row[column(format!("q_{}", joint.name))], row[column(format!("qd_{}", joint.name))]);
            let l = &joint.limits;
            let next = q + qd * dt;
            let excess = [
                (l.lower - next).max(next - l.upper),
                qd.abs() - l.velocity,
                l.acceleration.map_or(0.0, |a| (qd - before[j]).abs() / dt - a),
            ];
            for (count, e) in counts.iter_mut().zip(excess) {
                *count += usize::from(e > 1e-9);
            }
            before[j] = qd;
        }
    }
    counts
}

#[test]
fn the_unified_run_completes_and_reports_its_violations() {
    let (file, out) = problem("unified", "[resolver]\nkind = \"unified\"\n");
    let (code, stdout, stderr) = run(&file, &out);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let summary = summary(&out);
    assert_eq!(summary["resolver"], "unified");
    // The scenario starts at rest and is smooth, so even the limit-blind
    // pseudo-inverse stays inside here.
    let m = &summary["metrics"];
    for kind in ["position", "velocity", "acceleration"] {
        assert_eq!(m["violations"][kind]["count"], 0, "{kind} violations: {}", m["violations"]);
    }
    assert_eq!(recount(&file, &out, 0.01), [0, 0, 0]);
    assert_eq!(summary["metrics"]["steps"]["total"], 181);

    // Ten times as far in the same time: what it breaks is counted, step by
    // step and joint by joint, as the trajectory shows.
    let text = std::fs::read_to_string(&file).unwrap().replace("by = [0.05, 0.0, 0.0]", "by = [0.5, 0.0, 0.0]");
    std::fs::write(&file, text).unwrap();
    let (code, stdout, stderr) = run(&file, &out);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let fast = self::summary(&out);
    let m = &fast["metrics"];
    let counts =
        ["position", "velocity", "acceleration"].map(|k| m["violations"][k]["count"].as_u64().unwrap() as usize);
    assert!(counts[1] > 0 && counts[2] > 0, "{}", m["violations"]);
    assert_eq!(counts, recount(&file, &out, 0.01), "{}", m["violations"]);
}

#[test]
fn a_problem_without_a_scenario_or_with_a_bad_one_writes_nothing() {
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml");
    let out = std::env::temp_dir().join(format!("trident-experiment-{}-none", std::process::id()));
    let (code, _, stderr) = run(&PathBuf::from(robot), &out);
    assert_eq!(code, 2);
    assert!(stderr.contains("no [scenario]"), "{stderr}");
    assert!(!out.exists());
    let (file, out) = problem("bad", "");
    let text = std::fs::read_to_string(&file).unwrap().replace("duration = 1.5", "duration = 0.0");
    std::fs::write(&file, text).unwrap();
    let (code, _, stderr) = run(&file, &out);
    assert_eq!(code, 2);
    assert!(stderr.contains("scenario.frame[0].segments[1].duration") && stderr.contains("positive"), "{stderr}");
    assert!(!out.exists());
}

/// Start poses out of reach (E2 3 m up): the run refuses with the IK's
/// words, and so does a campaign on the problem, with the same error.
#[test]
fn start_poses_out_of_reach_are_refused_by_the_run_and_the_campaign() {
    let (file, out) = problem("reach", "");
    let text =
        std::fs::read_to_string(&file).unwrap().replace("0.8660254037844386, 0.76]", "0.8660254037844386, 3.76]");
    std::fs::write(&file, text).unwrap();
    let (code, _, stderr) = run(&file, &out);
    assert_eq!(code, 2);
    assert!(stderr.contains("the start poses are out of reach (IK"), "{stderr}");
    assert!(!out.exists());
    let p = trident::load_problem(&file).unwrap();
    match trident::experiment::campaign::Robot::from_problem(&p) {
        Err(trident::experiment::CampaignError::Start(trident::experiment::PrepareError::StartOutOfReach {
            file: f,
            residual,
            ..
        })) => assert!(f == file && residual > 1.0, "{f:?} {residual}"),
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("a campaign robot from start poses out of reach"),
    }
}

#[test]
fn the_papers_cabinet_task_with_the_qp_is_tracked_to_1e_4_within_every_limit() {
    let out = std::env::temp_dir().join(format!("trident-experiment-{}-cabinet", std::process::id()));
    let file = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet.toml"));
    let (code, stdout, stderr) = run(&file, &out);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let summary = summary(&out);
    let m = &summary["metrics"];
    for frame in ["E2", "E3"] {
        for key in ["max_position_error", "max_orientation_error"] {
            let v = m["frames"][frame][key].as_f64().unwrap();
            assert!(v < 1e-4, "{frame} {key} = {v}");
        }
    }
    for kind in ["position", "velocity", "acceleration"] {
        assert_eq!(m["violations"][kind]["count"], 0, "{kind}: {}", m["violations"]);
    }
    assert_eq!(m["steps"]["total"], 2001);
    assert_eq!((m["steps"]["degraded"].as_u64(), m["steps"]["failed"].as_u64()), (Some(0), Some(0)));
    assert!(m["min_clearance"].as_f64().unwrap() >= 0.03, "{}", m["min_clearance"]);
    // The plots: one curve per joint or per frame quantity, labelled.
    for (file, labels) in [
        ("joints.svg", vec!["j0", "j15", "Joint positions within their limits"]),
        ("tracking.svg", vec!["position error (", "orientation error (", "E2", "E3"]),
        ("manipulability.svg", vec!["E2", "E3"]),
        ("torque.svg", vec!["j7"]),
        ("clearance.svg", vec!["closest pair", "clearance (mm)", "safety distance"]),
        ("snapshots.svg", vec!["t = 0.0 s, front (y–z)", "t = 20.0 s, top (x–y)"]),
    ] {
        let svg = std::fs::read_to_string(out.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(svg.starts_with("<svg") && !svg.contains("failed"), "{file}");
        for l in labels {
            assert!(svg.contains(l), "{file} lacks {l}");
        }
    }
}

#[test]
fn summary_counts_the_steps_clarabel_decided() {
    // With `solver = "clarabel"` every step is clarabel's: the counter is not
    // stuck at the 0 the active-set runs report.
    let (file, out) = problem("clarabel", "[resolver]\nkind = \"qp\"\nsolver = \"clarabel\"\n");
    let (code, stdout, stderr) = run(&file, &out);
    assert_eq!(code, 0, "{stdout}{stderr}");
    let steps = &summary(&out)["metrics"]["steps"];
    assert_eq!((steps["total"].as_u64(), steps["clarabel"].as_u64()), (Some(181), Some(181)), "{steps}");
}
