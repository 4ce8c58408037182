//! Sleep: a sleeping arm wakes when its muscles start to pull, through joint-space and
//! world-space paths alike; an arm held by a synced goal controller sleeps at its goal, stays
//! asleep, and after a hit comes back and sleeps again.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::game::{game_arm_of, mid_window_goals};
use common::joints::{explicit_set, step_muscles_in};
use rapier_muscles::arm::JointKind;
use rapier_muscles::control::{GoalController, GOAL_REST_TOLERANCE_RAD};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::ArmModel;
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

/// One frame of the game arm held at `goals` by a synced controller; `true` if both limbs sleep
/// after it.
fn held_frame(
    world: &mut PhysicsWorld,
    muscles: &mut MuscleSet,
    controller: &mut GoalController,
    goals: &[(Real, Real)],
    limbs: &[RigidBodyHandle],
) -> bool {
    controller.sync(world, muscles).unwrap();
    let output = controller.solve(goals).unwrap();
    assert!(output.reachable, "{output:?}");
    controller.apply(&output, muscles).unwrap();
    muscles.step_world(world).unwrap();
    world.step();
    limbs.iter().all(|&b| world.bodies[b].is_sleeping())
}

#[test]
fn a_held_ragdoll_arm_sleeps_at_its_goal_and_comes_back_to_it_after_a_hit() {
    for kind in [JointKind::Impulse, JointKind::Multibody] {
        let (mut world, mut muscles, arm) = game_arm_of(kind);
        let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
        let pose = [0.3, -0.4];
        let goals = mid_window_goals(&model, &pose).unwrap();
        let mut controller = GoalController::new(model);
        let error = |controller: &GoalController, world: &PhysicsWorld| {
            let angles = controller.model().joint_angles(world);
            (0..2)
                .map(|j| (angles[j] - pose[j]).abs())
                .fold(0.0, Real::max)
        };
        let frame = |world: &mut PhysicsWorld, muscles: &mut MuscleSet, c: &mut _| {
            held_frame(world, muscles, c, &goals, &arm.bodies)
        };
        // It falls asleep once, at its goal, and stays asleep.
        let mut asleep_since = None;
        for n in 0..60 * 30 {
            let asleep = frame(&mut world, &mut muscles, &mut controller);
            match (asleep, asleep_since) {
                (true, None) => asleep_since = Some(n),
                (false, Some(since)) => panic!("{kind:?}: asleep at frame {since}, awake at {n}"),
                _ => {}
            }
        }
        let since = asleep_since.unwrap_or_else(|| panic!("{kind:?}: never asleep"));
        let at_rest = error(&controller, &world);
        assert!(
            at_rest <= GOAL_REST_TOLERANCE_RAD,
            "{kind:?}: {at_rest} rad"
        );
        assert!(since < 60 * 20, "{kind:?}: asleep only at frame {since}");
        // Woken with nothing changed, it barely moves and sleeps again at its goal.
        for &body in &arm.bodies {
            world.bodies[body].wake_up(true);
        }
        let mut moved: Real = 0.0;
        for _ in 0..60 * 3 {
            frame(&mut world, &mut muscles, &mut controller);
            moved = moved.max((error(&controller, &world) - at_rest).abs());
        }
        assert!(
            moved <= GOAL_REST_TOLERANCE_RAD,
            "{kind:?}: woken, it twitched by {moved} rad"
        );
        assert!(frame(&mut world, &mut muscles, &mut controller), "{kind:?}");
        // A hit wakes it; it is back within 1e-2 rad in 3 s and asleep at its goal again.
        world.bodies[arm.bodies[1]].apply_impulse(Vector::new(0.0, 5.0), true);
        let mut woke = false;
        for n in 0..60 * 30 {
            woke |= !frame(&mut world, &mut muscles, &mut controller);
            if n == 60 * 3 {
                let back = error(&controller, &world);
                assert!(back < 1e-2, "{kind:?}: {back} rad 3 s after the hit");
            }
        }
        assert!(woke, "{kind:?}: the hit did not wake it");
        assert!(frame(&mut world, &mut muscles, &mut controller), "{kind:?}");
        let again = error(&controller, &world);
        assert!(again <= GOAL_REST_TOLERANCE_RAD, "{kind:?}: {again} rad");
    }
}
