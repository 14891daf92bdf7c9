//! Bad input and bad environments, each failure found from outside by its
//! command: a closed pipe or a full disk, devices, FIFOs and runaway
//! includes, sizes past what a machine holds, URDF refusals without a line,
//! and the text `ik` residual. None may panic, hang or abort: each is one
//! line and an exit status, or a quiet end. (Sweeps: `tests/sweep.rs`.)

#![cfg(feature = "cli")]

mod common;

use std::io::Read;
use std::process::Stdio;

use common::Setting;
use common::{assert_one_line_error, trident, trident_in, trident_into_closed_pipe, trident_with_full_disk, Scratch};
use trident::{parse_urdf, UrdfOptions};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn bundled(name: &str) -> String {
    format!("{ROOT}/{name}")
}

/// A chain of `n` revolute joints with a frame `E` at its end, and
/// `obstacles` spheres; with `capsules`, a capsule on every link.
fn chain(n: usize, obstacles: usize, capsules: bool) -> String {
    let mut s = String::from("[robot]\nname = \"chain\"\n[[robot.branch]]\nname = \"b\"\n");
    for i in 0..n {
        let axis = ["[0, 0, 1]", "[0, 1, 0]", "[1, 0, 0]"][i % 3];
        let z = 0.1 * i as f64;
        s += &format!(
            "[[robot.branch.joint]]\nname = \"j{i}\"\nkind = \"revolute\"\naxis = {axis}\npoint = [0, 0, {z}]\n\
             lower = -3\nupper = 3\nvelocity = 1\nmass = 1.0\ncom = [0, 0, {}]\ninertia = [0.01, 0.01, 0.01, 0, 0, 0]\n",
            z + 0.05
        );
        if capsules {
            s += &format!("capsule = {{ a = [0, 0, {z}], b = [0, 0, {}], radius = 0.01 }}\n", z + 0.1);
        }
    }
    s += &format!("[[robot.frame]]\nname = \"E\"\njoint = \"j{}\"\nposition = [0, 0, {}]\n", n - 1, 0.1 * n as f64);
    for k in 0..obstacles {
        s += &format!(
            "[[obstacle]]\nname = \"o{k}\"\nsphere = {{ center = [{}, 0, 0], radius = 0.1 }}\n",
            5.0 + 0.01 * k as f64
        );
    }
    s
}

fn zeros(n: usize) -> String {
    vec!["0.1"; n].join(",")
}

// ---------------------------------------------------------------- a closed pipe, a full disk

/// `trident ARGS | head -c 50`: reads 50 bytes, then closes the pipe.
fn head_50(args: &[&str]) -> (common::Output, Vec<u8>) {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_trident"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("trident starts");
    let mut head = vec![0u8; 50];
    child.stdout.take().expect("piped").read_exact(&mut head).expect("50 bytes");
    let out = child.wait_with_output().expect("trident ends");
    let code = out.status.code().unwrap_or_else(|| panic!("trident {args:?} was killed: {:?}", out.status));
    (common::Output { code, stdout: String::new(), stderr: String::from_utf8(out.stderr).unwrap() }, head)
}

#[test]
fn a_closed_pipe_ends_a_large_output_quietly() {
    // `trident joints problems/trinal16.toml --json | head -c 50`, and 8 MB of `dyn --json`.
    let (out, head) = head_50(&["joints", &bundled("problems/trinal16.toml"), "--json"]);
    assert_eq!((out.code, out.stderr.as_str()), (0, ""));
    assert!(head.starts_with(b"{"));
    let s = Scratch::new("hostile-pipe");
    let big = s.file("chain.toml", &chain(1000, 0, false));
    let (out, _) = head_50(&["dyn", big.to_str().unwrap(), "--q", &zeros(1000), "--json"]);
    assert_eq!((out.code, out.stderr.as_str()), (0, ""));
}

#[test]
fn a_run_into_a_closed_pipe_still_writes_its_files() {
    // `trident run problems/cabinet.toml | true`
    let s = Scratch::new("hostile-run-pipe");
    let out = trident_into_closed_pipe(&["run", &bundled("problems/cabinet.toml"), "--out", &s.path("run")]);
    assert_eq!((out.code, out.stderr.as_str()), (0, ""));
    assert!(s.0.join("run/summary.json").is_file());
}

