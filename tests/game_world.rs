//! Muscles in a game's world: Rapier's own loop (dt 1/60, 4 or 1 solver iterations), gravity,
//! cuboid colliders, impulse or multibody revolute joints, muscles 100x the paper's. With the
//! implicit coupling the arm comes to rest; with the tension held over the step (explicit) the
//! impulse-jointed arm does not.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;

use common::game::{held_arm, Loop as Setup};
use rapier_muscles::actuation::Coupling;
use rapier_muscles::arm::{two_dof, ArmBuilder, ArmHandles, JointKind};
use rapier_muscles::math::{Pose, Real, Vector};
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

/// How a run ended: the largest joint-angle rate from the poses (rad/s) and tension (N) over
/// the last second, and the largest tension over the whole run.
#[derive(Debug)]
struct Outcome {
    pose_rate_last_second: Real,
    tension_last_second: Real,
    tension_max: Real,
    finite: bool,
}

/// Rapier's default loop (dt 1/60) on 0.96 kg limbs, muscles x100.
fn game(kind: JointKind, iterations: usize, coupling: Coupling) -> Setup {
    Setup {
        kind,
        iterations,
        dt_secs: 1.0 / 60.0,
        strength: 100.0,
        limb_mass_kg: 0.96,
        coupling,
    }
}

/// The limbs' world angles, rad.
fn angles(world: &PhysicsWorld, arm: &ArmHandles) -> Vec<Real> {
    arm.bodies
        .iter()
        .map(|&b| world.bodies[b].rotation().angle())
        .collect()
}

fn run(setup: &Setup, duration_secs: Real) -> Outcome {
    let (mut world, mut muscles, arm) = held_arm(setup);
    let steps = (duration_secs / setup.dt_secs).round() as usize;
    let last_second = (1.0 / setup.dt_secs).round() as usize;
    let mut outcome = Outcome {
        pose_rate_last_second: 0.0,
        tension_last_second: 0.0,
        tension_max: 0.0,
        finite: true,
    };
    let mut previous = angles(&world, &arm);
    for step in 0..steps {
        muscles.step_world(&mut world).unwrap();
        world.step();
        let now = angles(&world, &arm);
        let tension = muscles
            .iter()
            .map(|(_, m)| m.tension())
            .fold(0.0, Real::max);
        outcome.finite &= now.iter().all(|a| a.is_finite()) && tension.is_finite();
        outcome.tension_max = outcome.tension_max.max(tension);
        if step + last_second >= steps {
            for (a, b) in now.iter().zip(&previous) {
                // Angles in [-pi, pi]: a wrap is not motion.
                let turn = (a - b + 3.0 * std::f64::consts::PI as Real)
                    .rem_euclid(2.0 * std::f64::consts::PI as Real)
                    - std::f64::consts::PI as Real;
                outcome.pose_rate_last_second = outcome
                    .pose_rate_last_second
                    .max((turn / setup.dt_secs).abs());
            }
            outcome.tension_last_second = outcome.tension_last_second.max(tension);
        }
        previous = now;
    }
    outcome
}

#[test]
fn a_strong_arm_rests_in_rapiers_default_loop_on_both_joint_kinds() {
    for kind in [JointKind::Impulse, JointKind::Multibody] {
        for iterations in [4, 1] {
            let outcome = run(&game(kind, iterations, Coupling::Implicit), 30.0);
            eprintln!("{kind:?}, {iterations} iterations: {outcome:?}");
            assert!(outcome.finite);
            assert!(
                outcome.pose_rate_last_second < 1e-3,
                "{kind:?}, {iterations} iterations: still moving, {outcome:?}"
            );
            assert!(outcome.tension_max < 1e3, "{outcome:?}");
        }
    }
}

#[test]
fn held_over_the_step_the_same_muscles_keep_an_impulse_jointed_arm_moving() {
    // The check above can fail: the explicit coupling of the same arm does not settle.
    let outcome = run(&game(JointKind::Impulse, 4, Coupling::Explicit), 30.0);
    eprintln!("explicit: {outcome:?}");
    assert!(outcome.pose_rate_last_second > 1e-2, "{outcome:?}");
}

