//! `rapier-muscles`: reproduce the paper, run rest states, sweeps, PPS fits and inverses.
// Casts to f64 are no-ops in the f64 build and needed in the f32 one.
#![allow(clippy::unnecessary_cast)]

/// `println!` that returns the write's error instead of panicking (a closed pipe, a full disk).
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// `print!` that returns the write's error instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout().lock(), $($arg)*)
    }};
}

/// `eprintln!` that drops the write's error: a closed or full stderr loses the message, it
/// does not turn the exit status into a panic's.
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

mod args;
mod budget;
mod content_hash;
mod output;
mod plot;
mod reproduce;
mod shards;
mod simulate;
mod window;

use anyhow::{bail, Context, Result};
use args::{
    ArmChoice, Cli, Command, InverseArgs, MergeArgs, PpsArgs, RestArgs, RunChoice, SimulateArgs,
    SweepArgs,
};
use clap::Parser;
use output::{point_record, OutputDir};
use rapier_muscles::analysis::inverse::{inverse, InverseSettings};
use rapier_muscles::analysis::pps::{calibrate_with_progress, evaluate, CalibrationSettings};
use rapier_muscles::analysis::trajectory::{TrajectoryError, MAX_SAMPLES};
use rapier_muscles::analysis::{
    analyse_point, apply_overrides, simulate_schedule, ActivationSchedule, Override, RestMethod,
    SweepPlan, SweepSettings,
};
use rapier_muscles::arm::{preset, ArmSpec, Rig, PRESET_NAMES};
use rapier_muscles::math::Real;
use std::path::PathBuf;
use std::process::ExitCode;

/// The status of a program whose reader went away (128 + SIGPIPE), as shells report it.
const BROKEN_PIPE_STATUS: u8 = 141;

fn main() -> ExitCode {
    let cli = Cli::parse();
    output::clean_up_on_interrupt();
    let result = run(cli).and_then(|()| {
        use std::io::Write as _;
        std::io::stdout().flush().context("cannot write the output")
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) if is_broken_pipe(&error) => ExitCode::from(BROKEN_PIPE_STATUS),
        Err(error) if error.downcast_ref::<UnconvergedRest>().is_some() => {
            errln!("error: {error:#}");
            ExitCode::from(UNCONVERGED_STATUS)
        }
        Err(error) => {
            errln!("error: {error:#}");
            ExitCode::from(2)
        }
    }
}

/// `true` if the error is standard output's reader having closed the pipe: end quietly.
fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        cause
            .downcast_ref::<std::io::Error>()
            .is_some_and(|e| e.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Rest(args) => rest(args),
        Command::Sweep(args) => sweep(args),
        Command::Merge(args) => merge(args),
        Command::Simulate(args) => simulate_cmd(args),
        Command::Pps(args) => pps(args),
        Command::Inverse(args) => inverse_cmd(args),
        Command::Window(args) => window::run(&args, |arm| {
            load_arm(&ArmChoice {
                arm: arm.to_string(),
                overrides: Vec::new(),
            })
        }),
        Command::Reproduce(args) => reproduce::run(&reproduce::Options {
            out: args.out,
            method: args.run.method.into(),
            threads: args.run.threads,
            seed: args.seed,
            quick: args.quick,
            json: args.json,
        }),
        Command::Arm(args) => {
            let spec = preset(&args.name).with_context(|| {
                format!(
                    "unknown arm `{}`: use one of {}",
                    args.name,
                    PRESET_NAMES.join(", ")
                )
            })?;
            if args.json {
                outln!("{}", spec.to_json_string())?;
            } else {
                outln!("# rapier-muscles arm model `{}`. Units: m, kg, kg m^2, rad, N/m (kp, ks), N s/m (b), N (activations).", spec.name)?;
                outln!("# The ground is the implicit fixed body `ground`; joints are revolute, aligned at zero angle.")?;
                outln!("# Omit a muscle's rest_length for a balanced muscle (its path length at zero angles).")?;
                outln!(
                    "# Try it: rapier-muscles rest --arm this.toml --act {}",
                    vec!["0.5"; spec.muscles.len()].join(",")
                )?;
                out!("{}", spec.to_toml_string())?;
            }
            Ok(())
        }
    }
}

