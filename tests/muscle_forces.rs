//! Paths, moment arms, applied forces and the force bookkeeping of `MuscleSet::step`.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::bodies::center_of_mass_in_world;
use common::{assert_close, tol};
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::arm::{preset, Rig};
use rapier_muscles::error::MuscleError;
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::{MuscleBuilder, MuscleSet};
use rapier_muscles::rapier::prelude::*;

fn sqrt_tenth() -> Real {
    (0.1 as Real).sqrt()
}

#[test]
// The spot values keep the digits they were given with; the f32 build rounds them (and its
// tolerance is set for that).
#[allow(clippy::excessive_precision)]
fn one_dof_at_zero_has_the_papers_lengths_and_moment_arms() {
    let rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    for length in rig.muscle_lengths().unwrap() {
        assert_close("length", length, 0.316227766, tol(1e-9, 1e-6));
    }
    let arms = rig.moment_arms().unwrap();
    let expected = 0.03 / sqrt_tenth();
    assert_close("flexor arm", arms[0][0], expected, tol(1e-12, 1e-6));
    assert_close("extensor arm", arms[1][0], -expected, tol(1e-12, 1e-6));
    assert_close("0.0948683", expected, 0.0948683, 1e-7);
}

/// The torque about the hinge of what the muscles wrote into the limb's user force and torque.
fn hinge_torque_of_user_forces(rig: &Rig, body: &str, hinge: Vector) -> Real {
    let limb = &rig.world.bodies[rig.body(body).unwrap()];
    let com = center_of_mass_in_world(limb);
    limb.user_torque() + (com - hinge).perp_dot(limb.user_force())
}

/// The generalized force on the revolute joint whose child body is `joint_body`, read from the
/// joint's spring in the current pose (what the joint channel wrote).
fn spring_torque(rig: &Rig, joint_body: RigidBodyHandle) -> Real {
    let link = *rig
        .world
        .multibody_joints
        .rigid_body_link(joint_body)
        .unwrap();
    let joint = rig.world.multibody_joints[link.multibody]
        .link(link.id)
        .unwrap()
        .joint();
    let (stiffness, rest) = joint.spring(2);
    -stiffness * (joint.coords()[2] - rest)
}

#[test]
fn applied_forces_do_the_virtual_work_of_tension_times_moment_arm() {
    for channel in [ForceChannel::BodyForces, ForceChannel::Joints] {
        let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
        rig.muscles.set_force_channel(channel);
        rig.set_activations(&[0.7, 0.0]).unwrap();
        // Only the muscle step (no physics step): the forces of the new tensions are in the world.
        let dt = rig.dt_secs();
        rig.muscles
            .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
            .unwrap();
        let tensions = rig.tensions();
        assert!(tensions[0] > 0.0 && tensions[1] == 0.0);
        let limb = rig.body("base").unwrap();
        let (body_torque, joint_torque) = (
            hinge_torque_of_user_forces(&rig, "base", Vector::ZERO),
            spring_torque(&rig, limb),
        );
        let expected = tensions[0] * 0.03 / sqrt_tenth();
        // Exactly one channel carries the force, to rounding.
        let (carried, other) = match channel {
            ForceChannel::BodyForces => (body_torque, joint_torque),
            ForceChannel::Joints => (joint_torque, body_torque),
        };
        let what = format!("{channel:?} hinge torque");
        assert_close(&what, carried, expected, tol(1e-12, 1e-6) * expected);
        assert_eq!(other, 0.0, "{channel:?}: the other channel holds nothing");
        // The same through Rapier's body Jacobian.
        let generalized = rig.joint_torques().unwrap();
        assert_close(
            "Jacobian torque",
            generalized[0],
            expected,
            tol(1e-12, 1e-6) * expected,
        );
    }
}

