//! Steps a rig a fixed number of times, with or without its muscles, for instruction counts
//! (`scripts/step_instructions.sh` runs it under callgrind):
//! `cargo bench --bench step_loop -- ARM MODE STEPS [--moving]` with `ARM` a preset name or
//! `chain-N` and `MODE` one of
//! - `rapier`: the world alone, at its initial pose (what the criterion `rapier_only` benches
//!   step);
//! - `rapier-at-rest`: the world alone, posed at the angles where its muscles bring it to rest (a
//!   pose-fair baseline: Rapier's own step costs a little more at non-zero angles);
//! - `touch`: the world, after a mutable access to every dynamic body that changes nothing (what
//!   Rapier charges for the change tracking of `RigidBodySet::get_mut`, the only public way to
//!   set a user force);
//! - `muscles`: `MuscleSet::step` then the world (the default joint channel);
//! - `body-forces`: the same with the muscle forces written as body user forces;
//! - `torques`: no muscles, a torque of 0.02 N m on every joint set directly through the joint
//!   springs (Rapier's cheapest actuation; with `--moving` its sign flips every 50 steps): the
//!   baseline for a moving arm, whose Rapier step costs more than a resting one's.
//!
//! With `--moving` the activation pattern is swapped every 50 steps so the arm never comes to
//! rest. Without it the muscle modes first bring the arm to rest (see [`settle`], as the criterion
//! benches' warm-up does), so every counted step is a resting one.
//!
//! Run each variant under `valgrind --tool=callgrind --callgrind-out-file=/dev/null` and compare
//! the `Collected` totals (see BENCHMARKS.md); the difference of two step counts divided by their
//! difference is the cost of one step, set-up cancelled.
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::arm::{chain, preset, ArmSpec, Rig, PRESET_NAMES};
use rapier_muscles::math::Real;
use std::process::ExitCode;

/// The stiffness of the spring that carries the `torques` mode's joint torque (the library's
/// carrier stiffness: far below any inertia it enters), N m/rad.
const CARRIER_STIFFNESS: Real = 1e-20;

/// A preset or `chain-N` (N at least 1).
fn preset_or_chain(name: &str) -> Option<ArmSpec> {
    match name.strip_prefix("chain-") {
        Some(links) => links.parse().ok().filter(|&n: &usize| n >= 1).map(chain),
        None => preset(name),
    }
}

fn main() -> ExitCode {
    // `cargo bench` appends `--bench`.
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let (arm, mode, steps, moving) = match args.as_slice() {
        [arm, mode, steps] => (arm, mode, steps, false),
        [arm, mode, steps, flag] if flag == "--moving" => (arm, mode, steps, true),
        _ => {
            eprintln!(
                "usage: step_loop ARM (preset or chain-N) rapier|rapier-at-rest|touch|torques|muscles|body-forces STEPS [--moving]"
            );
            return ExitCode::from(2);
        }
    };
    let Some(spec) = preset_or_chain(arm) else {
        eprintln!(
            "unknown arm {arm:?}: a preset ({}) or chain-N",
            PRESET_NAMES.join(", ")
        );
        return ExitCode::from(2);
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
    let prepared = match mode.as_str() {
        "muscles" | "body-forces" if !moving => settle(&mut rig),
        "rapier-at-rest" => rest_angles(&spec, &activations)
            .and_then(|angles| rig.set_joint_angles(&angles).map_err(|e| e.to_string())),
        _ => Ok(()),
    };
    if let Err(e) = prepared {
        eprintln!("{e}");
        return ExitCode::FAILURE;
    }
    match mode.as_str() {
        "rapier" | "rapier-at-rest" => (0..steps).for_each(|_| rig.world.step()),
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
        "torques" => {
            // Rapier's cheapest actuation: fixed joint torques through the joint springs.
            let handles: Vec<_> = rig.joints().iter().map(|j| j.child).collect();
            for step in 0..steps {
                let sign = if moving && step % 100 >= 50 {
                    -1.0
                } else {
                    1.0
                };
                for &body in &handles {
                    let Some(link) = rig.world.multibody_joints.rigid_body_link(body).copied()
                    else {
                        continue;
                    };
                    let mb = rig.world.multibody_joints.get_multibody_mut(link.multibody);
                    if let Some(link) = mb.and_then(|mb| mb.link_mut(link.id)) {
                        let q = link.joint.coords()[2];
                        let k = CARRIER_STIFFNESS;
                        link.joint.set_spring(2, k, q + sign * 0.02 / k);
                    }
                }
                rig.world.step();
            }
        }
        "body-forces" | "muscles" => {
            if mode == "body-forces" {
                rig.muscles.set_force_channel(ForceChannel::BodyForces);
            }
            let swapped: Vec<_> = activations.iter().rev().copied().collect();
            for step in 0..steps {
                if moving && step % 50 == 0 {
                    // Swap the pattern every 50 steps: the arm never comes to rest.
                    let pattern = if step % 100 == 0 {
                        &swapped
                    } else {
                        &activations
                    };
                    if let Err(e) = rig.set_activations(pattern) {
                        eprintln!("{e}");
                        return ExitCode::FAILURE;
                    }
                }
                if let Err(e) = rig.step() {
                    eprintln!("{e}");
                    return ExitCode::FAILURE;
                }
            }
        }
        other => {
            eprintln!(
                "MODE must be rapier, rapier-at-rest, touch, torques, muscles or body-forces, got {other:?}"
            );
            return ExitCode::from(2);
        }
    }
    println!(
        "{steps} steps ({mode}), final angles {:?}, velocities {:?}, tensions {:?}",
        (0..rig.joints().len())
            .map(|j| rig.joint_angle(j))
            .collect::<Vec<_>>(),
        (0..rig.joints().len())
            .map(|j| rig.joint_velocity(j))
            .collect::<Vec<_>>(),
        rig.tensions()
    );
    ExitCode::SUCCESS
}

/// Steps `rig` with its muscles until it rests: after at least `MIN_SETTLE_STEPS` (the arm starts
/// at rest, before its tensions have risen), the fastest joint covers less than `1e-4` rad per
/// step, ten times below the speed at which Rapier's multibody energy guard starts to run
/// (`dt * max |q_dot| >= 1e-3`), or `MAX_SETTLE_STEPS` have passed. The same arm always takes the
/// same steps, so the difference of two counted runs cancels them.
fn settle(rig: &mut Rig) -> Result<(), String> {
    const MIN_SETTLE_STEPS: usize = 300;
    const MAX_SETTLE_STEPS: usize = 20_000;
    let dt_secs = rig.dt_secs();
    for taken in 0..MAX_SETTLE_STEPS {
        let fastest = (0..rig.joints().len())
            .map(|j| rig.joint_velocity(j).map_or(Real::INFINITY, Real::abs))
            .fold(0.0, Real::max);
        if taken >= MIN_SETTLE_STEPS && fastest * dt_secs < 1e-4 {
            eprintln!("settled in {taken} steps");
            return Ok(());
        }
        rig.step().map_err(|e| e.to_string())?;
    }
    eprintln!("not settled after {MAX_SETTLE_STEPS} steps");
    Ok(())
}

/// The joint angles (rad) where the muscles of `spec` at `activations` bring its arm to rest.
fn rest_angles(spec: &ArmSpec, activations: &[Real]) -> Result<Vec<Real>, String> {
    let mut rig = Rig::from_spec(spec).map_err(|e| e.to_string())?;
    rig.set_activations(activations)
        .map_err(|e| e.to_string())?;
    settle(&mut rig)?;
    rig.joint_angles().map_err(|e| e.to_string())
}
