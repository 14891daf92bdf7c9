//! Feasibility before the levels. The start keeps the box, but may break a
//! free joint's row or a damper; then, in that order of priority,
//!
//! 1. the free joints' rows, the dynamics of a limp joint that no command
//!    can change: min |A_f θ̇ − b_f|² in the box;
//! 2. the dampers, without moving the rows of 1 (in their null space):
//!    min ½ |s|² over (θ̇, s ≥ 0), θ̇ in the box, n_iᵀ θ̇ − s_i ≤ d_i for each
//!    broken damper i (the others kept), from s at the violation;
//!
//! each by the same active-set method. An optimum of 0 means they can all
//! hold. When they cannot, that is a true conflict, and the acceleration
//! bounds give way: first of the joints that move the conflicting rows,
//! then of every joint, each only as far as the feasible point found needs.
//! What still cannot be met within the position and velocity limits is kept
//! at its least violation (a damper's bound moved out by its slack, a free
//! joint's row held where it is) and reported.

use faer::{Mat, MatRef};

use super::active_set::{ActiveSet, Constraint, Inequalities, Objective, Stop};
use super::hard::Hard;
use super::report::Conflicts;
use super::tolerance::{CONFLICT, FEASIBLE};

pub(crate) struct Feasibility {
    n: usize,
    lower: Vec<f64>,
    upper: Vec<f64>,
    rows: Mat<f64>,
    bounds: Vec<f64>,
    a: Mat<f64>,
    b: Vec<f64>,
    eye: Mat<f64>,
    /// The moves of the dampers' phase: the free joints' null space, and
    /// the slacks.
    null: Mat<f64>,
    z: Vec<f64>,
    /// Per damper: its slack's index among the variables, if broken.
    slack: Vec<Option<usize>>,
    /// The damper bounds as written, before slacks moved them.
    written: Vec<f64>,
}

impl Feasibility {
    pub fn new(n: usize, dampers: usize) -> Self {
        let vars = n + dampers;
        Self {
            n,
            lower: vec![0.0; vars],
            upper: vec![0.0; vars],
            rows: Mat::zeros(dampers, vars),
            bounds: vec![0.0; dampers],
            a: Mat::zeros(dampers, vars),
            b: vec![0.0; dampers],
            eye: Mat::identity(n, n),
            null: Mat::zeros(vars, vars),
            z: vec![0.0; vars],
            slack: vec![None; dampers],
            written: vec![0.0; dampers],
        }
    }

    /// Makes `x` (in the box) keep every free joint's row and damper, as
    /// described above; `free_null` spans the null space of the free
    /// joints' rows. `hard` keeps the box and damper bounds that then hold,
    /// `conflicts` what could not.
    #[allow(clippy::too_many_arguments)]
    pub fn reach(
        &mut self,
        engine: &mut ActiveSet,
        hard: &mut Hard,
        free_null: MatRef<'_, f64>,
        x: &mut [f64],
        budget: usize,
        rcond: f64,
        conflicts: &mut Conflicts,
    ) -> Result<(), Stop> {
        let n = self.n;
        if free_residual(hard, x) > CONFLICT {
            engine.retain_working(|c| !matches!(c, Constraint::Row(_)));
            let mut left = self.free_rows(engine, hard, x, budget, rcond)?;
            for every in [false, true] {
                if left <= CONFLICT {
                    break;
                }
                for j in 0..n {
                    let moves = (0..hard.free.rows()).any(|r| row_broken(hard, x, r) && hard.free.a[(r, j)] != 0.0);
                    if every || moves {
                        hard.release(j);
                    }
                }
                release_working(engine, hard, x);
                left = self.free_rows(engine, hard, x, budget, rcond)?;
            }
            if left > CONFLICT {
                conflicts.free_residual = left;
            }
        }
        if !hard.holds(x) {
            let d = hard.dampers;
            self.written[..d].copy_from_slice(&hard.bound[..d]);
            let mut left = self.dampers(engine, hard, free_null, x, budget, rcond)?;
            for every in [false, true] {
                if left <= CONFLICT {
                    break;
                }
                for j in 0..n {
                    let moves = (0..d).any(|i| self.broken(i) && hard.normal[(i, j)] != 0.0);
                    if every || moves {
                        hard.release(j);
                    }
                }
                hard.bound[..d].copy_from_slice(&self.written[..d]);
                release_working(engine, hard, x);
                left = self.dampers(engine, hard, free_null, x, budget, rcond)?;
            }
            for i in 0..d {
                if let Some(s) = self.slack[i] {
                    let need = self.z[s];
                    hard.bound[i] += need;
                    if need > CONFLICT {
                        conflicts.dampers.push((hard.pair[i], need));
                    }
                }
            }
        }
        // A released joint's bounds open only as far as this point needs.
        for (j, &xj) in x.iter().enumerate() {
            hard.lower[j] = hard.tight_lower[j].min(xj).max(hard.lower[j]);
            hard.upper[j] = hard.tight_upper[j].max(xj).min(hard.upper[j]);
        }
        Ok(())
    }

    /// Was damper i given a slack it still needs?
    fn broken(&self, i: usize) -> bool {
        self.slack[i].is_some_and(|s| self.z[s] > CONFLICT)
    }