#[test]
fn outer_muscles_exert_no_torque_on_the_base_joint_but_biarticular_ones_do() {
    let mut rig = Rig::from_spec(&preset("two-dof-biarticular").unwrap()).unwrap();
    for pose in [[0.0, 0.0], [0.4, -0.9], [-1.2, 1.3], [0.9, 0.2]] {
        rig.set_joint_angles(&pose).unwrap();
        let arms = rig.moment_arms().unwrap();
        for (m, name) in ["outer_flexor", "outer_extensor"].iter().enumerate() {
            let r = &arms[2 + m];
            assert!(
                r[0].abs() <= tol(1e-12, 1e-6),
                "{name} on base at {pose:?}: {}",
                r[0]
            );
            assert!(r[1].abs() > 1e-3, "{name} on outer at {pose:?}: {}", r[1]);
        }
        for (m, name) in ["base_flexor", "base_extensor"].iter().enumerate() {
            assert_eq!(arms[m][1], 0.0, "{name} on outer");
        }
        for (m, name) in ["bi_flexor", "bi_extensor"].iter().enumerate() {
            let r = &arms[4 + m];
            assert!(
                r[0].abs() > 1e-3 && r[1].abs() > 1e-3,
                "{name} at {pose:?}: {r:?}"
            );
        }
    }
}

#[test]
fn moment_arms_equal_minus_the_length_derivative() {
    // r = -dl/dtheta, checked by central differences of the path length in the world.
    let mut rig = Rig::from_spec(&preset("two-dof-biarticular").unwrap()).unwrap();
    let pose = [0.3, -0.7];
    let h = tol(1e-6, 1e-2);
    rig.set_joint_angles(&pose).unwrap();
    let arms = rig.moment_arms().unwrap();
    for joint in 0..2 {
        let mut plus = pose;
        plus[joint] += h;
        rig.set_joint_angles(&plus).unwrap();
        let l_plus = rig.muscle_lengths().unwrap();
        let mut minus = pose;
        minus[joint] -= h;
        rig.set_joint_angles(&minus).unwrap();
        let l_minus = rig.muscle_lengths().unwrap();
        for m in 0..arms.len() {
            let fd = -(l_plus[m] - l_minus[m]) / (2.0 * h);
            assert_close(
                &format!("muscle {m} joint {joint}"),
                arms[m][joint],
                fd,
                tol(1e-9, 1e-3),
            );
        }
    }
}

#[test]
fn muscle_forces_replace_themselves_and_keep_the_users_forces() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    rig.muscles.set_force_channel(ForceChannel::BodyForces);
    rig.set_activations(&[0.6, 0.2]).unwrap();
    let limb = rig.body("base").unwrap();
    let user_force = Vector::new(0.01, -0.02);
    let user_torque = 0.001;
    rig.world.bodies[limb].add_force(user_force, true);
    rig.world.bodies[limb].add_torque(user_torque, true);
    let dt = rig.dt_secs();
    for step in 0..500 {
        rig.muscles
            .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
            .unwrap();
        // Expected: the user's force plus this step's muscle forces at the insertion.
        let body = &rig.world.bodies[limb];
        let insertion = body.position().transform_point(Vector::new(0.3, 0.0));
        let mut muscle_force = Vector::ZERO;
        for (origin, tension) in [Vector::new(0.0, 0.1), Vector::new(0.0, -0.1)]
            .into_iter()
            .zip(rig.tensions())
        {
            muscle_force += tension * (origin - insertion).normalize();
        }
        let com = center_of_mass_in_world(body);
        let expected_force = user_force + muscle_force;
        let expected_torque = user_torque + (insertion - com).perp_dot(muscle_force);
        let f = body.user_force();
        assert_close(
            &format!("fx step {step}"),
            f.x,
            expected_force.x,
            tol(1e-14, 1e-6),
        );
        assert_close(
            &format!("fy step {step}"),
            f.y,
            expected_force.y,
            tol(1e-14, 1e-6),
        );
        assert_close(
            &format!("torque step {step}"),
            body.user_torque(),
            expected_torque,
            tol(1e-14, 1e-6),
        );
        rig.world.step();
    }
}

