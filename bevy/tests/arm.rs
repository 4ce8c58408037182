//! A one-joint arm of entities held by two muscles, headless: it moves as the same world stepped
//! through plain Rapier does (in every timestep mode, substeps included), rests where the core's
//! static model says, and loses its muscles with its forearm as the policy says.

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier2d::prelude::*;
use rapier_muscles::analysis::SolverSettings;
use rapier_muscles::arm::JointHandle;
use rapier_muscles::math::Vector;
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::{MissingBodyPolicy, MuscleBuilder, MuscleHandle, MuscleSet};
use rapier_muscles::rapier::prelude as rp;
use rapier_muscles_bevy::{
    Muscle, MuscleActivation, MuscleFault, MusclePlugin, MuscleTension, MuscleWorld,
    RapierMuscleHandle,
};
use std::time::Duration;

const DT: f32 = 1.0 / 60.0;
const HALF_LENGTH: f32 = 0.15;
const STRENGTH: f32 = 20.0;
const ACTIVATIONS: [f32; 2] = [4.0, 1.0];
/// Where each muscle runs: a point on the ground, a point on the forearm (local, m).
const PATHS: [([f32; 2], [f32; 2]); 2] =
    [([0.0, 0.05], [-0.05, 0.0]), ([0.0, -0.05], [-0.05, 0.0])];

struct EntityArm {
    app: App,
    forearm: Entity,
    muscles: [Entity; 2],
}

/// How the forearm hangs on the ground, whether it feels gravity, and how bevy_rapier steps.
#[derive(Clone, Copy, Debug)]
struct Setup {
    multibody: bool,
    gravity: f32,
    mode: Mode,
}

/// bevy_rapier's timestep mode, each frame 1/60 s long unless said otherwise.
#[derive(Clone, Copy, Debug)]
enum Mode {
    /// Fixed steps of 1/60 s, each in `substeps` pipeline steps.
    Fixed { substeps: usize },
    /// Variable steps, the frame's time.
    Variable,
    /// Interpolated steps of 1/60 s under frames of 1/50 s: one pipeline step in most frames,
    /// two in every fifth or so.
    Interpolated,
}

impl Mode {
    /// bevy_rapier's mode, and the frame time.
    fn timestep(self) -> (TimestepMode, f32) {
        match self {
            Mode::Fixed { substeps } => (TimestepMode::Fixed { dt: DT, substeps }, DT),
            Mode::Variable => (
                TimestepMode::Variable {
                    max_dt: 1.0,
                    time_scale: 1.0,
                    substeps: 1,
                },
                DT,
            ),
            Mode::Interpolated => (
                TimestepMode::Interpolated {
                    dt: DT,
                    time_scale: 1.0,
                    substeps: 1,
                },
                1.0 / 50.0,
            ),
        }
    }
}

const ONE_STEP: Mode = Mode::Fixed { substeps: 1 };

const IMPULSE_UNDER_GRAVITY: Setup = Setup {
    multibody: false,
    gravity: -9.81,
    mode: ONE_STEP,
};

