//! A primal active-set method for one level of the hierarchy:
//!
//!   min ½ |A x − b|²  over x ∈ x₀ + span(Z)
//!   subject to lower ≤ x ≤ upper and n_iᵀ x ≤ d_i (rows),
//!
//! from a feasible x₀. Z, with orthonormal columns, spans the directions the
//! hard equalities and the levels above leave free: a least-squares level's
//! optimal A x is unique over a convex set, so the levels above stay optimal
//! exactly when every later step keeps their rows, that is moves in their
//! null space.
//!
//! The working set W holds the inequalities the point sits on, as
//! equalities, linearly independent within span(Z) (a dependent one is
//! implied by the others and dropped). Each iteration steps to the least
//! squares optimum on W's face, the minimum-norm one, stopping at the first
//! inequality in the way, which joins W; at the face's optimum the
//! multipliers μ of Zᵀ(∇f + Σ μ_i n_i) = 0 decide: with every μ_i ≥ 0 the
//! point is optimal (the KKT conditions of the level), else the most
//! negative one leaves.
//!
//! Termination: each step that is not degenerate lowers f strictly, so no
//! working set returns; a run of degenerate steps (α = 0) switches to
//! Bland's rule (the first eligible constraint in a fixed order enters or
//! leaves), which cannot cycle; and a budget sized by the caller to the
//! problem ends any run that numerics would drag out. Factorisations are
//! recomputed on the current face by Householder reflectors and a complete
//! orthogonal decomposition: no normal equations.

use faer::MatRef;

use super::dense::{FaceBasis, MinNormLeastSquares};

/// An inequality of a level's problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Constraint {
    /// x_j ≤ upper_j.
    Upper(usize),
    /// x_j ≥ lower_j.
    Lower(usize),
    /// n_iᵀ x ≤ d_i, row i of the rows.
    Row(usize),
}

/// The inequalities every level keeps.
#[derive(Clone, Copy)]
pub(crate) struct Inequalities<'a> {
    pub lower: &'a [f64],
    pub upper: &'a [f64],
    /// n_iᵀ, one per row (rows × variables).
    pub rows: MatRef<'a, f64>,
    pub bounds: &'a [f64],
}

impl Inequalities<'_> {
    /// n_cᵀ v.
    pub fn along(&self, c: Constraint, v: &[f64]) -> f64 {
        match c {
            Constraint::Upper(j) => v[j],
            Constraint::Lower(j) => -v[j],
            Constraint::Row(i) => (0..v.len()).map(|k| self.rows[(i, k)] * v[k]).sum(),
        }
    }

    /// d_c − n_cᵀ x: how far x is inside the inequality.
    pub fn slack(&self, c: Constraint, x: &[f64]) -> f64 {
        match c {
            Constraint::Upper(j) => self.upper[j] - x[j],
            Constraint::Lower(j) => x[j] - self.lower[j],
            Constraint::Row(i) => self.bounds[i] - self.along(c, x),
        }
    }

    fn fixed(&self, j: usize) -> bool {
        self.lower[j] == self.upper[j]
    }
}

/// A level: min ½ |A x − b|² moving in span(`null`) only. `a: None` is the
/// identity (per-joint goals, and the least norm with b = 0); `projected`,
/// when given, is A Z already computed.
#[derive(Clone, Copy)]
pub(crate) struct Objective<'a> {
    pub null: MatRef<'a, f64>,
    pub a: Option<MatRef<'a, f64>>,
    pub b: &'a [f64],
    pub projected: Option<MatRef<'a, f64>>,
}

/// Why a level was not solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stop {
    /// The iteration budget ran out.
    Budget,
    /// A value became non-finite.
    Numerical,
}

/// A constraint counts as dependent on the working set (and a step along it
/// as no step) when its part outside their span is below this fraction of
/// its size.
const DEPENDENT: f64 = 1e-9;
/// A step shorter than this (relative to |x|) is no step: the point is the
/// optimum of its face.
const NO_STEP: f64 = 1e-13;
/// A multiplier below −MULTIPLIER · |Zᵀ∇f| (scaled by its constraint's size)
/// is negative: the level gains by leaving that constraint.
const MULTIPLIER: f64 = 1e-10;
/// A projected gradient within this many rounding errors of the level's
/// terms is zero.
const ROUNDING: f64 = 1e-13;
/// Degenerate steps in a row before Bland's rule takes over.
const STALLS: usize = 2;

