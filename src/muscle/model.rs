//! [`MuscleModel`]: the force law a muscle follows, and what the static model and the step ask
//! of it. A new model is a variant here and a module of its own beside [`crate::hill`] and
//! [`crate::mujoco`]; the analysis only sees [`SteadyMuscle`] and [`SteadyAffine`].

use crate::error::ParameterError;
use crate::hill::HillParams;
use crate::math::Real;
use crate::mujoco::MujocoMuscle;
use serde::{Deserialize, Serialize};

/// A muscle whose steady drive is within this of zero sits on its slack threshold, N (the linear
/// model's one-sided stiffness; see [`crate::model::StaticState`]).
pub const THRESHOLD_TOLERANCE_N: Real = 1e-9;

/// Which force law a muscle follows, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum MuscleModel {
    /// The paper's linear Hill model (eq. 1): a tension state with series and parallel springs
    /// and a damper; the activation is a force, N.
    Linear(HillParams),
    /// MuJoCo's muscle: force-length-velocity curves over a length range and activation
    /// dynamics; the activation is MuJoCo's control, in `[0, 1]`.
    Mujoco(MujocoMuscle),
}

impl Default for MuscleModel {
    fn default() -> Self {
        Self::Linear(HillParams::CAT_FEMUR)
    }
}

/// One muscle's steady state (held length, activation settled) at a path length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteadyMuscle {
    /// The quantity whose sign decides taut or slack, N: `Kp x + A` for the linear model, the
    /// tension itself for MuJoCo's.
    pub drive_n: Real,
    /// Steady tension, N.
    pub tension_n: Real,
    /// `dT/dl` of the steady tension, N/m (0 when slack).
    pub slope_n_per_m: Real,
    /// The muscle pulls.
    pub taut: bool,
    /// On the linear model's slack threshold (the stiffness is one-sided there).
    pub on_threshold: bool,
}

/// A muscle's steady tension and slope at a fixed length as affine functions of its activation
/// `A`: `T = tension_n + tension_per_activation A`, `dT/dl = slope_n_per_m +
/// slope_per_activation A` (what the goal controller solves for at a goal pose).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SteadyAffine {
    pub(crate) tension_n: Real,
    pub(crate) tension_per_activation: Real,
    pub(crate) slope_n_per_m: Real,
    pub(crate) slope_per_activation: Real,
}

impl SteadyAffine {
    /// The tension (N) at activation `a`, before the clamp at zero.
    pub(crate) fn tension_at(&self, a: Real) -> Real {
        self.tension_n + self.tension_per_activation * a
    }
}

