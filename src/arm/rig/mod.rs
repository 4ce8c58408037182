//! [`Rig`]: an [`ArmSpec`] built into a Rapier world with its muscles and named joints.

mod build;
mod joints;
mod pose;

use super::spec::ArmSpec;
use crate::error::MuscleError;

use crate::math::{Real, Vector};
use crate::muscle::{MuscleHandle, MuscleSet, MIN_SEGMENT_LENGTH_M};
use crate::rapier::dynamics::{Multibody, MultibodyIndex, MultibodyJointHandle, RigidBodyHandle};
use crate::rapier::pipeline::PhysicsWorld;
use thiserror::Error;

/// What went wrong while driving a rig.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum RigError {
    /// The muscle layer refused a value or could not step.
    #[error(transparent)]
    Muscle(#[from] MuscleError),
    /// A list of per-muscle or per-joint values has the wrong length.
    #[error("{what}: got {got} value(s), the arm `{arm}` needs {expected} ({names})")]
    WrongCount {
        /// What the values are (`activations`, `joint angles`, ...).
        what: &'static str,
        /// How many were given.
        got: usize,
        /// How many are needed.
        expected: usize,
        /// The arm's name.
        arm: String,
        /// The names the values are for, in order.
        names: String,
    },
    /// A muscle of the arm was removed from the rig's muscle set.
    #[error("muscle `{muscle}` of arm `{arm}` was removed from the rig's muscle set: rebuild the rig from its spec (with the muscle taken out of the spec)")]
    MissingMuscle {
        /// The muscle's name in the spec.
        muscle: String,
        /// The arm.
        arm: String,
    },
    /// A joint of the arm is no longer where the rig can drive it: its multibody joint was
    /// removed from (or replaced in) the rig's world, or the arm's joints no longer form one
    /// multibody.
    #[error("joint `{joint}` of arm `{arm}` is no longer a revolute joint of the arm's multibody in the rig's world (its multibody joint was removed or replaced, or the arm was split): put it back as it was, or rebuild the rig from its spec")]
    MissingJoint {
        /// The joint's name in the spec.
        joint: String,
        /// The arm.
        arm: String,
    },
    /// The arm's static model could not be read or asked.
    #[error(transparent)]
    Model(#[from] crate::model::ModelError),
    /// A saved rig state could not be written or read back.
    #[error("rig state: {message}")]
    State {
        /// What the serializer said.
        message: String,
    },
    /// A joint angle that is not finite.
    #[error("joint `{joint}`: angle {value} rad is not finite")]
    NonFiniteAngle {
        /// The joint.
        joint: String,
        /// The rejected angle.
        value: Real,
    },
    /// A muscle's path shrank to (almost) zero length during the motion: its attachments met,
    /// where its direction and force are undefined.
    #[error(
        "muscle `{muscle}` of arm `{arm}`: its path length fell to {length_m} m and passes \
         through zero as the arm moves (its attachments meet), where its direction is \
         undefined: move its attachments apart or limit the joints so they cannot meet"
    )]
    DegeneratePath {
        /// The arm.
        arm: String,
        /// The muscle.
        muscle: String,
        /// Its path length, m.
        length_m: Real,
    },
}

/// A joint of a rig: where its degree of freedom lives in the multibody.
///
/// `link_id`, `parent_link` and `dof` are where the joint was at the rig's last look: at build,
/// at every [`Rig::set_joint_angles`] and [`Rig::from_json`], and at a [`Rig::step`] after an
/// edit of [`Rig::world`] moved the arm to another multibody (e.g. a multibody joint removed and
/// inserted again). The rig's accessors ([`Rig::joint_angle`], [`Rig::moment_arms`], ...) always
/// look the joints up in the world as it is.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RigJoint {
    /// The joint's name in the spec.
    pub name: String,
    /// Rapier's handle of the multibody joint.
    pub handle: MultibodyJointHandle,
    /// The child body.
    pub child: RigidBodyHandle,
    /// The multibody link of the child body.
    pub link_id: usize,
    /// The multibody link of the parent body.
    #[serde(default)]
    pub parent_link: usize,
    /// The index of the joint's angle among the multibody's generalized coordinates.
    pub dof: usize,
    /// Index (into the rig's joints) of the parent joint, if the parent is not the ground.
    pub parent_joint: Option<usize>,
    /// Lower and upper limits, rad.
    pub limits_rad: [Real; 2],
}