pub(crate) struct ActiveSet {
    /// W, in the order constraints joined.
    pub working: Vec<Constraint>,
    /// Per constraint (2 per variable, then rows): is it in W?
    member: Vec<bool>,
    vars: usize,
    /// W's normals within span(Z) and the free directions, with the
    /// level's rows B = A Z attached (so B Q, whose last columns are B Y).
    face: FaceBasis,
    lstsq: MinNormLeastSquares,
    /// B = A Z, row-major (rows × r), and its largest row norm.
    bz: Vec<f64>,
    b_max: f64,
    res: Vec<f64>,
    /// Σ_c |a_ic x_c| per row, the size of what `res` sums.
    terms: Vec<f64>,
    column: Vec<f64>,
    u: Vec<f64>,
    w: Vec<f64>,
    p: Vec<f64>,
    row_norm: Vec<f64>,
}

impl ActiveSet {
    /// For up to `vars` variables, `rows` inequality rows and `objective`
    /// rows per level.
    pub fn new(vars: usize, rows: usize, objective: usize) -> Self {
        let m = objective.max(vars);
        Self {
            working: Vec::with_capacity(vars + rows),
            member: vec![false; 2 * vars + rows],
            vars,
            face: FaceBasis::new(vars, m),
            lstsq: MinNormLeastSquares::new(m, vars),
            b_max: 0.0,
            bz: vec![0.0; m * vars],
            res: vec![0.0; m],
            terms: vec![0.0; m],
            column: vec![0.0; vars.max(1)],
            u: vec![0.0; vars.max(1)],
            w: vec![0.0; vars.max(1)],
            p: vec![0.0; vars.max(1)],
            row_norm: vec![0.0; rows],
        }
    }

    fn index(&self, c: Constraint) -> usize {
        match c {
            Constraint::Upper(j) => 2 * j,
            Constraint::Lower(j) => 2 * j + 1,
            Constraint::Row(i) => 2 * self.vars + i,
        }
    }

    /// Sets W (e.g. from the last step), marking its members.
    pub fn set_working(&mut self, working: impl IntoIterator<Item = Constraint>) {
        self.clear_working();
        for c in working {
            let i = self.index(c);
            if !self.member[i] {
                self.member[i] = true;
                self.working.push(c);
            }
        }
    }

    pub fn clear_working(&mut self) {
        for k in 0..self.working.len() {
            let i = self.index(self.working[k]);
            self.member[i] = false;
        }
        self.working.clear();
    }

    /// Keeps in W only the constraints `keep` says.
    pub fn retain_working(&mut self, keep: impl Fn(Constraint) -> bool) {
        self.retain(|_, c| keep(c));
    }

    /// Keeps in W, in order, the constraints `keep` says (it may change the
    /// rest of `self`); the others leave.
    fn retain(&mut self, mut keep: impl FnMut(&mut Self, Constraint) -> bool) {
        let mut kept = 0;
        for w in 0..self.working.len() {
            let c = self.working[w];
            if keep(self, c) {
                self.working[kept] = c;
                kept += 1;
            } else {
                let i = self.index(c);
                self.member[i] = false;
            }
        }
        self.working.truncate(kept);
    }

    /// Marks `c` a member of W (the face is built from W at a level's start).
    fn mark(&mut self, c: Constraint) {
        let i = self.index(c);
        if !self.member[i] {
            self.member[i] = true;
            self.working.push(c);
        }
    }

    /// Joins `c` to W and its normal to the face; false if it is dependent
    /// on W within span(Z).
    fn join(&mut self, ineq: &Inequalities<'_>, z: MatRef<'_, f64>, c: Constraint) -> bool {
        self.normal_in(ineq, z, c);
        if !self.face.push(&self.column[..z.ncols()], DEPENDENT) {
            return false;
        }
        self.mark(c);
        true
    }

    fn leave(&mut self, k: usize) {
        self.face.remove(k);
        let c = self.working.remove(k);
        let i = self.index(c);
        self.member[i] = false;
    }

    /// Zᵀ n_c into `column`.
    fn normal_in(&mut self, ineq: &Inequalities<'_>, z: MatRef<'_, f64>, c: Constraint) {
        let (nz, r) = (z.nrows(), z.ncols());
        for l in 0..r {
            self.column[l] = match c {
                Constraint::Upper(j) => z[(j, l)],
                Constraint::Lower(j) => -z[(j, l)],
                Constraint::Row(i) => (0..nz).map(|k| ineq.rows[(i, k)] * z[(k, l)]).sum(),
            };
        }
    }

