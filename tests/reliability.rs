//! Reliability: saved state continues bit-identically, misuse is refused, long runs stay sane,
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build
//! reruns are bit-identical.

use rapier_muscles::arm::{preset, Rig, RigError};
use rapier_muscles::error::MuscleError;
use rapier_muscles::hill::HillParams;
use rapier_muscles::math::Real;
use rapier_muscles::muscle::{MuscleHandle, MuscleModel};
use rapier_muscles::rapier::data::Index;

/// Joint angles and tensions, bit for bit.
fn snapshot_positions(rig: &Rig) -> Vec<u64> {
    let mut bits: Vec<u64> = rig
        .joint_angles()
        .unwrap()
        .iter()
        .map(|a| (*a as f64).to_bits())
        .collect();
    bits.extend(rig.tensions().iter().map(|t| (*t as f64).to_bits()));
    bits
}

/// Joint angles, tensions and joint velocities, bit for bit.
fn snapshot(rig: &Rig) -> Vec<u64> {
    let mut bits = snapshot_positions(rig);
    bits.extend((0..rig.joints().len()).map(|j| (rig.joint_velocity(j).unwrap() as f64).to_bits()));
    bits
}

#[test]
fn a_saved_rig_continues_bit_identically() {
    for arm in ["one-dof", "two-dof", "two-dof-biarticular"] {
        let mut rig = Rig::from_spec(&preset(arm).unwrap()).unwrap();
        let activations: Vec<Real> = (0..rig.muscle_handles().len())
            .map(|i| [0.9, 0.2, 0.4, 0.7, 0.3, 0.6][i])
            .collect();
        rig.set_activations(&activations).unwrap();
        for _ in 0..120 {
            rig.step().unwrap();
        }
        let saved = rig.to_json().unwrap();
        let mut restored = Rig::from_json(&saved).unwrap();
        assert_eq!(
            snapshot(&rig),
            snapshot(&restored),
            "{arm}: restored state differs"
        );
        for step in 0..300 {
            rig.step().unwrap();
            restored.step().unwrap();
            assert_eq!(
                snapshot(&rig),
                snapshot(&restored),
                "{arm}: diverged at step {step}"
            );
        }
        assert!(Rig::from_json("{\"not\": \"a rig\"}").is_err());
    }
}

#[test]
fn stale_handles_and_bad_values_are_errors_that_change_nothing() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    let stale = MuscleHandle(Index::from_raw_parts(77, 3));
    assert!(matches!(
        rig.muscles.set_activation(stale, 0.5),
        Err(MuscleError::StaleHandle)
    ));
    assert!(rig.muscles.get(stale).is_none());
    let flexor = rig.muscle("flexor").unwrap();
    let removed = rig.muscles.remove(flexor).unwrap();
    assert_eq!(removed.name(), "flexor");
    assert!(matches!(
        rig.muscles.set_activation(flexor, 0.5),
        Err(MuscleError::StaleHandle)
    ));
    let extensor = rig.muscle("extensor").unwrap();
    let muscle = rig.muscles.get_mut(extensor).unwrap();
    let before = *muscle.model().linear().unwrap();
    for bad in [Real::NAN, Real::INFINITY, -1.0, 0.0] {
        // kp = 0 is a muscle without a parallel spring; ks = 0 is not a muscle.
        assert!(muscle
            .set_model(MuscleModel::Linear(HillParams { ks: bad, ..before }))
            .is_err());
        assert!(muscle.set_rest_length_m(bad).is_err());
        assert!(muscle
            .set_activation(if bad == 0.0 { -0.5 } else { bad })
            .is_err());
    }
    assert!(muscle.set_tension(Real::NAN).is_err() && muscle.set_tension(-1.0).is_err());
    assert_eq!(*muscle.model(), MuscleModel::Linear(before));
    assert!(rig.set_joint_angles(&[Real::NAN]).is_err());
    // The rig notices the removed muscle: a clear error from everything that needs it, no panic.
    let err = rig.step().unwrap_err().to_string();
    assert!(err.contains("`flexor`") && err.contains("removed"), "{err}");
    assert!(rig.set_activations(&[0.0, 0.0]).is_err());
    assert!(
        rapier_muscles::analysis::simulate_to_rest(&mut rig, &[0.0, 0.0], &Default::default())
            .is_err()
    );
    assert!(rapier_muscles::analysis::solve_equilibrium(
        &mut rig,
        &[0.0, 0.0],
        &Default::default()
    )
    .is_err());
    assert!(rig.static_state().is_err());
    assert_eq!(rig.tensions().len(), 2);
    let _ = rapier_muscles::draw::arm_svg(&rig);
}

