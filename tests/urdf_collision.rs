//! URDF collision shapes as bodies: each primitive of tests/urdf/shapes.urdf
//! placed at a non-zero configuration against its closed form (origins and
//! joint motions composed by hand), the watched pairs with adjacent links,
//! an SRDF's and the problem file's disabled pairs left out, a run on
//! tests/urdf/two_arms.toml whose dampers keep two arms apart with no
//! hand-written shapes (and the same run without them, which collides), a
//! run of problems/gripper.toml whose dampers stop two mimic-coupled fingers
//! d_s apart, and the errors, each naming its file and line.

#![cfg(feature = "cli")]

mod common;

use std::f64::consts::FRAC_PI_2;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector3};
use serde_json::Value;
use trident::geometry::{Clearance, LinkPairs, Shape};
use trident::{forward_kinematics, load_problem, parse_problem, KinData, Problem, Se3};

use common::{assert_refused, trident, Scratch};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/urdf");

fn fixture(name: &str) -> PathBuf {
    Path::new(DIR).join(name)
}

fn tr(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::translation(x, y, z)
}

fn rx(a: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::x() * a)
}

fn ry(a: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::y() * a)
}

fn rz(a: f64) -> Isometry3<f64> {
    Isometry3::rotation(Vector3::z() * a)
}

fn at(g: &Isometry3<f64>, x: f64, y: f64, z: f64) -> Vector3<f64> {
    (g * Point3::new(x, y, z)).coords
}

fn se3(g: &Isometry3<f64>) -> Se3 {
    Se3::new(g.rotation.to_rotation_matrix().into_inner(), g.translation.vector)
}

/// A cylinder's or capsule's axis segment: its frame's z from −l/2 to l/2.
fn axis(g: &Isometry3<f64>, length: f64, radius: f64) -> Shape {
    Shape::Capsule { a: at(g, 0.0, 0.0, -length / 2.0), b: at(g, 0.0, 0.0, length / 2.0), radius }
}

/// q in trident's order: depth first, j1, j2, j3 then k1.
const Q: [f64; 4] = [0.7, -0.9, 0.12, 0.4];

/// Every body of shapes.urdf at `Q`, from the URDF by hand: each link's
/// pose is its parent's, times its joint's origin, times the joint's motion
/// about (along) its axis in the child's frame; each shape sits at the
/// link's pose times its collision origin (rpy as Rz Ry Rx).
fn expected(q: [f64; 4]) -> Vec<(&'static str, Shape)> {
    let [q1, q2, q3, qk] = q;
    let link1 = tr(0.0, 0.0, 0.1) * rz(0.5) * rz(q1);
    let cover = link1 * tr(0.0, 0.1, 0.2) * rx(0.3); // fixed to link1
    let link2 = link1 * tr(0.0, 0.0, 0.3) * rx(FRAC_PI_2) * rz(q2);
    let link3 = link2 * tr(0.45, 0.0, 0.0) * tr(q3, 0.0, 0.0);
    let arm_b = tr(0.0, -0.4, 0.1) * ry(qk);
    let base_box = tr(0.05, 0.0, -0.05) * rz(0.3);
    let link2_box = link2 * tr(0.4, 0.02, 0.0) * rz(0.3) * ry(0.2) * rx(0.1);
    vec![
        ("base_link", Shape::Box { pose: se3(&base_box), half_extents: Vector3::new(0.2, 0.1, 0.05) }),
        ("link1", axis(&(link1 * tr(0.1, 0.0, 0.15) * ry(0.2)), 0.3, 0.05)),
        ("cover", Shape::Sphere { center: at(&cover, 0.0, 0.0, 0.05), radius: 0.04 }),
        ("link2[0]", axis(&(link2 * tr(0.2, 0.0, 0.0) * ry(FRAC_PI_2)), 0.3, 0.03)),
        ("link2[1]", Shape::Box { pose: se3(&link2_box), half_extents: Vector3::new(0.03, 0.04, 0.05) }),
        ("link3[0]", Shape::Sphere { center: at(&link3, 0.05, 0.0, 0.0), radius: 0.025 }),
        ("arm_b", axis(&(arm_b * tr(0.0, 0.0, 0.25)), 0.5, 0.04)),
    ]
}

