//! The exact inverse of the static model: the activations that reach a requested angle and
//! diagonal stiffness at every joint, and the controller audit (reachable envelope, error map).
//!
//! At a fixed pose the equilibrium `sum_m T_m r_m = 0` and the stiffness
//! `k_jj = sum_m (-keff_m r_mj^2 [taut] - T_m d2l_m/dtheta_j^2)` are linear in the activations.
//! So the inverse starts from the exact linear solution at the goal pose (the goal controller's,
//! [`GoalController::solve`], on the pair muscles), then polishes it
//! by bounded nonlinear least squares (projected Levenberg-Marquardt, activations within their
//! limits) on the static solver started from the protocol's start pose, which also guarantees the
//! activations lead there. A goal outside the envelope gets `reachable = false` and the nearest
//! reachable point the least squares found (distance in `(theta, k / k_scale)`).

use super::equilibrium::SolverSettings;
use super::pps::{joint_pairs, PpsController, PpsError};
use super::sweep::{
    activation_grid, max_activations, run_sweep, RestMethod, SweepError, SweepSettings,
};
use crate::arm::{ArmSpec, Rig};
use crate::control::GoalController;
use crate::math::{na, Real};
use crate::model::{ArmModel, ModelError};
use serde::{Deserialize, Serialize};

/// Settings of the inverse.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InverseSettings {
    /// Stiffness scale of the residual, N m/rad: a stiffness error of `k_scale` weighs like an
    /// angle error of 1 rad. The "nearest reachable point" of an unreachable goal minimises
    /// `sum_j (theta_j - goal_j)^2 + ((k_jj - goal_k_j) / k_scale)^2`.
    pub k_scale: Real,
    /// Largest number of least-squares iterations.
    pub max_iterations: usize,
    /// A goal counts as reached when both errors are below this (rad and N m/rad). Default:
    /// [`DEFAULT_INVERSE_TOLERANCE`], which fits the precision.
    pub tolerance: Real,
}

/// The inverse's default tolerance: 1e-10 in f64; in f32, whose angles resolve about 1e-7 rad
/// and whose static solver settles to about 1e-5, 1e-4.
pub const DEFAULT_INVERSE_TOLERANCE: Real = if cfg!(feature = "f64") { 1e-10 } else { 1e-4 };

impl Default for InverseSettings {
    fn default() -> Self {
        Self {
            k_scale: 0.1,
            max_iterations: 60,
            tolerance: DEFAULT_INVERSE_TOLERANCE,
        }
    }
}

/// The answer of the inverse.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InverseResult {
    /// Requested `(angle rad, stiffness N m/rad)` per joint.
    pub goals: Vec<(Real, Real)>,
    /// The activations found, spec order, N (within the limits).
    pub activations: Vec<Real>,
    /// What those activations reach (static model from the start pose): `(angle, stiffness)`.
    pub reached: Vec<(Real, Real)>,
    /// Every goal met within the tolerance.
    pub reachable: bool,
    /// Least-squares iterations used.
    pub iterations: usize,
}

fn reached(model: &ArmModel, activations: &[Real]) -> Result<Vec<(Real, Real)>, ModelError> {
    let start = vec![0.0; model.joint_count()];
    let eq = model.equilibrium(activations, &start, &SolverSettings::default())?;
    Ok((0..eq.angles_rad.len())
        .map(|j| (eq.angles_rad[j], eq.stiffness.matrix[j][j]))
        .collect())
}

fn residual(goals: &[(Real, Real)], reached: &[(Real, Real)], k_scale: Real) -> na::DVector<Real> {
    let n = goals.len();
    na::DVector::from_fn(2 * n, |i, _| {
        let j = i / 2;
        if i % 2 == 0 {
            reached[j].0 - goals[j].0
        } else {
            (reached[j].1 - goals[j].1) / k_scale
        }
    })
}

/// The activations that reach `goals` (one `(angle, stiffness)` per joint) on the static model of
/// `rig`, moving the joints' flexor/extensor pairs only, or the nearest reachable point with
/// `reachable = false`.
pub fn inverse(
    rig: &Rig,
    goals: &[(Real, Real)],
    settings: &InverseSettings,
) -> Result<InverseResult, PpsError> {
    let pairs = joint_pairs(rig.spec())?;
    if goals.len() != pairs.len() {
        return Err(PpsError::WrongGoalCount {
            got: goals.len(),
            expected: pairs.len(),
        });
    }
    rig.check_intact().map_err(SweepError::from)?;
    let model = ArmModel::of_rig(rig)?;
    let mut used = vec![false; model.muscle_count()];
    for pair in &pairs {
        used[pair.flexor] = true;
        used[pair.extensor] = true;
    }
    inverse_of_model(&model, &used, goals, settings)
}

