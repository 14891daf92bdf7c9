//! The dense Moore–Penrose pseudo-inverse with a null-space term,
//! x = A⁺ b + (I − A⁺ A) z, by a thin SVD in preallocated faer buffers.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::svd::{svd, svd_scratch, ComputeSvdVectors};
use faer::reborrow::ReborrowMut;
use faer::{Col, Mat, MatMut, Par};

use super::{Shortfall, Status};

/// Settings of the pseudo-inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinvSettings {
    /// Singular values below `rcond · σ_max` are treated as zero (rank
    /// cut-off). Default 1e-9.
    pub rcond: f64,
    /// Damping λ (task units): 1/σ becomes σ/(σ² + λ²). Default 0, the plain
    /// pseudo-inverse of the paper.
    pub damping: f64,
}

impl Default for PinvSettings {
    fn default() -> Self {
        Self { rcond: 1e-9, damping: 0.0 }
    }
}

/// What a solve found out about A.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinvInfo {
    /// Number of singular values kept (above `rcond · σ_max`).
    pub rank: usize,
    /// Number of rows of A.
    pub rows: usize,
    /// Smallest singular value kept; 0 when none is.
    pub sigma_min: f64,
    /// Largest singular value of A.
    pub sigma_max: f64,
}

/// Workspace for A of up to `max_rows` rows and exactly `cols` columns.
pub(crate) struct PseudoInverse {
    a: Mat<f64>,
    u: Mat<f64>,
    v: Mat<f64>,
    s: Diag<f64>,
    r: Col<f64>,
    c: Col<f64>,
    mem: MemBuffer,
}

impl PseudoInverse {
    pub fn new(max_rows: usize, cols: usize) -> Self {
        let k = max_rows.min(cols);
        let req = StackReq::any_of(&(1..=max_rows.max(1)).map(|m| scratch(m, cols)).collect::<Vec<_>>());
        Self {
            a: Mat::zeros(max_rows, cols),
            u: Mat::zeros(max_rows, k),
            v: Mat::zeros(cols, k),
            s: Diag::zeros(k),
            r: Col::zeros(max_rows),
            c: Col::zeros(k),
            mem: MemBuffer::new(req),
        }
    }

    /// The matrix to fill, `rows × cols`, zeroed.
    pub fn matrix_mut(&mut self, rows: usize) -> MatMut<'_, f64> {
        let mut a = self.a.as_mut().subrows_mut(0, rows);
        a.fill(0.0);
        a
    }

    /// Solves with the matrix last filled through [`matrix_mut`](Self::matrix_mut)
    /// (its first `b.len()` rows): writes x = z + A⁺ (b − A z) into `x`.
    /// Returns `None` if the SVD did not converge.
    pub fn solve(&mut self, b: &[f64], z: &[f64], x: &mut [f64], settings: &PinvSettings) -> Option<PinvInfo> {
        let rows = b.len();
        let cols = self.a.ncols();
        let k = rows.min(cols);
        let a = self.a.as_ref().subrows(0, rows);
        let mut u = self.u.as_mut().submatrix_mut(0, 0, rows, k);
        let mut v = self.v.as_mut().submatrix_mut(0, 0, cols, k);
        let mut s = self.s.as_mut().column_vector_mut().subrows_mut(0, k);
        let stack = MemStack::new(&mut self.mem);
        svd(a, s.rb_mut().as_diagonal_mut(), Some(u.rb_mut()), Some(v.rb_mut()), Par::Seq, stack, Default::default())
            .ok()?;

        // r = b − A z
        for i in 0..rows {
            let mut acc = b[i];
            for j in 0..cols {
                acc -= a[(i, j)] * z[j];
            }
            self.r[i] = acc;
        }
        let sigma_max = (0..k).map(|i| s[i]).fold(0.0, f64::max);
        let cut = settings.rcond * sigma_max;
        let mut rank = 0;
        let mut sigma_min = f64::INFINITY;
        let lambda2 = settings.damping * settings.damping;
        for i in 0..k {
            let sigma = s[i];
            let mut ui_r = 0.0;
            for row in 0..rows {
                ui_r += u[(row, i)] * self.r[row];
            }
            self.c[i] = if sigma > cut && sigma > 0.0 {
                rank += 1;
                sigma_min = sigma_min.min(sigma);
                ui_r * sigma / (sigma * sigma + lambda2)
            } else {
                0.0
            };
        }
        for j in 0..cols {
            let mut acc = z[j];
            for i in 0..k {
                acc += v[(j, i)] * self.c[i];
            }
            x[j] = acc;
        }
        if rank == 0 {
            sigma_min = 0.0;
        }
        Some(PinvInfo { rank, rows, sigma_min, sigma_max })
    }

    /// |A x − b|∞ for the last matrix.
    pub fn residual(&self, b: &[f64], x: &[f64]) -> f64 {
        let row = |i: usize| -> f64 { (0..self.a.ncols()).map(|j| self.a[(i, j)] * x[j]).sum() };
        (0..b.len()).map(|i| (row(i) - b[i]).abs()).fold(0.0, f64::max)
    }
}