    /// Solves the level from the feasible `x` (overwritten by the optimum),
    /// starting from the current W; returns the iterations. `budget` bounds
    /// them; `rcond` is the rank cut of the face's least squares.
    pub fn solve(
        &mut self,
        ineq: &Inequalities<'_>,
        level: &Objective<'_>,
        x: &mut [f64],
        budget: usize,
        rcond: f64,
    ) -> Result<usize, Stop> {
        let (nz, r) = (x.len(), level.null.ncols());
        let m = level.b.len();
        assert!(nz <= self.vars && ineq.rows.nrows() <= self.row_norm.len(), "problem beyond the set-up size");
        if r == 0 {
            return Ok(0); // the levels above fix everything
        }
        for j in (0..nz).filter(|&j| ineq.fixed(j)) {
            if !self.member[self.index(Constraint::Lower(j))] {
                self.mark(Constraint::Upper(j));
            }
        }
        for i in 0..ineq.rows.nrows() {
            self.row_norm[i] = (0..nz).map(|k| ineq.rows[(i, k)].powi(2)).sum::<f64>().sqrt();
        }
        // B = A Z, row by row.
        let mut b_max = 0.0f64;
        for i in 0..m {
            let mut norm = 0.0;
            for l in 0..r {
                let v = match (level.projected, level.a) {
                    (Some(b), _) => b[(i, l)],
                    (None, Some(a)) => (0..nz).map(|c| a[(i, c)] * level.null[(c, l)]).sum(),
                    (None, None) => level.null[(i, l)],
                };
                self.bz[i * r + l] = v;
                norm += v * v;
            }
            b_max = b_max.max(norm.sqrt());
        }
        self.b_max = b_max;
        self.factor(ineq, level.null, m);
        let mut stalls = 0;
        let mut left: Option<Constraint> = None;
        for iteration in 1..=budget {
            let scale = self.residual(level, x);
            if !scale.is_finite() {
                return Err(Stop::Numerical);
            }
            let k = self.face.rank();
            // A step to the least squares optimum on the face.
            let unorm = self.face_step(level, r, m, rcond);
            if !unorm.is_finite() {
                return Err(Stop::Numerical);
            }
            let xmax = x[..nz].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if unorm > NO_STEP * (1.0 + xmax) {
                let (alpha, blocking) = self.ratio_test(ineq, x, unorm, stalls >= STALLS, left);
                for (xj, pj) in x.iter_mut().zip(&self.p[..nz]) {
                    *xj += alpha * pj;
                }
                left = None;
                if let Some(c) = blocking {
                    match c {
                        Constraint::Upper(j) => x[j] = ineq.upper[j],
                        Constraint::Lower(j) => x[j] = ineq.lower[j],
                        Constraint::Row(_) => {}
                    }
                    self.join(ineq, level.null, c);
                    stalls = if alpha == 0.0 { stalls + 1 } else { 0 };
                    continue;
                }
                stalls = 0;
                self.residual(level, x);
            }
            // The multipliers: Zᵀ∇f = −Bᵀ res = −Σ μ_i Zᵀ n_i, in Q's
            // coordinates (B Q)ᵀ res, whose norm is |Bᵀ res|.
            let h = &mut self.column[..r];
            h.fill(0.0);
            for i in 0..m {
                for (l, hl) in h.iter_mut().enumerate() {
                    *hl += self.face.attached(i, l) * self.res[i];
                }
            }
            let h_norm = h.iter().map(|v| v * v).sum::<f64>().sqrt();
            if h_norm <= ROUNDING * scale * b_max * (m as f64).sqrt() || k == 0 {
                return Ok(iteration);
            }
            self.face.solve_r(h);
            let bland = stalls >= STALLS;
            let mut leaving: Option<(usize, f64)> = None;
            for (w, &c) in self.working.iter().enumerate() {
                if let Constraint::Upper(j) | Constraint::Lower(j) = c {
                    if ineq.fixed(j) {
                        continue;
                    }
                }
                let mu = self.column[w] * self.face.norm(w);
                if mu < -MULTIPLIER * h_norm {
                    let better = match leaving {
                        None => true,
                        Some((v, best)) => {
                            if bland {
                                c < self.working[v]
                            } else {
                                mu < best
                            }
                        }
                    };
                    if better {
                        leaving = Some((w, mu));
                    }
                }
            }
            let Some((w, _)) = leaving else { return Ok(iteration) };
            left = Some(self.working[w]);
            self.leave(w);
        }
        Err(Stop::Budget)
    }

