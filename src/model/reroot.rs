//! Base switching: the same robot re-rooted at another link, as when a
//! walking manipulator grips a handhold with one end and lets go with the
//! other.
//!
//! The link carrying frame `at` becomes the base, fixed to the world at its
//! pose at configuration `q`. The new model's zero configuration is the old
//! one moved rigidly by that pose T (every link at T), so each twist becomes
//! Ad(T) ξ, each frame T g(0) and each inertia is carried by T. Joints on the
//! path from the old base to the new one now carry their parent link from
//! their child link: their twist changes sign, so that the same coordinate
//! value still means the same relative pose of the two links. Joint
//! coordinates, limits and names are therefore unchanged; only the order of
//! the joints changes (parents first again), and [`Rerooted`] keeps the
//! permutation.

use super::{Frame, FrameId, Inertia, Joint, JointId, Model, ModelError};
use crate::geometry::World;
use crate::kinematics::{forward_kinematics, KinData};
use crate::math::Se3;

/// A model re-rooted at a frame's link, and how its joints relate to the
/// input model's.
#[derive(Clone, Debug)]
pub struct Rerooted {
    /// The re-rooted model.
    pub model: Model,
    /// Per joint of the new model: the joint of the input model it is. A
    /// joint's coordinate has the same value in both models.
    pub old_of_new: Vec<JointId>,
    /// Per joint of the new model: does it carry its former parent link now?
    pub reversed: Vec<bool>,
    /// The world pose of the new base link at the switch, T.
    pub base_pose: Se3,
    /// The inertia of the new base link, which no joint moves now (in the
    /// new model's space frame at zero): give it back to [`reroot_with_base`]
    /// at the next switch so the link's mass is not lost when it moves again.
    pub base_inertia: Inertia,
    /// Per joint of the input model: the joint of the new model that moves the
    /// same link (`None` for the link that became the base).
    mover_of_old: Vec<Option<JointId>>,
    old_base_mover: Option<JointId>,
}

impl Rerooted {
    /// Joint values (q or q̇) of the input model in the new model's order.
    #[track_caller]
    pub fn to_new(&self, old: &[f64], new: &mut [f64]) {
        assert!(old.len() == self.old_of_new.len() && new.len() == old.len(), "one value per joint");
        for (n, &o) in new.iter_mut().zip(&self.old_of_new) {
            *n = old[o.index()];
        }
    }

    /// Joint values of the new model in the input model's order.
    #[track_caller]
    pub fn to_old(&self, new: &[f64], old: &mut [f64]) {
        assert!(new.len() == self.old_of_new.len() && old.len() == new.len(), "one value per joint");
        for (n, &o) in new.iter().zip(&self.old_of_new) {
            old[o.index()] = *n;
        }
    }

    /// The joint of the new model that moves the link the input model's joint
    /// `link` moves (`None`: the input model's base link); `None` for the new
    /// base link.
    pub fn mover(&self, link: Option<JointId>) -> Option<JointId> {
        match link {
            Some(j) => self.mover_of_old[j.index()],
            None => self.old_base_mover,
        }
    }

    /// The bodies of `world` (given for the input model) for the new model:
    /// link shapes move to the joint that now carries their link, at the new
    /// zero configuration; obstacles stay. Shapes on the new base link are left
    /// out, as the input model has none on its base: they touch the links next
    /// to them by design. (Across several switches, map the first world with
    /// the composed movers so such shapes come back when their link moves.)
    pub fn world(&self, world: &World) -> World {
        let mut out = world.clone();
        out.bodies.retain(|b| b.joint.is_none_or(|j| self.mover_of_old[j.index()].is_some()));
        for body in &mut out.bodies {
            if let Some(j) = body.joint {
                body.joint = self.mover_of_old[j.index()];
                body.shape = body.shape.transformed(&self.base_pose);
            }
        }
        out
    }
}

/// Re-roots `model` at the link of frame `at`, at configuration `q`: every
/// frame's world pose at `q` is the same in both models, and so is the
/// relative pose of any two links at any configuration. The old base link is
/// massless; see [`reroot_with_base`].
///
/// # Panics
/// If `q.len() != model.nq()` (a programmer error).
#[track_caller]
pub fn reroot(model: &Model, q: &[f64], at: FrameId) -> Result<Rerooted, ModelError> {
    reroot_with_base(model, &Inertia::zero(), q, at)
}

