//! Regression: a model file with a huge but finite coordinate (`child_anchor = [0.01e309, 0.0]`,
//! i.e. 1e307 m, found by the model-file fuzzer) was accepted, and the first physics step turned
//! every joint angle into NaN. Coordinates, masses and constants now have bounded magnitudes.

use rapier_muscles::arm::{preset, ArmSpec, SpecError};

fn with_child_anchor(text: &str, value: &str) -> String {
    let edited = text.replacen(
        "child_anchor = [0.0, 0.0]\nlimits_rad",
        &format!("child_anchor = [{value}, 0.0]\nlimits_rad"),
        2,
    );
    assert_ne!(edited, text);
    edited
}

#[test]
fn huge_coordinates_and_constants_are_refused_with_a_message() {
    let text = preset("two-dof").unwrap().to_toml_string();
    // The fuzzer's case: 1e307 is finite in f64 (too large) and infinite in f32 (not finite).
    let err = ArmSpec::from_toml_str(&with_child_anchor(&text, "0.01e309")).unwrap_err();
    let refused = matches!(
        err,
        SpecError::OutOfRange {
            what: "child_anchor",
            ..
        }
    ) || matches!(
        err,
        SpecError::NotFinite {
            what: "child_anchor",
            ..
        }
    );
    assert!(refused, "{err}");
    let err = ArmSpec::from_toml_str(&with_child_anchor(&text, "1e30")).unwrap_err();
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
        ("mass_kg = 0.03", "mass_kg = 1e30"),
        ("kp = 7.5", "kp = 1e20"),
        ("point = [0.3, 0.0]", "point = [0.3, 1e9]"),
        ("substeps = 1", "substeps = 1000"),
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
