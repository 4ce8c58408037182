//! The binary with MuJoCo muscles: model files, `--set` of MuJoCo's parameters, and `window`.
#![cfg(all(feature = "cli", feature = "f64"))]

mod common;
use common::cli::{fails_with, succeeds, temp_dir};

const GAME_LINEAR: &str = "examples/models/game_arm_linear.toml";
const GAME_MUJOCO: &str = "examples/models/game_arm_mujoco.toml";

#[test]
fn window_writes_the_windows_and_an_envelope_per_joint() {
    let out = temp_dir("window");
    let out_arg = out.to_str().unwrap();
    let args = [
        "window",
        "--arm",
        GAME_LINEAR,
        "--arm",
        GAME_MUJOCO,
        "--strength",
        "300",
        "--out",
        out_arg,
    ];
    let text = String::from_utf8(succeeds(&args).stdout).unwrap();
    // The figures of docs/muscle-models.md.
    assert!(
        text.contains("game-linear: 26 of 49 poses held, 26 stably"),
        "{text}"
    );
    assert!(
        text.contains("game-mujoco: 46 of 49 poses held, 40 stably"),
        "{text}"
    );
    assert!(
        text.contains("central windows (|angles| <= 0.400 rad) 2.148 at the least"),
        "{text}"
    );
    for file in [
        "window.csv",
        "envelope_joint0.svg",
        "envelope_joint0.png",
        "envelope_joint1.png",
    ] {
        assert!(out.join(file).is_file(), "{file}");
    }
    let csv = std::fs::read_to_string(out.join("window.csv")).unwrap();
    // Two arms, 49 poses, two joints each, and a header.
    assert_eq!(csv.lines().count(), 1 + 2 * 49 * 2);
}

#[test]
fn window_compares_an_arm_with_its_mujoco_version_and_finds_a_range() {
    let out = temp_dir("window-1dof");
    let args = [
        "window",
        "--arm",
        "one-dof",
        "--also-mujoco",
        "0.65,0.95",
        "--best-range",
        "--out",
        out.to_str().unwrap(),
    ];
    let text = String::from_utf8(succeeds(&args).stdout).unwrap();
    assert!(
        text.contains("one-dof (MuJoCo [0.65, 0.95]): 7 of 7 poses held"),
        "{text}"
    );
    assert!(text.contains("best MuJoCo range"), "{text}");
}

#[test]
fn mujoco_parameters_are_set_from_the_command_line_and_checked() {
    // `rest` on the MuJoCo game arm, with `extra` after its activations.
    let rest = |extra: &[&'static str]| {
        let mut args = vec!["rest", "--arm", GAME_MUJOCO, "--act", "0.5,0.5,0.5,0.5"];
        args.extend_from_slice(extra);
        args
    };
    let text =
        String::from_utf8(succeeds(&rest(&["--set", "force=300", "--method", "static"])).stdout)
            .unwrap();
    assert!(text.contains("kind: rest"), "{text}");
    fails_with(
        &rest(&["--set", "range0=2"]),
        "parameter `range` is [2, 0.95]",
    );
    fails_with(
        &[
            "rest", "--arm", "one-dof", "--act", "0.5,0.5", "--set", "force=3",
        ],
        "sets `force`, a parameter of the mujoco model, but follows the linear model",
    );
    fails_with(
        &["rest", "--arm", GAME_MUJOCO, "--act", "1.5,0.5,0.5,0.5"],
        "outside [0, 1]",
    );
    fails_with(
        &[
            "window",
            "--arm",
            "one-dof",
            "--also-mujoco",
            "0.65",
            "--out",
            "/tmp/unused-window",
        ],
        "give the range as two numbers",
    );
    fails_with(
        &[
            "window",
            "--arm",
            "one-dof",
            "--points",
            "1",
            "--out",
            "/tmp/unused-window",
        ],
        "--points must be at least 2",
    );
}
