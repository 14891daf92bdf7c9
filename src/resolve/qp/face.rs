//! A warm start for steps where bounds bind: the face the last step's answer
//! lay on (the joint bounds and clearance dampers it sat on, held as
//! equalities), in which the hierarchy is solved densely. The answer is taken
//! only with a certificate of the lexicographic optimum:
//! - it meets every bound and damper;
//! - at every level k, and for the least-norm tie-break after the last, the
//!   KKT conditions of that convex level hold: g_k + N μ + A_<kᵀ ν = 0 with
//!   μ ≥ 0, where g_k is the level's gradient at θ̇, N the normals of the
//!   face's constraints and A_<k the rows of the free joints and of the
//!   levels above, which the level keeps at their optimum (ν is free).
//!
//! Projecting onto Z_k, a basis of the null space of A_<k, leaves a small
//! least-squares problem for μ: Z_kᵀ N μ = −Z_kᵀ g_k. A negative μ_i says
//! the level gains by leaving constraint i, which then leaves the face; a
//! violated bound joins it; after a few rounds, or if μ is not determined,
//! clarabel decides.

use faer::{Mat, MatRef};

use crate::model::JointId;

/// A constraint of the face, held as an equality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Held {
    Upper(JointId),
    Lower(JointId),
    /// The damper of clearance pair p: −∇d_p θ̇ = its bound.
    Damper(usize),
}

/// What the certificate says of one level.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Verdict {
    Optimal,
    /// The level gains by leaving the face's constraint at this index.
    Leave(usize),
    /// μ is not determined (degenerate face) or the level is not solved in
    /// the face: leave it to clarabel.
    Unknown,
}

pub(crate) struct Face {
    /// The constraints held, at most one per joint side and damper.
    pub held: Vec<Held>,
    /// Per level k, and one more after the last level: a basis Z_k of the
    /// null space of the free joints' rows and the levels above, and its rank.
    null: Vec<Mat<f64>>,
    rank: Vec<usize>,
    /// Z_kᵀ n_i per held constraint (columns), the normal equations and μ.
    projected: Mat<f64>,
    gram: Mat<f64>,
    rhs: Vec<f64>,
    mu: Vec<f64>,
    /// Non-negative least squares: its passive set and least-squares step.
    passive: Vec<usize>,
    step: Vec<f64>,
}

impl Face {
    /// For `n` joints, `pairs` clearance pairs and `levels` levels.
    pub fn new(n: usize, pairs: usize, levels: usize) -> Self {
        let cap = n + pairs;
        Self {
            held: Vec::with_capacity(cap),
            null: (0..=levels).map(|_| Mat::zeros(n, n)).collect(),
            rank: vec![0; levels + 1],
            projected: Mat::zeros(n, cap),
            gram: Mat::zeros(cap, cap),
            rhs: vec![0.0; n],
            mu: vec![0.0; cap],
            passive: Vec::with_capacity(cap),
            step: vec![0.0; cap],
        }
    }

    /// Keeps `z`, the null space left before level `k` (k = levels: after
    /// the last), from the cascade without the face.
    pub fn keep_null_space(&mut self, k: usize, z: MatRef<'_, f64>) {
        let (n, r) = (z.nrows(), z.ncols());
        self.rank[k] = r;
        for c in 0..r {
            for i in 0..n {
                self.null[k][(i, c)] = z[(i, c)];
            }
        }
    }

    /// Joins `c` to the face; false if it, or the other side of its joint,
    /// is held already (the face would cycle or contradict itself).
    pub fn join(&mut self, c: Held) -> bool {
        let other = match c {
            Held::Upper(j) => Held::Lower(j),
            Held::Lower(j) => Held::Upper(j),
            Held::Damper(_) => c,
        };
        if self.held.contains(&c) || self.held.contains(&other) {
            return false;
        }
        self.held.push(c);
        true
    }

    /// The KKT certificate of level `k` with gradient `g` at θ̇, whose
    /// entries are computed from terms of size up to `scale`;
    /// `gradient(p, j)` is the clearance gradient ∇d_p.
    pub fn certify(&mut self, k: usize, g: &[f64], scale: f64, gradient: impl Fn(usize, usize) -> f64) -> Verdict {
        let (n, r, m) = (g.len(), self.rank[k], self.held.len());
        // Rounding leaves g ≈ 1e-16 · scale where the level is met; a torque
        // level's terms (M/dt · θ̇_prev) make scale large, so only that much
        // of it is forgiven.
        let rounding = 1e-12 * scale;
        if r == 0 || g.iter().all(|x| x.abs() <= rounding) {
            return Verdict::Optimal; // nothing left to gain, or nothing to gain it for
        }
        let z = self.null[k].as_ref().submatrix(0, 0, n, r);
        // Columns c_i = Z_kᵀ n_i, and d = −Z_kᵀ g.
        for (i, c) in self.held.iter().enumerate() {
            match *c {
                Held::Upper(j) | Held::Lower(j) => {
                    let sign = if matches!(c, Held::Upper(_)) { 1.0 } else { -1.0 };
                    for l in 0..r {
                        self.projected[(l, i)] = sign * z[(j, l)];
                    }
                }
                Held::Damper(p) => {
                    for l in 0..r {
                        self.projected[(l, i)] = -(0..n).map(|j| z[(j, l)] * gradient(p, j)).sum::<f64>();
                    }
                }
            }
        }
        for l in 0..r {
            self.rhs[l] = -(0..n).map(|j| z[(j, l)] * g[j]).sum::<f64>();
        }
        // Is d in the cone of the c_i? Non-negative least squares decides,
        // to 1e-9 of |d| (the gradient left to explain) or rounding.
        let d = (0..r).map(|l| self.rhs[l].powi(2)).sum::<f64>().sqrt();
        let tol = (1e-9 * d).max(rounding);
        match self.nnls(r, m, tol) {
            Some(residual) if residual <= tol => Verdict::Optimal,
            _ => match self.most_negative(r, m) {
                Some(i) => Verdict::Leave(i),
                None => Verdict::Unknown,
            },
        }
    }

