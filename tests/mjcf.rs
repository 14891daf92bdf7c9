//! MJCF import: the hand-written fixture (default classes from an include,
//! childclass, degrees, every orientation, sites) read as written, closed
//! forms for angles, joints and inertias from geoms, problem files naming
//! an MJCF, and every refusal placed at its file and line. MuJoCo itself
//! checks the same fixtures numerically (tests/oracle/mujoco_check.py).

#![cfg(feature = "cli")]

mod common;

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use std::path::{Path, PathBuf};

use approx::assert_relative_eq;
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use trident::dynamics::{mass_matrix_into, DynData};
use trident::geometry::{LinkPairs, Shape};
use trident::{
    forward_kinematics, load_mjcf, load_problem, JointId, KinData, MjcfError, MjcfOptions, MjcfRobot, Model, Se3,
};

use common::{assert_refused, trident, Scratch};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/mjcf");

fn fixture(name: &str) -> PathBuf {
    Path::new(DIR).join(name)
}

fn arm() -> MjcfRobot {
    load_mjcf(fixture("arm.xml"), &MjcfOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

/// A scratch folder holding `files`; the first is the model. Each call has
/// a folder of its own: the tests run in parallel.
fn write(tag: &str, files: &[(&str, &str)]) -> (Scratch, PathBuf) {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let s = Scratch::new(&format!("{tag}-{}", CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed)));
    for (name, text) in files {
        if let Some(dir) = Path::new(name).parent() {
            std::fs::create_dir_all(s.0.join(dir)).unwrap();
        }
        s.file(name, text);
    }
    let main = s.0.join(files[0].0);
    (s, main)
}

fn import(tag: &str, files: &[(&str, &str)]) -> Result<MjcfRobot, MjcfError> {
    let (_s, main) = write(tag, files);
    load_mjcf(&main, &MjcfOptions::default())
}

fn imported(xml: &str) -> MjcfRobot {
    import("mjcf-ok", &[("m.xml", xml)]).unwrap_or_else(|e| panic!("{e}"))
}

/// The refusal of `files`: at `file:line`, with each of `words`.
#[track_caller]
fn assert_located(tag: &str, files: &[(&str, &str)], file: &str, line: usize, words: &[&str]) {
    match import(tag, files) {
        Ok(_) => panic!("imported, but should be refused:\n{}", files[0].1),
        Err(e @ MjcfError::Invalid { .. }) => {
            let MjcfError::Invalid { file: f, line: l, .. } = &e else { unreachable!() };
            let message = e.to_string();
            assert!(f.ends_with(file), "{message}: not in {file}");
            assert_eq!(*l, line, "{message}");
            assert!(!message.contains('\n'), "{message:?} is not one line");
            for w in words {
                assert!(message.contains(w), "{message:?} lacks {w:?}");
            }
        }
        Err(e) => panic!("not located: {e}"),
    }
}

fn pose_at(model: &Model, q: &[f64], frame: &str) -> Se3 {
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q);
    *data.frame_pose(model.frame_id(frame).unwrap_or_else(|| panic!("no frame `{frame}`")))
}

fn rotation(axis: Vector3<f64>, angle: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).into_inner()
}

/// A model with one body under the world: `body` its attributes, `inside` what it holds.
fn one_body(compiler: &str, body: &str, inside: &str) -> String {
    format!(
        "<mujoco>\n<compiler {compiler}/>\n<worldbody>\n<body name=\"b\" {body}>\n{inside}\n</body>\n</worldbody>\n</mujoco>\n"
    )
}

// --- the hand-written fixture --------------------------------------------------------------------------------------

#[test]
fn the_fixture_s_joints_take_their_classes_limits_in_degrees_and_mujoco_s_order() {
    let r = arm();
    let m = &r.model;
    let names: Vec<&str> = m.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["yaw", "shoulder", "shoulder_roll", "elbow", "extend", "side_hinge"]);
    let limits: Vec<(f64, f64)> = m.joints().iter().map(|j| (j.limits.lower, j.limits.upper)).collect();
    let deg = |d: f64| d.to_radians();
    // yaw and elbow: class arm's range, by the base's childclass; roll: class roll's, nested in arm.
    assert_eq!(limits[0], (deg(-170.0), deg(170.0)));
    assert_eq!(limits[1], (-FRAC_PI_2, FRAC_PI_2));
    assert_eq!(limits[2], (-FRAC_PI_4, FRAC_PI_4));
    assert_eq!(limits[3], (deg(-170.0), deg(170.0)));
    assert_eq!(limits[4], (-0.05, 0.1), "a slide's range is in metres");
    assert_eq!(limits[5], (f64::NEG_INFINITY, f64::INFINITY), "limited=\"false\"");
    assert!(m.joints().iter().all(|j| j.limits.velocity == 1.0 && j.limits.acceleration.is_none()));
    // Armature: the default class's, or the joint's own.
    let armature: Vec<f64> = m.joints().iter().map(|j| j.armature).collect();
    assert_eq!(armature, [0.01, 0.01, 0.01, 0.25, 0.5, 0.01]);
    // Two joints in `upper`: a chain at that body, the inertia on the last.
    assert_eq!(m.joint(JointId::new(2)).parent, Some(JointId::new(1)));
    assert_eq!(m.joint(JointId::new(1)).inertia.mass, 0.0);
    assert_relative_eq!(m.joint(JointId::new(2)).inertia.mass, 1.5, epsilon = 1e-15);
    // The slider's frame is welded in `fore`; `side` hangs from the world.
    assert_eq!(m.joint(JointId::new(4)).parent, Some(JointId::new(3)));
    assert_eq!(m.joint(JointId::new(5)).parent, None);
    assert_eq!(r.sites, ["origin", "tool", "camera_mount", "side_tip"]);
    let bodies: Vec<(&str, Option<usize>)> =
        r.bodies.iter().map(|b| (b.name.as_str(), b.joint.map(JointId::index))).collect();
    assert_eq!(
        bodies,
        [
            ("world", None),
            ("base", Some(0)),
            ("upper", Some(2)),
            ("fore", Some(3)),
            ("slider", Some(4)),
            ("wrist", Some(3)),
            ("side", Some(5))
        ]
    );
    assert_eq!(m.gravity(), Vector3::new(0.0, 0.0, -9.81));
}

