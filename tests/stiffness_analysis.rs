//! Stiffness, static equilibria and the paper's parameter claims, from the physics world.
#![cfg(feature = "f64")]

mod common;
use common::stiffness::finite_difference_stiffness;
use rapier_muscles::analysis::*;
use rapier_muscles::arm::{preset, ArmSpec, MuscleParam, Rig};
use std::f64::consts::FRAC_PI_2;

fn grid(spec: &ArmSpec, levels: usize) -> Vec<Vec<f64>> {
    activation_grid(&max_activations(spec), levels).unwrap()
}

fn sweep(spec: &ArmSpec, points: &[Vec<f64>], method: RestMethod) -> Vec<RestState> {
    let settings = SweepSettings {
        method,
        ..SweepSettings::default()
    };
    run_sweep(spec, points, &settings, None).unwrap()
}

fn with(arm: &str, param: MuscleParam, value: f64) -> ArmSpec {
    let mut spec = preset(arm).unwrap();
    spec.set_param(None, param, value).unwrap();
    spec
}

/// Analytic vs finite differences in the world at every rest state of `points`; symmetry.
fn check_analytic_against_finite_differences(spec: &ArmSpec, points: &[RestState]) {
    let mut rig = Rig::from_spec(spec).unwrap();
    for p in points {
        rig.set_activations(&p.activations).unwrap();
        let fd = finite_difference_stiffness(&mut rig, &p.angles_rad, 1e-3).unwrap();
        let k = &p.stiffness.matrix;
        for i in 0..k.len() {
            for j in 0..k.len() {
                let tolerance = (1e-8 * k[i][j].abs()).max(1e-10);
                assert!(
                    (k[i][j] - fd[i][j]).abs() <= tolerance,
                    "{:?} k[{i}][{j}] analytic {} vs fd {}",
                    p.activations,
                    k[i][j],
                    fd[i][j]
                );
                assert!(
                    (k[i][j] - k[j][i]).abs() <= 1e-12,
                    "asymmetric at {:?}",
                    p.activations
                );
            }
        }
    }
}

/// Static solver vs simulation on every strict equilibrium; neutral ones are flagged.
fn check_static_against_simulation(simulated: &[RestState], solved: &[RestState]) -> usize {
    let mut strict = 0;
    for (sim, st) in simulated.iter().zip(solved) {
        assert_eq!(sim.activations, st.activations);
        assert!(
            st.converged,
            "static did not converge at {:?}",
            st.activations
        );
        if st.stability == Stability::Neutral || sim.stability == Stability::Neutral {
            // A slack interval: both say so, and no agreement is claimed.
            assert!(
                st.slack.iter().any(|&s| s)
                    || st.stiffness.one_sided
                    || !sim.converged
                    || sim.stability == Stability::Neutral
            );
            continue;
        }
        assert!(
            sim.converged,
            "simulation did not rest at {:?}",
            sim.activations
        );
        strict += 1;
        for (a, b) in sim.angles_rad.iter().zip(&st.angles_rad) {
            assert!(
                (a - b).abs() <= 1e-8,
                "{:?}: angle sim {a} vs static {b}",
                sim.activations
            );
        }
        for (ra, rb) in sim.stiffness.matrix.iter().zip(&st.stiffness.matrix) {
            for (a, b) in ra.iter().zip(rb) {
                assert!(
                    (a - b).abs() <= 1e-8,
                    "{:?}: k sim {a} vs static {b}",
                    sim.activations
                );
            }
        }
    }
    strict
}

#[test]
fn one_dof_grid_analytic_fd_and_static_vs_simulation() {
    let spec = preset("one-dof").unwrap();
    let points = grid(&spec, 11);
    let simulated = sweep(&spec, &points, RestMethod::Simulate);
    let solved = sweep(&spec, &points, RestMethod::Static);
    check_analytic_against_finite_differences(&spec, &simulated);
    let strict = check_static_against_simulation(&simulated, &solved);
    assert_eq!(strict, 120, "all but (0, 0) are strict");
}

#[test]
fn two_dof_grid_analytic_fd_and_static_vs_simulation() {
    let spec = preset("two-dof").unwrap();
    let points = grid(&spec, 5);
    let simulated = sweep(&spec, &points, RestMethod::Simulate);
    let solved = sweep(&spec, &points, RestMethod::Static);
    check_analytic_against_finite_differences(&spec, &simulated);
    let strict = check_static_against_simulation(&simulated, &solved);
    // Neutral: the 49 points where a joint has both its muscles at zero activation.
    assert_eq!(strict, 576, "{strict} strict points of 625");
    // Single-joint muscles: no cross-coupling stiffness.
    for p in simulated.iter().chain(&solved) {
        let k = &p.stiffness.matrix;
        assert!(
            k[0][1].abs() <= 1e-12 && k[1][0].abs() <= 1e-12,
            "{:?}: {k:?}",
            p.activations
        );
    }
}

