//! MuJoCo's muscle (the `<muscle>` actuator: gain, bias and dynamics of type `muscle`), with
//! MuJoCo's parameter names and defaults, and no Rapier types.
//!
//! | quantity | formula (MuJoCo's `engine_util_misc.c`) | unit |
//! |---|---|---|
//! | optimal length | `L0 = (lengthrange1 - lengthrange0) / (range1 - range0)` | m |
//! | normalised length | `L = range0 + (l - lengthrange0) / L0` | 1 |
//! | normalised velocity | `V = v / (L0 vmax)` | 1 |
//! | peak force | `F0 = force`, or `scale / acc0` when `force < 0` | N |
//! | active force-length | `FL(L)`: four half-quadratics, 0 outside `[lmin, lmax]`, 1 at `L = 1` | 1 |
//! | force-velocity | `FV(V)`: 0 for `V <= -1`, `(V+1)^2` to 0, `fvmax - (y-V)^2/y` to `y = fvmax-1`, then `fvmax` | 1 |
//! | passive force-length | `FP(L)`: 0 to 1, `fpmax x^2/2` to `b = (1+lmax)/2`, then linear | 1 |
//! | tension (pull) | `T = F0 (a FL(L) FV(V) + FP(L))` (MuJoCo's actuator force is `-T`) | N |
//! | activation dynamics | `da/dt = (u - a) / tau`, `tau` from `timeconst` and `tausmooth` (Millard 2013) | 1/s |
//!
//! The tension is affine in the activation at a fixed length and velocity, and so is its slope
//! in the length: a goal controller keeps its linear structure. Where the muscle works on its
//! force-length curve decides what co-contraction does to stiffness: on the ascending limb
//! (`L < 1`) it adds restoring stiffness, on the descending limb it takes it away
//! (`docs/muscle-models.md`).
//!
//! # Integration
//! MuJoCo integrates the activation with its integrator (Euler by default), which overshoots
//! for a step longer than twice the time constant. Here the activation over one step follows
//! the exact solution of `da/dt = (u - a) / tau` with `tau` held at its value at the step's
//! midpoint (an exponential midpoint step): it never passes the control `u`, stays in
//! `[0, 1]` at any `dt`, and converges to MuJoCo's trajectory as `dt` goes to 0 (second order).
//! The force's dependence on velocity reaches the solver through the actuation's implicit
//! coupling (`dT/dv`, see [`crate::actuation`]).

use crate::error::ParameterError;
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// MuJoCo's `mjMINVAL`: the floor of every divisor.
const MINVAL: Real = 1e-15;

/// The parameters of a MuJoCo muscle: `gainprm`/`biasprm` (`range`, `force`, `scale`, `lmin`,
/// `lmax`, `vmax`, `fpmax`, `fvmax`), `dynprm` (`timeconst`, `tausmooth`) and the actuator's
/// `lengthrange`, under MuJoCo's names and with MuJoCo's defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MujocoMuscle {
    /// Operating range of normalised length over the length range (`range`). Default
    /// `[0.75, 1.05]`; a range lower on the ascending limb makes co-contraction stiffen.
    pub range: [Real; 2],
    /// Peak active force `F0`, N (`force`). Default -1: `F0 = scale / acc0`.
    pub force: Real,
    /// `F0 = scale / acc0` when `force < 0` (`scale`). Default 200.
    pub scale: Real,
    /// MuJoCo's `actuator_acc0` (the joint acceleration of a unit actuator force at `qpos0`),
    /// needed only when `force < 0`: copy it from `model.actuator_acc0`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acc0: Option<Real>,
    /// Lower end of the active force-length curve, normalised (`lmin`). Default 0.5.
    pub lmin: Real,
    /// Upper end of the active force-length curve, normalised (`lmax`). Default 1.6.
    pub lmax: Real,
    /// Shortening velocity at which the force vanishes, in `L0` per second (`vmax`). Default 1.5.
    pub vmax: Real,
    /// Passive force at `lmax`, in `F0` (`fpmax`). Default 1.3.
    pub fpmax: Real,
    /// Active force at fast lengthening, in `F0` (`fvmax`). Default 1.2.
    pub fvmax: Real,
    /// Activation and deactivation time constants, s (`timeconst`). Default `[0.01, 0.04]`.
    pub timeconst: [Real; 2],
    /// Width of the smooth switch between the two time constants, in activation (`tausmooth`).
    /// Default 0 (a hard switch).
    pub tausmooth: Real,
    /// The actuator's length range, m (`lengthrange`): the path's shortest and longest length.
    /// `None` in a model file or an [`crate::arm::ArmBuilder`] spec means "computed from the
    /// joint limits" ([`crate::model::ArmModel::length_range`]); a muscle needs one to be built.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lengthrange: Option<[Real; 2]>,
}