fn entity_arm(policy: MissingBodyPolicy, setup: Setup) -> EntityArm {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        TransformPlugin,
        RapierPhysicsPlugin::<NoUserData>::default(),
        MusclePlugin::default().missing_body_policy(policy),
    ));
    let (mode, frame_secs) = setup.mode.timestep();
    app.insert_resource(mode);
    app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f32(
        frame_secs,
    )));
    // A first frame makes the default context, with no bodies yet; then its gravity is set.
    app.update();
    let world = app.world_mut();
    let mut configs =
        world.query_filtered::<&mut RapierConfiguration, With<DefaultRapierContext>>();
    configs.single_mut(world).unwrap().gravity = Vec2::new(0.0, setup.gravity);
    let ground = world.spawn((RigidBody::Fixed, Transform::default())).id();
    let hinge = RevoluteJointBuilder::new()
        .local_anchor1(Vec2::ZERO)
        .local_anchor2(Vec2::new(-HALF_LENGTH, 0.0))
        .limits([-1.5, 1.5]);
    let mut forearm = world.spawn((
        RigidBody::Dynamic,
        Transform::from_xyz(HALF_LENGTH, 0.0, 0.0),
        Collider::cuboid(HALF_LENGTH, 0.02),
    ));
    if setup.multibody {
        forearm.insert(MultibodyJoint::new(ground, hinge.into()));
    } else {
        forearm.insert(ImpulseJoint::new(ground, hinge));
    }
    let forearm = forearm.id();
    let muscles = [0, 1].map(|i| {
        let (on_ground, on_forearm) = PATHS[i];
        let muscle = Muscle::new(["flexor", "extensor"][i])
            .attach(ground, Vec2::from(on_ground))
            .attach(forearm, Vec2::from(on_forearm))
            .strength(STRENGTH);
        world.spawn((muscle, MuscleActivation(ACTIVATIONS[i]))).id()
    });
    EntityArm {
        app,
        forearm,
        muscles,
    }
}

/// The forearm's angle in bevy_rapier's body set, rad.
fn entity_angle(arm: &mut EntityArm) -> f32 {
    let world = arm.app.world_mut();
    let handle = world.get::<RapierRigidBodyHandle>(arm.forearm).unwrap().0;
    let mut sets = world.query_filtered::<&RapierRigidBodySet, With<DefaultRapierContext>>();
    sets.single(world).unwrap().bodies[handle]
        .rotation()
        .angle()
}

/// The same arm in a plain Rapier world with the core's muscle set.
struct PlainArm {
    world: rp::PhysicsWorld,
    muscles: MuscleSet,
    forearm: rp::RigidBodyHandle,
    joint: JointHandle,
    handles: Vec<MuscleHandle>,
}

fn plain_arm(setup: Setup) -> PlainArm {
    let mut world = rp::PhysicsWorld::new();
    world.gravity = Vector::new(0.0, setup.gravity);
    world.integration_parameters.dt = DT;
    let ground = world.bodies.insert(rp::RigidBodyBuilder::fixed());
    let forearm = world
        .bodies
        .insert(rp::RigidBodyBuilder::dynamic().translation(Vector::new(HALF_LENGTH, 0.0)));
    world.colliders.insert_with_parent(
        rp::ColliderBuilder::cuboid(HALF_LENGTH, 0.02),
        forearm,
        &mut world.bodies,
    );
    let hinge = rp::RevoluteJointBuilder::new()
        .local_anchor1(Vector::ZERO)
        .local_anchor2(Vector::new(-HALF_LENGTH, 0.0))
        .limits([-1.5, 1.5]);
    let joint = if setup.multibody {
        let handle = world.multibody_joints.insert(ground, forearm, hinge, true);
        JointHandle::Multibody(handle.unwrap())
    } else {
        JointHandle::Impulse(world.impulse_joints.insert(ground, forearm, hinge, true))
    };
    world.bodies[forearm].recompute_mass_properties_from_colliders(&world.colliders);
    let mut muscles = MuscleSet::new();
    let handles = (0..2)
        .map(|i| {
            let (on_ground, on_forearm) = PATHS[i];
            let muscle = MuscleBuilder::new(["flexor", "extensor"][i])
                .attach(ground, Vector::from(on_ground))
                .attach(forearm, Vector::from(on_forearm))
                .strength(STRENGTH)
                .activation(ACTIVATIONS[i])
                .build(&world.bodies)
                .unwrap();
            muscles.insert(muscle)
        })
        .collect();
    PlainArm {
        world,
        muscles,
        forearm,
        joint,
        handles,
    }
}

