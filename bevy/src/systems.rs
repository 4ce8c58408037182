//! The plugin's systems, in order: [`sync_muscles`] (the ECS into the core set), [`step_muscles`]
//! (the core step on bevy_rapier's sets) and [`write_back`] (tensions and spindles into the
//! components). They run after `PhysicsSet::SyncBackend` and before `PhysicsSet::StepSimulation`.

use crate::components::{
    Muscle, MuscleActivation, MuscleFault, MuscleSpindle, MuscleTension, RapierMuscleHandle,
    RejectedMuscle,
};
use crate::timestep::frame_steps;
use crate::world::MuscleWorld;
use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use rapier_muscles::error::MuscleError;
use rapier_muscles::math::Vector;
use rapier_muscles::muscle::{MissingBodyPolicy, MuscleBuilder};
use rapier_muscles::rapier::dynamics::{RigidBodyHandle, RigidBodySet};
use rapier_muscles::rapier::geometry::ColliderSet;

/// The default context's body set, joints, colliders and configuration.
type Context<'a> = (
    &'a RapierContextSimulation,
    &'a mut RapierRigidBodySet,
    &'a mut RapierContextJoints,
    &'a RapierContextColliders,
    &'a RapierConfiguration,
    &'a SimulationToRenderTime,
);

/// Removes the muscles whose components or entities are gone, builds the new and changed ones,
/// passes on changed activations, and tells the set which bodies bevy_rapier reset the forces
/// of (a changed `ExternalForce` clears a body's user force before it adds its own) and which
/// impulse joints it rewrote (a changed `ImpulseJoint`, motor included). Built muscles whose
/// components did not change are not visited.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn sync_muscles(
    mut commands: Commands,
    mut world: ResMut<MuscleWorld>,
    mut removed: RemovedComponents<Muscle>,
    changed: Query<
        (Entity, &Muscle, &MuscleActivation),
        (Changed<Muscle>, With<RapierMuscleHandle>),
    >,
    activations: Query<(Entity, &MuscleActivation, &RapierMuscleHandle), Changed<MuscleActivation>>,
    pending: Query<
        (Entity, &Muscle, &MuscleActivation),
        (Without<RapierMuscleHandle>, Without<RejectedMuscle>),
    >,
    retried: Query<Entity, (With<RejectedMuscle>, Changed<Muscle>)>,
    handles: Query<&RapierRigidBodyHandle>,
    forces: Query<&RapierRigidBodyHandle, Changed<ExternalForce>>,
    joints: Query<&RapierImpulseJointHandle, Changed<ImpulseJoint>>,
    mut context: Query<Context, With<DefaultRapierContext>>,
) {
    let world = &mut *world;
    for entity in removed.read() {
        world.remove(entity);
        if let Ok(mut entity) = commands.get_entity(entity) {
            entity.remove::<(RapierMuscleHandle, RejectedMuscle)>();
        }
    }
    for entity in &retried {
        commands.entity(entity).remove::<RejectedMuscle>();
    }
    let Ok((_, mut bodies, rapier_joints, colliders, _, _)) = context.single_mut() else {
        return;
    };
    let mut build_into = |commands: &mut Commands,
                          entity: Entity,
                          muscle: &Muscle,
                          activation: f32,
                          world: &mut MuscleWorld| {
        let mut commands = commands.entity(entity);
        match build(
            muscle,
            activation,
            &handles,
            &mut bodies.bodies,
            &colliders.colliders,
        ) {
            Ok(core) => {
                let handle = world.set.insert(core);
                world.insert(entity, handle);
                commands
                    .insert(RapierMuscleHandle(handle))
                    .remove::<MuscleFault>();
            }
            Err(Unbuilt::NoBodyYet(message)) => {
                commands
                    .insert(MuscleFault(message))
                    .remove::<RapierMuscleHandle>();
            }
            Err(Unbuilt::Invalid(message)) => {
                commands
                    .insert((MuscleFault(message), RejectedMuscle))
                    .remove::<RapierMuscleHandle>();
            }
        }
    };
    // A built muscle's components changed: a new path or parameters build it again, a new
    // activation is passed on (a component added with the muscle was used to build it).
    let mut rebuilt = Vec::new();
    for (entity, muscle, activation) in &changed {
        world.remove(entity);
        build_into(&mut commands, entity, muscle, activation.0, world);
        rebuilt.push(entity);
    }
    for (entity, activation, handle) in &activations {
        if rebuilt.contains(&entity) {
            continue;
        }
        if let Err(error) = world.set.set_activation(handle.0, activation.0) {
            commands
                .entity(entity)
                .insert(MuscleFault(error.to_string()));
        }
    }
    for (entity, muscle, activation) in &pending {
        build_into(&mut commands, entity, muscle, activation.0, world);
    }
    for handle in &forces {
        world.set.forget_applied_forces(handle.0);
    }
    for handle in &joints {
        world
            .set
            .impulse_joint_replaced(handle.0, &rapier_joints.impulse_joints);
    }
}

