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
    let tail = x[1..].iter().map(|v| v * v).sum::<f64>().sqrt();
    if tail == 0.0 {
        return (0.0, alpha);
    }
    let beta = -alpha.signum() * alpha.hypot(tail);
    let beta = if beta == 0.0 { -tail } else { beta };
    let scale = 1.0 / (alpha - beta);
    for v in &mut x[1..] {
        *v *= scale;
    }
    ((beta - alpha) / beta, beta)
}

/// y ← (I − τ v vᵀ) y for v = (1, tail).
#[inline]
fn apply(tau: f64, tail: &[f64], y: &mut [f64]) {
    if tau == 0.0 {
        return;
    }
    let dot = y[0] + tail.iter().zip(&y[1..]).map(|(a, b)| a * b).sum::<f64>();
    let s = tau * dot;
    y[0] -= s;
    for (yi, vi) in y[1..].iter_mut().zip(tail) {
        *yi -= s * vi;
    }
}

/// An orthogonal Q = H₀ H₁ … H_{k−1} of R^dim grown one column at a time:
/// column i of [m₀ … m_{k−1}] = Q R, with R upper triangular. A column that
/// lies (to a relative tolerance) in the span of those before it is refused,
/// so R stays well conditioned; the last dim − k columns of Q span the
/// orthogonal complement.
pub(crate) struct Reflectors {
    dim: usize,
    k: usize,
    /// Column i: v of reflector i in rows i+1..dim (row i holds R's diagonal).
    v: Vec<f64>,
    tau: Vec<f64>,
    /// R, column-major, leading dimension `cap`.
    r: Vec<f64>,
    /// |m_i| of each accepted column.
    norms: Vec<f64>,
    cap: usize,
    scratch: Vec<f64>,
}

impl Reflectors {
    /// Room for dimension up to `dim` and up to `cap` columns.
    pub fn new(dim: usize, cap: usize) -> Self {
        let cap = cap.min(dim).max(1);
        Self {
            dim,
            k: 0,
            v: vec![0.0; dim * cap],
            tau: vec![0.0; cap],
            r: vec![0.0; cap * cap],
            norms: vec![0.0; cap],
            cap,
            scratch: vec![0.0; dim],
        }
    }

    /// Starts again in dimension `dim` with no column.
    pub fn reset(&mut self, dim: usize) {
        assert!(dim * self.cap <= self.v.len(), "dimension beyond the set-up size");
        self.dim = dim;
        self.k = 0;
    }

    /// Keeps the first `k` columns only.
    pub fn truncate(&mut self, k: usize) {
        self.k = self.k.min(k);
    }

    /// Columns accepted so far.
    pub fn rank(&self) -> usize {
        self.k
    }

    /// Offers column `m` (length dim): accepted (true) unless its part
    /// outside the span of the accepted columns is at most `tol` · |m|, or no
    /// direction is left.
    pub fn push(&mut self, m: &[f64], tol: f64) -> bool {
        let (dim, k) = (self.dim, self.k);
        let norm = m.iter().map(|v| v * v).sum::<f64>().sqrt();
        if k == self.cap || k == dim || norm == 0.0 {
            return false;
        }
        let y = &mut self.scratch[..dim];
        y.copy_from_slice(&m[..dim]);
        for i in 0..k {
            apply(self.tau[i], &self.v[i * dim + i + 1..(i + 1) * dim], &mut y[i..]);
        }
        let outside = y[k..].iter().map(|v| v * v).sum::<f64>().sqrt();
        if outside <= tol * norm {
            return false;
        }
        let (tau, beta) = reflector(&mut y[k..]);
        self.r[k * self.cap..k * self.cap + k].copy_from_slice(&y[..k]);
        self.r[k + k * self.cap] = beta;
        self.v[k * dim + k + 1..(k + 1) * dim].copy_from_slice(&y[k + 1..]);
        self.tau[k] = tau;
        self.norms[k] = norm;
        self.k += 1;
        true
    }

    /// |m_i| of accepted column i.
    pub fn norm(&self, i: usize) -> f64 {
        self.norms[i]
    }

    /// y ← Qᵀ y.
    pub fn apply_qt(&self, y: &mut [f64]) {
        let dim = self.dim;
        for i in 0..self.k {
            apply(self.tau[i], &self.v[i * dim + i + 1..(i + 1) * dim], &mut y[i..dim]);
        }
    }

    /// y ← Q y.
    pub fn apply_q(&self, y: &mut [f64]) {
        let dim = self.dim;
        for i in (0..self.k).rev() {
            apply(self.tau[i], &self.v[i * dim + i + 1..(i + 1) * dim], &mut y[i..dim]);
        }
    }

    /// Solves R μ = y[..k] in place (the first k entries of `y`).
    pub fn solve_r(&self, y: &mut [f64]) {
        let cap = self.cap;
        for i in (0..self.k).rev() {
            let s: f64 = (i + 1..self.k).map(|j| self.r[i + j * cap] * y[j]).sum();
            y[i] = (y[i] - s) / self.r[i + i * cap];
        }
    }
}

