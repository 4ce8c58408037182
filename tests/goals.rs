//! The goal kinds of the controller (a stiffness, a range, the stiffest, the most compliant, a
//! fraction of the window, weights) and its nearest reachable goal, on game arms under gravity in either muscle model:
//! checked against the stiffness window's exact vertex enumeration, against other activations
//! that hold the same pose, and against the simulated rest.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;

use common::game::game_arm_of;
use rapier_muscles::arm::{
    one_dof, two_dof, two_dof_biarticular, ArmBuilder, ArmHandles, ArmSpec, JointKind,
};
use rapier_muscles::control::{GoalController, JointGoal, Reach, StiffnessGoal};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::{ArmModel, ModelError};
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

/// Relative agreement of two solves of the same linear equations: rounding in f64; f32's
/// equations resolve to about 1e-4 of their scale.
const RELATIVE: Real = if cfg!(feature = "f64") { 1e-9 } else { 2e-3 };

/// `spec` as a game arm: 1 kg limbs under gravity on multibody joints; linear muscles 300x
/// the paper's, or MuJoCo muscles of 300 N over `[0.65, 0.95]`.
fn arm_of(spec: ArmSpec, mujoco: bool) -> (PhysicsWorld, MuscleSet, ArmHandles) {
    arm_weighing(spec, mujoco, 1.0)
}

/// [`arm_of`] with limbs of `mass_kg`.
fn arm_weighing(
    spec: ArmSpec,
    mujoco: bool,
    mass_kg: Real,
) -> (PhysicsWorld, MuscleSet, ArmHandles) {
    let mut spec = if mujoco {
        spec.with_mujoco_muscles(300.0, [0.65, 0.95])
    } else {
        spec
    };
    for body in &mut spec.bodies {
        body.mass_kg = mass_kg;
    }
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -9.81);
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(spec)
        .joint_kind(JointKind::Multibody)
        .strength(if mujoco { 1.0 } else { 300.0 })
        .build(&mut world, &mut muscles)
        .unwrap();
    for &body in &arm.bodies {
        *world.bodies[body].activation_mut() = RigidBodyActivation::cannot_sleep();
    }
    (world, muscles, arm)
}

fn controller_of(world: &PhysicsWorld, muscles: &MuscleSet, arm: &ArmHandles) -> GoalController {
    GoalController::new(ArmModel::new(world, muscles, &arm.joints, &arm.muscles).unwrap())
}

/// Holds `activations` for `secs` and returns the joint angles.
fn rest_with(
    world: &mut PhysicsWorld,
    muscles: &mut MuscleSet,
    controller: &GoalController,
    activations: &[Real],
    secs: Real,
) -> Vec<Real> {
    for (&m, &a) in controller.model().muscle_handles().iter().zip(activations) {
        muscles.set_activation(m, a).unwrap();
    }
    for _ in 0..(secs * 60.0) as usize {
        muscles.step_world(world).unwrap();
        world.step();
    }
    controller.model().joint_angles(world)
}

fn near(a: Real, b: Real, scale: Real) -> bool {
    (a - b).abs() <= RELATIVE * scale.abs().max(1.0)
}

#[test]
fn the_stiffest_the_most_compliant_and_a_fraction_between_come_from_the_window_in_either_model() {
    for mujoco in [false, true] {
        let (world, muscles, arm) = arm_of(one_dof(), mujoco);
        let mut controller = controller_of(&world, &muscles, &arm);
        let mut checked = 0;
        for step in -6..=6 {
            // Off 0 rad, where both muscles are at their rest length: a kink in the stiffness.
            let angle = 0.2 * step as Real + 0.05;
            let window = controller.reachable(&[angle]).unwrap();
            let Some([stiffest, softest]) = window.stiffness[0] else {
                continue;
            };
            for (goal, end) in [
                (JointGoal::stiffest(angle), stiffest),
                (JointGoal::most_compliant(angle), softest),
                (JointGoal::window_fraction(angle, 1.0), stiffest),
                (JointGoal::window_fraction(angle, 0.0), softest),
            ] {
                let output = controller.solve_goals(&[goal]).unwrap();
                let held = output.held[0];
                assert!(output.reachable, "{mujoco} {angle}: {output:?}");
                assert_eq!(held.reach, Reach::Met);
                assert_eq!(held.angle_rad, angle);
                assert!(
                    near(held.stiffness_nm_per_rad, end, stiffest),
                    "{mujoco} {angle}: {} against the window's {end}",
                    held.stiffness_nm_per_rad
                );
            }
            // Between the ends, the exact goal at that fraction of the held ranges, gaps
            // skipped: a stiffness the muscles hold.
            for fraction in [0.1, 0.25, 0.6, 0.9] {
                let k = window.at_fraction(0, fraction).unwrap();
                // `fraction_of` is its inverse: back to the same stiffness, to rounding.
                let back = window.fraction_of(0, k).unwrap();
                let again = window.at_fraction(0, back).unwrap();
                assert!(
                    (again - k).abs() <= 8.0 * Real::EPSILON * k.abs(),
                    "{fraction} -> {k} -> {back} -> {again}"
                );
                let by_fraction = controller
                    .solve_goals(&[JointGoal::window_fraction(angle, fraction)])
                    .unwrap();
                let by_value = controller
                    .solve_goals(&[JointGoal::exact(angle, k)])
                    .unwrap();
                assert_eq!(by_fraction, by_value, "{mujoco} {angle} {fraction}");
                assert_eq!(
                    by_fraction.held[0].reach,
                    Reach::Met,
                    "{mujoco} {angle} {fraction}"
                );
            }
            checked += 1;
        }
        // The 1DOF arm under gravity holds most of its range stably.
        assert!(checked >= 7, "mujoco {mujoco}: {checked} of 13 angles held");
    }
}