/// Steps the plain arm over a frame of `steps` pipeline steps of `dt_secs` each, its muscles
/// once before them over the frame's time and substeps (the plugin's way), or before every one
/// (`every_step`).
fn step_plain(plain: &mut PlainArm, steps: usize, dt_secs: f32, every_step: bool) {
    let world = &mut plain.world;
    world.integration_parameters.dt = dt_secs;
    if !every_step && steps > 0 {
        let mut frame = world.integration_parameters;
        frame.dt = dt_secs * steps as f32;
        frame.num_solver_iterations *= steps;
        let sets = (&mut world.bodies, &mut world.impulse_joints);
        plain
            .muscles
            .step_with_impulse_joints(&frame, sets.0, sets.1, &mut world.multibody_joints)
            .unwrap();
    }
    for _ in 0..steps {
        if every_step {
            plain.muscles.step_world(world).unwrap();
        }
        world.step();
    }
}

/// One frame of the entity arm; the pipeline steps bevy_rapier took in it and their `dt`, by
/// its loop (`RapierContext::step_simulation`) on the frame's time and the lag before it.
fn entity_frame(arm: &mut EntityArm, mode: Mode) -> (usize, f32) {
    let lag = |app: &mut App| {
        let world = app.world_mut();
        let mut lags =
            world.query_filtered::<&SimulationToRenderTime, With<DefaultRapierContext>>();
        lags.single(world).unwrap().diff
    };
    let lag_before = lag(&mut arm.app);
    arm.app.update();
    let frame_secs = arm.app.world().resource::<Time>().delta_secs();
    match mode {
        Mode::Fixed { substeps } => (substeps, DT / substeps as f32),
        Mode::Variable => (1, frame_secs),
        Mode::Interpolated => {
            let (mut diff, mut steps) = (lag_before + frame_secs, 0);
            while diff > 0.0 {
                diff -= DT;
                steps += 1;
            }
            (steps, DT)
        }
    }
}

/// 10 s of the entity arm beside the plain arm stepped the plugin's way and the plain arm with
/// its muscles stepped before every pipeline step.
struct Run {
    /// The largest angle gap between the entity arm and the plain arm, rad.
    gap_rad: f32,
    /// The entity arm's last angle, rad.
    entity_rad: f32,
    /// The last angle of the arm with its muscles stepped before every pipeline step, rad.
    every_step_rad: f32,
}

fn side_by_side(entities: &mut EntityArm, setup: Setup) -> (Run, PlainArm) {
    let (mut plain, mut every_step) = (plain_arm(setup), plain_arm(setup));
    let mut gap_rad: f32 = 0.0;
    for _ in 0..600 {
        let (steps, dt_secs) = entity_frame(entities, setup.mode);
        step_plain(&mut plain, steps, dt_secs, false);
        step_plain(&mut every_step, steps, dt_secs, true);
        let plain_angle = plain.world.bodies[plain.forearm].rotation().angle();
        gap_rad = gap_rad.max((entity_angle(entities) - plain_angle).abs());
    }
    let run = Run {
        gap_rad,
        entity_rad: entity_angle(entities),
        every_step_rad: every_step.world.bodies[every_step.forearm]
            .rotation()
            .angle(),
    };
    (run, plain)
}

/// The static model's rest of the plain arm, rad.
fn model_rest(plain: &PlainArm) -> f32 {
    let model =
        ArmModel::new(&plain.world, &plain.muscles, &[plain.joint], &plain.handles).unwrap();
    let rest = model
        .equilibrium(&ACTIVATIONS, &[0.0], &SolverSettings::default())
        .unwrap();
    rest.angles_rad[0]
}

const MODES: [Mode; 4] = [
    ONE_STEP,
    Mode::Fixed { substeps: 4 },
    Mode::Variable,
    Mode::Interpolated,
];

