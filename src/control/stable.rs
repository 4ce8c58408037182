//! [`GoalController::set_stable_search`]: where the answer holds the goal angles but rests
//! there unstably (each joint restoring, their coupling not), the nearest stiffness goals in the
//! window whose answer rests stably, and firmly enough to come back to.
//!
//! The candidates are a grid of window fractions per joint ([`StiffnessWindow::at_fraction`],
//! [`STABLE_SEARCH_STEPS`] steps), each solved by the active set (a candidate the muscles do
//! not hold together is left). Of those whose answer meets its goals and rests
//! stably ([`ArmModel::stability`]), the nearest to the fractions of the stiffness the first
//! answer held (squared distance, each joint's term times its weight) whose margin (the
//! stiffness matrix's least restoring eigenvalue) is at least [`STABLE_MARGIN_SHARE`] of the
//! best margin among them: a barely stable rest is one the arm creeps back to for a minute.
//!
//! [`ArmModel::stability`]: crate::model::ArmModel::stability

use super::solve::Target;
use super::{targets_in, ControlOutput, GoalController, JointGoal, Reach, StiffnessGoal};
use crate::analysis::equilibrium::Stability;
use crate::analysis::window::StiffnessWindow;
use crate::math::Real;
use crate::model::{ModelError, PathGeometry};

/// Steps of the grid of window fractions per joint for arms of up to three joints (11 fractions
/// each, 0 to 1); more joints get fewer, so that a search solves at most 1331 candidates (arms
/// of more than ten joints are not searched).
pub const STABLE_SEARCH_STEPS: usize = 10;

/// The least share of the best margin among the stable candidates the one taken has.
pub const STABLE_MARGIN_SHARE: Real = 0.5;

/// The most candidates one search solves.
const MOST_CANDIDATES: usize = (STABLE_SEARCH_STEPS + 1).pow(3);

impl GoalController {
    /// Has [`Self::solve_goals`] look for a stable answer where its answer holds the goal
    /// angles unstably (off by default): the nearest stiffnesses in each joint's window whose
    /// answer rests stably with a margin, with [`Reach::StiffnessMoved`] on the joints whose
    /// stiffness moved (see the module docs; a search solves up to 1331 candidates, once per
    /// new goal). Where no candidate is stable the answer stays as it was: [`Self::stability`]
    /// says so.
    pub fn set_stable_search(&mut self, on: bool) {
        if self.stable_search != on {
            self.last = None;
        }
        self.stable_search = on;
    }

    /// Whether [`Self::solve_goals`] looks for a stable answer.
    #[must_use]
    pub fn stable_search(&self) -> bool {
        self.stable_search
    }

    /// The nearest stable answer to `output` (the model's joints' goals), if `output` holds
    /// the goal angles unstably and a candidate rests stably.
    pub(super) fn stable_nearby(
        &mut self,
        goals: &[JointGoal],
        output: &ControlOutput,
        geometry: &mut PathGeometry,
    ) -> Result<Option<ControlOutput>, ModelError> {
        let at_goal = output
            .held
            .iter()
            .all(|h| matches!(h.reach, Reach::Met | Reach::StiffnessMoved));
        let angles: Vec<Real> = goals.iter().map(|g| g.angle_rad).collect();
        if !at_goal || self.model.stability(&angles, &output.activations)? == Stability::Stable {
            return Ok(None);
        }
        let window = self.window_at(&angles)?;
        let Some(asked) = (0..goals.len())
            .map(|j| window.fraction_of(j, output.held[j].stiffness_nm_per_rad))
            .collect::<Option<Vec<Real>>>()
        else {
            return Ok(None);
        };
        let (held, reached_goal) = (self.held.clone(), self.reached_goal.clone());
        self.model.geometry_into(&angles, false, geometry);
        let weights: Vec<Real> = goals.iter().map(|g| g.weight).collect();
        // Per stable candidate: its goals and its margin, nearest first.
        let mut stable: Vec<(Vec<JointGoal>, Real)> = Vec::new();
        let Some(grid) = candidates(goals, &asked) else {
            return Ok(None);
        };
        for fractions in grid {
            let Some(trial) = exact_goals(goals, &window, &fractions) else {
                continue;
            };
            let Some(activations) = self.solve_met(geometry, &weights, &trial) else {
                continue;
            };
            let (stability, margin) = self.model.stability_margin(&angles, &activations)?;
            if stability == Stability::Stable {
                stable.push((trial, margin));
            }
        }
        let best = stable.iter().map(|s| s.1).fold(0.0, Real::max);
        let Some((trial, _)) = stable
            .into_iter()
            .find(|s| s.1 >= STABLE_MARGIN_SHARE * best)
        else {
            (self.held, self.reached_goal) = (held, reached_goal);
            return Ok(None);
        };
        let mut answer = self.solve_in(&trial, geometry)?;
        for (new, old) in answer.held.iter_mut().zip(&output.held) {
            let moved = (new.stiffness_nm_per_rad - old.stiffness_nm_per_rad).abs()
                > STIFFNESS_SAME * old.stiffness_nm_per_rad.abs().max(1.0);
            new.reach = if moved {
                Reach::StiffnessMoved
            } else {
                old.reach
            };
        }
        answer.reachable = answer
            .held
            .iter()
            .zip(goals)
            .all(|(h, g)| g.weight == 0.0 || h.reach == Reach::Met);
        // The stiffness error against the goals asked, not the candidate's.
        let targets = targets_in(goals, Some(&window));
        answer.stiffness_residual_nm_per_rad = (0..goals.len())
            .filter(|&j| goals[j].weight > 0.0)
            .map(|j| targets[j].miss(answer.held[j].stiffness_nm_per_rad))
            .fold(0.0, Real::max);
        Ok(Some(answer))
    }

