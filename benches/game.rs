//! Criterion benchmarks of game worlds: `game/{impulse,multibody}_arms_100/{muscles,muscle_step,torques,interleaved}`
//! (100 two-link arms with colliders under gravity on a ground, 400 muscles with activations that
//! change every frame, in Rapier's default loop), `controller/inverse/two_dof` (one goal
//! solve of a warm controller), `controller/inverse/two_dof_held` (the same goals again),
//! `controller/goals/{out_of_reach,within,stiffest,unholdable}` (the other goal kinds, moving
//! every frame), `controller/reachable/two_dof` (the stiffness window of a pose),
//! `controller/stable_search/{off,on}` (the linear humanoid leg's window goals where their answer
//! rests unstably, without and with the stable search) and
//! `controlled/impulse_arms_100/{every_second,every_frame}` (100 arms held at goals by muscles
//! and a controller each against Rapier's motors, `benches/common/controlled.rs`).
//!
//! - `muscles`: the muscle step, then the physics step.
//! - `torques`: the same world driven by hand-written joint torques (a PD pair of body torques per
//!   joint, what a game writes without muscles), then the physics step.
//! - `muscle_step`: the muscle step alone, timed inside the `muscles` loop.
//! - `interleaved`: a `muscles` frame and a `torques` frame in turn (one iteration is both);
//!   prints the ratio of their totals, `muscles / torques` measured under the same noise.
//!
//! `muscles / torques` is the frame's cost against hand-written actuation; `muscle_step /
//! muscles` the muscle step's share of the frame.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;

use common::controlled::{GoalMotion, MotorArms, MuscleArms};
use common::game_world::{drive, hand_torques, remove_muscle_drives, world_of_arms, ARMS};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rapier_muscles::arm::{humanoid_leg, two_dof, ArmBuilder, JointKind, ModelKind};
use rapier_muscles::control::{GoalController, JointGoal};
use rapier_muscles::math::Real;
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;
use std::hint::black_box;
use std::time::{Duration, Instant};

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
                let mut spent = Duration::ZERO;
                for _ in 0..iters {
                    drive(&mut muscles, &arms, frame);
                    frame += 1;
                    let start = Instant::now();
                    muscles.step_world(&mut world).unwrap();
                    spent += start.elapsed();
                    world.step();
                }
                spent
            })
        });
        let (mut torque_world, _, torque_arms) = world_of_arms(kind);
        // Only the hand torques act from here on.
        remove_muscle_drives(&mut torque_world, &torque_arms);
        let mut torque_frame = 60;
        group.bench_function(BenchmarkId::new(id, "torques"), |b| {
            b.iter(|| {
                hand_torques(&mut torque_world, &torque_arms, torque_frame);
                torque_frame += 1;
                torque_world.step();
            })
        });
        // Both worlds a frame each in turn, so the machine's noise falls on both alike; the
        // ratio of their totals is item 7's frame ratio.
        let mut totals = (Duration::ZERO, Duration::ZERO, 0_u64);
        group.bench_function(BenchmarkId::new(id, "interleaved"), |b| {
            b.iter_custom(|iters| {
                let mut spent = Duration::ZERO;
                for _ in 0..iters {
                    let start = Instant::now();
                    drive(&mut muscles, &arms, frame);
                    frame += 1;
                    muscles.step_world(&mut world).unwrap();
                    world.step();
                    let muscled = Instant::now();
                    hand_torques(&mut torque_world, &torque_arms, torque_frame);
                    torque_frame += 1;
                    torque_world.step();
                    let torqued = Instant::now();
                    totals.0 += muscled - start;
                    totals.1 += torqued - muscled;
                    totals.2 += 1;
                    spent += torqued - start;
                }
                spent
            })
        });
        if totals.2 > 0 {
            eprintln!(
                "game/{id}/interleaved: muscles / torques = {:.3} over {} frames each",
                totals.0.as_secs_f64() / totals.1.as_secs_f64(),
                totals.2
            );
        }
    }
    group.finish();
}

/// The goals of a frame at time `t`, s.
type GoalsAt = fn(Real) -> [JointGoal; 2];

