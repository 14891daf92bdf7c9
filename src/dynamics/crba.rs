//! The joint-space mass matrix by the composite-rigid-body algorithm.

use nalgebra::DMatrix;

use super::{compose, place_links, DynData};
use crate::model::Model;

/// Writes the joint-space mass matrix M(q) into `m` (nq × nq), so that the
/// kinetic energy is ½ q̇ᵀ M q̇.
///
/// Composite-rigid-body algorithm in spatial coordinates: the composite
/// inertia I^c_j of the subtree carried by joint j is the sum of its links'
/// spatial inertias, and M_ij = S_iᵀ I^c_j S_j for i an ancestor of j or
/// i = j; entries between joints on different branches are zero; each
/// joint's armature adds to its diagonal entry. The matrix is filled
/// symmetrically. Also refreshes the forward kinematics in `data`.
///
/// M is symmetric positive semi-definite for any model, and positive definite
/// when every joint moves some inertia it can excite (a massless link at the
/// tip of a branch gives a zero row).
///
/// # Panics
/// If `q.len() != model.nq()` or `m` is not nq × nq (programmer errors), or
/// if `data` was made for a model with fewer joints. Any finite `q` is valid.
#[track_caller]
pub fn mass_matrix_into(model: &Model, data: &mut DynData, q: &[f64], m: &mut DMatrix<f64>) {
    let n = model.nq();
    assert_eq!(q.len(), n, "q has {} entries, the model {} joints", q.len(), n);
    assert_eq!(m.shape(), (n, n), "the mass matrix must be {n} × {n}");
    place_links(model, data, q);
    composite_rigid_body(model, data, m);
}

/// CRBA on the links `place_links` left in `data`. Each entry M_θ[i, j] of
/// the tree's joints goes to the reduced M_q[a, b] of their variables a, b
/// times both multipliers (M_q = Sᵀ M_θ S); without followers a = i, b = j.
pub(super) fn composite_rigid_body(model: &Model, data: &mut DynData, m: &mut DMatrix<f64>) {
    let joints = model.tree_joints();
    let n = joints.len();
    data.composite[..n].copy_from_slice(&data.inertia[..n]);
    compose(model, &mut data.composite[..n]);
    m.fill(0.0);
    for id in model.tree_joint_ids() {
        let j = id.index();
        let cj = model.coordinate(id);
        let force = data.composite[j] * data.kin.joint_twist[j];
        let mut ancestor = Some(id);
        while let Some(i) = ancestor {
            let ci = model.coordinate(i);
            let mij = data.kin.joint_twist[i.index()].dot(&force) * ci.multiplier * cj.multiplier;
            let (a, b) = (ci.variable.index(), cj.variable.index());
            m[(a, b)] += mij;
            // M_θ[j, i], the other half of the symmetric pair.
            if i != id {
                m[(b, a)] += mij;
            }
            ancestor = joints[i.index()].parent;
        }
        // The drive's own inertia, I_a θ̇_j², in the variable's coordinate.
        let v = cj.variable.index();
        m[(v, v)] += joints[j].armature * cj.multiplier * cj.multiplier;
    }
}
