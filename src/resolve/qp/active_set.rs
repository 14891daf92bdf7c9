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
//! orthogonal decomposition.
//!
//! One face needs none of that: at Z = I with only bounds in W, the face is
//! the coordinates of the joints not at a bound (F), its step the least
//! squares of A's columns A_F, and each multiplier an entry of the gradient
//! Aᵀ res. Where F outnumbers the rows, A_F p = res is met by the
//! minimum-norm p of the normal equations (`normal`, following the tree's
//! blocks, gated by their condition estimate); else, or where they decline,
//! the QR factorisation of A_F's independent columns A_S is kept from one
//! iteration to the next (a second `FaceBasis`, of A's columns), each
//! joining or leaving joint one update instead of a new decomposition. The
//! other free columns, A_D = A_S C, lie in their span (a branch with more
//! free joints than its rows has such columns): the least |p| with
//! p_S + C p_D = R⁻¹ Qᵀ res, a system of |D| equations, spreads the step
//! over them as the method's minimum-norm least squares does.
//! The iterates are the method's own; where this does not apply (a row
//! joins W, A_S is ill-conditioned) the method goes on from the same point
//! and working set.

use faer::{Mat, MatRef};

use super::dense::{dot, nonzero_rows, FaceBasis, MinNormLeastSquares};
use super::normal::{cholesky, lower_solve, upper_solve, NormalEquations};

/// The rows [first, last) of an m-row column widened to whole chunks of
/// `dot` (multiples of 4, or on to the last row past the last whole
/// chunk), so that `dot` over them groups the products as over the whole
/// column, the rows it skips holding exact zeros: the same number, bit for
/// bit.
fn aligned((first, last): (usize, usize), m: usize) -> (usize, usize) {
    if first >= last {
        return (0, 0);
    }
    let end = last.div_ceil(4) * 4;
    (first / 4 * 4, if end > m / 4 * 4 { m } else { end })
}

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
    /// Some where Z = I: the first rows of A's blocks (its tasks), for the
    /// normal equations on the free joints' columns.
    pub blocks: Option<&'a [usize]>,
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
/// Largest condition estimate of the free joints' columns taken as of full
/// rank on the bounds' face: beyond it the method's complete orthogonal
/// decomposition decides the rank.
const FULL_RANK: f64 = 1e8;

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
    /// Per column of A, the rows [first, last) outside which it is zero: a
    /// tree's column touches only the blocks of the end effectors its joint
    /// moves.
    reach: Vec<(usize, usize)>,
    column: Vec<f64>,
    u: Vec<f64>,
    w: Vec<f64>,
    p: Vec<f64>,
    row_norm: Vec<f64>,
    /// A with the columns of W's bounds zeroed, and its normal equations.
    free_a: Mat<f64>,
    normal: NormalEquations,
    /// The QR factorisation of the free joints' independent columns of A,
    /// the joint of each, and the right-hand side it is applied to.
    free_qr: FaceBasis,
    free_columns: Vec<usize>,
    rhs: Vec<f64>,
    /// The free joints whose columns lie in the span of those, and
    /// C = R⁻¹ Qᵀ A_D (column-major, a column per joint, stride `objective`).
    dependent: Vec<usize>,
    coupling: Vec<f64>,
    /// I + CᵀC (row-major lower triangle, stride `vars`) and its factor's
    /// reciprocal diagonal.
    gram: Vec<f64>,
    gram_inverse: Vec<f64>,
    /// The face-of-bounds steps taken by the normal equations, by the QR
    /// factorisation alone and spread over dependent columns, and the levels
    /// handed on to the method (for the tests to see the path taken).
    #[cfg(test)]
    paths: Paths,
}

#[cfg(test)]
#[derive(Clone, Copy, Debug, Default)]
struct Paths {
    normal: usize,
    factored: usize,
    spread: usize,
    handed_on: usize,
}

