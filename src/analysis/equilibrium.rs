//! The static equilibrium solver: the rest posture for held activations without simulating time,
//! on an [`ArmModel`] ([`ArmModel::equilibrium`]; [`solve_equilibrium`] on a [`Rig`]).
//!
//! Solves `tau(theta) = 0` (steady-state tensions) inside the joint limits by projected
//! pseudo-transient continuation: each iteration solves `(D/h - K) dtheta = tau` with the analytic
//! stiffness `K` as Jacobian and a pseudo time step `h` that starts small (the overdamped flow
//! `D dtheta/dt = tau` from the protocol's start pose, i.e. the basin the damped simulation
//! falls into) and grows as the residual falls (switched evolution relaxation), ending in Newton
//! steps. A joint pushed against a limit is held there (the active set).
//!
//! The verdict uses the eigenvalues of the symmetric stiffness over the free joints: all
//! negative = [`Stability::Stable`], any positive = [`Stability::Unstable`], otherwise a zero
//! direction: [`Stability::Neutral`] where it comes from slack muscles (a joint none pulls on, or
//! muscles on their slack threshold: the arm can rest anywhere in that interval, and a simulation
//! coasts to a dynamics-dependent angle there), [`Stability::Marginal`] where every muscle is
//! taut (a degenerate pose: the torque there is of higher order in the angle).

use super::rest::SimulatedRest;
use crate::arm::{Rig, RigError};
use crate::math::{na, Real};
use crate::model::{ArmModel, ModelError, StaticState, Stiffness};
use serde::{Deserialize, Serialize};

/// Eigenvalues within this of zero count as neutral, N m/rad.
pub const NEUTRAL_TOLERANCE_NM_PER_RAD: Real = 1e-12;

/// The verdict on an equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stability {
    /// Every free direction is restoring.
    Stable,
    /// Some direction drives the arm away: a disturbance grows.
    Unstable,
    /// Some direction has zero stiffness because muscles are slack (every joint at a limit with
    /// none free is not this: that is stable): the arm can sit anywhere along it.
    Neutral,
    /// Some direction has zero linear stiffness although the muscles are taut: a degenerate
    /// equilibrium whose torque is of higher order in the angle (e.g. every moment arm zero at
    /// a path-length extremum). A simulation approaches it ever more slowly, so it stops at its
    /// cap before it settles there.
    Marginal,
}

/// Settings of the static solver.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Largest number of iterations.
    pub max_iterations: usize,
    /// Initial pseudo time step, dimensionless: the pseudo damping of each joint is its own
    /// stiffness magnitude, so 0.1 moves a tenth of the way a Newton step would.
    pub initial_pseudo_step: Real,
    /// Converged when the free joints' torque is below this times the torque scale
    /// `sum_m T_m |r_m|` (relative), or 1e-300 absolute.
    pub relative_torque_tolerance: Real,
}

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            initial_pseudo_step: 0.1,
            relative_torque_tolerance: 1e-14,
        }
    }
}

/// A rest state and its analysis, the one type for a rest everywhere: a static equilibrium found
/// by the solver, the pose where a simulation came to rest, a sweep's point, a PPS calibration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RestState {
    /// Held activations, spec order, N.
    pub activations: Vec<Real>,
    /// Joint angles, spec order, rad.
    pub angles_rad: Vec<Real>,
    /// Steady tensions, spec order, N.
    pub tensions_n: Vec<Real>,
    /// Remaining joint torques, N m (zero at free joints; at a limit, the push into it).
    pub torques_nm: Vec<Real>,
    /// Stiffness at the equilibrium.
    pub stiffness: Stiffness,
    /// Eigenvalues of the symmetric stiffness over the free joints, ascending, N m/rad.
    pub eigenvalues: Vec<Real>,
    /// The verdict.
    pub stability: Stability,
    /// Per joint: held at a limit.
    pub at_limit: Vec<bool>,
    /// Per joint: no taut muscle acts on it (a neutral slack interval).
    pub slack: Vec<bool>,
    /// Solver iterations (static), or simulation steps (simulated rest).
    pub steps: usize,
    /// `false` if the iteration cap (or the simulation's time cap) was reached first.
    pub converged: bool,
}

