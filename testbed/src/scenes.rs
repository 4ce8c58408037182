//! How each scene is built.

use crate::scene::{
    Drive, GoalDrive, Scene, SceneArm, SceneError, SceneKind, Script, StepTimes, View,
};
use rapier_muscles::control::GoalController;
use rapier_muscles::analysis::pps::{
    calibrate_model, joint_pairs, CalibrationSettings, PpsController,
};
use rapier_muscles::arm::{one_dof, two_dof, ArmSpec, ArmHandles, ArmBuilder, JointKind};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;
use std::cell::RefCell;

/// Limb mass of the game scenes, kg, and the muscle strength that carries it (x the paper's).
const GAME_LIMB_KG: Real = 0.96;
const GAME_STRENGTH: Real = 300.0;
/// Integral gain on the angle error for impulse-jointed arms, 1/s (see [`GoalDrive`]).
const IMPULSE_INTEGRAL_PER_S: Real = 4.0;

pub(crate) fn build(kind: SceneKind) -> Result<Scene, SceneError> {
    match kind {
        SceneKind::PaperOneDof => paper(kind, one_dof(), &[0.6, 0.2]),
        SceneKind::PaperTwoDof => paper(kind, two_dof(), &[0.6, 0.2, 0.3, 0.5]),
        SceneKind::GoalControl => goal_control(),
        SceneKind::Ragdoll => ragdoll(),
        SceneKind::Crowd => crowd(),
    }
}

fn empty(kind: SceneKind, gravity: bool, view: View, tension_scale_n: Real) -> Scene {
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
        view,
        tension_scale_n,
        limb_bodies: Vec::new(),
        base_bodies: Vec::new(),
        script: None,
        times: StepTimes::default(),
        joint_rates: Vec::new(),
    }
}

/// Builds the arm into the scene, reads its model (on its fixed base, or on a moving one) and
/// gives it the drive `drive` makes from the model and the spec.
fn add_arm(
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
        scene.base_bodies.push(arm.base);
    }
    scene.limb_bodies.extend(&arm.bodies);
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
fn calibrated_pps(model: &ArmModel, spec: &ArmSpec) -> Result<PpsController, SceneError> {
    let pairs: Vec<(usize, usize)> = joint_pairs(spec)?
        .iter()
        .map(|p| (p.flexor, p.extensor))
        .collect();
    Ok(calibrate_model(model, &pairs, &CalibrationSettings::default())?.controller)
}

/// A goal drive for the arm: the inverse of its model, and `pps`.
fn goal_drive(
    model: &ArmModel,
    pps: PpsController,
    goals: Vec<(Real, Real)>,
    integral_per_s: Real,
) -> Drive {
    Drive::Goal(Box::new(GoalDrive::new(
        GoalController::new(model.clone()),
        pps,
        goals,
        integral_per_s,
    )))
}

/// A paper arm as the paper has it (strength 1, 30 g limbs, no gravity) on multibody joints,
/// its activations held at `activations` until the sliders move them.
fn paper(kind: SceneKind, spec: ArmSpec, activations: &[Real]) -> Result<Scene, SceneError> {
    // The shoulder left of centre and low: the arm clear of the testbed's panel (top left)
    // and ours (top right).
    let view = View {
        at: [0.48, 0.18],
        zoom_px_per_m: 500.0,
    };
    let mut scene = empty(kind, false, view, 0.5);
    let builder = ArmBuilder::new(spec)
        .joint_kind(JointKind::Multibody)
        .strength(1.0);
    let held = activations.to_vec();
    add_arm(&mut scene, &builder, false, |_, _| Ok(Drive::Held(held)))?;
    Ok(scene)
}

fn game_spec() -> ArmSpec {
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = GAME_LIMB_KG;
    }
    spec
}

/// One game arm under gravity on multibody joints (its static model is exact there), held at
/// goals from the sliders.
fn goal_control() -> Result<Scene, SceneError> {
    let view = View {
        at: [0.48, 0.18],
        zoom_px_per_m: 500.0,
    };
    let mut scene = empty(SceneKind::GoalControl, true, view, 400.0);
    let builder = ArmBuilder::new(game_spec())
        .joint_kind(JointKind::Multibody)
        .strength(GAME_STRENGTH);
    add_arm(&mut scene, &builder, false, |model, spec| {
        Ok(goal_drive(
            model,
            calibrated_pps(model, spec)?,
            vec![(0.2, GAME_STIFFNESS[0]), (0.0, GAME_STIFFNESS[1])],
            0.0,
        ))
    })?;
    Ok(scene)
}