#[test]
fn a_muscle_removed_or_a_set_replaced_after_steps_is_noticed_at_the_next_step() {
    // The rig checks its muscles again only when the set's removal epoch changes: after any
    // number of good steps, a removal or a swapped-in set must still be caught.
    let mut rig = Rig::from_spec(&preset("two-dof").unwrap()).unwrap();
    for _ in 0..5 {
        rig.step().unwrap();
    }
    let clone = rig.muscles.clone();
    let flexor = rig.muscle_handles()[0];
    rig.muscles.remove(flexor).unwrap();
    assert!(rig.step().is_err(), "the removed muscle goes unnoticed");
    // The clone from before the removal has every muscle: stepping works again.
    rig.muscles = clone;
    rig.step().unwrap();
    // A fresh empty set (or a restored one) never shares an epoch with the rig's last check.
    rig.muscles = rapier_muscles::muscle::MuscleSet::new();
    let err = rig.step().unwrap_err().to_string();
    assert!(err.contains("removed"), "{err}");
}

fn generalized_velocities(rig: &Rig) -> Vec<Real> {
    let mb = rig
        .world
        .multibody_joints
        .get_multibody(rig.multibody())
        .unwrap();
    mb.generalized_velocity().iter().copied().collect()
}

#[test]
fn a_resting_arm_holds_exact_zero_velocities_instead_of_subnormal_ones_and_nothing_else_changes() {
    // At an exact fixed point of the discrete dynamics (the muscles' forces balance to the bit),
    // Rapier's damping leaves a resting arm's velocities stuck at subnormal values (slow on x86).
    // `Rig::step` flushes them to zero: the same angles and tensions, bit for bit, as a world
    // stepped without the flush, which does hold subnormals.
    let mut flushed = Rig::from_spec(&preset("two-dof").unwrap()).unwrap();
    // Whether a rest is such a fixed point is down to rounding: most rests keep velocities of
    // about 1e-16 rad/s instead, which are normal numbers. These activations give one, away from
    // zero angles (where the subnormal steps would show in the angles themselves), in each build;
    // found by a search over a grid of activations (a change of arithmetic can move them: then
    // the assertion at the end fails, and the search must be made again).
    let activations = if core::mem::size_of::<Real>() == 8 {
        [0.2, 0.5, 0.7, 0.3]
    } else {
        [0.2, 0.4, 0.5, 0.7]
    };
    flushed.set_activations(&activations).unwrap();
    // After ~10k steps the tensions are steady to the bit and only the damping acts on the
    // (tiny) velocities.
    for _ in 0..12_000 {
        flushed.step().unwrap();
    }
    // Start both from there with velocities just above the subnormal range.
    let mut plain = Rig::from_json(&flushed.to_json().unwrap()).unwrap();
    for rig in [&mut flushed, &mut plain] {
        let index = rig.multibody();
        let mb = rig.world.multibody_joints.get_multibody_mut(index).unwrap();
        mb.generalized_velocity_mut()
            .fill(Real::MIN_POSITIVE * 64.0);
    }
    let dt = plain.dt_secs();
    let mut plain_saw_subnormal = false;
    for _ in 0..3000 {
        flushed.step().unwrap();
        plain
            .muscles
            .step(
                dt,
                &mut plain.world.bodies,
                &mut plain.world.multibody_joints,
            )
            .unwrap();
        plain.world.step();
        assert_eq!(snapshot_positions(&flushed), snapshot_positions(&plain));
        for v in generalized_velocities(&flushed) {
            assert!(v == 0.0 || v.is_normal(), "flushed world holds {v:e}");
        }
        plain_saw_subnormal |= generalized_velocities(&plain)
            .iter()
            .any(|v| *v != 0.0 && !v.is_normal());
    }
    assert!(
        plain_saw_subnormal,
        "the unflushed world never reached a subnormal velocity: the test proves nothing"
    );
}

