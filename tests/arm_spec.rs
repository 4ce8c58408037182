//! Arm models: presets, TOML/JSON round trips, overrides and clear errors.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::{assert_close, tol};
use rapier_muscles::arm::{preset, ArmSpec, MuscleParam, Rig, SpecError, PRESET_NAMES};

#[test]
fn presets_have_the_required_names() {
    let one = preset("one-dof").unwrap();
    assert_eq!(one.muscle_names(), ["flexor", "extensor"]);
    assert_eq!(one.joint_names(), ["base"]);
    let two = preset("two-dof").unwrap();
    assert_eq!(
        two.muscle_names(),
        [
            "base_flexor",
            "base_extensor",
            "outer_flexor",
            "outer_extensor"
        ]
    );
    assert_eq!(two.joint_names(), ["base", "outer"]);
    let bi = preset("two-dof-biarticular").unwrap();
    assert_eq!(&bi.muscle_names()[4..], ["bi_flexor", "bi_extensor"]);
    assert!(preset("three-dof").is_none());
}

#[test]
fn balanced_rest_lengths_are_the_papers() {
    let rig = Rig::from_spec(&preset("two-dof-biarticular").unwrap()).unwrap();
    let rest: Vec<_> = rig
        .muscle_handles()
        .iter()
        .map(|&h| rig.muscles[h].rest_length_m())
        .collect();
    let s = (0.1f64).sqrt();
    // Biarticular: ground (0, 0.1) to via (0.4, 0.1) is 0.4 m, then sqrt(0.1) m to the insertion.
    let expected = [s, s, 2.0 * s, 2.0 * s, 0.4 + s, 0.4 + s];
    for (r, e) in rest.iter().zip(expected) {
        assert_close("rest length", *r, e as _, tol(1e-12, 1e-6));
    }
    assert_close("0.632456", (2.0 * s) as _, 0.632456, 1e-6);
}

#[test]
fn presets_round_trip_through_toml_and_json() {
    for name in PRESET_NAMES {
        let spec = preset(name).unwrap();
        let toml = spec.to_toml_string();
        assert_eq!(ArmSpec::from_toml_str(&toml).unwrap(), spec, "{toml}");
        let json = spec.to_json_string();
        assert_eq!(ArmSpec::from_json_str(&json).unwrap(), spec);
    }
}

#[test]
fn overrides_apply_to_all_or_one_muscle() {
    let mut spec = preset("two-dof").unwrap();
    spec.set_param(None, MuscleParam::Ks, 27.2).unwrap();
    assert!(spec.muscles.iter().all(|m| m.ks == 27.2));
    spec.set_param(Some("outer_flexor"), MuscleParam::RestLength, 0.7)
        .unwrap();
    assert_eq!(spec.muscles[2].rest_length, Some(0.7));
    assert_eq!(spec.muscles[3].rest_length, None);
    let err = spec
        .set_param(Some("biceps"), MuscleParam::Kp, 1.0)
        .unwrap_err();
    assert!(
        err.to_string().contains("no muscle named `biceps`"),
        "{err}"
    );
    let err = spec.set_param(None, MuscleParam::Kp, -1.0).unwrap_err();
    assert!(err.to_string().contains("kp"), "{err}");
    assert!("stiffness".parse::<MuscleParam>().is_err());
    assert_eq!(
        "rest_length".parse::<MuscleParam>().unwrap(),
        MuscleParam::RestLength
    );
}

fn edited(edit: impl Fn(&mut ArmSpec)) -> SpecError {
    let mut spec = preset("two-dof").unwrap();
    edit(&mut spec);
    let toml = spec.to_toml_string();
    ArmSpec::from_toml_str(&toml).unwrap_err()
}

#[test]
fn bad_models_get_errors_that_say_what_to_fix() {
    let cases: Vec<(SpecError, &str)> = vec![
        (
            edited(|s| s.muscles[0].path[1].body = "forearm".into()),
            "body `forearm`, which is not defined",
        ),
        (edited(|s| s.muscles[0].path.truncate(1)), "at least two"),
        (
            edited(|s| s.muscles[1].name = "base_flexor".into()),
            "used twice",
        ),
        (edited(|s| s.muscles[0].kp = -1.0), "at least 0"),
        (edited(|s| s.muscles[0].b = f64::NAN as _), "greater than 0"),
        (
            edited(|s| s.joints[1].parent = "outer".into()),
            "loop or not connected",
        ),
        (
            edited(|s| s.joints.pop().map(|_| ()).unwrap_or(())),
            "parent joints",
        ),
        (
            edited(|s| s.joints[0].limits_rad = [1.0, -1.0]),
            "lower <= upper",
        ),
        (edited(|s| s.simulation.dt_secs = -1.0), "dt_secs"),
    ];
    for (err, needle) in cases {
        assert!(
            err.to_string().contains(needle),
            "`{err}` should mention `{needle}`"
        );
    }
}

#[test]
fn malformed_toml_reports_line_and_column() {
    let text = "name = \"x\"\n[[bodies]]\nname = \"base\"\nlength_m = = 0.4\n";
    let err = ArmSpec::from_toml_str(text).unwrap_err().to_string();
    assert!(err.contains("line 4") && err.contains("column"), "{err}");
    let err = ArmSpec::from_toml_str(
        "name = \"x\"\nbodies = []\njoints = []\nmuscles = []\ncolour = 1\n",
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("colour"), "{err}");
}

#[test]
fn coincident_points_in_the_start_pose_are_refused_when_building() {
    let mut spec = preset("one-dof").unwrap();
    spec.muscles[0].path[0].point = [0.3, 0.0];
    spec.muscles[0].path[1].point = [0.3, 0.0];
    spec.muscles[0].rest_length = Some(0.1);
    let err = Rig::from_spec(&spec).err().unwrap().to_string();
    assert!(err.contains("coincide"), "{err}");
}