#[test]
fn the_fixture_s_frames_are_placed_as_written_in_degrees() {
    let m = arm().model;
    let zero = [0.0; 6];
    // base: 0.1 up, turned 30° about z (euler in degrees, MuJoCo's default unit).
    let base = pose_at(&m, &zero, "base");
    assert_relative_eq!(base.rotation, rotation(Vector3::z(), PI / 6.0), epsilon = 1e-15);
    assert_relative_eq!(base.translation, Vector3::new(0.0, 0.0, 0.1), epsilon = 1e-15);
    // upper: xyaxes "0 1 0  -1 0.2 0": y is made orthogonal to x, so a quarter turn about z.
    let upper = pose_at(&m, &zero, "upper");
    assert_relative_eq!(upper.rotation, base.rotation * rotation(Vector3::z(), FRAC_PI_2), epsilon = 1e-15);
    // fore: axisangle 20° about x, 0.3 along upper's z.
    let fore = pose_at(&m, &zero, "fore");
    let want = upper.rotation * rotation(Vector3::x(), 20f64.to_radians());
    assert_relative_eq!(fore.rotation, want, epsilon = 1e-15);
    assert_relative_eq!(fore.translation, upper.transform_point(&Vector3::new(0.0, 0.0, 0.3)), epsilon = 1e-15);
    // tool: in the slider, in a frame turned 90° about y; zaxis 1 1 0 turns z onto (1, 1, 0)/√2.
    let tool = pose_at(&m, &zero, "tool");
    let slider = fore.rotation * rotation(Vector3::y(), FRAC_PI_2);
    let z = slider * Vector3::new(1.0, 1.0, 0.0).normalize();
    assert_relative_eq!(tool.rotation.column(2).into_owned(), z, epsilon = 1e-15);
    // Sliding `extend` by 0.04 moves the tool 0.04 along the slider's x.
    let moved = pose_at(&m, &[0.0, 0.0, 0.0, 0.0, 0.04, 0.0], "tool");
    assert_relative_eq!(moved.translation - tool.translation, slider * Vector3::x() * 0.04, epsilon = 1e-15);
    // camera_mount: quat 0 1 0 0, half a turn about x.
    let mount = pose_at(&m, &zero, "camera_mount");
    let wrist = pose_at(&m, &zero, "wrist");
    assert_relative_eq!(mount.rotation, wrist.rotation * rotation(Vector3::x(), PI), epsilon = 1e-15);
}

#[test]
fn the_fixture_s_geoms_become_bodies_and_its_pairs_are_filtered() {
    let r = arm();
    let c = &r.collision;
    let names: Vec<&str> = c.bodies.iter().map(|b| b.name.as_str()).collect();
    // The ellipsoid is visual (class visual: contype = conaffinity = 0); the plane is skipped.
    assert_eq!(names, ["base", "upper", "fore[0]", "fore[1]", "slider", "side[0]", "side[1]"]);
    assert_eq!(c.skipped.len(), 1, "{:?}", c.skipped);
    assert!(c.skipped[0].contains("arm.xml:10: body `world`"), "{}", c.skipped[0]);
    assert!(c.skipped[0].contains("plane"), "{}", c.skipped[0]);
    // A cylinder is the capsule of its axis segment: fromto 0 0 0 → 0.1 0.05 0 on `side`.
    let Shape::Capsule { a, b, radius } = c.bodies[6].shape else { panic!("{:?}", c.bodies[6].shape) };
    let ends = [Vector3::new(0.5, 0.0, 0.0), Vector3::new(0.6, 0.05, 0.0)];
    assert_relative_eq!(a, ends[1], epsilon = 1e-15);
    assert_relative_eq!(b, ends[0], epsilon = 1e-15);
    assert_eq!(radius, 0.01);
    let ignored = |x: &str, y: &str| c.ignored.iter().any(|(a, b)| (a == x && b == y) || (a == y && b == x));
    assert!(ignored("base", "upper"), "adjacent joints");
    assert!(ignored("base", "fore[0]") && ignored("base", "fore[1]"), "<contact><exclude>");
    assert!(ignored("fore[0]", "slider"), "adjacent");
    assert!(!ignored("base", "slider") && !ignored("upper", "side[0]"));
    let p = load_problem(fixture("arm.xml")).unwrap();
    assert_eq!(p.world.link_pairs, LinkPairs::AllLinks);
    assert_eq!(p.robot_bodies, 7);
    // The tips: the sites.
    let tips: Vec<&str> = p.tips.iter().map(|&f| p.model.frame(f).name.as_str()).collect();
    assert_eq!(tips, ["origin", "tool", "camera_mount", "side_tip"]);
    assert!(p.notes.iter().any(|n| n.contains("no joint velocity limits")), "{:?}", p.notes);
}