#[test]
fn spot_values_of_the_one_dof_baseline() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    for (activations, expected) in [
        ([0.5, 0.5], -0.06867001),
        ([1.0, 0.0], -0.02925232),
        ([0.2, 0.9], -0.04879763),
    ] {
        let eq = solve_equilibrium(&mut rig, &activations, &SolverSettings::default()).unwrap();
        assert!(
            (eq.stiffness.matrix[0][0] - expected).abs() <= 1e-7,
            "{activations:?}: {:?}",
            eq.stiffness
        );
        assert_eq!(eq.stability, Stability::Stable);
        assert!(!eq.stiffness.one_sided);
        let sim = simulate_to_rest(&mut rig, &activations, &RestCriterion::PAPER).unwrap();
        let at_sim = analyse_rest_state(&mut rig, sim).unwrap();
        assert!((at_sim.stiffness.matrix[0][0] - expected).abs() <= 1e-7);
    }
    // (0, 0): both muscles exactly on the slack threshold.
    let eq = solve_equilibrium(&mut rig, &[0.0, 0.0], &SolverSettings::default()).unwrap();
    let k = &eq.stiffness;
    assert_eq!(k.matrix[0][0], 0.0);
    assert!(k.one_sided && k.on_threshold == vec![true, true]);
    assert!(
        (k.diagonal_left[0] + 0.0435).abs() < 1e-4 && (k.diagonal_right[0] + 0.0435).abs() < 1e-4
    );
    // The one-sided values are -keff r^2 with r = 0.03/sqrt(0.1).
    let keff = 13.6 * 7.5 / 21.1;
    let r2 = 0.0009 / 0.1;
    assert!((k.diagonal_left[0] + keff * r2).abs() < 1e-12);
    assert_eq!(eq.stability, Stability::Neutral);
}

#[test]
fn elastic_and_geometric_terms_add_up_and_explain_co_contraction() {
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    let low = solve_equilibrium(&mut rig, &[0.2, 0.2], &SolverSettings::default()).unwrap();
    let high = solve_equilibrium(&mut rig, &[1.0, 1.0], &SolverSettings::default()).unwrap();
    for eq in [&low, &high] {
        let s = &eq.stiffness;
        assert!((s.elastic[0][0] + s.geometric[0][0] - s.matrix[0][0]).abs() < 1e-15);
    }
    // At 0 rad the elastic part does not depend on activation (same moment arms, both taut):
    assert!((low.stiffness.elastic[0][0] - high.stiffness.elastic[0][0]).abs() < 1e-15);
    // In this geometry the path length is concave in the angle (d2l/dtheta2 = -0.03^2 / l^3
    // per muscle at 0 rad), so the geometric part -T d2l/dtheta2 is destabilizing and grows with
    // tension: co-contraction makes the joint *less* stiff.
    let d2l = -0.0009 / 0.1f64.powf(1.5);
    for eq in [&low, &high] {
        let expected = -(eq.tensions_n[0] + eq.tensions_n[1]) * d2l;
        assert!((eq.stiffness.geometric[0][0] - expected).abs() < 1e-14);
    }
    assert!(high.stiffness.geometric[0][0] > low.stiffness.geometric[0][0]);
    assert!(high.stiffness.matrix[0][0] > low.stiffness.matrix[0][0]);
}

#[test]
fn ks_leaves_angles_and_scales_stiffness_by_its_gain() {
    let base = preset("one-dof").unwrap();
    let points = grid(&base, 11);
    let baseline = sweep(&base, &points, RestMethod::Static);
    let gain = |ks: f64| ks / (ks + 7.5);
    for ks in [6.8, 27.2] {
        let variant = sweep(
            &with("one-dof", MuscleParam::Ks, ks),
            &points,
            RestMethod::Static,
        );
        let scale = gain(ks) / gain(13.6);
        for (b, v) in baseline.iter().zip(&variant) {
            assert!(
                (b.angles_rad[0] - v.angles_rad[0]).abs() <= 1e-9,
                "Ks {ks} {:?}",
                b.activations
            );
            let (kb, kv) = (b.stiffness.matrix[0][0], v.stiffness.matrix[0][0]);
            assert!(
                (kv - kb * scale).abs() <= 1e-9 * kb.abs().max(1e-3),
                "Ks {ks}: {kv} vs {kb} x {scale}"
            );
        }
        // The simulation agrees that Ks moves no angle.
        let sim = sweep(
            &with("one-dof", MuscleParam::Ks, ks),
            &points[..20],
            RestMethod::Simulate,
        );
        for (b, v) in baseline.iter().zip(&sim) {
            assert!((b.angles_rad[0] - v.angles_rad[0]).abs() <= 1e-8);
        }
    }
}

