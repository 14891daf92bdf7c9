//! `trident compare`: the default variants, the table and its files, and bad
//! `[[compare]]` entries.

#![cfg(feature = "cli")]

use std::path::PathBuf;

use trident::experiment::{compare, default_variants, CompareError};
use trident::{load_problem, parse_problem};

const COMPARE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet_compare.toml");

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("trident-compare-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn the_bundled_comparison_is_the_default_one() {
    let p = load_problem(COMPARE).expect("the bundled comparison loads");
    let defaults = default_variants(&p);
    assert_eq!(p.compare.len(), 7);
    for (file, default) in p.compare.iter().zip(&defaults) {
        assert_eq!(file, default, "variant `{}`", file.name);
    }
}

#[test]
fn the_solvers_comparison_pairs_each_variant_with_clarabel() {
    use trident::QpSolver;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/solvers_compare.toml");
    let p = load_problem(path).expect("the solvers' comparison loads");
    let base = load_problem(COMPARE).unwrap();
    // The cabinet comparison's scenario and obstacles, its own variants.
    assert_eq!((p.world.bodies.len(), p.compare.len()), (base.world.bodies.len(), 4));
    for pair in p.compare.chunks(2) {
        let qp = |k: usize| pair[k].resolver.as_qp().expect("a QP variant");
        let (exact, reference) = (qp(0), qp(1));
        assert_eq!((exact.settings.solver, reference.settings.solver), (QpSolver::ActiveSet, QpSolver::Clarabel));
        assert_eq!(
            exact.levels, reference.levels,
            "`{}` and `{}` differ in more than the solver",
            pair[0].name, pair[1].name
        );
    }
}

/// The comparison's variants on 1.5 s of it: E3 turns the bolt half a turn
/// far faster than its last wrist joint can.
fn short_problem(dir: &std::path::Path) -> PathBuf {
    let path = dir.join("short.toml");
    let text = format!(
        r#"include = {COMPARE:?}

[scenario]
dt = 0.01

[[scenario.frame]]
frame = "E2"
segments = [{{ motion = "hold", duration = 1.5 }}]

[[scenario.frame]]
frame = "E3"
segments = [{{ motion = "screw", point = [0.0, -1.06, 1.49], axis = [0.0, 0.8660254037844386, -0.5], angle = -3.141592653589793, distance = 0.06, duration = 1.5 }}]
"#
    );
    std::fs::write(&path, text).expect("write problem");
    path
}