/// What a result state is, one word for every row of every output (see [`RestState::kind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RestKind {
    /// A converged, stable rest with every joint free.
    Rest,
    /// Converged, every free direction restoring, some joint held at (or past) a limit.
    AtLimit,
    /// Converged, but some direction has zero stiffness (slack muscles): the arm can sit anywhere
    /// along it, and where it stopped depends on how it got there.
    Neutral,
    /// Converged, zero linear stiffness along some direction with taut muscles
    /// ([`Stability::Marginal`]): the state is held by higher-order torques, if at all.
    Marginal,
    /// Converged on an equilibrium a disturbance moves away from.
    Unstable,
    /// The run or the solver stopped at its cap before the state settled: not a rest.
    Unconverged,
}

impl RestKind {
    /// Every kind, in the order reports list them.
    pub const ALL: [Self; 6] = [
        Self::Rest,
        Self::AtLimit,
        Self::Neutral,
        Self::Marginal,
        Self::Unstable,
        Self::Unconverged,
    ];

    /// The name outputs use (`rest`, `at_limit`, `neutral`, `unstable`, `unconverged`).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Rest => "rest",
            Self::AtLimit => "at_limit",
            Self::Neutral => "neutral",
            Self::Marginal => "marginal",
            Self::Unstable => "unstable",
            Self::Unconverged => "unconverged",
        }
    }
}

impl std::fmt::Display for RestKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl RestState {
    /// `true` for a strict equilibrium: stable or unstable, not neutral or marginal, and
    /// converged.
    #[must_use]
    pub fn is_strict(&self) -> bool {
        self.converged && matches!(self.stability, Stability::Stable | Stability::Unstable)
    }

    /// The state's kind, by precedence: unconverged, neutral, marginal, unstable, at a limit,
    /// rest.
    #[must_use]
    pub fn kind(&self) -> RestKind {
        if !self.converged {
            RestKind::Unconverged
        } else if self.stability == Stability::Neutral {
            RestKind::Neutral
        } else if self.stability == Stability::Marginal {
            RestKind::Marginal
        } else if self.stability == Stability::Unstable {
            RestKind::Unstable
        } else if self.at_limit.iter().any(|&held| held) {
            RestKind::AtLimit
        } else {
            RestKind::Rest
        }
    }
}

impl RestState {
    /// The kind as seen from joint `joint` (what a per-joint plot draws): the state's own kind,
    /// except that `neutral` needs this joint slack or on a slack threshold and `at_limit`
    /// needs this joint held, so a joint at an ordinary rest beside a slack or held one is a
    /// `rest`. Unconverged, marginal and unstable are the whole state's.
    #[must_use]
    pub fn joint_kind(&self, joint: usize) -> RestKind {
        let slack_here = self.slack.get(joint).copied().unwrap_or(false)
            || self.stiffness.diagonal_left.get(joint) != self.stiffness.diagonal_right.get(joint);
        match self.kind() {
            RestKind::Neutral if !slack_here => self.joint_held_kind(joint),
            RestKind::AtLimit | RestKind::Rest => self.joint_held_kind(joint),
            kind => kind,
        }
    }

    fn joint_held_kind(&self, joint: usize) -> RestKind {
        if self.at_limit.get(joint).copied().unwrap_or(false) {
            RestKind::AtLimit
        } else {
            RestKind::Rest
        }
    }
}

/// How many of `states` are of each kind, in [`RestKind::ALL`]'s order (kinds with none
/// included).
#[must_use]
pub fn count_kinds(states: &[RestState]) -> Vec<(RestKind, usize)> {
    RestKind::ALL
        .iter()
        .map(|&kind| (kind, states.iter().filter(|s| s.kind() == kind).count()))
        .collect()
}

fn clamp_to_limits(model: &ArmModel, angles: &mut [Real]) {
    for (j, angle) in angles.iter_mut().enumerate() {
        let [lower, upper] = model.limits_rad(j);
        *angle = angle.clamp(lower, upper);
    }
}

/// Joints held at a limit: past it (a simulated joint rests a little beyond its limit, Rapier's
/// limit being a soft constraint), or at it and pushed into it (or not pulled away).
fn held_at_limit(model: &ArmModel, angles: &[Real], torques: &[Real]) -> Vec<bool> {
    angles
        .iter()
        .zip(torques)
        .enumerate()
        .map(|(j, (&angle, &torque))| {
            let [lower, upper] = model.limits_rad(j);
            let past = angle > upper || angle < lower;
            past || (angle >= upper && torque >= 0.0) || (angle <= lower && torque <= 0.0)
        })
        .collect()
}

