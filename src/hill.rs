//! The linear Hill-type muscle model (paper eq. 1), with no Rapier types.
//!
//! | quantity | symbol | formula | unit |
//! |---|---|---|---|
//! | stretch | `x` | `l - l_rest` (path length minus rest length) | m |
//! | stretch rate | `dx/dt` | lengthening velocity of the path | m/s |
//! | activation | `A` | neural drive, a force | N |
//! | tension | `T` | `dT/dt = (Ks/b) (Kp x + b dx/dt + A - (1 + Kp/Ks) T)`, `T >= 0` | N |
//! | rate constant | `lambda` | `(Ks + Kp) / b` | 1/s |
//! | gain | `g` | `Ks / (Ks + Kp)` | 1 |
//! | steady tension | `T*` | `max(0, g (Kp x + A))` | N |
//! | effective stiffness | `keff` | `Ks Kp / (Ks + Kp)` = `dT*/dx` | N/m |
//! | parallel elongation | `x_p` | `x - T / Ks` (the series spring carries `T`, so stretches `T / Ks`) | m |
//! | stored energy | `E` | `T^2 / (2 Ks) + Kp max(0, x_p)^2 / 2` | J |
//!
//! # Passivity
//! Eq. 1 is a series spring `Ks` in line with a parallel spring `Kp`, a damper `b` and the
//! contractile element `A`: `T = Ks (x - x_p) = Kp x_p + b dx_p/dt + A`. With `A = 0` the stored
//! energy above changes as `dE/dt = T dx/dt - b (dx_p/dt)^2` (the parallel element only resists
//! stretch: compressed, it stores nothing, and then `T > 0` forces `dx_p/dt > 0`), so a muscle
//! returns at most the work done on it: kinetic energy plus `E` never grows
//! (`tests/passivity.rs` checks it on the stepped arms).
//!
//! # Integration
//! The equation is linear in `T` for a given length history. Over one step the length is taken
//! to move linearly, `x(t) = x0 + v t`, and the step is solved in closed form
//! (`T(t) = p(t) + (T0 - p(0)) e^{-lambda t}` with `p(t) = g (Kp x(t) + b v + A) - g Kp v / lambda`),
//! so no step size makes it unstable. A muscle only pulls: when the unconstrained solution would
//! cross zero, the tension stays at zero until the drive `g (Kp x + b v + A)` turns positive again,
//! and the exact crossing times inside the step are found, so the constraint is honoured exactly.

use crate::error::ParameterError;
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// The three constants of the Hill model.
///
/// Use [`HillParams::new`] to get validated parameters (finite; Ks and b strictly positive, Kp at
/// least 0: `Kp = 0` is a muscle without a parallel spring, whose steady tension is `A`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HillParams {
    /// Parallel spring constant `Kp`, N/m. Default 7.5 (cat femur, the paper's baseline).
    pub kp: Real,
    /// Serial spring constant `Ks`, N/m. Default 13.6.
    pub ks: Real,
    /// Damping constant `b`, N s/m. Default 5.
    pub b: Real,
}

impl Default for HillParams {
    fn default() -> Self {
        Self::CAT_FEMUR
    }
}

impl HillParams {
    /// The paper's baseline (cat femur): `Kp = 7.5`, `Ks = 13.6`, `b = 5`.
    pub const CAT_FEMUR: Self = Self {
        kp: 7.5,
        ks: 13.6,
        b: 5.0,
    };

    /// Validated parameters: each must be finite, Ks and b strictly positive, Kp at least 0.
    ///
    /// # Example
    /// ```
    /// use rapier_muscles::hill::HillParams;
    /// assert!(HillParams::new(7.5, 13.6, 5.0).is_ok());
    /// assert!(HillParams::new(-1.0, 13.6, 5.0).is_err());
    /// ```
    pub fn new(kp: Real, ks: Real, b: Real) -> Result<Self, ParameterError> {
        let params = Self { kp, ks, b };
        params.validate()?;
        Ok(params)
    }

