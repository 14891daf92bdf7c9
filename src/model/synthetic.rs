//! Synthetic trees for scaling studies: a trunk chain, then `branches` chains
//! of `joints_per_branch` joints mounted on the trunk's last joint, each with
//! an end-effector frame (`E1`, `E2`, …) at its tip.
//!
//! The trees are random but robot-like. Each joint's axis is a random unit
//! vector square to its parent's (as on most arms, neighbours never line
//! up), through a point 0.1–0.3 m beyond its parent's along a direction that
//! wanders smoothly, so a chain does not fold onto itself; the branches
//! leave the trunk in different directions. The first
//! trunk joint is prismatic (a guide track, as on the seed robot), every
//! other joint revolute. Each link is a solid rod from its joint's axis point
//! to the next, so the dynamics objectives get positive-definite inertias.
//!
//! # Example
//! ```
//! use trident::model::synthetic::{tree, TreeShape};
//!
//! let shape = TreeShape::for_size(32, 4).expect("7 joints per branch");
//! let model = tree(shape, 1);
//! assert_eq!(model.nq(), 32);
//! assert_eq!(model.frame_names(), ["E1", "E2", "E3", "E4"]);
//! ```

use nalgebra::{Matrix3, Vector3};

use super::{FrameDef, Inertia, JointDef, JointKind, Limits, Model, ModelBuilder, Screw};
use crate::math::Se3;

/// The fewest trunk joints [`TreeShape::for_size`] gives.
pub const MIN_TRUNK: usize = 4;
/// The fewest joints per branch [`TreeShape::for_size`] accepts: with six of
/// its own, a branch can track a 6-D frame task whatever the others do.
pub const MIN_BRANCH: usize = 6;

/// Link length range (m) and the rod model of a link.
const LINK_LENGTH: (f64, f64) = (0.1, 0.3);
const ROD_RADIUS: f64 = 0.04;
/// kg per metre of link.
const ROD_DENSITY: f64 = 10.0;
/// How far a chain's heading turns from one link to the next: the size of
/// the random step added to the unit heading.
const WANDER: f64 = 1.0;

/// How many joints go where in a synthetic tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TreeShape {
    /// Joints of the chain from the base to the branch point (at least 1).
    pub trunk: usize,
    /// Branches mounted on the trunk's last joint, one end effector each (at least 1).
    pub branches: usize,
    /// Joints of each branch (at least 1).
    pub joints_per_branch: usize,
}

impl TreeShape {
    /// Joints in all.
    pub fn joints(&self) -> usize {
        self.trunk + self.branches * self.joints_per_branch
    }

    /// The shape with `joints` joints and `effectors` branches that the
    /// scaling bench uses: m = ⌊(joints − 4) / effectors⌋ joints per branch
    /// and the rest (at least 4) in the trunk. `None` when m < 6, since a
    /// branch then cannot track a 6-D task on its own.
    pub fn for_size(joints: usize, effectors: usize) -> Option<Self> {
        if effectors == 0 || joints < MIN_TRUNK {
            return None;
        }
        let per_branch = (joints - MIN_TRUNK) / effectors;
        (per_branch >= MIN_BRANCH).then(|| Self {
            trunk: joints - effectors * per_branch,
            branches: effectors,
            joints_per_branch: per_branch,
        })
    }
}

/// The synthetic tree of `shape`; the same `seed` gives the same tree.
///
/// Limits: ±2.8 rad, 1 rad/s and 2 rad/s² for the revolute joints, ±1 m,
/// 0.2 m/s and 0.5 m/s² for the prismatic one. No gravity (in orbit).
///
/// # Panics
/// If a count of `shape` is zero (a programmer error).
#[track_caller]
pub fn tree(shape: TreeShape, seed: u64) -> Model {
    assert!(
        shape.trunk >= 1 && shape.branches >= 1 && shape.joints_per_branch >= 1,
        "a synthetic tree needs a trunk joint and a branch of at least one joint, got {shape:?}"
    );
    let mut rng = SplitMix64(seed);
    let name = format!("synthetic_{}+{}x{}", shape.trunk, shape.branches, shape.joints_per_branch);
    let mut joints = Vec::with_capacity(shape.joints());
    let mut frames = Vec::with_capacity(shape.branches);

    let up = Vector3::z();
    let trunk: Vec<String> = (1..=shape.trunk).map(|i| format!("t{i}")).collect();
    let (hub, hub_axis) = chain(&mut joints, &mut rng, &trunk, None, Vector3::zeros(), up, true);
    for b in 1..=shape.branches {
        let names: Vec<String> = (1..=shape.joints_per_branch).map(|i| format!("b{b}_{i}")).collect();
        // Away from the trunk's line, so the branches spread out.
        let heading = (up + rng.unit_vector() * 1.5).normalize();
        let (tip, _) = chain(&mut joints, &mut rng, &names, trunk.last().map(|t| (t, hub_axis)), hub, heading, false);
        frames.push(FrameDef {
            name: format!("E{b}"),
            joint: names.last().cloned(),
            pose0: Se3::from_translation(tip),
        });
    }
    let builder = joints.into_iter().fold(ModelBuilder::new(name), ModelBuilder::joint);
    frames.into_iter().fold(builder, ModelBuilder::frame).build().expect("a synthetic tree is a valid model")
}

