//! A plain program for instruction counts (`scripts/plugin_instructions.sh`), not run by
//! `cargo bench`: `plugin_loop MODE N` runs the plugin's systems (`plugin`: sync, step, write
//! back) or its step alone (`step`) N times on the 100 arms of `benches/plugin.rs`, Rapier not
//! stepped; or N whole frames of the app (`frames`: bevy_rapier's systems and Rapier's step
//! too, so that the tensions the write-back copies change).

mod common;

use bevy::ecs::schedule::{IntoScheduleConfigs, Schedule};
use rapier_muscles_bevy::{step_muscles, sync_muscles, write_back};

fn main() {
    let mut args = std::env::args().skip(1);
    let mode = args.next().unwrap_or_default();
    let count: usize = args.next().and_then(|n| n.parse().ok()).unwrap_or(1000);
    let mut app = common::arms_app();
    if mode == "frames" {
        for _ in 0..count {
            app.update();
        }
        return;
    }
    let mut schedule = Schedule::default();
    match mode.as_str() {
        "step" => schedule.add_systems(step_muscles),
        "plugin" => schedule.add_systems((sync_muscles, step_muscles, write_back).chain()),
        _ => {
            eprintln!("usage: plugin_loop step|plugin|frames N");
            std::process::exit(2);
        }
    };
    let world = app.world_mut();
    for _ in 0..count {
        schedule.run(world);
    }
}
