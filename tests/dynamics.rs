//! Dynamics checked against a textbook closed form, against the Jacobian
//! definition of the mass matrix, against Lagrange's equations through finite
//! differences of M(q) and the potential energy, and against each other
//! (CRBA is the q̈-Jacobian of RNEA), on the seed robot and on random trees.

#![cfg(feature = "problem")]

mod reproducible;

use std::f64::consts::PI;
use std::sync::LazyLock;

use approx::assert_relative_eq;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Matrix6xX, SymmetricEigen, Vector3};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::Index;
use reproducible::reproducible;
use trident::dynamics::{
    bias_into, gravity_into, inverse_dynamics_into, mass_matrix_and_bias_into, mass_matrix_into, moved_spatial_inertia,
    spatial_inertia, DynData,
};
use trident::math::{adjoint, so3};
use trident::{
    forward_kinematics, Inertia, JointDef, JointId, JointKind, KinData, Limits, MimicDef, Model, ModelBuilder, Screw,
    Se3, Twist,
};

const SEED_PROBLEM: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml");

/// Step of the central differences: about the cube root of machine epsilon.
const EPS: f64 = 1e-5;
/// Tolerance of a finite-difference check, relative to 1 + the scale of the
/// compared quantity.
const FD_TOL: f64 = 1e-6;
/// Tolerance of an identity that holds up to rounding.
const EXACT_TOL: f64 = 1e-10;

const EARTH: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

static SEED: LazyLock<Model> = LazyLock::new(|| trident::load_problem(SEED_PROBLEM).expect("seed problem loads").model);
/// The seed robot on the ground: gravity makes g(q) non-trivial.
static SEED_ON_EARTH: LazyLock<Model> = LazyLock::new(|| with_gravity(&SEED, EARTH));

// ---------------------------------------------------------------- building models

fn limits() -> Limits {
    Limits { lower: -PI, upper: PI, velocity: 1.0, acceleration: None }
}

fn build(name: &str, gravity: Vector3<f64>, joints: Vec<JointDef>) -> Model {
    joints.into_iter().fold(ModelBuilder::new(name).gravity(gravity), ModelBuilder::joint).build().expect("valid model")
}

/// The same robot under another gravity, rebuilt through the builder.
fn with_gravity(model: &Model, gravity: Vector3<f64>) -> Model {
    build(model.name(), gravity, definitions(model))
}

/// The builder's definitions of `model`'s joints.
fn definitions(model: &Model) -> Vec<JointDef> {
    model
        .joints()
        .iter()
        .map(|j| JointDef {
            name: j.name.clone(),
            kind: j.kind,
            parent: j.parent.map(|p| model.joint(p).name.clone()),
            screw: Screw::Twist(j.twist),
            limits: j.limits,
            inertia: j.inertia,
            armature: j.armature,
        })
        .collect()
}

/// A configuration of the seed robot inside its limits, from unit numbers.
fn seed_configuration(u: &[f64]) -> Vec<f64> {
    SEED.joints().iter().zip(u).map(|(j, &u)| j.limits.lower + u * (j.limits.upper - j.limits.lower)).collect()
}

/// Inertia of a solid box of mass m with edges `size`, rotated by exp(r̂)
/// and centred at `com`: a valid rigid body with a positive definite tensor.
fn box_inertia(mass: f64, com: Vector3<f64>, size: Vector3<f64>, r: Vector3<f64>) -> Inertia {
    let s = size.component_mul(&size);
    let principal = Matrix3::from_diagonal(&Vector3::new(s.y + s.z, s.x + s.z, s.x + s.y)) * (mass / 12.0);
    let rot = so3::exp(&r);
    Inertia { mass, com, rotational: rot * principal * rot.transpose() }
}

// ---------------------------------------------------------------- random trees

/// Per joint: parent among the base and the earlier joints, prismatic or not,
/// unit axis, point on the axis, mass, centre of mass, box edges, box rotation.
type JointChoice = (Index, bool, Vector3<f64>, Vector3<f64>, f64, Vector3<f64>, Vector3<f64>, Vector3<f64>);