    /// The constants multiplied by `factor` (Kp, Ks and b alike): every time constant stays,
    /// every force scales by `factor` (with the activation range scaled by the same factor; see
    /// [`crate::muscle::MuscleBuilder::strength`]).
    ///
    /// # Example
    /// ```
    /// use rapier_muscles::hill::HillParams;
    /// let game = HillParams::CAT_FEMUR.scaled(100.0);
    /// assert_eq!(game.kp, 750.0);
    /// assert!((game.time_constant_secs() - HillParams::CAT_FEMUR.time_constant_secs()).abs() < 1e-12);
    /// ```
    #[must_use]
    pub fn scaled(&self, factor: Real) -> Self {
        Self {
            kp: self.kp * factor,
            ks: self.ks * factor,
            b: self.b * factor,
        }
    }

    /// Checks that every constant is finite, Ks and b strictly positive and Kp at least 0.
    pub fn validate(&self) -> Result<(), ParameterError> {
        ParameterError::check_non_negative("kp", self.kp)?;
        ParameterError::check_positive("ks", self.ks)?;
        ParameterError::check_positive("b", self.b)
    }

    /// The rate constant `lambda = (Ks + Kp) / b`, 1/s.
    #[inline]
    #[must_use]
    pub fn rate_per_sec(&self) -> Real {
        (self.ks + self.kp) / self.b
    }

    /// The tension time constant `b / (Ks + Kp)`, s (0.237 s for the baseline).
    #[inline]
    #[must_use]
    pub fn time_constant_secs(&self) -> Real {
        self.b / (self.ks + self.kp)
    }

    /// The steady-state gain `g = Ks / (Ks + Kp)`.
    #[inline]
    #[must_use]
    pub fn gain(&self) -> Real {
        self.ks / (self.ks + self.kp)
    }

    /// The effective stiffness `keff = Ks Kp / (Ks + Kp) = dT*/dx` of a taut muscle, N/m.
    #[inline]
    #[must_use]
    pub fn effective_stiffness(&self) -> Real {
        self.ks * self.kp / (self.ks + self.kp)
    }

    /// The steady tension `T* = max(0, Ks/(Ks+Kp) (Kp x + A))` for a stretch `x` (m) held
    /// constant and an activation `A` (N).
    #[inline]
    #[must_use]
    pub fn steady_tension(&self, stretch: Real, activation: Real) -> Real {
        (self.gain() * (self.kp * stretch + activation)).max(0.0)
    }

    /// The elastic energy stored in the series and parallel springs for a tension `T` (N) at a
    /// stretch `x` (m): `T^2 / (2 Ks) + Kp max(0, x - T/Ks)^2 / 2`, J.
    #[inline]
    #[must_use]
    pub fn stored_energy(&self, tension: Real, stretch: Real) -> Real {
        let parallel = (stretch - tension / self.ks).max(0.0);
        0.5 * tension * tension / self.ks + 0.5 * self.kp * parallel * parallel
    }

    /// The drive `Kp x + A` whose sign decides whether a muscle at rest is taut (`> 0`),
    /// slack (`< 0`) or exactly on its slack threshold (`= 0`), N.
    #[inline]
    #[must_use]
    pub fn steady_drive(&self, stretch: Real, activation: Real) -> Real {
        self.kp * stretch + activation
    }

    /// Advances the tension over `dt_secs` in closed form.
    ///
    /// `tension` is `T` at the start of the step (N, `>= 0`), the stretch moves linearly from
    /// `stretch` (m) at the rate `stretch_rate` (m/s), and `activation` (N) is held. The result is
    /// the exact tension at the end of the step of the model with `T >= 0` enforced.
    #[must_use]
    pub fn step_tension(
        &self,
        tension: Real,
        stretch: Real,
        stretch_rate: Real,
        activation: Real,
        dt_secs: Real,
    ) -> Real {
        HillStep::new(*self, dt_secs).step_tension(tension, stretch, stretch_rate, activation)
    }
}

