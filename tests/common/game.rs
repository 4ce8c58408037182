//! The game arm of the controller and motor tests: the two-link arm with 0.96 kg limbs and 300x
//! the paper's muscles, under Rapier's default gravity.

use rapier_muscles::arm::{two_dof, ArmBuilder, ArmHandles, JointKind};
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

/// The arm on `kind` joints in a world of its own.
pub fn game_arm_of(kind: JointKind) -> (PhysicsWorld, MuscleSet, ArmHandles) {
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = 0.96;
    }
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(spec)
        .joint_kind(kind)
        .strength(300.0)
        .build(&mut world, &mut muscles)
        .unwrap();
    (world, muscles, arm)
}

/// Goals at `pose` (rad) with each joint's stiffness from the middle of its stiffness window
/// (N m/rad), or `None` if the muscles cannot hold the pose with every joint restoring.
pub fn mid_window_goals(
    model: &rapier_muscles::model::ArmModel,
    pose: &[rapier_muscles::math::Real],
) -> Option<Vec<(rapier_muscles::math::Real, rapier_muscles::math::Real)>> {
    let window = model.stiffness_window(pose).unwrap();
    pose.iter()
        .zip(&window.stiffness)
        .map(|(&angle, range)| range.map(|[stiff, soft]| (angle, 0.5 * (stiff + soft))))
        .collect()
}