/// A tree of 1..=10 massive links under a random gravity, with a state.
#[derive(Clone, Debug)]
struct RandomTree {
    model: Model,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
}

fn random_model(joints: &[JointChoice], gravity: Vector3<f64>) -> Model {
    let name = |i: usize| format!("j{i}");
    let joints = joints
        .iter()
        .enumerate()
        .map(|(i, &(parent, prismatic, axis, point, mass, com, size, rot))| {
            // Index 0 is the base; index k + 1 is joint k.
            let parent = parent.index(i + 1).checked_sub(1).map(name);
            let kind = if prismatic { JointKind::Prismatic } else { JointKind::Revolute };
            JointDef {
                name: name(i),
                kind,
                parent,
                screw: Screw::Axis { axis, point },
                limits: limits(),
                inertia: box_inertia(mass, com, size, rot),
                // A drive on every other joint, so M's diagonal carries both.
                armature: if i % 2 == 0 { 0.02 * mass } else { 0.0 },
            }
        })
        .collect();
    build("random tree", gravity, joints)
}

fn unit_vector() -> impl Strategy<Value = Vector3<f64>> {
    // Uniform on the sphere: z uniform, azimuth uniform.
    (-1.0..=1.0f64, 0.0..2.0 * PI).prop_map(|(z, phi): (f64, f64)| {
        let r = (1.0 - z * z).sqrt();
        Vector3::new(r * phi.cos(), r * phi.sin(), z)
    })
}

fn vector_in(lo: f64, hi: f64) -> impl Strategy<Value = Vector3<f64>> {
    prop::array::uniform3(lo..hi).prop_map(Vector3::from)
}

fn random_tree() -> impl Strategy<Value = RandomTree> {
    (1usize..=10)
        .prop_flat_map(|n| {
            let joint = (
                any::<Index>(),
                prop::bool::weighted(0.3),
                unit_vector(),
                vector_in(-1.0, 1.0),
                0.5..5.0f64,
                vector_in(-1.0, 1.0),
                vector_in(0.05, 0.6),
                vector_in(-PI, PI),
            );
            let state = (vec(-PI..PI, n), vec(-2.0..2.0f64, n), vec(-2.0..2.0f64, n));
            (vec(joint, n), vector_in(-10.0, 10.0), state)
        })
        .prop_map(|(joints, gravity, (q, qd, qdd))| RandomTree { model: random_model(&joints, gravity), q, qd, qdd })
}

fn seed_state() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>)> {
    (vec(0.0..1.0f64, 16), vec(-1.0..1.0f64, 16), vec(-2.0..2.0f64, 16))
        .prop_map(|(u, qd, qdd)| (seed_configuration(&u), qd, qdd))
}

// ---------------------------------------------------------------- calling the algorithms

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

fn bias(model: &Model, q: &[f64], qd: &[f64]) -> DVector<f64> {
    let mut h = DVector::zeros(model.nq());
    bias_into(model, &mut DynData::new(model), q, qd, h.as_mut_slice());
    h
}

fn gravity(model: &Model, q: &[f64]) -> DVector<f64> {
    let mut g = DVector::zeros(model.nq());
    gravity_into(model, &mut DynData::new(model), q, g.as_mut_slice());
    g
}

fn kin(model: &Model, q: &[f64]) -> KinData {
    let mut data = KinData::new(model);
    forward_kinematics(model, &mut data, q);
    data
}