#[test]
fn the_mjcf_mujoco_writes_from_the_seed_urdf_is_the_seed_robot_to_its_six_digits() {
    let seed = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.urdf");
    let urdf = trident::load_urdf(seed, &trident::UrdfOptions::default()).unwrap().model;
    let mjcf = load_mjcf(fixture("trinal16_mujoco.xml"), &MjcfOptions::default()).unwrap().model;
    let joints = |m: &Model| -> Vec<(String, trident::JointKind, f64, f64)> {
        m.joints().iter().map(|j| (j.name.clone(), j.kind, j.limits.lower, j.limits.upper)).collect()
    };
    assert_eq!(joints(&mjcf), joints(&urdf), "MuJoCo's qpos order is the URDF's depth-first order");
    // MuJoCo keeps the links that have a joint (link0 … link15) and fuses the tool links away.
    let links: Vec<String> = (0..16).map(|k| format!("link{k}")).collect();
    let mut rng = common::Lcg(0x6d6a_6366);
    for _ in 0..5 {
        let q: Vec<f64> = (0..16).map(|_| 2.0 * rng.next()).collect();
        let (mut a, mut b) = (KinData::new(&urdf), KinData::new(&mjcf));
        forward_kinematics(&urdf, &mut a, &q);
        forward_kinematics(&mjcf, &mut b, &q);
        for link in &links {
            let (fa, fb) = (urdf.frame_id(link).unwrap(), mjcf.frame_id(link).unwrap());
            let (ga, gb) = (a.frame_pose(fa).to_matrix(), b.frame_pose(fb).to_matrix());
            // Six digits: MuJoCo writes a quarter turn's quaternion as 0.707107.
            assert!((ga - gb).amax() < 1e-5, "{link}: {ga} {gb}");
            let (mut ja, mut jb) = (nalgebra::Matrix6xX::zeros(16), nalgebra::Matrix6xX::zeros(16));
            trident::kinematics::spatial_jacobian_into(&urdf, &a, fa, &mut ja);
            trident::kinematics::spatial_jacobian_into(&mjcf, &b, fb, &mut jb);
            assert!((ja - jb).amax() < 1e-5, "{link}");
        }
        let (mut ma, mut mb) = (nalgebra::DMatrix::zeros(16, 16), nalgebra::DMatrix::zeros(16, 16));
        mass_matrix_into(&urdf, &mut DynData::new(&urdf), &q, &mut ma);
        mass_matrix_into(&mjcf, &mut DynData::new(&mjcf), &q, &mut mb);
        assert!((&ma - &mb).amax() < 1e-4 * (1.0 + ma.amax()), "{ma} {mb}");
    }
}

// --- closed forms -----------------------------------------------------------------------------------------------

#[test]
fn angles_are_degrees_unless_the_compiler_says_radian() {
    for (compiler, angle) in [("", "90"), ("angle=\"degree\"", "90"), ("angle=\"radian\"", "1.5707963267948966")] {
        let xml = one_body(compiler, &format!("euler=\"0 0 {angle}\""), "<joint range=\"-45 45\"/>");
        let m = imported(&xml).model;
        assert_relative_eq!(pose_at(&m, &[0.0], "b").rotation, rotation(Vector3::z(), FRAC_PI_2), epsilon = 1e-15);
        let l = m.joint(JointId::new(0)).limits;
        let want = if compiler.contains("radian") { 45.0 } else { FRAC_PI_4 };
        assert_relative_eq!(l.upper, want, epsilon = 1e-15);
    }
}

#[test]
fn euler_sequences_turn_about_rotating_axes_in_lowercase_and_fixed_ones_in_uppercase() {
    let (a, b) = (0.3, -0.7);
    let rx = rotation(Vector3::x(), a);
    let rz = rotation(Vector3::z(), b);
    for (seq, want) in [("xzy", rx * rz), ("XZY", rz * rx), ("xZy", rz * rx)] {
        let compiler = format!("angle=\"radian\" eulerseq=\"{seq}\"");
        let m = imported(&one_body(&compiler, &format!("euler=\"{a} {b} 0\""), "<joint/>")).model;
        assert_relative_eq!(pose_at(&m, &[0.0], "b").rotation, want, epsilon = 1e-15);
    }
}

#[test]
fn a_hinge_turns_about_its_axis_through_its_pos() {
    let xml = one_body("", "pos=\"1 0 0\"", "<joint axis=\"0 0 2\" pos=\"0.5 0 0\"/><site name=\"s\" pos=\"1 0 0\"/>");
    let m = imported(&xml).model;
    // Turning a quarter turn about z through (1.5, 0, 0): the site at (2, 0, 0) goes to (1.5, 0.5, 0).
    let s = pose_at(&m, &[FRAC_PI_2], "s");
    assert_relative_eq!(s.translation, Vector3::new(1.5, 0.5, 0.0), epsilon = 1e-15);
}

