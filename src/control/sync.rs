//! [`GoalController::sync`]: the controller brought up to date with the world (gravity, a moving
//! root, the arm's parts that are gone), and the arm kept awake while it is off a reached goal.

use super::GoalController;
use crate::math::{within, Real};
use crate::model::ModelError;
use crate::muscle::MuscleSet;
use crate::rapier::dynamics::RigidBody;
use crate::rapier::pipeline::PhysicsWorld;

/// How far from a reached goal, rad, [`GoalController::sync`] keeps an arm awake: above the
/// rest's rounding in either precision (1e-13 rad in f64, 2e-6 in f32 on impulse joints).
pub const GOAL_REST_TOLERANCE_RAD: Real = 1e-5;

/// The model's joints and muscles as indices into the arm the controller was made for.
#[derive(Clone, Debug)]
pub(super) struct ArmParts {
    pub(super) joints: Vec<usize>,
    pub(super) muscles: Vec<usize>,
    pub(super) joint_count: usize,
    pub(super) muscle_count: usize,
}

impl ArmParts {
    /// An error unless `got` values (`what`) are one per joint of the whole arm.
    pub(super) fn check_joints(&self, what: &'static str, got: usize) -> Result<(), ModelError> {
        if got == self.joint_count {
            return Ok(());
        }
        Err(ModelError::WrongCount {
            what,
            got,
            expected: self.joint_count,
        })
    }
}

impl GoalController {
    /// Brings the controller up to date with the world; call it once a frame before
    /// [`Self::solve`]. It takes the world's gravity and a moving root's pose
    /// ([`crate::model::ArmModel::refresh`]), and drops the joints and muscles of the arm that are gone (a
    /// despawned limb, a muscle removed from the set) so that the rest of the arm keeps its
    /// goals. Returns `true` if it dropped anything. Goals and activations keep the order of
    /// the arm the controller was made for; a dropped joint's goal is not used, a dropped
    /// muscle's activation is 0.
    ///
    /// It also keeps the arm awake while the last solve's goals are reachable and the arm is
    /// more than [`GOAL_REST_TOLERANCE_RAD`] from them: Rapier puts a body to sleep once it has
    /// moved slower than its threshold for `time_until_sleep`, and the last of an approach to a
    /// goal is that slow. At its goal the arm sleeps (the muscles leave a sleeping arm at rest
    /// asleep), and anything that wakes it (a hit, a new goal) gets it back to its goal.
    ///
    /// Errors: [`ModelError::MissingRoot`] once the arm's root is gone, [`ModelError::NoJoints`]
    /// once no joint of the arm is left.
    pub fn sync(
        &mut self,
        world: &mut PhysicsWorld,
        muscles: &mut MuscleSet,
    ) -> Result<bool, ModelError> {
        let dropped = self.sync_parts(world, muscles)?;
        let at_rest = self.keep_awake_off_goal(world);
        if at_rest != self.at_rest {
            for body in self.model.child_bodies().chain([self.model.root]) {
                muscles.set_at_rest(body, at_rest);
            }
            self.at_rest = at_rest;
        }
        Ok(dropped)
    }

    /// Wakes the arm's bodies that sleep, or would at the next step, while the arm is off a
    /// reached goal (see [`Self::sync`]); returns whether the arm rests at its goal (as last
    /// found when it was about to doze off).
    fn keep_awake_off_goal(&self, world: &mut PhysicsWorld) -> bool {
        let Some(goal) = &self.reached_goal else {
            return false;
        };
        let dt = world.integration_parameters.dt;
        let dozing = |body: &RigidBody| {
            let activation = body.activation();
            activation.sleeping
                || activation.time_since_can_sleep + dt >= activation.time_until_sleep
        };
        let bodies = &world.bodies;
        if !self
            .model
            .child_bodies()
            .any(|h| bodies.get(h).is_some_and(dozing))
        {
            return self.at_rest;
        }
        let angles = self.model.joint_angles(world);
        let off = angles
            .iter()
            .zip(goal)
            .any(|(angle, goal)| !within(angle - goal, GOAL_REST_TOLERANCE_RAD));
        if off {
            for handle in self.model.child_bodies() {
                if let Some(body) = world.bodies.get_mut(handle) {
                    body.wake_up(true);
                }
            }
        }
        !off
    }

    /// The structural part of [`Self::sync`]: drops what is gone, returns `true` if it did.
    fn sync_parts(
        &mut self,
        world: &PhysicsWorld,
        muscles: &MuscleSet,
    ) -> Result<bool, ModelError> {
        let Some(whole) = self.model.refresh(world, muscles)? else {
            return Ok(false);
        };
        let model = self.model.with_parts(world, muscles, &whole)?;
        let (n, m) = (self.model.joint_count(), self.model.muscle_count());
        let parts = self.parts.get_or_insert_with(|| ArmParts {
            joints: (0..n).collect(),
            muscles: (0..m).collect(),
            joint_count: n,
            muscle_count: m,
        });
        parts.joints = whole.joints.iter().map(|&j| parts.joints[j]).collect();
        parts.muscles = whole.muscles.iter().map(|&k| parts.muscles[k]).collect();
        self.off = whole.muscles.iter().map(|&k| self.off[k]).collect();
        self.held = vec![None; whole.muscles.len()];
        self.reached_goal = None;
        self.last = None;
        self.model = model;
        Ok(true)
    }
}