    /// The least squares of the free joints' rows in the box, from `x`;
    /// returns the largest relative residual left.
    fn free_rows(
        &mut self,
        engine: &mut ActiveSet,
        hard: &Hard,
        x: &mut [f64],
        budget: usize,
        rcond: f64,
    ) -> Result<f64, Stop> {
        let n = self.n;
        let ineq = Inequalities {
            lower: &hard.lower,
            upper: &hard.upper,
            rows: self.rows.as_ref().submatrix(0, 0, 0, n),
            bounds: &[],
        };
        let free = &hard.free;
        let objective = Objective {
            null: self.eye.as_ref().submatrix(0, 0, n, n),
            a: Some(free.a.as_ref()),
            b: &free.b,
            projected: None,
            blocks: None,
        };
        engine.solve(&ineq, &objective, x, budget, rcond)?;
        Ok(free_residual(hard, x))
    }

    /// The least violation of the dampers from `x` in the null space of the
    /// free joints' rows, into `x` (and the slacks into `z`); returns the
    /// largest slack needed.
    fn dampers(
        &mut self,
        engine: &mut ActiveSet,
        hard: &Hard,
        free_null: MatRef<'_, f64>,
        x: &mut [f64],
        budget: usize,
        rcond: f64,
    ) -> Result<f64, Stop> {
        let (n, d, r0) = (self.n, hard.dampers, free_null.ncols());
        let ineq = hard.inequalities();
        let mut vars = n;
        for i in 0..d {
            let slack = ineq.slack(Constraint::Row(i), x);
            self.slack[i] = (slack < -FEASIBLE * (1.0 + hard.bound[i].abs())).then(|| {
                vars += 1;
                vars - 1
            });
        }
        let v = vars - n;
        self.lower[..n].copy_from_slice(&hard.lower);
        self.upper[..n].copy_from_slice(&hard.upper);
        self.lower[n..vars].fill(0.0);
        self.upper[n..vars].fill(f64::INFINITY);
        // Moves: the free joints' null space for θ̇, every slack.
        self.null.as_mut().submatrix_mut(0, 0, vars, r0 + v).fill(0.0);
        for c in 0..r0 {
            for j in 0..n {
                self.null[(j, c)] = free_null[(j, c)];
            }
        }
        for s in 0..v {
            self.null[(n + s, r0 + s)] = 1.0;
        }
        self.a.as_mut().submatrix_mut(0, 0, v, vars).fill(0.0);
        self.z[..n].copy_from_slice(x);
        for i in 0..d {
            for j in 0..vars {
                self.rows[(i, j)] = if j < n { hard.normal[(i, j)] } else { 0.0 };
            }
            self.bounds[i] = hard.bound[i];
            if let Some(s) = self.slack[i] {
                self.rows[(i, s)] = -1.0;
                self.a[(s - n, s)] = 1.0;
                self.b[s - n] = 0.0;
                self.z[s] = -ineq.slack(Constraint::Row(i), x);
            }
        }
        let ineq = Inequalities {
            lower: &self.lower[..vars],
            upper: &self.upper[..vars],
            rows: self.rows.as_ref().submatrix(0, 0, d, vars),
            bounds: &self.bounds[..d],
        };
        let objective = Objective {
            null: self.null.as_ref().submatrix(0, 0, vars, r0 + v),
            a: Some(self.a.as_ref().submatrix(0, 0, v, vars)),
            b: &self.b[..v],
            projected: None,
            blocks: None,
        };
        engine.solve(&ineq, &objective, &mut self.z[..vars], budget, rcond)?;
        engine.retain_working(|c| !matches!(c, Constraint::Upper(j) | Constraint::Lower(j) if j >= n));
        x.copy_from_slice(&self.z[..n]);
        Ok((0..d).filter_map(|i| self.slack[i].map(|s| self.z[s])).fold(0.0, f64::max))
    }
}

/// Drops from W the bounds a release moved away from `x`.
fn release_working(engine: &mut ActiveSet, hard: &Hard, x: &[f64]) {
    engine.retain_working(|c| match c {
        Constraint::Upper(j) => x[j] >= hard.upper[j],
        Constraint::Lower(j) => x[j] <= hard.lower[j],
        Constraint::Row(_) => true,
    });
}

/// |A_f θ̇ − b_f| of row r, relative to the row's size.
fn row_residual(hard: &Hard, x: &[f64], r: usize) -> f64 {
    let (a, b) = (&hard.free.a, hard.free.b[r]);
    let (mut ax, mut size) = (0.0, b.abs());
    for (j, xj) in x.iter().enumerate() {
        ax += a[(r, j)] * xj;
        size += (a[(r, j)] * xj).abs();
    }
    (ax - b).abs() / (1.0 + size)
}

fn row_broken(hard: &Hard, x: &[f64], r: usize) -> bool {
    row_residual(hard, x, r) > CONFLICT
}

/// The largest relative residual of the free joints' rows.
fn free_residual(hard: &Hard, x: &[f64]) -> f64 {
    (0..hard.free.rows()).map(|r| row_residual(hard, x, r)).fold(0.0, f64::max)
}
