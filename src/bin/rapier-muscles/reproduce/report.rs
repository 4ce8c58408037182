//! `report.md` and the table files, written from the claim and table records by pure functions.

use super::claims::{Claim, Test};
use super::figures::Beyond;
use super::methods::MethodCheck;
use super::pps::{PpsTables, Spread};
use super::verdicts;
use rapier_muscles::analysis::inverse::Audit;
use rapier_muscles::analysis::{count_kinds, RestMethod, RestState};
use rapier_muscles::arm::ArmSpec;
use std::fmt::Write as _;

/// The report's section on the two methods: per figure, how many rows differ in kind, and each
/// such row with its reason.
pub fn methods_markdown(checks: &[MethodCheck], method: RestMethod) -> String {
    let other = match method {
        RestMethod::Simulate => RestMethod::Static,
        RestMethod::Static => RestMethod::Simulate,
    };
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Simulation and static solver

Every figure grid was also run with `--method {other}`; the kinds of its states against this run's:

| figure | rows | same kind | differing |
|---|---|---|---|"
    );
    for c in checks {
        let differing = c.differing.len();
        let _ = writeln!(
            md,
            "| {} | {} | {} | {differing} |",
            c.stem,
            c.rows,
            c.rows - differing
        );
    }
    for c in checks.iter().filter(|c| !c.differing.is_empty()) {
        let _ = writeln!(
            md,
            "
Differing in `{}` (activations; simulated kind and angles; solved kind and angles, rad; why):
",
            c.stem
        );
        for (simulated, solved, why) in &c.differing {
            let _ = writeln!(
                md,
                "- {:?}: {} at {:?}; {} at {:?}: {why}",
                simulated.activations,
                simulated.kind(),
                simulated.angles_rad,
                solved.kind(),
                solved.angles_rad
            );
        }
    }
    md.push('\n');
    md
}

