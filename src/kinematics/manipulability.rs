//! Yoshikawa's manipulability w = sqrt(det(J Jᵀ)) of a frame and its analytic
//! gradient from the product of exponentials.
//!
//! The spatial and body Jacobians give the same w (Ad has determinant 1), so
//! the spatial one is used: its column i depends on θ_k only when k comes
//! before i on the frame's path, through the Lie bracket
//! ∂J_i/∂θ_k = [J_k, J_i]. With A = J Jᵀ, ∂w/∂θ_k = w · tr(A⁻¹ ∂J/∂θ_k Jᵀ)
//! = w · Σ_{i after k} (A⁻¹ J_i) · [J_k, J_i].

use nalgebra::Matrix6;

use super::KinData;
use crate::math::{bracket, Twist};
use crate::model::{FrameId, JointId, Model};

/// A = J Jᵀ below this (relative to its scale) counts as singular.
const SINGULAR_TOL: f64 = 1e-14;

/// Manipulability of `frame` at the last forward kinematics; 0 when the
/// frame's Jacobian has rank below 6.
pub fn manipulability(model: &Model, data: &KinData, frame: FrameId) -> f64 {
    let a = gram(model, data, frame);
    a.determinant().max(0.0).sqrt()
}

/// Returns the manipulability of `frame` and writes its gradient with respect
/// to q into `grad` (length nq; zero off the frame's path). At a singular
/// configuration (w = 0) the gradient is not defined and zero is written.
#[track_caller]
pub fn manipulability_gradient_into(model: &Model, data: &KinData, frame: FrameId, grad: &mut [f64]) -> f64 {
    assert_eq!(grad.len(), model.nq(), "gradient needs {} entries", model.nq());
    grad.fill(0.0);
    let a = gram(model, data, frame);
    let scale = a.trace().max(f64::MIN_POSITIVE);
    let det = a.determinant();
    if det <= (SINGULAR_TOL * scale).powi(6) {
        return 0.0;
    }
    let Some(chol) = a.cholesky() else { return 0.0 };
    let w = det.sqrt();
    // With mimic followers column a is Σ m_i J_i over the path's joints i
    // of variable a, and ∂J_i/∂q_b = Σ m_k [J_k, J_i] over those k of b.
    let path = model.path(frame);
    for (pi, &i) in path.iter().enumerate() {
        let ci = model.coordinate(i);
        let ji = &data.joint_twist[i.index()];
        let bi: Twist = chol.solve(&column(model, data, frame, ci.variable));
        for &k in &path[..pi] {
            let ck = model.coordinate(k);
            grad[ck.variable.index()] +=
                w * ci.multiplier * ck.multiplier * bi.dot(&bracket(&data.joint_twist[k.index()], ji));
        }
    }
    w
}

/// Column `variable` of the frame's spatial Jacobian.
fn column(model: &Model, data: &KinData, frame: FrameId, variable: JointId) -> Twist {
    // Without followers it is the variable's own twist: no walk of the path
    // per column (the Gram matrix and the gradient take every column).
    if model.followers().is_empty() {
        return data.joint_twist[variable.index()];
    }
    let mut col = Twist::zeros();
    for &j in model.path(frame) {
        let c = model.coordinate(j);
        if c.variable == variable {
            col += data.joint_twist[j.index()] * c.multiplier;
        }
    }
    col
}

fn gram(model: &Model, data: &KinData, frame: FrameId) -> Matrix6<f64> {
    let mut a = Matrix6::zeros();
    for &j in model.supports(frame) {
        let t = column(model, data, frame, j);
        a += t * t.transpose();
    }
    a
}
