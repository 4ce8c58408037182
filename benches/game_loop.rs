//! Steps the game world of `benches/game.rs` a fixed number of frames, for instruction counts
//! (`scripts/game_instructions.sh` runs it under callgrind):
//! `cargo bench --bench game_loop -- KIND MODE FRAMES [mujoco]` with `KIND` `impulse` or
//! `multibody` and `MODE` `muscles` (the muscle step, then the physics step) or `torques`
//! (hand-written joint torques, then the physics step); `mujoco` builds the arms with MuJoCo
//! muscles. Both modes first run the same one-second warm-up. The modes
//! `held-{second,frame}` and `motors-{second,frame}` step the arms of `benches/common/controlled.rs`
//! (impulse joints only), held at goals that move every second or every frame by their muscles
//! and a goal controller each, or by Rapier's motors.

mod common;

use common::controlled::{GoalMotion, MotorArms, MuscleArms};
use common::game_world::{drive, hand_torques, remove_muscle_drives, world_of};
use rapier_muscles::arm::JointKind;
use std::process::ExitCode;

fn main() -> ExitCode {
    // `cargo bench` appends `--bench`.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let usage = "usage: game_loop impulse|multibody muscles|torques FRAMES [mujoco]\n   or: game_loop impulse held-second|held-frame|motors-second|motors-frame FRAMES";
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
    let held = match mode.as_str() {
        "held-second" => Some((true, GoalMotion::EverySecond)),
        "held-frame" => Some((true, GoalMotion::EveryFrame)),
        "motors-second" => Some((false, GoalMotion::EverySecond)),
        "motors-frame" => Some((false, GoalMotion::EveryFrame)),
        _ => None,
    };
    if let Some((by_muscles, motion)) = held {
        if !matches!(kind, JointKind::Impulse) || mujoco {
            eprintln!("{usage}");
            return ExitCode::from(2);
        }
        if by_muscles {
            let mut arms = MuscleArms::new();
            (60..60 + frames).for_each(|frame| arms.frame(motion, frame));
        } else {
            let mut arms = MotorArms::new();
            for frame in 60..60 + frames {
                arms.set_goals(motion, frame);
                arms.frame(motion, frame);
            }
        }
        return ExitCode::SUCCESS;
    }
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
