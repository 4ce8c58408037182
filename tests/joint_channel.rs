//! The joint channel: muscle forces on fixed-root multibody links reach Rapier as generalized
//! forces through the joint springs; the user's own springs are kept and restored.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::{assert_close, tol};
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::arm::{preset, Rig};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::{MuscleBuilder, MuscleSet};
use rapier_muscles::rapier::prelude::*;

/// The revolute axis of a 2D joint in Rapier's spatial layout.
const ANGULAR: usize = 2;

fn joint_of(rig: &Rig, body: &str) -> RigidBodyHandle {
    rig.body(body).unwrap()
}

fn spring(rig: &Rig, joint_body: RigidBodyHandle) -> (Real, Real) {
    let link = *rig
        .world
        .multibody_joints
        .rigid_body_link(joint_body)
        .unwrap();
    rig.world.multibody_joints[link.multibody]
        .link(link.id)
        .unwrap()
        .joint()
        .spring(ANGULAR)
}

fn set_spring(rig: &mut Rig, joint_body: RigidBodyHandle, stiffness: Real, rest: Real) {
    let link = *rig
        .world
        .multibody_joints
        .rigid_body_link(joint_body)
        .unwrap();
    rig.world
        .multibody_joints
        .get_multibody_mut(link.multibody)
        .unwrap()
        .link_mut(link.id)
        .unwrap()
        .joint
        .set_spring(ANGULAR, stiffness, rest);
}

/// The generalized force of the joint's spring in the current pose.
fn spring_force(rig: &Rig, joint_body: RigidBodyHandle) -> Real {
    let (stiffness, rest) = spring(rig, joint_body);
    let index = rig
        .joints()
        .iter()
        .position(|j| j.child == joint_body)
        .unwrap();
    -stiffness * (rig.joint_angle(index) - rest)
}

fn step_muscles(rig: &mut Rig) {
    let dt = rig.dt_secs();
    rig.muscles
        .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
        .unwrap();
}

/// One muscle step in a plain world, with the world's time step.
fn step_muscles_in(muscles: &mut MuscleSet, world: &mut PhysicsWorld) {
    let dt = world.integration_parameters.dt;
    muscles
        .step(dt, &mut world.bodies, &mut world.multibody_joints)
        .unwrap();
}

#[test]
fn both_channels_drive_the_arm_alike() {
    // The same arm, the same activations: the joint springs and the body forces must give the
    // same motion to rounding (the carrier stiffness changes no inertia or damping term).
    for arm in ["one-dof", "two-dof", "two-dof-biarticular"] {
        let make = |channel| {
            let mut rig = Rig::from_spec(&preset(arm).unwrap()).unwrap();
            rig.muscles.set_force_channel(channel);
            let activations: Vec<Real> = (0..rig.muscle_handles().len())
                .map(|i| [0.9, 0.1, 0.3, 0.8, 0.5, 0.2][i])
                .collect();
            rig.set_activations(&activations).unwrap();
            rig
        };
        let (mut joint, mut body) = (
            make(ForceChannel::Automatic),
            make(ForceChannel::BodyForces),
        );
        let mut largest: Real = 0.0;
        for _ in 0..600 {
            joint.step().unwrap();
            body.step().unwrap();
            for (a, b) in joint.joint_angles().iter().zip(body.joint_angles()) {
                largest = largest.max((a - b).abs());
            }
        }
        // Measured: 8e-16 rad (f64), 3.6e-7 rad (f32), a few ulps of the angles.
        assert!(
            largest <= tol(1e-14, 2e-6),
            "{arm}: angles differ by {largest} rad"
        );
        // The arm moved: the comparison is not between two resting arms.
        assert!(joint.joint_angles().iter().any(|a| a.abs() > 0.05), "{arm}");
        // Joint channel: no body holds a force; body channel: no joint holds a spring.
        for (j, k) in joint.joints().iter().zip(body.joints()) {
            assert_eq!(joint.world.bodies[j.child].user_force(), Vector::ZERO);
            assert_eq!(joint.world.bodies[j.child].user_torque(), 0.0);
            assert_eq!(spring(&body, k.child), (0.0, 0.0));
        }
    }
}

