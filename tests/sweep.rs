//! Sweeps: the grid, resuming, sharding, the index and bad sweep tables;
//! and sweeps in bad environments (links out of the folder, a full disk, a
//! copied case, a folder that cannot be written, a closed pipe).

#![cfg(feature = "cli")]

mod common;

use std::path::{Path, PathBuf};
use std::time::SystemTime;

use common::{assert_one_line_error, Scratch};
use trident::experiment::{index, run_sweep, Sweep, SweepError, SweepOptions};
use trident::ProblemError;

const CABINET: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet.toml");

impl Scratch {
    /// Writes a problem file that includes the cabinet task and adds `rest`.
    fn problem(&self, rest: &str) -> PathBuf {
        self.file("sweep.toml", &format!("include = {CABINET:?}\n{rest}"))
    }
}

/// A short version of the cabinet task's opening (0.4 s).
const BASE: &str = r#"
[resolver]
kind = "qp"
gain = 50.0

[[resolver.level]]
tasks = ["E2", "E3"]

[scenario]
dt = 0.02

[[scenario.frame]]
frame = "E2"
segments = [{ motion = "line", by = [0.0, 0.02, 0.0], duration = 0.4 }]

[[scenario.frame]]
frame = "E3"
segments = [{ motion = "hold", duration = 0.4 }]
"#;

/// A 2 × 2 grid.
const GRID: &str = r#"
[sweep]
"resolver.gain" = [20.0, 50.0]
"resolver.locked" = [[], ["j4"]]
"#;

fn load(path: &Path) -> Sweep {
    Sweep::load(path).expect("the sweep loads").expect("the file has a sweep")
}

fn modified(path: &Path) -> SystemTime {
    std::fs::metadata(path).and_then(|m| m.modified()).expect("file exists")
}

