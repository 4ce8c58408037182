//! [`StaticState`]: the torques, stiffness and muscle tensions of an [`ArmModel`] at one pose
//! with steady-state tensions (paper eq. 2 and beyond).
//!
//! | term | formula | unit |
//! |---|---|---|
//! | steady tension, linear model | `T_m = max(0, Ks/(Ks+Kp) (Kp (l_m - l_rest) + A_m))` | N |
//! | its slope | `dT_m/dl = keff = Ks Kp / (Ks + Kp)` (taut), 0 (slack) | N/m |
//! | steady tension, MuJoCo's | `T_m = F0 (A_m FL(L) + FP(L))` ([`crate::mujoco`]) | N |
//! | its slope | `dT_m/dl = F0 (A_m FL'(L) + FP'(L)) / L0` | N/m |
//! | torque | `tau = sum_m T_m r_m + tau_g`, `r_m = -dl_m/dq` | N m |
//! | elastic term | `-sum_m dT_m/dl r_m r_m^T` | N m/rad |
//! | geometric term | `sum_m T_m dr_m/dq = -sum_m T_m Hess(l_m)` | N m/rad |
//! | gravity term | `-sum_b m_b g . (c_b - a_deeper(i,j))` | N m/rad |
//! | stiffness | elastic + geometric + gravity | N m/rad |
//!
//! Negative stiffness = restoring. A linear muscle whose steady drive `Kp x + A` is within
//! [`THRESHOLD_TOLERANCE_N`](crate::muscle::THRESHOLD_TOLERANCE_N) of zero sits on its slack threshold: it turns taut on one side, so
//! the stiffness is one-sided there; the state flags it and gives the left and right diagonals.

use super::arm_model::{ArmModel, ModelMuscle};
use super::error::ModelError;
use super::geometry::PathGeometry;
use crate::math::Real;
use crate::muscle::SteadyAffine;
use serde::{Deserialize, Serialize};

/// The steady state of one muscle at a pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StaticMuscle {
    /// Path length, m.
    pub length_m: Real,
    /// Steady drive, N: `Kp (l - l_rest) + A` for the linear model (its sign decides taut or
    /// slack), the tension for MuJoCo's.
    pub drive_n: Real,
    /// Steady tension, N.
    pub tension_n: Real,
    /// `dT/dl` of the steady tension, N/m (0 when slack).
    pub slope_n_per_m: Real,
    /// Drive above the threshold tolerance: the muscle pulls and stiffens.
    pub taut: bool,
    /// Drive within the threshold tolerance of zero.
    pub on_threshold: bool,
}

/// The stiffness matrix at a pose and how it is made up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stiffness {
    /// `k_ij = d tau_i / d theta_j`, N m/rad, `[i][j]` over the arm's joints.
    pub matrix: Vec<Vec<Real>>,
    /// The elastic part `-sum dT/dl r r^T`, N m/rad.
    pub elastic: Vec<Vec<Real>>,
    /// The geometric part `sum T dr/dtheta`, N m/rad.
    pub geometric: Vec<Vec<Real>>,
    /// The part of gravity, N m/rad; not written when the arm has no gravity.
    #[serde(default, skip_serializing_if = "all_zero")]
    pub gravity: Vec<Vec<Real>>,
    /// Steady tensions, N, the arm's muscle order.
    pub tensions_n: Vec<Real>,
    /// Per muscle: on its slack threshold (the matrix is one-sided there).
    pub on_threshold: Vec<bool>,
    /// `true` if any muscle is on its threshold.
    pub one_sided: bool,
    /// Diagonal as each angle decreases (left derivative), N m/rad.
    pub diagonal_left: Vec<Real>,
    /// Diagonal as each angle increases (right derivative), N m/rad.
    pub diagonal_right: Vec<Real>,
}

impl Stiffness {
    /// The diagonal `k_ii`, N m/rad.
    #[must_use]
    pub fn diagonal(&self) -> Vec<Real> {
        (0..self.matrix.len()).map(|i| self.matrix[i][i]).collect()
    }
}

