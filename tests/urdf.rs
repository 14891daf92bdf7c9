//! URDF import, checked against closed forms for each joint kind, against
//! the same robots written as problem files (the seed robot and a robot whose
//! inertias sit on merged links), against an independent URDF-style forward
//! kinematics (origin, then the joint's motion, link by link, with nalgebra's
//! own rotations), case by case for its errors, and end to end through the
//! command line on a dual-arm robot.

#![cfg(feature = "cli")]

mod common;

use std::collections::HashMap;
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2, FRAC_PI_4, PI};
use std::path::{Path, PathBuf};

use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3xX, Matrix4, Matrix6xX, Rotation3, Translation3, Unit, Vector3};
use serde_json::Value;
use trident::dynamics::{gravity_into, inverse_dynamics_into, mass_matrix_into, DynData};
use trident::kinematics::spatial_jacobian_into;
use trident::problem::urdf::Mimic;
use trident::{
    forward_kinematics, load_problem, parse_problem, parse_urdf, FrameId, JointId, JointKind, KinData, Limits,
    MimicMode, Model, Problem, Se3, Twist, UrdfError, UrdfOptions, UrdfRobot,
};

use common::{trident, Lcg};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/urdf");
const SEED_TOML: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml");
const SEED_URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.urdf");
const EARTH: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

fn fixture(name: &str) -> PathBuf {
    Path::new(DIR).join(name)
}

fn dual_arm_path() -> String {
    fixture("dual_arm.urdf").display().to_string()
}

fn dual_arm() -> UrdfRobot {
    trident::load_urdf(fixture("dual_arm.urdf"), &UrdfOptions::default()).expect("the dual-arm fixture imports")
}

fn import_with(src: &str, options: &UrdfOptions) -> Result<UrdfRobot, UrdfError> {
    parse_urdf(src, Path::new("robot.urdf"), options)
}

fn import(src: &str) -> UrdfRobot {
    import_with(src, &UrdfOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

#[track_caller]
fn refused_with(src: &str, options: &UrdfOptions) -> String {
    match import_with(src, options) {
        Ok(_) => panic!("imported, but should be refused:\n{src}"),
        Err(e) => e.to_string(),
    }
}

#[track_caller]
fn refused(src: &str) -> String {
    refused_with(src, &UrdfOptions::default())
}

fn poses(model: &Model, q: &[f64]) -> KinData {
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q);
    data
}

fn pose_of(model: &Model, q: &[f64], frame: &str) -> Se3 {
    *poses(model, q).frame_pose(model.frame_id(frame).unwrap_or_else(|| panic!("no frame `{frame}`")))
}

fn rotation(axis: Vector3<f64>, angle: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).into_inner()
}

/// The homogeneous matrix of a translation, then a rotation.
fn tf(xyz: [f64; 3], r: Matrix3<f64>) -> Matrix4<f64> {
    let mut m = Matrix4::identity();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    m.fixed_view_mut::<3, 1>(0, 3).copy_from(&Vector3::from(xyz));
    m
}

/// A configuration inside the limits (a quarter of the way in from each
/// side at most; continuous joints within ±π), from a stream of numbers.
fn configuration(model: &Model, rng: &mut Lcg) -> Vec<f64> {
    model
        .joints()
        .iter()
        .map(|j| {
            let (lo, hi) = (j.limits.lower.max(-PI), j.limits.upper.min(PI));
            let mid = 0.5 * (lo + hi);
            mid + 0.25 * (hi - lo) * rng.next()
        })
        .collect()
}

fn mass_matrix(model: &Model, q: &[f64]) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(model.nq(), model.nq());
    mass_matrix_into(model, &mut DynData::new(model), q, &mut m);
    m
}

fn inverse_dynamics(model: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) -> DVector<f64> {
    let mut tau = DVector::zeros(model.nq());
    inverse_dynamics_into(model, &mut DynData::new(model), q, qd, qdd, tau.as_mut_slice());
    tau
}

fn gravity_torques(model: &Model, q: &[f64]) -> DVector<f64> {
    let mut g = DVector::zeros(model.nq());
    gravity_into(model, &mut DynData::new(model), q, g.as_mut_slice());
    g
}

fn jacobian(model: &Model, data: &KinData, frame: FrameId) -> Matrix6xX<f64> {
    let mut j = Matrix6xX::zeros(model.nq());
    spatial_jacobian_into(model, data, frame, &mut j);
    j
}

/// `a` and `b` agree on forward kinematics of the frames `a` has, spatial
/// Jacobians, mass matrix and inverse dynamics at random states, `tol`
/// relative to 1 + the scale of each quantity.
fn assert_same_robot(a: &Model, b: &Model, states: usize, tol: f64) {
    assert_eq!(a.nq(), b.nq());
    let names: Vec<&str> = a.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, b.joints().iter().map(|j| j.name.as_str()).collect::<Vec<_>>());
    let mut rng = Lcg(0x5eed_f0a1);
    for _ in 0..states {
        let q = configuration(a, &mut rng);
        let qd: Vec<f64> = (0..a.nq()).map(|_| rng.next()).collect();
        let qdd: Vec<f64> = (0..a.nq()).map(|_| 2.0 * rng.next()).collect();
        let (da, db) = (poses(a, &q), poses(b, &q));
        for (f, frame) in a.frame_ids().zip(a.frames()) {
            let g = b.frame_id(&frame.name).unwrap_or_else(|| panic!("`{}` is not a frame of both", frame.name));
            assert_relative_eq!(da.frame_pose(f).to_matrix(), db.frame_pose(g).to_matrix(), epsilon = tol);
            assert_relative_eq!(jacobian(a, &da, f), jacobian(b, &db, g), epsilon = tol);
        }
        let (ma, mb) = (mass_matrix(a, &q), mass_matrix(b, &q));
        assert_relative_eq!(ma, mb, epsilon = tol * (1.0 + mb.amax()));
        let (ta, tb) = (inverse_dynamics(a, &q, &qd, &qdd), inverse_dynamics(b, &q, &qd, &qdd));
        assert_relative_eq!(ta, tb, epsilon = tol * (1.0 + tb.amax()));
    }
}

// ---------------------------------------------------------------- an independent URDF forward kinematics

/// Every link's pose the way the URDF specification composes it, link by
/// link: T_child = T_parent · origin · motion(q), origin = translation ·
/// Rz(yaw) Ry(pitch) Rx(roll), motion a rotation about or a translation along
/// the normalised axis of the child frame. A joint `q` does not name and
/// that has a `<mimic>` moves as the URDF says, multiplier · leader +
/// offset (through chains of mimics). Only nalgebra, no trident code.
fn urdf_fk(robot: &urdf_rs::Robot, q: &HashMap<String, f64>) -> HashMap<String, Matrix4<f64>> {
    fn angle_of(robot: &urdf_rs::Robot, q: &HashMap<String, f64>, name: &str) -> f64 {
        if let Some(&x) = q.get(name) {
            return x;
        }
        let joint = robot.joints.iter().find(|j| j.name == name).expect("a joint");
        joint
            .mimic
            .as_ref()
            .map_or(0.0, |m| m.multiplier.unwrap_or(1.0) * angle_of(robot, q, &m.joint) + m.offset.unwrap_or(0.0))
    }
    let children: Vec<&str> = robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    let root = robot.links.iter().find(|l| !children.contains(&l.name.as_str())).expect("a root link");
    let mut poses = HashMap::from([(root.name.clone(), Matrix4::identity())]);
    while poses.len() < robot.links.len() {
        for joint in &robot.joints {
            let Some(parent) = poses.get(&joint.parent.link).copied() else { continue };
            let origin = origin_matrix(&joint.origin);
            let axis = Unit::new_normalize(Vector3::from(joint.axis.xyz.0));
            let angle = angle_of(robot, q, &joint.name);
            let motion = match joint.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    Rotation3::from_axis_angle(&axis, angle).to_homogeneous()
                }
                urdf_rs::JointType::Prismatic => Translation3::from(axis.into_inner() * angle).to_homogeneous(),
                _ => Matrix4::identity(),
            };
            poses.insert(joint.child.link.clone(), parent * origin * motion);
        }
    }
    poses
}

/// translation · Rz(yaw) Ry(pitch) Rx(roll) of an `<origin>`.
fn origin_matrix(origin: &urdf_rs::Pose) -> Matrix4<f64> {
    let [x, y, z] = origin.xyz.0;
    let [roll, pitch, yaw] = origin.rpy.0;
    Translation3::new(x, y, z).to_homogeneous() * Rotation3::from_euler_angles(roll, pitch, yaw).to_homogeneous()
}

fn by_name(model: &Model, q: &[f64]) -> HashMap<String, f64> {
    model.joints().iter().zip(q).map(|(j, &x)| (j.name.clone(), x)).collect()
}

/// M(q) from the URDF alone: ½ q̇ᵀ M q̇ is the links' kinetic energy
/// ½ m |ċ|² + ½ ωᵀ R I Rᵀ ω, with each link's velocity a central difference
/// of its pose by [`urdf_fk`] along q̇, and M_ij follows by polarisation.
fn urdf_mass_matrix(robot: &urdf_rs::Robot, model: &Model, q: &[f64]) -> DMatrix<f64> {
    let h = 1e-6;
    let poses = |qd: &[f64], t: f64| {
        let moved: Vec<f64> = q.iter().zip(qd).map(|(x, v)| x + t * v).collect();
        urdf_fk(robot, &by_name(model, &moved))
    };
    let at_q = poses(q, 0.0);
    let energy = |qd: &[f64]| -> f64 {
        let (plus, minus) = (poses(qd, h), poses(qd, -h));
        let mut total = 0.0;
        for link in &robot.links {
            let i = &link.inertial;
            let com = |poses: &HashMap<String, Matrix4<f64>>| poses[&link.name] * origin_matrix(&i.origin);
            let (p, m, here) = (com(&plus), com(&minus), com(&at_q));
            let v = (p.fixed_view::<3, 1>(0, 3) - m.fixed_view::<3, 1>(0, 3)) / (2.0 * h);
            // R(q + hq̇) R(q − hq̇)ᵀ = exp(2h ω̂): its skew part is 2h ω̂ to O(h³).
            let d = p.fixed_view::<3, 3>(0, 0) * m.fixed_view::<3, 3>(0, 0).transpose();
            let w = Vector3::new(d[(2, 1)] - d[(1, 2)], d[(0, 2)] - d[(2, 0)], d[(1, 0)] - d[(0, 1)]) / (4.0 * h);
            let t = &i.inertia;
            let local = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
            let r = here.fixed_view::<3, 3>(0, 0);
            total += 0.5 * i.mass.value * v.norm_squared() + 0.5 * w.dot(&(r * local * r.transpose() * w));
        }
        total
    };
    let n = q.len();
    let unit = |k: usize| (0..n).map(|i| f64::from(i == k)).collect::<Vec<_>>();
    let diagonal: Vec<f64> = (0..n).map(|k| energy(&unit(k))).collect();
    DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            2.0 * diagonal[i]
        } else {
            let both: Vec<f64> = (0..n).map(|k| f64::from(k == i || k == j)).collect();
            energy(&both) - diagonal[i] - diagonal[j]
        }
    })
}

// ---------------------------------------------------------------- joint kinds against closed forms

const REVOLUTE: &str = r#"<robot name="hinge">
  <link name="base"/>
  <link name="arm"/>
  <link name="tool"/>
  <joint name="hinge" type="revolute">
    <parent link="base"/>
    <child link="arm"/>
    <origin xyz="1 2 3" rpy="0 0 1.5707963267948966"/>
    <axis xyz="0 0 2"/>
    <limit lower="-1.5" upper="2.5" effort="10" velocity="0.7"/>
  </joint>
  <joint name="tool_mount" type="fixed">
    <parent link="arm"/>
    <child link="tool"/>
    <origin xyz="0.5 0 0"/>
  </joint>
</robot>"#;

