//! [`MuscleSet`]: the arena of muscles and its step (see the stepping contract in
//! [`crate::muscle`]).

use super::{Muscle, MuscleHandle};
use crate::actuation::{Actuation, Coupling, ForceChannel, SolverSteps};
use crate::error::MuscleError;
use crate::math::Real;
use crate::rapier::data::Arena;
use crate::rapier::dynamics::{
    ImpulseJointHandle, ImpulseJointSet, IntegrationParameters, MultibodyIndex, MultibodyJointSet,
    RigidBodyHandle, RigidBodySet,
};
use crate::rapier::pipeline::PhysicsWorld;
use serde::{Deserialize, Serialize};

/// What [`MuscleSet::step`] does with a muscle whose body is gone (a despawned limb).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissingBodyPolicy {
    /// Skip it (tension 0, no force) and return [`MuscleError::MissingBodies`] naming it.
    #[default]
    Error,
    /// Skip it and return `Ok`; [`MuscleSet::last_missing`] lists it.
    Skip,
    /// Remove it from the set and return `Ok`; [`MuscleSet::last_missing`] lists it.
    Remove,
}

fn needs_rebuild() -> bool {
    true
}

/// A value no muscle set has had before (see [`MuscleSet::removal_epoch`]).
fn fresh_epoch() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// A set of muscles, stored in an arena like Rapier's body and joint sets.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MuscleSet {
    muscles: Arena<Muscle>,
    actuation: Actuation,
    /// The per-muscle load slots are not serialized: rebuild them after a restore.
    #[serde(skip, default = "needs_rebuild")]
    loads_dirty: bool,
    /// Changes whenever a muscle is removed; unique across sets (a restored set gets a new one).
    #[serde(skip, default = "fresh_epoch")]
    removal_epoch: u64,
    #[serde(default)]
    missing_body_policy: MissingBodyPolicy,
    /// The muscles the last step found without a body.
    #[serde(skip)]
    missing: Vec<MuscleHandle>,
}

impl Default for MuscleSet {
    fn default() -> Self {
        Self {
            muscles: Arena::new(),
            actuation: Actuation::default(),
            loads_dirty: false,
            removal_epoch: fresh_epoch(),
            missing_body_policy: MissingBodyPolicy::default(),
            missing: Vec::new(),
        }
    }
}

impl MuscleSet {
    /// An empty set.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// A value that changes whenever a muscle is removed from this set, and that no other set
    /// (except a clone) has had: while it is the same, every handle once valid is still valid.
    #[must_use]
    pub(crate) fn removal_epoch(&self) -> u64 {
        self.removal_epoch
    }

    /// Inserts a built muscle and returns its handle.
    pub fn insert(&mut self, muscle: Muscle) -> MuscleHandle {
        self.loads_dirty = true;
        MuscleHandle(self.muscles.insert(muscle))
    }

    /// Removes a muscle. Its force is withdrawn from the bodies at the next [`Self::step`].
    pub fn remove(&mut self, handle: MuscleHandle) -> Option<Muscle> {
        let removed = self.muscles.remove(handle.0);
        if removed.is_some() {
            self.loads_dirty = true;
            self.removal_epoch = fresh_epoch();
        }
        removed
    }

    /// The muscle with this handle, if any.
    #[must_use]
    #[inline]
    pub fn get(&self, handle: MuscleHandle) -> Option<&Muscle> {
        self.muscles.get(handle.0)
    }

    /// The muscle with this handle, if any, mutably. Changing its path is not possible; change
    /// activation, parameters, rest length or tension through its setters.
    #[must_use]
    #[inline]
    pub fn get_mut(&mut self, handle: MuscleHandle) -> Option<&mut Muscle> {
        self.muscles.get_mut(handle.0)
    }

    /// The first muscle with this name.
    #[must_use]
    pub fn find(&self, name: &str) -> Option<MuscleHandle> {
        self.iter()
            .find(|(_, muscle)| muscle.name == name)
            .map(|(handle, _)| handle)
    }

    /// Sets a muscle's activation (see [`Muscle::set_activation`]).
    pub fn set_activation(
        &mut self,
        handle: MuscleHandle,
        activation: Real,
    ) -> Result<(), MuscleError> {
        self.get_mut(handle)
            .ok_or(MuscleError::StaleHandle)?
            .set_activation(activation)
    }

    /// Number of muscles.
    #[must_use]
    pub fn len(&self) -> usize {
        self.muscles.len()
    }