#[track_caller]
fn assert_same_shape(name: &str, got: &Shape, want: &Shape) {
    let close = |a: &Vector3<f64>, b: &Vector3<f64>| (a - b).amax() < 1e-12;
    let same = match (got, want) {
        (Shape::Sphere { center: c, radius: r }, Shape::Sphere { center: c2, radius: r2 }) => close(c, c2) && r == r2,
        (Shape::Capsule { a, b, radius: r }, Shape::Capsule { a: a2, b: b2, radius: r2 }) => {
            close(a, a2) && close(b, b2) && r == r2
        }
        (Shape::Box { pose, half_extents: h }, Shape::Box { pose: p2, half_extents: h2 }) => {
            close(&pose.translation, &p2.translation)
                && (pose.rotation - p2.rotation).amax() < 1e-12
                && (h - h2).amax() < 1e-15
        }
        _ => false,
    };
    assert!(same, "{name}: got {got:?}, want {want:?}");
}

/// The bodies of `p` placed at `q`, by name.
fn placed(p: &Problem, q: &[f64]) -> Vec<(String, Shape)> {
    let mut kin = KinData::new(&p.model);
    forward_kinematics(&p.model, &mut kin, q);
    let bodies = &p.world.bodies;
    bodies
        .iter()
        .map(|b| (b.name.clone(), b.joint.map_or(b.shape, |j| b.shape.transformed(kin.joint_prefix(j)))))
        .collect()
}

#[test]
fn every_primitive_is_placed_on_its_link_with_its_origin() {
    let p = load_problem(fixture("shapes.urdf")).unwrap();
    let order: Vec<&str> = p.model.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(order, ["j1", "j2", "j3", "k1"]);
    assert_eq!(p.world.link_pairs, LinkPairs::AllLinks);
    assert_eq!(p.robot_bodies, 7, "seven primitives; the mesh is skipped");
    let joints: Vec<Option<&str>> =
        p.world.bodies.iter().map(|b| b.joint.map(|j| p.model.joint(j).name.as_str())).collect();
    // The cover rides on j1 (fixed to link1), the base's box on nothing.
    assert_eq!(joints, [None, Some("j1"), Some("j1"), Some("j2"), Some("j2"), Some("j3"), Some("k1")]);
    for q in [[0.0; 4], Q] {
        let got = placed(&p, &q);
        let want = expected(q);
        assert_eq!(got.len(), want.len());
        for ((name, shape), (want_name, want_shape)) in got.iter().zip(&want) {
            assert_eq!(name, want_name);
            assert_same_shape(name, shape, want_shape);
        }
    }
    // The mesh is named, with its line, not dropped silently.
    assert_eq!(p.notes.len(), 1, "{:?}", p.notes);
    let note = &p.notes[0];
    assert!(note.contains("shapes.urdf:81: link `link3`"), "{note}");
    assert!(note.contains("mesh `package://shapes/meshes/gripper.stl` skipped"), "{note}");
}

