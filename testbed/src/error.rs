//! [`SceneError`]: why a scene could not be built or stepped.

use rapier_muscles::analysis::pps::PpsError;
use rapier_muscles::arm::SpecError;
use rapier_muscles::error::MuscleError;
use rapier_muscles::model::ModelError;
use thiserror::Error;

/// Why a scene could not be built or stepped.
#[derive(Debug, Error)]
pub enum SceneError {
    /// An arm did not build.
    #[error("the arm does not build: {0}")]
    Spec(#[from] SpecError),
    /// A muscle rejected a value or its bodies are gone.
    #[error(transparent)]
    Muscle(#[from] MuscleError),
    /// The static model or the controller refused the arm or a goal.
    #[error(transparent)]
    Controller(#[from] ModelError),
    /// The PPS controller could not be calibrated or commanded.
    #[error(transparent)]
    Pps(#[from] PpsError),
}