/// q + t·d, entry by entry.
fn along(q: &[f64], d: &[f64], t: f64) -> Vec<f64> {
    q.iter().zip(d).map(|(q, d)| q + t * d).collect()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

fn kinetic_energy(model: &Model, q: &[f64], qd: &[f64]) -> f64 {
    let qd = DVector::from_column_slice(qd);
    0.5 * qd.dot(&(mass_matrix(model, q) * &qd))
}

/// Σ −m gᵀ c(q) with each centre of mass carried by its link's motion.
fn potential_energy(model: &Model, q: &[f64]) -> f64 {
    let data = kin(model, q);
    let g = model.gravity();
    model
        .joint_ids()
        .zip(model.joints())
        .map(|(j, joint)| {
            let c = data.joint_prefix(j).transform_point(&joint.inertia.com);
            -joint.inertia.mass * g.dot(&c)
        })
        .sum()
}

// ---------------------------------------------------------------- checks

/// The one-pass M and h equal the separate calls exactly, from a workspace
/// last used at another configuration (so nothing stale survives).
fn check_one_pass_is_the_two_calls(model: &Model, q: &[f64], qd: &[f64]) {
    let n = model.nq();
    let mut data = DynData::new(model);
    let (mut m, mut h) = (DMatrix::zeros(n, n), vec![0.0; n]);
    let elsewhere: Vec<f64> = q.iter().map(|x| x + 0.3).collect();
    mass_matrix_and_bias_into(model, &mut data, &elsewhere, qd, &mut m, &mut h);
    mass_matrix_and_bias_into(model, &mut data, q, qd, &mut m, &mut h);
    assert_eq!(m, mass_matrix(model, q));
    assert_eq!(DVector::from_vec(h), bias(model, q, qd));
    let fresh = kin(model, q);
    for j in model.joint_ids() {
        assert_eq!(data.kinematics().joint_twist(j), fresh.joint_twist(j));
    }
}

fn check_symmetric_positive_definite(model: &Model, q: &[f64]) {
    let m = mass_matrix(model, q);
    let scale = m.amax();
    assert_relative_eq!(m, m.transpose(), epsilon = EXACT_TOL * scale);
    let eig = SymmetricEigen::new(m.clone()).eigenvalues;
    let smallest = eig.min();
    // Every link carries a positive definite inertia, so no motion is free of
    // kinetic energy; a sign slip in the inertia helper breaks this.
    assert!(smallest > 1e-9 * scale, "M is not positive definite: eigenvalues {eig}");
    assert!(m.clone().cholesky().is_some());
}

/// RNEA is affine in q̈ with slope M: column k is τ(q̈ + e_k) − τ(q̈).
fn check_mass_matrix_is_rnea_slope(model: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) {
    let m = mass_matrix(model, q);
    let base = inverse_dynamics(model, q, qd, qdd);
    for k in 0..model.nq() {
        let mut e = qdd.to_vec();
        e[k] += 1.0;
        let col = inverse_dynamics(model, q, qd, &e) - &base;
        assert_relative_eq!(col, m.column(k).into_owned(), epsilon = EXACT_TOL * (1.0 + base.amax() + m.amax()));
    }
    // And the pieces add up: τ = M q̈ + h(q, q̇).
    let rebuilt = &m * DVector::from_column_slice(qdd) + bias(model, q, qd);
    assert_relative_eq!(base, rebuilt, epsilon = EXACT_TOL * (1.0 + base.amax()));
}

fn check_bias_at_rest_is_gravity(model: &Model, q: &[f64], qd: &[f64]) {
    let g = gravity(model, q);
    let zero = vec![0.0; model.nq()];
    assert_relative_eq!(bias(model, q, &zero), g, epsilon = EXACT_TOL * (1.0 + g.amax()));
    assert_relative_eq!(inverse_dynamics(model, q, &zero, &zero), g, epsilon = EXACT_TOL * (1.0 + g.amax()));
    // C(q, q̇) q̇ is quadratic in q̇.
    let c = bias(model, q, qd) - &g;
    let c2 = bias(model, q, &along(&zero, qd, 2.0)) - &g;
    assert_relative_eq!(c2, c * 4.0, epsilon = EXACT_TOL * (1.0 + c2.amax()));
}

/// Each link's Jacobian has the current twists of its ancestors as columns;
/// its spatial inertia is Ad_G⁻ᵀ I(0) Ad_G⁻¹; each drive adds its armature
/// to its own joint's kinetic energy. Written out from the definitions, not
/// from the CRBA's composite inertias.
fn check_mass_matrix_is_sum_over_links(model: &Model, q: &[f64]) {
    let data = kin(model, q);
    let n = model.nq();
    let mut expected = DMatrix::zeros(n, n);
    for (j, joint) in model.joint_ids().zip(model.joints()) {
        let mut jac = Matrix6xX::zeros(n);
        for k in model.joint_ids().filter(|&k| model.is_ancestor(k, j)) {
            jac.set_column(k.index(), data.joint_twist(k));
        }
        let ad_inv = adjoint(&data.joint_prefix(j).inverse());
        let inertia: Matrix6<f64> = ad_inv.transpose() * spatial_inertia(&joint.inertia) * ad_inv;
        expected += jac.transpose() * inertia * &jac;
        expected[(j.index(), j.index())] += joint.armature;
    }
    let m = mass_matrix(model, q);
    assert_relative_eq!(m, expected, epsilon = EXACT_TOL * (1.0 + expected.amax()));
}

/// Lagrange's equations with the potential left out:
/// C(q, q̇) q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q, each side from central differences
/// of the CRBA's M; the left side is RNEA's bias minus its gravity.
fn check_coriolis_matches_lagrange(model: &Model, q: &[f64], qd: &[f64]) {
    let v = DVector::from_column_slice(qd);
    let m_dot = (mass_matrix(model, &along(q, qd, EPS)) - mass_matrix(model, &along(q, qd, -EPS))) / (2.0 * EPS);
    let mut expected = m_dot * &v;
    for k in 0..model.nq() {
        let mut e = vec![0.0; model.nq()];
        e[k] = 1.0;
        let dm = (mass_matrix(model, &along(q, &e, EPS)) - mass_matrix(model, &along(q, &e, -EPS))) / (2.0 * EPS);
        expected[k] -= 0.5 * v.dot(&(dm * &v));
    }
    let coriolis = bias(model, q, qd) - gravity(model, q);
    assert_relative_eq!(coriolis, expected, epsilon = FD_TOL * (1.0 + expected.amax()));
}

/// g(q) is the gradient of the potential energy Σ −m gᵀ c(q).
fn check_gravity_is_potential_gradient(model: &Model, q: &[f64]) {
    let g = gravity(model, q);
    for k in 0..model.nq() {
        let mut e = vec![0.0; model.nq()];
        e[k] = 1.0;
        let fd =
            (potential_energy(model, &along(q, &e, EPS)) - potential_energy(model, &along(q, &e, -EPS))) / (2.0 * EPS);
        assert_relative_eq!(g[k], fd, epsilon = FD_TOL * (1.0 + g.amax()));
    }
}

/// Power balance along q(t) = q + t q̇ + ½ t² q̈: the rate of change of the
/// total energy equals the power of the joint torques, q̇ᵀ τ.
fn check_power_balance(model: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) {
    let energy = |t: f64| {
        let qt = along(&along(q, qd, t), qdd, 0.5 * t * t);
        let qdt = along(qd, qdd, t);
        kinetic_energy(model, &qt, &qdt) + potential_energy(model, &qt)
    };
    let rate = (energy(EPS) - energy(-EPS)) / (2.0 * EPS);
    let tau = inverse_dynamics(model, q, qd, qdd);
    let power = dot(qd, tau.as_slice());
    let scale = qd.iter().zip(tau.iter()).map(|(a, b)| (a * b).abs()).sum::<f64>();
    assert_relative_eq!(rate, power, epsilon = FD_TOL * (1.0 + scale));
}

// ---------------------------------------------------------------- spatial inertia

#[test]
fn spatial_inertia_gives_the_kinetic_energy_of_the_body() {
    let inertia =
        box_inertia(2.5, Vector3::new(0.3, -0.8, 1.1), Vector3::new(0.2, 0.5, 0.9), Vector3::new(0.4, 1.0, -0.3));
    let v = Vector3::new(0.7, -0.2, 0.5);
    let w = Vector3::new(-0.3, 0.9, 0.4);
    let twist = Twist::new(v.x, v.y, v.z, w.x, w.y, w.z);
    // ½ m |v_c|² + ½ ωᵀ I_c ω with v_c = v + ω × c the velocity of the centre.
    let vc = v + w.cross(&inertia.com);
    let expected = 0.5 * inertia.mass * vc.norm_squared() + 0.5 * w.dot(&(inertia.rotational * w));
    let i = spatial_inertia(&inertia);
    assert_relative_eq!(0.5 * twist.dot(&(i * twist)), expected, max_relative = 1e-14);
    assert_relative_eq!(i, i.transpose(), epsilon = 1e-14);
    // A pure translation carries linear momentum m v.
    let p = i * Twist::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
    assert_relative_eq!(p.fixed_rows::<3>(0).into_owned(), v * inertia.mass, epsilon = 1e-14);
}

#[test]
fn moved_spatial_inertia_is_the_coadjoint_transform() {
    let inertia =
        box_inertia(1.5, Vector3::new(-0.4, 0.2, 0.6), Vector3::new(0.3, 0.1, 0.7), Vector3::new(-1.2, 0.3, 0.8));
    let g = Se3::exp(&Twist::new(0.5, -0.3, 0.9, 0.7, -1.1, 0.2));
    let ad_inv = adjoint(&g.inverse());
    let expected = ad_inv.transpose() * spatial_inertia(&inertia) * ad_inv;
    assert_relative_eq!(moved_spatial_inertia(&inertia, &g), expected, epsilon = 1e-13);
}

// ---------------------------------------------------------------- closed form: planar 2-link arm

/// Two rods in the vertical xz-plane, both axes along −y so that a positive
/// angle lifts the arm; q = 0 is horizontal along x. Link i has length l_i,
/// mass m_i, centre of mass l_ci from its joint and, about its centre, the
/// inertia I_i = m_i (3r² + l_i²)/12 about the y axis of a rod of radius r.
struct TwoLink {
    l1: f64,
    lc1: f64,
    lc2: f64,
    m1: f64,
    m2: f64,
    i1: f64,
    i2: f64,
    /// The drives' inertias, kg·m².
    armature: [f64; 2],
    g: f64,
    model: Model,
}

fn two_link() -> TwoLink {
    two_link_with_drives([0.0, 0.0])
}

/// The arm with a drive of inertia `armature[k]` (kg·m², reflected to the
/// joint) at each joint.
fn two_link_with_drives(armature: [f64; 2]) -> TwoLink {
    let (l1, l2, lc1, lc2, m1, m2, r) = (1.1, 0.8, 0.45, 0.5, 3.0, 1.7, 0.03);
    let rod = |m: f64, l: f64, com: f64| Inertia {
        mass: m,
        com: Vector3::new(com, 0.0, 0.0),
        rotational: Matrix3::from_diagonal(&Vector3::new(
            m * r * r / 2.0,
            m * (3.0 * r * r + l * l) / 12.0,
            m * (3.0 * r * r + l * l) / 12.0,
        )),
    };
    let hinge = |name: &str, parent: Option<&str>, x: f64, inertia: Inertia, armature: f64| JointDef {
        name: name.into(),
        kind: JointKind::Revolute,
        parent: parent.map(Into::into),
        screw: Screw::Axis { axis: -Vector3::y(), point: Vector3::new(x, 0.0, 0.0) },
        limits: limits(),
        inertia,
        armature,
    };
    let joints = vec![
        hinge("shoulder", None, 0.0, rod(m1, l1, lc1), armature[0]),
        hinge("elbow", Some("shoulder"), l1, rod(m2, l2, l1 + lc2), armature[1]),
    ];
    let model = build("planar 2-link", EARTH, joints);
    let inertia_y = |m: f64, l: f64| m * (3.0 * r * r + l * l) / 12.0;
    TwoLink { l1, lc1, lc2, m1, m2, i1: inertia_y(m1, l1), i2: inertia_y(m2, l2), armature, g: 9.81, model }
}

impl TwoLink {
    /// Spong, Hutchinson & Vidyasagar, Robot Modeling and Control, §7.4.
    fn mass_matrix(&self, q: [f64; 2]) -> DMatrix<f64> {
        let c2 = q[1].cos();
        let m22 = self.m2 * self.lc2 * self.lc2 + self.i2;
        let m12 = m22 + self.m2 * self.l1 * self.lc2 * c2;
        let m11 = self.m1 * self.lc1 * self.lc1
            + self.m2 * (self.l1 * self.l1 + self.lc2 * self.lc2 + 2.0 * self.l1 * self.lc2 * c2)
            + self.i1
            + self.i2;
        // Each drive turns with its own joint alone (its gyroscopic
        // coupling neglected, as Spong's §7.4 model of a geared drive does).
        let [a1, a2] = self.armature;
        DMatrix::from_row_slice(2, 2, &[m11 + a1, m12, m12, m22 + a2])
    }

    fn coriolis(&self, q: [f64; 2], qd: [f64; 2]) -> DVector<f64> {
        let h = -self.m2 * self.l1 * self.lc2 * q[1].sin();
        DVector::from_column_slice(&[h * (2.0 * qd[0] * qd[1] + qd[1] * qd[1]), -h * qd[0] * qd[0]])
    }

    fn gravity(&self, q: [f64; 2]) -> DVector<f64> {
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        let g2 = self.m2 * self.lc2 * self.g * c12;
        DVector::from_column_slice(&[(self.m1 * self.lc1 + self.m2 * self.l1) * self.g * c1 + g2, g2])
    }
}

const TWO_LINK_STATES: [([f64; 2], [f64; 2], [f64; 2]); 6] = [
    ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]),
    ([0.0, 0.0], [1.0, -0.5], [0.3, 0.2]),
    ([PI / 2.0, 0.0], [0.0, 1.3], [-1.0, 0.0]),
    ([0.4, -1.2], [0.7, 0.9], [0.5, -2.0]),
    ([-2.1, 2.5], [-1.5, 0.4], [0.0, 1.0]),
    ([3.0, -0.3], [2.0, -2.0], [1.2, 0.8]),
];