/// The force the one-dof muscles' current tensions exert on the limb (both insert at 0.3 m).
fn expected_muscle_force(rig: &Rig) -> Vector {
    let body = &rig.world.bodies[rig.body("base").unwrap()];
    let insertion = body.position().transform_point(Vector::new(0.3, 0.0));
    [Vector::new(0.0, 0.1), Vector::new(0.0, -0.1)]
        .into_iter()
        .zip(rig.tensions())
        .map(|(origin, tension)| tension * (origin - insertion).normalize())
        .fold(Vector::ZERO, |a, b| a + b)
}

#[test]
fn a_user_reset_or_extra_force_is_respected() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    rig.muscles.set_force_channel(ForceChannel::BodyForces);
    rig.set_activations(&[0.6, 0.2]).unwrap();
    let limb = rig.body("base").unwrap();
    let dt = rig.dt_secs();
    let step_muscles = |rig: &mut Rig| {
        rig.muscles
            .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
            .unwrap();
    };
    let eps = tol(1e-14, 1e-6);
    for _ in 0..10 {
        rig.step().unwrap();
    }
    // The user adds a force between steps: it is kept on top of the muscles'.
    let extra = Vector::new(0.5, 0.25);
    rig.world.bodies[limb].add_force(extra, true);
    step_muscles(&mut rig);
    let with_extra = rig.world.bodies[limb].user_force();
    assert!((with_extra - extra - expected_muscle_force(&rig)).length() < eps);
    rig.world.step();
    step_muscles(&mut rig);
    let later = rig.world.bodies[limb].user_force();
    assert!((later - extra - expected_muscle_force(&rig)).length() < eps);
    // The user clears the body's forces: the next step writes the muscles' alone.
    rig.world.bodies[limb].reset_forces(true);
    step_muscles(&mut rig);
    let after_reset = rig.world.bodies[limb].user_force();
    assert!(
        (after_reset - expected_muscle_force(&rig)).length() < eps,
        "{after_reset:?}"
    );
    // Reset and re-add in one go, then say so: what is there is taken as the user's.
    let thrust = Vector::new(-0.1, 0.0);
    rig.world.bodies[limb].reset_forces(true);
    rig.world.bodies[limb].add_force(thrust, true);
    rig.muscles.forget_applied_forces(limb);
    step_muscles(&mut rig);
    let after_forget = rig.world.bodies[limb].user_force();
    assert!((after_forget - thrust - expected_muscle_force(&rig)).length() < eps);
}

fn one_limb_world() -> (
    RigidBodySet,
    MultibodyJointSet,
    RigidBodyHandle,
    RigidBodyHandle,
) {
    let mut bodies = RigidBodySet::new();
    let mut multibodies = MultibodyJointSet::new();
    let ground = bodies.insert(RigidBodyBuilder::fixed());
    let limb = bodies.insert(
        RigidBodyBuilder::dynamic().additional_mass_properties(MassProperties::new(
            Vector::new(0.2, 0.0),
            0.03,
            4e-4,
        )),
    );
    multibodies.insert(ground, limb, RevoluteJointBuilder::new(), true);
    (bodies, multibodies, ground, limb)
}

#[test]
fn bad_paths_are_rejected_at_build_time() {
    let (bodies, _, ground, limb) = one_limb_world();
    let too_few = MuscleBuilder::new("m")
        .attach(ground, Vector::ZERO)
        .build(&bodies);
    assert!(matches!(
        too_few,
        Err(MuscleError::TooFewPoints { count: 1, .. })
    ));
    let coincident = MuscleBuilder::new("m")
        .attach(limb, Vector::new(0.3, 0.0))
        .attach(limb, Vector::new(0.3, 0.0))
        .build(&bodies);
    assert!(matches!(
        coincident,
        Err(MuscleError::CoincidentPoints {
            first: 0,
            second: 1,
            ..
        })
    ));
    let nan = MuscleBuilder::new("m")
        .attach(ground, Vector::new(Real::NAN, 0.0))
        .attach(limb, Vector::new(0.3, 0.0))
        .build(&bodies);
    assert!(matches!(
        nan,
        Err(MuscleError::NonFinitePoint { index: 0, .. })
    ));
    let message = coincident.unwrap_err().to_string();
    assert!(
        message.contains("coincide") && message.contains("`m`"),
        "{message}"
    );
}

