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

#[cfg(test)]
mod tests {
    //! Tiny steps whose feasible points, least violations and released
    //! boxes follow by hand from the constraints: each joint's tight box
    //! (with its acceleration bounds) and wide one, dampers n·θ̇ ≤ d and
    //! free joints' rows a·θ̇ = b.

    use faer::Mat;

    use super::super::tolerance::active_set_budget;
    use super::*;

    struct Step<'a> {
        tight: &'a [(f64, f64)],
        wide: &'a [(f64, f64)],
        dampers: &'a [(&'a [f64], f64)],
        free: &'a [(&'a [f64], f64)],
        /// Orthonormal columns spanning the null space of the free rows.
        null: Mat<f64>,
    }

    /// The pair of damper i.
    fn pair(i: usize) -> usize {
        10 + i
    }

    struct Reached {
        x: Vec<f64>,
        hard: Hard,
        conflicts: Conflicts,
        working: Vec<Constraint>,
    }

    /// A phase's engine and workspace, kept from one step to the next as the
    /// hierarchy keeps them.
    struct Phase {
        feasibility: Feasibility,
        engine: ActiveSet,
    }

    impl Phase {
        fn new(n: usize, dampers: usize, free: usize) -> Self {
            Self {
                feasibility: Feasibility::new(n, dampers),
                engine: ActiveSet::new(n + dampers, dampers, (free + dampers).max(n)),
            }
        }

        /// The phase from `x`, with W the constraints given (ones `x` sits on).
        fn reach(&mut self, step: &Step<'_>, x: &[f64], working: &[Constraint]) -> Reached {
            let (n, d) = (step.tight.len(), step.dampers.len());
            let mut hard = Hard::new(n, d);
            for j in 0..n {
                (hard.tight_lower[j], hard.tight_upper[j]) = step.tight[j];
                (hard.wide_lower[j], hard.wide_upper[j]) = step.wide[j];
            }
            hard.tighten();
            hard.dampers = d;
            for (i, (normal, bound)) in step.dampers.iter().enumerate() {
                for j in 0..n {
                    hard.normal[(i, j)] = normal[j];
                }
                hard.bound[i] = *bound;
                hard.pair[i] = pair(i);
            }
            for r in 0..step.free.len() {
                hard.free.free(crate::model::JointId::new(r), 0.0);
            }
            for (r, (row, b)) in step.free.iter().enumerate() {
                for j in 0..n {
                    hard.free.a[(r, j)] = row[j];
                }
                hard.free.b[r] = *b;
            }
            self.engine.set_working(working.iter().copied());
            let mut x = x.to_vec();
            let mut conflicts = Conflicts::default();
            let budget = active_set_budget(n, d);
            self.feasibility
                .reach(&mut self.engine, &mut hard, step.null.as_ref(), &mut x, budget, 1e-9, &mut conflicts)
                .expect("the phase ends within its budget");
            Reached { x, hard, conflicts, working: self.engine.working.clone() }
        }
    }

    fn reach(step: &Step<'_>, x: &[f64], working: &[Constraint]) -> Reached {
        Phase::new(step.tight.len(), step.dampers.len(), step.free.len()).reach(step, x, working)
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12
    }

    /// n·x of damper i.
    fn rate(step: &Step<'_>, i: usize, x: &[f64]) -> f64 {
        step.dampers[i].0.iter().zip(x).map(|(a, b)| a * b).sum()
    }

    /// What every end of the phase keeps: W holds constraints of the step
    /// (no slack's bound), θ̇ is in the box kept, and each free row holds.
    fn kept(step: &Step<'_>, r: &Reached) {
        let n = step.tight.len();
        let ours = |c: &Constraint| match *c {
            Constraint::Upper(j) | Constraint::Lower(j) => j < n,
            Constraint::Row(i) => i < step.dampers.len(),
        };
        assert!(r.working.iter().all(ours), "W {:?} has a constraint not of the step", r.working);
        for j in 0..n {
            assert!(r.hard.lower[j] <= r.x[j] && r.x[j] <= r.hard.upper[j], "θ̇_{j} = {} out of the box", r.x[j]);
        }
        for (a, b) in step.free {
            let ax: f64 = a.iter().zip(&r.x).map(|(a, b)| a * b).sum();
            assert!(close(ax, *b), "a free row at {ax}, not {b}");
        }
    }

    /// x0 + x1 ≤ 0.5 crossed by 0.1 at (0.5, 0.1), within the tight box.
    fn within_the_box() -> Step<'static> {
        Step {
            tight: &[(-1.0, 1.0), (-1.0, 1.0)],
            wide: &[(-2.0, 2.0), (-2.0, 2.0)],
            dampers: &[(&[1.0, 1.0], 0.5)],
            free: &[],
            null: Mat::identity(2, 2),
        }
    }

    fn check_within_the_box(r: &Reached) {
        let step = within_the_box();
        kept(&step, r);
        assert!(rate(&step, 0, &r.x) <= 0.5 + 1e-12, "{:?}", r.x);
        assert_eq!((r.hard.lower.as_slice(), r.hard.upper.as_slice()), (&[-1.0, -1.0][..], &[1.0, 1.0][..]));
        assert!(close(r.hard.bound[0], 0.5), "the damper moved to {}", r.hard.bound[0]);
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// The start crosses a damper that the tight box can meet: it is met,
    /// the box stays as it was and nothing is reported.
    #[test]
    fn a_damper_the_tight_box_can_meet_is_met_and_nothing_gives_way() {
        check_within_the_box(&reach(&within_the_box(), &[0.5, 0.1], &[]));
    }

    /// x0 − x1 = 0, a free joint's row, and x0 ≤ −0.5 from (0.5, 0.5): x1's
    /// tight box stops it at 0, and releasing x0, the joint the damper
    /// moves, is not enough; every joint released, both reach −0.5.
    fn coupled() -> Step<'static> {
        let s = 0.5f64.sqrt();
        Step {
            tight: &[(-1.0, 1.0), (0.0, 1.0)],
            wide: &[(-2.0, 2.0), (-2.0, 2.0)],
            dampers: &[(&[1.0, 0.0], -0.5)],
            free: &[(&[1.0, -1.0], 0.0)],
            null: Mat::from_fn(2, 1, |_, _| s),
        }
    }

    fn check_coupled(r: &Reached) {
        let step = coupled();
        kept(&step, r);
        assert!(close(r.x[0], -0.5) && close(r.x[1], -0.5), "{:?}", r.x);
        // Each box opened only as far as the point needs.
        assert_eq!((r.hard.lower[0], r.hard.upper[0]), (-1.0, 1.0));
        assert_eq!((r.hard.lower[1], r.hard.upper[1]), (r.x[1], 1.0));
        assert!(close(r.hard.bound[0], -0.5), "the damper moved to {}", r.hard.bound[0]);
        assert_eq!(r.conflicts, Conflicts::default());
    }

    #[test]
    fn a_damper_coupled_by_a_free_row_to_a_joint_it_does_not_move_releases_every_joint() {
        check_coupled(&reach(&coupled(), &[0.5, 0.5], &[]));
    }

    /// The workspace is the hierarchy's for every step: a step after one
    /// of another shape (the free joints' null space of two columns, then
    /// of one, then two) is solved as if it came first.
    #[test]
    fn a_step_is_solved_alike_whatever_step_came_before() {
        let mut phase = Phase::new(2, 1, 1);
        check_within_the_box(&phase.reach(&within_the_box(), &[0.5, 0.1], &[]));
        check_coupled(&phase.reach(&coupled(), &[0.5, 0.5], &[]));
        check_within_the_box(&phase.reach(&within_the_box(), &[0.5, 0.1], &[]));
    }

    /// x0 ≤ 0.25 with x0's tight box [0.5, 1] and x1 ≥ 1.25 with x1's
    /// [−1, 1], from (0.75, 0.5, 0): both joints are released, each box
    /// opened to its damper, and x2, which neither damper moves, stays.
    #[test]
    fn a_conflict_releases_the_joints_that_move_the_dampers_only_as_far_as_needed() {
        let step = Step {
            tight: &[(0.5, 1.0), (-1.0, 1.0), (-1.0, 1.0)],
            wide: &[(-2.0, 2.0), (-2.0, 2.0), (-2.0, 2.0)],
            dampers: &[(&[1.0, 0.0, 0.0], 0.25), (&[0.0, -1.0, 0.0], -1.25)],
            free: &[],
            null: Mat::identity(3, 3),
        };
        let r = reach(&step, &[0.75, 0.5, 0.0], &[]);
        kept(&step, &r);
        assert!(close(r.x[0], 0.25) && close(r.x[1], 1.25) && r.x[2] == 0.0, "{:?}", r.x);
        assert!(close(r.hard.lower[0], 0.25) && r.hard.upper[0] == 1.0, "{:?}", (&r.hard.lower, &r.hard.upper));
        assert!(r.hard.lower[1] == -1.0 && close(r.hard.upper[1], 1.25), "{:?}", (&r.hard.lower, &r.hard.upper));
        assert_eq!((r.hard.lower[2], r.hard.upper[2]), (-1.0, 1.0));
        assert!(close(r.hard.bound[0], 0.25) && close(r.hard.bound[1], -1.25), "{:?}", r.hard.bound);
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// x0 ≤ −0.5 crossed, x0's tight box [0, 1], and x0 + x1 ≤ 1 met with
    /// equality at the start (0.5, 0.5): releasing x0 alone meets both,
    /// so x1, which the crossed damper does not move, keeps its tight box
    /// [−1, 1.2] (moving along the met damper would take it past 1.2).
    #[test]
    fn a_joint_only_a_met_damper_moves_keeps_its_acceleration_bounds() {
        let step = Step {
            tight: &[(0.0, 1.0), (-1.0, 1.2)],
            wide: &[(-2.0, 2.0), (-2.0, 2.0)],
            dampers: &[(&[1.0, 0.0], -0.5), (&[1.0, 1.0], 1.0)],
            free: &[],
            null: Mat::identity(2, 2),
        };
        let r = reach(&step, &[0.5, 0.5], &[Constraint::Row(1)]);
        kept(&step, &r);
        assert!(rate(&step, 0, &r.x) <= -0.5 + 1e-12 && rate(&step, 1, &r.x) <= 1.0 + 1e-12, "{:?}", r.x);
        assert_eq!((r.hard.lower[0], r.hard.upper[0]), (r.x[0], 1.0));
        assert_eq!((r.hard.lower[1], r.hard.upper[1]), (-1.0, 1.2));
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// x0 ≤ −5 and x1 ≥ 5 where the velocity limits are ±2: each kept at
    /// its least violation, 3, by which its bound moves out and which is
    /// reported; each joint's box opens to its limit.
    #[test]
    fn dampers_beyond_the_velocity_limits_move_out_by_their_least_violations() {
        let step = Step {
            tight: &[(-1.0, 1.0), (-1.0, 1.0)],
            wide: &[(-2.0, 2.0), (-2.0, 2.0)],
            dampers: &[(&[1.0, 0.0], -5.0), (&[0.0, -1.0], -5.0)],
            free: &[],
            null: Mat::identity(2, 2),
        };
        let r = reach(&step, &[0.0, 0.0], &[]);
        kept(&step, &r);
        assert!(close(r.x[0], -2.0) && close(r.x[1], 2.0), "{:?}", r.x);
        assert_eq!((&r.hard.lower[..], &r.hard.upper[..]), (&[r.x[0], -1.0][..], &[1.0, r.x[1]][..]));
        assert!(close(r.hard.bound[0], -2.0) && close(r.hard.bound[1], -2.0), "{:?}", r.hard.bound);
        let [(p0, need0), (p1, need1)] = r.conflicts.dampers[..] else { panic!("{:?}", r.conflicts) };
        assert!((p0, p1) == (pair(0), pair(1)) && close(need0, 3.0) && close(need1, 3.0), "{:?}", r.conflicts);
        assert_eq!((r.conflicts.free_residual, r.conflicts.released.len()), (0.0, 0));
    }

    /// x0 ≤ −0.5 against x0 ≥ −0.2, met with equality at the start: the
    /// met one is kept, the crossed one gives way by 0.3, not the two by
    /// 0.15 each; no joint's box is in the way of either.
    #[test]
    fn of_two_dampers_in_conflict_the_one_met_is_kept() {
        let step = Step {
            tight: &[(-1.0, 1.0)],
            wide: &[(-2.0, 2.0)],
            dampers: &[(&[1.0], -0.5), (&[-1.0], 0.2)],
            free: &[],
            null: Mat::identity(1, 1),
        };
        let r = reach(&step, &[-0.2], &[]);
        kept(&step, &r);
        assert!(close(r.x[0], -0.2), "{:?}", r.x);
        assert_eq!((r.hard.lower[0], r.hard.upper[0]), (-1.0, 1.0));
        assert!(close(r.hard.bound[0], -0.2) && r.hard.bound[1] == 0.2, "{:?}", r.hard.bound);
        let [(p, need)] = r.conflicts.dampers[..] else { panic!("{:?}", r.conflicts) };
        assert!(p == pair(0) && close(need, 0.3), "{:?}", r.conflicts);
    }

    /// x0 ≤ 0.25 crossed by 0.1 from (0.35, 9 + 9.5e-10, 1e-10) beside
    /// x1 ≤ 9 and x2 ≤ 0 crossed only within rounding (FEASIBLE · (1 + |d|):
    /// 1e-9 and 1e-10, the latter exactly): those two are not worked on, so
    /// x1 and x2, which only they move, stay where they are. (A step of 0.1
    /// along the first is short enough for the active-set method to see
    /// the others' crossings in its ratio test.)
    #[test]
    fn dampers_crossed_only_by_rounding_are_left_as_they_are() {
        let step = Step {
            tight: &[(-1.0, 1.0), (-10.0, 10.0), (-1.0, 1.0)],
            wide: &[(-2.0, 2.0), (-20.0, 20.0), (-2.0, 2.0)],
            dampers: &[(&[1.0, 0.0, 0.0], 0.25), (&[0.0, 1.0, 0.0], 9.0), (&[0.0, 0.0, 1.0], 0.0)],
            free: &[],
            null: Mat::identity(3, 3),
        };
        let x = [0.35, 9.0 + 9.5e-10, 1e-10];
        let r = reach(&step, &x, &[]);
        kept(&step, &r);
        assert!(rate(&step, 0, &r.x) <= 0.25 + 1e-12, "{:?}", r.x);
        assert!((r.x[1] - x[1]).abs() <= 1e-13 && (r.x[2] - x[2]).abs() <= 1e-16, "{:?}", r.x);
        assert_eq!(&r.hard.bound[1..3], &[9.0, 0.0]);
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// Free rows x0 = −0.5 (crossed) and x0 + x1 + x2 = 1 (held) from
    /// (0.5, 0.25, 0.25), x0's tight box [0, 1]: releasing x0, the only
    /// joint of the crossed row, meets both with x1 and x2 in their tight
    /// boxes ([−1, 0.6], [−1, 1]), which stay; the start's damper, held
    /// with equality, is no constraint of the rows' least squares.
    #[test]
    fn a_free_row_the_tight_box_cannot_meet_releases_the_joints_it_moves() {
        let s = 0.5f64.sqrt();
        let step = Step {
            tight: &[(0.0, 1.0), (-1.0, 0.6), (-1.0, 1.0)],
            wide: &[(-2.0, 2.0), (-2.0, 2.0), (-2.0, 2.0)],
            dampers: &[(&[1.0, 1.0, 1.0], 1.0)],
            free: &[(&[1.0, 0.0, 0.0], -0.5), (&[1.0, 1.0, 1.0], 1.0)],
            null: Mat::from_fn(3, 1, |j, _| [0.0, s, -s][j]),
        };
        let r = reach(&step, &[0.5, 0.25, 0.25], &[Constraint::Row(0)]);
        kept(&step, &r);
        assert_eq!((r.hard.lower[0], r.hard.upper[0]), (r.x[0], 1.0));
        assert_eq!((&r.hard.lower[1..], &r.hard.upper[1..]), (&[-1.0, -1.0][..], &[0.6, 1.0][..]));
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// Free rows x0 = −0.5 (crossed) and x0 + x1 = 1 (held) from
    /// (0.5, 0.5), tight boxes [0, 1] and [0, 1.2]: released alone, x0
    /// meets neither row, x1 held at 1.2 by its box; every joint released,
    /// both rows hold at (−0.5, 1.5), x1's box opened to 1.5.
    #[test]
    fn free_rows_that_need_a_joint_of_a_held_row_release_every_joint() {
        let step = Step {
            tight: &[(0.0, 1.0), (0.0, 1.2)],
            wide: &[(-2.0, 2.0), (-2.0, 2.0)],
            dampers: &[],
            free: &[(&[1.0, 0.0], -0.5), (&[1.0, 1.0], 1.0)],
            null: Mat::zeros(2, 0),
        };
        let r = reach(&step, &[0.5, 0.5], &[]);
        kept(&step, &r);
        assert!(close(r.x[0], -0.5) && close(r.x[1], 1.5), "{:?}", r.x);
        assert_eq!((r.hard.lower[0], r.hard.upper[0]), (r.x[0], 1.0));
        assert_eq!((r.hard.lower[1], r.hard.upper[1]), (0.0, r.x[1]));
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// The free row x0 = 5 where x0's velocity limits are ±2: held at
    /// x0 = 2, its least residual, |2 − 5| / (1 + 5 + 2) = 3/8 relative to
    /// its terms, reported.
    #[test]
    fn a_free_row_beyond_the_velocity_limits_is_held_at_its_least_residual() {
        let step = Step {
            tight: &[(-1.0, 1.0)],
            wide: &[(-2.0, 2.0)],
            dampers: &[],
            free: &[(&[1.0], 5.0)],
            null: Mat::zeros(1, 0),
        };
        let r = reach(&step, &[0.0], &[]);
        assert!(close(r.x[0], 2.0), "{:?}", r.x);
        assert_eq!((r.hard.lower[0], r.hard.upper[0]), (-1.0, r.x[0]));
        assert!(close(r.conflicts.free_residual, 0.375), "{:?}", r.conflicts);
        assert!(r.conflicts.dampers.is_empty() && r.conflicts.released.is_empty());
    }

    /// The largest b whose row x0 = b is off by exactly CONFLICT at x0 = 0:
    /// b / (1 + b) rounds to 1e-9 there (and above it at the next b).
    const AT_CONFLICT: f64 = 1.000_000_001_000_000_2e-9;

    /// A free row off by exactly CONFLICT holds: the phase leaves θ̇ as
    /// it is.
    #[test]
    fn a_free_row_off_by_exactly_the_tolerance_holds() {
        let step = Step {
            tight: &[(-1.0, 1.0)],
            wide: &[(-2.0, 2.0)],
            dampers: &[],
            free: &[(&[1.0], AT_CONFLICT)],
            null: Mat::zeros(1, 0),
        };
        const {
            assert!(AT_CONFLICT / (1.0 + AT_CONFLICT) == CONFLICT);
            assert!((AT_CONFLICT + f64::EPSILON * AT_CONFLICT) / (1.0 + AT_CONFLICT) > CONFLICT);
        }
        let r = reach(&step, &[0.0], &[]);
        assert_eq!((r.x[0], r.hard.lower[0], r.hard.upper[0]), (0.0, -1.0, 1.0));
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// Free rows x0 = AT_CONFLICT, x0's tight box [−1, 0], and x1 = 5,
    /// x1's [−1, 1], from (−0.5, 0): x0 stops at 0, its row off by exactly
    /// CONFLICT, which holds; only x1 is released, and nothing is reported.
    #[test]
    fn a_free_row_left_off_by_exactly_the_tolerance_releases_nothing() {
        let step = Step {
            tight: &[(-1.0, 0.0), (-1.0, 1.0)],
            wide: &[(-2.0, 2.0), (-10.0, 10.0)],
            dampers: &[],
            free: &[(&[1.0, 0.0], AT_CONFLICT), (&[0.0, 1.0], 5.0)],
            null: Mat::zeros(2, 0),
        };
        let r = reach(&step, &[-0.5, 0.0], &[]);
        assert!(r.x[0] == 0.0 && close(r.x[1], 5.0), "{:?}", r.x);
        assert_eq!((r.hard.lower[0], r.hard.upper[0]), (-1.0, 0.0));
        assert_eq!((r.hard.lower[1], r.hard.upper[1]), (-1.0, r.x[1]));
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// x0 ≤ −1e-9 and x1 ≤ −2e-9 at (0, 0), on the bottom of both tight
    /// boxes (in W): the first needs exactly CONFLICT, no conflict, so x0
    /// is not released and its bound moves out to 0; the second needs
    /// more, so x1 is, to −2e-9, where it holds. Nothing is reported. (Steps this short
    /// meet every constraint in their way: the slacks stay exact.)
    #[test]
    fn a_damper_short_by_exactly_the_tolerance_releases_nothing() {
        let step = Step {
            tight: &[(0.0, 1.0), (0.0, 1.0)],
            wide: &[(-2.0, 2.0), (-2.0, 2.0)],
            dampers: &[(&[1.0, 0.0], -CONFLICT), (&[0.0, 1.0], -2.0 * CONFLICT)],
            free: &[],
            null: Mat::identity(2, 2),
        };
        let r = reach(&step, &[0.0, 0.0], &[Constraint::Lower(0), Constraint::Lower(1)]);
        kept(&step, &r);
        assert!(r.x[0] == 0.0 && (r.x[1] + 2e-9).abs() <= 1e-24, "{:?}", r.x);
        assert_eq!((r.hard.lower[0], r.hard.upper[0]), (0.0, 1.0));
        assert_eq!((r.hard.lower[1], r.hard.upper[1]), (r.x[1], 1.0));
        assert_eq!(r.hard.bound[..2], [0.0, -2.0 * CONFLICT]);
        assert_eq!(r.conflicts, Conflicts::default());
    }

    /// x0 ≤ −1e-9 at x0 = 0, where a free joint's row x0 = 0 holds it:
    /// nothing can move, and the damper needs exactly CONFLICT, which is no
    /// conflict. Its bound moves out to 0; nothing is reported.
    #[test]
    fn a_damper_short_by_exactly_the_tolerance_is_no_conflict() {
        let step = Step {
            tight: &[(-1.0, 1.0)],
            wide: &[(-2.0, 2.0)],
            dampers: &[(&[1.0], -CONFLICT)],
            free: &[(&[1.0], 0.0)],
            null: Mat::zeros(1, 0),
        };
        let r = reach(&step, &[0.0], &[]);
        kept(&step, &r);
        assert_eq!((r.x[0], r.hard.lower[0], r.hard.upper[0]), (0.0, -1.0, 1.0));
        assert_eq!(r.hard.bound[0], 0.0);
        assert_eq!(r.conflicts, Conflicts::default());
    }
}
