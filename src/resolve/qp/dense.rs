//! Small dense factorisations for the active-set solver, on buffers sized
//! once at set-up: Householder reflectors that build an orthonormal basis
//! column by column (the working set's normals, with dependent ones
//! refused), and the complete orthogonal decomposition (column-pivoted QR,
//! then the trapezoid rotated to a triangle) that gives the minimum-norm
//! least-squares solution without the normal equations.
//!
//! Matrices are column-major with a fixed leading dimension.

/// A Householder reflector H = I − τ v vᵀ with v = (1, v[1..]) from
/// `x` (overwritten by v[1..]); returns (τ, β) with H x = β e₁.
fn reflector(x: &mut [f64]) -> (f64, f64) {
    let alpha = x[0];
    let tail2 = dot(&x[1..], &x[1..]);
    if tail2 == 0.0 {
        return (0.0, alpha);
    }
    // (|x| without hypot's overflow guard, which the sum of squares of the
    // tail does not have either: the matrices here are far from overflow.)
    let beta = -alpha.signum() * (alpha * alpha + tail2).sqrt();
    let scale = 1.0 / (alpha - beta);
    for v in &mut x[1..] {
        *v *= scale;
    }
    ((beta - alpha) / beta, beta)
}

/// The rows of a column from its first non-zero to its last, [first,
/// last); (0, 0) for a zero column. Outside them every entry is zero. (A
/// NaN is not zero: it lands inside.)
pub(crate) fn nonzero_rows(column: &[f64]) -> (usize, usize) {
    match column.iter().position(|&v| v != 0.0) {
        Some(first) => (first, column.iter().rposition(|&v| v != 0.0).map_or(first, |last| last + 1)),
        None => (0, 0),
    }
}

/// aᵀ b, in four independent sums so that the products pipeline.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (a4, b4) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = a4.remainder().iter().zip(b4.remainder()).map(|(x, y)| x * y).sum();
    let mut sums = [0.0; 4];
    for (x, y) in a4.zip(b4) {
        for k in 0..4 {
            sums[k] += x[k] * y[k];
        }
    }
    (sums[0] + sums[1]) + (sums[2] + sums[3]) + tail
}

/// An estimate of cond∞ of the factor on rows start..end, |L|∞ |L⁻¹|∞,
/// which is the condition number of its rows of A to a factor of their
/// count: L y = e with each e_i = ±1 chosen to make y grow (LINPACK's
/// estimator), |L⁻¹|∞ ≥ |y|∞. `y` is scratch.
pub(crate) fn condition(l: &[f64], stride: usize, start: usize, end: usize, inverse: &[f64], y: &mut [f64]) -> f64 {
    let (mut norm, mut inverse_norm) = (0.0f64, 0.0f64);
    let y = &mut y[start..end];
    for (k, i) in (start..end).enumerate() {
        let row = &l[i * stride + start..i * stride + i + 1];
        norm = norm.max(row.iter().map(|v| v.abs()).sum());
        let s = dot(&row[..k], &y[..k]);
        let e = if s > 0.0 { -1.0 } else { 1.0 };
        y[k] = (e - s) * inverse[i];
        inverse_norm = inverse_norm.max(y[k].abs());
    }
    norm * inverse_norm
}

/// y ← (I − τ v vᵀ) y for v = (1, tail).
#[inline]
fn apply(tau: f64, tail: &[f64], y: &mut [f64]) {
    if tau == 0.0 {
        return;
    }
    let dot = y[0] + dot(tail, &y[1..]);
    let s = tau * dot;
    y[0] -= s;
    for (yi, vi) in y[1..].iter_mut().zip(tail) {
        *yi -= s * vi;
    }
}

/// An orthogonal basis Q of R^dim whose first k columns span the columns
/// m₀ … m_{k−1} given so far (the working set's normals): [m₀ … m_{k−1}] =
/// Q[:, ..k] R with R upper triangular, and the last dim − k columns the
/// directions they leave free. Kept explicitly and updated in place: a
/// column joins by one Householder reflector on the free part, a column
/// leaves by Givens rotations that close the gap in R, each O(dim²). The
/// same right-hand transforms are applied to an attached matrix (B Q, the
/// level's rows in this basis). A column that lies (to a relative
/// tolerance) in the span of those before it is refused, so R stays well
/// conditioned.
pub(crate) struct FaceBasis {
    dim: usize,
    k: usize,
    /// Q, column-major, dim × dim (leading dimension `cap`).
    q: Vec<f64>,
    /// R, column-major, k × k (leading dimension `cap`).
    r: Vec<f64>,
    /// |m_i| of each column.
    norms: Vec<f64>,
    /// The attached matrix, row-major, `rows` × dim (row stride `cap`).
    attached: Vec<f64>,
    rows: usize,
    cap: usize,
    scratch: Vec<f64>,
    /// The column being pushed, in Q's coordinates.
    pushed: Vec<f64>,
}