/// The arm named or stored at `choice.arm`, with the overrides applied.
fn load_arm(choice: &ArmChoice) -> Result<ArmSpec> {
    let spec = match preset(&choice.arm) {
        Some(spec) => spec,
        None => {
            let path = PathBuf::from(&choice.arm);
            let looks_like_a_path = choice.arm.contains(['/', '\\', '.']);
            if !path.exists() && looks_like_a_path {
                bail!(
                    "file not found: {} (give a TOML/JSON model file, or one of the built-in arms {})",
                    path.display(),
                    PRESET_NAMES.join(", ")
                );
            }
            if !path.exists() {
                bail!(
                    "unknown arm `{}`: use one of {} or a path to a TOML/JSON model file",
                    choice.arm,
                    PRESET_NAMES.join(", ")
                );
            }
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot read the model file {}", path.display()))?;
            let is_json = path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("json"));
            let parsed = if is_json {
                ArmSpec::from_json_str(&text)
            } else {
                ArmSpec::from_toml_str(&text)
            };
            parsed.with_context(|| format!("in the model file {}", path.display()))?
        }
    };
    let overrides: Vec<Override> = choice
        .overrides
        .iter()
        .map(|o| o.parse::<Override>())
        .collect::<Result<_, _>>()?;
    Ok(apply_overrides(&spec, &overrides)?)
}

pub(crate) fn parse_numbers(text: &str, what: &str) -> Result<Vec<Real>> {
    text.split(',')
        .map(|s| {
            s.trim()
                .parse::<Real>()
                .with_context(|| format!("{what}: `{}` is not a number", s.trim()))
        })
        .collect()
}

fn settings(run: &RunChoice) -> SweepSettings {
    SweepSettings {
        method: run.method.into(),
        threads: run.threads,
        ..SweepSettings::default()
    }
}

fn rest(args: RestArgs) -> Result<()> {
    let spec = load_arm(&args.arm)?;
    let activations = parse_numbers(&args.act, "--act")?;
    let mut rig = Rig::from_spec(&spec)?;
    let settings = SweepSettings {
        method: args.method.into(),
        ..SweepSettings::default()
    };
    let point = analyse_point(&mut rig, &activations, &settings)?;
    if args.json {
        let mut record = point_record(&spec, &point);
        record["provenance"] = output::provenance(&spec, &args.arm.overrides, &settings, None);
        outln!("{}", serde_json::to_string_pretty(&record)?)?;
    } else {
        print_rest(&spec, &args, &point)?;
    }
    if !point.converged && !args.allow_unconverged {
        return Err(UnconvergedRest.into());
    }
    Ok(())
}

/// `rest` found no rest (the run or the solver hit its cap): exit status
/// [`UNCONVERGED_STATUS`] after the output, unless `--allow-unconverged`.
#[derive(Debug)]
struct UnconvergedRest;

impl std::fmt::Display for UnconvergedRest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(
            "the state did not converge (kind `unconverged`): it is not a rest; pass \
             --allow-unconverged to exit 0 anyway",
        )
    }
}

impl std::error::Error for UnconvergedRest {}

/// The exit status of `rest` on an unconverged state.
const UNCONVERGED_STATUS: u8 = 3;

fn print_rest(
    spec: &ArmSpec,
    args: &RestArgs,
    point: &rapier_muscles::analysis::RestState,
) -> Result<()> {
    outln!(
        "arm `{}` at rest ({}):",
        spec.name,
        RestMethod::from(args.method)
    )?;
    outln!(
        "{:<18} {:>10} {:>14}",
        "muscle",
        "activation",
        "tension (N)"
    )?;
    for (i, m) in spec.muscles.iter().enumerate() {
        outln!(
            "{:<18} {:>10.4} {:>14.8}",
            m.name,
            point.activations[i],
            point.tensions_n[i]
        )?;
    }
    outln!(
        "{:<18} {:>14} {:>16} {:>9}",
        "joint",
        "angle (rad)",
        "k_jj (N m/rad)",
        "at limit"
    )?;
    for (j, joint) in spec.joints.iter().enumerate() {
        outln!(
            "{:<18} {:>14.10} {:>16.10} {:>9}",
            joint.name,
            point.angles_rad[j],
            point.stiffness.matrix[j][j],
            point.at_limit[j]
        )?;
    }
    outln!(
        "kind: {}; stability: {:?}; {}; {} steps",
        point.kind(),
        point.stability,
        if point.converged {
            "converged"
        } else {
            "NOT converged"
        },
        point.steps
    )?;
    Ok(())
}