/// The window's ranges are what the controller holds: inside each range an exact goal is met;
/// in a gap between two (a muscle's slack threshold: the linear 1DOF arm at -0.15 rad holds
/// -25.2 to -15.1 N m/rad with both muscles taut and -11.2 with one slack) it is not, and the
/// nearer end of the gap is held instead.
#[test]
fn the_windows_ranges_and_gaps_are_what_the_controller_holds() {
    let mut gaps = 0;
    for mujoco in [false, true] {
        let (world, muscles, arm) = arm_of(one_dof(), mujoco);
        let mut controller = controller_of(&world, &muscles, &arm);
        for step in -12..=12 {
            let angle = 0.1 * step as Real + 0.05;
            let window = controller.reachable(&[angle]).unwrap();
            let ranges = &window.ranges[0];
            if let Some([stiffest, softest]) = window.stiffness[0] {
                assert_eq!(
                    [ranges[0][0], ranges[ranges.len() - 1][1]],
                    [stiffest, softest]
                );
            }
            let solve = |controller: &mut GoalController, k: Real| {
                controller
                    .solve_goals(&[JointGoal::exact(angle, k)])
                    .unwrap()
                    .held[0]
            };
            for &[low, high] in ranges {
                assert!(low <= high, "{mujoco} {angle}: {ranges:?}");
                let held = solve(&mut controller, 0.5 * (low + high));
                assert_eq!(held.reach, Reach::Met, "{mujoco} {angle}: {ranges:?}");
            }
            for pair in ranges.windows(2) {
                let ([_, end], [start, _]) = (pair[0], pair[1]);
                assert!(end < start, "{mujoco} {angle}: {ranges:?}");
                // A quarter into the gap from each side: that side's end is held.
                for (k, nearer) in [
                    (0.75 * end + 0.25 * start, end),
                    (0.25 * end + 0.75 * start, start),
                ] {
                    let held = solve(&mut controller, k);
                    assert_eq!(
                        held.reach,
                        Reach::StiffnessMoved,
                        "{mujoco} {angle} {k}: {ranges:?}"
                    );
                    assert!(
                        near(held.stiffness_nm_per_rad, nearer, end),
                        "{mujoco} {angle} {k}: held {} against {nearer}",
                        held.stiffness_nm_per_rad
                    );
                }
                gaps += 1;
            }
        }
    }
    assert!(gaps >= 1, "no gap over the sweep");
    eprintln!("{gaps} gaps");
}

#[test]
fn a_stiffness_out_of_reach_gets_the_windows_nearest_end_and_the_arm_rests_at_its_goal() {
    for mujoco in [false, true] {
        let (mut world, mut muscles, arm) = arm_of(one_dof(), mujoco);
        let mut controller = controller_of(&world, &muscles, &arm);
        let angle = 0.3;
        let [stiffest, softest] = controller.reachable(&[angle]).unwrap().stiffness[0].unwrap();
        for (wanted, end) in [(2.0 * stiffest, stiffest), (0.5 * softest, softest)] {
            let output = controller
                .solve_goals(&[JointGoal::exact(angle, wanted)])
                .unwrap();
            let held = output.held[0];
            assert!(!output.reachable);
            assert_eq!(held.reach, Reach::StiffnessMoved, "{output:?}");
            assert!(near(held.stiffness_nm_per_rad, end, stiffest), "{held:?}");
            assert!(near(output.torque_residual_nm, 0.0, 1.0), "{output:?}");
            assert!(near(
                output.stiffness_residual_nm_per_rad,
                (wanted - end).abs(),
                stiffest
            ));
            let rested = rest_with(
                &mut world,
                &mut muscles,
                &controller,
                &output.activations,
                20.0,
            );
            let tolerance = if cfg!(feature = "f64") { 1e-8 } else { 1e-4 };
            assert!(
                (rested[0] - angle).abs() < tolerance,
                "{mujoco}: rests at {rested:?}"
            );
        }
    }
}

