//! `reproduce`: every figure and table of the paper from the physics world, plus the audit and
//! the checks of the paper's claims, into one folder. `figures` makes the figures, `methods`
//! runs each figure grid by the other method and compares kinds, `pps` the tables over several
//! seeds, `claims` (figures) and `table_claims` (Tables I-IV) judge the paper's claims on those
//! results, and `report` and `verdicts` write them out (the `pps` command uses the same tables
//! and writer for its one seed).

mod claims;
mod figures;
mod methods;
pub mod pps;
pub mod report;
mod table_claims;
mod verdicts;

use crate::output::{self, OutputDir};
use crate::plot::write_figure;
use anyhow::Result;
use figures::{beyond_the_paper, one_dof_figures, scatter_panel, write_audit_plot, Figure};
use pps::{PpsRun, PpsTables};
use rapier_muscles::analysis::inverse::{audit, Inverse, InverseSettings};
use rapier_muscles::analysis::pps::{calibrate, evaluate, CalibrationSettings};
use rapier_muscles::analysis::{
    activation_grid, apply_overrides, count_kinds, max_activations, run_sweep, Override,
    RestCriterion, RestMethod, RestState, SolverSettings, SweepSettings,
};
use rapier_muscles::arm::{preset, ArmSpec};
use rapier_muscles::math::Real;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

pub struct Options {
    pub out: PathBuf,
    pub method: RestMethod,
    pub threads: Option<usize>,
    pub seed: u64,
    pub quick: bool,
    pub json: bool,
}

struct Timings(Vec<(String, f64)>);

impl Timings {
    fn time<T>(&mut self, part: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
        let start = Instant::now();
        let value = f()?;
        self.0
            .push((part.to_string(), start.elapsed().as_secs_f64()));
        Ok(value)
    }
}

/// Grid sizes of a run: 1DOF and 2DOF levels, calibrations and targets per seed, audit levels.
struct Sizes {
    levels_1dof: usize,
    levels_2dof: usize,
    calibrations: usize,
    targets: usize,
    audit_levels: (usize, usize),
}

impl Sizes {
    fn of(quick: bool) -> Self {
        if quick {
            Sizes {
                levels_1dof: 5,
                levels_2dof: 3,
                calibrations: 20,
                targets: 5,
                audit_levels: (9, 3),
            }
        } else {
            Sizes {
                levels_1dof: 11,
                levels_2dof: 5,
                calibrations: 150,
                targets: 30,
                audit_levels: (21, 7),
            }
        }
    }
}

