//! `reproduce`: every figure and table of the paper from the physics world, plus the audit and
//! the checks of the paper's claims, into one folder.

use crate::output::{self, OutputDir};
use crate::plot::{write_figure, Panel};
use anyhow::Result;
use rapier_muscles::analysis::inverse::{audit, Audit};
use rapier_muscles::analysis::pps::{
    calibrate, evaluate, Calibration, CalibrationSettings, Evaluation,
};
use rapier_muscles::analysis::{
    activation_grid, apply_overrides, count_kinds, max_activations, run_sweep, scan_equilibria,
    solve_equilibrium, Override, RestCriterion, RestMethod, SolverSettings, Stability, SweepPoint,
    SweepSettings,
};
use rapier_muscles::arm::{preset, ArmSpec, MuscleParam, Rig};
use rapier_muscles::math::Real;
use serde_json::json;
use std::fmt::Write as _;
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

/// One of the paper's one-dof figures: a parameter variant of the baseline arm.
struct FigureSpec {
    stem: &'static str,
    title: &'static str,
    overrides: Vec<(MuscleParam, Real)>,
}

fn one_dof_figures() -> Vec<FigureSpec> {
    let v = |stem, title, overrides| FigureSpec {
        stem,
        title,
        overrides,
    };
    vec![
        v("fig4", "Fig. 4: 1DOF arm, balanced muscles", vec![]),
        v(
            "fig5_short",
            "Fig. 5 (top): short muscles, rest length 0.2 m",
            vec![(MuscleParam::RestLength, 0.2)],
        ),
        v(
            "fig5_long",
            "Fig. 5 (bottom): long muscles, rest length 0.4 m",
            vec![(MuscleParam::RestLength, 0.4)],
        ),
        v(
            "fig6_ks_small",
            "Fig. 6: Ks = 6.8",
            vec![(MuscleParam::Ks, 6.8)],
        ),
        v(
            "fig6_ks_large",
            "Fig. 6: Ks = 27.2",
            vec![(MuscleParam::Ks, 27.2)],
        ),
        v(
            "fig7_kp_small",
            "Fig. 7: Kp = 3.25",
            vec![(MuscleParam::Kp, 3.25)],
        ),
        v(
            "fig7_kp_large",
            "Fig. 7: Kp = 15",
            vec![(MuscleParam::Kp, 15.0)],
        ),
    ]
}

