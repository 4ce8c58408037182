//! The stiffness matrix by finite differences in the world: an independent check of the static
//! model's analytic one.

use rapier_muscles::arm::{Rig, RigError};
use rapier_muscles::math::Real;
use rapier_muscles::muscle::MuscleModel;

/// The muscles' (at steady tension) plus gravity's torques through Rapier's body Jacobians at
/// the rig's present pose, with each muscle taut or slack as `taut` says.
fn world_torques(rig: &Rig, taut: &[bool]) -> Result<Vec<Real>, RigError> {
    let lengths = rig.muscle_lengths()?;
    let tensions: Vec<Real> = rig
        .muscle_handles()
        .iter()
        .zip(&lengths)
        .zip(taut)
        .map(|((&h, &l), &is_taut)| {
            let m = &rig.muscles[h];
            match m.model() {
                _ if !is_taut => 0.0,
                MuscleModel::Linear(p) => {
                    p.gain() * p.steady_drive(l - m.rest_length_m(), m.activation())
                }
                // The step's own force law at rest, not the static model's affine form.
                MuscleModel::Mujoco(mujoco) => mujoco.force(l, 0.0, m.activation()).tension_n,
            }
        })
        .collect();
    let mut torques = rig.joint_torques_for(&tensions)?;
    for (total, gravity) in torques.iter_mut().zip(rig.gravity_torques()?) {
        *total += gravity;
    }
    Ok(torques)
}

/// The stiffness matrix at `angles_rad` by fourth-order central differences of the world's
/// generalized torques (muscles and gravity), with each muscle's taut/slack state frozen as the
/// static model has it at `angles_rad`. Step `step_rad` (1e-3 suits f64). Leaves the rig at
/// `angles_rad` with zero velocities.
pub fn finite_difference_stiffness(
    rig: &mut Rig,
    angles_rad: &[Real],
    step_rad: Real,
) -> Result<Vec<Vec<Real>>, RigError> {
    rig.set_joint_angles(angles_rad)?;
    let taut: Vec<bool> = rig.static_state()?.muscles.iter().map(|m| m.taut).collect();
    let n = angles_rad.len();
    let mut matrix = vec![vec![0.0; n]; n];
    for j in 0..n {
        let mut at = |offset: Real| -> Result<Vec<Real>, RigError> {
            let mut angles = angles_rad.to_vec();
            angles[j] += offset;
            rig.set_joint_angles(&angles)?;
            world_torques(rig, &taut)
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
