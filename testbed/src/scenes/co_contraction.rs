//! The goal-control arm with MuJoCo's muscles: the stiffness goals sit in the middle of the
//! window co-contraction reaches at the goal pose.

use super::common::{add_arm, calibrated_pps, empty, game_spec, goal_drive, GAME_STRENGTH};
use crate::error::SceneError;
use crate::scene::{Scene, View};
use crate::SceneKind;
use rapier_muscles::arm::{ArmBuilder, JointKind};
use rapier_muscles::control::JointGoal;
use rapier_muscles::math::Real;
use rapier_muscles::rapier::prelude::RigidBodyActivation;

/// MuJoCo's operating range for these muscles: low on the ascending limb of the force-length
/// curve, where co-contraction stiffens (docs/muscle-models.md).
const RANGE: [Real; 2] = [0.65, 0.95];

/// The goal pose, rad.
const POSE: [Real; 2] = [0.2, 0.0];

/// One game arm under gravity on multibody joints with MuJoCo muscles of 300 N, held at `POSE`
/// with stiffnesses from the middle of the window there.
pub(super) fn co_contraction() -> Result<Scene, SceneError> {
    let view = View {
        at: [0.48, 0.18],
        zoom_px_per_m: 500.0,
    };
    let mut scene = empty(SceneKind::CoContraction, true, view, 400.0);
    let spec = game_spec().with_mujoco_muscles(1.0, RANGE);
    let builder = ArmBuilder::new(spec)
        .joint_kind(JointKind::Multibody)
        .strength(GAME_STRENGTH);
    let arm = add_arm(&mut scene, &builder, false, |model, spec| {
        let goals = POSE
            .iter()
            .map(|&angle| JointGoal::window_fraction(angle, 0.5))
            .collect();
        Ok(goal_drive(model, Some(calibrated_pps(model, spec)?), goals))
    })?;
    // The force-velocity curve damps the approach to the goal (a time constant of about a
    // second), slower than Rapier's sleep threshold: Rapier would put the limbs to sleep short
    // of it.
    for &body in &arm.bodies {
        *scene.world.bodies[body].activation_mut() = RigidBodyActivation::cannot_sleep();
    }
    Ok(scene)
}
