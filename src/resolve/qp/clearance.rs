//! Clearance between the robot's links and obstacles, and between links of
//! different branches, kept by velocity dampers (Faverjon–Tournassoud):
//! when d < d_i, ḋ ≥ −ξ (d − d_s)/(d_i − d_s), so a link slows down as it
//! approaches and never comes closer than d_s.
//!
//! ḋ = n · (ṗ_b − ṗ_a) for the witness points, each moving with its link:
//! ṗ = Σ_k (v_k + ω_k × p) θ̇_k over the joints that carry it. The row of a
//! pair out of influence stays in the QP with zero coefficients and a loose
//! bound, so the pattern never changes.

use faer::Mat;

use crate::geometry::{proximity, Proximity, Shape};
use crate::kinematics::KinData;
use crate::model::{JointId, Model};

/// The bound on an inactive row: far beyond any joint speed.
pub(crate) const LOOSE: f64 = 1e6;

/// Damper settings, in metres and m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClearanceSettings {
    /// d_i: below this distance a pair is constrained. Default 0.15 m.
    pub influence: f64,
    /// d_s: the distance the damper never lets a pair go below. Default 0.03 m.
    pub safety: f64,
    /// ξ: the approach speed allowed at d_i. Default 0.2 m/s.
    pub speed: f64,
}

impl Default for ClearanceSettings {
    fn default() -> Self {
        Self { influence: 0.15, safety: 0.03, speed: 0.2 }
    }
}

/// A body: a shape on a link (at the zero configuration, in the space
/// frame) or, with no joint, a fixed obstacle.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub name: String,
    pub joint: Option<JointId>,
    pub shape: Shape,
}

/// The bodies of a problem and the damper settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct World {
    /// Link shapes (joint set) and obstacles (no joint).
    pub bodies: Vec<Body>,
    pub settings: ClearanceSettings,
}

impl World {
    /// Pairs to watch: every link against every obstacle, and links of
    /// different branches (neither carries the other) against each other,
    /// except pairs already closer than d_s at the zero configuration (parts
    /// that touch by design).
    pub fn pairs(&self, model: &Model) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for i in 0..self.bodies.len() {
            for k in i + 1..self.bodies.len() {
                let (a, b) = (&self.bodies[i], &self.bodies[k]);
                let watched = match (a.joint, b.joint) {
                    (None, None) => false,
                    (Some(_), None) | (None, Some(_)) => true,
                    (Some(x), Some(y)) => !model.is_ancestor(x, y) && !model.is_ancestor(y, x),
                };
                if watched && proximity(&a.shape, &b.shape).distance >= self.settings.safety {
                    out.push((i, k));
                }
            }
        }
        out
    }
}

/// Per-step clearance data: each pair's proximity and distance gradient.
pub struct Clearance {
    world: World,
    pairs: Vec<(usize, usize)>,
    /// Per pair, this step.
    pub proximity: Vec<Proximity>,
    /// ∂d/∂θ per pair (pairs × nq).
    pub gradient: Mat<f64>,
}

impl Clearance {
    pub fn new(model: &Model, world: World) -> Self {
        let pairs = world.pairs(model);
        let none = Proximity {
            distance: f64::INFINITY,
            point_a: Default::default(),
            point_b: Default::default(),
            normal: Default::default(),
        };
        Self { proximity: vec![none; pairs.len()], gradient: Mat::zeros(pairs.len(), model.nq()), world, pairs }
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    pub fn settings(&self) -> &ClearanceSettings {
        &self.world.settings
    }

    /// Names of the two bodies of pair `p`.
    pub fn pair_names(&self, p: usize) -> (&str, &str) {
        let (a, b) = self.pairs[p];
        (&self.world.bodies[a].name, &self.world.bodies[b].name)
    }

    /// Can the row of pair `p` have a coefficient on `joint`?
    pub fn pattern(&self, model: &Model, p: usize, joint: usize) -> bool {
        let (a, b) = self.pairs[p];
        let moves = |body: usize| self.world.bodies[body].joint.is_some_and(|j| model.is_ancestor(joint, j));
        moves(a) || moves(b)
    }

    /// Proximities and gradients at the kinematics in `kin`.
    pub fn update(&mut self, model: &Model, kin: &KinData) {
        let placed = |body: &Body| match body.joint {
            Some(j) => body.shape.transformed(kin.joint_prefix(j)),
            None => body.shape,
        };
        for (p, &(a, b)) in self.pairs.iter().enumerate() {
            let (ba, bb) = (&self.world.bodies[a], &self.world.bodies[b]);
            let prox = proximity(&placed(ba), &placed(bb));
            self.proximity[p] = prox;
            for j in 0..model.nq() {
                let tw = kin.joint_twist(j);
                let (v, w) = (tw.fixed_rows::<3>(0), tw.fixed_rows::<3>(3));
                let carries = |body: &Body| body.joint.is_some_and(|l| model.is_ancestor(j, l));
                let mut g = 0.0;
                if carries(bb) {
                    g += prox.normal.dot(&(v + w.cross(&prox.point_b)));
                }
                if carries(ba) {
                    g -= prox.normal.dot(&(v + w.cross(&prox.point_a)));
                }
                self.gradient[(p, j)] = g;
            }
        }
    }

    /// The damper of pair `p`: −∇d · θ̇ ≤ bound, or `None` out of influence.
    pub fn damper(&self, p: usize) -> Option<f64> {
        let s = &self.world.settings;
        let d = self.proximity[p].distance;
        (d < s.influence).then(|| s.speed * (d - s.safety) / (s.influence - s.safety))
    }

    /// The smallest distance over the pairs (∞ with none).
    pub fn min_distance(&self) -> f64 {
        self.proximity.iter().map(|p| p.distance).fold(f64::INFINITY, f64::min)
    }
}
