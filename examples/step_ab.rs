//! Wall-clock cost of the muscles on a step, measured against the same world without them in one
//! process: `cargo run --release --example step_ab -- ARM [ROUNDS]` with `ARM` a preset name or
//! `chain-N`.
//!
//! Five worlds of the arm are stepped in interleaved chunks of 5000 steps, `ROUNDS` times each
//! (default 400), in a rotating order, so that the machine's drifts and bursts of load hit all
//! five alike:
//! - `rapier`: the world alone, at its initial pose (what the criterion `rapier_only` benches
//!   step);
//! - `muscles`: `Rig::step` (muscles, world, subnormal flush) with the activations of
//!   `step_loop` (0.7/0.3 alternating), brought to rest first;
//! - `frozen`: a world brought to rest by its muscles as `muscles`, then stepped without them (the
//!   physics step and the subnormal flush `Rig::step` does, without which a resting arm's step
//!   slows down, see `arm::flush_subnormal_velocities`): the joint springs keep the muscles' last
//!   generalized forces, so this is Rapier's own step in the muscle world, at the rest pose;
//! - `posed`: the world alone, posed at the angles where `muscles` rests (whether Rapier's own
//!   step depends on the pose);
//! - `twice`: as `muscles`, with one more `MuscleSet::step` right before `Rig::step`'s. The
//!   second call finds the muscle step's code and data where the first left them, so
//!   `twice - muscles` is what a muscle step costs in a warm cache, and `muscles - frozen` what
//!   it costs between physics steps (with `Rig::step`'s own work). At rest the extra Hill step
//!   holds each tension where it is (the rest tension is the fixed point of either), so the arm
//!   rests where `muscles` does.
//!
//! It prints the per-step time of each (the fastest chunk, and the 10th and 50th percentiles),
//! the ratios `muscles / rapier`, `frozen / rapier`, `muscles / frozen` and `posed / rapier`,
//! and the differences `muscles - frozen` and `twice - muscles` in ns. On a shared machine
//! criterion's separate runs of each bench drift by more than the effect; chunks interleaved in
//! one process do not (see BENCHMARKS.md).
use rapier_muscles::arm::{
    flush_subnormal_velocities, preset_or_chain, ArmSpec, Rig, PRESET_NAMES,
};
use rapier_muscles::math::Real;
use std::process::ExitCode;
use std::time::Instant;

const CHUNK_STEPS: usize = 5000;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (arm, rounds) = match args.as_slice() {
        [arm] => (arm, "400"),
        [arm, rounds] => (arm, rounds.as_str()),
        _ => {
            eprintln!("usage: step_ab ARM (preset or chain-N) [ROUNDS]");
            return ExitCode::from(2);
        }
    };
    let Ok(rounds @ 1..) = rounds.parse::<usize>() else {
        eprintln!("ROUNDS must be a whole number above 0, got {rounds:?}");
        return ExitCode::from(2);
    };
    let Some(spec) = preset_or_chain(arm) else {
        eprintln!(
            "unknown arm {arm:?}: a preset ({}) or chain-N",
            PRESET_NAMES.join(", ")
        );
        return ExitCode::from(2);
    };
    match measure(&spec, rounds) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// A rig of `spec` whose muscles at `step_loop`'s activations have brought it to rest.
fn resting_rig(spec: &ArmSpec) -> Result<Rig, String> {
    let mut rig = Rig::from_spec(spec).map_err(|e| e.to_string())?;
    let activations: Vec<Real> = (0..spec.muscles.len())
        .map(|i| if i % 2 == 0 { 0.7 } else { 0.3 })
        .collect();
    rig.set_activations(&activations)
        .map_err(|e| e.to_string())?;
    for _ in 0..3000 {
        rig.step().map_err(|e| e.to_string())?;
    }
    Ok(rig)
}

fn measure(spec: &ArmSpec, rounds: usize) -> Result<(), String> {
    let mut bare = Rig::from_spec(spec).map_err(|e| e.to_string())?;
    let mut muscles = resting_rig(spec)?;
    let mut frozen = resting_rig(spec)?;
    let frozen_arm = frozen
        .joints()
        .first()
        .and_then(|joint| frozen.world.multibody_joints.rigid_body_link(joint.child))
        .map(|link| link.multibody)
        .ok_or("the arm has no joint")?;
    let mut posed = Rig::from_spec(spec).map_err(|e| e.to_string())?;
    let rest_angles = muscles.joint_angles().map_err(|e| e.to_string())?;
    posed
        .set_joint_angles(&rest_angles)
        .map_err(|e| e.to_string())?;
    let mut twice = resting_rig(spec)?;
    let dt_secs = twice.dt_secs();
    let names = ["rapier", "muscles", "frozen", "posed", "twice"];
    let mut times_us: [Vec<f64>; 5] = Default::default();
    for round in 0..rounds {
        for offset in 0..names.len() {
            let which = (round + offset) % names.len();
            let start = Instant::now();
            for _ in 0..CHUNK_STEPS {
                match which {
                    0 => bare.world.step(),
                    1 => muscles.step().map_err(|e| e.to_string())?,
                    2 => {
                        frozen.world.step();
                        flush_subnormal_velocities(&mut frozen.world.multibody_joints, frozen_arm);
                    }
                    3 => posed.world.step(),
                    _ => {
                        let world = &mut twice.world;
                        twice
                            .muscles
                            .step(dt_secs, &mut world.bodies, &mut world.multibody_joints)
                            .map_err(|e| e.to_string())?;
                        twice.step().map_err(|e| e.to_string())?;
                    }
                }
            }
            times_us[which].push(start.elapsed().as_secs_f64() / CHUNK_STEPS as f64 * 1e6);
        }
    }
    for times in &mut times_us {
        times.sort_by(f64::total_cmp);
    }
    let at = |which: usize, fraction: f64| {
        let times = &times_us[which];
        times[((times.len() - 1) as f64 * fraction) as usize]
    };
    println!("us per step over {rounds} chunks of {CHUNK_STEPS} steps each:");
    for (which, name) in names.iter().enumerate() {
        println!(
            "  {name:8} fastest {:.4}  p10 {:.4}  p50 {:.4}",
            at(which, 0.0),
            at(which, 0.1),
            at(which, 0.5)
        );
    }
    for (label, fraction) in [("fastest", 0.0), ("p10", 0.1), ("p50", 0.5)] {
        println!(
            "  {label:8} muscles / rapier {:.4}  frozen / rapier {:.4}  muscles / frozen {:.4}  \
             posed / rapier {:.4}",
            at(1, fraction) / at(0, fraction),
            at(2, fraction) / at(0, fraction),
            at(1, fraction) / at(2, fraction),
            at(3, fraction) / at(0, fraction)
        );
        println!(
            "  {:8} muscles - frozen {:.1} ns  twice - muscles {:.1} ns",
            "",
            (at(1, fraction) - at(2, fraction)) * 1e3,
            (at(4, fraction) - at(1, fraction)) * 1e3
        );
    }
    Ok(())
}
