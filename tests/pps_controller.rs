//! The PPS controller: calibration, evaluation, the exact inverse, clamping, runtime use.
#![allow(clippy::unnecessary_cast)]

use rapier_muscles::analysis::pps::*;
use rapier_muscles::arm::{preset, Rig};

fn hand_made_controller() -> PpsController {
    let spec = preset("one-dof").unwrap();
    PpsController {
        joints: vec![PpsJoint {
            pair: joint_pairs(&spec).unwrap().remove(0),
            matrix: [[0.5, 0.5, 0.0], [0.5, -0.5, 0.0]],
        }],
        max_activations: vec![1.0, 1.0],
    }
}

#[test]
fn pairs_are_found_by_name() {
    let pairs = joint_pairs(&preset("two-dof-biarticular").unwrap()).unwrap();
    assert_eq!((pairs[0].flexor, pairs[0].extensor), (0, 1));
    assert_eq!((pairs[1].flexor, pairs[1].extensor), (2, 3));
    let mut spec = preset("two-dof").unwrap();
    spec.muscles[3].name = "triceps".into();
    let err = joint_pairs(&spec).unwrap_err().to_string();
    assert!(err.contains("outer_extensor"), "{err}");
}

#[test]
fn commands_outside_the_range_are_clamped_and_reported() {
    let controller = hand_made_controller();
    let inside = controller.command(&[(0.2, -0.05)]).unwrap();
    assert_eq!(inside.clamped_count(), 0);
    assert!(
        (inside.activations[0] - 0.6).abs() < 1e-6 && (inside.activations[1] - 0.4).abs() < 1e-6
    );
    let outside = controller.command(&[(1.5, -0.05)]).unwrap();
    assert_eq!(outside.activations, vec![1.0, 0.0]);
    assert_eq!(outside.clamped, vec![true, true]);
    assert!(controller.command(&[(0.0, 0.0), (0.0, 0.0)]).is_err());
}

#[test]
fn the_runtime_controller_drives_a_game_loop() {
    // Works in both precisions: goals in, activations set on the MuscleSet each frame.
    let controller = hand_made_controller();
    let mut rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    let handles = rig.muscle_handles().to_vec();
    for _ in 0..600 {
        let command = controller
            .apply(&[(0.3, -0.05)], &mut rig.muscles, &handles)
            .unwrap();
        assert_eq!(command.clamped_count(), 0);
        rig.step().unwrap();
    }
    let angle = rig.joint_angle(0).unwrap();
    assert!(angle > 0.2 && angle.is_finite(), "{angle}");
    assert!((rig.muscles[handles[0]].activation() - 0.65).abs() < 1e-6);
}

#[cfg(feature = "f64")]
mod precise {
    use super::*;
    use rapier_muscles::analysis::inverse::{audit, inverse, InverseSettings};
    use rapier_muscles::analysis::{simulate_to_rest, RestCriterion, RestMethod, SweepSettings};
    use rapier_muscles::math::Real;

    fn calibrated(arm: &str, threads: usize) -> Calibration {
        let settings = CalibrationSettings {
            sweep: SweepSettings {
                threads: Some(threads),
                ..SweepSettings::default()
            },
            ..CalibrationSettings::default()
        };
        calibrate(&preset(arm).unwrap(), &settings).unwrap()
    }

    #[test]
    fn calibration_is_reproducible_to_the_bit_on_any_thread_count() {
        let (one, two) = (calibrated("one-dof", 1), calibrated("one-dof", 2));
        assert_eq!(one, two);
        let again = calibrated("one-dof", 2);
        for (a, b) in one.controller.joints.iter().zip(&again.controller.joints) {
            for row in 0..2 {
                for col in 0..3 {
                    assert_eq!(a.matrix[row][col].to_bits(), b.matrix[row][col].to_bits());
                }
            }
        }
    }

    #[test]
    fn one_dof_fit_has_the_papers_signs_and_error_order() {
        let spec = preset("one-dof").unwrap();
        let cal = calibrated("one-dof", 2);
        let m = cal.controller.joints[0].matrix;
        // Paper Table I: K_theta 0.543 (flexor) and -0.633 (extensor).
        assert!(m[0][1] > 0.3 && m[0][1] < 0.9, "{m:?}");
        assert!(m[1][1] < -0.3 && m[1][1] > -0.9, "{m:?}");
        assert_eq!(cal.samples.len(), 150);
        assert!(cal.fits[0].flexor_r2 > 0.5 && cal.fits[0].extensor_r2 > 0.5);
        let eval = evaluate(&spec, &cal.controller, 30, 2, &SweepSettings::default()).unwrap();
        let j = &eval.joints[0];
        // Paper Table II: 1.18e-2 rad mean angle error; ours is of that order.
        assert!(j.theta_err_mean > 1e-3 && j.theta_err_mean < 1e-1, "{j:?}");
        assert!(j.k_err_mean < 1e-2, "{j:?}");
        assert_eq!(eval.goals.len(), 30);
    }