fn angle_range(points: &[RestState], joint: usize) -> (f64, f64) {
    points.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
        (lo.min(p.angles_rad[joint]), hi.max(p.angles_rad[joint]))
    })
}

#[test]
fn kp_and_rest_length_shape_the_angle_range_as_the_paper_says() {
    let base = preset("one-dof").unwrap();
    let points = grid(&base, 11);
    let (lo, hi) = angle_range(&sweep(&base, &points, RestMethod::Simulate), 0);
    assert!((hi - 0.98115604).abs() < 1e-7 && (lo + 0.98115604).abs() < 1e-7);
    // Kp = 15 narrows the range.
    let (lo15, hi15) = angle_range(
        &sweep(
            &with("one-dof", MuscleParam::Kp, 15.0),
            &points,
            RestMethod::Simulate,
        ),
        0,
    );
    assert!(
        hi15 < 0.5 * hi && lo15 > 0.5 * lo,
        "Kp 15: [{lo15}, {hi15}]"
    );
    // Short muscles and small Kp reach +-pi/2.
    for spec in [
        with("one-dof", MuscleParam::RestLength, 0.2),
        with("one-dof", MuscleParam::Kp, 3.25),
    ] {
        let (lo, hi) = angle_range(&sweep(&spec, &points, RestMethod::Static), 0);
        assert!(
            (hi - FRAC_PI_2).abs() < 1e-9 && (lo + FRAC_PI_2).abs() < 1e-9,
            "[{lo}, {hi}]"
        );
    }
    // Long muscles: zero stiffness over a wide range of angles (both muscles slack).
    let long = sweep(
        &with("one-dof", MuscleParam::RestLength, 0.4),
        &points,
        RestMethod::Simulate,
    );
    let zero: Vec<&RestState> = long
        .iter()
        .filter(|p| p.stiffness.matrix[0][0] == 0.0)
        .collect();
    let (zlo, zhi) = zero.iter().fold((f64::MAX, f64::MIN), |(lo, hi), p| {
        (lo.min(p.angles_rad[0]), hi.max(p.angles_rad[0]))
    });
    assert!(
        zero.len() > 40 && zhi - zlo > 0.8,
        "{} points, [{zlo}, {zhi}]",
        zero.len()
    );
    assert!(zero
        .iter()
        .all(|p| p.stability == Stability::Neutral && p.slack[0]));
}

#[test]
fn the_outer_joint_reproduces_the_one_dof_arm() {
    let one = preset("one-dof").unwrap();
    let two = preset("two-dof").unwrap();
    let mut rig1 = Rig::from_spec(&one).unwrap();
    let mut rig2 = Rig::from_spec(&two).unwrap();
    for (base, outer) in [
        ([0.3, 0.8], [1.0, 0.0]),
        ([1.0, 0.0], [0.2, 0.9]),
        ([0.5, 0.5], [0.7, 0.1]),
    ] {
        let e1 = solve_equilibrium(&mut rig1, &outer, &SolverSettings::default()).unwrap();
        let acts = [base[0], base[1], outer[0], outer[1]];
        let e2 = solve_equilibrium(&mut rig2, &acts, &SolverSettings::default()).unwrap();
        assert!((e2.angles_rad[1] - e1.angles_rad[0]).abs() < 1e-9);
        assert!((e2.stiffness.matrix[1][1] - e1.stiffness.matrix[0][0]).abs() < 1e-9);
    }
}

#[test]
fn biarticular_muscles_couple_the_joints_and_both_computations_agree() {
    let spec = preset("two-dof-biarticular").unwrap();
    let points = random_activations(&max_activations(&spec), 40, 7);
    let solved = sweep(&spec, &points, RestMethod::Static);
    check_analytic_against_finite_differences(&spec, &solved);
    let coupled = solved
        .iter()
        .filter(|p| p.stiffness.matrix[0][1].abs() > 1e-3)
        .count();
    assert!(coupled >= 30, "{coupled} of 40 points coupled");
}

