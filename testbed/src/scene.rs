//! A scene: a world, its muscles, and the arms in it with what drives each; how the demo shows
//! it; and its step.

use crate::drive::Drive;
use crate::error::SceneError;
use crate::SceneKind;
use rapier_muscles::analysis::{SolverSettings, Stability};
use rapier_muscles::arm::ArmHandles;
use rapier_muscles::control::JointGoal;
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;
use std::cell::RefCell;
use std::time::Instant;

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
pub type Script = fn(time_s: Real, arm: usize, joints: usize) -> Vec<JointGoal>;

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
    /// How the demo shows it.
    pub look: Look,
    /// Goals over time for scenes that pose by themselves; `None`: the user's.
    pub(crate) script: Option<Script>,
    /// Timings of the last step.
    pub(crate) times: StepTimes,
    /// Per arm: each joint's angular rate over the last step, rad/s.
    pub(crate) joint_rates: Vec<Vec<Real>>,
}

/// How the demo shows a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Look {
    /// Where the camera starts.
    pub view: View,
    /// The tension drawn in the hottest colour, N (the overlay's legend).
    pub tension_scale_n: Real,
    /// The bodies drawn as the arms' limbs (their colour is set by the demo).
    pub limb_bodies: Vec<RigidBodyHandle>,
    /// The fixed bodies the arms hang from (drawn as shoulder plates).
    pub base_bodies: Vec<RigidBodyHandle>,
}

impl Scene {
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
                    goal.drive(&mut self.world, &mut self.muscles, &arm.arm)?;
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

    /// `true` if the scene sets its goals by itself (a script), `false` if the user does.
    #[must_use]
    pub fn is_scripted(&self) -> bool {
        self.script.is_some()
    }

    /// The wall-clock times of the last step's parts.
    #[must_use]
    pub fn times(&self) -> StepTimes {
        self.times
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