/// `trident bodies --json` prints the same placements (what the pinocchio
/// oracle compares), and its text output the skipped mesh.
#[test]
fn trident_bodies_prints_the_placed_shapes_and_the_skipped_mesh() {
    let urdf = fixture("shapes.urdf").display().to_string();
    let q = Q.map(|x| x.to_string()).join(",");
    let out = trident(&["bodies", &urdf, "--q", &q, "--json"]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let json: Value = serde_json::from_str(&out.stdout).unwrap();
    let v = |x: &Value| Vector3::new(x[0].as_f64().unwrap(), x[1].as_f64().unwrap(), x[2].as_f64().unwrap());
    let bodies = json["bodies"].as_array().unwrap();
    for (body, (name, want)) in bodies.iter().zip(expected(Q)) {
        assert_eq!(body["name"], name);
        assert_eq!(body["kind"], "robot");
        let s = &body["shape"];
        let got = if let Some(c) = s.get("sphere") {
            Shape::Sphere { center: v(&c["center"]), radius: c["radius"].as_f64().unwrap() }
        } else if let Some(c) = s.get("capsule") {
            Shape::Capsule { a: v(&c["a"]), b: v(&c["b"]), radius: c["radius"].as_f64().unwrap() }
        } else {
            let b = &s["box"];
            let rows = &b["pose"];
            let m = nalgebra::Matrix4::from_fn(|i, j| rows[i][j].as_f64().unwrap());
            Shape::Box { pose: Se3::from_matrix(&m), half_extents: v(&b["half_extents"]) }
        };
        assert_same_shape(name, &got, &want);
    }
    assert_eq!(bodies.len(), 7);
    assert_eq!(json["pairs"].as_array().unwrap().len(), 10);
    assert_eq!(json["skipped"].as_array().unwrap().len(), 1);

    let text = trident(&["bodies", &urdf]);
    assert_eq!(text.code, 0, "{}", text.stderr);
    assert!(text.stdout.contains("10 watched pairs"), "{}", text.stdout);
    assert!(text.stdout.contains("note: ") && text.stdout.contains("gripper.stl` skipped"), "{}", text.stdout);
}

/// The watched pairs' names, in order.
fn watched(p: &Problem) -> Vec<(String, String)> {
    let c = Clearance::new(&p.model, p.world.clone());
    c.watched()
        .map(|k| {
            let (a, b) = c.pair_names(k);
            (a.to_string(), b.to_string())
        })
        .collect()
}

fn pairs(list: &[(&str, &str)]) -> Vec<(String, String)> {
    list.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect()
}

/// A problem file in a scratch folder naming shapes.urdf, with `robot` the
/// rest of its [robot] table.
fn shapes_problem(scratch: &Scratch, robot: &str) -> Result<Problem, trident::ProblemError> {
    let urdf = fixture("shapes.urdf").display().to_string();
    let src = format!("[robot]\nurdf = \"{urdf}\"\n{robot}");
    parse_problem(&src, &scratch.0.join("problem.toml"))
}

/// Adjacent links are never paired: the base with link1 (and the cover
/// fixed to it) and arm_b, link1 and the cover with link2, link2 with link3;
/// nor are two bodies on one link. Every other pair is, link1 with link3 on
/// the same chain too (the rule of a written robot, branches only, would
/// leave it out). The SRDF's pairs and the problem file's go.
#[test]
fn pairs_leave_out_adjacent_links_and_the_disabled_ones() {
    let all = [
        ("link1", "link3[0]"),
        ("link1", "arm_b"),
        ("cover", "link3[0]"),
        ("cover", "arm_b"),
        ("link2[0]", "arm_b"),
        ("link2[1]", "arm_b"),
        ("link3[0]", "arm_b"),
        ("link2[0]", "base_link"),
        ("link2[1]", "base_link"),
        ("link3[0]", "base_link"),
    ];
    let bare = load_problem(fixture("shapes.urdf")).unwrap();
    assert_eq!(watched(&bare), pairs(&all));

    let scratch = Scratch::new("urdf-collision-pairs");
    let srdf = fixture("shapes.srdf").display().to_string();
    let with_srdf = shapes_problem(&scratch, &format!("srdf = \"{srdf}\"\n")).unwrap();
    let less = |gone: &[(&str, &str)]| pairs(&all.into_iter().filter(|p| !gone.contains(p)).collect::<Vec<_>>());
    // link1/arm_b and link3/cover, the second written in the other order.
    assert_eq!(watched(&with_srdf), less(&[("link1", "arm_b"), ("cover", "link3[0]")]));

    let both = format!("srdf = \"{srdf}\"\ndisable_collisions = [[\"arm_b\", \"link2\"]]\n");
    let with_both = shapes_problem(&scratch, &both).unwrap();
    let gone = [("link1", "arm_b"), ("cover", "link3[0]"), ("link2[0]", "arm_b"), ("link2[1]", "arm_b")];
    assert_eq!(watched(&with_both), less(&gone));

    // `collision = false`: no bodies, as before collision shapes were read.
    let off = shapes_problem(&scratch, "collision = false\n").unwrap();
    assert!(off.world.bodies.is_empty() && off.notes.is_empty());
    assert_eq!(off.robot_bodies, 0);
}

/// An obstacle of the problem file is watched against every robot body,
/// the base's included, and comes after them.
#[test]
fn obstacles_join_the_urdf_bodies() {
    let scratch = Scratch::new("urdf-collision-obstacle");
    let p = shapes_problem(
        &scratch,
        "\n[[obstacle]]\nname = \"ball\"\nsphere = { center = [1.0, 1.0, 1.0], radius = 0.1 }\n",
    )
    .unwrap();
    assert_eq!((p.robot_bodies, p.world.bodies.len()), (7, 8));
    let with_ball: Vec<(String, String)> = watched(&p).into_iter().filter(|(_, b)| b == "ball").collect();
    let names = ["link1", "cover", "link2[0]", "link2[1]", "link3[0]", "arm_b"];
    assert_eq!(with_ball, names.map(|n| (n.to_string(), "ball".to_string())));
}

/// min_clearance per step from a run's trajectory.csv.
fn clearance_column(dir: &Path) -> Vec<f64> {
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "min_clearance").unwrap();
    lines.map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect()
}