#[test]
fn planar_two_link_matches_closed_form() {
    for arm in [two_link(), two_link_with_drives([0.35, 0.08])] {
        check_two_link(&arm);
    }
}

fn check_two_link(arm: &TwoLink) {
    let model = &arm.model;
    for (q, qd, qdd) in TWO_LINK_STATES {
        let m = arm.mass_matrix(q);
        assert_relative_eq!(mass_matrix(model, &q), m, epsilon = 1e-12);
        assert_relative_eq!(gravity(model, &q), arm.gravity(q), epsilon = 1e-12);
        let h = arm.coriolis(q, qd) + arm.gravity(q);
        assert_relative_eq!(bias(model, &q, &qd), h, epsilon = 1e-12);
        let tau = m * DVector::from_column_slice(&qdd) + h;
        assert_relative_eq!(inverse_dynamics(model, &q, &qd, &qdd), tau, epsilon = 1e-12);
    }
}

/// A drive on a mimic follower reaches its leader's coordinate through the
/// coupling squared: the follower's model is the independent one reduced,
/// M = Sᵀ M_θ S and τ = Sᵀ τ_θ(θ, S q̇, S q̈), drives included.
#[test]
fn a_follower_s_drive_adds_to_its_leader_through_the_coupling() {
    let (multiplier, offset) = (-2.0, 0.3);
    let arm = two_link_with_drives([0.35, 0.08]);
    let mimic = MimicDef { joint: "elbow".into(), leader: "shoulder".into(), multiplier, offset };
    let coupled =
        definitions(&arm.model).into_iter().fold(ModelBuilder::new("coupled").gravity(EARTH), ModelBuilder::joint);
    let coupled = coupled.mimic(mimic).build().expect("valid model");
    let s = DVector::from_column_slice(&[1.0, multiplier]);
    for (q, qd, qdd) in TWO_LINK_STATES {
        let theta = [q[0], multiplier * q[0] + offset];
        let m = mass_matrix(&arm.model, &theta);
        assert_relative_eq!(mass_matrix(&coupled, &q[..1])[(0, 0)], s.dot(&(&m * &s)), epsilon = 1e-12);
        let tau = inverse_dynamics(&arm.model, &theta, &[qd[0], multiplier * qd[0]], &[qdd[0], multiplier * qdd[0]]);
        assert_relative_eq!(inverse_dynamics(&coupled, &q[..1], &qd[..1], &qdd[..1])[0], s.dot(&tau), epsilon = 1e-12);
    }
}

