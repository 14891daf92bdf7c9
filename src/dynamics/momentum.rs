//! The robot's spatial momentum and centre of mass, and their Jacobians.
//!
//! The spatial momentum about the space origin is h = Σ I_l V_l over the
//! links (linear momentum, then angular momentum about the origin), and it
//! is linear in the joint rates: h = A(q) q̇. Column k of A sums I^c_j ξ_j
//! over the joints j that variable k moves (times the mimic multiplier),
//! where I^c_j is the composite inertia of the subtree joint j carries and
//! ξ_j its current twist: the same composite inertias as the CRBA's. The
//! linear part of h is m ċ, so the centre of mass's Jacobian is A's first
//! three rows over the total mass.
//!
//! With no external force (a free-floating robot in orbit, its base among
//! the variables) h is conserved: A(q) q̇ = h₀ is the constraint that
//! Umetani and Yoshida's generalized Jacobian solves for the base motion.

use nalgebra::{Matrix6, Matrix6xX, Vector3};

use super::{compose, place_inertias};
use crate::kinematics::KinData;
use crate::model::{JointId, Model};

/// The centre-of-mass and momentum workspace, sized once from the model;
/// nothing allocates after [`Momentum::new`].
#[derive(Clone, Debug)]
pub struct Momentum {
    /// Per joint: the spatial inertia of the subtree it carries.
    composite: Vec<Matrix6<f64>>,
    /// A(q), 6 × nq.
    matrix: Matrix6xX<f64>,
    /// Σ m_l (kg).
    mass: f64,
    /// Per variable: does it move some mass (a non-zero column of A)?
    moves_mass: Vec<bool>,
}

impl Momentum {
    /// A workspace for `model`.
    pub fn new(model: &Model) -> Self {
        let joints = model.tree_joints();
        let mut moves_mass = vec![false; model.nq()];
        for k in model.tree_joint_ids().filter(|&k| model.joint(k).inertia.mass > 0.0) {
            let mut at = Some(k);
            while let Some(j) = at {
                moves_mass[model.coordinate(j).variable.index()] = true;
                at = model.joint(j).parent;
            }
        }
        Self {
            composite: vec![Matrix6::zeros(); joints.len()],
            matrix: Matrix6xX::zeros(model.nq()),
            mass: joints.iter().map(|j| j.inertia.mass).sum(),
            moves_mass,
        }
    }

    /// Does variable `k` move some mass, so that its column of A can be
    /// non-zero?
    pub fn moves_mass(&self, k: JointId) -> bool {
        self.moves_mass[k.index()]
    }

    /// The total mass of the links (kg); the base of a fixed-base model is
    /// not a link.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Computes A(q) at the configuration of `kin` (forward kinematics must
    /// be current), readable through [`matrix`](Self::matrix).
    pub fn update(&mut self, model: &Model, kin: &KinData) {
        place_inertias(model, kin, &mut self.composite);
        compose(model, &mut self.composite);
        self.matrix.fill(0.0);
        for (j, composite) in model.tree_joint_ids().zip(&self.composite) {
            let c = model.coordinate(j);
            let column = composite * kin.joint_twist(j) * c.multiplier;
            let mut out = self.matrix.column_mut(c.variable.index());
            out += column;
        }
    }

    /// A(q) of the last [`update`](Self::update): h = A q̇, 6 × nq, (linear,
    /// angular about the space origin).
    pub fn matrix(&self) -> &Matrix6xX<f64> {
        &self.matrix
    }
}

/// The centre of mass of the links at the configuration of `kin`, in the
/// space frame (m); `None` for a massless model.
pub fn center_of_mass(model: &Model, kin: &KinData) -> Option<Vector3<f64>> {
    let mut mass = 0.0;
    let mut moment = Vector3::zeros();
    for (j, joint) in model.tree_joint_ids().zip(model.tree_joints()) {
        mass += joint.inertia.mass;
        moment += kin.joint_prefix(j).transform_point(&joint.inertia.com) * joint.inertia.mass;
    }
    (mass > 0.0).then(|| moment / mass)
}
