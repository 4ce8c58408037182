//! Model-file robustness: mutated and random TOML/JSON inputs never panic; they end in an error
//! message or a valid arm that builds, steps and solves. `RAPIER_MUSCLES_FUZZ_CASES` sets the
//! number of cases per format (1e4 by default, 1e6 on demand).
#![cfg(feature = "f64")]

use proptest::prelude::*;
use rapier_muscles::analysis::{solve_equilibrium, SolverSettings};
use rapier_muscles::arm::{preset, ArmSpec, Rig};

fn cases() -> u32 {
    std::env::var("RAPIER_MUSCLES_FUZZ_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10_000)
}

const TOKENS: &[&str] = &[
    "=",
    "[",
    "]",
    "{",
    "}",
    "\"",
    ",",
    "\n",
    "-1",
    "0",
    "0.0",
    "nan",
    "inf",
    "-inf",
    "1e309",
    "1e-320",
    "[[muscles]]",
    "[[bodies]]",
    "[[joints]]",
    "body = \"ground\"",
    "body = \"outer\"",
    "point = [0.3, 0.0]",
    "rest_length = 0.0",
    "mass_kg = 1e30",
    "limits_rad = [1.0, 1.0]",
    "child = \"base\"",
    "parent = \"base\"",
    "name = \"base\"",
    "kp = 1e-300",
    "dt_secs = 1e6",
    "substeps = 0",
    "path = []",
    "\u{fffd}",
    "true",
];

#[derive(Clone, Debug)]
enum Mutation {
    Delete { at: usize, len: usize },
    Insert { at: usize, token: usize },
    ReplaceNumber { nth: usize, token: usize },
    DuplicateLine { nth: usize },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 1usize..40).prop_map(|(at, len)| Mutation::Delete { at, len }),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(at, token)| Mutation::Insert { at, token }),
        (any::<usize>(), 0..TOKENS.len())
            .prop_map(|(nth, token)| Mutation::ReplaceNumber { nth, token }),
        any::<usize>().prop_map(|nth| Mutation::DuplicateLine { nth }),
    ]
}

fn boundary(text: &str, at: usize) -> usize {
    let mut i = at % (text.len() + 1);
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(mut text: String, mutations: &[Mutation]) -> String {
    for m in mutations {
        match m {
            Mutation::Delete { at, len } => {
                let start = boundary(&text, *at);
                let end = boundary(&text, start + len);
                if end > start {
                    text.replace_range(start..end, "");
                }
            }
            Mutation::Insert { at, token } => {
                let at = boundary(&text, *at);
                text.insert_str(at, TOKENS[*token]);
            }
            Mutation::ReplaceNumber { nth, token } => {
                let numbers: Vec<(usize, usize)> = {
                    let bytes = text.as_bytes();
                    let mut spans = Vec::new();
                    let mut i = 0;
                    while i < bytes.len() {
                        if bytes[i].is_ascii_digit() {
                            let start = i;
                            while i < bytes.len()
                                && (bytes[i].is_ascii_digit()
                                    || bytes[i] == b'.'
                                    || bytes[i] == b'e')
                            {
                                i += 1;
                            }
                            spans.push((start, i));
                        } else {
                            i += 1;
                        }
                    }
                    spans
                };
                if !numbers.is_empty() {
                    let (s, e) = numbers[nth % numbers.len()];
                    text.replace_range(s..e, TOKENS[*token]);
                }
            }
            Mutation::DuplicateLine { nth } => {
                let lines: Vec<&str> = text.lines().collect();
                if !lines.is_empty() {
                    let i = nth % lines.len();
                    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                    out.insert(i, lines[i].to_string());
                    text = out.join("\n");
                }
            }
        }
    }
    text
}

/// Whatever the input, an error with a message, or an arm that builds, steps and solves.
fn exercise(parsed: Result<ArmSpec, rapier_muscles::arm::SpecError>) -> Result<(), TestCaseError> {
    match parsed {
        Err(e) => prop_assert!(!e.to_string().is_empty()),
        Ok(spec) => match Rig::from_spec(&spec) {
            Err(e) => prop_assert!(!e.to_string().is_empty()),
            Ok(mut rig) => {
                let activations: Vec<_> = spec
                    .muscles
                    .iter()
                    .map(|m| 0.5 * m.max_activation)
                    .collect();
                if rig.set_activations(&activations).is_ok() {
                    for _ in 0..3 {
                        rig.step().map_err(|e| TestCaseError::fail(e.to_string()))?;
                    }
                    for angle in rig.joint_angles().unwrap() {
                        prop_assert!(angle.is_finite());
                    }
                    let settings = SolverSettings {
                        max_iterations: 20,
                        ..SolverSettings::default()
                    };
                    let _ = solve_equilibrium(&mut rig, &activations, &settings);
                }
            }
        },
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_toml_models_never_panic(
        arm in prop::sample::select(vec!["one-dof", "two-dof", "two-dof-biarticular"]),
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let text = apply(preset(arm).unwrap().to_toml_string(), &mutations);
        exercise(ArmSpec::from_toml_str(&text))?;
    }

    #[test]
    fn mutated_json_models_never_panic(
        arm in prop::sample::select(vec!["one-dof", "two-dof"]),
        mutations in prop::collection::vec(mutation(), 1..5),
    ) {
        let text = apply(preset(arm).unwrap().to_json_string(), &mutations);
        exercise(ArmSpec::from_json_str(&text))?;
    }

    #[test]
    fn random_text_never_panics(text in "\\PC{0,200}") {
        exercise(ArmSpec::from_toml_str(&text))?;
        exercise(ArmSpec::from_json_str(&text))?;
    }
}
