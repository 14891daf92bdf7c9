//! Position-level inverse kinematics for planners: find q within the joint
//! limits at which frames reach target poses.
//!
//! Levenberg–Marquardt on the stacked error e = (p_d − p, log(R_d Rᵀ)) of each
//! frame, with the frame-origin point Jacobian for the position rows and the
//! angular rows of the spatial Jacobian for the orientation, which is the
//! error's exact Jacobian as e → 0, so convergence is quadratic near a
//! solution. (The translation of log(g_d g⁻¹) would weigh rotation errors by
//! the distance from the space origin and slow the solve far from it.) Steps are clamped to the limits, and joints held
//! at a limit by the step drop out of the next solve.

use nalgebra::{DMatrix, DVector};

use crate::kinematics::{forward_kinematics, KinData};
use crate::math::{so3, Se3};
use crate::model::{FrameId, Model};

/// A pose one frame should reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseTarget {
    /// The frame to place.
    pub frame: FrameId,
    /// Its desired pose in the space frame.
    pub pose: Se3,
}

/// Settings of [`solve_pose`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSettings {
    /// Iteration budget. Default 500.
    pub max_iterations: usize,
    /// Converged when every frame is within this position error (m) and
    /// orientation error (rad). Default 1e-10.
    pub tolerance: f64,
    /// Initial Levenberg–Marquardt damping. Default 1e-3.
    pub damping: f64,
    /// When a solve stalls, start again this many times from the seed
    /// perturbed by a fixed pseudo-random sequence (a symmetric seed, such as
    /// the zero configuration, can hold the solve at a saddle). Default 8.
    pub restarts: usize,
}

impl Default for IkSettings {
    fn default() -> Self {
        Self { max_iterations: 500, tolerance: 1e-10, damping: 1e-3, restarts: 8 }
    }
}

/// How [`solve_pose`] ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IkStatus {
    /// Every target is met within [`IkSettings::tolerance`].
    Converged,
    /// No step lowers the error any more: the pose is out of reach from this
    /// seed (unreachable, or blocked by the joint limits).
    Stalled,
    /// The iteration budget ran out before convergence (of the best attempt).
    MaxIterations,
    /// The seed or a target was not finite, the seed had the wrong length,
    /// or a target named a frame the model does not have or one frame twice.
    InvalidInput,
}

impl IkStatus {
    /// `"converged"`, `"stalled"`, `"max_iterations"` or `"invalid_input"`.
    pub fn as_str(self) -> &'static str {
        match self {
            IkStatus::Converged => "converged",
            IkStatus::Stalled => "stalled",
            IkStatus::MaxIterations => "max_iterations",
            IkStatus::InvalidInput => "invalid_input",
        }
    }
}

/// The result of [`solve_pose`]: the best attempt over the restarts.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    /// Joint positions (rad, m), within the limits; the seed as given on
    /// invalid input.
    pub q: Vec<f64>,
    /// How the solve ended.
    pub status: IkStatus,
    /// The largest position (m) or orientation (rad) error over the targets.
    pub residual: f64,
    /// Iterations summed over the first solve and every restart.
    pub iterations: usize,
}

/// Solves for q from `seed` (clamped into the limits first). The result is
/// deterministic: restarts use a fixed sequence.
pub fn solve_pose(model: &Model, targets: &[PoseTarget], seed: &[f64], settings: &IkSettings) -> IkSolution {
    let n = model.nq();
    let finite = |g: &Se3| g.rotation.iter().chain(g.translation.iter()).all(|x| x.is_finite());
    let frames_ok = targets
        .iter()
        .enumerate()
        .all(|(i, t)| t.frame.index() < model.frames().len() && targets[..i].iter().all(|u| u.frame != t.frame));
    if seed.len() != n || !seed.iter().all(|x| x.is_finite()) || !targets.iter().all(|t| finite(&t.pose)) || !frames_ok
    {
        return IkSolution { q: seed.to_vec(), status: IkStatus::InvalidInput, residual: f64::INFINITY, iterations: 0 };
    }
    let mut best = solve_from(model, targets, seed, settings);
    let mut iterations = best.iterations;
    let mut rng = 0x9e37_79b9_7f4a_7c15_u64;
    for _ in 0..settings.restarts {
        if best.status == IkStatus::Converged {
            break;
        }
        let start: Vec<f64> = seed
            .iter()
            .zip(model.joints())
            .map(|(&q, j)| {
                let span = (j.limits.upper - j.limits.lower).min(std::f64::consts::TAU);
                q + 0.5 * span * (uniform(&mut rng) * 2.0 - 1.0)
            })
            .collect();
        let sol = solve_from(model, targets, &start, settings);
        iterations += sol.iterations;
        if sol.residual < best.residual {
            best = sol;
        }
    }
    best.iterations = iterations;
    best
}

