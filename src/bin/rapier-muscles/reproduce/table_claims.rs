//! The claims on Tables I-IV: every gain, mean and standard deviation against the paper's in
//! every seed, Sec. IV's statements comparing them, the goal range, and the conclusion.

use super::claims::{Claim, Test};
use super::pps::{PpsTables, Spread};
use serde::Serialize;

/// Table II's goal range: angles and stiffnesses the paper's 30 goals were drawn from.
pub const PAPER_GOAL_RANGE: [[f64; 2]; 2] = [[-0.662, 0.625], [-9.08e-2, -4.23e-2]];

/// A goal of the paper's range checked against our arm by the exact inverse.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PaperGoal {
    /// `(angle rad, stiffness N m/rad)`.
    pub goal: (f64, f64),
    /// The nearest point our arm reaches, in the inverse's metric.
    pub nearest: (f64, f64),
    pub reachable: bool,
}

/// Whether the paper's goal range lies within what our 1DOF arm reaches: each of its four ends
/// (lowest and highest angle, lowest and highest stiffness) against our envelope's.
pub(super) fn goal_range(goals: &[PaperGoal], envelope: [[f64; 2]; 2]) -> Claim {
    let [[theta_lo, theta_hi], [k_lo, k_hi]] = PAPER_GOAL_RANGE;
    let [[ours_theta_lo, ours_theta_hi], [ours_k_lo, ours_k_hi]] = envelope;
    let beyond = [
        ours_theta_lo - theta_lo,
        theta_hi - ours_theta_hi,
        ours_k_lo - k_lo,
        k_hi - ours_k_hi,
    ];
    let at_zero: Vec<String> = goals
        .iter()
        .map(|g| {
            let verdict = if g.reachable {
                "reachable".to_string()
            } else {
                format!(
                    "unreachable, nearest ({:.3}, {:.4})",
                    g.nearest.0, g.nearest.1
                )
            };
            format!("({:.3}, {:.4}) {verdict}", g.goal.0, g.goal.1)
        })
        .collect();
    Claim::new(
        "Table II",
        "the tests were kept within [-0.662, 0.625] rad and [-9.08e-2, -4.23e-2] N m/rad (a range the 1DOF arm reaches)",
        "ends of the paper's goal range beyond our 1DOF arm's (of lowest/highest angle and stiffness)",
        beyond.iter().filter(|&&b| b > 0.0).count() as f64,
        Test::Equals { value: 0.0 },
        format!(
            "ours: [{ours_theta_lo:.3}, {ours_theta_hi:.3}] rad, [{ours_k_lo:.4}, {ours_k_hi:.4}] N m/rad; at 0 rad by the exact inverse: {}",
            at_zero.join("; ")
        ),
    )
}