fn max_free_residual(torques: &[Real], held: &[bool]) -> Real {
    torques
        .iter()
        .zip(held)
        .filter(|(_, &h)| !h)
        .fold(0.0, |m, (t, _)| m.max(t.abs()))
}

impl ArmModel {
    /// Whether `angles_rad` under `activations` (the model's orders) would be a stable rest of
    /// the static model: the verdict of the symmetric stiffness's eigenvalues with every joint
    /// free (a limit holds nothing here), whatever the torques. A rest can meet a stiffness goal
    /// on every joint's diagonal and still be unstable through the joints' coupling.
    pub fn stability(
        &self,
        angles_rad: &[Real],
        activations: &[Real],
    ) -> Result<Stability, ModelError> {
        Ok(self.stability_margin(angles_rad, activations)?.0)
    }

    /// [`Self::stability`] and its margin: minus the least restoring eigenvalue of the
    /// symmetric stiffness, N m/rad (positive when stable).
    pub(crate) fn stability_margin(
        &self,
        angles_rad: &[Real],
        activations: &[Real],
    ) -> Result<(Stability, Real), ModelError> {
        let state = self.state(angles_rad, activations)?;
        let every: Vec<usize> = (0..angles_rad.len()).collect();
        let eigenvalues = free_eigenvalues(&state.stiffness.matrix, &every);
        let margin = -eigenvalues.last().copied().unwrap_or(0.0);
        Ok((verdict(&eigenvalues, slack_among(&state, &every)), margin))
    }

    /// The rest posture for held `activations` (N, the model's muscle order, within `[0, max]`)
    /// from `start_rad` (the protocol starts at zero angles): see the module docs.
    pub fn equilibrium(
        &self,
        activations: &[Real],
        start_rad: &[Real],
        settings: &SolverSettings,
    ) -> Result<RestState, ModelError> {
        self.check_counts(start_rad, activations)?;
        self.check_activations(activations)?;
        if let Some(index) = start_rad.iter().position(|a| !a.is_finite()) {
            return Err(ModelError::NonFiniteAngle {
                index,
                value: start_rad[index],
            });
        }
        let n = self.joint_count();
        let mut angles = start_rad.to_vec();
        clamp_to_limits(self, &mut angles);
        let mut eval = self.state_at(&self.geometry(&angles), activations);
        let mut pseudo_step = settings.initial_pseudo_step;
        let mut iterations = 0;
        let mut converged = false;
        while iterations < settings.max_iterations {
            let held = held_at_limit(self, &angles, &eval.torques_nm);
            let residual = max_free_residual(&eval.torques_nm, &held);
            let balanced = settings.relative_torque_tolerance * eval.torque_scale_nm;
            if residual <= balanced || residual <= 1e-300 {
                converged = true;
                break;
            }
            iterations += 1;
            let free: Vec<usize> = (0..n).filter(|&j| !held[j]).collect();
            let m = free.len();
            let matrix = &eval.stiffness.matrix;
            // Scaled pseudo-damping: the step is dimensionless, relative to each joint's stiffness.
            let floor = 1e-6 * eval.torque_scale_nm.max(1e-12);
            let system = na::DMatrix::from_fn(m, m, |a, b| {
                let (i, j) = (free[a], free[b]);
                let damping = matrix[i][i].abs().max(floor);
                let diagonal = if a == b { damping / pseudo_step } else { 0.0 };
                diagonal - matrix[i][j]
            });
            // A joint already in balance stays put: rounding-level torques along a neutral (zero
            // stiffness) direction would otherwise be amplified by the growing pseudo step.
            let rhs = na::DVector::from_fn(m, |a, _| {
                let torque = eval.torques_nm[free[a]];
                if torque.abs() <= balanced {
                    0.0
                } else {
                    torque
                }
            });
            let Some(delta) = system.lu().solve(&rhs) else {
                pseudo_step *= 0.25;
                continue;
            };
            let mut trial = angles.clone();
            for (a, &j) in free.iter().enumerate() {
                trial[j] += delta[a];
            }
            clamp_to_limits(self, &mut trial);
            let moved = trial.iter().zip(&angles).any(|(a, b)| a != b);
            if !moved {
                // The step is below the angles' resolution: as close as the arithmetic allows.
                converged = true;
                break;
            }
            let trial_eval = self.state_at(&self.geometry(&trial), activations);
            let trial_held = held_at_limit(self, &trial, &trial_eval.torques_nm);
            let trial_residual = max_free_residual(&trial_eval.torques_nm, &trial_held);
            if trial_residual < residual || pseudo_step < 1e-3 * settings.initial_pseudo_step {
                // Switched evolution relaxation: grow the pseudo step as the residual falls.
                let ratio = if trial_residual > 0.0 {
                    residual / trial_residual
                } else {
                    1e6
                };
                let growth = if trial_residual < residual {
                    ratio.clamp(2.0, 1e6)
                } else {
                    1.0
                };
                pseudo_step = (pseudo_step * growth).min(1e15);
                angles = trial;
                eval = trial_eval;
            } else {
                pseudo_step *= 0.25;
            }
        }
        Ok(self.classify(activations.to_vec(), angles, eval, iterations, converged))
    }

