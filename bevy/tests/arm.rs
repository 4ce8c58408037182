//! A one-joint arm of entities held by two muscles, headless: it moves as the same world stepped
//! through plain Rapier does, rests where the core's static model says, and loses its muscles
//! with its forearm as the policy says.

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_rapier2d::prelude::*;
use rapier_muscles::analysis::SolverSettings;
use rapier_muscles::arm::JointHandle;
use rapier_muscles::math::Vector;
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::{MissingBodyPolicy, MuscleBuilder, MuscleHandle, MuscleSet};
use rapier_muscles::rapier::prelude as rp;
use rapier_muscles_bevy::{Muscle, MuscleActivation, MuscleFault, MusclePlugin, MuscleTension};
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

/// How the forearm hangs on the ground, and whether it feels gravity.
#[derive(Clone, Copy, Debug)]
struct Setup {
    multibody: bool,
    gravity: f32,
    /// Variable time steps, each frame 1/60 s long, instead of fixed ones of 1/60 s.
    variable: bool,
}

const IMPULSE_UNDER_GRAVITY: Setup = Setup {
    multibody: false,
    gravity: -9.81,
    variable: false,
};

fn entity_arm(policy: MissingBodyPolicy, setup: Setup) -> EntityArm {
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins,
        TransformPlugin,
        RapierPhysicsPlugin::<NoUserData>::default(),
        MusclePlugin::default().missing_body_policy(policy),
    ));
    if setup.variable {
        let max_dt = 1.0;
        app.insert_resource(TimestepMode::Variable {
            max_dt,
            time_scale: 1.0,
            substeps: 1,
        });
        app.insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f32(
            DT,
        )));
    } else {
        app.insert_resource(TimestepMode::Fixed {
            dt: DT,
            substeps: 1,
        });
    }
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

/// Steps the entity arm and the plain arm side by side for 10 s; the largest angle gap, rad.
fn side_by_side(entities: &mut EntityArm, plain: &mut PlainArm) -> f32 {
    let mut largest_gap: f32 = 0.0;
    for _ in 0..600 {
        entities.app.update();
        plain.muscles.step_world(&mut plain.world).unwrap();
        plain.world.step();
        let plain_angle = plain.world.bodies[plain.forearm].rotation().angle();
        largest_gap = largest_gap.max((entity_angle(entities) - plain_angle).abs());
    }
    largest_gap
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

#[test]
fn the_entity_arm_moves_as_the_plain_rapier_arm() {
    for (multibody, variable) in [(false, false), (true, false), (false, true)] {
        let setup = Setup {
            multibody,
            gravity: -9.81,
            variable,
        };
        let mut entities = entity_arm(MissingBodyPolicy::Remove, setup);
        let mut plain = plain_arm(setup);
        let gap = side_by_side(&mut entities, &mut plain);
        // The same operations in the same order on the same f32 values: equal to rounding.
        assert!(
            gap < 1e-6,
            "{setup:?}: the entity arm is {gap} rad off the plain arm"
        );
        for muscle in entities.muscles {
            let tension = entities.app.world().get::<MuscleTension>(muscle).unwrap().0;
            assert!(tension > 0.0, "a taut muscle reads tension {tension}");
        }
    }
}

#[test]
fn the_entity_arm_rests_where_the_static_model_says() {
    // Measured under gravity on an impulse joint: 4.4e-4 rad off the model, in plain Rapier as
    // here (the joint gives under the load; the core's tracking issue), so not among these.
    let setups = [
        Setup {
            multibody: true,
            gravity: -9.81,
            variable: false,
        },
        Setup {
            multibody: false,
            gravity: 0.0,
            variable: false,
        },
    ];
    for setup in setups {
        let mut entities = entity_arm(MissingBodyPolicy::Remove, setup);
        let mut plain = plain_arm(setup);
        side_by_side(&mut entities, &mut plain);
        let (angle, rest) = (entity_angle(&mut entities), model_rest(&plain));
        assert!(
            (angle - rest).abs() < 1e-4,
            "{setup:?}: rests at {angle} rad, the model says {rest} rad"
        );
        // It moved: the flexor's pull is not balanced at the start.
        assert!(rest.abs() > 0.1, "{rest}");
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