#[test]
fn a_scan_finds_every_equilibrium_with_its_verdict() {
    let spec = with("one-dof", MuscleParam::RestLength, 0.2);
    let mut rig = Rig::from_spec(&spec).unwrap();
    let all = scan_equilibria(&mut rig, &[0.6, 0.5], 9).unwrap();
    let summary: Vec<_> = all.iter().map(|e| (e.angles_rad[0], e.stability)).collect();
    assert_eq!(all.len(), 3, "{summary:?}");
    assert!(
        (all[0].angles_rad[0] + FRAC_PI_2).abs() < 1e-12 && all[0].stability == Stability::Unstable
    );
    assert_eq!(all[1].stability, Stability::Stable);
    assert!(
        (all[2].angles_rad[0] - FRAC_PI_2).abs() < 1e-12 && all[2].stability == Stability::Unstable
    );
    // The solver from the start pose finds the stable one, where the simulation rests.
    let eq = solve_equilibrium(&mut rig, &[0.6, 0.5], &SolverSettings::default()).unwrap();
    assert!((eq.angles_rad[0] - all[1].angles_rad[0]).abs() < 1e-9);
    let sim = simulate_to_rest(&mut rig, &[0.6, 0.5], &RestCriterion::PAPER).unwrap();
    assert!((sim.angles_rad[0] - eq.angles_rad[0]).abs() < 1e-8);
    // Every equilibrium is one: no torque at free joints.
    for e in &all {
        for (t, held) in e.torques_nm.iter().zip(&e.at_limit) {
            assert!(*held || t.abs() < 1e-12);
        }
    }
}

/// Short muscles at (0.1, 0.8): both taut, the rest sits at -pi/2, where both paths are at
/// their longest (every moment arm zero) and the linear stiffness vanishes. The kind is
/// `marginal`, not `neutral` (nothing is slack); the torque near it is cubic and restoring.
#[test]
fn a_rest_with_taut_muscles_and_zero_stiffness_is_marginal_not_neutral() {
    let spec = with("one-dof", MuscleParam::RestLength, 0.2);
    let mut rig = Rig::from_spec(&spec).unwrap();
    let rest = solve_equilibrium(&mut rig, &[0.1, 0.8], &SolverSettings::default()).unwrap();
    assert!(rest.converged);
    assert!(
        (rest.angles_rad[0] + FRAC_PI_2).abs() < 1e-6,
        "{:?}",
        rest.angles_rad
    );
    assert!(
        rest.tensions_n.iter().all(|&t| t > 0.5),
        "{:?}",
        rest.tensions_n
    );
    assert!(!rest.slack[0] && !rest.stiffness.one_sided);
    assert!(
        rest.eigenvalues[0].abs()
            < rapier_muscles::analysis::equilibrium::NEUTRAL_TOLERANCE_NM_PER_RAD
    );
    assert_eq!(rest.stability, Stability::Marginal);
    assert_eq!(rest.kind(), RestKind::Marginal);
    assert!(!rest.is_strict());
    // Cubic: doubling the distance from -pi/2 multiplies the torque by 8, and it restores.
    let model = rapier_muscles::model::ArmModel::of_rig(&rig).unwrap();
    let torque = |d: f64| {
        model
            .state(&[-FRAC_PI_2 + d], &[0.1, 0.8])
            .unwrap()
            .torques_nm[0]
    };
    for d in [1e-3, 1e-2] {
        assert!(torque(d) < 0.0, "restoring at +{d}");
        let ratio = torque(2.0 * d) / torque(d);
        assert!(
            (ratio - 8.0).abs() < 8.0 * 0.01 * (d / 1e-3),
            "{ratio} at {d}"
        );
    }
    // Slack muscles at zero stiffness stay `neutral`: the balanced arm, all off.
    let mut balanced = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    let slack = solve_equilibrium(&mut balanced, &[0.0, 0.0], &SolverSettings::default()).unwrap();
    assert_eq!(slack.kind(), RestKind::Neutral);
}

/// A two-dof rest with the outer muscles off: the outer joint is slack (the state is
/// `neutral`), the base joint an ordinary rest, and a per-joint plot must say so.
#[test]
fn each_joint_has_its_own_kind() {
    let mut rig = Rig::from_spec(&preset("two-dof").unwrap()).unwrap();
    let rest =
        solve_equilibrium(&mut rig, &[0.6, 0.3, 0.0, 0.0], &SolverSettings::default()).unwrap();
    assert_eq!(rest.kind(), RestKind::Neutral);
    assert_eq!(rest.joint_kind(0), RestKind::Rest);
    assert_eq!(rest.joint_kind(1), RestKind::Neutral);
}