/// Where a level's iterations stand: how many were done, the degenerate
/// steps in a row, and the constraint that just left W.
struct Run {
    done: usize,
    stalls: usize,
    left: Option<Constraint>,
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
            reach: vec![(0, 0); vars],
            column: vec![0.0; vars.max(1)],
            u: vec![0.0; vars.max(1)],
            w: vec![0.0; vars.max(1)],
            p: vec![0.0; vars.max(1)],
            row_norm: vec![0.0; rows],
            free_a: Mat::zeros(objective, vars),
            normal: NormalEquations::new(objective, vars),
            free_qr: FaceBasis::new(objective, 0),
            free_columns: Vec::with_capacity(vars),
            rhs: vec![0.0; objective.max(1)],
            dependent: Vec::with_capacity(vars),
            coupling: vec![0.0; objective.max(1) * vars],
            gram: vec![0.0; vars * vars],
            gram_inverse: vec![0.0; vars],
            #[cfg(test)]
            paths: Paths::default(),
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
        if let Some(a) = level.a {
            self.reach(a);
        }
        let mut run = Run { done: 0, stalls: 0, left: None };
        if let (Some(blocks), Some(a)) = (level.blocks, level.a) {
            if let Some(solved) = self.on_free_joints(ineq, level, a, blocks, x, budget, &mut run) {
                return solved;
            }
            #[cfg(test)]
            {
                self.paths.handed_on += 1;
            }
        }
        self.factor(ineq, level.null, m);
        let Run { done, mut stalls, mut left } = run;
        // The residual at x when a step left it there and a constraint then
        // left W: x is where it was, so it is not recomputed.
        let mut known = None;
        for iteration in done + 1..=budget {
            let scale = known.take().unwrap_or_else(|| self.residual(level, x));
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
                known = Some(self.residual(level, x));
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
            let (column, face) = (&self.column, &self.face);
            let leaving = self.leaving(ineq, h_norm, stalls >= STALLS, |w, _| column[w] * face.norm(w));
            let Some(w) = leaving else { return Ok(iteration) };
            left = Some(self.working[w]);
            self.leave(w);
        }
        Err(Stop::Budget)
    }

    /// The method on a face of bounds alone at Z = I (see the module's
    /// doc): the face's step from the free joints' columns A_F, through the
    /// normal equations where they outnumber the rows (the step then meets
    /// every row), else by the QR factorisation of their independent
    /// columns, updated as joints join and leave; the multipliers are the
    /// gradient's entries. The level's result where it ends, `None` where it
    /// hands `x`, W and `run` on to the method: a row joined W, or the
    /// independent columns are ill-conditioned.
    #[allow(clippy::too_many_arguments)]
    fn on_free_joints(
        &mut self,
        ineq: &Inequalities<'_>,
        level: &Objective<'_>,
        a: MatRef<'_, f64>,
        blocks: &[usize],
        x: &mut [f64],
        budget: usize,
        run: &mut Run,
    ) -> Option<Result<usize, Stop>> {
        let (m, nz) = (level.b.len(), x.len());
        debug_assert!(level.null.ncols() == nz, "the shortcut is for Z = I");
        if self.working.iter().any(|c| matches!(c, Constraint::Row(_))) {
            return None;
        }
        // Of a joint's two bounds in W the first stays, as in the method's
        // face, where the second is dependent on it.
        self.p[..nz].fill(0.0);
        self.retain(|s, c| match c {
            Constraint::Upper(j) | Constraint::Lower(j) => std::mem::replace(&mut s.p[j], 1.0) == 0.0,
            Constraint::Row(_) => true,
        });
        // Is the QR factorisation that of the free joints' columns? Have the
        // normal equations declined this level (rows short of rank)?
        let mut factored = false;
        let mut try_normal = true;
        // (As in `solve`: the residual after a step that a leaving bound
        // did not move.)
        let mut known = None;
        while run.done < budget {
            if self.working.iter().any(|c| matches!(c, Constraint::Row(_))) {
                return None;
            }
            let scale = known.take().unwrap_or_else(|| self.residual(level, x));
            if !scale.is_finite() {
                return Some(Err(Stop::Numerical));
            }
            let free = (0..nz).filter(|&j| !self.member[2 * j] && !self.member[2 * j + 1]).count();
            self.p[..nz].fill(0.0);
            if try_normal && free > m && self.normal_step(a, m, nz, blocks) {
                factored = false;
                #[cfg(test)]
                {
                    self.paths.normal += 1;
                }
            } else {
                try_normal = try_normal && free <= m;
                if !factored {
                    self.free_qr.reset(m, 0, |_, _| 0.0);
                    self.free_columns.clear();
                    self.dependent.clear();
                    for j in 0..nz {
                        if !self.member[2 * j] && !self.member[2 * j + 1] {
                            self.admit(a, j)?;
                        }
                    }
                    factored = true;
                }
                if self.free_qr.condition() > FULL_RANK {
                    return None;
                }
                self.free_step(a, m)?;
                #[cfg(test)]
                if self.dependent.is_empty() {
                    self.paths.factored += 1;
                } else {
                    self.paths.spread += 1;
                }
            }
            run.done += 1;
            let unorm = self.p[..nz].iter().map(|v| v * v).sum::<f64>().sqrt();
            if !unorm.is_finite() {
                return Some(Err(Stop::Numerical));
            }
            let xmax = x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if unorm > NO_STEP * (1.0 + xmax) {
                let (alpha, blocking) = self.ratio_test(ineq, x, unorm, run.stalls >= STALLS, run.left);
                for (xj, pj) in x.iter_mut().zip(&self.p[..nz]) {
                    *xj += alpha * pj;
                }
                run.left = None;
                if let Some(c) = blocking {
                    if let Constraint::Upper(j) | Constraint::Lower(j) = c {
                        x[j] = if c == Constraint::Upper(j) { ineq.upper[j] } else { ineq.lower[j] };
                        if factored {
                            self.block(a, j)?;
                        }
                    }
                    self.mark(c);
                    run.stalls = if alpha == 0.0 { run.stalls + 1 } else { 0 };
                    continue;
                }
                run.stalls = 0;
                known = Some(self.residual(level, x));
            }
            // The multipliers: Aᵀ res = Σ μ_i n_i with n = ±e_j, as the
            // method's (B Q)ᵀ res at Z = I, whose norm is |Aᵀ res|.
            let res = &self.res[..m];
            let g = &mut self.w[..nz];
            for (j, gj) in g.iter_mut().enumerate() {
                let (first, last) = aligned(self.reach[j], m);
                *gj = dot(&a.col(j).try_as_col_major()?.as_slice()[first..last], &res[first..last]);
            }
            let h_norm = self.w[..nz].iter().map(|v| v * v).sum::<f64>().sqrt();
            if h_norm <= ROUNDING * scale * self.b_max * (m as f64).sqrt() || self.working.is_empty() {
                return Some(Ok(run.done));
            }
            let g = &self.w[..nz];
            let leaving = self.leaving(ineq, h_norm, run.stalls >= STALLS, |_, c| match c {
                Constraint::Upper(j) => g[j],
                Constraint::Lower(j) => -g[j],
                Constraint::Row(_) => f64::INFINITY, // (none is in W here)
            });
            let Some(w) = leaving else { return Some(Ok(run.done)) };
            let c = self.working.remove(w);
            let i = self.index(c);
            self.member[i] = false;
            run.left = Some(c);
            if let (Constraint::Upper(j) | Constraint::Lower(j), true) = (c, factored) {
                self.admit(a, j)?;
            }
        }
        Some(Err(Stop::Budget))
    }

    /// Free joint `j`'s column of A joins the QR factorisation, or, lying in
    /// the span of its columns, the dependent ones.
    fn admit(&mut self, a: MatRef<'_, f64>, j: usize) -> Option<()> {
        if self.free_qr.push(a.col(j).try_as_col_major()?.as_slice(), DEPENDENT) {
            self.free_columns.push(j);
        } else {
            self.dependent.push(j);
        }
        Some(())
    }

    /// Joint `j`, free until now, is at a bound: its column leaves, and a
    /// dependent column that no longer lies in the span of the rest joins
    /// the factorisation.
    fn block(&mut self, a: MatRef<'_, f64>, j: usize) -> Option<()> {
        if let Some(k) = self.dependent.iter().position(|&v| v == j) {
            self.dependent.remove(k);
            return Some(());
        }
        let k = self.free_columns.iter().position(|&v| v == j)?;
        self.free_qr.remove(k);
        self.free_columns.remove(k);
        let mut d = 0;
        while d < self.dependent.len() {
            let j = self.dependent[d];
            if self.free_qr.push(a.col(j).try_as_col_major()?.as_slice(), DEPENDENT) {
                self.free_columns.push(j);
                self.dependent.remove(d);
            } else {
                d += 1;
            }
        }
        Some(())
    }

    /// p on the free joints, the minimum-norm least squares of A_F p = res:
    /// with A_S = Q R and A_D = A_S C, every solution has p_S + C p_D =
    /// y = R⁻¹ Qᵀ res, and the least |p_S|² + |p_D|² of them has
    /// (I + CᵀC) p_D = Cᵀ y. `None` where A is not column-major.
    fn free_step(&mut self, a: MatRef<'_, f64>, m: usize) -> Option<()> {
        let (s, d) = (self.free_columns.len(), self.dependent.len());
        let (stride, vars) = (self.rhs.len(), self.vars);
        let y = &mut self.rhs[..m];
        y.copy_from_slice(&self.res[..m]);
        self.free_qr.apply_qt(y);
        self.free_qr.solve_r(y);
        if d > 0 {
            for (k, &j) in self.dependent.iter().enumerate() {
                let c = &mut self.coupling[k * stride..k * stride + m];
                c.copy_from_slice(a.col(j).try_as_col_major()?.as_slice());
                self.free_qr.apply_qt(c);
                self.free_qr.solve_r(c);
            }
            let column = |k: usize| &self.coupling[k * stride..k * stride + s];
            let pd = &mut self.u[..d];
            for (k, pk) in pd.iter_mut().enumerate() {
                for l in 0..=k {
                    self.gram[k * vars + l] = dot(column(k), column(l)) + if k == l { 1.0 } else { 0.0 };
                }
                *pk = dot(column(k), &y[..s]);
            }
            // I + CᵀC has every eigenvalue at least 1.
            if !cholesky(&mut self.gram, vars, 0, d, &mut self.gram_inverse) {
                return None;
            }
            lower_solve(&self.gram, vars, 0, d, &self.gram_inverse, pd);
            upper_solve(&self.gram, vars, 0, d, &self.gram_inverse, pd);
            for (k, (&j, &pk)) in self.dependent.iter().zip(pd.iter()).enumerate() {
                self.p[j] = pk;
                for (yi, ci) in y[..s].iter_mut().zip(column(k)) {
                    *yi -= ci * pk;
                }
            }
        }
        for (&j, &yj) in self.free_columns.iter().zip(y.iter()) {
            self.p[j] = yj;
        }
        Some(())
    }

    /// The constraint of W to leave: the most negative multiplier
    /// `mu(w, c)` below −MULTIPLIER · |h| (with `bland`, the first such in
    /// the constraints' order); fixed joints' bounds never leave.
    fn leaving(
        &self,
        ineq: &Inequalities<'_>,
        h_norm: f64,
        bland: bool,
        mu: impl Fn(usize, Constraint) -> f64,
    ) -> Option<usize> {
        let mut leaving: Option<(usize, f64)> = None;
        for (w, &c) in self.working.iter().enumerate() {
            if let Constraint::Upper(j) | Constraint::Lower(j) = c {
                if ineq.fixed(j) {
                    continue;
                }
            }
            let mu = mu(w, c);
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
        leaving.map(|(w, _)| w)
    }

    /// p = A_Fᵀ λ with A_F p = res (A_F: A with W's columns zeroed) by the
    /// normal equations; false where they decline.
    fn normal_step(&mut self, a: MatRef<'_, f64>, m: usize, nz: usize, blocks: &[usize]) -> bool {
        let mut free_a = self.free_a.as_mut().submatrix_mut(0, 0, m, nz);
        free_a.copy_from(a);
        for &c in &self.working {
            if let Constraint::Upper(j) | Constraint::Lower(j) = c {
                free_a.as_mut().col_mut(j).fill(0.0);
            }
        }
        self.normal.solve(free_a.as_ref(), &self.res[..m], blocks, &mut self.p[..nz])
    }

    /// res = b − A x; returns the size of the terms it sums.
    fn residual(&mut self, level: &Objective<'_>, x: &[f64]) -> f64 {
        let m = level.b.len();
        let (res, terms) = (&mut self.res[..m], &mut self.terms[..m]);
        match level.a {
            // Column by column (A is column-major), each over its reach.
            Some(a) => {
                res.fill(0.0);
                terms.fill(0.0);
                for (c, &xc) in x.iter().enumerate().filter(|(_, &xc)| xc != 0.0) {
                    let (first, last) = self.reach[c];
                    let column = a.col(c).subrows(first, last - first);
                    for ((r, t), aic) in res[first..last].iter_mut().zip(&mut terms[first..last]).zip(column.iter()) {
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

    /// Each column's reach in A: the rows outside which it is zero (the
    /// whole column where A's columns are not contiguous).
    fn reach(&mut self, a: MatRef<'_, f64>) {
        for (c, reach) in self.reach[..a.ncols()].iter_mut().enumerate() {
            *reach = a.col(c).try_as_col_major().map_or((0, a.nrows()), |column| nonzero_rows(column.as_slice()));
        }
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

#[cfg(test)]
mod tests {
    use faer::Mat;

    use super::super::normal::tests::{noise, tree};
    use super::*;

    /// A level of a tree (`normal`'s: a trunk and blocks of 6 rows on it and
    /// their own branch) and a box around 0 that the unconstrained optimum
    /// breaks.
    fn tree_level(trunk: usize, branches: usize, branch: usize, seed: &mut u64) -> (Mat<f64>, Vec<f64>, Vec<f64>) {
        let n = trunk + branches * branch;
        let a = tree(trunk, branches, branch, seed);
        let b = (0..6 * branches).map(|_| 3.0 * noise(seed)).collect();
        let bound = (0..n).map(|_| 0.1 + 0.4 * noise(seed).abs()).collect();
        (a, b, bound)
    }

    /// A column zero outside rows [first, last): `dot` over its aligned
    /// reach gives the whole column's dot bit for bit, for every reach of
    /// columns of up to 13 rows (every remainder of the chunks of 4).
    #[test]
    fn a_dot_over_the_aligned_reach_is_the_whole_columns_bit_for_bit() {
        let mut seed = 7;
        for m in 0..14 {
            for first in 0..=m {
                for last in first..=m {
                    let column: Vec<f64> =
                        (0..m).map(|i| if (first..last).contains(&i) { noise(&mut seed) } else { 0.0 }).collect();
                    let other: Vec<f64> = (0..m).map(|_| noise(&mut seed)).collect();
                    let (lo, hi) = aligned((first, last), m);
                    assert!(lo <= first.min(hi) && (first >= last || last <= hi) && hi <= m, "{m} {first} {last}");
                    let whole = dot(&column, &other);
                    let part = dot(&column[lo..hi], &other[lo..hi]);
                    assert!(whole.to_bits() == part.to_bits() || whole == 0.0 && part == 0.0, "{m} {first} {last}");
                }
            }
        }
        // Inside the whole chunks it stops at the chunk's end; past them it takes the rest.
        assert_eq!((aligned((5, 6), 13), aligned((5, 10), 13), aligned((5, 13), 13)), ((4, 8), (4, 12), (4, 13)));
    }

    /// Two equal columns in two rows: as many free joints as rows, so the QR
    /// path, and the second column dependent on the first. Of the solutions
    /// of x₀ + x₁ = 1 the least norm is (½, ½), not the first column's (1, 0).
    #[test]
    fn dependent_free_columns_share_the_step_by_the_least_norm() {
        let a = Mat::from_fn(2, 2, |_, _| 1.0);
        let (eye, no_rows) = (Mat::<f64>::identity(2, 2), Mat::<f64>::zeros(0, 2));
        let (lower, upper) = ([-10.0; 2], [10.0; 2]);
        let ineq = Inequalities { lower: &lower, upper: &upper, rows: no_rows.as_ref(), bounds: &[] };
        let b = [1.0, 1.0];
        let level = Objective {
            null: eye.as_ref(),
            a: Some(a.as_ref()),
            b: &b,
            projected: Some(a.as_ref()),
            blocks: Some(&[0]),
        };
        let mut engine = ActiveSet::new(2, 0, 2);
        let mut x = vec![0.0; 2];
        engine.solve(&ineq, &level, &mut x, 20, 1e-10).expect("solved");
        assert!((x[0] - 0.5).abs() < 1e-14 && (x[1] - 0.5).abs() < 1e-14, "{x:?}");
        assert_eq!((engine.paths.spread, engine.paths.handed_on), (1, 0), "{:?}", engine.paths);
    }

    #[test]
    fn the_face_of_bounds_at_z_identity_gives_the_methods_own_answer() {
        // Each level twice from x = 0 and no working set: with its blocks
        // (the shortcut: normal equations, then the kept QR of the free
        // columns) and without (the face basis and the orthogonal
        // decomposition throughout). Trees from joints to spare (every box
        // met) to too few (the rows met only in part, the face's columns
        // dependent within a branch).
        let mut seed = 11;
        let mut taken = 0;
        let mut paths = Paths::default();
        for (trunk, branches, branch, cases) in [(4, 2, 6, 40), (8, 4, 7, 25), (8, 8, 7, 10), (2, 3, 4, 40)] {
            let n = trunk + branches * branch;
            let m = 6 * branches;
            let eye = Mat::<f64>::identity(n, n);
            let no_rows = Mat::<f64>::zeros(0, n);
            let blocks: Vec<usize> = (0..branches).map(|k| 6 * k).collect();
            for case in 0..cases {
                let (a, b, bound) = tree_level(trunk, branches, branch, &mut seed);
                let lower: Vec<f64> = bound.iter().map(|v| -v).collect();
                let ineq = Inequalities { lower: &lower, upper: &bound, rows: no_rows.as_ref(), bounds: &[] };
                let mut answers = Vec::new();
                for with_blocks in [true, false] {
                    let level = Objective {
                        null: eye.as_ref(),
                        a: Some(a.as_ref()),
                        b: &b,
                        projected: Some(a.as_ref()),
                        blocks: with_blocks.then_some(&blocks[..]),
                    };
                    let mut engine = ActiveSet::new(n, 0, m);
                    let mut x = vec![0.0; n];
                    engine.solve(&ineq, &level, &mut x, 10 * n, 1e-10).expect("solved");
                    let p = engine.paths;
                    paths.normal += p.normal;
                    paths.factored += p.factored;
                    paths.spread += p.spread;
                    paths.handed_on += p.handed_on;
                    let f: f64 = (0..m).map(|i| ((0..n).map(|c| a[(i, c)] * x[c]).sum::<f64>() - b[i]).powi(2)).sum();
                    answers.push((x, f));
                }
                let ((fast, f_fast), (method, f_method)) = (&answers[0], &answers[1]);
                for (j, (&u, &v)) in fast.iter().zip(method).enumerate() {
                    assert!(lower[j] <= u && u <= bound[j], "{trunk}/{branches}/{branch} case {case}: x_{j} = {u} out");
                    assert!((u - v).abs() <= 1e-9, "{trunk}/{branches}/{branch} case {case}: x_{j} {u} vs {v}");
                }
                assert!((f_fast - f_method).abs() <= 1e-9 * (1.0 + f_method), "{f_fast} vs {f_method}");
                taken += 1;
            }
        }
        assert_eq!(taken, 115);
        // Every path of the shortcut was taken: the normal equations, the QR
        // factorisation, and faces whose free columns of a branch outnumber
        // its rows; and none of these levels needed the method.
        assert!(paths.normal > 0 && paths.factored > 0 && paths.spread > 0, "{paths:?}");
        assert_eq!(paths.handed_on, 0, "{paths:?}");
    }

    // Tiny levels whose optimum, working set, multipliers and iterations
    // follow by hand.

    /// min ½ |A x − b|² (A the identity where `a` is None) over
    /// x ∈ x₀ + span(`null`), in the box and below the rows n·x ≤ d.
    struct Level {
        lower: Vec<f64>,
        upper: Vec<f64>,
        rows: Mat<f64>,
        bounds: Vec<f64>,
        null: Mat<f64>,
        a: Option<Mat<f64>>,
        b: Vec<f64>,
    }

    /// How a level is solved: by the method with B = A Z computed or
    /// given, or with A's block (one) for the shortcut on faces of bounds.
    #[derive(Clone, Copy, Debug, PartialEq)]
    enum Path {
        Computed,
        Given,
        Shortcut,
    }

    const PATHS: [Path; 3] = [Path::Computed, Path::Given, Path::Shortcut];

    struct Solved {
        iterations: Result<usize, Stop>,
        x: Vec<f64>,
        working: Vec<Constraint>,
        paths: Paths,
    }

    impl Level {
        /// At Z = I in the box, A given by its rows (None: the identity).
        fn boxed(a: Option<&[&[f64]]>, b: &[f64], lower: &[f64], upper: &[f64]) -> Self {
            let n = lower.len();
            Self {
                lower: lower.to_vec(),
                upper: upper.to_vec(),
                rows: Mat::zeros(0, n),
                bounds: Vec::new(),
                null: Mat::identity(n, n),
                a: a.map(|a| Mat::from_fn(a.len(), n, |i, j| a[i][j])),
                b: b.to_vec(),
            }
        }

        fn with_rows(mut self, rows: &[(&[f64], f64)]) -> Self {
            self.rows = Mat::from_fn(rows.len(), self.lower.len(), |i, j| rows[i].0[j]);
            self.bounds = rows.iter().map(|&(_, d)| d).collect();
            self
        }

        fn along(mut self, null: Mat<f64>) -> Self {
            self.null = null;
            self
        }

        fn inequalities(&self) -> Inequalities<'_> {
            Inequalities { lower: &self.lower, upper: &self.upper, rows: self.rows.as_ref(), bounds: &self.bounds }
        }

        fn engine(&self) -> ActiveSet {
            ActiveSet::new(self.lower.len(), self.rows.nrows(), self.b.len())
        }

        fn solve(&self, path: Path, x: &[f64], working: &[Constraint], budget: usize) -> Solved {
            self.solve_with(&mut self.engine(), path, x, working, budget)
        }

        /// From `x` (on the constraints of `working`, which start W).
        fn solve_with(
            &self,
            engine: &mut ActiveSet,
            path: Path,
            x: &[f64],
            working: &[Constraint],
            budget: usize,
        ) -> Solved {
            let a = self.a.as_ref().map(|a| a.as_ref());
            let projected = match path {
                Path::Computed => None,
                _ => self.a.as_ref().map(|a| a * &self.null),
            };
            let level = Objective {
                null: self.null.as_ref(),
                a,
                b: &self.b,
                projected: projected.as_ref().map(|b| b.as_ref()),
                blocks: (path == Path::Shortcut).then_some(&[0][..]),
            };
            engine.set_working(working.iter().copied());
            engine.paths = Paths::default();
            let mut x = x.to_vec();
            let iterations = engine.solve(&self.inequalities(), &level, &mut x, budget, 1e-10);
            Solved { iterations, x, working: engine.working.clone(), paths: engine.paths }
        }
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(u, v)| (u - v).abs() <= 1e-14)
    }

    use Constraint::{Lower, Row, Upper};

    /// A = diag(2, 1, 4), b = (4, −3, 1) in [−1, 1]³: the unconstrained
    /// optimum (2, −3, ¼) clamped, (1, −1, ¼). From 0 along (2, −3, ¼)
    /// x₁'s bound is met first (at α = ⅓, x₀'s at ½), then along the rest
    /// of the way of x₀ and x₂, x₀'s (α = ¼): W in that order, a third step
    /// to x₂'s optimum, and the multipliers (Aᵀ res)₀ = 4 and −(Aᵀ res)₁ = 2
    /// both positive.
    fn clamped() -> Level {
        let a: [&[f64]; 3] = [&[2.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[0.0, 0.0, 4.0]];
        Level::boxed(Some(&a), &[4.0, -3.0, 1.0], &[-1.0; 3], &[1.0; 3])
    }

    #[test]
    fn a_box_clamps_the_unconstrained_optimum_of_a_diagonal_a() {
        let level = clamped();
        for path in PATHS {
            let s = level.solve(path, &[0.0; 3], &[], 20);
            assert_eq!(s.iterations, Ok(3), "{path:?}");
            assert!(s.x[..2] == [1.0, -1.0] && close(&s.x, &[1.0, -1.0, 0.25]), "{path:?}: {:?}", s.x);
            assert_eq!(s.working, [Lower(1), Upper(0)], "{path:?}");
            // As many free joints as rows: the QR factorisation, each step.
            let factored = if path == Path::Shortcut { 3 } else { 0 };
            assert_eq!((s.paths.normal, s.paths.factored, s.paths.spread, s.paths.handed_on), (0, factored, 0, 0));
        }
    }

    /// The budget counts iterations: 3 solve the level above, 2 do not.
    #[test]
    fn a_budget_short_of_the_iterations_stops_the_level() {
        let level = clamped();
        for path in PATHS {
            assert_eq!(level.solve(path, &[0.0; 3], &[], 2).iterations, Err(Stop::Budget), "{path:?}");
            assert_eq!(level.solve(path, &[0.0; 3], &[], 3).iterations, Ok(3), "{path:?}");
        }
    }

    /// The same engine for a second level: what the first left in W is
    /// gone once W is set again.
    #[test]
    fn an_engine_solves_a_level_alike_whatever_it_solved_before() {
        let level = clamped();
        for path in PATHS {
            let mut engine = level.engine();
            for _ in 0..2 {
                let s = level.solve_with(&mut engine, path, &[0.0; 3], &[], 20);
                assert_eq!((s.iterations, s.working), (Ok(3), vec![Lower(1), Upper(0)]), "{path:?}");
                assert!(close(&s.x, &[1.0, -1.0, 0.25]), "{path:?}: {:?}", s.x);
            }
        }
    }

    /// min ½ |x − (½, ½, −2)|² in [−1, 1]³ from (1, 0, −1) with x₀'s upper
    /// and x₂'s lower bound in W: on that face the step to (1, ½, −1), then
    /// x₀'s bound, whose multiplier (Aᵀ res)₀ = −½ is negative, leaves and
    /// x₀ goes to ½; x₂'s, −(Aᵀ res)₂ = 1, stays.
    #[test]
    fn a_warm_start_bound_that_holds_the_level_back_leaves() {
        let eye: [&[f64]; 3] = [&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[0.0, 0.0, 1.0]];
        let level = Level::boxed(Some(&eye), &[0.5, 0.5, -2.0], &[-1.0; 3], &[1.0; 3]);
        let nearest = Level::boxed(None, &[0.5, 0.5, -2.0], &[-1.0; 3], &[1.0; 3]);
        for (level, path) in PATHS.iter().map(|&p| (&level, p)).chain([(&nearest, Path::Computed)]) {
            let s = level.solve(path, &[1.0, 0.0, -1.0], &[Upper(0), Lower(2)], 20);
            assert_eq!(s.iterations, Ok(2), "{path:?}");
            assert!(close(&s.x, &[0.5, 0.5, -1.0]), "{path:?}: {:?}", s.x);
            assert_eq!(s.working, [Lower(2)], "{path:?}");
        }
    }

    /// min ½ |x − (1, 1)|² below x₀ + x₁ ≤ 1 (and x₀ − x₁ ≤ 5, far off):
    /// the projection (½, ½), met at α = ½ from 0, with the multiplier ½.
    /// The shortcut hands the level on once the row joins W.
    #[test]
    fn a_row_in_the_way_joins_the_working_set() {
        let eye: [&[f64]; 2] = [&[1.0, 0.0], &[0.0, 1.0]];
        let rows: [(&[f64], f64); 2] = [(&[1.0, -1.0], 5.0), (&[1.0, 1.0], 1.0)];
        let level = Level::boxed(Some(&eye), &[1.0, 1.0], &[-5.0; 2], &[5.0; 2]).with_rows(&rows);
        let nearest = Level::boxed(None, &[1.0, 1.0], &[-5.0; 2], &[5.0; 2]).with_rows(&rows);
        for (level, path) in PATHS.iter().map(|&p| (&level, p)).chain([(&nearest, Path::Computed)]) {
            let s = level.solve(path, &[0.0; 2], &[], 20);
            assert_eq!(s.iterations, Ok(2), "{path:?}");
            assert_eq!((s.x, s.working), (vec![0.5, 0.5], vec![Row(1)]), "{path:?}");
            let shortcut = (path == Path::Shortcut) as usize;
            assert_eq!((s.paths.factored, s.paths.handed_on), (shortcut, shortcut), "{path:?}");
        }
    }

    /// Along Z = (1, 1)/√2 only, min ½ |x − (2, 0)|² is at (1, 1); x₀ ≤ 0.6
    /// stops it at (0.6, 0.6), where the gradient along Z, (b − x)·Z =
    /// 0.8/√2, pushes against the bound: it stays.
    #[test]
    fn a_bound_meets_the_step_within_the_null_space() {
        let s = 0.5f64.sqrt();
        let eye: [&[f64]; 2] = [&[1.0, 0.0], &[0.0, 1.0]];
        let z = || Mat::from_fn(2, 1, |_, _| s);
        let level = Level::boxed(Some(&eye), &[2.0, 0.0], &[-2.0; 2], &[0.6, 2.0]).along(z());
        let nearest = Level::boxed(None, &[2.0, 0.0], &[-2.0; 2], &[0.6, 2.0]).along(z());
        for (level, path) in [(&level, Path::Computed), (&level, Path::Given), (&nearest, Path::Computed)] {
            let r = level.solve(path, &[0.0; 2], &[], 20);
            assert_eq!((r.iterations, r.working), (Ok(2), vec![Upper(0)]), "{path:?}");
            assert!(r.x[0] == 0.6 && (r.x[1] - 0.6).abs() <= 1e-15, "{path:?}: {:?}", r.x);
        }
    }

    /// x₁ fixed at ¼ (lower = upper), pulled down to −1: its upper bound
    /// joins W at the start and never leaves, though its multiplier is
    /// negative; x₀ goes to its optimum in one step. Started on its lower
    /// bound instead, that one stays, pulled up or down.
    #[test]
    fn a_fixed_joint_stays_on_its_bound() {
        let eye: [&[f64]; 2] = [&[1.0, 0.0], &[0.0, 1.0]];
        for (b1, working, kept) in
            [(-1.0, vec![], Upper(1)), (-1.0, vec![Lower(1)], Lower(1)), (1.0, vec![Lower(1)], Lower(1))]
        {
            let level = Level::boxed(Some(&eye), &[0.5, b1], &[-1.0, 0.25], &[1.0, 0.25]);
            for path in PATHS {
                let s = level.solve(path, &[0.0, 0.25], &working, 20);
                assert_eq!((s.iterations, s.working), (Ok(1), vec![kept]), "{path:?} {b1}");
                assert_eq!(s.x, [0.5, 0.25], "{path:?} {b1}");
            }
        }
    }

    /// The next double above `v`.
    fn above(v: f64) -> f64 {
        f64::from_bits(v.to_bits() + 1)
    }

    /// From (0, 1) (|x|∞ = 1), A = I and b = (s, 1): the face's step is
    /// (s, 0). At s = NO_STEP (1 + 1) exactly it is no step, the point is
    /// the optimum and x stays; just above, x₀ moves to s.
    #[test]
    fn a_step_of_exactly_no_step_is_none() {
        let eye: [&[f64]; 2] = [&[1.0, 0.0], &[0.0, 1.0]];
        let at = NO_STEP * 2.0;
        for (step, x0) in [(at, 0.0), (above(at), above(at))] {
            let level = Level::boxed(Some(&eye), &[step, 1.0], &[-2.0; 2], &[2.0; 2]);
            for path in PATHS {
                let s = level.solve(path, &[0.0, 1.0], &[], 20);
                assert_eq!((s.iterations, s.x), (Ok(1), vec![x0, 1.0]), "{path:?} {step:e}");
            }
        }
    }

    /// x = (X, 0) on x₁'s upper bound, A = a I, b = (a X, b₁) with b₁ < 0:
    /// x₁'s multiplier a b₁ says leave, and is all of Aᵀ res. Within
    /// ROUNDING of the level's terms (scale: |a X| + |a X|, by the largest
    /// row norm a and √m) it is rounding: the bound stays, the level is
    /// solved. At twice that it is not: the bound leaves, x₁ goes to b₁/a.
    #[test]
    fn a_gradient_within_rounding_of_the_terms_is_zero() {
        let x = 1e6;
        for a in [None, Some(4.0)] {
            let s = a.unwrap_or(1.0);
            let rounding = ROUNDING * (2.0 * s * x) * s * 2f64.sqrt();
            for (part, left) in [(0.75, false), (1.5, true)] {
                let b1 = -part * rounding / s;
                let rows: [&[f64]; 2] = [&[s, 0.0], &[0.0, s]];
                let level = Level::boxed(a.map(|_| &rows[..]), &[s * x, b1], &[-1.0; 2], &[2.0 * x, 0.0]);
                let paths: &[Path] = if a.is_some() { &PATHS } else { &[Path::Computed] };
                for &path in paths {
                    let r = level.solve(path, &[x, 0.0], &[Upper(1)], 20);
                    if left {
                        assert_eq!((r.iterations, r.working.len()), (Ok(2), 0), "{path:?} {a:?}");
                        assert!(
                            r.x[0] == x && (r.x[1] - b1 / s).abs() <= 1e-15 * b1.abs(),
                            "{path:?} {a:?}: {:?}",
                            r.x
                        );
                    } else {
                        assert_eq!(
                            (r.iterations, r.working, r.x),
                            (Ok(1), vec![Upper(1)], vec![x, 0.0]),
                            "{path:?} {a:?}"
                        );
                    }
                }
            }
        }
    }

    /// At (0, 0) on both upper bounds, A = I, b = (−2 MULTIPLIER, 2): the
    /// multipliers are b, |Aᵀ res| = 2 exactly. x₀'s is exactly
    /// −MULTIPLIER |Aᵀ res|, which is not negative: both stay. Just below,
    /// x₀'s bound leaves and x₀ goes to b₀.
    #[test]
    fn a_multiplier_of_exactly_the_tolerance_is_not_negative() {
        let eye: [&[f64]; 2] = [&[1.0, 0.0], &[0.0, 1.0]];
        let at = -MULTIPLIER * 2.0;
        for (b0, left) in [(at, false), (-above(-at), true)] {
            let level = Level::boxed(Some(&eye), &[b0, 2.0], &[-1.0; 2], &[0.0; 2]);
            for path in PATHS {
                let s = level.solve(path, &[0.0; 2], &[Upper(0), Upper(1)], 20);
                if left {
                    assert_eq!((s.iterations, s.working, s.x), (Ok(2), vec![Upper(1)], vec![b0, 0.0]), "{path:?}");
                } else {
                    assert_eq!(
                        (s.iterations, s.working, s.x),
                        (Ok(1), vec![Upper(0), Upper(1)], vec![0.0; 2]),
                        "{path:?}"
                    );
                }
            }
        }
    }

    /// From 0 in the box [0, 2] × [−2, 0]³, A = I, b = (−2, 1, 4, 3): each
    /// joint pushes on the bound it starts at, and every step is blocked at
    /// once, all four bounds in the way (α = 0). The first two degenerate
    /// steps take the fastest (x₂'s, then x₃'s), the rest Bland's rule:
    /// the first in the constraints' order, x₁'s upper bound before x₀'s
    /// lower, though x₀ moves faster and comes first among the joints.
    #[test]
    fn after_two_degenerate_steps_blands_rule_picks_the_blocking_bound() {
        let eye: [&[f64]; 4] =
            [&[1.0, 0.0, 0.0, 0.0], &[0.0, 1.0, 0.0, 0.0], &[0.0, 0.0, 1.0, 0.0], &[0.0, 0.0, 0.0, 1.0]];
        let level = Level::boxed(Some(&eye), &[-2.0, 1.0, 4.0, 3.0], &[0.0, -2.0, -2.0, -2.0], &[2.0, 0.0, 0.0, 0.0]);
        for path in PATHS {
            let s = level.solve(path, &[0.0; 4], &[], 20);
            assert_eq!((s.iterations, s.x), (Ok(5), vec![0.0; 4]), "{path:?}");
            assert_eq!(s.working, [Upper(2), Upper(3), Upper(1), Lower(0)], "{path:?}");
        }
    }

    /// Rows 10 x₀ ≤ 0 and x₁ ≤ 0 through the start 0, both in the way of
    /// the step (½, 1) to b: x₁'s moves faster for its size (1 against
    /// 5/10) and joins first.
    #[test]
    fn a_rows_rate_is_measured_against_its_size() {
        let eye: [&[f64]; 2] = [&[1.0, 0.0], &[0.0, 1.0]];
        let rows: [(&[f64], f64); 2] = [(&[10.0, 0.0], 0.0), (&[0.0, 1.0], 0.0)];
        let level = Level::boxed(Some(&eye), &[0.5, 1.0], &[-1.0; 2], &[1.0; 2]).with_rows(&rows);
        for path in PATHS {
            let s = level.solve(path, &[0.0; 2], &[], 20);
            assert_eq!((s.iterations, s.x), (Ok(3), vec![0.0; 2]), "{path:?}");
            assert_eq!(s.working, [Row(1), Row(0)], "{path:?}");
        }
    }

    /// A = [[1, c], [0, 1]] couples x₀ and x₁ (AᵀA = [[1, c], [c, 1 + c²]]);
    /// from 0 on both upper bounds (W in the order given) the multipliers
    /// are g = Aᵀ b. With g₁ − c g₀ ≥ 0, freeing x₀ alone (to g₀) is the
    /// optimum, x₁'s bound kept: one bound leaves, and a step, 2
    /// iterations. Freeing x₁ first drags x₀'s multiplier negative too, and
    /// x₁ must come back to its bound: 4.
    fn coupled(c: f64, g: [f64; 2]) -> Level {
        let a: [&[f64]; 2] = [&[1.0, c], &[0.0, 1.0]];
        Level::boxed(Some(&a), &[g[0], g[1] - c * g[0]], &[-5.0; 2], &[0.0; 2])
    }

    /// The most negative multiplier leaves, of equal ones the first in W
    /// (c = 1.5, g = (−1, −1): x₀'s, which is the right one).
    #[test]
    fn the_most_negative_multiplier_leaves_and_of_equal_ones_the_first() {
        for (g, working, iterations) in [
            ([-1.0, -1.0], [Upper(0), Upper(1)], 2),
            ([-1.0, -1.0], [Upper(1), Upper(0)], 4),
            ([-1.2, -1.0], [Upper(1), Upper(0)], 2),
        ] {
            let level = coupled(1.5, g);
            for path in PATHS {
                let s = level.solve(path, &[0.0; 2], &working, 20);
                assert_eq!((s.iterations, s.working), (Ok(iterations), vec![Upper(1)]), "{path:?} {g:?} {working:?}");
                assert!(close(&s.x, &[g[0], 0.0]), "{path:?}: {:?}", s.x);
            }
        }
    }

    /// The same as rows 4 x₀ ≤ 0 and x₁ ≤ 0: the multipliers are compared
    /// for the constraints' size, x₀'s g₀ = −1.2 below x₁'s −1 (not −1.2/4).
    #[test]
    fn a_rows_multiplier_is_measured_for_its_size() {
        let mut level = coupled(1.5, [-1.2, -1.0]);
        level = level.with_rows(&[(&[4.0, 0.0], 0.0), (&[0.0, 1.0], 0.0)]);
        level.upper = vec![5.0; 2];
        for path in PATHS {
            let s = level.solve(path, &[0.0; 2], &[Row(1), Row(0)], 20);
            assert_eq!((s.iterations, s.working), (Ok(2), vec![Row(1)]), "{path:?}");
            assert!(close(&s.x, &[-1.2, 0.0]), "{path:?}: {:?}", s.x);
        }
    }

    /// After two degenerate steps (x₂'s and x₃'s bounds joining at α = 0),
    /// Bland's rule picks the leaving one as well: of x₀'s and x₁'s, both
    /// negative, x₀'s, first in the constraints' order, though x₁'s is the
    /// more negative and first in W. (Here that is the right one, 4
    /// iterations: x₁'s would take 6.)
    #[test]
    fn after_two_degenerate_steps_blands_rule_picks_the_leaving_bound() {
        let a: [&[f64]; 4] =
            [&[1.0, 2.5, 0.0, 0.0], &[0.0, 1.0, 0.0, 0.0], &[0.0, 0.0, 1.0, 0.0], &[0.0, 0.0, 0.0, 1.0]];
        // Aᵀ b = (−1, −2, 3, 4).
        let level = Level::boxed(Some(&a), &[-1.0, 0.5, 3.0, 4.0], &[-5.0; 4], &[0.0; 4]);
        for path in PATHS {
            let s = level.solve(path, &[0.0; 4], &[Upper(1), Upper(0)], 20);
            assert_eq!((s.iterations, s.working), (Ok(4), vec![Upper(1), Upper(3), Upper(2)]), "{path:?}");
            assert!(close(&s.x, &[-1.0, 0.0, 0.0, 0.0]), "{path:?}: {:?}", s.x);
        }
    }

    /// One row, x₀ + x₁ + 2 x₂ = ±4, in [−0.9, 0.9] × [−1, 1]² from 0:
    /// three free joints for one row, so the normal equations' least-norm
    /// step, (1, 1, 2) · 4/6 (signs alike), blocked by x₂'s bound at α = ¾;
    /// then (1, 1, 0) · ½, by x₀'s at α = 0.8; with one free joint for the
    /// row the QR factorisation, x₁'s step 0.2 blocked half way, and on
    /// the corner (0.9, 1, 1) no step: the multipliers 0.1 (1, 1, 2) hold.
    #[test]
    fn the_normal_equations_step_while_free_joints_outnumber_the_rows() {
        for sign in [1.0, -1.0] {
            let (lower, upper) = ([-0.9, -1.0, -1.0], [0.9, 1.0, 1.0]);
            let level = Level::boxed(Some(&[&[1.0, 1.0, 2.0]]), &[4.0 * sign], &lower, &upper);
            let bound = |j| if sign > 0.0 { Upper(j) } else { Lower(j) };
            for path in PATHS {
                let s = level.solve(path, &[0.0; 3], &[], 20);
                assert_eq!((s.iterations, s.working), (Ok(4), vec![bound(2), bound(0), bound(1)]), "{path:?} {sign}");
                assert_eq!(s.x, upper.map(|v| sign * v), "{path:?} {sign}");
                let (normal, factored) = if path == Path::Shortcut { (2, 2) } else { (0, 0) };
                assert_eq!(
                    (s.paths.normal, s.paths.factored, s.paths.spread),
                    (normal, factored, 0),
                    "{path:?} {sign}"
                );
            }
        }
    }

    /// One row, x₀ + x₁ = −1 (x₂, which no row moves, has a zero column),
    /// from (1, 1, 0) on x₀'s and x₁'s upper bounds: one free joint for the
    /// row, the QR factorisation (x₂'s column dependent: step 0), x₀'s
    /// bound leaves (multipliers −3, −3), and then two free joints, the
    /// normal equations again: x₀ to −2.
    #[test]
    fn the_normal_equations_return_once_joints_leave_their_bounds() {
        let level = Level::boxed(Some(&[&[1.0, 1.0, 0.0]]), &[-1.0], &[-5.0; 3], &[1.0; 3]);
        for path in PATHS {
            let s = level.solve(path, &[1.0, 1.0, 0.0], &[Upper(0), Upper(1)], 20);
            assert_eq!((s.iterations, s.working, s.x), (Ok(2), vec![Upper(1)], vec![-2.0, 1.0, 0.0]), "{path:?}");
            let (spread, normal) = if path == Path::Shortcut { (1, 1) } else { (0, 0) };
            assert_eq!((s.paths.normal, s.paths.spread, s.paths.factored), (normal, spread, 0), "{path:?}");
        }
    }

    /// Rows x₀ + x₁ + x₂ = 0.9 and x₃ = −½ from (0, 0, 0, 1), x₃ on its
    /// upper bound: three free joints for two rows, but of rank 1, and the
    /// normal equations decline; the QR factorisation spreads the step
    /// over them (0.3 each) to x₀'s bound 0.1, then over x₁ and x₂ (0.3
    /// each), meeting the first row; x₃'s bound leaves (multiplier −1.5),
    /// and x₃ goes to −½. Declined once, the normal equations are not tried
    /// again, though the last free joints are of full rank.
    #[test]
    fn normal_equations_declined_are_not_tried_again() {
        let a: [&[f64]; 2] = [&[1.0, 1.0, 1.0, 0.0], &[0.0, 0.0, 0.0, 1.0]];
        let level = Level::boxed(Some(&a), &[0.9, -0.5], &[-1.0; 4], &[0.1, 1.0, 1.0, 1.0]);
        for path in PATHS {
            let s = level.solve(path, &[0.0, 0.0, 0.0, 1.0], &[Upper(3)], 20);
            assert_eq!((s.iterations, s.working), (Ok(3), vec![Upper(0)]), "{path:?}");
            assert!(close(&s.x, &[0.1, 0.4, 0.4, -0.5]), "{path:?}: {:?}", s.x);
            let spread = if path == Path::Shortcut { 3 } else { 0 };
            assert_eq!((s.paths.normal, s.paths.spread, s.paths.factored), (0, spread, 0), "{path:?}");
        }
    }

    /// Columns (1, 0) and (1, 10⁻⁸), independent but with a condition
    /// estimate past FULL_RANK: the shortcut hands the level on to the
    /// method, which meets A x = b = (1, 10⁻⁸) at (0, 1).
    #[test]
    fn ill_conditioned_free_columns_hand_the_level_on() {
        let a: [&[f64]; 2] = [&[1.0, 1.0], &[0.0, 1e-8]];
        let level = Level::boxed(Some(&a), &[1.0, 1e-8], &[-2.0; 2], &[2.0; 2]);
        for path in PATHS {
            let s = level.solve(path, &[0.0; 2], &[], 20);
            assert_eq!((s.iterations, s.working.len()), (Ok(1), 0), "{path:?}");
            assert!((s.x[0]).abs() <= 1e-7 && (s.x[1] - 1.0).abs() <= 1e-7, "{path:?}: {:?}", s.x);
            let handed_on = (path == Path::Shortcut) as usize;
            assert_eq!((s.paths.factored, s.paths.handed_on), (0, handed_on), "{path:?}");
        }
    }

    /// Columns (c, 0) and (0, 1): R = diag(c, 1), whose condition estimate
    /// is c · 1 exactly. At c = FULL_RANK the columns are of full rank and
    /// the QR factorisation steps to A⁻¹ b = (1, 1); just above, the level
    /// is handed on (and the method finds the same).
    #[test]
    fn free_columns_of_a_condition_of_exactly_full_rank_are_factored() {
        for (c, handed_on) in [(FULL_RANK, 0), (above(FULL_RANK), 1)] {
            let a: [&[f64]; 2] = [&[c, 0.0], &[0.0, 1.0]];
            let s = Level::boxed(Some(&a), &[c, 1.0], &[-2.0; 2], &[2.0; 2]).solve(Path::Shortcut, &[0.0; 2], &[], 20);
            assert_eq!(s.iterations, Ok(1), "{c}");
            assert!(close(&s.x, &[1.0, 1.0]), "{c}: {:?}", s.x);
            assert_eq!((s.paths.factored, s.paths.handed_on), (1 - handed_on, handed_on), "{c}");
        }
    }

    /// Columns e₀, e₁, e₀, e₁ (and a zero third row, so the normal
    /// equations decline): the QR factorisation holds x₀'s and x₁'s, x₂'s
    /// and x₃'s dependent, and the least-norm step (0.1, 1, 0.1, 1) towards
    /// b = (0.2, 2, 0) is blocked by x₁'s bound 0.1 at α = 0.1. With x₁'s
    /// column gone x₂'s stays dependent, x₃'s joins the factorisation and
    /// takes all of the second row: x₃ to its bound 1 (α = ½), then x₀ and
    /// x₂ share the rest of the first, to 0.1 each.
    #[test]
    fn a_dependent_column_joins_the_factorisation_once_a_joint_it_leaned_on_is_blocked() {
        let a: [&[f64]; 3] = [&[1.0, 0.0, 1.0, 0.0], &[0.0, 1.0, 0.0, 1.0], &[0.0; 4]];
        let level = Level::boxed(Some(&a), &[0.2, 2.0, 0.0], &[-1.0; 4], &[1.0, 0.1, 1.0, 1.0]);
        for path in PATHS {
            let s = level.solve(path, &[0.0; 4], &[], 20);
            assert_eq!((s.iterations, s.working), (Ok(3), vec![Upper(1), Upper(3)]), "{path:?}");
            assert!(close(&s.x, &[0.1, 0.1, 0.1, 1.0]), "{path:?}: {:?}", s.x);
            let spread = if path == Path::Shortcut { 3 } else { 0 };
            assert_eq!((s.paths.normal, s.paths.spread, s.paths.factored), (0, spread, 0), "{path:?}");
        }
    }

    /// The box [−1, 1]² × [−5, ∞) and rows x₂ ≤ 1, x₀ + x₂ ≤ 2, 2 x₁ ≤ 0,
    /// for the ratio test alone.
    fn ratio_level() -> Level {
        let rows: [(&[f64], f64); 3] = [(&[0.0, 0.0, 1.0], 1.0), (&[1.0, 0.0, 1.0], 2.0), (&[0.0, 2.0, 0.0], 0.0)];
        Level::boxed(None, &[0.0; 3], &[-1.0, -1.0, -5.0], &[1.0, 1.0, f64::INFINITY]).with_rows(&rows)
    }

    /// The ratio test along p from x (|p| the step's length), with W and
    /// the constraint that just left it.
    fn ratio(x: &[f64], p: &[f64], working: &[Constraint], left: Option<Constraint>) -> (f64, Option<Constraint>) {
        let level = ratio_level();
        let ineq = level.inequalities();
        let mut engine = level.engine();
        engine.p[..3].copy_from_slice(p);
        for i in 0..3 {
            engine.row_norm[i] = (0..3).map(|k| ineq.rows[(i, k)].powi(2)).sum::<f64>().sqrt();
        }
        engine.set_working(working.iter().copied());
        let unorm = p.iter().map(|v| v * v).sum::<f64>().sqrt();
        engine.ratio_test(&ineq, x, unorm, false, left)
    }

    /// A constraint in W, or the one that just left, is not in the way,
    /// though the point is on it and the step crosses it.
    #[test]
    fn the_working_set_and_the_constraint_just_left_do_not_block() {
        let (up, down) = ([0.5, -0.25, 0.0], [-0.5, -0.25, 0.0]);
        assert_eq!(ratio(&[1.0, 0.0, 0.0], &up, &[Upper(0)], None), (1.0, None));
        assert_eq!(ratio(&[1.0, 0.0, 0.0], &up, &[], Some(Upper(0))), (1.0, None));
        assert_eq!(ratio(&[1.0, 0.0, 0.0], &up, &[], None), (0.0, Some(Upper(0))));
        assert_eq!(ratio(&[-1.0, 0.0, 0.0], &down, &[Lower(0)], None), (1.0, None));
        assert_eq!(ratio(&[-1.0, 0.0, 0.0], &down, &[], Some(Lower(0))), (1.0, None));
        assert_eq!(ratio(&[-1.0, 0.0, 0.0], &down, &[], None), (0.0, Some(Lower(0))));
        // On x₀'s bound and the first two rows, (1, 0, 1) crosses all
        // three, x₀ + x₂ ≤ 2 the fastest for its size (2 for √2).
        let (x, p) = ([1.0, 0.0, 1.0], [1.0, 0.0, 1.0]);
        assert_eq!(ratio(&x, &p, &[Upper(0)], None), (0.0, Some(Row(1))));
        assert_eq!(ratio(&x, &p, &[Upper(0), Row(1)], None), (0.0, Some(Row(0))));
        assert_eq!(ratio(&x, &p, &[Upper(0)], Some(Row(1))), (0.0, Some(Row(0))));
        // x₀'s bound and x₂ ≤ 1 at the same rate: the first, the joint's.
        assert_eq!(ratio(&x, &p, &[], Some(Row(1))), (0.0, Some(Upper(0))));
    }

    /// A constraint moved along by exactly DEPENDENT |p| is not moved along:
    /// x₁'s bounds at p₁ = ±10⁻⁹ |p| and the row 2 x₁ ≤ 0 at a rate of
    /// 10⁻⁹ |p| for its size 2, each with the point on it, do not block;
    /// x₀'s bound, at α = ½, does. Just beyond, they block at once.
    #[test]
    fn a_rate_of_exactly_dependent_is_none() {
        let at = DEPENDENT * 2.0;
        for (p1, blocked) in [(at, false), (above(at), true)] {
            let p = [2.0, p1, 0.0];
            let upper = if blocked { (0.0, Some(Upper(1))) } else { (0.5, Some(Upper(0))) };
            let lower = if blocked { (0.0, Some(Lower(1))) } else { (0.5, Some(Upper(0))) };
            let row = if blocked { (0.0, Some(Row(2))) } else { (0.5, Some(Upper(0))) };
            assert_eq!(ratio(&[0.0, 1.0, 0.0], &p, &[], Some(Row(2))), upper, "{p1:e}");
            assert_eq!(ratio(&[0.0, -1.0, 0.0], &[2.0, -p1, 0.0], &[], None), lower, "{p1:e}");
            assert_eq!(ratio(&[0.0, 0.0, 0.0], &p, &[], None), row, "{p1:e}");
        }
    }

    /// Of a lower bound and a row met at once (α = 0), the faster: x₀'s
    /// lower bound at rate 3 before 2 x₁ ≤ 0 at 2 for its size 2.
    #[test]
    fn a_lower_bound_s_rate_is_how_fast_the_joint_goes_down() {
        assert_eq!(ratio(&[-1.0, 0.0, -1.0], &[-3.0, 1.0, 0.0], &[], None), (0.0, Some(Lower(0))));
        assert_eq!(ratio(&[-1.0, 0.0, -1.0], &[-0.5, 1.0, 0.0], &[], None), (0.0, Some(Row(2))));
    }

    /// A non-finite b ends the level at once.
    #[test]
    fn a_non_finite_goal_is_a_numerical_stop() {
        for b in [f64::NAN, f64::INFINITY] {
            let level = Level::boxed(Some(&[&[1.0, 1.0]]), &[b], &[-1.0; 2], &[1.0; 2]);
            for path in PATHS {
                assert_eq!(level.solve(path, &[0.0; 2], &[], 20).iterations, Err(Stop::Numerical), "{path:?}");
            }
        }
    }

    /// n_cᵀ v and d_c − n_cᵀ x of each kind of constraint.
    #[test]
    fn a_constraints_rate_and_slack() {
        let rows = Mat::from_fn(1, 2, |_, j| [2.0, -3.0][j]);
        let ineq = Inequalities { lower: &[-1.0, -4.0], upper: &[2.0, 5.0], rows: rows.as_ref(), bounds: &[7.0] };
        let x = [0.5, 1.5];
        let along = [Upper(1), Lower(1), Row(0)].map(|c| ineq.along(c, &x));
        let slack = [Upper(0), Lower(0), Upper(1), Lower(1), Row(0)].map(|c| ineq.slack(c, &x));
        assert_eq!(along, [1.5, -1.5, -3.5]);
        assert_eq!(slack, [1.5, 1.5, 3.5, 5.5, 10.5]);
    }

    /// Both bounds of a joint are two constraints of W, each marked once.
    #[test]
    fn the_working_set_holds_each_constraint_once() {
        let mut engine = ActiveSet::new(2, 1, 2);
        engine.set_working([Upper(0), Lower(0), Upper(0), Row(0), Lower(1), Lower(0)]);
        assert_eq!(engine.working, [Upper(0), Lower(0), Row(0), Lower(1)]);
        let marked: Vec<usize> = (0..5).filter(|&i| engine.member[i]).collect();
        assert_eq!(marked, [0, 1, 3, 4]);
        engine.retain_working(|c| c != Lower(0));
        assert_eq!(engine.working, [Upper(0), Row(0), Lower(1)]);
        assert_eq!((0..5).filter(|&i| engine.member[i]).collect::<Vec<_>>(), [0, 3, 4]);
        engine.clear_working();
        assert!(engine.working.is_empty() && !engine.member.contains(&true));
    }
}