#[test]
fn the_entity_arm_moves_as_the_plain_rapier_arm_in_every_timestep_mode() {
    for multibody in [false, true] {
        for mode in MODES {
            let setup = Setup {
                multibody,
                gravity: -9.81,
                mode,
            };
            let mut entities = entity_arm(MissingBodyPolicy::Remove, setup);
            let (run, _) = side_by_side(&mut entities, setup);
            // The same operations in the same order on the same f32 values: equal to rounding.
            assert!(
                run.gap_rad < 1e-6,
                "{setup:?}: the entity arm is {} rad off the plain arm",
                run.gap_rad
            );
            // Held over a frame's pipeline steps, the muscles end where they end when stepped
            // before each one (measured: equal with one step a frame; 1.1e-5 rad on impulse
            // and 6e-7 on multibody joints with 4 substeps, 4e-7 interpolated on multibody). On
            // an impulse joint under frames of one and two steps they cycle 1e-3 rad about a
            // rest 5e-3 rad off (measured 4.6e-3 at the end): the motor's damping is the
            // frame's, its implicit spring a velocity's.
            let bound = match (multibody, mode) {
                (false, Mode::Interpolated) => 8e-3,
                _ => 3e-5,
            };
            let off = (run.entity_rad - run.every_step_rad).abs();
            assert!(
                off < bound,
                "{setup:?}: {off} rad off the arm stepped per pipeline step"
            );
            for muscle in entities.muscles {
                let tension = entities.app.world().get::<MuscleTension>(muscle).unwrap().0;
                assert!(tension > 0.0, "a taut muscle reads tension {tension}");
            }
        }
    }
}

#[test]
fn the_entity_arm_rests_where_the_static_model_says() {
    // Measured under gravity on an impulse joint: 4.4e-4 rad off the model, in plain Rapier as
    // here (the joint gives under the load; the core's tracking issue), so not among these.
    for (multibody, gravity) in [(true, -9.81), (false, 0.0)] {
        for mode in MODES {
            let setup = Setup {
                multibody,
                gravity,
                mode,
            };
            let mut entities = entity_arm(MissingBodyPolicy::Remove, setup);
            let (run, plain) = side_by_side(&mut entities, setup);
            let rest = model_rest(&plain);
            assert!(
                (run.entity_rad - rest).abs() < 1e-4,
                "{setup:?}: rests at {} rad, the model says {rest} rad",
                run.entity_rad
            );
            // It moved: the flexor's pull is not balanced at the start.
            assert!(rest.abs() > 0.1, "{rest}");
        }
    }
}

#[test]
fn despawning_the_forearm_removes_its_muscles_or_skips_them() {
    for policy in [MissingBodyPolicy::Remove, MissingBodyPolicy::Skip] {
        let mut arm = entity_arm(policy, IMPULSE_UNDER_GRAVITY);
        for _ in 0..30 {
            arm.app.update();
        }
        arm.app.world_mut().entity_mut(arm.forearm).despawn();
        for _ in 0..3 {
            arm.app.update();
        }
        let world = arm.app.world();
        for muscle in arm.muscles {
            match policy {
                MissingBodyPolicy::Remove => assert!(world.get_entity(muscle).is_err()),
                _ => {
                    assert!(world.get::<MuscleFault>(muscle).is_some());
                    assert_eq!(world.get::<MuscleTension>(muscle).unwrap().0, 0.0);
                }
            }
        }
    }
}

#[test]
fn a_muscle_on_an_entity_without_a_body_says_so_and_steps_nothing() {
    let mut arm = entity_arm(MissingBodyPolicy::Remove, IMPULSE_UNDER_GRAVITY);
    let nowhere = arm.app.world_mut().spawn(Transform::default()).id();
    let stray = arm
        .app
        .world_mut()
        .spawn(
            Muscle::new("stray")
                .attach(nowhere, Vec2::ZERO)
                .attach(arm.forearm, Vec2::ZERO),
        )
        .id();
    arm.app.update();
    let fault = arm.app.world().get::<MuscleFault>(stray).unwrap();
    assert!(fault.0.contains("has no rigid body"), "{}", fault.0);
    // The arm's own muscles are built and stepped.
    assert!(arm.app.world().get::<MuscleFault>(arm.muscles[0]).is_none());
}