#[test]
fn horizontal_two_link_arm_needs_the_static_moment() {
    // Held level, the shoulder carries both links' weight times their lever
    // arms: a hand check that gravity points the right way.
    let arm = two_link();
    let g = gravity(&arm.model, &[0.0, 0.0]);
    let shoulder = arm.g * (arm.m1 * arm.lc1 + arm.m2 * (arm.l1 + arm.lc2));
    assert_relative_eq!(g[0], shoulder, max_relative = 1e-12);
    assert_relative_eq!(g[1], arm.g * arm.m2 * arm.lc2, max_relative = 1e-12);
    // Pointing straight up or down, no torque is needed.
    assert_relative_eq!(gravity(&arm.model, &[PI / 2.0, 0.0]).amax(), 0.0, epsilon = 1e-12);
    assert_relative_eq!(gravity(&arm.model, &[-PI / 2.0, 0.0]).amax(), 0.0, epsilon = 1e-12);
}

// ---------------------------------------------------------------- seed robot

#[test]
fn seed_robot_in_orbit_needs_no_torque_at_rest() {
    let zero = vec![0.0; 16];
    for u in [0.1, 0.35, 0.5, 0.8] {
        let q = seed_configuration(&[u; 16]);
        assert_eq!(gravity(&SEED, &q).amax(), 0.0);
        assert_eq!(bias(&SEED, &q, &zero).amax(), 0.0);
        assert_eq!(inverse_dynamics(&SEED, &q, &zero, &zero).amax(), 0.0);
    }
}

