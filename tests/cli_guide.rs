//! The command line guides a first user: a usage error names what is
//! missing, `trident` alone lists the commands, `index` and `compare` say
//! what is wrong with the folder or file they were given, `fk` prints the
//! Jacobians the README promises, and every `--help` ends with an example
//! that works on the repository's problem files.

#![cfg(feature = "cli")]

mod common;

use common::{assert_one_line_error, trident, trident_at, Scratch};

use std::path::Path;

use serde_json::Value;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const PROBLEM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml");
const COMMANDS: [&str; 12] =
    ["joints", "fk", "bodies", "ik", "run", "index", "plot", "compare", "dyn", "step", "campaign", "bench-scaling"];
/// Commands quick enough, and writing nothing, for their examples to be run.
const QUICK: [&str; 6] = ["joints", "fk", "bodies", "ik", "dyn", "step"];

/// The names in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .expect("read the folder")
        .map(|e| e.expect("an entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

// --- usage errors ----------------------------------------------------------------------------------------------------

#[test]
fn a_missing_argument_is_named_with_the_command_s_usage() {
    let cases: [(&[&str], &str, &str); 3] = [
        (&["dyn", PROBLEM], "--q <Q>", "trident dyn"),
        (&["fk", PROBLEM], "--q <Q>", "trident fk"),
        (&["index"], "<DIR>", "trident index"),
    ];
    for (args, missing, command) in cases {
        let out = trident(args);
        let message = assert_one_line_error(&out, &["required arguments were not provided"]);
        assert_eq!(out.stdout, "");
        let named = message.split(" (usage: ").next().expect("a message");
        assert!(named.ends_with(&format!("not provided: {missing}")), "{args:?}: {message:?} does not name {missing}");
        assert!(message.contains(&format!("(usage: {command} ")), "{args:?}: {message:?}");
        assert!(message.ends_with(&format!("see {command} --help)")), "{args:?}: {message:?}");
    }
}

#[test]
fn a_bad_value_points_to_its_command_s_help() {
    let out = trident(&["step", PROBLEM, "--q", "0", "--resolver", "spherical"]);
    let message = assert_one_line_error(&out, &["'spherical'", "possible values: unified, wrist, qp"]);
    assert!(message.ends_with("(see trident step --help)"), "{message:?}");
}

#[test]
fn trident_alone_prints_the_usage_and_every_command() {
    let out = trident(&[]);
    assert_eq!(out.code, 2, "stderr: {}", out.stderr);
    assert_eq!(out.stdout, "");
    assert!(!out.stderr.contains("error:"), "not an error line:\n{}", out.stderr);
    assert!(out.stderr.contains("Usage: trident [OPTIONS] <COMMAND>"), "{}", out.stderr);
    let commands = out.stderr.split("Commands:\n").nth(1).expect("a command list");
    let listed: Vec<&str> = commands
        .lines()
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|&c| c != "help")
        .collect();
    assert_eq!(listed, COMMANDS, "{}", out.stderr);
}

// --- index -----------------------------------------------------------------------------------------------------------

#[test]
fn index_refuses_a_run_folder_and_an_empty_one_writing_nothing() {
    let run = Scratch::new("guide-index-run");
    run.file("summary.json", r#"{"metrics": {}, "settings": {}}"#);
    run.file("trajectory.csv", "t\n0\n");
    let empty = Scratch::new("guide-index-empty");
    for (dir, why) in [(&run, "is a run's folder"), (&empty, "is not a sweep's folder")] {
        let before = listing(&dir.0);
        let folder = dir.0.to_str().expect("a UTF-8 path");
        let out = trident(&["index", folder]);
        let message = assert_one_line_error(&out, &[why, "no sweep.csv", "no case-NNN folder", "nothing written"]);
        assert!(message.contains(&format!("{folder} {why}")), "{message:?} does not name {folder}");
        assert_eq!(out.stdout, "");
        assert_eq!(listing(&dir.0), before, "index wrote into {folder}");
    }
}

#[test]
fn index_accepts_a_sweep_folder_whose_cases_are_not_complete() {
    let sweep = Scratch::new("guide-index-sweep");
    std::fs::create_dir(sweep.0.join("case-000")).expect("a case folder");
    let out = trident(&["index", sweep.0.to_str().expect("a UTF-8 path")]);
    assert_eq!((out.code, out.stderr.as_str()), (0, ""), "{}", out.stdout);
    assert!(out.stdout.starts_with("0 complete cases indexed"), "{}", out.stdout);
    assert!(sweep.0.join("sweep.csv").is_file());
}

// --- compare ---------------------------------------------------------------------------------------------------------

#[test]
fn compare_names_the_file_s_missing_scenario_not_a_variant() {
    let out_dir = Scratch::new("guide-compare");
    let out = trident(&["compare", PROBLEM, "--out", &out_dir.path("out")]);
    let message = assert_one_line_error(&out, &["trinal16.toml", "has no [scenario]"]);
    assert!(!message.contains("variant `"), "{message:?} blames a variant");
    assert_eq!(out.stdout, "");
    assert!(!out_dir.0.join("out").exists(), "compare wrote a folder");
}

// --- fk --------------------------------------------------------------------------------------------------------------

/// The numbers of a text line after its first `skip` words.
fn row_numbers(line: &str, skip: usize) -> Vec<f64> {
    line.split_whitespace().skip(skip).map(|x| x.parse().unwrap_or_else(|_| panic!("`{x}` in {line:?}"))).collect()
}

#[test]
fn fk_text_prints_the_pose_and_the_jacobian_columns_of_the_joints_that_move_the_frame() {
    let q = "0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57";
    let json: Value = serde_json::from_str(&trident(&["fk", PROBLEM, "--q", q, "--json"]).stdout).expect("JSON");
    for frame in ["E2", "W3"] {
        let out = trident(&["fk", PROBLEM, "--q", q, "--frame", frame]);
        assert_eq!((out.code, out.stderr.as_str()), (0, ""));
        let lines: Vec<&str> = out.stdout.lines().collect();
        assert_eq!(lines.len(), 12, "{}", out.stdout);
        let want = &json["frames"][frame];
        let entry = |v: &Value, i: usize, j: usize| v[i][j].as_f64().expect("a number");

        let position = lines[0].strip_prefix(&format!("{frame} position [")).expect("a position line");
        let position: Vec<f64> =
            position.trim_end_matches("] m").split(", ").map(|x| x.parse().expect("a number")).collect();
        for (i, p) in position.iter().enumerate() {
            assert!((p - entry(&want["pose"], i, 3)).abs() <= 5e-7, "{frame} position {i}: {p}");
        }
        for (i, line) in lines[1..4].iter().enumerate() {
            let row = row_numbers(&line.replace(['[', ']'], " ").replace("rotation", ""), 0);
            for (j, r) in row.iter().enumerate() {
                assert!((r - entry(&want["pose"], i, j)).abs() <= 5e-7, "{frame} rotation ({i}, {j}): {r}");
            }
        }

        // The columns shown are the joints whose column is not zero, under their names.
        let jac = &want["jacobian"];
        let moving: Vec<usize> = (0..16).filter(|&j| (0..6).any(|i| entry(jac, i, j) != 0.0)).collect();
        let names: Vec<String> = moving.iter().map(|j| format!("j{j}")).collect();
        assert!(lines[4].contains(&format!("the columns of the {} other joints are zero", 16 - moving.len())));
        assert_eq!(lines[5].split_whitespace().collect::<Vec<_>>(), names, "{}", out.stdout);
        for (i, (line, label)) in lines[6..].iter().zip(["v_x", "v_y", "v_z", "ω_x", "ω_y", "ω_z"]).enumerate() {
            assert_eq!(line.split_whitespace().next(), Some(label), "{line:?}");
            let row = row_numbers(line, 1);
            assert_eq!(row.len(), moving.len(), "{line:?}");
            for (x, &j) in row.iter().zip(&moving) {
                assert!((x - entry(jac, i, j)).abs() <= 5e-5, "{frame} J({i}, {j}): {x} vs {}", entry(jac, i, j));
            }
        }
    }
}

// --- examples in --help ----------------------------------------------------------------------------------------------

/// The example command lines of a help text: lines starting `trident `, with
/// their `\` continuations, up to the two spaces before a comment.
fn examples(help: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut lines = help.lines().map(str::trim);
    while let Some(line) = lines.next() {
        if !line.starts_with("trident ") {
            continue;
        }
        let mut command = line.split("  ").next().expect("a command").to_string();
        while let Some(head) = command.strip_suffix('\\') {
            command = format!("{head} {}", lines.next().expect("a continued line"));
        }
        out.push(command.split_whitespace().skip(1).map(String::from).collect());
    }
    out
}

#[test]
fn every_help_ends_with_examples_on_files_that_exist_and_the_quick_ones_work() {
    let top = trident(&["--help"]);
    assert_eq!(top.code, 0);
    let mut all = vec![(String::from("trident"), examples(&top.stdout))];
    for command in COMMANDS {
        let help = trident(&[command, "--help"]);
        assert_eq!(help.code, 0, "{command}: {}", help.stderr);
        assert!(help.stdout.contains("\nExample"), "trident {command} --help has no example:\n{}", help.stdout);
        let found = examples(&help.stdout);
        assert!(
            found.iter().any(|e| e[0] == command),
            "trident {command} --help: none of {found:?} is an example of {command}"
        );
        all.push((command.to_string(), found));
    }
    for (help, examples) in all {
        for args in examples {
            for file in args.iter().filter(|a| a.starts_with("problems/")) {
                assert!(Path::new(ROOT).join(file).is_file(), "trident {help} --help: {file} does not exist");
            }
            if QUICK.contains(&args[0].as_str()) || args.last().is_some_and(|a| a == "--help") {
                let args: Vec<&str> = args.iter().map(String::as_str).collect();
                // From the repository's root, as the examples are written.
                let out = trident_at(Path::new(ROOT), &args);
                assert_eq!(out.code, 0, "trident {help} --help: trident {args:?} failed: {}", out.stderr);
                if args[0] == "step" {
                    // The step help's claim: this one is solved, the QP from rest included.
                    assert!(out.stdout.starts_with("status   solved"), "trident {args:?}:\n{}", out.stdout);
                }
            }
        }
    }
}