#[test]
fn a_rewritten_joint_component_leaves_the_arm_as_it_was() {
    for multibody in [false, true] {
        let setup = Setup {
            multibody,
            ..IMPULSE_UNDER_GRAVITY
        };
        let mut arms = [0, 1].map(|_| entity_arm(MissingBodyPolicy::Remove, setup));
        let mut largest_gap: f32 = 0.0;
        for frame in 0..600 {
            if frame % 10 == 5 {
                // bevy_rapier copies a changed component over the joint, the muscles' motor too.
                let arm = &mut arms[1];
                let mut forearm = arm.app.world_mut().entity_mut(arm.forearm);
                if multibody {
                    forearm.get_mut::<MultibodyJoint>().unwrap().set_changed();
                } else {
                    forearm.get_mut::<ImpulseJoint>().unwrap().set_changed();
                }
            }
            let angles = arms.each_mut().map(|arm| {
                arm.app.update();
                entity_angle(arm)
            });
            largest_gap = largest_gap.max((angles[0] - angles[1]).abs());
        }
        let end = arms.each_mut().map(entity_angle);
        let end_gap = (end[0] - end[1]).abs();
        // An impulse joint is driven again in the same frame; only the motor's warm-start
        // impulse is lost with each rewrite (measured: 3.7e-3 rad at most, 3.5e-4 at the end;
        // with that frame's torque on the bodies instead, before the plugin told the set: 8.6e-3
        // and 4.5e-3). A multibody's joint springs are written every step (measured: 0).
        let bounds = if multibody {
            (1e-6, 1e-6)
        } else {
            (5e-3, 1e-3)
        };
        assert!(
            largest_gap < bounds.0,
            "{setup:?}: {largest_gap} rad off the untouched arm"
        );
        assert!(
            end_gap < bounds.1,
            "{setup:?}: {end_gap} rad off the untouched arm at rest"
        );
    }
}

/// The flexor's core muscle: its handle and its point on the forearm (local, m).
fn core_flexor(arm: &EntityArm) -> (RapierMuscleHandle, Vec2) {
    let world = arm.app.world();
    let handle = *world.get::<RapierMuscleHandle>(arm.muscles[0]).unwrap();
    let muscle = world
        .resource::<MuscleWorld>()
        .muscles()
        .get(handle.0)
        .unwrap();
    let point = muscle.attachments()[1].local_point;
    (handle, Vec2::new(point.x, point.y))
}

#[test]
fn a_changed_or_inserted_muscle_is_built_again_and_a_changed_activation_is_passed_on() {
    let mut arm = entity_arm(MissingBodyPolicy::Remove, IMPULSE_UNDER_GRAVITY);
    for _ in 0..30 {
        arm.app.update();
    }
    let (built, _) = core_flexor(&arm);
    // A new activation: the same core muscle, with it.
    arm.app
        .world_mut()
        .get_mut::<MuscleActivation>(arm.muscles[0])
        .unwrap()
        .0 = 2.5;
    arm.app.update();
    let (handle, _) = core_flexor(&arm);
    assert_eq!(handle, built);
    let world = arm.app.world();
    let set = world.resource::<MuscleWorld>().muscles();
    assert_eq!(set.get(handle.0).unwrap().activation(), 2.5);
    // A changed path, then a muscle inserted over the old one: built again, with the new point.
    let moved = Vec2::new(-0.08, 0.0);
    arm.app
        .world_mut()
        .get_mut::<Muscle>(arm.muscles[0])
        .unwrap()
        .points[1]
        .1 = moved;
    arm.app.update();
    assert_eq!(core_flexor(&arm).1, moved);
    let mut flexor = arm
        .app
        .world()
        .get::<Muscle>(arm.muscles[0])
        .unwrap()
        .clone();
    flexor.points[1].1 = Vec2::new(-0.03, 0.0);
    arm.app
        .world_mut()
        .entity_mut(arm.muscles[0])
        .insert(flexor);
    arm.app.update();
    assert_eq!(core_flexor(&arm).1, Vec2::new(-0.03, 0.0));
    let set = arm.app.world().resource::<MuscleWorld>().muscles();
    assert_eq!(set.len(), 2, "the old flexor is gone from the set");
}
