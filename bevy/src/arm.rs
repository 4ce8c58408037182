//! Arms of entities: the arm an [`ArmBuilder`] makes, spawned as bevy_rapier bodies, colliders,
//! joints and muscle entities.

use crate::components::{Muscle, MuscleActivation};
use bevy::platform::collections::HashMap;
use bevy::prelude::*;
use bevy_rapier2d::dynamics::GenericJoint as BevyGenericJoint;
use bevy_rapier2d::prelude::*;
use rapier_muscles::arm::{ArmBuilder, JointHandle, JointKind, SpecError};
use rapier_muscles::muscle::{MuscleSet, RestLength};
use rapier_muscles::rapier::dynamics::{RigidBodyHandle, RigidBodyType};
use rapier_muscles::rapier::pipeline::PhysicsWorld;

/// The entities of an arm spawned by [`spawn_arm`], each list in the spec's order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct EntityArm {
    /// The fixed body standing for the spec's ground.
    pub base: Entity,
    /// The spec's bodies.
    pub bodies: Vec<Entity>,
    /// The entity that holds each joint (its child body, as in bevy_rapier).
    pub joints: Vec<Entity>,
    /// The muscle entities.
    pub muscles: Vec<Entity>,
}

/// Spawns the arm `builder` makes (the same bodies, colliders, joints and muscles, at the same
/// poses) as entities. The joints are `ImpulseJoint`s or `MultibodyJoint`s as
/// `builder.joint_kind` says; the muscles carry their model with the builder's strength in it
/// and the rest lengths and length ranges the builder gave them.
pub fn spawn_arm(commands: &mut Commands, builder: &ArmBuilder) -> Result<EntityArm, SpecError> {
    // Built in a world of its own with impulse joints, whose data both joint kinds take.
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let impulse = ArmBuilder {
        joint_kind: JointKind::Impulse,
        ..builder.clone()
    };
    let handles = impulse.build(&mut world, &mut muscles)?;
    let mut entity_of: HashMap<RigidBodyHandle, Entity> = HashMap::default();
    for &handle in std::iter::once(&handles.base).chain(&handles.bodies) {
        entity_of.insert(handle, spawn_body(commands, &world, handle));
    }
    let joints = handles
        .joints
        .iter()
        .filter_map(|joint| match joint {
            JointHandle::Impulse(handle) => world.impulse_joints.get(*handle),
            JointHandle::Multibody(_) => None,
        })
        .map(|joint| {
            let (parent, child) = (entity_of[&joint.body1()], entity_of[&joint.body2()]);
            let data = TypedJoint::GenericJoint(BevyGenericJoint { raw: joint.data });
            let mut entity = commands.entity(child);
            match builder.joint_kind {
                JointKind::Impulse => entity.insert(ImpulseJoint::new(parent, data)),
                JointKind::Multibody => entity.insert(MultibodyJoint::new(parent, data)),
            };
            child
        })
        .collect();
    let muscles = handles
        .muscles
        .iter()
        .map(|&handle| {
            let muscle = &muscles[handle];
            let component = Muscle {
                name: muscle.name().to_string(),
                points: muscle
                    .attachments()
                    .iter()
                    .map(|a| {
                        (
                            entity_of[&a.body],
                            Vec2::new(a.local_point.x, a.local_point.y),
                        )
                    })
                    .collect(),
                model: *muscle.model(),
                rest_length: RestLength::Meters(muscle.rest_length_m()),
                strength: 1.0,
                max_activation: Some(muscle.max_activation()),
            };
            commands
                .spawn((component, MuscleActivation(muscle.activation())))
                .id()
        })
        .collect();
    Ok(EntityArm {
        base: entity_of[&handles.base],
        bodies: handles.bodies.iter().map(|h| entity_of[h]).collect(),
        joints,
        muscles,
    })
}

/// A body of `world` as an entity, its colliders as child entities.
fn spawn_body(commands: &mut Commands, world: &PhysicsWorld, handle: RigidBodyHandle) -> Entity {
    let body = &world.bodies[handle];
    let kind = match body.body_type() {
        RigidBodyType::Dynamic => RigidBody::Dynamic,
        RigidBodyType::Fixed => RigidBody::Fixed,
        RigidBodyType::KinematicPositionBased => RigidBody::KinematicPositionBased,
        RigidBodyType::KinematicVelocityBased => RigidBody::KinematicVelocityBased,
    };
    let pose = body.position();
    let entity = commands
        .spawn((
            kind,
            transform(
                pose.translation.x,
                pose.translation.y,
                pose.rotation.angle(),
            ),
        ))
        .id();
    for &collider in body.colliders() {
        let collider = &world.colliders[collider];
        let local = collider.position_wrt_parent().copied().unwrap_or_default();
        commands.spawn((
            Collider::from(collider.shared_shape().clone()),
            ColliderMassProperties::Density(collider.density()),
            transform(
                local.translation.x,
                local.translation.y,
                local.rotation.angle(),
            ),
            ChildOf(entity),
        ));
    }
    entity
}

fn transform(x: f32, y: f32, angle_rad: f32) -> Transform {
    Transform::from_xyz(x, y, 0.0).with_rotation(Quat::from_rotation_z(angle_rad))
}
