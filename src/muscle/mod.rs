//! Muscles in a Rapier world: [`Muscle`], [`MuscleBuilder`], and the [`MuscleSet`] arena.
//!
//! # Stepping contract
//! Call [`MuscleSet::step`] once per physics step, **before** the physics step, with the same
//! `dt` the physics step uses:
//! 1. each muscle's path is evaluated in the current pose: its length, and the spindle signals
//!    (the length and its rate of change over the last step; see [`Spindle`]);
//! 2. each tension is advanced over `dt` with its model's step (the linear model's exact Hill
//!    step; MuJoCo's dynamics), implicitly in the step's motion where the route allows it;
//! 3. the new tensions are applied as forces at the path points, **replacing** the set's previous
//!    contribution and keeping yours: on the joints of a multibody with a fixed root as
//!    generalized forces (through the joint springs), on revolute impulse joints through their
//!    motors ([`MuscleSet::step_world`]), on any other body as user forces. See
//!    [`crate::actuation`] for the channels, how your own forces and springs are kept, and
//!    [`MuscleSet::set_force_channel`] to choose body forces everywhere.
//!
//! Torques are taken about each body's centre of mass as Rapier knows it. Rapier computes a new
//! body's mass properties (from colliders and `additional_mass_properties`) at its first physics
//! step: if you step muscles before that, call `recompute_mass_properties_from_colliders` on the
//! bodies first (as [`crate::arm::Rig`] does).
//!
//! This module is the muscle and its builder; the model a muscle follows is in `model`, one
//! muscle's step in `step`, the set and its step in `set` (re-exported here).

mod model;
mod set;
mod step;

pub use crate::path::{Attachment, PathSample};
pub(crate) use model::SteadyAffine;
pub use model::{MuscleModel, SteadyMuscle, THRESHOLD_TOLERANCE_N};
pub use set::{MissingBodyPolicy, MuscleSet};

use crate::error::{MuscleError, ParameterError};
use crate::hill::HillParams;
use crate::math::{is_finite_vector, Real, Vector};
use crate::mujoco::MujocoMuscle;
use crate::path;
use crate::rapier::data::Index;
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
    /// Lengthening velocity `dl/dt`, m/s (positive when the muscle is stretched): the length's
    /// rate of change over the last step, or at a muscle's first step (or its first after a
    /// restart or a lost body) the rate its bodies' velocities give.
    pub lengthening_velocity: Real,
}

/// A Hill-type muscle acting along a path of attachment points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Muscle {
    name: String,
    model: MuscleModel,
    rest_length_m: Real,
    activation: Real,
    max_activation: Real,
    /// The activation state: MuJoCo's `act`, which follows `activation` (its control) with the
    /// activation dynamics; the linear model's equals its activation.
    #[serde(default)]
    act: Real,
    tension: Real,
    spindle: Spindle,
    attachments: Vec<Attachment>,
    /// The start of the last step of an implicitly coupled muscle: its tension is made again
    /// from it with the length change the step really had.
    #[serde(default)]
    step_start: Option<StepStart>,
    /// The time step that followed the last spindle sample, s: the next sample's velocity is
    /// the length's change over it. `None` before the first step and after a restart.
    #[serde(default)]
    sampled_step_secs: Option<Real>,
}

/// A muscle's state at the start of a step (see [`Muscle::step_start`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct StepStart {
    tension: Real,
    stretch: Real,
    activation: Real,
    dt_secs: Real,
}

impl Muscle {
    /// The muscle's name (unique names make error messages and reports readable).
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The muscle model and its parameters.
    #[must_use]
    pub fn model(&self) -> &MuscleModel {
        &self.model
    }

    /// Replaces the model or its parameters (validated; on error nothing changes). The activation
    /// must fit the new model's range; the activation state stays.
    pub fn set_model(&mut self, model: MuscleModel) -> Result<(), MuscleError> {
        model
            .validate()
            .and_then(|()| check_model_fits(&model, self.max_activation))
            .map_err(|source| self.parameter_error(source))?;
        self.model = model;
        self.step_start = None;
        Ok(())
    }

    /// The rest length of the linear model, m (MuJoCo's muscle has a length range instead).
    #[must_use]
    pub fn rest_length_m(&self) -> Real {
        self.rest_length_m
    }

    /// Replaces the rest length, m (finite, > 0; on error nothing changes).
    pub fn set_rest_length_m(&mut self, rest_length_m: Real) -> Result<(), MuscleError> {
        ParameterError::check_positive("rest_length", rest_length_m)
            .map_err(|source| self.parameter_error(source))?;
        self.rest_length_m = rest_length_m;
        self.step_start = None;
        Ok(())
    }

    /// The activation `A`: N for the linear model, MuJoCo's control (in `[0, 1]`) for MuJoCo's.
    #[must_use]
    pub fn activation(&self) -> Real {
        self.activation
    }