/// [`HillParams::step_tension`] for fixed parameters and a fixed time step, with the constants
/// of the step (rate, gain and the step's exponential) computed once: the same results, bit for
/// bit, at a fraction of the cost when many steps share `dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct HillStep {
    params: HillParams,
    dt_secs: Real,
    rate: Real,
    gain: Real,
    /// `expm1(-rate dt)`.
    decay_m1: Real,
    /// The end tension's slope in the length change over a taut step, N/m (see
    /// [`Self::step_tension_held_with_slope`]).
    taut_slope_n_per_m: Real,
}

impl HillStep {
    /// `true` if these are the constants of `params` over `dt_secs`.
    #[inline]
    pub(crate) fn fits(&self, params: HillParams, dt_secs: Real) -> bool {
        self.dt_secs == dt_secs && self.params == params
    }

    /// The step of `params` over `dt_secs`.
    #[must_use]
    pub fn new(params: HillParams, dt_secs: Real) -> Self {
        let rate = params.rate_per_sec();
        let (gain, decay_m1) = (params.gain(), (-rate * dt_secs).exp_m1());
        let (kp, b) = (params.kp, params.b);
        let d_dv = gain * kp * dt_secs - gain * (b - kp / rate) * decay_m1;
        Self {
            params,
            dt_secs,
            rate,
            gain,
            decay_m1,
            taut_slope_n_per_m: d_dv / dt_secs,
        }
    }

    /// The tension at the end of the step (see [`HillParams::step_tension`]).
    #[inline]
    #[must_use]
    pub fn step_tension(
        &self,
        tension: Real,
        stretch: Real,
        stretch_rate: Real,
        activation: Real,
    ) -> Real {
        let tension = tension.max(0.0);
        let step = LinearStep::new(self, stretch, stretch_rate, activation);
        match step.advance_taut(tension, self.dt_secs, self.decay_m1) {
            Some(at_end) => at_end,
            None => self.step_tension_general(tension, stretch, stretch_rate, activation),
        }
    }

    /// [`Self::step_tension`] at a length held over the step (stretch rate 0), and the end
    /// tension's slope in the length change over the step, `(T, dT/dl)` (N, N/m): a muscle held
    /// over one step is a spring of this stiffness about the length it stays at. The slope is
    /// `(dT/dv) / dt` with `dT/dv = g Kp dt + g (b - Kp / lambda) (1 - e)`,
    /// `e = exp(-lambda dt)` (about `Ks` for a short step), while the muscle stays taut over the
    /// step; zero otherwise (a slack or slackening muscle's end tension does not depend smoothly
    /// on the motion).
    #[inline]
    #[must_use]
    pub fn step_tension_held_with_slope(
        &self,
        tension: Real,
        stretch: Real,
        activation: Real,
    ) -> (Real, Real) {
        let tension = tension.max(0.0);
        // `LinearStep::advance_taut` with no drive slope and no lag: the same result, bit for
        // bit, at less cost (this is the implicit coupling's step for every muscle).
        let drive = self.gain * (self.params.kp * stretch + activation);
        if self.dt_secs > 0.0 && (tension > 0.0 || drive > 0.0) {
            let at_end = tension + (tension - drive) * self.decay_m1;
            if at_end >= 0.0 && drive >= 0.0 {
                let slope = if at_end > 0.0 {
                    self.taut_slope_n_per_m
                } else {
                    0.0
                };
                return (at_end.max(0.0), slope);
            }
        }
        let general = self.step_tension_general(tension, stretch, 0.0, activation);
        (general, 0.0)
    }

    /// [`Self::step_tension`] in every case, out of line: it makes the step again from its
    /// inputs, so the common case keeps the step in registers (see [`LinearStep::advance_taut`]).
    #[inline(never)]
    fn step_tension_general(
        &self,
        tension: Real,
        stretch: Real,
        stretch_rate: Real,
        activation: Real,
    ) -> Real {
        LinearStep::new(self, stretch, stretch_rate, activation).advance_general(
            tension,
            self.dt_secs,
            self.decay_m1,
        )
    }
}