/// The report's section on what each figure's states are, listing the unconverged ones.
pub fn states_markdown(states: &[(&str, &[RestState])]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## What each state is

Every row of every CSV has a `kind`. In the figures: filled circle rest, filled triangle held at (or past) a joint limit, hollow circle neutral (slack muscles: zero stiffness along some direction, so where it stopped depends on how it got there), bold hollow circle marginal (taut muscles but zero linear stiffness along some direction: held by higher-order torques, if at all), hollow triangle unstable, cross unconverged (the 600 s cap came first: not a rest). Each panel of Fig. 8 draws its own joint's kind (a state neutral through its slack outer joint is an ordinary rest on the base panel); the legend beside each chart counts the points of each kind and those drawn on top of others, and the colour bar is ticked in the colour's own unit. Unconverged rows are drawn but left out of every claim; every other kind enters them.
");
    let _ = writeln!(md, "| figure | rest | at_limit | neutral | marginal | unstable | unconverged |\n|---|---|---|---|---|---|---|");
    for (stem, points) in states {
        let counts: Vec<String> = count_kinds(points)
            .iter()
            .map(|(_, n)| n.to_string())
            .collect();
        let _ = writeln!(md, "| {stem} | {} |", counts.join(" | "));
    }
    for (stem, points) in states {
        let unconverged: Vec<&RestState> = points.iter().filter(|p| !p.converged).collect();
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

/// What the report is written from.
pub struct ReportInputs<'a> {
    pub method: RestMethod,
    pub quick: bool,
    pub claims: &'a [Claim],
    pub states: &'a [(&'a str, &'a [RestState])],
    pub methods: &'a [MethodCheck],
    pub pps: &'a [PpsTables],
    pub audits: &'a [(ArmSpec, Audit)],
    pub beyond: &'a Beyond,
    pub timings: &'a [(String, f64)],
    pub wall_total_secs: f64,
}

/// `report.md`.
#[must_use]
pub fn report_markdown(inputs: &ReportInputs<'_>) -> String {
    let ReportInputs {
        method,
        quick,
        claims,
        states,
        methods,
        pps,
        audits,
        beyond,
        timings,
        wall_total_secs: wall_total,
    } = *inputs;
    let mut md = String::new();
    let met = claims.iter().filter(|c| c.met).count();
    let _ = writeln!(
        md,
        "# Reproduction of *Parameter Investigation of Muscle-like Actuators*\n"
    );
    let _ = writeln!(
        md,
        "Every number below comes from Rapier multibody worlds driven by Hill-type muscles (`rapier-muscles {}`, commit {}, {} build), rest states by `--method {}`{}. {met} of {} claims met. Wall time {wall_total:.2} s.\n",
        env!("CARGO_PKG_VERSION"),
        env!("RAPIER_MUSCLES_GIT_COMMIT"),
        env!("RAPIER_MUSCLES_BUILD_PROFILE"),
        method,
        if quick { ", reduced (`--quick`) grids" } else { "" },
        claims.len()
    );
    md.push_str(&verdicts::summary_markdown(claims));
    md.push_str(&claims_markdown(claims));
    md.push('\n');
    md.push_str(&verdicts::differences_markdown(claims, beyond));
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
    md.push_str(&methods_markdown(methods, method));
    let _ = writeln!(md, "## Tables I-IV: the PPS controller\n");
    if let Some(first) = pps.first() {
        let _ = writeln!(md, "Each number is the median over {} calibration seeds ({:?}, listed in `manifest.json`), with the range over the seeds in brackets; the verdicts above use the medians.\n", first.seeds.len(), first.seeds);
    }
    for tables in pps {
        let (params, perf) = pps_markdown(tables);
        md.push_str(&params);
        md.push_str(&perf);
    }
    let _ = writeln!(md, "### Why our stiffness gains differ\n");
    let _ = writeln!(md, "At 0 rad with both muscles at activation a (co-contraction), the 1DOF stiffness splits into the elastic term -sum keff r^2 and the geometric term sum T dr/dtheta:\n\n| a | elastic (N m/rad) | geometric (N m/rad) | total (N m/rad) |\n|---|---|---|---|");
    for (a, e, g, t) in &beyond.co_contraction {
        let _ = writeln!(md, "| {a:.1} | {e:.5} | {g:.5} | {t:.5} |");
    }
    if let (Some(first), Some(last)) = (beyond.co_contraction.first(), beyond.co_contraction.last())
    {
        let slope = (last.3 - first.3) / (last.0 - first.0);
        // Fig. 4's whole stiffness range and the paper's first K_k, for the comparison.
        let fig4 = states
            .iter()
            .find(|(stem, _)| *stem == "fig4")
            .map_or(&[][..], |s| s.1);
        let ks = fig4.iter().map(|p| p.stiffness.matrix[0][0] as f64);
        let (k_lo, k_hi) = (
            ks.clone().fold(f64::INFINITY, f64::min),
            ks.fold(f64::NEG_INFINITY, f64::max),
        );
        let paper_kk = pps
            .first()
            .and_then(|t| t.params.first())
            .and_then(|r| r.paper)
            .map(|p| p[2]);
        let _ = writeln!(
            md,
            "\nThe elastic term does not depend on activation (same moment arms, both muscles taut); the geometric term grows with tension and is *destabilizing* here, because each path length is concave in the angle. So raising both activations by 1 changes the stiffness by only {slope:.4} N m/rad at 0 rad (less restoring), and a least-squares fit of activation on stiffness needs a large positive gain there, about 1/{:.4} = {:.1} per muscle (our fitted K_k, over all angles, is in Table I).",
            slope.abs(),
            1.0 / slope.abs().max(1e-12)
        );
        if let Some(paper_kk) = paper_kk {
            let _ = writeln!(
                md,
                "Conversely, the paper's K_k = {paper_kk} would mean that raising both activations by 1 moves the stiffness by 1/{paper_kk} = {:.2} N m/rad: {:.0} times the whole stiffness range of Fig. 4 ([{k_lo:.4}, {k_hi:.4}] N m/rad). With this model's equations the paper's K_k cannot describe the same stiffness; its K_theta, set by the activation *difference* through the geometry, does (its claims above say how closely).\n",
                1.0 / paper_kk,
                1.0 / paper_kk / (k_hi - k_lo)
            );
        }
    }
    let _ = writeln!(md, "## PPS audit: where the linear controller is good\n\nThe reachable (angle, stiffness) envelope of each joint over the activation box (black: lowest and highest stiffness per angle bin) and the controller's angle error at every reachable point (static model).\n");
    for (spec, audit) in audits {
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
        ("table1.md/.json ... table4.md/.json", "Tables I-IV, ours (median and range over the seeds) beside the paper's"),
        ("pps_one_dof.json, pps_two_dof.json", "per seed: controller matrices, fit quality, evaluation"),
        ("claims.json", "every claim as a record: quantity, ours, test, the paper's value, verdict"),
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
    for (part, secs) in timings {
        let _ = writeln!(md, "| {part} | {secs:.3} |");
    }
    md
}

/// The claims table: each claim's quantity, our value, its test and the verdict.
#[must_use]
pub fn claims_markdown(claims: &[Claim]) -> String {
    let mut md = String::from("## The paper's claims, checked\n\n");
    let _ = writeln!(md, "A claim is met when its quantity passes its test; \"same order\" means the same sign and within {}x of the paper's value, either way.\n", super::claims::SAME_ORDER_FACTOR);
    md.push_str("| source | claim | quantity | ours | test | ours / paper | verdict | over fewer rows | context |\n|---|---|---|---|---|---|---|---|---|\n");
    let verdict = |met: bool| if met { "met" } else { "**not met**" };
    for c in claims {
        let fewer = c.alternative.as_ref().map_or("—".to_string(), |a| {
            format!("{}: {} ({})", a.rows, number(a.ours), verdict(a.met))
        });
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {fewer} | {} |",
            c.source,
            c.text,
            c.quantity,
            number(c.ours),
            test_text(c.test),
            c.ratio_to_paper.map_or("—".into(), |r| format!("{r:.2}")),
            verdict(c.met),
            c.context.replace('|', "/")
        );
    }
    md.push('\n');
    md
}

pub(super) fn test_text(test: Test) -> String {
    match test {
        Test::SameOrderEverySeed { paper, .. } => {
            format!("same order as {}, every seed", number(paper))
        }
        Test::Below { bound } => format!("< {}", number(bound)),
        Test::Above { bound } => format!("> {}", number(bound)),
        Test::Equals { value } => format!("= {}", number(value)),
    }
}

/// A number in the tables: 3 decimals in [0.01, 1000), else 2-digit scientific; never "-0".
pub(super) fn number(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.is_nan() {
        "—".into()
    } else if v.abs() >= 1e-2 && v.abs() < 1e3 {
        format!("{v:.3}")
    } else {
        format!("{v:.2e}")
    }
}

/// A count in the tables: whole numbers as such (a median of two may end in .5).
fn count(v: f64) -> String {
    if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.1}")
    }
}

