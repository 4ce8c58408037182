//! The exact Hill step against independent integrations.

mod common;
use common::{assert_close, tol};
use rapier_muscles::hill::HillParams;
use rapier_muscles::math::Real;

const P: HillParams = HillParams::CAT_FEMUR;

/// `dT/dt` of the model for a given stretch, stretch rate and activation (unconstrained).
fn rate(t: Real, x: Real, v: Real, a: Real) -> Real {
    P.ks / P.b * (P.kp * x + P.b * v + a - (1.0 + P.kp / P.ks) * t)
}

/// Classic RK4 over one step of a linearly moving stretch, with `substeps` substeps.
fn rk4_step(t0: Real, x0: Real, v: Real, a: Real, dt: Real, substeps: usize) -> Real {
    let h = dt / substeps as Real;
    let mut t = t0;
    for k in 0..substeps {
        let s = k as Real * h;
        let x = |s: Real| x0 + v * s;
        let k1 = rate(t, x(s), v, a);
        let k2 = rate(t + 0.5 * h * k1, x(s + 0.5 * h), v, a);
        let k3 = rate(t + 0.5 * h * k2, x(s + 0.5 * h), v, a);
        let k4 = rate(t + h * k3, x(s + h), v, a);
        t += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    t
}

#[test]
fn closed_form_step_matches_rk4_for_a_sinusoidal_length() {
    // Stretch 0.02 sin(3 t) sampled every step and moving linearly in between; the activation
    // keeps the tension positive so the unconstrained RK4 is a valid reference.
    let (amplitude, omega, activation) = (0.02, 3.0, 0.5);
    let stretch = |t: Real| amplitude * (omega * t).sin();
    let dt = 0.01;
    let (mut exact, mut reference) = (0.1, 0.1);
    for k in 0..300 {
        let t = k as Real * dt;
        let x0 = stretch(t);
        let v = (stretch(t + dt) - x0) / dt;
        exact = P.step_tension(exact, x0, v, activation, dt);
        reference = rk4_step(reference, x0, v, activation, dt, 200);
        assert!(exact > 0.0);
        assert_close(
            &format!("tension at step {k}"),
            exact,
            reference,
            tol(1e-12, 1e-5) * reference,
        );
    }
}

#[cfg(feature = "f64")]
/// The continuous solution for `x = X sin(w t)`, `v = X w cos(w t)`, from `T0`.
fn sinusoid_solution(t0: Real, amplitude: Real, omega: Real, activation: Real, time: Real) -> Real {
    let lambda = P.rate_per_sec();
    let g = P.gain();
    // Forcing g (Kp X sin + b X w cos + A) = Fs sin + Fc cos + F0.
    let (fs, fc, f0) = (
        g * P.kp * amplitude,
        g * P.b * amplitude * omega,
        g * activation,
    );
    // Particular alpha sin + beta cos: lambda (Fs - alpha) = -beta w, lambda (Fc - beta) = alpha w.
    let det = lambda * lambda + omega * omega;
    let alpha = lambda * (lambda * fs + omega * fc) / det;
    let beta = lambda * (lambda * fc - omega * fs) / det;
    let particular = |t: Real| f0 + alpha * (omega * t).sin() + beta * (omega * t).cos();
    particular(time) + (t0 - particular(0.0)) * (-lambda * time).exp()
}

#[cfg(feature = "f64")]
#[test]
fn stepping_a_sinusoid_converges_to_the_continuous_solution_at_second_order() {
    let (amplitude, omega, activation, t_end) = (0.02, 3.0, 0.5, 2.0);
    let error_for = |steps: usize| {
        let dt = t_end / steps as Real;
        let mut tension = 0.1;
        for k in 0..steps {
            let t = k as Real * dt;
            let x0 = amplitude * (omega * t).sin();
            let v = (amplitude * (omega * (t + dt)).sin() - x0) / dt;
            tension = P.step_tension(tension, x0, v, activation, dt);
        }
        (tension - sinusoid_solution(0.1, amplitude, omega, activation, t_end)).abs()
    };
    let (coarse, fine) = (error_for(200), error_for(400));
    assert!(coarse < 1e-5, "error {coarse}");
    let order = (coarse / fine).log2();
    assert!((order - 2.0).abs() < 0.1, "observed order {order}");
}

#[test]
fn shortening_faster_than_the_muscle_relaxes_leaves_it_slack_not_pushing() {
    let mut tension = 0.3;
    for _ in 0..100 {
        tension = P.step_tension(tension, -0.05, -2.0, 0.0, 0.01);
        assert!(tension >= 0.0);
    }
    assert_eq!(tension, 0.0);
}
