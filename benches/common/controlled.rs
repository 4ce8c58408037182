//! 100 arms of the game world ([`super::game_world`], impulse joints) held at moving goals two
//! ways, for `benches/game.rs` and `benches/game_loop.rs`: by their muscles and a
//! [`GoalController`] each, and by Rapier's joint motors at the same angles and stiffnesses.

use super::game_world::{remove_muscle_drives, world_of_arms};
use rapier_muscles::arm::{ArmHandles, JointHandle, JointKind};
use rapier_muscles::control::{GoalController, JointGoal, GOAL_REST_TOLERANCE_RAD};
use rapier_muscles::math::Real;
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

/// How the goals move.
#[derive(Clone, Copy, Debug)]
pub enum GoalMotion {
    /// A new pose every second, each arm at its own moment (a game's pose changes).
    EverySecond,
    /// Every goal moves every frame.
    EveryFrame,
}

/// The stiffness goals, N m/rad (base, outer joint).
pub const STIFFNESS: [Real; 2] = [-20.0, -18.0];

/// Damping of the motors that stand for the muscles, N m s/rad.
const MOTOR_DAMPING: Real = 2.0;

/// Arm `arm`'s goal angles at `frame`, rad: inside the stiffness window of [`STIFFNESS`] (base
/// 0.1 to 0.2 rad, outer joint -0.4 to -0.2 rad).
pub fn goal_pose(motion: GoalMotion, arm: usize, frame: usize) -> [Real; 2] {
    let phase = arm as Real;
    let t = match motion {
        GoalMotion::EverySecond => ((frame + 7 * arm) / 60) as Real,
        GoalMotion::EveryFrame => frame as Real / 60.0,
    };
    [
        0.15 + 0.05 * (1.7 * t + phase).sin(),
        -0.3 + 0.1 * (2.3 * t + phase).sin(),
    ]
}

/// The mean over `arms` of the largest joint's distance from its goal at `frame`, rad.
fn mean_error(world: &PhysicsWorld, arms: &[ArmHandles], motion: GoalMotion, frame: usize) -> Real {
    let total: Real = arms
        .iter()
        .enumerate()
        .map(|(i, arm)| {
            let goal = goal_pose(motion, i, frame);
            let mut parent = world.bodies[arm.base].rotation().angle();
            (0..2)
                .map(|j| {
                    let child = world.bodies[arm.bodies[j]].rotation().angle();
                    let error = (child - parent - goal[j]).abs();
                    parent = child;
                    error
                })
                .fold(0.0, Real::max)
        })
        .sum();
    total / arms.len() as Real
}

/// The arms held by muscles and a controller each.
pub struct MuscleArms {
    pub world: PhysicsWorld,
    pub muscles: MuscleSet,
    pub controllers: Vec<GoalController>,
    pub arms: Vec<ArmHandles>,
    /// Solves that missed their goal so far.
    pub missed: u64,
}

impl MuscleArms {
    pub fn new() -> Self {
        let (world, muscles, arms) = world_of_arms(JointKind::Impulse);
        let controllers: Vec<GoalController> = arms
            .iter()
            .map(|arm| {
                let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
                GoalController::new(model)
            })
            .collect();
        Self {
            world,
            muscles,
            controllers,
            arms,
            missed: 0,
        }
    }

    /// The mean distance of the arms from their goals, rad (see [`mean_error`]).
    pub fn error(&self, motion: GoalMotion, frame: usize) -> Real {
        mean_error(&self.world, &self.arms, motion, frame)
    }

    /// One frame: per arm sync, solve and apply, then the muscle step and the physics step.
    pub fn frame(&mut self, motion: GoalMotion, frame: usize) {
        for (i, controller) in self.controllers.iter_mut().enumerate() {
            let pose = goal_pose(motion, i, frame);
            let goals = [0, 1].map(|j| JointGoal::exact(pose[j], STIFFNESS[j]));
            controller.sync(&mut self.world, &mut self.muscles).unwrap();
            let output = controller.solve_goals(&goals).unwrap();
            self.missed += u64::from(!output.reachable);
            controller.apply(&output, &mut self.muscles).unwrap();
        }
        self.muscles.step_world(&mut self.world).unwrap();
        self.world.step();
    }
}