/// The activations that reach `goals` on `model`, moving only the muscles `used` marks (the
/// others at 0): the goal controller's exact linear solve at the goal pose, polished by bounded
/// least squares on the static solver from the zero pose (see the module docs).
pub fn inverse_of_model(
    model: &ArmModel,
    used: &[bool],
    goals: &[(Real, Real)],
    settings: &InverseSettings,
) -> Result<InverseResult, PpsError> {
    let limits = model.max_activations();
    let free: Vec<usize> = (0..limits.len())
        .filter(|&m| used.get(m) == Some(&true))
        .collect();
    // Start from the exact linear solution at the goal pose or from all muscles off (slack
    // goals: zero stiffness, which no taut set gives), whichever lands nearer.
    let mut activations = GoalController::using(model.clone(), used)
        .solve(goals)?
        .activations;
    let mut now = reached(model, &activations)?;
    let mut r = residual(goals, &now, settings.k_scale);
    let off = vec![0.0; limits.len()];
    let off_now = reached(model, &off)?;
    let off_r = residual(goals, &off_now, settings.k_scale);
    if off_r.norm() < r.norm() {
        (activations, now, r) = (off, off_now, off_r);
    }
    let mut lambda = 1e-6;
    let mut iterations = 0;
    let met = |now: &[(Real, Real)]| {
        goals.iter().zip(now).all(|(g, n)| {
            (g.0 - n.0).abs() <= settings.tolerance && (g.1 - n.1).abs() <= settings.tolerance
        })
    };
    while iterations < settings.max_iterations && !met(&now) {
        iterations += 1;
        // Forward-difference Jacobian of the residual over the free activations.
        // Above the static solver's noise: about 1e-14 in f64, 1e-6 in f32.
        let h = if cfg!(feature = "f64") { 1e-7 } else { 1e-3 };
        let mut jac = na::DMatrix::<Real>::zeros(r.len(), free.len());
        for (col, &m) in free.iter().enumerate() {
            let mut probe = activations.clone();
            let step = if probe[m] + h <= limits[m] { h } else { -h };
            probe[m] += step;
            let rp = residual(goals, &reached(model, &probe)?, settings.k_scale);
            jac.set_column(col, &((rp - &r) / step));
        }
        let gradient = jac.transpose() * &r;
        // Projection: a variable at a bound whose gradient pushes it out stays there.
        let active: Vec<bool> = free
            .iter()
            .enumerate()
            .map(|(col, &m)| {
                (activations[m] <= 0.0 && gradient[col] > 0.0)
                    || (activations[m] >= limits[m] && gradient[col] < 0.0)
            })
            .collect();
        let mut improved = false;
        for _ in 0..12 {
            let mut normal = jac.transpose() * &jac;
            for col in 0..free.len() {
                normal[(col, col)] *= 1.0 + lambda;
                normal[(col, col)] += lambda * 1e-12;
                if active[col] {
                    for other in 0..free.len() {
                        normal[(col, other)] = 0.0;
                        normal[(other, col)] = 0.0;
                    }
                    normal[(col, col)] = 1.0;
                }
            }
            let mut rhs = -&gradient;
            for col in 0..free.len() {
                if active[col] {
                    rhs[col] = 0.0;
                }
            }
            let Some(delta) = normal.lu().solve(&rhs) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial = activations.clone();
            for (col, &m) in free.iter().enumerate() {
                trial[m] = (trial[m] + delta[col]).clamp(0.0, limits[m]);
            }
            let trial_now = reached(model, &trial)?;
            let trial_r = residual(goals, &trial_now, settings.k_scale);
            if trial_r.norm() < r.norm() {
                activations = trial;
                now = trial_now;
                r = trial_r;
                lambda = (lambda * 0.1).max(1e-12);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Ok(InverseResult {
        goals: goals.to_vec(),
        reachable: met(&now),
        activations,
        reached: now,
        iterations,
    })
}

/// One point of the audit: a reachable rest state, the controller's command for it, and the
/// rest state that command reaches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AuditSample {
    /// Activations that produced the goal, N.
    pub activations: Vec<Real>,
    /// The reachable goal `(angle, stiffness)` per joint.
    pub goals: Vec<(Real, Real)>,
    /// What the controller's command reaches per joint.
    pub reached: Vec<(Real, Real)>,
    /// Number of clamped activations in the command.
    pub clamped: usize,
}

/// The reachable stiffness range in one angle bin of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeBin {
    /// Bin start, rad.
    pub theta_lo: Real,
    /// Bin end, rad.
    pub theta_hi: Real,
    /// Smallest (most negative) reachable stiffness in the bin, N m/rad.
    pub k_min: Real,
    /// Largest reachable stiffness in the bin, N m/rad.
    pub k_max: Real,
    /// Samples in the bin.
    pub count: usize,
}

/// The reachable (angle, stiffness) region of one joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointEnvelope {
    /// Joint name.
    pub joint: String,
    /// Non-empty bins, by angle.
    pub bins: Vec<EnvelopeBin>,
}