impl FaceBasis {
    /// Room for dimension up to `dim` and an attached matrix of up to
    /// `rows` rows.
    pub fn new(dim: usize, rows: usize) -> Self {
        let cap = dim.max(1);
        Self {
            dim: 0,
            k: 0,
            q: vec![0.0; cap * cap],
            r: vec![0.0; cap * cap],
            norms: vec![0.0; cap],
            attached: vec![0.0; rows.max(1) * cap],
            rows: 0,
            cap,
            scratch: vec![0.0; cap],
            pushed: vec![0.0; cap],
        }
    }

    /// Starts again in dimension `dim` with no column: Q = I, and the
    /// attached matrix `rows` × dim from `fill(i, l)`.
    pub fn reset(&mut self, dim: usize, rows: usize, fill: impl Fn(usize, usize) -> f64) {
        assert!(dim <= self.cap && rows * self.cap <= self.attached.len(), "beyond the set-up size");
        let cap = self.cap;
        self.dim = dim;
        self.k = 0;
        self.rows = rows;
        for c in 0..dim {
            self.q[c * cap..c * cap + dim].fill(0.0);
            self.q[c * cap + c] = 1.0;
        }
        for i in 0..rows {
            for l in 0..dim {
                self.attached[i * cap + l] = fill(i, l);
            }
        }
    }

    /// Columns accepted so far.
    pub fn rank(&self) -> usize {
        self.k
    }

    /// |m_i| of accepted column i.
    pub fn norm(&self, i: usize) -> f64 {
        self.norms[i]
    }

    /// Entry (i, l) of the attached matrix in the current basis.
    #[inline]
    pub fn attached(&self, i: usize, l: usize) -> f64 {
        self.attached[i * self.cap + l]
    }

    /// y ← Qᵀ y.
    pub fn apply_qt(&mut self, y: &mut [f64]) {
        let (dim, cap) = (self.dim, self.cap);
        for c in 0..dim {
            self.scratch[c] = dot(&self.q[c * cap..c * cap + dim], &y[..dim]);
        }
        y[..dim].copy_from_slice(&self.scratch[..dim]);
    }

    /// out ← Q[:, k..] u, the free directions combined.
    pub fn free_combination(&self, u: &[f64], out: &mut [f64]) {
        let (dim, cap, k) = (self.dim, self.cap, self.k);
        out[..dim].fill(0.0);
        for (c, &uc) in u.iter().enumerate().take(dim - k) {
            let col = &self.q[(k + c) * cap..(k + c) * cap + dim];
            for (o, qc) in out.iter_mut().zip(col) {
                *o += qc * uc;
            }
        }
    }

    /// Offers column `m` (length dim): accepted (true) unless its part
    /// outside the span of the accepted columns is at most `tol` · |m|, or no
    /// direction is left.
    pub fn push(&mut self, m: &[f64], tol: f64) -> bool {
        let (dim, k, cap) = (self.dim, self.k, self.cap);
        let norm = m[..dim].iter().map(|v| v * v).sum::<f64>().sqrt();
        if k == dim || norm == 0.0 {
            return false;
        }
        let mut y = std::mem::take(&mut self.pushed);
        y[..dim].copy_from_slice(&m[..dim]);
        self.apply_qt(&mut y);
        let outside = y[k..dim].iter().map(|v| v * v).sum::<f64>().sqrt();
        if outside <= tol * norm {
            self.pushed = y;
            return false;
        }
        let (tau, beta) = reflector(&mut y[k..dim]);
        // Q[:, k..] ← Q[:, k..] H and the attached rows alike: each row of
        // Q (and of the attached matrix) times H.
        let tail = &y[k + 1..dim];
        if tau != 0.0 {
            // s = Q[:, k..] v, then Q[:, k..] −= τ s vᵀ, column by column.
            let s = &mut self.scratch[..dim];
            s.copy_from_slice(&self.q[k * cap..k * cap + dim]);
            for (c, &vc) in tail.iter().enumerate() {
                let column = &self.q[(k + 1 + c) * cap..(k + 1 + c) * cap + dim];
                for (si, qi) in s.iter_mut().zip(column) {
                    *si += vc * qi;
                }
            }
            for (c, vc) in std::iter::once(&1.0).chain(tail).enumerate() {
                let column = &mut self.q[(k + c) * cap..(k + c) * cap + dim];
                for (qi, si) in column.iter_mut().zip(s.iter()) {
                    *qi -= tau * vc * si;
                }
            }
            for i in 0..self.rows {
                let row = &mut self.attached[i * cap + k..i * cap + dim];
                apply(tau, tail, row);
            }
        }
        self.r[k * cap..k * cap + k].copy_from_slice(&y[..k]);
        self.r[k * cap + k] = beta;
        self.norms[k] = norm;
        self.k += 1;
        self.pushed = y;
        true
    }

