//! The equality-only hierarchy, solved densely in closed form: each level is
//! a least-squares problem in the null space left by the levels above.
//!
//! x ← x + Z y with y = (A Z)⁺ (b − A x), then Z ← Z N where N spans the
//! null space of A Z (of the rows the level keeps). With one level this is
//! the minimum-norm J⁺b of the unified resolver. When its result satisfies
//! every inequality it is also the exact optimum of the constrained
//! hierarchy, and no QP is needed. Each level is one complete orthogonal
//! decomposition (column-pivoted QR, `dense`), which gives both the
//! least-squares step and the null space. A last level met from the whole
//! space (Z = I) whose null space may not be wanted goes through its normal
//! matrix instead (`normal`), which follows the rows' non-zeros; its
//! decomposition is made only if the null space is asked for.

use faer::{Mat, MatRef, Par};

use super::dense::MinNormLeastSquares;
use super::normal::NormalEquations;

/// A last level whose null space is not taken yet.
#[derive(Clone, Copy)]
enum Pending {
    /// Factored by the decomposition, of this rank.
    Factored(usize),
    /// Solved through the normal matrix (at Z = I), not yet decomposed.
    Unfactored,
}

pub(crate) struct EqualityCascade {
    n: usize,
    /// The null-space bases so far: `bases[0]` = I, and each push that
    /// leaves fewer directions free writes the next (n × `ranks[i]`), so
    /// the basis before every level stays readable; `top` is the current.
    bases: Vec<Mat<f64>>,
    ranks: Vec<usize>,
    top: usize,
    /// The rows of the last level factored, in the free directions (M Z).
    az: Mat<f64>,
    cod: MinNormLeastSquares,
    normal: NormalEquations,
    normal_rows: usize,
    /// A basis of the null space of M Z (r × (r − rank)).
    null: Mat<f64>,
    r: Vec<f64>,
    /// (A Z)⁺ r, the step in the free directions.
    y: Vec<f64>,
    rcond: f64,
    pending: Option<Pending>,
}

/// What one level of the cascade achieved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CascadeLevel {
    /// Rank of the level's rows within the null space left to it.
    pub rank: usize,
}

impl EqualityCascade {
    /// For `n` unknowns, levels of up to `max_rows` rows, and up to `depth`
    /// pushes between resets; last levels of up to `normal_rows` rows may go
    /// through the normal equations (0: none does).
    pub fn new(n: usize, max_rows: usize, normal_rows: usize, depth: usize, rcond: f64) -> Self {
        let max_rows = max_rows.max(1);
        let mut bases: Vec<Mat<f64>> = (0..=depth).map(|_| Mat::zeros(n, n)).collect();
        bases[0] = Mat::identity(n, n);
        let mut ranks = vec![0; depth + 1];
        ranks[0] = n;
        let mut cascade = Self {
            n,
            bases,
            ranks,
            top: 0,
            az: Mat::zeros(max_rows, n),
            cod: MinNormLeastSquares::new(max_rows, n),
            normal: NormalEquations::new(normal_rows, n),
            normal_rows,
            null: Mat::zeros(n, n),
            r: vec![0.0; max_rows],
            y: vec![0.0; n],
            rcond,
            pending: None,
        };
        cascade.warm_up();
        cascade
    }

    /// Runs both products of a push at their largest shapes once: faer's
    /// matrix product allocates its thread's workspace on first use, which
    /// must happen at set-up, not in a step.
    fn warm_up(&mut self) {
        let a = Mat::<f64>::zeros(self.az.nrows(), self.n);
        let (first, rest) = self.bases.split_at_mut(1);
        let products = [(self.az.as_mut(), a.as_ref(), first[0].as_ref())]
            .into_iter()
            .chain(rest.first_mut().map(|next| (next.as_mut(), first[0].as_ref(), self.null.as_ref())));
        for (out, left, right) in products {
            faer::linalg::matmul::matmul(out, faer::Accum::Replace, left, right, 1.0, Par::Seq);
        }
    }

    /// Starts a new hierarchy: x = 0, the whole space free.
    pub fn reset(&mut self, x: &mut [f64]) {
        x.fill(0.0);
        self.top = 0;
        self.pending = None;
    }

    /// Which basis is current: [`basis`](Self::basis) reads it later.
    pub fn mark(&self) -> usize {
        self.top
    }

