//! A scene: a world, its muscles, and the arms in it with what drives each.

use rapier_muscles::control::GoalController;
use rapier_muscles::analysis::pps::{PpsController, PpsError};
use rapier_muscles::analysis::{SolverSettings, Stability};
use rapier_muscles::arm::{ArmHandles, SpecError};
use rapier_muscles::error::MuscleError;
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::{ArmModel, ModelError};
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;
use std::cell::RefCell;
use std::time::Instant;
use thiserror::Error;

/// The scenes in the testbed's example list.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneKind {
    /// The paper's 1DOF arm, gravity off, activations from sliders.
    PaperOneDof,
    /// The paper's 2DOF arm, gravity off, activations from sliders.
    PaperTwoDof,
    /// A game-strength 2DOF arm under gravity held at goal angles and stiffnesses.
    GoalControl,
    /// Impulse-jointed arms on torsos falling onto a ground, then posing.
    Ragdoll,
    /// 100 arms swaying, with the frame's timings.
    Crowd,
}

impl SceneKind {
    /// Every scene, in the example list's order.
    pub const ALL: [SceneKind; 5] = [
        SceneKind::PaperOneDof,
        SceneKind::PaperTwoDof,
        SceneKind::GoalControl,
        SceneKind::Ragdoll,
        SceneKind::Crowd,
    ];

    /// The name in the example list.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::PaperOneDof => "Paper arm, 1DOF",
            SceneKind::PaperTwoDof => "Paper arm, 2DOF",
            SceneKind::GoalControl => "Goal control",
            SceneKind::Ragdoll => "Ragdoll",
            SceneKind::Crowd => "Crowd",
        }
    }

    /// The group in the example list.
    #[must_use]
    pub fn group(self) -> &'static str {
        match self {
            SceneKind::PaperOneDof | SceneKind::PaperTwoDof => "Paper",
            _ => "Game worlds",
        }
    }

    /// A short file-name form of the name (`paper-1dof`, ...).
    #[must_use]
    pub fn slug(self) -> &'static str {
        match self {
            SceneKind::PaperOneDof => "paper-1dof",
            SceneKind::PaperTwoDof => "paper-2dof",
            SceneKind::GoalControl => "goal-control",
            SceneKind::Ragdoll => "ragdoll",
            SceneKind::Crowd => "crowd",
        }
    }

    /// The scene of an example-list name or slug.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name || k.slug() == name)
    }
}

