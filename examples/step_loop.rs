//! Steps a rig a fixed number of times, with or without its muscles, for instruction counts:
//! `cargo run --release --example step_loop -- ARM MODE STEPS` with `ARM` a preset name or
//! `chain-N`, `MODE` `rapier` (the world alone), `muscles` (`MuscleSet::step` then the world) or
//! `touch` (the world, after a mutable access to every dynamic body that changes nothing: what
//! Rapier charges for the change tracking of `RigidBodySet::get_mut`, the only public way to set a
//! user force).
//!
//! Run each variant under `valgrind --tool=callgrind --callgrind-out-file=/dev/null` and compare
//! the `Collected` totals (see BENCHMARKS.md); the difference divided by `STEPS` is the muscle
//! cost per step, set-up included in both.
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::arm::{chain, preset, Rig};
use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [arm, mode, steps] = args.as_slice() else {
        eprintln!("usage: step_loop ARM (preset or chain-N) rapier|touch|muscles STEPS");
        return ExitCode::from(2);
    };
    let spec = match arm.strip_prefix("chain-").map(str::parse::<usize>) {
        Some(Ok(links)) => chain(links),
        Some(Err(e)) => {
            eprintln!("bad chain length in {arm:?}: {e}");
            return ExitCode::from(2);
        }
        None => match preset(arm) {
            Some(spec) => spec,
            None => {
                eprintln!("unknown preset {arm:?}");
                return ExitCode::from(2);
            }
        },
    };
    let Ok(steps) = steps.parse::<usize>() else {
        eprintln!("STEPS must be a whole number, got {steps:?}");
        return ExitCode::from(2);
    };
    let mut rig = match Rig::from_spec(&spec) {
        Ok(rig) => rig,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    // The same mid-range activations as the `step` benchmarks.
    let activations: Vec<_> = (0..spec.muscles.len())
        .map(|i| if i % 2 == 0 { 0.7 } else { 0.3 })
        .collect();
    if let Err(e) = rig.set_activations(&activations) {
        eprintln!("{e}");
        return ExitCode::from(2);
    }
    match mode.as_str() {
        "rapier" => (0..steps).for_each(|_| rig.world.step()),
        "touch" => {
            let handles: Vec<_> = rig
                .world
                .bodies
                .iter()
                .filter(|(_, body)| body.is_dynamic())
                .map(|(handle, _)| handle)
                .collect();
            for _ in 0..steps {
                for &handle in &handles {
                    std::hint::black_box(rig.world.bodies.get_mut(handle));
                }
                rig.world.step();
            }
        }
        "body-forces" | "muscles" => {
            if mode == "body-forces" {
                rig.muscles.set_force_channel(ForceChannel::BodyForces);
            }
            for _ in 0..steps {
                if let Err(e) = rig.step() {
                    eprintln!("{e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        other => {
            eprintln!("MODE must be rapier, touch, muscles or body-forces, got {other:?}");
            return ExitCode::from(2);
        }
    }
    println!(
        "{steps} steps ({mode}), final angles {:?}",
        rig.joint_angles()
    );
    ExitCode::SUCCESS
}