#[test]
fn the_multibody_rest_is_the_static_equilibrium_under_gravity() {
    // Independent statics: the muscles' steady tensions, T* = g (Kp x + A) on each taut path,
    // balance gravity at the rest pose. Checked by virtual work with finite differences of the
    // potential-free torque balance: tau_muscles(q) + tau_gravity(q) = 0.
    let setup = game(JointKind::Multibody, 4, Coupling::Implicit);
    let (mut world, mut muscles, arm) = held_arm(&setup);
    for _ in 0..(30.0 / setup.dt_secs) as usize {
        muscles.step_world(&mut world).unwrap();
        world.step();
    }
    let q = angles(&world, &arm);
    let residual = static_residual(&setup, &[q[0], q[1] - q[0]]);
    let scale = 0.96 * 9.81 * 0.8;
    eprintln!("rest {q:?}, residual torques {residual:?} N m");
    // The residual of a 1e-6 rad pose error times the arm's stiffness (about 10 N m/rad).
    let tolerance = if cfg!(feature = "f64") { 1e-8 } else { 1e-3 };
    for r in residual {
        assert!(r.abs() < tolerance * scale, "{r}");
    }
}

/// The generalized torques (N m) at joint angles `q` (base, outer relative) of the steady
/// muscle tensions plus gravity, from the paper's geometry written out here.
fn static_residual(setup: &Setup, q: &[Real]) -> Vec<Real> {
    let (base, outer) = (q[0] as f64, q[1] as f64);
    let rot = |a: f64, p: [f64; 2]| {
        [
            a.cos() * p[0] - a.sin() * p[1],
            a.sin() * p[0] + a.cos() * p[1],
        ]
    };
    let add = |a: [f64; 2], b: [f64; 2]| [a[0] + b[0], a[1] + b[1]];
    let point = |body: usize, local: [f64; 2], q: [f64; 2]| match body {
        0 => local,
        1 => rot(q[0], local),
        _ => add(rot(q[0], [0.4, 0.0]), rot(q[0] + q[1], local)),
    };
    let paths: [&[(usize, [f64; 2])]; 4] = [
        &[(0, [0.0, 0.1]), (1, [0.3, 0.0])],
        &[(0, [0.0, -0.1]), (1, [0.3, 0.0])],
        &[(1, [0.1, 0.0]), (1, [0.4, 0.1]), (2, [0.3, 0.0])],
        &[(1, [0.1, 0.0]), (1, [0.4, -0.1]), (2, [0.3, 0.0])],
    ];
    let length = |path: &[(usize, [f64; 2])], q: [f64; 2]| {
        path.windows(2)
            .map(|w| {
                let (a, b) = (point(w[0].0, w[0].1, q), point(w[1].0, w[1].1, q));
                (b[0] - a[0]).hypot(b[1] - a[1])
            })
            .sum::<f64>()
    };
    let s = setup.strength as f64;
    let (kp, ks) = (7.5 * s, 13.6 * s);
    let activations = [0.8 * s, 0.2 * s, 0.3 * s, 0.6 * s];
    let h = 1e-6;
    let mut torques = vec![0.0; 2];
    let zero = [0.0, 0.0];
    for (j, torque) in torques.iter_mut().enumerate() {
        let mut plus = [base, outer];
        let mut minus = [base, outer];
        plus[j] += h;
        minus[j] -= h;
        for (path, a) in paths.iter().zip(activations) {
            let rest = length(path, zero);
            let l = length(path, [base, outer]);
            let tension = (ks / (ks + kp) * (kp * (l - rest) + a)).max(0.0);
            let dl_dq = (length(path, plus) - length(path, minus)) / (2.0 * h);
            *torque -= tension * dl_dq;
        }
        // Gravity on each limb's centre (a uniform cuboid), -m g dy/dq.
        let m = setup.limb_mass_kg as f64;
        let height = |q: [f64; 2]| point(1, [0.2, 0.0], q)[1] + point(2, [0.2, 0.0], q)[1];
        *torque -= m * 9.81 * (height(plus) - height(minus)) / (2.0 * h);
    }
    torques.into_iter().map(|t| t as Real).collect()
}