    /// `true` if the set holds no muscle.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.muscles.is_empty()
    }

    /// Iterates over the muscles and their handles, in a stable order.
    pub fn iter(&self) -> impl Iterator<Item = (MuscleHandle, &Muscle)> {
        self.muscles.iter().map(|(i, m)| (MuscleHandle(i), m))
    }

    /// Iterates mutably over the muscles and their handles.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (MuscleHandle, &mut Muscle)> {
        self.muscles.iter_mut().map(|(i, m)| (MuscleHandle(i), m))
    }

    /// Advances every muscle by `dt_secs` and applies the new forces (see the module docs for
    /// the order). Call it right before the physics step, with the same `dt`.
    ///
    /// A muscle whose body is gone is skipped (tension 0, no force) and, by default, named in
    /// the returned [`MuscleError::MissingBodies`] (see [`Self::set_missing_body_policy`]); all
    /// other muscles are stepped and applied. Once warmed up this performs no heap allocation
    /// (unless it reports an error).
    pub fn step(
        &mut self,
        dt_secs: Real,
        bodies: &mut RigidBodySet,
        multibodies: &mut MultibodyJointSet,
    ) -> Result<(), MuscleError> {
        let solver = SolverSteps {
            dt_secs,
            substeps: 1,
        };
        self.step_sets(solver, bodies, None, multibodies)
    }

    /// [`Self::step`] for a world with impulse joints: a muscle whose segments each lie on one
    /// body or span one revolute impulse joint drives those joints' motors (implicitly, see
    /// [`crate::actuation`]) instead of pushing on its bodies. Use this or [`Self::step_world`]
    /// for every step of such a world. `params` are the physics step's: its `dt`, and its
    /// substeps (`num_solver_iterations`), which the motors need to read what the solver did.
    pub fn step_with_impulse_joints(
        &mut self,
        params: &IntegrationParameters,
        bodies: &mut RigidBodySet,
        impulse_joints: &mut ImpulseJointSet,
        multibodies: &mut MultibodyJointSet,
    ) -> Result<(), MuscleError> {
        self.step_sets(
            solver_steps(params),
            bodies,
            Some(impulse_joints),
            multibodies,
        )
    }

    /// [`Self::step_with_impulse_joints`] on a whole [`PhysicsWorld`], with its integration
    /// parameters.
    pub fn step_world(&mut self, world: &mut PhysicsWorld) -> Result<(), MuscleError> {
        self.step_sets(
            solver_steps(&world.integration_parameters),
            &mut world.bodies,
            Some(&mut world.impulse_joints),
            &mut world.multibody_joints,
        )
    }

    fn step_sets(
        &mut self,
        solver: SolverSteps,
        bodies: &mut RigidBodySet,
        impulse_joints: Option<&mut ImpulseJointSet>,
        multibodies: &mut MultibodyJointSet,
    ) -> Result<(), MuscleError> {
        let dt_secs = solver.dt_secs;
        // Positive and finite (NaN fails both comparisons).
        if !(dt_secs > 0.0 && dt_secs < Real::INFINITY) {
            return Err(MuscleError::InvalidTimeStep { dt_secs });
        }
        if self.loads_dirty {
            let attachments = self.muscles.iter().map(|(_, m)| m.attachments.as_slice());
            self.actuation.attach_muscles(attachments);
            self.loads_dirty = false;
        }
        self.actuation
            .prepare(bodies, impulse_joints.as_deref(), multibodies);
        self.missing.clear();
        let mut pass = self.actuation.pass(multibodies, impulse_joints.is_some());
        for (route, (index, muscle)) in self.muscles.iter_mut().enumerate() {
            let driven = pass.drive(route, |spindle, implicit, hill_step| {
                muscle.advance(spindle, dt_secs, implicit, hill_step)
            });
            if !driven {
                muscle.lose_body();
                self.missing.push(MuscleHandle(index));
            }
        }
        let dropped = self
            .actuation
            .write(solver, bodies, impulse_joints, multibodies);
        self.finish_step(dropped)
    }

    /// The end of [`Self::step`]: the load slots are made again if loads were dropped, and the
    /// muscles whose bodies are gone are dealt with as the [`MissingBodyPolicy`] says.
    #[inline(always)]
    fn finish_step(&mut self, dropped: bool) -> Result<(), MuscleError> {
        if dropped {
            self.loads_dirty = true;
        }
        if self.missing.is_empty() {
            return Ok(());
        }
        match self.missing_body_policy {
            MissingBodyPolicy::Error => Err(MuscleError::MissingBodies {
                muscles: self
                    .missing
                    .iter()
                    .filter_map(|&h| self.get(h).map(|m| m.name.clone()))
                    .collect(),
            }),
            MissingBodyPolicy::Skip => Ok(()),
            MissingBodyPolicy::Remove => {
                for handle in std::mem::take(&mut self.missing) {
                    self.remove(handle);
                    self.missing.push(handle);
                }
                Ok(())
            }
        }
    }

    /// Forgets the muscles' last lengths: the next step's spindle velocities are their bodies'
    /// velocities instead of the lengths' change over the step. Call it after moving bodies by
    /// hand (a teleport, a joint moved to other bodies): that jump is not a motion.
    pub fn forget_motion(&mut self) {
        for (_, muscle) in self.muscles.iter_mut() {
            muscle.forget_length();
        }
    }

    /// The muscles the last step found with a body gone: skipped (tension 0, no force), or
    /// removed under [`MissingBodyPolicy::Remove`].
    #[must_use]
    pub fn last_missing(&self) -> &[MuscleHandle] {
        &self.missing
    }

    /// What [`Self::step`] does with a muscle whose body is gone.
    #[must_use]
    pub fn missing_body_policy(&self) -> MissingBodyPolicy {
        self.missing_body_policy
    }

    /// Chooses what [`Self::step`] does with a muscle whose body is gone (default
    /// [`MissingBodyPolicy::Error`]).
    pub fn set_missing_body_policy(&mut self, policy: MissingBodyPolicy) {
        self.missing_body_policy = policy;
    }

    /// The muscles with an attachment on `body`.
    pub fn muscles_on(&self, body: RigidBodyHandle) -> impl Iterator<Item = MuscleHandle> + '_ {
        self.iter()
            .filter(move |(_, m)| m.attachments.iter().any(|a| a.body == body))
            .map(|(h, _)| h)
    }

    /// Removes every muscle with an attachment on `body` (call it when you despawn the body);
    /// returns them. Their forces are withdrawn at the next [`Self::step`].
    pub fn remove_muscles_on(&mut self, body: RigidBodyHandle) -> Vec<(MuscleHandle, Muscle)> {
        let handles: Vec<MuscleHandle> = self.muscles_on(body).collect();
        handles
            .into_iter()
            .filter_map(|h| self.remove(h).map(|m| (h, m)))
            .collect()
    }

    /// The generalized forces of the muscles' current tensions on every degree of freedom of
    /// `multibody` (for a revolute joint: its torque, N m), in the current pose, by virtual work.
    /// `out` is resized to the multibody's number of degrees of freedom.
    pub fn generalized_forces(
        &self,
        bodies: &RigidBodySet,
        multibodies: &MultibodyJointSet,
        multibody: MultibodyIndex,
        out: &mut Vec<Real>,
    ) -> Result<(), MuscleError> {
        let ndofs = multibodies
            .get_multibody(multibody)
            .map_or(0, |mb| mb.ndofs());
        out.clear();
        out.resize(ndofs, 0.0);
        let mut arms = Vec::new();
        for (_, muscle) in self.iter() {
            muscle.moment_arms_in(bodies, multibodies, multibody, &mut arms)?;
            for (total, arm) in out.iter_mut().zip(&arms) {
                *total += muscle.tension * arm;
            }
        }
        Ok(())
    }

    /// The generalized torque (N m) of the muscles' current tensions on the revolute joint
    /// `joint` of a multibody, in the current pose.
    pub fn joint_torque(
        &self,
        bodies: &RigidBodySet,
        multibodies: &MultibodyJointSet,
        joint: crate::rapier::dynamics::MultibodyJointHandle,
    ) -> Result<Real, MuscleError> {
        let Some((multibody, link)) = multibodies.get(joint) else {
            return Ok(0.0);
        };
        let dof = multibody.link(link).map(|l| l.assembly_id());
        let index = multibodies
            .rigid_body_link(RigidBodyHandle(joint.0))
            .map(|id| id.multibody);
        let (Some(dof), Some(index)) = (dof, index) else {
            return Ok(0.0);
        };
        let mut forces = Vec::new();
        self.generalized_forces(bodies, multibodies, index, &mut forces)?;
        Ok(forces.get(dof).copied().unwrap_or(0.0))
    }

    /// Forget what the set last added to `body`: at the next step whatever force and torque the
    /// body holds is taken as yours. Call it after you cleared a body's forces with
    /// `reset_forces`/`reset_torques` **and** added new ones before the next muscle step (a plain
    /// reset, or forces added on top of the muscles', are recognised without this).
    pub fn forget_applied_forces(&mut self, body: RigidBodyHandle) {
        self.actuation.forget_applied_forces(body);
    }

    /// Tell the set that `joint`'s data was replaced since its last step (a new `GenericJoint`
    /// assigned over it, as bevy_rapier does for a changed `ImpulseJoint` component): the motor
    /// the set wrote there is gone, and it drives the joint again at the next step (unless the
    /// new data has a motor of its own). Without this, that step's torque goes to the bodies. A
    /// joint that still holds the set's motor is left as it is.
    pub fn impulse_joint_replaced(
        &mut self,
        joint: ImpulseJointHandle,
        impulse_joints: &ImpulseJointSet,
    ) {
        self.actuation.joint_replaced(joint, impulse_joints);
    }

    /// Where the muscle forces go: joint springs or body forces (see [`crate::actuation`]).
    #[must_use]
    pub fn force_channel(&self) -> ForceChannel {
        self.actuation.channel()
    }

    /// Says whether `body` is held at rest where its owner wants it (a goal controller at its
    /// goal does this through [`crate::control::GoalController::sync`]). While such a body
    /// sleeps, the muscles wake it only for a change that would move a joint's rest by more
    /// than 1e-5 rad; any other sleeping body is woken by any change of its muscles' forces, so
    /// that Rapier's sleep does not stop an arm on its slow last approach to a rest.
    pub fn set_at_rest(&mut self, body: RigidBodyHandle, at_rest: bool) {
        self.actuation.set_at_rest(body, at_rest);
    }

    /// Chooses where the muscle forces go from the next [`Self::step`] on; what the set wrote
    /// through the other channel is withdrawn then.
    pub fn set_force_channel(&mut self, channel: ForceChannel) {
        self.actuation.set_channel(channel);
    }

    /// How the muscles' dependence on the motion within a step reaches the solver (see
    /// [`crate::actuation`]).
    #[must_use]
    pub fn coupling(&self) -> Coupling {
        self.actuation.coupling()
    }

    /// Chooses the coupling from the next [`Self::step`] on. [`Coupling::Implicit`] (the default)
    /// is what keeps strong muscles on light limbs stable; rest states do not depend on it.
    pub fn set_coupling(&mut self, coupling: Coupling) {
        self.actuation.set_coupling(coupling);
    }

    /// Your own spring `(stiffness, rest)` on `axis` of the multibody joint whose child body is
    /// `joint_body`, if the set drives that joint (joint channel): the joint holds this spring
    /// plus the muscles' generalized force.
    #[must_use]
    pub fn user_spring(&self, joint_body: RigidBodyHandle, axis: usize) -> Option<(Real, Real)> {
        self.actuation.user_spring(joint_body, axis)
    }
}

