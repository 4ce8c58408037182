//! Regression: a model file with a huge but finite coordinate (`child_anchor = [0.01e309, 0.0]`,
//! i.e. 1e307 m, found by the model-file fuzzer) was accepted, and the first physics step turned
//! every joint angle into NaN. Coordinates, masses and constants now have bounded magnitudes.

use rapier_muscles::arm::{preset, ArmSpec, SpecError};

#[test]
fn huge_coordinates_and_constants_are_refused_with_a_message() {
    let text = preset("two-dof").unwrap().to_toml_string();
    let huge = text.replacen(
        "child_anchor = [0.0, 0.0]\nlimits_rad",
        "child_anchor = [0.01e309, 0.0]\nlimits_rad",
        2,
    );
    assert_ne!(huge, text);
    let err = ArmSpec::from_toml_str(&huge).unwrap_err();
    assert!(
        matches!(
            err,
            SpecError::OutOfRange {
                what: "child_anchor",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("too large"), "{err}");
    for (edit, what) in [
        ("mass_kg = 0.03", "mass_kg = 1e300"),
        ("kp = 7.5", "kp = 1e200"),
        ("point = [0.3, 0.0]", "point = [0.3, 1e9]"),
        ("dt_secs = 0.03333333333333333", "dt_secs = 100.0"),
    ] {
        let bad = text.replacen(edit, what, 1);
        assert_ne!(bad, text, "{edit}");
        assert!(
            matches!(
                ArmSpec::from_toml_str(&bad),
                Err(SpecError::OutOfRange { .. })
            ),
            "{what}"
        );
    }
}
