//! The stability map of docs/game-worlds.md: the two-link arm in a game's world for 60 s, held by
//! constant activations or by the goal controller, on impulse and multibody joints, over
//! strength x1 to x1000, limbs of 0.1 to 10 kg, dt 1/30 to 1/240 and 1 to 8 solver iterations.
//! After its first second no run moves faster than 50 rad/s or pulls harder than the Hill
//! model's steady bound over any pose.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;

use common::game::{held_arm, Loop};
use rapier_muscles::actuation::Coupling;
use rapier_muscles::arm::JointKind;
use rapier_muscles::control::{GoalController, JointGoal};
use rapier_muscles::math::Real;
use rapier_muscles::model::ArmModel;
use rapier_muscles::rapier::prelude::*;

const PI: Real = std::f64::consts::PI as Real;

/// Pose motion a run may not exceed after its first second, rad/s.
const RATE_BOUND: Real = 50.0;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Drive {
    /// 0.8, 0.2, 0.3, 0.6 of the maximum.
    Constant,
    /// The goal controller, synced every frame, at (0.3, 0.3) with any restoring stiffness.
    Controller,
    /// The controller cancelling half of the muscles' damping
    /// (`GoalController::set_damping_compensation(0.5)`).
    Compensated,
}

#[derive(Debug)]
struct Setup {
    drive: Drive,
    kind: JointKind,
    strength: Real,
    limb_mass_kg: Real,
    dt_secs: Real,
    iterations: usize,
}

/// The largest pose rate (rad/s) and tension (N) after the first second, and over the last.
#[derive(Debug, Default)]
struct Outcome {
    rate_after_first: Real,
    tension_after_first: Real,
    rate_last: Real,
    finite: bool,
}

fn run(setup: &Setup, duration_secs: Real) -> Outcome {
    let (mut world, mut muscles, arm) = held_arm(&Loop {
        kind: setup.kind,
        iterations: setup.iterations,
        dt_secs: setup.dt_secs,
        strength: setup.strength,
        limb_mass_kg: setup.limb_mass_kg,
        coupling: Coupling::Implicit,
    });
    let mut controller = (setup.drive != Drive::Constant).then(|| {
        let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
        let mut controller = GoalController::new(model);
        if setup.drive == Drive::Compensated {
            controller.set_damping_compensation(0.5).unwrap();
        }
        controller
    });
    let goals = [0.3, 0.3].map(|q| JointGoal::within(q, -1e9, 0.0));
    let steps = (duration_secs / setup.dt_secs).round() as usize;
    let second = (1.0 / setup.dt_secs).round() as usize;
    let mut outcome = Outcome {
        finite: true,
        ..Outcome::default()
    };
    let angles = |world: &PhysicsWorld| -> Vec<Real> {
        arm.bodies
            .iter()
            .map(|&b| world.bodies[b].rotation().angle())
            .collect()
    };
    let mut previous = angles(&world);
    for step in 0..steps {
        if let Some(controller) = &mut controller {
            controller.sync(&mut world, &mut muscles).unwrap();
            let output = controller.solve_goals(&goals).unwrap();
            controller.apply(&output, &mut muscles).unwrap();
        }
        muscles.step_world(&mut world).unwrap();
        world.step();
        let now = angles(&world);
        let tension = muscles
            .iter()
            .map(|(_, m)| m.tension())
            .fold(0.0, Real::max);
        outcome.finite &= now.iter().all(|a| a.is_finite()) && tension.is_finite();
        // Angles in [-pi, pi]: a wrap is not motion.
        let rate = now
            .iter()
            .zip(&previous)
            .map(|(a, b)| ((a - b + 3.0 * PI).rem_euclid(2.0 * PI) - PI).abs() / setup.dt_secs)
            .fold(0.0, Real::max);
        if step >= second {
            outcome.rate_after_first = outcome.rate_after_first.max(rate);
            outcome.tension_after_first = outcome.tension_after_first.max(tension);
        }
        if step + second >= steps {
            outcome.rate_last = outcome.rate_last.max(rate);
        }
        previous = now;
    }
    outcome
}

#[test]
fn no_run_of_the_sixty_second_map_blows_up() {
    let mut rows = Vec::new();
    for drive in [Drive::Constant, Drive::Controller, Drive::Compensated] {
        for kind in [JointKind::Impulse, JointKind::Multibody] {
            for strength in [1.0, 100.0, 1000.0] {
                for limb_mass_kg in [0.1, 10.0] {
                    for dt_secs in [1.0 / 30.0, 1.0 / 60.0, 1.0 / 240.0] {
                        for iterations in [1, 8] {
                            let setup = Setup {
                                drive,
                                kind,
                                strength,
                                limb_mass_kg,
                                dt_secs,
                                iterations,
                            };
                            let outcome = run(&setup, 60.0);
                            // The steady tension's bound over any pose, g (Kp l_max + A_max),
                            // l_max = 1.2 m (twice the reach).
                            let (kp, ks) = (7.5 * strength, 13.6 * strength);
                            let bound = ks / (ks + kp) * (kp * 1.2 + strength);
                            rows.push(format!(
                                "| {drive:?} | {kind:?} | x{strength} | {limb_mass_kg} kg | 1/{:.0} s | {iterations} | {:.1e} | {:.1e} | {:.2} |",
                                1.0 / dt_secs,
                                outcome.rate_after_first,
                                outcome.rate_last,
                                outcome.tension_after_first / bound
                            ));
                            let says = format!("{setup:?}: {outcome:?}");
                            assert!(outcome.finite, "{says}");
                            assert!(outcome.rate_after_first <= RATE_BOUND, "{says}");
                            assert!(outcome.tension_after_first <= bound, "{says}");
                        }
                    }
                }
            }
        }
    }
    eprintln!("{}", rows.join("\n"));
}
