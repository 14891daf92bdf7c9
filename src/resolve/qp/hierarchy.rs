//! One step's strict hierarchy, solved exactly: the lexicographic optimum
//! of the levels in their order, then the least |θ̇|, under the hard
//! constraints.
//!
//! 1. The equality cascade alone (`cascade`): when its θ̇ keeps every bound
//!    and damper it is the answer, in closed form.
//! 2. A feasible start: the cascade in the face of the last step's answer
//!    (the bounds and dampers it sat on, held as equalities) when that keeps
//!    every constraint, else the cascade's θ̇ clamped onto the box. The face
//!    is a start only while it is steady: where the answers of the last two
//!    steps sat on faces that differ in more than a few constraints (targets
//!    out of reach, the least squares jumping between faces from step to
//!    step), the next step starts from the clamped cascade, which there
//!    takes fewer iterations than a face that will not hold.
//! 3. Feasibility first (only when the start breaks a damper or a free
//!    joint's row): the least squared violation of those, by the same
//!    active-set method with one slack per broken damper. What cannot be
//!    met within the box is a true conflict: the acceleration bounds of the
//!    joints that move the conflicting rows give way (then every joint's),
//!    and what still cannot be met is kept at its least violation and
//!    reported.
//! 4. Each level by the active-set method (`active_set`) in the null space
//!    of the free joints' rows and the levels above (the cascade's bases),
//!    the working set carried from level to level; then the least norm.
//!
//! A level the method cannot finish within its budget is reported, and the
//! levels from it on are left to clarabel (`fallback`).

use faer::Mat;

use super::active_set::{ActiveSet, Constraint, Objective, Stop};
use super::cascade::EqualityCascade;
use super::feasibility::Feasibility;
use super::hard::Hard;
use super::report::{Conflicts, LevelOutcome, LevelReport};
use super::tolerance::{active_set_budget, ACTIVE};
use super::Level;

/// Whether a step's face `now` nearly repeats the last step's, `before`: a
/// few constraints a step come and go as the motion goes on, but in a
/// chattering loop most of a face changes every step.
fn steady(now: &[Held], before: &[Held]) -> bool {
    let changed =
        now.iter().filter(|h| !before.contains(h)).count() + before.iter().filter(|h| !now.contains(h)).count();
    2 * changed <= 4 + now.len() + before.len()
}

/// A constraint the answer sat on, kept from one step to the next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Held {
    /// A box bound of column j (the QP's, as [`Constraint`] numbers them).
    Upper(usize),
    Lower(usize),
    /// The damper of a clearance pair.
    Damper(usize),
}

/// How a step's hierarchy came out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Solved {
    /// Rank of level 1's rows (in the cascade, in the free joints' null space).
    pub rank1: usize,
    /// The first level the active-set method did not finish; θ̇ is the
    /// optimum of the levels above it.
    pub unsolved: Option<usize>,
}

pub(crate) struct Hierarchy {
    /// The cascade alone, whose bases Z_k (the null space left before level
    /// k, and after the last) the active-set method moves in.
    cascade: EqualityCascade,
    /// Where Z_k is in `cascade`, for k = 0 (after the free joints' rows)
    /// to the number of levels.
    marks: Vec<usize>,
    /// The cascade in the last step's face.
    in_face: EqualityCascade,
    /// Each level's A Z_k from the cascade (its first `rank[k]` columns),
    /// when the cascade factored A itself (not rows it keeps fewer of) and
    /// Z_k is not the identity (where A Z_k is A).
    projected: Vec<Mat<f64>>,
    has_projected: Vec<bool>,
    engine: ActiveSet,
    /// The face of the last step's answer.
    pub face: Vec<Held>,
    /// The face of the answer before it, to see whether faces hold.
    last_face: Vec<Held>,
    face_a: Mat<f64>,
    face_b: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    zeros: Vec<f64>,
    feasibility: Feasibility,
}

impl Hierarchy {
    /// For `n` joints, up to `dampers` dampers, `free` free-joint rows and
    /// levels of the given row counts.
    pub fn new(n: usize, dampers: usize, free: usize, level_rows: &[usize], rcond: f64) -> Self {
        let max_rows = level_rows.iter().copied().max().unwrap_or(0);
        Self {
            cascade: EqualityCascade::new(n, max_rows.max(free), max_rows, level_rows.len() + 1, rcond),
            marks: vec![0; level_rows.len() + 1],
            in_face: EqualityCascade::new(n, max_rows.max(n + dampers).max(free), 0, level_rows.len() + 2, rcond),
            projected: level_rows.iter().map(|&m| Mat::zeros(m, n)).collect(),
            has_projected: vec![false; level_rows.len()],
            engine: ActiveSet::new(n + dampers, dampers, max_rows.max(free + dampers).max(n)),
            face: Vec::with_capacity(n + dampers),
            last_face: Vec::with_capacity(n + dampers),
            face_a: Mat::zeros(n + dampers, n),
            face_b: vec![0.0; n + dampers],
            x: vec![0.0; n],
            y: vec![0.0; n],
            zeros: vec![0.0; n + dampers],
            feasibility: Feasibility::new(n, dampers),
        }
    }

