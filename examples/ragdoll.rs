//! Game arms that hold a pose and follow a moving goal: three two-link arms on impulse revolute
//! joints (how Rapier ragdolls are built), cuboid colliders, gravity, a ground, Rapier's default
//! loop (dt 1/60 s, 4 solver iterations), muscles 300x the paper's. Each frame a goal controller
//! turns the wanted angle and stiffness of each joint into activations.
//!
//! The controller's static model is the world's: the arms rest at their goals with no loop of
//! the example's own (impulse joints included: see `rapier_muscles::actuation` on their motors).
//! The controller's `sync` keeps each arm awake until it is within 1e-5 rad of its goal
//! (`GOAL_REST_TOLERANCE_RAD`); there it sleeps. Prints the tracking error each second and exits
//! with status 1 if the error at rest is not below 1e-5 rad.
//!
//! `cargo run --release --example ragdoll`
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
use rapier_muscles::control::GoalController;
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;
use std::process::ExitCode;

/// The wanted (angle, stiffness) per joint at time `t` for arm `i`: held, then swaying, then
/// held again.
fn goals(t: Real, i: usize) -> [(Real, Real); 2] {
    let sway = if (5.0..15.0).contains(&t) {
        // Two whole periods, so the goal comes back to the held pose smoothly.
        0.25 * (std::f64::consts::TAU as Real * (t - 5.0) / 5.0).sin()
    } else {
        0.0
    };
    let offset = 0.1 * i as Real;
    [(0.1 + offset + sway, -20.0), (-0.3 - sway, -16.0)]
}

fn main() -> ExitCode {
    let mut world = PhysicsWorld::new();
    let ground = world.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(0.0, -1.2)));
    world.insert_collider(ColliderBuilder::cuboid(20.0, 0.1), Some(ground));
    let mut muscles = MuscleSet::new();
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = 0.96;
    }
    let mut players = Vec::new();
    for i in 0..3 {
        let arm = ArmBuilder::new(spec.clone())
            .joint_kind(JointKind::Impulse)
            .strength(300.0)
            .origin(Vector::new(1.5 * i as Real, 0.0))
            .build(&mut world, &mut muscles)
            .expect("the preset arm builds");
        let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles)
            .expect("the arm is a chain from a fixed body");
        players.push(GoalController::new(model));
    }
    let dt = world.integration_parameters.dt;
    let frames = (30.0 / dt).round() as usize;
    let mut worst_at_rest: Real = 0.0;
    println!("  t (s)   largest |angle - goal| (rad)   reachable");
    for frame in 0..frames {
        let t = frame as Real * dt;
        let mut error: Real = 0.0;
        let mut all_reachable = true;
        for (i, controller) in players.iter_mut().enumerate() {
            let wanted = goals(t, i);
            // The world's gravity, and what is left of the arm if a limb was despawned.
            controller
                .sync(&mut world, &mut muscles)
                .expect("the arm's root stays");
            let angles = controller.model().joint_angles(&world);
            for j in 0..2 {
                error = error.max((wanted[j].0 - angles[j]).abs());
            }
            let output = controller.solve(&wanted).expect("two finite goals");
            all_reachable &= output.reachable;
            controller
                .apply(&output, &mut muscles)
                .expect("activations within bounds");
        }
        if let Err(error) = muscles.step_world(&mut world) {
            eprintln!("muscle step failed: {error}");
            return ExitCode::FAILURE;
        }
        world.step();
        if t >= 29.0 {
            worst_at_rest = worst_at_rest.max(error);
        }
        if frame % 60 == 0 {
            println!("{t:7.1}   {error:28.2e}   {all_reachable}");
        }
    }
    println!("largest error over the last second, at rest: {worst_at_rest:.2e} rad");
    if worst_at_rest < 1e-5 {
        ExitCode::SUCCESS
    } else {
        eprintln!("the arms did not hold their goals to 1e-5 rad");
        ExitCode::FAILURE
    }
}
