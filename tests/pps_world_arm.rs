//! PPS calibrated on an arm in the user's own world (`calibrate_model` on an `ArmModel`, gravity
//! included) is the calibration of the same arm from its spec, and its commands bring the arm to
//! its goals as well as the spec's controller does.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

use rapier_muscles::analysis::pps::{
    calibrate, calibrate_model, evaluate, CalibrationSettings, PpsError,
};
use rapier_muscles::analysis::{RestMethod, SweepSettings};
use rapier_muscles::arm::{preset, ArmBuilder, ArmSpec, JointKind};
use rapier_muscles::math::Real;
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::PhysicsWorld;

/// The 2DOF arm under a tilted gravity weak enough for the paper's muscles to hold it.
fn arm() -> ArmSpec {
    let mut spec = preset("two-dof").unwrap();
    spec.simulation.gravity = Some([0.3, -1.0]);
    spec
}

/// The arm of `spec` built in a world of its own at the paper's strength, and its model.
fn world_model(spec: &ArmSpec) -> ArmModel {
    let mut world = PhysicsWorld::new();
    world.gravity = spec.simulation.gravity.map_or(Default::default(), |g| {
        rapier_muscles::math::Vector::new(g[0], g[1])
    });
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(spec.clone())
        .joint_kind(JointKind::Multibody)
        .strength(1.0)
        .build(&mut world, &mut muscles)
        .unwrap();
    ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap()
}

fn settings() -> CalibrationSettings {
    CalibrationSettings {
        calibrations: 24,
        seed: 7,
        symmetric: false,
        sweep: SweepSettings {
            method: RestMethod::Static,
            ..SweepSettings::default()
        },
    }
}

#[test]
fn a_world_arm_calibrates_to_the_controller_of_its_spec() {
    let spec = arm();
    let from_spec = calibrate(&spec, &settings()).unwrap();
    let model = world_model(&spec);
    // The spec's pairs, by index: base (flexor, extensor), then outer.
    let pairs: Vec<(usize, usize)> = from_spec
        .controller
        .joints
        .iter()
        .map(|j| (j.pair.flexor, j.pair.extensor))
        .collect();
    let from_world = calibrate_model(&model, &pairs, &settings()).unwrap();
    assert_eq!(from_world.rests.len(), settings().calibrations);
    // The same activations come to the same rests: two static solvers of one model.
    for ((a, rest), sample) in from_world.rests.iter().zip(&from_spec.samples) {
        assert_eq!(a, &sample.activations);
        for (q, q_spec) in rest.angles_rad.iter().zip(&sample.angles_rad) {
            // Measured 1.1e-11 (f64), 6.7e-4 (f32: the static solvers stop at f32's tolerance).
            let tolerance = if cfg!(feature = "f64") { 1e-9 } else { 2e-3 };
            assert!((q - q_spec).abs() < tolerance, "{q} vs {q_spec}");
        }
    }
    // So the fits agree, each coefficient relative to its row's largest (measured 3.4e-10 in f64,
    // 3.5e-4 in f32).
    let relative = if cfg!(feature = "f64") { 1e-8 } else { 2e-3 };
    for (world_joint, spec_joint) in from_world
        .controller
        .joints
        .iter()
        .zip(&from_spec.controller.joints)
    {
        for (row, spec_row) in world_joint.matrix.iter().zip(&spec_joint.matrix) {
            let scale: Real = spec_row.iter().map(|c| c.abs()).fold(0.0, Real::max);
            for (c, c_spec) in row.iter().zip(spec_row) {
                assert!(
                    (c - c_spec).abs() <= relative * scale,
                    "{row:?} vs {spec_row:?}"
                );
            }
        }
    }
    for (fit, spec_fit) in from_world.fits.iter().zip(&from_spec.fits) {
        let tolerance = if cfg!(feature = "f64") { 1e-8 } else { 1e-2 };
        assert!((fit.flexor_r2 - spec_fit.flexor_r2).abs() < tolerance);
        assert!((fit.extensor_r2 - spec_fit.extensor_r2).abs() < tolerance);
    }
}

#[test]
fn bad_pairs_and_too_few_calibrations_are_errors() {
    let model = world_model(&arm());
    let few = CalibrationSettings {
        calibrations: 2,
        ..settings()
    };
    assert!(matches!(
        calibrate_model(&model, &[(0, 1), (2, 3)], &few),
        Err(PpsError::TooFewCalibrations { count: 2 })
    ));
    // A count past what one run holds is an error before anything is allocated (not an abort).
    let many = CalibrationSettings {
        calibrations: 1 << 40,
        ..settings()
    };
    let too_many = Some(PpsError::TooMany {
        what: "calibrations",
        count: 1 << 40,
    });
    assert_eq!(
        calibrate_model(&model, &[(0, 1), (2, 3)], &many).err(),
        too_many
    );
    assert_eq!(calibrate(&arm(), &many).err(), too_many);
    let controller = calibrate(&arm(), &settings()).unwrap().controller;
    assert_eq!(
        evaluate(&arm(), &controller, 1 << 40, 1, &settings().sweep).err(),
        Some(PpsError::TooMany {
            what: "targets",
            count: 1 << 40,
        })
    );
    for pairs in [&[(0, 1)][..], &[(0, 1), (2, 9)], &[(0, 1), (2, 2)]] {
        assert!(
            calibrate_model(&model, pairs, &settings()).is_err(),
            "{pairs:?}"
        );
    }
}
