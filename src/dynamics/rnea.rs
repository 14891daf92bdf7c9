//! Inverse dynamics by the recursive Newton–Euler algorithm.

use super::{ad_transpose, check_len, place_links, DynData};
use crate::math::{bracket, Twist};
use crate::model::Model;

/// Writes the joint torques (forces for prismatic joints)
/// τ = M(q) q̈ + C(q, q̇) q̇ + g(q) that produce the acceleration `qdd` at
/// configuration `q` and velocity `qd` under the model's gravity.
///
/// Recursive Newton–Euler in spatial coordinates. Forward pass, parent
/// before child: V_j = V_parent + S_j q̇_j and
/// A_j = A_parent + S_j q̈_j + [V_j, S_j q̇_j] (the second-order term is the
/// rate of change of the moving joint twist), starting from the base
/// acceleration (−g, 0) so that gravity enters as an upward acceleration of
/// the base; each link's net wrench is F_j = I_j A_j − ad_{V_j}ᵀ I_j V_j,
/// the rate of change of its spatial momentum. Backward pass: each link's
/// wrench is added into its parent's, and τ_j = S_jᵀ F_j + I_a,j q̈_j (the
/// joint's armature). Also refreshes the
/// forward kinematics in `data`.
///
/// # Panics
/// If `q`, `qd`, `qdd` or `tau` does not have `model.nq()` entries
/// (programmer errors), or if `data` was made for a model with fewer joints.
/// Any finite inputs are valid.
#[track_caller]
pub fn inverse_dynamics_into(model: &Model, data: &mut DynData, q: &[f64], qd: &[f64], qdd: &[f64], tau: &mut [f64]) {
    check_len(model, q, "q");
    check_len(model, qd, "qd");
    check_len(model, qdd, "qdd");
    check_len(model, tau, "tau");
    place_links(model, data, q);
    newton_euler(model, data, Some(qd), Some(qdd), tau);
}

/// Writes the bias forces h(q, q̇) = C(q, q̇) q̇ + g(q) into `out`: the
/// torques that hold the joints at zero acceleration, so that
/// M(q) q̈ = τ − h(q, q̇). RNEA with q̈ = 0.
///
/// # Panics
/// If `q`, `qd` or `out` does not have `model.nq()` entries, or if `data`
/// was made for a model with fewer joints. Any finite inputs are valid.
#[track_caller]
pub fn bias_into(model: &Model, data: &mut DynData, q: &[f64], qd: &[f64], out: &mut [f64]) {
    check_len(model, q, "q");
    check_len(model, qd, "qd");
    check_len(model, out, "out");
    place_links(model, data, q);
    newton_euler(model, data, Some(qd), None, out);
}

/// Writes the gravity torques g(q) into `out`: the torques that hold the
/// robot still at `q`; zero for a model without gravity. RNEA with
/// q̇ = q̈ = 0.
///
/// # Panics
/// If `q` or `out` does not have `model.nq()` entries, or if `data` was made
/// for a model with fewer joints. Any finite `q` is valid.
#[track_caller]
pub fn gravity_into(model: &Model, data: &mut DynData, q: &[f64], out: &mut [f64]) {
    check_len(model, q, "q");
    check_len(model, out, "out");
    place_links(model, data, q);
    newton_euler(model, data, None, None, out);
}

/// RNEA on the links `place_links` left in `data`; `None` stands for a zero
/// velocity or acceleration, so the bias and gravity terms need no
/// zero-filled buffer. A joint moves at θ̇ = multiplier · q̇[variable] (a
/// follower with its variable) and its torque adds to its variable's times
/// the multiplier (h_q = Sᵀ h_θ).
pub(super) fn newton_euler(
    model: &Model,
    data: &mut DynData,
    qd: Option<&[f64]>,
    qdd: Option<&[f64]>,
    tau: &mut [f64],
) {
    let g = model.gravity();
    let base_acceleration = Twist::new(-g.x, -g.y, -g.z, 0.0, 0.0, 0.0);
    let joints = model.tree_joints();
    let order = model.tree_order();
    for &id in order {
        let j = id.index();
        let joint = &joints[j];
        let c = model.coordinate(id);
        let s = data.kin.joint_twist[j];
        let (v_parent, a_parent) = match joint.parent {
            None => (Twist::zeros(), base_acceleration),
            Some(p) => (data.velocity[p.index()], data.acceleration[p.index()]),
        };
        let rate = qd.map_or(0.0, |qd| c.multiplier * qd[c.variable.index()]);
        let v = v_parent + s * rate;
        let mut a = a_parent + bracket(&v, &(s * rate));
        if let Some(qdd) = qdd {
            a += s * (c.multiplier * qdd[c.variable.index()]);
        }
        let inertia = data.inertia[j];
        data.velocity[j] = v;
        data.acceleration[j] = a;
        data.wrench[j] = inertia * a - ad_transpose(&v, &(inertia * v));
    }
    tau.fill(0.0);
    for &id in order.iter().rev() {
        let j = id.index();
        let f = data.wrench[j];
        let c = model.coordinate(id);
        // The drive's own inertia turns with the joint alone: I_a θ̈_j.
        let drive = qdd.map_or(0.0, |qdd| joints[j].armature * c.multiplier * qdd[c.variable.index()]);
        tau[c.variable.index()] += c.multiplier * (data.kin.joint_twist[j].dot(&f) + drive);
        if let Some(p) = joints[j].parent {
            data.wrench[p.index()] += f;
        }
    }
}
