//! The least squares of a changing set of a matrix's columns, A_F y ≈ r
//! with A_F of full column rank: A_F = Q R with Q (m × m) kept whole, so
//! that a column joins (Qᵀ a, then rotations zero it below the diagonal)
//! and leaves (the columns after it shift left, rotations close the gap)
//! in O(m²) each, where a new factorisation costs O(m² f). Givens rotations
//! keep Q orthogonal to rounding through the few dozen changes of a solve.
//!
//! This is the active set's face at Z = I with bounds alone (the joints not
//! at a bound are F): each iteration changes F by one joint.

use super::dense::dot;

/// Largest estimated condition number of R taken as of full rank: beyond
/// it the caller factors the face by its complete orthogonal decomposition,
/// which decides the rank.
const FULL_RANK: f64 = 1e8;

pub(crate) struct ColumnQr {
    /// Rows of A (the leading dimension of `q` and `r`).
    m: usize,
    /// Q, column-major m × m.
    q: Vec<f64>,
    /// R, column-major m × f, upper triangular.
    r: Vec<f64>,
    /// The column of A of each column of R.
    pub columns: Vec<usize>,
    /// Scratch of length m.
    work: Vec<f64>,
}

/// (c, s) with [c s; −s c] (a, b)ᵀ = (ρ, 0)ᵀ.
fn givens(a: f64, b: f64) -> (f64, f64) {
    if b == 0.0 {
        return (1.0, 0.0);
    }
    let rho = (a * a + b * b).sqrt();
    (a / rho, b / rho)
}

/// (x, y) ← (c x + s y, −s x + c y), entry by entry.
fn rotate(x: &mut [f64], y: &mut [f64], c: f64, s: f64) {
    for (xi, yi) in x.iter_mut().zip(y.iter_mut()) {
        let (a, b) = (*xi, *yi);
        *xi = c * a + s * b;
        *yi = c * b - s * a;
    }
}

impl ColumnQr {
    /// For up to `rows` rows and `cols` columns.
    pub fn new(rows: usize, cols: usize) -> Self {
        let m = rows.max(1);
        Self {
            m,
            q: vec![0.0; m * m],
            r: vec![0.0; m * cols.min(m).max(1)],
            columns: Vec::with_capacity(cols.min(m)),
            work: vec![0.0; m],
        }
    }

    /// No column yet, Q = I, for `rows` rows.
    pub fn clear(&mut self, rows: usize) {
        assert!(rows * rows <= self.q.len(), "more rows than set up for");
        self.m = rows;
        self.q[..rows * rows].fill(0.0);
        for i in 0..rows {
            self.q[i * rows + i] = 1.0;
        }
        self.columns.clear();
    }

    /// Appends `a` (length m), column `column` of A; false, with nothing
    /// changed, if there are m columns already.
    pub fn insert(&mut self, a: &[f64], column: usize) -> bool {
        let (m, f) = (self.m, self.columns.len());
        if f == m {
            return false;
        }
        // Qᵀ a, then rotations from the bottom zero it below row f.
        let (q, col) = (&mut self.q[..m * m], &mut self.r[f * m..(f + 1) * m]);
        for (i, ci) in col.iter_mut().enumerate() {
            *ci = dot(&q[i * m..(i + 1) * m], a);
        }
        for i in (f + 1..m).rev() {
            let (c, s) = givens(col[i - 1], col[i]);
            col[i - 1] = c * col[i - 1] + s * col[i];
            col[i] = 0.0;
            let (left, right) = q.split_at_mut(i * m);
            rotate(&mut left[(i - 1) * m..], &mut right[..m], c, s);
        }
        self.columns.push(column);
        true
    }

    /// Removes R's column `k` (of A's column `columns[k]`).
    pub fn remove(&mut self, k: usize) {
        let m = self.m;
        self.columns.remove(k);
        let left = self.columns.len();
        self.r.copy_within((k + 1) * m..(left + 1) * m, k * m);
        // Column j (from k on) has one entry below the diagonal, at j + 1.
        for j in k..left {
            let (c, s) = givens(self.r[j * m + j], self.r[j * m + j + 1]);
            for l in j..left {
                let (a, b) = (self.r[l * m + j], self.r[l * m + j + 1]);
                self.r[l * m + j] = c * a + s * b;
                self.r[l * m + j + 1] = c * b - s * a;
            }
            let (left, right) = self.q.split_at_mut((j + 1) * m);
            rotate(&mut left[j * m..], &mut right[..m], c, s);
        }
    }

    /// Is R's condition estimate within what counts as full rank?
    pub fn full_rank(&mut self) -> bool {
        let (m, f) = (self.m, self.columns.len());
        // R column-major is Rᵀ row-major: LINPACK's estimate on Rᵀ, whose
        // entries below the diagonal are R's columns above it.
        let (mut norm, mut inverse_norm) = (0.0f64, 0.0f64);
        let y = &mut self.work[..f];
        for k in 0..f {
            let row = &self.r[k * m..k * m + k + 1];
            if row[k] == 0.0 {
                return false;
            }
            norm = norm.max(row.iter().map(|v| v.abs()).sum());
            let s = dot(&row[..k], &y[..k]);
            let e = if s > 0.0 { -1.0 } else { 1.0 };
            y[k] = (e - s) / row[k];
            inverse_norm = inverse_norm.max(y[k].abs());
        }
        norm * inverse_norm <= FULL_RANK
    }