#[test]
fn the_users_spring_is_kept_and_restored_exactly() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    let limb = joint_of(&rig, "base");
    rig.set_activations(&[0.8, 0.1]).unwrap();
    set_spring(&mut rig, limb, 0.05, 0.3);
    for step in 0..200 {
        step_muscles(&mut rig);
        let q = rig.joint_angle(0);
        let tau = rig.joint_torques().unwrap()[0];
        let expected = -0.05 * (q - 0.3) + tau;
        assert_close(
            &format!("spring + muscles, step {step}"),
            spring_force(&rig, limb),
            expected,
            tol(1e-14, 1e-6),
        );
        assert_eq!(rig.muscles.user_spring(limb, ANGULAR), Some((0.05, 0.3)));
        rig.world.step();
    }
    // The user replaces the spring between steps: theirs from now on.
    set_spring(&mut rig, limb, 0.02, -0.1);
    step_muscles(&mut rig);
    assert_eq!(rig.muscles.user_spring(limb, ANGULAR), Some((0.02, -0.1)));
    let expected = -0.02 * (rig.joint_angle(0) + 0.1) + rig.joint_torques().unwrap()[0];
    assert_close(
        "replaced spring",
        spring_force(&rig, limb),
        expected,
        tol(1e-14, 1e-6),
    );
    // No tension: the joint holds exactly the user's spring.
    for handle in rig.muscle_handles().to_vec() {
        rig.muscles
            .get_mut(handle)
            .unwrap()
            .set_activation(0.0)
            .unwrap();
        rig.muscles
            .get_mut(handle)
            .unwrap()
            .set_tension(0.0)
            .unwrap();
    }
    rig.set_joint_angles(&[0.0]).unwrap();
    step_muscles(&mut rig);
    assert_eq!(rig.tensions(), vec![0.0, 0.0]);
    assert_eq!(spring(&rig, limb), (0.02, -0.1));
    // Muscles removed: the user's spring is restored and the set forgets the joint.
    rig.set_activations(&[0.8, 0.1]).unwrap();
    step_muscles(&mut rig);
    assert_ne!(spring(&rig, limb), (0.02, -0.1));
    for handle in rig.muscle_handles().to_vec() {
        rig.muscles.remove(handle);
    }
    let dt = rig.dt_secs();
    rig.muscles
        .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
        .unwrap();
    assert_eq!(spring(&rig, limb), (0.02, -0.1));
    assert_eq!(rig.muscles.user_spring(limb, ANGULAR), None);
}

#[test]
fn switching_channels_moves_the_force_and_leaves_nothing_behind() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    let limb = joint_of(&rig, "base");
    rig.set_activations(&[0.8, 0.1]).unwrap();
    let user_force = Vector::new(0.01, -0.02);
    rig.world.bodies[limb].add_force(user_force, true);
    for _ in 0..30 {
        rig.step().unwrap();
    }
    step_muscles(&mut rig);
    assert_eq!(rig.world.bodies[limb].user_force(), user_force);
    assert!(spring_force(&rig, limb).abs() > 1e-3);
    rig.muscles.set_force_channel(ForceChannel::BodyForces);
    step_muscles(&mut rig);
    assert_eq!(spring(&rig, limb), (0.0, 0.0), "the spring is withdrawn");
    assert_ne!(rig.world.bodies[limb].user_force(), user_force);
    rig.muscles.set_force_channel(ForceChannel::Automatic);
    step_muscles(&mut rig);
    assert_eq!(
        rig.world.bodies[limb].user_force(),
        user_force,
        "the body holds the user's force alone again"
    );
    assert_eq!(rig.world.bodies[limb].user_torque(), 0.0);
    assert!(spring_force(&rig, limb).abs() > 1e-3);
}

#[test]
fn a_sleeping_arm_wakes_when_its_muscles_pull() {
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
    for _ in 0..300 {
        world.step();
    }
    assert!(
        world.bodies[limb].is_sleeping(),
        "the idle arm falls asleep"
    );
    let mut muscles = MuscleSet::new();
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

#[test]
fn a_free_floating_multibody_takes_body_forces() {
    // Its root moves by itself: joint springs cannot express a force on the root, so every link
    // gets its muscle force as a user force (equal and opposite: the muscle is internal).
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    let mass = MassProperties::new(Vector::new(0.2, 0.0), 0.03, 4e-4);
    let root = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .additional_mass_properties(mass)
            .can_sleep(false),
    );
    let limb = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.4, 0.0))
            .additional_mass_properties(mass)
            .can_sleep(false),
    );
    let hinge = RevoluteJointBuilder::new().local_anchor1(Vector::new(0.4, 0.0));
    world.multibody_joints.insert(root, limb, hinge, true);
    world.step();
    let mut muscles = MuscleSet::new();
    muscles.insert(
        MuscleBuilder::new("m")
            .attach(root, Vector::new(0.1, 0.1))
            .attach(limb, Vector::new(0.3, 0.0))
            .activation(0.5)
            .build(&world.bodies)
            .unwrap(),
    );
    for _ in 0..20 {
        step_muscles_in(&mut muscles, &mut world);
        let (a, b) = (
            world.bodies[root].user_force(),
            world.bodies[limb].user_force(),
        );
        assert!(b.length() > 1e-3, "the limb holds the muscle force");
        assert!((a + b).length() <= tol(1e-15, 1e-7), "{a:?} + {b:?}");
        let link = *world.multibody_joints.rigid_body_link(limb).unwrap();
        let spring = world.multibody_joints[link.multibody]
            .link(link.id)
            .unwrap()
            .joint()
            .spring(ANGULAR);
        assert_eq!(spring, (0.0, 0.0));
        world.step();
    }
}