    /// Solves the hierarchy of `levels` under `hard` into `out`; `reports`
    /// get each level's outcome and iterations, `conflicts` what gave way
    /// (and `hard` the box and damper bounds that then hold). An error when
    /// a factorisation of the cascade failed or feasibility could not be
    /// reached: then `out` is untouched.
    pub fn solve(
        &mut self,
        hard: &mut Hard,
        levels: &[Level],
        rcond: f64,
        reports: &mut [LevelReport],
        conflicts: &mut Conflicts,
        out: &mut [f64],
    ) -> Result<Solved, Stop> {
        let n = hard.n();
        let nearest = self.nearest_in_level_1(hard, levels).filter(|_| hard.holds(&self.x));
        let (rank1, holds) = match nearest {
            Some(rank1) => (rank1, true),
            None => {
                let rank1 = self.dense(hard, levels)?;
                (rank1, hard.holds(&self.x))
            }
        };
        if holds {
            // (The last level's null space was never needed.)
            hard.clamp(&mut self.x);
            out.copy_from_slice(&self.x);
            self.face.clear();
            for r in reports.iter_mut() {
                r.outcome = LevelOutcome::Dense;
            }
            return Ok(Solved { rank1, unsolved: None });
        }
        if let Some(last) = levels.last() {
            self.cascade.finish(last.scaled_a.as_ref());
        }
        self.marks[levels.len()] = self.cascade.mark();
        self.start(hard, levels);
        let budget = active_set_budget(n, hard.dampers);
        let free_null = self.cascade.basis(self.marks[0]);
        self.feasibility.reach(&mut self.engine, hard, free_null, &mut self.x, budget, rcond, conflicts)?;
        let mut unsolved = None;
        for (k, level) in levels.iter().enumerate() {
            let null = self.cascade.basis(self.marks[k]);
            let r = null.ncols();
            let objective = Objective {
                null,
                a: Some(level.scaled_a.as_ref()),
                b: &level.scaled_b,
                projected: match (self.has_projected[k], self.marks[k]) {
                    (false, _) => None,
                    // Z = I: A Z is A.
                    (true, 0) => Some(level.scaled_a.as_ref()),
                    (true, _) => Some(self.projected[k].as_ref().submatrix(0, 0, level.rows, r)),
                },
                blocks: (self.marks[k] == 0).then_some(&level.offsets[..]),
            };
            match self.engine.solve(&hard.inequalities(), &objective, &mut self.x, budget, rcond) {
                Ok(iterations) => {
                    reports[k].outcome = LevelOutcome::ActiveSet;
                    reports[k].iterations = iterations as u32;
                }
                Err(_) => {
                    unsolved = Some(k);
                    break;
                }
            }
        }
        if unsolved.is_none() {
            // The least norm, from a copy: failing it leaves an optimum of
            // every level.
            self.y.copy_from_slice(&self.x);
            let objective = Objective {
                null: self.cascade.basis(self.marks[levels.len()]),
                a: None,
                b: &self.zeros[..n],
                projected: None,
                blocks: None,
            };
            if self.engine.solve(&hard.inequalities(), &objective, &mut self.y, budget, rcond).is_ok() {
                self.x.copy_from_slice(&self.y);
            }
        }
        hard.clamp(&mut self.x);
        out.copy_from_slice(&self.x);
        self.keep_face(hard);
        Ok(Solved { rank1, unsolved })
    }

    /// Level 2 a goal for every joint (rows c·I: least velocity, a posture,
    /// centring), kept whole, below a level 1 of full row rank, with no
    /// free joint: the hierarchy's answer is the point of level 1's
    /// solutions nearest that goal t, x = t + A⁺(b − A t) (the cascade's
    /// x₁ + Z Zᵀ(t − x₁)), and level 2 leaves nothing free below it. One
    /// solve of the normal equations from t, with no null-space basis; the
    /// rank of level 1, or `None` where this does not apply or the normal
    /// equations decline.
    fn nearest_in_level_1(&mut self, hard: &Hard, levels: &[Level]) -> Option<usize> {
        let [first, second, ..] = levels else { return None };
        // (A level that keeps fewer rows than it minimises, a directional
        // objective, leaves freedom below it.)
        if hard.free.rows() > 0 || first.kept.is_some() || second.kept.is_some() {
            return None;
        }
        let c = identity_scale(second.scaled_a.as_ref())?;
        for (xj, bj) in self.x.iter_mut().zip(&second.scaled_b) {
            *xj = bj / c;
        }
        let a = first.scaled_a.as_ref();
        self.cascade.nearest(a, &first.scaled_b, &first.offsets, &mut self.x).then_some(first.rows)
    }