/// [`reroot`], the old base link having inertia `base` (in `model`'s space
/// frame at zero), which the joint that now carries that link takes.
#[track_caller]
pub fn reroot_with_base(model: &Model, base: &Inertia, q: &[f64], at: FrameId) -> Result<Rerooted, ModelError> {
    assert_eq!(q.len(), model.nq(), "q has {} entries, the model {} joints", q.len(), model.nq());
    if let Some(follower) = model.followers().first() {
        let reason = "mimics another joint, and a model with mimic joints cannot be re-rooted".into();
        return Err(ModelError::Mimic { joint: follower.name.clone(), reason });
    }
    if model.floating_base().is_some() {
        return Err(ModelError::FloatingBase { reason: "cannot be re-rooted: the base already moves".into() });
    }
    if at.index() >= model.frames().len() {
        let known = model.frame_names().join(", ");
        return Err(ModelError::UnknownFrame { name: format!("#{}", at.index()), known });
    }
    let mut kin = KinData::new(model);
    forward_kinematics(model, &mut kin, q);
    let t = kin.frame_prefix(model, at);
    let n = model.nq();
    let path = model.supports(at);
    let on_path = |j: JointId| path.binary_search(&j).is_ok();
    let new_base = model.frame(at).joint;
    // A link is named by the joint that moves it in the input model (None: the
    // old base). On the path, joint p now moves the link of its old parent.
    let moved_link = |j: JointId| if on_path(j) { model.joint(j).parent } else { Some(j) };
    let parent_link = |j: JointId| if on_path(j) { Some(j) } else { model.joint(j).parent };
    // The joint (input numbering) that moves `link` in the new tree.
    let mover = |link: Option<JointId>| -> Option<JointId> {
        if link == new_base {
            return None;
        }
        match link {
            // The old base hangs from the first joint of the path.
            None => path.first().copied(),
            Some(l) if on_path(l) => path.iter().position(|&p| p == l).map(|i| path[i + 1]),
            Some(l) => Some(l),
        }
    };
    let new_parent: Vec<Option<JointId>> = model.joint_ids().map(|j| mover(parent_link(j))).collect();
    // Depth first from the new base, children in input order: parents first.
    let mut order = Vec::with_capacity(n);
    let mut stack: Vec<JointId> = model.joint_ids().rev().filter(|&j| new_parent[j.index()].is_none()).collect();
    while let Some(j) = stack.pop() {
        order.push(j);
        stack.extend(model.joint_ids().rev().filter(|&c| new_parent[c.index()] == Some(j)));
    }
    debug_assert_eq!(order.len(), n, "every joint is reached from the new base");
    let mut new_of_old = vec![JointId::new(0); n];
    for (k, &o) in order.iter().enumerate() {
        new_of_old[o.index()] = JointId::new(k);
    }
    let carry = |i: &Inertia| Inertia {
        mass: i.mass,
        com: t.transform_point(&i.com),
        rotational: t.rotation * i.rotational * t.rotation.transpose(),
    };
    let joints: Vec<Joint> = order
        .iter()
        .map(|&o| {
            let old = model.joint(o);
            let sign = if on_path(o) { -1.0 } else { 1.0 };
            let inertia = carry(moved_link(o).map_or(base, |l| &model.joint(l).inertia));
            Joint {
                name: old.name.clone(),
                kind: old.kind,
                parent: new_parent[o.index()].map(|p| new_of_old[p.index()]),
                twist: t.act_twist(&old.twist) * sign,
                limits: old.limits,
                inertia,
                armature: old.armature,
            }
        })
        .collect();
    let mover_of_old: Vec<Option<JointId>> =
        model.joint_ids().map(|j| mover(Some(j)).map(|m| new_of_old[m.index()])).collect();
    let frames: Vec<Frame> = model
        .frames()
        .iter()
        .map(|f| Frame {
            name: f.name.clone(),
            joint: mover(f.joint).map(|m| new_of_old[m.index()]),
            pose0: t * f.pose0,
        })
        .collect();
    let old_base_mover = mover(None).map(|m| new_of_old[m.index()]);
    let reversed = order.iter().map(|&o| on_path(o)).collect();
    let base_inertia = carry(new_base.map_or(base, |a| &model.joint(a).inertia));
    let coordinates = model.joint_ids().map(super::Coordinate::own).collect();
    let model = Model::assemble(model.name.clone(), joints, n, coordinates, frames, model.gravity, false);
    Ok(Rerooted { model, old_of_new: order, reversed, base_pose: t, base_inertia, mover_of_old, old_base_mover })
}