/// # Panics
/// On a handle of a removed muscle, as Rapier's sets do; [`MuscleSet::get`] returns `None`
/// instead.
impl std::ops::Index<MuscleHandle> for MuscleSet {
    type Output = Muscle;

    fn index(&self, handle: MuscleHandle) -> &Muscle {
        &self.muscles[handle.0]
    }
}

/// The time stepping of a physics step with `params`.
fn solver_steps(params: &IntegrationParameters) -> SolverSteps {
    SolverSteps {
        dt_secs: params.dt,
        substeps: params.num_solver_iterations,
    }
}

#[cfg(test)]
mod tests {
    use crate::actuation::ForceChannel;
    use crate::arm::{chain, preset, Rig};

    /// The names of the rig's muscles whose paths go in joint space, after a step.
    fn joint_space_muscles(rig: &mut Rig) -> Vec<String> {
        rig.step().unwrap();
        let muscles = &rig.muscles;
        muscles
            .iter()
            .enumerate()
            .filter(|&(route, _)| muscles.actuation.is_joint_spring(route))
            .map(|(_, (_, m))| m.name().to_string())
            .collect()
    }

    #[test]
    fn paths_over_single_revolute_joints_go_in_joint_space_and_no_others() {
        // Every muscle of the paper's arms and of the chains spans one joint.
        for spec in [
            preset("one-dof").unwrap(),
            preset("two-dof").unwrap(),
            chain(3),
        ] {
            let mut rig = Rig::from_spec(&spec).unwrap();
            assert_eq!(
                joint_space_muscles(&mut rig).len(),
                spec.muscles.len(),
                "{}",
                spec.name
            );
            // The body channel evaluates every path in world space.
            rig.muscles.set_force_channel(ForceChannel::BodyForces);
            assert!(joint_space_muscles(&mut rig).is_empty(), "{}", spec.name);
            // Back on the joint channel, the plan is made again.
            rig.muscles.set_force_channel(ForceChannel::Joints);
            assert_eq!(
                joint_space_muscles(&mut rig).len(),
                spec.muscles.len(),
                "{}",
                spec.name
            );
        }
        // The biarticular muscles pass a via point on the base limb: each segment spans one
        // joint. Without it the segment from the ground to the outer limb spans two joints, and
        // that muscle's path stays in world space.
        let mut spec = preset("two-dof-biarticular").unwrap();
        let mut rig = Rig::from_spec(&spec).unwrap();
        assert_eq!(joint_space_muscles(&mut rig).len(), 6);
        let direct = spec
            .muscles
            .iter_mut()
            .find(|m| m.name == "bi_flexor")
            .unwrap();
        direct.path.remove(1);
        let mut rig = Rig::from_spec(&spec).unwrap();
        let joint_space = joint_space_muscles(&mut rig);
        assert_eq!(joint_space.len(), 5, "{joint_space:?}");
        assert!(!joint_space.iter().any(|name| name == "bi_flexor"));
    }
}