#[test]
fn builder_calls_give_the_same_muscle_in_any_order_and_errors_name_what_was_written() {
    let (bodies, _, ground, limb) = one_limb_world();
    let path = |builder: MuscleBuilder| {
        builder
            .attach(ground, Vector::new(0.0, 0.1))
            .attach(limb, Vector::new(0.3, 0.0))
    };
    let first = path(MuscleBuilder::new("m").activation(60.0).strength(100.0));
    let second = path(MuscleBuilder::new("m").strength(100.0).activation(60.0));
    let (first, second) = (
        first.build(&bodies).unwrap(),
        second.build(&bodies).unwrap(),
    );
    assert_eq!(first, second);
    // The activation is the built muscle's (N); the strength sets the default maximum.
    assert_eq!((first.activation(), first.max_activation()), (60.0, 100.0));
    assert_eq!(first.model().linear().unwrap().ks, 1360.0);
    // A maximum given is the built muscle's too, before or after the strength.
    let capped = path(MuscleBuilder::new("m").max_activation(50.0).strength(100.0));
    assert_eq!(capped.build(&bodies).unwrap().max_activation(), 50.0);
    for bad in [-1.0, 0.0, Real::NAN] {
        let error = path(MuscleBuilder::new("biceps").strength(bad))
            .build(&bodies)
            .unwrap_err();
        let message = error.to_string();
        assert!(
            message.contains("`strength`") && message.contains(&format!("{bad}")),
            "{message}"
        );
        assert!(message.contains("biceps"), "{message}");
    }
    let too_high = path(MuscleBuilder::new("m").activation(120.0).strength(100.0))
        .build(&bodies)
        .unwrap_err();
    assert!(
        matches!(too_high, MuscleError::ActivationOutOfRange { value, max, .. }
            if value == 120.0 && max == 100.0),
        "{too_high}"
    );
}

#[test]
fn a_segment_that_shrinks_to_zero_length_transmits_no_force_and_no_nan() {
    // Ground point at (0.3, 0) and limb point at (0.3, 0): built at 0.5 rad, then moved to 0.
    let (mut bodies, mut multibodies, ground, limb) = one_limb_world();
    let link = *multibodies.rigid_body_link(limb).unwrap();
    let set_angle =
        |bodies: &mut RigidBodySet, multibodies: &mut MultibodyJointSet, angle: Real| {
            let mb = multibodies.get_multibody_mut(link.multibody).unwrap();
            mb.forward_kinematics(bodies, true);
            let current = mb.link(link.id).unwrap().joint().coords()[2];
            mb.apply_displacements(&[angle - current]);
            mb.forward_kinematics(bodies, false);
            mb.update_rigid_bodies(bodies, true);
        };
    set_angle(&mut bodies, &mut multibodies, 0.5);
    let mut muscles = MuscleSet::new();
    let handle = muscles.insert(
        MuscleBuilder::new("m")
            .attach(ground, Vector::new(0.3, 0.0))
            .attach(limb, Vector::new(0.3, 0.0))
            .activation(1.0)
            .build(&bodies)
            .unwrap(),
    );
    set_angle(&mut bodies, &mut multibodies, 0.0);
    for _ in 0..10 {
        muscles
            .step(1.0 / 60.0, &mut bodies, &mut multibodies)
            .unwrap();
        let f = bodies[limb].user_force();
        assert!(f.x.is_finite() && f.y.is_finite() && bodies[limb].user_torque().is_finite());
        assert_eq!(f, Vector::ZERO);
        assert!(muscles[handle].tension().is_finite());
    }
}

