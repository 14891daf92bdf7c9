//! The minimum-norm solution of a level of full row rank through its normal
//! matrix: x = Aᵀ λ with (A Aᵀ) λ = b, on buffers sized once at set-up.
//!
//! A tree's task rows touch only the trunk and their own branch. With the
//! rows in blocks (one per task) and the columns split into each block's
//! private ones P and the shared ones S (the trunk's),
//!
//!   A Aᵀ = D + S Sᵀ = L_D (I + W Wᵀ) L_Dᵀ,  D = P Pᵀ = L_D L_Dᵀ block-diagonal, W = L_D⁻¹ S,
//!
//! and (I + W Wᵀ)⁻¹ = I − W (I + Wᵀ W)⁻¹ Wᵀ: one small Cholesky factor per
//! block and one of the shared columns' t × t matrix (a Schur complement
//! on the trunk), so the cost grows with the blocks, not with their square.
//! A level that is one block, or whose blocks are not each of full rank on
//! their own columns, is factored whole: A Aᵀ formed from each column's
//! span of rows, first to last non-zero (Σ_c span(c)² products), and one
//! Cholesky factor.
//!
//! The normal matrix squares A's condition number, so the path is taken
//! only where an estimate of it is small, and x is refined against A itself
//! (the corrected semi-normal equations) until the correction is rounding;
//! where that fails the caller factors A by its complete orthogonal
//! decomposition (`dense`).

use faer::{ContiguousFwd, MatRef};

use super::dense::{condition, dot, nonzero_rows};

/// Largest estimated condition number of A (or of a block's own columns)
/// taken through its normal matrix: its square costs at most 10 of the 16
/// digits, which the refinement recovers.
const WELL_CONDITIONED: f64 = 1e5;

/// Refinement rounds before the solution counts as not converged.
const ROUNDS: usize = 3;

/// A correction below this (relative to |x|) leaves an error below rounding,
/// as each round shrinks the error by about ε κ² ≤ 1e-5: refinement stops.
const CONVERGED: f64 = 1e-10;

type Columns<'a> = MatRef<'a, f64, usize, usize, ContiguousFwd>;

pub(crate) struct NormalEquations {
    /// The largest A: rows × cols.
    cap: usize,
    cols: usize,
    /// L_D, each block's factor on its diagonal, in the lower triangle
    /// (row-major, row stride `cap`).
    l: Vec<f64>,
    /// 1 / L_ii.
    inverse: Vec<f64>,
    /// The blocks' row ranges: block k is rows ends[k − 1]..ends[k].
    ends: Vec<usize>,
    /// The block of each row (set by `split`).
    block: Vec<usize>,
    /// The shared columns (touching rows of more than one block).
    shared: Vec<usize>,
    /// W = L_D⁻¹ S, row-major (row stride `cap`: fewer shared columns than
    /// rows), so that the solve and Wᵀ W run along the shared columns.
    w: Vec<f64>,
    /// I + Wᵀ W, then its Cholesky factor (row-major, row stride `cap`:
    /// fewer shared columns than rows), and the reciprocals of its diagonal.
    c: Vec<f64>,
    c_inverse: Vec<f64>,
    /// Each column's rows from its first non-zero to its last, [start,
    /// end) (empty for a zero column); the zeros inside cost a product
    /// each, but a tree's columns have none or few.
    span: Vec<(usize, usize)>,
    lambda: Vec<f64>,
    correction: Vec<f64>,
    /// Wᵀ y, one entry per shared column.
    shared_y: Vec<f64>,
}

impl NormalEquations {
    /// For A of up to `rows` × `cols`.
    pub fn new(rows: usize, cols: usize) -> Self {
        let (cap, cols) = (rows.max(1), cols.max(1));
        Self {
            cap,
            cols,
            l: vec![0.0; cap * cap],
            inverse: vec![0.0; cap],
            ends: Vec::with_capacity(cap),
            block: vec![0; cap],
            shared: Vec::with_capacity(cols),
            w: vec![0.0; cap * cap],
            c: vec![0.0; cap * cap],
            c_inverse: vec![0.0; cap],
            span: Vec::with_capacity(cols),
            lambda: vec![0.0; cap],
            correction: vec![0.0; cols],
            shared_y: vec![0.0; cap],
        }
    }