/// The poses the ragdolls take in turn (per joint angle, rad), each held for [`POSE_SECS`].
/// Under gravity an arm reaches a narrow band of (angle, stiffness): these are inside it at the
/// stiffnesses [`GAME_STIFFNESS`] of 300x muscles on 0.96 kg limbs.
const RAGDOLL_POSES: [[Real; 2]; 3] = [[0.1, 0.4], [0.1, -0.3], [-0.2, -0.4]];
const POSE_SECS: Real = 10.0;
/// Goal stiffness of the base and outer joints, N m/rad.
const GAME_STIFFNESS: [Real; 2] = [-20.0, -16.0];

fn ragdoll_goals(time_s: Real, arm: usize, _joints: usize) -> Vec<(Real, Real)> {
    let pose = ((time_s / POSE_SECS) as usize + arm) % RAGDOLL_POSES.len();
    RAGDOLL_POSES[pose]
        .iter()
        .zip(GAME_STIFFNESS)
        .map(|(&q, k)| (q, k))
        .collect()
}

/// Three torsos (dynamic 20 kg boxes) with a two-link impulse-jointed arm each, dropped onto a
/// ground; their controllers follow the torso and step through [`RAGDOLL_POSES`].
fn ragdoll() -> Result<Scene, SceneError> {
    let view = View {
        at: [1.6, 0.6],
        zoom_px_per_m: 230.0,
    };
    let mut scene = empty(SceneKind::Ragdoll, true, view, 400.0);
    let ground = scene
        .world
        .insert_body(RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.2)));
    scene
        .world
        .insert_collider(ColliderBuilder::cuboid(20.0, 0.1), Some(ground));
    scene.script = Some(ragdoll_goals as Script);
    let (half_width, half_height, torso_kg) = (0.25, 0.4, 30.0);
    for i in 0..3 {
        let origin = Vector::new(1.5 * i as Real, 1.2 + 0.2 * i as Real);
        let builder = ArmBuilder::new(game_spec())
            .joint_kind(JointKind::Impulse)
            .strength(GAME_STRENGTH)
            .origin(origin);
        let goals = ragdoll_goals(0.0, i, 2);
        let arm = add_arm(&mut scene, &builder, true, |model, spec| {
            let pps = calibrated_pps(model, spec)?;
            Ok(goal_drive(model, pps, goals, IMPULSE_INTEGRAL_PER_S))
        })?;
        // The torso hangs left of the shoulder (the arm's base origin), its top above it.
        let torso = ColliderBuilder::cuboid(half_width, half_height)
            .translation(Vector::new(-half_width, -0.3))
            .density(torso_kg / (4.0 * half_width * half_height));
        scene.world.insert_collider(torso, Some(arm.base));
        let colliders = &scene.world.colliders;
        scene.world.bodies[arm.base].recompute_mass_properties_from_colliders(colliders);
    }
    Ok(scene)
}

/// Swaying goals along the band the arms reach, a different phase per arm.
fn crowd_goals(time_s: Real, arm: usize, _joints: usize) -> Vec<(Real, Real)> {
    let phase = std::f64::consts::TAU as Real * (time_s / 10.0 + arm as Real * 0.07);
    let sway = phase.sin();
    vec![
        (0.1 + 0.1 * sway, GAME_STIFFNESS[0]),
        (-0.1 + 0.4 * sway, GAME_STIFFNESS[1]),
    ]
}

/// 100 impulse-jointed game arms on fixed shoulders in a 20 x 5 grid, swaying.
fn crowd() -> Result<Scene, SceneError> {
    // The grid below the panels.
    let view = View {
        at: [10.4, 2.5],
        zoom_px_per_m: 58.0,
    };
    let mut scene = empty(SceneKind::Crowd, true, view, 400.0);
    scene.script = Some(crowd_goals as Script);
    // The arms are one arm translated (fixed shoulders, the same gravity): the first arm's
    // calibration, nearest the origin where f32 positions are finest, serves them all.
    let mut pps: Option<PpsController> = None;
    for i in 0..100 {
        let origin = Vector::new((i % 20) as Real * 1.05, (i / 20) as Real * 0.9);
        let builder = ArmBuilder::new(game_spec())
            .joint_kind(JointKind::Impulse)
            .strength(GAME_STRENGTH)
            .origin(origin);
        let goals = crowd_goals(0.0, i, 2);
        add_arm(&mut scene, &builder, false, |model, spec| {
            let pps = match &pps {
                Some(pps) => pps.clone(),
                None => pps.insert(calibrated_pps(model, spec)?).clone(),
            };
            Ok(goal_drive(model, pps, goals, IMPULSE_INTEGRAL_PER_S))
        })?;
    }
    Ok(scene)
}
