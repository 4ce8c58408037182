//! Shared by the examples: hold activations on a preset, step to rest, print a table, draw SVG.

use rapier_muscles::analysis::{simulate_to_rest, RestCriterion};
use rapier_muscles::arm::{preset, Rig};
use rapier_muscles::draw::arm_svg;
use rapier_muscles::math::Real;
use std::process::ExitCode;

pub fn run(arm: &str, default_activations: &[Real]) -> ExitCode {
    match try_run(arm, default_activations) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
    }
}

fn try_run(arm: &str, default_activations: &[Real]) -> Result<(), String> {
    let spec = preset(arm).ok_or_else(|| format!("no preset `{arm}`"))?;
    let names = spec.muscle_names().join(", ");
    let args: Vec<String> = std::env::args().skip(1).collect();
    let activations: Vec<Real> = if args.is_empty() {
        default_activations.to_vec()
    } else {
        args.iter()
            .map(|s| {
                s.parse::<Real>().map_err(|_| {
                    format!("`{s}` is not a number: give one activation per muscle ({names})")
                })
            })
            .collect::<Result<_, _>>()?
    };
    let mut rig = Rig::from_spec(&spec).map_err(|e| e.to_string())?;
    let rest = simulate_to_rest(&mut rig, &activations, &RestCriterion::for_precision())
        .map_err(|e| e.to_string())?;

    println!("arm `{arm}`, held activations, started at 0 rad with zero tensions");
    println!();
    println!(
        "{:<16} {:>10} {:>14} {:>14} {:>16}",
        "muscle", "activation", "tension (N)", "length (m)", "velocity (m/s)"
    );
    for (i, name) in spec.muscle_names().iter().enumerate() {
        println!(
            "{:<16} {:>10.4} {:>14.8} {:>14.9} {:>16.3e}",
            name,
            rest.activations[i],
            rest.tensions_n[i],
            rest.spindles[i].length_m,
            rest.spindles[i].lengthening_velocity
        );
    }
    println!();
    println!("{:<16} {:>16}", "joint", "angle (rad)");
    for (name, angle) in spec.joint_names().iter().zip(&rest.angles_rad) {
        println!("{name:<16} {angle:>16.10}");
    }
    println!();
    println!(
        "{} after {} steps ({:.3} s simulated, dt {:.5} s); last changes: tension {:.2e} N, spindle {:.2e} m, angle {:.2e} rad",
        if rest.converged { "at rest" } else { "NOT at rest (time cap reached)" },
        rest.steps,
        rest.time_secs,
        rig.dt_secs(),
        rest.last_changes.tension_n,
        rest.last_changes.spindle_m,
        rest.last_changes.angle_rad
    );
    let file = format!("{}_rest.svg", arm.replace('-', "_"));
    std::fs::write(&file, arm_svg(&rig)).map_err(|e| format!("cannot write {file}: {e}"))?;
    println!("drawing: {file}");
    Ok(())
}
