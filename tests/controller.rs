//! The goal controller on an arm in the user's own world (gravity, colliders, Rapier's default
//! loop): its static model agrees with the simulated rest, its inverse recovers the activations
//! of a rest, a goal it reaches holds when simulated, and it agrees with the rig's inverse.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;

use common::game::{game_arm_of, mid_window_goals};
use rapier_muscles::analysis::inverse::{inverse, InverseSettings};
use rapier_muscles::analysis::{solve_equilibrium, SolverSettings, Stability};
use rapier_muscles::arm::{preset, ArmBuilder, ArmHandles, JointHandle, JointKind, Rig};
use rapier_muscles::control::{GoalController, GOAL_REST_TOLERANCE_RAD};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::{ArmModel, ModelError};
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::math::{Pose, Rotation};
use rapier_muscles::rapier::prelude::*;

const ACTIVATIONS: [Real; 4] = [240.0, 60.0, 90.0, 180.0];

/// Agreement of a simulated rest with the static model, rad: the multibody rest is exact to
/// rounding in f64; f32 resolves angles to about 1e-7 and rests to about 1e-5.
const ANGLE_TOLERANCE: Real = if cfg!(feature = "f64") { 1e-8 } else { 1e-4 };

/// A 0.96 kg-limb two-link arm on multibody joints, 300x the paper's muscles, under gravity.
fn game_arm() -> (PhysicsWorld, MuscleSet, ArmHandles) {
    game_arm_of(JointKind::Multibody)
}

fn settle(world: &mut PhysicsWorld, muscles: &mut MuscleSet, secs: Real) {
    for _ in 0..(secs * 60.0) as usize {
        muscles.step_world(world).unwrap();
        world.step();
    }
}

/// The arm's model, and its joint angles after 30 s at [`ACTIVATIONS`].
fn model_and_rest(
    world: &mut PhysicsWorld,
    muscles: &mut MuscleSet,
    arm: &ArmHandles,
) -> (ArmModel, Vec<Real>) {
    let model = ArmModel::new(world, muscles, &arm.joints, &arm.muscles).unwrap();
    for (&m, a) in arm.muscles.iter().zip(ACTIVATIONS) {
        muscles.set_activation(m, a).unwrap();
    }
    settle(world, muscles, 30.0);
    let rest = model.joint_angles(world);
    (model, rest)
}

#[test]
fn the_static_model_of_a_world_arm_balances_at_its_simulated_rest() {
    let (mut world, mut muscles, arm) = game_arm();
    let (model, rest) = model_and_rest(&mut world, &mut muscles, &arm);
    let model_state = model.state(&rest, &ACTIVATIONS).unwrap();
    let (torques, stiffness) = (model_state.torques_nm, model_state.stiffness.diagonal());
    // Gravity alone is about 0.96 * 9.81 * 0.6 = 5.7 N m on the base joint.
    let tolerance = if cfg!(feature = "f64") { 1e-9 } else { 1e-3 };
    for t in &torques {
        assert!(t.abs() < tolerance, "{torques:?} at {rest:?}");
    }
    assert!(stiffness.iter().all(|&k| k < -1.0), "{stiffness:?}");
}

