//! The joint channel: muscle forces on fixed-root multibody links reach Rapier as generalized
//! forces through the joint springs; the user's own springs are kept and restored.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::{assert_close, tol};
use rapier_muscles::actuation::{Coupling, ForceChannel};
use rapier_muscles::arm::{preset, ArmSpec, Rig};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::{MuscleBuilder, MuscleHandle, MuscleSet};
use rapier_muscles::rapier::prelude::*;

/// The revolute axis of a 2D joint in Rapier's spatial layout.
const ANGULAR: usize = 2;

/// A rig whose muscles act explicitly: the body channel has no implicit terms, so the two
/// channels (and the user-spring bookkeeping) are compared with the tension held over the step.
fn explicit_rig(spec: &ArmSpec) -> Result<Rig, rapier_muscles::arm::SpecError> {
    let mut rig = Rig::from_spec(spec)?;
    rig.muscles.set_coupling(Coupling::Explicit);
    Ok(rig)
}

fn explicit_set() -> MuscleSet {
    let mut muscles = MuscleSet::new();
    muscles.set_coupling(Coupling::Explicit);
    muscles
}

fn joint_of(rig: &Rig, body: &str) -> RigidBodyHandle {
    rig.body(body).unwrap()
}

fn spring(rig: &Rig, joint_body: RigidBodyHandle) -> (Real, Real) {
    spring_of(&rig.world, joint_body)
}

/// The multibody link of `body` (its id and the link itself), wherever the world holds it now.
fn link_of(world: &PhysicsWorld, body: RigidBodyHandle) -> (usize, &MultibodyLink) {
    let link = *world.multibody_joints.rigid_body_link(body).unwrap();
    let multibody = world
        .multibody_joints
        .get_multibody(link.multibody)
        .unwrap();
    (link.id, multibody.link(link.id).unwrap())
}

/// The spring on the revolute axis of the joint whose child is `joint_body`.
fn spring_of(world: &PhysicsWorld, joint_body: RigidBodyHandle) -> (Real, Real) {
    link_of(world, joint_body).1.joint().spring(ANGULAR)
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
    -stiffness * (rig.joint_angle(index).unwrap() - rest)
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
            let mut rig = explicit_rig(&preset(arm).unwrap()).unwrap();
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
            for (a, b) in joint
                .joint_angles()
                .unwrap()
                .iter()
                .zip(body.joint_angles().unwrap())
            {
                largest = largest.max((a - b).abs());
            }
        }
        // Measured: 8e-16 rad (f64), 3.6e-7 rad (f32), a few ulps of the angles.
        assert!(
            largest <= tol(1e-14, 2e-6),
            "{arm}: angles differ by {largest} rad"
        );
        // The arm moved: the comparison is not between two resting arms.
        assert!(
            joint.joint_angles().unwrap().iter().any(|a| a.abs() > 0.05),
            "{arm}"
        );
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

/// A fixed-root tree: a trunk on the ground, two branches on the trunk's end and a tip on the
/// first branch, inserted in that order, with muscles across every joint and two that span two.
/// The first branch's joint also slides along the trunk (two degrees of freedom, the slide
/// limited to +-1 cm), so the later links' degrees of freedom are numbered two further on.
/// Returns the world, its muscles and the four link bodies.
fn branching_tree(channel: ForceChannel) -> (PhysicsWorld, MuscleSet, [RigidBodyHandle; 4]) {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    // One solver substep: the channels are then the same computation (see
    // `with_substeps_the_channels_agree_to_first_order_in_dt`).
    world.integration_parameters.num_solver_iterations = 1;
    let ground = world.bodies.insert(RigidBodyBuilder::fixed());
    let mass = MassProperties::new(Vector::new(0.2, 0.0), 0.03, 4e-4);
    let mut link = |x: Real| {
        world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(x, 0.0))
                .additional_mass_properties(mass)
                .can_sleep(false),
        )
    };
    let (trunk, branch_a, branch_b, tip) = (link(0.0), link(0.4), link(0.4), link(0.8));
    let hinge = |x: Real| {
        RevoluteJointBuilder::new()
            .local_anchor1(Vector::new(x, 0.0))
            .local_anchor2(Vector::ZERO)
    };
    let joints = &mut world.multibody_joints;
    joints.insert(ground, trunk, hinge(0.0), true).unwrap();
    let slider_hinge = GenericJointBuilder::new(JointAxesMask::LIN_Y)
        .local_anchor1(Vector::new(0.4, 0.0))
        .local_anchor2(Vector::ZERO)
        .limits(JointAxis::LinX, [-0.01, 0.01]);
    joints.insert(trunk, branch_a, slider_hinge, true).unwrap();
    joints.insert(trunk, branch_b, hinge(0.4), true).unwrap();
    joints.insert(branch_a, tip, hinge(0.4), true).unwrap();
    world.step();
    let mut muscles = explicit_set();
    muscles.set_force_channel(channel);
    // (attachments, activation) per muscle.
    type Path<'a> = &'a [(RigidBodyHandle, [Real; 2])];
    let paths: [(Path, Real); 6] = [
        (&[(ground, [0.0, 0.1]), (trunk, [0.3, 0.0])], 0.9),
        (&[(trunk, [0.1, 0.05]), (branch_a, [0.3, 0.0])], 0.7),
        (&[(trunk, [0.1, -0.05]), (branch_b, [0.3, 0.0])], 0.2),
        (&[(branch_a, [0.1, 0.05]), (tip, [0.3, 0.0])], 0.8),
        (
            &[
                (ground, [0.0, -0.1]),
                (trunk, [0.35, -0.08]),
                (branch_b, [0.2, -0.02]),
            ],
            0.6,
        ),
        (
            &[
                (trunk, [0.2, 0.06]),
                (branch_a, [0.35, 0.05]),
                (tip, [0.2, 0.02]),
            ],
            0.5,
        ),
    ];
    for (i, (path, activation)) in paths.into_iter().enumerate() {
        let mut builder = MuscleBuilder::new(format!("m{i}")).activation(activation);
        for &(body, [x, y]) in path {
            builder = builder.attach(body, Vector::new(x, y));
        }
        muscles.insert(builder.build(&world.bodies).unwrap());
    }
    (world, muscles, [trunk, branch_a, branch_b, tip])
}

