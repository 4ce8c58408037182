//! What sets an arm's activations each frame: held values, or goals through a controller with a
//! small integral on the angle error.

use crate::error::SceneError;
use rapier_muscles::analysis::pps::PpsController;
use rapier_muscles::arm::ArmHandles;
use rapier_muscles::control::GoalController;
use rapier_muscles::math::Real;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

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
    pub(crate) fn drive(
        &mut self,
        world: &PhysicsWorld,
        muscles: &mut MuscleSet,
        arm: &ArmHandles,
        dt: Real,
    ) -> Result<(), SceneError> {
        self.controller.sync(world, muscles)?;
        let angles = self.controller.model().joint_angles(world);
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