#[test]
fn a_revolute_joint_turns_about_its_axis_through_the_child_origin() {
    let robot = import(REVOLUTE);
    let m = &robot.model;
    assert_eq!((m.name(), m.nq()), ("hinge", 1));
    let j = m.joint(JointId::new(0));
    assert_eq!((j.name.as_str(), j.kind, j.parent), ("hinge", JointKind::Revolute, None));
    // The axis z (normalised from 0 0 2) through (1, 2, 3): v = −ω × p.
    assert_relative_eq!(j.twist, Twist::new(2.0, -1.0, 0.0, 0.0, 0.0, 1.0), epsilon = 1e-15);
    assert_eq!(j.limits, Limits { lower: -1.5, upper: 2.5, velocity: 0.7, acceleration: None });
    assert_eq!(m.frame_names(), ["base", "arm", "tool"]);
    assert_eq!(
        m.frames().iter().map(|f| f.joint).collect::<Vec<_>>(),
        [None, Some(0), Some(0)].map(|j| j.map(JointId::new))
    );
    for theta in [-1.2, 0.0, 0.4, 2.1] {
        let g = pose_of(m, &[theta], "tool");
        let expected = Vector3::new(1.0 - 0.5 * theta.sin(), 2.0 + 0.5 * theta.cos(), 3.0);
        assert_relative_eq!(g.translation, expected, epsilon = 1e-14);
        assert_relative_eq!(g.rotation, rotation(Vector3::z(), FRAC_PI_2 + theta), epsilon = 1e-14);
    }
}

#[test]
fn a_continuous_joint_is_revolute_without_position_limits() {
    let robot = import(
        r#"<robot name="wheel">
  <link name="base"/>
  <link name="wheel"/>
  <link name="rim"/>
  <joint name="spin" type="continuous">
    <parent link="base"/>
    <child link="wheel"/>
    <origin xyz="0 0 1" rpy="0 1.5707963267948966 0"/>
    <axis xyz="1 0 0"/>
    <limit effort="5" velocity="3"/>
  </joint>
  <joint name="rim_mount" type="fixed">
    <parent link="wheel"/>
    <child link="rim"/>
    <origin xyz="0 0 1"/>
  </joint>
</robot>"#,
    );
    let m = &robot.model;
    let j = m.joint(JointId::new(0));
    assert_eq!(j.kind, JointKind::Revolute);
    assert_eq!(j.limits, Limits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, velocity: 3.0, acceleration: None });
    // Ry(π/2) turns the axis x into −z, through (0, 0, 1); the rim starts at (1, 0, 1).
    for theta in [-20.0, 0.0, 1.0, 7.5] {
        let g = pose_of(m, &[theta], "rim");
        assert_relative_eq!(g.translation, Vector3::new(theta.cos(), -theta.sin(), 1.0), epsilon = 1e-13);
        let r = rotation(Vector3::z(), -theta) * rotation(Vector3::y(), FRAC_PI_2);
        assert_relative_eq!(g.rotation, r, epsilon = 1e-13);
    }
}

#[test]
fn a_prismatic_joint_slides_along_its_axis_in_the_child_frame() {
    let robot = import(
        r#"<robot name="slide" version="1.2">
  <link name="base"/>
  <link name="carriage"/>
  <joint name="slide" type="prismatic">
    <parent link="base"/>
    <child link="carriage"/>
    <origin xyz="0 1 0" rpy="0 0 0.7853981633974483"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.5" effort="100" velocity="0.25" acceleration="2"/>
  </joint>
</robot>"#,
    );
    let m = &robot.model;
    let j = m.joint(JointId::new(0));
    assert_eq!(j.kind, JointKind::Prismatic);
    assert_relative_eq!(j.twist, Twist::new(FRAC_1_SQRT_2, FRAC_1_SQRT_2, 0.0, 0.0, 0.0, 0.0), epsilon = 1e-15);
    // URDF 1.2 gives an acceleration limit.
    assert_eq!(j.limits, Limits { lower: 0.0, upper: 0.5, velocity: 0.25, acceleration: Some(2.0) });
    for s in [0.0, 0.1, 0.45] {
        let g = pose_of(m, &[s], "carriage");
        assert_relative_eq!(
            g.translation,
            Vector3::new(s * FRAC_1_SQRT_2, 1.0 + s * FRAC_1_SQRT_2, 0.0),
            epsilon = 1e-15
        );
        assert_relative_eq!(g.rotation, rotation(Vector3::z(), FRAC_PI_4), epsilon = 1e-15);
    }
}

#[test]
fn a_chain_of_fixed_joints_is_merged_and_its_links_stay_frames() {
    let robot = import(
        r#"<robot name="chain">
  <link name="base"/>
  <link name="mount"/>
  <link name="upper"/>
  <link name="bracket"/>
  <link name="flange"/>
  <link name="tcp"/>
  <joint name="base_mount" type="fixed">
    <parent link="base"/>
    <child link="mount"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.5"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="mount"/>
    <child link="upper"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="bracket_joint" type="fixed">
    <parent link="upper"/>
    <child link="bracket"/>
    <origin xyz="0.3 0 0" rpy="0.4 0 0"/>
  </joint>
  <joint name="flange_joint" type="fixed">
    <parent link="bracket"/>
    <child link="flange"/>
    <origin xyz="0 0 0.1" rpy="0 0.3 0"/>
  </joint>
  <joint name="tcp_joint" type="fixed">
    <parent link="flange"/>
    <child link="tcp"/>
    <origin xyz="0.05 0 0" rpy="0 0 -0.2"/>
  </joint>
</robot>"#,
    );
    let m = &robot.model;
    assert_eq!(m.nq(), 1);
    assert_eq!(m.frame_names(), ["base", "mount", "upper", "bracket", "flange", "tcp"]);
    let joints: Vec<Option<JointId>> = m.frames().iter().map(|f| f.joint).collect();
    assert_eq!(joints, [None, None, Some(0), Some(0), Some(0), Some(0)].map(|j| j.map(JointId::new)));
    assert_eq!(m.supports(m.frame_id("tcp").unwrap()), [JointId::new(0)]);
    let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
    for theta in [-1.0, 0.0, 0.7] {
        let expected = tf([0.0, 0.0, 0.1], rotation(z, 0.5))
            * tf([0.0, 0.0, 0.2], rotation(y, theta))
            * tf([0.3, 0.0, 0.0], rotation(x, 0.4))
            * tf([0.0, 0.0, 0.1], rotation(y, 0.3))
            * tf([0.05, 0.0, 0.0], rotation(z, -0.2));
        assert_relative_eq!(pose_of(m, &[theta], "tcp").to_matrix(), expected, epsilon = 1e-14);
    }
    // Only the leaf link is a tip.
    let leaves: Vec<&str> = robot.links.iter().filter(|l| l.leaf).map(|l| l.name.as_str()).collect();
    assert_eq!(leaves, ["tcp"]);
}

// ---------------------------------------------------------------- inertias through merged links

/// Two links, each carrying a second body on a fixed joint, with rotated
/// link frames and rotated inertial origins.
const MERGED_URDF: &str = r#"<robot name="merged">
  <link name="base"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="link1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="2"/>
      <inertia ixx="0.1" iyy="0.2" izz="0.3" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="bracket" type="fixed">
    <parent link="link1"/>
    <child link="link1b"/>
    <origin xyz="1 0 0" rpy="0 0 1.5707963267948966"/>
  </joint>
  <link name="link1b">
    <inertial>
      <origin xyz="0 0.2 0"/>
      <mass value="1"/>
      <inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="j2" type="revolute">
    <parent link="link1b"/>
    <child link="link2"/>
    <origin xyz="0 0.5 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.25" rpy="1.5707963267948966 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.04" iyy="0.05" izz="0.01" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="link2"/>
    <child link="tool"/>
    <origin xyz="0 0 0.5"/>
  </joint>
  <link name="tool">
    <inertial>
      <mass value="0.5"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
</robot>"#;

/// The same robot written out, its inertias combined by hand: link1b's frame
/// is Rz(90°) at (1, 0, 0), so its body sits at (0.8, 0, 0) with ixx and iyy
/// swapped; j1's body is 3 kg at (0.6, 0, 0) with diag(0.12, 0.27, 0.39)
/// about it (parallel axes 0.1 m and 0.2 m). j2's axis x in link2's frame is
/// y in space, through (0.5, 0, 0); link2's tensor turns Rx(90°), then
/// Rz(90°): diag(0.01, 0.04, 0.05) at (0.5, 0, 0.25); with the tool's 0.5 kg
/// at (0.5, 0, 0.5) j2's body is 2 kg at (0.5, 0, 0.3125) with
/// diag(0.0344375, 0.0644375, 0.051).
const MERGED_TOML: &str = r#"
[robot]
name = "merged"
gravity = [0.0, 0.0, -9.81]

[[robot.branch]]
name = "arm"

[[robot.branch.joint]]
name = "j1"
kind = "revolute"
axis = [0, 0, 1]
point = [0, 0, 0]
lower = -3.0
upper = 3.0
velocity = 1.0
mass = 3.0
com = [0.6, 0, 0]
inertia = [0.12, 0.27, 0.39, 0, 0, 0]

[[robot.branch.joint]]
name = "j2"
kind = "revolute"
axis = [0, 1, 0]
point = [0.5, 0, 0]
lower = -3.0
upper = 3.0
velocity = 1.0
mass = 2.0
com = [0.5, 0, 0.3125]
inertia = [0.0344375, 0.0644375, 0.051, 0, 0, 0]

[[robot.frame]]
name = "link1b"
joint = "j1"
position = [1, 0, 0]
rotation = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]

[[robot.frame]]
name = "tool"
joint = "j2"
position = [0.5, 0, 0.5]
rotation = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
"#;

#[test]
fn inertias_on_merged_links_give_the_dynamics_of_the_robot_written_out() {
    let options =
        UrdfOptions { gravity: EARTH, frames: Some(vec!["link1b".into(), "tool".into()]), ..UrdfOptions::default() };
    let urdf = import_with(MERGED_URDF, &options).unwrap().model;
    let toml = parse_problem(MERGED_TOML, Path::new("merged.toml")).unwrap().model;
    let i = urdf.joint(JointId::new(1)).inertia;
    assert_relative_eq!(i.mass, 2.0, epsilon = 1e-15);
    assert_relative_eq!(i.com, Vector3::new(0.5, 0.0, 0.3125), epsilon = 1e-15);
    assert_relative_eq!(
        i.rotational,
        Matrix3::from_diagonal(&Vector3::new(0.0344375, 0.0644375, 0.051)),
        epsilon = 1e-15
    );
    assert_same_robot(&urdf, &toml, 20, 1e-10);
    let mut rng = Lcg(7);
    for _ in 0..5 {
        let q = configuration(&urdf, &mut rng);
        let g = gravity_torques(&toml, &q);
        assert!(g.amax() > 1.0, "gravity acts on the robot");
        assert_relative_eq!(gravity_torques(&urdf, &q), g, epsilon = 1e-10 * (1.0 + g.amax()));
    }
}

// ---------------------------------------------------------------- the seed robot as URDF

