//! The paper's unified inverse kinematics (Eq. 7): θ̇ = J⁺ẋ + (I − J⁺J) z on
//! the Jacobian of every task frame stacked, so shared trunk joints serve all
//! end effectors at once. With one target it is the single-arm form of
//! Eqs. 2–3. It ignores joint limits: that is the baseline's point.

use super::pinv::{pinv_status, PseudoInverse};
use super::{check_inputs, reference_twist, ResolvedRateSettings, Resolver, State, StepResult, Target};
use crate::kinematics::{forward_kinematics, KinData};
use crate::model::{FrameId, Model};

/// The unified resolver (Eq. 7): one pseudo-inverse of the stacked 6-row
/// spatial Jacobians of all targeted frames.
pub struct Unified {
    frames: Vec<FrameId>,
    settings: ResolvedRateSettings,
    data: KinData,
    pinv: PseudoInverse,
    b: Vec<f64>,
    z: Vec<f64>,
    scratch: Vec<f64>,
    result: StepResult,
}

impl Unified {
    /// A resolver for targets on `frames` (any subset of them per step).
    pub fn new(model: &Model, frames: &[FrameId], settings: ResolvedRateSettings) -> Self {
        let n = model.nq();
        Self {
            frames: frames.to_vec(),
            settings,
            data: KinData::new(model),
            pinv: PseudoInverse::new(6 * frames.len(), n),
            b: vec![0.0; 6 * frames.len()],
            z: vec![0.0; n],
            scratch: vec![0.0; n],
            result: StepResult::new(n),
        }
    }

    /// The settings it was built with.
    pub fn settings(&self) -> &ResolvedRateSettings {
        &self.settings
    }
}

impl Resolver for Unified {
    fn name(&self) -> &'static str {
        "unified"
    }

    fn step(&mut self, model: &Model, state: &State, targets: &[Target], dt: f64) -> &StepResult {
        if let Err(why) = check_inputs(model, state, targets, &self.frames, dt) {
            return self.result.fail(why);
        }
        forward_kinematics(model, &mut self.data, &state.q);
        let rows = 6 * targets.len();
        let mut a = self.pinv.matrix_mut(rows);
        for (k, t) in targets.iter().enumerate() {
            for &j in model.supports(t.frame) {
                for r in 0..6 {
                    a[(6 * k + r, j.index())] = 0.0;
                }
            }
            // A mimic follower's twist adds to its variable's column.
            for &j in model.path(t.frame) {
                let c = model.coordinate(j);
                for (r, v) in self.data.joint_twist(j).iter().enumerate() {
                    a[(6 * k + r, c.variable.index())] += c.multiplier * *v;
                }
            }
            let v = reference_twist(t, self.data.frame_pose(t.frame), self.settings.gain);
            self.b[6 * k..6 * k + 6].copy_from_slice(v.as_slice());
        }
        self.settings.null_space.write(model, &self.data, &state.q, &self.frames, &mut self.z, &mut self.scratch);
        let b = &self.b[..rows];
        let Some(info) = self.pinv.solve(b, &self.z, &mut self.result.qd, &self.settings.pinv) else {
            return self.result.fail(super::Failure::Numerical);
        };
        if !self.result.qd.iter().all(|x| x.is_finite()) {
            return self.result.fail(super::Failure::Numerical);
        }
        let residual = self.pinv.residual(b, &self.result.qd);
        self.result.residual = residual;
        self.result.status = pinv_status(&info, residual, b, self.settings.tolerance, self.settings.pinv.damping);
        &self.result
    }
}