impl Default for MujocoMuscle {
    fn default() -> Self {
        Self {
            range: [0.75, 1.05],
            force: -1.0,
            scale: 200.0,
            acc0: None,
            lmin: 0.5,
            lmax: 1.6,
            vmax: 1.5,
            fpmax: 1.3,
            fvmax: 1.2,
            timeconst: [0.01, 0.04],
            tausmooth: 0.0,
            lengthrange: None,
        }
    }
}

/// The tension of a MuJoCo muscle at one state and its slopes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MujocoForce {
    /// Tension `T`, N (never negative).
    pub tension_n: Real,
    /// `dT/dl` at fixed velocity and activation, N/m (negative on the descending limb).
    pub slope_n_per_m: Real,
    /// `dT/dv` at fixed length and activation, N s/m (never negative).
    pub damping_n_s_per_m: Real,
}

/// A muscle's normalised state: `(L0, L, V)` (m, 1, 1).
#[derive(Clone, Copy, Debug)]
struct Normalised {
    optimal_length_m: Real,
    length: Real,
    velocity: Real,
}

impl MujocoMuscle {
    /// A muscle of peak force `force_n` (N) over the length range `lengthrange` (m), every other
    /// parameter MuJoCo's default.
    #[must_use]
    pub fn new(force_n: Real, lengthrange: [Real; 2]) -> Self {
        Self {
            force: force_n,
            lengthrange: Some(lengthrange),
            ..Self::default()
        }
    }

    /// Checks every parameter (the length range only if set).
    pub fn validate(&self) -> Result<(), ParameterError> {
        ParameterError::check_increasing("range", self.range)?;
        ParameterError::check_non_negative("range", self.range[0])?;
        if self.force < 0.0 {
            ParameterError::check_positive("scale", self.scale)?;
            match self.acc0 {
                Some(acc0) => ParameterError::check_positive("acc0", acc0)?,
                None => {
                    return Err(ParameterError::Invalid {
                        name: "force",
                        value: self.force,
                        rule: "a negative force means `scale / acc0`: give `acc0` (MuJoCo's \
                               model.actuator_acc0) or a positive force in N",
                    })
                }
            }
        } else {
            ParameterError::check_positive("force", self.force)?;
        }
        ParameterError::check_increasing("[lmin, 1]", [self.lmin, 1.0])?;
        ParameterError::check_increasing("[1, lmax]", [1.0, self.lmax])?;
        ParameterError::check_positive("vmax", self.vmax)?;
        ParameterError::check_non_negative("fpmax", self.fpmax)?;
        ParameterError::check_increasing("[1, fvmax]", [1.0, self.fvmax])?;
        ParameterError::check_positive("timeconst", self.timeconst[0])?;
        ParameterError::check_positive("timeconst", self.timeconst[1])?;
        ParameterError::check_non_negative("tausmooth", self.tausmooth)?;
        if let Some(range) = self.lengthrange {
            ParameterError::check_increasing("lengthrange", range)?;
            ParameterError::check_non_negative("lengthrange", range[0])?;
        }
        Ok(())
    }

    /// The same muscle `factor` times as strong (`force`, or `scale` when `force < 0`).
    #[must_use]
    pub fn scaled(&self, factor: Real) -> Self {
        let mut scaled = *self;
        if self.force < 0.0 {
            scaled.scale *= factor;
        } else {
            scaled.force *= factor;
        }
        scaled
    }

    /// The peak active force `F0`, N.
    #[must_use]
    pub fn peak_force_n(&self) -> Real {
        if self.force < 0.0 {
            self.scale / self.acc0.unwrap_or(0.0).max(MINVAL)
        } else {
            self.force
        }
    }