    /// x ← x + Aᵀ λ with A (x + Aᵀ λ) = b, the least change to x that meets
    /// every row; `blocks` are the first rows of A's blocks (its tasks).
    /// False if A is not of full row rank, not well conditioned, not finite
    /// or not stored by contiguous columns: then `x` is unchanged.
    pub fn solve(&mut self, a: MatRef<'_, f64>, b: &[f64], blocks: &[usize], x: &mut [f64]) -> bool {
        let (m, n) = (a.nrows(), a.ncols());
        assert!(m <= self.cap && n <= self.cols, "A beyond the set-up size");
        let Some(a) = a.try_as_col_major() else { return false };
        if m == 0 || m > n || !self.gather(a) {
            return false;
        }
        if self.split(a, blocks) && self.factor(a) && self.refine(a, b, x) {
            return true;
        }
        self.whole(m);
        self.factor(a) && self.refine(a, b, x)
    }

    /// The columns' spans; false if A is not finite (outside a span every
    /// entry is zero, so only the spans are looked at).
    fn gather(&mut self, a: Columns<'_>) -> bool {
        self.span.clear();
        for c in 0..a.ncols() {
            let column = a.col(c).as_slice();
            let span = nonzero_rows(column);
            if !column[span.0..span.1].iter().all(|v| v.is_finite()) {
                return false;
            }
            self.span.push(span);
        }
        true
    }

    /// The blocks from their first rows, and the columns they share; false
    /// if that leaves nothing to gain (one block, or as many shared columns
    /// as rows).
    fn split(&mut self, a: Columns<'_>, blocks: &[usize]) -> bool {
        let m = a.nrows();
        self.ends.clear();
        self.ends.extend(blocks.iter().skip(1).copied().filter(|&e| e > 0 && e < m));
        self.ends.push(m);
        let mut start = 0;
        for (k, &end) in self.ends.iter().enumerate() {
            self.block[start..end].fill(k);
            start = end;
        }
        self.shared.clear();
        for (c, &(from, to)) in self.span.iter().enumerate() {
            if from < to && self.block[from] != self.block[to - 1] {
                self.shared.push(c);
            }
        }
        self.ends.len() > 1 && self.shared.len() < m
    }

    /// One block of all rows, no shared column.
    fn whole(&mut self, m: usize) {
        self.ends.clear();
        self.ends.push(m);
        self.shared.clear();
    }

    /// L_D from the private columns, then W and the factor of I + Wᵀ W;
    /// false if a block is not positive definite or not well conditioned.
    fn factor(&mut self, a: Columns<'_>) -> bool {
        let (m, cap) = (a.nrows(), self.cap);
        let mut start = 0;
        for &end in &self.ends {
            for i in start..end {
                self.l[i * cap + start..i * cap + i + 1].fill(0.0);
            }
            start = end;
        }
        let mut next_shared = self.shared.iter().peekable();
        for c in 0..a.ncols() {
            if next_shared.next_if_eq(&&c).is_some() {
                continue;
            }
            // A private column's span lies in one block: a_c a_cᵀ lands on
            // its diagonal block.
            let column = a.col(c).as_slice();
            let (from, to) = self.span[c];
            for i in from..to {
                let ci = column[i];
                for (g, a) in self.l[i * cap + from..=i * cap + i].iter_mut().zip(&column[from..=i]) {
                    *g += ci * a;
                }
            }
        }
        let mut start = 0;
        for &end in &self.ends {
            if !cholesky(&mut self.l, cap, start, end, &mut self.inverse) {
                return false;
            }
            if condition(&self.l, cap, start, end, &self.inverse, &mut self.lambda) > WELL_CONDITIONED {
                return false;
            }
            start = end;
        }
        let t = self.shared.len();
        for (p, &c) in self.shared.iter().enumerate() {
            for (i, &v) in a.col(c).as_slice()[..m].iter().enumerate() {
                self.w[i * cap + p] = v;
            }
        }
        // W ← L_D⁻¹ W, a row of W at a time, then I + Wᵀ W as a sum of the
        // rows' outer products.
        let mut start = 0;
        for &end in &self.ends {
            for i in start..end {
                let (above, row) = self.w.split_at_mut(i * cap);
                let row = &mut row[..t];
                for (j, &lij) in (start..i).zip(&self.l[i * cap + start..i * cap + i]) {
                    for (x, y) in row.iter_mut().zip(&above[j * cap..j * cap + t]) {
                        *x -= lij * y;
                    }
                }
                let inverse = self.inverse[i];
                row.iter_mut().for_each(|x| *x *= inverse);
            }
            start = end;
        }
        for p in 0..t {
            self.c[p * cap..p * cap + p].fill(0.0);
            self.c[p * cap + p] = 1.0;
        }
        for i in 0..m {
            let row = &self.w[i * cap..i * cap + t];
            for (p, &wp) in row.iter().enumerate() {
                for (g, wq) in self.c[p * cap..=p * cap + p].iter_mut().zip(row) {
                    *g += wp * wq;
                }
            }
        }
        cholesky(&mut self.c, cap, 0, t, &mut self.c_inverse)
    }