fn all_zero(matrix: &[Vec<Real>]) -> bool {
    matrix.iter().flatten().all(|&k| k == 0.0)
}

/// What the muscles (at steady tension) and gravity do at one pose and activations.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticState {
    /// Generalized joint torques, muscles plus gravity, N m (zero at a rest).
    pub torques_nm: Vec<Real>,
    /// The stiffness matrix and its terms.
    pub stiffness: Stiffness,
    /// Each muscle's steady state, the arm's muscle order.
    pub muscles: Vec<StaticMuscle>,
    /// The scale of the torques in play, `sum_j (|k_g,jj| + sum_m T_m |r_mj|)`, N m: the unit of
    /// a relative torque tolerance.
    pub torque_scale_nm: Real,
    /// Per joint: no taut muscle acts on it (every taut muscle's moment arm on it is exactly 0).
    pub slack: Vec<bool>,
}

/// One muscle's steady state at path length `length_m` and activation `activation`.
pub(crate) fn steady_muscle(
    muscle: &ModelMuscle,
    length_m: Real,
    activation: Real,
) -> StaticMuscle {
    let steady = muscle
        .model
        .steady(length_m, muscle.rest_length_m, activation);
    StaticMuscle {
        length_m,
        drive_n: steady.drive_n,
        tension_n: steady.tension_n,
        slope_n_per_m: steady.slope_n_per_m,
        taut: steady.taut,
        on_threshold: steady.on_threshold,
    }
}

/// [`SteadyAffine`] of a muscle at path length `length_m`.
pub(crate) fn steady_affine(muscle: &ModelMuscle, length_m: Real) -> SteadyAffine {
    muscle.model.steady_affine(length_m, muscle.rest_length_m)
}

impl ArmModel {
    /// The static state at joint `angles` (rad) for `activations` (N), both in the model's order.
    pub fn state(&self, angles: &[Real], activations: &[Real]) -> Result<StaticState, ModelError> {
        self.check_counts(angles, activations)?;
        Ok(self.state_at(&self.geometry(angles), activations))
    }

    /// The most torque (N m) the muscles can turn joint `j` with at `angles` (rad) towards
    /// increasing angles (`towards_increasing`) or decreasing ones, gravity and passive
    /// forces included: positive where some activations turn the joint that way, so at a
    /// joint limit whether the muscles can take the joint off it. A muscle's steady tension
    /// grows with its activation and the pose fixes its moment arm, so the most is each
    /// muscle at 0 or at its maximum, whichever turns the joint more that way.
    pub fn largest_torque_nm(
        &self,
        angles: &[Real],
        j: usize,
        towards_increasing: bool,
    ) -> Result<Real, ModelError> {
        self.check_angles(angles)?;
        if j >= self.joint_count() {
            return Err(ModelError::NoSuchJoint {
                index: j,
                count: self.joint_count(),
            });
        }
        let sign = if towards_increasing { 1.0 } else { -1.0 };
        let geometry = self.geometry_with(angles, false);
        let mut torque = sign * geometry.gravity_torque_nm(j);
        for (m, muscle) in self.muscles.iter().enumerate() {
            let length = geometry.length_m(m);
            let pull = |a: Real| {
                -sign * steady_muscle(muscle, length, a).tension_n * geometry.gradient(m)[j]
            };
            torque += pull(0.0).max(pull(muscle.max_activation));
        }
        Ok(torque)
    }

    /// An error unless `angles` are one finite angle per joint.
    pub(crate) fn check_angles(&self, angles: &[Real]) -> Result<(), ModelError> {
        if angles.len() != self.joint_count() {
            return Err(ModelError::WrongCount {
                what: "angles",
                got: angles.len(),
                expected: self.joint_count(),
            });
        }
        match angles.iter().position(|a| !a.is_finite()) {
            Some(index) => Err(ModelError::NonFiniteAngle {
                index,
                value: angles[index],
            }),
            None => Ok(()),
        }
    }