    /// The length range, m (`[0, 0]` while unset).
    fn length_range(&self) -> [Real; 2] {
        self.lengthrange.unwrap_or([0.0; 2])
    }

    fn normalise(&self, length_m: Real, velocity: Real) -> Normalised {
        let [lr0, lr1] = self.length_range();
        let optimal_length_m = (lr1 - lr0) / (self.range[1] - self.range[0]).max(MINVAL);
        Normalised {
            optimal_length_m,
            length: self.range[0] + (length_m - lr0) / optimal_length_m.max(MINVAL),
            velocity: velocity / (optimal_length_m * self.vmax).max(MINVAL),
        }
    }

    /// The tension `F0 (a FL FV + FP)` at path length `length_m` (m), lengthening velocity
    /// `velocity` (m/s) and activation `act` (in `[0, 1]`), N, with its slopes.
    #[must_use]
    pub fn force(&self, length_m: Real, velocity: Real, act: Real) -> MujocoForce {
        let f0 = self.peak_force_n();
        let n = self.normalise(length_m, velocity);
        let (fl, dfl) = gain_length(n.length, self.lmin, self.lmax);
        let (fv, dfv) = gain_velocity(n.velocity, self.fvmax);
        let (fp, dfp) = passive_length(n.length, self.lmax, self.fpmax);
        let per_length = 1.0 / n.optimal_length_m.max(MINVAL);
        let per_velocity = 1.0 / (n.optimal_length_m * self.vmax).max(MINVAL);
        MujocoForce {
            tension_n: (f0 * (act * fl * fv + fp)).max(0.0),
            slope_n_per_m: f0 * (act * dfl * fv + dfp) * per_length,
            damping_n_s_per_m: f0 * act * fl * dfv * per_velocity,
        }
    }

    /// The steady tension at rest (`V = 0`) as `(T_passive, dT/da)` and its length slope as
    /// `(dT_passive/dl, d^2T/dl da)`, at path length `length_m`: `T = F0 FP + F0 FL a`.
    #[must_use]
    pub(crate) fn steady_affine(&self, length_m: Real) -> ((Real, Real), (Real, Real)) {
        let f0 = self.peak_force_n();
        let n = self.normalise(length_m, 0.0);
        let (fl, dfl) = gain_length(n.length, self.lmin, self.lmax);
        let (fp, dfp) = passive_length(n.length, self.lmax, self.fpmax);
        let per_length = 1.0 / n.optimal_length_m.max(MINVAL);
        (
            (f0 * fp, f0 * fl),
            (f0 * dfp * per_length, f0 * dfl * per_length),
        )
    }

    /// MuJoCo's `mju_muscleGain`: `-F0 FL FV`, N (negative: a pull).
    #[must_use]
    pub fn mujoco_gain(&self, length_m: Real, velocity: Real) -> Real {
        let n = self.normalise(length_m, velocity);
        let fl = gain_length(n.length, self.lmin, self.lmax).0;
        -self.peak_force_n() * fl * gain_velocity(n.velocity, self.fvmax).0
    }

    /// MuJoCo's `mju_muscleBias`: `-F0 FP`, N.
    #[must_use]
    pub fn mujoco_bias(&self, length_m: Real) -> Real {
        let n = self.normalise(length_m, 0.0);
        -self.peak_force_n() * passive_length(n.length, self.lmax, self.fpmax).0
    }

    /// MuJoCo's `mju_muscleDynamics`: `da/dt` for control `ctrl` and activation `act`, 1/s.
    #[must_use]
    pub fn activation_rate(&self, ctrl: Real, act: Real) -> Real {
        let dctrl = ctrl.clamp(0.0, 1.0) - act;
        dctrl / self.time_constant_secs(ctrl, act).max(MINVAL)
    }

    /// The time constant of the activation dynamics at `(ctrl, act)`, s (Millard et al. 2013,
    /// with MuJoCo's `tausmooth` switch).
    #[must_use]
    pub fn time_constant_secs(&self, ctrl: Real, act: Real) -> Real {
        let clamped = act.clamp(0.0, 1.0);
        let tau_act = self.timeconst[0] * (0.5 + 1.5 * clamped);
        let tau_deact = self.timeconst[1] / (0.5 + 1.5 * clamped);
        let dctrl = ctrl.clamp(0.0, 1.0) - act;
        if self.tausmooth < MINVAL {
            if dctrl > 0.0 {
                tau_act
            } else {
                tau_deact
            }
        } else {
            tau_deact + (tau_act - tau_deact) * sigmoid(dctrl / self.tausmooth + 0.5)
        }
    }