/// q per step from a run's trajectory.csv, for `n` joints.
fn q_columns(dir: &Path, n: usize) -> Vec<Vec<f64>> {
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    csv.lines().skip(1).map(|l| l.split(',').skip(1).take(n).map(|x| x.parse().unwrap()).collect()).collect()
}

/// The left tool is sent through the right arm; only the URDF's collision
/// shapes are bodies, and the self-collision dampers hold the arms at least
/// d_s = 3 cm apart at every step (the run's trajectory and summary say so),
/// both tools giving way. The same run without them tracks both tools and
/// drives the arms into each other: it is the dampers that keep them apart.
#[test]
fn self_collision_dampers_keep_a_urdf_robot_s_arms_apart() {
    let scratch = Scratch::new("urdf-collision-run");
    let problem = fixture("two_arms.toml");
    let out = scratch.0.join("with");
    let run = trident(&["run", &problem.display().to_string(), "--out", &out.display().to_string()]);
    assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
    let p = load_problem(&problem).unwrap();
    assert_eq!(p.world.settings.safety, 0.03);
    assert_eq!(watched(&p).len(), 6, "left and right links in four pairs, each forearm with the slab");
    let column = clearance_column(&out);
    let closest = column.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(closest >= 0.03 - 1e-4, "closest approach {closest}");
    assert!(closest < 0.06, "the arms came near: {closest}");
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let metrics = &summary["metrics"];
    assert_eq!(metrics["min_clearance"].as_f64().unwrap(), closest);
    assert_eq!(metrics["steps"]["failed"], 0, "{metrics}");
    assert!(metrics["steps"]["degraded"].as_u64().unwrap() > 0, "the dampers held the left tool back: {metrics}");

    // Without the URDF's shapes: the trajectory measured with them.
    let text = std::fs::read_to_string(&problem).unwrap();
    let urdf = fixture("two_arms.urdf").display().to_string();
    let off = text.replace("urdf = \"two_arms.urdf\"", &format!("urdf = \"{urdf}\"\ncollision = false"));
    assert_ne!(off, text);
    let off = scratch.file("off.toml", &off);
    let free = scratch.0.join("without");
    let run = trident(&["run", &off.display().to_string(), "--out", &free.display().to_string()]);
    assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
    let mut clearance = Clearance::new(&p.model, p.world.clone());
    let mut kin = KinData::new(&p.model);
    let mut lowest = f64::INFINITY;
    for q in q_columns(&free, 4) {
        forward_kinematics(&p.model, &mut kin, &q);
        clearance.update(&p.model, &kin);
        lowest = lowest.min(clearance.min_distance());
    }
    assert!(lowest < 0.0, "without dampers the arms overlap: {lowest}");
    // And both tools track: the task is feasible, the dampers held it back.
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(free.join("summary.json")).unwrap()).unwrap();
    for tool in ["left_tool", "right_tool"] {
        let e = summary["metrics"]["frames"][tool]["max_position_error"].as_f64().unwrap();
        assert!(e < 1e-3, "{tool} tracked within 1 mm without collision shapes: {e}");
    }
}