    /// The rest state at `angles_rad` for held `activations` (e.g. where a simulation came to
    /// rest after `steps` steps): its stiffness, verdict and flags.
    pub fn analyse_rest(
        &self,
        activations: &[Real],
        angles_rad: &[Real],
        steps: usize,
        converged: bool,
    ) -> Result<RestState, ModelError> {
        let state = self.state(angles_rad, activations)?;
        Ok(self.classify(
            activations.to_vec(),
            angles_rad.to_vec(),
            state,
            steps,
            converged,
        ))
    }

    /// The equilibrium at `angles` (held `activations`), from its static state there.
    fn classify(
        &self,
        activations: Vec<Real>,
        angles_rad: Vec<Real>,
        state: StaticState,
        steps: usize,
        converged: bool,
    ) -> RestState {
        let at_limit = held_at_limit(self, &angles_rad, &state.torques_nm);
        let free: Vec<usize> = (0..angles_rad.len()).filter(|&j| !at_limit[j]).collect();
        let eigenvalues = free_eigenvalues(&state.stiffness.matrix, &free);
        let stability = verdict(&eigenvalues, slack_among(&state, &free));
        RestState {
            activations,
            angles_rad,
            tensions_n: state.stiffness.tensions_n.clone(),
            torques_nm: state.torques_nm,
            stiffness: state.stiffness,
            stability,
            eigenvalues,
            at_limit,
            slack: state.slack,
            steps,
            converged,
        }
    }

    /// Every distinct equilibrium for `activations`: the solver started from a grid of
    /// `samples_per_joint` poses per joint over the joint ranges (limits included; a joint
    /// without limits over `[-pi, pi]`), with a large initial pseudo step (Newton),
    /// deduplicated to 1e-6 rad (degenerate zero-stiffness roots converge slowly and land a few
    /// 1e-7 rad apart). Sorted by angles.
    pub fn equilibria(
        &self,
        activations: &[Real],
        samples_per_joint: usize,
    ) -> Result<Vec<RestState>, ModelError> {
        let n = self.joint_count();
        let samples = samples_per_joint.max(2);
        let settings = SolverSettings {
            initial_pseudo_step: 1e3,
            ..SolverSettings::default()
        };
        let mut found: Vec<RestState> = Vec::new();
        let total = (samples as u128).pow(n as u32);
        if total > 1 << 24 {
            return Err(ModelError::TooManyStarts { total });
        }
        for index in 0..total as usize {
            let mut k = index;
            let start: Vec<Real> = (0..n)
                .map(|j| {
                    let [lower, upper] = self.limits_rad(j);
                    let (lower, upper) = if lower.is_finite() && upper.is_finite() {
                        (lower, upper)
                    } else {
                        (
                            -core::f64::consts::PI as Real,
                            core::f64::consts::PI as Real,
                        )
                    };
                    let i = k % samples;
                    k /= samples;
                    lower + (upper - lower) * i as Real / (samples - 1) as Real
                })
                .collect();
            let eq = self.equilibrium(activations, &start, &settings)?;
            if !eq.converged {
                continue;
            }
            let duplicate = found.iter().any(|other| {
                other
                    .angles_rad
                    .iter()
                    .zip(&eq.angles_rad)
                    .all(|(a, b)| (a - b).abs() < 1e-6)
            });
            if !duplicate {
                found.push(eq);
            }
        }
        found.sort_by(|a, b| {
            a.angles_rad
                .iter()
                .zip(&b.angles_rad)
                .map(|(x, y)| x.total_cmp(y))
                .find(|o| o.is_ne())
                .unwrap_or(core::cmp::Ordering::Equal)
        });
        Ok(found)
    }
}