#[test]
fn a_stiffness_range_gets_the_least_activation_that_holds_the_pose_inside_it() {
    let (world, muscles, arm) = game_arm_of(JointKind::Multibody);
    let mut controller = controller_of(&world, &muscles, &arm);
    let pose = [-0.4, 0.4];
    let window = controller.reachable(&pose).unwrap();
    let ranges: Vec<[Real; 2]> = window.stiffness.iter().map(|r| r.unwrap()).collect();
    let goals: Vec<JointGoal> = (0..2)
        .map(|j| JointGoal::within(pose[j], ranges[j][0], ranges[j][1]))
        .collect();
    let output = controller.solve_goals(&goals).unwrap();
    assert!(output.reachable, "{output:?}");
    let norm = |a: &[Real]| a.iter().map(|x| x * x).sum::<Real>().sqrt();
    let least = norm(&output.activations);
    // Every exact goal inside the window that the muscles reach holds the same pose with at
    // least as much activation.
    let mut compared = 0;
    for i in 0..=4 {
        for k in 0..=4 {
            let at =
                |j: usize, t: usize| ranges[j][0] + (ranges[j][1] - ranges[j][0]) * t as Real / 4.0;
            let exact = controller
                .solve(&[(pose[0], at(0, i)), (pose[1], at(1, k))])
                .unwrap();
            if exact.reachable {
                compared += 1;
                let other = norm(&exact.activations);
                assert!(least <= other * (1.0 + RELATIVE), "{least} > {other}");
            }
        }
    }
    assert!(compared >= 5, "{compared} exact goals reached");
    // A range at the window's compliant end holds its stiffness at the range's stiff end.
    let [stiffest, softest] = ranges[0];
    let narrow = [
        JointGoal::within(pose[0], stiffest, 0.5 * (stiffest + softest)),
        goals[1],
    ];
    let output = controller.solve_goals(&narrow).unwrap();
    for (j, held) in output.held.iter().enumerate() {
        assert_eq!(held.reach, Reach::Met, "{j}: {output:?}");
    }
    let k = output.held[0].stiffness_nm_per_rad;
    assert!(
        k >= stiffest - RELATIVE * stiffest.abs()
            && k <= 0.5 * (stiffest + softest) * (1.0 - RELATIVE),
        "{k} outside [{stiffest}, {}]",
        0.5 * (stiffest + softest)
    );
}

#[test]
fn a_heavier_weight_holds_its_joint_nearer_its_goal() {
    // Monoarticular muscles set each joint's stiffness apart: the biarticular pair couples them.
    let (world, muscles, arm) = arm_of(two_dof_biarticular(), false);
    let mut controller = controller_of(&world, &muscles, &arm);
    // Per joint: each stiffness's error from a goal beyond the window, for weights.
    let error = |controller: &mut GoalController,
                 pose: [Real; 2],
                 wanted: [Real; 2],
                 weights: [Real; 2]|
     -> [Real; 2] {
        let goals: Vec<JointGoal> = (0..2)
            .map(|j| JointGoal::exact(pose[j], wanted[j]).weighted(weights[j]))
            .collect();
        let output = controller.solve_goals(&goals).unwrap();
        assert!(
            output.held.iter().all(|h| h.reach == Reach::StiffnessMoved),
            "{output:?}"
        );
        [0, 1].map(|j| (output.held[j].stiffness_nm_per_rad - wanted[j]).abs())
    };
    let mut competing = 0;
    for pose in [
        [-0.4, 0.4],
        [-0.8, 0.8],
        [0.2, 0.4],
        [-0.4, 0.2],
        [-0.8, 0.4],
    ] {
        let window = controller.reachable(&pose).unwrap();
        let Some(ranges) = window.stiffness.iter().copied().collect::<Option<Vec<_>>>() else {
            continue;
        };
        // Each joint stiffer, or more compliant, than the muscles make it.
        for (base, outer) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let beyond = |[stiffest, softest]: [Real; 2], end: usize| {
                if end == 0 {
                    2.0 * stiffest
                } else {
                    0.5 * softest
                }
            };
            let wanted = [beyond(ranges[0], base), beyond(ranges[1], outer)];
            let even = error(&mut controller, pose, wanted, [1.0, 1.0]);
            let heavy_base = error(&mut controller, pose, wanted, [10.0, 1.0]);
            let heavy_outer = error(&mut controller, pose, wanted, [1.0, 10.0]);
            let moved = (heavy_base[0] - heavy_outer[0]).abs() > 1e-6 * even[0];
            if !moved {
                continue; // both ends reachable together: the weights have nothing to share
            }
            competing += 1;
            let says = format!("{pose:?} {wanted:?}: {heavy_base:?} {even:?} {heavy_outer:?}");
            // Rounding of the same answer found twice.
            let le = |a: Real, b: Real| a <= b + RELATIVE * b.abs();
            assert!(
                le(heavy_base[0], even[0]) && le(even[0], heavy_outer[0]),
                "{says}"
            );
            assert!(
                le(heavy_outer[1], even[1]) && le(even[1], heavy_base[1]),
                "{says}"
            );
            assert!(heavy_base[0] < heavy_outer[0], "{says}");
        }
    }
    assert!(competing >= 2, "{competing} goals with competing joints");
}