/// Where a joint is in its multibody (see [`RigJoint`]).
struct JointPlace {
    link_id: usize,
    parent_link: usize,
    dof: usize,
}

/// A Rapier world holding an arm, its muscles, and the joints by name.
///
/// Bodies never sleep, gravity is the spec's (none by default), joints are multibody revolute
/// joints with limits.
/// A rig serialises whole (world, muscles with their tensions, names): see [`Rig::to_json`].
#[derive(serde::Serialize, serde::Deserialize)]
pub struct Rig {
    /// The physics world (bodies, multibody joints, pipeline, integration parameters).
    pub world: PhysicsWorld,
    /// The arm's muscles.
    pub muscles: MuscleSet,
    spec: ArmSpec,
    joints: Vec<RigJoint>,
    muscle_handles: Vec<MuscleHandle>,
    bodies: Vec<(String, RigidBodyHandle)>,
    multibody: MultibodyIndex,
    /// The muscle set's removal epoch when [`Rig::check_intact`] last passed in [`Rig::step`].
    #[serde(skip)]
    intact_at_epoch: Option<u64>,
}

impl Rig {
    /// The whole state (world, muscles and their tensions, joints by name) as JSON. Restored with
    /// [`Rig::from_json`], a run continues bit-identically (floats are written so that they read
    /// back exactly).
    pub fn to_json(&self) -> Result<String, RigError> {
        serde_json::to_string(self).map_err(|e| RigError::State {
            message: e.to_string(),
        })
    }

    /// A rig restored from [`Rig::to_json`].
    pub fn from_json(text: &str) -> Result<Self, RigError> {
        let rig: Self = serde_json::from_str(text).map_err(|e| RigError::State {
            message: e.to_string(),
        })?;
        rig.spec.validate().map_err(|e| RigError::State {
            message: e.to_string(),
        })?;
        let mut rig = rig;
        rig.follow_joints()?;
        Ok(rig)
    }

    /// The spec this rig was built from.
    #[must_use]
    pub fn spec(&self) -> &ArmSpec {
        &self.spec
    }

    /// The physics and muscle step, s.
    #[must_use]
    pub fn dt_secs(&self) -> Real {
        self.world.integration_parameters.dt
    }

    /// The joints, in spec order, as the rig last found them in the world (see [`RigJoint`]).
    #[must_use]
    pub fn joints(&self) -> &[RigJoint] {
        &self.joints
    }

    /// Index of the joint with this name.
    #[must_use]
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// The muscles' handles, in spec order.
    #[must_use]
    pub fn muscle_handles(&self) -> &[MuscleHandle] {
        &self.muscle_handles
    }

    /// The handle of the muscle with this name.
    #[must_use]
    pub fn muscle(&self, name: &str) -> Option<MuscleHandle> {
        self.spec
            .muscles
            .iter()
            .position(|m| m.name == name)
            .map(|i| self.muscle_handles[i])
    }

    /// The handle of a body by name (`ground` included).
    #[must_use]
    pub fn body(&self, name: &str) -> Option<RigidBodyHandle> {
        self.bodies.iter().find(|(n, _)| n == name).map(|(_, h)| *h)
    }

    /// The multibody holding the arm, as the rig last found it (see [`RigJoint`]).
    #[must_use]
    pub fn multibody(&self) -> MultibodyIndex {
        self.multibody
    }

    /// Sets every activation (spec order), N. All are checked first: on error nothing changes.
    pub fn set_activations(&mut self, activations: &[Real]) -> Result<(), RigError> {
        self.check_muscles()?;
        self.check_count("activations", activations.len(), self.muscle_handles.len())?;
        for (&handle, &a) in self.muscle_handles.iter().zip(activations) {
            let muscle = &self.muscles[handle];
            if !(a.is_finite() && a >= 0.0 && a <= muscle.max_activation()) {
                return Err(MuscleError::ActivationOutOfRange {
                    muscle: muscle.name().to_string(),
                    value: a,
                    max: muscle.max_activation(),
                }
                .into());
            }
        }
        for (&handle, &a) in self.muscle_handles.iter().zip(activations) {
            self.muscles.set_activation(handle, a)?;
        }
        Ok(())
    }