/// Minimum-norm least squares min |C u − r| (then min |u|) for C of up to
/// `rows` × `cols`, by a complete orthogonal decomposition: C P = Q R with
/// column pivoting, rank k where |R_ii| > rcond |R_00|, then [R₁₁ R₁₂] = [T 0] Zᵀ.
pub(crate) struct MinNormLeastSquares {
    ld: usize,
    /// C, overwritten by the factors.
    pub c: Vec<f64>,
    perm: Vec<usize>,
    tau_q: Vec<f64>,
    tau_z: Vec<f64>,
    norms: Vec<f64>,
    y: Vec<f64>,
    w: Vec<f64>,
    column: Vec<f64>,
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
            y: vec![0.0; rows],
            w: vec![0.0; cols],
            column: vec![0.0; rows.max(cols)],
        }
    }

    /// Entry (i, j) of C.
    #[inline]
    pub fn at(&mut self, i: usize, j: usize) -> &mut f64 {
        &mut self.c[i + j * self.ld]
    }

    /// Solves for the C written into rows × cols of [`at`](Self::at) and
    /// `rhs` (length rows); u (length cols) receives the solution. Returns
    /// the rank. C is destroyed.
    pub fn solve(&mut self, rows: usize, cols: usize, rhs: &[f64], rcond: f64, u: &mut [f64]) -> usize {
        let ld = self.ld;
        assert!(rows <= ld && cols <= self.perm.len(), "C beyond the set-up size");
        u[..cols].fill(0.0);
        if rows == 0 || cols == 0 {
            return 0;
        }
        let steps = rows.min(cols);
        for j in 0..cols {
            self.perm[j] = j;
        }
        // Householder QR with column pivoting (largest remaining norm first).
        let mut k = 0;
        let mut r00 = 0.0;
        for i in 0..steps {
            for j in i..cols {
                self.norms[j] = self.c[i + j * ld..rows + j * ld].iter().map(|v| v * v).sum::<f64>();
            }
            let best = (i..cols).max_by(|&a, &b| self.norms[a].total_cmp(&self.norms[b])).unwrap_or(i);
            if best != i {
                for r in 0..rows {
                    self.c.swap(r + i * ld, r + best * ld);
                }
                self.perm.swap(i, best);
            }
            let norm = self.norms[best].sqrt();
            if i == 0 {
                r00 = norm;
            }
            if !(norm > rcond * r00 && norm > 0.0) {
                break;
            }
            let (tau, beta) = reflector(&mut self.c[i + i * ld..rows + i * ld]);
            self.tau_q[i] = tau;
            // Apply to the columns to the right.
            for j in i + 1..cols {
                let (head, tail) = self.c.split_at_mut(j * ld);
                apply(tau, &head[i + 1 + i * ld..rows + i * ld], &mut tail[i..rows]);
            }
            // Keep v's tail below the diagonal; R_ii = β.
            self.column[i] = beta;
            k = i + 1;
        }
        for i in 0..k {
            // Restore R's diagonal into a separate place: column[i] holds β_i.
            self.w[i] = self.column[i];
        }
        // y = Qᵀ rhs, first k entries.
        self.y[..rows].copy_from_slice(&rhs[..rows]);
        for i in 0..k {
            apply(self.tau_q[i], &self.c[i + 1 + i * ld..rows + i * ld], &mut self.y[i..rows]);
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
                // Rows above i: the same columns.
                for r in 0..i {
                    let mut dot = self.c[r + i * ld];
                    for e in 0..extra {
                        dot += self.c[r + (k + e) * ld] * self.c[i + (k + e) * ld];
                    }
                    let s = tau * dot;
                    self.c[r + i * ld] -= s;
                    for e in 0..extra {
                        self.c[r + (k + e) * ld] -= s * self.c[i + (k + e) * ld];
                    }
                }
            }
        }
        // T w = y[..k], T upper triangular with diagonal w (the β's).
        let t = &mut self.column[..cols];
        t.fill(0.0);
        for i in (0..k).rev() {
            let s: f64 = (i + 1..k).map(|j| self.c[i + j * ld] * t[j]).sum();
            t[i] = (self.y[i] - s) / self.w[i];
        }
        // u' = Z [w; 0]: the row reflectors in reverse order of their making.
        for i in 0..k {
            if extra == 0 || self.tau_z[i] == 0.0 {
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
        for j in 0..cols {
            u[self.perm[j]] = t[j];
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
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
                let k = solver.solve(rows, cols, &rhs, 1e-10, &mut u);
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
    fn reflectors_give_an_orthonormal_complement_and_refuse_dependent_columns() {
        let mut seed = 3;
        let dim = 9;
        let mut q = Reflectors::new(dim, dim);
        let cols = random(dim, 4, 4, &mut seed);
        for c in 0..4 {
            assert!(q.push(cols.column(c).as_slice(), 1e-9));
        }
        // A combination of the first two is refused.
        let combo: Vec<f64> = (0..dim).map(|i| 2.0 * cols[(i, 0)] - cols[(i, 1)]).collect();
        assert!(!q.push(&combo, 1e-9));
        assert_eq!(q.rank(), 4);
        // Q's last columns are orthogonal to every pushed column, Q is orthogonal.
        let mut qm = DMatrix::identity(dim, dim);
        for c in 0..dim {
            let mut e = qm.column(c).clone_owned();
            q.apply_q(e.as_mut_slice());
            qm.set_column(c, &e);
        }
        assert!((qm.transpose() * &qm - DMatrix::identity(dim, dim)).amax() < 1e-13);
        let complement = qm.columns(4, dim - 4);
        assert!((cols.transpose() * complement).amax() < 1e-12);
        // R solves: Qᵀ m_i = R e_i, so R⁻¹ (Qᵀ Σ μ_i m_i)[..4] = μ.
        let mu = [0.5, -2.0, 1.5, 3.0];
        let mut y: Vec<f64> = (0..dim).map(|i| (0..4).map(|c| cols[(i, c)] * mu[c]).sum()).collect();
        q.apply_qt(&mut y);
        assert!(y[4..].iter().all(|v| v.abs() < 1e-12));
        q.solve_r(&mut y);
        for c in 0..4 {
            assert!((y[c] - mu[c]).abs() < 1e-12, "μ_{c} = {}", y[c]);
        }
    }
}