/// A joint's `ref` is the qpos at which the body sits as written: q = ref
/// gives the written pose, q = 0 that pose turned (or slid) back by ref, with
/// everything the joint carries; ranges stay in qpos.
#[test]
fn a_reference_position_is_the_q_of_the_pose_as_written() {
    let hinge = "<joint axis=\"0 0 1\" pos=\"0.5 0 0\" ref=\"90\" range=\"0 120\"/><site name=\"s\" pos=\"1 0 0\"/>\n\
                 <body name=\"c\" pos=\"1 0 0\"><joint name=\"k\" type=\"slide\" axis=\"1 0 0\" ref=\"0.25\"/>\
                 <site name=\"t\" pos=\"0.5 0 0\"/></body>";
    let m = imported(&one_body("", "pos=\"1 0 0\"", hinge)).model;
    // As written (q = ref): s at (2, 0, 0), t at (2.5, 0, 0) in the world.
    let written = [FRAC_PI_2, 0.25];
    assert_relative_eq!(pose_at(&m, &written, "s").translation, Vector3::new(2.0, 0.0, 0.0), epsilon = 1e-15);
    assert_relative_eq!(pose_at(&m, &written, "t").translation, Vector3::new(2.5, 0.0, 0.0), epsilon = 1e-15);
    // At q = 0 the hinge is a quarter turn back about z through (1.5, 0, 0),
    // and the slide 0.25 back along its axis, now -y.
    let s = pose_at(&m, &[0.0, 0.0], "s");
    assert_relative_eq!(s.translation, Vector3::new(1.5, -0.5, 0.0), epsilon = 1e-15);
    assert_relative_eq!(s.rotation, rotation(Vector3::z(), -FRAC_PI_2), epsilon = 1e-15);
    assert_relative_eq!(pose_at(&m, &[0.0, 0.0], "t").translation, Vector3::new(1.5, -0.75, 0.0), epsilon = 1e-15);
    assert_relative_eq!(pose_at(&m, &[FRAC_PI_2, 0.0], "t").translation, Vector3::new(2.25, 0.0, 0.0), epsilon = 1e-15);
    assert_eq!(
        (m.joint(JointId::new(0)).limits.lower, m.joint(JointId::new(0)).limits.upper),
        (0.0, 120f64.to_radians())
    );
}

#[test]
fn limits_follow_limited_and_autolimits() {
    let limits = |compiler: &str, joint: &str| {
        let l = imported(&one_body(compiler, "", joint)).model.joint(JointId::new(0)).limits;
        (l.lower, l.upper)
    };
    let inf = (f64::NEG_INFINITY, f64::INFINITY);
    assert_eq!(limits("", "<joint type=\"slide\" range=\"-1 2\"/>"), (-1.0, 2.0));
    assert_eq!(limits("", "<joint type=\"slide\"/>"), inf);
    assert_eq!(limits("", "<joint type=\"slide\" range=\"-1 2\" limited=\"false\"/>"), inf);
    assert_eq!(limits("autolimits=\"false\"", "<joint type=\"slide\" range=\"-1 2\" limited=\"true\"/>"), (-1.0, 2.0));
    assert_eq!(limits("autolimits=\"false\"", "<joint type=\"slide\"/>"), inf);
}

#[test]
fn inertias_come_from_geoms_when_a_body_has_no_inertial() {
    let (r, h, rho): (f64, f64, f64) = (0.1, 0.3, 500.0);
    let geoms = format!(
        "<joint/><geom type=\"sphere\" size=\"{r}\" pos=\"0 0 1\" density=\"{rho}\"/>\
         <geom type=\"box\" size=\"0.1 0.2 {h}\" mass=\"2\"/>"
    );
    let m = imported(&one_body("", "", &geoms)).model;
    let i = m.joint(JointId::new(0)).inertia;
    let sphere = 4.0 / 3.0 * PI * r.powi(3) * rho;
    assert_relative_eq!(i.mass, sphere + 2.0, epsilon = 1e-12);
    assert_relative_eq!(i.com, Vector3::new(0.0, 0.0, sphere / (sphere + 2.0)), epsilon = 1e-12);
    // About the joint centre of mass: each part's own, plus m d² across z.
    let c = i.com.z;
    let own = Vector3::new(0.2f64.powi(2) + h * h, 0.01 + h * h, 0.01 + 0.04) * (2.0 / 3.0)
        + Vector3::repeat(0.4 * sphere * r * r);
    let shift = sphere * (1.0 - c).powi(2) + 2.0 * c * c;
    let want = Matrix3::from_diagonal(&(own + Vector3::new(shift, shift, 0.0)));
    assert_relative_eq!(i.rotational, want, epsilon = 1e-12);
    // With an <inertial>, the geoms give nothing (inertiafromgeom="auto"); with "true", they replace it.
    let written = format!("{geoms}<inertial pos=\"0 0 0\" mass=\"7\" diaginertia=\"1 1 1\"/>");
    assert_eq!(imported(&one_body("", "", &written)).model.joint(JointId::new(0)).inertia.mass, 7.0);
    let replaced =
        imported(&one_body("inertiafromgeom=\"true\"", "", &written)).model.joint(JointId::new(0)).inertia.mass;
    assert_relative_eq!(replaced, sphere + 2.0, epsilon = 1e-12);
    assert_eq!(
        imported(&one_body("inertiafromgeom=\"false\"", "", &geoms)).model.joint(JointId::new(0)).inertia.mass,
        0.0
    );
}

#[test]
fn a_welded_body_adds_its_inertia_to_its_parent_s() {
    let xml = one_body(
        "",
        "",
        "<joint/><inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"0.1 0.1 0.1\"/>\
         <body pos=\"1 0 0\"><inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"0.1 0.1 0.1\"/></body>",
    );
    let m = imported(&xml).model;
    let mut data = DynData::new(&m);
    let mut mass = nalgebra::DMatrix::zeros(1, 1);
    mass_matrix_into(&m, &mut data, &[0.3], &mut mass);
    // About z: 0.1 + 0.1 + 1 · 1².
    assert_relative_eq!(mass[(0, 0)], 1.2, epsilon = 1e-14);
}

