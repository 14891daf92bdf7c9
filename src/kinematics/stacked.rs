//! The stacked spatial Jacobian of several frames as a faer sparse matrix.
//!
//! Its pattern is the tree's: frame block k (rows 6k..6k+6) has columns only
//! where the joint supports frame k, so shared trunk joints fill a column in
//! every block and the branches leave zero blocks between them. The pattern
//! is made once; [`StackedJacobian::update`] rewrites the values in place.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::KinData;
use crate::model::{FrameId, JointId, Model};

/// The 6k × nq stacked spatial Jacobian of k frames, rows (v, ω) per frame,
/// in its fixed sparse pattern.
#[derive(Clone, Debug)]
pub struct StackedJacobian {
    frames: Vec<FrameId>,
    /// Per column and block it enters (frame blocks ascending): the joints of the
    /// frame's path that move with the column's variable, with their
    /// multipliers (one joint, multiplier 1, without mimic followers).
    terms: Vec<Vec<(JointId, f64)>>,
    matrix: SparseColMat<usize, f64>,
}

impl StackedJacobian {
    /// The pattern for `frames` stacked in the given order.
    pub fn new(model: &Model, frames: &[FrameId]) -> Self {
        let n = model.nq();
        let blocks: Vec<Vec<usize>> = model
            .joint_ids()
            .map(|j| (0..frames.len()).filter(|&k| model.supports(frames[k]).contains(&j)).collect())
            .collect();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for b in &blocks {
            for &k in b {
                row_idx.extend(6 * k..6 * k + 6);
            }
            col_ptr.push(row_idx.len());
        }
        let nnz = row_idx.len();
        let symbolic = SymbolicSparseColMat::new_checked(6 * frames.len(), n, col_ptr, None, row_idx);
        let terms = blocks
            .iter()
            .zip(model.joint_ids())
            .flat_map(|(b, j)| {
                b.iter().map(move |&k| {
                    let path = model.path(frames[k]).iter();
                    let on = path.filter(|&&t| model.coordinate(t).variable == j);
                    on.map(|&t| (t, model.coordinate(t).multiplier)).collect()
                })
            })
            .collect();
        Self { frames: frames.to_vec(), terms, matrix: SparseColMat::new(symbolic, vec![0.0; nnz]) }
    }

    /// The frames, in block order.
    pub fn frames(&self) -> &[FrameId] {
        &self.frames
    }

    /// Rewrites the values from the joint twists of the last forward
    /// kinematics. No allocation.
    pub fn update(&mut self, data: &KinData) {
        let values = self.matrix.val_mut();
        for (block, terms) in values.chunks_exact_mut(6).zip(&self.terms) {
            block.fill(0.0);
            for &(t, multiplier) in terms {
                for (v, x) in block.iter_mut().zip(data.joint_twist[t.index()].iter()) {
                    *v += multiplier * x;
                }
            }
        }
    }

    /// The matrix with the values of the last [`update`](Self::update).
    pub fn matrix(&self) -> &SparseColMat<usize, f64> {
        &self.matrix
    }

    /// Non-zeros in the pattern.
    pub fn nnz(&self) -> usize {
        self.matrix.val().len()
    }
}
