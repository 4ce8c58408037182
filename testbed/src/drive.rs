//! What sets an arm's activations each frame: held values, or goals through a controller (the
//! library's, with no loop of the demo's own).

use crate::error::SceneError;
use rapier_muscles::analysis::pps::PpsController;
use rapier_muscles::arm::ArmHandles;
use rapier_muscles::control::{GoalController, HeldGoal, JointGoal, StiffnessGoal};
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
    /// Per joint: the angle and the stiffness to hold it with.
    pub goals: Vec<JointGoal>,
    /// Which controller turns them into activations.
    pub method: Method,
    /// The last solve: every goal met by the static model (PPS: no activation clamped).
    pub reachable: bool,
    /// The last solve's angle and stiffness per joint (the inverse's; empty under PPS).
    pub held: Vec<HeldGoal>,
    controller: GoalController,
    /// The linear law, where the arm has a flexor-extensor pair per joint.
    pps: Option<PpsController>,
}

impl GoalDrive {
    /// A drive holding `goals` with the inverse, or `method` (PPS only where `pps` is given).
    pub fn new(
        controller: GoalController,
        pps: Option<PpsController>,
        goals: Vec<JointGoal>,
    ) -> Self {
        Self {
            goals,
            method: Method::Inverse,
            reachable: true,
            held: Vec::new(),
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
        match (self.method, &self.pps) {
            (Method::Pps, Some(pps)) => {
                let goals = exact_goals(&mut self.controller, &self.goals)?;
                let command = pps.apply(&goals, muscles, &arm.muscles)?;
                self.reachable = command.clamped_count() == 0;
                self.held.clear();
            }
            _ => {
                let output = self.controller.solve_goals(&self.goals)?;
                self.reachable = output.reachable;
                self.controller.apply(&output, muscles)?;
                self.held = output.held;
            }
        }
        Ok(())
    }
}

/// `goals` as (angle rad, stiffness N m/rad) for the PPS law: a stiffness asked for as a range,
/// an end or a fraction of the window is the one `controller` holds there.
fn exact_goals(
    controller: &mut GoalController,
    goals: &[JointGoal],
) -> Result<Vec<(Real, Real)>, SceneError> {
    let exact = |g: &JointGoal| match g.stiffness {
        StiffnessGoal::Exact(k) => Some((g.angle_rad, k)),
        _ => None,
    };
    if let Some(pairs) = goals.iter().map(exact).collect() {
        return Ok(pairs);
    }
    let held = controller.solve_goals(goals)?.held;
    Ok(goals
        .iter()
        .zip(held)
        .map(|(g, h)| (g.angle_rad, h.stiffness_nm_per_rad))
        .collect())
}

/// What sets an arm's activations.
#[derive(Clone, Debug)]
pub enum Drive {
    /// Activations held as set, N, in the arm's muscle order.
    Held(Vec<Real>),
    /// Goals through a controller.
    Goal(Box<GoalDrive>),
}
