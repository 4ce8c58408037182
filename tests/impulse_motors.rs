//! The velocity motors the muscles write on impulse joints: what they hold, that they go when the
//! muscles do (and leave the other joints theirs) or the joint is removed, disabled or moved to
//! other bodies, that a motor of the user's own (set before or while the muscles drive the
//! joint) is left alone, that a saved set knows its motors when restored, and that the paths
//! they are made from (evaluated in the joints' frames) are the rigid joints' ones: the static
//! model's at the world's joint angles, the world's own to within the joints' drift.

mod common;

use common::bodies::body_twist;
use common::game::game_arm_of;
use common::{assert_close, tol};
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::arm::{preset, ArmBuilder, ArmHandles, JointHandle, JointKind};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::{Muscle, MuscleBuilder, MuscleSet};
use rapier_muscles::rapier::prelude::*;

fn arm(user_motor_on_base: Option<JointMotor>) -> (PhysicsWorld, MuscleSet, ArmHandles) {
    let (mut world, mut muscles, arm) = game_arm_of(JointKind::Impulse);
    for (&m, a) in arm.muscles.iter().zip([0.8, 0.2, 0.3, 0.6]) {
        muscles.set_activation(m, a * 300.0).unwrap();
    }
    if let Some(motor) = user_motor_on_base {
        let joint = world.impulse_joints.get_mut(handle(&arm, 0), true).unwrap();
        joint.data.motor_axes |= JointAxesMask::ANG_X;
        joint.data.motors[JointAxis::AngX as usize] = motor;
    }
    (world, muscles, arm)
}

fn handle(arm: &ArmHandles, joint: usize) -> ImpulseJointHandle {
    match arm.joints[joint] {
        JointHandle::Impulse(h) => h,
        JointHandle::Multibody(_) => panic!("an impulse arm"),
    }
}

fn motor(world: &PhysicsWorld, arm: &ArmHandles, joint: usize) -> Option<JointMotor> {
    let data = &world.impulse_joints.get(handle(arm, joint)).unwrap().data;
    data.motor_axes
        .contains(JointAxesMask::ANG_X)
        .then(|| data.motors[JointAxis::AngX as usize])
}

/// A muscle with both points on the arm's base: no joint, no net force (it keeps the base in use).
fn insert_muscle_on_base(world: &PhysicsWorld, muscles: &mut MuscleSet, arm: &ArmHandles) {
    let on_base = MuscleBuilder::new("on the base")
        .attach(arm.base, Vector::new(0.1, 0.0))
        .attach(arm.base, Vector::new(-0.1, 0.0))
        .build(&world.bodies)
        .unwrap();
    muscles.insert(on_base);
}

/// Neither joint holds a motor, and its motor slot is Rapier's default.
fn assert_no_motors(world: &PhysicsWorld, arm: &ArmHandles) {
    for joint in 0..2 {
        assert_eq!(
            motor(world, arm, joint),
            None,
            "joint {joint} keeps a motor"
        );
        let data = &world.impulse_joints.get(handle(arm, joint)).unwrap().data;
        assert_eq!(data.motors[JointAxis::AngX as usize], JointMotor::default());
    }
}

fn frames(world: &mut PhysicsWorld, muscles: &mut MuscleSet, n: usize) {
    for _ in 0..n {
        muscles.step_world(world).unwrap();
        world.step();
    }
}

#[test]
fn each_joint_holds_a_velocity_motor_that_goes_with_its_muscles() {
    let (mut world, mut muscles, arm) = arm(None);
    frames(&mut world, &mut muscles, 30);
    for joint in 0..2 {
        let m = motor(&world, &arm, joint).expect("a motor on every driven joint");
        // A damper of the muscles' stiffness over the step, no position target.
        assert_eq!((m.stiffness, m.target_pos), (0.0, 0.0));
        assert_eq!(m.model, MotorModel::ForceBased);
        assert!(m.damping > 0.0 && m.target_vel.is_finite(), "{m:?}");
    }
    // The muscles pull through the motors alone: nothing on the bodies.
    for &body in &arm.bodies {
        assert_eq!(world.bodies[body].user_torque(), 0.0);
        assert_eq!(world.bodies[body].user_force(), Vector::ZERO);
    }
    for &m in &arm.muscles {
        muscles.remove(m);
    }
    frames(&mut world, &mut muscles, 1);
    assert_no_motors(&world, &arm);
}