    /// λ ← (A Aᵀ)⁻¹ λ = L_D⁻ᵀ (I − W (I + Wᵀ W)⁻¹ Wᵀ) L_D⁻¹ λ.
    fn apply(&mut self, m: usize) {
        let (cap, t) = (self.cap, self.shared.len());
        let y = &mut self.lambda[..m];
        forward(&self.l, cap, &self.ends, &self.inverse, y);
        if t > 0 {
            let v = &mut self.shared_y[..t];
            v.fill(0.0);
            for (i, &yi) in y.iter().enumerate() {
                for (vp, wp) in v.iter_mut().zip(&self.w[i * cap..i * cap + t]) {
                    *vp += wp * yi;
                }
            }
            lower_solve(&self.c, cap, 0, t, &self.c_inverse, v);
            upper_solve(&self.c, cap, 0, t, &self.c_inverse, v);
            for (i, yi) in y.iter_mut().enumerate() {
                *yi -= dot(&self.w[i * cap..i * cap + t], v);
            }
        }
        backward(&self.l, cap, &self.ends, &self.inverse, y);
    }

    /// x + Aᵀ λ refined against A until the correction is rounding; false
    /// (x unchanged) if it does not converge.
    fn refine(&mut self, a: Columns<'_>, b: &[f64], x: &mut [f64]) -> bool {
        let (m, n) = (a.nrows(), a.ncols());
        self.correction[..n].fill(0.0);
        for _ in 0..ROUNDS {
            // r = b − A (x + correction), then correction += Aᵀ (A Aᵀ)⁻¹ r.
            self.lambda[..m].copy_from_slice(&b[..m]);
            for (c, (xc, dc)) in x.iter().zip(&self.correction[..n]).enumerate() {
                let v = xc + dc;
                let (start, end) = self.span[c];
                for (r, a) in self.lambda[start..end].iter_mut().zip(&a.col(c).as_slice()[start..end]) {
                    *r -= a * v;
                }
            }
            self.apply(m);
            let (mut step, mut size) = (0.0f64, 0.0f64);
            for (c, xc) in x.iter().enumerate() {
                let (start, end) = self.span[c];
                let d = dot(&a.col(c).as_slice()[start..end], &self.lambda[start..end]);
                self.correction[c] += d;
                let next = xc + self.correction[c];
                // (f64::max would drop a NaN: test each value.)
                if !(d.is_finite() && next.is_finite()) {
                    return false;
                }
                step = step.max(d.abs());
                size = size.max(next.abs());
            }
            if step <= CONVERGED * size {
                for (xc, dc) in x.iter_mut().zip(&self.correction[..n]) {
                    *xc += dc;
                }
                return true;
            }
        }
        false
    }
}

