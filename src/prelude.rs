//! The names most programs need: `use rapier_muscles::prelude::*;` next to Rapier's own prelude.
//!
//! Muscles in your world ([`MuscleSet`], [`MuscleBuilder`], [`GameArmBuilder`]), how they drive
//! it ([`Coupling`], [`ForceChannel`], [`MissingBodyPolicy`]), the runtime controllers
//! ([`GoalController`] on an [`ArmModel`], [`PpsController`]) and the paper's analysis on a
//! [`Rig`] (rest states, stiffness, static equilibria).

pub use crate::actuation::{Coupling, ForceChannel};
pub use crate::analysis::controller::{
    ArmModel, ControlOutput, ControllerError, GoalController, ModelRest,
};
pub use crate::analysis::pps::{calibrate, calibrate_model, CalibrationSettings, PpsController};
pub use crate::analysis::{
    simulate_to_rest, solve_equilibrium, stiffness_at, RestCriterion, RestState, Stiffness,
};
pub use crate::arm::{preset, ArmSpec, Rig, RigError};
pub use crate::arm::{GameArm, GameArmBuilder, GameJoint, JointKind};
pub use crate::error::{MuscleError, ParameterError};
pub use crate::hill::HillParams;
pub use crate::math::{Real, Vector};
pub use crate::muscle::{
    MissingBodyPolicy, Muscle, MuscleBuilder, MuscleHandle, MuscleSet, RestLength, Spindle,
};
pub use crate::path::Attachment;