fn controller(c: &mut Criterion) {
    let mut group = c.benchmark_group("controller");
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = 0.96;
    }
    let arm = ArmBuilder::new(spec)
        .strength(300.0)
        .build(&mut world, &mut muscles)
        .unwrap();
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let mut controller = GoalController::new(model);
    // A goal that moves a little every frame, as a game's does, inside the stiffness window
    // (about -22 to -18 N m/rad at the base, -23 to -15 at the outer joint).
    let mut frame = 0;
    group.bench_function(BenchmarkId::new("inverse", "two_dof"), |b| {
        b.iter(|| {
            frame += 1;
            let t = frame as Real * 0.01;
            let goals = [(0.15 + 0.05 * t.sin(), -20.0), (-0.3, -18.0)];
            black_box(controller.solve(&goals).unwrap())
        })
    });
    // Goals held for many frames (a game's pose changes every second or so): the last answer.
    group.bench_function(BenchmarkId::new("inverse", "two_dof_held"), |b| {
        let goals = [(0.15, -20.0), (-0.3, -18.0)];
        b.iter(|| black_box(controller.solve(black_box(&goals)).unwrap()))
    });
    // The other goal kinds, each moving a little every frame: a stiffness out of reach, a
    // range, the stiffest, a shoulder goal the muscles cannot lift (moved to a held pose), and
    // the window.
    let kinds: [(&str, GoalsAt); 4] = [
        // Stiffer than the muscles make the base: the nearest stiffness, by the exhaustive solve.
        ("out_of_reach", |t| {
            [
                JointGoal::exact(0.15 + 0.05 * t.sin(), -25.0),
                JointGoal::exact(-0.3, -18.0),
            ]
        }),
        ("within", |t| {
            [
                JointGoal::within(0.15 + 0.05 * t.sin(), -40.0, -10.0),
                JointGoal::within(-0.3, -40.0, -10.0),
            ]
        }),
        ("stiffest", |t| {
            [
                JointGoal::stiffest(0.15 + 0.05 * t.sin()),
                JointGoal::stiffest(-0.3),
            ]
        }),
        ("unholdable", |t| {
            [
                JointGoal::exact(1.4 + 0.05 * t.sin(), -25.0),
                JointGoal::exact(0.0, -18.0),
            ]
        }),
    ];
    for (name, goals_at) in kinds {
        group.bench_function(BenchmarkId::new("goals", name), |b| {
            b.iter(|| {
                frame += 1;
                let goals = goals_at(frame as Real * 0.01);
                black_box(controller.solve_goals(&goals).unwrap())
            })
        });
    }
    group.bench_function(BenchmarkId::new("reachable", "two_dof"), |b| {
        b.iter(|| {
            frame += 1;
            let t = frame as Real * 0.01;
            black_box(
                controller
                    .reachable(&[0.15 + 0.05 * t.sin(), -0.3])
                    .unwrap(),
            )
        })
    });
    stable_search(&mut group);
    group.finish();
}

/// The linear humanoid leg hung under gravity, window goals near (0.6, -0.8) rad moving a
/// little every frame: their answer rests unstably, and the search replaces it by a stable one.
fn stable_search(group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>) {
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(humanoid_leg(ModelKind::Linear))
        .turned(-std::f64::consts::FRAC_PI_2 as Real)
        .build(&mut world, &mut muscles)
        .unwrap();
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let mut frame = 0;
    for (name, on) in [("off", false), ("on", true)] {
        let mut controller = GoalController::new(model.clone());
        controller.set_stable_search(on);
        group.bench_function(BenchmarkId::new("stable_search", name), |b| {
            b.iter(|| {
                frame += 1;
                let hip = 0.6 + 0.01 * (frame as Real * 0.01).sin();
                let goals = [
                    JointGoal::window_fraction(hip, 0.75),
                    JointGoal::window_fraction(-0.8, 0.75),
                ];
                black_box(controller.solve_goals(&goals).unwrap())
            })
        });
    }
}

/// 100 arms held at moving goals by their muscles and a [`GoalController`] each
/// ([`MuscleArms`]) and by Rapier's joint motors ([`MotorArms`]), a frame of each in turn.
/// Prints the ratio of the two totals and how many solves missed their goal.
fn controlled(c: &mut Criterion) {
    let mut group = c.benchmark_group("controlled");
    group.sample_size(20);
    for (name, motion) in [
        ("every_second", GoalMotion::EverySecond),
        ("every_frame", GoalMotion::EveryFrame),
    ] {
        let (mut muscle_arms, mut motor_arms) = (MuscleArms::new(), MotorArms::new());
        let mut frame = 60;
        let (mut muscled, mut motored, mut frames) = (Duration::ZERO, Duration::ZERO, 0_u64);
        let mut errors = (0.0, 0.0);
        group.bench_function(BenchmarkId::new("impulse_arms_100", name), |b| {
            b.iter_custom(|iters| {
                let mut spent = Duration::ZERO;
                for _ in 0..iters {
                    motor_arms.set_goals(motion, frame);
                    let start = Instant::now();
                    muscle_arms.frame(motion, frame);
                    let middle = Instant::now();
                    motor_arms.frame(motion, frame);
                    let end = Instant::now();
                    errors.0 += muscle_arms.error(motion, frame);
                    errors.1 += motor_arms.error(motion, frame);
                    frame += 1;
                    muscled += middle - start;
                    motored += end - middle;
                    frames += 1;
                    spent += end - start;
                }
                spent
            })
        });
        if frames > 0 {
            eprintln!(
                "controlled/impulse_arms_100/{name}: muscles and controller / motors = {:.3} over {frames} frames each; {} of {} solves missed their goal; mean distance from the goal {:.2e} rad (muscles), {:.2e} rad (motors)",
                muscled.as_secs_f64() / motored.as_secs_f64(),
                muscle_arms.missed,
                frames * ARMS as u64,
                errors.0 / frames as Real,
                errors.1 / frames as Real,
            );
        }
    }
    group.finish();
}

criterion_group!(benches, game, controller, controlled);
criterion_main!(benches);