#[test]
fn a_motor_of_the_users_own_is_left_alone_and_its_muscles_push_on_the_bodies() {
    let mine = JointMotor {
        target_vel: 0.25,
        damping: 3.0,
        max_force: 7.0,
        ..JointMotor::default()
    };
    let (mut world, mut muscles, arm) = arm(Some(mine));
    frames(&mut world, &mut muscles, 30);
    let held = motor(&world, &arm, 0).unwrap();
    let without_impulse = JointMotor {
        impulse: 0.0,
        ..held
    };
    assert_eq!(without_impulse, mine);
    // The base muscles span the user's joint: they act as body forces on the base limb.
    let base = &world.bodies[arm.bodies[0]];
    assert!(base.user_force() != Vector::ZERO || base.user_torque() != 0.0);
    // The other joint is the muscles'.
    assert!(motor(&world, &arm, 1).is_some_and(|m| m.damping > 0.0));
}

#[test]
fn a_motor_the_user_sets_on_a_driven_joint_is_left_alone_from_then_on() {
    let mine = JointMotor {
        target_vel: -0.5,
        damping: 2.0,
        max_force: 4.0,
        ..JointMotor::default()
    };
    let (mut world, mut muscles, arm) = arm(None);
    frames(&mut world, &mut muscles, 30);
    assert!(motor(&world, &arm, 0).is_some_and(|m| m.damping > 0.0));
    let base = arm.bodies[0];
    assert_eq!(world.bodies[base].user_torque(), 0.0);
    let joint = world.impulse_joints.get_mut(handle(&arm, 0), true).unwrap();
    joint.data.motors[JointAxis::AngX as usize] = mine;
    for frame in 0..30 {
        muscles.step_world(&mut world).unwrap();
        let held = motor(&world, &arm, 0).unwrap();
        assert_eq!(
            JointMotor {
                impulse: 0.0,
                ..held
            },
            mine,
            "frame {frame}"
        );
        // From the first step on, the base muscles' torque acts on the bodies.
        let pushed = &world.bodies[base];
        assert!(pushed.user_force() != Vector::ZERO || pushed.user_torque() != 0.0);
        world.step();
    }
    // The other joint is still the muscles'.
    assert!(motor(&world, &arm, 1).is_some_and(|m| m.damping > 0.0));
}

/// Replaces joint 0's data with what it was built with (no motor), as bevy_rapier does for a
/// changed `ImpulseJoint` component, and tells the set if `told`.
fn replace_base_joint(
    world: &mut PhysicsWorld,
    muscles: &mut MuscleSet,
    arm: &ArmHandles,
    told: bool,
    data: GenericJoint,
) {
    world
        .impulse_joints
        .get_mut(handle(arm, 0), true)
        .unwrap()
        .data = data;
    if told {
        muscles.impulse_joint_replaced(handle(arm, 0), &world.impulse_joints);
    }
}

#[test]
fn a_replaced_joint_the_set_is_told_of_is_driven_again_at_once() {
    for told in [true, false] {
        let (mut world, mut muscles, arm) = arm(None);
        let built = world.impulse_joints.get(handle(&arm, 0)).unwrap().data;
        frames(&mut world, &mut muscles, 30);
        replace_base_joint(&mut world, &mut muscles, &arm, told, built);
        muscles.step_world(&mut world).unwrap();
        let base = &world.bodies[arm.bodies[0]];
        let pushed = base.user_force() != Vector::ZERO || base.user_torque() != 0.0;
        // Told: the motor again in the same step, nothing on the bodies. Untold: the set takes
        // the bare joint for a user's change, that step's torque goes to the bodies.
        assert_eq!(motor(&world, &arm, 0).is_some(), told, "told {told}");
        assert_eq!(pushed, !told, "told {told}");
        world.step();
        frames(&mut world, &mut muscles, 2);
        assert!(motor(&world, &arm, 0).is_some_and(|m| m.damping > 0.0));
    }
    // Told of a joint that still holds the set's motor: it stays the set's.
    {
        let (mut world, mut muscles, arm) = arm(None);
        frames(&mut world, &mut muscles, 30);
        muscles.impulse_joint_replaced(handle(&arm, 0), &world.impulse_joints);
        frames(&mut world, &mut muscles, 5);
        let base = &world.bodies[arm.bodies[0]];
        assert_eq!((base.user_force(), base.user_torque()), (Vector::ZERO, 0.0));
        assert!(motor(&world, &arm, 0).is_some_and(|m| m.damping > 0.0));
    }
    // New data with a motor of the user's own: theirs, even when the set is told.
    let mine = JointMotor {
        target_vel: 0.25,
        damping: 3.0,
        max_force: 7.0,
        ..JointMotor::default()
    };
    let (mut world, mut muscles, arm) = arm(None);
    let mut with_motor = world.impulse_joints.get(handle(&arm, 0)).unwrap().data;
    with_motor.motor_axes |= JointAxesMask::ANG_X;
    with_motor.motors[JointAxis::AngX as usize] = mine;
    frames(&mut world, &mut muscles, 30);
    replace_base_joint(&mut world, &mut muscles, &arm, true, with_motor);
    frames(&mut world, &mut muscles, 5);
    let held = motor(&world, &arm, 0).unwrap();
    assert_eq!(
        JointMotor {
            impulse: 0.0,
            ..held
        },
        mine
    );
}

