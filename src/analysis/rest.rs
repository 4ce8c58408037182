//! The paper's experiment protocol: hold activations from a zero start and step until at rest.
//!
//! Start: every joint at 0 rad and at rest, every tension 0; the activations are set at t = 0 and
//! held. At rest when, between subsequent steps, every tension changes by less than
//! [`RestCriterion::tension_change_n`], every spindle length by less than
//! [`RestCriterion::spindle_change_m`] (the paper's two tests) and every joint angle by less than
//! [`RestCriterion::angle_change_rad`] (ours: near +-pi/2 the moment arms vanish and the paper's
//! tests alone can stop while the arm still creeps), for [`RestCriterion::hold_steps`]
//! consecutive steps. A cap on simulated time ends a run that does not settle, with
//! `converged = false` and the last changes.

use crate::arm::{Rig, RigError};
use crate::math::Real;
use crate::muscle::Spindle;
use serde::{Deserialize, Serialize};

/// When a simulation counts as at rest.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RestCriterion {
    /// Largest tension change between subsequent steps, N (paper: 1e-11).
    pub tension_change_n: Real,
    /// Largest spindle length change between subsequent steps, m (paper: 1e-12).
    pub spindle_change_m: Real,
    /// Largest joint angle change between subsequent steps, rad (ours: 1e-12).
    pub angle_change_rad: Real,
    /// How many consecutive steps all three must hold.
    pub hold_steps: usize,
    /// Simulated time after which the run gives up, s.
    pub max_time_secs: Real,
}

impl Default for RestCriterion {
    /// [`Self::for_precision`]: the paper's thresholds in the f64 build, [`Self::GAME`] in f32.
    fn default() -> Self {
        Self::for_precision()
    }
}

impl RestCriterion {
    /// The paper's thresholds plus our angle test, held for 3 steps, at most 600 s simulated.
    pub const PAPER: Self = Self {
        tension_change_n: 1e-11,
        spindle_change_m: 1e-12,
        angle_change_rad: 1e-12,
        hold_steps: 3,
        max_time_secs: 600.0,
    };

    /// Thresholds an `f32` world can meet (tensions are quantized near 1e-7 N there).
    pub const GAME: Self = Self {
        tension_change_n: 1e-6,
        spindle_change_m: 1e-6,
        angle_change_rad: 1e-6,
        hold_steps: 10,
        max_time_secs: 600.0,
    };

    /// The criterion matching the build's precision: [`Self::PAPER`] for f64, [`Self::GAME`] for f32.
    #[must_use]
    pub fn for_precision() -> Self {
        if core::mem::size_of::<Real>() == 8 {
            Self::PAPER
        } else {
            Self::GAME
        }
    }
}

/// The largest changes between the last two steps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepChanges {
    /// Largest tension change, N.
    pub tension_n: Real,
    /// Largest spindle length change, m.
    pub spindle_m: Real,
    /// Largest joint angle change, rad.
    pub angle_rad: Real,
}

/// The outcome of running the protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimulatedRest {
    /// Held activations, spec order, N.
    pub activations: Vec<Real>,
    /// Joint angles at rest, spec order, rad.
    pub angles_rad: Vec<Real>,
    /// Tensions at rest, spec order, N.
    pub tensions_n: Vec<Real>,
    /// Spindle signals at rest, spec order.
    pub spindles: Vec<Spindle>,
    /// Steps taken.
    pub steps: usize,
    /// Simulated time, s.
    pub time_secs: Real,
    /// `false` when the time cap ended the run before the criterion held.
    pub converged: bool,
    /// The changes over the last step.
    pub last_changes: StepChanges,
}

/// Runs the paper's protocol on `rig`: reset, hold `activations`, step until at rest.
pub fn simulate_to_rest(
    rig: &mut Rig,
    activations: &[Real],
    criterion: &RestCriterion,
) -> Result<SimulatedRest, RigError> {
    rig.reset()?;
    rig.set_activations(activations)?;
    let muscle_count = rig.muscle_handles().len();
    let joint_count = rig.joints().len();
    let mut tensions = rig.tensions();
    let mut lengths = rig.muscle_lengths()?;
    let mut angles = rig.joint_angles()?;
    let max_steps = (criterion.max_time_secs / rig.dt_secs()).ceil().max(1.0) as usize;
    let mut held = 0usize;
    let mut steps = 0usize;
    let mut changes = StepChanges::default();
    let mut converged = false;
    while steps < max_steps {
        rig.step()?;
        steps += 1;
        changes = StepChanges::default();
        for i in 0..muscle_count {
            let muscle = &rig.muscles[rig.muscle_handles()[i]];
            let tension = muscle.tension();
            let length = muscle.spindle().length_m;
            changes.tension_n = changes.tension_n.max((tension - tensions[i]).abs());
            changes.spindle_m = changes.spindle_m.max((length - lengths[i]).abs());
            tensions[i] = tension;
            lengths[i] = length;
        }
        for (j, angle) in angles.iter_mut().enumerate().take(joint_count) {
            let now = rig.joint_angle(j).ok_or_else(|| rig.missing_joint(j))?;
            changes.angle_rad = changes.angle_rad.max((now - *angle).abs());
            *angle = now;
        }
        let quiet = changes.tension_n < criterion.tension_change_n
            && changes.spindle_m < criterion.spindle_change_m
            && changes.angle_rad < criterion.angle_change_rad;
        held = if quiet { held + 1 } else { 0 };
        if held >= criterion.hold_steps.max(1) {
            converged = true;
            break;
        }
    }
    Ok(SimulatedRest {
        activations: activations.to_vec(),
        angles_rad: rig.joint_angles()?,
        tensions_n: rig.tensions(),
        spindles: rig
            .muscle_handles()
            .iter()
            .map(|&h| rig.muscles[h].spindle())
            .collect(),
        steps,
        time_secs: steps as Real * rig.dt_secs(),
        converged,
        last_changes: changes,
    })
}
