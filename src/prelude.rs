//! The game layer's names: `use rapier_muscles::prelude::*;` next to Rapier's own prelude.
//!
//! Muscles in your world ([`MuscleSet`], [`MuscleBuilder`], [`ArmBuilder`]), how they drive
//! it ([`Coupling`], [`ForceChannel`], [`MissingBodyPolicy`]), the arm's static model
//! ([`ArmModel`]) and the runtime controllers ([`GoalController`], [`PpsController`]). The
//! paper's protocol ([`crate::arm::Rig`], rest states, sweeps, PPS tables, the audit) lives in
//! [`crate::analysis`] and [`crate::arm`].

pub use crate::actuation::{Coupling, ForceChannel};
pub use crate::analysis::pps::PpsController;
pub use crate::arm::{ArmBuilder, ArmHandles, JointHandle, JointKind};
pub use crate::control::{ControlOutput, GoalController, JointGoal, Reach, StiffnessGoal};
pub use crate::error::MuscleError;
pub use crate::hill::HillParams;
pub use crate::model::{ArmModel, ModelError};
pub use crate::muscle::{
    MissingBodyPolicy, Muscle, MuscleBuilder, MuscleHandle, MuscleSet, RestLength, Spindle,
};
