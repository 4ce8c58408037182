//! What the scenes share: the empty scene, adding an arm with its model and drive, the game
//! arm's constants.

use crate::drive::{Drive, GoalDrive};
use crate::error::SceneError;
use crate::scene::{Look, Scene, SceneArm, StepTimes, View};
use crate::SceneKind;
use rapier_muscles::analysis::pps::{
    calibrate_model, joint_pairs, CalibrationSettings, PpsController,
};
use rapier_muscles::arm::{two_dof, ArmBuilder, ArmHandles, ArmSpec};
use rapier_muscles::control::{GoalController, JointGoal};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;
use std::cell::RefCell;

/// Limb mass of the game scenes, kg, and the muscle strength that carries it (x the paper's).
pub(super) const GAME_LIMB_KG: Real = 0.96;
pub(super) const GAME_STRENGTH: Real = 300.0;

/// Goal stiffness of the base and outer joints, N m/rad.
pub(super) const GAME_STIFFNESS: [Real; 2] = [-20.0, -16.0];

pub(super) fn empty(kind: SceneKind, gravity: bool, view: View, tension_scale_n: Real) -> Scene {
    let mut world = PhysicsWorld::new();
    if !gravity {
        world.gravity = Vector::ZERO;
    }
    Scene {
        kind,
        world,
        muscles: MuscleSet::new(),
        arms: Vec::new(),
        time_s: 0.0,
        look: Look {
            view,
            tension_scale_n,
            limb_bodies: Vec::new(),
            base_bodies: Vec::new(),
        },
        script: None,
        times: StepTimes::default(),
        joint_rates: Vec::new(),
    }
}

/// Builds the arm into the scene, reads its model (on its fixed base, or on a moving one) and
/// gives it the drive `drive` makes from the model and the spec.
pub(super) fn add_arm(
    scene: &mut Scene,
    builder: &ArmBuilder,
    moving_root: bool,
    drive: impl FnOnce(&ArmModel, &ArmSpec) -> Result<Drive, SceneError>,
) -> Result<ArmHandles, SceneError> {
    let arm = builder.build(&mut scene.world, &mut scene.muscles)?;
    if moving_root {
        scene.world.bodies[arm.base].set_body_type(RigidBodyType::Dynamic, true);
    }
    let read = if moving_root {
        ArmModel::on_moving_root
    } else {
        ArmModel::new
    };
    let model = read(&scene.world, &scene.muscles, &arm.joints, &arm.muscles)?;
    let spec = &builder.spec;
    let limb_lengths_m = spec
        .joints
        .iter()
        .map(|j| {
            spec.bodies
                .iter()
                .find(|b| b.name == j.child)
                .map_or(0.0, |b| b.length_m)
        })
        .collect();
    let drive = drive(&model, spec)?;
    if !moving_root {
        // A plate to see the shoulder by: a sensor, so it touches nothing.
        let plate = ColliderBuilder::cuboid(0.012, 0.12)
            .translation(Vector::new(-0.03, 0.0))
            .sensor(true);
        scene.world.insert_collider(plate, Some(arm.base));
        scene.look.base_bodies.push(arm.base);
    }
    scene.look.limb_bodies.extend(&arm.bodies);
    scene.arms.push(SceneArm {
        arm: arm.clone(),
        muscle_names: spec.muscle_names().iter().map(|n| n.to_string()).collect(),
        joint_names: spec.joint_names().iter().map(|n| n.to_string()).collect(),
        limb_lengths_m,
        model,
        drive,
        rest_cache: RefCell::new(None),
    });
    Ok(arm)
}

/// The PPS controller calibrated on the arm's static model.
pub(super) fn calibrated_pps(
    model: &ArmModel,
    spec: &ArmSpec,
) -> Result<PpsController, SceneError> {
    let pairs: Vec<(usize, usize)> = joint_pairs(spec)?
        .iter()
        .map(|p| (p.flexor, p.extensor))
        .collect();
    Ok(calibrate_model(model, &pairs, &CalibrationSettings::default())?.controller)
}

/// Exact goals from (angle rad, stiffness N m/rad) per joint.
pub(super) fn exact_goals(goals: &[(Real, Real)]) -> Vec<JointGoal> {
    goals
        .iter()
        .map(|&(angle, stiffness)| JointGoal::exact(angle, stiffness))
        .collect()
}

/// A goal drive for the arm: the inverse of its model, and `pps` if the arm has the pairs.
pub(super) fn goal_drive(
    model: &ArmModel,
    pps: Option<PpsController>,
    goals: Vec<JointGoal>,
) -> Drive {
    Drive::Goal(Box::new(GoalDrive::new(
        GoalController::new(model.clone()),
        pps,
        goals,
    )))
}

pub(super) fn game_spec() -> ArmSpec {
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = GAME_LIMB_KG;
    }
    spec
}
