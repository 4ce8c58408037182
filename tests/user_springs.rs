//! The user's own joint springs under the joint channel: kept, restored exactly, and untouched by
//! repeated or switched-away writes.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::joints::{explicit_rig, spring, spring_force, step_muscles, ANGULAR};
use common::{assert_close, tol};
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::arm::{preset, Rig};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::rapier::prelude::*;

fn joint_of(rig: &Rig, body: &str) -> RigidBodyHandle {
    rig.body(body).unwrap()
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

/// One muscle step from the given tensions, with the pose and motion as they are.
fn step_muscles_from(rig: &mut Rig, tensions: &[Real]) {
    for (handle, &tension) in rig.muscle_handles().to_vec().iter().zip(tensions) {
        rig.muscles
            .get_mut(*handle)
            .unwrap()
            .set_tension(tension)
            .unwrap();
    }
    step_muscles(rig);
}

#[test]
fn the_users_spring_is_kept_and_restored_exactly() {
    let mut rig = explicit_rig(&preset("one-dof").unwrap()).unwrap();
    let limb = joint_of(&rig, "base");
    rig.set_activations(&[0.8, 0.1]).unwrap();
    set_spring(&mut rig, limb, 0.05, 0.3);
    for step in 0..200 {
        step_muscles(&mut rig);
        let q = rig.joint_angle(0).unwrap();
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
    let expected = -0.02 * (rig.joint_angle(0).unwrap() + 0.1) + rig.joint_torques().unwrap()[0];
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

/// A write with the inputs of the last one (what a resting arm makes) leaves the joint as it is;
/// the user's spring, a new pose and a new force still reach it.
#[test]
fn a_repeated_write_changes_nothing_and_any_change_still_reaches_the_joint() {
    let mut rig = explicit_rig(&preset("one-dof").unwrap()).unwrap();
    let limb = joint_of(&rig, "base");
    rig.set_activations(&[0.8, 0.1]).unwrap();
    // A few steps: the tensions have risen, the arm has not reached its rest (no net torque).
    for _ in 0..5 {
        rig.step().unwrap();
    }
    let tensions = rig.tensions();
    // The same tensions, pose and motion: the same force, so the same spring, bit for bit.
    step_muscles_from(&mut rig, &tensions);
    let written = spring(&rig, limb);
    let tau = rig.joint_torques().unwrap()[0];
    assert!(tau.abs() > 1e-3, "the muscles pull: {tau}");
    assert_close(
        "the spring's force",
        spring_force(&rig, limb),
        tau,
        tol(1e-14, 1e-6),
    );
    step_muscles_from(&mut rig, &tensions);
    assert_eq!(spring(&rig, limb), written);
    assert_eq!(rig.joint_torques().unwrap()[0], tau);
    // The user's spring, set between two such steps, is theirs: the joint carries it and the
    // muscles' force.
    set_spring(&mut rig, limb, 0.05, 0.3);
    step_muscles_from(&mut rig, &tensions);
    assert_eq!(rig.muscles.user_spring(limb, ANGULAR), Some((0.05, 0.3)));
    let q = rig.joint_angle(0).unwrap();
    assert_close(
        "user's spring + muscles",
        spring_force(&rig, limb),
        -0.05 * (q - 0.3) + tau,
        tol(1e-14, 1e-6),
    );
    let written = spring(&rig, limb);
    step_muscles_from(&mut rig, &tensions);
    assert_eq!(spring(&rig, limb), written);
    // A new pose, the same tensions: the force of the new pose.
    rig.set_joint_angles(&[q + 0.1]).unwrap();
    step_muscles_from(&mut rig, &tensions);
    let moved_tau = rig.joint_torques().unwrap()[0];
    assert!(
        (moved_tau - tau).abs() > 1e-3 * tau.abs(),
        "the moment arms change with the pose: {moved_tau} against {tau}"
    );
    assert_close(
        "user's spring + muscles, new pose",
        spring_force(&rig, limb),
        -0.05 * (q + 0.1 - 0.3) + moved_tau,
        tol(1e-14, 1e-6),
    );
    // New tensions, the same pose: their force.
    let halved: Vec<Real> = tensions.iter().map(|t| t / 2.0).collect();
    step_muscles_from(&mut rig, &halved);
    let halved_tau = rig.joint_torques().unwrap()[0];
    assert!((halved_tau - moved_tau).abs() > 1e-3 * moved_tau.abs());
    assert_close(
        "user's spring + halved muscles",
        spring_force(&rig, limb),
        -0.05 * (q + 0.1 - 0.3) + halved_tau,
        tol(1e-14, 1e-6),
    );
}

#[test]
fn switching_channels_moves_the_force_and_leaves_nothing_behind() {
    let mut rig = explicit_rig(&preset("one-dof").unwrap()).unwrap();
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
    rig.muscles.set_force_channel(ForceChannel::Joints);
    step_muscles(&mut rig);
    assert_eq!(
        rig.world.bodies[limb].user_force(),
        user_force,
        "the body holds the user's force alone again"
    );
    assert_eq!(rig.world.bodies[limb].user_torque(), 0.0);
    assert!(spring_force(&rig, limb).abs() > 1e-3);
}

/// Switching the channel away and back between two steps changes nothing: the plan is made
/// again for the same channel, and the arm moves bit for bit as its untouched twin.
#[test]
fn a_channel_switched_away_and_back_between_steps_changes_nothing() {
    let spec = preset("two-dof").unwrap();
    let mut switched = explicit_rig(&spec).unwrap();
    let mut twin = explicit_rig(&spec).unwrap();
    for rig in [&mut switched, &mut twin] {
        rig.set_activations(&[0.7, 0.3, 0.2, 0.6]).unwrap();
    }
    for step in 0..120 {
        if step % 7 == 3 {
            switched.muscles.set_force_channel(ForceChannel::BodyForces);
            switched.muscles.set_force_channel(ForceChannel::Joints);
        }
        switched.step().unwrap();
        twin.step().unwrap();
        assert_eq!(
            switched.joint_angles().unwrap(),
            twin.joint_angles().unwrap(),
            "step {step}"
        );
        assert_eq!(switched.tensions(), twin.tensions(), "step {step}");
    }
    assert!(twin.joint_angles().unwrap().iter().any(|q| q.abs() > 1e-3));
}
