//! [`Rig`]: an [`ArmSpec`] built into a Rapier world with its muscles and named joints.

mod joints;
mod pose;

use super::game::JointHandle;
use super::spec::{length_range_model, with_length_range, ArmSpec, SpecError, GROUND};
use crate::error::MuscleError;

use crate::math::{Real, Vector};
use crate::muscle::{MuscleHandle, MuscleSet, MIN_SEGMENT_LENGTH_M};
use crate::rapier::dynamics::{
    Multibody, MultibodyIndex, MultibodyJointHandle, RevoluteJointBuilder, RigidBodyBuilder,
    RigidBodyHandle,
};
use crate::rapier::pipeline::PhysicsWorld;
use crate::rapier::prelude::MassProperties;
use thiserror::Error;

/// Internal PGS iterations used when Coulomb joint friction is on (friction creeps at fewer when
/// load reaches two coupled joints).
const FRICTION_PGS_ITERATIONS: usize = 16;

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
    /// Builds the world described by `spec` (validated first), at zero joint angles.
    pub fn from_spec(spec: &ArmSpec) -> Result<Self, SpecError> {
        spec.validate()?;
        let sim = &spec.simulation;
        let mut world = PhysicsWorld::new();
        world.gravity = sim.gravity.map_or(Vector::ZERO, Vector::from);
        world.integration_parameters.dt = sim.dt_secs;
        world.integration_parameters.num_solver_iterations = sim.substeps;
        let any_friction = sim.joint_friction > 0.0
            || spec
                .joints
                .iter()
                .any(|j| j.friction.is_some_and(|f| f > 0.0));
        if any_friction {
            if cfg!(feature = "f32-rapier-0-35") {
                return Err(SpecError::NeedsRapier036 {
                    what: "joint friction",
                    fix: "set simulation.joint_friction and every joint's friction to 0",
                });
            }
            world.integration_parameters.num_internal_pgs_iterations = FRICTION_PGS_ITERATIONS;
        }

        let ground = world.bodies.insert(RigidBodyBuilder::fixed());
        let mut bodies: Vec<(String, RigidBodyHandle)> = vec![(GROUND.to_string(), ground)];
        // Body origins in world at zero angles (every frame is aligned with the world's).
        let mut origins: Vec<Vector> = vec![Vector::ZERO];
        let mut joint_handles = Vec::with_capacity(spec.joints.len());
        for index in spec.joint_order()? {
            let joint = &spec.joints[index];
            let parent_slot = bodies
                .iter()
                .position(|(n, _)| *n == joint.parent)
                .ok_or_else(|| SpecError::NotATree {
                    joint: joint.name.clone(),
                })?;
            let body_spec = spec
                .bodies
                .iter()
                .find(|b| b.name == joint.child)
                .ok_or_else(|| SpecError::NotATree {
                    joint: joint.name.clone(),
                })?;
            let parent_anchor = Vector::from(joint.parent_anchor);
            let child_anchor = Vector::from(joint.child_anchor);
            let origin = origins[parent_slot] + parent_anchor - child_anchor;
            let com = Vector::from(body_spec.center_of_mass());
            let body = world.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(origin)
                    .additional_mass_properties(MassProperties::new(
                        com,
                        body_spec.mass_kg,
                        body_spec.inertia(),
                    ))
                    .can_sleep(false),
            );
            let revolute = RevoluteJointBuilder::new()
                .local_anchor1(parent_anchor)
                .local_anchor2(child_anchor)
                .limits(joint.limits_rad);
            let handle = world
                .multibody_joints
                .insert(bodies[parent_slot].1, body, revolute, true)
                .ok_or_else(|| SpecError::NotATree {
                    joint: joint.name.clone(),
                })?;
            // Rapier derives a body's mass properties from `additional_mass_properties` only at
            // its first step: do it now, so centres of mass and Jacobians are right from the start.
            world.bodies[body].recompute_mass_properties_from_colliders(&world.colliders);
            bodies.push((joint.child.clone(), body));
            origins.push(origin);
            joint_handles.push((index, handle, body));
        }

        // Forward kinematics fixes the root (the ground) and the degrees of freedom.
        let first_child = joint_handles[0].2;
        let multibody = world
            .multibody_joints
            .rigid_body_link(first_child)
            .map(|l| l.multibody)
            .ok_or_else(|| SpecError::NotATree {
                joint: spec.joints[0].name.clone(),
            })?;
        let mb = world
            .multibody_joints
            .get_multibody_mut(multibody)
            .ok_or_else(|| SpecError::NotATree {
                joint: spec.joints[0].name.clone(),
            })?;
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);

        let mut joints: Vec<RigJoint> = Vec::with_capacity(spec.joints.len());
        for (index, joint_spec) in spec.joints.iter().enumerate() {
            let &(_, handle, child) = joint_handles
                .iter()
                .find(|(i, _, _)| *i == index)
                .ok_or_else(|| SpecError::NotATree {
                    joint: joint_spec.name.clone(),
                })?;
            let (link_id, parent_link, dof) = world
                .multibody_joints
                .rigid_body_link(child)
                .and_then(|l| Some((l.id, mb_ref(&world, multibody)?.link(l.id)?)))
                .and_then(|(id, l)| Some((id, l.parent_id()?, l.assembly_id())))
                .ok_or_else(|| SpecError::NotATree {
                    joint: joint_spec.name.clone(),
                })?;
            let parent_joint = spec
                .joints
                .iter()
                .position(|j| j.child == joint_spec.parent);
            joints.push(RigJoint {
                name: joint_spec.name.clone(),
                handle,
                child,
                link_id,
                parent_link,
                dof,
                parent_joint,
                limits_rad: joint_spec.limits_rad,
            });
        }
        if let Some(mb) = world.multibody_joints.get_multibody_mut(multibody) {
            for (joint, joint_spec) in joints.iter().zip(&spec.joints) {
                mb.damping_mut()[joint.dof] = joint_spec.damping.unwrap_or(sim.joint_damping);
                // Rapier 0.35 has no joint friction; the spec was refused above if it asks for any.
                #[cfg(not(feature = "f32-rapier-0-35"))]
                {
                    mb.frictions_mut()[joint.dof] =
                        joint_spec.friction.unwrap_or(sim.joint_friction);
                }
            }
        }

        let mut muscles = MuscleSet::new();
        muscles.set_coupling(sim.coupling);
        let mut muscle_handles = Vec::with_capacity(spec.muscles.len());
        let named: Vec<(&str, RigidBodyHandle)> =
            bodies.iter().map(|(n, h)| (n.as_str(), *h)).collect();
        let arm_joints: Vec<JointHandle> = joints
            .iter()
            .map(|j| JointHandle::Multibody(j.handle))
            .collect();
        let range_model = length_range_model(spec, &world, &arm_joints)?;
        for muscle_spec in &spec.muscles {
            let builder =
                with_length_range(muscle_spec.builder(&named, 1.0)?, range_model.as_ref())?;
            muscle_handles.push(muscles.insert(builder.build(&world.bodies)?));
        }
        Ok(Self {
            world,
            muscles,
            spec: spec.clone(),
            joints,
            muscle_handles,
            bodies,
            multibody,
            intact_at_epoch: None,
        })
    }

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