    /// The basis current at `mark`: the directions the levels before it
    /// leave free (n × rank).
    pub fn basis(&self, mark: usize) -> MatRef<'_, f64> {
        self.bases[mark].as_ref().submatrix(0, 0, self.n, self.ranks[mark])
    }

    fn rank(&self) -> usize {
        self.ranks[self.top]
    }

    /// The last factored rows in the free directions before the push, M Z
    /// (`m` × `r`): after a [`push`](Self::push), the level's A Z (not after
    /// a [`push_last`](Self::push_last) that went through the normal
    /// equations, which factors nothing).
    pub fn projected(&self, m: usize, r: usize) -> MatRef<'_, f64> {
        self.az.as_ref().submatrix(0, 0, m, r)
    }

    /// Adds a level A x ≈ b (A is `b.len()` × n) and updates `x`; the
    /// levels below keep its rows. Returns `None` if the SVD did not
    /// converge.
    pub fn push(&mut self, a: MatRef<'_, f64>, b: &[f64], x: &mut [f64]) -> Option<CascadeLevel> {
        let level = self.solve(a, b, x)?;
        self.restrict_to_null(level.rank);
        Some(level)
    }

    /// As [`push`](Self::push) for a last level, whose null space is often
    /// not wanted: it is computed by [`finish`](Self::finish), which must
    /// come before anything else factors.
    /// `blocks` are the first rows of its tasks, whose columns the normal
    /// equations exploit.
    pub fn push_last(
        &mut self,
        a: MatRef<'_, f64>,
        b: &[f64],
        blocks: &[usize],
        x: &mut [f64],
    ) -> Option<CascadeLevel> {
        let rows = b.len();
        if self.top == 0 && rows <= self.normal_rows && self.normal.solve(a, b, blocks, x) {
            self.pending = Some(Pending::Unfactored);
            return Some(CascadeLevel { rank: rows });
        }
        let level = self.solve(a, b, x)?;
        self.pending = Some(Pending::Factored(level.rank));
        Some(level)
    }

    /// The least change to `x` that meets A x = b, through the normal
    /// equations alone (`blocks` as for [`push_last`](Self::push_last));
    /// false, x unchanged, where they decline. The bases are not touched:
    /// a [`reset`](Self::reset) comes before the next push.
    pub fn nearest(&mut self, a: MatRef<'_, f64>, b: &[f64], blocks: &[usize], x: &mut [f64]) -> bool {
        b.len() <= self.normal_rows && self.normal.solve(a, b, blocks, x)
    }

    /// The null space of a [`push_last`](Self::push_last) of the rows
    /// `last`, now (`last` is read only if they went through the normal
    /// equations, at Z = I).
    pub fn finish(&mut self, last: MatRef<'_, f64>) {
        match self.pending.take() {
            Some(Pending::Factored(rank)) => self.restrict_to_null(rank),
            Some(Pending::Unfactored) => {
                let (rows, r) = (last.nrows(), self.rank());
                self.cod.view_mut(rows, r).copy_from(last);
                let rank = self.cod.factor(rows, r, self.rcond);
                self.restrict_to_null(rank);
            }
            None => {}
        }
    }

    /// As [`push`](Self::push), but the levels below keep only the rows
    /// `kept` (at their value now).
    pub fn push_keeping(
        &mut self,
        a: MatRef<'_, f64>,
        b: &[f64],
        kept: MatRef<'_, f64>,
        x: &mut [f64],
    ) -> Option<CascadeLevel> {
        let level = self.solve(a, b, x)?;
        let rank = self.factor(kept)?;
        self.restrict_to_null(rank);
        Some(level)
    }

    /// Factors M Z (M is m × n, its rows in the free directions); the rank.
    fn factor(&mut self, m_rows: MatRef<'_, f64>) -> Option<usize> {
        let (m, n, r) = (m_rows.nrows(), self.n, self.rank());
        if m == 0 || r == 0 {
            self.cod.factor(0, r, self.rcond);
            return Some(0);
        }
        let mut az = self.az.as_mut().submatrix_mut(0, 0, m, r);
        if self.top == 0 {
            // Z = I.
            az.copy_from(m_rows);
        } else {
            faer::linalg::matmul::matmul(
                az.as_mut(),
                faer::Accum::Replace,
                m_rows,
                self.bases[self.top].as_ref().submatrix(0, 0, n, r),
                1.0,
                Par::Seq,
            );
        }
        if !az.as_ref().is_all_finite() {
            return None;
        }
        self.cod.view_mut(m, r).copy_from(az.as_ref());
        Some(self.cod.factor(m, r, self.rcond))
    }

    /// x += Z (A Z)⁺ (b − A x); the factorisation is left for the null space.
    fn solve(&mut self, a: MatRef<'_, f64>, b: &[f64], x: &mut [f64]) -> Option<CascadeLevel> {
        let m = b.len();
        let r = self.rank();
        // Residual left to this level, column by column.
        self.r[..m].copy_from_slice(b);
        for (j, &xj) in x.iter().enumerate().filter(|(_, &xj)| xj != 0.0) {
            for (ri, aij) in self.r[..m].iter_mut().zip(a.col(j).iter()) {
                *ri -= aij * xj;
            }
        }
        let rank = self.factor(a)?;
        if rank == 0 {
            return Some(CascadeLevel { rank: 0 });
        }
        self.cod.solve_factored(&self.r[..m], &mut self.y[..r]);
        // x += Z y, column by column.
        for (l, &yl) in self.y[..r].iter().enumerate() {
            if self.top == 0 {
                x[l] += yl;
                continue;
            }
            for (xj, zj) in x.iter_mut().zip(self.bases[self.top].col_as_slice(l)) {
                *xj += zj * yl;
            }
        }
        Some(CascadeLevel { rank })
    }

    /// Z ← Z N, N the null space of the last factored rows: the
    /// directions they leave free, as the next basis.
    fn restrict_to_null(&mut self, rank: usize) {
        let (n, r) = (self.n, self.rank());
        if rank == 0 {
            return;
        }
        let left = r - rank;
        let top = self.top;
        assert!(top + 1 < self.bases.len(), "more pushes than the cascade was made for");
        if left > 0 && top == 0 {
            // Z is the identity: Z N is N.
            self.cod.null_space(self.bases[1].as_mut().submatrix_mut(0, 0, n, left));
        } else if left > 0 {
            self.cod.null_space(self.null.as_mut().submatrix_mut(0, 0, r, left));
            let (done, next) = self.bases.split_at_mut(top + 1);
            faer::linalg::matmul::matmul(
                next[0].as_mut().submatrix_mut(0, 0, n, left),
                faer::Accum::Replace,
                done[top].as_ref().submatrix(0, 0, n, r),
                self.null.as_ref().submatrix(0, 0, r, left),
                1.0,
                Par::Seq,
            );
        }
        self.top = top + 1;
        self.ranks[self.top] = left;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn random(rows: usize, cols: usize, seed: &mut u64) -> DMatrix<f64> {
        DMatrix::from_fn(rows, cols, |_, _| {
            *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        })
    }

    fn faer(m: &DMatrix<f64>) -> Mat<f64> {
        Mat::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)])
    }

    #[test]
    fn two_levels_are_the_pseudo_inverse_hierarchy() {
        // x₁ = A₁⁺ b₁, then x = x₁ + (A₂ P)⁺ (b₂ − A₂ x₁) with P = I − A₁⁺ A₁
        // the projector on A₁'s null space (nalgebra's SVD). The second
        // level has 6 rows on the 5 directions left: a least-squares step.
        let mut seed = 43;
        let (a1, b1) = (random(3, 8, &mut seed), random(3, 1, &mut seed));
        let (a2, b2) = (random(6, 8, &mut seed), random(6, 1, &mut seed));
        let pinv = |m: &DMatrix<f64>| m.clone().pseudo_inverse(1e-12).unwrap();
        let x1 = pinv(&a1) * &b1;
        let p = DMatrix::identity(8, 8) - pinv(&a1) * &a1;
        let want: DVector<f64> = (&x1 + pinv(&(&a2 * &p)) * (&b2 - &a2 * &x1)).column(0).into();
        let size = want.amax();
        for last in [false, true] {
            let mut cascade = EqualityCascade::new(8, 6, 6, 2, 1e-10);
            let mut x = vec![0.0; 8];
            cascade.reset(&mut x);
            assert_eq!(cascade.push(faer(&a1).as_ref(), b1.as_slice(), &mut x), Some(CascadeLevel { rank: 3 }));
            let level = if last {
                cascade.push_last(faer(&a2).as_ref(), b2.as_slice(), &[0], &mut x)
            } else {
                cascade.push(faer(&a2).as_ref(), b2.as_slice(), &mut x)
            };
            assert_eq!(level, Some(CascadeLevel { rank: 5 }), "last: {last}");
            for (c, (got, want)) in x.iter().zip(want.iter()).enumerate() {
                assert!((got - want).abs() <= 1e-12 * size, "last: {last}, joint {c}: {got} vs {want}");
            }
        }
    }
}