    /// The activation after `dt_secs` from `act` under control `ctrl` (see the module docs):
    /// the exact step with the time constant of the step's midpoint.
    #[must_use]
    pub fn step_activation(&self, ctrl: Real, act: Real, dt_secs: Real) -> Real {
        let target = ctrl.clamp(0.0, 1.0);
        let act = act.clamp(0.0, 1.0);
        if act == target || dt_secs.is_nan() || dt_secs <= 0.0 {
            return act;
        }
        let tau_start = self.time_constant_secs(target, act);
        let middle = target + (act - target) * (-0.5 * dt_secs / tau_start).exp();
        let tau = self.time_constant_secs(target, middle);
        (target + (act - target) * (-dt_secs / tau).exp()).clamp(0.0, 1.0)
    }
}

/// MuJoCo's `mju_muscleGainLength` and its derivative in `L`.
#[inline]
fn gain_length(length: Real, lmin: Real, lmax: Real) -> (Real, Real) {
    if !(lmin <= length && length <= lmax) {
        return (0.0, 0.0);
    }
    let a = 0.5 * (lmin + 1.0);
    let b = 0.5 * (1.0 + lmax);
    if length <= a {
        let width = (a - lmin).max(MINVAL);
        let x = (length - lmin) / width;
        (0.5 * x * x, x / width)
    } else if length <= 1.0 {
        let width = (1.0 - a).max(MINVAL);
        let x = (1.0 - length) / width;
        (1.0 - 0.5 * x * x, x / width)
    } else if length <= b {
        let width = (b - 1.0).max(MINVAL);
        let x = (length - 1.0) / width;
        (1.0 - 0.5 * x * x, -x / width)
    } else {
        let width = (lmax - b).max(MINVAL);
        let x = (lmax - length) / width;
        (0.5 * x * x, -x / width)
    }
}

/// MuJoCo's force-velocity curve (inside `mju_muscleGain`) and its derivative in `V`.
#[inline]
fn gain_velocity(velocity: Real, fvmax: Real) -> (Real, Real) {
    let y = fvmax - 1.0;
    if velocity <= -1.0 {
        (0.0, 0.0)
    } else if velocity <= 0.0 {
        ((velocity + 1.0) * (velocity + 1.0), 2.0 * velocity + 2.0)
    } else if velocity <= y {
        let width = y.max(MINVAL);
        (
            fvmax - (y - velocity) * (y - velocity) / width,
            2.0 * (y - velocity) / width,
        )
    } else {
        (fvmax, 0.0)
    }
}

/// MuJoCo's passive force-length curve (`mju_muscleBias` over `F0`) and its derivative in `L`.
#[inline]
fn passive_length(length: Real, lmax: Real, fpmax: Real) -> (Real, Real) {
    let b = 0.5 * (1.0 + lmax);
    let width = (b - 1.0).max(MINVAL);
    if length <= 1.0 {
        (0.0, 0.0)
    } else if length <= b {
        let x = (length - 1.0) / width;
        (fpmax * 0.5 * x * x, fpmax * x / width)
    } else {
        let x = (length - b) / width;
        (fpmax * (0.5 + x), fpmax / width)
    }
}