    #[test]
    fn the_symmetric_fit_mirrors_its_rows() {
        let settings = CalibrationSettings {
            symmetric: true,
            calibrations: 60,
            sweep: SweepSettings {
                method: RestMethod::Static,
                ..SweepSettings::default()
            },
            ..CalibrationSettings::default()
        };
        let cal = calibrate(&preset("two-dof").unwrap(), &settings).unwrap();
        for joint in &cal.controller.joints {
            let [f, e] = joint.matrix;
            assert_eq!(f[0], e[0]);
            assert_eq!(f[1], -e[1]);
            assert_eq!(f[2], e[2]);
        }
    }

    #[test]
    fn the_exact_inverse_reaches_every_reachable_goal_in_the_simulation() {
        for arm in ["one-dof", "two-dof"] {
            let spec = preset(arm).unwrap();
            let pairs = joint_pairs(&spec).unwrap();
            let goals = rapier_muscles::analysis::run_sweep(
                &spec,
                &pair_activations(&spec, &pairs, 30, 5),
                &SweepSettings::default(),
                None,
            )
            .unwrap();
            let mut rig = Rig::from_spec(&spec).unwrap();
            for goal in &goals {
                let wanted = joint_goals(goal);
                let inv = inverse(&rig, &wanted, &InverseSettings::default()).unwrap();
                assert!(inv.reachable, "{arm}: {wanted:?} -> {:?}", inv.reached);
                // Checked in the physics world: run the activations to rest.
                let sim =
                    simulate_to_rest(&mut rig, &inv.activations, &RestCriterion::PAPER).unwrap();
                assert!(sim.converged, "{arm}: {wanted:?} did not come to rest");
                let analysed = rapier_muscles::analysis::analyse_rest_state(&mut rig, sim).unwrap();
                for (j, (theta, k)) in wanted.iter().enumerate() {
                    assert!(
                        (analysed.angles_rad[j] - theta).abs() <= 1e-8,
                        "{arm} angle {j}"
                    );
                    assert!(
                        (analysed.stiffness.matrix[j][j] - k).abs() <= 1e-8,
                        "{arm} k {j}"
                    );
                }
            }
        }
    }

    #[test]
    fn unreachable_goals_are_reported_with_the_nearest_reachable_point() {
        let spec = preset("one-dof").unwrap();
        let rig = Rig::from_spec(&spec).unwrap();
        // Much stiffer than any activation can make the arm (the envelope ends near -0.085).
        let inv = inverse(&rig, &[(0.5, -0.2)], &InverseSettings::default()).unwrap();
        assert!(!inv.reachable);
        assert!(
            inv.reached[0].1 > -0.1 && inv.reached[0].1 < -0.05,
            "{inv:?}"
        );
        assert!(inv.activations.iter().all(|a| (0.0..=1.0).contains(a)));
        // An angle beyond what the muscles can pull to.
        let inv = inverse(&rig, &[(1.4, -0.03)], &InverseSettings::default()).unwrap();
        assert!(!inv.reachable && inv.reached[0].0 < 1.0, "{inv:?}");
    }

    #[test]
    fn a_slack_goal_is_reached_with_every_muscle_off() {
        // At 0 rad with zero stiffness: both balanced muscles at rest length, no tension. No
        // taut set gives zero stiffness, so the linear solution cannot; all muscles off does.
        for arm in ["one-dof", "two-dof"] {
            let spec = preset(arm).unwrap();
            let rig = Rig::from_spec(&spec).unwrap();
            let goals = vec![(0.0, 0.0); spec.joints.len()];
            let inv = inverse(&rig, &goals, &InverseSettings::default()).unwrap();
            assert!(inv.reachable, "{arm}: {inv:?}");
            assert!(inv.activations.iter().all(|&a| a == 0.0), "{arm}: {inv:?}");
        }
    }

    #[test]
    fn the_audit_maps_the_envelope_and_the_fit_error() {
        let spec = preset("one-dof").unwrap();
        let cal = calibrated("one-dof", 2);
        let audit = audit(&spec, &cal.controller, 11, 8, None).unwrap();
        assert_eq!(audit.samples.len(), 121);
        let env = &audit.envelopes[0];
        assert!(env.bins.len() >= 6);
        for bin in &env.bins {
            assert!(bin.k_min <= bin.k_max && bin.count > 0);
        }
        let total: usize = env.bins.iter().map(|b| b.count).sum();
        assert_eq!(total, 121);
        // The linear controller is good near the middle and worse at the edges.
        let err = |s: &rapier_muscles::analysis::inverse::AuditSample| {
            (s.reached[0].0 - s.goals[0].0).abs()
        };
        let middle: Vec<Real> = audit
            .samples
            .iter()
            .filter(|s| s.goals[0].0.abs() < 0.3)
            .map(err)
            .collect();
        let edge: Vec<Real> = audit
            .samples
            .iter()
            .filter(|s| s.goals[0].0.abs() > 0.8)
            .map(err)
            .collect();
        let mean = |v: &[Real]| v.iter().sum::<Real>() / v.len() as Real;
        assert!(
            mean(&middle) < mean(&edge),
            "{} vs {}",
            mean(&middle),
            mean(&edge)
        );
    }
}