fn decimal(x: f64) -> String {
    // Twelve decimals hold every number of the seed robot exactly.
    let s = format!("{x:.12}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn triple(v: &Vector3<f64>) -> String {
    format!("{} {} {}", decimal(v.x), decimal(v.y), decimal(v.z))
}

/// The URDF of a problem's robot: one link per joint, its frame aligned with
/// space at the zero configuration and placed on the joint's axis where the
/// link's collision capsule starts (the base's origin for a prismatic
/// joint), and one link per frame on a fixed joint. Needs identity frame
/// rotations, as the seed robot has.
fn urdf_of(problem: &Problem) -> String {
    let m = &problem.model;
    let mut origin: Vec<Vector3<f64>> = Vec::new();
    for (j, joint) in m.joint_ids().zip(m.joints()) {
        let v = joint.twist.fixed_rows::<3>(0).into_owned();
        let w = joint.twist.fixed_rows::<3>(3).into_owned();
        let p = match joint.kind {
            JointKind::Prismatic => joint.parent.map_or_else(Vector3::zeros, |p| origin[p.index()]),
            JointKind::Revolute => {
                let start = problem.world.bodies.iter().find(|b| b.joint == Some(j)).map(|b| match b.shape {
                    trident::geometry::Shape::Capsule { a, .. } => a,
                    _ => panic!("the seed's links are capsules"),
                });
                let closest = w.cross(&v);
                let a = start.expect("every seed link has a capsule");
                closest + w * w.dot(&(a - closest))
            }
        };
        origin.push(p);
    }
    let link = |j: Option<JointId>| j.map_or("base".to_string(), |j| format!("link{}", j.index()));
    let at = |j: Option<JointId>| j.map_or_else(Vector3::zeros, |j| origin[j.index()]);
    let mut out = String::new();
    out += "<?xml version=\"1.0\"?>\n";
    out += "<!-- The seed robot of problems/trinal16.toml as URDF, equal to it in kinematics and\n";
    out += "     dynamics (tests/urdf.rs checks both and that this file is what it generates).\n";
    out += "     One link per joint, its frame aligned with space at the zero configuration and\n";
    out += "     on the joint's axis; the tool and wrist frames are links on fixed joints.\n";
    out += "     Effort is not used by trident and not stated: 0. -->\n";
    out += &format!("<robot name=\"{}\" version=\"1.2\">\n", m.name());
    out += "  <link name=\"base\"/>\n";
    for (j, joint) in m.joint_ids().zip(m.joints()) {
        let i = &joint.inertia;
        let r = &i.rotational;
        let (kind, axis) = match joint.kind {
            JointKind::Revolute => ("revolute", joint.twist.fixed_rows::<3>(3).into_owned()),
            JointKind::Prismatic => ("prismatic", joint.twist.fixed_rows::<3>(0).into_owned()),
        };
        let l = &joint.limits;
        out += &format!("\n  <joint name=\"{}\" type=\"{kind}\">\n", joint.name);
        out += &format!("    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n", link(joint.parent), link(Some(j)));
        out += &format!("    <origin xyz=\"{}\"/>\n", triple(&(origin[j.index()] - at(joint.parent))));
        out += &format!("    <axis xyz=\"{}\"/>\n", triple(&axis));
        let acceleration = l.acceleration.map_or(String::new(), |a| format!(" acceleration=\"{}\"", decimal(a)));
        out += &format!(
            "    <limit lower=\"{}\" upper=\"{}\" velocity=\"{}\"{acceleration} effort=\"0\"/>\n",
            decimal(l.lower),
            decimal(l.upper),
            decimal(l.velocity)
        );
        out += "  </joint>\n";
        out += &format!("  <link name=\"{}\">\n    <inertial>\n", link(Some(j)));
        out += &format!("      <origin xyz=\"{}\"/>\n", triple(&(i.com - origin[j.index()])));
        out += &format!("      <mass value=\"{}\"/>\n", decimal(i.mass));
        out += &format!(
            "      <inertia ixx=\"{}\" iyy=\"{}\" izz=\"{}\" ixy=\"{}\" ixz=\"{}\" iyz=\"{}\"/>\n",
            decimal(r[(0, 0)]),
            decimal(r[(1, 1)]),
            decimal(r[(2, 2)]),
            decimal(r[(0, 1)]),
            decimal(r[(0, 2)]),
            decimal(r[(1, 2)])
        );
        out += "    </inertial>\n  </link>\n";
    }
    for frame in m.frames() {
        assert_eq!(frame.pose0.rotation, Matrix3::identity(), "frames are aligned with space");
        out += &format!("\n  <joint name=\"{}_mount\" type=\"fixed\">\n", frame.name);
        out += &format!("    <parent link=\"{}\"/>\n    <child link=\"{}\"/>\n", link(frame.joint), frame.name);
        out += &format!("    <origin xyz=\"{}\"/>\n", triple(&(frame.pose0.translation - at(frame.joint))));
        out += &format!("  </joint>\n  <link name=\"{}\"/>\n", frame.name);
    }
    out += "</robot>\n";
    out
}

/// `TRIDENT_WRITE_SEED_URDF=1 cargo test --test urdf seed` rewrites the file.
#[test]
fn the_seed_urdf_is_generated_from_the_problem_file() {
    let expected = urdf_of(&load_problem(SEED_TOML).unwrap());
    if std::env::var_os("TRIDENT_WRITE_SEED_URDF").is_some() {
        std::fs::write(SEED_URDF, &expected).unwrap();
    }
    let committed = std::fs::read_to_string(SEED_URDF).expect("problems/trinal16.urdf exists");
    assert!(committed == expected, "problems/trinal16.urdf differs from what urdf_of(trinal16.toml) writes");
}

#[test]
fn the_seed_urdf_equals_the_seed_problem_in_kinematics_and_dynamics() {
    let toml = load_problem(SEED_TOML).unwrap().model;
    let frames = ["W2", "E2", "W3", "E3"].map(String::from).to_vec();
    let options = UrdfOptions { frames: Some(frames.clone()), ..UrdfOptions::default() };
    let urdf = trident::load_urdf(SEED_URDF, &options).unwrap().model;
    assert_eq!(urdf.name(), "trinal16");
    assert_eq!(urdf.frame_names(), frames);
    for (a, b) in urdf.joints().iter().zip(toml.joints()) {
        assert_eq!((a.kind, a.parent, a.limits), (b.kind, b.parent, b.limits), "joint {}", a.name);
        assert_relative_eq!(a.twist, b.twist, epsilon = 1e-15);
        assert_relative_eq!(a.inertia.com, b.inertia.com, epsilon = 1e-15);
        assert_eq!(a.inertia.mass, b.inertia.mass);
        assert_relative_eq!(a.inertia.rotational, b.inertia.rotational, epsilon = 1e-15);
    }
    for (a, b) in urdf.frames().iter().zip(toml.frames()) {
        assert_eq!(a.joint, b.joint, "frame {}", a.name);
    }
    assert_same_robot(&urdf, &toml, 10, 1e-12);
}

#[test]
fn the_seed_urdf_loads_from_the_command_line_with_the_frames_of_the_problem() {
    let json = cli_json(&["joints", SEED_URDF]);
    let toml = cli_json(&["joints", SEED_TOML]);
    assert_eq!(json["joints"], toml["joints"]);
    let frames: Vec<&str> = json["frames"].as_array().unwrap().iter().filter_map(Value::as_str).collect();
    assert!(["W2", "E2", "W3", "E3"].iter().all(|f| frames.contains(f)), "{frames:?}");
    let q = "0.1,0.2,-0.3,0.4,0.5,-0.6,0.7,0.8,1.2,-0.9,1.0,0.3,-0.2,0.5,0.9,-0.4";
    let a = cli_json(&["fk", SEED_URDF, "--q", q, "--frame", "E2", "--frame", "E3"]);
    let b = cli_json(&["fk", SEED_TOML, "--q", q, "--frame", "E2", "--frame", "E3"]);
    assert_eq!(a["frames"].as_object().unwrap().keys().collect::<Vec<_>>(), ["E2", "E3"]);
    assert_close(&a, &b, 1e-12);
}

/// Every number of `a` within `tol` of the same one in `b`.
#[track_caller]
fn assert_close(a: &Value, b: &Value, tol: f64) {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= tol * (1.0 + y.abs()), "{x} vs {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter().zip(y).for_each(|(x, y)| assert_close(x, y, tol));
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>());
            x.iter().for_each(|(k, v)| assert_close(v, &y[k], tol));
        }
        _ => assert_eq!(a, b),
    }
}

// ---------------------------------------------------------------- the dual-arm robot

const DUAL_ARM_ORDER: [&str; 15] = [
    "torso_yaw",
    "left_shoulder_pitch",
    "left_shoulder_roll",
    "left_shoulder_yaw",
    "left_elbow",
    "left_wrist_roll",
    "left_wrist_pitch",
    "left_finger_joint",
    "left_finger_mirror_joint",
    "right_shoulder_pitch",
    "right_shoulder_roll",
    "right_shoulder_yaw",
    "right_elbow",
    "right_wrist_roll",
    "right_wrist_pitch",
];

#[test]
fn the_dual_arm_joints_come_depth_first_in_file_order() {
    let robot = dual_arm();
    let m = &robot.model;
    // The mirror finger mimics its leader: the variables are the others.
    let names: Vec<&str> = m.joints().iter().map(|j| j.name.as_str()).collect();
    let variables: Vec<&str> = DUAL_ARM_ORDER.into_iter().filter(|&j| j != "left_finger_mirror_joint").collect();
    assert_eq!(names, variables);
    assert_eq!(m.followers().iter().map(|j| j.name.as_str()).collect::<Vec<_>>(), ["left_finger_mirror_joint"]);
    let parent = |j: &str| m.joint(m.tree_joint_id(j).unwrap()).parent.map(|p| m.joint(p).name.as_str());
    assert_eq!(parent("torso_yaw"), None);
    assert_eq!(parent("left_shoulder_pitch"), Some("torso_yaw")); // through the merged chest
    assert_eq!(parent("right_shoulder_pitch"), Some("torso_yaw"));
    assert_eq!(parent("left_finger_mirror_joint"), Some("left_wrist_pitch"));
    let torso = m.joint(JointId::new(0));
    assert_eq!(
        (torso.limits.lower, torso.limits.upper, torso.limits.velocity),
        (f64::NEG_INFINITY, f64::INFINITY, 0.8)
    );
    let elbow = m.joint(m.joint_id("left_elbow").unwrap());
    assert_eq!(elbow.limits, Limits { lower: -2.6, upper: 0.2, velocity: 2.0, acceleration: None });
    let branches: Vec<(&str, usize)> = robot.branches.iter().map(|b| (b.name.as_str(), b.joints.len())).collect();
    assert_eq!(branches, [("torso_link", 1), ("left_hand", 6), ("left_finger", 1), ("right_hand", 6)]);
    // Independent, the mirror finger is a variable and a branch of its own.
    let options = UrdfOptions { mimic: MimicMode::Independent, ..UrdfOptions::default() };
    let independent = trident::load_urdf(fixture("dual_arm.urdf"), &options).unwrap();
    let names: Vec<&str> = independent.model.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, DUAL_ARM_ORDER);
    assert!(independent.model.followers().is_empty());
    assert_eq!(independent.branches.len(), 5);
}

#[test]
fn the_dual_arm_keeps_every_link_as_a_frame_and_its_meshes_and_mimic() {
    let robot = dual_arm();
    let m = &robot.model;
    assert_eq!(m.frames().len(), 21);
    let on = |link: &str| m.frame(m.frame_id(link).unwrap()).joint.map(|j| m.joint(j).name.as_str());
    assert_eq!(on("base_link"), None);
    assert_eq!(on("chest"), Some("torso_yaw"));
    assert_eq!(on("camera_optical"), Some("torso_yaw"));
    assert_eq!(on("left_tool"), Some("left_wrist_pitch"));
    let leaves: Vec<&str> = robot.links.iter().filter(|l| l.leaf).map(|l| l.name.as_str()).collect();
    assert_eq!(leaves, ["camera_optical", "left_tool", "left_finger", "left_finger_mirror", "right_tool"]);
    let base = &robot.links[0];
    assert_eq!(base.meshes, ["package://dual_arm/meshes/base.dae", "package://dual_arm/meshes/base_collision.stl"]);
    let id = |j: &str| m.tree_joint_id(j).unwrap();
    let mimic =
        Mimic { joint: id("left_finger_mirror_joint"), leader: id("left_finger_joint"), multiplier: 1.0, offset: 0.0 };
    assert_eq!(robot.mimics, [mimic]);
    assert_eq!(id("left_finger_mirror_joint"), JointId::new(m.nq()), "the follower comes after the variables");
    // Coupled: the mirror finger moves with its leader, 3 cm each.
    let mut q = vec![0.0; m.nq()];
    q[id("left_finger_joint").index()] = 0.03;
    let moved = |model: &Model, q: &[f64], link: &str| {
        (pose_of(model, q, link).translation - pose_of(model, &vec![0.0; model.nq()], link).translation).norm()
    };
    assert_relative_eq!(moved(m, &q, "left_finger"), 0.03, epsilon = 1e-15);
    assert_relative_eq!(moved(m, &q, "left_finger_mirror"), 0.03, epsilon = 1e-15);
    // Independent: the mirror finger moves alone.
    let options = UrdfOptions { mimic: MimicMode::Independent, ..UrdfOptions::default() };
    let independent = trident::load_urdf(fixture("dual_arm.urdf"), &options).unwrap();
    let (mi, id) = (&independent.model, |j: &str| independent.model.joint_id(j).unwrap());
    let mimic =
        Mimic { joint: id("left_finger_mirror_joint"), leader: id("left_finger_joint"), multiplier: 1.0, offset: 0.0 };
    assert_eq!(independent.mimics, [mimic]);
    let mut q = vec![0.0; mi.nq()];
    q[id("left_finger_joint").index()] = 0.03;
    assert_relative_eq!(moved(mi, &q, "left_finger"), 0.03, epsilon = 1e-15);
    assert_eq!(moved(mi, &q, "left_finger_mirror"), 0.0);
}

#[test]
fn the_dual_arm_frames_follow_the_urdf_composition_of_transforms() {
    let robot = dual_arm();
    let m = &robot.model;
    let urdf = urdf_rs::read_file(fixture("dual_arm.urdf")).unwrap();
    let mut rng = Lcg(42);
    for _ in 0..10 {
        let q = configuration(m, &mut rng);
        let expected = urdf_fk(&urdf, &by_name(m, &q));
        let data = poses(m, &q);
        for (f, frame) in m.frame_ids().zip(m.frames()) {
            assert_relative_eq!(data.frame_pose(f).to_matrix(), expected[&frame.name], epsilon = 1e-12);
        }
    }
}