#[test]
fn the_static_rest_of_a_world_arm_is_where_it_comes_to_rest_on_both_joint_kinds() {
    // Rapier's default solver (1 internal PGS iteration per substep) leaves impulse joints under
    // load apart (the elbow's anchors by 1.3 mm at 4 substeps) and has their motors see the
    // bodies turning at rest: the motors carry that drift rate and the muscle paths leave the
    // anchors' gap out, so the rest is the static model's at Rapier's default as with 32 PGS
    // iterations (measured: 1.2e-15 rad; 1e-2 before either).
    for (kind, pgs_iterations) in [
        (JointKind::Multibody, 1),
        (JointKind::Impulse, 1),
        (JointKind::Impulse, 32),
    ] {
        let (mut world, mut muscles, arm) = game_arm_of(kind);
        // Awake: Rapier puts the arm to sleep on its slow last approach (4e-4 rad short on
        // impulse joints), which is the sleep's, not the rest's.
        for &body in &arm.bodies {
            *world.bodies[body].activation_mut() = RigidBodyActivation::cannot_sleep();
        }
        world.integration_parameters.num_internal_pgs_iterations = pgs_iterations;
        let (model, simulated) = model_and_rest(&mut world, &mut muscles, &arm);
        let solved = model
            .equilibrium(&ACTIVATIONS, &[0.0, 0.0], &SolverSettings::default())
            .unwrap();
        assert!(
            solved.converged && solved.stability == Stability::Stable,
            "{solved:?}"
        );
        let error = simulated
            .iter()
            .zip(&solved.angles_rad)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, Real::max);
        eprintln!(
            "{kind:?}, {pgs_iterations} PGS: simulated {simulated:?}, solved {:?}, error {error:.1e} rad",
            solved.angles_rad
        );
        assert!(
            error < ANGLE_TOLERANCE,
            "{kind:?}, {pgs_iterations} PGS: {error}"
        );
    }
}

#[test]
fn the_inverse_of_a_rest_gives_back_its_activations_and_holds_when_simulated() {
    let (mut world, mut muscles, arm) = game_arm();
    let (model, rest) = model_and_rest(&mut world, &mut muscles, &arm);
    let model_state = model.state(&rest, &ACTIVATIONS).unwrap();
    let (_, stiffness) = (model_state.torques_nm, model_state.stiffness.diagonal());
    let goals: Vec<(Real, Real)> = rest.iter().copied().zip(stiffness).collect();
    let mut controller = GoalController::new(model);
    let output = controller.solve(&goals).unwrap();
    assert!(output.reachable, "{output:?}");
    let relative = if cfg!(feature = "f64") { 1e-9 } else { 1e-3 };
    for (a, b) in output.activations.iter().zip(ACTIVATIONS) {
        assert!((a - b).abs() < relative * 300.0, "{:?}", output.activations);
    }
    // From another pose: the arm comes back to the goal.
    for (&m, a) in arm.muscles.iter().zip([0.0, 300.0, 300.0, 0.0]) {
        muscles.set_activation(m, a).unwrap();
    }
    settle(&mut world, &mut muscles, 5.0);
    controller.apply(&output, &mut muscles).unwrap();
    settle(&mut world, &mut muscles, 30.0);
    let reached = controller.model().joint_angles(&world);
    for (angle, goal) in reached.iter().zip(&goals) {
        assert!(
            (angle - goal.0).abs() < ANGLE_TOLERANCE,
            "{reached:?} vs {goals:?}"
        );
    }
}

#[test]
fn the_controller_agrees_with_the_rigs_inverse_under_gravity() {
    let mut spec = preset("two-dof").unwrap();
    spec.simulation.gravity = Some([0.3, -1.0]);
    let mut rig = Rig::from_spec(&spec).unwrap();
    let source =
        solve_equilibrium(&mut rig, &[0.6, 0.3, 0.4, 0.5], &SolverSettings::default()).unwrap();
    let goals: Vec<(Real, Real)> = (0..2)
        .map(|j| (source.angles_rad[j], source.stiffness.matrix[j][j]))
        .collect();
    let joints: Vec<JointHandle> = rig
        .joints()
        .iter()
        .map(|j| JointHandle::Multibody(j.handle))
        .collect();
    let model = ArmModel::new(&rig.world, &rig.muscles, &joints, rig.muscle_handles()).unwrap();
    let mut controller = GoalController::new(model);
    let output = controller.solve(&goals).unwrap();
    assert!(output.reachable, "{output:?}");
    let lm = inverse(&rig, &goals, &InverseSettings::default()).unwrap();
    let tolerance = if cfg!(feature = "f64") { 1e-8 } else { 1e-2 };
    for ((a, b), c) in output
        .activations
        .iter()
        .zip(&lm.activations)
        .zip(&source.activations)
    {
        assert!((a - c).abs() < tolerance, "controller {a}, source {c}");
        assert!((a - b).abs() < tolerance, "controller {a}, rig inverse {b}");
    }
}