#[test]
fn includes_are_read_relative_to_the_main_file_as_mujoco_reads_them() {
    let main = "<mujoco><include file=\"parts/a.xml\"/></mujoco>";
    // parts/a.xml includes b.xml: MuJoCo finds it beside the main file, not in parts/.
    let a = "<mujoco><include file=\"b.xml\"/></mujoco>";
    let b = "<mujoco><worldbody><body name=\"here\"><joint/></body></worldbody></mujoco>";
    let decoy = "<mujoco><worldbody><body name=\"in_parts\"><joint/></body></worldbody></mujoco>";
    let r = import("mjcf-include", &[("m.xml", main), ("parts/a.xml", a), ("b.xml", b), ("parts/b.xml", decoy)])
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(r.model.frame_id("here").is_some() && r.model.frame_id("in_parts").is_none());
}

#[test]
fn defaults_cascade_through_nested_classes_childclass_and_class() {
    let xml = "<mujoco>
<default>
  <joint type=\"slide\" axis=\"1 0 0\"/>
  <default class=\"a\">
    <joint axis=\"0 1 0\"/>
    <default class=\"b\"><joint range=\"-1 1\"/></default>
  </default>
</default>
<worldbody>
  <body name=\"p\"><joint name=\"main\"/>
    <body name=\"q\" childclass=\"b\"><joint name=\"inherits_b\"/><joint name=\"own_a\" class=\"a\" type=\"hinge\"/></body>
  </body>
</worldbody>
</mujoco>";
    let m = imported(xml).model;
    let twist = |j: usize| m.joint(JointId::new(j)).twist;
    assert_eq!(m.joint(JointId::new(0)).kind, trident::JointKind::Prismatic);
    assert_relative_eq!(twist(0).fixed_rows::<3>(0).into_owned(), Vector3::x());
    // b inherits a's axis and main's type, and adds its range.
    assert_eq!(m.joint(JointId::new(1)).kind, trident::JointKind::Prismatic);
    assert_relative_eq!(twist(1).fixed_rows::<3>(0).into_owned(), Vector3::y());
    assert_eq!((m.joint(JointId::new(1)).limits.lower, m.joint(JointId::new(1)).limits.upper), (-1.0, 1.0));
    // class a over the body's childclass: no range, a hinge about y.
    assert_eq!(m.joint(JointId::new(2)).kind, trident::JointKind::Revolute);
    assert_relative_eq!(twist(2).fixed_rows::<3>(3).into_owned(), Vector3::y());
    assert_eq!(m.joint(JointId::new(2)).limits.upper, f64::INFINITY);
}

// --- refusals ---------------------------------------------------------------------------------------------------

#[test]
fn unsupported_joints_are_refused_at_their_line() {
    let cases: [(&str, &[&str]); 3] = [
        ("<joint name=\"j\" type=\"ball\"/>", &["type=\"ball\"", "ball joints are not supported"]),
        ("<joint name=\"j\" type=\"spiral\"/>", &["type=\"spiral\"", "unknown joint type"]),
        ("<freejoint/>\n<joint name=\"j\"/>", &["<freejoint>", "its body's only joint"]),
    ];
    for (joint, words) in cases {
        assert_located("mjcf-joint", &[("m.xml", &one_body("", "", joint))], "m.xml", 5, words);
    }
    // Free joints where trident's one floating base cannot be: below another
    // body, twice, or after another joint in q.
    let nested = "<mujoco>\n<worldbody>\n<body name=\"a\">\n<joint name=\"h\"/>\n<body name=\"b\">\n<freejoint/>\n\
                  </body>\n</body>\n</worldbody>\n</mujoco>\n";
    assert_located("mjcf-free", &[("m.xml", nested)], "m.xml", 6, &["belongs to a body of the world"]);
    let twice = "<mujoco>\n<worldbody>\n<body name=\"a\">\n<freejoint/>\n</body>\n<body name=\"b\">\n\
                 <joint type=\"free\"/>\n</body>\n</worldbody>\n</mujoco>\n";
    assert_located("mjcf-free", &[("m.xml", twice)], "m.xml", 7, &["a second free joint"]);
    let after = "<mujoco>\n<worldbody>\n<body name=\"a\">\n<joint name=\"h\"/>\n</body>\n<body name=\"b\">\n\
                 <freejoint/>\n</body>\n</worldbody>\n</mujoco>\n";
    assert_located("mjcf-free", &[("m.xml", after)], "m.xml", 7, &["before every other joint's body"]);
}

