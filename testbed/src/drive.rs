//! What sets an arm's activations each frame: held values, or goals through a controller (the
//! library's, with no loop of the demo's own).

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

/// Goals per joint turned into activations every frame.
#[derive(Clone, Debug)]
pub struct GoalDrive {
    /// Per joint: angle (rad) and stiffness `k_jj` (N m/rad, negative = restoring).
    pub goals: Vec<(Real, Real)>,
    /// Which controller turns them into activations.
    pub method: Method,
    /// The last solve: every goal met by the static model (PPS: no activation clamped).
    pub reachable: bool,
    controller: GoalController,
    /// The linear law, where the arm has a flexor-extensor pair per joint.
    pps: Option<PpsController>,
}

impl GoalDrive {
    /// A drive holding `goals` with the inverse, or `method` (PPS only where `pps` is given).
    pub fn new(
        controller: GoalController,
        pps: Option<PpsController>,
        goals: Vec<(Real, Real)>,
    ) -> Self {
        Self {
            goals,
            method: Method::Inverse,
            reachable: true,
            controller,
            pps,
        }
    }

    /// The PPS controller the drive uses when [`Method::Pps`] is chosen, if the arm has one.
    #[must_use]
    pub fn pps(&self) -> Option<&PpsController> {
        self.pps.as_ref()
    }

    /// Sets the activations of `muscles` for this frame from the goals (the controller synced
    /// with the world first: its gravity, root and sleep).
    pub(crate) fn drive(
        &mut self,
        world: &mut PhysicsWorld,
        muscles: &mut MuscleSet,
        arm: &ArmHandles,
    ) -> Result<(), SceneError> {
        self.controller.sync(world, muscles)?;
        let goals = &self.goals;
        match (self.method, &self.pps) {
            (Method::Pps, Some(pps)) => {
                let command = pps.apply(goals, muscles, &arm.muscles)?;
                self.reachable = command.clamped_count() == 0;
            }
            _ => {
                let output = self.controller.solve(goals)?;
                self.reachable = output.reachable;
                self.controller.apply(&output, muscles)?;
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
