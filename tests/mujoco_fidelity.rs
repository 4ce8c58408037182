//! MuJoCo's muscle against MuJoCo itself: the curves, the activation dynamics and the rests of a
//! 1DOF and a 2DOF arm, against `tests/data/mujoco_reference.json` (made by
//! `scripts/mujoco_reference.py` with the `mujoco` Python package; MuJoCo is not needed here).
#![cfg(feature = "f64")]

use rapier_muscles::analysis::{
    simulate_to_rest, solve_equilibrium, RestCriterion, SolverSettings,
};
use rapier_muscles::arm::{ArmSpec, Rig};
use rapier_muscles::model::ArmModel;
use rapier_muscles::mujoco::MujocoMuscle;
use serde_json::Value;

fn reference() -> Value {
    let text = std::fs::read_to_string("tests/data/mujoco_reference.json").unwrap();
    serde_json::from_str(&text).unwrap()
}

fn pair(v: &Value) -> [f64; 2] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()]
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(num).collect()
}

fn muscle_of(row: &Value) -> MujocoMuscle {
    let p = &row["params"];
    MujocoMuscle {
        range: pair(&p["range"]),
        force: num(&p["force"]),
        scale: num(&p["scale"]),
        acc0: Some(num(&row["acc0"])),
        lmin: num(&p["lmin"]),
        lmax: num(&p["lmax"]),
        vmax: num(&p["vmax"]),
        fpmax: num(&p["fpmax"]),
        fvmax: num(&p["fvmax"]),
        lengthrange: Some(pair(&row["lengthrange"])),
        ..MujocoMuscle::default()
    }
}

#[test]
fn gain_bias_and_force_equal_mujocos_to_1e_12_of_the_peak_force() {
    let reference = reference();
    let rows = reference["curves"].as_array().unwrap();
    assert!(rows.len() >= 600);
    let mut worst: f64 = 0.0;
    for row in rows {
        let muscle = muscle_of(row);
        let (length, velocity) = (num(&row["length"]), num(&row["velocity"]));
        let (gain, bias) = (num(&row["gain"]), num(&row["bias"]));
        let peak = muscle.peak_force_n();
        worst = worst.max((muscle.mujoco_gain(length, velocity) - gain).abs() / peak);
        worst = worst.max((muscle.mujoco_bias(length) - bias).abs() / peak);
        // The tension is MuJoCo's actuator force `gain act + bias`, negated (a pull).
        for act in [0.0, 0.37, 1.0] {
            let tension = muscle.force(length, velocity, act).tension_n;
            worst = worst.max((tension + (gain * act + bias)).abs() / peak);
        }
    }
    eprintln!("curves: largest error {worst:e} of the peak force");
    assert!(worst <= 1e-12, "largest error {worst:e} of the peak force");
}

#[test]
fn activation_dynamics_equal_mju_muscle_dynamics() {
    let reference = reference();
    let rows = reference["dynamics"].as_array().unwrap();
    assert!(rows.len() >= 400);
    for row in rows {
        let muscle = MujocoMuscle {
            timeconst: pair(&row["timeconst"]),
            tausmooth: num(&row["tausmooth"]),
            ..MujocoMuscle::default()
        };
        let (ctrl, act, expected) = (num(&row["ctrl"]), num(&row["act"]), num(&row["value"]));
        let rate = muscle.activation_rate(ctrl, act);
        // A few roundings of a quotient of order 1e3 1/s.
        assert!(
            (rate - expected).abs() <= 1e-13 * expected.abs().max(1.0),
            "ctrl {ctrl} act {act}: {rate} vs MuJoCo's {expected}"
        );
    }
}

/// The model file of a reference rest, with its gravity.
fn rig_of(rest: &Value) -> Rig {
    let path = rest["model"].as_str().unwrap();
    let mut spec = ArmSpec::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    spec.simulation.gravity = rest["gravity"].as_array().map(|g| [num(&g[0]), num(&g[1])]);
    Rig::from_spec(&spec).unwrap()
}

#[test]
fn arms_built_in_both_rest_at_mujocos_angles_to_1e_8_rad() {
    let reference = reference();
    let rests = reference["rests"].as_array().unwrap();
    let with_gravity = rests.iter().filter(|r| !r["gravity"].is_null()).count();
    assert!(
        rests.len() >= 16 && with_gravity >= 4,
        "{} rests",
        rests.len()
    );
    let mut worst: f64 = 0.0;
    for rest in rests {
        let mut rig = rig_of(rest);
        // The length ranges computed from the joint limits are MuJoCo's tendon length ranges.
        let model = ArmModel::of_rig(&rig).unwrap();
        for &handle in rig.muscle_handles() {
            let muscle = &rig.muscles[handle];
            let expected = pair(&rest["lengthrange"][muscle.name()]);
            let range = model.length_range(muscle.attachments()).unwrap();
            let ours = muscle.model().mujoco().unwrap().lengthrange.unwrap();
            assert_eq!(range, ours);
            for (a, b) in range.iter().zip(expected) {
                assert!(
                    (a - b).abs() < 1e-12,
                    "{}: {range:?} vs {expected:?}",
                    muscle.name()
                );
            }
        }
        let activations = numbers(&rest["activations"]);
        let expected = numbers(&rest["angles"]);
        let ours = solve_equilibrium(&mut rig, &activations, &SolverSettings::default()).unwrap();
        for (a, b) in ours.angles_rad.iter().zip(&expected) {
            worst = worst.max((a - b).abs());
        }
        // And the tensions there are MuJoCo's actuator forces.
        for (t, m) in ours
            .tensions_n
            .iter()
            .zip(rest["tensions_n"].as_array().unwrap())
        {
            assert!(
                (t - num(m)).abs() <= 1e-8 * num(m).abs().max(1.0),
                "{t} vs {m} N: {:?} vs {expected:?} rad at {activations:?}, gravity {}",
                ours.angles_rad,
                rest["gravity"]
            );
        }
    }
    eprintln!("rests against MuJoCo: largest angle difference {worst:e} rad");
    assert!(worst <= 1e-8, "largest angle difference {worst:e} rad");
}

#[test]
fn the_protocol_and_the_static_solver_agree_to_1e_9_rad_on_mujoco_muscles() {
    let reference = reference();
    let mut worst: f64 = 0.0;
    for rest in reference["rests"].as_array().unwrap() {
        let mut rig = rig_of(rest);
        let activations = numbers(&rest["activations"]);
        let statics =
            solve_equilibrium(&mut rig, &activations, &SolverSettings::default()).unwrap();
        let simulated =
            simulate_to_rest(&mut rig, &activations, &RestCriterion::for_precision()).unwrap();
        assert!(simulated.converged, "{:?}", rest["activations"]);
        for (a, b) in simulated.angles_rad.iter().zip(&statics.angles_rad) {
            worst = worst.max((a - b).abs());
        }
    }
    eprintln!("protocol against static solver: largest angle difference {worst:e} rad");
    assert!(worst <= 1e-9, "largest angle difference {worst:e} rad");
}