#[test]
fn a_joint_that_loses_its_muscles_leaves_the_other_joints_their_paths() {
    let (mut world, mut muscles, arm) = arm(None);
    // Keeps the base in use once its muscles are gone.
    insert_muscle_on_base(&world, &mut muscles, &arm);
    frames(&mut world, &mut muscles, 30);
    // The shoulder's muscles go; the elbow's stay, on bodies still in use.
    for &m in &arm.muscles[..2] {
        muscles.remove(m);
    }
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles[2..]).unwrap();
    for frame in 0..30 {
        muscles.step_world(&mut world).unwrap();
        let rigid = rigid_joint_lengths(&model, &world);
        for (&m, rigid) in arm.muscles[2..].iter().zip(rigid) {
            let muscle = &muscles[m];
            let what = format!("{} at frame {frame}", muscle.name());
            assert_close(&what, muscle.spindle().length_m, rigid, tol(1e-13, 1e-5));
        }
        world.step();
    }
    assert_eq!(motor(&world, &arm, 0), None);
    assert!(motor(&world, &arm, 1).is_some_and(|m| m.damping > 0.0));
}

#[test]
fn a_disabled_joint_is_no_longer_driven_and_its_muscles_push_on_their_bodies() {
    let (mut world, mut muscles, arm) = arm(None);
    frames(&mut world, &mut muscles, 30);
    let forearm = arm.bodies[1];
    assert_eq!(world.bodies[forearm].user_force(), Vector::ZERO);
    let elbow = world.impulse_joints.get_mut(handle(&arm, 1), true).unwrap();
    elbow.data.set_enabled(false);
    frames(&mut world, &mut muscles, 1);
    assert_eq!(
        motor(&world, &arm, 1),
        None,
        "the disabled joint keeps the muscles' motor"
    );
    let pushed = &world.bodies[forearm];
    assert!(
        pushed.user_force() != Vector::ZERO,
        "the elbow muscles no longer pull"
    );
    assert!(motor(&world, &arm, 0).is_some_and(|m| m.damping > 0.0));
    // Enabled again, the joint is the muscles' from the next plan on (here: a muscle added).
    let elbow = world.impulse_joints.get_mut(handle(&arm, 1), true).unwrap();
    elbow.data.set_enabled(true);
    insert_muscle_on_base(&world, &mut muscles, &arm);
    frames(&mut world, &mut muscles, 1);
    assert!(motor(&world, &arm, 1).is_some_and(|m| m.damping > 0.0));
    assert_eq!(world.bodies[forearm].user_force(), Vector::ZERO);
}

#[test]
fn a_saved_world_and_muscle_set_continue_bit_identically() {
    let (mut world, mut muscles, arm) = arm(None);
    frames(&mut world, &mut muscles, 30);
    let saved = (
        serde_json::to_string(&world).unwrap(),
        serde_json::to_string(&muscles).unwrap(),
    );
    let mut restored_world: PhysicsWorld = serde_json::from_str(&saved.0).unwrap();
    let mut restored: MuscleSet = serde_json::from_str(&saved.1).unwrap();
    // The restored set knows the motors on the joints as its own: it keeps driving them.
    for frame in 0..60 {
        muscles.step_world(&mut world).unwrap();
        restored.step_world(&mut restored_world).unwrap();
        for (&body, what) in arm.bodies.iter().zip(["base limb", "outer limb"]) {
            let (a, b) = (&world.bodies[body], &restored_world.bodies[body]);
            assert_eq!(
                b.user_force(),
                Vector::ZERO,
                "{what} pushed at frame {frame}"
            );
            assert_eq!(a.position(), b.position(), "{what} at frame {frame}");
        }
        for joint in 0..2 {
            assert_eq!(
                motor(&world, &arm, joint),
                motor(&restored_world, &arm, joint)
            );
        }
        world.step();
        restored_world.step();
    }
}