fn csv_rows(out: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(out.join("sweep.csv")).expect("sweep.csv");
    text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

#[test]
fn the_grid_varies_the_last_key_fastest_and_sets_each_key() {
    let s = Scratch::new("grid");
    let sweep = load(&s.problem(&format!("{BASE}{GRID}")));
    assert_eq!(sweep.len(), 4);
    let case = sweep.case(1);
    assert_eq!(case.params[0], ("resolver.gain".to_string(), toml::Value::Float(20.0)));
    assert_eq!(case.params[1].1, toml::Value::Array(vec![toml::Value::String("j4".into())]));
    let problem = sweep.problem(&sweep.case(2)).expect("case 2 is a valid problem");
    let spec = problem.resolver.expect("the case has a resolver");
    assert_eq!(spec.gain(), 50.0);
    assert!(spec.as_qp().expect("a QP case").locked.is_empty());
    // The included robot, obstacles and start are kept.
    assert_eq!(problem.model.nq(), 16);
    assert!(problem.world.bodies.iter().any(|b| b.joint.is_none()));
}

#[test]
fn a_sweep_run_twice_does_the_work_once_and_a_half_written_case_is_redone() {
    let s = Scratch::new("resume");
    let sweep = load(&s.problem(&format!("{BASE}{GRID}")));
    let out = s.0.join("out");
    let first = run_sweep(&sweep, &out, SweepOptions::default()).expect("the sweep runs");
    assert_eq!((first.cases, first.ran, first.skipped, first.indexed), (4, 4, 0, 4));
    assert!(first.failed.is_empty());
    let summaries: Vec<PathBuf> = (0..4).map(|i| sweep.case_dir(&out, i).join("summary.json")).collect();
    let stamps: Vec<SystemTime> = summaries.iter().map(|p| modified(p)).collect();

    let again = run_sweep(&sweep, &out, SweepOptions::default()).expect("the sweep runs again");
    assert_eq!((again.ran, again.skipped, again.indexed), (0, 4, 4));
    assert_eq!(stamps, summaries.iter().map(|p| modified(p)).collect::<Vec<_>>(), "no case was rewritten");

    // Interrupted while writing case 3: its summary is missing and its
    // trajectory is cut short.
    let dir = sweep.case_dir(&out, 3);
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    std::fs::write(dir.join("trajectory.csv"), "t,q_j0\n0,").unwrap();
    let redo = run_sweep(&sweep, &out, SweepOptions::default()).expect("the sweep resumes");
    assert_eq!((redo.ran, redo.skipped, redo.indexed), (1, 3, 4));
    let trajectory = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    assert_eq!(trajectory.lines().count(), 1 + 21, "a header and 0.4 s / 0.02 s + 1 steps");
    assert_eq!(stamps[..3], summaries[..3].iter().map(|p| modified(p)).collect::<Vec<_>>()[..]);
    // Nothing temporary is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir).unwrap().filter_map(Result::ok).collect();
    assert!(leftovers.iter().all(|e| !e.file_name().to_string_lossy().ends_with(".tmp")));
}

#[test]
fn shards_split_the_cases_and_the_index_gathers_them() {
    let s = Scratch::new("shards");
    let sweep = load(&s.problem(&format!("{BASE}{GRID}")));
    let out = s.0.join("out");
    let one = run_sweep(&sweep, &out, SweepOptions { shard: Some((1, 3)), jobs: Some(1) }).unwrap();
    assert_eq!((one.cases, one.ran, one.indexed), (2, 2, 2), "cases 0 and 3");
    assert!(sweep.case_dir(&out, 0).join("summary.json").exists());
    assert!(sweep.case_dir(&out, 3).join("summary.json").exists());
    assert!(!sweep.case_dir(&out, 1).exists());
    let two = run_sweep(&sweep, &out, SweepOptions { shard: Some((2, 3)), jobs: Some(1) }).unwrap();
    let three = run_sweep(&sweep, &out, SweepOptions { shard: Some((3, 3)), jobs: Some(1) }).unwrap();
    assert_eq!((two.cases, three.cases, three.indexed), (1, 1, 4));
    assert!(run_sweep(&sweep, &out, SweepOptions { shard: Some((4, 3)), jobs: None }).is_err());

    let rows = csv_rows(&out);
    assert_eq!(rows.len(), 5, "a header and four cases");
    let col = |name: &str| rows[0].iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
    let (case, gain, violations) = (col("case"), col("resolver.gain"), col("violations.position.count"));
    col("frames.E2.max_position_error");
    col("step_time_us.median");
    assert_eq!(rows[1..].iter().map(|r| r[case].as_str()).collect::<Vec<_>>(), ["0", "1", "2", "3"]);
    assert_eq!(rows[4][gain], "50.0");
    assert!(rows[1..].iter().all(|r| r[violations] == "0"));

    // `index` rebuilds the same table from the folders alone.
    let before = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    std::fs::remove_file(out.join("sweep.csv")).unwrap();
    assert_eq!(index(&out).unwrap().rows, 4);
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), before);
}

