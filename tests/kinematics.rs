//! Kinematics checked against hand-computed closed forms and against finite
//! differences on the group, on the seed robot and on random trees.

#![cfg(feature = "problem")]

mod reproducible;

use std::f64::consts::PI;
use std::sync::LazyLock;

use approx::assert_relative_eq;
use nalgebra::{Matrix3, Matrix3xX, Matrix6xX, Vector3};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::Index;
use reproducible::reproducible;
use trident::kinematics::{
    body_jacobian_into, manipulability, manipulability_gradient_into, point_jacobian_into, spatial_jacobian_into,
};
use trident::math::{adjoint, so3};
use trident::{
    forward_kinematics, FrameDef, FrameId, Inertia, JointDef, JointId, JointKind, KinData, Limits, Model, ModelBuilder,
    ModelError, Screw, Se3, StackedJacobian, Twist,
};

const SEED_PROBLEM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml");

/// Step of the central differences: about the cube root of machine epsilon.
const EPS: f64 = 1e-5;
/// Tolerance of a finite-difference check, relative to 1 + the column's size:
/// what truncation and rounding allow at this step.
const FD_TOL: f64 = 1e-8;

static SEED: LazyLock<Model> = LazyLock::new(|| trident::load_problem(SEED_PROBLEM).expect("seed problem loads").model);

// ---------------------------------------------------------------- building models

fn limits() -> Limits {
    Limits { lower: -PI, upper: PI, velocity: 1.0, acceleration: None }
}

fn joint(name: &str, kind: JointKind, parent: Option<&str>, screw: Screw) -> JointDef {
    JointDef {
        name: name.into(),
        kind,
        parent: parent.map(Into::into),
        screw,
        limits: limits(),
        inertia: Inertia::zero(),
        armature: 0.0,
    }
}

fn revolute(name: &str, parent: Option<&str>, axis: [f64; 3], point: [f64; 3]) -> JointDef {
    let screw = Screw::Axis { axis: Vector3::from(axis), point: Vector3::from(point) };
    joint(name, JointKind::Revolute, parent, screw)
}

fn prismatic(name: &str, parent: Option<&str>, axis: [f64; 3]) -> JointDef {
    joint(name, JointKind::Prismatic, parent, Screw::Axis { axis: Vector3::from(axis), point: Vector3::zeros() })
}

fn frame(name: &str, joint: Option<&str>, pose0: Se3) -> FrameDef {
    FrameDef { name: name.into(), joint: joint.map(Into::into), pose0 }
}

fn at(x: f64, y: f64, z: f64) -> Se3 {
    Se3::from_translation(Vector3::new(x, y, z))
}

fn build(joints: Vec<JointDef>, frames: Vec<FrameDef>) -> Result<Model, ModelError> {
    let builder = joints.into_iter().fold(ModelBuilder::new("test"), ModelBuilder::joint);
    frames.into_iter().fold(builder, ModelBuilder::frame).build()
}

fn frame_id(model: &Model, name: &str) -> FrameId {
    model.frame_id(name).unwrap_or_else(|| panic!("no frame {name}"))
}

/// A configuration of the seed robot inside its limits, from unit numbers.
fn seed_configuration(u: &[f64]) -> Vec<f64> {
    SEED.joints().iter().zip(u).map(|(j, &u)| j.limits.lower + u * (j.limits.upper - j.limits.lower)).collect()
}

// ---------------------------------------------------------------- random trees

/// Per joint: its parent among the base and the earlier joints, whether it is
/// prismatic, a unit axis and a point on it.
type JointChoice = (Index, bool, Vector3<f64>, Vector3<f64>);
/// Per frame: its joint among the base and all joints, rotation vector, position.
type FrameChoice = (Index, Vector3<f64>, Vector3<f64>);

/// A valid tree of 1..=12 joints with 1..=4 frames, and a configuration of it.
#[derive(Clone, Debug)]
struct RandomTree {
    model: Model,
    q: Vec<f64>,
}

impl RandomTree {
    fn new(joints: Vec<JointChoice>, frames: Vec<FrameChoice>, q: Vec<f64>) -> Self {
        let name = |i: usize| format!("j{i}");
        // Index 0 is the base; index i + 1 is joint i.
        let on = |pick: usize| pick.checked_sub(1).map(name);
        let joints = joints
            .iter()
            .enumerate()
            .map(|(i, (parent, is_prismatic, axis, point))| {
                let parent = on(parent.index(i + 1));
                let (kind, point) = if *is_prismatic {
                    (JointKind::Prismatic, Vector3::zeros())
                } else {
                    (JointKind::Revolute, *point)
                };
                joint(&name(i), kind, parent.as_deref(), Screw::Axis { axis: *axis, point })
            })
            .collect::<Vec<_>>();
        let frames = frames
            .iter()
            .enumerate()
            .map(|(k, (on_joint, w, p))| {
                let j = on(on_joint.index(joints.len() + 1));
                frame(&format!("f{k}"), j.as_deref(), Se3::new(so3::exp(w), *p))
            })
            .collect();
        Self { model: build(joints, frames).expect("a random tree is a valid model"), q }
    }
}

fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    // Uniform on the sphere: z uniform, azimuth uniform.
    (-1.0..=1.0f64, 0.0..2.0 * PI).prop_map(|(z, phi): (f64, f64)| {
        let r = (1.0 - z * z).sqrt();
        Vector3::new(r * phi.cos(), r * phi.sin(), z)
    })
}

fn vector_in(range: f64) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(-range..range).prop_map(Vector3::from)
}

fn random_tree() -> impl Strategy<Value = RandomTree> {
    (1usize..=12)
        .prop_flat_map(|n| {
            let joint = (any::<Index>(), prop::bool::weighted(0.3), unit_vector(), vector_in(1.0));
            let frame = (any::<Index>(), vector_in(PI), vector_in(1.0));
            (vec(joint, n), vec(frame, 1..=4), vec(-PI..PI, n))
        })
        .prop_map(|(joints, frames, q)| RandomTree::new(joints, frames, q))
}

// ---------------------------------------------------------------- kinematics helpers

fn kin(model: &Model, q: &[f64]) -> KinData {
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q);
    data
}

fn pose_at(model: &Model, q: &[f64], f: FrameId) -> Se3 {
    *kin(model, q).frame_pose(f)
}

fn shifted(q: &[f64], k: usize, h: f64) -> Vec<f64> {
    let mut q = q.to_vec();
    q[k] += h;
    q
}

fn spatial(model: &Model, data: &KinData, f: FrameId) -> Matrix6xX<f64> {
    let mut j = Matrix6xX::zeros(model.nq());
    spatial_jacobian_into(model, data, f, &mut j);
    j
}

fn body(model: &Model, data: &KinData, f: FrameId) -> Matrix6xX<f64> {
    let mut j = Matrix6xX::zeros(model.nq());
    body_jacobian_into(model, data, f, &mut j);
    j
}

fn point(model: &Model, data: &KinData, f: FrameId) -> Matrix3xX<f64> {
    let mut j = Matrix3xX::zeros(model.nq());
    point_jacobian_into(model, data, f, &mut j);
    j
}

/// Central difference of the spatial twist ġ g⁻¹ in joint k:
/// log(g(q + εe_k) g(q − εe_k)⁻¹) / 2ε, exact to O(ε²).
fn fd_spatial_column(model: &Model, q: &[f64], f: FrameId, k: usize) -> Twist {
    let plus = pose_at(model, &shifted(q, k, EPS), f);
    let minus = pose_at(model, &shifted(q, k, -EPS), f);
    (plus * minus.inverse()).log() / (2.0 * EPS)
}

/// Central difference of the body twist g⁻¹ ġ: log(g(q − εe_k)⁻¹ g(q + εe_k)) / 2ε.
fn fd_body_column(model: &Model, q: &[f64], f: FrameId, k: usize) -> Twist {
    let plus = pose_at(model, &shifted(q, k, EPS), f);
    let minus = pose_at(model, &shifted(q, k, -EPS), f);
    (minus.inverse() * plus).log() / (2.0 * EPS)
}

fn fd_point_column(model: &Model, q: &[f64], f: FrameId, k: usize) -> Vector3<f64> {
    let plus = pose_at(model, &shifted(q, k, EPS), f).translation;
    let minus = pose_at(model, &shifted(q, k, -EPS), f).translation;
    (plus - minus) / (2.0 * EPS)
}

/// Every column of every frame's Jacobian (spatial or body) against its group
/// difference; columns off the support must be exactly zero, and moving such a
/// joint must not move the frame at all.
fn check_twist_jacobian(
    model: &Model,
    q: &[f64],
    jacobian: fn(&Model, &KinData, FrameId) -> Matrix6xX<f64>,
    difference: fn(&Model, &[f64], FrameId, usize) -> Twist,
) {
    let data = kin(model, q);
    for f in model.frame_ids() {
        let jac = jacobian(model, &data, f);
        for k in 0..model.nq() {
            let col = jac.column(k).into_owned();
            if model.supports(f).contains(&JointId::new(k)) {
                let fd = difference(model, q, f, k);
                assert_relative_eq!(col, fd, epsilon = FD_TOL * (1.0 + fd.norm()));
            } else {
                assert_eq!(col, Twist::zeros(), "frame {f:?}, joint {k} is off the support");
                assert_frame_ignores_joint(model, q, f, k);
            }
        }
    }
}

