//! Where the muscles cannot hold the goal angles: a pose near them that they hold
//! ([`GoalController::solve_goals`]'s [`super::Reach::AngleMoved`]).

use super::solve::Balance;
use super::{
    GoalController, JointGoal, CONTROL_TOLERANCE, NEAREST_POSE_REACH_RAD,
    NEAREST_POSE_RESOLUTION_RAD, NEAREST_POSE_STEP_RAD,
};
use crate::analysis::equilibrium::Stability;
use crate::math::Real;
use crate::model::ModelError;

/// A pose the muscles hold, with the answer that holds it.
pub(super) struct Hold {
    pub pose: Vec<Real>,
    pub activations: Vec<Real>,
    pub balance: Balance,
}

impl GoalController {
    /// A pose near `angles` that the muscles hold, with its answer: the rays from `angles`
    /// along the torque `balance` (the answer at the goal) leaves unbalanced, the way it turns
    /// the arm and against it, then along every axis and diagonal of the joints ([`rays`]),
    /// are walked together in steps of [`NEAREST_POSE_STEP_RAD`] within the joint limits; the
    /// first pose held stably ([`crate::analysis::window::StiffnessWindow::held_stably`]) is bisected to the edge of
    /// what is held ([`NEAREST_POSE_RESOLUTION_RAD`]), and stepped on along its ray until the
    /// answer's whole stiffness matrix restores. `None` if no ray finds one within the joint
    /// limits and [`NEAREST_POSE_REACH_RAD`].
    pub(super) fn nearest_held(
        &mut self,
        goals: &[JointGoal],
        angles: &[Real],
        weights: &[Real],
        balance: &Balance,
    ) -> Result<Option<Hold>, ModelError> {
        let n = angles.len();
        let torque: Vec<Real> = (0..n).map(|j| weights[j] * balance.torques_nm[j]).collect();
        let largest = torque.iter().fold(0.0, |m: Real, t| m.max(t.abs()));
        let mut ways: Vec<Vec<Real>> = Vec::new();
        if largest > CONTROL_TOLERANCE * balance.scale_nm {
            for sign in [1.0, -1.0] {
                ways.push(torque.iter().map(|t| sign * t / largest).collect());
            }
        }
        ways.extend(rays(n));
        let mut open = vec![true; ways.len()];
        let mut far = NEAREST_POSE_STEP_RAD;
        while open.iter().any(|&o| o) && far <= NEAREST_POSE_REACH_RAD {
            for w in 0..ways.len() {
                if !open[w] {
                    continue;
                }
                if !self.within_limits(&along(angles, &ways[w], far)) {
                    open[w] = false;
                } else if self.window_at(&along(angles, &ways[w], far))?.held_stably() {
                    // This ray is done with, whether or not it ends in a hold.
                    open[w] = false;
                    if let Some(found) = self.hold_on(goals, angles, weights, &ways[w], far)? {
                        return Ok(Some(found));
                    }
                }
            }
            far += NEAREST_POSE_STEP_RAD;
        }
        Ok(None)
    }

    /// The edge of the held poses on `way` below `far` (held stably; one step nearer is
    /// not), then steps on until the answer's whole stiffness matrix restores: the pose, its
    /// answer and balance, or `None` at the joint limits.
    fn hold_on(
        &mut self,
        goals: &[JointGoal],
        angles: &[Real],
        weights: &[Real],
        way: &[Real],
        mut far: Real,
    ) -> Result<Option<Hold>, ModelError> {
        // `near` is not held, `far` is.
        let mut near = far - NEAREST_POSE_STEP_RAD;
        while far - near > NEAREST_POSE_RESOLUTION_RAD {
            let middle = 0.5 * (near + far);
            if middle <= near || middle >= far {
                break; // the precision's resolution of `t`
            }
            if self.window_at(&along(angles, way, middle))?.held_stably() {
                far = middle;
            } else {
                near = middle;
            }
        }
        while far <= NEAREST_POSE_REACH_RAD {
            let pose = along(angles, way, far);
            if !self.within_limits(&pose) {
                return Ok(None);
            }
            let geometry = self.model.geometry_with(&pose, false);
            let targets = self.targets(goals, &pose)?;
            let (answer, balance) = self.solve_warm(&geometry, weights, &targets);
            if balance.balanced(weights) && self.restores(&pose, &answer)? {
                return Ok(Some(Hold {
                    pose,
                    activations: answer,
                    balance,
                }));
            }
            far += NEAREST_POSE_STEP_RAD;
        }
        Ok(None)
    }

    fn within_limits(&self, pose: &[Real]) -> bool {
        pose.iter().enumerate().all(|(j, &q)| {
            let [lower, upper] = self.model.limits_rad(j);
            (lower..=upper).contains(&q)
        })
    }

    /// Every direction of the static model's whole stiffness matrix restores at `pose` under
    /// `activations` ([`crate::model::ArmModel::stability`]).
    fn restores(&self, pose: &[Real], activations: &[Real]) -> Result<bool, ModelError> {
        Ok(self.model.stability(pose, activations)? == Stability::Stable)
    }
}

/// `angles + t direction`.
fn along(angles: &[Real], direction: &[Real], t: Real) -> Vec<Real> {
    angles
        .iter()
        .zip(direction)
        .map(|(a, d)| a + t * d)
        .collect()
}

/// The directions [`GoalController::solve_goals`] looks for a held pose along besides the
/// torque's, each moving its largest joint by 1: every axis and diagonal of up to three
/// joints (`3^n - 1`), the axes of more.
fn rays(n: usize) -> Vec<Vec<Real>> {
    if n > 3 {
        return (0..2 * n)
            .map(|r| {
                let mut ray = vec![0.0; n];
                ray[r / 2] = if r % 2 == 0 { 1.0 } else { -1.0 };
                ray
            })
            .collect();
    }
    (1..3usize.pow(n as u32))
        .map(|code| {
            let mut digits = code;
            (0..n)
                .map(|_| {
                    let d = digits % 3;
                    digits /= 3;
                    [0.0, 1.0, -1.0][d]
                })
                .collect()
        })
        .collect()
}
