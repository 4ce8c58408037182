//! Joint stiffness `k_ij = d tau_i / d theta_j` (paper eq. 2) with steady-state tensions.
//!
//! | term | formula | unit |
//! |---|---|---|
//! | steady tension | `T_m = max(0, Ks/(Ks+Kp) (Kp (l_m - l_rest) + A_m))` | N |
//! | torque | `tau = sum_m T_m r_m`, `r_m = -dl_m/dtheta` | N m |
//! | elastic term | `-sum_m keff_m r_m r_m^T`, `keff = Ks Kp / (Ks + Kp)` (taut muscles) | N m/rad |
//! | geometric term | `sum_m T_m dr_m/dtheta = -sum_m T_m Hess(l_m)` | N m/rad |
//! | gravity term | `-sum_b m_b g . (p_b - c_deeper(i,j))` ([`Rig::gravity_stiffness`]) | N m/rad |
//! | stiffness | elastic + geometric + gravity | N m/rad |
//!
//! Negative = restoring. A muscle that is slack at the rest state (drive `Kp x + A <= 0`, so
//! `T = 0`) contributes nothing. A muscle exactly on its slack threshold (drive 0 within
//! [`THRESHOLD_TOLERANCE_N`]) makes the stiffness one-sided: it turns taut on one side; the
//! result then flags it and gives the left and right diagonal values.
//!
//! Two independent computations: [`stiffness_at`] (analytic, from the path geometry of
//! [`super::geometry`]) and [`finite_difference_stiffness`] (differences of the generalized
//! torques that Rapier's body Jacobians give for the applied muscle forces, at perturbed poses of
//! the world). They agree to ~1e-11 relative.

use super::geometry::{path_derivatives, PathDerivatives};
use crate::arm::{Rig, RigError};
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// A muscle whose steady drive `Kp x + A` is within this of zero sits on its slack threshold, N.
pub const THRESHOLD_TOLERANCE_N: Real = 1e-9;

/// The static state of one muscle at a pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StaticMuscle {
    /// Path length, m.
    pub length_m: Real,
    /// Steady drive `Kp (l - l_rest) + A`, N.
    pub drive_n: Real,
    /// Steady tension, N.
    pub tension_n: Real,
    /// Drive above the threshold tolerance: the muscle pulls and stiffens.
    pub taut: bool,
    /// Drive within the threshold tolerance of zero.
    pub on_threshold: bool,
}

/// The stiffness matrix at a pose and how it is made up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stiffness {
    /// `k_ij = d tau_i / d theta_j`, N m/rad, `[i][j]` over the rig's joints.
    pub matrix: Vec<Vec<Real>>,
    /// The elastic part `-sum keff r r^T`, N m/rad.
    pub elastic: Vec<Vec<Real>>,
    /// The geometric part `sum T dr/dtheta`, N m/rad.
    pub geometric: Vec<Vec<Real>>,
    /// The part of gravity (see [`Rig::gravity_stiffness`]), N m/rad; not written when the arm
    /// has no gravity.
    #[serde(default, skip_serializing_if = "all_zero")]
    pub gravity: Vec<Vec<Real>>,
    /// Steady tensions, N, spec order.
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

/// The static state of every muscle at the rig's current pose, from path lengths.
#[must_use]
pub fn static_muscles(rig: &Rig, paths: &[PathDerivatives]) -> Vec<StaticMuscle> {
    rig.muscle_handles()
        .iter()
        .zip(paths)
        .map(|(&handle, path)| {
            let Some(muscle) = rig.muscles.get(handle) else {
                // A removed muscle: slack, no force.
                return StaticMuscle {
                    length_m: path.length_m,
                    drive_n: 0.0,
                    tension_n: 0.0,
                    taut: false,
                    on_threshold: false,
                };
            };
            let params = muscle.params();
            let drive =
                params.steady_drive(path.length_m - muscle.rest_length_m(), muscle.activation());
            let on_threshold = drive.abs() <= THRESHOLD_TOLERANCE_N;
            let taut = drive > THRESHOLD_TOLERANCE_N;
            StaticMuscle {
                length_m: path.length_m,
                drive_n: drive,
                tension_n: if taut { params.gain() * drive } else { 0.0 },
                taut,
                on_threshold,
            }
        })
        .collect()
}

/// The analytic stiffness at the rig's current pose for its current activations.
pub fn stiffness_at(rig: &Rig) -> Result<Stiffness, RigError> {
    rig.check_intact()?;
    let paths = path_derivatives(rig);
    let muscles = static_muscles(rig, &paths);
    Ok(stiffness_from(rig, &paths, &muscles))
}

/// Each muscle's effective stiffness `keff = Ks Kp / (Ks + Kp)` (N/m), rig order (`None` for a
/// muscle no longer in the set).
fn effective_stiffnesses(rig: &Rig) -> impl Iterator<Item = Option<Real>> + '_ {
    rig.muscle_handles().iter().map(|&handle| {
        rig.muscles
            .get(handle)
            .map(|m| m.params().effective_stiffness())
    })
}

