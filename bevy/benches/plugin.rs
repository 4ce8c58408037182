//! The plugin's own cost: its three systems on 100 arms of entities against its step system
//! alone (the core's muscle step on bevy_rapier's sets), in the same world and run.

use bevy::ecs::schedule::Schedule;
use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use criterion::{criterion_group, criterion_main, Criterion};
use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
use rapier_muscles::math::Vector;
use rapier_muscles_bevy::{
    spawn_arm, step_muscles, sync_muscles, write_back, MuscleActivation, MusclePlugin,
};

const ARMS: usize = 100;

/// An app with 100 two-link arms on impulse joints, their muscles at a fifth of their range and
/// their bodies kept awake (a sleeping body's muscles are not stepped), run for a second so
/// that every muscle is built and taut.
fn arms_app() -> App {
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

fn plugin_cost(c: &mut Criterion) {
    let mut app = arms_app();
    let world = app.world_mut();
    let mut step_only = Schedule::default();
    step_only.add_systems(step_muscles);
    let mut plugin = Schedule::default();
    plugin.add_systems((sync_muscles, step_muscles, write_back).chain());
    let mut sync_only = Schedule::default();
    sync_only.add_systems(sync_muscles);
    let mut write_only = Schedule::default();
    write_only.add_systems(write_back);
    let mut group = c.benchmark_group("plugin-100-arms");
    group.bench_function("sync", |b| b.iter(|| sync_only.run(world)));
    group.bench_function("write-back", |b| b.iter(|| write_only.run(world)));
    group.bench_function("core-step", |b| b.iter(|| step_only.run(world)));
    group.bench_function("sync-step-writeback", |b| b.iter(|| plugin.run(world)));
    group.finish();
}

criterion_group!(benches, plugin_cost);
criterion_main!(benches);
