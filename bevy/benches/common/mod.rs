//! The world of the plugin benches: 100 arms of entities.

use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
use rapier_muscles::math::Vector;
use rapier_muscles_bevy::{spawn_arm, MuscleActivation, MusclePlugin};

const ARMS: usize = 100;

/// An app with 100 two-link arms on impulse joints, their muscles at a fifth of their range and
/// their bodies kept awake (a sleeping body's muscles are not stepped), run for a second so
/// that every muscle is built and taut.
pub fn arms_app() -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        TransformPlugin,
        RapierPhysicsPlugin::<NoUserData>::default(),
        MusclePlugin::default(),
    ));
    app.insert_resource(TimestepMode::Fixed {
        dt: 1.0 / 60.0,
        substeps: 1,
    });
    let world = app.world_mut();
    let mut commands = world.commands();
    for i in 0..ARMS {
        let builder = ArmBuilder::new(two_dof())
            .joint_kind(JointKind::Impulse)
            .origin(Vector::new(i as f32, 0.0));
        let arm = spawn_arm(&mut commands, &builder).unwrap();
        for body in arm.bodies {
            commands.entity(body).insert(Sleeping::disabled());
        }
        for muscle in arm.muscles {
            commands.entity(muscle).insert(MuscleActivation(20.0));
        }
    }
    world.flush();
    for _ in 0..60 {
        app.update();
    }
    app
}