    /// res = b − A x; returns the size of the terms it sums.
    fn residual(&mut self, level: &Objective<'_>, x: &[f64]) -> f64 {
        let m = level.b.len();
        let (res, terms) = (&mut self.res[..m], &mut self.terms[..m]);
        match level.a {
            // Column by column: A is column-major.
            Some(a) => {
                res.fill(0.0);
                terms.fill(0.0);
                for (c, &xc) in x.iter().enumerate().filter(|(_, &xc)| xc != 0.0) {
                    for ((r, t), aic) in res.iter_mut().zip(terms.iter_mut()).zip(a.col(c).iter()) {
                        let term = aic * xc;
                        *r += term;
                        *t += term.abs();
                    }
                }
            }
            None => {
                res.copy_from_slice(&x[..m]);
                for (t, xi) in terms.iter_mut().zip(&x[..m]) {
                    *t = xi.abs();
                }
            }
        }
        let mut scale = 0.0f64;
        for ((r, t), b) in res.iter_mut().zip(terms.iter()).zip(level.b) {
            *r = b - *r;
            scale = scale.max(t + b.abs());
        }
        scale
    }

    /// The face basis of W's normals within span(Z) from scratch, with the
    /// level's rows attached; drops dependent constraints from W.
    fn factor(&mut self, ineq: &Inequalities<'_>, z: MatRef<'_, f64>, m: usize) {
        let r = z.ncols();
        let bz = &self.bz;
        self.face.reset(r, m, |i, l| bz[i * r + l]);
        self.retain(|s, c| {
            s.normal_in(ineq, z, c);
            s.face.push(&s.column[..r], DEPENDENT)
        });
    }

    /// p = Z Y u with u the minimum-norm least squares of (B Y) u = res,
    /// Y the face's free directions; returns |u| = |p|.
    fn face_step(&mut self, level: &Objective<'_>, r: usize, m: usize, rcond: f64) -> f64 {
        let k = self.face.rank();
        let free = r - k;
        let nz = level.null.nrows();
        self.p[..nz].fill(0.0);
        if free == 0 {
            return 0.0;
        }
        for i in 0..m {
            for c in 0..free {
                *self.lstsq.at(i, c) = self.face.attached(i, k + c);
            }
        }
        // The face's part of B = A Z is measured against B itself: what is
        // left of it on a face where B has no reach is rounding, not rank.
        self.lstsq.solve(m, free, &self.res[..m], rcond, self.b_max, &mut self.u[..free]);
        self.face.free_combination(&self.u[..free], &mut self.w);
        for (c, pc) in self.p[..nz].iter_mut().enumerate() {
            *pc = (0..r).map(|l| level.null[(c, l)] * self.w[l]).sum();
        }
        self.u[..free].iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    /// The longest α ≤ 1 along p that keeps every inequality outside W, and
    /// the first one in the way; `left` (just left W) cannot block.
    fn ratio_test(
        &self,
        ineq: &Inequalities<'_>,
        x: &[f64],
        unorm: f64,
        bland: bool,
        left: Option<Constraint>,
    ) -> (f64, Option<Constraint>) {
        let nz = x.len();
        let floor = DEPENDENT * unorm;
        let mut best_alpha = 1.0;
        let mut best: Option<(Constraint, f64)> = None;
        let mut consider = |alpha: f64, c: Constraint, rate: f64| {
            if alpha > best_alpha {
                return;
            }
            let take = match best {
                None => true,
                Some((b, best_rate)) => alpha < best_alpha || if bland { c < b } else { rate > best_rate },
            };
            if take {
                best_alpha = alpha;
                best = Some((c, rate));
            }
        };
        for (j, (&pj, &xj)) in self.p[..nz].iter().zip(x).enumerate() {
            if pj > floor && !self.member[2 * j] && left != Some(Constraint::Upper(j)) && ineq.upper[j].is_finite() {
                consider((ineq.upper[j] - xj).max(0.0) / pj, Constraint::Upper(j), pj);
            } else if pj < -floor
                && !self.member[2 * j + 1]
                && left != Some(Constraint::Lower(j))
                && ineq.lower[j].is_finite()
            {
                consider((xj - ineq.lower[j]).max(0.0) / -pj, Constraint::Lower(j), -pj);
            }
        }
        for i in 0..ineq.rows.nrows() {
            let c = Constraint::Row(i);
            if self.member[2 * self.vars + i] || left == Some(c) {
                continue;
            }
            let rate = ineq.along(c, &self.p[..nz]);
            if rate > floor * self.row_norm[i] {
                consider(ineq.slack(c, x).max(0.0) / rate, c, rate / self.row_norm[i]);
            }
        }
        (best_alpha, best.map(|(c, _)| c))
    }
}