/// One step of the model with a linearly moving length: the forcing `f(t) = f0 + f1 t`.
struct LinearStep {
    /// `lambda = (Ks + Kp) / b`, 1/s.
    rate: Real,
    /// Forcing (the tension the muscle is drawn towards) at the start of the step, N.
    drive_start: Real,
    /// Slope of the forcing, N/s.
    drive_slope: Real,
    /// `drive_slope / rate`: how far the particular solution lags behind the forcing, N.
    lag: Real,
}

impl LinearStep {
    fn new(step: &HillStep, stretch: Real, stretch_rate: Real, activation: Real) -> Self {
        let (params, gain, rate) = (&step.params, step.gain, step.rate);
        let drive_slope = gain * params.kp * stretch_rate;
        Self {
            rate,
            drive_start: gain * (params.kp * stretch + params.b * stretch_rate + activation),
            drive_slope,
            lag: drive_slope / rate,
        }
    }

    /// Forcing at time `t` into the step, N.
    fn drive(&self, t: Real) -> Real {
        self.drive_start + self.drive_slope * t
    }

    /// Unconstrained solution at `t` from `tension` at `t0`, with the exact exponential.
    fn free_solution(&self, tension: Real, t0: Real, t: Real) -> Real {
        // T(t) = T0 + f1 (t - t0) + (T0 - f(t0) + f1/lambda) * expm1(-lambda (t - t0))
        let elapsed = t - t0;
        let offset = tension - self.drive(t0) + self.lag;
        tension + self.drive_slope * elapsed + offset * (-self.rate * elapsed).exp_m1()
    }

    /// The tension after `dt`, with `decay_m1 = expm1(-rate dt)`, in the common case: taut over
    /// the whole step, which the cheap bound of [`Self::first_zero`] proves. `None` otherwise
    /// ([`Self::advance_general`] then has the answer). Where it answers, the same result as
    /// `advance_general`, bit for bit.
    #[inline]
    fn advance_taut(&self, tension: Real, dt: Real, decay_m1: Real) -> Option<Real> {
        if dt > 0.0 && (tension > 0.0 || self.drive_start > 0.0) {
            let offset = tension - self.drive_start + self.lag;
            let at_end = tension + self.drive_slope * dt + offset * decay_m1;
            let p_start = self.drive_start - self.lag;
            let p_end = p_start + self.drive_slope * dt;
            if at_end >= 0.0 && p_start >= 0.0 && p_end >= 0.0 {
                return Some(at_end.max(0.0));
            }
        }
        None
    }

    /// The tension after `dt`, every case (see [`Self::advance_taut`]).
    fn advance_general(&self, tension: Real, dt: Real, decay_m1: Real) -> Real {
        if dt.is_nan() || dt <= 0.0 {
            return tension;
        }
        // Phase 1: taut from t = 0 (or immediately slack).
        let taut_at_start = tension > 0.0 || self.drive_start > 0.0;
        let slack_from = if taut_at_start {
            // free_solution(tension, 0, dt) with the step's exponential.
            let offset = tension - self.drive_start + self.lag;
            let at_end = tension + self.drive_slope * dt + offset * decay_m1;
            match self.first_zero(tension, dt, at_end) {
                None => return at_end.max(0.0),
                Some(t) => t,
            }
        } else if self.drive_start == 0.0 && self.drive_slope > 0.0 {
            // On the threshold with a rising drive: taut at once, from zero.
            return self.free_solution(0.0, 0.0, dt).max(0.0);
        } else {
            0.0
        };
        // Phase 2: slack while the drive is negative; taut again from zero once it turns positive.
        if self.drive_slope > 0.0 {
            let rise = -self.drive_start / self.drive_slope;
            if rise < dt {
                let rise = rise.max(slack_from);
                return self.free_solution(0.0, rise, dt).max(0.0);
            }
        }
        0.0
    }