/// The joint angle of each link body, rad.
fn link_angles(world: &PhysicsWorld, links: &[RigidBodyHandle]) -> Vec<Real> {
    links
        .iter()
        .map(|&body| {
            let link = *world.multibody_joints.rigid_body_link(body).unwrap();
            world.multibody_joints[link.multibody]
                .link(link.id)
                .unwrap()
                .joint()
                .coords()[ANGULAR]
        })
        .collect()
}

#[test]
fn a_branching_tree_is_driven_alike_by_both_channels() {
    // The joint channel's `J^T w` skips each link's Jacobian columns after its own degree of
    // freedom, which here include a sibling branch's and a descendant's: skipping a column that
    // is not zero would move this tree differently from the body channel, where Rapier applies
    // the full Jacobian itself.
    let (mut joint_world, mut joint_muscles, links) = branching_tree(ForceChannel::Automatic);
    let (mut body_world, mut body_muscles, _) = branching_tree(ForceChannel::BodyForces);
    let mut largest: Real = 0.0;
    for step in 0..600 {
        step_muscles_in(&mut joint_muscles, &mut joint_world);
        if step == 10 {
            // While the tree moves, every joint carries a muscle force through its spring.
            for &body in &links {
                assert_ne!(spring_of(&joint_world, body), (0.0, 0.0));
            }
        }
        joint_world.step();
        step_muscles_in(&mut body_muscles, &mut body_world);
        body_world.step();
        let (a, b) = (
            link_angles(&joint_world, &links),
            link_angles(&body_world, &links),
        );
        for (a, b) in a.iter().zip(&b) {
            largest = largest.max((a - b).abs());
        }
    }
    // Measured: 3.3e-16 rad (f64), 1.2e-7 rad (f32).
    assert!(
        largest <= tol(1e-14, 2e-6),
        "angles differ by {largest} rad"
    );
    let angles = link_angles(&joint_world, &links);
    assert!(
        angles.iter().all(|a| a.abs() > 0.05),
        "every joint moved: {angles:?}"
    );
    for &body in &links {
        assert_eq!(joint_world.bodies[body].user_force(), Vector::ZERO);
        assert_eq!(spring_of(&body_world, body), (0.0, 0.0));
    }
}

