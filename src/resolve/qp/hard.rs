//! The hard constraints of one step, written once and read by every path
//! that solves or checks them: the joint box (with and without the
//! acceleration bounds), the dampers of the pairs in influence as rows
//! n_iᵀ θ̇ ≤ d_i (n_i = −∇d_i), and the free joints' rows, held as
//! equalities.

use faer::Mat;

use super::active_set::{Constraint, Inequalities};
use super::free::FreeJoints;
use super::tolerance::FEASIBLE;
use crate::geometry::Clearance;

pub(crate) struct Hard {
    /// The box the step keeps: `box_tight`, widened to `box_wide` for the
    /// joints a conflict released.
    pub lower: Vec<f64>,
    pub upper: Vec<f64>,
    /// With the acceleration bounds.
    pub tight_lower: Vec<f64>,
    pub tight_upper: Vec<f64>,
    /// The position and velocity limits only.
    pub wide_lower: Vec<f64>,
    pub wide_upper: Vec<f64>,
    /// Dampers in use this step (the first rows of `normal`).
    pub dampers: usize,
    pub normal: Mat<f64>,
    pub bound: Vec<f64>,
    /// Each damper's pair.
    pub pair: Vec<usize>,
    pub free: FreeJoints,
}

impl Hard {
    /// For `n` joints and up to `dampers` dampers.
    pub fn new(n: usize, dampers: usize) -> Self {
        Self {
            lower: vec![0.0; n],
            upper: vec![0.0; n],
            tight_lower: vec![0.0; n],
            tight_upper: vec![0.0; n],
            wide_lower: vec![0.0; n],
            wide_upper: vec![0.0; n],
            dampers: 0,
            normal: Mat::zeros(dampers, n),
            bound: vec![0.0; dampers],
            pair: vec![0; dampers],
            free: FreeJoints::new(n),
        }
    }

    pub fn n(&self) -> usize {
        self.lower.len()
    }

    /// The dampers of the pairs `clearance` found in influence.
    pub fn write_dampers(&mut self, clearance: &Clearance) {
        self.dampers = clearance.near().len();
        for (i, near) in clearance.near().iter().enumerate() {
            for j in 0..self.n() {
                self.normal[(i, j)] = -clearance.gradient[(i, j)];
            }
            self.bound[i] = clearance.damper(i);
            self.pair[i] = near.pair;
        }
    }

    /// Starts the step with the tight box.
    pub fn tighten(&mut self) {
        self.lower.copy_from_slice(&self.tight_lower);
        self.upper.copy_from_slice(&self.tight_upper);
    }

    /// Releases joint `j`'s acceleration bounds.
    pub fn release(&mut self, j: usize) {
        self.lower[j] = self.wide_lower[j];
        self.upper[j] = self.wide_upper[j];
    }

    /// The box and the dampers, as the active-set method reads them.
    pub fn inequalities(&self) -> Inequalities<'_> {
        Inequalities {
            lower: &self.lower,
            upper: &self.upper,
            rows: self.normal.as_ref().subrows(0, self.dampers),
            bounds: &self.bound[..self.dampers],
        }
    }

    /// Row index of the damper of `pair`, if it is in use.
    pub fn damper_of(&self, pair: usize) -> Option<usize> {
        self.pair[..self.dampers].binary_search(&pair).ok()
    }

    /// Does `x` keep the box and every damper, to rounding? NaN keeps
    /// nothing.
    pub fn holds(&self, x: &[f64]) -> bool {
        let ineq = self.inequalities();
        let allowed = |c: Constraint| {
            let bound = match c {
                Constraint::Upper(j) => self.upper[j],
                Constraint::Lower(j) => self.lower[j],
                Constraint::Row(i) => self.bound[i],
            };
            FEASIBLE * (1.0 + bound.abs())
        };
        x.iter().all(|v| v.is_finite())
            && (0..x.len()).all(|j| {
                [Constraint::Upper(j), Constraint::Lower(j)].into_iter().all(|c| ineq.slack(c, x) >= -allowed(c))
            })
            && (0..self.dampers).all(|i| ineq.slack(Constraint::Row(i), x) >= -allowed(Constraint::Row(i)))
    }

    /// Projects `x` onto the box (what rounding left outside).
    pub fn clamp(&self, x: &mut [f64]) {
        for ((v, lo), hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            *v = v.clamp(*lo, *hi);
        }
    }
}