/// The Cholesky factor of rows and columns start..end of the row-major
/// lower triangle `l` (row stride `stride`), in place, with the reciprocals
/// of its diagonal into `inverse`; false if a pivot is not positive or is
/// rounding next to the largest diagonal entry.
pub(super) fn cholesky(l: &mut [f64], stride: usize, start: usize, end: usize, inverse: &mut [f64]) -> bool {
    let mut largest = 0.0f64;
    for i in start..end {
        let (above, row) = l.split_at_mut(i * stride);
        let row = &mut row[start..=i];
        let k = i - start;
        for j in 0..k {
            let lj = &above[(start + j) * stride + start..(start + j) * stride + start + j];
            row[j] = (row[j] - dot(&row[..j], lj)) * inverse[start + j];
        }
        largest = largest.max(row[k]);
        let pivot = row[k] - dot(&row[..k], &row[..k]);
        // Below the relative size of rounding the normal matrix says nothing.
        if pivot.is_nan() || pivot <= f64::EPSILON * largest * (end - start) as f64 {
            return false;
        }
        row[k] = pivot.sqrt();
        inverse[i] = 1.0 / row[k];
    }
    true
}

/// y ← L_D⁻¹ y, block by block.
fn forward(l: &[f64], stride: usize, ends: &[usize], inverse: &[f64], y: &mut [f64]) {
    let mut start = 0;
    for &end in ends {
        lower_solve(l, stride, start, end, inverse, &mut y[start..end]);
        start = end;
    }
}

/// y ← L_D⁻ᵀ y, block by block.
fn backward(l: &[f64], stride: usize, ends: &[usize], inverse: &[f64], y: &mut [f64]) {
    let mut start = 0;
    for &end in ends {
        upper_solve(l, stride, start, end, inverse, &mut y[start..end]);
        start = end;
    }
}

/// y ← L⁻¹ y for the factor on rows start..end (y has their length).
pub(super) fn lower_solve(l: &[f64], stride: usize, start: usize, end: usize, inverse: &[f64], y: &mut [f64]) {
    for (k, i) in (start..end).enumerate() {
        y[k] = (y[k] - dot(&l[i * stride + start..i * stride + i], &y[..k])) * inverse[i];
    }
}