    /// y = R⁻¹ (Qᵀ r)[..f], the least squares of A_F y ≈ r (r of length m,
    /// y of f).
    pub fn solve(&self, rhs: &[f64], y: &mut [f64]) {
        let (m, f) = (self.m, self.columns.len());
        for (i, yi) in y[..f].iter_mut().enumerate() {
            *yi = dot(&self.q[i * m..(i + 1) * m], &rhs[..m]);
        }
        for i in (0..f).rev() {
            let s: f64 = (i + 1..f).map(|j| self.r[j * m + i] * y[j]).sum();
            y[i] = (y[i] - s) / self.r[i * m + i];
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector};

    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// The least squares of A's columns `cols` for r, by nalgebra's SVD.
    fn least_squares(a: &DMatrix<f64>, cols: &[usize], r: &DVector<f64>) -> DVector<f64> {
        let af = DMatrix::from_fn(a.nrows(), cols.len(), |i, j| a[(i, cols[j])]);
        af.svd(true, true).solve(r, 1e-14).unwrap()
    }

    #[test]
    fn joins_and_leaves_give_the_least_squares_of_the_columns_there() {
        let mut seed = 5;
        let (m, n) = (7, 12);
        let a = DMatrix::from_fn(m, n, |_, _| lcg(&mut seed));
        let r = DVector::from_fn(m, |_, _| lcg(&mut seed));
        let mut qr = ColumnQr::new(m, n);
        qr.clear(m);
        // Joins up to m columns (the m + 1st is refused), then leaves from
        // the front, the middle and the back, then joins again.
        let mut changes: Vec<(bool, usize)> = (0..8).map(|c| (true, c)).collect();
        changes.extend([(false, 0), (false, 3), (false, 4), (true, 9), (true, 11), (false, 1), (true, 2)]);
        for (join, c) in changes {
            if join {
                let column: Vec<f64> = a.column(c).iter().copied().collect();
                let room = qr.columns.len() < m;
                assert_eq!(qr.insert(&column, c), room, "join {c}");
            } else {
                qr.remove(c);
            }
            let cols = qr.columns.clone();
            let mut y = vec![0.0; cols.len()];
            qr.solve(r.as_slice(), &mut y);
            let want = least_squares(&a, &cols, &r);
            for (got, want) in y.iter().zip(want.iter()) {
                assert!((got - want).abs() <= 1e-12, "columns {cols:?}: {got} vs {want}");
            }
            assert!(qr.full_rank());
            // Q stays orthogonal.
            let q = DMatrix::from_column_slice(m, m, &qr.q[..m * m]);
            assert!((q.transpose() * &q - DMatrix::identity(m, m)).amax() <= 1e-14);
        }
    }

    /// R (n × n) with 1 on the diagonal and `above(i, j)` above it, by its
    /// columns from Q = I (which they leave as it is).
    fn triangle(n: usize, above: impl Fn(usize, usize) -> f64) -> ColumnQr {
        let mut qr = ColumnQr::new(n, n);
        qr.clear(n);
        for j in 0..n {
            let column: Vec<f64> = (0..n)
                .map(|i| {
                    if i == j {
                        1.0
                    } else if i < j {
                        above(i, j)
                    } else {
                        0.0
                    }
                })
                .collect();
            qr.insert(&column, j);
        }
        qr
    }

    #[test]
    fn the_condition_estimate_follows_the_growth_of_the_inverse() {
        // R = I − strictly upper ones has cond₁ = n 2^(n−1) (2e8 at n = 24);
        // with the signs alternating, D R D (D = diag(±1)), the same. The
        // estimate finds it only by choosing each e_k = ±1 against the sum
        // so far: e_k = 1 throughout gives 6.7e7 on the second, e_k = −1
        // where s = 0 (not s > 0) or (e + s) for (e − s) give 24 on the
        // first. At n = 22 the same matrices are within 1e8 (4.6e7).
        let minus = |_: usize, _: usize| -1.0;
        let alternating = |i: usize, j: usize| if (i + j) % 2 == 0 { -1.0 } else { 1.0 };
        assert!(!triangle(24, minus).full_rank());
        assert!(!triangle(24, alternating).full_rank());
        assert!(triangle(22, minus).full_rank());
        assert!(triangle(22, alternating).full_rank());
    }

    #[test]
    #[should_panic(expected = "more rows than set up for")]
    fn more_rows_than_set_up_for_are_refused() {
        ColumnQr::new(3, 3).clear(4);
    }

    #[test]
    fn a_column_in_the_span_of_the_others_is_not_of_full_rank() {
        let mut seed = 9;
        let m = 6;
        let a = DMatrix::from_fn(m, 3, |_, _| lcg(&mut seed));
        let mut qr = ColumnQr::new(m, 4);
        qr.clear(m);
        for c in 0..3 {
            let column: Vec<f64> = a.column(c).iter().copied().collect();
            qr.insert(&column, c);
        }
        assert!(qr.full_rank());
        let sum: Vec<f64> = (0..m).map(|i| a[(i, 0)] - 2.0 * a[(i, 2)] + 1e-12 * a[(i, 1)]).collect();
        qr.insert(&sum, 3);
        assert!(!qr.full_rank());
    }
}
