//! Rigid-body dynamics of the tree in spatial coordinates: the joint-space
//! mass matrix M(q) by the composite-rigid-body algorithm and the inverse
//! dynamics τ = M(q) q̈ + C(q, q̇) q̇ + g(q) by recursive Newton–Euler.
//!
//! Everything lives in the space frame, as the joint twists do: a link's
//! velocity is the spatial twist V = ġ g⁻¹ = (v, ω), its spatial inertia I
//! (6×6, (v, ω) order) maps V to the momentum (linear, angular about the
//! space origin), and a wrench is (f, n), force and moment about the origin,
//! dual to (v, ω) so that power is Fᵀ V. Working in one frame means no
//! transform between parent and child: subtree quantities simply add.
//!
//! A model with mimic followers has the dynamics of its reduced coordinates:
//! with θ = S q + offset (S holds the multipliers), M_q = Sᵀ M_θ S and
//! h_q = Sᵀ h_θ, where the tree's algorithms run at θ̇ = S q̇, θ̈ = S q̈. Both
//! sums are taken as the tree's entries are made, so no θ-sized matrix is
//! stored.
//!
//! The algorithms run [`forward_kinematics`] on
//! the [`KinData`] inside [`DynData`] themselves, so each call needs only q;
//! [`mass_matrix_and_bias_into`] runs it once for both. Nothing here
//! allocates after [`DynData::new`].
//!
//! # Example
//! ```
//! use nalgebra::{DMatrix, Matrix3, Vector3};
//! use trident::dynamics::{gravity_into, mass_matrix_into, DynData};
//! use trident::{Inertia, JointDef, JointKind, Limits, ModelBuilder, Screw};
//!
//! // A 1 kg point-like mass 1 m out on a horizontal axis, under gravity.
//! let model = ModelBuilder::new("pendulum")
//!     .gravity(Vector3::new(0.0, 0.0, -9.81))
//!     .joint(JointDef {
//!         name: "hinge".into(),
//!         kind: JointKind::Revolute,
//!         parent: None,
//!         screw: Screw::Axis { axis: -Vector3::y(), point: Vector3::zeros() },
//!         limits: Limits { lower: -3.0, upper: 3.0, velocity: 1.0, acceleration: None },
//!         inertia: Inertia { mass: 1.0, com: Vector3::x(), rotational: Matrix3::identity() * 1e-6 },
//!         armature: 0.0,
//!     })
//!     .build()?;
//! let mut data = DynData::new(&model);
//! let mut m = DMatrix::zeros(1, 1);
//! mass_matrix_into(&model, &mut data, &[0.0], &mut m);
//! assert!((m[(0, 0)] - (1.0 + 1e-6)).abs() < 1e-12); // m l² + I
//! let mut g = [0.0];
//! gravity_into(&model, &mut data, &[0.0], &mut g);
//! assert!((g[0] - 9.81).abs() < 1e-12); // holding the arm level takes m g l
//! # Ok::<(), trident::ModelError>(())
//! ```

mod crba;
mod momentum;
mod rnea;

pub use crba::mass_matrix_into;
pub use momentum::{center_of_mass, Momentum};
pub use rnea::{bias_into, gravity_into, inverse_dynamics_into};

use nalgebra::{DMatrix, Matrix3, Matrix6, Vector6};

use crate::kinematics::{forward_kinematics, KinData};
use crate::math::{so3, Se3, Twist};
use crate::model::{Inertia, JointId, Model};

/// A wrench (f, n): force, then moment about the space origin; the dual of a
/// [`Twist`] (v, ω).
pub type Wrench = Vector6<f64>;

/// Workspace of the dynamics algorithms, sized once from the model.
#[derive(Clone, Debug)]
pub struct DynData {
    pub(crate) kin: KinData,
    /// Per link: its spatial inertia at the configuration of the last call.
    pub(crate) inertia: Vec<Matrix6<f64>>,
    /// Per link: the spatial inertia of the subtree it carries (CRBA).
    pub(crate) composite: Vec<Matrix6<f64>>,
    /// Per link: spatial velocity and acceleration (RNEA forward pass).
    pub(crate) velocity: Vec<Twist>,
    pub(crate) acceleration: Vec<Twist>,
    /// Per link: the wrench its joint transmits to the subtree (RNEA).
    pub(crate) wrench: Vec<Wrench>,
}

impl DynData {
    /// A workspace sized for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.tree_joints().len();
        Self {
            kin: KinData::new(model),
            inertia: vec![Matrix6::zeros(); n],
            composite: vec![Matrix6::zeros(); n],
            velocity: vec![Twist::zeros(); n],
            acceleration: vec![Twist::zeros(); n],
            wrench: vec![Wrench::zeros(); n],
        }
    }

    /// The kinematics of the configuration of the last dynamics call.
    pub fn kinematics(&self) -> &KinData {
        &self.kin
    }

    /// Spatial inertia of link `j` (the link joint `j` moves) at the
    /// configuration of the last dynamics call.
    pub fn link_inertia(&self, j: JointId) -> &Matrix6<f64> {
        &self.inertia[j.index()]
    }
}