#[test]
fn a_locked_joint_stays_where_it_started() {
    let s = Scratch::new("locked");
    let sweep = load(&s.problem(&format!("{BASE}{GRID}")));
    let out = s.0.join("out");
    run_sweep(&sweep, &out, SweepOptions { shard: Some((2, 4)), jobs: Some(1) }).unwrap(); // case 1: j4 locked
    let text = std::fs::read_to_string(sweep.case_dir(&out, 1).join("trajectory.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (q4, qd4) = (header.iter().position(|c| *c == "q_j4").unwrap(), header.iter().position(|c| *c == "qd_j4"));
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').take(header.len() - 2).map(|x| x.parse().unwrap_or(f64::NAN)).collect()).collect();
    assert!(rows.iter().all(|r| r[q4] == rows[0][q4] && r[qd4.unwrap()] == 0.0));
}

#[test]
fn a_folder_of_another_sweep_is_refused_before_anything_runs() {
    let s = Scratch::new("other");
    let out = s.0.join("out");
    let sweep = load(&s.problem(&format!("{BASE}{GRID}")));
    run_sweep(&sweep, &out, SweepOptions { shard: Some((1, 4)), jobs: Some(1) }).unwrap();
    let other = load(&s.problem(&format!("{BASE}{}", GRID.replace("[20.0, 50.0]", "[30.0, 50.0]"))));
    let err = run_sweep(&other, &out, SweepOptions::default()).unwrap_err();
    let SweepError::AnotherSweep { path, .. } = &err else { panic!("{err:?}") };
    assert_eq!(path, &other.case_dir(&out, 0));
    let err = err.to_string();
    assert!(err.contains("another sweep's case") && err.contains("--out"), "{err}");
    assert!(!other.case_dir(&out, 1).exists(), "nothing ran");
}

fn sweep_error(table: &str) -> String {
    let s = Scratch::new("bad");
    let path = s.problem(&format!("{BASE}{table}"));
    match Sweep::load(&path) {
        Err(e @ ProblemError::Invalid { .. }) => {
            let msg = e.to_string();
            let name = path.display().to_string();
            assert!(msg.starts_with(&name), "names the file: {msg}");
            msg[name.len()..].to_string()
        }
        other => panic!("expected a located error, got {other:?}"),
    }
}

#[test]
fn bad_sweep_tables_are_located_at_their_key() {
    // The include line, BASE, the [sweep] header, then the key.
    let line = format!(":{}:", 1 + BASE.lines().count() + 2);
    let msg = sweep_error("[sweep]\n\"resolver.gain\" = [20.0, -1.0]\n");
    assert!(msg.starts_with(&line), "{msg}");
    assert!(msg.contains("sweep.\"resolver.gain\" = -1.0") && msg.contains("must be finite and positive"), "{msg}");

    let msg = sweep_error("[sweep]\n\"resolver.gain\" = 20.0\n");
    assert!(msg.starts_with(&line) && msg.contains("non-empty list"), "{msg}");

    let msg = sweep_error("[sweep]\nresolver.gain = [20.0]\n");
    assert!(msg.contains("quoted path"), "{msg}");

    let msg = sweep_error("[sweep]\n\"resolver.level[3].tasks\" = [[\"torque\"]]\n");
    assert!(msg.contains("has 1 entries, so no [3]"), "{msg}");

    let msg = sweep_error("[sweep]\n\"resolver.gain.x\" = [1.0]\n");
    assert!(msg.contains("`resolver.gain` is not a table"), "{msg}");

    let msg = sweep_error("[sweep]\n\"clearance.safety\" = [0.01]\n");
    assert!(msg.contains("this file has no `clearance`"), "{msg}");

    let msg = sweep_error("[sweep]\n\"resolver.locked\" = [[\"j99\"]]\n");
    assert!(msg.contains("no joint `j99`"), "{msg}");

    let msg = sweep_error("[sweep]\n");
    assert!(msg.contains("no keys"), "{msg}");
}

#[test]
fn a_problem_without_a_sweep_has_none() {
    assert!(Sweep::load(Path::new(CABINET)).unwrap().is_none());
}

fn trident(args: &[&str]) -> (i32, String, String) {
    let out = common::trident(args);
    (out.code, out.stdout, out.stderr)
}

#[test]
fn the_command_line_runs_a_shard_and_rebuilds_the_index() {
    let s = Scratch::new("cli");
    let problem = s.problem(&format!("{BASE}{GRID}"));
    let (problem, out) = (problem.to_str().unwrap(), s.0.join("out"));
    let out = out.to_str().unwrap();
    let (code, stdout, stderr) = trident(&["run", problem, "--out", out, "--shard", "2/2", "--jobs", "1"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("sweep of 4 cases (shard 2/2)") && stdout.contains("2 run, 0 already complete"),
        "{stdout}"
    );
    std::fs::remove_file(Path::new(out).join("sweep.csv")).unwrap();
    let (code, stdout, _) = trident(&["index", out]);
    assert_eq!((code, stdout.trim()), (0, format!("2 complete cases indexed in {out}/sweep.csv").as_str()));

    for (args, words) in [
        (vec!["run", problem, "--shard", "0/2"], "is not K/N"),
        (vec!["run", problem, "--shard", "3/2"], "is not K/N"),
        (vec!["run", problem, "--jobs", "0"], "--jobs"),
        (vec!["run", CABINET, "--shard", "1/2"], "--shard needs a [sweep]"),
    ] {
        let (code, _, stderr) = trident(&args);
        assert_eq!(code, 2, "{args:?}");
        assert!(
            stderr.starts_with("trident: error:") && stderr.contains(words) && stderr.lines().count() == 1,
            "{stderr}"
        );
    }
}

// ---------------------------------------------------------------- bad environments

/// Every file name under `dir`, at any depth.
fn every_file(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let path = entry.path();
        if path.is_dir() {
            out.extend(every_file(&path));
        } else {
            out.push(path.display().to_string());
        }
    }
    out
}

#[test]
fn a_case_folder_that_is_a_link_is_refused_not_followed() {
    // A resume wrote run files into the folder a case's link pointed to.
    let s = Scratch::new("sweep-link");
    let sweep = load(&s.problem(&format!("{BASE}{GRID}")));
    let out = s.0.join("out");
    run_sweep(&sweep, &out, SweepOptions { shard: Some((1, 4)), jobs: Some(1) }).unwrap();
    let elsewhere = s.0.join("elsewhere");
    std::fs::create_dir(&elsewhere).unwrap();
    std::os::unix::fs::symlink(&elsewhere, sweep.case_dir(&out, 1)).unwrap();
    let err = run_sweep(&sweep, &out, SweepOptions::default()).unwrap_err();
    assert!(matches!(&err, SweepError::Link { path } if *path == sweep.case_dir(&out, 1)), "{err:?}");
    let err = err.to_string();
    assert!(err.contains("case-001 is a symbolic link; a sweep writes only inside its folder"), "{err}");
    assert!(every_file(&elsewhere).is_empty(), "nothing written through the link");
    assert!(!sweep.case_dir(&out, 2).exists(), "nothing ran");

    // A file in a case folder that is a link, such as a summary copied by
    // linking: refused too, not read as the case's.
    std::fs::remove_file(sweep.case_dir(&out, 1)).unwrap();
    std::fs::create_dir(sweep.case_dir(&out, 1)).unwrap();
    std::os::unix::fs::symlink(
        sweep.case_dir(&out, 0).join("summary.json"),
        sweep.case_dir(&out, 1).join("summary.json"),
    )
    .unwrap();
    let err = run_sweep(&sweep, &out, SweepOptions::default()).unwrap_err().to_string();
    assert!(err.contains("case-001/summary.json is a symbolic link"), "{err}");
}

#[test]
fn a_full_disk_fails_each_case_in_a_line_and_leaves_no_temporary_file() {
    // A full disk left a .trajectory.csv.*.tmp per run behind.
    let s = Scratch::new("sweep-full");
    let problem = s.problem(&format!("{BASE}{GRID}"));
    let out = s.path("out");
    let run = common::trident_with_full_disk(&["run", problem.to_str().unwrap(), "--out", &out, "--jobs", "1"], 8);
    assert_eq!(run.code, 1, "{}", run.stderr);
    let lines: Vec<&str> = run.stderr.lines().collect();
    assert_eq!(lines.len(), 4, "a line per case: {}", run.stderr);
    assert!(lines.iter().all(|l| l.starts_with("trident: case ") && l.contains("File too large")), "{}", run.stderr);
    let files = every_file(Path::new(&out));
    assert!(files.iter().all(|f| !f.ends_with(".tmp")), "{files:?}");
    assert!(files.iter().all(|f| !f.ends_with("summary.json")), "no case is marked complete: {files:?}");
}

#[test]
fn a_copied_case_folder_is_indexed_once_and_reported() {
    // `trident index` listed a case twice when a case folder was copied.
    let s = Scratch::new("sweep-copy");
    let sweep = load(&s.problem(&format!("{BASE}{GRID}")));
    let out = s.0.join("out");
    run_sweep(&sweep, &out, SweepOptions::default()).unwrap();
    let before = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    // Named to sort before the original, which still wins.
    let copy = out.join("case-000 (copy of 1)");
    assert!(std::process::Command::new("cp")
        .arg("-r")
        .arg(sweep.case_dir(&out, 1))
        .arg(&copy)
        .status()
        .unwrap()
        .success());
    let (code, stdout, stderr) = trident(&["index", out.to_str().unwrap()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stdout.starts_with("4 complete cases indexed"), "{stdout}");
    assert_eq!(
        stderr.trim(),
        format!(
            "trident: {} is not indexed: a copy of case 1 in {} (the same key values)",
            copy.display(),
            sweep.case_dir(&out, 1).display()
        )
    );
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), before, "the same table");

    // A case folder of another sweep with the same number is not indexed with this one.
    std::fs::remove_dir_all(&copy).unwrap();
    let other = s.0.join("other");
    let other_sweep = load(&s.problem(&format!("{BASE}{}", GRID.replace("[20.0, 50.0]", "[30.0, 50.0]"))));
    run_sweep(&other_sweep, &other, SweepOptions { shard: Some((2, 4)), jobs: Some(1) }).unwrap();
    std::fs::rename(other_sweep.case_dir(&other, 1), out.join("stray")).unwrap();
    let (code, _, stderr) = trident(&["index", out.to_str().unwrap()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("are both case 1, with other values") && stderr.contains("folders of two sweeps"),
        "{stderr}"
    );
}

#[test]
fn a_sweep_folder_that_cannot_be_written_is_reported_with_its_cause() {
    // A read-only sweep folder said "cannot write sweep.csv: No such file or directory".
    let s = Scratch::new("sweep-readonly");
    let problem = s.problem(&format!("{BASE}{GRID}"));
    let problem = problem.to_str().unwrap();
    let file = s.file("a-file", "");
    let under_a_file = format!("{}/out", file.display());
    let out = common::trident(&["run", problem, "--out", &under_a_file]);
    let message = assert_one_line_error(&out, &["cannot create the sweep folder", "Not a directory"]);
    assert!(!message.contains("No such file"), "{message}");

    // A folder this user may not write (root may write anywhere: run as nobody).
    let locked = s.0.join("locked");
    std::fs::create_dir(&locked).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
    let nobody: &[&str] =
        if is_root() { &["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"] } else { &[] };
    let out = common::trident_in(
        &["run", problem, "--out", locked.to_str().unwrap()],
        common::Setting { under: nobody, ..common::Setting::default() },
    );
    assert_one_line_error(&out, &["cannot write in the sweep folder", "Permission denied"]);
    assert!(every_file(&locked).is_empty(), "nothing written");
}

/// Whether the tests run as root, who must drop to `nobody` to meet a
/// folder it may not write.
fn is_root() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("Uid:")).map(|l| l.split_whitespace().nth(2) == Some("0")))
        .unwrap_or(false)
}

#[test]
fn a_sweep_into_a_closed_pipe_finishes_quietly() {
    // `trident run SWEEP | true` panicked.
    let s = Scratch::new("sweep-pipe");
    let problem = s.problem(&format!("{BASE}{GRID}"));
    let out = common::trident_into_closed_pipe(&["run", problem.to_str().unwrap(), "--out", &s.path("out")]);
    assert_eq!((out.code, out.stderr.as_str()), (0, ""));
    assert_eq!(csv_rows(&s.0.join("out")).len(), 5, "a header and four cases");
}