    /// The first time in `(0, dt]` at which the unconstrained tension from `tension` reaches zero,
    /// or `None` if it stays positive over the whole step; `at_end` is the unconstrained tension
    /// at `dt`.
    fn first_zero(&self, tension: Real, dt: Real, at_end: Real) -> Option<Real> {
        if at_end < 0.0 {
            return Some(self.bisect(tension, 0.0, dt));
        }
        // T(t) = p(t) + c e^{-lambda t} with c = T0 - f0 + f1/lambda. Only a convex solution
        // (c > 0) that falls first and rises later can dip below zero inside the step.
        let c = tension - self.drive_start + self.lag;
        // Cheap bound first: T(t) >= p(t) when c > 0, and p is linear, so if p stays
        // non-negative over the step there is no dip (this skips the logarithm almost always).
        let p_start = self.drive_start - self.lag;
        let p_end = p_start + self.drive_slope * dt;
        if p_start >= 0.0 && p_end >= 0.0 {
            return None;
        }
        if c > 0.0 && self.drive_slope > 0.0 && self.rate * c > self.drive_slope {
            let t_min = (self.rate * c / self.drive_slope).ln() / self.rate;
            if t_min > 0.0 && t_min < dt && self.free_solution(tension, 0.0, t_min) < 0.0 {
                return Some(self.bisect(tension, 0.0, t_min));
            }
        }
        None
    }