#[test]
fn a_benchmark_into_a_closed_pipe_stops_quietly() {
    // `trident bench-scaling | true`, on sizes small enough for a test.
    let args = ["bench-scaling", "--joints", "16,32", "--effectors", "2", "--steps", "20", "--warmup", "2"];
    let out = trident_into_closed_pipe(&args);
    assert_eq!((out.code, out.stderr.as_str()), (0, ""));
    let out = trident_into_closed_pipe(&["bench-scaling", "--workloads", "--steps", "5", "--warmup", "1"]);
    assert_eq!((out.code, out.stderr.as_str()), (0, ""));
}

#[test]
fn a_full_disk_under_standard_output_is_one_line_and_exit_2() {
    // `trident fk ... > /dev/full`, and the other commands that print.
    let trinal = bundled("problems/trinal16.toml");
    let q = vec!["0"; 16].join(",");
    let commands: [Vec<&str>; 5] = [
        vec!["fk", &trinal, "--q", &q],
        vec!["fk", &trinal, "--q", &q, "--json"],
        vec!["joints", &trinal, "--json"],
        vec!["ik", &trinal],
        vec!["dyn", &trinal, "--q", &q, "--json"],
    ];
    for args in commands {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full");
        let out = trident_in(&args, Setting { stdout: Some(full.into()), ..Setting::default() });
        assert_one_line_error(&out, &["cannot write standard output", "No space left on device"]);
    }
}

