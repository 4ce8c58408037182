//! Topology changes: a free-floating multibody, a joint moved to another parent and a removed link
//! each get a new joint plan, and the muscles left go on driving the arm.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::joints::{
    explicit_rig, explicit_set, link_of, spring_of, step_muscles, step_muscles_in, ANGULAR,
};
use common::{assert_close, tol};
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::arm::{preset, Rig};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::MuscleBuilder;
use rapier_muscles::rapier::prelude::*;

/// Lengths and lengthening velocities of every muscle after one muscle step.
fn spindles(rig: &mut Rig) -> Vec<(Real, Real)> {
    step_muscles(rig);
    rig.muscles
        .iter()
        .map(|(_, m)| (m.spindle().length_m, m.spindle().lengthening_velocity))
        .collect()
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
    let mut muscles = explicit_set();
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

#[test]
fn a_joint_moved_to_another_parent_takes_its_paths_out_of_joint_space() {
    // Chain link0 - link1 - link2. Moving link2's joint from link1 to link0 keeps every link id,
    // degree of freedom and locked axis; only link2's parent changes. The muscles from link1 to
    // link2 then span two joints: the joint channel must make its plan again and evaluate them in
    // world space, where both channels agree. (Rapier gives the edited multibody a new index,
    // which is what the plan notices; it also compares each degree of freedom's parent link, in
    // case an edit ever keeps the index.) The muscles are at zero activation in the pose they were
    // built in (zero tension: neither channel writes anything, so both worlds stay alike).
    let make = |channel| {
        let mut rig = explicit_rig(&rapier_muscles::arm::chain(3)).unwrap();
        rig.muscles.set_force_channel(channel);
        step_muscles(&mut rig);
        let (link0, link2) = (rig.body("link0").unwrap(), rig.body("link2").unwrap());
        let joints = &mut rig.world.multibody_joints;
        joints.remove(MultibodyJointHandle(link2.0), true);
        let hinge = RevoluteJointBuilder::new()
            .local_anchor1(Vector::new(0.2, 0.05))
            .local_anchor2(Vector::ZERO);
        joints.insert(link0, link2, hinge, true).unwrap();
        let (multibody, _) = joints
            .rigid_body_link(link2)
            .map(|l| (l.multibody, l.id))
            .unwrap();
        let multibody = joints.get_multibody_mut(multibody).unwrap();
        for (dof, velocity) in multibody
            .generalized_velocity_mut()
            .iter_mut()
            .zip([0.7, -1.1, 0.4])
        {
            *dof = velocity;
        }
        multibody.forward_kinematics(&rig.world.bodies, false);
        multibody.update_rigid_bodies(&mut rig.world.bodies, true);
        // The edit moved the bodies without a step: the spindles take their new velocities.
        rig.muscles.forget_motion();
        rig
    };
    let (mut joint, mut body) = (make(ForceChannel::Joints), make(ForceChannel::BodyForces));
    let (id, moved) = link_of(&joint.world, joint.body("link2").unwrap());
    assert_eq!(id, 3, "link2 kept its link id");
    assert_eq!(moved.parent_id(), Some(1), "link2 now hangs from link0");
    let names = [
        "j0_flexor",
        "j0_extensor",
        "j1_flexor",
        "j1_extensor",
        "j2_flexor",
        "j2_extensor",
    ];
    let (a, b) = (spindles(&mut joint), spindles(&mut body));
    for ((a, b), name) in a.into_iter().zip(b).zip(names) {
        assert_close(&format!("{name} length"), a.0, b.0, tol(1e-15, 1e-6));
        assert_close(&format!("{name} velocity"), a.1, b.1, tol(6e-15, 4e-6));
    }
}

#[test]
fn a_removed_link_reports_its_muscles_and_the_rest_of_the_arm_stays_driven() {
    let mut rig = explicit_rig(&preset("two-dof").unwrap()).unwrap();
    rig.set_activations(&[0.7, 0.3, 0.6, 0.4]).unwrap();
    for _ in 0..20 {
        rig.step().unwrap();
    }
    let outer = rig.body("outer").unwrap();
    rig.world.remove_body(outer);
    let dt = rig.dt_secs();
    for _ in 0..50 {
        let err = rig
            .muscles
            .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
            .unwrap_err();
        match err {
            rapier_muscles::error::MuscleError::MissingBodies { muscles } => {
                assert_eq!(muscles, ["outer_flexor", "outer_extensor"])
            }
            other => panic!("unexpected {other}"),
        }
        rig.world.step();
    }
    // The base pair still pulls, through the base joint's spring (the multibody is a new one
    // now: the rig's own joint accessors no longer see it), and nothing went non-finite.
    let tensions: Vec<Real> = rig.muscles.iter().map(|(_, m)| m.tension()).collect();
    assert!(tensions[0] > 0.0 && tensions[1] > 0.0, "{tensions:?}");
    assert_eq!(&tensions[2..], &[0.0, 0.0]);
    let base = rig.body("base").unwrap();
    let (stiffness, rest) = spring_of(&rig.world, base);
    let angle = link_of(&rig.world, base).1.joint().coords()[ANGULAR];
    assert!(
        stiffness > 0.0 && rest.is_finite() && rest != angle,
        "{stiffness} {rest}"
    );
    assert!(angle.is_finite() && angle.abs() > 0.01, "{angle}");
}