/// A number over the seeds: the median and the range, or the number alone if all agree.
fn spread(s: &Spread) -> String {
    spread_with(s, number)
}

fn spread_with(s: &Spread, format: fn(f64) -> String) -> String {
    if s.min == s.max {
        return format(s.median);
    }
    format!(
        "{} [{}, {}]",
        format(s.median),
        format(s.min),
        format(s.max)
    )
}

/// "**Table I** — text" (or just the bold text for a table the paper does not number).
fn title(n: usize, text: &str) -> String {
    match ["", "I", "II", "III", "IV", "V"].get(n) {
        Some(roman) if n > 0 => format!("**Table {roman}** — {text}\n\n"),
        _ => format!("**{text}**\n\n"),
    }
}

/// How the tables' numbers were got: one seed, or the median and range over several.
fn over_seeds(t: &PpsTables) -> String {
    match t.seeds.as_slice() {
        [seed] => format!("seed {seed}"),
        seeds => format!("median [range] over {} seeds", seeds.len()),
    }
}

/// Tables I/III (controller coefficients) and II/IV (errors) of one arm, ours beside the
/// paper's.
#[must_use]
pub fn pps_markdown(t: &PpsTables) -> (String, String) {
    let mut params = title(
        t.tables[0],
        &format!(
            "PPS controller parameters, arm `{}` ({} calibrations; {})",
            t.arm,
            t.calibrations,
            over_seeds(t)
        ),
    );
    params.push_str("| muscle | K_off (ours) | K_theta (ours) | K_k (ours) | K_off (paper) | K_theta (paper) | K_k (paper) | R^2 |\n|---|---|---|---|---|---|---|---|\n");
    for row in &t.params {
        let paper = |i: usize| row.paper.map_or("—".into(), |p| number(p[i]));
        let _ = writeln!(
            params,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            row.muscle,
            spread(&row.ours[0]),
            spread(&row.ours[1]),
            spread(&row.ours[2]),
            paper(0),
            paper(1),
            paper(2),
            spread(&row.r2)
        );
    }
    params.push('\n');
    let mut perf = title(
        t.tables[1],
        &format!(
            "PPS performance for {} targets, arm `{}` ({})",
            t.targets,
            t.arm,
            over_seeds(t)
        ),
    );
    perf.push_str("| parameter | avg. err. (ours) | std. dev. (ours) | avg. err. (paper) | std. dev. (paper) | goal range (ours) | clamped commands |\n|---|---|---|---|---|---|---|\n");
    for row in &t.perf {
        let paper = |i: usize| row.paper.map_or("—".into(), |p| number(p[i]));
        let _ = writeln!(
            perf,
            "| theta_{} (rad) | {} | {} | {} | {} | [{}, {}] | {} |",
            row.joint,
            spread(&row.theta_err),
            spread(&row.theta_std),
            paper(0),
            paper(1),
            number(row.theta_goal_range[0]),
            number(row.theta_goal_range[1]),
            spread_with(&row.clamped, count)
        );
        let _ = writeln!(
            perf,
            "| k_{} (N m/rad) | {} | {} | {} | {} | [{}, {}] | |",
            row.joint,
            spread(&row.k_err),
            spread(&row.k_std),
            paper(2),
            paper(3),
            number(row.k_goal_range[0]),
            number(row.k_goal_range[1])
        );
    }
    perf.push('\n');
    (params, perf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reproduce::pps::{ParamRow, PerfRow};

    fn tables(values: &[f64]) -> PpsTables {
        let s = Spread::of(values.iter().copied());
        PpsTables {
            arm: "one-dof".into(),
            tables: [0, 0],
            seeds: (1..=values.len() as u64).collect(),
            calibrations: 100,
            targets: 20,
            params: vec![ParamRow {
                joint: "base".into(),
                muscle: "flexor".into(),
                role: "flexor",
                ours: [s, s, s],
                paper: None,
                r2: s,
            }],
            perf: vec![PerfRow {
                joint: "base".into(),
                theta_err: s,
                theta_std: s,
                k_err: s,
                k_std: s,
                clamped: s,
                theta_goal_range: [-0.5, 0.5],
                k_goal_range: [-2.0, -1.0],
                paper: None,
            }],
        }
    }

    #[test]
    fn one_seed_gives_plain_numbers_and_several_give_median_and_range() {
        let (params, perf) = pps_markdown(&tables(&[2.0]));
        assert!(
            params.starts_with(
                "**PPS controller parameters, arm `one-dof` (100 calibrations; seed 1)**"
            ),
            "{params}"
        );
        assert!(
            params.contains("| flexor | 2.000 | 2.000 | 2.000 | — | — | — | 2.000 |"),
            "{params}"
        );
        assert!(
            perf.contains("| theta_base (rad) | 2.000 | 2.000 | — | — | [-0.500, 0.500] | 2 |"),
            "{perf}"
        );
        let (params, perf) = pps_markdown(&tables(&[1.0, 2.0, 4.0]));
        assert!(params.contains("median [range] over 3 seeds"), "{params}");
        assert!(
            params.contains("| flexor | 2.000 [1.000, 4.000] |"),
            "{params}"
        );
        assert!(perf.contains("| 2 [1, 4] |"), "{perf}");
    }

    #[test]
    fn a_numbered_table_has_its_roman_number() {
        let mut t = tables(&[2.0]);
        t.tables = [3, 4];
        let (params, perf) = pps_markdown(&t);
        assert!(
            params.starts_with("**Table III** — PPS controller parameters"),
            "{params}"
        );
        assert!(perf.starts_with("**Table IV** — PPS performance"), "{perf}");
    }
}
