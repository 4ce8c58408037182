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
//! reachable point (distance in `(theta, k / k_scale)`): the best of polishes started from the
//! linear solve, all muscles off and the nearest points of a scan of the activation box, so that
//! a local minimum of the least squares is not taken for the nearest point.

use super::equilibrium::SolverSettings;
use super::pps::{joint_pairs, PpsController, PpsError};
use super::sweep::{
    activation_grid, max_activations, run_sweep, RestMethod, SweepError, SweepSettings,
};
use crate::arm::{ArmSpec, Rig};
use crate::control::GoalController;
use crate::math::{na, Real};
use crate::model::{ArmModel, ModelError};
use rayon::prelude::*;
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
    Inverse::of_rig(rig, *settings)?.solve(goals)
}

/// The activations that reach `goals` on `model`, moving only the muscles `used` marks (the
/// others at 0): see [`Inverse`]. For many goals on one model, keep an [`Inverse`].
pub fn inverse_of_model(
    model: &ArmModel,
    used: &[bool],
    goals: &[(Real, Real)],
    settings: &InverseSettings,
) -> Result<InverseResult, PpsError> {
    Inverse::new(model.clone(), used, *settings).solve(goals)
}

/// Points of the seed scan of the nearest-point search: levels per muscle are chosen so that
/// the activation grid has at most this many points.
const SEED_SCAN_POINTS: usize = 4096;

/// The least activation, as a fraction of its limit, of a muscle lifted off zero.
const ZERO_LIFT: Real = if cfg!(feature = "f64") { 1e-9 } else { 1e-6 };

/// Scan points the nearest-point search polishes from (beside the linear solve and all off).
const SEED_STARTS: usize = 4;

/// A starting point of the least squares: activations and what they reach.
#[derive(Clone, Debug)]
struct Seed {
    activations: Vec<Real>,
    reached: Vec<(Real, Real)>,
}

/// The inverse of one model: the goal controller's exact linear solve at the goal pose,
/// polished by bounded least squares on the static solver from the zero pose. A goal that
/// polish does not meet is unreachable; its nearest reachable point is the best of polishes
/// started from the linear solve, all muscles off and the 4 nearest points of a
/// scan of the activation box (made once, on the first unreachable goal, and kept).
pub struct Inverse {
    model: ArmModel,
    used: Vec<bool>,
    settings: InverseSettings,
    seeds: std::sync::OnceLock<Vec<Seed>>,
}

impl Inverse {
    /// The inverse of `model` moving only the muscles `used` marks (the others stay at 0).
    pub fn new(model: ArmModel, used: &[bool], settings: InverseSettings) -> Self {
        let used = (0..model.muscle_count())
            .map(|m| used.get(m) == Some(&true))
            .collect();
        Self {
            model,
            used,
            settings,
            seeds: std::sync::OnceLock::new(),
        }
    }

    /// The inverse of `rig`'s static model on its joints' flexor/extensor pairs.
    pub fn of_rig(rig: &Rig, settings: InverseSettings) -> Result<Self, PpsError> {
        let pairs = joint_pairs(rig.spec())?;
        rig.check_intact().map_err(SweepError::from)?;
        let model = ArmModel::of_rig(rig)?;
        let mut used = vec![false; model.muscle_count()];
        for pair in &pairs {
            used[pair.flexor] = true;
            used[pair.extensor] = true;
        }
        Ok(Self::new(model, &used, settings))
    }

    /// The activations that reach `goals` (one `(angle, stiffness)` per joint), or the nearest
    /// reachable point with `reachable = false`.
    pub fn solve(&self, goals: &[(Real, Real)]) -> Result<InverseResult, PpsError> {
        if goals.len() != self.model.joint_count() {
            return Err(PpsError::WrongGoalCount {
                got: goals.len(),
                expected: self.model.joint_count(),
            });
        }
        let linear = GoalController::using(self.model.clone(), &self.used)
            .solve(goals)?
            .activations;
        let mut best = self.polish(goals, self.seed(linear)?, None)?;
        if self.met(goals, &best.0.reached) {
            return Ok(self.result(goals, best));
        }
        // Slack goals (zero stiffness, which no taut set gives) are met from all off.
        let off = self.seed(vec![0.0; self.model.muscle_count()])?;
        for (i, start) in std::iter::once(Ok(off))
            .chain(
                self.nearest_seeds(goals)?
                    .into_iter()
                    .map(Ok::<_, PpsError>),
            )
            .enumerate()
        {
            if i == 1 && self.met(goals, &best.0.reached) {
                break;
            }
            // A muscle at zero activation may be slack and stiffen by a jump when it starts to
            // pull: polish on each side of that jump, the zeros held and the zeros lifted.
            let start = start?;
            let lifted = self.lifted(&start.activations);
            for (start, floor) in [(start, None), (self.seed(lifted)?, Some(ZERO_LIFT))] {
                let trial = self.polish(goals, start, floor)?;
                if self.distance(goals, &trial.0.reached) < self.distance(goals, &best.0.reached) {
                    best = (trial.0, best.1 + trial.1);
                } else {
                    best.1 += trial.1;
                }
            }
        }
        Ok(self.result(goals, best))
    }