fn sweep(args: SweepArgs) -> Result<()> {
    let spec = load_arm(&args.arm)?;
    let plan = match (args.levels, args.random) {
        (Some(levels), None) => SweepPlan::Grid { levels },
        (None, Some(count)) => {
            if count == 0 {
                bail!("--random 0: give at least one sample");
            }
            SweepPlan::Random {
                count,
                seed: args.seed,
            }
        }
        _ => bail!("give either --levels N (a grid) or --random N --seed S (samples)"),
    };
    let job = shards::SweepJob {
        spec: &spec,
        overrides: &args.arm.overrides,
        plan,
        settings: settings(&args.run),
        shard: args.shard,
    };
    let written = job.run(&args.out, args.resume, args.long)?;
    report_written("rest states", &written, args.json)
}

fn simulate_cmd(args: SimulateArgs) -> Result<()> {
    let spec = load_arm(&args.arm)?;
    let schedule = match (&args.act, &args.schedule) {
        (Some(act), None) => ActivationSchedule::constant(parse_numbers(act, "--act")?),
        (None, Some(path)) => {
            let text = std::fs::read_to_string(path).with_context(|| {
                format!(
                    "file not found or unreadable: {} (the schedule CSV)",
                    path.display()
                )
            })?;
            ActivationSchedule::from_csv_str(&text)
                .with_context(|| format!("in the schedule {}", path.display()))?
        }
        _ => {
            bail!("give --act A1,A2,... (constant) or --schedule FILE.csv (time_s,a1,a2,... rows)")
        }
    };
    if args.every == 0 {
        bail!("--every 0: keep at least every step (1)");
    }
    let mut rig = Rig::from_spec(&spec)?;
    let steps = (args.duration as f64 / rig.dt_secs() as f64).ceil();
    let samples = steps / args.every as f64 + 2.0;
    if samples > MAX_SAMPLES as f64 {
        return Err(TrajectoryError::TooManySamples {
            samples: samples as u64,
        }
        .into());
    }
    let (muscles, joints) = (spec.muscles.len(), spec.joints.len());
    // A sample's vectors, and its points in the plot's series and the SVG text.
    let sample_bytes =
        (8 * (1 + 4 * muscles + 2 * joints) + 300 + 60 * (joints + 2 * muscles)) as f64;
    let cost = budget::Cost {
        bytes: samples * sample_bytes,
        secs: steps * budget::SECONDS_PER_STEP,
    };
    budget::check(
        &format!("--duration {} --every {}", args.duration, args.every),
        &cost,
        1,
        args.long,
        "simulate a shorter time, or keep fewer steps with a larger --every",
    )?;
    let trajectory = simulate_schedule(&mut rig, &schedule, args.duration, args.every)?;
    let out = OutputDir::create(&args.out)?;
    let run = serde_json::json!({"duration_secs": args.duration, "every_steps": args.every});
    simulate::write(&out, &spec, &schedule, &trajectory, run)?;
    let files = out.commit()?;
    let last = trajectory.samples.last().map(|s| s.angles_rad.clone());
    if args.json {
        let summary = serde_json::json!({
            "samples": trajectory.samples.len(), "final_angles_rad": last, "files": files,
        });
        outln!("{}", serde_json::to_string_pretty(&summary)?)?;
    } else {
        outln!(
            "{} samples over {} s -> {}",
            trajectory.samples.len(),
            args.duration,
            args.out.join("trajectory.csv").display()
        )?;
    }
    Ok(())
}

fn merge(args: MergeArgs) -> Result<()> {
    let written = shards::merge(&args.inputs, &args.out)?;
    report_written("rest states merged", &written, args.json)
}

/// Prints what a sweep or merge wrote: rows, how many of each kind, where.
fn report_written(what: &str, written: &shards::Written, json: bool) -> Result<()> {
    let unconverged = written.rows - written.converged;
    if json {
        let summary = serde_json::json!({
            "points": written.rows, "converged": written.converged, "unconverged": unconverged,
            "kinds": written.kinds, "csv": written.csv, "resumed": written.resumed,
        });
        outln!("{}", serde_json::to_string_pretty(&summary)?)?;
    } else {
        let resumed = if written.resumed {
            " (already complete: left alone)"
        } else {
            ""
        };
        let kinds: Vec<String> = written
            .kinds
            .iter()
            .map(|(kind, count)| format!("{count} {kind}"))
            .collect();
        outln!(
            "{} {what} ({}) -> {}{resumed}",
            written.rows,
            kinds.join(", "),
            written.csv.display()
        )?;
    }
    Ok(())
}

