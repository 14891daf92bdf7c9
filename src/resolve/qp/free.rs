//! Joints whose actuator has let go (a fault that frees the joint): no motor
//! torque acts on them, so the dynamics of the rest of the robot decides how
//! they move, and the QP can only steer them through that coupling.
//!
//! With the runner's integration (q̈ = (θ̇ − θ̇_prev)/dt, forces at the state
//! before the step) the zero-torque condition of free joint p, with viscous
//! damping d_p taken implicitly so that it is stable at any dt, is one
//! linear row in θ̇:
//!
//!   (M_p· + dt d_p e_pᵀ) θ̇ = M_p· θ̇_prev − dt h_p(q, θ̇_prev)
//!
//! Every level holds these rows as hard equalities. A free joint's own box
//! is opened wide: nothing can brake it, and if it reaches a limit that is a
//! violation to report, not a constraint the QP could keep.

use faer::Mat;
use nalgebra::DMatrix;

use crate::model::{JointId, Model};

/// A free joint's box: wide enough never to bind, finite because clarabel's
/// in-place updates need finite bounds.
const WIDE: f64 = 100.0;

#[derive(Clone)]
pub(crate) struct FreeJoints {
    /// Per joint: its damping (N·m·s/rad or N·s/m) while it swings freely.
    damping: Vec<Option<f64>>,
    /// Every joint freed so far, in the order of their rows; a row stays in
    /// the QP's pattern after its joint is locked again (then it is zero).
    joints: Vec<JointId>,
    /// The dynamics rows, `joints.len()` × n, and their right-hand sides.
    pub a: Mat<f64>,
    pub b: Vec<f64>,
}

impl FreeJoints {
    pub fn new(n: usize) -> Self {
        Self { damping: vec![None; n], joints: Vec::with_capacity(n), a: Mat::zeros(0, n), b: Vec::with_capacity(n) }
    }

    /// Frees joint `j` with viscous `damping` ≥ 0. True if it adds a row to
    /// the QP's pattern (the first time the joint is freed).
    pub fn free(&mut self, j: JointId, damping: f64) -> bool {
        self.damping[j.index()] = Some(damping);
        if self.joints.contains(&j) {
            return false;
        }
        self.joints.push(j);
        self.a = Mat::zeros(self.joints.len(), self.damping.len());
        self.b.resize(self.joints.len(), 0.0);
        true
    }

    /// Drives joint `j` again (or brakes it): its row becomes zero.
    pub fn hold(&mut self, j: JointId) {
        self.damping[j.index()] = None;
    }

    pub fn is_free(&self, j: JointId) -> bool {
        self.damping[j.index()].is_some()
    }

    /// Is any joint free now?
    pub fn any(&self) -> bool {
        self.joints.iter().any(|&j| self.is_free(j))
    }

    /// Rows in the QP's pattern.
    pub fn rows(&self) -> usize {
        self.joints.len()
    }

    /// Can entry (row, joint) be non-zero? M_pc is, when p and c lie on one
    /// path from the base.
    pub fn pattern(&self, model: &Model, row: usize, joint: JointId) -> bool {
        let p = self.joints[row];
        model.is_ancestor(p, joint) || model.is_ancestor(joint, p)
    }

    /// The rows for this step from M(q) and h(q, θ̇_prev); columns of
    /// `locked` joints are left out, as their θ̇ is zero.
    pub fn write(&mut self, mass: &DMatrix<f64>, bias: &[f64], qd_prev: &[f64], dt: f64, locked: &[bool]) {
        let n = qd_prev.len();
        for (row, &joint) in self.joints.iter().enumerate() {
            // A variable's index is its row and column of M.
            let p = joint.index();
            let Some(damping) = self.damping[p] else {
                self.a.row_mut(row).fill(0.0);
                self.b[row] = 0.0;
                continue;
            };
            let momentum: f64 = (0..n).map(|c| mass[(p, c)] * qd_prev[c]).sum();
            self.b[row] = momentum - dt * bias[p];
            for c in 0..n {
                self.a[(row, c)] = if locked[c] { 0.0 } else { mass[(p, c)] };
            }
            self.a[(row, p)] += dt * damping;
        }
    }

    /// Opens the box of every free joint.
    pub fn widen(&self, model: &Model, lower: &mut [f64], upper: &mut [f64]) {
        for &j in self.joints.iter().filter(|&&j| self.is_free(j)) {
            let wide = WIDE * model.joint(j).limits.velocity;
            lower[j.index()] = -wide;
            upper[j.index()] = wide;
        }
    }
}
