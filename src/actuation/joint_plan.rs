//! The joint plan: which muscle loads sit on which links of which multibody, and every free
//! degree of freedom of those multibodies. It is made from the loads' links and the world in one
//! go and never changed after; each step checks it against the world once
//! ([`JointPlan::holds`]), and anything it relies on changing makes a new one.

use crate::rapier::dynamics::{
    Multibody, MultibodyIndex, MultibodyJointSet, MultibodyLinkId, RigidBodyHandle, RigidBodySet,
};
use crate::rapier::math::SPATIAL_DIM;

/// The multibodies the joint channel drives, made from the loads' links and the world in one go
/// and never changed after: [`JointPlan::holds`] checks it every step, and anything it relies on
/// changing makes a new one.
#[derive(Clone, Debug)]
pub(crate) struct JointPlan {
    /// Each load's link when the plan was made.
    links: Vec<Option<MultibodyLinkId>>,
    pub(crate) multibodies: Vec<PlannedMultibody>,
}

#[derive(Clone, Debug)]
pub(crate) struct PlannedMultibody {
    pub(crate) index: MultibodyIndex,
    /// The root moves by itself: its links take body forces instead.
    pub(crate) free: bool,
    pub(crate) ndofs: usize,
    /// Every link, in Rapier's order (the root first): its body, locked axes and parent.
    links: Vec<(RigidBodyHandle, u8, Option<usize>)>,
    /// Every load on one of its links: `(load slot, link id)`.
    pub(crate) loads: Vec<(usize, usize)>,
    pub(crate) dofs: Vec<PlannedDof>,
}

/// One free degree of freedom of a planned multibody.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlannedDof {
    pub(crate) link_id: usize,
    /// The link's body (the joint's handle).
    pub(crate) body: RigidBodyHandle,
    /// The spatial axis and its index among the multibody's generalized coordinates.
    pub(crate) axis: usize,
    pub(crate) dof: usize,
}

impl JointPlan {
    /// The plan for the loads' links as read this step (`links`: each load slot's link, if the
    /// joint channel may carry its load).
    pub(crate) fn new(
        links: impl Iterator<Item = Option<MultibodyLinkId>>,
        bodies: &RigidBodySet,
        multibodies: &MultibodyJointSet,
    ) -> Self {
        let links: Vec<Option<MultibodyLinkId>> = links.collect();
        let mut planned: Vec<PlannedMultibody> = Vec::new();
        for (slot, link) in links.iter().enumerate() {
            let Some(link) = *link else { continue };
            let position = planned.iter().position(|d| d.index == link.multibody);
            let entry = match position {
                Some(i) => &mut planned[i],
                None => {
                    // `read` found the multibody this step.
                    let Some(multibody) = multibodies.get_multibody(link.multibody) else {
                        continue;
                    };
                    planned.push(PlannedMultibody::new(link.multibody, multibody, bodies));
                    planned.last_mut().expect("just pushed")
                }
            };
            entry.loads.push((slot, link.id));
        }
        Self {
            links,
            multibodies: planned,
        }
    }

    /// `true` if the world is still what the plan was made from: every load on the same link,
    /// every planned multibody with the same links, joints and root.
    #[inline]
    pub(crate) fn holds(
        &self,
        links: impl ExactSizeIterator<Item = Option<MultibodyLinkId>>,
        bodies: &RigidBodySet,
        multibodies: &MultibodyJointSet,
    ) -> bool {
        self.links.len() == links.len()
            && self
                .links
                .iter()
                .zip(links)
                .all(|(planned, now)| *planned == now)
            && self.multibodies.iter().all(|planned| {
                multibodies
                    .get_multibody(planned.index)
                    .is_some_and(|multibody| planned.matches(multibody, bodies))
            })
    }
}

impl PlannedMultibody {
    fn new(index: MultibodyIndex, multibody: &Multibody, bodies: &RigidBodySet) -> Self {
        let mut links = Vec::new();
        let mut dofs = Vec::new();
        for (link_id, link) in multibody.links().enumerate() {
            let locked_axes = link.joint.data.locked_axes.bits();
            links.push((link.rigid_body_handle(), locked_axes, link.parent_id()));
            let free_axes = (0..SPATIAL_DIM).filter(|axis| (locked_axes >> axis) & 1 == 0);
            for (k, axis) in free_axes.enumerate() {
                dofs.push(PlannedDof {
                    link_id,
                    body: link.rigid_body_handle(),
                    axis,
                    dof: link.assembly_id() + k,
                });
            }
        }
        Self {
            index,
            free: !root_stays_put(multibody, bodies),
            ndofs: multibody.ndofs(),
            links,
            loads: Vec::new(),
            dofs,
        }
    }

    #[inline]
    fn matches(&self, multibody: &Multibody, bodies: &RigidBodySet) -> bool {
        multibody.ndofs() == self.ndofs
            && multibody.num_links() == self.links.len()
            && multibody.links().zip(&self.links).all(|(link, planned)| {
                (
                    link.rigid_body_handle(),
                    link.joint.data.locked_axes.bits(),
                    link.parent_id(),
                ) == *planned
            })
            && self.free != root_stays_put(multibody, bodies)
    }
}

/// `true` if the multibody's root neither is dynamic nor has degrees of freedom of its own: the
/// generalized forces of its joints then describe every effect of a force on its links.
#[inline]
pub(crate) fn root_stays_put(multibody: &Multibody, bodies: &RigidBodySet) -> bool {
    let root = multibody.root();
    root.joint().ndofs() == 0
        && bodies
            .get(root.rigid_body_handle())
            .is_some_and(|b| !b.is_dynamic())
}