    /// An error if `angles` or `activations` do not match the arm.
    pub(crate) fn check_counts(
        &self,
        angles: &[Real],
        activations: &[Real],
    ) -> Result<(), ModelError> {
        let check = |what, got, expected| {
            if got == expected {
                Ok(())
            } else {
                Err(ModelError::WrongCount {
                    what,
                    got,
                    expected,
                })
            }
        };
        check("angles", angles.len(), self.joint_count())?;
        check("activations", activations.len(), self.muscle_count())
    }

    /// An error naming the first activation outside `[0, max]`.
    pub(crate) fn check_activations(&self, activations: &[Real]) -> Result<(), ModelError> {
        for (index, (&value, muscle)) in activations.iter().zip(&self.muscles).enumerate() {
            let max = muscle.max_activation;
            if !(value.is_finite() && value >= 0.0 && value <= max) {
                return Err(ModelError::ActivationOutOfRange { index, value, max });
            }
        }
        Ok(())
    }

    /// The static state from the geometry of the pose (with its full Hessians).
    pub(crate) fn state_at(&self, geometry: &PathGeometry, activations: &[Real]) -> StaticState {
        let n = self.joint_count();
        let muscles: Vec<StaticMuscle> = self
            .muscles
            .iter()
            .enumerate()
            .map(|(m, muscle)| {
                let activation = activations.get(m).copied().unwrap_or(0.0);
                steady_muscle(muscle, geometry.length_m(m), activation)
            })
            .collect();
        let square = || vec![vec![0.0; n]; n];
        let (mut elastic, mut geometric) = (square(), square());
        let gravity: Vec<Vec<Real>> = (0..n)
            .map(|i| (0..n).map(|j| geometry.gravity_stiffness(i, j)).collect())
            .collect();
        let mut torques: Vec<Real> = (0..n).map(|j| geometry.gravity_torque_nm(j)).collect();
        let mut scale: Real = (0..n).map(|j| gravity[j][j].abs()).sum();
        let mut slack = vec![true; n];
        let mut diagonal_left = vec![0.0; n];
        let mut diagonal_right = vec![0.0; n];
        for (m, (muscle, state)) in self.muscles.iter().zip(&muscles).enumerate() {
            let gradient = geometry.gradient(m);
            if state.taut {
                for i in 0..n {
                    torques[i] -= state.tension_n * gradient[i];
                    scale += state.tension_n * gradient[i].abs();
                    slack[i] &= gradient[i] == 0.0;
                    for j in 0..n {
                        elastic[i][j] -= state.slope_n_per_m * gradient[i] * gradient[j];
                        geometric[i][j] -= state.tension_n * geometry.hessian(m, i, j);
                    }
                }
            } else if state.on_threshold {
                // Taut on the side where the drive grows: d(drive)/dq_i = Kp dl/dq_i.
                let slope = muscle.model.threshold_slope();
                for i in 0..n {
                    let k = -slope * gradient[i] * gradient[i];
                    if gradient[i] < 0.0 {
                        diagonal_left[i] += k;
                    } else if gradient[i] > 0.0 {
                        diagonal_right[i] += k;
                    }
                }
            }
        }
        let matrix: Vec<Vec<Real>> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| elastic[i][j] + geometric[i][j] + gravity[i][j])
                    .collect()
            })
            .collect();
        for i in 0..n {
            diagonal_left[i] += matrix[i][i];
            diagonal_right[i] += matrix[i][i];
        }
        let on_threshold: Vec<bool> = muscles.iter().map(|m| m.on_threshold).collect();
        StaticState {
            torques_nm: torques,
            stiffness: Stiffness {
                one_sided: on_threshold.iter().any(|&t| t),
                matrix,
                elastic,
                geometric,
                gravity,
                tensions_n: muscles.iter().map(|m| m.tension_n).collect(),
                on_threshold,
                diagonal_left,
                diagonal_right,
            },
            muscles,
            torque_scale_nm: scale,
            slack,
        }
    }
}