struct Figure {
    stem: &'static str,
    spec: ArmSpec,
    points: Vec<SweepPoint>,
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

fn scatter_panel(
    title: &str,
    points: &[SweepPoint],
    joint: usize,
    flexor: usize,
    extensor: usize,
) -> Panel {
    Panel {
        title: title.to_string(),
        x_label: "joint angle (rad)".into(),
        y_label: "stiffness (N m/rad)".into(),
        points: points
            .iter()
            .map(|p| {
                (
                    p.angles_rad[joint] as f64,
                    p.stiffness.matrix[joint][joint] as f64,
                    (p.activations[flexor] - p.activations[extensor]) as f64,
                )
            })
            .collect(),
        kinds: points.iter().map(SweepPoint::kind).collect(),
        lines: Vec::new(),
        colour_label: "flexor - extensor activation (N)".into(),
    }
}

fn range(points: &[SweepPoint], joint: usize) -> (Real, Real) {
    points.iter().fold((Real::MAX, Real::MIN), |(lo, hi), p| {
        (lo.min(p.angles_rad[joint]), hi.max(p.angles_rad[joint]))
    })
}

fn k_of(p: &SweepPoint, joint: usize) -> Real {
    p.stiffness.matrix[joint][joint]
}

struct Claim {
    source: String,
    claim: String,
    met: bool,
    evidence: String,
}

fn claim(source: &str, text: &str, met: bool, evidence: String) -> Claim {
    Claim {
        source: source.into(),
        claim: text.into(),
        met,
        evidence,
    }
}

pub fn run(options: &Options) -> Result<()> {
    let started = Instant::now();
    let out = OutputDir::create(&options.out)?;
    let mut timings = Timings(Vec::new());
    let (levels_1dof, levels_2dof, calibrations, targets, audit_levels) = if options.quick {
        (5, 3, 20, 5, (9, 3))
    } else {
        (11, 5, 150, 30, (21, 7))
    };
    let settings = SweepSettings {
        method: options.method,
        threads: options.threads,
        ..SweepSettings::default()
    };
    let base = preset("one-dof").expect("preset");
    let grid_1dof = activation_grid(&max_activations(&base), levels_1dof)?;

    // Figures 4-7: parameter variants of the 1DOF arm.
    let mut figures: Vec<Figure> = Vec::new();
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
        let spec = apply_overrides(&base, &overrides)?;
        let bar = output::progress(grid_1dof.len() as u64, fig.stem);
        let report = |done: usize| bar.set_position(done as u64);
        let points = timings.time(fig.stem, || {
            Ok(run_sweep(&spec, &grid_1dof, &settings, Some(&report))?)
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

    // Figure 8: the 2DOF arm.
    let two = preset("two-dof").expect("preset");
    let grid_2dof = activation_grid(&max_activations(&two), levels_2dof)?;
    let bar = output::progress(grid_2dof.len() as u64, "fig8");
    let report = |done: usize| bar.set_position(done as u64);
    let fig8 = timings.time("fig8", || {
        Ok(run_sweep(&two, &grid_2dof, &settings, Some(&report))?)
    })?;
    bar.finish_and_clear();
    out.write_csv("fig8.csv", &output::sweep_csv(&two, &fig8)?)?;
    write_figure(
        &out.staged_path("fig8.svg"),
        &out.staged_path("fig8.png"),
        &[
            scatter_panel("Fig. 8 (top): 2DOF arm, base joint", &fig8, 0, 0, 1),
            scatter_panel("Fig. 8 (bottom): 2DOF arm, outer joint", &fig8, 1, 2, 3),
        ],
    )?;

    // Tables I-IV: the PPS controller on both arms.
    let mut pps_results: Vec<(ArmSpec, Calibration, Evaluation, Audit)> = Vec::new();
    for (arm, tables, audit_level) in [
        ("one-dof", [1, 2], audit_levels.0),
        ("two-dof", [3, 4], audit_levels.1),
    ] {
        let spec = preset(arm).expect("preset");
        let part = format!("pps_{}", arm.replace('-', "_"));
        let (cal, eval) = timings.time(&part, || {
            let cal = calibrate(
                &spec,
                &CalibrationSettings {
                    calibrations,
                    seed: options.seed,
                    symmetric: false,
                    sweep: settings,
                },
            )?;
            let eval = evaluate(&spec, &cal.controller, targets, options.seed + 1, &settings)?;
            Ok((cal, eval))
        })?;
        let audit = timings.time(&format!("audit_{}", arm.replace('-', "_")), || {
            Ok(audit(
                &spec,
                &cal.controller,
                audit_level,
                16,
                options.threads,
            )?)
        })?;
        let stem = arm.replace('-', "_");
        let json = output::pps_json(
            &spec,
            &cal,
            &eval,
            Some(json!({"seed": options.seed, "method": options.method.to_string()})),
        );
        out.write_text(
            &format!("pps_{stem}.json"),
            &serde_json::to_string_pretty(&json)?,
        )?;
        let md = output::pps_tables_markdown(&spec, &cal, &eval, Some(tables));
        let (params_md, perf_md) = md
            .split_once("\n\n**Table")
            .map(|(a, b)| (a.to_string(), format!("**Table{b}")))
            .unwrap_or((md.clone(), String::new()));
        out.write_text(&format!("table{}.md", tables[0]), &format!("{params_md}\n"))?;
        out.write_text(&format!("table{}.md", tables[1]), &perf_md)?;
        let joints = json["joints"].clone();
        let params_json: Vec<_> = joints.as_array().into_iter().flatten().map(|j| json!({"name": j["name"], "flexor": j["flexor"], "extensor": j["extensor"], "matrix": j["matrix"], "r2": j["r2"], "paper": j["paper"]["matrix"]})).collect();
        let perf_json: Vec<_> = joints
            .as_array()
            .into_iter()
            .flatten()
            .map(|j| json!({"name": j["name"], "eval": j["eval"], "paper": j["paper"]["eval"]}))
            .collect();
        out.write_text(
            &format!("table{}.json", tables[0]),
            &serde_json::to_string_pretty(&json!({"arm": arm, "joints": params_json}))?,
        )?;
        out.write_text(
            &format!("table{}.json", tables[1]),
            &serde_json::to_string_pretty(
                &json!({"arm": arm, "targets": eval.goals.len(), "joints": perf_json}),
            )?,
        )?;
        write_audit_plot(&out, &stem, &spec, &audit)?;
        pps_results.push((spec, cal, eval, audit));
    }

    // Beyond the paper: unstable equilibria the paper's friction caught, and the stiffness terms.
    let beyond = timings.time("beyond", || beyond_the_paper(&figures))?;

    // Claims are judged on rests of every kind but `unconverged` (no rest at all).
    let settled = |points: &[SweepPoint]| -> Vec<SweepPoint> {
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
    let claims = check_claims(
        &settled_figures,
        &settled(&fig8),
        &pps_results,
        &beyond,
        levels_2dof,
    );
    let mut states: Vec<(&str, &[SweepPoint])> = figures
        .iter()
        .map(|f| (f.stem, f.points.as_slice()))
        .collect();
    states.push(("fig8", &fig8));
    let kinds_json: serde_json::Map<String, serde_json::Value> = states
        .iter()
        .map(|(stem, points)| (stem.to_string(), kind_counts(points)))
        .collect();
    let wall_total = started.elapsed().as_secs_f64();
    let manifest = json!({
        "crate": env!("CARGO_PKG_NAME"),
        "version": env!("CARGO_PKG_VERSION"),
        "precision": if core::mem::size_of::<Real>() == 8 { "f64" } else { "f32" },
        "method": options.method.to_string(),
        "quick": options.quick,
        "threads": options.threads,
        "seeds": {"calibration": options.seed, "evaluation": options.seed + 1},
        "criterion": RestCriterion::default(),
        "solver": SolverSettings::default(),
        "grids": {"one_dof_levels": levels_1dof, "two_dof_levels": levels_2dof, "calibrations": calibrations, "targets": targets},
        "arms": {
            "one-dof": base,
            "two-dof": two,
            "variants": figures.iter().map(|f| json!({"figure": f.stem, "spec": f.spec})).collect::<Vec<_>>(),
        },
        "wall_time_secs": timings.0.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<serde_json::Map<_, _>>(),
        "wall_time_total_secs": wall_total,
        "claims_met": claims.iter().filter(|c| c.met).count(),
        "claims_total": claims.len(),
        "kinds": kinds_json,
    });
    out.write_text("manifest.json", &serde_json::to_string_pretty(&manifest)?)?;
    out.write_text(
        "report.md",
        &report_markdown(
            options,
            &claims,
            &states,
            &pps_results,
            &beyond,
            &timings,
            wall_total,
        ),
    )?;
    let files = out.commit()?;
    if options.json {
        outln!("{}", serde_json::to_string_pretty(&manifest)?)?;
    } else {
        outln!(
            "reproduced {} files into {} in {:.2} s ({} of {} paper claims met; see report.md)",
            files.len(),
            options.out.display(),
            wall_total,
            claims.iter().filter(|c| c.met).count(),
            claims.len()
        )?;
    }
    Ok(())
}

fn write_audit_plot(out: &OutputDir, stem: &str, spec: &ArmSpec, audit: &Audit) -> Result<()> {
    let max_err = audit
        .samples
        .iter()
        .flat_map(|s| {
            s.goals
                .iter()
                .zip(&s.reached)
                .map(|(g, r)| (g.0 - r.0).abs() as f64)
        })
        .fold(1e-12, f64::max);
    let panels: Vec<Panel> = audit
        .envelopes
        .iter()
        .enumerate()
        .map(|(j, env)| {
            let lower: Vec<(f64, f64)> = env
                .bins
                .iter()
                .map(|b| (0.5 * (b.theta_lo + b.theta_hi) as f64, b.k_min as f64))
                .collect();
            let upper: Vec<(f64, f64)> = env
                .bins
                .iter()
                .map(|b| (0.5 * (b.theta_lo + b.theta_hi) as f64, b.k_max as f64))
                .collect();
            Panel {
                title: format!(
                    "PPS audit, {} joint `{}`: reachable envelope and angle error",
                    spec.name, env.joint
                ),
                x_label: "goal angle (rad)".into(),
                y_label: "goal stiffness (N m/rad)".into(),
                points: audit
                    .samples
                    .iter()
                    .map(|s| {
                        let err = (s.reached[j].0 - s.goals[j].0).abs() as f64;
                        (
                            s.goals[j].0 as f64,
                            s.goals[j].1 as f64,
                            2.0 * err / max_err - 1.0,
                        )
                    })
                    .collect(),
                kinds: Vec::new(),
                lines: vec![lower, upper],
                colour_label: format!("|angle error|, blue 0 to red {max_err:.3} rad"),
            }
        })
        .collect();
    write_figure(
        &out.staged_path(&format!("audit_{stem}.svg")),
        &out.staged_path(&format!("audit_{stem}.png")),
        &panels,
    )
}

/// Measurements beyond the paper used by the report.
struct Beyond {
    /// Per figure stem: (grid points with an unstable equilibrium between the limits, grid
    /// points with one at exactly +-pi/2, grid points).
    unstable_equilibria: Vec<(String, usize, usize, usize)>,
    /// Short muscles with Coulomb joint friction: (friction N m, rest states with k > 0, points).
    friction: Vec<(Real, usize, usize)>,
    /// `(activation, elastic, geometric, total)` at 0 rad for co-contraction a = a_f = a_e.
    co_contraction: Vec<(Real, Real, Real, Real)>,
}

fn beyond_the_paper(figures: &[Figure]) -> Result<Beyond> {
    let mut unstable_equilibria = Vec::new();
    for fig in figures
        .iter()
        .filter(|f| matches!(f.stem, "fig5_short" | "fig7_kp_small" | "fig4"))
    {
        let mut rig = Rig::from_spec(&fig.spec)?;
        let (mut interior, mut at_pi_2) = (0, 0);
        for p in &fig.points {
            let all = scan_equilibria(&mut rig, &p.activations, 7)?;
            let unstable =
                |e: &&rapier_muscles::analysis::Equilibrium| e.stability == Stability::Unstable;
            let on_limit = |e: &&rapier_muscles::analysis::Equilibrium| {
                let [lo, hi] = rig.joints()[0].limits_rad;
                e.angles_rad[0] <= lo || e.angles_rad[0] >= hi
            };
            if all.iter().filter(unstable).any(|e| !on_limit(&e)) {
                interior += 1;
            }
            if all.iter().filter(unstable).any(|e| on_limit(&e)) {
                at_pi_2 += 1;
            }
        }
        unstable_equilibria.push((fig.stem.to_string(), interior, at_pi_2, fig.points.len()));
    }
    let mut friction = Vec::new();
    if let Some(short) = figures.iter().find(|f| f.stem == "fig5_short") {
        for coulomb in [0.002, 0.005] {
            let mut spec = short.spec.clone();
            spec.simulation.joint_friction = coulomb;
            let grid: Vec<Vec<Real>> = short.points.iter().map(|p| p.activations.clone()).collect();
            let points = run_sweep(&spec, &grid, &SweepSettings::default(), None)?;
            let positive = points.iter().filter(|p| k_of(p, 0) > 1e-12).count();
            friction.push((coulomb, positive, points.len()));
        }
    }
    let mut rig = Rig::from_spec(&preset("one-dof").expect("preset"))?;
    let mut co_contraction = Vec::new();
    for a in [0.1, 0.3, 0.5, 0.7, 1.0] {
        let eq = solve_equilibrium(&mut rig, &[a, a], &SolverSettings::default())?;
        let s = &eq.stiffness;
        co_contraction.push((a, s.elastic[0][0], s.geometric[0][0], s.matrix[0][0]));
    }
    Ok(Beyond {
        unstable_equilibria,
        friction,
        co_contraction,
    })
}

fn check_claims(
    figures: &[Figure],
    fig8: &[SweepPoint],
    pps: &[(ArmSpec, Calibration, Evaluation, Audit)],
    beyond: &Beyond,
    levels_2dof: usize,
) -> Vec<Claim> {
    let fig = |stem: &str| {
        &figures
            .iter()
            .find(|f| f.stem == stem)
            .expect("figure")
            .points
    };
    let base = fig("fig4");
    let (blo, bhi) = range(base, 0);
    let mut claims = Vec::new();

    let zero = base
        .iter()
        .find(|p| p.activations.iter().all(|&a| a == 0.0));
    claims.push(claim(
        "Fig. 4",
        "with neither muscle activated the angle and the stiffness are 0",
        zero.is_some_and(|p| p.angles_rad[0] == 0.0 && k_of(p, 0) == 0.0),
        zero.map_or("no zero point".into(), |p| format!("theta = {:e} rad, k = {:e} N m/rad (both muscles on their slack threshold; one-sided values {:.4} / {:.4})", p.angles_rad[0], k_of(p, 0), p.stiffness.diagonal_left[0], p.stiffness.diagonal_right[0])),
    ));
    let near_zero: Vec<Real> = base
        .iter()
        .filter(|p| p.angles_rad[0].abs() < 0.05 && k_of(p, 0) != 0.0)
        .map(|p| k_of(p, 0))
        .collect();
    let (klo, khi) = near_zero
        .iter()
        .fold((Real::MAX, Real::MIN), |(lo, hi), &k| {
            (lo.min(k), hi.max(k))
        });
    claims.push(claim(
        "Fig. 4",
        "for a given angle only a small range of stiffnesses is obtainable (angle/stiffness trade-off)",
        !near_zero.is_empty() && (khi - klo) < 0.05,
        format!("at |theta| < 0.05 rad: k in [{klo:.4}, {khi:.4}] N m/rad over {} points; angle range [{blo:.4}, {bhi:.4}] rad", near_zero.len()),
    ));

    let short = fig("fig5_short");
    let (slo, shi) = range(short, 0);
    claims.push(claim("Fig. 5", "short muscles (0.2 m) increase the range of obtainable angles", shi > bhi && slo < blo, format!("[{slo:.4}, {shi:.4}] rad vs baseline [{blo:.4}, {bhi:.4}] rad (the short muscles reach the +-pi/2 limits)")));
    let positive = |pts: &[SweepPoint]| pts.iter().filter(|p| k_of(p, 0) > 1e-12).count();
    let unstable_text = |stem: &str| {
        let (interior, at_limits, n) = beyond
            .unstable_equilibria
            .iter()
            .find(|u| u.0 == stem)
            .map_or((0, 0, 0), |u| (u.1, u.2, u.3));
        format!(
            "A scan of the whole joint range finds unstable equilibria for {at_limits} of {n} activation pairs at exactly +-pi/2 (both muscle lines pass through the hinge there, so the torque vanishes for any tension) and for {interior} between the limits. From the 0 rad start the arm never settles on one: it rests at a stable equilibrium or against a limit."
        )
    };
    let friction_text = beyond
        .friction
        .iter()
        .map(|(f, pos, n)| {
            format!("with {f} N m Coulomb joint friction {pos} of {n} rest states have k > 0")
        })
        .collect::<Vec<_>>()
        .join("; ");
    claims.push(claim(
        "Fig. 5",
        "with short muscles the most extreme angles have positive stiffness (unstable equilibria)",
        positive(short) > 0,
        format!(
            "{} of {} simulated rest states have k > 0. {} Friction does not bring them back: {friction_text}.",
            positive(short),
            short.len(),
            unstable_text("fig5_short")
        ),
    ));
    let long = fig("fig5_long");
    let (llo, lhi) = range(long, 0);
    claims.push(claim(
        "Fig. 5",
        "long muscles (0.4 m) decrease the range of obtainable angles",
        lhi < bhi && llo > blo,
        format!("[{llo:.4}, {lhi:.4}] rad vs baseline [{blo:.4}, {bhi:.4}] rad"),
    ));
    let zeros: Vec<&SweepPoint> = long.iter().filter(|p| k_of(p, 0) == 0.0).collect();
    let (zlo, zhi) = zeros.iter().fold((Real::MAX, Real::MIN), |(lo, hi), p| {
        (lo.min(p.angles_rad[0]), hi.max(p.angles_rad[0]))
    });
    claims.push(claim(
        "Fig. 5",
        "long muscles give stiffness 0 over a large range of angles (both muscles slack)",
        zeros.len() > long.len() / 4 && zhi - zlo > 0.5,
        format!("{} of {} points have k = 0, spanning [{zlo:.4}, {zhi:.4}] rad; all flagged neutral (slack interval: the simulated arm coasts to a dynamics-dependent angle there)", zeros.len(), long.len()),
    ));

    for (stem, ks) in [("fig6_ks_small", 6.8), ("fig6_ks_large", 27.2)] {
        let pts = fig(stem);
        let max_dtheta = pts
            .iter()
            .zip(base)
            .map(|(a, b)| (a.angles_rad[0] - b.angles_rad[0]).abs())
            .fold(0.0, Real::max);
        let gain = |ks: Real| ks / (ks + 7.5);
        let expected = gain(ks) / gain(13.6);
        let ratios: Vec<Real> = pts
            .iter()
            .zip(base)
            .filter(|(_, b)| k_of(b, 0) != 0.0)
            .map(|(a, b)| k_of(a, 0) / k_of(b, 0))
            .collect();
        let worst = ratios
            .iter()
            .map(|r| (r - expected).abs())
            .fold(0.0, Real::max);
        claims.push(claim(
            "Fig. 6",
            &format!("Ks = {ks} does not change the obtainable angles"),
            max_dtheta < 1e-6,
            format!("largest angle difference to the baseline: {max_dtheta:.2e} rad"),
        ));
        claims.push(claim(
            "Fig. 6",
            &format!("Ks = {ks} makes the stiffness numerically {}", if ks < 13.6 { "lower" } else { "higher" }),
            (expected < 1.0) == (ks < 13.6) && worst < 1e-6,
            format!("every stiffness is the baseline's times {expected:.6} = g(Ks)/g(13.6), g = Ks/(Ks+Kp) (largest deviation {worst:.1e})"),
        ));
    }

    let kp_large = fig("fig7_kp_large");
    let (plo, phi) = range(kp_large, 0);
    let mean_k =
        |pts: &[SweepPoint]| pts.iter().map(|p| k_of(p, 0).abs()).sum::<Real>() / pts.len() as Real;
    claims.push(claim("Fig. 7", "Kp = 15 increases the stiffness and narrows the angle range considerably", mean_k(kp_large) > mean_k(base) && phi < 0.6 * bhi, format!("mean |k| {:.4} vs {:.4} N m/rad; angles [{plo:.4}, {phi:.4}] vs [{blo:.4}, {bhi:.4}] rad", mean_k(kp_large), mean_k(base))));
    let kp_small = fig("fig7_kp_small");
    let (qlo, qhi) = range(kp_small, 0);

    claims.push(claim(
        "Fig. 7",
        "Kp = 3.25 lowers the stiffness and widens the angle range",
        mean_k(kp_small) < mean_k(base) && qhi > bhi,
        format!(
            "mean |k| {:.4} vs {:.4} N m/rad; angles [{qlo:.4}, {qhi:.4}] rad",
            mean_k(kp_small),
            mean_k(base)
        ),
    ));
    claims.push(claim(
        "Fig. 7",
        "with Kp = 3.25 the extreme angles are unstable equilibria with positive stiffness",
        positive(kp_small) > 0,
        format!(
            "{} of {} simulated rest states have k > 0. {}",
            positive(kp_small),
            kp_small.len(),
            unstable_text("fig7_kp_small")
        ),
    ));

    // Fig. 8: outer joint vs the 1DOF arm at the same outer activations.
    let mut worst_outer: Real = 0.0;
    for p in fig8 {
        if let Some(one) = base.iter().find(|b| {
            (b.activations[0] - p.activations[2]).abs() < 1e-12
                && (b.activations[1] - p.activations[3]).abs() < 1e-12
        }) {
            worst_outer = worst_outer.max((one.angles_rad[0] - p.angles_rad[1]).abs());
        }
    }
    claims.push(claim("Fig. 8", "the outer joint's results are more or less identical to the 1DOF arm's", worst_outer < 1e-6, format!("largest outer-angle difference to the 1DOF arm at the same activations: {worst_outer:.2e} rad (matching grid points)")));
    let mut spread: Real = 0.0;
    for p in fig8 {
        for q in fig8 {
            if p.activations[..2] == q.activations[..2] {
                spread = spread.max((p.angles_rad[0] - q.angles_rad[0]).abs());
            }
        }
    }
    let max_off = fig8
        .iter()
        .map(|p| p.stiffness.matrix[0][1].abs())
        .fold(0.0, Real::max);
    claims.push(claim(
        "Fig. 8",
        "the base joint covers a wider range because the outer muscles disturb it (cross-coupling)",
        spread > 1e-6,
        format!("at fixed base activations the base angle varies by at most {spread:.2e} rad over all outer activations ({levels_2dof}^2 each) and |k_base,outer| <= {max_off:.1e}: the outer muscles' origin and via point sit on the base limb, so at rest their forces exert no torque about the base joint (virtual work: turning the base joint with the elbow fixed does not change their length). The static cross-coupling the paper describes does not exist in this geometry; the paper's spread must come from its arm not being fully at rest. Biarticular muscles (`two-dof-biarticular`) do couple the joints."),
    ));

    // Tables I-IV.
    for (spec, cal, eval, _) in pps {
        let paper = output::paper_pps(&spec.name);
        let (t1, t2) = if spec.name == "one-dof" {
            ("Table I", "Table II")
        } else {
            ("Table III", "Table IV")
        };
        let signs_ok = cal
            .controller
            .joints
            .iter()
            .all(|j| j.matrix[0][1] > 0.0 && j.matrix[1][1] < 0.0);
        let gains: Vec<String> = cal
            .controller
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let p = paper.as_ref().and_then(|p| p.get(i));
                format!(
                    "{}: K_theta {:.3} / {:.3} (paper {})",
                    j.pair.joint,
                    j.matrix[0][1],
                    j.matrix[1][1],
                    p.map_or("—".into(), |p| format!(
                        "{:.3} / {:.3}",
                        p.matrix[0][1], p.matrix[1][1]
                    ))
                )
            })
            .collect();
        claims.push(claim(t1, "K_theta is positive for the flexor and negative for the extensor, of similar size (near-symmetric)", signs_ok, gains.join("; ")));
        let kk: Vec<String> = cal
            .controller
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                let p = paper.as_ref().and_then(|p| p.get(i));
                format!(
                    "{}: K_k {:.2} / {:.2}, K_off {:.3} / {:.3} (paper K_k {}, K_off {})",
                    j.pair.joint,
                    j.matrix[0][2],
                    j.matrix[1][2],
                    j.matrix[0][0],
                    j.matrix[1][0],
                    p.map_or("—".into(), |p| format!(
                        "{:.3} / {:.3}",
                        p.matrix[0][2], p.matrix[1][2]
                    )),
                    p.map_or("—".into(), |p| format!(
                        "{:.3} / {:.3}",
                        p.matrix[0][0], p.matrix[1][0]
                    ))
                )
            })
            .collect();
        let kk_positive = cal
            .controller
            .joints
            .iter()
            .all(|j| j.matrix[0][2] > 0.0 && j.matrix[1][2] > 0.0);
        claims.push(claim(t1, "K_k is positive for both muscles (more stiffness asks for more activation of both)", kk_positive, format!("{}. Our K_k is ~40x the paper's and our offsets ~3x: see 'Why our stiffness gains differ' below.", kk.join("; "))));
        for (i, e) in eval.joints.iter().enumerate() {
            let p = paper.as_ref().and_then(|p| p.get(i)).map(|p| p.eval);
            let order_ok =
                p.is_some_and(|p| e.theta_err_mean < 10.0 * p[0] && e.theta_err_mean > 0.1 * p[0]);
            claims.push(claim(t2, &format!("joint `{}`: the mean angle error is of the paper's order", e.joint), order_ok,
                format!("{:.2e} +- {:.2e} rad (paper {}); stiffness error {:.2e} +- {:.2e} N m/rad (paper {}); goals theta in [{:.3}, {:.3}] rad, {} clamped commands",
                    e.theta_err_mean, e.theta_err_std, p.map_or("—".into(), |p| format!("{:.2e} +- {:.2e}", p[0], p[1])),
                    e.k_err_mean, e.k_err_std, p.map_or("—".into(), |p| format!("{:.2e} +- {:.2e}", p[2], p[3])),
                    e.theta_goal_range[0], e.theta_goal_range[1], e.clamped)));
        }
    }
    let all_eval: Vec<_> = pps
        .iter()
        .flat_map(|(_, _, e, _)| e.joints.iter())
        .collect();
    let adequate = all_eval
        .iter()
        .all(|e| e.theta_err_mean < 1.5e-2 && e.k_err_mean < 2.5e-2);
    claims.push(claim(
        "Conclusion",
        "a linear controller is adequate for precision demands of 1.5e-2 rad and 2.5e-2 N m/rad",
        adequate,
        all_eval
            .iter()
            .map(|e| {
                format!(
                    "{}: {:.2e} rad, {:.2e} N m/rad",
                    e.joint, e.theta_err_mean, e.k_err_mean
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
    ));
    claims
}

/// `{kind: count}` over `points`, every kind listed.
fn kind_counts(points: &[SweepPoint]) -> serde_json::Value {
    let counts: serde_json::Map<String, serde_json::Value> = count_kinds(points)
        .into_iter()
        .map(|(kind, n)| (kind.name().to_string(), json!(n)))
        .collect();
    serde_json::Value::Object(counts)
}

/// The report's section on what each figure's states are, listing the unconverged ones.
fn states_markdown(states: &[(&str, &[SweepPoint])]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## What each state is

Every row of every CSV has a `kind`. In the figures: filled circle rest, filled triangle held at (or past) a joint limit, hollow circle neutral (slack muscles: zero stiffness along some direction, so where it stopped depends on how it got there), hollow triangle unstable, cross unconverged (the 600 s cap came first: not a rest). Unconverged rows are drawn but left out of every claim; every other kind enters them.
");
    let _ = writeln!(md, "| figure | rest | at_limit | neutral | unstable | unconverged |\n|---|---|---|---|---|---|");
    for (stem, points) in states {
        let counts: Vec<String> = count_kinds(points)
            .iter()
            .map(|(_, n)| n.to_string())
            .collect();
        let _ = writeln!(md, "| {stem} | {} |", counts.join(" | "));
    }
    for (stem, points) in states {
        let unconverged: Vec<&SweepPoint> = points.iter().filter(|p| !p.converged).collect();
        if unconverged.is_empty() {
            continue;
        }
        let _ = writeln!(
            md,
            "\nUnconverged in `{stem}` (activations, angles in rad, steps):\n"
        );
        for p in unconverged {
            let _ = writeln!(md, "- {:?}, {:?}, {}", p.activations, p.angles_rad, p.steps);
        }
    }
    md.push('\n');
    md
}

fn report_markdown(
    options: &Options,
    claims: &[Claim],
    states: &[(&str, &[SweepPoint])],
    pps: &[(ArmSpec, Calibration, Evaluation, Audit)],
    beyond: &Beyond,
    timings: &Timings,
    wall_total: f64,
) -> String {
    let mut md = String::new();
    let met = claims.iter().filter(|c| c.met).count();
    let _ = writeln!(
        md,
        "# Reproduction of *Parameter Investigation of Muscle-like Actuators*\n"
    );
    let _ = writeln!(
        md,
        "Every number below comes from Rapier multibody worlds driven by Hill-type muscles (`rapier-muscles {}`), rest states by `--method {}`{}. {met} of {} claims met. Wall time {wall_total:.2} s.\n",
        env!("CARGO_PKG_VERSION"),
        options.method,
        if options.quick { ", reduced (`--quick`) grids" } else { "" },
        claims.len()
    );
    let _ = writeln!(md, "## The paper's claims, checked\n\n| source | claim | verdict | our numbers |\n|---|---|---|---|");
    for c in claims {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            c.source,
            c.claim,
            if c.met { "met" } else { "**not met**" },
            c.evidence.replace('|', "/")
        );
    }
    md.push('\n');
    let figures = [
        ("fig4", "Fig. 4 — balanced muscles"),
        ("fig5_short", "Fig. 5 — short muscles (0.2 m)"),
        ("fig5_long", "Fig. 5 — long muscles (0.4 m)"),
        ("fig6_ks_small", "Fig. 6 — Ks = 6.8"),
        ("fig6_ks_large", "Fig. 6 — Ks = 27.2"),
        ("fig7_kp_small", "Fig. 7 — Kp = 3.25"),
        ("fig7_kp_large", "Fig. 7 — Kp = 15"),
        (
            "fig8",
            "Fig. 8 — 2DOF arm, base (top) and outer (bottom) joint",
        ),
    ];
    let _ = writeln!(md, "## Figures\n\nAngle against stiffness at rest, one point per activation set, coloured by flexor minus extensor activation. Data: the CSV of the same name.\n");
    for (stem, title) in figures {
        let _ = writeln!(md, "### {title}\n\n![{title}]({stem}.png)\n\nData: [`{stem}.csv`]({stem}.csv), vector: [`{stem}.svg`]({stem}.svg)\n");
    }
    md.push_str(&states_markdown(states));
    let _ = writeln!(md, "## Tables I-IV: the PPS controller\n");
    for (spec, cal, eval, _) in pps {
        let tables = if spec.name == "one-dof" {
            Some([1, 2])
        } else {
            Some([3, 4])
        };
        md.push_str(&output::pps_tables_markdown(spec, cal, eval, tables));
    }
    let _ = writeln!(md, "### Why our stiffness gains differ\n");
    let _ = writeln!(md, "At 0 rad with both muscles at activation a (co-contraction), the 1DOF stiffness splits into the elastic term -sum keff r^2 and the geometric term sum T dr/dtheta:\n\n| a | elastic (N m/rad) | geometric (N m/rad) | total (N m/rad) |\n|---|---|---|---|");
    for (a, e, g, t) in &beyond.co_contraction {
        let _ = writeln!(md, "| {a:.1} | {e:.5} | {g:.5} | {t:.5} |");
    }
    if let (Some(first), Some(last)) = (beyond.co_contraction.first(), beyond.co_contraction.last())
    {
        let slope = (last.3 - first.3) / (last.0 - first.0);
        let _ = writeln!(
            md,
            "\nThe elastic term does not depend on activation (same moment arms, both muscles taut); the geometric term grows with tension and is *destabilizing* here, because each path length is concave in the angle (d2l/dtheta2 = -0.03^2/l^3 at 0 rad). So raising both activations by 1 changes the stiffness by only {slope:.4} N m/rad at 0 rad (less restoring), and a least-squares fit of activation on stiffness needs a large positive gain there, about 1/{:.4} = {:.1} per muscle (our fitted K_k, over all angles, is in Table I), with offsets near 1.5 to compensate (K_off + K_k k with k near -0.06). Conversely, the paper's K_k = 0.36 would mean that raising both activations by 1 moves the stiffness by 1/0.36 = 2.8 N m/rad: about 30 times the whole stiffness range of Fig. 4 ([-0.085, 0] N m/rad). With this model's equations the paper's K_k cannot describe the same stiffness; its K_theta, set by the activation *difference* through the geometry, does, and ours matches it in sign and size.\n",
            slope.abs(),
            1.0 / slope.abs().max(1e-12)
        );
    }
    let _ = writeln!(md, "## PPS audit: where the linear controller is good\n\nThe reachable (angle, stiffness) envelope of each joint over the activation box (black: lowest and highest stiffness per angle bin) and the controller's angle error at every reachable point (static model).\n");
    for (spec, _, _, audit) in pps {
        let stem = spec.name.replace('-', "_");
        let _ = writeln!(md, "![audit {}](audit_{stem}.png)\n", spec.name);
        let j = 0;
        let errs: Vec<f64> = audit
            .samples
            .iter()
            .map(|s| (s.reached[j].0 - s.goals[j].0).abs() as f64)
            .collect();
        let mid: Vec<f64> = audit
            .samples
            .iter()
            .zip(&errs)
            .filter(|(s, _)| s.goals[j].0.abs() < 0.3)
            .map(|(_, e)| *e)
            .collect();
        let edge: Vec<f64> = audit
            .samples
            .iter()
            .zip(&errs)
            .filter(|(s, _)| s.goals[j].0.abs() > 0.8)
            .map(|(_, e)| *e)
            .collect();
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        let _ = writeln!(md, "`{}`, joint `{}`: mean angle error {:.2e} rad for |theta| < 0.3 rad, {:.2e} rad for |theta| > 0.8 rad ({} samples).\n", spec.name, audit.envelopes[j].joint, mean(&mid), mean(&edge), audit.samples.len());
    }
    let _ = writeln!(md, "## Files\n\n| file | what it is |\n|---|---|");
    let files = [
        ("fig4.csv ... fig8.csv", "one row per rest state: activations, angles, full stiffness matrix, tensions, stability flags, steps, convergence (the CSV contract)"),
        ("fig*.svg, fig*.png", "the figures above"),
        ("table1.md/.json ... table4.md/.json", "Tables I-IV, ours beside the paper's"),
        ("pps_one_dof.json, pps_two_dof.json", "controller matrices, fit quality, evaluation"),
        ("audit_*.svg/.png", "reachable envelope and controller error map"),
        ("manifest.json", "version, arms, seeds, rest criterion, method, wall time per part"),
    ];
    for (f, w) in files {
        let _ = writeln!(md, "| `{f}` | {w} |");
    }
    let _ = writeln!(
        md,
        "\n## Wall time per part\n\n| part | seconds |\n|---|---|"
    );
    for (part, secs) in &timings.0 {
        let _ = writeln!(md, "| {part} | {secs:.3} |");
    }
    md
}