/// Writes M(q) into `m` and the bias forces h(q, q̇) into `bias`, as
/// [`mass_matrix_into`] and [`bias_into`] do, from one forward-kinematics
/// pass and one placing of the link inertias: what a controller needs every
/// step.
///
/// # Panics
/// As those two functions.
#[track_caller]
pub fn mass_matrix_and_bias_into(
    model: &Model,
    data: &mut DynData,
    q: &[f64],
    qd: &[f64],
    m: &mut DMatrix<f64>,
    bias: &mut [f64],
) {
    let n = model.nq();
    check_len(model, q, "q");
    check_len(model, qd, "qd");
    check_len(model, bias, "bias");
    assert_eq!(m.shape(), (n, n), "the mass matrix must be {n} × {n}");
    place_links(model, data, q);
    crba::composite_rigid_body(model, data, m);
    rnea::newton_euler(model, data, Some(qd), None, bias);
}

/// Forward kinematics at `q`, then each link's spatial inertia where it now
/// is: what both algorithms start from.
fn place_links(model: &Model, data: &mut DynData, q: &[f64]) {
    forward_kinematics(model, &mut data.kin, q);
    place_inertias(model, &data.kin, &mut data.inertia);
}

/// Each link's spatial inertia where `kin` has its joint, into `out`.
fn place_inertias(model: &Model, kin: &KinData, out: &mut [Matrix6<f64>]) {
    for (j, joint) in model.tree_joints().iter().enumerate() {
        out[j] = moved_spatial_inertia(&joint.inertia, &kin.joint_prefix[j]);
    }
}

/// Turns each link's spatial inertia in `links` into that of the subtree
/// its joint carries: children come after parents, so a reverse sweep
/// completes each subtree before it is added to its parent.
fn compose(model: &Model, links: &mut [Matrix6<f64>]) {
    let joints = model.tree_joints();
    for &j in model.tree_order().iter().rev() {
        if let Some(p) = joints[j.index()].parent {
            let child = links[j.index()];
            links[p.index()] += child;
        }
    }
}

#[track_caller]
fn check_len(model: &Model, x: &[f64], what: &str) {
    assert_eq!(x.len(), model.nq(), "{what} has {} entries, the model {} joints", x.len(), model.nq());
}

/// The 6×6 spatial inertia, (v, ω) order, of a body with the given inertia
/// (centre of mass and rotational inertia in the frame the twist is written
/// in): for V = (v, ω) the momentum is (m v − m ĉ ω, m ĉ v + (I_c − m ĉ ĉ) ω),
/// linear momentum and angular momentum about the origin.
pub fn spatial_inertia(inertia: &Inertia) -> Matrix6<f64> {
    let m = inertia.mass;
    let c = so3::hat(&inertia.com);
    let mc = c * m;
    let mut out = Matrix6::zeros();
    out.fixed_view_mut::<3, 3>(0, 0).copy_from(&(Matrix3::identity() * m));
    out.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-mc));
    out.fixed_view_mut::<3, 3>(3, 0).copy_from(&mc);
    out.fixed_view_mut::<3, 3>(3, 3).copy_from(&(inertia.rotational - mc * c));
    out
}

/// The spatial inertia of a body, given at the zero configuration, after the
/// rigid motion `g`: Ad_g⁻ᵀ I(0) Ad_g⁻¹, computed by moving the centre of
/// mass to g·c and rotating the inertia tensor to R I_c Rᵀ.
pub fn moved_spatial_inertia(inertia: &Inertia, g: &Se3) -> Matrix6<f64> {
    let r = &g.rotation;
    spatial_inertia(&Inertia {
        mass: inertia.mass,
        com: g.transform_point(&inertia.com),
        rotational: r * inertia.rotational * r.transpose(),
    })
}

/// ad_Vᵀ F: the coadjoint of a twist acting on a wrench. With V = (v, ω) and
/// F = (f, n), ad_V = [ω̂ v̂; 0 ω̂], so ad_Vᵀ F = (−ω × f, −v × f − ω × n).
fn ad_transpose(v: &Twist, f: &Wrench) -> Wrench {
    let (lin, ang) = (v.fixed_rows::<3>(0), v.fixed_rows::<3>(3));
    let (force, moment) = (f.fixed_rows::<3>(0), f.fixed_rows::<3>(3));
    let a = -ang.cross(&force);
    let b = -lin.cross(&force) - ang.cross(&moment);
    Wrench::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::ad;
    use approx::assert_relative_eq;

    #[test]
    fn ad_transpose_is_the_transpose_of_ad() {
        let v = Twist::new(0.3, -0.7, 0.2, 0.5, 0.1, -0.9);
        let f = Wrench::new(-0.4, 0.8, 0.6, 0.2, -0.3, 0.7);
        assert_relative_eq!(ad_transpose(&v, &f), ad(&v).transpose() * f, epsilon = 1e-14);
    }
}