/// The analytic stiffness from already computed path derivatives and muscle states.
#[must_use]
pub fn stiffness_from(rig: &Rig, paths: &[PathDerivatives], muscles: &[StaticMuscle]) -> Stiffness {
    let n = rig.joints().len();
    let mut elastic = vec![vec![0.0; n]; n];
    let mut geometric = vec![vec![0.0; n]; n];
    let mut diagonal_left = vec![0.0; n];
    let mut diagonal_right = vec![0.0; n];
    for ((keff, path), state) in effective_stiffnesses(rig).zip(paths).zip(muscles) {
        let Some(keff) = keff else { continue };
        let arms = path.moment_arms();
        if state.taut {
            for i in 0..n {
                for j in 0..n {
                    elastic[i][j] -= keff * arms[i] * arms[j];
                    geometric[i][j] -= state.tension_n * path.hessian[i][j];
                }
            }
        } else if state.on_threshold {
            // Taut on the side where the drive grows: d(drive)/dtheta_i = -Kp r_i.
            for i in 0..n {
                let k = -keff * arms[i] * arms[i];
                if arms[i] > 0.0 {
                    diagonal_left[i] += k;
                } else if arms[i] < 0.0 {
                    diagonal_right[i] += k;
                }
            }
        }
    }
    let gravity = rig.gravity_stiffness();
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
    Stiffness {
        one_sided: on_threshold.iter().any(|&t| t),
        matrix,
        elastic,
        geometric,
        gravity,
        tensions_n: muscles.iter().map(|m| m.tension_n).collect(),
        on_threshold,
        diagonal_left,
        diagonal_right,
    }
}

fn all_zero(matrix: &[Vec<Real>]) -> bool {
    matrix.iter().flatten().all(|&k| k == 0.0)
}

/// The stiffness matrix alone (`elastic + geometric + gravity`, N m/rad), without the
/// breakdown.
#[must_use]
pub fn stiffness_matrix(
    rig: &Rig,
    paths: &[PathDerivatives],
    muscles: &[StaticMuscle],
) -> Vec<Vec<Real>> {
    let mut matrix = rig.gravity_stiffness();
    let n = matrix.len();
    for ((keff, path), state) in effective_stiffnesses(rig).zip(paths).zip(muscles) {
        let (true, Some(keff)) = (state.taut, keff) else {
            continue;
        };
        for i in 0..n {
            for j in 0..n {
                // -keff r_i r_j with r = -gradient, and -T Hess(l).
                matrix[i][j] -= keff * path.gradient[i] * path.gradient[j]
                    + state.tension_n * path.hessian[i][j];
            }
        }
    }
    matrix
}

/// The steady-state joint torques of the muscles and gravity (N m, spec order) at the rig's
/// current pose, through Rapier's body Jacobians (the mapping the physics applies to forces).
pub fn static_torques(rig: &Rig) -> Result<Vec<Real>, RigError> {
    let paths = path_derivatives(rig);
    let muscles = static_muscles(rig, &paths);
    let tensions: Vec<Real> = muscles.iter().map(|m| m.tension_n).collect();
    torques_with_gravity(rig, &tensions)
}

/// The muscles' torques at `tensions_n` plus gravity's, N m, spec order.
pub(crate) fn torques_with_gravity(rig: &Rig, tensions_n: &[Real]) -> Result<Vec<Real>, RigError> {
    let mut torques = rig.joint_torques_for(tensions_n)?;
    for (total, gravity) in torques.iter_mut().zip(rig.gravity_torques()?) {
        *total += gravity;
    }
    Ok(torques)
}

/// The stiffness matrix at `angles_rad` by fourth-order central differences of the world's
/// generalized torques (muscles and gravity), with each muscle's taut/slack state frozen as it is at `angles_rad` (the
/// rule of [`stiffness_at`]). Step `step_rad` (1e-3 suits f64). Leaves the rig at `angles_rad`
/// with zero velocities.
pub fn finite_difference_stiffness(
    rig: &mut Rig,
    angles_rad: &[Real],
    step_rad: Real,
) -> Result<Vec<Vec<Real>>, RigError> {
    rig.set_joint_angles(angles_rad)?;
    let paths = path_derivatives(rig);
    let taut: Vec<bool> = static_muscles(rig, &paths).iter().map(|m| m.taut).collect();
    let n = angles_rad.len();
    let mut matrix = vec![vec![0.0; n]; n];
    let torques_at = |rig: &mut Rig, angles: &[Real]| -> Result<Vec<Real>, RigError> {
        rig.set_joint_angles(angles)?;
        let lengths = rig.muscle_lengths()?;
        let tensions: Vec<Real> = rig
            .muscle_handles()
            .iter()
            .zip(&lengths)
            .zip(&taut)
            .map(|((&h, &l), &is_taut)| {
                let m = &rig.muscles[h];
                if is_taut {
                    m.params().gain()
                        * m.params()
                            .steady_drive(l - m.rest_length_m(), m.activation())
                } else {
                    0.0
                }
            })
            .collect();
        torques_with_gravity(rig, &tensions)
    };
    for j in 0..n {
        let mut at = |offset: Real| -> Result<Vec<Real>, RigError> {
            let mut angles = angles_rad.to_vec();
            angles[j] += offset;
            torques_at(rig, &angles)
        };
        let (p2, p1, m1, m2) = (
            at(2.0 * step_rad)?,
            at(step_rad)?,
            at(-step_rad)?,
            at(-2.0 * step_rad)?,
        );
        for i in 0..n {
            matrix[i][j] = (-p2[i] + 8.0 * p1[i] - 8.0 * m1[i] + m2[i]) / (12.0 * step_rad);
        }
    }
    rig.set_joint_angles(angles_rad)?;
    Ok(matrix)
}