/// Why a muscle entity has no core muscle yet.
enum Unbuilt {
    /// A point's entity has no rigid body in the context (yet): tried again each frame.
    NoBodyYet(String),
    /// The muscle's own data is wrong: tried again once it changes.
    Invalid(String),
}

fn build(
    muscle: &Muscle,
    activation: f32,
    handles: &Query<&RapierRigidBodyHandle>,
    bodies: &mut RigidBodySet,
    colliders: &ColliderSet,
) -> Result<rapier_muscles::muscle::Muscle, Unbuilt> {
    let mut builder = MuscleBuilder {
        model: muscle.model,
        rest_length: muscle.rest_length,
        activation,
        max_activation: muscle.max_activation,
        strength: muscle.strength,
        ..MuscleBuilder::new(muscle.name.clone())
    };
    let mut attached: Vec<RigidBodyHandle> = Vec::with_capacity(muscle.points.len());
    for (index, &(entity, point)) in muscle.points.iter().enumerate() {
        let handle = handles
            .get(entity)
            .ok()
            .filter(|h| bodies.contains(h.0))
            .ok_or_else(|| {
                Unbuilt::NoBodyYet(format!(
                    "muscle `{}`: point {index} is on entity {entity}, which has no rigid body: give it a `RigidBody`",
                    muscle.name
                ))
            })?;
        builder = builder.attach(handle.0, Vector::new(point.x, point.y));
        attached.push(handle.0);
    }
    // Rapier computes a new body's mass properties at its first step; the muscles' torques are
    // taken about the centre of mass before that.
    for handle in attached {
        if let Some(body) = bodies.get_mut(handle) {
            body.recompute_mass_properties_from_colliders(colliders);
        }
    }
    builder
        .build(bodies)
        .map_err(|error| Unbuilt::Invalid(format!("muscle `{}`: {error}", muscle.name)))
}

/// Steps the muscles over this frame's Rapier steps (see [`crate::timestep`]) and
/// deals with the muscles whose bodies are gone as the set's [`MissingBodyPolicy`] says.
pub fn step_muscles(
    mut commands: Commands,
    mut world: ResMut<MuscleWorld>,
    mut context: Query<Context, With<DefaultRapierContext>>,
    mode: Res<TimestepMode>,
    time: Res<Time>,
) {
    let Ok((simulation, mut bodies, mut joints, _, config, lag)) = context.single_mut() else {
        return;
    };
    let frame = frame_steps(*mode, time.delta_secs(), lag.diff);
    if !config.physics_pipeline_active || frame.pipeline_steps == 0 || frame.dt_secs <= 0.0 {
        return;
    }
    let params = frame.muscle_step(&simulation.integration_parameters);
    let joints = &mut *joints;
    let result = world.set.step_with_impulse_joints(
        &params,
        &mut bodies.bodies,
        &mut joints.impulse_joints,
        &mut joints.multibody_joints,
    );
    world.last_error = match result {
        Ok(()) | Err(MuscleError::MissingBodies { .. }) => None,
        Err(error) => Some(error),
    };
    let policy = world.set.missing_body_policy();
    let missing: Vec<_> = world.set.last_missing().to_vec();
    for handle in missing {
        let Some(entity) = world.entity(handle) else {
            continue;
        };
        if policy == MissingBodyPolicy::Remove {
            world.remove(entity);
            commands.entity(entity).despawn();
        } else {
            commands.entity(entity).insert(MuscleFault(
                "a body this muscle is attached to is gone".to_string(),
            ));
        }
    }
}

/// Copies each built muscle's tension and spindle into its components, and its activation too
/// if the set was lent out since the last write-back (a controller may have set it).
pub fn write_back(
    mut world: ResMut<MuscleWorld>,
    mut muscles: Query<(&RapierMuscleHandle, &mut MuscleTension, &mut MuscleSpindle)>,
    mut activations: Query<(&RapierMuscleHandle, &mut MuscleActivation)>,
) {
    let world = &mut *world;
    // `for_each` takes Bevy's dense fold, cheaper per muscle than a `for` loop's cursor.
    muscles
        .iter_mut()
        .for_each(|(handle, mut tension, mut spindle)| {
            if let Some(muscle) = world.set.get(handle.0) {
                tension.set_if_neq(MuscleTension(muscle.tension()));
                spindle.set_if_neq(MuscleSpindle(muscle.spindle()));
            }
        });
    if std::mem::take(&mut world.lent) {
        for (handle, mut activation) in &mut activations {
            if let Some(muscle) = world.set.get(handle.0) {
                activation.set_if_neq(MuscleActivation(muscle.activation()));
            }
        }
    }
}
