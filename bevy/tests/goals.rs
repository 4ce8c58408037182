//! Arms of entities spawned from the core's `ArmBuilder` and held at goals by `ArmGoals`: they
//! move as the same arms in plain Rapier with the core's controller, and reach their goals.

use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
use rapier_muscles::control::{GoalController, JointGoal};
use rapier_muscles::math::Vector;
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude as rp;
use rapier_muscles_bevy::{spawn_arm, ArmGoals, EntityArm, MusclePlugin, MuscleTension};

const DT: f32 = 1.0 / 60.0;
/// Shoulder and elbow angles, rad, each held as stiff as the muscles allow.
const GOALS: [f32; 2] = [0.3, -0.2];

fn goals() -> Vec<JointGoal> {
    GOALS
        .iter()
        .map(|&angle| JointGoal::stiffest(angle))
        .collect()
}

fn builder(kind: JointKind, origin_x: f32) -> ArmBuilder {
    ArmBuilder::new(two_dof())
        .joint_kind(kind)
        .origin(Vector::new(origin_x, 0.0))
}

fn app() -> App {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        TransformPlugin,
        RapierPhysicsPlugin::<NoUserData>::default(),
        MusclePlugin::default(),
    ));
    app.insert_resource(TimestepMode::Fixed {
        dt: DT,
        substeps: 1,
    });
    app
}

/// Spawns one arm per builder, each with the goals and `damping_compensation`.
fn spawn_arms(app: &mut App, builders: &[ArmBuilder], damping_compensation: f32) -> Vec<EntityArm> {
    let world = app.world_mut();
    let mut arms = Vec::new();
    let mut commands = world.commands();
    for builder in builders {
        let arm = spawn_arm(&mut commands, builder).unwrap();
        commands.spawn(
            ArmGoals::new(arm.clone(), goals()).with_damping_compensation(damping_compensation),
        );
        arms.push(arm);
    }
    world.flush();
    arms
}

/// The joint angles of an arm of entities (child body angle less parent's), rad.
fn entity_angles(app: &mut App, arm: &EntityArm) -> Vec<f32> {
    let world = app.world_mut();
    let handle = |e: Entity| world.get::<RapierRigidBodyHandle>(e).unwrap().0;
    let chain: Vec<_> = std::iter::once(arm.base)
        .chain(arm.bodies.iter().copied())
        .map(handle)
        .collect();
    let mut sets = world.query_filtered::<&RapierRigidBodySet, With<DefaultRapierContext>>();
    let bodies = &sets.single(world).unwrap().bodies;
    let angle = |h: rp::RigidBodyHandle| bodies[h].rotation().angle();
    chain
        .windows(2)
        .map(|pair| angle(pair[1]) - angle(pair[0]))
        .collect()
}

/// With and without damping compensation (the controller's, set from `ArmGoals`).
#[test]
fn an_entity_arm_at_goals_moves_as_the_plain_arm_with_the_core_controller() {
    for compensation in [0.0, 0.5] {
        moves_as_the_plain_arm(compensation);
    }
}

fn moves_as_the_plain_arm(compensation: f32) {
    let mut app = app();
    let arm = spawn_arms(
        &mut app,
        &[builder(JointKind::Multibody, 0.0)],
        compensation,
    )
    .remove(0);

    let mut world = rp::PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -9.81);
    world.integration_parameters.dt = DT;
    let mut muscles = MuscleSet::new();
    let plain = builder(JointKind::Multibody, 0.0)
        .build(&mut world, &mut muscles)
        .unwrap();
    let model = ArmModel::new(&world, &muscles, &plain.joints, &plain.muscles).unwrap();
    let mut controller = GoalController::new(model);
    controller.set_damping_compensation(compensation).unwrap();

    let mut largest_gap: f32 = 0.0;
    for _ in 0..900 {
        app.update();
        controller.sync(&mut world, &mut muscles).unwrap();
        let output = controller.solve_goals(&goals()).unwrap();
        assert!(output.reachable);
        controller.apply(&output, &mut muscles).unwrap();
        muscles.step_world(&mut world).unwrap();
        world.step();
        let plain_angles = controller.model().joint_angles(&world);
        for (a, b) in entity_angles(&mut app, &arm).iter().zip(&plain_angles) {
            largest_gap = largest_gap.max((a - b).abs());
        }
    }
    assert!(
        largest_gap < 1e-5,
        "the entity arm is {largest_gap} rad off the plain arm"
    );
    // On multibody joints the arm holds its goals (the core's game tests: 3e-6 rad).
    for (angle, goal) in entity_angles(&mut app, &arm).iter().zip(GOALS) {
        assert!(
            (angle - goal).abs() < 1e-4,
            "at {angle} rad for a goal of {goal} rad"
        );
    }
}

#[test]
fn a_hundred_arms_of_entities_hold_their_goals() {
    let mut app = app();
    let builders: Vec<_> = (0..100)
        .map(|i| builder(JointKind::Impulse, i as f32))
        .collect();
    let arms = spawn_arms(&mut app, &builders, 0.0);
    for _ in 0..300 {
        app.update();
    }
    let world = app.world_mut();
    let mut goals = world.query::<&ArmGoals>();
    for arm_goals in goals.iter(world) {
        let output = arm_goals.last().unwrap().as_ref().unwrap();
        assert!(output.reachable);
    }
    for arm in &arms {
        let angles = entity_angles(&mut app, arm);
        for (angle, goal) in angles.iter().zip(GOALS) {
            // Impulse joints without the tracking issue's correction: the core's figure for
            // this arm is a few 1e-2 rad at most.
            assert!(
                (angle - goal).abs() < 0.05,
                "at {angle} rad for a goal of {goal} rad"
            );
        }
        for &muscle in &arm.muscles {
            let tension = app.world().get::<MuscleTension>(muscle).unwrap().0;
            assert!(tension.is_finite() && tension >= 0.0, "{tension}");
        }
    }
}

#[test]
fn a_damping_compensation_out_of_range_is_the_arms_error() {
    let mut app = app();
    spawn_arms(&mut app, &[builder(JointKind::Impulse, 0.0)], 1.5);
    app.update();
    app.update();
    let world = app.world_mut();
    let mut goals = world.query::<&ArmGoals>();
    let arm_goals = goals.single(world).unwrap();
    let Some(Err(error)) = arm_goals.last() else {
        panic!("no error: {:?}", arm_goals.last().map(|r| r.is_ok()));
    };
    assert!(
        error
            .to_string()
            .starts_with("the damping compensation is 1.5"),
        "{error}"
    );
}

#[test]
fn the_stable_search_set_on_the_goals_reaches_the_controller() {
    let mut app = app();
    spawn_arms(&mut app, &[builder(JointKind::Impulse, 0.0)], 0.0);
    app.update();
    let searching = |app: &mut App| {
        let world = app.world_mut();
        let mut goals = world.query::<&ArmGoals>();
        let arm_goals = goals.single(world).unwrap();
        arm_goals.controller().unwrap().stable_search()
    };
    assert!(!searching(&mut app));
    {
        let world = app.world_mut();
        let mut goals = world.query::<&mut ArmGoals>();
        goals.single_mut(world).unwrap().stable_search = true;
    }
    app.update();
    assert!(searching(&mut app));
}
