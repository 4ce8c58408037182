//! The demo's options: a wrong one is refused before any window opens, with what to give instead.

use std::process::Command;

fn run(args: &[&str]) -> (Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_rapier-muscles-testbed"))
        .args(args)
        .output()
        .unwrap();
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn an_unknown_scene_is_refused_with_the_scene_list() {
    let (code, stderr) = run(&["--shots", "unused", "--scene", "nope"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains(
            "no scene `nope`; the scenes are paper-1dof, paper-2dof, goal-control, co-contraction, ragdoll, humanoid, crowd"
        ),
        "{stderr}"
    );
}

#[test]
fn a_scene_without_shots_is_refused() {
    let (code, stderr) = run(&["--scene", "crowd"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("--shots"), "{stderr}");
}

#[test]
fn an_unknown_option_is_refused() {
    let (code, stderr) = run(&["--shot", "dir"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("unexpected argument '--shot'"), "{stderr}");
}