#[test]
fn an_unreachable_goal_says_so_within_the_bounds_and_bad_goals_are_errors() {
    let (world, muscles, arm) = game_arm();
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let mut controller = GoalController::new(model);
    // Far stiffer than 300x muscles can make.
    let output = controller.solve(&[(0.2, -1e4), (0.1, -1e4)]).unwrap();
    assert!(!output.reachable);
    for &a in &output.activations {
        assert!((0.0..=300.0).contains(&a), "{a}");
    }
    assert_eq!(
        controller.solve(&[(0.2, -10.0)]).unwrap_err(),
        ModelError::WrongCount {
            what: "goals",
            got: 1,
            expected: 2
        }
    );
    assert_eq!(
        controller
            .solve(&[(Real::NAN, -10.0), (0.0, -5.0)])
            .unwrap_err(),
        ModelError::NonFiniteGoal { index: 0 }
    );
}

/// An arm on a dynamic root: refused by `new`, read by `on_moving_root`; turned with its root
/// by an angle, its model puts the limbs where the world has them and gives the torques of the
/// unturned arm under gravity turned back by that angle (the physics in the root's frame).
#[test]
fn an_arm_on_a_moving_root_is_modelled_in_its_roots_frame() {
    let (mut world, muscles, arm) = game_arm_of(JointKind::Impulse);
    world.bodies[arm.base].set_body_type(RigidBodyType::Dynamic, true);
    assert_eq!(
        ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap_err(),
        ModelError::FreeRoot
    );
    let mut model = ArmModel::on_moving_root(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let turn = 0.7;
    let about = Pose::from_parts(Vector::new(0.4, -0.2), Rotation::new(turn));
    for &body in std::iter::once(&arm.base).chain(&arm.bodies) {
        let pose = about * *world.bodies[body].position();
        world.bodies[body].set_position(pose, true);
    }
    model.follow_root(&world).unwrap();
    let angles = model.joint_angles(&world);
    for (pose, &body) in model.child_poses(&angles).iter().zip(&arm.bodies) {
        let actual = world.bodies[body].position();
        assert!((pose.translation - actual.translation).length() < 1e-6 as Real);
        assert!((pose.rotation.angle() - actual.rotation.angle()).abs() < 1e-6 as Real);
    }
    let (mut unturned_world, unturned_muscles, unturned_arm) = game_arm_of(JointKind::Impulse);
    unturned_world.gravity = Rotation::new(-turn) * world.gravity;
    let unturned = ArmModel::new(
        &unturned_world,
        &unturned_muscles,
        &unturned_arm.joints,
        &unturned_arm.muscles,
    )
    .unwrap();
    let pose = [0.3, -0.5];
    let model_state = model.state(&pose, &ACTIVATIONS).unwrap();
    let (torques, stiffness) = (model_state.torques_nm, model_state.stiffness.diagonal());
    let unturned_state = unturned.state(&pose, &ACTIVATIONS).unwrap();
    let (expected_torques, expected_stiffness) = (
        unturned_state.torques_nm,
        unturned_state.stiffness.diagonal(),
    );
    // Sums of a few terms of tens of N m, each rounded to the precision's epsilon (about 2e-5
    // in f32 and 3e-14 in f64; measured 5e-6 and 3e-14).
    let tolerance: Real = if cfg!(feature = "f64") { 1e-12 } else { 2e-5 };
    for j in 0..2 {
        assert!(
            (torques[j] - expected_torques[j]).abs() < tolerance,
            "{torques:?}"
        );
        assert!(
            (stiffness[j] - expected_stiffness[j]).abs() < tolerance,
            "{stiffness:?}"
        );
    }
    world.remove_body(arm.base);
    assert_eq!(
        model.follow_root(&world).unwrap_err(),
        ModelError::MissingRoot
    );
}

/// A rest with every joint pushed into a limit has no free direction: stable, held, no panic.
#[test]
fn a_rest_held_at_every_limit_is_stable_with_no_free_direction() {
    let mut spec = rapier_muscles::arm::one_dof();
    spec.joints[0].limits_rad = [-0.1, 0.1];
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(spec)
        .joint_kind(JointKind::Multibody)
        .build(&mut world, &mut muscles)
        .unwrap();
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let max = model.max_activations();
    let rest = model
        .equilibrium(&[max[0], 0.0], &[0.0], &SolverSettings::default())
        .unwrap();
    assert_eq!(rest.at_limit, vec![true]);
    assert!(rest.converged && rest.stability == Stability::Stable);
    assert_eq!(rest.angles_rad, vec![0.1]);
    // Pushed into the upper limit: a positive static torque there.
    assert!(rest.torques_nm[0] > 0.0);
}

#[test]
fn the_same_goals_on_the_same_arm_get_the_last_answer_and_a_new_gravity_a_new_one() {
    let (mut world, mut muscles, arm) = game_arm_of(JointKind::Impulse);
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let pose = [0.15, -0.3];
    let goals = mid_window_goals(&model, &pose).unwrap();
    let mut controller = GoalController::new(model);
    let first = controller.solve(&goals).unwrap();
    assert!(first.reachable, "{first:?}");
    assert_eq!(controller.solve(&goals).unwrap(), first);
    // The answer is the goals' own: a controller that solves them afresh agrees.
    let mut fresh = GoalController::new(controller.model().clone());
    assert_eq!(fresh.solve(&goals).unwrap(), first);
    // A new gravity in the world, read by sync: a new answer, the one a model read under that
    // gravity gives.
    world.gravity = Vector::new(0.0, -5.0);
    controller.sync(&mut world, &mut muscles).unwrap();
    let lighter = controller.solve(&goals).unwrap();
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let expected = GoalController::new(model).solve(&goals).unwrap();
    for (a, b) in lighter.activations.iter().zip(&expected.activations) {
        assert!((a - b).abs() <= 1e-9 * 300.0, "{lighter:?} vs {expected:?}");
    }
    let moved: Real = lighter
        .activations
        .iter()
        .zip(&first.activations)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, Real::max);
    assert!(
        moved > 1.0,
        "the answer did not follow the gravity: {moved} N"
    );
}