pub fn run(options: &Options) -> Result<()> {
    let started = Instant::now();
    let out = OutputDir::create(&options.out)?;
    let mut timings = Timings(Vec::new());
    let sizes = Sizes::of(options.quick);
    let settings = SweepSettings {
        method: options.method,
        threads: options.threads,
        ..SweepSettings::default()
    };
    let base = preset("one-dof").expect("preset");
    let figures = one_dof_sweeps(&out, &base, &sizes, &settings, &mut timings)?;
    let two = preset("two-dof").expect("preset");
    let fig8 = two_dof_sweep(&out, &two, &sizes, &settings, &mut timings)?;

    // Tables I-IV: the PPS controller on both arms, over the seeds.
    let mut pps_tables: Vec<PpsTables> = Vec::new();
    let mut audits = Vec::new();
    for (arm, tables, audit_level) in [
        ("one-dof", [1, 2], sizes.audit_levels.0),
        ("two-dof", [3, 4], sizes.audit_levels.1),
    ] {
        let spec = preset(arm).expect("preset");
        let stem = arm.replace('-', "_");
        let runs = timings.time(&format!("pps_{stem}"), || {
            pps_runs(&spec, options.seed, &sizes, &settings)
        })?;
        let audited = timings.time(&format!("audit_{stem}"), || {
            let controller = &runs[0].calibration.controller;
            Ok(audit(&spec, controller, audit_level, 16, options.threads)?)
        })?;
        write_pps(&out, &spec, &runs, options)?;
        let table = pps::tables(&spec, tables, &runs);
        write_tables(&out, &table, &provenance(options, json!({ "arm": spec })))?;
        write_audit_plot(&out, &stem, &spec, &audited)?;
        pps_tables.push(table);
        audits.push((spec, audited));
    }

    // The other method on every figure grid: do the two agree on each state's kind?
    let methods = timings.time("other_method", || {
        let mut grids: Vec<(&'static str, &ArmSpec, &[RestState])> = figures
            .iter()
            .map(|f| (f.stem, &f.spec, f.points.as_slice()))
            .collect();
        grids.push(("fig8", &two, &fig8));
        methods::cross_check(&grids, &settings)
    })?;

    // Beyond the paper: unstable equilibria the paper's friction caught, and the stiffness terms.
    let beyond = timings.time("beyond", || beyond_the_paper(&figures))?;

    // Claims are judged on rests of every kind but `unconverged` (no rest at all).
    let settled = |points: &[RestState]| -> Vec<RestState> {
        points.iter().filter(|p| p.converged).cloned().collect()
    };
    let settled_figures: Vec<Figure> = figures
        .iter()
        .map(|f| Figure {
            stem: f.stem,
            spec: f.spec.clone(),
            points: settled(&f.points),
        })
        .collect();
    let settled_fig8 = settled(&fig8);
    let paper_goals = timings.time("paper_goals", || paper_goals(&base))?;
    let envelope = audits.first().map_or([[f64::NAN; 2]; 2], |(_, a)| {
        let bins = a.envelopes.first().map_or(&[][..], |e| e.bins.as_slice());
        let lowest = |v: &dyn Fn(&rapier_muscles::analysis::inverse::EnvelopeBin) -> Real| {
            bins.iter()
                .map(|b| v(b) as f64)
                .fold(f64::INFINITY, f64::min)
        };
        let highest = |v: &dyn Fn(&rapier_muscles::analysis::inverse::EnvelopeBin) -> Real| {
            bins.iter()
                .map(|b| v(b) as f64)
                .fold(f64::NEG_INFINITY, f64::max)
        };
        [
            [lowest(&|b| b.theta_lo), highest(&|b| b.theta_hi)],
            [lowest(&|b| b.k_min), highest(&|b| b.k_max)],
        ]
    });
    let claims = claims::check(&claims::Results {
        figures: &settled_figures,
        fig8: &settled_fig8,
        pps: &pps_tables,
        beyond: &beyond,
        levels_2dof: sizes.levels_2dof,
        paper_goals: &paper_goals,
        envelope,
    });
    let arms = json!({ "arms": run_arms(&base, &two, &figures) });
    let claims_json = json!({"provenance": provenance(options, arms), "claims": claims});
    out.write_text("claims.json", &serde_json::to_string_pretty(&claims_json)?)?;
    let mut states: Vec<(&str, &[RestState])> = figures
        .iter()
        .map(|f| (f.stem, f.points.as_slice()))
        .collect();
    states.push(("fig8", &fig8));
    let wall_total = started.elapsed().as_secs_f64();
    let mut manifest = manifest(
        options, &sizes, &base, &two, &figures, &states, &claims, &timings, wall_total,
    );
    manifest["kinds_differing_by_method"] = methods
        .iter()
        .map(|m| (m.stem.to_string(), json!(m.differing.len())))
        .collect::<serde_json::Map<_, _>>()
        .into();
    out.write_text("manifest.json", &serde_json::to_string_pretty(&manifest)?)?;
    out.write_text(
        "report.md",
        &report::report_markdown(&report::ReportInputs {
            method: options.method,
            quick: options.quick,
            claims: &claims,
            states: &states,
            methods: &methods,
            pps: &pps_tables,
            audits: &audits,
            beyond: &beyond,
            timings: &timings.0,
            wall_total_secs: wall_total,
        }),
    )?;
    let files = out.commit()?;
    let met = claims.iter().filter(|c| c.met).count();
    if options.json {
        outln!("{}", serde_json::to_string_pretty(&manifest)?)?;
    } else {
        outln!(
            "reproduced {} files into {} in {:.2} s ({met} of {} paper claims met; see report.md)",
            files.len(),
            options.out.display(),
            wall_total,
            claims.len()
        )?;
    }
    Ok(())
}

/// The ends of Table II's stiffness range at 0 rad, each solved by the exact inverse on the
/// 1DOF arm: reachable, or the nearest point it reaches.
fn paper_goals(base: &ArmSpec) -> Result<Vec<table_claims::PaperGoal>> {
    let rig = rapier_muscles::arm::Rig::from_spec(base)?;
    let inverse = Inverse::of_rig(&rig, InverseSettings::default())?;
    let [_, [k_lo, k_hi]] = table_claims::PAPER_GOAL_RANGE;
    let goals = [(0.0, k_lo), (0.0, k_hi)];
    goals
        .iter()
        .map(|&(theta, k)| {
            let found = inverse.solve(&[(theta as Real, k as Real)])?;
            let (t, kk) = found.reached[0];
            Ok(table_claims::PaperGoal {
                goal: (theta, k),
                nearest: (t as f64, kk as f64),
                reachable: found.reachable,
            })
        })
        .collect()
}

/// Figures 4-7: the parameter variants of the 1DOF arm, swept, written as CSV and plots.
fn one_dof_sweeps(
    out: &OutputDir,
    base: &ArmSpec,
    sizes: &Sizes,
    settings: &SweepSettings,
    timings: &mut Timings,
) -> Result<Vec<Figure>> {
    let grid = activation_grid(&max_activations(base), sizes.levels_1dof)?;
    let mut figures = Vec::new();
    for fig in one_dof_figures() {
        let overrides: Vec<Override> = fig
            .overrides
            .iter()
            .map(|&(param, value)| Override {
                muscle: None,
                param,
                value,
            })
            .collect();
        let spec = apply_overrides(base, &overrides)?;
        let bar = output::progress(grid.len() as u64, fig.stem);
        let report = |done: usize| bar.set_position(done as u64);
        let points = timings.time(fig.stem, || {
            Ok(run_sweep(&spec, &grid, settings, Some(&report))?)
        })?;
        bar.finish_and_clear();
        out.write_csv(
            &format!("{}.csv", fig.stem),
            &output::sweep_csv(&spec, &points)?,
        )?;
        write_figure(
            &out.staged_path(&format!("{}.svg", fig.stem)),
            &out.staged_path(&format!("{}.png", fig.stem)),
            &[scatter_panel(fig.title, &points, 0, 0, 1)],
        )?;
        figures.push(Figure {
            stem: fig.stem,
            spec,
            points,
        });
    }
    Ok(figures)
}

/// Figure 8: the 2DOF arm, swept, written as CSV and a two-panel plot.
fn two_dof_sweep(
    out: &OutputDir,
    two: &ArmSpec,
    sizes: &Sizes,
    settings: &SweepSettings,
    timings: &mut Timings,
) -> Result<Vec<RestState>> {
    let grid = activation_grid(&max_activations(two), sizes.levels_2dof)?;
    let bar = output::progress(grid.len() as u64, "fig8");
    let report = |done: usize| bar.set_position(done as u64);
    let fig8 = timings.time("fig8", || {
        Ok(run_sweep(two, &grid, settings, Some(&report))?)
    })?;
    bar.finish_and_clear();
    out.write_csv("fig8.csv", &output::sweep_csv(two, &fig8)?)?;
    write_figure(
        &out.staged_path("fig8.svg"),
        &out.staged_path("fig8.png"),
        &[
            scatter_panel("Fig. 8 (top): 2DOF arm, base joint", &fig8, 0, 0, 1),
            scatter_panel("Fig. 8 (bottom): 2DOF arm, outer joint", &fig8, 1, 2, 3),
        ],
    )?;
    Ok(fig8)
}

/// The PPS controller of `spec` calibrated with [`pps::SEEDS`] seeds from `seed` on, each
/// evaluated on the goals of its seed + 1.
fn pps_runs(
    spec: &ArmSpec,
    seed: u64,
    sizes: &Sizes,
    settings: &SweepSettings,
) -> Result<Vec<PpsRun>> {
    (seed..seed + pps::SEEDS)
        .map(|seed| {
            let calibration_settings = CalibrationSettings {
                calibrations: sizes.calibrations,
                seed,
                symmetric: false,
                sweep: *settings,
            };
            let calibration = calibrate(spec, &calibration_settings)?;
            let evaluation = evaluate(
                spec,
                &calibration.controller,
                sizes.targets,
                seed + 1,
                settings,
            )?;
            Ok(PpsRun {
                seed,
                calibration,
                evaluation,
            })
        })
        .collect()
}

/// `pps_<arm>.json`: every seed's controller, fit and evaluation.
fn write_pps(out: &OutputDir, spec: &ArmSpec, runs: &[PpsRun], options: &Options) -> Result<()> {
    let records: Vec<serde_json::Value> = runs
        .iter()
        .map(|run| {
            let extra = json!({"seed": run.seed, "evaluation_seed": run.seed + 1});
            output::pps_json(spec, &run.calibration, &run.evaluation, Some(extra))
        })
        .collect();
    let json = json!({
        "provenance": provenance(options, json!({ "arm": spec })),
        "arm": spec.name,
        "method": options.method.to_string(),
        "seeds": runs.iter().map(|r| r.seed).collect::<Vec<_>>(),
        "runs": records,
    });
    out.write_text(
        &format!("pps_{}.json", spec.name.replace('-', "_")),
        &serde_json::to_string_pretty(&json)?,
    )
}

/// `table<N>.md` and `table<N>.json` of one arm, from its table records.
fn write_tables(out: &OutputDir, t: &PpsTables, provenance: &serde_json::Value) -> Result<()> {
    let (params_md, perf_md) = report::pps_markdown(t);
    let [params, perf] = t.tables;
    out.write_text(&format!("table{params}.md"), &params_md)?;
    out.write_text(&format!("table{perf}.md"), &perf_md)?;
    let params_json = json!({"provenance": provenance, "arm": t.arm, "seeds": t.seeds, "calibrations": t.calibrations, "muscles": t.params});
    let perf_json = json!({"provenance": provenance, "arm": t.arm, "seeds": t.seeds, "targets": t.targets, "joints": t.perf});
    out.write_text(
        &format!("table{params}.json"),
        &serde_json::to_string_pretty(&params_json)?,
    )?;
    out.write_text(
        &format!("table{perf}.json"),
        &serde_json::to_string_pretty(&perf_json)?,
    )
}

/// What a reproduced JSON file came from: the build, method, rest criterion, seeds, command
/// line and the arms it is about;
/// `arms` is `{"arm": spec}` or `{"arms": run_arms(..)}`.
fn provenance(options: &Options, arms: serde_json::Value) -> serde_json::Value {
    let seeds: Vec<u64> = (options.seed..options.seed + pps::SEEDS).collect();
    let mut provenance = json!({
        "build": crate::output::build_info(),
        "method": options.method.to_string(),
        "criterion": RestCriterion::default(),
        "solver": SolverSettings::default(),
        "calibration_seeds": seeds,
        "evaluation_seeds": seeds.iter().map(|s| s + 1).collect::<Vec<_>>(),
        "quick": options.quick,
        "command": std::env::args().collect::<Vec<_>>(),
    });
    if let (Some(p), Some(a)) = (provenance.as_object_mut(), arms.as_object()) {
        p.extend(a.clone());
    }
    provenance
}

/// The run's arms: the paper's two and each figure's variant.
fn run_arms(base: &ArmSpec, two: &ArmSpec, figures: &[Figure]) -> serde_json::Value {
    json!({
        "one-dof": base,
        "two-dof": two,
        "variants": figures.iter().map(|f| json!({"figure": f.stem, "spec": f.spec})).collect::<Vec<_>>(),
    })
}

#[allow(clippy::too_many_arguments)]
fn manifest(
    options: &Options,
    sizes: &Sizes,
    base: &ArmSpec,
    two: &ArmSpec,
    figures: &[Figure],
    states: &[(&str, &[RestState])],
    claims: &[claims::Claim],
    timings: &Timings,
    wall_total: f64,
) -> serde_json::Value {
    let kinds: serde_json::Map<String, serde_json::Value> = states
        .iter()
        .map(|(stem, points)| (stem.to_string(), kind_counts(points)))
        .collect();
    let seeds: Vec<u64> = (options.seed..options.seed + pps::SEEDS).collect();
    json!({
        "crate": env!("CARGO_PKG_NAME"),
        "build": crate::output::build_info(),
        "method": options.method.to_string(),
        "quick": options.quick,
        "threads": options.threads,
        "seeds": {
            "calibration": seeds,
            "evaluation": seeds.iter().map(|s| s + 1).collect::<Vec<_>>(),
        },
        "criterion": RestCriterion::default(),
        "solver": SolverSettings::default(),
        "grids": {"one_dof_levels": sizes.levels_1dof, "two_dof_levels": sizes.levels_2dof, "calibrations": sizes.calibrations, "targets": sizes.targets},
        "arms": run_arms(base, two, figures),
        "wall_time_secs": timings.0.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "wall_time_total_secs": wall_total,
        "command": std::env::args().collect::<Vec<_>>(),
        "claims_met": claims.iter().filter(|c| c.met).count(),
        "claims_total": claims.len(),
        "kinds": kinds,
    })
}

/// `{kind: count}` over `points`, every kind listed.
fn kind_counts(points: &[RestState]) -> serde_json::Value {
    let counts: serde_json::Map<String, serde_json::Value> = count_kinds(points)
        .into_iter()
        .map(|(kind, n)| (kind.name().to_string(), json!(n)))
        .collect();
    serde_json::Value::Object(counts)
}
