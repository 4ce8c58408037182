//! Torsos with an impulse-jointed arm each, dropped onto a ground, then posing.

use super::common::{
    add_arm, calibrated_pps, empty, game_spec, goal_drive, GAME_STIFFNESS, GAME_STRENGTH,
};
use crate::error::SceneError;
use crate::scene::{Scene, Script, View};
use crate::SceneKind;
use rapier_muscles::arm::{ArmBuilder, JointKind};
use rapier_muscles::control::JointGoal;
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::rapier::prelude::*;

/// The poses the ragdolls take in turn (per joint angle, rad), each held for [`POSE_SECS`].
/// Under gravity an arm reaches a narrow band of (angle, stiffness): these are inside it at the
/// stiffnesses [`GAME_STIFFNESS`] of 300x muscles on 0.96 kg limbs.
const RAGDOLL_POSES: [[Real; 2]; 3] = [[0.1, 0.4], [0.1, -0.3], [-0.2, -0.4]];
const POSE_SECS: Real = 10.0;

fn ragdoll_goals(time_s: Real, arm: usize, _joints: usize) -> Vec<JointGoal> {
    let pose = ((time_s / POSE_SECS) as usize + arm) % RAGDOLL_POSES.len();
    RAGDOLL_POSES[pose]
        .iter()
        .zip(GAME_STIFFNESS)
        .map(|(&q, k)| JointGoal::exact(q, k))
        .collect()
}

/// Three torsos (dynamic 20 kg boxes) with a two-link impulse-jointed arm each, dropped onto a
/// ground; their controllers follow the torso and step through [`RAGDOLL_POSES`].
pub(super) fn ragdoll() -> Result<Scene, SceneError> {
    let view = View {
        at: [1.6, 0.6],
        zoom_px_per_m: 230.0,
    };
    let mut scene = empty(SceneKind::Ragdoll, true, view, 400.0);
    let ground = scene
        .world
        .insert_body(RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.2)));
    scene
        .world
        .insert_collider(ColliderBuilder::cuboid(20.0, 0.1), Some(ground));
    scene.script = Some(ragdoll_goals as Script);
    let (half_width, half_height, torso_kg) = (0.25, 0.4, 30.0);
    for i in 0..3 {
        let origin = Vector::new(1.5 * i as Real, 1.2 + 0.2 * i as Real);
        let builder = ArmBuilder::new(game_spec())
            .joint_kind(JointKind::Impulse)
            .strength(GAME_STRENGTH)
            .origin(origin);
        let goals = ragdoll_goals(0.0, i, 2);
        let arm = add_arm(&mut scene, &builder, true, |model, spec| {
            let pps = calibrated_pps(model, spec)?;
            Ok(goal_drive(model, Some(pps), goals))
        })?;
        // The torso hangs left of the shoulder (the arm's base origin), its top above it.
        let torso = ColliderBuilder::cuboid(half_width, half_height)
            .translation(Vector::new(-half_width, -0.3))
            .density(torso_kg / (4.0 * half_width * half_height));
        scene.world.insert_collider(torso, Some(arm.base));
        let colliders = &scene.world.colliders;
        scene.world.bodies[arm.base].recompute_mass_properties_from_colliders(colliders);
    }
    Ok(scene)
}
