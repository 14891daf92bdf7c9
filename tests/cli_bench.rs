//! `trident bench-scaling`: a tiny run of the scaling table and of the seed
//! robot's workloads, their shapes in text and JSON, and bad input.

#![cfg(feature = "cli")]

mod common;

use common::trident;

use serde_json::Value;

#[track_caller]
fn json(args: &[&str]) -> Value {
    let out = trident(&[args, &["--json"]].concat());
    assert_eq!(out.code, 0, "trident {args:?}\nstdout: {}\nstderr: {}", out.stdout, out.stderr);
    serde_json::from_str(&out.stdout).expect("stdout is JSON")
}

/// median ≤ p99 ≤ max, all positive, over `steps` steps.
#[track_caller]
fn check_times(t: &Value, steps: u64) {
    let f = |k: &str| t[k].as_f64().unwrap_or_else(|| panic!("{k} in {t}"));
    assert!(0.0 < f("median") && f("median") <= f("p99") && f("p99") <= f("max"), "{t}");
    assert_eq!(t["steps"], steps);
    assert_eq!(t["failed"], 0, "{t}");
}

#[test]
fn the_scaling_table_has_a_row_per_size_and_says_which_it_skipped() {
    let out = trident(&["bench-scaling", "--joints", "16", "--effectors", "2,4", "--steps", "20", "--warmup", "5"]);
    assert_eq!(out.code, 0, "stdout: {}\nstderr: {}", out.stdout, out.stderr);
    assert_eq!(out.stderr, "");
    let rows: Vec<&str> = out.stdout.lines().filter(|l| l.trim_start().starts_with("16 ")).collect();
    assert_eq!(rows.len(), 2, "{}", out.stdout);
    assert!(rows[0].contains("4+2×6"), "{}", rows[0]);
    assert!(rows[1].contains("skipped"), "{}", rows[1]);
    // One size per effector count: no exponent can be fitted.
    assert!(out.stdout.contains("none: it needs two sizes"), "{}", out.stdout);
}

#[test]
fn the_scaling_json_has_times_shapes_and_exponents() {
    let v = json(&["bench-scaling", "--joints", "16,32", "--effectors", "2,4", "--steps", "20", "--warmup", "0"]);
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let row = |n: u64, k: u64| rows.iter().find(|r| r["joints"] == n && r["effectors"] == k).unwrap();
    assert_eq!(row(16, 2)["shape"]["joints_per_branch"], 6);
    assert_eq!(row(16, 4)["shape"], Value::Null);
    assert_eq!(row(16, 4)["step_us"], Value::Null);
    assert_eq!(row(32, 4)["shape"]["trunk"], 4);
    for (n, k) in [(16, 2), (32, 2), (32, 4)] {
        check_times(&row(n, k)["step_us"], 20);
    }
    // Two sizes with 2 end effectors, one with 4: the slope of ln(median)
    // over ln(joints) through the two points, and pooled, the same (a count
    // with one size has its own intercept and adds nothing to the slope).
    let median = |n, k| row(n, k)["step_us"]["median"].as_f64().unwrap();
    let slope = (median(32, 2) / median(16, 2)).ln() / 2f64.ln();
    let exponent = &v["exponent"];
    let two = exponent["per_effector_count"]["2"].as_f64().unwrap();
    assert!((two - slope).abs() <= 1e-12 * slope.abs().max(1.0), "exponent {two}, from the medians {slope}");
    assert_eq!(exponent["per_effector_count"].get("4"), None);
    let pooled = exponent["pooled"].as_f64().unwrap();
    assert!((pooled - slope).abs() <= 1e-12 * slope.abs().max(1.0), "pooled {pooled}, from the medians {slope}");
}

#[test]
fn the_workloads_cover_each_resolver_free_and_binding() {
    let v = json(&["bench-scaling", "--workloads", "--steps", "20", "--warmup", "0"]);
    let rows = v["workloads"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["workload"].as_str().unwrap()).collect();
    for name in [
        "dense_dls/trinal16",
        "unified/trinal16/velocity_limits_bind",
        "wrist/trinal16/position_limits_bind",
        "qp/tasks_only/free",
        "qp/1_level/free",
        "qp/2_levels/free",
        "qp/3_levels/free",
        "qp/3_levels/16_obstacles",
        "qp/3_levels/4_obstacles",
        "qp/3_levels/4_obstacles/velocity_limits_bind",
        "qp/3_levels/4_obstacles/position_limits_bind",
    ] {
        assert!(names.contains(&name), "{name} missing from {names:?}");
    }
    assert_eq!(names.len(), 19);
    for r in rows {
        let t = &r["step_us"];
        let f = |k: &str| t[k].as_f64().unwrap();
        assert!(0.0 < f("median") && f("median") <= f("p99") && f("p99") <= f("max"), "{r}");
    }
    assert!(v["full_free_over_dense_dls"].as_f64().unwrap() > 0.0);
}

#[test]
fn no_steps_to_time_is_bad_input() {
    let out = trident(&["bench-scaling", "--steps", "0"]);
    assert_eq!(out.code, 2);
    assert_eq!(out.stdout, "");
    assert_eq!(out.stderr, "trident: error: --steps must be at least 1\n");
}