/// A number in [0, 1) from a 64-bit xorshift state.
fn uniform(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

fn solve_from(model: &Model, targets: &[PoseTarget], seed: &[f64], settings: &IkSettings) -> IkSolution {
    let n = model.nq();
    let limits: Vec<_> = model.joints().iter().map(|j| j.limits).collect();
    let clamp = |q: &mut [f64]| {
        for (x, l) in q.iter_mut().zip(&limits) {
            *x = x.clamp(l.lower, l.upper);
        }
    };
    let mut q = seed.to_vec();
    clamp(&mut q);
    let m = 6 * targets.len();
    let mut data = KinData::new(model);
    let mut e = DVector::zeros(m);
    let mut jac = DMatrix::zeros(m, n);
    let mut cost = evaluate(model, &mut data, targets, &q, &mut e);
    let mut lambda = settings.damping;
    let mut trial = q.clone();
    let mut e_trial = DVector::zeros(m);
    for it in 0..settings.max_iterations {
        let residual = pose_residual(&data, targets);
        if residual <= settings.tolerance {
            return IkSolution { q, status: IkStatus::Converged, residual, iterations: it };
        }
        jac.fill(0.0);
        for (k, t) in targets.iter().enumerate() {
            let p = data.frame_pose(t.frame).translation;
            for &j in model.path(t.frame) {
                let c = model.coordinate(j);
                let tw = data.joint_twist(j);
                let w = tw.fixed_rows::<3>(3);
                let v = tw.fixed_rows::<3>(0) + w.cross(&p);
                let mut col = jac.fixed_view_mut::<3, 1>(6 * k, c.variable.index());
                col += v * c.multiplier;
                let mut col = jac.fixed_view_mut::<3, 1>(6 * k + 3, c.variable.index());
                col += w * c.multiplier;
            }
        }
        let mut improved = false;
        while lambda < 1e8 {
            let mut free = vec![true; n];
            let mut step = lm_step(&jac, &e, lambda, &free);
            // Joints the step pushes through a limit stay there: solve again without them.
            for j in 0..n {
                let to = q[j] + step[j];
                if to < limits[j].lower || to > limits[j].upper {
                    free[j] = false;
                }
            }
            if free.iter().any(|f| !f) {
                step = lm_step(&jac, &e, lambda, &free);
            }
            for j in 0..n {
                trial[j] = q[j] + step[j];
            }
            clamp(&mut trial);
            let c = evaluate(model, &mut data, targets, &trial, &mut e_trial);
            if c < cost {
                std::mem::swap(&mut q, &mut trial);
                std::mem::swap(&mut e, &mut e_trial);
                cost = c;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 4.0;
        }
        if !improved {
            forward_kinematics(model, &mut data, &q);
            return IkSolution {
                q,
                status: IkStatus::Stalled,
                residual: pose_residual(&data, targets),
                iterations: it,
            };
        }
    }
    forward_kinematics(model, &mut data, &q);
    let residual = pose_residual(&data, targets);
    let status = if residual <= settings.tolerance { IkStatus::Converged } else { IkStatus::MaxIterations };
    IkSolution { q, status, residual, iterations: settings.max_iterations }
}

/// Writes e and returns ½|e|²; leaves `data` at `q`.
fn evaluate(model: &Model, data: &mut KinData, targets: &[PoseTarget], q: &[f64], e: &mut DVector<f64>) -> f64 {
    forward_kinematics(model, data, q);
    for (k, t) in targets.iter().enumerate() {
        let g = data.frame_pose(t.frame);
        e.fixed_rows_mut::<3>(6 * k).copy_from(&(t.pose.translation - g.translation));
        e.fixed_rows_mut::<3>(6 * k + 3).copy_from(&so3::log(&(t.pose.rotation * g.rotation.transpose())));
    }
    0.5 * e.norm_squared()
}

/// Δ = Jᵀ (J Jᵀ + λ I)⁻¹ e over the free columns.
fn lm_step(jac: &DMatrix<f64>, e: &DVector<f64>, lambda: f64, free: &[bool]) -> DVector<f64> {
    let mut j = jac.clone();
    for (c, &f) in free.iter().enumerate() {
        if !f {
            j.column_mut(c).fill(0.0);
        }
    }
    let mut a = &j * j.transpose();
    for i in 0..a.nrows() {
        a[(i, i)] += lambda;
    }
    match a.cholesky() {
        Some(ch) => j.transpose() * ch.solve(e),
        None => DVector::zeros(jac.ncols()),
    }
}

/// The largest position or orientation error over the targets.
fn pose_residual(data: &KinData, targets: &[PoseTarget]) -> f64 {
    targets
        .iter()
        .map(|t| {
            let g = data.frame_pose(t.frame);
            let dp = (t.pose.translation - g.translation).norm();
            let dr = so3::log(&(t.pose.rotation * g.rotation.transpose())).norm();
            dp.max(dr)
        })
        .fold(0.0, f64::max)
}
