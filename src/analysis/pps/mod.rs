//! The linear "Proportional Position and Stiffness" controller (paper eq. 3): calibration by
//! least squares on random rest states, evaluation on fresh reachable goals, and the runtime
//! controller a game loop calls each frame.
//!
//! Per joint `j` with its antagonist pair (flexor, extensor):
//! `[a_flexor, a_extensor] = C_j [1, theta_goal, k_goal]`, `C_j` a 2x3 matrix
//! `[[K_off,f, K_theta,f, K_k,f], [K_off,e, K_theta,e, K_k,e]]`, with `k` the joint's diagonal
//! stiffness. Muscles that belong to no pair (e.g. biarticular ones) are held at zero.

mod evaluate;

pub use evaluate::{evaluate, joint_goals, EvaluatedGoal, Evaluation, JointEvaluation};

use super::equilibrium::{RestState, SolverSettings};
use super::sweep::{random_activations, run_sweep, SweepError, SweepSettings};
use crate::arm::ArmSpec;
use crate::error::MuscleError;
use crate::math::{na, Real};
use crate::model::{ArmModel, ModelError};
use crate::muscle::{MuscleHandle, MuscleSet};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The most calibrations (or evaluation targets) one run holds: each is a rest state in memory
/// (about 600 bytes for a two-dof arm), so this bounds a run at a few GB.
pub const MAX_PPS_POINTS: usize = 10_000_000;

/// Refuses counts above [`MAX_PPS_POINTS`] before anything is allocated.
pub(crate) fn check_count(what: &'static str, count: usize) -> Result<(), PpsError> {
    if count > MAX_PPS_POINTS {
        return Err(PpsError::TooMany { what, count });
    }
    Ok(())
}

/// What went wrong while fitting or using a controller.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum PpsError {
    /// A joint has no flexor/extensor pair the controller can find by name.
    #[error(
        "joint `{joint}` has no antagonist pair: name its muscles `{joint}_flexor` and \
         `{joint}_extensor` (or `flexor`/`extensor` on a one-joint arm)"
    )]
    NoPair {
        /// The joint.
        joint: String,
    },
    /// Too few calibrations for a 3-parameter fit per muscle.
    #[error("{count} calibration(s): the fit needs at least 3 (the paper uses 150)")]
    TooFewCalibrations {
        /// The rejected count.
        count: usize,
    },
    /// More calibrations or targets than one run keeps in memory ([`MAX_PPS_POINTS`]).
    #[error(
        "{count} {what} are too many (at most {MAX_PPS_POINTS} rest states are kept in memory): \
         give fewer"
    )]
    TooMany {
        /// `calibrations` or `targets`.
        what: &'static str,
        /// The rejected count.
        count: usize,
    },
    /// A goal list of the wrong length.
    #[error(
        "{got} goal(s) given: the controller needs one (angle, stiffness) per joint ({expected})"
    )]
    WrongGoalCount {
        /// How many were given.
        got: usize,
        /// How many joints.
        expected: usize,
    },
    /// The least-squares problem could not be solved (degenerate calibration data).
    #[error("the least-squares fit failed for joint `{joint}`: the calibration angles/stiffnesses are degenerate")]
    Degenerate {
        /// The joint.
        joint: String,
    },
    /// Running the rest states failed.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// Setting an activation failed.
    #[error(transparent)]
    Muscle(#[from] MuscleError),
    /// The arm's static model refused the question.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// A joint and the indices (spec order) of its antagonist pair.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct JointPair {
    /// Joint name.
    pub joint: String,
    /// Index of the joint in the spec.
    pub joint_index: usize,
    /// Index of the flexor in the spec's muscles.
    pub flexor: usize,
    /// Index of the extensor.
    pub extensor: usize,
}

/// Finds each joint's pair by name: `{joint}_flexor`/`{joint}_extensor`, or `flexor`/`extensor`
/// on an arm with a single joint.
pub fn joint_pairs(spec: &ArmSpec) -> Result<Vec<JointPair>, PpsError> {
    let find = |name: &str| spec.muscles.iter().position(|m| m.name == name);
    spec.joints
        .iter()
        .enumerate()
        .map(|(joint_index, joint)| {
            let named = |side: &str| {
                find(&format!("{}_{side}", joint.name))
                    .or_else(|| (spec.joints.len() == 1).then(|| find(side)).flatten())
            };
            match (named("flexor"), named("extensor")) {
                (Some(flexor), Some(extensor)) => Ok(JointPair {
                    joint: joint.name.clone(),
                    joint_index,
                    flexor,
                    extensor,
                }),
                _ => Err(PpsError::NoPair {
                    joint: joint.name.clone(),
                }),
            }
        })
        .collect()
}