/// The same arms held by Rapier's joint motors (the muscles' drives taken out): per joint a
/// position motor of the goal's stiffness, its target offset by gravity's torque at the goal
/// over that stiffness, so that the arm rests at the goal as the muscles hold it.
pub struct MotorArms {
    pub world: PhysicsWorld,
    pub arms: Vec<ArmHandles>,
    /// Per arm its model, for gravity's torque at the goal.
    models: Vec<ArmModel>,
    /// Per arm the motor targets, rad, and whether they changed since the last frame.
    targets: Vec<([Real; 2], bool)>,
}

impl MotorArms {
    pub fn new() -> Self {
        let (mut world, muscles, arms) = world_of_arms(JointKind::Impulse);
        remove_muscle_drives(&mut world, &arms);
        let models = arms
            .iter()
            .map(|arm| ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap())
            .collect();
        let targets = vec![([Real::NAN; 2], false); arms.len()];
        Self {
            world,
            arms,
            models,
            targets,
        }
    }

    /// The mean distance of the arms from their goals, rad (see [`mean_error`]).
    pub fn error(&self, motion: GoalMotion, frame: usize) -> Real {
        mean_error(&self.world, &self.arms, motion, frame)
    }

    /// The motor targets of `frame`'s goals (a game computes these where its goals change;
    /// benches leave them out of the motors' time, which favours the motors).
    pub fn set_goals(&mut self, motion: GoalMotion, frame: usize) {
        for (i, (model, target)) in self.models.iter().zip(&mut self.targets).enumerate() {
            let pose = goal_pose(motion, i, frame);
            let changed = frame == 60 || goal_pose(motion, i, frame - 1) != pose;
            target.1 = changed;
            if changed {
                let geometry = model.geometry(&pose);
                target.0 = [0, 1].map(|j| pose[j] + geometry.gravity_torque_nm(j) / STIFFNESS[j]);
            }
        }
    }

    /// One frame: the motors set where an arm's goal changed (as a game sets them), the arms
    /// that doze off their goal woken, then the physics step.
    pub fn frame(&mut self, motion: GoalMotion, frame: usize) {
        for (i, (arm, &(target, changed))) in self.arms.iter().zip(&self.targets).enumerate() {
            keep_awake_off_goal(&mut self.world, arm, goal_pose(motion, i, frame));
            if !changed {
                continue;
            }
            for (j, joint) in arm.joints.iter().enumerate() {
                let JointHandle::Impulse(h) = *joint else {
                    unreachable!("the arms are on impulse joints")
                };
                if let Some(joint) = self.world.impulse_joints.get_mut(h, true) {
                    joint.data.set_motor_position(
                        JointAxis::AngX,
                        target[j],
                        -STIFFNESS[j],
                        MOTOR_DAMPING,
                    );
                }
            }
        }
        self.world.step();
    }
}

/// Rapier puts a body to sleep once it has moved slower than its threshold for
/// `time_until_sleep`, which the motors' approach to a goal is, well off it: the arm is woken
/// while more than [`GOAL_REST_TOLERANCE_RAD`] from its goal, the rule [`GoalController::sync`]
/// keeps for the muscles.
fn keep_awake_off_goal(world: &mut PhysicsWorld, arm: &ArmHandles, goal: [Real; 2]) {
    let dt = world.integration_parameters.dt;
    let bodies = &mut world.bodies;
    let dozing = arm.bodies.iter().any(|&h| {
        let activation = bodies[h].activation();
        activation.sleeping || activation.time_since_can_sleep + dt >= activation.time_until_sleep
    });
    if !dozing {
        return;
    }
    let mut parent = bodies[arm.base].rotation().angle();
    let off = (0..2).any(|j| {
        let child = bodies[arm.bodies[j]].rotation().angle();
        let angle = child - parent;
        parent = child;
        (angle - goal[j]).abs() > GOAL_REST_TOLERANCE_RAD
    });
    if off {
        for &h in &arm.bodies {
            bodies[h].wake_up(true);
        }
    }
}
