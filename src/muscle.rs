//! Muscles in a Rapier world: [`Muscle`], [`MuscleBuilder`], and the [`MuscleSet`] arena.
//!
//! # Stepping contract
//! Call [`MuscleSet::step`] once per physics step, **before** the physics step, with the same
//! `dt` the physics step uses:
//! 1. each muscle's path is evaluated in the current pose: length and exact lengthening velocity
//!    (the spindle signals);
//! 2. each tension is advanced over `dt` with the exact Hill step, the length taken to move at the
//!    measured lengthening velocity;
//! 3. the new tensions are applied as forces at the path points, **replacing** the set's previous
//!    contribution: Rapier keeps user forces across steps, so the set tracks what it added to each
//!    body and swaps it for the new value. Forces you add to the same bodies yourself are kept.
//!
//! Torques are taken about each body's centre of mass as Rapier knows it. Rapier computes a new
//! body's mass properties (from colliders and `additional_mass_properties`) at its first physics
//! step: if you step muscles before that, call `recompute_mass_properties_from_colliders` on the
//! bodies first (as [`crate::arm::Rig`] does).
//!
//! Forces you add to a body on top of the muscles' are kept; a body whose forces you clear with
//! `reset_forces` gets the muscles' alone at the next step. If you clear a body's forces **and**
//! add new ones before the next muscle step, call [`MuscleSet::forget_applied_forces`] for it.

use crate::error::{MuscleError, ParameterError};
use crate::hill::HillParams;
use crate::math::{cross, is_finite_vector, Pose, Real, Vector};
use crate::path::{self, Attachment, PathSample};
use crate::rapier::data::{Arena, Index};
use crate::rapier::dynamics::{MultibodyIndex, MultibodyJointSet, RigidBodyHandle, RigidBodySet};
use serde::{Deserialize, Serialize};

/// The handle of a muscle in a [`MuscleSet`].
#[derive(Clone, Copy, Debug, Hash, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[repr(transparent)]
pub struct MuscleHandle(pub Index);

/// How a muscle's rest length is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RestLength {
    /// The path length in the pose the muscle is built in ("balanced": zero stretch there).
    Balanced,
    /// A given rest length, m (finite, > 0).
    Meters(Real),
}

/// The muscle-spindle signals of a muscle: what a muscle senses of its own motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Spindle {
    /// Path length, m.
    pub length_m: Real,
    /// Lengthening velocity `dl/dt`, m/s (positive when the muscle is stretched).
    pub lengthening_velocity: Real,
}

/// A Hill-type muscle acting along a path of attachment points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Muscle {
    name: String,
    params: HillParams,
    rest_length_m: Real,
    activation: Real,
    max_activation: Real,
    tension: Real,
    spindle: Spindle,
    attachments: Vec<Attachment>,
    #[serde(skip)]
    samples: Vec<PathSample>,
    /// For each attachment, the index of its body in the set's load table.
    #[serde(skip)]
    load_slots: Vec<usize>,
}

impl Muscle {
    /// The muscle's name (unique names make error messages and reports readable).
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The Hill constants.
    #[must_use]
    pub fn params(&self) -> &HillParams {
        &self.params
    }

    /// Replaces the Hill constants (validated; on error nothing changes).
    pub fn set_params(&mut self, params: HillParams) -> Result<(), MuscleError> {
        params
            .validate()
            .map_err(|source| self.parameter_error(source))?;
        self.params = params;
        Ok(())
    }

    /// The rest length, m.
    #[must_use]
    pub fn rest_length_m(&self) -> Real {
        self.rest_length_m
    }

    /// Replaces the rest length, m (finite, > 0; on error nothing changes).
    pub fn set_rest_length_m(&mut self, rest_length_m: Real) -> Result<(), MuscleError> {
        check_positive("rest_length", rest_length_m)
            .map_err(|source| self.parameter_error(source))?;
        self.rest_length_m = rest_length_m;
        Ok(())
    }

    /// The activation `A`, N.
    #[must_use]
    pub fn activation(&self) -> Real {
        self.activation
    }

    /// The largest activation this muscle accepts, N (default 1).
    #[must_use]
    pub fn max_activation(&self) -> Real {
        self.max_activation
    }

    /// Sets the activation `A` (N). It must be finite and within `[0, max_activation]`; otherwise
    /// an error is returned and nothing changes.
    pub fn set_activation(&mut self, activation: Real) -> Result<(), MuscleError> {
        if !(activation.is_finite() && activation >= 0.0 && activation <= self.max_activation) {
            return Err(MuscleError::ActivationOutOfRange {
                muscle: self.name.clone(),
                value: activation,
                max: self.max_activation,
            });
        }
        self.activation = activation;
        Ok(())
    }