    /// The activations, spec order, N.
    #[must_use]
    pub fn activations(&self) -> Vec<Real> {
        self.muscle_handles
            .iter()
            .map(|&h| self.muscles.get(h).map_or(0.0, |m| m.activation()))
            .collect()
    }

    /// The tensions, spec order, N (0 for a removed muscle).
    #[must_use]
    pub fn tensions(&self) -> Vec<Real> {
        self.muscle_handles
            .iter()
            .map(|&h| self.muscles.get(h).map_or(0.0, |m| m.tension()))
            .collect()
    }

    /// One step: the muscles, then the physics (see [`MuscleSet::step`]), then the arm's
    /// velocities too small to be normal floats set to zero ([`flush_subnormal_velocities`]).
    ///
    /// When an edit of [`Rig::world`] has moved the arm to another multibody, the step follows
    /// the joints there (see [`RigJoint`]); if one of them is gone from the world it returns
    /// [`RigError::MissingJoint`], after the muscles and the world were stepped (as
    /// [`MuscleSet::step`] steps the muscles it can): only the arm's flush was not done. Other
    /// edits are found by the accessors, which look the joints up as the world is.
    pub fn step(&mut self) -> Result<(), RigError> {
        // Handles only go stale when a muscle is removed: check again after a removal (or a
        // replaced muscle set) only.
        let epoch = self.muscles.removal_epoch();
        if self.intact_at_epoch != Some(epoch) {
            self.check_muscles()?;
            self.intact_at_epoch = Some(epoch);
        }
        let dt = self.dt_secs();
        self.muscles
            .step(dt, &mut self.world.bodies, &mut self.world.multibody_joints)?;
        self.check_path_lengths()?;
        self.world.step();
        if !self.flush_arm() {
            // The arm's multibody is gone: an edit of the world moved the joints to another (or
            // removed one). Follow them.
            self.relocate_joints()?;
            self.flush_arm();
        }
        Ok(())
    }

    /// An error naming the first muscle whose path (as this step measured it) is shorter than
    /// [`MIN_SEGMENT_LENGTH_M`], or would pass through zero length within the step at its
    /// present lengthening velocity (a discrete step jumps over the exact zero).
    #[inline]
    fn check_path_lengths(&self) -> Result<(), RigError> {
        let dt = self.dt_secs();
        let missing = self.muscles.last_missing();
        for (handle, muscle) in self.muscles.iter() {
            let spindle = muscle.spindle();
            let length_m = spindle.length_m;
            let degenerate = length_m < MIN_SEGMENT_LENGTH_M
                || length_m + spindle.lengthening_velocity * dt < 0.0;
            // A muscle with a body gone was not measured this step.
            if degenerate && !missing.contains(&handle) {
                return Err(RigError::DegeneratePath {
                    arm: self.spec.name.clone(),
                    muscle: muscle.name().to_string(),
                    length_m,
                });
            }
        }
        Ok(())
    }

    /// [`flush_subnormal_velocities`] on the arm's multibody; `false` if the world has no
    /// multibody of that index any more (Rapier's indices are generational, so a stale one never
    /// finds another multibody).
    #[inline]
    fn flush_arm(&mut self) -> bool {
        match self
            .world
            .multibody_joints
            .get_multibody_mut(self.multibody)
        {
            Some(multibody) => {
                flush_velocities(multibody);
                true
            }
            None => false,
        }
    }

    /// The joint angles, spec order, rad (exact multibody coordinates). An error names a joint
    /// that is no longer in the world (see [`RigError::MissingJoint`]).
    pub fn joint_angles(&self) -> Result<Vec<Real>, RigError> {
        (0..self.joints.len())
            .map(|i| self.joint_angle(i).ok_or_else(|| self.missing_joint(i)))
            .collect()
    }

    /// The error for joint `index` (which exists) gone from the world.
    pub(crate) fn missing_joint(&self, index: usize) -> RigError {
        RigError::MissingJoint {
            joint: self.joints[index].name.clone(),
            arm: self.spec.name.clone(),
        }
    }

    /// The angle of joint `index` (spec order), rad; `None` if there is no such joint or it is
    /// no longer in the world.
    #[must_use]
    pub fn joint_angle(&self, index: usize) -> Option<Real> {
        self.joint_link(index)
            .map(|(_, link)| link.joint().coords()[2])
    }

