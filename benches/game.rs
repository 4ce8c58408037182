//! Criterion benchmarks of game worlds: `game/{impulse,multibody}_arms_100/{muscles,muscle_step,torques}`
//! (100 two-link arms with colliders under gravity on a ground, 400 muscles with activations that
//! change every frame, in Rapier's default loop) and `controller/inverse/two_dof` (one goal
//! solve of a warm controller).
//!
//! - `muscles`: the muscle step, then the physics step.
//! - `torques`: the same world driven by hand-written joint torques (a PD pair of body torques per
//!   joint, what a game writes without muscles), then the physics step.
//! - `muscle_step`: the muscle step alone, timed inside the `muscles` loop.
//!
//! `muscles / torques` is the frame's cost against hand-written actuation; `muscle_step /
//! muscles` the muscle step's share of the frame.

mod common;

use common::game_world::{drive, hand_torques, remove_muscle_drives, world_of_arms};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rapier_muscles::analysis::controller::{ArmModel, GoalController};
use rapier_muscles::arm::{two_dof, GameArmBuilder, JointKind};
use rapier_muscles::math::Real;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;
use std::hint::black_box;

fn game(c: &mut Criterion) {
    let mut group = c.benchmark_group("game");
    group.sample_size(20);
    for (id, kind) in [
        ("impulse_arms_100", JointKind::Impulse),
        ("multibody_arms_100", JointKind::Multibody),
    ] {
        let (mut world, mut muscles, arms) = world_of_arms(kind);
        let mut frame = 60;
        group.bench_function(BenchmarkId::new(id, "muscles"), |b| {
            b.iter(|| {
                drive(&mut muscles, &arms, frame);
                frame += 1;
                muscles.step_world(&mut world).unwrap();
                world.step();
            })
        });
        group.bench_function(BenchmarkId::new(id, "muscle_step"), |b| {
            b.iter_custom(|iters| {
                let mut spent = std::time::Duration::ZERO;
                for _ in 0..iters {
                    drive(&mut muscles, &arms, frame);
                    frame += 1;
                    let start = std::time::Instant::now();
                    muscles.step_world(&mut world).unwrap();
                    spent += start.elapsed();
                    world.step();
                }
                spent
            })
        });
        let (mut world, _, arms) = world_of_arms(kind);
        // Only the hand torques act from here on.
        remove_muscle_drives(&mut world, &arms);
        let mut frame = 60;
        group.bench_function(BenchmarkId::new(id, "torques"), |b| {
            b.iter(|| {
                hand_torques(&mut world, &arms, frame);
                frame += 1;
                world.step();
            })
        });
    }
    group.finish();
}

fn controller(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller");
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = 0.96;
    }
    let arm = GameArmBuilder::new(spec)
        .strength(300.0)
        .build(&mut world, &mut muscles)
        .unwrap();
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let mut controller = GoalController::new(model);
    // A goal that moves a little every frame, as a game's does.
    let mut frame = 0;
    group.bench_function(BenchmarkId::new("inverse", "two_dof"), |b| {
        b.iter(|| {
            frame += 1;
            let t = frame as Real * 0.01;
            let goals = [(0.15 + 0.05 * t.sin(), -25.0), (-0.3, -18.0)];
            black_box(controller.solve(&goals).unwrap())
        })
    });
    group.finish();
}

criterion_group!(benches, game, controller);
criterion_main!(benches);