#[test]
fn muscles_over_a_removed_joint_push_on_their_bodies() {
    let (mut world, mut muscles, arm) = arm(None);
    frames(&mut world, &mut muscles, 30);
    let forearm = arm.bodies[1];
    assert_eq!(world.bodies[forearm].user_force(), Vector::ZERO);
    world.impulse_joints.remove(handle(&arm, 1), true);
    frames(&mut world, &mut muscles, 1);
    let pushed = &world.bodies[forearm];
    assert!(
        pushed.user_force() != Vector::ZERO,
        "the elbow muscles no longer pull"
    );
    assert!(motor(&world, &arm, 0).is_some_and(|m| m.damping > 0.0));
}

#[test]
fn a_joint_moved_to_other_bodies_is_no_longer_driven_and_its_muscles_push_on_their_bodies() {
    let (mut world, mut muscles, arm) = arm(None);
    frames(&mut world, &mut muscles, 30);
    assert!(motor(&world, &arm, 1).is_some());
    // The elbow now joins the upper limb to a new body: no joint between the limbs the elbow
    // muscles span.
    let spare = world.insert_body(RigidBodyBuilder::dynamic().translation(Vector::new(5.0, 5.0)));
    let elbow = handle(&arm, 1);
    let upper = world.impulse_joints.get(elbow).unwrap().body1();
    assert_eq!(upper, arm.bodies[0]);
    world.impulse_joints.set_bodies(elbow, upper, spare, true);
    frames(&mut world, &mut muscles, 1);
    assert_eq!(
        motor(&world, &arm, 1),
        None,
        "the moved joint keeps the muscles' motor"
    );
    let forearm = &world.bodies[arm.bodies[1]];
    assert!(
        forearm.user_force() != Vector::ZERO,
        "the elbow muscles no longer pull"
    );
    // The shoulder is untouched.
    assert!(motor(&world, &arm, 0).is_some_and(|m| m.damping > 0.0));
}

/// The path lengths of `model`'s muscles at the world's joint angles, m: each joint rigid.
fn rigid_joint_lengths(model: &ArmModel, world: &PhysicsWorld) -> Vec<Real> {
    let activations = vec![0.0; model.muscle_count()];
    let state = model
        .state(&model.joint_angles(world), &activations)
        .unwrap();
    state.muscles.iter().map(|m| m.length_m).collect()
}

/// How far apart the joints' anchors are in the world (Rapier's joint drift), summed, m.
fn anchor_gaps(world: &PhysicsWorld) -> Real {
    let anchor =
        |body: RigidBodyHandle, local: Vector| world.bodies[body].position().transform_point(local);
    world
        .impulse_joints
        .iter()
        .map(|(_, j)| {
            let (frame1, frame2) = (j.data.local_frame1, j.data.local_frame2);
            (anchor(j.body1(), frame1.translation) - anchor(j.body2(), frame2.translation)).length()
        })
        .sum()
}

/// A muscle's path length (m) and lengthening velocity (m/s) in world space, from the bodies'
/// poses and velocities: the sum over segments of `|p1 - p0|` and `u . (v(p1) - v(p0))`.
fn world_space_spindle(world: &PhysicsWorld, muscle: &Muscle) -> (Real, Real) {
    let point = |i: usize| {
        let attachment = muscle.attachments()[i];
        let body = &world.bodies[attachment.body];
        let p = body.position().transform_point(attachment.local_point);
        let twist = body_twist(attachment.body, body, &world.multibody_joints);
        (p, twist.point_velocity(p))
    };
    let (mut length, mut velocity) = (0.0, 0.0);
    for i in 1..muscle.attachments().len() {
        let ((p0, v0), (p1, v1)) = (point(i - 1), point(i));
        let delta = p1 - p0;
        length += delta.length();
        velocity += delta.normalize().dot(v1 - v0);
    }
    (length, velocity)
}

