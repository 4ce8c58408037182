//! Sweeps: activation grids, seeded random samples and parameter variants, each point run to
//! rest (by simulation or the static solver) and analysed, in parallel with rayon.
//!
//! Results come back in input order and are bit-identical for any number of threads: each
//! simulated point runs in a freshly built world, and nothing is shared between points.

use super::equilibrium::{analyse_rest_state, solve_equilibrium, RestState, SolverSettings};
use super::rest::{simulate_to_rest, RestCriterion};
use crate::arm::{ArmSpec, MuscleParam, Rig, RigError, SpecError};
use crate::math::Real;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use thiserror::Error;

/// How a rest state is found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RestMethod {
    /// The paper's protocol: simulate in the Rapier world until at rest.
    #[default]
    Simulate,
    /// The static equilibrium solver (no time stepping).
    Static,
}

impl std::str::FromStr for RestMethod {
    type Err = SweepError;

    fn from_str(s: &str) -> Result<Self, SweepError> {
        match s {
            "simulate" => Ok(Self::Simulate),
            "static" => Ok(Self::Static),
            other => Err(SweepError::UnknownMethod {
                name: other.to_string(),
            }),
        }
    }
}

impl std::fmt::Display for RestMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Simulate => "simulate",
            Self::Static => "static",
        })
    }
}

/// Settings of a sweep.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SweepSettings {
    /// Simulation or static solver.
    pub method: RestMethod,
    /// Rest criterion of the simulation.
    pub criterion: RestCriterion,
    /// Settings of the static solver.
    pub solver: SolverSettings,
    /// Worker threads (`None`: rayon's default, one per core).
    pub threads: Option<usize>,
}

/// What went wrong in a sweep.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A grid needs at least two levels per muscle.
    #[error(
        "{levels} activation level(s) per muscle: a grid needs at least 2 (0 and the maximum)"
    )]
    TooFewLevels {
        /// The rejected count.
        levels: usize,
    },
    /// A sweep with more points than can be counted (e.g. a grid of `levels^muscles` points).
    #[error("a sweep of {what} has more points than can be counted: use fewer levels or samples")]
    TooManyPoints {
        /// The sweep, e.g. `1000000 levels on 4 muscles`.
        what: String,
    },
    /// A shard outside `1..=count`, or a count of zero.
    #[error("shard {index}/{count}: give I/N with 1 <= I <= N")]
    BadShard {
        /// The shard asked for (1-based).
        index: usize,
        /// The number of shards.
        count: usize,
    },
    /// An unknown rest method name.
    #[error("unknown method `{name}`: use `simulate` or `static`")]
    UnknownMethod {
        /// The rejected name.
        name: String,
    },
    /// A thread count of zero, or the pool could not start.
    #[error("cannot run on {threads} thread(s): {reason}")]
    Threads {
        /// The requested count.
        threads: usize,
        /// Why.
        reason: String,
    },
    /// The arm model is invalid.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// A point could not be run.
    #[error(transparent)]
    Rig(#[from] RigError),
}

/// Every combination of `levels` evenly spaced activations in `[0, max]` per muscle (first
/// muscle slowest), e.g. 11 levels on two muscles = 121 points.
pub fn activation_grid(
    max_activations: &[Real],
    levels: usize,
) -> Result<Vec<Vec<Real>>, SweepError> {
    if levels < 2 {
        return Err(SweepError::TooFewLevels { levels });
    }
    let plan = SweepPlan::Grid { levels };
    plan.points(max_activations, 0..plan.len(max_activations.len())?)
}

/// The points of a sweep, described without listing them: a full grid or seeded random samples.
/// Any contiguous range of its points can be made on its own (a shard, a chunk), the same as in
/// the full list.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SweepPlan {
    /// Every combination of `levels` evenly spaced activations per muscle ([`activation_grid`]).
    Grid {
        /// Levels per muscle, at least 2.
        levels: usize,
    },
    /// `count` uniform random activation sets from `seed` ([`random_activations`]).
    Random {
        /// Number of samples.
        count: usize,
        /// Seed (ChaCha8).
        seed: u64,
    },
}

impl SweepPlan {
    /// The number of points for an arm of `muscles` muscles.
    pub fn len(&self, muscles: usize) -> Result<usize, SweepError> {
        match *self {
            Self::Grid { levels } if levels < 2 => Err(SweepError::TooFewLevels { levels }),
            Self::Grid { levels } => u32::try_from(muscles)
                .ok()
                .and_then(|n| levels.checked_pow(n))
                .ok_or_else(|| SweepError::TooManyPoints {
                    what: format!("{levels} levels on {muscles} muscles"),
                }),
            Self::Random { count, .. } => Ok(count),
        }
    }

    /// The points `range` of the plan (`range` within [`Self::len`]), for muscles with maxima
    /// `max_activations` (N).
    pub fn points(
        &self,
        max_activations: &[Real],
        range: std::ops::Range<usize>,
    ) -> Result<Vec<Vec<Real>>, SweepError> {
        let n = max_activations.len();
        let total = self.len(n)?;
        let range = range.start.min(total)..range.end.min(total);
        match *self {
            Self::Grid { levels } => Ok(range
                .map(|index| {
                    let mut point = vec![0.0; n];
                    let mut k = index;
                    for m in (0..n).rev() {
                        let level = k % levels;
                        k /= levels;
                        point[m] = max_activations[m] * level as Real / (levels - 1) as Real;
                    }
                    point
                })
                .collect()),
            Self::Random { seed, .. } => {
                // The samples before the range are drawn and dropped: the same stream as the
                // full list.
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                let mut sample = || random_point(&mut rng, max_activations);
                for _ in 0..range.start {
                    sample();
                }
                Ok(range.map(|_| sample()).collect())
            }
        }
    }
}

