//! [`RapierMuscles`]: bevy_rapier's sets lent to the core as a `PhysicsWorld` for one call, so
//! that the core's arm model and goal controller work on a world of entities unchanged.

use crate::world::MuscleWorld;
use bevy::ecs::system::SystemParam;
use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use rapier_muscles::math::Vector;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::pipeline::PhysicsWorld;

/// The muscle set and the default context's sets, for the core's calls that take a
/// [`PhysicsWorld`] (`ArmModel::new`, `GoalController::sync`, ...).
#[derive(SystemParam)]
pub struct RapierMuscles<'w, 's> {
    muscles: ResMut<'w, MuscleWorld>,
    context: Query<
        'w,
        's,
        (
            &'static RapierContextSimulation,
            &'static mut RapierRigidBodySet,
            &'static mut RapierContextColliders,
            &'static mut RapierContextJoints,
            &'static RapierConfiguration,
        ),
        With<DefaultRapierContext>,
    >,
}

impl RapierMuscles<'_, '_> {
    /// The muscle world, for entity-to-handle lookups.
    pub fn muscle_world(&self) -> &MuscleWorld {
        &self.muscles
    }

    /// Runs `f` on a `PhysicsWorld` that holds the context's bodies, colliders and joints (moved
    /// in and back out, no copy) with its gravity and integration parameters, and on the muscle
    /// set. `None` if there is no default context.
    pub fn with_world<R>(
        &mut self,
        f: impl FnOnce(&mut PhysicsWorld, &mut MuscleSet) -> R,
    ) -> Option<R> {
        let (simulation, mut bodies, mut colliders, mut joints, config) =
            self.context.single_mut().ok()?;
        let muscles = &mut *self.muscles;
        muscles.lent = true;
        let world = &mut muscles.scratch;
        world.gravity = Vector::new(config.gravity.x, config.gravity.y);
        world.integration_parameters = simulation.integration_parameters;
        let joints = &mut *joints;
        let lend = |world: &mut PhysicsWorld,
                    bodies: &mut RapierRigidBodySet,
                    colliders: &mut RapierContextColliders,
                    joints: &mut RapierContextJoints| {
            std::mem::swap(&mut world.bodies, &mut bodies.bodies);
            std::mem::swap(&mut world.colliders, &mut colliders.colliders);
            std::mem::swap(&mut world.impulse_joints, &mut joints.impulse_joints);
            std::mem::swap(&mut world.multibody_joints, &mut joints.multibody_joints);
        };
        lend(world, &mut bodies, &mut colliders, joints);
        let result = f(world, &mut muscles.set);
        // Swapped back: the context holds its own sets again, the scratch world empty ones.
        lend(world, &mut bodies, &mut colliders, joints);
        Some(result)
    }
}
