//! Despawning a limb: the muscles on a body can be listed and removed in one call, and the user
//! chooses what a step does with muscles whose body is gone (an error, a skip, or removal); a
//! synced goal controller holds what is left of the arm.

mod common;

use common::game::{game_arm_of, mid_window_goals};
use rapier_muscles::arm::{two_dof, ArmBuilder, ArmHandles, JointKind};
use rapier_muscles::control::{ControlOutput, GoalController};
use rapier_muscles::error::MuscleError;
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::{ArmModel, ModelError};
use rapier_muscles::muscle::{MissingBodyPolicy, MuscleSet};
use rapier_muscles::rapier::prelude::*;

/// Two impulse-jointed game arms, side by side, activated, stepped for a second.
fn two_arms() -> (PhysicsWorld, MuscleSet, [ArmHandles; 2]) {
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let mut build = |x| {
        ArmBuilder::new(two_dof())
            .joint_kind(JointKind::Impulse)
            .origin(Vector::new(x, 0.0))
            .build(&mut world, &mut muscles)
            .unwrap()
    };
    let arms = [build(0.0), build(2.0)];
    for arm in &arms {
        for (&m, a) in arm.muscles.iter().zip([80.0, 20.0, 30.0, 60.0]) {
            muscles.set_activation(m, a).unwrap();
        }
    }
    for _ in 0..60 {
        muscles.step_world(&mut world).unwrap();
        world.step();
    }
    (world, muscles, arms)
}

fn despawn(world: &mut PhysicsWorld, body: RigidBodyHandle) {
    world.remove_body(body);
}

#[test]
fn the_muscles_on_a_body_are_listed_and_removed_in_one_call() {
    let (mut world, mut muscles, arms) = two_arms();
    let outer = arms[0].bodies[1];
    let on_outer: Vec<_> = muscles.muscles_on(outer).collect();
    // The outer flexor and extensor, nothing of the other arm.
    assert_eq!(on_outer, arms[0].muscles[2..].to_vec());
    despawn(&mut world, outer);
    let removed = muscles.remove_muscles_on(outer);
    assert_eq!(removed.len(), 2);
    assert_eq!(muscles.len(), 6);
    for (handle, muscle) in &removed {
        assert!(muscles.get(*handle).is_none(), "{}", muscle.name());
    }
    // The rest of the world steps on, finite, without an error.
    for _ in 0..120 {
        muscles.step_world(&mut world).unwrap();
        world.step();
    }
    for (_, body) in world.bodies.iter() {
        assert!(body.translation().is_finite() && body.angvel().is_finite());
    }
    for (_, muscle) in muscles.iter() {
        assert!(muscle.tension().is_finite());
    }
}

#[test]
fn a_gone_body_is_an_error_naming_its_muscles_by_default() {
    let (mut world, mut muscles, arms) = two_arms();
    despawn(&mut world, arms[1].bodies[1]);
    let error = muscles.step_world(&mut world).unwrap_err();
    let MuscleError::MissingBodies { muscles: names } = &error else {
        panic!("{error}");
    };
    assert_eq!(names, &["outer_flexor", "outer_extensor"]);
    assert_eq!(muscles.last_missing(), &arms[1].muscles[2..]);
    for &handle in &arms[1].muscles[2..] {
        assert_eq!(muscles[handle].tension(), 0.0);
    }
    // Every other muscle was stepped and pulls.
    assert!(muscles[arms[0].muscles[0]].tension() > 0.0);
}

#[test]
fn skip_steps_on_and_remove_drops_the_muscles_of_a_gone_body() {
    for policy in [MissingBodyPolicy::Skip, MissingBodyPolicy::Remove] {
        let (mut world, mut muscles, arms) = two_arms();
        muscles.set_missing_body_policy(policy);
        despawn(&mut world, arms[0].bodies[0]);
        // The base limb carries all four muscles of arm 0.
        muscles.step_world(&mut world).unwrap();
        world.step();
        assert_eq!(muscles.last_missing(), &arms[0].muscles[..], "{policy:?}");
        let remaining = if policy == MissingBodyPolicy::Remove {
            4
        } else {
            8
        };
        assert_eq!(muscles.len(), remaining, "{policy:?}");
        for _ in 0..60 {
            muscles.step_world(&mut world).unwrap();
            world.step();
        }
        let expected_missing = if policy == MissingBodyPolicy::Remove {
            0
        } else {
            4
        };
        assert_eq!(muscles.last_missing().len(), expected_missing, "{policy:?}");
        assert!(muscles[arms[1].muscles[0]].tension() > 0.0);
    }
}