    /// The equality cascade into `x`, keeping each level's null space; the
    /// rank of level 1.
    fn dense(&mut self, hard: &Hard, levels: &[Level]) -> Result<usize, Stop> {
        let free = &hard.free;
        self.cascade.reset(&mut self.x);
        if free.rows() > 0 {
            self.cascade.push(free.a.as_ref(), &free.b, &mut self.x).ok_or(Stop::Numerical)?;
        }
        let mut rank1 = 0;
        for (k, level) in levels.iter().enumerate() {
            self.marks[k] = self.cascade.mark();
            // The last level's null space only when bounds bind (`finish`).
            let info = match (&level.kept, k + 1 == levels.len()) {
                (None, true) => {
                    self.cascade.push_last(level.scaled_a.as_ref(), &level.scaled_b, &level.offsets, &mut self.x)
                }
                _ => push(&mut self.cascade, level, &mut self.x),
            }
            .ok_or(Stop::Numerical)?;
            let (m, r) = (level.rows, self.cascade.basis(self.marks[k]).ncols());
            self.has_projected[k] = level.kept.is_none();
            if self.has_projected[k] && self.marks[k] != 0 && m > 0 && r > 0 {
                self.projected[k].as_mut().submatrix_mut(0, 0, m, r).copy_from(self.cascade.projected(m, r));
            }
            if k == 0 {
                rank1 = info.rank;
            }
        }
        self.marks[levels.len()] = self.cascade.mark();
        Ok(rank1)
    }

    /// A start in the box, and its working set: the cascade in the last
    /// step's face when it solves (else the cascade alone), clamped onto the
    /// box; the working set is the face's constraints the start still sits
    /// on and the bounds it was clamped to.
    fn start(&mut self, hard: &Hard, levels: &[Level]) {
        let n = hard.n();
        let holds = steady(&self.face, &self.last_face);
        self.face.retain(|c| !matches!(*c, Held::Damper(p) if hard.damper_of(p).is_none()));
        let from_face = holds && !self.face.is_empty() && self.in_face(hard, levels);
        if from_face {
            self.x.copy_from_slice(&self.y);
        }
        let ineq = hard.inequalities();
        let zeros = &self.zeros[..n];
        let on = |c: Constraint, x: &[f64]| ineq.slack(c, x).abs() <= ACTIVE * (1.0 + ineq.slack(c, zeros).abs());
        let (x, face) = (&self.x, &self.face);
        let held = face.iter().filter(|_| from_face).map(|&h| constraint(hard, h)).filter(|&c| on(c, x));
        let clamped = (0..n).filter_map(|j| {
            if x[j] > hard.upper[j] {
                Some(Constraint::Upper(j))
            } else if x[j] < hard.lower[j] {
                Some(Constraint::Lower(j))
            } else {
                None
            }
        });
        self.engine.set_working(held.chain(clamped));
        hard.clamp(&mut self.x);
        // Clamping moved the dampers' rows: keep those still met exactly.
        let x = &self.x;
        self.engine.retain_working(|c| !matches!(c, Constraint::Row(_)) || on(c, x));
    }

    /// The dense cascade with the face's constraints held as equalities,
    /// after the free joints' rows and before every level, into `y`; false
    /// if a factorisation failed.
    fn in_face(&mut self, hard: &Hard, levels: &[Level]) -> bool {
        let n = hard.n();
        let ineq = hard.inequalities();
        self.face_a.fill(0.0);
        for (i, &held) in self.face.iter().enumerate() {
            let c = constraint(hard, held);
            match c {
                Constraint::Upper(j) => self.face_a[(i, j)] = 1.0,
                Constraint::Lower(j) => self.face_a[(i, j)] = -1.0,
                Constraint::Row(r) => {
                    for j in 0..n {
                        self.face_a[(i, j)] = ineq.rows[(r, j)];
                    }
                }
            }
            // n_cᵀ y = d_c, d_c being the slack at zero.
            self.face_b[i] = ineq.slack(c, &self.zeros[..n]);
        }
        let m = self.face.len();
        let (y, cascade) = (&mut self.y, &mut self.in_face);
        cascade.reset(y);
        let free = &hard.free;
        let mut ok = free.rows() == 0 || cascade.push(free.a.as_ref(), &free.b, y).is_some();
        ok = ok && cascade.push(self.face_a.as_ref().subrows(0, m), &self.face_b[..m], y).is_some();
        for l in levels {
            ok = ok && push(cascade, l, y).is_some();
        }
        ok
    }

    /// The constraints the answer sits on, for the next step's start (the
    /// last step's kept to compare).
    fn keep_face(&mut self, hard: &Hard) {
        let ineq = hard.inequalities();
        let n = hard.n();
        std::mem::swap(&mut self.face, &mut self.last_face);
        self.face.clear();
        for j in 0..n {
            let eps = ACTIVE * (1.0 + hard.upper[j].abs().max(hard.lower[j].abs()));
            if self.x[j] >= hard.upper[j] - eps {
                self.face.push(Held::Upper(j));
            } else if self.x[j] <= hard.lower[j] + eps {
                self.face.push(Held::Lower(j));
            }
        }
        for i in 0..hard.dampers {
            if ineq.slack(Constraint::Row(i), &self.x) <= ACTIVE * (1.0 + hard.bound[i].abs()) {
                self.face.push(Held::Damper(hard.pair[i]));
            }
        }
    }
}

