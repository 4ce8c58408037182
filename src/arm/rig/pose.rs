//! What the muscles and gravity do in a [`Rig`]'s present pose, read through Rapier's body
//! Jacobians (what the physics applies): path lengths, moment arms, the generalized torques of
//! given tensions and of gravity; and the rig's static model.

use super::{mb_ref, Rig, RigError};
use crate::math::{Real, Vector};
use crate::model::{ArmModel, StaticState};

impl Rig {
    /// Path lengths in the current pose, spec order, m.
    pub fn muscle_lengths(&self) -> Result<Vec<Real>, RigError> {
        self.check_muscles()?;
        self.muscle_handles
            .iter()
            .map(|&h| Ok(self.muscles[h].length_in(&self.world.bodies)?))
            .collect()
    }

    /// Moment arms `r = -dl/dtheta` (m) in the current pose: `[muscle][joint]`, by virtual work
    /// through Rapier's body Jacobians.
    pub fn moment_arms(&self) -> Result<Vec<Vec<Real>>, RigError> {
        self.check_muscles()?;
        let (multibody, dofs) = self.joint_dofs()?;
        let mut generalized = Vec::new();
        self.muscle_handles
            .iter()
            .map(|&h| {
                self.muscles[h].moment_arms_in(
                    &self.world.bodies,
                    &self.world.multibody_joints,
                    multibody,
                    &mut generalized,
                )?;
                Ok(dofs
                    .iter()
                    .map(|&dof| generalized.get(dof).copied().unwrap_or(0.0))
                    .collect())
            })
            .collect()
    }

    /// The muscles' generalized torques on each joint (N m, spec order) in the current pose for
    /// the given tensions (N, spec order): `tau_j = sum_m T_m r_mj`, by virtual work of the forces
    /// `T d_i` at the path points through Rapier's body Jacobians (what the physics applies).
    pub fn joint_torques_for(&self, tensions_n: &[Real]) -> Result<Vec<Real>, RigError> {
        self.check_muscles()?;
        self.check_count("tensions", tensions_n.len(), self.muscle_handles.len())?;
        let (multibody, dofs) = self.joint_dofs()?;
        let ndofs = mb_ref(&self.world, multibody).map_or(0, |mb| mb.ndofs());
        let mut generalized = vec![0.0; ndofs];
        let mut samples = Vec::new();
        for (&handle, &tension) in self.muscle_handles.iter().zip(tensions_n) {
            if tension == 0.0 {
                continue;
            }
            let muscle = &self.muscles[handle];
            muscle.sample_in(&self.world.bodies, &mut samples)?;
            for (attachment, sample) in muscle.attachments().iter().zip(&samples) {
                if let Some(body) = self.world.bodies.get(attachment.body) {
                    crate::path::add_generalized_force(
                        &self.world.multibody_joints,
                        multibody,
                        attachment.body,
                        body,
                        sample.point_in_world,
                        tension * sample.force_direction,
                        &mut generalized,
                    );
                }
            }
        }
        Ok(dofs
            .iter()
            .map(|&dof| generalized.get(dof).copied().unwrap_or(0.0))
            .collect())
    }

    /// The generalized torques of gravity on each joint (N m, spec order) in the current pose,
    /// from the bodies' masses and centres of mass as Rapier has them, through Rapier's body
    /// Jacobians (zero without gravity).
    pub fn gravity_torques(&self) -> Result<Vec<Real>, RigError> {
        let (multibody, dofs) = self.joint_dofs()?;
        let ndofs = mb_ref(&self.world, multibody).map_or(0, |mb| mb.ndofs());
        let mut generalized = vec![0.0; ndofs];
        let gravity = self.world.gravity;
        if gravity != Vector::ZERO {
            for &(_, handle) in &self.bodies[1..] {
                if let Some(body) = self.world.bodies.get(handle) {
                    crate::path::add_generalized_force(
                        &self.world.multibody_joints,
                        multibody,
                        handle,
                        body,
                        crate::path::center_of_mass_in_world(body),
                        body.mass() * gravity,
                        &mut generalized,
                    );
                }
            }
        }
        Ok(dofs
            .iter()
            .map(|&dof| generalized.get(dof).copied().unwrap_or(0.0))
            .collect())
    }

    /// The arm's static model ([`ArmModel::of_rig`]), after the rig's own checks.
    pub fn model(&self) -> Result<ArmModel, RigError> {
        self.check_intact()?;
        Ok(ArmModel::of_rig(self)?)
    }

    /// The static state (torques, stiffness matrix, steady tensions) at the present pose and
    /// activations, from [`Self::model`].
    pub fn static_state(&self) -> Result<StaticState, RigError> {
        Ok(self
            .model()?
            .state(&self.joint_angles()?, &self.activations())?)
    }

    /// The muscles' generalized torques on each joint for their current tensions, N m.
    pub fn joint_torques(&self) -> Result<Vec<Real>, RigError> {
        self.joint_torques_for(&self.tensions())
    }
}