/// Tables I-IV: signs and sizes of the gains, and the errors, by their medians over the seeds.
pub(super) fn pps_tables(t: &PpsTables) -> Vec<Claim> {
    let (params, perf) = t.table_names();
    let mut claims = Vec::new();
    for row in &t.params {
        let [_, theta, kk] = row.ours.each_ref().map(|s| s.median);
        let is_flexor = row.role == "flexor";
        let sign = if is_flexor {
            Test::Above { bound: 0.0 }
        } else {
            Test::Below { bound: 0.0 }
        };
        let over_seeds = |c: usize| {
            format!(
                "median over {} seeds, range [{:.3}, {:.3}]",
                t.seeds.len(),
                row.ours[c].min,
                row.ours[c].max
            )
        };
        let sign_text = if is_flexor { "positive" } else { "negative" };
        claims.push(Claim::new(
            params,
            &format!(
                "K_theta of the {} `{}` is {sign_text}",
                row.role, row.muscle
            ),
            "K_theta (N/rad)",
            theta,
            sign,
            over_seeds(1),
        ));
        if let Some(paper) = row.paper {
            let names = ["K_off", "K_theta", "K_k"];
            let units = ["N", "N/rad", "N per N m/rad"];
            for c in 0..3 {
                claims.push(Claim::new(
                    params,
                    &format!("`{}`: {} as in the paper", row.muscle, names[c]),
                    &format!("{} ({})", names[c], units[c]),
                    row.ours[c].median,
                    every_seed(paper[c], &row.ours[c]),
                    over_seeds(c),
                ));
            }
        }
        claims.push(Claim::new(
            params,
            &format!(
                "K_k of `{}` is positive (more stiffness asks for more activation)",
                row.muscle
            ),
            "K_k (N per N m/rad)",
            kk,
            Test::Above { bound: 0.0 },
            over_seeds(2),
        ));
    }
    for row in &t.perf {
        let Some(paper) = row.paper else { continue };
        let seeds = |s: &Spread| {
            format!(
                "median over {} seeds, range [{:.2e}, {:.2e}]",
                t.seeds.len(),
                s.min,
                s.max
            )
        };
        let measured = [
            (
                "mean",
                "angle",
                "|theta - theta_goal|",
                "rad",
                &row.theta_err,
                paper[0],
            ),
            (
                "standard deviation",
                "angle",
                "|theta - theta_goal|",
                "rad",
                &row.theta_std,
                paper[1],
            ),
            (
                "mean",
                "stiffness",
                "|k - k_goal|",
                "N m/rad",
                &row.k_err,
                paper[2],
            ),
            (
                "standard deviation",
                "stiffness",
                "|k - k_goal|",
                "N m/rad",
                &row.k_std,
                paper[3],
            ),
        ];
        for (statistic, what, error, unit, ours, paper) in measured {
            claims.push(Claim::new(
                perf,
                &format!("joint `{}`: the {statistic} of the {what} error", row.joint),
                &format!("{statistic} of {error} ({unit})"),
                ours.median,
                every_seed(paper, ours),
                seeds(ours),
            ));
        }
    }
    claims
}