/// c if `a` is c·I with c > 0 (square, every diagonal entry c, nothing
/// else); `None` also for a view whose columns are not contiguous (a
/// level's matrix always is).
fn identity_scale(a: faer::MatRef<'_, f64>) -> Option<f64> {
    let n = a.nrows();
    let c = if n > 0 && n == a.ncols() { a[(0, 0)] } else { return None };
    let a = a.try_as_col_major()?;
    // Each column whole, without a branch per entry: the loops vectorise.
    let zeros = |v: &[f64]| v.iter().fold(true, |zero, &v| zero & (v == 0.0));
    let identity = (0..n).all(|j| {
        let column = a.col(j).as_slice();
        column[j] == c && zeros(&column[..j]) && zeros(&column[j + 1..])
    });
    (c > 0.0 && identity).then_some(c)
}

/// The step's constraint of a held one (its damper in use).
fn constraint(hard: &Hard, held: Held) -> Constraint {
    match held {
        Held::Upper(j) => Constraint::Upper(j),
        Held::Lower(j) => Constraint::Lower(j),
        Held::Damper(p) => Constraint::Row(hard.damper_of(p).expect("a held damper is in use")),
    }
}

/// Pushes a level onto a cascade, the levels below keeping its kept rows.
fn push(cascade: &mut EqualityCascade, level: &Level, x: &mut [f64]) -> Option<super::cascade::CascadeLevel> {
    match &level.kept {
        Some(kept) => cascade.push_keeping(level.scaled_a.as_ref(), &level.scaled_b, kept.as_ref(), x),
        None => cascade.push(level.scaled_a.as_ref(), &level.scaled_b, x),
    }
}

#[cfg(test)]
mod tests {
    use super::super::fallback::{Layout, LevelQp};
    use super::super::{Level, QpSettings};
    use super::*;
    use crate::model::JointId;
    use faer::Mat;

    /// A level of one task with these rows, each of weight 1.
    fn level(rows: &[&[f64]], b: &[f64]) -> Level {
        let (m, n) = (rows.len(), rows[0].len());
        let a = Mat::from_fn(m, n, |i, j| rows[i][j]);
        let layout = Layout { tasks: m, joints: n, held: 0, dampers: 0, free: 0 };
        let qp = LevelQp::new(layout, &vec![1.0; m], |_, _| true, &QpSettings::default()).expect("a level's QP");
        Level {
            tasks: Vec::new(),
            required: false,
            offsets: vec![0],
            rows: m,
            row_weight: vec![1.0; m],
            row_scale: vec![1.0; m],
            a: a.clone(),
            b: b.to_vec(),
            scaled_a: a,
            scaled_b: b.to_vec(),
            kept: None,
            achieved: Vec::new(),
            qp,
        }
    }

    /// The box [lower, upper] (tight and wide alike), no damper.
    fn boxed(lower: &[f64], upper: &[f64]) -> Hard {
        let mut hard = Hard::new(lower.len(), 0);
        hard.tight_lower.copy_from_slice(lower);
        hard.tight_upper.copy_from_slice(upper);
        hard.wide_lower.copy_from_slice(lower);
        hard.wide_upper.copy_from_slice(upper);
        hard.tighten();
        hard
    }

    struct Step {
        solved: Result<Solved, Stop>,
        x: Vec<f64>,
        outcomes: Vec<LevelOutcome>,
        iterations: Vec<u32>,
    }

