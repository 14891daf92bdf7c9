//! The equality-only hierarchy, solved densely in closed form: each level is
//! a least-squares problem in the null space left by the levels above.
//!
//! x ← x + Z y with y = (A Z)⁺ (b − A x), then Z ← Z V₀ where V₀ spans the
//! null space of A Z. With one level this is the minimum-norm J⁺b of the
//! unified resolver. When its result satisfies every inequality it is also
//! the exact optimum of the constrained hierarchy, and no QP is needed.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::svd::{svd, svd_scratch, ComputeSvdVectors};
use faer::reborrow::ReborrowMut;
use faer::{Mat, MatRef, Par};

pub(crate) struct EqualityCascade {
    n: usize,
    /// Basis of the remaining null space, n × rank (first `rank` columns).
    z: Mat<f64>,
    z_next: Mat<f64>,
    az: Mat<f64>,
    u: Mat<f64>,
    v: Mat<f64>,
    s: Diag<f64>,
    r: Vec<f64>,
    /// V Σ⁺ Uᵀ r, the step in the free directions.
    y: Vec<f64>,
    rank: usize,
    rcond: f64,
    mem: MemBuffer,
}

/// What one level of the cascade achieved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CascadeLevel {
    /// Rank of the level's rows within the null space left to it.
    pub rank: usize,
}

impl EqualityCascade {
    pub fn new(n: usize, max_rows: usize, rcond: f64) -> Self {
        let req = StackReq::any_of(
            &(1..=max_rows.max(1))
                .flat_map(|m| (1..=n).map(move |c| (m, c)))
                .map(|(m, c)| {
                    svd_scratch::<f64>(
                        m,
                        c,
                        ComputeSvdVectors::Thin,
                        ComputeSvdVectors::Full,
                        Par::Seq,
                        Default::default(),
                    )
                })
                .collect::<Vec<_>>(),
        );
        let k = max_rows.min(n);
        let mut cascade = Self {
            n,
            z: Mat::identity(n, n),
            z_next: Mat::zeros(n, n),
            az: Mat::zeros(max_rows, n),
            u: Mat::zeros(max_rows, k),
            v: Mat::zeros(n, n),
            s: Diag::zeros(k),
            r: vec![0.0; max_rows],
            y: vec![0.0; n],
            rank: n,
            rcond,
            mem: MemBuffer::new(req),
        };
        cascade.warm_up();
        cascade
    }

    /// Runs both products of a push at their largest shapes once: faer's
    /// matrix product allocates its thread's workspace on first use, which
    /// must happen at set-up, not in a step.
    fn warm_up(&mut self) {
        let a = Mat::<f64>::zeros(self.az.nrows(), self.n);
        let products =
            [(self.az.as_mut(), a.as_ref(), self.z.as_ref()), (self.z_next.as_mut(), self.z.as_ref(), self.v.as_ref())];
        for (out, left, right) in products {
            faer::linalg::matmul::matmul(out, faer::Accum::Replace, left, right, 1.0, Par::Seq);
        }
    }

    /// Starts a new hierarchy: x = 0, the whole space free.
    pub fn reset(&mut self, x: &mut [f64]) {
        x.fill(0.0);
        self.z.fill(0.0);
        for i in 0..self.n {
            self.z[(i, i)] = 1.0;
        }
        self.rank = self.n;
    }

    /// A basis of the directions the levels so far leave free (n × rank).
    pub fn null_space(&self) -> MatRef<'_, f64> {
        self.z.as_ref().submatrix(0, 0, self.n, self.rank)
    }

    /// The last factored rows in the free directions before the push, M Z
    /// (`m` × `r`): after a [`push`](Self::push), the level's A Z.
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

    /// The SVD of M Z into `u`, `s`, `v` (M is m × n, its rows in the free
    /// directions); the rank, or `None` if the SVD did not converge.
    fn factor(&mut self, m_rows: MatRef<'_, f64>) -> Option<usize> {
        let (m, n, r) = (m_rows.nrows(), self.n, self.rank);
        if m == 0 || r == 0 {
            self.v.as_mut().submatrix_mut(0, 0, r, r).fill(0.0);
            for i in 0..r {
                self.v[(i, i)] = 1.0;
            }
            return Some(0);
        }
        let mut az = self.az.as_mut().submatrix_mut(0, 0, m, r);
        faer::linalg::matmul::matmul(
            az.rb_mut(),
            faer::Accum::Replace,
            m_rows,
            self.z.as_ref().submatrix(0, 0, n, r),
            1.0,
            Par::Seq,
        );
        let k = m.min(r);
        let mut u = self.u.as_mut().submatrix_mut(0, 0, m, k);
        let mut v = self.v.as_mut().submatrix_mut(0, 0, r, r);
        let mut s = self.s.as_mut().column_vector_mut().subrows_mut(0, k);
        // faer completes the null-space columns of a wide matrix's full V
        // from what the buffer holds: stale columns from the last step give
        // a basis that is not orthogonal to this level's rows.
        v.fill(0.0);
        let stack = MemStack::new(&mut self.mem);
        svd(
            az.as_ref(),
            s.rb_mut().as_diagonal_mut(),
            Some(u.rb_mut()),
            Some(v.rb_mut()),
            Par::Seq,
            stack,
            Default::default(),
        )
        .ok()?;
        let sigma_max = (0..k).map(|i| s[i]).fold(0.0, f64::max);
        let cut = self.rcond * sigma_max;
        Some((0..k).filter(|&i| s[i] > cut && s[i] > 0.0).count())
    }

    /// x += Z (A Z)⁺ (b − A x); its SVD is left for the null space.
    fn solve(&mut self, a: MatRef<'_, f64>, b: &[f64], x: &mut [f64]) -> Option<CascadeLevel> {
        let m = b.len();
        let (n, r) = (self.n, self.rank);
        // Residual left to this level.
        for i in 0..m {
            let mut acc = b[i];
            for j in 0..n {
                acc -= a[(i, j)] * x[j];
            }
            self.r[i] = acc;
        }
        let rank = self.factor(a)?;
        if m == 0 || r == 0 {
            return Some(CascadeLevel { rank: 0 });
        }
        // x += Z (V Σ⁺ Uᵀ r) over the kept singular values: y first, so the
        // cost is r² + n·r, not rank·n·r.
        let y = &mut self.y[..r];
        y.fill(0.0);
        for i in 0..rank {
            let c = (0..m).map(|row| self.u[(row, i)] * self.r[row]).sum::<f64>() / self.s[i];
            for (l, yl) in y.iter_mut().enumerate() {
                *yl += self.v[(l, i)] * c;
            }
        }
        for (j, xj) in x.iter_mut().enumerate() {
            *xj += (0..r).map(|l| self.z[(j, l)] * y[l]).sum::<f64>();
        }
        Some(CascadeLevel { rank })
    }

    /// Z ← Z V₀, V₀ the last `r − rank` columns of the last SVD's V: the
    /// directions its rows leave free.
    fn restrict_to_null(&mut self, rank: usize) {
        let (n, r) = (self.n, self.rank);
        let left = r - rank;
        if left > 0 && rank > 0 {
            faer::linalg::matmul::matmul(
                self.z_next.as_mut().submatrix_mut(0, 0, n, left),
                faer::Accum::Replace,
                self.z.as_ref().submatrix(0, 0, n, r),
                self.v.as_ref().submatrix(0, rank, r, left),
                1.0,
                Par::Seq,
            );
            std::mem::swap(&mut self.z, &mut self.z_next);
        }
        self.rank = left;
    }
}
