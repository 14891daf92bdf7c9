//! Clearance between the robot's links and obstacles, and between links
//! (of different branches, or any two a URDF's collision model pairs), kept
//! by velocity dampers (Faverjon–Tournassoud):
//! when d < d_i, ḋ ≥ −ξ (d − d_s)/(d_i − d_s), so a link slows down as it
//! approaches and never comes closer than d_s.
//!
//! ḋ = n · (ṗ_b − ṗ_a) for the witness points, each moving with its link:
//! ṗ = Σ_k (v_k + ω_k × p) θ̇_k over the joints that carry it.
//!
//! Only the pairs within influence become dampers, at most
//! [`ClearanceSettings::max_dampers`] of them (the nearest), so memory and
//! time follow the pairs in range, not the size of the scene: the obstacles
//! sit in a bounding-volume hierarchy built once, which each step asks for
//! the obstacles near each link, and for the nearest one (the step's
//! smallest distance, reported whether or not it is in influence).

use std::collections::HashSet;

use faer::Mat;

use crate::geometry::{proximity, Aabb, Bvh, Proximity, Shape};
use crate::kinematics::KinData;
use crate::model::{JointId, Model};

/// Damper settings, in metres and m/s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClearanceSettings {
    /// d_i: below this distance a pair is constrained. Default 0.15 m.
    pub influence: f64,
    /// d_s: the distance the damper never lets a pair go below. Default 0.03 m.
    pub safety: f64,
    /// ξ: the approach speed allowed at d_i. Default 0.2 m/s.
    pub speed: f64,
    /// At most this many pairs within influence are dampers in a step, the
    /// nearest; the rest are counted ([`Clearance::dropped`]). Default 256.
    pub max_dampers: usize,
}

impl Default for ClearanceSettings {
    fn default() -> Self {
        Self { influence: 0.15, safety: 0.03, speed: 0.2, max_dampers: 256 }
    }
}

/// A body: a shape on a link (at the zero configuration, in the space
/// frame) or, with no joint, a fixed obstacle.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Body name, used in pair names and reports.
    pub name: String,
    /// The joint whose link carries the body; `None` for a fixed obstacle.
    pub joint: Option<JointId>,
    /// The shape in the space frame (for a link, at the zero configuration).
    pub shape: Shape,
}

/// The bodies of a problem, which of their pairs are watched, and the
/// damper settings.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct World {
    /// Link shapes (joint set) and obstacles (no joint).
    pub bodies: Vec<Body>,
    /// The velocity-damper settings.
    pub settings: ClearanceSettings,
    /// Which two link bodies make a pair.
    pub link_pairs: LinkPairs,
    /// Pairs of bodies never watched, by name, in either order: links
    /// adjacent in the tree or declared never to collide (a URDF's, by its
    /// SRDF's `disable_collisions`). A link–obstacle pair may be listed too.
    pub ignored: Vec<(String, String)>,
}

/// Which link bodies are paired for self-collision.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LinkPairs {
    /// Bodies of different branches: neither body's joint carries the
    /// other's. For robots written out, whose capsules run from joint to
    /// joint and meet along a chain.
    #[default]
    AcrossBranches,
    /// Any two bodies on different joints' links, as MoveIt and pinocchio
    /// pair a URDF's collision objects; the adjacent ones are left out by
    /// [`World::ignored`].
    AllLinks,
}

/// A pair within influence this step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Near {
    /// The pair (see [`Clearance::pair_names`]).
    pub pair: usize,
    /// Distance, witness points and normal of the pair this step.
    pub proximity: Proximity,
}

/// Per-step clearance data: the pairs within influence, their distance
/// gradients, and the smallest distance of all.
///
/// Pairs are numbered: first the watched link–link pairs, then link i of
/// the links against obstacle k as `link_pairs + i · obstacles + k`.
pub struct Clearance {
    world: World,
    /// Bodies on links and obstacles, as indices into the world's bodies.
    links: Vec<usize>,
    obstacles: Vec<usize>,
    /// Link–link pairs (indices into `links`), as [`World::link_pairs`]
    /// says, less the ignored ones.
    link_pairs: Vec<(usize, usize)>,
    /// Link–obstacle pairs closer than d_s at the zero configuration (parts
    /// that touch by design) or ignored, sorted: never watched.
    touching: Vec<usize>,
    bvh: Bvh,
    /// The links' shapes this step.
    placed: Vec<Shape>,
    near: Vec<Near>,
    /// ∂d/∂θ of each pair in `near` (row i for `near[i]`; rows × nq).
    pub gradient: Mat<f64>,
    min_distance: f64,
    dropped: usize,
}

