//! A game arm under gravity held at goals from the sliders.

use super::common::{
    add_arm, calibrated_pps, empty, exact_goals, game_spec, goal_drive, GAME_STIFFNESS,
    GAME_STRENGTH,
};
use crate::error::SceneError;
use crate::scene::{Scene, View};
use crate::SceneKind;
use rapier_muscles::arm::{ArmBuilder, JointKind};

/// One game arm under gravity on multibody joints (its static model is exact there), held at
/// goals from the sliders.
pub(super) fn goal_control() -> Result<Scene, SceneError> {
    let view = View {
        at: [0.48, 0.18],
        zoom_px_per_m: 500.0,
    };
    let mut scene = empty(SceneKind::GoalControl, true, view, 400.0);
    let builder = ArmBuilder::new(game_spec())
        .joint_kind(JointKind::Multibody)
        .strength(GAME_STRENGTH);
    add_arm(&mut scene, &builder, false, |model, spec| {
        Ok(goal_drive(
            model,
            Some(calibrated_pps(model, spec)?),
            exact_goals(&[(0.2, GAME_STIFFNESS[0]), (0.0, GAME_STIFFNESS[1])]),
        ))
    })?;
    Ok(scene)
}