/// Why a scene could not be built or stepped.
#[derive(Debug, Error)]
pub enum SceneError {
    /// An arm did not build.
    #[error("the arm does not build: {0}")]
    Spec(#[from] SpecError),
    /// A muscle rejected a value or its bodies are gone.
    #[error(transparent)]
    Muscle(#[from] MuscleError),
    /// The static model or the controller refused the arm or a goal.
    #[error(transparent)]
    Controller(#[from] ModelError),
    /// The PPS controller could not be calibrated or commanded.
    #[error(transparent)]
    Pps(#[from] PpsError),
}

/// How goals become activations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// The exact inverse of the arm's static model ([`GoalController`]).
    Inverse,
    /// The paper's linear PPS law, calibrated on the arm's static model.
    Pps,
}

/// The largest correction of a goal angle by the integral, rad, and the angle error within
/// which it integrates.
const MAX_CORRECTION_RAD: Real = 0.1;
const INTEGRATE_WITHIN_RAD: Real = 0.05;

/// Goals per joint turned into activations every frame.
#[derive(Clone, Debug)]
pub struct GoalDrive {
    /// Per joint: angle (rad) and stiffness `k_jj` (N m/rad, negative = restoring).
    pub goals: Vec<(Real, Real)>,
    /// Which controller turns them into activations.
    pub method: Method,
    /// Gain of the integral on each joint's angle error, 1/s (0: none). Impulse joints give a
    /// little under load, which the static model does not know (see the `ragdoll` example).
    pub integral_per_s: Real,
    /// The last solve: every goal met by the static model (PPS: no activation clamped).
    pub reachable: bool,
    controller: GoalController,
    pps: PpsController,
    correction: Vec<Real>,
}

impl GoalDrive {
    /// A drive holding `goals` with the inverse, or `method`.
    pub fn new(
        controller: GoalController,
        pps: PpsController,
        goals: Vec<(Real, Real)>,
        integral_per_s: Real,
    ) -> Self {
        let joints = goals.len();
        Self {
            goals,
            method: Method::Inverse,
            integral_per_s,
            reachable: true,
            controller,
            pps,
            correction: vec![0.0; joints],
        }
    }

    /// The PPS controller the drive uses when [`Method::Pps`] is chosen.
    #[must_use]
    pub fn pps(&self) -> &PpsController {
        &self.pps
    }

    /// Per joint: the angle the arm is commanded to after the integral's correction, rad.
    #[must_use]
    pub fn commanded_angles(&self) -> Vec<Real> {
        self.goals
            .iter()
            .zip(&self.correction)
            .map(|(g, c)| g.0 + c)
            .collect()
    }

    /// Sets the activations of `muscles` for this frame from the goals and the arm's angles.
    fn drive(
        &mut self,
        world: &PhysicsWorld,
        muscles: &mut MuscleSet,
        arm: &ArmHandles,
        dt: Real,
    ) -> Result<(), SceneError> {
        let model = self.controller.model_mut();
        model.follow_root(world)?;
        let angles = model.joint_angles(world);
        // The integral only takes out the small static error near the goal (integrating a
        // transient winds it up), and fades while the goal is out of reach.
        for ((correction, goal), angle) in self.correction.iter_mut().zip(&self.goals).zip(angles) {
            let error = goal.0 - angle;
            if !self.reachable {
                *correction *= 1.0 - (self.integral_per_s * dt).min(1.0);
            } else if error.abs() < INTEGRATE_WITHIN_RAD {
                *correction += self.integral_per_s * error * dt;
                *correction = correction.clamp(-MAX_CORRECTION_RAD, MAX_CORRECTION_RAD);
            }
        }
        let commanded: Vec<(Real, Real)> = self
            .goals
            .iter()
            .zip(&self.correction)
            .map(|(g, c)| (g.0 + c, g.1))
            .collect();
        match self.method {
            Method::Inverse => {
                let output = self.controller.solve(&commanded)?;
                self.reachable = output.reachable;
                self.controller.apply(&output, muscles)?;
            }
            Method::Pps => {
                let command = self.pps.apply(&commanded, muscles, &arm.muscles)?;
                self.reachable = command.clamped_count() == 0;
            }
        }
        Ok(())
    }
}

/// What sets an arm's activations.
#[derive(Clone, Debug)]
pub enum Drive {
    /// Activations held as set, N, in the arm's muscle order.
    Held(Vec<Real>),
    /// Goals through a controller.
    Goal(Box<GoalDrive>),
}

/// One arm of a scene.
#[derive(Clone, Debug)]
pub struct SceneArm {
    /// Its handles in the world.
    pub arm: ArmHandles,
    /// Muscle names, spec order.
    pub muscle_names: Vec<String>,
    /// Joint names, spec order.
    pub joint_names: Vec<String>,
    /// Per joint: the length of its child limb along the child's +x, m (for the ghost arm).
    pub limb_lengths_m: Vec<Real>,
    /// The arm's static model (readouts, the predicted rest).
    pub model: ArmModel,
    /// What drives it.
    pub drive: Drive,
    /// The last predicted rest: for which activations, its angles, and whether it is a stable
    /// rest (see [`Scene::predicted_rest`]).
    pub rest_cache: RefCell<Option<CachedRest>>,
}

/// A rest the static model predicted, for the activations it was solved for.
#[derive(Clone, Debug, PartialEq)]
pub struct CachedRest {
    /// Activations, N, in the arm's muscle order.
    pub activations: Vec<Real>,
    /// The rest's joint angles, rad.
    pub angles_rad: Vec<Real>,
    /// The solve converged to a stable rest.
    pub stable: bool,
}

/// Where the camera looks: the world point at the window's centre and pixels per metre.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// World point at the window's centre, m.
    pub at: [f32; 2],
    /// Pixels per metre.
    pub zoom_px_per_m: f32,
}

/// The wall-clock time of the parts of the last step, ms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepTimes {
    /// Controllers: goals to activations.
    pub control_ms: f64,
    /// `MuscleSet::step_world`.
    pub muscles_ms: f64,
    /// Rapier's `PhysicsWorld::step`.
    pub physics_ms: f64,
}

/// Goals of a scripted scene at a time, per arm.
pub type Script = fn(time_s: Real, arm: usize, joints: usize) -> Vec<(Real, Real)>;

/// A world, its muscles and its arms.
pub struct Scene {
    /// Which scene this is.
    pub kind: SceneKind,
    /// The Rapier world the testbed draws (Rapier's defaults: dt 1/60 s, 4 solver iterations).
    pub world: PhysicsWorld,
    /// The muscles of every arm.
    pub muscles: MuscleSet,
    /// The arms, each with its drive.
    pub arms: Vec<SceneArm>,
    /// Simulated time, s.
    pub time_s: Real,
    /// Where the camera starts.
    pub view: View,
    /// The tension drawn in the hottest colour, N (the overlay's legend).
    pub tension_scale_n: Real,
    /// The bodies drawn as the arms' limbs (their colour is set by the demo).
    pub limb_bodies: Vec<RigidBodyHandle>,
    /// The fixed bodies the arms hang from (drawn as shoulder plates).
    pub base_bodies: Vec<RigidBodyHandle>,
    /// Goals over time for scenes that pose by themselves; `None`: the user's.
    pub script: Option<Script>,
    /// Timings of the last step.
    pub times: StepTimes,
    /// Per arm: each joint's angular rate over the last step, rad/s.
    pub joint_rates: Vec<Vec<Real>>,
}

impl Scene {
    /// Builds a scene at time 0.
    pub fn build(kind: SceneKind) -> Result<Self, SceneError> {
        crate::scenes::build(kind)
    }

