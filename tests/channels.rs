//! Channel equivalence: the joint channel (generalized forces through the joint springs, and
//! joint-space paths) moves an arm as body forces do, in any pose, motion, tree and substep count.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::joints::{
    explicit_rig, explicit_set, spring, spring_force, spring_of, step_muscles, step_muscles_in,
    ANGULAR,
};
use common::tol;
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::arm::{preset, Rig};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::{MuscleBuilder, MuscleSet};
use rapier_muscles::rapier::prelude::*;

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
        let (mut joint, mut body) = (make(ForceChannel::Joints), make(ForceChannel::BodyForces));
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
fn a_branching_tree_is_driven_alike_by_both_channels() {
    // The joint channel's `J^T w` skips each link's Jacobian columns after its own degree of
    // freedom, which here include a sibling branch's and a descendant's: skipping a column that
    // is not zero would move this tree differently from the body channel, where Rapier applies
    // the full Jacobian itself.
    let (mut joint_world, mut joint_muscles, links) = branching_tree(ForceChannel::Joints);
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
    // Measured: 3.3e-16 rad (f64), 1.2e-7 rad (f32); 4.1e-5 rad on Rapier 0.35.0-glamx0.2
    // (f32), whose multibody solve differs from 0.36's.
    let bound = if cfg!(feature = "f32-rapier-0-35") {
        1e-4
    } else {
        tol(1e-14, 2e-6)
    };
    assert!(largest <= bound, "angles differ by {largest} rad");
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
            let (mut joint, mut body) =
                (make(ForceChannel::Joints), make(ForceChannel::BodyForces));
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
            let (joint, body) = (make(ForceChannel::Joints), make(ForceChannel::BodyForces));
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