#[test]
fn the_builders_settings_are_checked_and_their_errors_name_the_setting_and_value() {
    let build = |builder: ArmBuilder| {
        let mut world = PhysicsWorld::new();
        let mut muscles = MuscleSet::new();
        let result = builder.build(&mut world, &mut muscles).map(|_| muscles);
        (result, world.bodies.len())
    };
    for (builder, setting, value) in [
        (ArmBuilder::new(two_dof()).strength(-1.0), "strength", "-1"),
        (ArmBuilder::new(two_dof()).strength(0.0), "strength", "0"),
        (
            ArmBuilder::new(two_dof()).strength(Real::NAN),
            "strength",
            "NaN",
        ),
    ] {
        let (result, bodies) = build(builder);
        let message = result.unwrap_err().to_string();
        assert!(
            message.contains(&format!("ArmBuilder::{setting}"))
                && message.contains(&format!("is {value}:")),
            "{message}"
        );
        // Refused before anything is inserted.
        assert_eq!(bodies, 0);
    }
    let (result, bodies) = build(ArmBuilder::new(two_dof()).turned(Real::INFINITY));
    let message = result.unwrap_err().to_string();
    assert!(message.contains("ArmBuilder::turned"), "{message}");
    assert_eq!(bodies, 0);
    // A strength scales the spec's muscles, their maximum activation with them.
    let (muscles, _) = build(ArmBuilder::new(two_dof()).strength(300.0));
    for (_, muscle) in muscles.unwrap().iter() {
        assert_eq!(muscle.max_activation(), 300.0);
        assert_eq!(muscle.model().linear().unwrap().kp, 7.5 * 300.0);
    }
}

/// A turned arm is the unturned one rotated about its origin: each body's pose, and the static
/// model's torques at any pose in the frame it turns with (gravity turned back).
#[test]
fn a_turned_arm_is_the_unturned_one_rotated_about_its_origin() {
    let turn = 0.9;
    let origin = Vector::new(0.3, -0.2);
    let build = |turn_rad: Real, gravity: Vector| {
        let mut world = PhysicsWorld::new();
        world.gravity = gravity;
        let mut muscles = MuscleSet::new();
        let arm = ArmBuilder::new(two_dof())
            .origin(origin)
            .turned(turn_rad)
            .build(&mut world, &mut muscles)
            .unwrap();
        let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
        (world, arm, model)
    };
    let (turned_world, turned_arm, turned) = build(turn, Vector::new(0.0, -9.81));
    let back = Rotation::new(-turn) * Vector::new(0.0, -9.81);
    let (world, arm, unturned) = build(0.0, back);
    let about = Pose::from_parts(origin, Rotation::new(turn)) * Pose::from_translation(-origin);
    for (&a, &b) in turned_arm.bodies.iter().zip(&arm.bodies) {
        let expected = about * *world.bodies[b].position();
        let actual = turned_world.bodies[a].position();
        assert!((actual.translation - expected.translation).length() < 1e-6);
        assert!((actual.rotation.angle() - expected.rotation.angle()).abs() < 1e-6);
    }
    let activations = [0.8, 0.2, 0.3, 0.6];
    let pose = [0.4, -0.7];
    let (a, b) = (
        turned.state(&pose, &activations).unwrap(),
        unturned.state(&pose, &activations).unwrap(),
    );
    for j in 0..2 {
        // Sums of terms of a few N m, each rounded to the precision.
        assert!(
            (a.torques_nm[j] - b.torques_nm[j]).abs() < 1e3 * Real::EPSILON,
            "{:?} against {:?}",
            a.torques_nm,
            b.torques_nm
        );
    }
}