#[test]
fn a_synced_controller_holds_every_stably_held_pose_of_a_grid_on_both_joint_kinds() {
    // The +-1.2 rad grid (7 x 7 poses), goals from the middle of each pose's stiffness window,
    // Rapier's defaults, sleep allowed; 60 s from the zero pose (the slowest pose needs about
    // 40). The arm sleeps within the sync's 1e-5 rad of its goal, give or take a frame of its
    // last approach (measured: 1.1e-5 rad at worst, both joint kinds, f64 and f32).
    for kind in [JointKind::Impulse, JointKind::Multibody] {
        let (mut held, mut worst): (usize, Real) = (0, 0.0);
        for i in 0..7 {
            for k in 0..7 {
                let pose = [-1.2 + 0.4 * i as Real, -1.2 + 0.4 * k as Real];
                let (mut world, mut muscles, arm) = game_arm_of(kind);
                let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
                let Some(goals) = mid_window_goals(&model, &pose) else {
                    continue;
                };
                let mut controller = GoalController::new(model);
                for _ in 0..60 * 60 {
                    controller.sync(&mut world, &mut muscles).unwrap();
                    let output = controller.solve(&goals).unwrap();
                    controller.apply(&output, &mut muscles).unwrap();
                    muscles.step_world(&mut world).unwrap();
                    world.step();
                }
                let angles = controller.model().joint_angles(&world);
                let error = (0..2)
                    .map(|j| (angles[j] - pose[j]).abs())
                    .fold(0.0, Real::max);
                worst = worst.max(error);
                held += 1;
            }
        }
        eprintln!("{kind:?}: {held} poses held stably, worst error {worst:.1e} rad");
        assert_eq!(held, 26, "{kind:?}: the window's stably held poses");
        assert!(
            worst <= 2.0 * GOAL_REST_TOLERANCE_RAD,
            "{kind:?}: {worst} rad"
        );
    }
}