impl Clearance {
    /// Sets up the watched pairs of `world` for `model`: link–link pairs as
    /// [`World::link_pairs`] says and link–obstacle pairs, leaving out the
    /// [`World::ignored`] ones and those closer than d_s at the zero
    /// configuration (parts that touch by design).
    pub fn new(model: &Model, world: World) -> Self {
        let (links, obstacles): (Vec<usize>, Vec<usize>) =
            (0..world.bodies.len()).partition(|&i| world.bodies[i].joint.is_some());
        let safety = world.settings.safety;
        let ignored: HashSet<(&str, &str)> =
            world.ignored.iter().flat_map(|(a, b)| [(a.as_str(), b.as_str()), (b.as_str(), a.as_str())]).collect();
        let is_ignored = |i: usize, k: usize| ignored.contains(&(&world.bodies[i].name, &world.bodies[k].name));
        let mut link_pairs = Vec::new();
        for (a, &i) in links.iter().enumerate() {
            for (b, &k) in links.iter().enumerate().skip(a + 1) {
                let (x, y) = (world.bodies[i].joint.unwrap(), world.bodies[k].joint.unwrap());
                let paired = match world.link_pairs {
                    LinkPairs::AcrossBranches => !model.is_ancestor(x, y) && !model.is_ancestor(y, x),
                    LinkPairs::AllLinks => x != y,
                };
                if paired
                    && !is_ignored(i, k)
                    && proximity(&world.bodies[i].shape, &world.bodies[k].shape).distance >= safety
                {
                    link_pairs.push((a, b));
                }
            }
        }
        let shapes: Vec<Shape> = obstacles.iter().map(|&o| world.bodies[o].shape).collect();
        let bvh = Bvh::new(&shapes);
        let mut touching = Vec::new();
        for (a, &i) in links.iter().enumerate() {
            let link = &world.bodies[i].shape;
            let pair = |k: usize| link_pairs.len() + a * obstacles.len() + k;
            if !ignored.is_empty() {
                touching.extend((0..obstacles.len()).filter(|&k| is_ignored(i, obstacles[k])).map(pair));
            }
            bvh.within(&Aabb::of(link), safety, |k| {
                if proximity(link, &shapes[k]).distance < safety && !is_ignored(i, obstacles[k]) {
                    touching.push(pair(k));
                }
            });
        }
        touching.sort_unstable();
        let capacity = world.settings.max_dampers.min(link_pairs.len() + links.len() * obstacles.len());
        Self {
            placed: links.iter().map(|&i| world.bodies[i].shape).collect(),
            near: Vec::with_capacity(capacity),
            gradient: Mat::zeros(capacity, model.nq()),
            min_distance: f64::INFINITY,
            dropped: 0,
            links,
            obstacles,
            link_pairs,
            touching,
            bvh,
            world,
        }
    }

    /// The number of watched pairs.
    pub fn len(&self) -> usize {
        self.link_pairs.len() + self.links.len() * self.obstacles.len() - self.touching.len()
    }

    /// Are no pairs watched?
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The most pairs that can be dampers in one step.
    pub fn capacity(&self) -> usize {
        self.gradient.nrows()
    }

    /// The damper settings.
    pub fn settings(&self) -> &ClearanceSettings {
        &self.world.settings
    }

    /// The two bodies of pair `p`, as indices into the world's bodies.
    pub fn pair_bodies(&self, p: usize) -> (usize, usize) {
        match self.link_pairs.get(p) {
            Some(&(a, b)) => (self.links[a], self.links[b]),
            None => {
                let k = p - self.link_pairs.len();
                let n = self.obstacles.len();
                (self.links[k / n], self.obstacles[k % n])
            }
        }
    }