/// Solved when the rows kept full rank and are met to `tolerance` ·
/// max(1, |b|∞); degraded otherwise, by lost rank or, at full rank, by the
/// `damping` of the pseudo-inverse.
pub(crate) fn pinv_status(info: &PinvInfo, residual: f64, b: &[f64], tolerance: f64, damping: f64) -> Status {
    let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
    let full = info.rank == info.rows;
    let cause = if full && residual <= tolerance * scale {
        return Status::Solved;
    } else if full && damping > 0.0 {
        Shortfall::Damped { damping }
    } else {
        // Lost rank, or (undamped, at full rank) rows too ill-conditioned to
        // be met in floating point.
        Shortfall::Rank { rank: info.rank, rows: info.rows }
    };
    Status::Degraded { level: 0, residual, cause }
}

fn scratch(rows: usize, cols: usize) -> StackReq {
    svd_scratch::<f64>(rows, cols, ComputeSvdVectors::Thin, ComputeSvdVectors::Thin, Par::Seq, Default::default())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(rank: usize, rows: usize) -> PinvInfo {
        PinvInfo { rank, rows, sigma_min: 1.0, sigma_max: 1.0 }
    }

    #[test]
    fn the_status_says_what_kept_the_rows_from_being_met() {
        let rank = |rank, rows| Shortfall::Rank { rank, rows };
        let cause = |s: Status| match s {
            Status::Degraded { level: 0, cause, .. } => Some(cause),
            Status::Solved => None,
            other => panic!("{other}"),
        };
        // Met to tolerance · max(1, |b|∞): 5e-9 passes a tolerance of 1e-9
        // when |b|∞ is 10, not when it is below 1.
        assert_eq!(cause(pinv_status(&info(12, 12), 5e-9, &[10.0, -1.0], 1e-9, 0.0)), None);
        assert_eq!(cause(pinv_status(&info(12, 12), 5e-9, &[0.5, -0.1], 1e-9, 0.0)), Some(rank(12, 12)));
        // Lost rank is lost rank, damped or not.
        assert_eq!(cause(pinv_status(&info(9, 12), 1e-3, &[1.0], 1e-9, 0.5)), Some(rank(9, 12)));
        assert_eq!(cause(pinv_status(&info(9, 12), 0.0, &[1.0], 1e-9, 0.0)), Some(rank(9, 12)));
        // At full rank a miss is the damping's, if there is one.
        assert_eq!(
            cause(pinv_status(&info(12, 12), 1e-3, &[1.0], 1e-9, 0.5)),
            Some(Shortfall::Damped { damping: 0.5 })
        );
        assert_eq!(cause(pinv_status(&info(12, 12), 1e-3, &[1.0], 1e-9, 0.0)), Some(rank(12, 12)));
    }
}