    fn step(hierarchy: &mut Hierarchy, hard: &mut Hard, levels: &[Level]) -> Step {
        let report =
            LevelReport { residual: 0.0, error: 0.0, iterations: 0, outcome: LevelOutcome::Skipped, micros: 0.0 };
        let mut reports = vec![report; levels.len()];
        let mut x = vec![f64::NAN; hard.n()];
        let solved = hierarchy.solve(hard, levels, 1e-9, &mut reports, &mut Conflicts::default(), &mut x);
        Step {
            solved,
            x,
            outcomes: reports.iter().map(|r| r.outcome).collect(),
            iterations: reports.iter().map(|r| r.iterations).collect(),
        }
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(u, v)| (u - v).abs() <= 1e-12)
    }

    /// x₀ + x₁ = 1, then x₀ − x₁ = 0.4: (0.7, 0.3), in the box [−1, 1]²
    /// the cascade's answer, on no bound.
    #[test]
    fn a_hierarchy_the_box_does_not_bind_is_the_cascades() {
        let levels = [level(&[&[1.0, 1.0]], &[1.0]), level(&[&[1.0, -1.0]], &[0.4])];
        let mut hard = boxed(&[-1.0; 2], &[1.0; 2]);
        let mut hierarchy = Hierarchy::new(2, 0, 0, &[1, 1], 1e-9);
        let s = step(&mut hierarchy, &mut hard, &levels);
        assert_eq!(s.solved, Ok(Solved { rank1: 1, unsolved: None }));
        assert!(close(&s.x, &[0.7, 0.3]), "{:?}", s.x);
        assert_eq!(s.outcomes, [LevelOutcome::Dense; 2]);
        assert!(hierarchy.face.is_empty());
    }

    /// x₀ + x₁ = s, then x₀ − x₁ = 3 s (s = ±1): the cascade's (2, −1) s
    /// breaks x₀'s bound at 0.6 s. The active-set method meets level 1 on
    /// its whole line and level 2 along it as far as that bound, at
    /// (0.6, 0.4) s, which is the face kept. The first step starts from the
    /// cascade clamped, (0.6, −1) s, where x₁'s bound holds level 1 back
    /// and leaves (2 iterations, then 1 for level 2); the next from the
    /// face, the optimum (1 each).
    #[test]
    fn a_bound_in_the_way_of_a_level_is_met_and_the_next_step_starts_on_it() {
        // (And all of it 5 times larger, the face's bound beyond 1.)
        for s in [1.0, -1.0, 5.0] {
            let levels = [level(&[&[1.0, 1.0]], &[s]), level(&[&[1.0, -1.0]], &[3.0 * s])];
            let (lower, upper) = if s > 0.0 { ([-s, -s], [0.6 * s, s]) } else { ([-0.6, -1.0], [1.0, 1.0]) };
            let mut hard = boxed(&lower, &upper);
            let mut hierarchy = Hierarchy::new(2, 0, 0, &[1, 1], 1e-9);
            for iterations in [[2, 1], [1, 1]] {
                let r = step(&mut hierarchy, &mut hard, &levels);
                assert_eq!(r.solved, Ok(Solved { rank1: 1, unsolved: None }), "{s}");
                assert!(close(&r.x, &[0.6 * s, 0.4 * s]), "{s}: {:?}", r.x);
                assert_eq!(
                    (r.outcomes, r.iterations),
                    ([LevelOutcome::ActiveSet; 2].to_vec(), iterations.to_vec()),
                    "{s}"
                );
                assert_eq!(hierarchy.face, [if s > 0.0 { Held::Upper(0) } else { Held::Lower(0) }], "{s}");
            }
        }
    }

    /// As above (s = 1) with a damper x₀ ≤ 0.6 for x₀'s bound: the answer
    /// (0.6, 0.4) sits on it, and the next step starts there with the
    /// damper in W (one iteration a level).
    #[test]
    fn a_damper_the_answer_sits_on_is_the_next_steps_start() {
        let levels = [level(&[&[1.0, 1.0]], &[1.0]), level(&[&[1.0, -1.0]], &[3.0])];
        let mut hard = boxed(&[-1.0; 2], &[1.0; 2]);
        hard.normal = Mat::from_fn(1, 2, |_, j| [1.0, 0.0][j]);
        (hard.bound, hard.pair, hard.dampers) = (vec![0.6], vec![4], 1);
        let mut hierarchy = Hierarchy::new(2, 1, 0, &[1, 1], 1e-9);
        for k in 0..2 {
            let r = step(&mut hierarchy, &mut hard, &levels);
            assert!(close(&r.x, &[0.6, 0.4]), "{k}: {:?}", r.x);
            assert_eq!(hierarchy.face, [Held::Damper(4)], "{k}");
            if k == 1 {
                assert_eq!(r.iterations, [1, 1]);
            }
        }
    }

    /// As above with the damper x₀ + x₁/2 ≤ 0.8 (met at (0.6, 0.4) too);
    /// then the box closes to x₀ ≤ 0.55. The start on the face, (0.6, 0.4),
    /// clamped to (0.55, 0.4), is off the damper by 0.05: it leaves W, and
    /// the levels go on along x₀'s bound to (0.55, 0.45).
    #[test]
    fn a_damper_the_clamped_start_has_moved_off_leaves_the_working_set() {
        let levels = [level(&[&[1.0, 1.0]], &[1.0]), level(&[&[1.0, -1.0]], &[3.0])];
        let mut hard = boxed(&[-1.0; 2], &[1.0; 2]);
        hard.normal = Mat::from_fn(1, 2, |_, j| [1.0, 0.5][j]);
        (hard.bound, hard.pair, hard.dampers) = (vec![0.8], vec![4], 1);
        let mut hierarchy = Hierarchy::new(2, 1, 0, &[1, 1], 1e-9);
        let r = step(&mut hierarchy, &mut hard, &levels);
        assert!(close(&r.x, &[0.6, 0.4]) && hierarchy.face == [Held::Damper(4)], "{:?} {:?}", r.x, hierarchy.face);
        (hard.tight_upper[0], hard.wide_upper[0]) = (0.55, 0.55);
        hard.tighten();
        let r = step(&mut hierarchy, &mut hard, &levels);
        assert!(close(&r.x, &[0.55, 0.45]), "{:?}", r.x);
        assert_eq!(hierarchy.face, [Held::Upper(0)]);
    }

    /// As above with the box closing to x₀ ≤ 0.6 − δ by less than the
    /// damper's tolerance ACTIVE (1 + 0.8): the clamped start is off the
    /// damper by δ = 1.2 · 10⁻⁹, still on it, and it stays in W; the levels
    /// go on along it (2 iterations, then 1) to within δ or two of the
    /// optimum (0.6 − δ, 0.4 + δ). Off it by δ = 2.5 · 10⁻⁹, beyond the
    /// tolerance, it leaves W as above (1 iteration each).
    #[test]
    fn a_damper_the_clamped_start_is_off_by_less_than_the_tolerance_stays_in_the_working_set() {
        let levels = [level(&[&[1.0, 1.0]], &[1.0]), level(&[&[1.0, -1.0]], &[3.0])];
        for (delta, iterations) in [(1.2e-9, [2, 1]), (2.5e-9, [1, 1])] {
            let mut hard = boxed(&[-1.0; 2], &[1.0; 2]);
            hard.normal = Mat::from_fn(1, 2, |_, j| [1.0, 0.5][j]);
            (hard.bound, hard.pair, hard.dampers) = (vec![0.8], vec![4], 1);
            let mut hierarchy = Hierarchy::new(2, 1, 0, &[1, 1], 1e-9);
            step(&mut hierarchy, &mut hard, &levels);
            assert_eq!(hierarchy.face, [Held::Damper(4)], "{delta}");
            (hard.tight_upper[0], hard.wide_upper[0]) = (0.6 - delta, 0.6 - delta);
            hard.tighten();
            let r = step(&mut hierarchy, &mut hard, &levels);
            assert!(
                r.x.iter().zip([0.6 - delta, 0.4 + delta]).all(|(x, v)| (x - v).abs() <= 3.0 * delta),
                "{delta}: {:?}",
                r.x
            );
            assert_eq!(r.iterations, iterations, "{delta}");
        }
    }

    /// x₀ = −2 s, then x₀ + x₁ = −3 s (s = ±1), in a box that x₀'s bound
    /// −0.6 s cuts: the cascade's (−2, −1) s (exactly: each level is solved
    /// along an axis) clamped is (−0.6, −1) s, on x₁'s bound exactly but not
    /// clamped to it, so W starts with x₀'s bound alone. Level 1 is held
    /// back by it at once (1 iteration); level 2, moving x₁ beyond its bound,
    /// is blocked at once and takes it in (2), at that corner, the optimum.
    #[test]
    fn a_start_exactly_on_a_bound_is_not_clamped_to_it() {
        for s in [1.0, -1.0] {
            let levels = [level(&[&[1.0, 0.0]], &[-2.0 * s]), level(&[&[1.0, 1.0]], &[-3.0 * s])];
            let (lower, upper) = if s > 0.0 { ([-0.6, -1.0], [1.0, 1.0]) } else { ([-1.0, -1.0], [0.6, 1.0]) };
            let mut hard = boxed(&lower, &upper);
            let mut hierarchy = Hierarchy::new(2, 0, 0, &[1, 1], 1e-9);
            hierarchy.dense(&hard, &levels).expect("the cascade");
            assert_eq!(hierarchy.x, [-2.0 * s, -s], "{s}");
            let r = step(&mut hierarchy, &mut hard, &levels);
            assert!(close(&r.x, &[-0.6 * s, -s]), "{s}: {:?}", r.x);
            assert_eq!(r.iterations, [1, 2], "{s}");
        }
    }

    /// The start from a steady face is the cascade in it, computed afresh
    /// (whatever `y` held): x₀'s bound held, then x₀ + x₁ = 1 and
    /// x₀ − x₁ = 3, at (0.6, 0.4), not the face's least-norm point (0.6, 0).
    /// With a free joint's row x₁ = 0.1 that row comes first: (0.6, 0.1), the
    /// face and the row leaving the levels nothing to move (without the row
    /// they would move x₁ to 0.4); and from the face, not from the cascade
    /// alone (`x`, here 0).
    #[test]
    fn the_start_on_a_steady_face_is_the_cascade_in_it() {
        let levels = [level(&[&[1.0, 1.0]], &[1.0]), level(&[&[1.0, -1.0]], &[3.0])];
        for free in [false, true] {
            let mut hard = boxed(&[-1.0; 2], &[0.6, 1.0]);
            if free {
                hard.free.free(JointId::new(1), 0.0);
                (hard.free.a[(0, 1)], hard.free.b[0]) = (1.0, 0.1);
            }
            let mut hierarchy = Hierarchy::new(2, 0, hard.free.rows(), &[1, 1], 1e-9);
            (hierarchy.face, hierarchy.last_face) = (vec![Held::Upper(0)], vec![Held::Upper(0)]);
            (hierarchy.x, hierarchy.y) = (vec![0.0; 2], vec![9.0; 2]);
            hierarchy.start(&hard, &levels);
            let want = if free { [0.6, 0.1] } else { [0.6, 0.4] };
            assert!(close(&hierarchy.x, &want), "{free}: {:?}", hierarchy.x);
        }
    }

    /// As above (s = 1), but with the last two faces far apart, as where
    /// the answer jumps between faces from step to step: the face [x₀'s
    /// bound] is not steady, and the step starts from the cascade clamped
    /// again (2 iterations, then 1), not from it.
    #[test]
    fn a_face_that_does_not_hold_from_step_to_step_is_no_start() {
        let levels = [level(&[&[1.0, 1.0]], &[1.0]), level(&[&[1.0, -1.0]], &[3.0])];
        let mut hard = boxed(&[-1.0; 2], &[0.6, 1.0]);
        let mut hierarchy = Hierarchy::new(2, 0, 0, &[1, 1], 1e-9);
        hierarchy.face = vec![Held::Upper(0)];
        hierarchy.last_face = vec![Held::Lower(0), Held::Upper(1), Held::Lower(1), Held::Damper(7)];
        assert!(!steady(&hierarchy.face, &hierarchy.last_face));
        let r = step(&mut hierarchy, &mut hard, &levels);
        assert!(close(&r.x, &[0.6, 0.4]), "{:?}", r.x);
        assert_eq!(r.iterations, [2, 1]);
    }

    /// x₀ + x₁ + x₂ = 1, then x₀ = 0.3, then x₂ = 5 in [−3, 3]² × [−3, ½]:
    /// the cascade's (0.3, −4.3, 5) clamped, (0.3, −3, ½). Level 1 moves x₀
    /// to its bound 3 and, x₁'s bound leaving, x₁ to −2.5 (3 iterations);
    /// level 2 within level 1's plane, x₀'s bound leaving, x₀ to 0.3 and
    /// x₁ to 0.2 (2); level 3 is held back by x₂'s bound (1).
    #[test]
    fn a_level_moves_within_the_null_space_of_those_above() {
        let levels = [
            level(&[&[1.0, 1.0, 1.0]], &[1.0]),
            level(&[&[1.0, 0.0, 0.0]], &[0.3]),
            level(&[&[0.0, 0.0, 1.0]], &[5.0]),
        ];
        let mut hard = boxed(&[-3.0; 3], &[3.0, 3.0, 0.5]);
        let mut hierarchy = Hierarchy::new(3, 0, 0, &[1, 1, 1], 1e-9);
        let r = step(&mut hierarchy, &mut hard, &levels);
        assert_eq!(r.solved, Ok(Solved { rank1: 1, unsolved: None }));
        assert!(close(&r.x, &[0.3, 0.2, 0.5]), "{:?}", r.x);
        assert_eq!((r.outcomes, r.iterations), ([LevelOutcome::ActiveSet; 3].to_vec(), vec![3, 2, 1]));
        assert_eq!(hierarchy.face, [Held::Upper(2)]);
    }

    /// x₀ + x₁ = 1, then the goal t = (0.2, −0.4) for every joint, as
    /// 2 x = 2 t, in [−2, 2]²: the point of level 1's line nearest t,
    /// t + (1, 1) (1 − (t₀ + t₁))/2 = (0.8, 0.2). With a free joint's row
    /// x₀ = x₁ held as well, the line's only point on it, (0.5, 0.5).
    #[test]
    fn a_goal_for_every_joint_below_level_1_is_met_nearest_to_it() {
        let eye: [&[f64]; 2] = [&[2.0, 0.0], &[0.0, 2.0]];
        let levels = [level(&[&[1.0, 1.0]], &[1.0]), level(&eye, &[0.4, -0.8])];
        for (free, answer) in [(false, [0.8, 0.2]), (true, [0.5, 0.5])] {
            let mut hard = boxed(&[-2.0; 2], &[2.0; 2]);
            if free {
                hard.free.free(JointId::new(1), 0.0);
                (hard.free.a[(0, 0)], hard.free.a[(0, 1)]) = (1.0, -1.0);
            }
            let mut hierarchy = Hierarchy::new(2, 0, hard.free.rows(), &[1, 2], 1e-9);
            let r = step(&mut hierarchy, &mut hard, &levels);
            assert_eq!(r.solved, Ok(Solved { rank1: 1, unsolved: None }), "{free}");
            assert!(close(&r.x, &answer), "{free}: {:?}", r.x);
            assert_eq!(r.outcomes, [LevelOutcome::Dense; 2], "{free}");
        }
    }

    /// Level 1 x = (1, 1) of which the levels below keep only x₀ + x₁ = 2,
    /// then the goal t = (0.2, −0.4): the point of that line nearest t,
    /// (1.3, 0.7), not level 1's own (1, 1).
    #[test]
    fn a_goal_below_a_level_that_keeps_fewer_rows_is_met_on_those() {
        let eye: [&[f64]; 2] = [&[1.0, 0.0], &[0.0, 1.0]];
        let mut first = level(&eye, &[1.0, 1.0]);
        first.kept = Some(Mat::from_fn(1, 2, |_, _| 1.0));
        let levels = [first, level(&eye, &[0.2, -0.4])];
        let mut hard = boxed(&[-2.0; 2], &[2.0; 2]);
        let mut hierarchy = Hierarchy::new(2, 0, 0, &[2, 2], 1e-9);
        let r = step(&mut hierarchy, &mut hard, &levels);
        assert!(close(&r.x, &[1.3, 0.7]), "{:?}", r.x);
        assert_eq!(r.outcomes, [LevelOutcome::Dense; 2]);
    }

    /// The face the answer sits on: a bound within ACTIVE (1 + the box's
    /// larger end) of x, a damper with a slack within ACTIVE (1 + |d|),
    /// exactly at those tolerances and not a double beyond; the last face
    /// kept beside it.
    #[test]
    fn the_face_kept_is_what_the_answer_sits_on_to_the_tolerance() {
        let (lower, upper) = (-1.0, 2.0);
        let eps = ACTIVE * (1.0 + 2.0);
        // The next doubles away from 0 and towards it.
        let above = |v: f64| f64::from_bits(v.to_bits() + 1);
        let below = |v: f64| f64::from_bits(v.to_bits() - 1);
        // A damper's bound d at x = 0 with d = ACTIVE (1 + d) to rounding.
        let mut d = ACTIVE;
        for _ in 0..3 {
            d = ACTIVE * (1.0 + d);
        }
        assert!(d <= ACTIVE * (1.0 + d) && above(d) > ACTIVE * (1.0 + above(d)));
        let mut hard = boxed(&[lower; 5], &[upper; 5]);
        hard.normal = Mat::from_fn(2, 5, |_, j| if j == 4 { 1.0 } else { 0.0 });
        hard.bound = vec![d, above(d)];
        hard.pair = vec![3, 8];
        hard.dampers = 2;
        let mut hierarchy = Hierarchy::new(5, 2, 0, &[1], 1e-9);
        // x₁ and x₃ a double beyond the tolerance.
        hierarchy.x = vec![upper - eps, below(upper - eps), lower + eps, below(lower + eps), 0.0];
        hierarchy.keep_face(&hard);
        let first = vec![Held::Upper(0), Held::Lower(2), Held::Damper(3)];
        assert_eq!(hierarchy.face, first);
        hierarchy.x = vec![0.0; 5];
        hierarchy.keep_face(&hard);
        assert_eq!((&hierarchy.face[..], &hierarchy.last_face[..]), (&[Held::Damper(3)][..], &first[..]));
    }

    #[test]
    fn identity_scale_accepts_only_a_positive_multiple_of_the_identity() {
        let scaled = |c: f64, n: usize| Mat::from_fn(n, n, |i, j| if i == j { c } else { 0.0 });
        assert_eq!(identity_scale(scaled(2.5, 4).as_ref()), Some(2.5));
        assert_eq!(identity_scale(scaled(1.0, 1).as_ref()), Some(1.0));
        assert_eq!(identity_scale(scaled(0.0, 3).as_ref()), None);
        assert_eq!(identity_scale(scaled(-1.0, 3).as_ref()), None);
        assert_eq!(identity_scale(Mat::<f64>::zeros(0, 0).as_ref()), None);
        assert_eq!(identity_scale(Mat::from_fn(3, 4, |i, j| f64::from(u8::from(i == j))).as_ref()), None);
        let mut uneven = scaled(1.0, 3);
        uneven[(2, 2)] = 2.0;
        assert_eq!(identity_scale(uneven.as_ref()), None, "a diagonal of different weights");
        let mut off = scaled(1.0, 3);
        off[(0, 2)] = 1e-300;
        assert_eq!(identity_scale(off.as_ref()), None, "an entry above the diagonal");
        let mut below = scaled(1.0, 3);
        below[(2, 0)] = -1e-300;
        assert_eq!(identity_scale(below.as_ref()), None, "an entry below the diagonal");
        let mut locked = scaled(1.0, 3);
        locked[(1, 1)] = 0.0;
        assert_eq!(identity_scale(locked.as_ref()), None, "a locked joint's zero column");
    }

    #[test]
    fn a_face_is_steady_while_most_of_it_stays() {
        let uppers = |range: std::ops::Range<usize>| range.map(Held::Upper).collect::<Vec<_>>();
        let ten = uppers(0..10);
        assert!(steady(&ten, &ten));
        // One bound more, or one fewer, or two swapped: the motion going on.
        assert!(steady(&uppers(0..11), &ten) && steady(&uppers(0..9), &ten));
        let mut swapped = ten.clone();
        swapped[3] = Held::Lower(3);
        swapped[7] = Held::Damper(0);
        assert!(steady(&swapped, &ten));
        // From no face (a free step) to a few bounds.
        assert!(steady(&uppers(0..4), &[]) && !steady(&uppers(0..5), &[]));
        // Most of a face of 17 gone and as many others come: chattering.
        let other: Vec<Held> = (0..17).map(|j| if j < 5 { Held::Upper(j) } else { Held::Lower(j) }).collect();
        assert!(!steady(&other, &uppers(0..17)));
        // At the line, 2 · 10 changed against 4 + 8 + 8, and past it.
        assert!(steady(&uppers(0..8), &uppers(5..13)));
        assert!(!steady(&uppers(0..8), &uppers(6..14)));
    }
}
