//! Where a [`Rig`]'s joints are in its world: checked every step in a few comparisons per joint,
//! and found again by their bodies after the user changed the world (the world and the muscle
//! set are public).

use super::{mb_ref, JointPlace, Rig, RigError, RigJoint};
use crate::actuation::is_revolute;
use crate::rapier::dynamics::{Multibody, MultibodyIndex, MultibodyLink};

impl Rig {
    /// Checks that every muscle of the spec is still in the muscle set and every joint still a
    /// revolute joint of one multibody between its spec's bodies (the set and the world are
    /// public, so a caller may have removed or replaced one).
    pub fn check_intact(&self) -> Result<(), RigError> {
        self.check_muscles()?;
        if self.joints_in_place() {
            return Ok(());
        }
        self.locate_joints().map(drop)
    }

    /// The arm's multibody and each joint's degree of freedom in it (spec order), in the world as
    /// it is (see [`Self::locate_joints`]).
    pub(super) fn joint_dofs(&self) -> Result<(MultibodyIndex, Vec<usize>), RigError> {
        if self.joints_in_place() {
            return Ok((self.multibody, self.joints.iter().map(|j| j.dof).collect()));
        }
        let (multibody, places) = self.locate_joints()?;
        Ok((
            multibody,
            places.into_iter().map(|place| place.dof).collect(),
        ))
    }

    pub(super) fn check_muscles(&self) -> Result<(), RigError> {
        match self
            .muscle_handles
            .iter()
            .position(|&h| self.muscles.get(h).is_none())
        {
            None => Ok(()),
            Some(i) => Err(RigError::MissingMuscle {
                muscle: self.spec.muscles[i].name.clone(),
                arm: self.spec.name.clone(),
            }),
        }
    }

    /// `true` if every joint is still where the rig last found it: the recorded link holds the
    /// joint's child body, under the recorded parent link, as the recorded degree of freedom of
    /// a revolute joint (a few comparisons per joint).
    #[inline]
    fn joints_in_place(&self) -> bool {
        let Some(multibody) = mb_ref(&self.world, self.multibody) else {
            return false;
        };
        self.joints.iter().all(|joint| {
            multibody
                .link(joint.link_id)
                .is_some_and(|link| joint_is_at(joint, link))
        })
    }

    /// Finds every joint in the world as it is: the arm's multibody (that of the first joint)
    /// and where each joint is in it, spec order. An error names the first joint that is not a
    /// revolute joint between its spec's parent and child bodies in that multibody.
    fn locate_joints(&self) -> Result<(MultibodyIndex, Vec<JointPlace>), RigError> {
        let mut arm = None;
        let places = (0..self.joints.len())
            .map(|index| {
                let (_, link) = self
                    .locate_joint(index)
                    .filter(|(multibody, _)| *arm.get_or_insert(*multibody) == *multibody)
                    .ok_or_else(|| self.missing_joint(index))?;
                Ok(JointPlace {
                    link_id: link.link_id(),
                    parent_link: link.parent_id().unwrap_or_default(),
                    dof: link.assembly_id(),
                })
            })
            .collect::<Result<Vec<_>, RigError>>()?;
        // `None` only without joints.
        Ok((arm.unwrap_or(self.multibody), places))
    }

    /// Joint `index`'s multibody and link, looked up from its child body in the world as it is,
    /// if that is a revolute joint from its spec's parent body.
    fn locate_joint(&self, index: usize) -> Option<(MultibodyIndex, &MultibodyLink)> {
        let joint = self.joints.get(index)?;
        let multibodies = &self.world.multibody_joints;
        let id = multibodies.rigid_body_link(joint.child)?;
        let multibody = multibodies.get_multibody(id.multibody)?;
        let link = multibody.link(id.id)?;
        let parent = multibody.link(link.parent_id()?)?.rigid_body_handle();
        let parent_spec = &self.spec.joints.get(index)?.parent;
        (is_revolute(link) && Some(parent) == self.body(parent_spec))
            .then_some((id.multibody, link))
    }

    /// Records where the joints are now (see [`Self::locate_joints`]), if they moved.
    #[inline]
    pub(super) fn follow_joints(&mut self) -> Result<(), RigError> {
        if self.joints_in_place() {
            Ok(())
        } else {
            self.relocate_joints()
        }
    }

    /// The part of [`Self::follow_joints`] after an edit of the world.
    #[cold]
    #[inline(never)]
    pub(super) fn relocate_joints(&mut self) -> Result<(), RigError> {
        let (multibody, places) = self.locate_joints()?;
        self.multibody = multibody;
        for (joint, place) in self.joints.iter_mut().zip(places) {
            joint.link_id = place.link_id;
            joint.parent_link = place.parent_link;
            joint.dof = place.dof;
        }
        Ok(())
    }

    /// Joint `index`'s multibody and link in the world as it is, if it is still a revolute joint
    /// between its spec's bodies: where the rig last found it, or else wherever it is now.
    pub(super) fn joint_link(&self, index: usize) -> Option<(&Multibody, &MultibodyLink)> {
        let joint = self.joints.get(index)?;
        let recorded = mb_ref(&self.world, self.multibody)
            .and_then(|mb| Some((mb, mb.link(joint.link_id)?)))
            .filter(|(_, link)| joint_is_at(joint, link));
        recorded.or_else(|| {
            let (multibody, link) = self.locate_joint(index)?;
            Some((mb_ref(&self.world, multibody)?, link))
        })
    }
}

/// `true` if `link` is where `joint` was recorded: its child body, under the recorded parent
/// link, as the recorded degree of freedom of a revolute joint.
fn joint_is_at(joint: &RigJoint, link: &MultibodyLink) -> bool {
    link.rigid_body_handle() == joint.child
        && link.parent_id() == Some(joint.parent_link)
        && link.assembly_id() == joint.dof
        && is_revolute(link)
}