/// One joint's controller matrix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PpsJoint {
    /// The joint and its pair.
    pub pair: JointPair,
    /// `[[K_off, K_theta, K_k] flexor, [..] extensor]`; units N, N/rad, N/(N m/rad).
    pub matrix: [[Real; 3]; 2],
}

/// The activations a controller commands, and which were clamped to the valid range.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// One activation per muscle of the arm (spec order), N, within `[0, max]`.
    pub activations: Vec<Real>,
    /// Per muscle: the linear law asked for a value outside `[0, max]`.
    pub clamped: Vec<bool>,
}

impl Command {
    /// Number of clamped activations.
    #[must_use]
    pub fn clamped_count(&self) -> usize {
        self.clamped.iter().filter(|&&c| c).count()
    }
}

/// A fitted PPS controller for an arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PpsController {
    /// One matrix per joint, spec order.
    pub joints: Vec<PpsJoint>,
    /// Maximum activation of every muscle (spec order), N.
    pub max_activations: Vec<Real>,
}

impl PpsController {
    /// The command for `goals` = one `(angle rad, stiffness N m/rad)` per joint (spec order).
    pub fn command(&self, goals: &[(Real, Real)]) -> Result<Command, PpsError> {
        if goals.len() != self.joints.len() {
            return Err(PpsError::WrongGoalCount {
                got: goals.len(),
                expected: self.joints.len(),
            });
        }
        let n = self.max_activations.len();
        let mut activations = vec![0.0; n];
        let mut clamped = vec![false; n];
        for (joint, &(theta, k)) in self.joints.iter().zip(goals) {
            for (row, muscle) in [joint.pair.flexor, joint.pair.extensor]
                .into_iter()
                .enumerate()
            {
                let c = joint.matrix[row];
                let raw = c[0] + c[1] * theta + c[2] * k;
                let max = self.max_activations[muscle];
                let value = if raw.is_nan() {
                    0.0
                } else {
                    raw.clamp(0.0, max)
                };
                clamped[muscle] = value != raw;
                activations[muscle] = value;
            }
        }
        Ok(Command {
            activations,
            clamped,
        })
    }

    /// Runtime use: computes the command for `goals` and sets it on `muscles` (`handles` in spec
    /// order, e.g. [`crate::arm::Rig::muscle_handles`]). Call once per frame before stepping.
    pub fn apply(
        &self,
        goals: &[(Real, Real)],
        muscles: &mut MuscleSet,
        handles: &[MuscleHandle],
    ) -> Result<Command, PpsError> {
        let command = self.command(goals)?;
        for (&handle, &a) in handles.iter().zip(&command.activations) {
            muscles.set_activation(handle, a)?;
        }
        Ok(command)
    }
}

/// How the controller is calibrated.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSettings {
    /// Number of random calibrations (paper: 150).
    pub calibrations: usize,
    /// Seed of the calibration activations.
    pub seed: u64,
    /// Fit the symmetric form `K_theta,f = -K_theta,e`, equal offsets and stiffness gains.
    pub symmetric: bool,
    /// How each calibration comes to rest, and threads.
    pub sweep: SweepSettings,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        Self {
            calibrations: 150,
            seed: 1,
            symmetric: false,
            sweep: SweepSettings::default(),
        }
    }
}

/// Quality of one joint's fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitQuality {
    /// Joint name.
    pub joint: String,
    /// Residuals `a - C x` of the flexor rows, N, one per calibration.
    pub flexor_residuals: Vec<Real>,
    /// Residuals of the extensor rows, N.
    pub extensor_residuals: Vec<Real>,
    /// Coefficient of determination of the flexor fit.
    pub flexor_r2: Real,
    /// Coefficient of determination of the extensor fit.
    pub extensor_r2: Real,
}

/// A calibrated controller with its data and fit quality.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// The controller.
    pub controller: PpsController,
    /// The calibration rest states (activations, angles, stiffness, ...).
    pub samples: Vec<RestState>,
    /// Per joint fit quality.
    pub fits: Vec<FitQuality>,
}