#[test]
fn seed_mass_matrix_is_block_sparse_between_branches() {
    // Branch 2 (joints 6–10) and branch 3 (11–15) share no link.
    let m = mass_matrix(&SEED, &seed_configuration(&[0.3; 16]));
    for (i, j) in (6..11).flat_map(|i| (11..16).map(move |j| (i, j))) {
        assert_eq!((m[(i, j)], m[(j, i)]), (0.0, 0.0), "M[{i}, {j}]");
    }
    assert!(m[(0, 15)].abs() > 0.0 && m[(5, 10)].abs() > 0.0, "the trunk couples to both branches");
}

proptest! {
    #![proptest_config(reproducible(100, 0x00d1_a3c5))]

    #[test]
    fn seed_mass_matrix_is_symmetric_positive_definite(u in vec(0.0..1.0f64, 16)) {
        check_symmetric_positive_definite(&SEED, &seed_configuration(&u));
    }

    #[test]
    fn seed_mass_matrix_is_the_qdd_jacobian_of_rnea((q, qd, qdd) in seed_state()) {
        check_mass_matrix_is_rnea_slope(&SEED_ON_EARTH, &q, &qd, &qdd);
    }

    #[test]
    fn seed_mass_matrix_is_the_sum_over_links(u in vec(0.0..1.0f64, 16)) {
        check_mass_matrix_is_sum_over_links(&SEED, &seed_configuration(&u));
    }

    #[test]
    fn seed_one_pass_is_the_two_calls((q, qd, _qdd) in seed_state()) {
        check_one_pass_is_the_two_calls(&SEED_ON_EARTH, &q, &qd);
    }

    #[test]
    fn seed_bias_at_rest_is_gravity((q, qd, _qdd) in seed_state()) {
        check_bias_at_rest_is_gravity(&SEED_ON_EARTH, &q, &qd);
    }

    #[test]
    fn seed_coriolis_matches_lagrange((q, qd, _qdd) in seed_state()) {
        check_coriolis_matches_lagrange(&SEED, &q, &qd);
    }

    #[test]
    fn seed_gravity_is_the_potential_gradient(u in vec(0.0..1.0f64, 16)) {
        check_gravity_is_potential_gradient(&SEED_ON_EARTH, &seed_configuration(&u));
    }

    #[test]
    fn seed_power_balance((q, qd, qdd) in seed_state()) {
        check_power_balance(&SEED, &q, &qd, &qdd);
        check_power_balance(&SEED_ON_EARTH, &q, &qd, &qdd);
    }
}