#[test]
fn an_angle_the_muscles_cannot_hold_gets_a_pose_they_hold_and_the_arm_rests_there() {
    // MuJoCo's 300 N muscles lift 1 kg limbs anywhere: 3 kg ones not.
    for (mujoco, mass_kg) in [(false, 1.0), (true, 3.0)] {
        let (mut world, mut muscles, arm) = arm_weighing(two_dof(), mujoco, mass_kg);
        let mut controller = controller_of(&world, &muscles, &arm);
        // The base raised far: gravity's torque there is beyond the flexors.
        let goal = [1.4, 0.0];
        assert!(!controller.reachable(&goal).unwrap().balanced, "{mujoco}");
        let goals = [JointGoal::stiffest(goal[0]), JointGoal::stiffest(goal[1])];
        let output = controller.solve_goals(&goals).unwrap();
        assert!(!output.reachable);
        let pose: Vec<Real> = output.held.iter().map(|h| h.angle_rad).collect();
        for held in &output.held {
            assert_eq!(held.reach, Reach::AngleMoved, "{mujoco}: {output:?}");
        }
        // The held pose is held stably, by the static model and in the world.
        assert!(
            controller.reachable(&pose).unwrap().held_stably(),
            "{pose:?}"
        );
        let rested = rest_with(
            &mut world,
            &mut muscles,
            &controller,
            &output.activations,
            30.0,
        );
        for j in 0..2 {
            assert!(
                (rested[j] - pose[j]).abs() < 1e-3,
                "{mujoco}: rests at {rested:?}, held {pose:?}"
            );
        }
    }
}

#[test]
fn goals_that_cannot_be_asked_for_are_errors_that_say_what_to_give() {
    let (world, muscles, arm) = game_arm_of(JointKind::Impulse);
    let mut controller = controller_of(&world, &muscles, &arm);
    let good = JointGoal::exact(0.0, -10.0);
    for fraction in [-0.1, 1.0, Real::NAN] {
        let error = controller.set_damping_compensation(fraction).unwrap_err();
        assert_eq!(
            error.to_string(),
            format!("the damping compensation is {fraction}: give a fraction in [0, 1) of the muscles' damping to cancel (0 cancels none)")
        );
    }
    assert_eq!(controller.damping_compensation(), 0.0);
    let error = controller
        .solve_goals(&[good, good.weighted(-1.0)])
        .unwrap_err();
    assert!(matches!(error, ModelError::InvalidGoal { index: 1, .. }));
    assert_eq!(
        error.to_string(),
        "goal 1: its weight is -1: give a finite weight >= 0"
    );
    let error = controller
        .solve_goals(&[JointGoal::within(0.0, -1.0, -2.0), good])
        .unwrap_err();
    assert_eq!(
        error.to_string(),
        "goal 0: its stiffness range [-1, -2] N m/rad is empty: give low <= high"
    );
    assert_eq!(
        controller
            .solve_goals(&[good, good.weighted(Real::NAN)])
            .unwrap_err(),
        ModelError::InvalidGoal {
            index: 1,
            reason: "its weight is NaN: give a finite weight >= 0".into()
        }
    );
    let nan = JointGoal {
        stiffness: StiffnessGoal::Within([Real::NAN, 0.0]),
        ..good
    };
    assert_eq!(
        controller.solve_goals(&[good, nan]).unwrap_err(),
        ModelError::NonFiniteGoal { index: 1 }
    );
    let error = controller
        .solve_goals(&[good, JointGoal::window_fraction(0.0, 1.5)])
        .unwrap_err();
    assert_eq!(
        error.to_string(),
        "goal 1: its window fraction is 1.5: give 0 (the most compliant) to 1 (the stiffest)"
    );
    assert_eq!(
        controller
            .solve_goals(&[JointGoal::window_fraction(0.0, Real::NAN), good])
            .unwrap_err(),
        ModelError::NonFiniteGoal { index: 0 }
    );
}