/// Activations for the pair muscles uniform on `[0, max]`, every other muscle at 0.
pub fn pair_activations(
    spec: &ArmSpec,
    pairs: &[JointPair],
    count: usize,
    seed: u64,
) -> Vec<Vec<Real>> {
    let max = super::sweep::max_activations(spec);
    let mut in_pair = vec![false; max.len()];
    for p in pairs {
        in_pair[p.flexor] = true;
        in_pair[p.extensor] = true;
    }
    let masked: Vec<Real> = max
        .iter()
        .zip(&in_pair)
        .map(|(&m, &used)| if used { m } else { 0.0 })
        .collect();
    random_activations(&masked, count, seed)
}

fn r_squared(values: &[Real], residuals: &[Real]) -> Real {
    let n = values.len() as Real;
    let mean = values.iter().sum::<Real>() / n;
    let total: Real = values.iter().map(|v| (v - mean) * (v - mean)).sum();
    let unexplained: Real = residuals.iter().map(|r| r * r).sum();
    if total > 0.0 {
        1.0 - unexplained / total
    } else {
        1.0
    }
}

/// Least squares `min |A x - b|` by SVD.
fn least_squares(a: na::DMatrix<Real>, b: na::DVector<Real>) -> Option<na::DVector<Real>> {
    let eps = Real::EPSILON * 1e3;
    a.svd(true, true).solve(&b, eps).ok()
}

/// Fits a controller to rest states already computed (one per calibration).
pub fn fit(
    spec: &ArmSpec,
    samples: Vec<RestState>,
    symmetric: bool,
) -> Result<Calibration, PpsError> {
    let pairs = joint_pairs(spec)?;
    let rests: Vec<FitSample<'_>> = samples
        .iter()
        .map(|s| FitSample {
            activations: &s.activations,
            angles_rad: &s.angles_rad,
            stiffness: &s.stiffness.matrix,
        })
        .collect();
    let (joints, fits) = fit_pairs(pairs, &rests, symmetric)?;
    Ok(Calibration {
        controller: PpsController {
            joints,
            max_activations: super::sweep::max_activations(spec),
        },
        samples,
        fits,
    })
}

/// One calibration rest as the fit reads it.
struct FitSample<'a> {
    activations: &'a [Real],
    angles_rad: &'a [Real],
    stiffness: &'a [Vec<Real>],
}