/// The rig's static model, after the rig's own checks (its messages name the arm's joints and
/// muscles).
fn model_of(rig: &Rig) -> Result<ArmModel, RigError> {
    rig.check_intact()?;
    Ok(ArmModel::of_rig(rig)?)
}

/// The rest posture of `rig` for `activations` (N, spec order) from `start_rad` (the protocol
/// starts at zero angles), by [`ArmModel::equilibrium`]. The rig's activations are set, its pose
/// ends at the equilibrium.
pub fn solve_equilibrium_from(
    rig: &mut Rig,
    activations: &[Real],
    start_rad: &[Real],
    settings: &SolverSettings,
) -> Result<RestState, RigError> {
    rig.set_activations(activations)?;
    if start_rad.len() != rig.joints().len() || start_rad.iter().any(|a| !a.is_finite()) {
        // The rig's own message for a wrong count or angle.
        rig.set_joint_angles(start_rad)?;
    }
    let eq = model_of(rig)?.equilibrium(activations, start_rad, settings)?;
    rig.set_joint_angles(&eq.angles_rad)?;
    Ok(eq)
}

/// Analyses where a simulation came to rest (see [`simulate_to_rest`]) as a rest state: the
/// stiffness with steady-state tensions at its angles, the verdict and the flags. Leaves the rig
/// at that pose.
///
/// [`simulate_to_rest`]: super::rest::simulate_to_rest
pub fn analyse_rest_state(rig: &mut Rig, rest: SimulatedRest) -> Result<RestState, RigError> {
    rig.set_joint_angles(&rest.angles_rad)?;
    let eq = model_of(rig)?.analyse_rest(
        &rest.activations,
        &rest.angles_rad,
        rest.steps,
        rest.converged,
    )?;
    Ok(eq)
}

/// The rest posture for `activations` from the protocol's start pose (all joints at 0 rad).
pub fn solve_equilibrium(
    rig: &mut Rig,
    activations: &[Real],
    settings: &SolverSettings,
) -> Result<RestState, RigError> {
    let start = vec![0.0; rig.joints().len()];
    solve_equilibrium_from(rig, activations, &start, settings)
}

fn free_eigenvalues(matrix: &[Vec<Real>], free: &[usize]) -> Vec<Real> {
    let m = free.len();
    if m == 0 {
        return Vec::new();
    }
    let symmetric = na::DMatrix::from_fn(m, m, |a, b| {
        0.5 * (matrix[free[a]][free[b]] + matrix[free[b]][free[a]])
    });
    let mut values: Vec<Real> = symmetric.symmetric_eigenvalues().iter().copied().collect();
    values.sort_by(|a, b| a.total_cmp(b));
    values
}

/// `true` if slack muscles can explain a zero stiffness over the `free` joints: one of them has
/// no taut muscle, or a muscle sits on its slack threshold (the stiffness is one-sided).
fn slack_among(state: &StaticState, free: &[usize]) -> bool {
    state.stiffness.one_sided || free.iter().any(|&j| state.slack[j])
}

/// Stable, unstable, or a zero direction: neutral where `slack` explains it, else marginal.
fn verdict(eigenvalues: &[Real], slack: bool) -> Stability {
    if eigenvalues
        .iter()
        .any(|&l| l > NEUTRAL_TOLERANCE_NM_PER_RAD)
    {
        Stability::Unstable
    } else if eigenvalues
        .iter()
        .all(|&l| l < -NEUTRAL_TOLERANCE_NM_PER_RAD)
    {
        Stability::Stable
    } else if slack {
        Stability::Neutral
    } else {
        Stability::Marginal
    }
}

/// Every distinct equilibrium of `rig` for `activations` ([`ArmModel::equilibria`]). The rig's
/// activations are set.
pub fn scan_equilibria(
    rig: &mut Rig,
    activations: &[Real],
    samples_per_joint: usize,
) -> Result<Vec<RestState>, RigError> {
    rig.set_activations(activations)?;
    Ok(model_of(rig)?.equilibria(activations, samples_per_joint)?)
}