#[test]
fn with_substeps_the_channels_agree_to_first_order_in_dt() {
    // With one solver substep (the rig's default) the two channels are the same computation. With
    // more, Rapier projects a body force through the Jacobian of every substep's pose, while the
    // joint channel holds the generalized force of the step's start for the whole step: two
    // first-order ways to hold a force over a step. Their transients must then differ by O(dt)
    // (halving dt halves the difference; a wrong generalized force would leave a difference that
    // does not shrink, ratio ~1) and their rest poses must agree to rounding.
    for arm in ["one-dof", "two-dof"] {
        let run = |divisor: u32| {
            let make = |channel| {
                let mut spec = preset(arm).unwrap();
                spec.simulation.substeps = 4; // Rapier's default
                spec.simulation.dt_secs /= divisor as Real;
                let mut rig = explicit_rig(&spec).unwrap();
                rig.muscles.set_force_channel(channel);
                let activations: Vec<Real> = (0..rig.muscle_handles().len())
                    .map(|i| [0.9, 0.1, 0.3, 0.8][i])
                    .collect();
                rig.set_activations(&activations).unwrap();
                rig
            };
            let (mut joint, mut body) = (
                make(ForceChannel::Automatic),
                make(ForceChannel::BodyForces),
            );
            let largest_gap = |joint: &Rig, body: &Rig| {
                joint
                    .joint_angles()
                    .unwrap()
                    .iter()
                    .zip(body.joint_angles().unwrap())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, Real::max)
            };
            // The first 4 s (the motion), then 100 s more (rest).
            let mut transient: Real = 0.0;
            for _ in 0..120 * divisor {
                joint.step().unwrap();
                body.step().unwrap();
                transient = transient.max(largest_gap(&joint, &body));
            }
            for _ in 0..3000 * divisor {
                joint.step().unwrap();
                body.step().unwrap();
            }
            (transient, largest_gap(&joint, &body))
        };
        let runs = [run(1), run(2), run(4)];
        // Measured (f64): one-dof 8.0e-3, 4.4e-3, 2.3e-3 rad, rest 0 to 7e-16 rad; two-dof
        // 4.2e-2, 2.1e-2, 1.0e-2 rad, rest 4e-15 to 5e-15 rad. The first ratio of one-dof (1.84)
        // still carries second-order terms, hence the band.
        for pair in runs.windows(2) {
            let ratio = pair[0].0 / pair[1].0;
            assert!(
                (1.7..=2.3).contains(&ratio),
                "{arm}: halving dt changed the gap {:e} -> {:e} (ratio {ratio})",
                pair[0].0,
                pair[1].0
            );
        }
        for (transient, rest) in runs {
            assert!(transient > 1e-4, "{arm}: the runs must differ while moving");
            assert!(
                rest <= tol(1e-13, 1e-5),
                "{arm}: rest poses differ by {rest}"
            );
        }
    }
}

#[test]
fn joint_space_paths_match_the_body_jacobians_in_any_pose_and_motion() {
    // Through the joint channel, a path whose segments each lie on one link or span one revolute
    // joint is evaluated in joint coordinates; through body forces, in world space with Rapier's
    // poses and body Jacobians. From the same pose and motion one muscle step must give both the
    // same lengths, lengthening velocities, tensions and generalized forces, in any pose (joint
    // limits included) and any motion, also where some paths stay in world space.
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut uniform = move |low: Real, high: Real| {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        low + (high - low) * ((seed >> 11) as f64 / (1u64 << 53) as f64) as Real
    };
    // A muscle straight from the ground to the outer limb spans two joints: world space, next to
    // joint-space muscles on the same links.
    let mut mixed = preset("two-dof-biarticular").unwrap();
    mixed.muscles[4].path.remove(1);
    let specs = [
        preset("one-dof").unwrap(),
        preset("two-dof").unwrap(),
        preset("two-dof-biarticular").unwrap(),
        mixed,
        rapier_muscles::arm::chain(5),
    ];
    let (mut largest_length, mut largest_velocity): (Real, Real) = (0.0, 0.0);
    let (mut largest_tension, mut largest_tau): (Real, Real) = (0.0, 0.0);
    for spec in &specs {
        for _ in 0..40 {
            let angles: Vec<Real> = spec.joints.iter().map(|_| uniform(-1.5, 1.5)).collect();
            let velocities: Vec<Real> = spec.joints.iter().map(|_| uniform(-3.0, 3.0)).collect();
            let activations: Vec<Real> = spec.muscles.iter().map(|_| uniform(0.0, 1.0)).collect();
            let make = |channel| {
                let mut rig = explicit_rig(spec).unwrap();
                rig.muscles.set_force_channel(channel);
                rig.set_activations(&activations).unwrap();
                rig.set_joint_angles(&angles).unwrap();
                let index = rig.multibody();
                let dofs: Vec<usize> = (0..spec.joints.len())
                    .map(|i| rig.joints()[i].dof)
                    .collect();
                let multibody = rig.world.multibody_joints.get_multibody_mut(index).unwrap();
                for (&dof, &velocity) in dofs.iter().zip(&velocities) {
                    multibody.generalized_velocity_mut()[dof] = velocity;
                }
                // A first step gives every muscle a tension; the second is compared.
                step_muscles(&mut rig);
                step_muscles(&mut rig);
                rig
            };
            let (joint, body) = (
                make(ForceChannel::Automatic),
                make(ForceChannel::BodyForces),
            );
            for ((_, a), (_, b)) in joint.muscles.iter().zip(body.muscles.iter()) {
                let (sa, sb) = (a.spindle(), b.spindle());
                largest_length = largest_length.max((sa.length_m - sb.length_m).abs());
                largest_velocity =
                    largest_velocity.max((sa.lengthening_velocity - sb.lengthening_velocity).abs());
                largest_tension = largest_tension.max((a.tension() - b.tension()).abs());
            }
            let mut expected = Vec::new();
            body.muscles
                .generalized_forces(
                    &body.world.bodies,
                    &body.world.multibody_joints,
                    body.multibody(),
                    &mut expected,
                )
                .unwrap();
            for joint_spec in joint.joints() {
                let carried = spring_force(&joint, joint_spec.child);
                largest_tau = largest_tau.max((carried - expected[joint_spec.dof]).abs());
            }
        }
    }
    // Measured (f64 / f32): lengths 3.3e-16 / 1.8e-7 m, velocities 2.1e-15 / 8.9e-7 m/s,
    // tensions 1.1e-15 / 7.3e-7 N, generalized forces 9.8e-17 / 8.8e-8 N m: a few ulps of each
    // (the sign or the anchor of `dl/dq` wrong is off by the whole quantity).
    assert!(
        largest_length <= tol(1e-15, 1e-6),
        "lengths differ by {largest_length} m"
    );
    assert!(
        largest_velocity <= tol(6e-15, 4e-6),
        "velocities differ by {largest_velocity} m/s"
    );
    assert!(
        largest_tension <= tol(4e-15, 4e-6),
        "tensions differ by {largest_tension} N"
    );
    assert!(
        largest_tau <= tol(5e-16, 3e-7),
        "generalized forces differ by {largest_tau} N m"
    );
}