// ---------------------------------------------------------------- errors

#[test]
fn srdf_errors_name_the_srdf_and_its_line() {
    let scratch = Scratch::new("urdf-collision-srdf");
    let cases: [(&str, &[&str]); 5] = [
        (
            "<robot name=\"shapes\">\n\n  <disable_collisions link1=\"link1\" link2=\"arm_c\" reason=\"Never\"/>\n</robot>\n",
            &["bad.srdf:3: <disable_collisions> link2: unknown link `arm_c`; links are base_link, link1, cover"],
        ),
        ("<robot name=\"shapes\">\n  <disable_collisions link1=\"link1\"/>\n</robot>\n", &["bad.srdf:2: <disable_collisions> needs `link2`"]),
        ("<robot name=\"shapes\">\n  <disable_collisions link1=\"a\" link2=\"b\">\n</robot>\n", &["bad.srdf:3:", "malformed SRDF"]),
        ("<?xml version=\"1.0\"?>\n<srdf/>\n", &["bad.srdf:2: an SRDF's root element is <robot>"]),
        (
            "<robot name=\"shapes\">\n  <enable_collisions link1=\"link1\" link2=\"arm_b\"/>\n</robot>\n",
            &["bad.srdf:2: <enable_collisions> is not supported"],
        ),
    ];
    for (srdf, words) in cases {
        scratch.file("bad.srdf", srdf);
        assert_refused(shapes_problem(&scratch, "srdf = \"bad.srdf\"\n"), 3, "robot.srdf", words);
    }
    assert_refused(shapes_problem(&scratch, "srdf = \"none.srdf\"\n"), 3, "robot.srdf", &["none.srdf: cannot read"]);
}

#[test]
fn problem_file_collision_options_are_checked() {
    let scratch = Scratch::new("urdf-collision-options");
    assert_refused(
        shapes_problem(&scratch, "disable_collisions = [[\"link1\", \"arm_b\"], [\"link2\", \"hand\"]]\n"),
        3,
        "robot.disable_collisions[1]",
        &["unknown link `hand`; links are base_link, link1"],
    );
    assert_refused(
        shapes_problem(&scratch, "collision = false\nsrdf = \"x.srdf\"\n"),
        4,
        "robot.srdf",
        &["`collision = false` leaves none"],
    );
    let written = "[robot]\nname = \"r\"\ncollision = true\n[[robot.branch]]\nname = \"b\"\njoint = []\n";
    assert_refused(
        parse_problem(written, &scratch.0.join("w.toml")),
        3,
        "robot.collision",
        &["applies to a URDF robot"],
    );
    // Pairs name bodies: an obstacle may not take a body's name.
    let ball = "\n[[obstacle]]\nname = \"cover\"\nsphere = { center = [1.0, 1.0, 1.0], radius = 0.1 }\n";
    assert_refused(
        shapes_problem(&scratch, ball),
        5,
        "obstacle[0].name",
        &["`cover` is the name of one of the robot's"],
    );
}