/// The points of shard `index` of `count` (1-based) of a sweep of `total` points: contiguous
/// slices, in order, whose sizes differ by one at most.
pub fn shard_range(
    total: usize,
    index: usize,
    count: usize,
) -> Result<std::ops::Range<usize>, SweepError> {
    if count == 0 || index == 0 || index > count {
        return Err(SweepError::BadShard { index, count });
    }
    let bound = |i: usize| (total as u128 * i as u128 / count as u128) as usize;
    Ok(bound(index - 1)..bound(index))
}

fn random_point(rng: &mut rand_chacha::ChaCha8Rng, max_activations: &[Real]) -> Vec<Real> {
    max_activations
        .iter()
        .map(|&max| {
            let unit: f64 = rng.random();
            max * unit as Real
        })
        .collect()
}

/// `count` activation sets, uniform on `[0, max]` per muscle, from `seed` (ChaCha8: the same
/// seed gives the same samples on any machine).
#[must_use]
pub fn random_activations(max_activations: &[Real], count: usize, seed: u64) -> Vec<Vec<Real>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| random_point(&mut rng, max_activations))
        .collect()
}

/// The maximum activation of every muscle of a spec.
#[must_use]
pub fn max_activations(spec: &ArmSpec) -> Vec<Real> {
    spec.muscles.iter().map(|m| m.max_activation).collect()
}

/// Runs one point on `rig` and analyses its rest state.
pub fn analyse_point(
    rig: &mut Rig,
    activations: &[Real],
    settings: &SweepSettings,
) -> Result<RestState, RigError> {
    match settings.method {
        RestMethod::Simulate => {
            let rest = simulate_to_rest(rig, activations, &settings.criterion)?;
            analyse_rest_state(rig, rest)
        }
        RestMethod::Static => solve_equilibrium(rig, activations, &settings.solver),
    }
}

/// Runs every point of `points` on the arm `spec`, in parallel, and returns the results in input
/// order. `progress` (if given) is called with the number of points done after each point.
pub fn run_sweep(
    spec: &ArmSpec,
    points: &[Vec<Real>],
    settings: &SweepSettings,
    progress: Option<&(dyn Fn(usize) + Sync)>,
) -> Result<Vec<RestState>, SweepError> {
    spec.validate()?;
    // Fail early, with the arm's own message, on a malformed point.
    if let Some(first) = points.first() {
        Rig::from_spec(spec)?.set_activations(first)?;
    }
    let done = AtomicUsize::new(0);
    let work = || -> Result<Vec<RestState>, SweepError> {
        points
            .par_iter()
            .map_init(
                || None::<Rig>,
                |cached, activations| -> Result<RestState, SweepError> {
                    // A simulated point always gets a fresh world (no state carried between
                    // points); the static solver has no state, so its rig is reused.
                    if settings.method == RestMethod::Simulate || cached.is_none() {
                        *cached = Some(Rig::from_spec(spec)?);
                    }
                    let rig = cached.as_mut().ok_or(SweepError::Threads {
                        threads: 0,
                        reason: "no rig".into(),
                    })?;
                    let point = analyse_point(rig, activations, settings)?;
                    let count = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(report) = progress {
                        report(count);
                    }
                    Ok(point)
                },
            )
            .collect()
    };
    match settings.threads {
        None => work(),
        Some(threads) => {
            if threads == 0 {
                return Err(SweepError::Threads {
                    threads,
                    reason: "give at least 1".into(),
                });
            }
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .map_err(|e| SweepError::Threads {
                    threads,
                    reason: e.to_string(),
                })?
                .install(work)
        }
    }
}

/// A parameter override: one muscle (by name) or all.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Override {
    /// Muscle name, or `None` for every muscle.
    pub muscle: Option<String>,
    /// Which parameter.
    pub param: MuscleParam,
    /// The value (m for `rest_length`, N/m for `kp`/`ks`, N s/m for `b`).
    pub value: Real,
}

impl std::str::FromStr for Override {
    type Err = SpecError;

    /// Parses `[MUSCLE.]PARAM=VALUE`, e.g. `ks=27.2` or `flexor.rest_length=0.2`.
    fn from_str(text: &str) -> Result<Self, SpecError> {
        let (lhs, value) = text.split_once('=').ok_or_else(|| SpecError::Parse {
            message: format!("override `{text}`: write [MUSCLE.]PARAM=VALUE, e.g. ks=27.2"),
        })?;
        let value: Real = value.trim().parse().map_err(|_| SpecError::Parse {
            message: format!("override `{text}`: `{value}` is not a number"),
        })?;
        let (muscle, param) = match lhs.trim().rsplit_once('.') {
            Some((muscle, param)) => (Some(muscle.to_string()), param),
            None => (None, lhs.trim()),
        };
        Ok(Self {
            muscle,
            param: param.parse()?,
            value,
        })
    }
}

/// A named set of overrides (e.g. the paper's "short muscles": `rest_length = 0.2`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Label used in file names and reports.
    pub name: String,
    /// The overrides, applied in order.
    pub overrides: Vec<Override>,
}

impl Variant {
    /// `spec` with the overrides applied (validated).
    pub fn apply(&self, spec: &ArmSpec) -> Result<ArmSpec, SpecError> {
        apply_overrides(spec, &self.overrides)
    }
}

/// `spec` with `overrides` applied in order (validated).
pub fn apply_overrides(spec: &ArmSpec, overrides: &[Override]) -> Result<ArmSpec, SpecError> {
    let mut spec = spec.clone();
    for o in overrides {
        spec.set_param(o.muscle.as_deref(), o.param, o.value)?;
    }
    spec.validate()?;
    Ok(spec)
}
