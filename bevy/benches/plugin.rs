//! The plugin's own cost: its three systems on 100 arms of entities against its step system
//! alone (the core's muscle step on bevy_rapier's sets), in the same world and run.

mod common;

use bevy::ecs::schedule::{IntoScheduleConfigs, Schedule};
use criterion::{criterion_group, criterion_main, Criterion};
use rapier_muscles_bevy::{step_muscles, sync_muscles, write_back};

fn plugin_cost(c: &mut Criterion) {
    let mut app = common::arms_app();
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
