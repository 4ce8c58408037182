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

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rapier_muscles::analysis::controller::{ArmModel, GoalController};
use rapier_muscles::arm::{two_dof, GameArm, GameArmBuilder, GameJoint, JointKind};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;
use std::hint::black_box;

const ARMS: usize = 100;

/// 100 arms in a row over a ground, activated and settled for a second.
fn world_of_arms(kind: JointKind) -> (PhysicsWorld, MuscleSet, Vec<GameArm>) {
    let mut world = PhysicsWorld::new();
    let ground = world.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(0.0, -1.5)));
    world.insert_collider(ColliderBuilder::cuboid(200.0, 0.1), Some(ground));
    let mut muscles = MuscleSet::new();
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = 0.96;
    }
    let arms: Vec<GameArm> = (0..ARMS)
        .map(|i| {
            GameArmBuilder::new(spec.clone())
                .joint_kind(kind)
                .strength(300.0)
                .origin(Vector::new(2.0 * i as Real, 0.0))
                .build(&mut world, &mut muscles)
                .unwrap()
        })
        .collect();
    for frame in 0..60 {
        drive(&mut muscles, &arms, frame);
        muscles.step_world(&mut world).unwrap();
        world.step();
    }
    (world, muscles, arms)
}

/// Activations that change every frame (a slow sway per arm).
fn drive(muscles: &mut MuscleSet, arms: &[GameArm], frame: usize) {
    for (i, arm) in arms.iter().enumerate() {
        let phase = (frame as Real * 0.05 + i as Real).sin();
        for (k, &m) in arm.muscles.iter().enumerate() {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            muscles
                .set_activation(m, 150.0 + 100.0 * sign * phase)
                .unwrap();
        }
    }
}

/// Hand-written actuation: per joint a PD torque pair on its two bodies.
fn hand_torques(world: &mut PhysicsWorld, arms: &[GameArm], frame: usize) {
    for (i, arm) in arms.iter().enumerate() {
        let target = 0.3 * (frame as Real * 0.05 + i as Real).sin();
        let mut parent = arm.base;
        for &child in &arm.bodies {
            let (angle, rate) = {
                let (p, c) = (&world.bodies[parent], &world.bodies[child]);
                (
                    c.rotation().angle() - p.rotation().angle(),
                    c.angvel() - p.angvel(),
                )
            };
            let torque = -60.0 * (angle - target) - 2.0 * rate;
            for (body, t) in [(child, torque), (parent, -torque)] {
                let body = &mut world.bodies[body];
                if body.is_dynamic() {
                    body.reset_torques(false);
                    body.add_torque(t, true);
                }
            }
            parent = child;
        }
    }
}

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
        // Only the hand torques act from here on: take the muscles' motors and springs out.
        for arm in &arms {
            for joint in &arm.joints {
                match *joint {
                    GameJoint::Impulse(h) => {
                        if let Some(j) = world.impulse_joints.get_mut(h, true) {
                            j.data.motor_axes = JointAxesMask::empty();
                        }
                    }
                    GameJoint::Multibody(h) => {
                        if let Some((mb, link)) = world.multibody_joints.get_mut(h) {
                            if let Some(link) = mb.link_mut(link) {
                                link.joint.set_spring(2, 0.0, 0.0);
                            }
                        }
                    }
                }
            }
        }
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
