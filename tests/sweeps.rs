//! Sweeps: grids, seeded samples, overrides, parallel determinism, progress; and the path
//! geometry the analytic stiffness is built on.
#![cfg(feature = "f64")]

use rapier_muscles::analysis::*;
use rapier_muscles::arm::{preset, MuscleParam, Rig};
use std::sync::atomic::{AtomicUsize, Ordering};

#[test]
fn grids_have_every_combination_in_order() {
    let grid = activation_grid(&[1.0, 1.0], 11).unwrap();
    assert_eq!(grid.len(), 121);
    assert_eq!(grid[0], vec![0.0, 0.0]);
    assert_eq!(grid[1], vec![0.0, 0.1]);
    assert_eq!(grid[11], vec![0.1, 0.0]);
    assert_eq!(grid[120], vec![1.0, 1.0]);
    assert_eq!(activation_grid(&[1.0; 4], 5).unwrap().len(), 625);
    for levels in [0, 1] {
        let err = activation_grid(&[1.0, 1.0], levels).unwrap_err();
        assert!(err.to_string().contains("at least 2"), "{err}");
    }
}

#[test]
fn any_range_of_a_plan_is_that_slice_of_its_full_list() {
    let max = [1.0, 0.5, 0.8];
    for plan in [
        SweepPlan::Grid { levels: 4 },
        SweepPlan::Random { count: 50, seed: 9 },
    ] {
        let total = plan.len(max.len()).unwrap();
        let full = plan.points(&max, 0..total).unwrap();
        assert_eq!(full.len(), total);
        for range in [0..0, 0..7, 13..29, 40..total, total..total] {
            assert_eq!(
                plan.points(&max, range.clone()).unwrap(),
                full[range.clone()]
            );
        }
        // Shards cover the points once, in order, whatever their count.
        for count in [1, 3, 7, total] {
            let mut next = 0;
            for index in 1..=count {
                let range = shard_range(total, index, count).unwrap();
                assert_eq!(range.start, next);
                assert!(range.len().abs_diff(total / count) <= 1);
                next = range.end;
            }
            assert_eq!(next, total);
        }
    }
    assert_eq!(
        SweepPlan::Grid { levels: 4 }.points(&max, 0..64).unwrap(),
        activation_grid(&max, 4).unwrap()
    );
    assert_eq!(
        SweepPlan::Random { count: 50, seed: 9 }
            .points(&max, 0..50)
            .unwrap(),
        random_activations(&max, 50, 9)
    );
}

#[test]
fn a_grid_too_large_to_count_and_a_bad_shard_are_errors() {
    let err = SweepPlan::Grid { levels: 1_000_000 }.len(4).unwrap_err();
    assert!(
        err.to_string().contains("1000000 levels on 4 muscles"),
        "{err}"
    );
    assert!(activation_grid(&[1.0; 4], 1_000_000).is_err());
    for (index, count) in [(0, 4), (5, 4), (1, 0)] {
        let err = shard_range(10, index, count).unwrap_err();
        assert!(err.to_string().contains("1 <= I <= N"), "{err}");
    }
}

#[test]
fn random_samples_are_reproducible_and_uniform() {
    let a = random_activations(&[1.0, 0.5], 1000, 42);
    assert_eq!(a, random_activations(&[1.0, 0.5], 1000, 42));
    assert_ne!(a, random_activations(&[1.0, 0.5], 1000, 43));
    // Pinned values: the same seed gives these on any machine (ChaCha8).
    let first = random_activations(&[1.0], 2, 42);
    assert_eq!(
        first,
        vec![vec![0.6818961923066714], vec![0.950275407672484]]
    );
    let mean: f64 = a.iter().map(|p| p[0]).sum::<f64>() / 1000.0;
    assert!((mean - 0.5).abs() < 0.03, "{mean}");
    assert!(a
        .iter()
        .all(|p| (0.0..=1.0).contains(&p[0]) && (0.0..=0.5).contains(&p[1])));
}

#[test]
fn sweeps_are_bit_identical_for_one_or_two_threads_and_keep_input_order() {
    let spec = preset("two-dof").unwrap();
    let points = random_activations(&max_activations(&spec), 24, 3);
    for method in [RestMethod::Simulate, RestMethod::Static] {
        let run = |threads| {
            let settings = SweepSettings {
                method,
                threads: Some(threads),
                ..SweepSettings::default()
            };
            run_sweep(&spec, &points, &settings, None).unwrap()
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two, "{method}");
        let as_json = |r: &Vec<RestState>| serde_json::to_string(r).unwrap();
        assert_eq!(as_json(&one), as_json(&two));
        for (p, input) in one.iter().zip(&points) {
            assert_eq!(&p.activations, input);
        }
    }
}

