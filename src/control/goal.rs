//! What a game asks of a joint ([`JointGoal`]) and what the controller's answer holds
//! ([`HeldGoal`]).

use crate::math::Real;
use crate::model::ModelError;
use serde::{Deserialize, Serialize};

/// The stiffness a joint should hold its goal angle with (`k_jj`, N m/rad, negative =
/// restoring).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum StiffnessGoal {
    /// This stiffness.
    Exact(Real),
    /// Any stiffness in `[low, high]`; among those, the least activation (least squares).
    Within([Real; 2]),
    /// The most restoring stiffness the muscles hold the angle with (where it needs a muscle
    /// at the activation where it starts to pull, the stiffness of its taut side).
    Stiffest,
    /// The least restoring stiffness (still restoring) the muscles hold the angle with. Where
    /// they can relax the joint to no stiffness at all, that is the window's restoring margin
    /// (1e-9 of the torque scale): a hold that barely restores; ask `Within` for a softness
    /// with a margin of your own.
    MostCompliant,
    /// This fraction of the way from the most compliant (0) to the stiffest (1) stiffness the
    /// muscles hold the angle with, through the ranges [`super::GoalController::reachable`]
    /// gives with their gaps skipped ([`crate::analysis::window::StiffnessWindow::at_fraction`]):
    /// a stiffness that follows the window as the pose changes, where a fixed one in N m/rad is
    /// out of reach at some poses, or holds them unstably. Each joint's window leaves the other
    /// joints' stiffness free: high fractions asked of several joints at once can be more than
    /// the muscles hold together, and the answer then moves them ([`Reach::StiffnessMoved`]).
    WindowFraction(Real),
}

/// A joint's goal: an angle, a stiffness, and how much it counts against the other joints'
/// goals when not all can be met.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointGoal {
    /// The angle, rad.
    pub angle_rad: Real,
    /// The stiffness at that angle.
    pub stiffness: StiffnessGoal,
    /// The weight of this joint's torque and stiffness errors (>= 0, default 1): a joint of
    /// weight 10 is held ten times closer than one of weight 1 where the muscles cannot hold
    /// both; 0 leaves the joint to the others.
    pub weight: Real,
}

impl JointGoal {
    /// `angle_rad` with stiffness `stiffness_nm_per_rad`, weight 1.
    #[must_use]
    pub fn exact(angle_rad: Real, stiffness_nm_per_rad: Real) -> Self {
        Self::with(angle_rad, StiffnessGoal::Exact(stiffness_nm_per_rad))
    }

    /// `angle_rad` with a stiffness in `[low, high]` N m/rad, weight 1.
    #[must_use]
    pub fn within(angle_rad: Real, low: Real, high: Real) -> Self {
        Self::with(angle_rad, StiffnessGoal::Within([low, high]))
    }

    /// `angle_rad` as stiff as the muscles allow, weight 1.
    #[must_use]
    pub fn stiffest(angle_rad: Real) -> Self {
        Self::with(angle_rad, StiffnessGoal::Stiffest)
    }

    /// `angle_rad` as compliant as the muscles allow (still restoring), weight 1.
    #[must_use]
    pub fn most_compliant(angle_rad: Real) -> Self {
        Self::with(angle_rad, StiffnessGoal::MostCompliant)
    }

    /// `angle_rad` with the stiffness `fraction` of the way from the most compliant (0) to the
    /// stiffest (1) the muscles allow there ([`StiffnessGoal::WindowFraction`]), weight 1.
    #[must_use]
    pub fn window_fraction(angle_rad: Real, fraction: Real) -> Self {
        Self::with(angle_rad, StiffnessGoal::WindowFraction(fraction))
    }

    /// The same goal with weight `weight`.
    #[must_use]
    pub fn weighted(self, weight: Real) -> Self {
        Self { weight, ..self }
    }

    fn with(angle_rad: Real, stiffness: StiffnessGoal) -> Self {
        Self {
            angle_rad,
            stiffness,
            weight: 1.0,
        }
    }

    /// Checks the goal of joint `index`: finite numbers, a weight >= 0, `low <= high`, a window
    /// fraction in `[0, 1]`.
    pub(crate) fn check(&self, index: usize) -> Result<(), ModelError> {
        let finite = match self.stiffness {
            StiffnessGoal::Exact(k) | StiffnessGoal::WindowFraction(k) => k.is_finite(),
            StiffnessGoal::Within([low, high]) => low.is_finite() && high.is_finite(),
            StiffnessGoal::Stiffest | StiffnessGoal::MostCompliant => true,
        };
        if !(finite && self.angle_rad.is_finite()) {
            return Err(ModelError::NonFiniteGoal { index });
        }
        if !(self.weight.is_finite() && self.weight >= 0.0) {
            return Err(ModelError::InvalidGoal {
                index,
                reason: format!("its weight is {}: give a finite weight >= 0", self.weight),
            });
        }
        if let StiffnessGoal::WindowFraction(fraction) = self.stiffness {
            if !(0.0..=1.0).contains(&fraction) {
                return Err(ModelError::InvalidGoal {
                    index,
                    reason: format!(
                        "its window fraction is {fraction}: give 0 (the most compliant) to 1 (the stiffest)"
                    ),
                });
            }
        }
        if let StiffnessGoal::Within([low, high]) = self.stiffness {
            if low > high {
                return Err(ModelError::InvalidGoal {
                    index,
                    reason: format!(
                        "its stiffness range [{low}, {high}] N m/rad is empty: give low <= high"
                    ),
                });
            }
        }
        Ok(())
    }
}

/// How a joint's goal was met.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reach {
    /// As asked.
    Met,
    /// At the goal angle, with the nearest stiffness the muscles hold it with; for a goal
    /// taken from the window (stiffest, most compliant, a fraction) where the muscles hold the
    /// angle with no restoring stiffness, the least activation's stiffness.
    StiffnessMoved,
    /// The muscles cannot hold the goal angles: the nearest pose they hold instead.
    AngleMoved,
    /// The joint is gone from the world ([`super::GoalController::sync`]): its goal is not
    /// used.
    Gone,
    /// The muscles hold no pose between the goal and where their answer rests the arm: the
    /// activations are the least-squares answer at the goal.
    NotHeld,
}

/// What the controller's answer holds at one joint: the goal where reachable, else the
/// nearest reachable goal.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldGoal {
    /// The angle held, rad.
    pub angle_rad: Real,
    /// The stiffness `k_jj` there, N m/rad.
    pub stiffness_nm_per_rad: Real,
    /// How the goal was met.
    pub reach: Reach,
}
