//! The PPS controller's evaluation (the paper's Tables II and IV): fresh reachable goals from
//! random rest states, each commanded and run to rest, and the errors per joint.

use super::{joint_pairs, pair_activations, Command, PpsController, PpsError};
use crate::analysis::equilibrium::RestState;
use crate::analysis::sweep::{run_sweep, SweepSettings};
use crate::arm::ArmSpec;
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// Per joint results of an evaluation (the layout of the paper's Tables II and IV).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointEvaluation {
    /// Joint name.
    pub joint: String,
    /// Mean of `|theta - theta_goal|`, rad.
    pub theta_err_mean: Real,
    /// Sample standard deviation of `|theta - theta_goal|`, rad.
    pub theta_err_std: Real,
    /// Mean of `|k - k_goal|`, N m/rad.
    pub k_err_mean: Real,
    /// Sample standard deviation of `|k - k_goal|`, N m/rad.
    pub k_err_std: Real,
    /// Range of the goal angles, rad.
    pub theta_goal_range: [Real; 2],
    /// Range of the goal stiffnesses, N m/rad.
    pub k_goal_range: [Real; 2],
    /// Commands with at least one clamped activation of this joint's pair.
    pub clamped: usize,
}

/// One evaluated goal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvaluatedGoal {
    /// Goals per joint: `(angle rad, stiffness N m/rad)`.
    pub goals: Vec<(Real, Real)>,
    /// The commanded activations.
    pub command: Command,
    /// Reached per joint: `(angle, stiffness)`.
    pub reached: Vec<(Real, Real)>,
}

/// The controller's performance on fresh reachable goals.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Per joint summary.
    pub joints: Vec<JointEvaluation>,
    /// Every goal and its outcome.
    pub goals: Vec<EvaluatedGoal>,
}

/// The `(angle, diagonal stiffness)` of every joint of a rest state.
#[must_use]
pub fn joint_goals(point: &RestState) -> Vec<(Real, Real)> {
    (0..point.angles_rad.len())
        .map(|j| (point.angles_rad[j], point.stiffness.matrix[j][j]))
        .collect()
}

fn mean_and_std(values: &[Real]) -> (Real, Real) {
    let n = values.len() as Real;
    let mean = values.iter().sum::<Real>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|v| (v - mean) * (v - mean)).sum::<Real>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

/// Evaluates `controller` on `targets` reachable goals (random activations with `seed`, run to
/// rest, give the goals), each command run to rest with the same settings.
pub fn evaluate(
    spec: &ArmSpec,
    controller: &PpsController,
    targets: usize,
    seed: u64,
    sweep: &SweepSettings,
) -> Result<Evaluation, PpsError> {
    let pairs = joint_pairs(spec)?;
    super::check_count("targets", targets)?;
    let goal_points = run_sweep(
        spec,
        &pair_activations(spec, &pairs, targets, seed),
        sweep,
        None,
    )?;
    let goals: Vec<Vec<(Real, Real)>> = goal_points.iter().map(joint_goals).collect();
    let commands: Vec<Command> = goals
        .iter()
        .map(|g| controller.command(g))
        .collect::<Result<_, _>>()?;
    let activations: Vec<Vec<Real>> = commands.iter().map(|c| c.activations.clone()).collect();
    let reached_points = run_sweep(spec, &activations, sweep, None)?;
    let outcomes: Vec<EvaluatedGoal> = goals
        .into_iter()
        .zip(commands)
        .zip(&reached_points)
        .map(|((goals, command), point)| EvaluatedGoal {
            goals,
            command,
            reached: joint_goals(point),
        })
        .collect();
    let joints = controller
        .joints
        .iter()
        .map(|pj| {
            let j = pj.pair.joint_index;
            let theta_err: Vec<Real> = outcomes
                .iter()
                .map(|o| (o.reached[j].0 - o.goals[j].0).abs())
                .collect();
            let k_err: Vec<Real> = outcomes
                .iter()
                .map(|o| (o.reached[j].1 - o.goals[j].1).abs())
                .collect();
            let (theta_err_mean, theta_err_std) = mean_and_std(&theta_err);
            let (k_err_mean, k_err_std) = mean_and_std(&k_err);
            let range = |f: &dyn Fn(&EvaluatedGoal) -> Real| {
                outcomes.iter().fold([Real::MAX, Real::MIN], |[lo, hi], o| {
                    [lo.min(f(o)), hi.max(f(o))]
                })
            };
            JointEvaluation {
                joint: pj.pair.joint.clone(),
                theta_err_mean,
                theta_err_std,
                k_err_mean,
                k_err_std,
                theta_goal_range: range(&|o| o.goals[j].0),
                k_goal_range: range(&|o| o.goals[j].1),
                clamped: outcomes
                    .iter()
                    .filter(|o| {
                        o.command.clamped[pj.pair.flexor] || o.command.clamped[pj.pair.extensor]
                    })
                    .count(),
            }
        })
        .collect();
    Ok(Evaluation {
        joints,
        goals: outcomes,
    })
}