#[test]
fn a_bad_collision_primitive_is_refused_at_its_line() {
    let src = std::fs::read_to_string(fixture("shapes.urdf")).unwrap();
    let bad = src.replace("<sphere radius=\"0.04\"/>", "<sphere radius=\"-0.04\"/>");
    assert_ne!(bad, src);
    let line = src.lines().position(|l| l.contains("<link name=\"cover\">")).unwrap() + 2;
    match trident::parse_urdf(&bad, Path::new("shapes.urdf"), &Default::default()) {
        Err(trident::UrdfError::Invalid { line: l, message, .. }) => {
            assert_eq!(l, line, "{message}");
            assert!(
                message.contains("link `cover`: <collision> 1: the sphere radius must be finite and ≥ 0"),
                "{message}"
            );
        }
        other => panic!("{other:?}"),
    }
}

/// A base switch would move the old base link while its bodies stay where
/// it was: refused while the base link has collision bodies, accepted
/// without them.
#[test]
fn a_base_switch_is_refused_with_bodies_on_the_base_link() {
    let scratch = Scratch::new("urdf-collision-switch");
    let scenario = r#"
[start]
pose.link3 = [[1.0, 0.0, 0.0, 0.5], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.4], [0.0, 0.0, 0.0, 1.0]]

[scenario]
dt = 0.01

[[scenario.frame]]
frame = "link3"
segments = [{ motion = "hold", duration = 1.0 }]

[[scenario.switch]]
at = 0.5
base = "link3"

[[scenario.switch.frame]]
frame = "arm_b"
segments = [{ motion = "hold", duration = 0.5 }]
"#;
    match shapes_problem(&scratch, scenario) {
        Err(trident::ProblemError::Invalid { field, message, .. }) => {
            assert_eq!(field, "scenario.switch", "{message}");
            assert!(message.contains("collision bodies on the URDF's base link (`base_link`)"), "{message}");
        }
        other => panic!("{:?}", other.map(|p| p.world.bodies.len())),
    }
    let off = shapes_problem(&scratch, &format!("collision = false\n{scenario}")).unwrap();
    assert_eq!(off.scenario.expect("the scenario").switches.len(), 1);
}

/// Pairs are ignored by body name, so two bodies may not share one: a link
/// named `link2[0]` beside link2's first primitive is refused at its line.
#[test]
fn two_bodies_of_one_name_are_refused() {
    let src = std::fs::read_to_string(fixture("shapes.urdf")).unwrap();
    let clash = src.replace("name=\"cover\"", "name=\"link2[0]\"").replace("link=\"cover\"", "link=\"link2[0]\"");
    let scratch = Scratch::new("urdf-collision-names");
    let urdf = scratch.file("clash.urdf", &clash);
    let line = clash.lines().position(|l| l.contains("<link name=\"link2\">")).unwrap() + 2;
    let message = load_problem(&urdf).map(|_| ()).unwrap_err().to_string();
    assert!(
        message.contains(&format!("clash.urdf:{line}: link `link2`: its collision body would be named `link2[0]`")),
        "{message}"
    );
}