#[test]
fn paths_on_impulse_joints_sense_the_rigid_joint_length_and_its_rate() {
    // The biarticular arm: single-joint muscles and two-joint ones (a via point on the base).
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(preset("two-dof-biarticular").unwrap())
        .joint_kind(JointKind::Impulse)
        .strength(100.0)
        .build(&mut world, &mut muscles)
        .unwrap();
    // A copy of every muscle with its points in the other order (insertion first). The arm is
    // hit every 30 frames.
    let mut all = arm.muscles.clone();
    for &m in &arm.muscles {
        let muscle = &muscles[m];
        let mut reversed = MuscleBuilder::new(format!("{} reversed", muscle.name()))
            .model(*muscle.model())
            .max_activation(muscle.max_activation());
        for attachment in muscle.attachments().iter().rev() {
            reversed = reversed.attach(attachment.body, attachment.local_point);
        }
        all.push(muscles.insert(reversed.build(&world.bodies).unwrap()));
    }
    let model = ArmModel::new(&world, &muscles, &arm.joints, &all).unwrap();
    let dt = world.integration_parameters.dt;
    let mut last_lengths: Option<Vec<Real>> = None;
    let (mut largest_velocity, mut largest_gap): (Real, Real) = (0.0, 0.0);
    for frame in 0..120 {
        // Activations that swap every 20 frames keep the arm moving.
        for (k, &m) in all.iter().enumerate() {
            let high = (k + frame / 20) % 2 == 0;
            muscles
                .set_activation(m, if high { 80.0 } else { 5.0 })
                .unwrap();
        }
        muscles.step_world(&mut world).unwrap();
        // Sensed at the step's start, before the physics step moves the bodies.
        let rigid = rigid_joint_lengths(&model, &world);
        let gap = anchor_gaps(&world);
        largest_gap = largest_gap.max(gap);
        for (k, &m) in all.iter().enumerate() {
            let muscle = &muscles[m];
            let (world_length, world_velocity) = world_space_spindle(&world, muscle);
            let sensed = muscle.spindle();
            let what = format!("{} at frame {frame}", muscle.name());
            assert_close(&what, sensed.length_m, rigid[k], tol(1e-13, 1e-5));
            // Each segment over a joint is off the world's by at most its joint's drift.
            assert!((sensed.length_m - world_length).abs() <= 2.0 * gap + tol(1e-13, 1e-5));
            // The length's rate over the last step; at the first step, the bodies' velocities.
            let rate = match &last_lengths {
                Some(last) => (rigid[k] - last[k]) / dt,
                None => world_velocity,
            };
            let velocity_tol = tol(1e-12, 1e-4) * (1.0 + rate.abs());
            assert_close(&what, sensed.lengthening_velocity, rate, velocity_tol);
            largest_velocity = largest_velocity.max(rate.abs());
        }
        last_lengths = Some(rigid);
        world.step();
        if frame % 30 == 29 {
            // A hit between frames: the spindles still read the lengths' rates.
            let forearm = &mut world.bodies[arm.bodies[1]];
            forearm.apply_impulse(Vector::new(0.0, 2.0), true);
        }
    }
    // The comparison saw real motion, and joints that give.
    assert!(largest_velocity > 0.05, "{largest_velocity}");
    assert!(largest_gap > 1e-6, "{largest_gap}");
}

#[test]
fn the_body_channel_takes_impulse_joints_muscles_off_their_motors_and_back() {
    let (mut world, mut muscles, arm) = arm(None);
    frames(&mut world, &mut muscles, 30);
    assert!(motor(&world, &arm, 0).is_some());
    muscles.set_force_channel(ForceChannel::BodyForces);
    frames(&mut world, &mut muscles, 1);
    assert_no_motors(&world, &arm);
    // The muscles pull on the bodies, as the body channel says.
    for &body in &arm.bodies {
        let pushed = &world.bodies[body];
        assert!(pushed.user_force() != Vector::ZERO || pushed.user_torque() != 0.0);
    }
    muscles.set_force_channel(ForceChannel::Joints);
    frames(&mut world, &mut muscles, 1);
    for joint in 0..2 {
        assert!(motor(&world, &arm, joint).is_some_and(|m| m.damping > 0.0));
    }
    for &body in &arm.bodies {
        assert_eq!(world.bodies[body].user_torque(), 0.0);
        assert_eq!(world.bodies[body].user_force(), Vector::ZERO);
    }
}