    /// The activations that meet `trial`'s exact goals at the pose of `geometry` by the active
    /// set (from the last bounds, then from none), or `None`: a candidate out of reach is
    /// left, without the exhaustive solve's nearest answer.
    fn solve_met(
        &mut self,
        geometry: &PathGeometry,
        weights: &[Real],
        trial: &[JointGoal],
    ) -> Option<Vec<Real>> {
        let targets: Vec<Target> = trial
            .iter()
            .map(|g| match g.stiffness {
                StiffnessGoal::Exact(k) => Target::Exact(k),
                _ => Target::Free,
            })
            .collect();
        for attempt in 0..2 {
            if attempt == 1 {
                self.held.iter_mut().for_each(|h| *h = None);
            }
            let answer = self.solve_at(geometry, weights, &targets);
            let balance = self.balance(geometry, &answer);
            let met = balance.balanced(weights)
                && (0..targets.len()).all(|j| weights[j] == 0.0 || balance.meets(j, targets[j]));
            if met {
                return Some(answer);
            }
        }
        None
    }
}

/// A stiffness this close (relative, at least 1 N m/rad) to the one asked has not moved.
const STIFFNESS_SAME: Real = 1e-6;

/// The grid of window fractions, nearest to `asked` first (weighted squared distance; ties in
/// grid order); `None` for arms of more joints than a grid of two fractions each (`2^n`) keeps
/// within the most candidates (ten).
fn candidates(goals: &[JointGoal], asked: &[Real]) -> Option<Vec<Vec<Real>>> {
    let n = goals.len();
    let mut steps = STABLE_SEARCH_STEPS;
    while steps > 1
        && (steps + 1)
            .checked_pow(n as u32)
            .is_none_or(|c| c > MOST_CANDIDATES)
    {
        steps -= 1;
    }
    let count = (steps + 1)
        .checked_pow(n as u32)
        .filter(|&c| c <= MOST_CANDIDATES)?;
    let mut grid: Vec<(Real, Vec<Real>)> = (0..count)
        .map(|mut index| {
            let fractions: Vec<Real> = (0..n)
                .map(|_| {
                    let i = index % (steps + 1);
                    index /= steps + 1;
                    i as Real / steps as Real
                })
                .collect();
            let distance = fractions
                .iter()
                .zip(asked)
                .zip(goals)
                .map(|((f, a), g)| g.weight * (f - a) * (f - a))
                .sum();
            (distance, fractions)
        })
        .collect();
    grid.sort_by(|a, b| a.0.total_cmp(&b.0));
    Some(grid.into_iter().map(|(_, fractions)| fractions).collect())
}

/// `goals` with exact stiffnesses at `fractions` of each joint's window.
fn exact_goals(
    goals: &[JointGoal],
    window: &StiffnessWindow,
    fractions: &[Real],
) -> Option<Vec<JointGoal>> {
    goals
        .iter()
        .zip(fractions)
        .enumerate()
        .map(|(j, (goal, &f))| {
            let k = window.at_fraction(j, f)?;
            Some(JointGoal {
                stiffness: StiffnessGoal::Exact(k),
                ..*goal
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_is_nearest_first_and_bounded() {
        let goals = |n: usize| vec![JointGoal::window_fraction(0.0, 0.5); n];
        let two = candidates(&goals(2), &[0.72, 0.31]).unwrap();
        assert_eq!(two.len(), 121);
        assert_eq!(two[0], vec![0.7, 0.3]);
        let distance = |f: &Vec<Real>| (f[0] - 0.72).powi(2) + (f[1] - 0.31).powi(2);
        assert!(two.windows(2).all(|w| distance(&w[0]) <= distance(&w[1])));
        // Four joints: 6 fractions each (1296 candidates); eleven: 2^11 > 1331, no search.
        assert_eq!(candidates(&goals(4), &[0.5; 4]).unwrap().len(), 1296);
        assert_eq!(candidates(&goals(10), &[0.5; 10]).unwrap().len(), 1024);
        assert!(candidates(&goals(11), &[0.5; 11]).is_none());
        // A joint of weight 0 does not count in the distance.
        let mut free = goals(2);
        free[1].weight = 0.0;
        let first = &candidates(&free, &[0.72, 0.31]).unwrap()[0];
        assert_eq!(first[0], 0.7);
    }
}