    /// Removes accepted column `w`: the columns after it move down one, and
    /// Givens rotations restore R's triangle, Q's and the attached matrix's
    /// columns w..k turning with them.
    pub fn remove(&mut self, w: usize) {
        let (dim, k, cap) = (self.dim, self.k, self.cap);
        assert!(w < k, "no column {w}");
        for c in w..k - 1 {
            for i in 0..=c + 1 {
                self.r[c * cap + i] = self.r[(c + 1) * cap + i];
            }
            self.norms[c] = self.norms[c + 1];
        }
        // R is upper Hessenberg from column w: rotate rows (i, i + 1) to zero
        // R[i + 1, i].
        for i in w..k - 1 {
            let (a, b) = (self.r[i * cap + i], self.r[i * cap + i + 1]);
            let h = libm::hypot(a, b);
            if h == 0.0 {
                continue;
            }
            let (c, s) = (a / h, b / h);
            for col in i..k - 1 {
                let (x, y) = (self.r[col * cap + i], self.r[col * cap + i + 1]);
                self.r[col * cap + i] = c * x + s * y;
                self.r[col * cap + i + 1] = -s * x + c * y;
            }
            // Q's columns i and i + 1 turn the same way (R's rows are Qᵀ's).
            for row in 0..dim {
                let (x, y) = (self.q[i * cap + row], self.q[(i + 1) * cap + row]);
                self.q[i * cap + row] = c * x + s * y;
                self.q[(i + 1) * cap + row] = -s * x + c * y;
            }
            for row in 0..self.rows {
                let (x, y) = (self.attached[row * cap + i], self.attached[row * cap + i + 1]);
                self.attached[row * cap + i] = c * x + s * y;
                self.attached[row * cap + i + 1] = -s * x + c * y;
            }
        }
        self.k -= 1;
    }

    /// The condition estimate of R (`condition` on Rᵀ, whose rows are R's
    /// columns): how far from dependent the accepted columns are together.
    pub fn condition(&mut self) -> f64 {
        let (k, cap) = (self.k, self.cap);
        for i in 0..k {
            self.pushed[i] = 1.0 / self.r[i * cap + i];
        }
        condition(&self.r, cap, 0, k, &self.pushed, &mut self.scratch)
    }

    /// Solves R μ = y[..k] in place (the first k entries of `y`).
    pub fn solve_r(&self, y: &mut [f64]) {
        let cap = self.cap;
        for i in (0..self.k).rev() {
            let s: f64 = (i + 1..self.k).map(|j| self.r[j * cap + i] * y[j]).sum();
            y[i] = (y[i] - s) / self.r[i * cap + i];
        }
    }
}

/// A downdated squared column norm below this fraction of its last
/// computed value has lost half its digits: it is computed again.
const DOWNDATE: f64 = 1.5e-8;

/// Minimum-norm least squares min |C u − r| (then min |u|), and the null
/// space of C, for C of up to `rows` × `cols`, by a complete orthogonal
/// decomposition: C P = Q R with column pivoting, rank k where |R_ii| >
/// rcond |R_00|, then [R₁₁ R₁₂] = [T 0] Zᵀ by reflectors from the right.
pub(crate) struct MinNormLeastSquares {
    ld: usize,
    /// C, overwritten by the factors.
    pub c: Vec<f64>,
    perm: Vec<usize>,
    tau_q: Vec<f64>,
    tau_z: Vec<f64>,
    /// Each column's squared norm below the rows factored so far, and at
    /// its last computation.
    norms: Vec<f64>,
    first_norms: Vec<f64>,
    y: Vec<f64>,
    /// T's diagonal.
    w: Vec<f64>,
    column: Vec<f64>,
    /// The null space's rows while it is built (row-major).
    block: Vec<f64>,
    /// The factored shape and rank.
    shape: (usize, usize, usize),
}

impl MinNormLeastSquares {
    pub fn new(rows: usize, cols: usize) -> Self {
        let (rows, cols) = (rows.max(1), cols.max(1));
        Self {
            ld: rows,
            c: vec![0.0; rows * cols],
            perm: vec![0; cols],
            tau_q: vec![0.0; cols.min(rows)],
            tau_z: vec![0.0; cols.min(rows)],
            norms: vec![0.0; cols],
            first_norms: vec![0.0; cols],
            y: vec![0.0; rows.max(cols)],
            w: vec![0.0; cols],
            column: vec![0.0; rows.max(cols)],
            block: vec![0.0; cols * cols],
            shape: (0, 0, 0),
        }
    }

