//! Frame Jacobians: spatial (V^s = ġ g⁻¹), body (V^b = g⁻¹ ġ) and the linear
//! velocity of the frame origin.

use nalgebra::{Matrix3xX, Matrix6xX};

use super::KinData;
use crate::model::{FrameId, Model};

/// Writes the spatial Jacobian of `frame` into `out` (6 × nq): column j is
/// the current twist of joint j when j supports the frame, zero otherwise;
/// plus multiplier × twist of each mimic follower of j on the frame's path.
#[track_caller]
pub fn spatial_jacobian_into(model: &Model, data: &KinData, frame: FrameId, out: &mut Matrix6xX<f64>) {
    assert_eq!(out.ncols(), model.nq(), "Jacobian needs {} columns", model.nq());
    out.fill(0.0);
    for &j in model.path(frame) {
        let c = model.coordinate(j);
        let mut col = out.column_mut(c.variable.index());
        col += data.joint_twist[j.index()] * c.multiplier;
    }
}

/// Writes the body Jacobian of `frame` into `out`: Ad(g⁻¹) times the spatial.
#[track_caller]
pub fn body_jacobian_into(model: &Model, data: &KinData, frame: FrameId, out: &mut Matrix6xX<f64>) {
    assert_eq!(out.ncols(), model.nq(), "Jacobian needs {} columns", model.nq());
    out.fill(0.0);
    let ginv = data.frame_pose[frame.index()].inverse();
    for &j in model.path(frame) {
        let c = model.coordinate(j);
        let mut col = out.column_mut(c.variable.index());
        col += ginv.act_twist(&data.joint_twist[j.index()]) * c.multiplier;
    }
}

/// Writes the Jacobian of the frame origin's linear velocity (3 × nq):
/// ṗ = v + ω × p for each joint twist (v, ω).
#[track_caller]
pub fn point_jacobian_into(model: &Model, data: &KinData, frame: FrameId, out: &mut Matrix3xX<f64>) {
    assert_eq!(out.ncols(), model.nq(), "Jacobian needs {} columns", model.nq());
    out.fill(0.0);
    let p = data.frame_pose[frame.index()].translation;
    for &j in model.path(frame) {
        let t = &data.joint_twist[j.index()];
        let c = model.coordinate(j);
        let mut col = out.column_mut(c.variable.index());
        col += (t.fixed_rows::<3>(0) + t.fixed_rows::<3>(3).cross(&p)) * c.multiplier;
    }
}