    /// The tension `T` after the last step, N (never negative).
    #[must_use]
    pub fn tension(&self) -> Real {
        self.tension
    }

    /// Sets the tension state, N (finite, >= 0; on error nothing changes). Use to restart a
    /// simulation from a known state; `0` is the paper's initial condition.
    pub fn set_tension(&mut self, tension: Real) -> Result<(), MuscleError> {
        check_non_negative("tension", tension).map_err(|source| self.parameter_error(source))?;
        self.tension = tension;
        Ok(())
    }

    /// The spindle signals measured at the start of the last step.
    #[must_use]
    pub fn spindle(&self) -> Spindle {
        self.spindle
    }

    /// The path's attachment points, origin first.
    #[must_use]
    pub fn attachments(&self) -> &[Attachment] {
        &self.attachments
    }

    /// The stretch `x = l - l_rest` for a path length `length_m`, m.
    #[must_use]
    pub fn stretch(&self, length_m: Real) -> Real {
        length_m - self.rest_length_m
    }

    /// The steady tension `T*` (N) this muscle would settle to if held at `length_m`.
    #[must_use]
    pub fn steady_tension_at(&self, length_m: Real) -> Real {
        self.params
            .steady_tension(self.stretch(length_m), self.activation)
    }

    /// The path length in the current pose of `bodies`, m.
    pub fn length_in(&self, bodies: &RigidBodySet) -> Result<Real, MuscleError> {
        let mut samples = vec![PathSample::default(); self.attachments.len()];
        self.sample_in(bodies, &mut samples)
    }

    /// Evaluates the path in the current pose into `samples` (one per attachment; resized as
    /// needed) and returns its length, m.
    pub fn sample_in(
        &self,
        bodies: &RigidBodySet,
        samples: &mut Vec<PathSample>,
    ) -> Result<Real, MuscleError> {
        samples.resize(self.attachments.len(), PathSample::default());
        path::sample_path(&self.attachments, bodies, samples).map_err(|index| {
            MuscleError::MissingBody {
                muscle: self.name.clone(),
                index,
            }
        })
    }

    /// The moment arms `r_q = -dl/dq` (m per unit of coordinate) of this muscle about every
    /// degree of freedom of `multibody`, by virtual work through Rapier's body Jacobians, in the
    /// current pose (the multibody's forward kinematics must be up to date, as after a step).
    /// `moment_arms` is resized to the multibody's number of degrees of freedom.
    pub fn moment_arms_in(
        &self,
        bodies: &RigidBodySet,
        multibodies: &MultibodyJointSet,
        multibody: MultibodyIndex,
        moment_arms: &mut Vec<Real>,
    ) -> Result<Real, MuscleError> {
        let ndofs = multibodies
            .get_multibody(multibody)
            .map_or(0, |mb| mb.ndofs());
        moment_arms.clear();
        moment_arms.resize(ndofs, 0.0);
        let mut samples = Vec::new();
        let length_m = self.sample_in(bodies, &mut samples)?;
        for (attachment, sample) in self.attachments.iter().zip(&samples) {
            if let Some(body) = bodies.get(attachment.body) {
                path::add_generalized_force(
                    multibodies,
                    multibody,
                    attachment.body,
                    body,
                    sample.point_in_world,
                    sample.force_direction,
                    moment_arms,
                );
            }
        }
        Ok(length_m)
    }

    fn parameter_error(&self, problem: ParameterError) -> MuscleError {
        MuscleError::Parameter {
            muscle: self.name.clone(),
            problem,
        }
    }
}

fn check_positive(name: &'static str, value: Real) -> Result<(), ParameterError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParameterError::NotPositive { name, value })
    }
}

fn check_non_negative(name: &'static str, value: Real) -> Result<(), ParameterError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParameterError::Negative { name, value })
    }
}

