//! Steps the game world of `benches/game.rs` a fixed number of frames, for instruction counts
//! (`scripts/game_instructions.sh` runs it under callgrind):
//! `cargo bench --bench game_loop -- KIND MODE FRAMES [mujoco]` with `KIND` `impulse` or
//! `multibody` and `MODE` `muscles` (the muscle step, then the physics step) or `torques`
//! (hand-written joint torques, then the physics step); `mujoco` builds the arms with MuJoCo
//! muscles. Both modes first run the same one-second warm-up.

mod common;

use common::game_world::{drive, hand_torques, remove_muscle_drives, world_of};
use rapier_muscles::arm::JointKind;
use std::process::ExitCode;

fn main() -> ExitCode {
    // `cargo bench` appends `--bench`.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let usage = "usage: game_loop impulse|multibody muscles|torques FRAMES [mujoco]";
    let (kind, mode, frames, mujoco) = match args.as_slice() {
        [kind, mode, frames] => (kind, mode, frames, false),
        [kind, mode, frames, model] if model == "mujoco" => (kind, mode, frames, true),
        _ => {
            eprintln!("{usage}");
            return ExitCode::from(2);
        }
    };
    let kind = match kind.as_str() {
        "impulse" => JointKind::Impulse,
        "multibody" => JointKind::Multibody,
        _ => {
            eprintln!("{usage}");
            return ExitCode::from(2);
        }
    };
    let Ok(frames) = frames.parse::<usize>() else {
        eprintln!("FRAMES must be a whole number, got {frames:?}");
        return ExitCode::from(2);
    };
    let (mut world, mut muscles, arms) = world_of(kind, mujoco);
    match mode.as_str() {
        "muscles" => {
            for frame in 60..60 + frames {
                drive(&mut muscles, &arms, frame);
                if let Err(e) = muscles.step_world(&mut world) {
                    eprintln!("{e}");
                    return ExitCode::FAILURE;
                }
                world.step();
            }
        }
        "torques" => {
            remove_muscle_drives(&mut world, &arms);
            for frame in 60..60 + frames {
                hand_torques(&mut world, &arms, frame);
                world.step();
            }
        }
        _ => {
            eprintln!("{usage}");
            return ExitCode::from(2);
        }
    }
    ExitCode::SUCCESS
}
