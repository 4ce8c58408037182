//! The components of a muscle entity: what the user spawns and sets ([`Muscle`],
//! [`MuscleActivation`]) and what the plugin writes back each step ([`MuscleTension`],
//! [`MuscleSpindle`], [`MuscleFault`]).

use bevy::prelude::*;
use rapier_muscles::hill::HillParams;
use rapier_muscles::mujoco::MujocoMuscle;
use rapier_muscles::muscle::{MuscleHandle, MuscleModel, RestLength, Spindle};

/// A muscle on the rigid bodies of other entities, as bevy_rapier's `ImpulseJoint` names its
/// parent: the path runs through `points` in order, each a body entity and a point in that
/// body's local frame (m). Changing the component rebuilds the muscle (its tension starts again
/// from rest).
#[derive(Component, Clone, Debug, PartialEq)]
#[require(MuscleActivation, MuscleTension, MuscleSpindle)]
pub struct Muscle {
    /// A name for messages and readouts.
    pub name: String,
    /// Origin, via points, insertion: body entity and local point, m.
    pub points: Vec<(Entity, Vec2)>,
    /// The muscle model and its parameters (the paper's linear Hill model by default).
    pub model: MuscleModel,
    /// The rest length (default: the path length where the muscle is first stepped).
    pub rest_length: RestLength,
    /// The factor on the model's forces (and on the linear model's activation range), > 0.
    pub strength: f32,
    /// The largest activation (default: `strength` for the linear model, 1 for MuJoCo's).
    pub max_activation: Option<f32>,
}

impl Muscle {
    /// A muscle with the paper's parameters and no points yet.
    pub fn new(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            points: Vec::new(),
            model: MuscleModel::Linear(HillParams::default()),
            rest_length: RestLength::Balanced,
            strength: 1.0,
            max_activation: None,
        }
    }

    /// Adds a path point on `body` at `local_point` (m, in the body's frame).
    pub fn attach(mut self, body: Entity, local_point: Vec2) -> Self {
        self.points.push((body, local_point));
        self
    }

    /// The paper's linear Hill model with `params`.
    pub fn params(mut self, params: HillParams) -> Self {
        self.model = MuscleModel::Linear(params);
        self
    }

    /// MuJoCo's muscle model.
    pub fn mujoco(mut self, muscle: MujocoMuscle) -> Self {
        self.model = MuscleModel::Mujoco(muscle);
        self
    }

    /// Scales the model's forces by `factor` (> 0), as `MuscleBuilder::strength` does.
    pub fn strength(mut self, factor: f32) -> Self {
        self.strength = factor;
        self
    }

    /// The largest activation the muscle accepts.
    pub fn max_activation(mut self, max_activation: f32) -> Self {
        self.max_activation = Some(max_activation);
        self
    }

    /// A given rest length instead of the path length at the first step.
    pub fn rest_length(mut self, rest_length: RestLength) -> Self {
        self.rest_length = rest_length;
        self
    }
}

/// The muscle's activation, set by the user (or a controller); in the model's units (the
/// linear model's activation is a force scale, MuJoCo's is in [0, 1]).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct MuscleActivation(pub f32);

/// The muscle's tension after the last muscle step, N (0 until its first step).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct MuscleTension(pub f32);

/// The muscle-spindle signals after the last muscle step: its length and lengthening rate.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct MuscleSpindle(pub Spindle);

/// Why a muscle entity has no muscle in the world: its parameters are invalid, a point's entity
/// has no rigid body, or its body is gone. Removed once the muscle is built.
#[derive(Component, Clone, Debug, PartialEq, Eq)]
pub struct MuscleFault(pub String);

/// The core handle of a built muscle (as bevy_rapier's `RapierRigidBodyHandle` is a body's):
/// inserted by the plugin when the muscle is built, for calls on the core set.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct RapierMuscleHandle(pub MuscleHandle);

/// Marks a muscle whose own data the core refused (see its [`MuscleFault`]); changing its
/// [`Muscle`] tries again.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RejectedMuscle;
