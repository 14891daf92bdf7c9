//! The last resort, where the active-set method ran out of budget: each
//! remaining level as a clarabel QP, built once with a fixed pattern and
//! refreshed in place. clarabel is an interior-point method: its answer
//! keeps the levels above within a band (`level_tolerance`) rather than
//! exactly, and its constraints to its own tolerance, so it is checked
//! before it is taken.
//!
//! Variables x = (θ̇, s), one slack per task row, so P is diagonal however
//! dense the task rows are: min ½ ε|θ̇|² + ½ Σ w s² subject to
//! - task rows (zero cone):       A θ̇ − s = b
//! - inequalities (non-negative): C θ̇ ≤ d, in the order of [`Layout`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus, ZeroConeT,
};
use faer::RowRef;

use super::report::{LevelOutcome, LevelReport};
use super::tolerance::CLARABEL_MARGIN;
use super::{Level, QpError, QpSettings};

/// A damper row not in use: far beyond any joint speed.
const LOOSE: f64 = 1e6;

/// The rows of one level's clarabel QP, in order: its task rows, the joint
/// box (upper bounds, then lower), each row of the levels above held both
/// ways, the damper slots, and each free joint's row held both ways.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Layout {
    pub tasks: usize,
    pub joints: usize,
    pub held: usize,
    pub dampers: usize,
    pub free: usize,
}

/// What a row of the layout is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Row {
    Task(usize),
    Upper(usize),
    Lower(usize),
    /// Row i of the levels above (counted across them), and which side.
    Held(usize),
    Damper(usize),
    Free(usize),
}

impl Layout {
    pub fn rows(&self) -> usize {
        self.tasks + 2 * self.joints + 2 * self.held + self.dampers + 2 * self.free
    }

    /// What row r is.
    pub fn row(&self, r: usize) -> Row {
        let mut r = r;
        if r < self.tasks {
            return Row::Task(r);
        }
        r -= self.tasks;
        if r < 2 * self.joints {
            return if r < self.joints { Row::Upper(r) } else { Row::Lower(r - self.joints) };
        }
        r -= 2 * self.joints;
        if r < 2 * self.held {
            return Row::Held(r / 2);
        }
        r -= 2 * self.held;
        if r < self.dampers {
            return Row::Damper(r);
        }
        Row::Free((r - self.dampers) / 2)
    }

    pub fn upper(&self, j: usize) -> usize {
        self.tasks + j
    }

    pub fn lower(&self, j: usize) -> usize {
        self.tasks + self.joints + j
    }

    pub fn held(&self, i: usize) -> usize {
        self.tasks + 2 * self.joints + 2 * i
    }

    pub fn damper(&self, i: usize) -> usize {
        self.tasks + 2 * self.joints + 2 * self.held + i
    }

    pub fn free(&self, r: usize) -> usize {
        self.damper(self.dampers) + 2 * r
    }
}

/// One level as a clarabel QP.
pub(crate) struct LevelQp {
    layout: Layout,
    /// Column-major rows × (n + tasks); only the pattern's entries are read.
    a: Vec<f64>,
    b: Vec<f64>,
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    nzval: Vec<f64>,
    solver: DefaultSolver<f64>,
}

