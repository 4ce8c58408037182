//! Time series of a motion: an activation schedule, held piecewise constant, run in the rig's
//! world from the protocol's start (every joint at 0 rad and at rest, every tension 0), sampled
//! every few steps.

use crate::arm::{Rig, RigError};
use crate::math::Real;
use crate::muscle::Spindle;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What went wrong with a schedule or its run.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum TrajectoryError {
    /// The schedule cannot be used as given.
    #[error("activation schedule: {0}")]
    Schedule(String),
    /// The run asks for more samples than [`MAX_SAMPLES`].
    #[error(
        "{samples} samples are too many (at most {MAX_SAMPLES}): sample every more steps or \
         simulate a shorter time"
    )]
    TooManySamples {
        /// The samples asked for.
        samples: u64,
    },
    /// The rig could not be stepped or read.
    #[error(transparent)]
    Rig(#[from] RigError),
}

/// The most samples one run keeps in memory.
pub const MAX_SAMPLES: u64 = 10_000_000;

/// Activations (N, one per muscle in spec order) over time: each change holds from its time on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActivationSchedule {
    /// `(time s, activations)`, the first at 0 s, times strictly increasing.
    changes: Vec<(Real, Vec<Real>)>,
}

impl ActivationSchedule {
    /// The same activations throughout.
    #[must_use]
    pub fn constant(activations: Vec<Real>) -> Self {
        Self {
            changes: vec![(0.0, activations)],
        }
    }

    /// Activations that change at the given times (s): the first at 0 s, then strictly later
    /// ones, each with the same number of activations.
    pub fn steps(changes: Vec<(Real, Vec<Real>)>) -> Result<Self, TrajectoryError> {
        let bad = |why: String| Err(TrajectoryError::Schedule(why));
        let Some((first, activations)) = changes.first() else {
            return bad("no rows: give at least the activations at 0 s".into());
        };
        if *first != 0.0 {
            return bad(format!("the first row is at {first} s: start at 0 s"));
        }
        for pair in changes.windows(2) {
            let ((t0, _), (t1, a1)) = (&pair[0], &pair[1]);
            if !(t1.is_finite() && t1 > t0) {
                return bad(format!("time {t1} s after {t0} s: times must increase"));
            }
            if a1.len() != activations.len() {
                return bad(format!(
                    "the row at {t1} s has {} activations, the first {}",
                    a1.len(),
                    activations.len()
                ));
            }
        }
        Ok(Self { changes })
    }

    /// A schedule from CSV text: one row per change, `time_s,a1,a2,...` (an optional header
    /// row is skipped).
    pub fn from_csv_str(text: &str) -> Result<Self, TrajectoryError> {
        let mut changes = Vec::new();
        for (number, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Result<Vec<Real>, _> =
                line.split(',').map(|f| f.trim().parse::<Real>()).collect();
            match fields {
                Ok(fields) if fields.len() >= 2 => {
                    changes.push((fields[0], fields[1..].to_vec()));
                }
                Err(_) if changes.is_empty() && number == 0 => continue, // a header
                _ => {
                    return Err(TrajectoryError::Schedule(format!(
                        "line {}: `{line}` is not `time_s,a1,a2,...` (numbers)",
                        number + 1
                    )))
                }
            }
        }
        Self::steps(changes)
    }

    /// The activations held at `time_secs`.
    #[must_use]
    pub fn at(&self, time_secs: Real) -> &[Real] {
        let index = self.changes.partition_point(|(t, _)| *t <= time_secs);
        &self.changes[index.saturating_sub(1)].1
    }
}

/// The arm's state at one time of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectorySample {
    /// Time since the start, s.
    pub time_secs: Real,
    /// The activations held, N.
    pub activations: Vec<Real>,
    /// Joint angles, rad.
    pub angles_rad: Vec<Real>,
    /// Joint angular velocities, rad/s.
    pub velocities_rad_per_sec: Vec<Real>,
    /// Muscle tensions, N.
    pub tensions_n: Vec<Real>,
    /// Muscle spindle signals: path length (m) and lengthening velocity (m/s).
    pub spindles: Vec<Spindle>,
}

/// A run's samples, in time order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// The rig's time step, s.
    pub dt_secs: Real,
    /// Samples at 0 s, every `sample_every_steps` steps, and at the end.
    pub samples: Vec<TrajectorySample>,
}

/// Runs `schedule` on `rig` from the protocol's start for `duration_secs` (rounded up to whole
/// steps), sampling every `sample_every_steps` steps (at least 1) and at the end. The same
/// steps as [`super::simulate_to_rest`] for a constant schedule.
pub fn simulate_schedule(
    rig: &mut Rig,
    schedule: &ActivationSchedule,
    duration_secs: Real,
    sample_every_steps: usize,
) -> Result<Trajectory, TrajectoryError> {
    if !(duration_secs >= 0.0 && duration_secs.is_finite()) {
        return Err(TrajectoryError::Schedule(format!(
            "duration {duration_secs} s: give a finite time >= 0"
        )));
    }
    let dt = rig.dt_secs();
    let steps = (duration_secs / dt).ceil() as u64;
    let every = sample_every_steps.max(1) as u64;
    let samples = steps / every + 2;
    if samples > MAX_SAMPLES {
        return Err(TrajectoryError::TooManySamples { samples });
    }
    rig.reset()?;
    let mut held = schedule.at(0.0);
    rig.set_activations(held)?;
    let mut trajectory = Trajectory {
        dt_secs: dt,
        samples: vec![sample(rig, 0.0)?],
    };
    for step in 1..=steps {
        // The activations of the step's start time.
        let start = (step - 1) as Real * dt;
        let wanted = schedule.at(start);
        if wanted != held {
            rig.set_activations(wanted)?;
            held = wanted;
        }
        rig.step()?;
        if step % every == 0 || step == steps {
            trajectory.samples.push(sample(rig, step as Real * dt)?);
        }
    }
    Ok(trajectory)
}

/// The state now; the spindle signals the muscles' next step takes in the present pose (the
/// lengths' rates over the last step; before the first, from the joint velocities,
/// `dl/dt = -sum_j r_j dq_j/dt`), not the last step's start.
fn sample(rig: &Rig, time_secs: Real) -> Result<TrajectorySample, RigError> {
    let joints = rig.joints().len();
    let velocities: Vec<Real> = (0..joints)
        .map(|j| rig.joint_velocity(j).ok_or_else(|| rig.missing_joint(j)))
        .collect::<Result<_, _>>()?;
    let spindles = rig
        .muscle_lengths()?
        .into_iter()
        .zip(rig.moment_arms()?)
        .zip(rig.muscle_handles())
        .map(|((length_m, arms), &handle)| {
            // `0 - sum`, not `-sum`: a still arm gives +0, not -0.
            let bodies_velocity = 0.0
                - arms
                    .iter()
                    .zip(&velocities)
                    .map(|(r, w)| r * w)
                    .sum::<Real>();
            rig.muscles[handle].spindle_at(length_m, bodies_velocity)
        })
        .collect();
    Ok(TrajectorySample {
        time_secs,
        activations: rig.activations(),
        angles_rad: rig.joint_angles()?,
        velocities_rad_per_sec: velocities,
        tensions_n: rig.tensions(),
        spindles,
    })
}