impl MuscleModel {
    /// The model's name in model files (`linear`, `mujoco`).
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Linear(_) => "linear",
            Self::Mujoco(_) => "mujoco",
        }
    }

    /// The linear model's constants, if this is one.
    #[must_use]
    pub fn linear(&self) -> Option<&HillParams> {
        match self {
            Self::Linear(params) => Some(params),
            Self::Mujoco(_) => None,
        }
    }

    /// MuJoCo's parameters, if this is MuJoCo's muscle.
    #[must_use]
    pub fn mujoco(&self) -> Option<&MujocoMuscle> {
        match self {
            Self::Mujoco(muscle) => Some(muscle),
            Self::Linear(_) => None,
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), ParameterError> {
        match self {
            Self::Linear(params) => params.validate(),
            Self::Mujoco(muscle) => muscle.validate(),
        }
    }

    /// The same model `factor` times as strong: every force scales, every time constant stays.
    #[must_use]
    pub fn scaled(&self, factor: Real) -> Self {
        match self {
            Self::Linear(params) => Self::Linear(params.scaled(factor)),
            Self::Mujoco(muscle) => Self::Mujoco(muscle.scaled(factor)),
        }
    }

    /// `true` if the activation is a force that [`crate::muscle::MuscleBuilder::strength`]
    /// scales (the linear model); MuJoCo's control stays in `[0, 1]`.
    #[must_use]
    pub fn activation_is_force(&self) -> bool {
        matches!(self, Self::Linear(_))
    }

    /// The steady state at path length `length_m` (m, the linear model's rest length
    /// `rest_length_m`) and activation `activation`.
    #[must_use]
    pub fn steady(&self, length_m: Real, rest_length_m: Real, activation: Real) -> SteadyMuscle {
        match self {
            Self::Linear(params) => {
                let drive = params.steady_drive(length_m - rest_length_m, activation);
                let taut = drive > THRESHOLD_TOLERANCE_N;
                SteadyMuscle {
                    drive_n: drive,
                    tension_n: if taut { params.gain() * drive } else { 0.0 },
                    slope_n_per_m: if taut {
                        params.effective_stiffness()
                    } else {
                        0.0
                    },
                    taut,
                    on_threshold: drive.abs() <= THRESHOLD_TOLERANCE_N,
                }
            }
            Self::Mujoco(_) => {
                let affine = self.steady_affine(length_m, rest_length_m);
                let tension = affine.tension_at(activation).max(0.0);
                let taut = tension > 0.0;
                SteadyMuscle {
                    drive_n: tension,
                    tension_n: tension,
                    slope_n_per_m: if taut {
                        affine.slope_n_per_m + affine.slope_per_activation * activation
                    } else {
                        0.0
                    },
                    taut,
                    on_threshold: false,
                }
            }
        }
    }

    /// The activation that makes a muscle lengthening at `velocity` (m/s, path length
    /// `length_m`) pull as if `fraction` (in `[0, 1)`) of its velocity-dependent force were
    /// gone, from `activation` (before the activation's bounds): the linear model's damper
    /// `b dl/dt` enters its tension as the activation does, so `A - fraction b dl/dt`;
    /// MuJoCo's force-velocity factor `FV` scales the activation's pull, so
    /// `a (fraction + (1 - fraction) FV) / FV`. At rest (`velocity` 0) it is `activation`.
    #[must_use]
    pub fn damping_compensated(
        &self,
        activation: Real,
        length_m: Real,
        velocity: Real,
        fraction: Real,
    ) -> Real {
        match self {
            Self::Linear(params) => activation - fraction * params.b * velocity,
            Self::Mujoco(muscle) => {
                let at_rest = muscle.mujoco_gain(length_m, 0.0);
                let fv = muscle.mujoco_gain(length_m, velocity) / at_rest;
                // No pull to scale (past the length range, or shortening at `vmax`).
                if at_rest == 0.0 || fv.is_nan() || fv <= 0.0 {
                    return activation;
                }
                activation * (fraction + (1.0 - fraction) * fv) / fv
            }
        }
    }

    /// The slope a muscle on its slack threshold has on its taut side, N/m.
    #[must_use]
    pub(crate) fn threshold_slope(&self) -> Real {
        match self {
            Self::Linear(params) => params.effective_stiffness(),
            Self::Mujoco(_) => 0.0,
        }
    }

    /// [`SteadyAffine`] at path length `length_m`.
    #[must_use]
    pub(crate) fn steady_affine(&self, length_m: Real, rest_length_m: Real) -> SteadyAffine {
        match self {
            Self::Linear(params) => {
                let gain = params.gain();
                SteadyAffine {
                    tension_n: gain * params.kp * (length_m - rest_length_m),
                    tension_per_activation: gain,
                    slope_n_per_m: params.effective_stiffness(),
                    slope_per_activation: 0.0,
                }
            }
            Self::Mujoco(muscle) => {
                let ((tension_n, tension_per_activation), (slope_n_per_m, slope_per_activation)) =
                    muscle.steady_affine(length_m);
                SteadyAffine {
                    tension_n,
                    tension_per_activation,
                    slope_n_per_m,
                    slope_per_activation,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rounding of a few operations on values of order 1 to 100, in either precision.
    const ROUNDING: Real = if cfg!(feature = "f64") { 1e-12 } else { 1e-4 };

    #[test]
    fn the_linear_models_compensation_takes_that_fraction_off_its_damper() {
        let params = HillParams::CAT_FEMUR;
        let model = MuscleModel::Linear(params);
        let (x, a) = (0.02, 3.0);
        for v in [-0.4, 0.0, 0.2] {
            let compensated = model.damping_compensated(a, 0.3, v, 0.5);
            // The drive of eq. 1 with the compensated activation: half the damper's term.
            let drive = params.kp * x + params.b * v + compensated;
            let wanted = params.kp * x + 0.5 * params.b * v + a;
            assert!(
                (drive - wanted).abs() <= ROUNDING * wanted.abs().max(1.0),
                "{v}"
            );
        }
        assert_eq!(model.damping_compensated(a, 0.3, 0.0, 0.5), a);
    }

    #[test]
    fn mujocos_compensation_takes_that_fraction_off_its_force_velocity_factor() {
        let muscle = MujocoMuscle::new(100.0, [0.2, 0.4]);
        let model = MuscleModel::Mujoco(muscle);
        let (length, act, fraction) = (0.3, 0.4, 0.5);
        // The activation's pull, less the passive force (which has no velocity in it).
        let active = |a: Real, v: Real| {
            muscle.force(length, v, a).tension_n - muscle.force(length, v, 0.0).tension_n
        };
        for v in [-0.3, -0.05, 0.1, 0.5] {
            let compensated = model.damping_compensated(act, length, v, fraction);
            let wanted = fraction * active(act, 0.0) + (1.0 - fraction) * active(act, v);
            let got = active(compensated, v);
            assert!(
                (got - wanted).abs() <= ROUNDING * wanted.abs(),
                "{v}: {got} vs {wanted}"
            );
            // Shortening, the muscle pulls harder than its activation alone would; lengthening, less.
            assert_eq!(compensated > act, v < 0.0, "{v}");
        }
        assert_eq!(model.damping_compensated(act, length, 0.0, fraction), act);
    }
}