/// MuJoCo's `mju_sigmoid`: `6x^5 - 15x^4 + 10x^3` on `[0, 1]`, 0 below, 1 above.
#[inline]
fn sigmoid(x: Real) -> Real {
    if x <= 0.0 {
        0.0
    } else if x >= 1.0 {
        1.0
    } else {
        x * x * x * (3.0 * x * (2.0 * x - 5.0) + 10.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn muscle() -> MujocoMuscle {
        MujocoMuscle::new(100.0, [0.2, 0.3])
    }

    #[test]
    fn the_curves_match_mujocos_own_unit_test_values() {
        // MuJoCo's test/engine/engine_util_misc_test.cc, MuscleGainLength.
        for (length, expected) in [
            (0.0, 0.0),
            (0.5, 0.0),
            (0.75, 0.5),
            (1.0, 1.0),
            (1.25, 0.5),
            (1.5, 0.0),
            (2.0, 0.0),
        ] {
            assert_eq!(gain_length(length, 0.5, 1.5).0, expected, "{length}");
        }
    }

    #[test]
    fn every_slope_equals_a_central_difference() {
        let m = muscle();
        let h = if cfg!(feature = "f64") { 1e-7 } else { 1e-3 };
        let tolerance = if cfg!(feature = "f64") { 1e-6 } else { 2e-2 };
        for length in [0.19, 0.21, 0.235, 0.26, 0.29, 0.31, 0.33] {
            for velocity in [-0.4, -0.1, 0.0, 0.02, 0.3] {
                let f = m.force(length, velocity, 0.6);
                let dl = (m.force(length + h, velocity, 0.6).tension_n
                    - m.force(length - h, velocity, 0.6).tension_n)
                    / (2.0 * h);
                let dv = (m.force(length, velocity + h, 0.6).tension_n
                    - m.force(length, velocity - h, 0.6).tension_n)
                    / (2.0 * h);
                let scale = 100.0 / 0.1;
                assert!(
                    (dl - f.slope_n_per_m).abs() <= tolerance * scale,
                    "{length} {velocity}: {dl} {}",
                    f.slope_n_per_m
                );
                assert!(
                    (dv - f.damping_n_s_per_m).abs() <= tolerance * scale,
                    "{length} {velocity}: {dv} {}",
                    f.damping_n_s_per_m
                );
            }
        }
    }

    #[test]
    fn the_activation_step_never_overshoots_and_converges_to_the_dynamics() {
        let m = MujocoMuscle {
            tausmooth: 0.2,
            ..muscle()
        };
        for dt in [1e-4, 1.0 / 60.0, 0.5, 1e6] {
            for (ctrl, act) in [(1.0, 0.0), (0.0, 1.0), (0.3, 0.7), (2.0, 0.5)] {
                let next = m.step_activation(ctrl, act, dt);
                let target = Real::clamp(ctrl, 0.0, 1.0);
                assert!((next - target) * (act - target) >= 0.0, "{dt} {ctrl} {act}");
                assert!(next.abs() <= (act - target).abs() + target);
            }
        }
        // Against a fine RK4 of MuJoCo's rate over 0.05 s.
        let (ctrl, mut exact, mut stepped) = (0.9, 0.1, 0.1);
        let fine = 1e-5;
        for _ in 0..5000 {
            let k1 = m.activation_rate(ctrl, exact);
            let k2 = m.activation_rate(ctrl, exact + 0.5 * fine * k1);
            let k3 = m.activation_rate(ctrl, exact + 0.5 * fine * k2);
            let k4 = m.activation_rate(ctrl, exact + fine * k3);
            exact += fine * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
        }
        for _ in 0..50 {
            stepped = m.step_activation(ctrl, stepped, 1e-3);
        }
        // Second order: about (dt / tau)^2 / 12 of the change per step.
        let tolerance = if cfg!(feature = "f64") { 2e-4 } else { 1e-3 };
        assert!((exact - stepped).abs() < tolerance, "{exact} {stepped}");
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        let good = muscle();
        assert!(good.validate().is_ok());
        let bad = [
            MujocoMuscle {
                range: [1.0, 0.5],
                ..good
            },
            MujocoMuscle {
                force: -1.0,
                ..good
            },
            MujocoMuscle {
                force: Real::NAN,
                ..good
            },
            MujocoMuscle { lmin: 1.2, ..good },
            MujocoMuscle { vmax: 0.0, ..good },
            MujocoMuscle { fvmax: 0.5, ..good },
            MujocoMuscle {
                timeconst: [0.01, -1.0],
                ..good
            },
            MujocoMuscle {
                lengthrange: Some([0.3, 0.2]),
                ..good
            },
        ];
        for muscle in bad {
            assert!(muscle.validate().is_err(), "{muscle:?}");
        }
        let scaled_by_acc0 = MujocoMuscle {
            force: -1.0,
            acc0: Some(4.0),
            ..good
        };
        assert_eq!(scaled_by_acc0.peak_force_n(), 50.0);
    }
}