/// Least squares of each pair's activations on `[1, theta_j, k_jj]` over the rests.
fn fit_pairs(
    pairs: Vec<JointPair>,
    rests: &[FitSample<'_>],
    symmetric: bool,
) -> Result<(Vec<PpsJoint>, Vec<FitQuality>), PpsError> {
    if rests.len() < 3 {
        return Err(PpsError::TooFewCalibrations { count: rests.len() });
    }
    let n = rests.len();
    let mut joints = Vec::with_capacity(pairs.len());
    let mut fits = Vec::with_capacity(pairs.len());
    for pair in pairs {
        let j = pair.joint_index;
        let theta: Vec<Real> = rests.iter().map(|s| s.angles_rad[j]).collect();
        let k: Vec<Real> = rests.iter().map(|s| s.stiffness[j][j]).collect();
        let af: Vec<Real> = rests.iter().map(|s| s.activations[pair.flexor]).collect();
        let ae: Vec<Real> = rests.iter().map(|s| s.activations[pair.extensor]).collect();
        let degenerate = || PpsError::Degenerate {
            joint: pair.joint.clone(),
        };
        let matrix = if symmetric {
            // a_f = off + kt theta + kk k ; a_e = off - kt theta + kk k
            let a = na::DMatrix::from_fn(2 * n, 3, |row, col| {
                let i = row % n;
                let sign = if row < n { 1.0 } else { -1.0 };
                [1.0, sign * theta[i], k[i]][col]
            });
            let b =
                na::DVector::from_fn(2 * n, |row, _| if row < n { af[row] } else { ae[row - n] });
            let x = least_squares(a, b).ok_or_else(degenerate)?;
            [[x[0], x[1], x[2]], [x[0], -x[1], x[2]]]
        } else {
            let a = na::DMatrix::from_fn(n, 3, |i, col| [1.0, theta[i], k[i]][col]);
            let xf = least_squares(a.clone(), na::DVector::from_column_slice(&af))
                .ok_or_else(degenerate)?;
            let xe =
                least_squares(a, na::DVector::from_column_slice(&ae)).ok_or_else(degenerate)?;
            [[xf[0], xf[1], xf[2]], [xe[0], xe[1], xe[2]]]
        };
        let residuals = |row: usize, values: &[Real]| -> Vec<Real> {
            let c = matrix[row];
            (0..n)
                .map(|i| values[i] - (c[0] + c[1] * theta[i] + c[2] * k[i]))
                .collect()
        };
        let (rf, re) = (residuals(0, &af), residuals(1, &ae));
        fits.push(FitQuality {
            joint: pair.joint.clone(),
            flexor_r2: r_squared(&af, &rf),
            extensor_r2: r_squared(&ae, &re),
            flexor_residuals: rf,
            extensor_residuals: re,
        });
        joints.push(PpsJoint { pair, matrix });
    }
    Ok((joints, fits))
}

/// Calibrates a controller: `calibrations` random activation sets run to rest, then least squares.
pub fn calibrate(spec: &ArmSpec, settings: &CalibrationSettings) -> Result<Calibration, PpsError> {
    calibrate_with_progress(spec, settings, None)
}

/// [`calibrate`], calling `progress` with the number of calibrations at rest after each.
pub fn calibrate_with_progress(
    spec: &ArmSpec,
    settings: &CalibrationSettings,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<Calibration, PpsError> {
    let pairs = joint_pairs(spec)?;
    if settings.calibrations < 3 {
        return Err(PpsError::TooFewCalibrations {
            count: settings.calibrations,
        });
    }
    check_count("calibrations", settings.calibrations)?;
    let points = pair_activations(spec, &pairs, settings.calibrations, settings.seed);
    let samples = run_sweep(spec, &points, &settings.sweep, progress)?;
    fit(spec, samples, settings.symmetric)
}

/// A controller calibrated on an arm in your own world ([`ArmModel`]), with its rests.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelCalibration {
    /// The controller, in the model's joint and muscle order.
    pub controller: PpsController,
    /// The calibration activations (N) and the static rest each came to.
    pub rests: Vec<(Vec<Real>, RestState)>,
    /// Per joint fit quality.
    pub fits: Vec<FitQuality>,
}

/// Calibrates a controller on an arm built in your own world, gravity included:
/// `pairs[j] = (flexor, extensor)` are joint `j`'s antagonists in the model's muscle order, and
/// each of `settings.calibrations` random activation sets (seed `settings.seed`, muscles outside
/// the pairs at zero) comes to rest by the model's static solver ([`ArmModel::equilibrium`],
/// from the zero pose). Rests that did not converge are left out of the fit.
pub fn calibrate_model(
    model: &ArmModel,
    pairs: &[(usize, usize)],
    settings: &CalibrationSettings,
) -> Result<ModelCalibration, PpsError> {
    let muscles = model.muscle_count();
    if pairs.len() != model.joint_count() {
        return Err(PpsError::WrongGoalCount {
            got: pairs.len(),
            expected: model.joint_count(),
        });
    }
    let joint_pairs: Vec<JointPair> = pairs
        .iter()
        .enumerate()
        .map(|(j, &(flexor, extensor))| {
            let joint = format!("joint {j}");
            if flexor >= muscles || extensor >= muscles || flexor == extensor {
                return Err(PpsError::NoPair { joint });
            }
            Ok(JointPair {
                joint,
                joint_index: j,
                flexor,
                extensor,
            })
        })
        .collect::<Result<_, _>>()?;
    if settings.calibrations < 3 {
        return Err(PpsError::TooFewCalibrations {
            count: settings.calibrations,
        });
    }
    check_count("calibrations", settings.calibrations)?;
    let max = model.max_activations();
    let mut masked = vec![0.0; max.len()];
    for pair in &joint_pairs {
        masked[pair.flexor] = max[pair.flexor];
        masked[pair.extensor] = max[pair.extensor];
    }
    let start = vec![0.0; model.joint_count()];
    let rests = random_activations(&masked, settings.calibrations, settings.seed)
        .into_iter()
        .map(|a| {
            let rest = model.equilibrium(&a, &start, &SolverSettings::default())?;
            Ok((a, rest))
        })
        .filter(|rest| rest.as_ref().map_or(true, |(_, rest)| rest.converged))
        .collect::<Result<Vec<_>, ModelError>>()?;
    let samples: Vec<FitSample<'_>> = rests
        .iter()
        .map(|(a, rest)| FitSample {
            activations: a,
            angles_rad: &rest.angles_rad,
            stiffness: &rest.stiffness.matrix,
        })
        .collect();
    let (joints, fits) = fit_pairs(joint_pairs, &samples, settings.symmetric)?;
    Ok(ModelCalibration {
        controller: PpsController {
            joints,
            max_activations: max,
        },
        rests,
        fits,
    })
}