/// The spatial twist ġ g⁻¹ of each tool along each joint, by central
/// differences of the independent forward kinematics.
#[test]
fn the_dual_arm_jacobians_are_derivatives_of_the_urdf_poses() {
    let robot = dual_arm();
    let m = &robot.model;
    let urdf = urdf_rs::read_file(fixture("dual_arm.urdf")).unwrap();
    let q = configuration(m, &mut Lcg(3));
    let data = poses(m, &q);
    let eps = 1e-6;
    for tool in ["left_tool", "right_tool", "left_finger_mirror", "camera_optical"] {
        let f = m.frame_id(tool).unwrap();
        let jac = jacobian(m, &data, f);
        let g = urdf_fk(&urdf, &by_name(m, &q))[tool];
        for k in 0..m.nq() {
            let at = |t: f64| {
                let mut q = q.clone();
                q[k] += t;
                urdf_fk(&urdf, &by_name(m, &q))[tool]
            };
            let dg = (at(eps) - at(-eps)) / (2.0 * eps);
            let (r, p) = (g.fixed_view::<3, 3>(0, 0), g.fixed_view::<3, 1>(0, 3));
            let w_hat = dg.fixed_view::<3, 3>(0, 0) * r.transpose();
            let w = Vector3::new(w_hat[(2, 1)], w_hat[(0, 2)], w_hat[(1, 0)]);
            let v = dg.fixed_view::<3, 1>(0, 3) - w.cross(&p);
            let fd = Twist::new(v.x, v.y, v.z, w.x, w.y, w.z);
            assert_relative_eq!(jac.column(k).into_owned(), fd, epsilon = 1e-8);
        }
    }
}

/// Each link's kinetic energy from the URDF as written (mass, centre and
/// tensor in its inertial frame; velocities by central differences of the
/// independent forward kinematics), summed over the links, equals ½ q̇ᵀ M q̇;
/// gravity torques are the gradient of Σ −m gᵀ c. Link by link, nothing
/// merged, no trident code on the right-hand side.
#[test]
fn the_dual_arm_dynamics_follow_the_urdf_links_one_by_one() {
    let options = UrdfOptions { gravity: EARTH, ..UrdfOptions::default() };
    let m = trident::load_urdf(fixture("dual_arm.urdf"), &options).unwrap().model;
    let urdf = urdf_rs::read_file(fixture("dual_arm.urdf")).unwrap();
    let eps = 1e-6;
    // Per link: its inertial frame's pose at q.
    let inertial = |q: &[f64]| -> Vec<Matrix4<f64>> {
        let links = urdf_fk(&urdf, &by_name(&m, q));
        urdf.links.iter().map(|l| links[&l.name] * origin_matrix(&l.inertial.origin)).collect()
    };
    let kinetic = |q: &[f64], qd: &[f64]| -> f64 {
        let (before, at, after) = (inertial(&along(q, qd, -eps)), inertial(q), inertial(&along(q, qd, eps)));
        let mut energy = 0.0;
        for (k, link) in urdf.links.iter().enumerate() {
            let rate = (after[k] - before[k]) / (2.0 * eps);
            let r = at[k].fixed_view::<3, 3>(0, 0);
            let w_hat = r.transpose() * rate.fixed_view::<3, 3>(0, 0); // body angular velocity
            let w = Vector3::new(w_hat[(2, 1)], w_hat[(0, 2)], w_hat[(1, 0)]);
            let v = rate.fixed_view::<3, 1>(0, 3).into_owned();
            let t = &link.inertial.inertia;
            let tensor = Matrix3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
            energy += 0.5 * link.inertial.mass.value * v.norm_squared() + 0.5 * w.dot(&(tensor * w));
        }
        energy
    };
    let potential = |q: &[f64]| -> f64 {
        let at = inertial(q);
        urdf.links.iter().zip(&at).map(|(l, g)| -l.inertial.mass.value * EARTH.dot(&g.fixed_view::<3, 1>(0, 3))).sum()
    };
    let mut rng = Lcg(5);
    for _ in 0..5 {
        let q = configuration(&m, &mut rng);
        let mass = mass_matrix(&m, &q);
        for _ in 0..4 {
            let qd = DVector::from_iterator(m.nq(), (0..m.nq()).map(|_| rng.next()));
            let expected = kinetic(&q, qd.as_slice());
            assert_relative_eq!(0.5 * qd.dot(&(&mass * &qd)), expected, epsilon = 1e-8 * (1.0 + expected));
        }
        let g = gravity_torques(&m, &q);
        for k in 0..m.nq() {
            let mut e = vec![0.0; m.nq()];
            e[k] = 1.0;
            let fd = (potential(&along(&q, &e, eps)) - potential(&along(&q, &e, -eps))) / (2.0 * eps);
            assert_relative_eq!(g[k], fd, epsilon = 1e-7 * (1.0 + g.amax()));
        }
    }
}

/// q + t·d, entry by entry.
fn along(q: &[f64], d: &[f64], t: f64) -> Vec<f64> {
    q.iter().zip(d).map(|(q, d)| q + t * d).collect()
}

#[test]
fn a_requested_joint_order_permutes_q_and_nothing_else() {
    let order: Vec<String> = [&DUAL_ARM_ORDER[..1], &DUAL_ARM_ORDER[9..], &DUAL_ARM_ORDER[1..9]]
        .concat()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let options = UrdfOptions { joint_order: Some(order.clone()), ..UrdfOptions::default() };
    let reordered = trident::load_urdf(fixture("dual_arm.urdf"), &options).unwrap();
    let (a, b) = (&dual_arm().model, &reordered.model);
    let variables: Vec<String> = order.iter().filter(|&j| j != "left_finger_mirror_joint").cloned().collect();
    assert_eq!(b.joints().iter().map(|j| j.name.clone()).collect::<Vec<_>>(), variables);
    let id = |j: &str| b.tree_joint_id(j).unwrap();
    assert_eq!(reordered.mimics[0].joint, id("left_finger_mirror_joint"));
    assert_eq!(reordered.mimics[0].leader, id("left_finger_joint"));
    let mut rng = Lcg(11);
    for _ in 0..5 {
        let q = configuration(a, &mut rng);
        let q_b: Vec<f64> = b.joints().iter().map(|j| q[a.joint_id(&j.name).unwrap().index()]).collect();
        let (da, db) = (poses(a, &q), poses(b, &q_b));
        for (f, frame) in a.frame_ids().zip(a.frames()) {
            let g = b.frame_id(&frame.name).unwrap();
            assert_relative_eq!(da.frame_pose(f).to_matrix(), db.frame_pose(g).to_matrix(), epsilon = 1e-14);
        }
        let (ma, mb) = (mass_matrix(a, &q), mass_matrix(b, &q_b));
        for (i, ji) in b.joints().iter().enumerate() {
            for (k, jk) in b.joints().iter().enumerate() {
                let (ia, ka) = (a.joint_id(&ji.name).unwrap(), a.joint_id(&jk.name).unwrap());
                assert_relative_eq!(mb[(i, k)], ma[(ia.index(), ka.index())], epsilon = 1e-14);
            }
        }
    }
}

// ---------------------------------------------------------------- problem files naming a URDF

fn problem(src: &str) -> Result<Problem, trident::ProblemError> {
    parse_problem(src, &fixture("problem.toml"))
}

#[test]
fn a_problem_file_names_a_urdf_with_its_frames_order_and_gravity() {
    let src = r#"
[robot]
urdf = "dual_arm.urdf"
gravity = [0.0, 0.0, -9.81]
frames = ["left_tool", "right_tool", "chest"]
joint_order = ["torso_yaw", "right_shoulder_pitch", "right_shoulder_roll", "right_shoulder_yaw", "right_elbow",
  "right_wrist_roll", "right_wrist_pitch", "left_shoulder_pitch", "left_shoulder_roll", "left_shoulder_yaw",
  "left_elbow", "left_wrist_roll", "left_wrist_pitch", "left_finger_joint", "left_finger_mirror_joint"]

[start]
seed = [0.1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
"#;
    let p = problem(src).unwrap();
    let m = &p.model;
    assert_eq!(m.name(), "dual_arm");
    assert_eq!(m.gravity(), EARTH);
    assert_eq!(m.frame_names(), ["left_tool", "right_tool", "chest"]);
    assert_eq!(p.tips, [0, 1, 2].map(FrameId::new));
    assert_eq!(m.joint(JointId::new(1)).name, "right_shoulder_pitch");
    // Its one collision primitive, the torso's cylinder; the base's mesh is skipped.
    let names: Vec<&str> = p.world.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["torso_link"]);
    assert_eq!(p.notes.len(), 1);
    // The same robot as the bare URDF under the same gravity.
    let bare = trident::load_urdf(
        fixture("dual_arm.urdf"),
        &UrdfOptions {
            joint_order: Some(m.tree_joints().iter().map(|j| j.name.clone()).collect()),
            gravity: EARTH,
            ..UrdfOptions::default()
        },
    )
    .unwrap()
    .model;
    assert_same_robot(m, &bare, 3, 1e-14);
}

#[test]
fn a_problem_file_with_a_scenario_runs_on_a_urdf_robot() {
    let out = std::env::temp_dir().join(format!("trident-urdf-run-{}", std::process::id()));
    let problem = fixture("dual_arm.toml").display().to_string();
    let run = trident(&["run", &problem, "--out", &out.display().to_string()]);
    assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let metrics = &summary["metrics"];
    assert_eq!(metrics["steps"]["failed"], 0, "{metrics}");
    for tool in ["left_tool", "right_tool"] {
        let e = metrics["frames"][tool]["max_position_error"].as_f64().unwrap();
        assert!(e < 1e-3, "{tool} tracked within 1 mm: {e}");
    }
    std::fs::remove_dir_all(&out).unwrap();
}

#[track_caller]
fn assert_problem_refused(src: &str, line: usize, field: &str, words: &[&str]) {
    common::assert_refused(problem(src), line, field, words);
}