    /// The activation state after the last step: MuJoCo's `act`, which follows
    /// [`Self::activation`] with the activation dynamics; the linear model's is its activation.
    #[must_use]
    pub fn act(&self) -> Real {
        self.act
    }

    /// Sets the activation state (finite, within `[0, max_activation]`; on error nothing
    /// changes), e.g. to start a MuJoCo muscle settled.
    pub fn set_act(&mut self, act: Real) -> Result<(), MuscleError> {
        self.check_activation(act)?;
        self.act = act;
        self.restart();
        Ok(())
    }

    /// The largest activation this muscle accepts, N (default 1).
    #[must_use]
    pub fn max_activation(&self) -> Real {
        self.max_activation
    }

    /// Sets the activation `A` (N). It must be finite and within `[0, max_activation]`; otherwise
    /// an error is returned and nothing changes.
    pub fn set_activation(&mut self, activation: Real) -> Result<(), MuscleError> {
        self.check_activation(activation)?;
        self.activation = activation;
        Ok(())
    }

    fn check_activation(&self, activation: Real) -> Result<(), MuscleError> {
        if activation.is_finite() && activation >= 0.0 && activation <= self.max_activation {
            Ok(())
        } else {
            Err(MuscleError::ActivationOutOfRange {
                muscle: self.name.clone(),
                value: activation,
                max: self.max_activation,
            })
        }
    }

    /// The tension `T` after the last step, N (never negative).
    #[must_use]
    pub fn tension(&self) -> Real {
        self.tension
    }

    /// Sets the tension state, N (finite, >= 0; on error nothing changes). Use to restart a
    /// simulation from a known state; `0` is the paper's initial condition.
    pub fn set_tension(&mut self, tension: Real) -> Result<(), MuscleError> {
        ParameterError::check_non_negative("tension", tension)
            .map_err(|source| self.parameter_error(source))?;
        self.tension = tension;
        self.restart();
        Ok(())
    }

    /// Forgets the motion before now: the last step is not redone, and the next spindle
    /// velocity is the bodies' (as after a teleport or a restart).
    pub(crate) fn restart(&mut self) {
        self.step_start = None;
        self.forget_length();
    }

