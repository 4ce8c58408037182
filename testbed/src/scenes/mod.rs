//! The scenes, one file each, and the registry that lists them in the example list's order.

mod co_contraction;
mod common;
mod crowd;
mod goal_control;
mod humanoid;
mod paper;
mod ragdoll;

use crate::error::SceneError;
use crate::scene::Scene;
use crate::SceneKind;

impl SceneKind {
    /// The scene at time 0: the registry of builders, one per scene file.
    pub fn build(self) -> Result<Scene, SceneError> {
        let build: fn() -> Result<Scene, SceneError> = match self {
            SceneKind::PaperOneDof => paper::one_dof_arm,
            SceneKind::PaperTwoDof => paper::two_dof_arm,
            SceneKind::GoalControl => goal_control::goal_control,
            SceneKind::CoContraction => co_contraction::co_contraction,
            SceneKind::Ragdoll => ragdoll::ragdoll,
            SceneKind::Humanoid => humanoid::humanoid,
            SceneKind::Crowd => crowd::crowd,
        };
        build()
    }
}