/// Sec. IV's statements on Tables I-IV: flexor and extensor gains mirror each other, base and
/// outer gains differ, and how the 2DOF errors compare with the 1DOF ones and each other.
pub(super) fn symmetry_and_joints(pps: &[PpsTables]) -> Vec<Claim> {
    let mut claims = Vec::new();
    let names = ["K_off", "K_theta", "K_k"];
    for t in pps {
        let (params, _) = t.table_names();
        // Mirror: K_off and K_k equal, K_theta opposite, within the seeds' own spread.
        let mut worst: f64 = 0.0;
        let mut spread: f64 = 0.0;
        for pair in t.params.chunks(2) {
            if let [flexor, extensor] = pair {
                for c in 0..3 {
                    let sign = if c == 1 { -1.0 } else { 1.0 };
                    worst =
                        worst.max((flexor.ours[c].median - sign * extensor.ours[c].median).abs());
                    spread = spread.max(flexor.ours[c].max - flexor.ours[c].min);
                }
            }
        }
        claims.push(Claim::new(
            params,
            "the parameters are symmetric: flexor and extensor share K_off and K_k, and their K_theta are opposite",
            "largest flexor-extensor asymmetry of a gain's median, over the largest spread of a gain over the seeds",
            worst / spread,
            Test::Below { bound: 1.0 },
            format!("asymmetry {worst:.4} against seed spread {spread:.4} (gain units)"),
        ));
    }
    let Some(two) = pps.iter().find(|t| t.perf.len() == 2) else {
        return claims;
    };
    let one = pps.iter().find(|t| t.perf.len() == 1);
    let (params, perf) = two.table_names();
    if let [base_flexor, _, outer_flexor, _] = two.params.as_slice() {
        let differences: Vec<f64> = (0..3)
            .map(|c| {
                let (b, o) = (base_flexor.ours[c].median, outer_flexor.ours[c].median);
                (b - o).abs() / b.abs().max(o.abs())
            })
            .collect();
        let largest = differences.iter().copied().fold(0.0, f64::max);
        claims.push(Claim::new(
            params,
            "the parameters of the base and the outer joint differ a lot",
            "largest relative difference of a base and an outer flexor gain",
            largest,
            Test::Above { bound: 0.5 },
            format!(
                "{}; the paper's: K_off 0.622 vs 0.271, K_theta 0.591 vs 0.610, K_k 1.597 vs -2.893",
                names
                    .iter()
                    .zip(&differences)
                    .map(|(n, d)| format!("{n} {d:.3}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    let ratio = |a: &Spread, b: &Spread| a.median / b.median;
    let mut compare = |text: &str, quantity: &str, value: f64, test: Test| {
        claims.push(Claim::new(
            perf,
            text,
            quantity,
            value,
            test,
            "medians over the seeds".into(),
        ));
    };
    if let ([base, outer], Some(one)) = (two.perf.as_slice(), one.and_then(|o| o.perf.first())) {
        let (below, above) = (Test::Below { bound: 1.0 }, Test::Above { bound: 1.0 });
        let statements = [
            (
                "the 2DOF base joint's errors are a little smaller than the 1DOF arm's",
                "mean angle error, 2DOF base over 1DOF",
                ratio(&base.theta_err, &one.theta_err),
                below,
            ),
            (
                "the 2DOF base joint's errors have lower standard deviations than the 1DOF arm's",
                "standard deviation of the angle error, 2DOF base over 1DOF",
                ratio(&base.theta_std, &one.theta_std),
                below,
            ),
            (
                "the outer joint's mean angle error is smaller than the base joint's",
                "mean angle error, outer over base",
                ratio(&outer.theta_err, &base.theta_err),
                below,
            ),
            (
                "the outer joint's angle error has a significantly larger standard deviation",
                "standard deviation of the angle error, outer over base",
                ratio(&outer.theta_std, &base.theta_std),
                above,
            ),
            (
                "the outer joint's mean stiffness error is worse than the base joint's",
                "mean stiffness error, outer over base",
                ratio(&outer.k_err, &base.k_err),
                above,
            ),
            (
                "the outer joint's stiffness error has a higher standard deviation",
                "standard deviation of the stiffness error, outer over base",
                ratio(&outer.k_std, &base.k_std),
                above,
            ),
        ];
        for (text, quantity, value, test) in statements {
            compare(text, quantity, value, test);
        }
    }
    claims
}

/// The paper's value against our median, with every seed held to it too.
fn every_seed(paper: f64, ours: &Spread) -> Test {
    Test::SameOrderEverySeed {
        paper,
        lowest: ours.min,
        highest: ours.max,
    }
}

pub(super) fn conclusion(pps: &[PpsTables]) -> Vec<Claim> {
    let rows = || {
        pps.iter()
            .flat_map(|t| t.perf.iter().map(move |r| (t.arm.as_str(), r)))
    };
    let worst_theta = rows()
        .map(|(_, r)| r.theta_err.median)
        .fold(f64::NAN, f64::max);
    let worst_k = rows().map(|(_, r)| r.k_err.median).fold(f64::NAN, f64::max);
    let each = rows()
        .map(|(arm, r)| {
            format!(
                "{arm} {}: {:.2e} rad, {:.2e} N m/rad",
                r.joint, r.theta_err.median, r.k_err.median
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    vec![
        Claim::new(
            "Conclusion",
            "a linear controller is adequate for angle precision demands of 1.5e-2 rad",
            "largest median mean angle error over the joints (rad)",
            worst_theta,
            Test::Below { bound: 1.5e-2 },
            each.clone(),
        ),
        Claim::new(
            "Conclusion",
            "a linear controller is adequate for stiffness precision demands of 2.5e-2 N m/rad",
            "largest median mean stiffness error over the joints (N m/rad)",
            worst_k,
            Test::Below { bound: 2.5e-2 },
            each,
        ),
    ]
}