    /// Entry (i, j) of C.
    #[inline]
    pub fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        &mut self.c[i + j * self.ld]
    }

    /// C's rows × cols as a faer view, to write it by a matrix product.
    pub fn view_mut(&mut self, rows: usize, cols: usize) -> faer::MatMut<'_, f64> {
        let ld = self.ld;
        faer::MatMut::from_column_major_slice_with_stride_mut(&mut self.c[..ld * cols], rows, cols, ld)
    }

    /// Solves for the C written into rows × cols of [`at`](Self::at) and
    /// `rhs` (length rows); u (length cols) receives the solution. Returns
    /// the rank. C is destroyed. C is cut from a matrix of size `scale`:
    /// pivots below rcond · max(|R_00|, scale) count as zero, so a C that
    /// is rounding residue alone (all of it far below `scale`) has rank 0,
    /// not the rank of its noise.
    pub fn solve(&mut self, rows: usize, cols: usize, rhs: &[f64], rcond: f64, scale: f64, u: &mut [f64]) -> usize {
        let rank = self.factor_at_scale(rows, cols, rcond, scale);
        self.solve_factored(rhs, u);
        rank
    }

    /// Factors the C written into rows × cols; returns its rank.
    pub fn factor(&mut self, rows: usize, cols: usize, rcond: f64) -> usize {
        self.factor_at_scale(rows, cols, rcond, 0.0)
    }

    fn factor_at_scale(&mut self, rows: usize, cols: usize, rcond: f64, scale: f64) -> usize {
        let ld = self.ld;
        assert!(rows <= ld && cols <= self.perm.len(), "C beyond the set-up size");
        for j in 0..cols {
            self.perm[j] = j;
        }
        let steps = rows.min(cols);
        let squares = |c: &[f64], i: usize, j: usize| dot(&c[i + j * ld..rows + j * ld], &c[i + j * ld..rows + j * ld]);
        for j in 0..cols {
            self.norms[j] = squares(&self.c, 0, j);
            self.first_norms[j] = self.norms[j];
        }
        // Householder QR with column pivoting (largest remaining norm first;
        // the norms downdated row by row, recomputed where cancellation
        // would leave too few digits, as LAPACK's dgeqp3 does).
        let mut k = 0;
        let mut r00 = 0.0;
        for i in 0..steps {
            if i > 0 {
                for j in i..cols {
                    let r = self.c[i - 1 + j * ld];
                    self.norms[j] -= r * r;
                    if self.norms[j] <= DOWNDATE * self.first_norms[j] {
                        self.norms[j] = squares(&self.c, i, j);
                        self.first_norms[j] = self.norms[j];
                    }
                }
            }
            let best = (i..cols).max_by(|&a, &b| self.norms[a].total_cmp(&self.norms[b])).unwrap_or(i);
            if best != i {
                for r in 0..rows {
                    self.c.swap(r + i * ld, r + best * ld);
                }
                self.perm.swap(i, best);
                self.norms.swap(i, best);
                self.first_norms.swap(i, best);
            }
            // The rank decision on the column's own norm, not a downdated one.
            let norm = squares(&self.c, i, i).sqrt();
            if i == 0 {
                r00 = norm.max(scale);
            }
            if !(norm > rcond * r00 && norm > 0.0) {
                break;
            }
            let (tau, beta) = reflector(&mut self.c[i + i * ld..rows + i * ld]);
            self.tau_q[i] = tau;
            let (pivot, rest) = self.c[i * ld..cols * ld].split_at_mut(ld);
            let v = &pivot[i + 1..rows];
            for column in rest.chunks_exact_mut(ld) {
                apply(tau, v, &mut column[i..rows]);
            }
            self.w[i] = beta; // R_ii; the column keeps v's tail below it
            k = i + 1;
        }
        // [R₁₁ R₁₂] → [T 0] by reflectors from the right, row by row from the
        // bottom: row i's reflector mixes column i with columns k..cols.
        let extra = cols - k;
        if extra > 0 {
            for i in (0..k).rev() {
                let x = &mut self.column[..=extra];
                x[0] = self.w[i];
                for e in 0..extra {
                    x[1 + e] = self.c[i + (k + e) * ld];
                }
                let (tau, beta) = reflector(x);
                self.tau_z[i] = tau;
                self.w[i] = beta;
                for e in 0..extra {
                    self.c[i + (k + e) * ld] = x[1 + e];
                }
                // Rows above i, the same columns, by whole column pieces:
                // s = C[..i, i] + Σ_e v_e C[..i, k + e], then each column
                // loses its share of τ s.
                let s = &mut self.y[..i];
                s.copy_from_slice(&self.c[i * ld..i * ld + i]);
                for (e, &ve) in x[1..].iter().enumerate() {
                    let col = &self.c[(k + e) * ld..(k + e) * ld + i];
                    for (sr, cr) in s.iter_mut().zip(col) {
                        *sr += ve * cr;
                    }
                }
                for sr in s.iter_mut() {
                    *sr *= tau;
                }
                for (cr, sr) in self.c[i * ld..i * ld + i].iter_mut().zip(s.iter()) {
                    *cr -= sr;
                }
                for (e, &ve) in x[1..].iter().enumerate() {
                    let col = &mut self.c[(k + e) * ld..(k + e) * ld + i];
                    for (cr, sr) in col.iter_mut().zip(s.iter()) {
                        *cr -= sr * ve;
                    }
                }
            }
        }
        self.shape = (rows, cols, k);
        k
    }

    /// t ← Z t in the pivoted coordinates: the row reflectors in reverse
    /// order of their making.
    fn apply_z(&self, t: &mut [f64]) {
        let (_, cols, k) = self.shape;
        let (ld, extra) = (self.ld, cols - k);
        if extra == 0 {
            return;
        }
        for i in 0..k {
            if self.tau_z[i] == 0.0 {
                continue;
            }
            let mut dot = t[i];
            for e in 0..extra {
                dot += self.c[i + (k + e) * ld] * t[k + e];
            }
            let s = self.tau_z[i] * dot;
            t[i] -= s;
            for e in 0..extra {
                t[k + e] -= s * self.c[i + (k + e) * ld];
            }
        }
    }

    /// The minimum-norm least squares of the factored C for `rhs`, into `u`.
    pub fn solve_factored(&mut self, rhs: &[f64], u: &mut [f64]) {
        let (rows, cols, k) = self.shape;
        let ld = self.ld;
        u[..cols].fill(0.0);
        if k == 0 {
            return;
        }
        // y = Qᵀ rhs, first k entries.
        self.y[..rows].copy_from_slice(&rhs[..rows]);
        for i in 0..k {
            apply(self.tau_q[i], &self.c[i + 1 + i * ld..rows + i * ld], &mut self.y[i..rows]);
        }
        // T t = y[..k], T upper triangular with diagonal w.
        let mut t = std::mem::take(&mut self.column);
        t[..cols].fill(0.0);
        for i in (0..k).rev() {
            let s: f64 = (i + 1..k).map(|j| self.c[i + j * ld] * t[j]).sum();
            t[i] = (self.y[i] - s) / self.w[i];
        }
        self.apply_z(&mut t);
        for j in 0..cols {
            u[self.perm[j]] = t[j];
        }
        self.column = t;
    }

    /// An orthonormal basis of the factored C's null space into the first
    /// cols − rank columns of `out` (cols rows): Z [0; I] unpermuted, each
    /// row reflector applied to the whole block at once (its rows are
    /// contiguous in `block`).
    pub fn null_space(&mut self, mut out: faer::MatMut<'_, f64>) {
        let (_, cols, k) = self.shape;
        let (ld, extra) = (self.ld, cols - k);
        // Row-major cols × extra: rows 0..k start at zero, rows k.. at I.
        let block = &mut self.block[..cols * extra];
        block.fill(0.0);
        for e in 0..extra {
            block[(k + e) * extra + e] = 1.0;
        }
        let v = &mut self.column;
        for i in 0..k {
            let tau = self.tau_z[i];
            if tau == 0.0 {
                continue;
            }
            for (e, ve) in v[..extra].iter_mut().enumerate() {
                *ve = self.c[i + (k + e) * ld];
            }
            // s = vᵀ N over the rows i and k.., then N −= τ v s.
            let (head, tail) = block.split_at_mut(k * extra);
            let row_i = &mut head[i * extra..(i + 1) * extra];
            let s = &mut self.y[..extra];
            s.copy_from_slice(row_i);
            for (e, ve) in v[..extra].iter().enumerate() {
                let row = &tail[e * extra..(e + 1) * extra];
                for (sc, rc) in s.iter_mut().zip(row) {
                    *sc += ve * rc;
                }
            }
            for (r, sc) in row_i.iter_mut().zip(s.iter()) {
                *r -= tau * sc;
            }
            for (e, ve) in v[..extra].iter().enumerate() {
                let row = &mut tail[e * extra..(e + 1) * extra];
                for (rc, sc) in row.iter_mut().zip(s.iter()) {
                    *rc -= tau * ve * sc;
                }
            }
        }
        for j in 0..cols {
            let row = &block[j * extra..(j + 1) * extra];
            for (c, &b) in row.iter().enumerate() {
                out[(self.perm[j], c)] = b;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// The regression of a campaign's failed step: on a face where the
    /// level had no reach left, C was rounding residue (2.7e-129) and, its
    /// rank judged against itself, gave a step of 1e124.
    #[test]
    fn rounding_residue_has_rank_zero_at_the_scale_of_its_matrix() {
        let mut solver = MinNormLeastSquares::new(2, 2);
        let write = |solver: &mut MinNormLeastSquares| {
            *solver.at(0, 0) = 0.0;
            *solver.at(1, 0) = -2.7e-129;
            *solver.at(0, 1) = 0.0;
            *solver.at(1, 1) = 0.0;
        };
        let (rhs, mut u) = ([-1e-4, -1e-4], [f64::NAN; 2]);
        write(&mut solver);
        assert_eq!(solver.solve(2, 2, &rhs, 1e-9, 1.0, &mut u), 0);
        assert_eq!(u, [0.0, 0.0]);
        // Judged against itself, the same C has rank 1.
        write(&mut solver);
        assert_eq!(solver.solve(2, 2, &rhs, 1e-9, 0.0, &mut u), 1);
        assert!(u[0].abs() > 1e100);
    }

    /// A rows × cols matrix of the given rank (a product of random factors)
    /// and an orthonormal basis of its row space.
    fn random_with_rows(rows: usize, cols: usize, rank: usize, seed: &mut u64) -> (DMatrix<f64>, DMatrix<f64>) {
        let a = DMatrix::from_fn(rows, rank, |_, _| lcg(seed));
        let b = DMatrix::from_fn(rank, cols, |_, _| lcg(seed));
        (a * &b, b.transpose().qr().q())
    }

    fn random(rows: usize, cols: usize, rank: usize, seed: &mut u64) -> DMatrix<f64> {
        random_with_rows(rows, cols, rank, seed).0
    }

    #[test]
    fn least_squares_is_the_minimum_norm_solution_at_every_shape_and_rank() {
        let mut seed = 7;
        let mut solver = MinNormLeastSquares::new(12, 16);
        for (rows, cols) in [(12, 16), (6, 6), (12, 5), (3, 16), (1, 1), (7, 12), (5, 16), (4, 9)] {
            for rank in 0..=rows.min(cols) {
                let (c, row_space) = random_with_rows(rows, cols, rank, &mut seed);
                let rhs: Vec<f64> = (0..rows).map(|_| lcg(&mut seed)).collect();
                for i in 0..rows {
                    for j in 0..cols {
                        *solver.at(i, j) = c[(i, j)];
                    }
                }
                let mut u = vec![0.0; cols];
                let k = solver.solve(rows, cols, &rhs, 1e-10, 0.0, &mut u);
                assert_eq!(k, rank, "{rows}×{cols} of rank {rank}");
                // The minimum-norm least squares: the gradient Cᵀ(C u − r)
                // vanishes and u lies in C's row space.
                let (uv, r) = (DMatrix::from_column_slice(cols, 1, &u), DMatrix::from_column_slice(rows, 1, &rhs));
                let gradient = c.transpose() * (&c * &uv - &r);
                let size = c.norm() * (c.norm() * uv.norm() + r.norm());
                assert!(gradient.norm() <= 1e-12 * size.max(1e-300), "{rows}×{cols} rank {rank}: gradient {gradient}");
                let outside = &uv - &row_space * (row_space.transpose() * &uv);
                assert!(
                    outside.norm() <= 1e-10 * uv.norm().max(1.0),
                    "{rows}×{cols} rank {rank}: {:e} off the row space",
                    outside.norm()
                );
            }
        }
    }

    #[test]
    fn the_face_basis_spans_its_columns_through_joins_and_removals() {
        let mut seed = 3;
        let (dim, rows) = (9, 4);
        let b = DMatrix::from_fn(rows, dim, |_, _| lcg(&mut seed));
        let mut face = FaceBasis::new(dim, rows);
        face.reset(dim, rows, |i, l| b[(i, l)]);
        let cols = random(dim, 5, 5, &mut seed);
        let mut held: Vec<usize> = Vec::new();
        let check = |face: &mut FaceBasis, held: &[usize]| {
            let k = face.rank();
            assert_eq!(k, held.len());
            let mut q = DMatrix::zeros(dim, dim);
            for c in 0..dim {
                let mut e = vec![0.0; dim];
                e[c] = 1.0;
                face.apply_qt(&mut e);
                q.set_row(c, &nalgebra::RowDVector::from_row_slice(&e));
            }
            assert!((q.transpose() * &q - DMatrix::identity(dim, dim)).amax() < 1e-13, "Q orthogonal");
            // The held columns lie in Q's first k columns: Qᵀ m has nothing below k.
            for (i, &c) in held.iter().enumerate() {
                let mut y: Vec<f64> = cols.column(c).iter().copied().collect();
                face.apply_qt(&mut y);
                assert!(y[k..].iter().all(|v| v.abs() < 1e-12), "column {c} outside the span");
                // R solves: the first k entries are R's column i.
                let mut mu = vec![0.0; dim];
                mu[..k].copy_from_slice(&y[..k]);
                face.solve_r(&mut mu);
                for (j, m) in mu[..k].iter().enumerate() {
                    assert!((m - f64::from(u8::from(i == j))).abs() < 1e-11, "R column {i}: {mu:?}");
                }
            }
            // The attached matrix is B Q.
            let bq = &b * &q;
            for i in 0..rows {
                for l in 0..dim {
                    assert!((face.attached(i, l) - bq[(i, l)]).abs() < 1e-12);
                }
            }
        };
        for c in 0..4 {
            assert!(face.push(cols.column(c).as_slice(), 1e-9));
            held.push(c);
            check(&mut face, &held);
        }
        // A combination of two held columns is refused.
        let combo: Vec<f64> = (0..dim).map(|i| 2.0 * cols[(i, 0)] - cols[(i, 2)]).collect();
        assert!(!face.push(&combo, 1e-9));
        for w in [1, 0, 1] {
            face.remove(w);
            held.remove(w);
            check(&mut face, &held);
            assert!(face.push(cols.column(4).as_slice(), 1e-9) || held.contains(&4));
            if !held.contains(&4) {
                held.push(4);
            }
            check(&mut face, &held);
        }
    }

    #[test]
    fn a_column_nearly_along_the_first_axis_is_reflected_without_cancellation() {
        // [2 0; 2e-9 1] x = (2, 1), x = (1, 1 − 2e-9): the first pivot's
        // reflector of (2, 2e-9) must take β of the sign opposite to 2, else
        // α − β = 2 − √(4 + 4e-18) is 0 and the 2e-9 is lost.
        let mut solver = MinNormLeastSquares::new(2, 2);
        for (i, j, v) in [(0, 0, 2.0), (1, 0, 2e-9), (0, 1, 0.0), (1, 1, 1.0)] {
            *solver.at(i, j) = v;
        }
        let mut x = [0.0; 2];
        assert_eq!(solver.solve(2, 2, &[2.0, 1.0], 1e-12, 0.0, &mut x), 2);
        assert!((x[0] - 1.0).abs() <= 1e-15 && (x[1] - (1.0 - 2e-9)).abs() <= 1e-15, "{x:?}");
    }

    #[test]
    fn a_pivot_of_exactly_rcond_times_the_first_counts_as_zero() {
        // diag(1, 0.5): rank 2 where |R_11| = 0.5 > rcond |R_00|, 1 at rcond = 0.5.
        let mut solver = MinNormLeastSquares::new(2, 2);
        for (rcond, rank) in [(0.25, 2), (0.5, 1)] {
            for (i, j, v) in [(0, 0, 1.0), (1, 0, 0.0), (0, 1, 0.0), (1, 1, 0.5)] {
                *solver.at(i, j) = v;
            }
            assert_eq!(solver.factor(2, 2, rcond), rank, "rcond {rcond}");
        }
    }

    #[test]
    fn each_pivot_is_the_largest_column_left_though_most_of_its_norm_is_gone() {
        // Four columns 1e6 (1 + k/8) u + 1e-4 v_k, nearly parallel, and one
        // 1e-3 w. After the first pivot the other three keep 1e-4 of their
        // 1e6, below the rounding of a downdated square (ε 1e12 ≈ 1e-4): it
        // is computed again, and w comes next. Column pivoting's property,
        // |R_ii| ≥ |R_{i.., j}| for every later j, then holds at each step
        // (R has absolute errors ≈ ε 1e6 = 2e-10).
        let mut seed = 41;
        let (rows, cols) = (8, 5);
        let u = DMatrix::from_fn(rows, 1, |_, _| lcg(&mut seed));
        let c = DMatrix::from_fn(rows, cols, |_, _| lcg(&mut seed));
        let c = DMatrix::from_fn(rows, cols, |i, j| match j {
            4 => 1e-3 * c[(i, j)],
            _ => 1e6 * (1.0 + j as f64 / 8.0) * u[i] + 1e-4 * c[(i, j)],
        });
        let mut solver = MinNormLeastSquares::new(rows, cols);
        solver.view_mut(rows, cols).copy_from(faer::Mat::from_fn(rows, cols, |i, j| c[(i, j)]));
        assert_eq!(solver.factor(rows, cols, 1e-12), cols);
        // Full column rank: no reflector from the right, R is in place.
        let r = |i: usize, j: usize| if i == j { solver.w[i] } else { solver.c[i + j * rows] };
        for i in 0..cols {
            for j in i + 1..cols {
                let (left, pivot) = ((i..=j).map(|l| r(l, j).powi(2)).sum::<f64>().sqrt(), r(i, i).abs());
                assert!(left <= pivot + 1e-8, "step {i}: column {j} keeps {left:e} > |R_ii| = {pivot:e}");
            }
        }
    }

    /// The least squares of A's columns `cols` for r, by nalgebra's SVD.
    fn least_squares(a: &DMatrix<f64>, cols: &[usize], r: &DVector<f64>) -> DVector<f64> {
        let af = DMatrix::from_fn(a.nrows(), cols.len(), |i, j| a[(i, cols[j])]);
        af.svd(true, true).solve(r, 1e-14).unwrap()
    }

    #[test]
    fn a_basis_of_a_matrix_columns_gives_their_least_squares_through_joins_and_leaves() {
        // The active set's face of bounds: the basis of A's free columns,
        // y = R⁻¹ (Qᵀ r)[..k].
        let mut seed = 5;
        let (m, n) = (7, 12);
        let a = DMatrix::from_fn(m, n, |_, _| lcg(&mut seed));
        let r = DVector::from_fn(m, |_, _| lcg(&mut seed));
        let mut qr = FaceBasis::new(m, 0);
        qr.reset(m, 0, |_, _| 0.0);
        let mut cols: Vec<usize> = Vec::new();
        // Joins up to m columns (the m + 1st is refused), then leaves from
        // the front, the middle and the back, then joins again.
        let mut changes: Vec<(bool, usize)> = (0..8).map(|c| (true, c)).collect();
        changes.extend([(false, 0), (false, 3), (false, 4), (true, 9), (true, 11), (false, 1), (true, 2)]);
        for (join, c) in changes {
            if join {
                let column: Vec<f64> = a.column(c).iter().copied().collect();
                let room = cols.len() < m;
                assert_eq!(qr.push(&column, 1e-9), room, "join {c}");
                if room {
                    cols.push(c);
                }
            } else {
                qr.remove(c);
                cols.remove(c);
            }
            let mut y = r.as_slice().to_vec();
            qr.apply_qt(&mut y);
            qr.solve_r(&mut y);
            let want = least_squares(&a, &cols, &r);
            for (got, want) in y.iter().zip(want.iter()) {
                assert!((got - want).abs() <= 1e-12 * (1.0 + want.abs()), "columns {cols:?}: {got} vs {want}");
            }
            assert!(qr.condition() <= 1e8);
            // Q stays orthogonal.
            let q = DMatrix::from_column_slice(m, m, &qr.q[..m * m]);
            assert!((q.transpose() * &q - DMatrix::identity(m, m)).amax() <= 1e-14);
        }
    }

    /// R (n × n) with 1 on the diagonal and `above(i, j)` above it, by its
    /// columns from Q = I (which they leave as it is).
    fn triangle(n: usize, above: impl Fn(usize, usize) -> f64) -> FaceBasis {
        let mut qr = FaceBasis::new(n, 0);
        qr.reset(n, 0, |_, _| 0.0);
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
            assert!(qr.push(&column, 1e-9));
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
        assert!(triangle(24, minus).condition() > 1e8);
        assert!(triangle(24, alternating).condition() > 1e8);
        assert!(triangle(22, minus).condition() <= 1e8);
        assert!(triangle(22, alternating).condition() <= 1e8);
        // And it divides by R's diagonal: diag(1, 1e-9) has cond 1e9.
        let mut qr = FaceBasis::new(2, 0);
        qr.reset(2, 0, |_, _| 0.0);
        assert!(qr.push(&[1.0, 0.0], 1e-9) && qr.push(&[0.0, 1e-9], 1e-9));
        assert!((qr.condition() - 1e9).abs() <= 1.0, "{}", qr.condition());
    }

    #[test]
    #[should_panic(expected = "beyond the set-up size")]
    fn more_rows_than_set_up_for_are_refused() {
        FaceBasis::new(3, 0).reset(4, 0, |_, _| 0.0);
    }

    #[test]
    fn a_column_in_the_span_of_the_others_is_refused() {
        let mut seed = 9;
        let m = 6;
        let a = DMatrix::from_fn(m, 3, |_, _| lcg(&mut seed));
        let mut qr = FaceBasis::new(m, 0);
        qr.reset(m, 0, |_, _| 0.0);
        for c in 0..3 {
            let column: Vec<f64> = a.column(c).iter().copied().collect();
            assert!(qr.push(&column, 1e-9));
        }
        assert!(qr.condition() <= 1e8);
        let sum: Vec<f64> = (0..m).map(|i| a[(i, 0)] - 2.0 * a[(i, 2)] + 1e-12 * a[(i, 1)]).collect();
        assert!(!qr.push(&sum, 1e-9));
    }
}