/// The gripper's left finger is sent all the way closed; its mimic follower,
/// the right finger, closes with it (−1 × q_left, no coordinate of its own),
/// and the dampers on the URDF's finger boxes stop them d_s = 2 cm apart:
/// q_left = (7 − 2) / 2 cm.
#[test]
fn self_collision_dampers_stop_two_mimic_coupled_fingers() {
    let scratch = Scratch::new("gripper-run");
    let problem = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/gripper.toml");
    let out = scratch.0.join("run");
    let run = trident(&["run", problem, "--out", &out.display().to_string()]);
    assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
    let p = load_problem(problem).unwrap();
    assert_eq!((p.model.nq(), p.model.followers().len()), (5, 2));
    let pairs = watched(&p);
    assert!(pairs.contains(&("left_finger".into(), "right_finger".into())), "{pairs:?}");
    let closest = clearance_column(&out).into_iter().fold(f64::INFINITY, f64::min);
    assert!(closest >= 0.02 - 1e-4, "closest approach {closest}");
    let q = q_columns(&out, 5);
    let left: Vec<f64> = q.iter().map(|q| q[2]).collect();
    let last = *left.last().unwrap();
    assert!((last - 0.025).abs() < 1e-4, "the fingers stop at q_left = 2.5 cm: {last}");
    // The follower within its own limits [−0.03, 0] all along.
    assert!(left.iter().all(|&x| (-0.03..=0.0).contains(&-x)), "{left:?}");
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let metrics = &summary["metrics"];
    assert_eq!(metrics["steps"]["failed"], 0, "{metrics}");
    assert!(metrics["frames"]["grasp"]["max_position_error"].as_f64().unwrap() < 2e-4, "{metrics}");
    // The left finger falls 5 mm short of closed: the dampers, not its limit.
    let short = metrics["frames"]["left_finger"]["max_position_error"].as_f64().unwrap();
    assert!((short - 0.005).abs() < 2e-4, "{short}");
}

/// The gripper's damper rows are ∂d/∂q by central differences, a follower's
/// motion in its leader's column: the fingers' boxes face each other across
/// the hand, so closing the left finger (and its mirror with it) shrinks
/// their gap twice as fast, ∂d/∂q_left = −2.
#[test]
fn damper_rows_of_mimic_coupled_fingers_count_the_follower() {
    let p = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/gripper.toml")).unwrap();
    let m = &p.model;
    let updated = |q: &[f64]| {
        let mut kin = KinData::new(m);
        forward_kinematics(m, &mut kin, q);
        let mut c = Clearance::new(m, p.world.clone());
        c.update(m, &kin);
        c
    };
    let q = [0.01, 0.3, 0.0235, 0.2, -0.4];
    let clearance = updated(&q);
    let fingers = (0..clearance.len())
        .find(|&k| clearance.pair_names(k) == ("left_finger", "right_finger"))
        .expect("the finger pair is watched");
    let near = clearance.near();
    let row = near.iter().position(|n| n.pair == fingers).expect("the fingers are within influence");
    assert!((near[row].proximity.distance - 0.023).abs() < 1e-12, "{:?}", near[row].proximity);
    let h = 1e-7;
    for (r, n) in near.iter().enumerate() {
        let distance = |q: &[f64]| updated(q).near().iter().find(|x| x.pair == n.pair).unwrap().proximity.distance;
        for j in 0..m.nq() {
            let (mut plus, mut minus) = (q, q);
            plus[j] += h;
            minus[j] -= h;
            let fd = (distance(&plus) - distance(&minus)) / (2.0 * h);
            let g = clearance.gradient[(r, j)];
            assert!((g - fd).abs() < 1e-6, "pair {} joint {j}: {g} vs {fd}", n.pair);
        }
    }
    assert!((clearance.gradient[(row, 2)] + 2.0).abs() < 1e-12, "{}", clearance.gradient[(row, 2)]);
}

/// A URDF may bring up to the limit's collision bodies, and not one more.
#[test]
fn a_urdf_brings_at_most_the_limits_collision_bodies() {
    use trident::problem::{parse_problem_with, InputLimits};
    let src = format!("[robot]\nurdf = {:?}\n", fixture("shapes.urdf"));
    let at = |bodies| parse_problem_with(&src, Path::new("p.toml"), &InputLimits { bodies, ..InputLimits::default() });
    let n = at(InputLimits::default().bodies).unwrap().robot_bodies;
    assert!(n > 2, "{n} bodies");
    assert_eq!(at(n).unwrap().robot_bodies, n);
    for limit in [n - 1, 1] {
        let e = at(limit).unwrap_err().to_string();
        let words = format!("the URDF has {n} collision primitives, more than the {limit} bodies a problem may have");
        assert!(e.contains(&words), "{e}");
    }
}