    /// Forgets the last length (the bodies were moved, not stepped): the next spindle velocity
    /// is the bodies'.
    pub(crate) fn forget_length(&mut self) {
        self.sampled_step_secs = None;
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
        match &self.model {
            MuscleModel::Linear(params) => {
                params.steady_tension(self.stretch(length_m), self.activation)
            }
            model => {
                model
                    .steady(length_m, self.rest_length_m, self.activation)
                    .tension_n
            }
        }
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
    /// The muscle model. Default: the linear model with [`HillParams::CAT_FEMUR`].
    pub model: MuscleModel,
    /// Rest length of the linear model. Default: [`RestLength::Balanced`].
    pub rest_length: RestLength,
    /// Initial activation in the built muscle's units (N for the linear model, MuJoCo's control
    /// for MuJoCo's). Default 0.
    pub activation: Real,
    /// Largest accepted activation, in the built muscle's units. Default (`None`): `strength` N
    /// for the linear model (the paper's `[0, 1]` made as strong as the muscle), 1 for MuJoCo's
    /// (its control range; a MuJoCo muscle accepts no more).
    pub max_activation: Option<Real>,
    /// Factor on the model's force constants, applied by [`Self::build`] (see
    /// [`Self::strength`]). Default 1.
    pub strength: Real,
    /// Attachment points, origin first. At least two.
    pub attachments: Vec<Attachment>,
}

impl MuscleBuilder {
    /// A builder with the defaults and no attachment point yet.
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            model: MuscleModel::default(),
            rest_length: RestLength::Balanced,
            activation: 0.0,
            max_activation: None,
            strength: 1.0,
            attachments: Vec::new(),
        }
    }

    /// Appends an attachment point at `local_point` (m, body frame) on `body`.
    pub fn attach(mut self, body: RigidBodyHandle, local_point: Vector) -> Self {
        self.attachments.push(Attachment::new(body, local_point));
        self
    }

    /// Makes it a linear-model muscle with these Hill constants.
    pub fn params(mut self, params: HillParams) -> Self {
        self.model = MuscleModel::Linear(params);
        self
    }

    /// Makes it a MuJoCo muscle with these parameters (its `lengthrange` must be set: see
    /// [`crate::model::ArmModel::length_range`] to compute it from the joint limits).
    pub fn mujoco(mut self, muscle: MujocoMuscle) -> Self {
        self.model = MuscleModel::Mujoco(muscle);
        self
    }

    /// Sets the muscle model.
    pub fn model(mut self, model: MuscleModel) -> Self {
        self.model = model;
        self
    }

    /// Sets the rest length.
    pub fn rest_length(mut self, rest_length: RestLength) -> Self {
        self.rest_length = rest_length;
        self
    }

    /// Sets the initial activation, in the built muscle's units (N for the linear model).
    pub fn activation(mut self, activation: Real) -> Self {
        self.activation = activation;
        self
    }

    /// Sets the largest accepted activation, in the built muscle's units (N for the linear
    /// model): [`Self::strength`] does not scale it.
    pub fn max_activation(mut self, max_activation: Real) -> Self {
        self.max_activation = Some(max_activation);
        self
    }

    /// Makes the muscle `factor` times as strong when built: Kp, Ks and b are multiplied by it
    /// ([`HillParams::scaled`]) and the default maximum activation is `factor` N, so every time
    /// constant stays and every force scales. The activations you give ([`Self::activation`],
    /// [`Self::max_activation`]) are the built muscle's, whatever the order of the calls. A
    /// factor that is not finite and positive makes [`Self::build`] fail.
    ///
    /// | constant | sets | scaled |
    /// |---|---|---|
    /// | `b / (Ks + Kp)` | tension time constant, s | no |
    /// | `Ks Kp / (Ks + Kp)` | steady tension per m of stretch, N/m | yes |
    /// | `Ks / (Ks + Kp)` | steady tension per N of activation | no |
    /// | `max_activation` | largest steady pull at rest length, `g A_max`, N | yes |
    ///
    /// Recipe for a limb of mass `m` (kg) and length `L` (m) under gravity `g0` with moment arms
    /// of about `r` (m): the muscle must hold `m g0 L / 2` N m, so a strength of about
    /// `m g0 L / (2 r g A_max)` with the paper's constants (`A_max = 1 N`, `g = 0.64`), and two
    /// to five times that for room to move (the 0.96 kg, 0.4 m limbs of the game tests with
    /// `r = 0.1 m` want 30 to 150; they use 100).
    ///
    /// # Example
    /// ```
    /// use rapier_muscles::prelude::*;
    /// use rapier_muscles::rapier::prelude::*;
    ///
    /// let mut bodies = RigidBodySet::new();
    /// let ground = bodies.insert(RigidBodyBuilder::fixed());
    /// let limb = bodies.insert(RigidBodyBuilder::dynamic());
    /// let muscle = MuscleBuilder::new("biceps")
    ///     .attach(ground, Vector::new(0.0, 0.1))
    ///     .attach(limb, Vector::new(0.3, 0.0))
    ///     .strength(100.0)
    ///     .build(&bodies)
    ///     .unwrap();
    /// assert_eq!(muscle.max_activation(), 100.0);
    /// assert_eq!(muscle.model().linear().unwrap().ks, 1360.0);
    /// ```
    ///
    /// A MuJoCo muscle's `force` (or `scale`) is multiplied instead; its control range stays
    /// `[0, 1]`.
    pub fn strength(mut self, factor: Real) -> Self {
        self.strength = factor;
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
        ParameterError::check_positive("strength", self.strength).map_err(parameter_error)?;
        self.model.validate().map_err(parameter_error)?;
        let model = self.model.scaled(self.strength);
        let max_activation = self
            .max_activation
            .unwrap_or(if model.activation_is_force() {
                self.strength
            } else {
                1.0
            });
        ParameterError::check_positive("max_activation", max_activation)
            .and_then(|()| check_model_fits(&model, max_activation))
            .map_err(parameter_error)?;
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
                ParameterError::check_positive("rest_length", value).map_err(parameter_error)?;
                value
            }
        };
        let mut muscle = Muscle {
            name,
            model,
            rest_length_m,
            activation: 0.0,
            act: 0.0,
            max_activation,
            tension: 0.0,
            spindle: Spindle {
                length_m,
                lengthening_velocity: 0.0,
            },
            attachments: self.attachments,
            step_start: None,
            sampled_step_secs: None,
        };
        muscle.set_activation(self.activation)?;
        Ok(muscle)
    }
}

/// An error if `model` cannot take activations up to `max_activation`, or a MuJoCo muscle has
/// no length range.
fn check_model_fits(model: &MuscleModel, max_activation: Real) -> Result<(), ParameterError> {
    let MuscleModel::Mujoco(muscle) = model else {
        return Ok(());
    };
    if max_activation > 1.0 {
        return Err(ParameterError::Invalid {
            name: "max_activation",
            value: max_activation,
            rule: "a MuJoCo muscle's control is in [0, 1]: make it stronger with `force` instead",
        });
    }
    if muscle.lengthrange.is_none() {
        return Err(ParameterError::Invalid {
            name: "lengthrange",
            value: Real::NAN,
            rule: "a MuJoCo muscle needs its length range: give it, or compute it from the joint \
                   limits with ArmModel::length_range (model files and ArmBuilder do)",
        });
    }
    Ok(())
}

/// Segments shorter than this at build time are rejected as coincident points, m.
pub const MIN_SEGMENT_LENGTH_M: Real = 1e-6;