    /// The angular velocity of joint `index` (spec order), rad/s; `None` as for
    /// [`Self::joint_angle`].
    #[must_use]
    pub fn joint_velocity(&self, index: usize) -> Option<Real> {
        self.joint_link(index).and_then(|(multibody, link)| {
            multibody
                .generalized_velocity()
                .get(link.assembly_id())
                .copied()
        })
    }

    /// Sets the joint angles (rad, spec order) exactly, zeroes every joint velocity and updates
    /// the bodies' poses and the multibody Jacobians.
    pub fn set_joint_angles(&mut self, angles_rad: &[Real]) -> Result<(), RigError> {
        self.check_muscles()?;
        self.follow_joints()?;
        self.check_count("joint angles", angles_rad.len(), self.joints.len())?;
        for (joint, &angle) in self.joints.iter().zip(angles_rad) {
            if !angle.is_finite() {
                return Err(RigError::NonFiniteAngle {
                    joint: joint.name.clone(),
                    value: angle,
                });
            }
        }
        let Some(mb) = self
            .world
            .multibody_joints
            .get_multibody_mut(self.multibody)
        else {
            return Ok(());
        };
        for (joint, &angle) in self.joints.iter().zip(angles_rad) {
            if let Some(link) = mb.link_mut(joint.link_id) {
                // Two displacements: to exactly 0, then to exactly the target.
                let current = link.joint.coords()[2];
                link.joint.apply_displacement(&[-current]);
                link.joint.apply_displacement(&[angle]);
            }
        }
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&self.world.bodies, false);
        mb.update_rigid_bodies(&mut self.world.bodies, true);
        for (_, handle) in &self.bodies {
            if let Some(body) = self.world.bodies.get_mut(*handle) {
                if body.is_dynamic() {
                    body.set_linvel(Vector::ZERO, false);
                    body.set_angvel(0.0, false);
                }
            }
        }
        // A jump, not a motion: the spindles start again from the bodies' (zero) velocities.
        self.muscles.forget_motion();
        Ok(())
    }

    /// The paper's start state: zero angles and velocities, zero tensions, zero activations.
    pub fn reset(&mut self) -> Result<(), RigError> {
        let zeros = vec![0.0; self.joints.len()];
        self.set_joint_angles(&zeros)?;
        for (_, muscle) in self.muscles.iter_mut() {
            muscle.set_tension(0.0)?;
            muscle.set_activation(0.0)?;
            muscle.set_act(0.0)?;
        }
        Ok(())
    }

    fn check_count(&self, what: &'static str, got: usize, expected: usize) -> Result<(), RigError> {
        if got == expected {
            return Ok(());
        }
        let names = if what == "joint angles" {
            self.spec.joint_names().join(", ")
        } else {
            self.spec.muscle_names().join(", ")
        };
        Err(RigError::WrongCount {
            what,
            got,
            expected,
            arm: self.spec.name.clone(),
            names,
        })
    }
}

/// Sets the generalized velocities of `multibody` that are below the smallest normal float
/// (`|v| < Real::MIN_POSITIVE`, about 2.2e-308 in f64) to exactly zero.
///
/// A resting arm's velocities decay under Rapier's joint damping until they stick at subnormal
/// values (e.g. 8e-322 rad/s, which the damping rounds back to itself), and x86 CPUs take a
/// microcode assist for every operation on a subnormal, which slows Rapier's step down (see
/// BENCHMARKS.md). Such a velocity is zero for any physical purpose, and exact zeros are what a
/// world that never moved holds. [`Rig::step`] calls this after every physics step; call it
/// after your own steps if you step [`Rig::world`] yourself.
pub fn flush_subnormal_velocities(
    multibodies: &mut crate::rapier::dynamics::MultibodyJointSet,
    multibody: MultibodyIndex,
) {
    if let Some(mb) = multibodies.get_multibody_mut(multibody) {
        flush_velocities(mb);
    }
}

/// The pass of [`flush_subnormal_velocities`].
fn flush_velocities(multibody: &mut Multibody) {
    for velocity in multibody.generalized_velocity_mut().as_mut_slice() {
        if velocity.abs() < Real::MIN_POSITIVE {
            *velocity = 0.0;
        }
    }
}

fn mb_ref(
    world: &PhysicsWorld,
    index: MultibodyIndex,
) -> Option<&crate::rapier::dynamics::Multibody> {
    world.multibody_joints.get_multibody(index)
}
