//! The game arm of the controller and motor tests: the two-link arm with 0.96 kg limbs and 300x
//! the paper's muscles, under Rapier's default gravity.

use rapier_muscles::actuation::Coupling;
use rapier_muscles::arm::{two_dof, ArmBuilder, ArmHandles, JointKind};
use rapier_muscles::math::Real;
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

/// How a game loop runs the two-link arm of [`held_arm`].
#[derive(Clone, Copy, Debug)]
pub struct Loop {
    pub kind: JointKind,
    /// Solver iterations.
    pub iterations: usize,
    pub dt_secs: Real,
    /// The muscles' strength factor.
    pub strength: Real,
    pub limb_mass_kg: Real,
    pub coupling: Coupling,
}

/// The two-link arm in a world of its own run as `setup` says, under Rapier's default gravity,
/// its muscles held at 0.8, 0.2, 0.3 and 0.6 of their maximum.
pub fn held_arm(setup: &Loop) -> (PhysicsWorld, MuscleSet, ArmHandles) {
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = setup.limb_mass_kg;
    }
    let mut world = PhysicsWorld::new();
    world.integration_parameters.dt = setup.dt_secs;
    world.integration_parameters.num_solver_iterations = setup.iterations;
    let mut muscles = MuscleSet::new();
    muscles.set_coupling(setup.coupling);
    let arm = ArmBuilder::new(spec)
        .joint_kind(setup.kind)
        .strength(setup.strength)
        .build(&mut world, &mut muscles)
        .unwrap();
    for (&muscle, activation) in arm.muscles.iter().zip([0.8, 0.2, 0.3, 0.6]) {
        muscles
            .set_activation(muscle, activation * setup.strength)
            .unwrap();
    }
    (world, muscles, arm)
}
