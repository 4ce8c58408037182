//! One muscle's step: the spindle signals taken, its model advanced over `dt`, and what its
//! route adds for the step (see the stepping contract in [`crate::muscle`]).

use super::{Muscle, MuscleModel, Spindle, StepStart};
use crate::hill::HillStep;
use crate::math::{all_finite, Real};

impl Muscle {
    /// Takes the path's length (m) and lengthening velocity as its bodies' velocities give it
    /// (m/s), just sampled, and advances the model over `dt_secs`; returns the tension the route adds for the step (N) and,
    /// if `implicit`, its slope in the length change over the step (N/m; else zero): the route's
    /// force over the step is `tension + slope dl`.
    #[inline]
    pub(super) fn advance(
        &mut self,
        (length_m, bodies_velocity): (Real, Real),
        dt_secs: Real,
        implicit: bool,
        hill_step: &mut Option<HillStep>,
    ) -> (Real, Real) {
        self.spindle = self.spindle_at(length_m, bodies_velocity);
        let rate = self.spindle.lengthening_velocity;
        self.sampled_step_secs = all_finite([length_m, rate]).then_some(dt_secs);
        // An explicit step looks ahead, at the bodies' velocities.
        let lengthening_velocity = if implicit { rate } else { bodies_velocity };
        match self.model {
            MuscleModel::Linear(params) => {
                let hill = match hill_step {
                    Some(step) if step.fits(params, dt_secs) => step,
                    _ => &*hill_step.insert(HillStep::new(params, dt_secs)),
                };
                let slope = self.advance_linear(hill, dt_secs, implicit, bodies_velocity);
                (self.tension, slope)
            }
            MuscleModel::Mujoco(ref muscle) => {
                self.step_start = None;
                self.act = muscle.step_activation(self.activation, self.act, dt_secs);
                let force = muscle.force(length_m, lengthening_velocity, self.act);
                let finite = all_finite([
                    force.tension_n,
                    force.slope_n_per_m,
                    force.damping_n_s_per_m,
                ]);
                if !finite {
                    self.tension = 0.0;
                    return (0.0, 0.0);
                }
                self.tension = force.tension_n;
                if implicit {
                    // Linear in the step's length change dl at the velocity dl / dt:
                    // T(l, v) + dT/dl dl + dT/dv (dl / dt - v).
                    let damping = force.damping_n_s_per_m;
                    let at_rest = force.tension_n - damping * lengthening_velocity;
                    (at_rest, force.slope_n_per_m + damping / dt_secs)
                } else {
                    (force.tension_n, 0.0)
                }
            }
        }
    }

    /// The spindle signals a step would take at path length `length_m` (m), with
    /// `bodies_velocity` the lengthening velocity its bodies' velocities give (m/s). Rapier's
    /// velocities are not always the motion (an impulse joint's position correction moves
    /// bodies with velocities it then takes out of the ones it reports; a hit reports a
    /// velocity the solver takes back): the spindle reads the length's own rate over the last
    /// step, and the bodies' only where no last length is known.
    #[inline]
    pub(crate) fn spindle_at(&self, length_m: Real, bodies_velocity: Real) -> Spindle {
        let lengthening_velocity = match self.sampled_step_secs {
            Some(last_dt) => (length_m - self.spindle.length_m) / last_dt,
            None => bodies_velocity,
        };
        Spindle {
            length_m,
            lengthening_velocity,
        }
    }

    /// The linear model's step with its constants `hill` (see [`Self::advance`]): the new
    /// tension is `self.tension`, the slope is returned.
    #[inline]
    fn advance_linear(
        &mut self,
        hill: &HillStep,
        dt_secs: Real,
        implicit: bool,
        velocity: Real,
    ) -> Real {
        self.act = self.activation;
        let stretch = self.spindle.length_m - self.rest_length_m;
        let (tension, slope) = if implicit {
            // The last step's tension as the motion really went: the solver moved the joints
            // along the muscle's linearisation, not at the velocity it was predicted with.
            if let Some(start) = self.step_start.take().filter(|s| s.dt_secs == dt_secs) {
                let rate = (stretch - start.stretch) / dt_secs;
                let redone =
                    hill.step_tension(start.tension, start.stretch, rate, start.activation);
                if all_finite([redone]) {
                    self.tension = redone;
                }
            }
            self.step_start = Some(StepStart {
                tension: self.tension,
                stretch,
                activation: self.activation,
                dt_secs,
            });
            // Predicted at rest: the motion within the step is the solver's, through the slope
            // (the taut step is affine in the rate; and impulse-jointed bodies report velocities
            // at rest that are not motion).
            hill.step_tension_held_with_slope(self.tension, stretch, self.activation)
        } else {
            self.step_start = None;
            (
                hill.step_tension(self.tension, stretch, velocity, self.activation),
                0.0,
            )
        };
        self.tension = if all_finite([tension]) { tension } else { 0.0 };
        slope
    }

    /// A step found a body of the muscle gone: no tension, and nothing to redo.
    pub(super) fn lose_body(&mut self) {
        self.tension = 0.0;
        self.restart();
    }
}