/// Appends a chain of joints named `names` on `parent` (its name and axis),
/// the first axis through `start`, heading along `heading`; returns where the
/// last link ends and the last axis. With `track`, the first joint is
/// prismatic.
fn chain(
    joints: &mut Vec<JointDef>,
    rng: &mut SplitMix64,
    names: &[String],
    parent: Option<(&String, Vector3<f64>)>,
    start: Vector3<f64>,
    heading: Vector3<f64>,
    track: bool,
) -> (Vector3<f64>, Vector3<f64>) {
    let (mut point, mut heading) = (start, heading);
    let mut axis = parent.map_or_else(|| rng.unit_vector(), |(_, a)| a);
    let mut parent = parent.map(|(name, _)| name.clone());
    for (i, name) in names.iter().enumerate() {
        // Neighbours that never line up keep the Jacobians well conditioned.
        axis = rng.unit_vector_across(&axis);
        let length = LINK_LENGTH.0 + (LINK_LENGTH.1 - LINK_LENGTH.0) * rng.uniform();
        let end = point + heading * length;
        let prismatic = track && i == 0;
        let (kind, limits) = if prismatic {
            (JointKind::Prismatic, Limits { lower: -1.0, upper: 1.0, velocity: 0.2, acceleration: Some(0.5) })
        } else {
            (JointKind::Revolute, Limits { lower: -2.8, upper: 2.8, velocity: 1.0, acceleration: Some(2.0) })
        };
        joints.push(JointDef {
            name: name.clone(),
            kind,
            parent: parent.clone(),
            screw: Screw::Axis { axis, point },
            limits,
            inertia: rod(point, end),
            armature: 0.0,
        });
        parent = Some(name.clone());
        point = end;
        heading = (heading + rng.unit_vector() * WANDER).normalize();
    }
    (point, axis)
}

/// A solid rod of radius [`ROD_RADIUS`] from `a` to `b`.
fn rod(a: Vector3<f64>, b: Vector3<f64>) -> Inertia {
    let length = (b - a).norm();
    let mass = ROD_DENSITY * length;
    let along = (b - a) / length;
    let axial = 0.5 * mass * ROD_RADIUS * ROD_RADIUS;
    let across = mass * (3.0 * ROD_RADIUS * ROD_RADIUS + length * length) / 12.0;
    let uut = along * along.transpose();
    Inertia { mass, com: 0.5 * (a + b), rotational: (Matrix3::identity() - uut) * across + uut * axial }
}

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, fast and good enough to
/// scatter axes, with no dependency.
pub(crate) struct SplitMix64(pub(crate) u64);

impl SplitMix64 {
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1).
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform on the unit sphere (rejection from the cube).
    fn unit_vector(&mut self) -> Vector3<f64> {
        loop {
            let v = Vector3::new(self.uniform(), self.uniform(), self.uniform()) * 2.0 - Vector3::repeat(1.0);
            let n = v.norm();
            if (0.1..=1.0).contains(&n) {
                return v / n;
            }
        }
    }

    /// Uniform on the great circle square to the unit vector `a`.
    fn unit_vector_across(&mut self, a: &Vector3<f64>) -> Vector3<f64> {
        loop {
            let v = self.unit_vector();
            let across = v - a * a.dot(&v);
            if across.norm() > 0.1 {
                return across.normalize();
            }
        }
    }
}
