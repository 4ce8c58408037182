//! 100 arms swaying, with the frame's timings.

use super::common::{
    add_arm, calibrated_pps, empty, exact_goals, game_spec, goal_drive, GAME_STIFFNESS,
    GAME_STRENGTH,
};
use crate::error::SceneError;
use crate::scene::{Scene, Script, View};
use crate::SceneKind;
use rapier_muscles::analysis::pps::PpsController;
use rapier_muscles::arm::{ArmBuilder, JointKind};
use rapier_muscles::control::JointGoal;
use rapier_muscles::math::{Real, Vector};

/// Swaying goals along the band the arms reach, a different phase per arm.
fn crowd_goals(time_s: Real, arm: usize, _joints: usize) -> Vec<JointGoal> {
    let phase = std::f64::consts::TAU as Real * (time_s / 10.0 + arm as Real * 0.07);
    let sway = phase.sin();
    exact_goals(&[
        (0.1 + 0.1 * sway, GAME_STIFFNESS[0]),
        (-0.1 + 0.4 * sway, GAME_STIFFNESS[1]),
    ])
}

/// 100 impulse-jointed game arms on fixed shoulders in a 20 x 5 grid, swaying.
pub(super) fn crowd() -> Result<Scene, SceneError> {
    // The grid below the panels.
    let view = View {
        at: [10.4, 2.5],
        zoom_px_per_m: 58.0,
    };
    let mut scene = empty(SceneKind::Crowd, true, view, 400.0);
    scene.script = Some(crowd_goals as Script);
    // The arms are one arm translated (fixed shoulders, the same gravity): the first arm's
    // calibration, nearest the origin where f32 positions are finest, serves them all.
    let mut pps: Option<PpsController> = None;
    for i in 0..100 {
        let origin = Vector::new((i % 20) as Real * 1.05, (i / 20) as Real * 0.9);
        let builder = ArmBuilder::new(game_spec())
            .joint_kind(JointKind::Impulse)
            .strength(GAME_STRENGTH)
            .origin(origin);
        let goals = crowd_goals(0.0, i, 2);
        add_arm(&mut scene, &builder, false, |model, spec| {
            let pps = match &pps {
                Some(pps) => pps.clone(),
                None => pps.insert(calibrated_pps(model, spec)?).clone(),
            };
            Ok(goal_drive(model, Some(pps), goals))
        })?;
    }
    Ok(scene)
}