#[test]
fn a_run_on_a_full_disk_is_one_line_and_leaves_no_temporary_file() {
    let s = Scratch::new("hostile-run-full");
    let out = trident_with_full_disk(&["run", &bundled("problems/cabinet.toml"), "--out", &s.path("run")], 64);
    let message = assert_one_line_error(&out, &["cannot write the run", "trajectory.csv", "File too large"]);
    assert!(!message.contains('\n'));
    let left: Vec<String> = std::fs::read_dir(s.0.join("run"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(left.iter().all(|name| !name.ends_with(".tmp")), "{left:?}");
    assert!(!s.0.join("run/summary.json").exists(), "an incomplete run is not marked complete");
}

// ---------------------------------------------------------------- unbounded reads

#[test]
fn devices_fifos_and_folders_are_refused_by_name_without_reading() {
    // `trident joints /dev/zero` ran forever; an include of /dev/zero grew to 4 GB.
    let out = trident_in(&["joints", "/dev/zero"], Setting { seconds: Some(20), ..Setting::default() });
    assert_one_line_error(&out, &["/dev/zero", "character device, not a regular file"]);
    let s = Scratch::new("hostile-devices");
    let fifo = s.0.join("fifo.toml");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    for (include, kind) in [
        ("/dev/zero", "character device"),
        ("/dev/urandom", "character device"),
        (fifo.to_str().unwrap(), "FIFO (named pipe)"),
        ("/tmp", "directory"),
    ] {
        let problem = s.file("p.toml", &format!("include = {include:?}\n"));
        let out =
            trident_in(&["joints", problem.to_str().unwrap()], Setting { seconds: Some(20), ..Setting::default() });
        let message = assert_one_line_error(&out, &["p.toml:1:11: include: cannot read", include, kind]);
        assert!(message.contains("not a regular file"), "{message}");
    }
    // The FIFO named directly, and a URDF that is one.
    let out = trident_in(&["joints", fifo.to_str().unwrap()], Setting { seconds: Some(20), ..Setting::default() });
    assert_one_line_error(&out, &["FIFO (named pipe), not a regular file"]);
    let urdf = s.0.join("robot.urdf");
    assert!(std::process::Command::new("mkfifo").arg(&urdf).status().unwrap().success());
    let out = trident_in(&["joints", urdf.to_str().unwrap()], Setting { seconds: Some(20), ..Setting::default() });
    assert_one_line_error(&out, &["robot.urdf: cannot read: it is a FIFO"]);
}

#[test]
fn a_file_past_the_size_limit_is_refused_unless_the_limit_is_raised() {
    let s = Scratch::new("hostile-size");
    let text = std::fs::read_to_string(bundled("problems/trinal16.toml")).unwrap();
    let padded = format!("{text}\n{}", "# padding\n".repeat(210_000)); // just over 2 MiB
    let problem = s.file("big.toml", &padded);
    let problem = problem.to_str().unwrap();
    let out = trident(&["joints", problem, "--max-file-mib", "2"]);
    assert_one_line_error(&out, &["big.toml: cannot read", "more than the limit of 2 MiB", "--max-file-mib"]);
    assert_eq!(trident(&["joints", problem, "--max-file-mib", "3"]).code, 0);
    assert_eq!(trident(&["joints", problem]).code, 0, "within the default 64 MiB");
    // An include past the limit names the include.
    let including = s.file("inc.toml", &format!("include = {problem:?}\n"));
    let out = trident(&["joints", including.to_str().unwrap(), "--max-file-mib", "1"]);
    assert_one_line_error(&out, &["inc.toml:1:11: include", "more than the limit of 1 MiB"]);
}

// ---------------------------------------------------------------- sizes a machine cannot hold

#[test]
fn a_model_past_the_joint_limit_is_refused_before_a_resolver_is_set_up() {
    // A 10,000-joint chain's QP step aborted allocating 5.6 GB; `dyn --json` reached 6 GB.
    let s = Scratch::new("hostile-joints");
    let big = s.file("chain.toml", &chain(10_000, 0, false));
    let big = big.to_str().unwrap();
    let q = zeros(10_000);
    let words = ["chain.toml:", "robot.branch[0].joint[1024]", "10000 joints, more than the 1024 a model may have"];
    assert_one_line_error(
        &trident(&["step", big, "--q", &q, "--twist", "E=0,0,0,0,0,0.1", "--resolver", "qp"]),
        &words,
    );
    assert_one_line_error(&trident(&["dyn", big, "--q", &q, "--json"]), &words);
    // At the limit, the QP step sets up and runs.
    let at = s.file("limit.toml", &chain(1024, 0, false));
    let out =
        trident(&["step", at.to_str().unwrap(), "--q", &zeros(1024), "--twist", "E=0,0,0,0,0,0.1", "--resolver", "qp"]);
    assert!(out.code == 0 || out.code == 1, "{}", out.stderr);
}

#[test]
fn obstacles_past_the_limits_are_refused_with_the_limit() {
    let s = Scratch::new("hostile-bodies");
    let q = zeros(16);
    let args = |p: &std::path::Path| {
        let p = p.to_str().unwrap().to_string();
        vec![
            "step".to_string(),
            p,
            "--q".into(),
            q.clone(),
            "--twist".into(),
            "E=0,0,0,0,0,0.1".into(),
            "--resolver".into(),
            "qp".into(),
        ]
    };
    let run = |p: &std::path::Path| trident(&args(p).iter().map(String::as_str).collect::<Vec<_>>());
    // 100,001 obstacles: more bodies than the limit.
    let many = s.file("many.toml", &chain(16, 100_001, true));
    assert_one_line_error(&run(&many), &["more than 100000 bodies (link capsules and obstacles)"]);
    // 3000 obstacles against 16 link capsules (48,000 pairs once made an 18 GB
    // set-up): only the pairs in influence become dampers, and the step runs.
    let at = s.file("at.toml", &chain(16, 3000, true));
    let out = run(&at);
    assert!(out.code == 0 || out.code == 1, "{}", out.stderr);
}

#[test]
fn benchmark_sizes_past_the_limits_are_refused_up_front() {
    // `trident bench-scaling --joints 100000000` aborted allocating 25 GB.
    let out = trident(&["bench-scaling", "--joints", "100000000"]);
    assert_one_line_error(&out, &["--joints 100000000: more than the 1024 joints a model may have"]);
    let out = trident(&["bench-scaling", "--steps", "1000000000000"]);
    assert_one_line_error(&out, &["--steps 1000000000000", "joint-steps", "more than the limit of 1e7"]);
    let out = trident(&["bench-scaling", "--workloads", "--warmup", "18446744073709551615"]);
    assert_one_line_error(&out, &["joint-steps"]);
}

#[test]
fn a_scenario_too_long_to_record_is_refused_at_its_dt() {
    let s = Scratch::new("hostile-steps");
    let problem = s.file(
        "long.toml",
        &format!(
            "include = {:?}\n[scenario]\ndt = 1e-9\n[[scenario.frame]]\nframe = \"E2\"\nsegments = [{{ motion = \"hold\", duration = 20.0 }}]\n",
            bundled("problems/trinal16.toml")
        ),
    );
    let out = trident(&["run", problem.to_str().unwrap(), "--out", &s.path("run")]);
    assert_one_line_error(&out, &["long.toml:3:1: scenario.dt", "joint-steps, more than the limit of 1e7"]);
    assert!(!s.0.join("run").exists());
}

// ---------------------------------------------------------------- URDF refusals name their line

/// The URDF of one revolute joint, with `limit` as its <limit> and `geometry` in the link's <visual>.
fn one_joint(version: &str, limit: &str, geometry: &str) -> String {
    format!(
        r#"<robot name="r"{version}>
  <link name="base"/>
  <link name="a">
    <visual><geometry>{geometry}</geometry></visual>
  </link>
  <joint name="j11" type="revolute">
    <parent link="base"/>
    <child link="a"/>
    <axis xyz="0 0 1"/>
    <limit {limit}/>
  </joint>
</robot>"#
    )
}

fn urdf_refusal(src: &str) -> String {
    match parse_urdf(src, std::path::Path::new("robot.urdf"), &UrdfOptions::default()) {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn urdf_rs_refusals_without_a_position_are_placed_at_their_element() {
    let ok_limit = r#"lower="-1" upper="1" effort="1" velocity="1""#;
    let sphere = r#"<sphere radius="0.1"/>"#;
    let v12 = r#" version="1.2""#;
    for (src, expected) in [
        (
            one_joint(v12, r#"lower="-1" upper="1" velocity="-1""#, sphere),
            "robot.urdf:10: malformed URDF: joint [j11]: velocity value (-1) is negative",
        ),
        (
            one_joint(v12, r#"lower="1" upper="-1" velocity="1""#, sphere),
            "robot.urdf:10: malformed URDF: joint [j11]: upper position limit (-1) cannot be smaller than lower position limit (1)",
        ),
        (one_joint("", r#"lower="-1" upper="1""#, sphere), "robot.urdf:10: malformed URDF: missing field `velocity`"),
        (
            one_joint("", ok_limit, ""),
            "robot.urdf:4: malformed URDF: <geometry> is empty: it needs one of <box>, <cylinder>, <capsule>, <sphere> or <mesh>",
        ),
        (
            one_joint("", ok_limit, r#"<box size="1 1"/>"#),
            "robot.urdf:4: malformed URDF: Wrong vector element count, expected 3 found 2 for [1 1]",
        ),
        (
            one_joint(v12, ok_limit, r#"<sphere radius="-1"/>"#),
            "robot.urdf:4: malformed URDF: Sphere radius must be positive finite values: [-1]",
        ),
        (
            one_joint("", &ok_limit.replace("-1", "abc"), sphere),
            "robot.urdf:10: malformed URDF: invalid float literal",
        ),
        (
            one_joint("", ok_limit, sphere).replace("<child link=\"a\"/>", "<child/>"),
            "robot.urdf:8: malformed URDF: missing field `link`",
        ),
    ] {
        assert_eq!(urdf_refusal(&src), expected);
    }
    // `trident joints` on the empty <geometry>: one line.
    let s = Scratch::new("hostile-geometry");
    let urdf = s.file("robot.urdf", &one_joint("", ok_limit, ""));
    assert_one_line_error(
        &trident(&["joints", urdf.to_str().unwrap()]),
        &["robot.urdf:4: malformed URDF: <geometry> is empty"],
    );
}

#[test]
fn xml_bombs_and_deep_nesting_are_refused_with_a_line() {
    let laughs = r#"<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>
<robot name="&lol3;"><link name="base"/></robot>"#;
    let external = r#"<?xml version="1.0"?>
<!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>
<robot name="r"><link name="&x;"/></robot>"#;
    let deep = format!("<robot name=\"r\">{}{}</robot>", "<a>".repeat(100_000), "</a>".repeat(100_000));
    for src in [laughs, external, &deep] {
        let message = urdf_refusal(src);
        assert!(
            message.starts_with("robot.urdf:") && message[11..].starts_with(|c: char| c.is_ascii_digit()),
            "{message}"
        );
        assert!(!message.contains("root:"), "leaks nothing: {message}");
    }
    assert!(urdf_refusal(&deep).contains("nested more than 32 deep"));
    // 4 MB of empty elements would take 100 MB here and as much in urdf-rs.
    let wide = format!("<robot name=\"r\">{}</robot>", "<a/>".repeat(1_000_001));
    assert!(urdf_refusal(&wide).starts_with("robot.urdf:1:"), "placed");
    assert!(urdf_refusal(&wide).contains("more than 1000000 elements"));
}

/// Every way of breaking a URDF that the campaign tries, on `src`: each
/// attribute value replaced, each line removed or doubled, each element's
/// name changed, the text cut short.
fn mutations(src: &str) -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    let quotes: Vec<usize> = src.match_indices('"').map(|(i, _)| i).collect();
    for pair in quotes.chunks(2).filter(|p| p.len() == 2) {
        for value in ["", "x", "-1", "nan", "1 2", "-1 -1 -1"] {
            let m = format!("{}{value}{}", &src[..pair[0] + 1], &src[pair[1]..]);
            out.push(("an attribute's value", m));
        }
    }
    let lines: Vec<&str> = src.lines().collect();
    for i in 0..lines.len() {
        let without: Vec<&str> = lines.iter().enumerate().filter(|(k, _)| *k != i).map(|(_, l)| *l).collect();
        out.push(("a line removed", without.join("\n")));
        let twice: Vec<&str> = lines[..=i].iter().chain(&lines[i..]).copied().collect();
        out.push(("a line doubled", twice.join("\n")));
    }
    for (i, _) in src.match_indices('<').filter(|(i, _)| src[i + 1..].starts_with(char::is_alphabetic)) {
        out.push(("an element renamed", format!("{}<x{}", &src[..i], &src[i + 1..])));
    }
    for cut in (0..src.len()).step_by(src.len() / 200 + 1).filter(|c| src.is_char_boundary(*c)) {
        out.push(("the text cut short", src[..cut].to_string()));
    }
    out
}

#[test]
fn every_refusal_of_a_mutated_urdf_names_a_line() {
    // Of the mutations tried from outside, 509 were refused with no line number.
    let mut refused = std::collections::BTreeMap::<&str, (usize, usize)>::new();
    for file in ["tests/urdf/dual_arm.urdf", "problems/trinal16.urdf"] {
        let src = std::fs::read_to_string(bundled(file)).unwrap();
        for v in ["", " version=\"1.2\""] {
            let src = src.replacen("<robot name=", &format!("<robot{v} name="), 1);
            for (kind, m) in mutations(&src) {
                let entry = refused.entry(kind).or_default();
                entry.0 += 1;
                let Err(e) = parse_urdf(&m, std::path::Path::new("robot.urdf"), &UrdfOptions::default()) else {
                    continue;
                };
                entry.1 += 1;
                let message = e.to_string();
                let line = message.strip_prefix("robot.urdf:").and_then(|r| r.split(':').next());
                assert!(line.is_some_and(|l| l.parse::<usize>().is_ok()), "{kind}: no line in {message:?}");
                assert!(!message.contains('\n'), "{kind}: more than one line: {message:?}");
            }
        }
    }
    // What the README's table reports: mutations tried and refused, by kind.
    for (kind, (tried, no)) in &refused {
        println!("{kind}: {tried} tried, {no} refused, each with its line");
    }
    assert!(refused.values().map(|(_, no)| no).sum::<usize>() > 1000);
}

// ---------------------------------------------------------------- text and JSON agree

#[test]
fn text_ik_prints_a_residual_that_is_not_finite_as_json_does() {
    // `trident ik` printed `residual inf` where `--json` gave null.
    let far = "E2=1,0,0,1e308,0,1,0,1e308,0,0,1,1e308,0,0,0,1";
    let trinal = bundled("problems/trinal16.toml");
    let json = trident(&["ik", &trinal, "--target", far, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&json.stdout).unwrap();
    assert!(v["residual"].is_null(), "{}", json.stdout);
    let text = trident(&["ik", &trinal, "--target", far]);
    assert_eq!((text.code, json.code), (1, 1));
    assert!(text.stdout.contains("residual null "), "{}", text.stdout);
}