// ---------------------------------------------------------------- random trees

proptest! {
    #![proptest_config(reproducible(100, 0x00d1_a3c5))]

    #[test]
    fn random_tree_mass_matrix_is_symmetric_positive_definite(tree in random_tree()) {
        check_symmetric_positive_definite(&tree.model, &tree.q);
    }

    #[test]
    fn random_tree_mass_matrix_is_the_qdd_jacobian_of_rnea(tree in random_tree()) {
        check_mass_matrix_is_rnea_slope(&tree.model, &tree.q, &tree.qd, &tree.qdd);
    }

    #[test]
    fn random_tree_mass_matrix_is_the_sum_over_links(tree in random_tree()) {
        check_mass_matrix_is_sum_over_links(&tree.model, &tree.q);
    }

    #[test]
    fn random_tree_one_pass_is_the_two_calls(tree in random_tree()) {
        check_one_pass_is_the_two_calls(&tree.model, &tree.q, &tree.qd);
    }

    #[test]
    fn random_tree_bias_at_rest_is_gravity(tree in random_tree()) {
        check_bias_at_rest_is_gravity(&tree.model, &tree.q, &tree.qd);
    }

    #[test]
    fn random_tree_coriolis_matches_lagrange(tree in random_tree()) {
        check_coriolis_matches_lagrange(&tree.model, &tree.q, &tree.qd);
    }

    #[test]
    fn random_tree_gravity_is_the_potential_gradient(tree in random_tree()) {
        check_gravity_is_potential_gradient(&tree.model, &tree.q);
    }

    #[test]
    fn random_tree_power_balance(tree in random_tree()) {
        check_power_balance(&tree.model, &tree.q, &tree.qd, &tree.qdd);
    }
}