    /// One frame: the drives set activations, the muscles step, then Rapier.
    pub fn step(&mut self) -> Result<(), SceneError> {
        let dt = self.world.integration_parameters.dt;
        let start = Instant::now();
        for (index, arm) in self.arms.iter_mut().enumerate() {
            match &mut arm.drive {
                Drive::Held(activations) => {
                    for (&m, &a) in arm.arm.muscles.iter().zip(activations.iter()) {
                        self.muscles.set_activation(m, a)?;
                    }
                }
                Drive::Goal(goal) => {
                    if let Some(script) = self.script {
                        goal.goals = script(self.time_s, index, goal.goals.len());
                    }
                    goal.drive(&self.world, &mut self.muscles, &arm.arm, dt)?;
                }
            }
        }
        let before: Vec<Vec<Real>> = (0..self.arms.len()).map(|a| self.angles(a)).collect();
        let controlled = Instant::now();
        self.muscles.step_world(&mut self.world)?;
        let muscled = Instant::now();
        self.world.step();
        let stepped = Instant::now();
        self.times = StepTimes {
            control_ms: ms(controlled - start),
            muscles_ms: ms(muscled - controlled),
            physics_ms: ms(stepped - muscled),
        };
        self.time_s += dt;
        self.joint_rates = before
            .iter()
            .enumerate()
            .map(|(a, was)| {
                let now = self.angles(a);
                now.iter().zip(was).map(|(q, p)| (q - p) / dt).collect()
            })
            .collect();
        Ok(())
    }

    /// The arm's joint angles now, rad.
    #[must_use]
    pub fn angles(&self, arm: usize) -> Vec<Real> {
        self.arms[arm].model.joint_angles(&self.world)
    }

    /// The arm's activations now, N, in its muscle order.
    #[must_use]
    pub fn activations(&self, arm: usize) -> Vec<Real> {
        self.arms[arm]
            .arm
            .muscles
            .iter()
            .map(|&m| self.muscles.get(m).map_or(0.0, |m| m.activation()))
            .collect()
    }

    /// The largest |angular rate| of any joint over the last step, rad/s.
    #[must_use]
    pub fn largest_joint_rate(&self) -> Real {
        self.joint_rates
            .iter()
            .flatten()
            .fold(0.0, |w: Real, r| w.max(r.abs()))
    }

    /// The static rest the arm's model predicts for its present activations: the limbs as
    /// (proximal, distal) world points, and whether the solve converged to a stable rest. It is
    /// solved (from the present angles) only when the activations changed since the last call.
    #[must_use]
    pub fn predicted_rest(&self, arm: usize) -> (Vec<(Vector, Vector)>, bool) {
        let scene_arm = &self.arms[arm];
        let activations = self.activations(arm);
        let mut cache = scene_arm.rest_cache.borrow_mut();
        let rest = match cache.as_ref() {
            Some(rest) if rest.activations == activations => rest,
            _ => {
                let solved = scene_arm.model.equilibrium(
                    &activations,
                    &self.angles(arm),
                    &SolverSettings::default(),
                );
                let (angles_rad, stable) = match solved {
                    Ok(rest) => (
                        rest.angles_rad,
                        rest.converged && rest.stability == Stability::Stable,
                    ),
                    Err(_) => (self.angles(arm), false),
                };
                cache.insert(CachedRest {
                    activations,
                    angles_rad,
                    stable,
                })
            }
        };
        (self.limbs_at(arm, &rest.angles_rad), rest.stable)
    }

    /// The arm's limbs at joint `angles` as (proximal, distal) world points.
    #[must_use]
    pub fn limbs_at(&self, arm: usize, angles: &[Real]) -> Vec<(Vector, Vector)> {
        let scene_arm = &self.arms[arm];
        scene_arm
            .model
            .child_poses(angles)
            .iter()
            .zip(&scene_arm.limb_lengths_m)
            .map(|(pose, &length)| {
                (
                    pose.transform_point(Vector::ZERO),
                    pose.transform_point(Vector::new(length, 0.0)),
                )
            })
            .collect()
    }
}

fn ms(duration: std::time::Duration) -> f64 {
    duration.as_secs_f64() * 1e3
}