/// y ← L⁻ᵀ y for the factor on rows start..end (y has their length).
pub(super) fn upper_solve(l: &[f64], stride: usize, start: usize, end: usize, inverse: &[f64], y: &mut [f64]) {
    for (k, i) in (start..end).enumerate().rev() {
        y[k] *= inverse[i];
        let yk = y[k];
        for (yj, lij) in y[..k].iter_mut().zip(&l[i * stride + start..i * stride + i]) {
            *yj -= lij * yk;
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::resolve::qp::dense::MinNormLeastSquares;
    use faer::Mat;

    /// A deterministic pseudo-random number in [−1, 1).
    pub(crate) fn noise(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// Rows of a tree: a trunk of `trunk` joints, and `branches` blocks of
    /// 6 rows that touch the trunk and their own `branch` joints.
    pub(crate) fn tree(trunk: usize, branches: usize, branch: usize, seed: &mut u64) -> Mat<f64> {
        let n = trunk + branches * branch;
        let mut a = Mat::zeros(6 * branches, n);
        for k in 0..branches {
            for i in 6 * k..6 * k + 6 {
                for c in (0..trunk).chain(trunk + k * branch..trunk + (k + 1) * branch) {
                    a[(i, c)] = noise(seed);
                }
            }
        }
        a
    }

    /// Each entry of `got` within `tolerance` × max |want| of `want`.
    fn assert_close(got: &[f64], want: &[f64], tolerance: f64, what: &str) {
        let size = want.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (c, (g, w)) in got.iter().zip(want).enumerate() {
            assert!((g - w).abs() <= tolerance * size, "{what}, joint {c}: {g} vs {w}");
        }
    }

    fn by_cod(a: &Mat<f64>, b: &[f64]) -> (Vec<f64>, usize) {
        let (m, n) = (a.nrows(), a.ncols());
        let mut cod = MinNormLeastSquares::new(m, n);
        cod.view_mut(m, n).copy_from(a);
        let mut x = vec![0.0; n];
        let rank = cod.solve(m, n, b, 1e-9, 0.0, &mut x);
        (x, rank)
    }

    #[test]
    fn agrees_with_the_complete_orthogonal_decomposition_on_trees() {
        let mut seed = 7;
        // (12, 4, 3): branches of 3 joints, too few for a block on its own.
        for (trunk, branches, branch) in [(4, 2, 6), (8, 8, 7), (4, 4, 15), (16, 16, 7), (0, 1, 6), (12, 4, 3)] {
            let a = tree(trunk, branches, branch, &mut seed);
            let b: Vec<f64> = (0..a.nrows()).map(|_| noise(&mut seed)).collect();
            let (expected, rank) = by_cod(&a, &b);
            assert_eq!(rank, a.nrows());
            let mut normal = NormalEquations::new(a.nrows() + 3, a.ncols() + 2);
            let tasks: Vec<usize> = (0..branches).map(|k| 6 * k).collect();
            // By blocks, whole, and with blocks of no private rank (2 and 3
            // tasks per branch block: their rows share every column).
            let halves: Vec<usize> = (0..2 * branches).map(|k| 3 * k).collect();
            for blocks in [&tasks[..], &[0], &halves[..]] {
                let mut x = vec![0.0; a.ncols()];
                assert!(normal.solve(a.as_ref(), &b, blocks, &mut x));
                // Branches of 6 joints or more are blocks of their own.
                let by_branch = blocks.len() == branches && branches > 1 && branch >= 6;
                assert_eq!(normal.ends.len() > 1, by_branch, "{trunk}+{branches}×{branch}, {} blocks", blocks.len());
                let size = expected.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                for (got, want) in x.iter().zip(&expected) {
                    assert!((got - want).abs() <= 1e-12 * size, "{trunk}+{branches}×{branch}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn adds_the_least_change_to_a_start() {
        // From x₀, the least |Δx| with A (x₀ + Δx) = b: Δx = A⁺ (b − A x₀).
        let mut seed = 11;
        let a = tree(3, 2, 6, &mut seed);
        let (m, n) = (a.nrows(), a.ncols());
        let start: Vec<f64> = (0..n).map(|_| noise(&mut seed)).collect();
        let b: Vec<f64> = (0..m).map(|_| noise(&mut seed)).collect();
        let left: Vec<f64> = (0..m).map(|i| b[i] - (0..n).map(|c| a[(i, c)] * start[c]).sum::<f64>()).collect();
        let (delta, _) = by_cod(&a, &left);
        let mut x = start.clone();
        assert!(NormalEquations::new(m, n).solve(a.as_ref(), &b, &[0, 6], &mut x));
        for c in 0..n {
            assert!((x[c] - start[c] - delta[c]).abs() <= 1e-13, "joint {c}");
        }
    }

    #[test]
    fn refuses_what_it_cannot_solve_accurately() {
        let mut seed = 3;
        let mut normal = NormalEquations::new(12, 16);
        let b: Vec<f64> = (0..12).map(|_| noise(&mut seed)).collect();
        let untouched = |normal: &mut NormalEquations, a: &Mat<f64>| {
            let mut x = vec![0.5; a.ncols()];
            let solved = normal.solve(a.as_ref(), &b[..a.nrows()], &[0, 6], &mut x);
            assert!(x.iter().all(|&v| v == 0.5), "x changed");
            solved
        };
        // Dependent rows: row 5 is row 4.
        let mut a = tree(4, 2, 6, &mut seed);
        for c in 0..16 {
            a[(5, c)] = a[(4, c)];
        }
        assert!(!untouched(&mut normal, &a));
        // Nearly dependent, beyond what the normal matrix resolves.
        for c in 0..16 {
            a[(5, c)] = a[(4, c)] * (1.0 + 1e-7 * noise(&mut seed));
        }
        assert!(!untouched(&mut normal, &a));
        // More rows than unknowns, a zero row, a NaN.
        assert!(!untouched(&mut normal, &Mat::from_fn(12, 10, |_, _| noise(&mut seed))));
        let mut a = tree(4, 2, 6, &mut seed);
        a.row_mut(3).fill(0.0);
        assert!(!untouched(&mut normal, &a));
        a[(3, 2)] = f64::NAN;
        assert!(!untouched(&mut normal, &a));
        // Nothing to solve.
        assert!(!untouched(&mut normal, &Mat::zeros(0, 16)));
    }

    #[test]
    fn the_estimate_bounds_the_condition_from_below_within_a_factor_of_rows() {
        // diag(1, …, 1, s): cond = 1/s.
        for s in [1.0, 1e-2, 1e-4] {
            let a = Mat::from_fn(6, 8, |i, c| {
                if i == c {
                    if i == 5 {
                        s
                    } else {
                        1.0
                    }
                } else {
                    0.0
                }
            });
            let mut normal = NormalEquations::new(6, 8);
            let a = a.as_ref().try_as_col_major().unwrap();
            assert!(normal.gather(a));
            normal.whole(6);
            assert!(normal.factor(a));
            let estimate = condition(&normal.l, 6, 0, 6, &normal.inverse, &mut [0.0; 6]);
            assert!(estimate >= 1.0 / s * (1.0 - 1e-12) && estimate <= 6.0 / s, "{s}: {estimate}");
        }
    }

    #[test]
    fn tasks_without_rows_make_no_block() {
        // Tasks of 0, 6, 6, 0 and 0 rows: the blocks are the two with rows.
        let mut seed = 5;
        let a = tree(4, 2, 6, &mut seed);
        let b: Vec<f64> = (0..12).map(|_| noise(&mut seed)).collect();
        let mut normal = NormalEquations::new(12, 16);
        let mut x = vec![0.0; 16];
        assert!(normal.solve(a.as_ref(), &b, &[0, 0, 6, 12, 12], &mut x));
        assert_eq!(normal.ends, [6, 12]);
        assert_close(&x, &by_cod(&a, &b).0, 1e-12, "empty tasks");
    }

    #[test]
    fn as_many_shared_columns_as_rows_are_factored_whole() {
        // Two tasks of 6 rows on a trunk of 12 joints: I + Wᵀ W would be as
        // large as A Aᵀ. With 11 the blocks gain, and are kept.
        let mut seed = 13;
        for (trunk, blocks) in [(12, 1), (11, 2)] {
            let a = tree(trunk, 2, 6, &mut seed);
            let b: Vec<f64> = (0..12).map(|_| noise(&mut seed)).collect();
            let mut normal = NormalEquations::new(12, a.ncols());
            let mut x = vec![0.0; a.ncols()];
            assert!(normal.solve(a.as_ref(), &b, &[0, 6], &mut x));
            assert_eq!(normal.ends.len(), blocks, "trunk of {trunk}");
            assert_close(&x, &by_cod(&a, &b).0, 1e-12, &format!("trunk of {trunk}"));
        }
    }

    #[test]
    fn the_condition_limit_admits_1e5_and_refuses_beyond() {
        // diag(c, 1, …, 1), two blocks of 3 rows: the first block's estimate
        // is |L|∞ |L⁻¹|∞ = c · 1, exactly (c² and its root are exact).
        for (c, solved) in [(1e5, true), (2e5, false), (1e7, false)] {
            let a = Mat::from_fn(6, 8, |i, j| match (i == j, i) {
                (true, 0) => c,
                (true, _) => 1.0,
                _ => 0.0,
            });
            let b = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
            let mut x = vec![0.0; 8];
            assert_eq!(NormalEquations::new(6, 8).solve(a.as_ref(), &b, &[0, 3], &mut x), solved, "{c}");
            let want = if solved { vec![1.0 / c, 2.0, 3.0, 4.0, 5.0, 6.0, 0.0, 0.0] } else { vec![0.0; 8] };
            assert_close(&x, &want, 1e-15, &format!("{c}"));
        }
    }

    #[test]
    fn a_start_in_the_row_space_doubles_to_meet_twice_its_image() {
        // x₀ = Aᵀ u lies in A's row space, so the least change that meets
        // b = 2 A x₀ is x₀ itself.
        let mut seed = 17;
        let a = tree(4, 2, 6, &mut seed);
        let u: Vec<f64> = (0..12).map(|_| noise(&mut seed)).collect();
        let start: Vec<f64> = (0..16).map(|c| (0..12).map(|i| a[(i, c)] * u[i]).sum()).collect();
        let b: Vec<f64> = (0..12).map(|i| 2.0 * (0..16).map(|c| a[(i, c)] * start[c]).sum::<f64>()).collect();
        let mut x = start.clone();
        assert!(NormalEquations::new(12, 16).solve(a.as_ref(), &b, &[0, 6], &mut x));
        let twice: Vec<f64> = start.iter().map(|v| 2.0 * v).collect();
        assert_close(&x, &twice, 1e-13, "2 x₀");
    }

    #[test]
    fn a_start_that_already_meets_every_row_is_kept() {
        // b = 0 from x = 0: the first correction is exactly zero.
        let a = tree(4, 2, 6, &mut 19);
        let mut x = vec![0.0; 16];
        assert!(NormalEquations::new(12, 16).solve(a.as_ref(), &[0.0; 12], &[0, 6], &mut x));
        assert!(x.iter().all(|&v| v == 0.0), "{x:?}");
    }

    #[test]
    fn a_start_that_is_not_finite_is_refused_untouched() {
        // Joint 16 is on no row: its infinite start would outlast the step.
        let mut seed = 23;
        let t = tree(4, 2, 6, &mut seed);
        let a = Mat::from_fn(12, 17, |i, c| if c < 16 { t[(i, c)] } else { 0.0 });
        let b: Vec<f64> = (0..12).map(|_| noise(&mut seed)).collect();
        let mut x = vec![0.0; 17];
        x[16] = f64::INFINITY;
        assert!(!NormalEquations::new(12, 17).solve(a.as_ref(), &b, &[0, 6], &mut x));
        assert!(x[..16].iter().all(|&v| v == 0.0) && x[16] == f64::INFINITY, "{x:?}");
    }

    #[test]
    fn a_right_hand_side_or_start_that_is_not_finite_is_refused_untouched() {
        let mut seed = 29;
        let a = tree(4, 2, 6, &mut seed);
        let mut normal = NormalEquations::new(12, 16);
        let mut b: Vec<f64> = (0..12).map(|_| noise(&mut seed)).collect();
        b[0] = f64::NAN;
        let mut x = vec![0.0; 16];
        let solved = normal.solve(a.as_ref(), &b, &[0, 6], &mut x);
        assert!(!solved && x.iter().all(|&v| v == 0.0), "NaN in b: {solved}, {x:?}");
        // An infinite start on a joint that the rows do touch.
        b[0] = 0.5;
        x[0] = f64::INFINITY;
        let solved = normal.solve(a.as_ref(), &b, &[0, 6], &mut x);
        assert!(!solved && x[0] == f64::INFINITY && x[1..].iter().all(|&v| v == 0.0), "∞ in x: {solved}, {x:?}");
    }

    #[test]
    fn refinement_recovers_the_digits_the_normal_matrix_loses() {
        // A = U Σ Vᵀ with singular values 1 to 1e-4: the normal matrix alone
        // leaves errors up to ε κ² = 2e-8 (here 2e-9); refined, x is within
        // a few ε κ = 2e-12 of the orthogonal decomposition's (here 6e-14).
        let mut seed = 31;
        let random = |rows, cols, seed: &mut u64| nalgebra::DMatrix::from_fn(rows, cols, |_, _| noise(seed));
        let u = random(6, 6, &mut seed).qr().q();
        let v = random(10, 6, &mut seed).qr().q();
        let sigma = nalgebra::DMatrix::from_fn(6, 6, |i, j| if i == j { 1e-4f64.powf(i as f64 / 5.0) } else { 0.0 });
        let dense = u * sigma * v.transpose();
        let a = Mat::from_fn(6, 10, |i, j| dense[(i, j)]);
        let b: Vec<f64> = (0..6).map(|_| noise(&mut seed)).collect();
        let mut x = vec![0.0; 10];
        assert!(NormalEquations::new(6, 10).solve(a.as_ref(), &b, &[0], &mut x));
        assert_close(&x, &by_cod(&a, &b).0, 1e-11, "κ = 1e4");
    }

    #[test]
    fn solves_at_every_scale_of_the_rows() {
        // s A x = b: x = A⁺ b / s, from 1e-6 to 1e6 (and |x| from 1e6 to 1e-6).
        let mut seed = 37;
        let a = tree(4, 2, 6, &mut seed);
        let b: Vec<f64> = (0..12).map(|_| noise(&mut seed)).collect();
        for s in [1e-6, 1e6] {
            let scaled = Mat::from_fn(12, 16, |i, c| s * a[(i, c)]);
            let mut x = vec![0.0; 16];
            assert!(NormalEquations::new(12, 16).solve(scaled.as_ref(), &b, &[0, 6], &mut x), "{s}");
            assert_close(&x, &by_cod(&scaled, &b).0, 1e-12, &format!("{s}"));
        }
    }

    #[test]
    fn a_pivot_counts_as_rounding_up_to_epsilon_times_the_block_size() {
        // The identity of the block but [[1, 1], [1, 1 + kε]] at its end,
        // times σ: its last pivot is kε σ, rounding for k up to the block's
        // size (the largest entry is (1 + kε) σ), wherever the block sits
        // and whatever its scale (powers of 2: exact).
        for (start, size) in [(0, 6), (6, 2)] {
            for sigma in [1.0, 2f64.powi(-40), 2f64.powi(40)] {
                for (k, refused) in [(size, true), (size + 1, false)] {
                    let (end, stride) = (start + size, start + size);
                    let mut l = vec![0.0; stride * stride];
                    for i in start..end {
                        l[i * stride + i] = sigma;
                    }
                    l[(end - 1) * stride + end - 2] = sigma;
                    l[(end - 1) * stride + end - 1] = (1.0 + k as f64 * f64::EPSILON) * sigma;
                    let factored = cholesky(&mut l, stride, start, end, &mut vec![0.0; stride]);
                    assert_eq!(factored, !refused, "block {start}..{end}, σ = {sigma}, k = {k}");
                }
            }
        }
    }

    #[test]
    fn the_estimate_is_exact_where_the_inverse_doubles_row_by_row() {
        // L = 1 on the diagonal and ±1 below, in a checkerboard: |L|∞ = 6,
        // L⁻¹ has entries ±2^(i−j−1) below its unit diagonal, |L⁻¹|∞ = 32,
        // and LINPACK's signs find cond∞ = 192 exactly (integers throughout).
        // A = diag(L, L): each block's factor is L, the second at rows 6..12.
        let l = |i: usize, j: usize| match i.cmp(&j) {
            std::cmp::Ordering::Equal => 1.0,
            std::cmp::Ordering::Greater if (i + j) % 2 == 0 => -1.0,
            std::cmp::Ordering::Greater => 1.0,
            std::cmp::Ordering::Less => 0.0,
        };
        let a = Mat::from_fn(12, 12, |i, j| if i / 6 == j / 6 { l(i % 6, j % 6) } else { 0.0 });
        let mut normal = NormalEquations::new(12, 12);
        let mut x = vec![0.0; 12];
        assert!(normal.solve(a.as_ref(), &[1.0; 12], &[0, 6], &mut x));
        assert_eq!(normal.ends, [6, 12]);
        for start in [0, 6] {
            let estimate = condition(&normal.l, 12, start, start + 6, &normal.inverse, &mut [0.0; 12]);
            assert_eq!(estimate, 192.0, "block at {start}");
        }
    }
}