fn pps(args: PpsArgs) -> Result<()> {
    let spec = load_arm(&args.arm)?;
    if args.targets == 0 {
        bail!("--targets 0: give at least one evaluation goal");
    }
    let sweep = settings(&args.run);
    let rest_bytes = budget::rest_state_bytes(spec.muscles.len(), spec.joints.len());
    let point_secs = budget::seconds_per_point(sweep.method);
    // A calibration is one rest state; a target its goal, inverse and rest (about two).
    let (calibrations, targets) = (args.calibrations as f64, args.targets as f64);
    let cost = budget::Cost {
        bytes: (calibrations + 3.0 * targets) * rest_bytes,
        secs: (calibrations + 2.0 * targets) * point_secs,
    };
    budget::check(
        &format!(
            "--calibrations {} --targets {}",
            args.calibrations, args.targets
        ),
        &cost,
        budget::threads(sweep.threads),
        args.long,
        "give fewer calibrations or targets",
    )?;
    let out = OutputDir::create(&args.out)?;
    let bar = output::progress(args.calibrations as u64, "pps calibration");
    let report = |done: usize| bar.set_position(done as u64);
    let calibration = calibrate_with_progress(
        &spec,
        &CalibrationSettings {
            calibrations: args.calibrations,
            seed: args.seed,
            symmetric: args.symmetric,
            sweep,
        },
        Some(&report),
    )?;
    bar.finish_and_clear();
    let evaluation = evaluate(
        &spec,
        &calibration.controller,
        args.targets,
        args.seed + 1,
        &sweep,
    )?;
    let provenance = output::provenance(&spec, &args.arm.overrides, &sweep, Some(args.seed));
    let extra = serde_json::json!({ "provenance": provenance });
    let json = output::pps_json(&spec, &calibration, &evaluation, Some(extra));
    let text = serde_json::to_string_pretty(&json)?;
    let run = reproduce::pps::PpsRun {
        seed: args.seed,
        calibration,
        evaluation,
    };
    // The same tables as `reproduce`'s, of one seed and without the paper's table numbers.
    let (params, perf) =
        reproduce::report::pps_markdown(&reproduce::pps::tables(&spec, [0, 0], &[run]));
    let tables = params + &perf;
    out.write_text("pps.json", &text)?;
    out.write_text("pps_tables.md", &tables)?;
    out.commit()?;
    if args.json {
        outln!("{text}")?;
    } else {
        out!("{tables}")?;
    }
    Ok(())
}

fn inverse_cmd(args: InverseArgs) -> Result<()> {
    let spec = load_arm(&args.arm)?;
    let numbers = parse_numbers(&args.goal, "--goal")?;
    if numbers.len() != 2 * spec.joints.len() {
        bail!(
            "--goal: got {} number(s), the arm `{}` needs an angle and a stiffness for each of its {} joint(s) ({})",
            numbers.len(),
            spec.name,
            spec.joints.len(),
            spec.joint_names().join(", ")
        );
    }
    let goals: Vec<(Real, Real)> = numbers.chunks(2).map(|c| (c[0], c[1])).collect();
    let rig = Rig::from_spec(&spec)?;
    let result = inverse(&rig, &goals, &InverseSettings::default())?;
    if args.json {
        let mut record = output::inverse_record(&spec, &result);
        // The inverse solves the static model, so its method is `static`.
        let statics = SweepSettings {
            method: RestMethod::Static,
            ..SweepSettings::default()
        };
        record["provenance"] = output::provenance(&spec, &args.arm.overrides, &statics, None);
        outln!("{}", serde_json::to_string_pretty(&record)?)?;
    } else {
        outln!(
            "{}",
            if result.reachable {
                "reachable"
            } else {
                "UNREACHABLE: nearest reachable point shown"
            }
        )?;
        for (m, a) in spec.muscles.iter().zip(&result.activations) {
            outln!("{:<18} {:>12.9}", m.name, a)?;
        }
        let outcome = if result.reachable {
            "reached"
        } else {
            "nearest"
        };
        for (j, joint) in spec.joints.iter().enumerate() {
            outln!(
                "{:<18} goal ({:.6} rad, {:.6} N m/rad) {outcome} ({:.10}, {:.10})",
                joint.name,
                goals[j].0,
                goals[j].1,
                result.reached[j].0,
                result.reached[j].1
            )?;
        }
    }
    if !result.reachable {
        bail!(
            "the goal lies outside the reachable envelope of `{}`: the nearest reachable point is {:?} (angle rad, stiffness N m/rad; nearest in sum (dtheta^2 + (dk / {} N m/rad)^2))",
            spec.name,
            result.reached,
            InverseSettings::default().k_scale
        );
    }
    Ok(())
}
