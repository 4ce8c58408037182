//! The command line: the subcommands and their options (clap).

use clap::{Args, Parser, Subcommand, ValueEnum};
use rapier_muscles::analysis::RestMethod;
use rapier_muscles::math::Real;
use std::path::PathBuf;

/// Hill-type muscles in Rapier: reproduce "Parameter Investigation of Muscle-like Actuators" and
/// go beyond it (full stiffness matrix, static equilibria, exact inverse).
#[derive(Parser, Debug)]
#[command(name = "rapier-muscles", version, about, long_about = None)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand, Debug)]
pub(crate) enum Command {
    /// One rest state: hold activations from the zero start until at rest.
    Rest(RestArgs),
    /// A sweep of rest states over an activation grid or random samples -> DIR/sweep.csv.
    Sweep(SweepArgs),
    /// Join the shards of one sweep (`sweep --shard I/N`) into DIR/sweep.csv.
    Merge(MergeArgs),
    /// Run an activation schedule from the zero start -> DIR/trajectory.csv, a plot of angles
    /// and tensions over time, and a strip of poses.
    Simulate(SimulateArgs),
    /// Calibrate and evaluate the PPS controller -> DIR/pps.json and its tables.
    Pps(PpsArgs),
    /// The activations that reach a goal angle and stiffness per joint.
    Inverse(InverseArgs),
    /// Reproduce every figure and table of the paper into DIR.
    Reproduce(ReproduceArgs),
    /// The stiffness window the muscles can hold each pose of a grid with -> DIR/window.csv and
    /// an envelope plot per joint (several arms drawn together).
    Window(WindowArgs),
    /// Print a built-in arm as a TOML model file (a starting point for your own).
    Arm(ArmArgs),
}

/// Which arm and how to change it.
#[derive(Args, Debug, Clone)]
pub(crate) struct ArmChoice {
    /// `one-dof`, `two-dof`, `two-dof-biarticular`, or a path to a TOML/JSON model file.
    #[arg(long, default_value = "one-dof")]
    pub(crate) arm: String,
    /// Override a muscle parameter: `[MUSCLE.]PARAM=VALUE` with PARAM one of kp, ks, b,
    /// rest_length (repeatable), e.g. `--set ks=27.2 --set flexor.rest_length=0.2`.
    #[arg(long = "set", value_name = "[MUSCLE.]PARAM=VALUE")]
    pub(crate) overrides: Vec<String>,
}

/// How rest states are found and on how many threads.
#[derive(Args, Debug, Clone)]
pub(crate) struct RunChoice {
    /// `simulate` (the paper's protocol in the physics world) or `static` (the equilibrium solver).
    #[arg(long, value_enum, default_value_t = MethodArg::Simulate)]
    pub(crate) method: MethodArg,
    /// Worker threads (default: one per core).
    #[arg(long, value_parser = parse_threads)]
    pub(crate) threads: Option<usize>,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MethodArg {
    /// Simulate until at rest.
    Simulate,
    /// Solve the static equilibrium.
    Static,
}

impl From<MethodArg> for RestMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Simulate => RestMethod::Simulate,
            MethodArg::Static => RestMethod::Static,
        }
    }
}

#[derive(Args, Debug)]
pub(crate) struct RestArgs {
    #[command(flatten)]
    pub(crate) arm: ArmChoice,
    /// Activations, one per muscle in model order, comma separated (N, within [0, max]).
    #[arg(long, value_name = "A1,A2,...", allow_hyphen_values = true)]
    pub(crate) act: String,
    /// `simulate` or `static`.
    #[arg(long, value_enum, default_value_t = MethodArg::Simulate)]
    pub(crate) method: MethodArg,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// Exit 0 on an unconverged state (by default `rest` exits with status 3 after printing it).
    #[arg(long)]
    pub(crate) allow_unconverged: bool,
}

#[derive(Args, Debug)]
pub(crate) struct SweepArgs {
    #[command(flatten)]
    pub(crate) arm: ArmChoice,
    #[command(flatten)]
    pub(crate) run: RunChoice,
    /// Evenly spaced activation levels per muscle (a full grid).
    #[arg(long, conflicts_with = "random")]
    pub(crate) levels: Option<usize>,
    /// Number of uniform random activation sets instead of a grid.
    #[arg(long)]
    pub(crate) random: Option<usize>,
    /// Seed of the random samples.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Compute only shard I of N (1-based contiguous slices of the points) ->
    /// DIR/sweep-shard-I-of-N.csv and .json; join the shards with `merge`.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub(crate) shard: Option<(usize, usize)>,
    /// Leave the output alone if DIR already holds it complete, from the same sweep (rerun a
    /// job array and only the missing shards run).
    #[arg(long)]
    pub(crate) resume: bool,
    /// Run even if the estimated time is over a day.
    #[arg(long)]
    pub(crate) long: bool,
    /// Output folder (created if missing).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub(crate) json: bool,
}