#[test]
fn compare_runs_every_variant_and_writes_the_table() {
    let dir = scratch("run");
    let p = load_problem(short_problem(&dir)).expect("the short comparison loads");
    assert_eq!(p.compare.len(), 7, "the variants come from the included file");
    let out = dir.join("out");
    let runs = compare(&p, &p.compare, &out).expect("the comparison runs");
    assert_eq!(runs.len(), 7);
    for r in &runs {
        assert_eq!(r.metrics.steps.total, 151, "{}", r.name);
        let v = &r.metrics.violations;
        if r.name.starts_with("QP") {
            // Hard limits: the QP reports the task it cannot meet instead.
            assert_eq!((v.position.count, v.velocity.count), (0, 0), "{}", r.name);
            assert!(r.metrics.steps.degraded > 0, "{}", r.name);
        } else {
            // The paper's methods meet the task by breaking j15's velocity limit.
            assert!(v.velocity.count > 0 && v.velocity.worst > 0.5, "{}: {v:?}", r.name);
        }
    }
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert_eq!(md.lines().count(), 2 + 7, "header, rule and a row per variant");
    let cells = |line: &str| line.matches('|').count();
    assert!(md.lines().all(|l| cells(l) == cells(md.lines().next().unwrap())), "every row has the header's cells");
    assert!(md.lines().nth(3).unwrap().starts_with("| wrist (Eqs. 8-15) |"));
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(header[0], "variant");
    assert!(header.contains(&"frames.E3.max_position_error") && header.contains(&"step_time_us.p99"));
    assert_eq!(csv.lines().count(), 8);
    for svg in ["compare-tracking.svg", "compare-manipulability.svg", "compare-torque.svg", "compare-clearance.svg"] {
        let text = std::fs::read_to_string(out.join(svg)).unwrap();
        assert!(text.contains("<svg") && text.contains("QP torque first, weighted"), "{svg}");
    }
    for folder in ["unified-eq-7", "qp-torque-first-weighted"] {
        assert!(out.join(folder).join("summary.json").exists(), "{folder}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn compare_error(entries: &str) -> String {
    let src = format!("include = {COMPARE:?}\n{entries}");
    parse_problem(&src, std::path::Path::new("bad.toml")).expect_err("the file is refused").to_string()
}

#[test]
fn bad_compare_entries_are_located() {
    let msg = compare_error("[[compare]]\nname = \"a\"\nresolver = { kind = \"qp\" }\n[[compare]]\nname = \"a\"\nresolver = { kind = \"unified\" }\n");
    assert!(msg.starts_with("bad.toml:6:1: compare[1].name: a second variant named `a`"), "{msg}");
    let msg = compare_error("[[compare]]\nname = \"a\"\nresolver = { kind = \"lqr\" }\n");
    assert!(
        msg.starts_with("bad.toml:4:") && msg.contains("compare[0].resolver.kind") && msg.contains("unknown variant"),
        "{msg}"
    );
    let msg =
        compare_error("[[compare]]\nname = \"a\"\nresolver = { kind = \"qp\", level = [{ tasks = [\"E9\"] }] }\n");
    assert!(msg.contains("compare[0].resolver.level[0].tasks[0]") && msg.contains("`E9` is neither a frame"), "{msg}");
    let msg = compare_error("[[compare]]\nresolver = { kind = \"qp\" }\n");
    assert!(msg.contains("compare[0]") && msg.contains("missing field `name`"), "{msg}");
}

#[test]
fn the_command_line_prints_the_table() {
    let dir = scratch("cli");
    let problem = short_problem(&dir);
    let out = dir.join("out");
    let result = std::process::Command::new(env!("CARGO_BIN_EXE_trident"))
        .args(["compare", problem.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .expect("trident runs");
    let stdout = String::from_utf8(result.stdout).unwrap();
    assert!(result.status.success(), "{}", String::from_utf8_lossy(&result.stderr));
    assert!(stdout.contains("7 variants") && stdout.contains("| QP manipulability first |"), "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Each variant's run goes to the folder its name gives, so names that give
/// the same folder, or none, are refused before anything runs.
#[test]
fn variants_that_would_share_a_folder_are_refused() {
    let dir = scratch("slug");
    let p = load_problem(short_problem(&dir)).expect("the short comparison loads");
    let out = dir.join("out");
    let named = |names: &[&str]| {
        let variants: Vec<_> = names
            .iter()
            .zip(&p.compare)
            .map(|(n, v)| {
                let mut v = v.clone();
                v.name = n.to_string();
                v
            })
            .collect();
        compare(&p, &variants, &out).map(|_| ()).unwrap_err()
    };
    let e = named(&["QP torque first", "QP torque-first"]);
    assert!(matches!(&e, CompareError::SameFolder { folder, .. } if folder == "qp-torque-first"), "{e:?}");
    let msg = e.to_string();
    assert!(
        msg.contains("`QP torque first` and `QP torque-first` would both write the folder `qp-torque-first`"),
        "{msg}"
    );
    let e = named(&["unified", "→ ∞"]);
    assert!(matches!(&e, CompareError::Unnamed { variant, .. } if variant == "→ ∞"), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("variant `→ ∞` has no letter or digit"), "{msg}");
    assert!(!out.exists(), "nothing is written");
    let _ = std::fs::remove_dir_all(&dir);
}