#[test]
fn problem_file_errors_about_a_urdf_are_located_in_the_problem_file() {
    assert_problem_refused("[robot]\nurdf = \"missing.urdf\"\n", 2, "robot.urdf", &["missing.urdf: cannot read"]);
    assert_problem_refused(
        "[robot]\nurdf = \"dual_arm.urdf\"\nframes = [\"left_tool\", \"left_toll\"]\n",
        3,
        "robot.frames",
        &["unknown link `left_toll`", "links are base_link, torso_link"],
    );
    assert_problem_refused(
        "[robot]\nurdf = \"dual_arm.urdf\"\njoint_order = [\"left_elbow\"]\n",
        3,
        "robot.joint_order",
        &["misses `torso_yaw`", "list every moving joint once"],
    );
    assert_problem_refused(
        "[robot]\nname = \"x\"\nurdf = \"dual_arm.urdf\"\n",
        2,
        "robot.name",
        &["takes its name, joints and frames from the URDF", "remove `name`"],
    );
    assert_problem_refused(
        "[robot]\nname = \"x\"\nframes = [\"a\"]\n[[robot.branch]]\nname = \"b\"\njoint = []\n",
        3,
        "robot.frames",
        &["applies to a URDF robot"],
    );
    assert_problem_refused("[robot]\ngravity = [0.0, 0.0, 0.0]\n", 1, "robot", &["missing field `name` (or `urdf`)"]);
    // An error inside the URDF is placed there too.
    let dir = std::env::temp_dir().join(format!("trident-urdf-nested-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("bad.urdf"), FLOATING).unwrap();
    let err = parse_problem("[robot]\nurdf = \"bad.urdf\"\n", &dir.join("p.toml")).unwrap_err().to_string();
    let expected = format!(
        "p.toml:2:1: robot.urdf: {}:5: joint `j3`: floating joints are not supported",
        dir.join("bad.urdf").display()
    );
    assert!(err.contains(&expected), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------- errors

const FLOATING: &str = r#"<robot name="r">
  <link name="base"/>
  <link name="a"/>
  <link name="b"/>
  <joint name="j3" type="floating">
    <parent link="base"/>
    <child link="a"/>
  </joint>
  <joint name="j4" type="revolute">
    <parent link="a"/>
    <child link="b"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>"#;

/// A robot `base` → `a` (joint `j1`) with `extra` added inside `<robot>`.
fn one_joint(extra: &str) -> String {
    format!(
        r#"<robot name="r">
  <link name="base"/>
  <link name="a"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="a"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
{extra}
</robot>"#
    )
}

#[test]
fn floating_and_planar_joints_are_refused() {
    assert_eq!(refused(FLOATING), "robot.urdf:5: joint `j3`: floating joints are not supported (a floating root link is `floating_base` in the problem file (UrdfOptions::floating_base), with the joint and the link above it left out)");
    let planar = FLOATING.replace("floating", "planar");
    assert!(refused(&planar).starts_with("robot.urdf:5: joint `j3`: planar joints are not supported"));
}

#[test]
fn a_link_with_two_parents_is_refused() {
    let src = one_joint(
        r#"  <joint name="j2" type="fixed">
    <parent link="base"/>
    <child link="a"/>
  </joint>"#,
    );
    assert_eq!(
        refused(&src),
        "robot.urdf:10: joint `j2`: link `a` has two parents, `j1` and this one; a robot is a tree"
    );
}

#[test]
fn a_missing_parent_or_child_link_is_refused() {
    let src = one_joint(
        r#"  <joint name="j2" type="fixed">
    <parent link="nowhere"/>
    <child link="a2"/>
  </joint>"#,
    );
    assert_eq!(refused(&src), "robot.urdf:10: joint `j2`: unknown parent link `nowhere`; links are base, a");
    let src = one_joint(
        r#"  <joint name="j2" type="fixed">
    <parent link="a"/>
    <child link="tool"/>
  </joint>"#,
    );
    assert_eq!(refused(&src), "robot.urdf:10: joint `j2`: unknown child link `tool`; links are base, a");
}

#[test]
fn a_zero_or_non_finite_axis_is_refused() {
    let zero = one_joint("").replace("0 0 1", "0 0 0");
    assert_eq!(refused(&zero), "robot.urdf:4: joint `j1`: zero axis");
    for bad in ["nan 0 1", "0 inf 0"] {
        let src = one_joint("").replace("0 0 1", bad);
        assert_eq!(refused(&src), "robot.urdf:4: joint `j1`: the axis has a non-finite value");
    }
    let origin = one_joint("").replace("<axis", "<origin xyz=\"0 nan 0\"/>\n    <axis");
    assert_eq!(refused(&origin), "robot.urdf:4: joint `j1`: the origin has a non-finite value");
}

#[test]
fn malformed_xml_is_refused_with_its_line_and_column() {
    let src = one_joint("").replace("<child link=\"a\"/>", "<child link=\"a\">");
    assert_eq!(
        refused(&src),
        "robot.urdf:9:10: malformed URDF: </joint> where </child> was expected (<child> is not closed)"
    );
    let unquoted = one_joint("").replace("<link name=\"a\"/>", "<link name=a/>");
    assert_eq!(refused(&unquoted), "robot.urdf:3:14: malformed URDF: Attribute value not enclosed in ' or \"");
    assert_eq!(
        refused("not xml at all"),
        "robot.urdf:1:1: malformed URDF: Unexpected characters outside the root element: n"
    );
    // Well-formed XML that is not URDF: urdf-rs names what is missing, at the element it is missing from.
    let no_velocity = one_joint("").replace(" velocity=\"1\"", "");
    assert_eq!(refused(&no_velocity), "robot.urdf:8: malformed URDF: missing field `velocity`");
}

#[test]
fn a_forest_a_cycle_or_a_repeated_name_is_refused() {
    let two_roots = one_joint("  <link name=\"loose\"/>");
    assert_eq!(
        refused(&two_roots),
        "robot.urdf:10: link `loose` has no parent joint, and neither has `base`; a robot has one root link"
    );
    let cycle = one_joint(
        r#"  <link name="c"/>
  <link name="d"/>
  <joint name="cd" type="fixed"><parent link="c"/><child link="d"/></joint>
  <joint name="dc" type="fixed"><parent link="d"/><child link="c"/></joint>"#,
    );
    assert_eq!(
        refused(&cycle),
        "robot.urdf:10: link `c` is not connected to the root link `base`; its joints form a cycle"
    );
    let twice = one_joint("  <link name=\"a\"/>");
    assert_eq!(refused(&twice), "robot.urdf:3: link `a`: the name is used twice");
}

#[test]
fn a_missing_velocity_limit_is_refused() {
    let src = r#"<robot name="r">
  <link name="base"/>
  <link name="wheel"/>
  <joint name="spin" type="continuous">
    <parent link="base"/>
    <child link="wheel"/>
  </joint>
</robot>"#;
    let message = refused(src);
    assert!(message.starts_with("robot.urdf:4: joint `spin`: needs a velocity limit"), "{message}");
}

#[test]
fn limits_and_inertias_the_model_refuses_name_the_element() {
    let src = one_joint("").replace("lower=\"-1\" upper=\"1\"", "lower=\"2\" upper=\"1\"");
    assert_eq!(refused(&src), "robot.urdf:4: joint `j1`: lower limit 2 exceeds upper limit 1");
    let src = one_joint("").replace(
        "<link name=\"a\"/>",
        "<link name=\"a\"><inertial><mass value=\"-1\"/><inertia ixx=\"1\" iyy=\"1\" izz=\"1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>",
    );
    assert_eq!(refused(&src), "robot.urdf:3: link `a`: the mass must be finite and non-negative, got -1");
    let src = one_joint("").replace(
        "<link name=\"a\"/>",
        "<link name=\"a\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" iyy=\"1\" izz=\"5\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>",
    );
    assert!(refused(&src).starts_with("robot.urdf:4: joint `j1`: principal moments"));
    let src = "<robot name=\"r\"><link name=\"base\"/></robot>";
    assert_eq!(refused(src), "robot.urdf:1: the robot has no revolute, continuous or prismatic joint");
}

#[test]
fn a_mimic_of_an_unknown_joint_is_refused() {
    let src = one_joint("").replace("<axis", "<mimic joint=\"j9\"/>\n    <axis");
    assert_eq!(
        refused(&src),
        "robot.urdf:4: joint `j1`: mimics `j9`, which is not a revolute, continuous or prismatic joint"
    );
}

#[test]
fn a_joint_order_that_does_not_fit_is_refused() {
    let src = std::fs::read_to_string(fixture("dual_arm.urdf")).unwrap();
    let order = |names: &[&str]| UrdfOptions {
        joint_order: Some(names.iter().map(|s| s.to_string()).collect()),
        ..UrdfOptions::default()
    };
    let mut all = DUAL_ARM_ORDER.to_vec();
    let message = refused_with(&src, &order(&[&all[..], &["left_knee"]].concat()));
    assert!(
        message.starts_with("robot.urdf: joint_order: unknown joint `left_knee`; the moving joints are torso_yaw, "),
        "{message}"
    );
    let message = refused_with(&src, &order(&[&all[..], &["chest_joint"]].concat()));
    assert!(message.starts_with("robot.urdf: joint_order: `chest_joint` is a fixed joint"), "{message}");
    let message = refused_with(&src, &order(&[&all[..], &["left_elbow"]].concat()));
    assert_eq!(message, "robot.urdf: joint_order: `left_elbow` is listed twice");
    let message = refused_with(&src, &order(&all[2..]));
    assert_eq!(
        message,
        "robot.urdf: joint_order: misses `torso_yaw`, `left_shoulder_pitch`; list every moving joint once"
    );
    all.swap(3, 4);
    let message = refused_with(&src, &order(&all));
    assert_eq!(
        message,
        "robot.urdf: joint_order: `left_elbow` comes before `left_shoulder_yaw`, which carries it; \
         trident needs every parent before its children"
    );
    let frames = UrdfOptions { frames: Some(vec!["left_tool".into(), "left_tool".into()]), ..UrdfOptions::default() };
    assert_eq!(refused_with(&src, &frames), "robot.urdf: frames: `left_tool` is listed twice");
}

#[test]
fn elements_trident_does_not_model_are_ignored() {
    let extra = r#"  <gazebo reference="a"><sensor type="ray" name="lidar"><update_rate>10</update_rate></sensor></gazebo>
  <transmission name="t"><type>SimpleTransmission</type><joint name="j1"><hardwareInterface>x</hardwareInterface></joint></transmission>
  <sensor name="imu" type="imu"><parent link="a"/></sensor>
  <some_vendor_extension answer="42"><nested/></some_vendor_extension>"#;
    let plain = import(&one_joint(""));
    let rich = import(&one_joint(extra));
    assert_eq!(rich.model.joints(), plain.model.joints());
    assert_eq!(rich.model.frames(), plain.model.frames());
}

// ---------------------------------------------------------------- the command line

#[track_caller]
fn cli_json(args: &[&str]) -> Value {
    let out = trident(&[args, &["--json"]].concat());
    assert_eq!(out.code, 0, "trident {args:?}\nstdout: {}\nstderr: {}", out.stdout, out.stderr);
    serde_json::from_str(&out.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {}", out.stdout))
}

#[track_caller]
fn cli_refused(args: &[&str]) -> String {
    let out = trident(args);
    assert_eq!(out.code, 2, "trident {args:?}\nstdout: {}\nstderr: {}", out.stdout, out.stderr);
    assert_eq!(out.stdout, "");
    let lines: Vec<&str> = out.stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line: {}", out.stderr);
    lines[0].strip_prefix("trident: error: ").expect("prefixed").to_string()
}

fn numbers(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.17}")).collect::<Vec<_>>().join(",")
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = v
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect())
        .collect();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

/// A configuration of the dual arm with both arms raised and bent, away from
/// singularities and limits; the mirror finger, which mimics the left
/// finger, at 0.01 with it.
const DUAL_Q: [f64; 14] = [0.3, 0.4, 0.5, 0.2, -1.2, 0.3, 0.4, 0.01, -0.4, -0.5, -0.2, -1.1, -0.3, 0.5];

#[test]
fn cli_joints_of_the_dual_arm() {
    let json = cli_json(&["joints", &dual_arm_path()]);
    let joints = json["joints"].as_array().unwrap();
    let names: Vec<&str> = joints.iter().map(|j| j["name"].as_str().unwrap()).collect();
    let variables: Vec<&str> = DUAL_ARM_ORDER.into_iter().filter(|&j| j != "left_finger_mirror_joint").collect();
    assert_eq!(names, variables);
    let mirror = serde_json::json!([{"name": "left_finger_mirror_joint", "variable": "left_finger_joint",
                                     "multiplier": 1.0, "offset": 0.0}]);
    assert_eq!(json["followers"], mirror);
    // A continuous joint has no position limits: null in JSON.
    assert_eq!(
        joints[0],
        serde_json::json!({"name": "torso_yaw", "kind": "revolute", "lower": null, "upper": null, "velocity": 0.8})
    );
    assert_eq!(
        joints[7],
        serde_json::json!({"name": "left_finger_joint", "kind": "prismatic", "lower": 0.0, "upper": 0.04, "velocity": 0.1})
    );
    assert_eq!(json["frames"].as_array().unwrap().len(), 21);
    let text = trident(&["joints", &dual_arm_path()]);
    assert_eq!(text.code, 0);
    assert!(text.stdout.starts_with("dual_arm — 14 joints and 1 mimic follower\ntorso_link:\n  q[ 0] torso_yaw"));
    let follower =
        "mimic followers (no coordinate of their own):\n  left_finger_mirror_joint = 1 × left_finger_joint + 0\n";
    assert!(text.stdout.contains(follower), "{}", text.stdout);
    // The order can be chosen.
    let order = [&DUAL_ARM_ORDER[..1], &DUAL_ARM_ORDER[9..], &DUAL_ARM_ORDER[1..9]].concat().join(",");
    let json = cli_json(&["joints", &dual_arm_path(), "--joint-order", &order]);
    assert_eq!(json["joints"][1]["name"], "right_shoulder_pitch");
    let message = cli_refused(&["joints", &dual_arm_path(), "--joint-order", "torso_yaw"]);
    assert!(message.contains("dual_arm.urdf: joint_order: misses `left_shoulder_pitch`"), "{message}");
    let message = cli_refused(&["joints", SEED_TOML, "--joint-order", "j0"]);
    assert_eq!(message, "--joint-order applies to a .urdf file; a problem file gives `joint_order` in [robot]");
}

#[test]
fn cli_fk_of_the_dual_arm_prints_the_named_links_or_the_leaves() {
    let q = numbers(&DUAL_Q);
    let json = cli_json(&["fk", &dual_arm_path(), "--q", &q, "--frame", "left_tool", "--frame", "chest"]);
    let frames = json["frames"].as_object().unwrap();
    assert_eq!(frames.keys().collect::<Vec<_>>(), ["left_tool", "chest"]);
    let robot = dual_arm();
    let expected = urdf_fk(&urdf_rs::read_file(fixture("dual_arm.urdf")).unwrap(), &by_name(&robot.model, &DUAL_Q));
    for (name, frame) in frames {
        assert_relative_eq!(
            matrix(&frame["pose"]),
            DMatrix::from_column_slice(4, 4, expected[name].as_slice()),
            epsilon = 1e-12
        );
        assert_eq!(matrix(&frame["jacobian"]).shape(), (6, 14));
    }
    let json = cli_json(&["fk", &dual_arm_path(), "--q", &q]);
    let names: Vec<&String> = json["frames"].as_object().unwrap().keys().collect();
    assert_eq!(names, ["camera_optical", "left_tool", "left_finger", "left_finger_mirror", "right_tool"]);
    let message = cli_refused(&["fk", &dual_arm_path(), "--q", &q, "--frame", "left_toll"]);
    assert!(message.starts_with("unknown frame `left_toll`; frames are base_link, torso_link"), "{message}");
}

#[test]
fn cli_ik_and_a_qp_step_on_the_dual_arm() {
    let path = dual_arm_path();
    let fk = cli_json(&["fk", &path, "--q", &numbers(&DUAL_Q), "--frame", "left_tool", "--frame", "right_tool"]);
    let target = |tool: &str| {
        let pose = matrix(&fk["frames"][tool]["pose"]);
        format!("{tool}={}", numbers(pose.transpose().as_slice()))
    };
    let (left, right) = (target("left_tool"), target("right_tool"));
    // From the zero configuration (arms hanging), to the raised pair of hand poses.
    let ik = cli_json(&["ik", &path, "--target", &left, "--target", &right]);
    assert_eq!(ik["status"], "converged", "{ik}");
    let q: Vec<f64> = ik["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let reached = cli_json(&["fk", &path, "--q", &numbers(&q), "--frame", "left_tool", "--frame", "right_tool"]);
    assert_close(&reached["frames"]["left_tool"]["pose"], &fk["frames"]["left_tool"]["pose"], 1e-8);
    assert_close(&reached["frames"]["right_tool"]["pose"], &fk["frames"]["right_tool"]["pose"], 1e-8);

    // A QP step: both tools move; joint velocities J q̇ meet both twists.
    let (vl, vr) = ([0.02, 0.0, -0.01, 0.0, 0.05, 0.0], [0.0, -0.02, 0.01, 0.05, 0.0, 0.0]);
    let step = cli_json(&[
        "step",
        &path,
        "--q",
        &numbers(&DUAL_Q),
        "--twist",
        &format!("left_tool={}", numbers(&vl)),
        "--twist",
        &format!("right_tool={}", numbers(&vr)),
        "--resolver",
        "qp",
    ]);
    assert_eq!(step["status"], "solved", "{step}");
    let qd = DVector::from_iterator(14, step["qd"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()));
    for (tool, twist) in [("left_tool", vl), ("right_tool", vr)] {
        let jac = matrix(&fk["frames"][tool]["jacobian"]);
        assert_relative_eq!(jac * &qd, DVector::from_column_slice(&twist), epsilon = 1e-7);
    }
}

#[test]
fn cli_dyn_of_the_dual_arm_is_the_kinetic_energy_of_its_links() {
    let json = cli_json(&["dyn", &dual_arm_path(), "--q", &numbers(&DUAL_Q), "--qd", &numbers(&[0.1; 14])]);
    let m = dual_arm().model;
    let expected = urdf_mass_matrix(&urdf_rs::read_file(fixture("dual_arm.urdf")).unwrap(), &m, &DUAL_Q);
    assert_relative_eq!(matrix(&json["mass_matrix"]), expected, epsilon = 1e-8);
    assert_relative_eq!(matrix(&json["mass_matrix"]), mass_matrix(&m, &DUAL_Q), epsilon = 1e-12);
    // No gravity unless a problem file gives it.
    assert!(json["gravity"].as_array().unwrap().iter().all(|g| g.as_f64() == Some(0.0)));
}

#[test]
fn cli_refuses_a_bad_urdf_in_one_line() {
    let dir = std::env::temp_dir().join(format!("trident-urdf-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("robot.urdf");
    std::fs::write(&file, FLOATING).unwrap();
    let path = file.display().to_string();
    for args in [vec!["joints", &path], vec!["fk", &path, "--q", "0"], vec!["dyn", &path, "--q", "0"]] {
        let message = cli_refused(&args);
        assert_eq!(message, format!("{path}:5: joint `j3`: floating joints are not supported (a floating root link is `floating_base` in the problem file (UrdfOptions::floating_base), with the joint and the link above it left out)"));
    }
    std::fs::write(&file, "<robot name=\"r\">\n<link name=a>\n</robot>\n").unwrap();
    let message = cli_refused(&["joints", &path]);
    assert_eq!(message, format!("{path}:2:12: malformed URDF: Attribute value not enclosed in ' or \""));
    let message = cli_refused(&["joints", &dir.join("absent.urdf").display().to_string()]);
    assert!(message.contains("absent.urdf: cannot read"), "{message}");
    std::fs::remove_dir_all(&dir).unwrap();
}

// ---------------------------------------------------------------- mimic joints: the gripper

const GRIPPER_VARIABLES: [&str; 5] = ["lift", "wrist", "left_finger_joint", "index_joint", "thumb_tip_joint"];

fn gripper(mimic: MimicMode) -> UrdfRobot {
    let options = UrdfOptions { gravity: EARTH, mimic, ..UrdfOptions::default() };
    trident::load_urdf(fixture("gripper.urdf"), &options).expect("the gripper imports")
}

/// θ = S q + offset for the coupled gripper, in the independent model's
/// joint order; S as a matrix.
fn expanded(coupled: &Model, independent: &Model, q: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let mut theta = vec![0.0; independent.nq()];
    let mut s = DMatrix::zeros(independent.nq(), coupled.nq());
    for (i, joint) in independent.joints().iter().enumerate() {
        let c = coupled.coordinate(coupled.tree_joint_id(&joint.name).unwrap());
        theta[i] = c.multiplier * q[c.variable.index()] + c.offset;
        s[(i, c.variable.index())] = c.multiplier;
    }
    (theta, s)
}

#[test]
fn the_gripper_followers_have_no_coordinate_of_their_own() {
    let robot = gripper(MimicMode::Coupled);
    let m = &robot.model;
    assert_eq!(m.joints().iter().map(|j| j.name.as_str()).collect::<Vec<_>>(), GRIPPER_VARIABLES);
    assert_eq!(
        m.followers().iter().map(|j| j.name.as_str()).collect::<Vec<_>>(),
        ["right_finger_joint", "thumb_joint"]
    );
    let coordinate = |j: &str| *m.coordinate(m.tree_joint_id(j).unwrap());
    let own = |v: usize| trident::Coordinate { variable: JointId::new(v), multiplier: 1.0, offset: 0.0 };
    let coupled =
        |v: usize, multiplier: f64, offset: f64| trident::Coordinate { variable: JointId::new(v), multiplier, offset };
    assert_eq!(coordinate("right_finger_joint"), coupled(2, -1.0, 0.0));
    assert_eq!(coordinate("thumb_joint"), coupled(3, -1.5, 0.2));
    assert_eq!(coordinate("thumb_tip_joint"), own(4));
    // A variable below a follower: the thumb tip hangs from the thumb.
    let tip = m.joint(m.joint_id("thumb_tip_joint").unwrap());
    assert_eq!(tip.parent.map(|p| m.joint(p).name.as_str()), Some("thumb_joint"));
    // The thumb tip moves with the index (through the thumb) and with itself.
    assert_eq!(m.supports(m.frame_id("thumb_tip").unwrap()), [0, 1, 3, 4].map(JointId::new));
    assert_eq!(robot.mimics.len(), 2);
    let independent = gripper(MimicMode::Independent);
    assert_eq!(independent.model.nq(), 7);
    assert!(independent.model.followers().is_empty());
}

/// A follower's limits bound its leader: thumb = −1.5 index + 0.2 within
/// [−1, 0.9] puts the index within [−0.4667, 0.8], which cuts its own
/// [−0.5, 1]; its speed limit 1.5 gives the index 1.5 / 1.5 = 1 < 2. The
/// right finger (−1 × left, within [−0.03, 0], 0.08 m/s) bounds the left
/// one to its own range and 0.08 m/s < 0.1.
#[test]
fn a_followers_limits_bound_its_leader_intersected_with_the_leaders_own() {
    let robot = gripper(MimicMode::Coupled);
    let m = &robot.model;
    let limits = |j: &str| m.joint(m.tree_joint_id(j).unwrap()).limits;
    let index = limits("index_joint");
    assert_relative_eq!(index.lower, (0.9 - 0.2) / -1.5, epsilon = 1e-15);
    assert_relative_eq!(index.upper, (-1.0 - 0.2) / -1.5, epsilon = 1e-15);
    assert_eq!(index.velocity, 1.0);
    let left = limits("left_finger_joint");
    assert_eq!((left.lower, left.upper, left.velocity), (0.0, 0.03, 0.08));
    // The followers keep their own, as written.
    assert_eq!(limits("thumb_joint"), Limits { lower: -1.0, upper: 0.9, velocity: 1.5, acceleration: None });
    // Independent: each joint its own limits.
    let independent = gripper(MimicMode::Independent).model;
    let own = independent.joint(independent.joint_id("index_joint").unwrap()).limits;
    assert_eq!((own.lower, own.upper, own.velocity), (-0.5, 1.0, 2.0));
}

#[test]
fn the_gripper_frames_follow_the_urdf_with_each_follower_moved_by_its_mimic() {
    let m = gripper(MimicMode::Coupled).model;
    let independent = gripper(MimicMode::Independent).model;
    let urdf = urdf_rs::read_file(fixture("gripper.urdf")).unwrap();
    let mut rng = Lcg(17);
    for _ in 0..10 {
        let q = configuration(&m, &mut rng);
        // urdf_fk moves the followers itself, from the URDF's <mimic>.
        let expected = urdf_fk(&urdf, &by_name(&m, &q));
        let (theta, _) = expanded(&m, &independent, &q);
        for frame in m.frames() {
            let got = pose_of(&m, &q, &frame.name);
            assert_relative_eq!(got.to_matrix(), expected[&frame.name], epsilon = 1e-14);
            assert_relative_eq!(
                got.to_matrix(),
                pose_of(&independent, &theta, &frame.name).to_matrix(),
                epsilon = 1e-15
            );
        }
    }
}

/// Column k of each frame's spatial Jacobian is the derivative on the group,
/// log(g(q + ε e_k) g(q − ε e_k)⁻¹) / 2ε, and equals the independent
/// model's Jacobian times S: a follower's twist in its leader's column.
#[test]
fn the_gripper_jacobians_are_derivatives_on_the_group_and_fold_the_followers_in() {
    let m = gripper(MimicMode::Coupled).model;
    let independent = gripper(MimicMode::Independent).model;
    let eps = 1e-6;
    let mut rng = Lcg(23);
    for _ in 0..5 {
        let q = configuration(&m, &mut rng);
        let data = poses(&m, &q);
        let (theta, s) = expanded(&m, &independent, &q);
        let data_ind = poses(&independent, &theta);
        // The stacked sparse Jacobian of every frame, block by block.
        let all: Vec<FrameId> = m.frame_ids().collect();
        let mut stacked = trident::StackedJacobian::new(&m, &all);
        stacked.update(&data);
        let dense = stacked.matrix().to_dense();
        for f in m.frame_ids() {
            let jac = jacobian(&m, &data, f);
            let folded = jacobian(&independent, &data_ind, f) * &s;
            assert_relative_eq!(jac, folded, epsilon = 1e-15);
            for (r, k) in (0..6).flat_map(|r| (0..m.nq()).map(move |k| (r, k))) {
                assert_eq!(dense[(6 * f.index() + r, k)], jac[(r, k)], "frame {f:?} row {r} column {k}");
            }
            for k in 0..m.nq() {
                let at = |t: f64| {
                    let mut q = q.clone();
                    q[k] += t;
                    *poses(&m, &q).frame_pose(f)
                };
                let fd = (at(eps) * at(-eps).inverse()).log() / (2.0 * eps);
                assert_relative_eq!(jac.column(k).into_owned(), fd, epsilon = 1e-8);
            }
        }
        // The right finger's column of the left finger's variable is its own
        // twist times −1: the fingers close towards each other.
        let right = m.frame_id("right_finger").unwrap();
        let ind_right = jacobian(&independent, &data_ind, right);
        let col = independent.joint_id("right_finger_joint").unwrap();
        assert_relative_eq!(
            jacobian(&m, &data, right).column(2).into_owned(),
            -ind_right.column(col.index()).into_owned()
        );
    }
}

/// M and h of the reduced coordinates: M = Sᵀ M_θ S and h = Sᵀ h_θ(θ, S q̇);
/// M is the links' kinetic energy from the URDF alone (each follower moved
/// by its <mimic>), M's columns are RNEA's at unit accelerations, and the
/// gravity torques are the potential's gradient.
#[test]
fn the_gripper_dynamics_are_those_of_the_reduced_coordinates() {
    let m = gripper(MimicMode::Coupled).model;
    let independent = gripper(MimicMode::Independent).model;
    let urdf = urdf_rs::read_file(fixture("gripper.urdf")).unwrap();
    let mut rng = Lcg(29);
    for _ in 0..5 {
        let q = configuration(&m, &mut rng);
        let qd: Vec<f64> = (0..m.nq()).map(|_| rng.next()).collect();
        let (theta, s) = expanded(&m, &independent, &q);
        let theta_d: Vec<f64> = (&s * DVector::from_column_slice(&qd)).iter().copied().collect();
        let mass = mass_matrix(&m, &q);
        let scale = 1.0 + mass.amax();
        assert_relative_eq!(mass, s.transpose() * mass_matrix(&independent, &theta) * &s, epsilon = 1e-15 * scale);
        assert_relative_eq!(mass, urdf_mass_matrix(&urdf, &m, &q), epsilon = 1e-8 * scale);
        let zero = vec![0.0; m.nq()];
        let bias = inverse_dynamics(&m, &q, &qd, &zero);
        let bias_theta = inverse_dynamics(&independent, &theta, &theta_d, &vec![0.0; independent.nq()]);
        assert_relative_eq!(bias, s.transpose() * bias_theta, epsilon = 1e-14);
        for k in 0..m.nq() {
            let mut e = zero.clone();
            e[k] = 1.0;
            let column = inverse_dynamics(&m, &q, &qd, &e) - &bias;
            assert_relative_eq!(column, mass.column(k).into_owned(), epsilon = 1e-13 * scale);
        }
        let g = gravity_torques(&m, &q);
        let potential = |q: &[f64]| -> f64 {
            let links = urdf_fk(&urdf, &by_name(&m, q));
            urdf.links
                .iter()
                .map(|l| {
                    let c = links[&l.name] * origin_matrix(&l.inertial.origin);
                    -l.inertial.mass.value * EARTH.dot(&c.fixed_view::<3, 1>(0, 3))
                })
                .sum()
        };
        for k in 0..m.nq() {
            let mut e = zero.clone();
            e[k] = 1.0;
            let fd = (potential(&along(&q, &e, 1e-6)) - potential(&along(&q, &e, -1e-6))) / 2e-6;
            assert_relative_eq!(g[k], fd, epsilon = 1e-7 * (1.0 + g.amax()));
        }
    }
}

/// A QP step that drives the index as fast as it can towards its own upper
/// limit (1 rad) stops it at 0.8, where the thumb reaches −1, the bottom of
/// the thumb's own range.
#[test]
fn a_qp_step_keeps_a_follower_inside_its_own_limits() {
    let dir = common::Scratch::new("mimic-step");
    let problem = dir.file(
        "p.toml",
        &format!(
            "[robot]\nurdf = \"{}\"\n\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\ntasks = [{{ frame = \"index\" }}]\n\n\
             [[resolver.level]]\ntasks = [\"min_velocity\"]\n",
            fixture("gripper.urdf").display()
        ),
    );
    let problem = problem.to_str().unwrap();
    let q = [0.0, 0.2, 0.01, 0.79, 0.0];
    let q_arg = q.map(|x| x.to_string()).join(",");
    let fk = trident(&["fk", problem, "--q", &q_arg, "--frame", "index", "--json"]);
    let fk: Value = serde_json::from_str(&fk.stdout).unwrap();
    assert_eq!(fk["variables"], serde_json::json!(GRIPPER_VARIABLES));
    assert_eq!(fk["followers"][1]["name"], "thumb_joint");
    // The index frame spinning about the index axis at 5 rad/s.
    let jac = &fk["frames"]["index"]["jacobian"];
    let twist: Vec<String> = (0..6).map(|r| (5.0 * jac[r][3].as_f64().unwrap()).to_string()).collect();
    let twist = format!("index={}", twist.join(","));
    // Step after step, the index slowing into its (coupled) limit zone.
    let (mut q, mut qd) = (q.to_vec(), vec![0.0; 5]);
    for _ in 0..60 {
        let (q_arg, qd_arg) = (numbers(&q), numbers(&qd));
        let args = ["step", problem, "--q", &q_arg, "--qd", &qd_arg, "--twist", &twist, "--dt", "0.01", "--json"];
        let out = trident(&args);
        let v: Value = serde_json::from_str(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", out.stderr));
        qd = v["qd"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        q.iter_mut().zip(&qd).for_each(|(q, qd)| *q += qd * 0.01);
        assert!(q[3] <= 0.8 + 1e-9, "the index stops at 0.8, got {}", q[3]);
        let thumb = -1.5 * q[3] + 0.2;
        assert!(thumb >= -1.0 - 1e-9, "the thumb stays within its own limits, at {thumb}");
    }
    // Its own upper limit, 1, would have let it on: it is held at 0.8.
    assert!(q[3] > 0.8 - 1e-3, "the index went as far as the thumb lets it: {}", q[3]);
}

const TWO_MIMICS: &str = r#"<robot name="r">
  <link name="base"/>
  <link name="a"/>
  <link name="b"/>
  <link name="c"/>
  <joint name="j1" type="revolute">
    <parent link="base"/>
    <child link="a"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="a"/>
    <child link="b"/>
    <origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="4"/>
    <mimic joint="j1" multiplier="2" offset="0.1"/>
  </joint>
  <joint name="j3" type="revolute">
    <parent link="b"/>
    <child link="c"/>
    <origin xyz="1 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="4"/>
    <mimic joint="j2" multiplier="-0.5" offset="0.3"/>
  </joint>
</robot>"#;

/// j3 follows j2, which follows j1: θ3 = −0.5 (2 θ1 + 0.1) + 0.3 = −θ1 + 0.25,
/// a planar chain whose tip is at a closed form.
#[test]
fn a_follower_of_a_follower_follows_the_first_leader_through_the_composed_map() {
    let robot = import(TWO_MIMICS);
    let m = &robot.model;
    assert_eq!(m.nq(), 1);
    let c = *m.coordinate(m.tree_joint_id("j3").unwrap());
    assert_eq!((c.variable, c.multiplier), (JointId::new(0), -1.0));
    assert_relative_eq!(c.offset, 0.25, epsilon = 1e-15);
    // Limits: j2 = 2 q + 0.1 within [−3, 3] and j3 = −q + 0.25 within [−3, 3] leave [−1, 1];
    // speeds 4 / 2 and 4 / 1 leave j1's own 1.
    assert_eq!(m.joint(JointId::new(0)).limits.velocity, 1.0);
    let q1: f64 = 0.4;
    let (t1, t2) = (q1, 2.0 * q1 + 0.1);
    let t3 = -0.5 * t2 + 0.3;
    let tip = Vector3::new(t1.cos() + (t1 + t2).cos(), t1.sin() + (t1 + t2).sin(), 0.0);
    let g = pose_of(m, &[q1], "c");
    assert_relative_eq!(g.translation, tip, epsilon = 1e-15);
    assert_relative_eq!(g.rotation, rotation(Vector3::z(), t1 + t2 + t3), epsilon = 1e-15);
    // The tip's speed: d/dq of the closed form.
    let data = poses(m, &[q1]);
    let mut jac = Matrix3xX::zeros(1);
    trident::kinematics::point_jacobian_into(m, &data, m.frame_id("c").unwrap(), &mut jac);
    let d = Vector3::new(-t1.sin() - 3.0 * (t1 + t2).sin(), t1.cos() + 3.0 * (t1 + t2).cos(), 0.0);
    assert_relative_eq!(jac.column(0).into_owned(), d, epsilon = 1e-14);
}

#[test]
fn multiplier_zero_holds_a_follower_at_its_offset() {
    let src = TWO_MIMICS.replace(r#"multiplier="-0.5" offset="0.3""#, r#"multiplier="0" offset="0.3""#);
    let m = import(&src).model;
    let g = |q: f64| pose_of(&m, &[q], "c").rotation;
    // c turns with j1 and j2 only: θ1 + θ2 + 0.3.
    assert_relative_eq!(g(0.4), rotation(Vector3::z(), 0.4 + 0.9 + 0.3), epsilon = 1e-15);
    let outside = TWO_MIMICS.replace(r#"multiplier="-0.5" offset="0.3""#, r#"multiplier="0" offset="3.5""#);
    assert_eq!(
        refused(&outside),
        "robot.urdf:20: joint `j3`: multiplier 0 holds it at offset 3.5, outside its limits [-3, 3]"
    );
}

#[test]
fn mimics_that_form_a_cycle_or_leave_no_position_are_refused_at_the_follower() {
    let cycle = TWO_MIMICS.replace(
        r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>"#,
        r#"<limit lower="-1" upper="1" effort="1" velocity="1"/>
    <mimic joint="j3"/>"#,
    );
    assert_eq!(refused(&cycle), "robot.urdf:6: joint `j1`: mimics itself through a cycle of mimics");
    let selfish = TWO_MIMICS.replace(r#"<mimic joint="j1" multiplier="2""#, r#"<mimic joint="j2" multiplier="2""#);
    assert_eq!(refused(&selfish), "robot.urdf:12: joint `j2`: mimics itself through a cycle of mimics");
    // j2 = 2 q + 0.1 within [2, 3] needs q ≥ 0.95, j3 = −q + 0.25 within [−3, −0.8] needs q ≥ 1.05 > 1.
    let narrow = TWO_MIMICS
        .replacen(
            r#"<limit lower="-3" upper="3" effort="1" velocity="4"/>"#,
            r#"<limit lower="2" upper="3" effort="1" velocity="4"/>"#,
            1,
        )
        .replacen(
            r#"<limit lower="-3" upper="3" effort="1" velocity="4"/>"#,
            r#"<limit lower="-3" upper="-0.8" effort="1" velocity="4"/>"#,
            1,
        );
    let message = refused(&narrow);
    assert!(message.starts_with("robot.urdf:20: joint `j3`: its limits [-3, -0.8] through multiplier -1"), "{message}");
    assert!(message.contains("leave `j1` no position"), "{message}");
    let infinite = TWO_MIMICS.replace(r#"multiplier="2""#, r#"multiplier="inf""#);
    assert_eq!(refused(&infinite), "robot.urdf:12: joint `j2`: the mimic multiplier must be finite, got inf");
    // Independent, none of this is the model's concern.
    let options = UrdfOptions { mimic: MimicMode::Independent, ..UrdfOptions::default() };
    assert_eq!(import_with(&cycle, &options).unwrap().model.nq(), 3);
}

#[test]
fn a_problem_file_couples_written_out_joints_and_says_what_mimic_does_to_a_urdf() {
    let written = |mimic: &str| {
        format!(
            "[robot]\nname = \"r\"\n\n[[robot.branch]]\nname = \"arm\"\n\n[[robot.branch.joint]]\nname = \"a\"\n\
             kind = \"revolute\"\naxis = [0, 0, 1]\npoint = [0, 0, 0]\nlower = -1.0\nupper = 1.0\nvelocity = 1.0\n\n\
             [[robot.branch.joint]]\nname = \"b\"\nkind = \"revolute\"\naxis = [0, 0, 1]\npoint = [1, 0, 0]\n\
             lower = -1.0\nupper = 1.0\nvelocity = 3.0\n{mimic}\n\n[[robot.frame]]\nname = \"tip\"\njoint = \"b\"\n\
             position = [2.0, 0.0, 0.0]\n"
        )
    };
    let p = parse_problem(&written("mimic = { joint = \"a\", multiplier = 2.0 }"), Path::new("r.toml")).unwrap();
    assert_eq!((p.model.nq(), p.branches[0].joints.clone()), (1, vec![JointId::new(0)]));
    // b = 2 a within [−1, 1] halves a's range; 3 / 2 rad/s bounds a's speed at 1 still.
    assert_eq!(
        p.model.joint(JointId::new(0)).limits,
        Limits { lower: -0.5, upper: 0.5, velocity: 1.0, acceleration: None }
    );
    // A follower's acceleration bound through a tiny multiplier would be
    // infinite on its leader (and NaN in the joint box): no bound instead.
    let tiny = written("acceleration = 2.0\nmimic = { joint = \"a\", multiplier = 1e-320 }");
    assert_eq!(
        parse_problem(&tiny, Path::new("r.toml")).unwrap().model.joint(JointId::new(0)).limits.acceleration,
        None
    );
    let halved = written("acceleration = 2.0\nmimic = { joint = \"a\", multiplier = 4.0 }");
    assert_eq!(
        parse_problem(&halved, Path::new("r.toml")).unwrap().model.joint(JointId::new(0)).limits.acceleration,
        Some(0.5)
    );
    let tip = pose_of(&p.model, &[0.3], "tip");
    assert_relative_eq!(tip.translation, Vector3::new(0.3f64.cos() + 0.9f64.cos(), 0.3f64.sin() + 0.9f64.sin(), 0.0));
    // Without a multiplier, b = a + offset.
    let unit = parse_problem(&written("mimic = { joint = \"a\", offset = 0.1 }"), Path::new("r.toml")).unwrap();
    let tip = pose_of(&unit.model, &[0.3], "tip");
    assert_relative_eq!(tip.translation, Vector3::new(0.3f64.cos() + 0.7f64.cos(), 0.3f64.sin() + 0.7f64.sin(), 0.0));
    common::assert_refused(
        parse_problem(&written("mimic = { joint = \"z\" }"), Path::new("r.toml")),
        24,
        "robot.branch[0].joint[1].mimic",
        &["joint `b`: mimics unknown joint `z`; joints are a, b"],
    );
    let urdf = |mimic: &str| format!("[robot]\nurdf = \"{}\"\n{mimic}", fixture("gripper.urdf").display());
    assert_eq!(parse_problem(&urdf(""), Path::new("p.toml")).unwrap().model.nq(), 5);
    assert_eq!(parse_problem(&urdf("mimic = \"coupled\""), Path::new("p.toml")).unwrap().model.nq(), 5);
    assert_eq!(parse_problem(&urdf("mimic = \"independent\""), Path::new("p.toml")).unwrap().model.nq(), 7);
    let bad = parse_problem(&urdf("mimic = \"loose\""), Path::new("p.toml")).err().unwrap().to_string();
    assert!(bad.contains("robot.mimic") && bad.contains("coupled") && bad.contains("independent"), "{bad}");
    let stray = written("").replace("name = \"r\"\n", "name = \"r\"\nmimic = \"independent\"\n");
    let stray = parse_problem(&stray, Path::new("r.toml")).err().unwrap().to_string();
    assert!(stray.contains("`mimic` applies to a URDF robot"), "{stray}");
}

/// Frames a follower moves, through every resolver: the thumb tip (index →
/// thumb, −1.5 × the index, → tip) and the right finger (−1 × the left).
/// A QP step and a unified step meet twists that some q̇ makes, J q̇ = V
/// with J the finite-difference-checked Jacobian, and IK reaches poses fk
/// gave.
#[test]
fn every_resolver_moves_frames_through_their_followers() {
    let dir = common::Scratch::new("mimic-resolvers");
    let problem = dir.file(
        "p.toml",
        &format!(
            "[robot]\nurdf = \"{}\"\n\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\n\
             tasks = [{{ frame = \"thumb_tip\" }}, {{ frame = \"right_finger\", position = [true, true, true] }}]\n\n\
             [[resolver.level]]\ntasks = [\"min_velocity\"]\n",
            fixture("gripper.urdf").display()
        ),
    );
    let problem = problem.to_str().unwrap();
    let q = [0.05, 0.3, 0.012, 0.2, -0.3];
    let fk = cli_json(&["fk", problem, "--q", &numbers(&q), "--frame", "thumb_tip", "--frame", "right_finger"]);
    let jac = |f: &str| matrix(&fk["frames"][f]["jacobian"]);
    let rate = DVector::from_column_slice(&[0.01, -0.05, 0.004, 0.08, 0.1]);
    let v_tip = jac("thumb_tip") * &rate;
    let v_finger = jac("right_finger") * &rate;
    // Only the position of the right finger is tracked: its point velocity.
    let p = matrix(&fk["frames"]["right_finger"]["pose"]).fixed_view::<3, 1>(0, 3).into_owned();
    let (v, w) = (v_finger.fixed_rows::<3>(0).into_owned(), v_finger.fixed_rows::<3>(3).into_owned());
    let point = v + w.cross(&p);
    for resolver in ["qp", "unified"] {
        let args = [
            "step",
            problem,
            "--q",
            &numbers(&q),
            "--twist",
            &format!("thumb_tip={}", numbers(v_tip.as_slice())),
            "--twist",
            &format!("right_finger={}", numbers(v_finger.as_slice())),
            "--resolver",
            resolver,
        ];
        let step = cli_json(&args);
        // The unified resolver stacks both frames' six rows: 12 of rank 5,
        // met exactly though it reports the lost rank.
        let met = step["status"] == "solved" || step["residual"].as_f64().is_some_and(|r| r < 1e-12);
        assert!(met, "{resolver}: {step}");
        let qd = DVector::from_iterator(5, step["qd"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()));
        assert_relative_eq!(jac("thumb_tip") * &qd, v_tip, epsilon = 1e-7);
        let got = jac("right_finger") * &qd;
        let (gv, gw) = (got.fixed_rows::<3>(0).into_owned(), got.fixed_rows::<3>(3).into_owned());
        assert_relative_eq!(gv + gw.cross(&p), point, epsilon = 1e-7);
    }
    let target = |f: &str| {
        let pose = matrix(&fk["frames"][f]["pose"]);
        format!("{f}={}", numbers(pose.transpose().as_slice()))
    };
    let ik = cli_json(&["ik", problem, "--target", &target("thumb_tip"), "--q", &numbers(&[0.0, 0.2, 0.0, 0.1, 0.0])]);
    assert_eq!(ik["status"], "converged", "{ik}");
    let reached: Vec<f64> = ik["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    let at = cli_json(&["fk", problem, "--q", &numbers(&reached), "--frame", "thumb_tip"]);
    assert_close(&at["frames"]["thumb_tip"]["pose"], &fk["frames"]["thumb_tip"]["pose"], 1e-8);
}

/// `floating_base` makes the URDF's root link float: six coordinates first,
/// named after it, with the speeds given, carrying the root link's inertia,
/// its frames and collision bodies; the rest of the robot as fixed, shifted
/// by six. (pinocchio's free-flyer root checks the numbers:
/// tests/oracle/pinocchio_check.py.)
#[test]
fn a_urdf_robot_floats_on_its_root_link() {
    let fixed = problem("[robot]\nurdf = \"dual_arm.urdf\"\n").unwrap().model;
    let floating =
        problem("[robot]\nurdf = \"dual_arm.urdf\"\nfloating_base = { linear = 0.5, angular = 0.25 }\n").unwrap().model;
    assert_eq!(floating.floating_base(), Some(0..6));
    assert_eq!(floating.nq(), fixed.nq() + 6);
    let names: Vec<&str> = floating.joints()[..6].iter().map(|j| j.name.as_str()).collect();
    assert_eq!(
        names,
        ["base_link_x", "base_link_y", "base_link_z", "base_link_yaw", "base_link_pitch", "base_link_roll"]
    );
    let speeds: Vec<f64> = floating.joints()[..6].iter().map(|j| j.limits.velocity).collect();
    assert_eq!(speeds, [0.5, 0.5, 0.5, 0.25, 0.25, 0.25]);
    for (j, joint) in fixed.joints().iter().enumerate() {
        let moved = floating.joint(JointId::new(j + 6));
        assert_eq!((&moved.name, moved.twist, moved.inertia), (&joint.name, joint.twist, joint.inertia));
        assert_eq!(moved.parent, Some(JointId::new(joint.parent.map_or(5, |p| p.index() + 6))));
    }
    let base = floating.frame(floating.frame_id("base_link").unwrap());
    assert_eq!(base.joint, Some(JointId::new(5)));
    let urdf = urdf_rs::read_file(fixture("dual_arm.urdf")).unwrap();
    let root = urdf.links.iter().find(|l| l.name == "base_link").unwrap();
    assert_eq!(floating.joint(JointId::new(5)).inertia.mass, root.inertial.mass.value);
    // Defaults: 1 m/s and 1 rad/s.
    let default = problem("[robot]\nurdf = \"dual_arm.urdf\"\nfloating_base = {}\n").unwrap().model;
    assert!(default.joints()[..6].iter().all(|j| j.limits.velocity == 1.0));
    // A body added to the root link's: masses add, and the centre is theirs.
    let src = "[robot]\nurdf = \"dual_arm.urdf\"\nfloating_base = { mass = 3.0, com = [0.0, 0.0, -1.0], \
               inertia = [0.1, 0.2, 0.3, 0.0, 0.0, 0.0] }\n";
    let heavier = problem(src).unwrap().model.joint(JointId::new(5)).inertia;
    let own = floating.joint(JointId::new(5)).inertia;
    assert_eq!(heavier.mass, own.mass + 3.0);
    let com = (own.com * own.mass + Vector3::new(0.0, 0.0, -1.0) * 3.0) / (own.mass + 3.0);
    assert!((heavier.com - com).norm() < 1e-15);
}

#[test]
fn a_floating_base_is_refused_where_it_cannot_be() {
    assert_problem_refused(
        "[robot]\nurdf = \"dual_arm.urdf\"\nfloating_base = { linear = 0.0 }\n",
        3,
        "robot.floating_base",
        &["linear speed limit must be finite and positive, got 0"],
    );
    assert_problem_refused(
        "[robot]\nurdf = \"dual_arm.urdf\"\nfloating_base = { mass = -1.0 }\n",
        3,
        "robot.floating_base",
        &["the body: mass must be finite and non-negative, got -1"],
    );
    assert_problem_refused(
        "[robot]\nurdf = \"dual_arm.urdf\"\nfloating_base = { mass = 1.0, inertia = [1.0, 1.0, 3.0, 0.0, 0.0, 0.0] }\n",
        3,
        "robot.floating_base",
        &["the body: "],
    );
    assert_problem_refused(
        "[robot]\nurdf = \"dual_arm.urdf\"\nfloating_base = { lineal = 1.0 }\n",
        3,
        "robot.floating_base.lineal",
        &["unknown field `lineal`"],
    );
    assert_problem_refused(
        "[robot]\nname = \"x\"\nfloating_base = {}\n[[robot.branch]]\nname = \"b\"\njoint = []\n",
        3,
        "robot.floating_base",
        &["applies to a URDF robot"],
    );
}

/// The bundled free-flying problem: the seed robot let go in orbit, its
/// momentum held at level 1 while E2 and E3 reach out and back. Read back
/// from `trajectory.csv`: the momentum A(q) q̇ of every step is zero, both
/// end effectors are tracked, and the base moved in reaction (centimetres,
/// and tenths of a radian) while nothing held it.
#[test]
fn the_free_flying_problem_holds_its_momentum_and_moves_its_base() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/free_flying.toml");
    let out = std::env::temp_dir().join(format!("trident-free-flying-{}", std::process::id()));
    let run = trident(&["run", path, "--out", &out.display().to_string()]);
    assert_eq!(run.code, 0, "stdout: {}\nstderr: {}", run.stdout, run.stderr);
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let metrics = &summary["metrics"];
    assert_eq!((metrics["steps"]["degraded"].as_u64(), metrics["steps"]["failed"].as_u64()), (Some(0), Some(0)));
    for frame in ["E2", "E3"] {
        let e = metrics["frames"][frame]["max_position_error"].as_f64().unwrap();
        assert!(e < 2e-4, "{frame} tracked within 0.2 mm: {e}");
    }
    let model = trident::load_problem(path).unwrap().model;
    let n = model.nq();
    let (mut kin, mut momentum) = (KinData::new(&model), trident::dynamics::Momentum::new(&model));
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let (mut most_moved, mut most_turned) = (0.0f64, 0.0f64);
    for (k, line) in csv.lines().skip(1).enumerate() {
        let fields: Vec<f64> = line.split(',').take(1 + 2 * n).map(|x| x.parse().unwrap()).collect();
        let (q, qd) = (&fields[1..1 + n], &fields[1 + n..1 + 2 * n]);
        forward_kinematics(&model, &mut kin, q);
        momentum.update(&model, &kin);
        let h = momentum.matrix() * DVector::from_column_slice(qd);
        assert!(h.norm() < 1e-9, "step {k}: momentum {h}");
        most_moved = most_moved.max(Vector3::new(q[0], q[1], q[2]).norm());
        most_turned = most_turned.max(q[3..6].iter().fold(0.0f64, |m, a| m.max(a.abs())));
    }
    assert!(most_moved > 1e-2 && most_turned > 0.1, "the base moved {most_moved} m and turned {most_turned} rad");
    std::fs::remove_dir_all(&out).unwrap();
}
