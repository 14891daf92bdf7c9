//! Secondary goals for the null space of the pseudo-inverse resolvers: the
//! term z of θ̇ = J⁺ẋ + (I − J⁺J) z, a gradient step on a criterion.

use crate::kinematics::{manipulability_gradient_into, KinData};
use crate::model::{FrameId, Model};

/// The null-space term z of the pseudo-inverse resolvers.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum NullSpace {
    /// z = 0: the minimum-norm solution.
    #[default]
    Zero,
    /// z = −k ∂/∂θ Σ ((θ − mid)/range)²: drift toward the middle of each
    /// joint's range (joints with an unbounded side are left alone).
    JointCentering {
        /// The gain k.
        gain: f64,
    },
    /// z = k ∂/∂θ Σ w_f: raise the manipulability of every task frame.
    Manipulability {
        /// The gain k.
        gain: f64,
    },
}

impl NullSpace {
    /// Writes z into `z`; `scratch` has length nq.
    pub(crate) fn write(
        &self,
        model: &Model,
        data: &KinData,
        q: &[f64],
        frames: &[FrameId],
        z: &mut [f64],
        scratch: &mut [f64],
    ) {
        z.fill(0.0);
        match *self {
            NullSpace::Zero => {}
            NullSpace::JointCentering { gain } => {
                for (j, joint) in model.joint_ids().zip(model.joints()) {
                    let l = &joint.limits;
                    if l.lower.is_finite() && l.upper.is_finite() && l.upper > l.lower {
                        let range = l.upper - l.lower;
                        let i = j.index();
                        z[i] = -gain * 2.0 * (q[i] - model.mid_range(j)) / (range * range);
                    }
                }
            }
            NullSpace::Manipulability { gain } => {
                for &f in frames {
                    manipulability_gradient_into(model, data, f, scratch);
                    for (zj, g) in z.iter_mut().zip(scratch.iter()) {
                        *zj += gain * g;
                    }
                }
            }
        }
    }
}