#[test]
fn progress_is_reported_for_every_point() {
    let spec = preset("one-dof").unwrap();
    let points = activation_grid(&max_activations(&spec), 6).unwrap();
    let calls = AtomicUsize::new(0);
    let last = AtomicUsize::new(0);
    let report = |done: usize| {
        calls.fetch_add(1, Ordering::Relaxed);
        last.fetch_max(done, Ordering::Relaxed);
    };
    let settings = SweepSettings {
        method: RestMethod::Static,
        ..SweepSettings::default()
    };
    run_sweep(&spec, &points, &settings, Some(&report)).unwrap();
    assert_eq!(calls.load(Ordering::Relaxed), 36);
    assert_eq!(last.load(Ordering::Relaxed), 36);
}

#[test]
fn overrides_parse_and_variants_apply() {
    let o: Override = "flexor.rest_length=0.2".parse().unwrap();
    assert_eq!(o.muscle.as_deref(), Some("flexor"));
    assert_eq!(o.param, MuscleParam::RestLength);
    assert_eq!(o.value, 0.2);
    let all: Override = "ks=27.2".parse().unwrap();
    assert_eq!(all.muscle, None);
    for bad in ["ks", "ks=abc", "stiff=1", ""] {
        assert!(bad.parse::<Override>().is_err(), "{bad}");
    }
    let variant = Variant {
        name: "short".into(),
        overrides: vec!["rest_length=0.2".parse().unwrap()],
    };
    let spec = variant.apply(&preset("one-dof").unwrap()).unwrap();
    assert!(spec.muscles.iter().all(|m| m.rest_length == Some(0.2)));
    let bad = Variant {
        name: "x".into(),
        overrides: vec!["biceps.kp=1".parse().unwrap()],
    };
    assert!(bad.apply(&preset("one-dof").unwrap()).is_err());
}

#[test]
fn a_point_with_the_wrong_number_of_activations_is_an_error_not_a_panic() {
    let spec = preset("two-dof").unwrap();
    let err = run_sweep(&spec, &[vec![0.5, 0.5]], &SweepSettings::default(), None).unwrap_err();
    assert!(err.to_string().contains("needs 4"), "{err}");
    let err = run_sweep(
        &spec,
        &[vec![0.5, 0.5, 2.0, 0.0]],
        &SweepSettings::default(),
        None,
    )
    .unwrap_err();
    assert!(err.to_string().contains("outside [0, 1]"), "{err}");
    let zero_threads = SweepSettings {
        threads: Some(0),
        ..SweepSettings::default()
    };
    assert!(run_sweep(&spec, &[vec![0.0; 4]], &zero_threads, None).is_err());
}

#[test]
fn path_gradient_matches_the_jacobian_moment_arms_and_the_hessian_matches_differences() {
    let mut rig = Rig::from_spec(&preset("two-dof-biarticular").unwrap()).unwrap();
    let pose = [0.7, -0.4];
    rig.set_joint_angles(&pose).unwrap();
    let model = rig.model().unwrap();
    let paths = model.geometry(&pose);
    let arms = rig.moment_arms().unwrap();
    for (m, arm) in arms.iter().enumerate() {
        for j in 0..2 {
            assert!(
                (paths.gradient(m)[j] + arm[j]).abs() < 1e-15,
                "{:?} vs {:?}",
                paths.gradient(m),
                arm
            );
        }
    }
    let h = 1e-4;
    for j in 0..2 {
        let mut plus = pose;
        plus[j] += h;
        let gp = model.geometry(&plus);
        let mut minus = pose;
        minus[j] -= h;
        let gm = model.geometry(&minus);
        for m in 0..arms.len() {
            for i in 0..2 {
                let fd = (gp.gradient(m)[i] - gm.gradient(m)[i]) / (2.0 * h);
                assert!(
                    (paths.hessian(m, i, j) - fd).abs() < 1e-8,
                    "muscle {m} [{i}][{j}]"
                );
            }
        }
    }
}