/// Builds a [`Muscle`]: a path, Hill constants, a rest length and an initial activation.
///
/// # Example
/// ```
/// use rapier_muscles::prelude::*;
/// use rapier_muscles::rapier::prelude::*;
///
/// let mut bodies = RigidBodySet::new();
/// let ground = bodies.insert(RigidBodyBuilder::fixed());
/// let limb = bodies.insert(RigidBodyBuilder::dynamic());
/// let muscle = MuscleBuilder::new("flexor")
///     .attach(ground, Vector::new(0.0, 0.1))
///     .attach(limb, Vector::new(0.3, 0.0))
///     .activation(0.5)
///     .build(&bodies)
///     .unwrap();
/// assert!((muscle.rest_length_m() - 0.1_f64.hypot(0.3) as Real).abs() < 1e-6);
/// ```
#[must_use]
#[derive(Clone, Debug, PartialEq)]
pub struct MuscleBuilder {
    /// Name used in reports and errors. Default: empty.
    pub name: String,
    /// Hill constants. Default: [`HillParams::CAT_FEMUR`].
    pub params: HillParams,
    /// Rest length. Default: [`RestLength::Balanced`].
    pub rest_length: RestLength,
    /// Initial activation, N. Default 0.
    pub activation: Real,
    /// Largest accepted activation, N. Default 1 (the paper's range is `[0, 1]`).
    pub max_activation: Real,
    /// Attachment points, origin first. At least two.
    pub attachments: Vec<Attachment>,
}

impl MuscleBuilder {
    /// A builder with the defaults and no attachment point yet.
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            params: HillParams::CAT_FEMUR,
            rest_length: RestLength::Balanced,
            activation: 0.0,
            max_activation: 1.0,
            attachments: Vec::new(),
        }
    }

    /// Appends an attachment point at `local_point` (m, body frame) on `body`.
    pub fn attach(mut self, body: RigidBodyHandle, local_point: Vector) -> Self {
        self.attachments.push(Attachment::new(body, local_point));
        self
    }

    /// Sets the Hill constants.
    pub fn params(mut self, params: HillParams) -> Self {
        self.params = params;
        self
    }

    /// Sets the rest length.
    pub fn rest_length(mut self, rest_length: RestLength) -> Self {
        self.rest_length = rest_length;
        self
    }

    /// Sets the initial activation, N.
    pub fn activation(mut self, activation: Real) -> Self {
        self.activation = activation;
        self
    }

    /// Sets the largest accepted activation, N.
    pub fn max_activation(mut self, max_activation: Real) -> Self {
        self.max_activation = max_activation;
        self
    }

    /// Validates everything and builds the muscle; a balanced rest length is measured in the
    /// current pose of `bodies`.
    pub fn build(self, bodies: &RigidBodySet) -> Result<Muscle, MuscleError> {
        let name = self.name;
        let parameter_error = |problem| MuscleError::Parameter {
            muscle: name.clone(),
            problem,
        };
        self.params.validate().map_err(parameter_error)?;
        check_positive("max_activation", self.max_activation).map_err(parameter_error)?;
        if self.attachments.len() < 2 {
            return Err(MuscleError::TooFewPoints {
                muscle: name,
                count: self.attachments.len(),
            });
        }
        if let Some(index) = self
            .attachments
            .iter()
            .position(|a| !is_finite_vector(a.local_point))
        {
            return Err(MuscleError::NonFinitePoint {
                muscle: name,
                index,
            });
        }
        let mut samples = vec![PathSample::default(); self.attachments.len()];
        let length_m =
            path::sample_path(&self.attachments, bodies, &mut samples).map_err(|index| {
                MuscleError::MissingBody {
                    muscle: name.clone(),
                    index,
                }
            })?;
        for i in 1..samples.len() {
            let segment_length =
                (samples[i].point_in_world - samples[i - 1].point_in_world).length();
            if segment_length.is_nan() || segment_length <= MIN_SEGMENT_LENGTH_M {
                return Err(MuscleError::CoincidentPoints {
                    muscle: name,
                    first: i - 1,
                    second: i,
                    length_m: segment_length,
                });
            }
        }
        let rest_length_m = match self.rest_length {
            RestLength::Balanced => length_m,
            RestLength::Meters(value) => {
                check_positive("rest_length", value).map_err(parameter_error)?;
                value
            }
        };
        let mut muscle = Muscle {
            name,
            params: self.params,
            rest_length_m,
            activation: 0.0,
            max_activation: self.max_activation,
            tension: 0.0,
            spindle: Spindle {
                length_m,
                lengthening_velocity: 0.0,
            },
            attachments: self.attachments,
            samples,
            load_slots: Vec::new(),
        };
        muscle.set_activation(self.activation)?;
        Ok(muscle)
    }
}

/// Segments shorter than this at build time are rejected as coincident points, m.
pub const MIN_SEGMENT_LENGTH_M: Real = 1e-6;