#[test]
fn a_body_pose_set_to_nan_never_puts_nan_into_the_world() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    rig.set_activations(&[0.8, 0.1]).unwrap();
    for _ in 0..10 {
        rig.step().unwrap();
    }
    let limb = rig.body("base").unwrap();
    let mut pose = *rig.world.bodies[limb].position();
    pose.translation.x = Real::NAN;
    rig.world.bodies[limb].set_position(pose, false);
    let dt = rig.dt_secs();
    rig.muscles
        .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
        .unwrap();
    let body = &rig.world.bodies[limb];
    assert!(body.user_force().x.is_finite() && body.user_force().y.is_finite());
    assert!(body.user_torque().is_finite());
    for &h in rig.muscle_handles() {
        assert!(rig.muscles[h].tension().is_finite());
    }
}

/// Steps of the soak: `RAPIER_MUSCLES_SOAK_STEPS` (the full run is 1e7), 1e5 by default.
fn soak_steps() -> usize {
    std::env::var("RAPIER_MUSCLES_SOAK_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100_000)
}

#[test]
fn a_long_run_with_random_activations_stays_finite_inside_the_limits_and_bounded() {
    use rand::{RngExt, SeedableRng};
    let mut rig = Rig::from_spec(&preset("two-dof").unwrap()).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let handles = rig.muscle_handles().to_vec();
    let limit = std::f64::consts::FRAC_PI_2 as Real;
    let tolerance: Real = 1e-3; // the joint-limit solver's allowed overshoot
    let mut drive_max: Real = 0.0;
    let steps = soak_steps();
    for step in 0..steps {
        if step % 100 == 0 {
            let a: Vec<Real> = (0..4).map(|_| rng.random::<f64>() as Real).collect();
            rig.set_activations(&a).unwrap();
        }
        rig.step().unwrap();
        for j in 0..2 {
            let angle = rig.joint_angle(j).unwrap();
            assert!(
                angle.is_finite() && angle.abs() <= limit + tolerance,
                "step {step}: angle {angle}"
            );
            assert!(rig.joint_velocity(j).unwrap().is_finite());
        }
        for &h in &handles {
            let m = &rig.muscles[h];
            let p = m.model().linear().unwrap();
            let spindle = m.spindle();
            // The model's ceiling: T never exceeds the largest drive g (Kp x + b v + A) seen.
            let drive = p.gain()
                * (p.kp * (spindle.length_m - m.rest_length_m())
                    + p.b * spindle.lengthening_velocity.max(0.0)
                    + m.activation());
            drive_max = drive_max.max(drive);
            let t = m.tension();
            assert!(
                t.is_finite() && t >= 0.0 && t <= drive_max * 1.001 + 1e-6,
                "step {step}: T {t} > {drive_max}"
            );
        }
    }
}

/// Every body's pose and velocity, bit for bit (readable whatever the joints).
fn body_bits(rig: &Rig) -> Vec<u64> {
    let mut bits = Vec::new();
    for (_, body) in rig.world.bodies.iter() {
        let pose = body.position();
        for v in [
            pose.translation.x,
            pose.translation.y,
            pose.rotation.angle(),
            body.linvel().x,
            body.linvel().y,
            body.angvel(),
        ] {
            bits.push((v as f64).to_bits());
        }
    }
    bits
}

/// The two-dof arm's revolute joint `index`, as the spec builds it.
fn spec_revolute(
    spec: &rapier_muscles::arm::ArmSpec,
    index: usize,
) -> rapier_muscles::rapier::dynamics::RevoluteJointBuilder {
    let joint = &spec.joints[index];
    rapier_muscles::rapier::dynamics::RevoluteJointBuilder::new()
        .local_anchor1(joint.parent_anchor.into())
        .local_anchor2(joint.child_anchor.into())
        .limits(joint.limits_rad)
}

#[test]
fn a_joint_removed_from_the_world_is_an_error_that_names_it() {
    let spec = preset("two-dof").unwrap();
    let mut rig = Rig::from_spec(&spec).unwrap();
    rig.set_activations(&[0.6, 0.2, 0.4, 0.3]).unwrap();
    for _ in 0..20 {
        rig.step().unwrap();
    }
    let elbow = rig.joints()[1].clone();
    rig.world.multibody_joints.remove(elbow.handle, true);
    // Before, the rig read 0 rad from the stale link (and the muscles' loop went on).
    assert_eq!(rig.joint_angle(1), None);
    assert_eq!(rig.joint_velocity(1), None);
    assert!(rig.joint_angle(0).is_some(), "the shoulder is still there");
    assert_eq!(rig.joint_angle(7), None, "no such joint: None, not a panic");
    for err in [
        rig.joint_angles().unwrap_err(),
        rig.check_intact().unwrap_err(),
        rig.moment_arms().unwrap_err(),
        rig.joint_torques().unwrap_err(),
        rig.set_joint_angles(&[0.1, 0.2]).unwrap_err(),
    ] {
        assert!(
            matches!(&err, rapier_muscles::arm::RigError::MissingJoint { joint, .. } if *joint == elbow.name),
            "{err}"
        );
        assert!(err.to_string().contains("rebuild the rig"), "{err}");
    }
    // The step still steps the muscles and the world (as the muscle set steps what it can),
    // then names the joint it could not follow.
    let before = body_bits(&rig);
    let err = rig.step().unwrap_err();
    assert!(err.to_string().contains(&elbow.name), "{err}");
    assert_ne!(body_bits(&rig), before, "the world was not stepped");
    assert!(rig
        .world
        .bodies
        .iter()
        .all(|(_, b)| b.position().translation.is_finite()));
    assert!(rapier_muscles::analysis::simulate_to_rest(
        &mut rig,
        &[0.5, 0.5, 0.5, 0.5],
        &Default::default()
    )
    .is_err());
    let _ = rapier_muscles::draw::arm_svg(&rig);

    // A different joint between the same bodies (a prismatic one) is not the arm's elbow either.
    let upper = rig.body(&spec.joints[1].parent).unwrap();
    let prismatic = rapier_muscles::rapier::dynamics::PrismaticJointBuilder::new(
        rapier_muscles::math::Vector::X,
    );
    assert!(rig
        .world
        .multibody_joints
        .insert(upper, elbow.child, prismatic, true)
        .is_some());
    assert_eq!(rig.joint_angle(1), None);
    assert!(rig.step().is_err());

    // The elbow put back as the spec builds it: the rig drives it again.
    let prismatic = rig
        .world
        .multibody_joints
        .rigid_body_link(elbow.child)
        .copied();
    assert!(prismatic.is_some());
    rig.world.multibody_joints.remove(
        rapier_muscles::rapier::dynamics::MultibodyJointHandle(elbow.child.0),
        true,
    );
    assert!(rig
        .world
        .multibody_joints
        .insert(upper, elbow.child, spec_revolute(&spec, 1), true)
        .is_some());
    rig.step().unwrap();
    assert!(rig.joint_angles().is_ok());
}

#[test]
fn joints_moved_by_a_world_edit_are_followed_to_their_new_multibody_and_links() {
    // Removing the shoulder and inserting it again gives the arm a new multibody (and Rapier
    // re-roots it): the rig used to keep reading the old index and reported 0 rad forever.
    let spec = preset("two-dof").unwrap();
    let mut rig = Rig::from_spec(&spec).unwrap();
    let angles = [0.3, 0.5];
    rig.set_joint_angles(&angles).unwrap();
    let arms_before = rig.moment_arms().unwrap();
    let old = rig.multibody();
    let shoulder = rig.joints()[0].clone();
    let ground = rig.body("ground").unwrap();
    rig.world.multibody_joints.remove(shoulder.handle, true);
    assert!(rig
        .world
        .multibody_joints
        .insert(ground, shoulder.child, spec_revolute(&spec, 0), true)
        .is_some());
    let live = |rig: &Rig, index: usize| {
        let child = rig.joints()[index].child;
        let id = *rig.world.multibody_joints.rigid_body_link(child).unwrap();
        let multibody = rig
            .world
            .multibody_joints
            .get_multibody(id.multibody)
            .unwrap();
        (
            id.multibody,
            multibody.link(id.id).unwrap().joint().coords()[2],
        )
    };
    let (new, _) = live(&rig, 0);
    assert_ne!(
        new, old,
        "the edit is meant to move the arm to another multibody"
    );
    // Read live before any step: the angles of the multibody the joints are in now.
    for j in 0..2 {
        assert_eq!(rig.joint_angle(j), Some(live(&rig, j).1));
    }
    rig.check_intact().unwrap();
    // Set the pose again and everything is as before the edit.
    rig.set_joint_angles(&angles).unwrap();
    assert_eq!(rig.multibody(), new, "set_joint_angles follows the joints");
    assert_eq!(rig.joint_angles().unwrap(), angles.to_vec());
    for (after, before) in rig.moment_arms().unwrap().iter().zip(&arms_before) {
        for (a, b) in after.iter().zip(before) {
            // Same pose, same geometry: the Jacobians of a rebuilt multibody agree to rounding.
            assert!((a - b).abs() <= 1e-12, "moment arm {a} vs {b}");
        }
    }
    rig.set_activations(&[0.6, 0.2, 0.4, 0.3]).unwrap();
    for _ in 0..30 {
        rig.step().unwrap();
    }
    assert!(
        rig.joint_angles()
            .unwrap()
            .iter()
            .any(|a| (a - 0.3).abs() > 1e-3 && (a - 0.5).abs() > 1e-3),
        "the muscles move the re-inserted arm"
    );
    for j in 0..2 {
        let joint = &rig.joints()[j];
        let id = rig
            .world
            .multibody_joints
            .rigid_body_link(joint.child)
            .unwrap();
        assert_eq!((id.multibody, id.id), (rig.multibody(), joint.link_id));
    }
}

#[test]
fn a_muscle_whose_attachments_meet_during_motion_ends_the_run_with_an_error_naming_it() {
    // The flexor runs from (0, 0.3) on the ground to (0.3, 0) on the limb: at +pi/2 they meet.
    let mut spec = preset("one-dof").unwrap();
    spec.joints[0].limits_rad = [-2.5, 2.5];
    let flexor = spec
        .muscles
        .iter_mut()
        .find(|m| m.name == "flexor")
        .unwrap();
    flexor.path[0].point = [0.0, 0.3];
    flexor.rest_length = Some(0.02);
    let mut rig = Rig::from_spec(&spec).unwrap();
    let err = rapier_muscles::analysis::simulate_to_rest(
        &mut rig,
        &[1.0, 0.0],
        &rapier_muscles::analysis::RestCriterion::default(),
    )
    .unwrap_err();
    assert!(
        matches!(&err, RigError::DegeneratePath { muscle, .. } if muscle == "flexor"),
        "{err}"
    );
    assert!(err.to_string().contains("passes through zero"), "{err}");
    // The arm stopped before the meeting: every value in the world is finite.
    assert!(rig.joint_angles().unwrap().iter().all(|q| q.is_finite()));
}