/// `I/N` with `1 <= I <= N`.
fn parse_shard(text: &str) -> std::result::Result<(usize, usize), String> {
    let parsed = text
        .split_once('/')
        .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
    match parsed {
        Some((index, count)) if 1 <= index && index <= count => Ok((index, count)),
        _ => Err(format!("`{text}`: give I/N with 1 <= I <= N, e.g. 2/4")),
    }
}

/// `--threads N`: a whole number of at least 1.
fn parse_threads(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(0) => Err("give at least 1 thread (or leave --threads out for one per core)".into()),
        Ok(n) => Ok(n),
        Err(_) => Err(format!("`{text}` is not a whole number of threads")),
    }
}

#[derive(Args, Debug)]
pub(crate) struct SimulateArgs {
    #[command(flatten)]
    pub(crate) arm: ArmChoice,
    /// Constant activations, one per muscle in model order, comma separated (N).
    #[arg(long, value_name = "A1,A2,...", allow_hyphen_values = true)]
    pub(crate) act: Option<String>,
    /// A CSV of `time_s,a1,a2,...` rows instead: each row's activations hold from its time on
    /// (the first row at 0 s; a header row is allowed).
    #[arg(long, conflicts_with = "act")]
    pub(crate) schedule: Option<PathBuf>,
    /// Simulated time, s.
    #[arg(long, default_value_t = 5.0, allow_hyphen_values = true)]
    pub(crate) duration: Real,
    /// Keep every N-th step (and the last).
    #[arg(long, default_value_t = 1)]
    pub(crate) every: usize,
    /// Run even if the estimate is more than a day.
    #[arg(long)]
    pub(crate) long: bool,
    /// Output folder (created if missing).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct MergeArgs {
    /// The shards: folders holding sweep-shard-I-of-N files, or the shard files themselves.
    #[arg(required = true)]
    pub(crate) inputs: Vec<PathBuf>,
    /// Output folder for sweep.csv and sweep.json (created if missing).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct PpsArgs {
    #[command(flatten)]
    pub(crate) arm: ArmChoice,
    #[command(flatten)]
    pub(crate) run: RunChoice,
    /// Random calibrations for the least-squares fit.
    #[arg(long, default_value_t = 150)]
    pub(crate) calibrations: usize,
    /// Fresh reachable goals for the evaluation.
    #[arg(long, default_value_t = 30)]
    pub(crate) targets: usize,
    /// Seed (calibration uses SEED, evaluation SEED + 1).
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// Fit the symmetric form (K_theta,f = -K_theta,e, equal offsets and stiffness gains).
    #[arg(long)]
    pub(crate) symmetric: bool,
    /// Run even if the estimate is more than a day.
    #[arg(long)]
    pub(crate) long: bool,
    /// Output folder (created if missing).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Print pps.json on stdout too.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct WindowArgs {
    /// The arms: built-in names or model files (repeatable; each is drawn in its own colour).
    #[arg(long = "arm", required = true)]
    pub(crate) arms: Vec<String>,
    /// Make every muscle this many times as strong (`ArmSpec::with_strength`).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub(crate) strength: Real,
    /// The grid: this many angles per joint over `[-span, span]` (or the joint limits, if
    /// narrower).
    #[arg(long, default_value_t = 7)]
    pub(crate) points: usize,
    /// Half the grid's width, rad.
    #[arg(long, default_value_t = 1.2, allow_hyphen_values = true)]
    pub(crate) span: Real,
    /// Print the MuJoCo `range` (width 0.3) that holds the most poses stably, with the widest
    /// smallest window over the central poses (|angles| <= span / 3).
    #[arg(long)]
    pub(crate) best_range: bool,
    /// Also draw each arm with MuJoCo muscles of 1 N peak force (times the strength) over this
    /// `range` (`ArmSpec::with_mujoco_muscles`), e.g. `0.65,0.95`.
    #[arg(long, value_name = "RANGE0,RANGE1")]
    pub(crate) also_mujoco: Option<String>,
    /// Output folder (created if missing).
    #[arg(long)]
    pub(crate) out: PathBuf,
}

#[derive(Args, Debug)]
pub(crate) struct InverseArgs {
    #[command(flatten)]
    pub(crate) arm: ArmChoice,
    /// Goal per joint: `theta,k[,theta,k]` (rad, N m/rad; negative k = restoring).
    #[arg(long, value_name = "THETA,K[,THETA,K]", allow_hyphen_values = true)]
    pub(crate) goal: String,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct ReproduceArgs {
    /// Output folder (created if missing; files are replaced only when the run completes).
    #[arg(long)]
    pub(crate) out: PathBuf,
    #[command(flatten)]
    pub(crate) run: RunChoice,
    /// Seed of the PPS calibrations (evaluation uses SEED + 1).
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// A reduced run (small grids, 20 calibrations, 5 targets) to check the pipeline quickly.
    #[arg(long)]
    pub(crate) quick: bool,
    /// Print the manifest as JSON on stdout.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args, Debug)]
pub(crate) struct ArmArgs {
    /// A built-in arm: one-dof, two-dof, two-dof-biarticular.
    pub(crate) name: String,
    /// JSON instead of TOML.
    #[arg(long)]
    pub(crate) json: bool,
}