/// One body the set's muscles attach to: its pose and motion cached for the step, and what the
/// set added to its user force and torque.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct BodyLoad {
    body: Option<RigidBodyHandle>,
    /// This step: the body exists.
    #[serde(skip)]
    present: bool,
    /// This step: the body is dynamic (forces act on it).
    #[serde(skip)]
    dynamic: bool,
    /// This step: the body's pose.
    #[serde(skip)]
    pose: Pose,
    /// This step: the body's motion.
    #[serde(skip)]
    twist: path::BodyTwist,
    /// Muscle force accumulated this step, N.
    force: Vector,
    /// Muscle torque about the body's centre of mass accumulated this step, N m.
    torque: Real,
    /// The muscle force and torque written at the last step.
    applied_force: Vector,
    applied_torque: Real,
    /// The user's own force and torque on the body, as last seen.
    user_force: Vector,
    user_torque: Real,
    /// The body's total user force and torque right after the last write (to detect changes by
    /// the user).
    written_force: Vector,
    written_torque: Real,
    has_written: bool,
    /// Still referenced by a muscle; unreferenced loads are retracted once, then dropped.
    referenced: bool,
}

fn needs_rebuild() -> bool {
    true
}

/// A set of muscles, stored in an arena like Rapier's body and joint sets.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct MuscleSet {
    muscles: Arena<Muscle>,
    loads: Vec<BodyLoad>,
    /// The per-muscle load slots are not serialized: rebuild them after a restore.
    #[serde(skip, default = "needs_rebuild")]
    loads_dirty: bool,
}