/// Moving a joint off the frame's support leaves the pose bit for bit.
fn assert_frame_ignores_joint(model: &Model, q: &[f64], f: FrameId, k: usize) {
    let plus = pose_at(model, &shifted(q, k, EPS), f);
    let minus = pose_at(model, &shifted(q, k, -EPS), f);
    assert_eq!(plus, minus, "frame {f:?} moves with joint {k}, which is off its support");
}

fn check_point_jacobian(model: &Model, q: &[f64]) {
    let data = kin(model, q);
    for f in model.frame_ids() {
        let jac = point(model, &data, f);
        for k in 0..model.nq() {
            let col = jac.column(k).into_owned();
            let fd = fd_point_column(model, q, f, k);
            assert_relative_eq!(col, fd, epsilon = FD_TOL * (1.0 + fd.norm()));
            if !model.supports(f).contains(&JointId::new(k)) {
                assert_eq!(col, Vector3::zeros(), "frame {f:?}, joint {k} is off the support");
            }
        }
    }
}

fn check_spatial_is_adjoint_of_body(model: &Model, q: &[f64]) {
    let data = kin(model, q);
    for f in model.frame_ids() {
        let s = spatial(model, &data, f);
        let b = body(model, &data, f);
        let ad = adjoint(data.frame_pose(f));
        assert_relative_eq!(s, ad * b, epsilon = 1e-12 * (1.0 + s.amax()));
    }
}

fn check_home_poses(model: &Model) {
    let data = kin(model, &vec![0.0; model.nq()]);
    for (f, frame) in model.frame_ids().zip(model.frames()) {
        assert_relative_eq!(data.frame_pose(f).to_matrix(), frame.pose0.to_matrix(), epsilon = 1e-14);
    }
}

/// The stacked sparse Jacobian, densified, is the dense spatial Jacobians one
/// above the other, and a frame's block holds entries exactly in its support.
fn check_stacked(model: &Model, frames: &[FrameId], q: &[f64]) {
    let data = kin(model, q);
    let mut stacked = StackedJacobian::new(model, frames);
    stacked.update(&data);
    let dense = stacked.matrix().to_dense();
    assert_eq!((dense.nrows(), dense.ncols()), (6 * frames.len(), model.nq()));
    for (b, &f) in frames.iter().enumerate() {
        let jac = spatial(model, &data, f);
        for (r, c) in (0..6).flat_map(|r| (0..model.nq()).map(move |c| (r, c))) {
            assert_relative_eq!(dense[(6 * b + r, c)], jac[(r, c)], epsilon = 1e-14);
        }
        for c in 0..model.nq() {
            let rows = block_rows(&stacked, c, b);
            let expected = if model.supports(f).contains(&JointId::new(c)) { 6 } else { 0 };
            assert_eq!(rows, expected, "block {b} (frame {f:?}), column {c}");
        }
    }
}

/// How many stored entries column `col` has in frame block `block`: the
/// pattern, not the values.
fn block_rows(stacked: &StackedJacobian, col: usize, block: usize) -> usize {
    let m = stacked.matrix();
    let range = m.col_ptr()[col]..m.col_ptr()[col + 1];
    m.row_idx()[range].iter().filter(|&&r| r / 6 == block).count()
}

// ---------------------------------------------------------------- closed forms

fn rot_z(a: f64) -> Matrix3<f64> {
    Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0)
}

fn rot_x(a: f64) -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, a.cos(), -a.sin(), 0.0, a.sin(), a.cos())
}

const L1: f64 = 0.7;
const L2: f64 = 0.4;

