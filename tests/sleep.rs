//! Sleep: a sleeping arm wakes when its muscles start to pull, through joint-space and
//! world-space paths alike.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::joints::{explicit_set, step_muscles_in};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::{MuscleBuilder, MuscleHandle, MuscleSet};
use rapier_muscles::rapier::prelude::*;

/// A limb on a revolute joint to the ground, no gravity, bodies free to sleep: `(world, ground,
/// limb)`.
fn one_limb_world() -> (PhysicsWorld, RigidBodyHandle, RigidBodyHandle) {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    let ground = world.bodies.insert(RigidBodyBuilder::fixed());
    let limb = world.bodies.insert(
        RigidBodyBuilder::dynamic().additional_mass_properties(MassProperties::new(
            Vector::new(0.2, 0.0),
            0.03,
            4e-4,
        )),
    );
    world
        .multibody_joints
        .insert(ground, limb, RevoluteJointBuilder::new(), true);
    (world, ground, limb)
}

/// A two-link arm on a fixed ground, no gravity, bodies free to sleep, with an idle muscle over
/// the shoulder (evaluated in joint space) and an idle one from the ground to the forearm over
/// both joints (in world space): `(world, muscles, [shoulder muscle, two-joint muscle],
/// [upper arm, forearm])`.
fn sleepy_two_link_arm() -> (
    PhysicsWorld,
    MuscleSet,
    [MuscleHandle; 2],
    [RigidBodyHandle; 2],
) {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    let ground = world.bodies.insert(RigidBodyBuilder::fixed());
    let mass = MassProperties::new(Vector::new(0.15, 0.0), 0.03, 3e-4);
    let upper = world
        .bodies
        .insert(RigidBodyBuilder::dynamic().additional_mass_properties(mass));
    let fore = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.3, 0.0))
            .additional_mass_properties(mass),
    );
    world
        .multibody_joints
        .insert(ground, upper, RevoluteJointBuilder::new(), true);
    world.multibody_joints.insert(
        upper,
        fore,
        RevoluteJointBuilder::new().local_anchor1(Vector::new(0.3, 0.0)),
        true,
    );
    let mut muscles = explicit_set();
    let shoulder = muscles.insert(
        MuscleBuilder::new("shoulder")
            .attach(ground, Vector::new(0.0, 0.08))
            .attach(upper, Vector::new(0.2, 0.0))
            .build(&world.bodies)
            .unwrap(),
    );
    let two_joint = muscles.insert(
        MuscleBuilder::new("two-joint")
            .attach(ground, Vector::new(0.0, -0.08))
            .attach(fore, Vector::new(0.2, 0.0))
            .build(&world.bodies)
            .unwrap(),
    );
    (world, muscles, [shoulder, two_joint], [upper, fore])
}

#[test]
fn a_sleeping_arm_wakes_when_its_muscles_pull() {
    let (mut world, ground, limb) = one_limb_world();
    for _ in 0..300 {
        world.step();
    }
    assert!(
        world.bodies[limb].is_sleeping(),
        "the idle arm falls asleep"
    );
    let mut muscles = explicit_set();
    muscles.insert(
        MuscleBuilder::new("flexor")
            .attach(ground, Vector::new(0.0, 0.1))
            .attach(limb, Vector::new(0.3, 0.0))
            .activation(0.5)
            .build(&world.bodies)
            .unwrap(),
    );
    let start = world.bodies[limb].rotation().angle();
    for step in 0..30 {
        step_muscles_in(&mut muscles, &mut world);
        world.step();
        if step == 0 {
            assert!(!world.bodies[limb].is_sleeping(), "woken by the first pull");
        }
    }
    assert!(
        (world.bodies[limb].rotation().angle() - start).abs() > 1e-3,
        "the arm moved"
    );
}

/// The arm falls asleep while its muscles are stepped (idle: no activation, slack), so the set's
/// joint plan is long made when they start to pull; the first pull must still wake it.
#[test]
fn an_arm_asleep_under_idle_muscles_wakes_when_they_pull() {
    let (mut world, ground, limb) = one_limb_world();
    let mut muscles = explicit_set();
    let flexor = muscles.insert(
        MuscleBuilder::new("flexor")
            .attach(ground, Vector::new(0.0, 0.1))
            .attach(limb, Vector::new(0.3, 0.0))
            .build(&world.bodies)
            .unwrap(),
    );
    let mut steps = 0;
    while !world.bodies[limb].is_sleeping() {
        step_muscles_in(&mut muscles, &mut world);
        world.step();
        steps += 1;
        assert!(steps < 2000, "the idle arm never fell asleep");
    }
    assert_eq!(
        muscles[flexor].tension(),
        0.0,
        "an idle muscle pulls nothing"
    );
    muscles.set_activation(flexor, 0.5).unwrap();
    let start = world.bodies[limb].rotation().angle();
    step_muscles_in(&mut muscles, &mut world);
    world.step();
    assert!(!world.bodies[limb].is_sleeping(), "woken by the first pull");
    for _ in 0..30 {
        step_muscles_in(&mut muscles, &mut world);
        world.step();
    }
    assert!(
        (world.bodies[limb].rotation().angle() - start).abs() > 1e-3,
        "the arm moved"
    );
}

/// Whichever muscle of a sleeping arm starts to pull, the one evaluated in joint space or the
/// one in world space, the arm wakes at the first step and moves.
#[test]
fn a_sleeping_arm_wakes_for_a_joint_space_and_for_a_world_space_muscle() {
    for pulling in 0..2 {
        let (mut world, mut muscles, handles, links) = sleepy_two_link_arm();
        let mut steps = 0;
        while !links.iter().all(|&link| world.bodies[link].is_sleeping()) {
            step_muscles_in(&mut muscles, &mut world);
            world.step();
            steps += 1;
            assert!(steps < 3000, "the idle arm never fell asleep");
        }
        let start: Vec<Real> = links
            .iter()
            .map(|&link| world.bodies[link].rotation().angle())
            .collect();
        muscles.set_activation(handles[pulling], 0.6).unwrap();
        step_muscles_in(&mut muscles, &mut world);
        world.step();
        assert!(
            links.iter().all(|&link| !world.bodies[link].is_sleeping()),
            "muscle {pulling}: woken by the first pull"
        );
        for _ in 0..30 {
            step_muscles_in(&mut muscles, &mut world);
            world.step();
        }
        let moved = links
            .iter()
            .zip(&start)
            .any(|(&link, start)| (world.bodies[link].rotation().angle() - start).abs() > 1e-3);
        assert!(moved, "muscle {pulling}: the arm moved");
    }
}