    fn result(&self, goals: &[(Real, Real)], (seed, iterations): (Seed, usize)) -> InverseResult {
        InverseResult {
            goals: goals.to_vec(),
            reachable: self.met(goals, &seed.reached),
            activations: seed.activations,
            reached: seed.reached,
            iterations,
        }
    }

    fn seed(&self, activations: Vec<Real>) -> Result<Seed, ModelError> {
        let reached = reached(&self.model, &activations)?;
        Ok(Seed {
            activations,
            reached,
        })
    }

    fn met(&self, goals: &[(Real, Real)], now: &[(Real, Real)]) -> bool {
        let tolerance = self.settings.tolerance;
        goals
            .iter()
            .zip(now)
            .all(|(g, n)| (g.0 - n.0).abs() <= tolerance && (g.1 - n.1).abs() <= tolerance)
    }

    /// The distance the nearest point minimises (see [`InverseSettings::k_scale`]).
    fn distance(&self, goals: &[(Real, Real)], now: &[(Real, Real)]) -> Real {
        residual(goals, now, self.settings.k_scale).norm()
    }

    /// The [`SEED_STARTS`] scan points nearest to `goals`.
    fn nearest_seeds(&self, goals: &[(Real, Real)]) -> Result<Vec<Seed>, PpsError> {
        let seeds = match self.seeds.get() {
            Some(seeds) => seeds,
            None => {
                let scan = self.scan()?;
                self.seeds.get_or_init(|| scan)
            }
        };
        let mut order: Vec<(Real, usize)> = seeds
            .iter()
            .enumerate()
            .map(|(i, s)| (self.distance(goals, &s.reached), i))
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(order
            .iter()
            .take(SEED_STARTS)
            .map(|&(_, i)| seeds[i].clone())
            .collect())
    }

    /// Rests of a grid over the used muscles' activation box (others at 0).
    fn scan(&self) -> Result<Vec<Seed>, PpsError> {
        let limits = self.model.max_activations();
        let free: Vec<usize> = (0..limits.len()).filter(|&m| self.used[m]).collect();
        let levels = (2..)
            .take_while(|&l: &usize| {
                l.checked_pow(free.len() as u32)
                    .is_some_and(|n| n <= SEED_SCAN_POINTS)
            })
            .last()
            .unwrap_or(2);
        let free_max: Vec<Real> = free.iter().map(|&m| limits[m]).collect();
        activation_grid(&free_max, levels)?
            .into_par_iter()
            .map(|sub| {
                let mut full = vec![0.0; limits.len()];
                for (&m, a) in free.iter().zip(sub) {
                    full[m] = a;
                }
                self.seed(full).map_err(PpsError::from)
            })
            .collect()
    }

    /// `activations` with every used muscle at least [`ZERO_LIFT`] of its limit.
    fn lifted(&self, activations: &[Real]) -> Vec<Real> {
        let limits = self.model.max_activations();
        activations
            .iter()
            .zip(&limits)
            .zip(&self.used)
            .map(|((&a, &max), &used)| if used { a.max(ZERO_LIFT * max) } else { a })
            .collect()
    }

    /// Projected Levenberg-Marquardt from `start` over the used activations, within their
    /// limits: the best point found and the iterations used. With `floor: None` the muscles at
    /// zero in `start` stay there; with `Some(f)` every used muscle stays at `f` of its limit or
    /// more.
    fn polish(
        &self,
        goals: &[(Real, Real)],
        start: Seed,
        floor: Option<Real>,
    ) -> Result<(Seed, usize), PpsError> {
        let (model, settings) = (&self.model, &self.settings);
        let limits = model.max_activations();
        let free: Vec<usize> = (0..limits.len())
            .filter(|&m| self.used[m] && (floor.is_some() || start.activations[m] > 0.0))
            .collect();
        let lower: Vec<Real> = limits
            .iter()
            .map(|&max| floor.unwrap_or(0.0) * max)
            .collect();
        let Seed {
            mut activations,
            reached: mut now,
        } = start;
        let mut r = residual(goals, &now, settings.k_scale);
        let mut lambda = 1e-6;
        let mut iterations = 0;
        while !free.is_empty() && iterations < settings.max_iterations && !self.met(goals, &now) {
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
                    (activations[m] <= lower[m] && gradient[col] > 0.0)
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
                    trial[m] = (trial[m] + delta[col]).clamp(lower[m], limits[m]);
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
        Ok((
            Seed {
                activations,
                reached: now,
            },
            iterations,
        ))
    }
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