/// A free joint makes its body the floating base: six coordinates first,
/// named after the joint, through the body as written; what the body holds
/// rides on it, and a hinged door on the world stays there. (MuJoCo checks
/// the numbers: tests/oracle/mujoco_check.py.)
#[test]
fn a_free_joint_makes_its_body_the_floating_base() {
    let robot =
        load_mjcf(fixture("floating.xml"), &MjcfOptions { velocity: Some(2.0), ..MjcfOptions::default() }).unwrap();
    let model = &robot.model;
    assert_eq!(model.floating_base(), Some(0..6));
    let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["root_x", "root_y", "root_z", "root_yaw", "root_pitch", "root_roll", "l1", "l2", "r1", "hinge"]);
    assert!(model.joints()[..6].iter().all(|j| j.limits.velocity == 2.0));
    assert_eq!(model.joint(JointId::new(5)).inertia.mass, 20.0);
    assert_eq!(model.joint(model.joint_id("l1").unwrap()).parent, Some(JointId::new(5)));
    assert_eq!(model.joint(model.joint_id("hinge").unwrap()).parent, None);
    assert_eq!(model.frame(model.frame_id("world").unwrap()).joint, None);
    assert_eq!(model.frame(model.frame_id("chest").unwrap()).joint, Some(JointId::new(5)));
    assert!(robot.notes.iter().any(|n| n.contains("the base floats")), "{:?}", robot.notes);
    // The base turns about the world axes through where the torso is written.
    let mut q = vec![0.0; model.nq()];
    let written = pose_at(model, &q, "torso");
    q[0] = 0.5;
    q[3] = 0.3;
    let moved = pose_at(model, &q, "torso");
    assert!((moved.translation - written.translation - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
    assert!((moved.rotation - rotation(Vector3::z(), 0.3) * written.rotation).abs().max() < 1e-15);
}

#[test]
fn malformed_values_are_refused_naming_the_attribute() {
    let cases: [(&str, &str, &[&str]); 12] = [
        ("pos=\"1 2\"", "<joint/>", &["<body name=\"b\"> pos=\"1 2\"", "expected 3 numbers, got 2"]),
        // A value over several lines is quoted on one (a fuzzer's find).
        ("pos=\"1  \n  x\r\n2\"", "<joint/>", &["pos=\"1 x 2\"", "expected 3 numbers"]),
        ("pos=\"1 x 2\"", "<joint/>", &["pos=\"1 x 2\"", "expected 3 numbers"]),
        ("pos=\"1 inf 2\"", "<joint/>", &["non-finite"]),
        ("quat=\"0 0 0 0\"", "<joint/>", &["quat", "zero quaternion"]),
        ("euler=\"0 0 1\" quat=\"1 0 0 0\"", "<joint/>", &["one orientation", "quat and euler"]),
        ("xyaxes=\"1 0 0 2 0 0\"", "<joint/>", &["xyaxes", "parallel"]),
        ("", "<joint axis=\"0 0 0\"/>", &["zero axis"]),
        ("", "<joint range=\"1 -1\" limited=\"true\"/>", &["range[0] < range[1]"]),
        ("", "<joint limited=\"maybe\"/>", &["limited=\"maybe\""]),
        ("", "<joint armature=\"-0.1\"/>", &["armature must be non-negative, got -0.1"]),
        ("", "<joint/><geom type=\"blob\"/>", &["type=\"blob\"", "unknown geom type"]),
    ];
    for (body, inside, words) in cases {
        let line = if body.is_empty() { 5 } else { 4 };
        assert_located("mjcf-value", &[("m.xml", &one_body("", body, inside))], "m.xml", line, words);
    }
}

#[test]
fn unsupported_elements_and_settings_are_refused_at_their_line() {
    let cases: [(&str, &str, usize, &[&str]); 9] = [
        ("", "<joint/>\n<composite type=\"grid\"/>", 6, &["<composite>", "not supported"]),
        ("", "<joint/>\n<teapot/>", 6, &["<teapot> in <body>"]),
        ("", "<joint/>\n<geom type=\"mesh\" mesh=\"m\"/>", 6, &["mesh geom", "give the body an <inertial>"]),
        ("", "<frame>\n<joint/>\n</frame>", 6, &["<joint> in <frame>"]),
        ("", "<joint class=\"nope\"/>", 5, &["class=\"nope\"", "no such default class", "main"]),
        ("", "<joint/><inertial pos=\"0 0 0\" diaginertia=\"1 1 1\"/>", 5, &["<inertial> needs a `mass`"]),
        ("", "<joint/><geom size=\"-1\"/>", 5, &["size=\"-1\"", "≥ 0"]),
        ("balanceinertia=\"true\"", "<joint/>", 2, &["balanceinertia", "not supported"]),
        ("autolimits=\"false\"", "<joint range=\"0 1\"/>", 5, &["has `range` but not `limited`"]),
    ];
    for (compiler, inside, line, words) in cases {
        assert_located("mjcf-element", &[("m.xml", &one_body(compiler, "", inside))], "m.xml", line, words);
    }
}

#[test]
fn errors_in_included_files_and_default_classes_are_placed_where_they_are_written() {
    // A bad value in a default class is blamed on the class's line.
    let xml = "<mujoco>\n<default>\n<joint axis=\"0 1\"/>\n</default>\n<worldbody><body><joint/></body></worldbody>\n</mujoco>";
    assert_located("mjcf-default", &[("m.xml", xml)], "m.xml", 3, &["axis=\"0 1\"", "expected 3 numbers"]);
    // An included file's error: its own name and line.
    let main = "<mujoco>\n<include file=\"inc.xml\"/>\n</mujoco>";
    let inc = "<mujoco>\n<worldbody>\n<body>\n<joint type=\"ball\"/>\n</body>\n</worldbody>\n</mujoco>";
    assert_located("mjcf-inc", &[("m.xml", main), ("inc.xml", inc)], "inc.xml", 4, &["ball joints"]);
    // A missing include: at the <include>.
    assert_located("mjcf-missing", &[("m.xml", main)], "m.xml", 2, &["<include file=", "inc.xml", "cannot read"]);
    // An include of itself, or a file included twice: MuJoCo includes a file once.
    let cycle = "<mujoco>\n<include file=\"m.xml\"/>\n</mujoco>";
    assert_located("mjcf-cycle", &[("m.xml", cycle)], "m.xml", 2, &["already included"]);
    let twice = "<mujoco>\n<include file=\"inc.xml\"/>\n<include file=\"./inc.xml\"/>\n</mujoco>";
    let part = "<mujoco><worldbody><body><joint/></body></worldbody></mujoco>";
    assert_located("mjcf-twice", &[("m.xml", twice), ("inc.xml", part)], "m.xml", 3, &["inc.xml", "already included"]);
    // Malformed XML: line and column.
    let broken = "<mujoco>\n<worldbody>\n<body>\n</worldbody>\n</mujoco>";
    match import("mjcf-xml", &[("m.xml", broken)]) {
        Err(MjcfError::Invalid { line: 4, column: Some(_), message, .. }) => {
            assert!(message.contains("malformed MJCF"), "{message}")
        }
        other => panic!("{other:?}"),
    }
    // A URDF is not an MJCF.
    assert_located("mjcf-urdf", &[("m.xml", "<robot name=\"r\"/>")], "m.xml", 1, &["<robot>", "*.urdf"]);
}

#[test]
fn gravity_is_the_option_s_mujoco_s_default_or_none_when_disabled() {
    let body = "<worldbody><body><joint/></body></worldbody>";
    let gravity = |option: &str| imported(&format!("<mujoco>{option}{body}</mujoco>")).model.gravity();
    assert_eq!(gravity(""), Vector3::new(0.0, 0.0, -9.81));
    assert_eq!(gravity("<option gravity=\"1 2 3\"/>"), Vector3::new(1.0, 2.0, 3.0));
    assert_eq!(gravity("<option><flag gravity=\"disable\"/></option>"), Vector3::zeros());
}

#[test]
fn a_mocap_body_is_fixed_where_it_is_written() {
    let xml = "<mujoco>\n<worldbody>\n<body name=\"arm\"><joint/><geom size=\"0.1\"/></body>\n\
               <body name=\"target\" mocap=\"true\" pos=\"1 2 3\"><site name=\"goal\"/></body>\n</worldbody>\n</mujoco>";
    let r = imported(xml);
    let goal = r.model.frame(r.model.frame_id("goal").unwrap());
    assert_eq!((goal.joint, goal.pose0.translation), (None, Vector3::new(1.0, 2.0, 3.0)));
    assert!(r.notes.iter().any(|n| n.contains("m.xml:4: <body name=\"target\">: a mocap body")), "{:?}", r.notes);
    let nested = one_body("", "", "<joint/>\n<body mocap=\"true\"/>");
    assert_located("mjcf-mocap", &[("m.xml", &nested)], "m.xml", 6, &["mocap", "hangs from the world"]);
}

#[test]
fn a_body_and_a_site_of_one_name_are_refused_at_the_second() {
    let xml = one_body("", "", "<joint/>\n<site name=\"b\"/>");
    assert_located("mjcf-dup", &[("m.xml", &xml)], "m.xml", 6, &["`b` names two bodies or sites"]);
}

#[test]
fn mutated_fixtures_import_or_are_refused_in_one_located_line() {
    // Each line of arm.xml removed, doubled, or each attribute value made
    // wrong, and the text cut at 60 places: never a panic, and every
    // refusal one line naming a file and a line.
    let text = std::fs::read_to_string(fixture("arm.xml")).unwrap();
    let defaults = std::fs::read_to_string(fixture("arm_defaults.xml")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut variants: Vec<String> = Vec::new();
    for k in 0..lines.len() {
        let mut removed = lines.clone();
        removed.remove(k);
        variants.push(removed.join("\n"));
        let mut doubled = lines.clone();
        doubled.insert(k, lines[k]);
        variants.push(doubled.join("\n"));
        for bad in ["", "x", "1 2", "nan", "-1 -1 -1 -1", "0 0 0 0 0 0", "1e400", "0 0\nx 0"] {
            let mut changed = lines.clone();
            let replaced = regex_free_values(lines[k], bad);
            changed[k] = &replaced;
            variants.push(changed.join("\n"));
        }
    }
    for cut in (0..text.len()).step_by(text.len() / 60) {
        let cut = (0..=cut).rev().find(|&i| text.is_char_boundary(i)).expect("0 is a boundary");
        variants.push(text[..cut].to_string());
    }
    let (mut refused, mut imported) = (0, 0);
    for v in &variants {
        match import("mjcf-mutant", &[("arm.xml", v), ("arm_defaults.xml", &defaults)]) {
            Ok(_) => imported += 1,
            Err(e) => {
                let message = e.to_string();
                assert!(!message.contains('\n'), "{message:?}");
                let MjcfError::Invalid { file, line, .. } = &e else { panic!("not located: {message}") };
                assert!(file.ends_with("arm.xml") || file.ends_with("arm_defaults.xml"), "{message}");
                assert!(*line >= 1, "{message}");
                refused += 1;
            }
        }
    }
    assert!(refused > 100 && imported > 10, "{refused} refused, {imported} imported");
}

/// `line` with every attribute value replaced by `bad`.
fn regex_free_values(line: &str, bad: &str) -> String {
    let mut out = String::new();
    let mut inside = false;
    for c in line.chars() {
        if c == '"' {
            if inside {
                out.push_str(bad);
            }
            inside = !inside;
            out.push(c);
        } else if !inside {
            out.push(c);
        }
    }
    out
}

// --- problem files and the command line ------------------------------------------------------------------------

#[test]
fn a_problem_file_names_an_mjcf_with_its_options() {
    let s = Scratch::new("mjcf-problem");
    std::fs::copy(fixture("arm.xml"), s.0.join("arm.xml")).unwrap();
    std::fs::copy(fixture("arm_defaults.xml"), s.0.join("arm_defaults.xml")).unwrap();
    let toml =
        "[robot]\nmjcf = \"arm.xml\"\nvelocity = 2.5\ngravity = [0.0, 0.0, 0.0]\nframes = [\"tool\", \"side_tip\"]\n\
                disable_collisions = [[\"base\", \"slider\"]]\n";
    let p = load_problem(s.file("p.toml", toml)).unwrap_or_else(|e| panic!("{e}"));
    assert!(p.model.joints().iter().all(|j| j.limits.velocity == 2.5));
    assert_eq!(p.model.gravity(), Vector3::zeros());
    assert_eq!(p.model.frame_names(), ["tool", "side_tip"]);
    assert!(!p.notes.iter().any(|n| n.contains("velocity")), "{:?}", p.notes);
    let ignored = |x: &str, y: &str| p.world.ignored.iter().any(|(a, b)| (a == x && b == y) || (a == y && b == x));
    assert!(ignored("base", "slider"));

    let cases: [(&str, usize, &str, &[&str]); 7] = [
        ("[robot]\nmjcf = \"arm.xml\"\njoint_order = [\"yaw\"]\n", 3, "robot.joint_order", &["qpos order"]),
        ("[robot]\nmjcf = \"arm.xml\"\nmimic = \"independent\"\n", 3, "robot.mimic", &["<equality>", "not read"]),
        ("[robot]\nmjcf = \"arm.xml\"\nfloating_base = {}\n", 3, "robot.floating_base", &["floats by a free joint"]),
        ("[robot]\nurdf = \"x.urdf\"\nvelocity = 1.0\n", 3, "robot.velocity", &["MJCF"]),
        ("[robot]\nmjcf = \"arm.xml\"\nvelocity = -1.0\n", 3, "robot.velocity", &["finite and positive"]),
        ("[robot]\nmjcf = \"arm.xml\"\nframes = [\"elbow\"]\n", 3, "robot.frames", &["unknown body or site `elbow`"]),
        ("[robot]\nmjcf = \"bad.xml\"\n", 2, "robot.mjcf", &["bad.xml:3:", "ball joints"]),
    ];
    s.file("bad.xml", "<mujoco>\n<worldbody><body>\n<joint type=\"ball\"/>\n</body></worldbody>\n</mujoco>");
    for (toml, line, field, words) in cases {
        assert_refused(load_problem(s.file("q.toml", toml)), line, field, words);
    }
}

#[test]
fn the_command_line_reads_an_mjcf_as_it_reads_a_urdf() {
    let arm = fixture("arm.xml").display().to_string();
    let out = trident(&["fk", &arm, "--q", "0,0,0,0,0.04,0", "--frame", "tool"]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(out.stdout.contains("tool"), "{}", out.stdout);
    let out = trident(&["bodies", &arm]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    assert!(out.stdout.contains("plane"), "the skipped plane is noted:\n{}", out.stdout);
    let bad = Scratch::new("mjcf-cli");
    let path = bad.file("m.xml", "<mujoco>\n<worldbody><body>\n<joint type=\"ball\"/>\n</body></worldbody>\n</mujoco>");
    let out = trident(&["joints", path.to_str().unwrap()]);
    assert_eq!(out.code, 2, "{}", out.stderr);
    assert!(out.stderr.contains("m.xml:3: <body name=\"body1\"> <joint> type=\"ball\""), "{}", out.stderr);
}

#[test]
fn the_bundled_mjcf_arm_runs_its_task_end_to_end_with_its_dampers_holding() {
    let problem = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/arm7_reach.toml");
    let out_dir = Scratch::new("mjcf-run");
    let out = trident(&["run", problem, "--out", &out_dir.path("run")]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.0.join("run/summary.json")).unwrap()).unwrap();
    let m = &summary["metrics"];
    assert_eq!(m["steps"]["total"], 401);
    assert_eq!((m["steps"]["degraded"].as_u64(), m["steps"]["failed"].as_u64()), (Some(0), Some(0)), "{m}");
    for kind in ["position", "velocity", "acceleration"] {
        assert_eq!(m["violations"][kind]["count"], 0, "{kind}: {m}");
    }
    let tool = &m["frames"]["tool"];
    assert!(tool["max_position_error"].as_f64().unwrap() < 1e-3, "{tool}");
    assert!(tool["max_orientation_error"].as_f64().unwrap() < 1e-3, "{tool}");
    // The ball is within the dampers' influence (0.15 m) and they hold the safety distance (0.03 m).
    let clearance = m["min_clearance"].as_f64().unwrap();
    assert!((0.029..0.15).contains(&clearance), "min clearance {clearance}");
}

#[test]
fn a_geom_on_the_world_is_watched_against_the_first_links() {
    // MuJoCo filters a body against its parent only when neither is welded
    // to the world: a wall in <worldbody> is an obstacle for l1 too.
    let r = load_mjcf(fixture("wall.xml"), &MjcfOptions::default()).unwrap_or_else(|e| panic!("{e}"));
    let c = &r.collision;
    let names: Vec<&str> = c.bodies.iter().map(|b| b.name.as_str()).collect();
    // A body's geoms are named after it: the wall is `world`'s.
    assert_eq!(names, ["world", "l1", "l2"]);
    let wall = 0;
    assert_eq!(c.bodies[wall].joint, None);
    let watched_against =
        |x: &str| !c.ignored.iter().any(|(a, b)| (a == x && b == names[wall]) || (b == x && a == names[wall]));
    assert!(watched_against("l1") && watched_against("l2"), "{:?}", c.ignored);
    // The two links are still a body and its parent.
    assert!(c.ignored.iter().any(|(a, b)| (a, b) == (&"l1".to_string(), &"l2".to_string())), "{:?}", c.ignored);
}