#[test]
#[should_panic]
fn indexing_with_a_stale_handle_panics_as_rapiers_sets_do() {
    let (_, mut muscles, arms) = two_arms();
    let handle = arms[0].muscles[0];
    muscles.remove(handle).unwrap();
    assert!(muscles.get(handle).is_none());
    let _ = &muscles[handle];
}

/// The game arm on impulse joints held by a synced goal controller for `secs`.
fn hold(
    world: &mut PhysicsWorld,
    muscles: &mut MuscleSet,
    controller: &mut GoalController,
    goals: &[(Real, Real)],
    secs: Real,
) -> ControlOutput {
    let mut output = None;
    for _ in 0..(secs * 60.0).round() as usize {
        controller.sync(world, muscles).unwrap();
        let solved = controller.solve(goals).unwrap();
        controller.apply(&solved, muscles).unwrap();
        output = Some(solved);
        muscles.step_world(world).unwrap();
        world.step();
    }
    output.expect("at least one frame")
}

#[test]
fn a_synced_controller_holds_what_is_left_of_an_arm_whose_forearm_is_despawned() {
    for policy in [MissingBodyPolicy::Skip, MissingBodyPolicy::Remove] {
        let (mut world, mut muscles, arm) = game_arm_of(JointKind::Impulse);
        muscles.set_missing_body_policy(policy);
        for &body in &arm.bodies {
            *world.bodies[body].activation_mut() = RigidBodyActivation::cannot_sleep();
        }
        let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
        let pose = [-0.1, 0.3];
        let goals = mid_window_goals(&model, &pose).unwrap();
        let mut controller = GoalController::new(model);
        hold(&mut world, &mut muscles, &mut controller, &goals, 5.0);
        despawn(&mut world, arm.bodies[1]);
        // The shoulder alone: its goal stiffness from its own window now.
        let upper = ArmModel::new(&world, &muscles, &arm.joints[..1], &arm.muscles[..2]).unwrap();
        let goals = [mid_window_goals(&upper, &pose[..1]).unwrap()[0], goals[1]];
        let output = hold(&mut world, &mut muscles, &mut controller, &goals, 10.0);
        assert!(output.reachable, "{policy:?}: {output:?}");
        // Activations in the whole arm's order; the forearm's muscles get none.
        assert_eq!(output.activations.len(), 4);
        assert_eq!(&output.activations[2..], &[0.0, 0.0]);
        assert_eq!(controller.model().joint_count(), 1);
        let shoulder = controller.model().joint_angles(&world)[0];
        assert!(
            (shoulder - pose[0]).abs() < 1e-5,
            "{policy:?}: shoulder at {shoulder} rad against {}",
            pose[0]
        );
    }
}

#[test]
fn a_synced_controller_reads_the_worlds_gravity_and_says_when_the_root_is_gone() {
    let (mut world, mut muscles, arm) = game_arm_of(JointKind::Impulse);
    for &body in &arm.bodies {
        *world.bodies[body].activation_mut() = RigidBodyActivation::cannot_sleep();
    }
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let mut controller = GoalController::new(model);
    // The goals' stiffness from the window under the gravity the arm will have.
    world.gravity = Vector::new(0.0, -3.0);
    assert!(!controller.sync(&mut world, &mut muscles).unwrap());
    assert_eq!(controller.model().gravity(), world.gravity);
    let pose = [0.2, -0.3];
    let goals = mid_window_goals(controller.model(), &pose).unwrap();
    hold(&mut world, &mut muscles, &mut controller, &goals, 10.0);
    for (angle, goal) in controller.model().joint_angles(&world).iter().zip(pose) {
        assert!((angle - goal).abs() < 1e-5, "{angle} rad against {goal}");
    }
    despawn(&mut world, arm.base);
    let error = controller.sync(&mut world, &mut muscles).unwrap_err();
    assert!(matches!(error, ModelError::MissingRoot), "{error}");
    assert!(error.to_string().contains("root"), "{error}");
}