impl MuscleSet {
    /// An empty set.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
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
        }
        removed
    }

    /// The muscle with this handle, if any.
    #[must_use]
    pub fn get(&self, handle: MuscleHandle) -> Option<&Muscle> {
        self.muscles.get(handle.0)
    }

    /// The muscle with this handle, if any, mutably. Changing its path is not possible; change
    /// activation, parameters, rest length or tension through its setters.
    #[must_use]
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
    /// A muscle whose body is gone is skipped (tension 0, no force) and named in the returned
    /// [`MuscleError::MissingBodies`]; all other muscles are stepped and applied. Once warmed up
    /// this performs no heap allocation (unless it reports an error).
    pub fn step(
        &mut self,
        dt_secs: Real,
        bodies: &mut RigidBodySet,
        multibodies: &MultibodyJointSet,
    ) -> Result<(), MuscleError> {
        if !(dt_secs.is_finite() && dt_secs > 0.0) {
            return Err(MuscleError::InvalidTimeStep { dt_secs });
        }
        if self.loads_dirty {
            self.rebuild_loads();
        }
        // Each body's pose and motion once per step, whatever the number of attachments.
        for load in &mut self.loads {
            load.force = Vector::ZERO;
            load.torque = 0.0;
            load.present = false;
            if let Some(handle) = load.body {
                if let Some(body) = bodies.get(handle) {
                    load.present = true;
                    load.dynamic = body.is_dynamic();
                    load.pose = *body.position();
                    load.twist = path::body_twist(handle, body, multibodies);
                }
            }
        }
        let mut missing: Vec<String> = Vec::new();
        let loads = &mut self.loads;
        for (_, muscle) in self.muscles.iter_mut() {
            let Muscle {
                params,
                rest_length_m,
                activation,
                tension,
                spindle,
                attachments,
                samples,
                load_slots,
                name,
                ..
            } = muscle;
            samples.resize(attachments.len(), PathSample::default());
            let pose_of = |i: usize| {
                let load = &loads[load_slots[i]];
                load.present.then_some(load.pose)
            };
            let Ok(length_m) = path::sample_path_with(attachments, pose_of, samples) else {
                *tension = 0.0;
                missing.push(name.clone());
                continue;
            };
            let mut velocity = 0.0;
            for (sample, &slot) in samples.iter().zip(load_slots.iter()) {
                velocity -= sample
                    .force_direction
                    .dot(loads[slot].twist.point_velocity(sample.point_in_world));
            }
            *spindle = Spindle {
                length_m,
                lengthening_velocity: velocity,
            };
            let new_tension = params.step_tension(
                *tension,
                length_m - *rest_length_m,
                velocity,
                *activation,
                dt_secs,
            );
            *tension = if new_tension.is_finite() {
                new_tension
            } else {
                0.0
            };
            if *tension == 0.0 {
                continue;
            }
            for (sample, &slot) in samples.iter().zip(load_slots.iter()) {
                let load = &mut loads[slot];
                if !load.dynamic {
                    continue;
                }
                let force = *tension * sample.force_direction;
                let torque = cross(sample.point_in_world - load.twist.center_of_mass, force);
                // Never write a non-finite value into the world (e.g. a body pose set to NaN).
                if is_finite_vector(force) && torque.is_finite() {
                    load.force += force;
                    load.torque += torque;
                }
            }
        }
        self.write_loads(bodies);
        if missing.is_empty() {
            Ok(())
        } else {
            Err(MuscleError::MissingBodies { muscles: missing })
        }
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
        for load in &mut self.loads {
            if load.body == Some(body) {
                load.has_written = false;
            }
        }
    }

    fn rebuild_loads(&mut self) {
        for load in &mut self.loads {
            load.referenced = false;
        }
        for (_, muscle) in self.muscles.iter_mut() {
            muscle.load_slots.clear();
            for attachment in &muscle.attachments {
                let slot = match self
                    .loads
                    .iter()
                    .position(|l| l.body == Some(attachment.body))
                {
                    Some(slot) => slot,
                    None => {
                        self.loads.push(BodyLoad {
                            body: Some(attachment.body),
                            ..BodyLoad::default()
                        });
                        self.loads.len() - 1
                    }
                };
                self.loads[slot].referenced = true;
                muscle.load_slots.push(slot);
            }
            muscle
                .samples
                .resize(muscle.attachments.len(), PathSample::default());
        }
        self.loads_dirty = false;
    }

    fn write_loads(&mut self, bodies: &mut RigidBodySet) {
        let mut any_dropped = false;
        for load in &mut self.loads {
            let Some(handle) = load.body else { continue };
            if load.present && !load.dynamic {
                // Forces on fixed or kinematic bodies do nothing: never touch them.
                continue;
            }
            // Nothing to change (same muscle force, the user left the body's force alone): do not
            // touch the body. Rapier's mutable access marks a body modified, which costs an
            // allocation and a rebuild of cached solver data in the next physics step.
            let unchanged = load.has_written
                && load.referenced
                && load.force == load.applied_force
                && load.torque == load.applied_torque
                && bodies.get(handle).is_some_and(|b| {
                    b.user_force() == load.written_force && b.user_torque() == load.written_torque
                });
            if unchanged {
                continue;
            }
            let Some(body) = bodies.get_mut(handle) else {
                load.body = None;
                any_dropped = true;
                continue;
            };
            if !body.is_dynamic() {
                continue;
            }
            let current_force = body.user_force();
            let current_torque = body.user_torque();
            load.user_force = users_part(
                current_force,
                load.has_written
                    .then_some((load.written_force, load.applied_force)),
                load.user_force,
                Vector::ZERO,
            );
            load.user_torque = users_part(
                current_torque,
                load.has_written
                    .then_some((load.written_torque, load.applied_torque)),
                load.user_torque,
                0.0,
            );
            let changed = load.force != load.applied_force || load.torque != load.applied_torque;
            body.reset_forces(false);
            body.reset_torques(false);
            body.add_force(load.user_force + load.force, changed);
            body.add_torque(load.user_torque + load.torque, changed);
            load.applied_force = load.force;
            load.applied_torque = load.torque;
            load.written_force = body.user_force();
            load.written_torque = body.user_torque();
            load.has_written = true;
            if !load.referenced {
                load.body = None;
                any_dropped = true;
            }
        }
        if any_dropped {
            self.loads.retain(|l| l.body.is_some());
            self.loads_dirty = true;
        }
    }
}

/// The user's own part of a body's user force (or torque), given what the body holds now.
///
/// `last_write` is `(value right after our last write, our contribution in it)`. Unchanged since
/// our write: the user's part is what it was (exactly). Cleared to zero: the user reset it.
/// Otherwise the user added to it: their part is what is there minus our contribution.
fn users_part<T>(current: T, last_write: Option<(T, T)>, previous_users_part: T, zero: T) -> T
where
    T: Copy + PartialEq + std::ops::Sub<Output = T>,
{
    match last_write {
        None => current,
        Some((written, _)) if current == written => previous_users_part,
        Some(_) if current == zero => zero,
        Some((_, applied)) => current - applied,
    }
}

impl std::ops::Index<MuscleHandle> for MuscleSet {
    type Output = Muscle;

    fn index(&self, handle: MuscleHandle) -> &Muscle {
        &self.muscles[handle.0]
    }
}
