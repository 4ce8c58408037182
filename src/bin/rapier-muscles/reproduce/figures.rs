//! The paper's figures: the parameter variants of the 1DOF arm, their sweeps' scatter plots, the
//! PPS audit plot, and the measurements beyond the paper that the claims cite.

use crate::output::OutputDir;
use crate::plot::{write_figure, Panel};
use anyhow::Result;
use rapier_muscles::analysis::inverse::Audit;
use rapier_muscles::analysis::{
    run_sweep, scan_equilibria, solve_equilibrium, RestState, SolverSettings, Stability,
    SweepSettings,
};
use rapier_muscles::arm::{preset, ArmSpec, MuscleParam, Rig};
use rapier_muscles::math::Real;

/// One of the paper's one-dof figures: a parameter variant of the baseline arm.
pub struct FigureSpec {
    pub stem: &'static str,
    pub title: &'static str,
    pub overrides: Vec<(MuscleParam, Real)>,
}

pub fn one_dof_figures() -> Vec<FigureSpec> {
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

pub struct Figure {
    pub stem: &'static str,
    pub spec: ArmSpec,
    pub points: Vec<RestState>,
}

pub fn scatter_panel(
    title: &str,
    points: &[RestState],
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
        kinds: points.iter().map(|p| p.joint_kind(joint)).collect(),
        lines: Vec::new(),
        colour_label: "flexor - extensor activation (N)".into(),
        colour_scale: (-1.0, 1.0),
    }
}

/// The lowest and highest angle of `joint` over `points`, rad.
pub fn range(points: &[RestState], joint: usize) -> (Real, Real) {
    points.iter().fold((Real::MAX, Real::MIN), |(lo, hi), p| {
        (lo.min(p.angles_rad[joint]), hi.max(p.angles_rad[joint]))
    })
}

/// The diagonal stiffness of `joint`, N m/rad.
pub fn k_of(p: &RestState, joint: usize) -> Real {
    p.stiffness.matrix[joint][joint]
}

pub fn write_audit_plot(out: &OutputDir, stem: &str, spec: &ArmSpec, audit: &Audit) -> Result<()> {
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
                colour_label: "|angle error| (rad)".into(),
                colour_scale: (0.0, max_err),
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
pub struct Beyond {
    /// Per figure stem: (grid points with an unstable equilibrium between the limits, grid
    /// points with one at exactly +-pi/2, grid points).
    pub unstable_equilibria: Vec<(String, usize, usize, usize)>,
    /// Short muscles with Coulomb joint friction: (friction N m, rest states with k > 0, points).
    pub friction: Vec<(Real, usize, usize)>,
    /// `(activation, elastic, geometric, total)` at 0 rad for co-contraction a = a_f = a_e.
    pub co_contraction: Vec<(Real, Real, Real, Real)>,
}

pub fn beyond_the_paper(figures: &[Figure]) -> Result<Beyond> {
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
                |e: &&rapier_muscles::analysis::RestState| e.stability == Stability::Unstable;
            let on_limit = |e: &&rapier_muscles::analysis::RestState| {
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

impl Beyond {
    /// What the scan of the joint range found for figure `stem`, and what friction does.
    /// What the scan of the whole joint range found for `stem`: unstable equilibria at the
    /// limits and between them.
    pub fn unstable_scan_text(&self, stem: &str) -> String {
        let (interior, at_limits, n) = self
            .unstable_equilibria
            .iter()
            .find(|u| u.0 == stem)
            .map_or((0, 0, 0), |u| (u.1, u.2, u.3));
        format!(
            "a scan of the whole joint range finds unstable equilibria for {at_limits} of {n} activation pairs at exactly +-pi/2 and for {interior} between the limits; from the 0 rad start the arm rests at a stable equilibrium or against a limit"
        )
    }

    /// [`Self::unstable_scan_text`] and what joint friction does to the short muscles' rests.
    pub fn unstable_text(&self, stem: &str) -> String {
        let (interior, at_limits, n) = self
            .unstable_equilibria
            .iter()
            .find(|u| u.0 == stem)
            .map_or((0, 0, 0), |u| (u.1, u.2, u.3));
        let friction = self
            .friction
            .iter()
            .map(|(f, pos, n)| format!("with {f} N m Coulomb joint friction {pos} of {n} short-muscle rests have k > 0"))
            .collect::<Vec<_>>()
            .join("; ");
        format!(
            "a scan of the whole joint range finds unstable equilibria for {at_limits} of {n} activation pairs at exactly +-pi/2 (both muscle lines pass through the hinge there) and for {interior} between the limits; from the 0 rad start the arm rests at a stable equilibrium or against a limit ({friction})"
        )
    }
}