impl LevelQp {
    /// `pattern(row, col)` says which entries of the θ̇ columns can be
    /// non-zero; `weights` has one entry per task row.
    pub fn new(
        layout: Layout,
        weights: &[f64],
        pattern: impl Fn(Row, usize) -> bool,
        settings: &QpSettings,
    ) -> Result<Self, QpError> {
        let (n, eq) = (layout.joints, layout.tasks);
        assert_eq!(weights.len(), eq);
        let rows = layout.rows();
        let nvars = n + eq;
        let mut colptr = Vec::with_capacity(nvars + 1);
        let mut rowval = Vec::new();
        colptr.push(0);
        for col in 0..n {
            rowval.extend((0..rows).filter(|&r| pattern(layout.row(r), col)));
            colptr.push(rowval.len());
        }
        for k in 0..eq {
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
        let cones = [ZeroConeT(eq), NonnegativeConeT(rows - eq)];
        let solver = DefaultSolver::new(&p, &q, &a_csc, &b, &cones, clarabel_settings(settings))?;
        if !solver.is_data_update_allowed() {
            return Err(QpError::Pattern);
        }
        Ok(Self { layout, a: vec![0.0; rows * nvars], b, colptr, rowval, nzval, solver })
    }

    #[inline]
    fn at(&mut self, row: usize, col: usize) -> &mut f64 {
        let rows = self.layout.rows();
        &mut self.a[row + col * rows]
    }

    /// Writes rows `row` and `row + 1` as |a θ̇ − held| ≤ tol (1 + |held|).
    fn hold(&mut self, row: usize, a: RowRef<'_, f64>, held: f64, tol: f64) {
        let slack = tol * (1.0 + held.abs());
        for c in 0..self.layout.joints {
            *self.at(row, c) = a[c];
            *self.at(row + 1, c) = -a[c];
        }
        self.b[row] = held + slack;
        self.b[row + 1] = -(held - slack);
    }

    /// Solves with the rows written; θ̇ into `x`.
    fn solve(&mut self, x: &mut [f64]) -> (SolverStatus, u32) {
        let (n, eq, rows) = (self.layout.joints, self.layout.tasks, self.layout.rows());
        for k in 0..eq {
            self.a[k + (n + k) * rows] = -1.0;
        }
        for col in 0..n + eq {
            for idx in self.colptr[col]..self.colptr[col + 1] {
                self.nzval[idx] = self.a[self.rowval[idx] + col * rows];
            }
        }
        // Same pattern and sizes as at set-up, so the updates cannot fail.
        let updated = self.solver.update_A(&self.nzval).and_then(|_| self.solver.update_b(&self.b));
        if updated.is_err() {
            return (SolverStatus::NumericalError, 0);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        x.copy_from_slice(&sol.x[..n]);
        (sol.status, sol.iterations)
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

/// Is row `a` at `x` within the band `tol` a level's QP held it in around
/// `held`, allowing for `shift`, how far projecting onto the box moved any
/// θ̇_j? Twice the band: the solver may sit on its edge, a feasibility
/// tolerance beyond.
fn within_band(a: RowRef<'_, f64>, x: &[f64], held: f64, tol: f64, shift: f64) -> bool {
    let (mut ax, mut norm) = (0.0, 0.0);
    for (c, xc) in x.iter().enumerate() {
        ax += a[c] * xc;
        norm += a[c].abs();
    }
    (ax - held).abs() <= 2.0 * tol * (1.0 + held.abs()) + 2.0 * norm * shift
}

impl super::QpResolver {
    /// clarabel, level by level from level `from`, with θ̇ in `x` the
    /// optimum of the levels above it; the first level it could not solve,
    /// if any (`x` then the optimum of the levels above that one).
    pub(super) fn solve_clarabel(&mut self, from: usize, x: &mut [f64]) -> Option<usize> {
        let n = x.len();
        let tol = self.settings.level_tolerance;
        let hard = &self.hard;
        for level in &mut self.levels[..from] {
            keep_achieved(level, x);
        }
        for k in from..self.levels.len() {
            let start = std::time::Instant::now();
            let (above, rest) = self.levels.split_at_mut(k);
            let level: &mut Level = &mut rest[0];
            let qp = &mut level.qp;
            let layout = qp.layout;
            for r in 0..level.rows {
                for c in 0..n {
                    *qp.at(r, c) = level.a[(r, c)];
                }
                qp.b[r] = level.b[r];
            }
            for j in 0..n {
                *qp.at(layout.upper(j), j) = 1.0;
                qp.b[layout.upper(j)] = hard.upper[j];
                *qp.at(layout.lower(j), j) = -1.0;
                qp.b[layout.lower(j)] = -hard.lower[j];
            }
            let mut i = 0;
            for higher in above.iter() {
                for (r, &achieved) in higher.achieved.iter().enumerate() {
                    qp.hold(layout.held(i), higher.kept().row(r), achieved, tol);
                    i += 1;
                }
            }
            for d in 0..layout.dampers {
                let row = layout.damper(d);
                let used = d < hard.dampers;
                for c in 0..n {
                    *qp.at(row, c) = if used { hard.normal[(d, c)] } else { 0.0 };
                }
                qp.b[row] = if used { hard.bound[d] - CLARABEL_MARGIN } else { LOOSE };
            }
            for r in 0..layout.free {
                qp.hold(layout.free(r), hard.free.a.as_ref().row(r), hard.free.b[r], tol);
            }
            let (status, iterations) = qp.solve(&mut self.y);
            let report: &mut LevelReport = &mut self.report.levels[k];
            report.outcome = LevelOutcome::Clarabel(status);
            report.iterations = iterations;
            report.micros = start.elapsed().as_secs_f64() * 1e6;
            let solved = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved)
                && self.y.iter().all(|v| v.is_finite());
            if !solved {
                return Some(k);
            }
            // Solver tolerance can leave θ̇ a hair outside the box: project,
            // then make sure the dampers and the rows held for the levels
            // above still hold (an AlmostSolved answer may be loose).
            let mut shift = 0.0f64;
            for ((yj, lo), hi) in self.y.iter_mut().zip(&hard.lower).zip(&hard.upper) {
                let clamped = yj.clamp(*lo, *hi);
                shift = shift.max((clamped - *yj).abs());
                *yj = clamped;
            }
            let y = &self.y;
            let held = above
                .iter()
                .all(|h| h.achieved.iter().enumerate().all(|(r, &v)| within_band(h.kept().row(r), y, v, tol, shift)))
                && (0..hard.free.rows())
                    .all(|r| within_band(hard.free.a.as_ref().row(r), y, hard.free.b[r], tol, shift));
            if !held || !hard.holds(y) {
                return Some(k);
            }
            keep_achieved(level, y);
            x.copy_from_slice(y);
        }
        None
    }
}

/// The level's kept rows at `x`, for the levels below to hold.
fn keep_achieved(level: &mut Level, x: &[f64]) {
    let kept = level.kept.as_ref().map_or(level.a.as_ref(), |k| k.as_ref());
    for (r, achieved) in level.achieved.iter_mut().enumerate() {
        *achieved = (0..x.len()).map(|c| kept[(r, c)] * x[c]).sum();
    }
}