/// Planar 2R arm in the xy-plane: shoulder at the origin, elbow at (l1, 0, 0),
/// tool at (l1 + l2, 0, 0), both axes along z.
fn planar_2r() -> Model {
    let joints = vec![
        revolute("shoulder", None, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
        revolute("elbow", Some("shoulder"), [0.0, 0.0, 1.0], [L1, 0.0, 0.0]),
    ];
    build(joints, vec![frame("tool", Some("elbow"), at(L1 + L2, 0.0, 0.0))]).expect("planar 2R is valid")
}

const CONFIGURATIONS_2: [[f64; 2]; 6] =
    [[0.0, 0.0], [0.3, -0.4], [PI / 2.0, PI / 2.0], [-2.1, 1.3], [3.0, -3.0], [1.0, PI]];

#[test]
fn planar_2r_tool_pose_matches_closed_form() {
    let model = planar_2r();
    for [q1, q2] in CONFIGURATIONS_2 {
        let g = pose_at(&model, &[q1, q2], FrameId::new(0));
        let p = Vector3::new(L1 * q1.cos() + L2 * (q1 + q2).cos(), L1 * q1.sin() + L2 * (q1 + q2).sin(), 0.0);
        assert_relative_eq!(g.translation, p, epsilon = 1e-12);
        assert_relative_eq!(g.rotation, rot_z(q1 + q2), epsilon = 1e-12);
    }
}

#[test]
fn planar_2r_point_jacobian_matches_closed_form() {
    let model = planar_2r();
    for [q1, q2] in CONFIGURATIONS_2 {
        let jac = point(&model, &kin(&model, &[q1, q2]), FrameId::new(0));
        let (s1, c1, s12, c12) = (q1.sin(), q1.cos(), (q1 + q2).sin(), (q1 + q2).cos());
        #[rustfmt::skip]
        let expected = Matrix3xX::from_row_slice(&[
            -L1 * s1 - L2 * s12, -L2 * s12,
            L1 * c1 + L2 * c12, L2 * c12,
            0.0, 0.0,
        ]);
        assert_relative_eq!(jac, expected, epsilon = 1e-12);
    }
}

/// A trunk joint about z carrying two branches: a prismatic joint along x
/// (frame A) and a revolute joint about x through (0, 0, 1) (frame B).
fn two_branch_tree() -> Model {
    let joints = vec![
        revolute("trunk", None, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
        prismatic("slide", Some("trunk"), [1.0, 0.0, 0.0]),
        revolute("tilt", Some("trunk"), [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
    ];
    let frames = vec![frame("A", Some("slide"), at(1.0, 0.0, 0.5)), frame("B", Some("tilt"), at(0.0, 1.0, 1.0))];
    build(joints, frames).expect("two-branch tree is valid")
}

#[test]
fn two_branch_tree_poses_match_closed_form() {
    let model = two_branch_tree();
    let (a, b) = (frame_id(&model, "A"), frame_id(&model, "B"));
    for [t, s, r] in [[0.0, 0.0, 0.0], [0.5, 0.3, -0.7], [-2.0, -1.2, 2.5], [PI, 0.8, PI / 2.0], [1.1, -0.4, 0.0]] {
        let data = kin(&model, &[t, s, r]);
        // A slides out along the rotated x axis and turns with the trunk only.
        let ga = data.frame_pose(a);
        assert_relative_eq!(
            ga.translation,
            Vector3::new((1.0 + s) * t.cos(), (1.0 + s) * t.sin(), 0.5),
            epsilon = 1e-12
        );
        assert_relative_eq!(ga.rotation, rot_z(t), epsilon = 1e-12);
        // B swings on a unit circle about the tilt axis, then turns with the trunk.
        let gb = data.frame_pose(b);
        let p = Vector3::new(-t.sin() * r.cos(), t.cos() * r.cos(), 1.0 + r.sin());
        assert_relative_eq!(gb.translation, p, epsilon = 1e-12);
        assert_relative_eq!(gb.rotation, rot_z(t) * rot_x(r), epsilon = 1e-12);
    }
}

#[test]
fn zero_configuration_gives_home_poses_on_seed_robot() {
    check_home_poses(&SEED);
}

// ---------------------------------------------------------------- seed robot, random configurations

proptest! {
    #![proptest_config(reproducible(100, 2005))]

    #[test]
    fn seed_spatial_jacobian_matches_group_differences(u in vec(0.0..1.0f64, 16)) {
        check_twist_jacobian(&SEED, &seed_configuration(&u), spatial, fd_spatial_column);
    }

    #[test]
    fn seed_body_jacobian_matches_group_differences(u in vec(0.0..1.0f64, 16)) {
        check_twist_jacobian(&SEED, &seed_configuration(&u), body, fd_body_column);
    }

    #[test]
    fn seed_spatial_jacobian_is_adjoint_of_body(u in vec(0.0..1.0f64, 16)) {
        check_spatial_is_adjoint_of_body(&SEED, &seed_configuration(&u));
    }

    #[test]
    fn seed_point_jacobian_matches_position_differences(u in vec(0.0..1.0f64, 16)) {
        check_point_jacobian(&SEED, &seed_configuration(&u));
    }

    #[test]
    fn seed_stacked_jacobian_equals_dense_spatial_jacobians(u in vec(0.0..1.0f64, 16)) {
        let frames = [frame_id(&SEED, "E2"), frame_id(&SEED, "E3"), frame_id(&SEED, "W2"), frame_id(&SEED, "W3")];
        check_stacked(&SEED, &frames, &seed_configuration(&u));
    }

    #[test]
    fn seed_manipulability_gradient_matches_central_differences(u in vec(0.0..1.0f64, 16)) {
        let q = seed_configuration(&u);
        for name in ["E2", "E3"] {
            check_manipulability_gradient(&SEED, &q, frame_id(&SEED, name));
        }
    }
}

/// The gradient of w against central differences of w² = det(J Jᵀ), a
/// polynomial in the joint twists: smooth at and near singularities, where w
/// itself has a square-root kink and its own differences lose every digit, so
/// no configuration needs to be skipped. (∂w² = 2w ∂w.)
fn check_manipulability_gradient(model: &Model, q: &[f64], f: FrameId) {
    let mut grad = vec![0.0; model.nq()];
    let w = manipulability_gradient_into(model, &kin(model, q), f, &mut grad);
    assert_relative_eq!(w, manipulability(model, &kin(model, q), f), max_relative = 1e-12);
    let squared = |q: &[f64]| manipulability(model, &kin(model, q), f).powi(2);
    let fd: Vec<f64> =
        (0..model.nq()).map(|k| (squared(&shifted(q, k, EPS)) - squared(&shifted(q, k, -EPS))) / (2.0 * EPS)).collect();
    // The floor: det of a 6×6 with entries about tr(J Jᵀ)/6 rounds at
    // ε (tr/6)⁶, divided by 2·EPS in the difference.
    let data = kin(model, q);
    let trace: f64 = model.supports(f).iter().map(|&j| data.joint_twist(j).norm_squared()).sum();
    let floor = f64::EPSILON * (trace / 6.0).powi(6) / EPS;
    let scale = fd.iter().fold(w * w, |m, d| m.max(d.abs()));
    for (k, (&g, &d)) in grad.iter().zip(&fd).enumerate() {
        assert!(
            (2.0 * w * g - d).abs() <= 1e-7 * scale + floor,
            "joint {k}: 2 w ∂w = {} against {d} (w = {w})",
            2.0 * w * g
        );
        if !model.supports(f).contains(&JointId::new(k)) {
            assert_eq!(g, 0.0, "joint {k} is off the support of frame {f:?}");
        }
    }
}

#[test]
fn the_manipulability_gradient_holds_close_to_a_wrist_singularity() {
    // A 6R arm with a spherical wrist at (2, 0, 0.5): at zero pitch its first
    // and third wrist axes coincide and w = 0; just off it w is tiny, where
    // a check of w's own differences would have to skip.
    let model = build(
        vec![
            revolute("base", None, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
            revolute("shoulder", Some("base"), [0.0, 1.0, 0.0], [0.0, 0.0, 0.5]),
            revolute("elbow", Some("shoulder"), [0.0, 1.0, 0.0], [1.0, 0.0, 0.5]),
            revolute("roll", Some("elbow"), [1.0, 0.0, 0.0], [2.0, 0.0, 0.5]),
            revolute("pitch", Some("roll"), [0.0, 1.0, 0.0], [2.0, 0.0, 0.5]),
            revolute("yaw", Some("pitch"), [1.0, 0.0, 0.0], [2.0, 0.0, 0.5]),
        ],
        vec![frame("tool", Some("yaw"), at(2.3, 0.0, 0.5))],
    )
    .unwrap();
    let tool = frame_id(&model, "tool");
    for pitch in [1e-6, 1e-4, 1e-2] {
        let q = [0.3, 0.2, 1.0, 0.4, pitch, -0.5];
        let w = manipulability(&model, &kin(&model, &q), tool);
        assert!(w > 0.0 && w < 100.0 * pitch, "w = {w} at pitch {pitch}");
        check_manipulability_gradient(&model, &q, tool);
    }
}

#[test]
fn a_cartesian_arm_with_a_roll_pitch_yaw_wrist_has_manipulability_cos_pitch() {
    // Slides along x, y, z, then rotations about x, y, z through the tool:
    // J is block triangular with the slides' identity and the wrist's axes,
    // so w = |det J| = |det[x, R_x y, R_x R_y z]| = |cos pitch| (gimbal lock).
    let model = build(
        vec![
            prismatic("x", None, [1.0, 0.0, 0.0]),
            prismatic("y", Some("x"), [0.0, 1.0, 0.0]),
            prismatic("z", Some("y"), [0.0, 0.0, 1.0]),
            revolute("roll", Some("z"), [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
            revolute("pitch", Some("roll"), [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]),
            revolute("yaw", Some("pitch"), [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
        ],
        vec![frame("tool", Some("yaw"), at(0.0, 0.0, 0.0))],
    )
    .unwrap();
    let tool = frame_id(&model, "tool");
    for q in [[0.0; 6], [0.3, -0.2, 0.5, 0.4, 1.2, -0.7], [1.0, 2.0, -1.0, -2.0, -0.3, 2.5]] {
        let w = manipulability(&model, &kin(&model, &q), tool);
        assert!((w - q[4].cos().abs()).abs() < 1e-14, "w = {w} at pitch {}", q[4]);
    }
}

#[test]
fn a_frames_prefix_carries_its_zero_pose_to_its_pose() {
    // g(θ) = prefix · g(0), the identity for a frame on the base.
    let model = build(
        vec![revolute("a", None, [0.0, 0.0, 1.0], [0.5, 0.0, 0.0]), prismatic("b", Some("a"), [1.0, 0.0, 0.0])],
        vec![frame("fixed", None, at(1.0, 2.0, 3.0)), frame("tip", Some("b"), at(2.0, 0.0, 0.0))],
    )
    .unwrap();
    let data = kin(&model, &[0.7, 0.3]);
    assert_eq!(data.frame_prefix(&model, FrameId::new(0)), Se3::identity());
    let tip = data.frame_prefix(&model, FrameId::new(1));
    // Turned 0.7 about the axis through (0.5, 0, 0), after sliding 0.3 along x.
    let (s, c) = 0.7f64.sin_cos();
    let moved = Vector3::new(0.5 + 1.8 * c, 1.8 * s, 0.0);
    assert!((tip.transform_point(&Vector3::new(2.0, 0.0, 0.0)) - moved).amax() < 1e-15, "{tip:?}");
    assert!((data.frame_pose(FrameId::new(1)).translation - moved).amax() < 1e-15);
}

#[test]
fn seed_stacked_jacobian_has_zero_blocks_between_branches() {
    let (e2, e3) = (frame_id(&SEED, "E2"), frame_id(&SEED, "E3"));
    let mut stacked = StackedJacobian::new(&SEED, &[e2, e3]);
    assert_eq!(stacked.frames(), [e2, e3]);
    stacked.update(&kin(&SEED, &seed_configuration(&[0.3; 16])));
    for c in 0..6 {
        assert_eq!((block_rows(&stacked, c, 0), block_rows(&stacked, c, 1)), (6, 6), "trunk column {c}");
    }
    for c in 6..11 {
        assert_eq!((block_rows(&stacked, c, 0), block_rows(&stacked, c, 1)), (6, 0), "branch 2 column {c}");
    }
    for c in 11..16 {
        assert_eq!((block_rows(&stacked, c, 0), block_rows(&stacked, c, 1)), (0, 6), "branch 3 column {c}");
    }
    assert_eq!(stacked.nnz(), 6 * (2 * 6 + 5 + 5));
}

// ---------------------------------------------------------------- random trees

proptest! {
    #![proptest_config(reproducible(100, 2005))]

    #[test]
    fn random_tree_zero_configuration_gives_home_poses(tree in random_tree()) {
        check_home_poses(&tree.model);
    }

    #[test]
    fn random_tree_supports_are_ascending_paths_from_the_base(tree in random_tree()) {
        let model = &tree.model;
        for (f, frame) in model.frame_ids().zip(model.frames()) {
            let path = model.supports(f);
            // The path ends at the frame's joint, and each joint hangs on the one before it.
            prop_assert_eq!(path.last().copied(), frame.joint);
            prop_assert_eq!(path.first().and_then(|&j| model.joint(j).parent), None);
            for pair in path.windows(2) {
                prop_assert!(pair[0] < pair[1]);
                prop_assert_eq!(model.joint(pair[1]).parent, Some(pair[0]));
            }
        }
    }

    #[test]
    fn random_tree_spatial_jacobian_matches_group_differences(tree in random_tree()) {
        check_twist_jacobian(&tree.model, &tree.q, spatial, fd_spatial_column);
    }

    #[test]
    fn random_tree_body_jacobian_matches_group_differences(tree in random_tree()) {
        check_twist_jacobian(&tree.model, &tree.q, body, fd_body_column);
    }

    #[test]
    fn random_tree_spatial_jacobian_is_adjoint_of_body(tree in random_tree()) {
        check_spatial_is_adjoint_of_body(&tree.model, &tree.q);
    }

    #[test]
    fn random_tree_point_jacobian_matches_position_differences(tree in random_tree()) {
        check_point_jacobian(&tree.model, &tree.q);
    }

    #[test]
    fn random_tree_stacked_jacobian_follows_the_supports(tree in random_tree()) {
        let frames: Vec<FrameId> = tree.model.frame_ids().collect();
        check_stacked(&tree.model, &frames, &tree.q);
    }
}

// ---------------------------------------------------------------- builder validation

/// shoulder → elbow with a tool on the elbow; each test breaks one thing.
fn arm_joints() -> Vec<JointDef> {
    vec![
        revolute("shoulder", None, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
        revolute("elbow", Some("shoulder"), [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]),
    ]
}

fn arm_frames() -> Vec<FrameDef> {
    vec![frame("tool", Some("elbow"), at(2.0, 0.0, 0.0))]
}

fn refused(joints: Vec<JointDef>, frames: Vec<FrameDef>) -> ModelError {
    build(joints, frames).expect_err("the builder must refuse this model")
}

#[test]
fn the_unbroken_arm_builds() {
    let model = build(arm_joints(), arm_frames()).expect("valid arm");
    assert_eq!(model.supports(FrameId::new(0)), &[0, 1].map(JointId::new));
}

#[test]
fn zero_axis_is_refused() {
    let mut joints = arm_joints();
    joints[1].screw = Screw::Axis { axis: Vector3::zeros(), point: Vector3::new(1.0, 0.0, 0.0) };
    let err = refused(joints, arm_frames());
    assert!(matches!(&err, ModelError::ZeroAxis { joint, field: "axis" } if joint == "elbow"), "{err:?}");
    assert!(err.to_string().contains("`elbow`"), "{err}");

    // The same through an explicit twist.
    let mut joints = arm_joints();
    joints[1].screw = Screw::Twist(Twist::zeros());
    let err = refused(joints, arm_frames());
    assert!(matches!(&err, ModelError::ZeroAxis { joint, field: "twist" } if joint == "elbow"), "{err:?}");
}

#[test]
fn non_unit_omega_is_refused() {
    let mut joints = arm_joints();
    joints[1].screw = Screw::Twist(Twist::new(0.0, -2.0, 0.0, 0.0, 0.0, 2.0));
    let err = refused(joints, arm_frames());
    assert!(matches!(&err, ModelError::NonUnit { joint, norm, .. } if joint == "elbow" && *norm == 2.0), "{err:?}");
    assert!(err.to_string().contains("`elbow`"), "{err}");
}

#[test]
fn parent_listed_after_its_child_is_refused() {
    let joints = arm_joints().into_iter().rev().collect();
    let err = refused(joints, arm_frames());
    assert!(
        matches!(&err, ModelError::ParentAfterChild { joint, parent } if joint == "elbow" && parent == "shoulder"),
        "{err:?}"
    );
    assert!(err.to_string().contains("`elbow`"), "{err}");
}

#[test]
fn unknown_parent_is_refused() {
    let mut joints = arm_joints();
    joints[1].parent = Some("ghost".into());
    let err = refused(joints, arm_frames());
    assert!(
        matches!(&err, ModelError::UnknownParent { joint, parent, .. } if joint == "elbow" && parent == "ghost"),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("`elbow`") && msg.contains("`ghost`"), "{msg}");
}

#[test]
fn unknown_frame_joint_is_refused() {
    let frames = vec![frame("tool", Some("ghost"), at(2.0, 0.0, 0.0))];
    let err = refused(arm_joints(), frames);
    assert!(
        matches!(&err, ModelError::UnknownFrameJoint { frame, parent, .. } if frame == "tool" && parent == "ghost"),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.contains("`tool`") && msg.contains("`ghost`"), "{msg}");
}

#[test]
fn lower_limit_above_upper_is_refused() {
    let mut joints = arm_joints();
    joints[1].limits = Limits { lower: 1.0, upper: -1.0, ..limits() };
    let err = refused(joints, arm_frames());
    assert!(
        matches!(&err, ModelError::LimitOrder { joint, lower, upper } if joint == "elbow" && *lower == 1.0 && *upper == -1.0),
        "{err:?}"
    );
    assert!(err.to_string().contains("`elbow`"), "{err}");
}

/// An infinite limit leaves its side unbounded, but a lower limit of +∞ or
/// an upper of −∞ leaves no position at all.
#[test]
fn limits_that_admit_no_position_are_refused() {
    for (lower, upper) in [(f64::INFINITY, f64::INFINITY), (f64::NEG_INFINITY, f64::NEG_INFINITY)] {
        let mut joints = arm_joints();
        joints[1].limits = Limits { lower, upper, ..limits() };
        let err = refused(joints, arm_frames());
        assert!(matches!(&err, ModelError::NoPosition { joint, .. } if joint == "elbow"), "{err:?}");
        assert!(err.to_string().contains("admit no position"), "{err}");
    }
    let mut joints = arm_joints();
    joints[1].limits = Limits { lower: f64::NEG_INFINITY, upper: f64::INFINITY, ..limits() };
    build(joints, arm_frames()).expect("an unbounded joint");
}

#[test]
fn each_joints_prefix_is_the_product_of_the_exponentials_up_to_it() {
    // The two-branch tree: the trunk turns by t about z; the slide moves s
    // along x after it; the tilt turns by r about the x axis through
    // (0, 0, 1), which moves the origin to (0, sin r, 1 − cos r), then the
    // trunk's turn carries that.
    let model = two_branch_tree();
    for [t, s, r] in [[0.0, 0.0, 0.0], [0.5, 0.3, -0.7], [-2.0, -1.2, 2.5], [PI, 0.8, PI / 2.0]] {
        let data = kin(&model, &[t, s, r]);
        let (st, ct) = t.sin_cos();
        let want = [
            (rot_z(t), Vector3::zeros()),
            (rot_z(t), Vector3::new(s * ct, s * st, 0.0)),
            (rot_z(t) * rot_x(r), Vector3::new(-st * r.sin(), ct * r.sin(), 1.0 - r.cos())),
        ];
        for (j, (rotation, translation)) in want.iter().enumerate() {
            let g = data.joint_prefix(JointId::new(j));
            assert_relative_eq!(g.rotation, *rotation, epsilon = 1e-12);
            assert_relative_eq!(g.translation, *translation, epsilon = 1e-12);
        }
    }
}

#[test]
fn the_manipulability_gradient_counts_as_singular_what_is_below_its_relative_tolerance() {
    // Slides along x, y, z and rotations about x, y and the axis (1, 0, ε),
    // all through the origin: at θ = 0, J = [e₁ e₂ e₃ e₄ e₅ t] with
    // t = (0, 0, 0, 1, 0, ε), so w = |det J| = ε and tr(J Jᵀ) = 6 (to
    // rounding, since |t| = 1 + ε²/2). The gradient treats
    // det(J Jᵀ) ≤ (1e-14 · tr)⁶ as singular and writes zero; ε = 1e-42 is
    // below that (ε² = 1e-84 against 4.7e-80), ε = 1e-12 far above it.
    for (eps, singular) in [(1e-42, true), (1e-12, false)] {
        let model = build(
            vec![
                prismatic("x", None, [1.0, 0.0, 0.0]),
                prismatic("y", Some("x"), [0.0, 1.0, 0.0]),
                prismatic("z", Some("y"), [0.0, 0.0, 1.0]),
                revolute("roll", Some("z"), [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
                revolute("pitch", Some("roll"), [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]),
                revolute("tilted", Some("pitch"), [1.0, 0.0, eps], [0.0, 0.0, 0.0]),
            ],
            vec![frame("tool", Some("tilted"), at(0.0, 0.0, 0.0))],
        )
        .unwrap();
        let tool = frame_id(&model, "tool");
        let data = kin(&model, &[0.0; 6]);
        let w = manipulability(&model, &data, tool);
        assert!((w - eps).abs() <= 1e-12 * eps, "w = {w:e}, want {eps:e}");
        let mut grad = vec![f64::NAN; 6];
        let got = manipulability_gradient_into(&model, &data, tool, &mut grad);
        if singular {
            assert_eq!(got, 0.0, "ε = {eps:e} counts as singular");
            assert_eq!(grad, vec![0.0; 6]);
        } else {
            assert!((got - eps).abs() <= 1e-12 * eps, "ε = {eps:e}: {got:e}");
            assert!(grad.iter().all(|g| g.is_finite()), "{grad:?}");
        }
    }
}

/// The README's table of the seed robot is the problem file's robot: each
/// joint's twist, its axis point (v = −ω × p) and the tools at q = 0.
#[test]
fn the_readmes_seed_robot_table_is_the_problem_files() {
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let section = &readme[readme.find("### The seed robot").expect("the README's seed robot section")..];
    let vector = |cell: &str| -> Option<Vector3<f64>> {
        let inner = cell.trim().strip_prefix('(')?.strip_suffix(')')?;
        let v: Vec<f64> = inner.split(',').map(|x| x.trim().replace('−', "-").parse().unwrap()).collect();
        Some(Vector3::new(v[0], v[1], v[2]))
    };
    let model = &*SEED;
    let mut rows = 0;
    for line in section.lines().take_while(|l| !l.starts_with("At q = 0")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let Some(j) = cells.get(1).and_then(|c| c.strip_prefix('j')).and_then(|c| c.parse::<usize>().ok()) else {
            continue;
        };
        let twist = &model.joint(JointId::new(j)).twist;
        let (v, w) = (vector(cells[2]).unwrap(), vector(cells[3]).unwrap_or_else(Vector3::zeros));
        let (tv, tw) = (Vector3::new(twist[0], twist[1], twist[2]), Vector3::new(twist[3], twist[4], twist[5]));
        assert!((tv - v).amax() < 1e-12 && (tw - w).amax() < 1e-12, "j{j}: the file has {twist:?}");
        if let Some(p) = vector(cells[4]) {
            assert!((v + w.cross(&p)).amax() < 1e-12, "j{j}: v ≠ −ω × p");
        }
        rows += 1;
    }
    assert_eq!(rows, model.nq(), "a row per joint");
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, &vec![0.0; model.nq()]);
    for (frame, at) in [("E2", Vector3::new(0.0, -0.2, 2.14)), ("E3", Vector3::new(0.0, -0.92, 1.36))] {
        let pose = data.frame_pose(model.frame_id(frame).unwrap());
        assert!((pose.translation - at).amax() < 1e-12 && (pose.rotation - Matrix3::identity()).amax() < 1e-12);
        assert!(section.contains(&format!("{frame} = [I | ({}, ", at.x)), "{frame} at q = 0 as the README says");
    }
}