#[test]
fn activations_outside_the_range_are_refused_and_change_nothing() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    rig.set_activations(&[0.3, 0.4]).unwrap();
    let flexor = rig.muscle("flexor").unwrap();
    for bad in [-0.1, 1.5, Real::NAN, Real::INFINITY] {
        let err = rig.muscles.set_activation(flexor, bad).unwrap_err();
        assert!(
            matches!(err, MuscleError::ActivationOutOfRange { .. }),
            "{err}"
        );
        assert_eq!(rig.muscles[flexor].activation(), 0.3);
        assert!(rig.set_activations(&[0.5, bad]).is_err());
        assert_eq!(rig.activations(), vec![0.3, 0.4]);
    }
    assert!(rig.set_activations(&[0.5]).is_err());
    assert_eq!(rig.activations(), vec![0.3, 0.4]);
}

#[test]
fn invalid_time_steps_are_refused() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    let dt_secs = rig.dt_secs();
    for dt in [
        0.0,
        -0.0,
        -0.01,
        Real::NAN,
        Real::INFINITY,
        Real::NEG_INFINITY,
    ] {
        // Before any valid step and right after one (the step only checks a time step that
        // differs from the last one that passed).
        for after_a_valid_step in [false, true] {
            if after_a_valid_step {
                rig.muscles
                    .step(
                        dt_secs,
                        &mut rig.world.bodies,
                        &mut rig.world.multibody_joints,
                    )
                    .unwrap();
            }
            let tensions: Vec<Real> = rig.muscles.iter().map(|(_, m)| m.tension()).collect();
            let err = rig
                .muscles
                .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
                .unwrap_err();
            assert!(matches!(err, MuscleError::InvalidTimeStep { .. }), "{dt}");
            let after: Vec<Real> = rig.muscles.iter().map(|(_, m)| m.tension()).collect();
            assert_eq!(after, tensions, "a refused step changed a tension ({dt})");
        }
    }
}

#[test]
fn a_removed_body_skips_its_muscle_by_name_and_the_others_keep_working() {
    let (mut bodies, mut multibodies, ground, limb) = one_limb_world();
    let free = bodies.insert(RigidBodyBuilder::dynamic().translation(Vector::new(1.0, 0.0)));
    let mut muscles = MuscleSet::new();
    let kept = muscles.insert(
        MuscleBuilder::new("kept")
            .attach(ground, Vector::new(0.0, 0.1))
            .attach(limb, Vector::new(0.3, 0.0))
            .activation(0.5)
            .build(&bodies)
            .unwrap(),
    );
    let doomed = muscles.insert(
        MuscleBuilder::new("doomed")
            .attach(ground, Vector::new(0.0, -0.1))
            .attach(free, Vector::ZERO)
            .activation(0.5)
            .build(&bodies)
            .unwrap(),
    );
    muscles.step(0.01, &mut bodies, &mut multibodies).unwrap();
    let mut islands = IslandManager::new();
    let mut colliders = ColliderSet::new();
    let mut impulse_joints = ImpulseJointSet::new();

    // Rapier 0.36 adds soft bodies to the sets a body's removal touches.
    #[cfg(not(feature = "f32-rapier-0-35"))]
    bodies.remove(
        free,
        &mut islands,
        &mut colliders,
        &mut impulse_joints,
        &mut multibodies,
        &mut SoftBodySet::new(),
        true,
    );
    #[cfg(feature = "f32-rapier-0-35")]
    bodies.remove(
        free,
        &mut islands,
        &mut colliders,
        &mut impulse_joints,
        &mut multibodies,
        true,
    );
    let err = muscles
        .step(0.01, &mut bodies, &mut multibodies)
        .unwrap_err();
    match err {
        MuscleError::MissingBodies { muscles: names } => {
            assert_eq!(names, vec!["doomed".to_string()])
        }
        other => panic!("unexpected {other}"),
    }
    assert!(muscles[kept].tension() > 0.0);
    assert_eq!(muscles[doomed].tension(), 0.0);
    assert!(bodies[limb].user_force() != Vector::ZERO);
}