    /// The watched pairs' numbers, in order.
    pub fn watched(&self) -> impl Iterator<Item = usize> + '_ {
        let all = self.link_pairs.len() + self.links.len() * self.obstacles.len();
        (0..all).filter(|p| self.touching.binary_search(p).is_err())
    }

    /// Names of the two bodies of pair `p`.
    pub fn pair_names(&self, p: usize) -> (&str, &str) {
        let (a, b) = self.pair_bodies(p);
        (&self.world.bodies[a].name, &self.world.bodies[b].name)
    }

    /// The pairs within influence this step, up to the capacity.
    pub fn near(&self) -> &[Near] {
        &self.near
    }

    /// Pairs within influence this step that found no room.
    pub fn dropped(&self) -> usize {
        self.dropped
    }

    /// Proximities and gradients at the kinematics in `kin`.
    pub fn update(&mut self, model: &Model, kin: &KinData) {
        let influence = self.world.settings.influence;
        for (s, &i) in self.placed.iter_mut().zip(&self.links) {
            let body = &self.world.bodies[i];
            *s = body.shape.transformed(kin.joint_prefix(body.joint.expect("a link body")));
        }
        self.near.clear();
        self.dropped = 0;
        let mut min_distance = f64::INFINITY;
        let (placed, capacity) = (&self.placed, self.gradient.nrows());
        let (near, dropped) = (&mut self.near, &mut self.dropped);
        let mut keep = |pair: usize, prox: Proximity| {
            if prox.distance >= influence {
                return;
            }
            if near.len() < capacity {
                near.push(Near { pair, proximity: prox });
                return;
            }
            *dropped += 1;
            // Full: the farthest kept pair gives way to a nearer one.
            let far =
                (0..near.len()).max_by(|&a, &b| near[a].proximity.distance.total_cmp(&near[b].proximity.distance));
            if let Some(f) = far.filter(|&f| near[f].proximity.distance > prox.distance) {
                near[f] = Near { pair, proximity: prox };
            }
        };
        for (p, &(a, b)) in self.link_pairs.iter().enumerate() {
            let prox = proximity(&placed[a], &placed[b]);
            min_distance = min_distance.min(prox.distance);
            keep(p, prox);
        }
        let first = self.link_pairs.len();
        let count = self.obstacles.len();
        for (a, link) in placed.iter().enumerate() {
            let aabb = Aabb::of(link);
            let obstacle = |k: usize| &self.world.bodies[self.obstacles[k]].shape;
            let watched = |k: usize| self.touching.binary_search(&(first + a * count + k)).is_err();
            self.bvh.within(&aabb, influence, |k| {
                if watched(k) {
                    let prox = proximity(link, obstacle(k));
                    min_distance = min_distance.min(prox.distance);
                    keep(first + a * count + k, prox);
                }
            });
            // Beyond influence only the distance is wanted.
            min_distance = self.bvh.nearest(&aabb, min_distance, |k| {
                if watched(k) {
                    proximity(link, obstacle(k)).distance
                } else {
                    f64::INFINITY
                }
            });
        }
        self.min_distance = min_distance;
        self.near.sort_unstable_by_key(|n| n.pair);
        for (row, n) in self.near.iter().enumerate() {
            let (a, b) = self.pair_bodies(n.pair);
            let (ja, jb) = (self.world.bodies[a].joint, self.world.bodies[b].joint);
            let prox = n.proximity;
            for j in 0..model.nq() {
                self.gradient[(row, j)] = 0.0;
            }
            // Every joint of the tree; a mimic follower's adds to its variable's.
            for j in model.tree_joint_ids() {
                let tw = kin.joint_twist(j);
                let (v, w) = (tw.fixed_rows::<3>(0), tw.fixed_rows::<3>(3));
                let carries = |joint: Option<JointId>| joint.is_some_and(|l| model.is_ancestor(j, l));
                let mut g = 0.0;
                if carries(jb) {
                    g += prox.normal.dot(&(v + w.cross(&prox.point_b)));
                }
                if carries(ja) {
                    g -= prox.normal.dot(&(v + w.cross(&prox.point_a)));
                }
                let c = model.coordinate(j);
                self.gradient[(row, c.variable.index())] += c.multiplier * g;
            }
        }
    }

    /// The damper of near pair `i`: −∇d · θ̇ ≤ bound.
    pub fn damper(&self, i: usize) -> f64 {
        let s = &self.world.settings;
        s.speed * (self.near[i].proximity.distance - s.safety) / (s.influence - s.safety)
    }

    /// The smallest distance over the watched pairs this step (∞ with none).
    pub fn min_distance(&self) -> f64 {
        self.min_distance
    }
}
