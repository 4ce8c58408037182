//! The paper's protocol on the presets: spot values, symmetry, the time cap.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::{assert_close, tol};
use rapier_muscles::analysis::{simulate_to_rest, RestCriterion};
use rapier_muscles::arm::{preset, Rig};

fn rest(arm: &str, activations: &[f64]) -> rapier_muscles::analysis::SimulatedRest {
    let mut rig = Rig::from_spec(&preset(arm).unwrap()).unwrap();
    let activations: Vec<_> = activations.iter().map(|&a| a as _).collect();
    let state = simulate_to_rest(&mut rig, &activations, &RestCriterion::for_precision()).unwrap();
    assert!(state.converged, "{arm} {activations:?}: {state:?}");
    state
}

#[test]
// The spot values keep the digits they were given with; the f32 build rounds them (and its
// tolerance is set for that).
#[allow(clippy::excessive_precision)]
fn one_dof_spot_values() {
    let t = tol(1e-7, 2e-4);
    let s = rest("one-dof", &[0.5, 0.5]);
    assert_close("angle (0.5, 0.5)", s.angles_rad[0], 0.0, t);
    assert_close("flexor (0.5, 0.5)", s.tensions_n[0], 0.32227488, t);
    assert_close("extensor (0.5, 0.5)", s.tensions_n[1], 0.32227488, t);
    let s = rest("one-dof", &[1.0, 0.0]);
    assert_close("angle (1, 0)", s.angles_rad[0], 0.98115604, t);
    assert_close("flexor (1, 0)", s.tensions_n[0], 0.19822969, t);
    assert_close("extensor (1, 0)", s.tensions_n[1], 0.34274270, t);
    let s = rest("one-dof", &[0.2, 0.9]);
    assert_close("angle (0.2, 0.9)", s.angles_rad[0], -0.66572076, t);
}

#[test]
fn balanced_pairs_with_equal_activations_rest_at_zero() {
    for a in [0.0, 0.1, 0.5, 1.0] {
        let s = rest("one-dof", &[a, a]);
        assert!(
            s.angles_rad[0].abs() <= tol(1e-10, 1e-5),
            "{a}: {:?}",
            s.angles_rad
        );
        let s = rest("two-dof", &[a, a, a, a]);
        for angle in &s.angles_rad {
            assert!(angle.abs() <= tol(1e-10, 1e-5), "{a}: {:?}", s.angles_rad);
        }
    }
}

#[test]
fn a_stronger_flexor_rests_at_a_positive_angle_and_mirrors_the_extensor() {
    let flex = rest("one-dof", &[0.7, 0.3]);
    let ext = rest("one-dof", &[0.3, 0.7]);
    assert!(flex.angles_rad[0] > 0.1);
    assert_close(
        "mirror",
        flex.angles_rad[0],
        -ext.angles_rad[0],
        tol(1e-10, 1e-5),
    );
    let two = rest("two-dof", &[0.7, 0.3, 0.3, 0.7]);
    assert!(two.angles_rad[0] > 0.1 && two.angles_rad[1] < -0.1);
}

#[test]
fn the_outer_joint_of_the_two_dof_arm_behaves_like_the_one_dof_arm() {
    // Single-joint muscles: the base joint's rest does not depend on the outer activations.
    let one = rest("one-dof", &[1.0, 0.0]);
    let two = rest("two-dof", &[1.0, 0.0, 0.2, 0.6]);
    assert_close(
        "base angle",
        two.angles_rad[0],
        one.angles_rad[0],
        tol(1e-8, 2e-4),
    );
}

#[test]
fn the_result_reports_steps_time_and_spindles() {
    let s = rest("one-dof", &[1.0, 0.0]);
    assert!(s.steps > 10);
    let dt = rapier_muscles::arm::DEFAULT_DT_SECS;
    assert_close(
        "time",
        s.time_secs,
        s.steps as rapier_muscles::math::Real * dt,
        1e-6,
    );
    let lengths: Vec<_> = s.spindles.iter().map(|sp| sp.length_m).collect();
    // At 0.98 rad the flexor has shortened and the extensor lengthened.
    assert!(lengths[0] < 0.3162 && lengths[1] > 0.3163, "{lengths:?}");
    for sp in &s.spindles {
        assert!(sp.lengthening_velocity.abs() < tol(1e-9, 1e-4));
    }
}

#[test]
fn a_time_cap_ends_the_run_with_a_clear_not_at_rest_result() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    let criterion = RestCriterion {
        max_time_secs: 1.0,
        ..RestCriterion::for_precision()
    };
    let s = simulate_to_rest(&mut rig, &[1.0, 0.0], &criterion).unwrap();
    assert!(!s.converged);
    assert_eq!(s.steps, 30);
    assert!(s.last_changes.tension_n > criterion.tension_change_n);
}

#[test]
fn wrong_activation_counts_are_errors() {
    let mut rig = Rig::from_spec(&preset("two-dof").unwrap()).unwrap();
    let err = simulate_to_rest(&mut rig, &[0.5, 0.5], &RestCriterion::PAPER).unwrap_err();
    let message = err.to_string();
    assert!(
        message.contains("needs 4") && message.contains("base_flexor"),
        "{message}"
    );
}