    /// Bisection for the zero of the unconstrained solution in `(lo, hi)`, with `T(lo) >= 0` and
    /// `T(hi) < 0`, to the resolution of `Real`.
    fn bisect(&self, tension: Real, mut lo: Real, mut hi: Real) -> Real {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if self.free_solution(tension, 0.0, mid) < 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: HillParams = HillParams::CAT_FEMUR;

    #[test]
    fn constant_length_approaches_steady_state_exponentially() {
        // For v = 0: T(t) = T* + (T0 - T*) e^{-lambda t}.
        let (x, a) = (0.02, 0.4);
        let t_star = P.steady_tension(x, a);
        let mut t = 0.0;
        let dt = 0.013;
        for k in 1..=400 {
            t = P.step_tension(t, x, 0.0, a, dt);
            let time = dt * k as Real;
            let expected = t_star * (1.0 - (-P.rate_per_sec() * time).exp());
            let tol = if cfg!(feature = "f64") { 1e-12 } else { 1e-5 };
            assert!(
                (t - expected).abs() <= tol * t_star,
                "step {k}: {t} vs {expected}"
            );
        }
    }

    #[test]
    fn one_big_step_equals_many_small_ones_at_constant_length() {
        let big = P.step_tension(0.1, 0.01, 0.0, 0.3, 1.0);
        let mut small = 0.1;
        for _ in 0..1000 {
            small = P.step_tension(small, 0.01, 0.0, 0.3, 0.001);
        }
        let tol = if cfg!(feature = "f64") { 1e-12 } else { 1e-5 };
        assert!((big - small).abs() <= tol * big, "{big} vs {small}");
    }

    #[test]
    fn any_step_size_is_stable() {
        for dt in [1e-6, 1e-2, 1.0, 1e3, 1e9] {
            let t = P.step_tension(5.0, 0.0, 0.0, 0.5, dt);
            assert!(t.is_finite() && (0.0..=5.0).contains(&t), "dt {dt}: {t}");
        }
        // A huge step lands on the steady state.
        let t = P.step_tension(5.0, 0.01, 0.0, 0.5, 1e6);
        assert!((t - P.steady_tension(0.01, 0.5)).abs() < 1e-6);
    }

    #[test]
    fn fast_shortening_never_pushes() {
        // Shortening at 10 m/s drives the unconstrained tension strongly negative.
        let t = P.step_tension(1.0, 0.0, -10.0, 0.0, 0.1);
        assert_eq!(t, 0.0);
        // Slack and with a negative drive: stays exactly zero.
        assert_eq!(P.step_tension(0.0, -0.1, 0.0, 0.2, 0.5), 0.0);
    }

    #[test]
    fn slack_then_taut_within_a_step_matches_fine_stepping() {
        // Start slack (stretch -0.1, drive negative), lengthen fast: the drive turns positive
        // part-way and the tension rises from zero.
        let (x0, v, a) = (-0.1, 0.5, 0.1);
        let dt = 0.5;
        let coarse = P.step_tension(0.0, x0, v, a, dt);
        let mut fine = 0.0;
        let n = if cfg!(feature = "f64") {
            100_000
        } else {
            1_000
        };
        let h = dt / n as Real;
        for k in 0..n {
            fine = P.step_tension(fine, x0 + v * h * k as Real, v, a, h);
        }
        assert!(coarse > 0.0);
        let tol = if cfg!(feature = "f64") { 1e-10 } else { 1e-4 };
        assert!((coarse - fine).abs() <= tol * coarse, "{coarse} vs {fine}");
    }

    #[test]
    fn the_step_slope_equals_finite_differences_of_the_step() {
        let dt = 1.0 / 60.0;
        let step = HillStep::new(HillParams::new(750.0, 1360.0, 500.0).unwrap(), dt);
        let (t0, x, v, a) = (20.0, 0.01, 0.0, 30.0);
        let (tension, slope) = step.step_tension_held_with_slope(t0, x, a);
        assert_eq!(tension, step.step_tension(t0, x, v, a));
        // The taut step is affine in v: a central difference is exact to rounding. A length
        // change dl over the step is a rate change dl / dt.
        let h = 1e-3;
        let fd = (step.step_tension(t0, x, v + h, a) - step.step_tension(t0, x, v - h, a))
            / (2.0 * h * dt);
        // Rounding of T (20 N) over 2h dt: 1e-10 relative in f64, 1e-3 in f32.
        let tolerance = if cfg!(feature = "f64") { 1e-8 } else { 1e-2 };
        assert!((fd - slope).abs() <= tolerance * slope, "{fd} {slope}");
        // About Ks for a step much shorter than the time constant.
        assert!((slope / 1360.0 - 1.0).abs() < 0.05, "{slope}");
        // Slack: no slope.
        assert_eq!(
            step.step_tension_held_with_slope(0.0, -0.5, 0.0),
            (0.0, 0.0)
        );
    }

    #[test]
    fn the_held_step_is_the_general_step_at_rate_zero_bit_for_bit() {
        // Taut, slack, slackening and on the threshold; the step's slope only while taut.
        let step = HillStep::new(HillParams::new(750.0, 1360.0, 500.0).unwrap(), 1.0 / 60.0);
        let values = [-0.3, -1e-3, 0.0, 1e-3, 0.02, 0.5];
        for tension in [0.0, 1e-6, 3.0, 40.0] {
            for stretch in values {
                for activation in [0.0, 0.5, 10.0] {
                    let (held, slope) =
                        step.step_tension_held_with_slope(tension, stretch, activation);
                    let general = step.step_tension(tension, stretch, 0.0, activation);
                    assert_eq!(
                        held.to_bits(),
                        general.to_bits(),
                        "{tension} {stretch} {activation}"
                    );
                    let taut = step.step_tension_general(tension, stretch, 0.0, activation) > 0.0
                        && 750.0 * stretch + activation >= 0.0;
                    let expected = if taut { step.taut_slope_n_per_m } else { 0.0 };
                    assert_eq!(slope, expected, "{tension} {stretch} {activation}");
                }
            }
        }
    }

    #[test]
    fn without_a_parallel_spring_the_tension_settles_to_the_activation() {
        let params = HillParams::new(0.0, 13.6, 5.0).unwrap();
        assert_eq!(params.effective_stiffness(), 0.0);
        assert_eq!(params.steady_tension(0.05, 0.7), 0.7);
        let step = HillStep::new(params, 0.1);
        let mut tension = 0.0;
        for _ in 0..200 {
            tension = step.step_tension(tension, 0.05, 0.0, 0.7);
        }
        // 20 s against a 0.37 s time constant: the activation to rounding (2 ulps in f32).
        let tolerance = if cfg!(feature = "f64") { 1e-12 } else { 1e-6 };
        assert!((tension - 0.7).abs() < tolerance, "{tension}");
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        for (kp, ks, b) in [
            (-1.0, 1.0, 1.0),
            (1.0, 0.0, 1.0),
            (1.0, -1.0, 1.0),
            (1.0, 1.0, Real::NAN),
            (Real::INFINITY, 1.0, 1.0),
        ] {
            assert!(HillParams::new(kp, ks, b).is_err());
        }
    }
}