    /// Lawson and Hanson's non-negative least squares, min |C μ − d| with
    /// μ ≥ 0 for C = `projected` (r × m) and d = `rhs`: the residual, or
    /// `None` if it did not settle (dependent columns, too many rounds).
    fn nnls(&mut self, r: usize, m: usize, tol: f64) -> Option<f64> {
        let mu = &mut self.mu[..m];
        mu.fill(0.0);
        self.passive.clear();
        for _ in 0..3 * m + 3 {
            // w = Cᵀ (d − C μ): the constraints that would lower the residual.
            let entering = (0..m)
                .filter(|i| !self.passive.contains(i))
                .map(|i| (i, column_dot(&self.projected, i, r, |l| self.rhs[l] - row_dot(&self.projected, l, mu))))
                .filter(|&(_, w)| w > tol)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            let Some((j, _)) = entering else {
                let residual = (0..r).map(|l| (row_dot(&self.projected, l, mu) - self.rhs[l]).powi(2)).sum::<f64>();
                return Some(residual.sqrt());
            };
            self.passive.push(j);
            loop {
                // s = the least-squares μ on the passive columns.
                let p = self.passive.len();
                for a in 0..p {
                    for b in 0..=a {
                        let (ca, cb) = (self.passive[a], self.passive[b]);
                        self.gram[(a, b)] = (0..r).map(|l| self.projected[(l, ca)] * self.projected[(l, cb)]).sum();
                    }
                    self.step[a] = column_dot(&self.projected, self.passive[a], r, |l| self.rhs[l]);
                }
                if !cholesky_solve(&mut self.gram, &mut self.step[..p]) {
                    return None;
                }
                if self.step[..p].iter().all(|&s| s > 0.0) {
                    for (a, &i) in self.passive.iter().enumerate() {
                        mu[i] = self.step[a];
                    }
                    break;
                }
                // Step toward s until a μ_i reaches zero; it leaves (set to
                // zero exactly, so that rounding cannot keep it in).
                let (mut alpha, mut blocking) = (f64::INFINITY, self.passive[0]);
                for (a, &i) in self.passive.iter().enumerate().filter(|&(a, _)| self.step[a] <= 0.0) {
                    let gap = mu[i] - self.step[a];
                    let ratio = if gap > 0.0 { mu[i] / gap } else { 0.0 };
                    if ratio < alpha {
                        (alpha, blocking) = (ratio, i);
                    }
                }
                for (a, &i) in self.passive.iter().enumerate() {
                    mu[i] += alpha * (self.step[a] - mu[i]);
                }
                mu[blocking] = 0.0;
                self.passive.retain(|&i| mu[i] > 0.0);
                if self.passive.is_empty() {
                    break;
                }
            }
        }
        None
    }

    /// The constraint with the most negative multiplier of the damped
    /// least-squares fit C μ ≈ d (which constraint the level would leave),
    /// if one is negative.
    fn most_negative(&mut self, r: usize, m: usize) -> Option<usize> {
        let trace: f64 = (0..m).map(|i| (0..r).map(|l| self.projected[(l, i)].powi(2)).sum::<f64>()).sum();
        for a in 0..m {
            for b in 0..=a {
                self.gram[(a, b)] = (0..r).map(|l| self.projected[(l, a)] * self.projected[(l, b)]).sum();
            }
            self.gram[(a, a)] += 1e-9 * trace;
            self.step[a] = column_dot(&self.projected, a, r, |l| self.rhs[l]);
        }
        if !cholesky_solve(&mut self.gram, &mut self.step[..m]) {
            return None;
        }
        (0..m).filter(|&i| self.step[i] < 0.0).min_by(|&a, &b| self.step[a].total_cmp(&self.step[b]))
    }
}

/// Σ_l C[l, i] v(l) over the first `r` rows.
fn column_dot(c: &Mat<f64>, i: usize, r: usize, v: impl Fn(usize) -> f64) -> f64 {
    (0..r).map(|l| c[(l, i)] * v(l)).sum()
}

/// Σ_i C[l, i] μ_i.
fn row_dot(c: &Mat<f64>, l: usize, mu: &[f64]) -> f64 {
    mu.iter().enumerate().map(|(i, m)| c[(l, i)] * m).sum()
}

/// Solves G μ = rhs for symmetric positive definite G (lower triangle),
/// factoring G in place; false if a pivot is not clearly positive.
fn cholesky_solve(g: &mut Mat<f64>, rhs: &mut [f64]) -> bool {
    let m = rhs.len();
    let trace: f64 = (0..m).map(|i| g[(i, i)]).sum();
    for j in 0..m {
        let d = g[(j, j)] - (0..j).map(|k| g[(j, k)].powi(2)).sum::<f64>();
        if d.is_nan() || d <= 1e-12 * trace {
            return false;
        }
        let d = d.sqrt();
        g[(j, j)] = d;
        for i in j + 1..m {
            g[(i, j)] = (g[(i, j)] - (0..j).map(|k| g[(i, k)] * g[(j, k)]).sum::<f64>()) / d;
        }
    }
    for i in 0..m {
        rhs[i] = (rhs[i] - (0..i).map(|k| g[(i, k)] * rhs[k]).sum::<f64>()) / g[(i, i)];
    }
    for i in (0..m).rev() {
        rhs[i] = (rhs[i] - (i + 1..m).map(|k| g[(k, i)] * rhs[k]).sum::<f64>()) / g[(i, i)];
    }
    true
}