/// Lengths and lengthening velocities of every muscle after one muscle step.
fn spindles(rig: &mut Rig) -> Vec<(Real, Real)> {
    step_muscles(rig);
    rig.muscles
        .iter()
        .map(|(_, m)| (m.spindle().length_m, m.spindle().lengthening_velocity))
        .collect()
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
        rig
    };
    let (mut joint, mut body) = (
        make(ForceChannel::Automatic),
        make(ForceChannel::BodyForces),
    );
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

/// A limb on a revolute joint to its own fixed ground at `x`, with a flexor and an extensor at
/// `activations`: its own multibody.
fn add_arm(
    world: &mut PhysicsWorld,
    muscles: &mut MuscleSet,
    x: Real,
    activations: [Real; 2],
) -> RigidBodyHandle {
    let ground = world
        .bodies
        .insert(RigidBodyBuilder::fixed().translation(Vector::new(x, 0.0)));
    let limb = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(x, 0.0))
            .additional_mass_properties(MassProperties::new(Vector::new(0.2, 0.0), 0.03, 4e-4)),
    );
    world
        .multibody_joints
        .insert(ground, limb, RevoluteJointBuilder::new(), true);
    for (name, side, activation) in [
        ("flexor", 1.0, activations[0]),
        ("extensor", -1.0, activations[1]),
    ] {
        muscles.insert(
            MuscleBuilder::new(name)
                .attach(ground, Vector::new(0.0, 0.1 * side))
                .attach(limb, Vector::new(0.3, 0.0))
                .activation(activation)
                .build(&world.bodies)
                .unwrap(),
        );
    }
    limb
}

/// Two arms, each its own multibody, driven by one muscle set (the plan drives two multibodies):
/// each moves exactly as it does alone in its world (one driven multibody, looked up once per
/// step).
#[test]
fn two_arms_driven_by_one_set_move_as_each_does_alone() {
    let arms = [(0.0, [0.7, 0.2]), (2.0, [0.1, 0.6])];
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    let mut muscles = explicit_set();
    let limbs: Vec<_> = arms
        .iter()
        .map(|&(x, activations)| add_arm(&mut world, &mut muscles, x, activations))
        .collect();
    let mut alone: Vec<_> = arms
        .iter()
        .map(|&(x, activations)| {
            let mut world = PhysicsWorld::new();
            world.gravity = Vector::ZERO;
            let mut muscles = explicit_set();
            let limb = add_arm(&mut world, &mut muscles, x, activations);
            (world, muscles, limb)
        })
        .collect();
    for step in 0..200 {
        step_muscles_in(&mut muscles, &mut world);
        world.step();
        for ((own_world, own_muscles, own_limb), limb) in alone.iter_mut().zip(&limbs) {
            step_muscles_in(own_muscles, own_world);
            own_world.step();
            assert_eq!(
                world.bodies[*limb].rotation().angle(),
                own_world.bodies[*own_limb].rotation().angle(),
                "step {step}"
            );
        }
    }
    for (_, limb) in alone.iter().zip(&limbs) {
        assert!(
            world.bodies[*limb].rotation().angle().abs() > 1e-2,
            "the muscles turn each arm"
        );
    }
    let turned: Vec<Real> = limbs
        .iter()
        .map(|limb| world.bodies[*limb].rotation().angle())
        .collect();
    assert!(
        turned[0] * turned[1] < 0.0,
        "opposite activations turn the arms opposite ways: {turned:?}"
    );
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
            switched.muscles.set_force_channel(ForceChannel::Automatic);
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
