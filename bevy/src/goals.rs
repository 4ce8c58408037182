//! Goals held on an arm of entities: [`ArmGoals`] names the arm and its goals, [`drive_goals`]
//! runs the core's `GoalController` on it every frame.

use crate::arm::EntityArm;
use crate::rapier_world::RapierMuscles;
use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use rapier_muscles::arm::JointHandle;
use rapier_muscles::control::{ControlOutput, GoalController, JointGoal};
use rapier_muscles::error::MuscleError;
use rapier_muscles::model::{ArmModel, ModelError};
use rapier_muscles::muscle::MuscleHandle;

/// Why an arm's goals were not applied this frame.
#[derive(Debug, thiserror::Error)]
pub enum GoalError {
    /// The arm model or the controller refused (a joint or the root gone, a goal out of range).
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The muscles refused the activations.
    #[error(transparent)]
    Muscle(#[from] MuscleError),
}

/// Goals for an arm of entities (per joint, in the arm's order), and what the controller made
/// of them last frame.
#[derive(Component)]
pub struct ArmGoals {
    /// The arm.
    pub arm: EntityArm,
    /// One goal per joint: an angle and a stiffness, a range, or the stiffest / most compliant.
    pub goals: Vec<JointGoal>,
    /// The fraction of the muscles' damping the controller cancels, in `[0, 1)` (0 by default;
    /// the core's `GoalController::set_damping_compensation`: 0.5 takes an arm back to its
    /// goal in about two thirds of the time).
    pub damping_compensation: f32,
    /// Where the answer rests the arm unstably, the nearest stiffnesses that rest it stably
    /// (off by default; the core's `GoalController::set_stable_search`).
    pub stable_search: bool,
    controller: Option<GoalController>,
    last: Option<Result<ControlOutput, GoalError>>,
}

impl ArmGoals {
    /// Goals for `arm`; the controller is made once the arm's joints and muscles are in Rapier.
    pub fn new(arm: EntityArm, goals: Vec<JointGoal>) -> Self {
        Self {
            arm,
            goals,
            damping_compensation: 0.0,
            stable_search: false,
            controller: None,
            last: None,
        }
    }

    /// The same goals with `fraction` of the muscles' damping cancelled
    /// ([`Self::damping_compensation`]).
    #[must_use]
    pub fn with_damping_compensation(self, fraction: f32) -> Self {
        Self {
            damping_compensation: fraction,
            ..self
        }
    }

    /// The same goals, held stably where the muscles can ([`Self::stable_search`]).
    #[must_use]
    pub fn with_stable_search(self) -> Self {
        Self {
            stable_search: true,
            ..self
        }
    }

    /// Last frame's answer: the activations, whether the goals are reachable, what is held;
    /// or why there is none. `None` before the first solve.
    pub fn last(&self) -> Option<&Result<ControlOutput, GoalError>> {
        self.last.as_ref()
    }

    /// The controller, once made (its arm model, the stiffness window at a pose, ...).
    pub fn controller(&self) -> Option<&GoalController> {
        self.controller.as_ref()
    }
}

/// The core handles of an arm of entities, once bevy_rapier and the plugin have made them.
fn arm_handles(
    arm: &EntityArm,
    joints: &Query<(
        Option<&RapierImpulseJointHandle>,
        Option<&RapierMultibodyJointHandle>,
    )>,
    rapier: &RapierMuscles,
) -> Option<(Vec<JointHandle>, Vec<MuscleHandle>)> {
    let joint_handles = arm
        .joints
        .iter()
        .map(|&entity| match joints.get(entity).ok()? {
            (Some(impulse), _) => Some(JointHandle::Impulse(impulse.0)),
            (_, Some(multibody)) => Some(JointHandle::Multibody(multibody.0)),
            _ => None,
        })
        .collect::<Option<Vec<_>>>()?;
    let muscles = arm
        .muscles
        .iter()
        .map(|&m| rapier.muscle_world().handle(m))
        .collect::<Option<Vec<_>>>()?;
    Some((joint_handles, muscles))
}

/// For each [`ArmGoals`]: makes its controller once its arm is in Rapier (on a fixed base, or
/// on a moving one), then syncs it with the world, solves the goals and applies the
/// activations to the muscles. Runs in [`crate::MuscleSystems::Control`].
pub fn drive_goals(
    mut arms: Query<&mut ArmGoals>,
    joints: Query<(
        Option<&RapierImpulseJointHandle>,
        Option<&RapierMultibodyJointHandle>,
    )>,
    mut rapier: RapierMuscles,
) {
    for mut arm_goals in &mut arms {
        let arm_goals = &mut *arm_goals;
        if arm_goals.controller.is_none() {
            let Some((joint_handles, muscles)) = arm_handles(&arm_goals.arm, &joints, &rapier)
            else {
                continue;
            };
            let model = rapier.with_world(|world, set| {
                match ArmModel::new(world, set, &joint_handles, &muscles) {
                    Err(ModelError::FreeRoot) => {
                        ArmModel::on_moving_root(world, set, &joint_handles, &muscles)
                    }
                    other => other,
                }
            });
            match model {
                Some(Ok(model)) => arm_goals.controller = Some(GoalController::new(model)),
                Some(Err(error)) => {
                    arm_goals.last = Some(Err(error.into()));
                    continue;
                }
                None => continue,
            }
        }
        let (compensation, stable_search) =
            (arm_goals.damping_compensation, arm_goals.stable_search);
        let (Some(controller), goals) = (arm_goals.controller.as_mut(), &arm_goals.goals) else {
            continue;
        };
        let answer = rapier.with_world(|world, set| {
            if controller.damping_compensation() != compensation {
                controller.set_damping_compensation(compensation)?;
            }
            controller.set_stable_search(stable_search);
            controller.sync(world, set)?;
            let output = controller.solve_goals(goals)?;
            controller.apply(&output, set)?;
            Ok::<_, GoalError>(output)
        });
        if let Some(answer) = answer {
            arm_goals.last = Some(answer);
        }
    }
}