/// The audit of a controller: where on the reachable envelope it is good and where not.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Audit {
    /// Every sample of the activation box (static model).
    pub samples: Vec<AuditSample>,
    /// The envelope per joint.
    pub envelopes: Vec<JointEnvelope>,
}

/// Audits `controller` on a grid of `levels` activations per pair muscle (others at zero), with
/// the static solver: the reachable envelope (binned into `bins` angle bins per joint) and the
/// controller's error at every reachable point.
pub fn audit(
    spec: &ArmSpec,
    controller: &PpsController,
    levels: usize,
    bins: usize,
    threads: Option<usize>,
) -> Result<Audit, PpsError> {
    let pairs = joint_pairs(spec)?;
    let mut masked = max_activations(spec);
    for (m, value) in masked.iter_mut().enumerate() {
        if !pairs.iter().any(|p| p.flexor == m || p.extensor == m) {
            *value = 0.0;
        }
    }
    // A grid over the pair muscles only (others stay zero).
    let used: Vec<usize> = pairs.iter().flat_map(|p| [p.flexor, p.extensor]).collect();
    let used_max: Vec<Real> = used.iter().map(|&m| masked[m]).collect();
    let points: Vec<Vec<Real>> = activation_grid(&used_max, levels)?
        .into_iter()
        .map(|sub| {
            let mut full = vec![0.0; masked.len()];
            for (&m, a) in used.iter().zip(sub) {
                full[m] = a;
            }
            full
        })
        .collect();
    let settings = SweepSettings {
        method: RestMethod::Static,
        threads,
        ..SweepSettings::default()
    };
    let rests = run_sweep(spec, &points, &settings, None)?;
    let goals: Vec<Vec<(Real, Real)>> = rests.iter().map(super::pps::joint_goals).collect();
    let commands: Vec<_> = goals
        .iter()
        .map(|g| controller.command(g))
        .collect::<Result<Vec<_>, _>>()?;
    let commanded: Vec<Vec<Real>> = commands.iter().map(|c| c.activations.clone()).collect();
    let outcomes = run_sweep(spec, &commanded, &settings, None)?;
    let samples: Vec<AuditSample> = rests
        .iter()
        .zip(goals)
        .zip(commands.iter().zip(&outcomes))
        .map(|((rest, goals), (command, outcome))| AuditSample {
            activations: rest.activations.clone(),
            goals,
            reached: super::pps::joint_goals(outcome),
            clamped: command.clamped_count(),
        })
        .collect();
    let envelopes = pairs
        .iter()
        .map(|pair| {
            let j = pair.joint_index;
            let (lo, hi) = samples.iter().fold((Real::MAX, Real::MIN), |(lo, hi), s| {
                (lo.min(s.goals[j].0), hi.max(s.goals[j].0))
            });
            let count = bins.max(1);
            let width = ((hi - lo) / count as Real).max(Real::EPSILON);
            let mut table: Vec<EnvelopeBin> = (0..count)
                .map(|b| EnvelopeBin {
                    theta_lo: lo + width * b as Real,
                    theta_hi: lo + width * (b + 1) as Real,
                    k_min: Real::MAX,
                    k_max: Real::MIN,
                    count: 0,
                })
                .collect();
            for s in &samples {
                let (theta, k) = s.goals[j];
                let b = (((theta - lo) / width) as usize).min(count - 1);
                let bin = &mut table[b];
                bin.k_min = bin.k_min.min(k);
                bin.k_max = bin.k_max.max(k);
                bin.count += 1;
            }
            JointEnvelope {
                joint: pair.joint.clone(),
                bins: table.into_iter().filter(|b| b.count > 0).collect(),
            }
        })
        .collect();
    Ok(Audit { samples, envelopes })
}