// ---------------------------------------------------------------- workspace reuse and shape checks

#[test]
fn one_workspace_serves_every_algorithm_in_any_order() {
    let model = &*SEED_ON_EARTH;
    let mut data = DynData::new(model);
    let (q1, q2) = (seed_configuration(&[0.2; 16]), seed_configuration(&[0.7; 16]));
    let (qd, qdd) = (vec![0.4; 16], vec![-0.3; 16]);
    let mut m = DMatrix::zeros(16, 16);
    let mut tau = vec![0.0; 16];
    // Dirty the workspace at q1, then compute at q2: results must not depend
    // on what was there.
    inverse_dynamics_into(model, &mut data, &q1, &qd, &qdd, &mut tau);
    mass_matrix_into(model, &mut data, &q1, &mut m);
    mass_matrix_into(model, &mut data, &q2, &mut m);
    assert_eq!(m, mass_matrix(model, &q2));
    inverse_dynamics_into(model, &mut data, &q2, &qd, &qdd, &mut tau);
    assert_eq!(tau.as_slice(), inverse_dynamics(model, &q2, &qd, &qdd).as_slice());
    gravity_into(model, &mut data, &q2, &mut tau);
    assert_eq!(tau.as_slice(), gravity(model, &q2).as_slice());
    assert_relative_eq!(
        data.kinematics().joint_prefix(JointId::new(15)).to_matrix(),
        kin(model, &q2).joint_prefix(JointId::new(15)).to_matrix()
    );
    let expected =
        moved_spatial_inertia(&model.joint(JointId::new(15)).inertia, kin(model, &q2).joint_prefix(JointId::new(15)));
    assert_eq!(data.link_inertia(JointId::new(15)), &expected);
}

#[test]
#[should_panic(expected = "qd has 15 entries")]
fn short_velocity_is_refused() {
    let mut tau = vec![0.0; 16];
    inverse_dynamics_into(&SEED, &mut DynData::new(&SEED), &[0.0; 16], &[0.0; 15], &[0.0; 16], &mut tau);
}

#[test]
#[should_panic(expected = "mass matrix must be 16 × 16")]
fn wrong_mass_matrix_shape_is_refused() {
    let mut m = DMatrix::zeros(16, 15);
    mass_matrix_into(&SEED, &mut DynData::new(&SEED), &[0.0; 16], &mut m);
}
