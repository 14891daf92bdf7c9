//! One priority level as a clarabel QP, built once with a fixed sparsity
//! pattern and refreshed in place every step.
//!
//! Variables x = (θ̇, s), one slack per task row, so P is diagonal however
//! dense the task rows are: min ½ ε|θ̇|² + ½ Σ w s² subject to
//! - task rows (zero cone):       A θ̇ − s = b
//! - inequalities (non-negative): C θ̇ ≤ d  (joint box, clearance, and the
//!   rows of higher levels held within a tolerance of their optimum).
//!
//! The dense scratch `a` holds every row of the constraint matrix; a step
//! writes it and gathers the pattern's values into clarabel's CSC order.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};

use super::QpSettings;

pub(crate) struct LevelQp {
    n: usize,
    eq_rows: usize,
    rows: usize,
    /// Column-major rows × (n + eq_rows); only the pattern's entries are read.
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    solver: DefaultSolver<f64>,
}

/// The outcome of one level's solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct LevelSolve {
    pub status: SolverStatus,
    pub iterations: u32,
}

impl LevelQp {
    /// `pattern(row, col)` says which entries of the θ̇ columns can be
    /// non-zero; rows 0..eq_rows are task rows (their slack column is added
    /// here), the rest inequalities. `weights` has one entry per task row.
    pub fn new(
        n: usize,
        eq_rows: usize,
        ineq_rows: usize,
        weights: &[f64],
        pattern: impl Fn(usize, usize) -> bool,
        settings: &QpSettings,
    ) -> Result<Self, String> {
        assert_eq!(weights.len(), eq_rows);
        let rows = eq_rows + ineq_rows;
        let nvars = n + eq_rows;
        let mut colptr = Vec::with_capacity(nvars + 1);
        let mut rowval = Vec::new();
        colptr.push(0);
        for col in 0..n {
            rowval.extend((0..rows).filter(|&r| pattern(r, col)));
            colptr.push(rowval.len());
        }
        for k in 0..eq_rows {
            rowval.push(k);
            colptr.push(rowval.len());
        }
        // Structural values only; equilibration is off, so they do not matter.
        let nzval = vec![1.0; rowval.len()];
        let a_csc = CscMatrix::new(rows, nvars, colptr.clone(), rowval.clone(), nzval.clone());
        let mut p_diag: Vec<f64> = vec![settings.regularization; n];
        p_diag.extend_from_slice(weights);
        let p = CscMatrix::new(nvars, nvars, (0..=nvars).collect(), (0..nvars).collect(), p_diag);
        let q = vec![0.0; nvars];
        let b = vec![0.0; rows];
        let cones = [ZeroConeT(eq_rows), NonnegativeConeT(ineq_rows)];
        let solver = DefaultSolver::new(&p, &q, &a_csc, &b, &cones, clarabel_settings(settings))
            .map_err(|e| format!("clarabel refused the level: {e:?}"))?;
        if !solver.is_data_update_allowed() {
            return Err("clarabel changed the problem's structure; in-place updates are impossible".into());
        }
        Ok(Self { n, eq_rows, rows, a: vec![0.0; rows * nvars], b, colptr, rowval, nzval, solver })
    }

    /// Entry (row, col) of the dense scratch.
    #[inline]
    pub fn at(&mut self, row: usize, col: usize) -> &mut f64 {
        &mut self.a[row + col * self.rows]
    }

    /// Solves with the scratch's current rows and `b`; writes θ̇ into `x`.
    pub fn solve(&mut self, x: &mut [f64]) -> LevelSolve {
        for k in 0..self.eq_rows {
            let r = self.rows;
            self.a[k + (self.n + k) * r] = -1.0;
        }
        for col in 0..self.n + self.eq_rows {
            for idx in self.colptr[col]..self.colptr[col + 1] {
                self.nzval[idx] = self.a[self.rowval[idx] + col * self.rows];
            }
        }
        // Same pattern and sizes as at set-up, so the updates cannot fail.
        let updated = self.solver.update_A(&self.nzval).and_then(|_| self.solver.update_b(&self.b));
        if updated.is_err() {
            return LevelSolve { status: SolverStatus::NumericalError, iterations: 0 };
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        x.copy_from_slice(&sol.x[..self.n]);
        LevelSolve { status: sol.status, iterations: sol.iterations }
    }
}

impl LevelQp {
    /// Writes inequality rows `row` and `row + 1` as |a θ̇ − held| ≤ tol (1 +
    /// |held|), the band a row of a level above is held in; returns the row
    /// after them.
    pub fn hold(&mut self, row: usize, a: faer::RowRef<'_, f64>, held: f64, tol: f64) -> usize {
        let slack = tol * (1.0 + held.abs());
        for c in 0..self.n {
            *self.at(row, c) = a[c];
            *self.at(row + 1, c) = -a[c];
        }
        self.b[row] = held + slack;
        self.b[row + 1] = -(held - slack);
        row + 2
    }

    /// Does the last solution sit on inequality `row` (counted from the first
    /// inequality), to 1e-7? The slack decides, not the multiplier: a bound
    /// held only by the tiny regularisation has a multiplier near zero but is
    /// active all the same.
    pub fn is_active(&self, row: usize) -> bool {
        let r = self.eq_rows + row;
        self.solver.solution.s[r] < 1e-7 * (1.0 + self.b[r].abs())
    }
}

fn clarabel_settings(s: &QpSettings) -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .equilibrate_enable(false)
        .max_iter(s.max_iterations)
        .tol_gap_abs(s.tolerance)
        .tol_gap_rel(s.tolerance)
        .tol_feas(s.tolerance)
        .iterative_refinement_enable(s.iterative_refinement)
        .build()
        .expect("these clarabel settings are valid")
}
