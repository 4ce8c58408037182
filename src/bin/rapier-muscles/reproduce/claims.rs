//! The paper's claims as data: each is a quantity computed from the results, the test that
//! quantity must pass, and the verdict that follows from the two. Nothing here writes text for
//! a verdict; `report` renders the records.

use super::figures::{k_of, range, Beyond, Figure};
use super::pps::PpsTables;
use super::table_claims::{self, PaperGoal};
use rapier_muscles::analysis::{RestKind, RestState};
use rapier_muscles::math::Real;
use serde::Serialize;

/// "Of the paper's order": the same sign and within this factor of the paper's value, either
/// way.
pub const SAME_ORDER_FACTOR: f64 = 2.0;

/// What a claim's quantity must satisfy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "test", rename_all = "snake_case")]
pub enum Test {
    /// A median over seeds of the paper's order, and so is every seed (`lowest` to `highest`):
    /// the verdict holds for each calibration, not only for the middle one.
    SameOrderEverySeed {
        paper: f64,
        lowest: f64,
        highest: f64,
    },
    /// Strictly below `bound`.
    Below { bound: f64 },
    /// Strictly above `bound`.
    Above { bound: f64 },
    /// Exactly `value`.
    Equals { value: f64 },
}

impl Test {
    /// Whether `ours` passes (a NaN passes nothing).
    #[must_use]
    pub fn passes(self, ours: f64) -> bool {
        match self {
            Test::SameOrderEverySeed {
                paper,
                lowest,
                highest,
            } => [ours, lowest, highest]
                .iter()
                .all(|&v| same_order(v, paper)),
            Test::Below { bound } => ours < bound,
            Test::Above { bound } => ours > bound,
            Test::Equals { value } => ours == value,
        }
    }

    /// The paper's value, where the test compares with one.
    #[must_use]
    pub fn paper(self) -> Option<f64> {
        match self {
            Test::SameOrderEverySeed { paper, .. } => Some(paper),
            _ => None,
        }
    }
}

fn same_order(ours: f64, paper: f64) -> bool {
    (1.0 / SAME_ORDER_FACTOR..=SAME_ORDER_FACTOR).contains(&(ours / paper))
}

/// The same claim over fewer rows (without the neutral or at-limit ones), where that could
/// change the verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Alternative {
    /// Which rows are left out, and why.
    pub rows: String,
    pub ours: f64,
    pub met: bool,
}

/// One claim of the paper, checked.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Claim {
    /// Where the paper makes it ("Fig. 5", "Table II").
    pub source: String,
    /// The claim, in the paper's terms.
    pub text: String,
    /// What is measured, with its unit.
    pub quantity: String,
    /// Our value of the quantity.
    pub ours: f64,
    /// The test it must pass.
    pub test: Test,
    /// `test` passed by `ours`.
    pub met: bool,
    /// Our value over the paper's, where the test compares with one.
    pub ratio_to_paper: Option<f64>,
    /// Numbers that put the quantity in context.
    pub context: String,
    /// The verdict over fewer rows, where some rows could decide it.
    pub alternative: Option<Alternative>,
}

impl Claim {
    /// A claim whose verdict is `test` applied to `ours`.
    pub(super) fn new(
        source: &str,
        text: &str,
        quantity: &str,
        ours: f64,
        test: Test,
        context: String,
    ) -> Self {
        Claim {
            source: source.into(),
            text: text.into(),
            quantity: quantity.into(),
            ours,
            test,
            met: test.passes(ours),
            ratio_to_paper: test.paper().map(|p| ours / p),
            context,
            alternative: None,
        }
    }

    /// The claim computed again over fewer rows (`rows` says which are left out).
    pub(super) fn or_without(mut self, rows: &str, ours: f64) -> Self {
        self.alternative = Some(Alternative {
            rows: rows.into(),
            ours,
            met: self.test.passes(ours),
        });
        self
    }

    /// `true` if the rows left out change the verdict.
    #[must_use]
    pub fn verdict_depends_on_rows(&self) -> bool {
        self.alternative.as_ref().is_some_and(|a| a.met != self.met)
    }
}

/// The results every claim is judged on (converged rests only, see `report`).
pub struct Results<'a> {
    pub figures: &'a [Figure],
    pub fig8: &'a [RestState],
    pub pps: &'a [PpsTables],
    pub beyond: &'a Beyond,
    pub levels_2dof: usize,
    /// The ends of the paper's Table II stiffness range at 0 rad, each with the nearest point
    /// our 1DOF arm reaches.
    pub paper_goals: &'a [PaperGoal],
    /// Our 1DOF arm's reachable angles and stiffnesses (the audit's envelope), rad and N m/rad.
    pub envelope: [[f64; 2]; 2],
}

impl Results<'_> {
    fn fig(&self, stem: &str) -> &[RestState] {
        self.figures
            .iter()
            .find(|f| f.stem == stem)
            .map_or(&[], |f| f.points.as_slice())
    }
}

/// Every claim, in the paper's order.
#[must_use]
pub fn check(results: &Results<'_>) -> Vec<Claim> {
    let mut claims = Vec::new();
    claims.extend(fig4(results));
    claims.extend(fig5(results));
    claims.extend(fig6(results));
    claims.extend(fig7(results));
    claims.extend(fig8(results));
    for tables in results.pps {
        claims.extend(table_claims::pps_tables(tables));
    }
    claims.extend(table_claims::symmetry_and_joints(results.pps));
    claims.extend(table_claims::conclusion(results.pps));
    claims.push(table_claims::goal_range(
        results.paper_goals,
        results.envelope,
    ));
    claims
}

/// A result in the claims' `f64` (the CLI may be built with either precision).
fn f(v: Real) -> f64 {
    v as f64
}

fn fig4(r: &Results<'_>) -> Vec<Claim> {
    let base = r.fig("fig4");
    let zero = base
        .iter()
        .find(|p| p.activations.iter().all(|&a| a == 0.0));
    let at_zero = zero.map_or(f64::NAN, |p| f(p.angles_rad[0].abs().max(k_of(p, 0).abs())));
    // The stiffness spread at about one angle, over the figure's whole stiffness range.
    let spread_near_zero = |keep: &dyn Fn(&RestState) -> bool| {
        let ks: Vec<f64> = base
            .iter()
            .filter(|p| p.angles_rad[0].abs() < 0.05 && keep(p))
            .map(|p| f(k_of(p, 0)))
            .collect();
        let lo = ks.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ks.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (hi - lo, ks.len())
    };
    let (whole_lo, whole_hi) = base
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(f(k_of(p, 0))), hi.max(f(k_of(p, 0))))
        });
    let whole = whole_hi - whole_lo;
    let (with_all, n_all) = spread_near_zero(&|_| true);
    let (without_neutral, n_taut) = spread_near_zero(&|p| p.kind() != RestKind::Neutral);
    let (blo, bhi) = range(base, 0);
    vec![
        Claim::new(
            "Fig. 4",
            "with neither muscle activated the angle and the stiffness are 0",
            "max(|theta|, |k|) at zero activations (rad, N m/rad)",
            at_zero,
            Test::Equals { value: 0.0 },
            "both muscles sit on their slack threshold there".into(),
        ),
        Claim::new(
            "Fig. 4",
            "for a given angle only a small range of stiffnesses is obtainable",
            "spread of k over the rests with |theta| < 0.05 rad, over the figure's whole k range",
            with_all / whole,
            Test::Below { bound: 0.5 },
            format!(
                "{with_all:.4} N m/rad over {n_all} rests against the whole range {whole:.4} N m/rad \
                 ({n_taut} rests and {without_neutral:.4} N m/rad without the neutral ones); \
                 small: under half of it; angles [{blo:.4}, {bhi:.4}] rad"
            ),
        )
        .or_without("without the neutral (slack) rows", without_neutral / whole),
        vice_versa(base),
    ]
}

/// The rows not held at a joint limit, for the claims computed both ways.
fn off_limits(points: &[RestState]) -> Vec<RestState> {
    points
        .iter()
        .filter(|p| p.kind() != RestKind::AtLimit)
        .cloned()
        .collect()
}

/// Fig. 4's "and vice versa": for a given stiffness only a small range of angles, measured at
/// the median stiffness (a band of a tenth of the stiffness range) over the whole angle range.
fn vice_versa(base: &[RestState]) -> Claim {
    let taut: Vec<&RestState> = base
        .iter()
        .filter(|p| p.kind() != RestKind::Neutral)
        .collect();
    let mut ks: Vec<f64> = taut.iter().map(|p| f(k_of(p, 0))).collect();
    ks.sort_by(f64::total_cmp);
    let (k_lo, k_hi) = (
        ks.first().copied().unwrap_or(f64::NAN),
        ks.last().copied().unwrap_or(f64::NAN),
    );
    let median = ks.get(ks.len() / 2).copied().unwrap_or(f64::NAN);
    let band = 0.05 * (k_hi - k_lo);
    let angles: Vec<f64> = taut
        .iter()
        .filter(|p| (f(k_of(p, 0)) - median).abs() <= band)
        .map(|p| f(p.angles_rad[0]))
        .collect();
    let spread = angles.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - angles.iter().copied().fold(f64::INFINITY, f64::min);
    let (lo, hi) = range(base, 0);
    let whole = f(hi - lo);
    Claim::new(
        "Fig. 4",
        "and vice versa: for a given stiffness only a small range of angles is obtainable",
        "spread of theta over the taut rests within 5 % of the stiffness range of the median stiffness, over the whole angle range",
        spread / whole,
        Test::Below { bound: 0.5 },
        format!("{spread:.4} rad over {} rests at k = {median:.4} +- {band:.4} N m/rad, whole range {whole:.4} rad; small: under half of it", angles.len()),
    )
}

/// How far `inner`'s angle range lies inside `outer`'s at its nearer end, rad (negative: it
/// reaches past it).
fn inside_by(inner: (Real, Real), outer: (Real, Real)) -> f64 {
    f((inner.0 - outer.0).min(outer.1 - inner.1))
}

fn positive_k(points: &[RestState]) -> usize {
    points.iter().filter(|p| k_of(p, 0) > 1e-12).count()
}

/// Mean of the muscles' summed tension at rest, N (the paper's "effort").
fn mean_effort(points: &[RestState]) -> f64 {
    let total: Real = points
        .iter()
        .map(|p| p.tensions_n.iter().sum::<Real>())
        .sum();
    f(total) / points.len().max(1) as f64
}

fn fig5(r: &Results<'_>) -> Vec<Claim> {
    let (base, short, long) = (r.fig("fig4"), r.fig("fig5_short"), r.fig("fig5_long"));
    let (b, s, l) = (range(base, 0), range(short, 0), range(long, 0));
    let zeros: Vec<&RestState> = long.iter().filter(|p| k_of(p, 0) == 0.0).collect();
    let (zlo, zhi) = zeros.iter().fold((Real::MAX, Real::MIN), |(lo, hi), p| {
        (lo.min(p.angles_rad[0]), hi.max(p.angles_rad[0]))
    });
    let ranges = |x: (Real, Real)| {
        format!(
            "[{:.4}, {:.4}] rad vs the baseline's [{:.4}, {:.4}] rad",
            x.0, x.1, b.0, b.1
        )
    };
    vec![
        Claim::new("Fig. 5", "short muscles (0.2 m) increase the range of obtainable angles", "how far the short muscles' angle range reaches past the baseline's, at its nearer end (rad)", -inside_by(s, b), Test::Above { bound: 0.0 }, ranges(s)),
        Claim::new("Fig. 5", "short muscles increase the range of obtainable angles only slightly", "angle range width, short over baseline, minus 1", f(s.1 - s.0) / f(b.1 - b.0) - 1.0, Test::Below { bound: 0.25 }, format!("{}; slightly: by under a quarter", ranges(s)))
            .or_without("without the rows held at a joint limit", {
                let free = off_limits(short);
                let w = range(&free, 0);
                f(w.1 - w.0) / f(b.1 - b.0) - 1.0
            }),
        Claim::new("Fig. 5", "with short muscles the most extreme angles have positive stiffness (unstable equilibria)", "rests with k > 0", positive_k(short) as f64, Test::Above { bound: 0.0 }, format!("of {} rests; {}", short.len(), r.beyond.unstable_text("fig5_short"))),
        Claim::new("Fig. 5", "short muscles use a greater amount of effort than balanced ones", "mean summed tension at rest, short over balanced", mean_effort(short) / mean_effort(base), Test::Above { bound: 1.0 }, format!("{:.4} N vs {:.4} N", mean_effort(short), mean_effort(base))),
        Claim::new("Fig. 5", "long muscles (0.4 m) decrease the range of obtainable angles", "how far the long muscles' angle range lies inside the baseline's, at its nearer end (rad)", inside_by(l, b), Test::Above { bound: 0.0 }, ranges(l)),
        Claim::new("Fig. 5", "long muscles give stiffness 0 for many rests (both muscles slack)", "fraction of rests with k = 0", zeros.len() as f64 / long.len().max(1) as f64, Test::Above { bound: 0.25 }, format!("{} of {} rests, {} of them of kind neutral; many: over a quarter", zeros.len(), long.len(), zeros.iter().filter(|p| p.kind() == RestKind::Neutral).count())),
        Claim::new("Fig. 5", "long muscles give stiffness 0 over a large range of angles", "angle span of the rests with k = 0 (rad)", if zeros.is_empty() { f64::NAN } else { f(zhi - zlo) }, Test::Above { bound: 0.5 }, format!("[{zlo:.4}, {zhi:.4}] rad (slack: where the arm stops depends on how it got there); large: over 0.5 rad, a quarter of the baseline's range")),
    ]
}

fn fig6(r: &Results<'_>) -> Vec<Claim> {
    let base = r.fig("fig4");
    let mut claims = Vec::new();
    for (stem, ks) in [("fig6_ks_small", 6.8), ("fig6_ks_large", 27.2)] {
        let pts = r.fig(stem);
        let max_dtheta = pts
            .iter()
            .zip(base)
            .map(|(a, b)| f((a.angles_rad[0] - b.angles_rad[0]).abs()))
            .fold(0.0, f64::max);
        // Steady tension per unit stretch scales with g = Ks / (Ks + Kp).
        let gain = |ks: f64| ks / (ks + 7.5);
        let expected = gain(ks) / gain(13.6);
        let ratios: Vec<f64> = pts
            .iter()
            .zip(base)
            .filter(|(_, b)| k_of(b, 0) != 0.0)
            .map(|(a, b)| f(k_of(a, 0) / k_of(b, 0)))
            .collect();
        let worst = ratios
            .iter()
            .map(|r| (r - expected).abs())
            .fold(0.0, f64::max);
        let mean_ratio = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
        let (direction, test) = if ks < 13.6 {
            ("lower", Test::Below { bound: 1.0 })
        } else {
            ("higher", Test::Above { bound: 1.0 })
        };
        claims.push(Claim::new(
            "Fig. 6",
            &format!("Ks = {ks} does not change the obtainable angles"),
            "largest angle difference to the baseline (rad)",
            max_dtheta,
            Test::Below { bound: 1e-6 },
            format!("over {} rests", pts.len()),
        ));
        claims.push(Claim::new("Fig. 6", &format!("Ks = {ks} makes the stiffness numerically {direction}"), "mean stiffness ratio to the baseline", mean_ratio, test, format!("g(Ks)/g(13.6) = {expected:.6} with g = Ks/(Ks+Kp); every ratio within {worst:.1e} of it")));
    }
    claims
}

/// Highest minus lowest stiffness of `points`, N m/rad.
fn k_width(points: &[RestState]) -> f64 {
    let ks = points.iter().map(|p| f(k_of(p, 0)));
    ks.clone().fold(f64::NEG_INFINITY, f64::max) - ks.fold(f64::INFINITY, f64::min)
}

fn mean_abs_k(points: &[RestState]) -> f64 {
    points.iter().map(|p| f(k_of(p, 0).abs())).sum::<f64>() / points.len().max(1) as f64
}

/// The spread of k (max - min) over the rests whose |theta| lies in the outer third of the
/// angle range, over that of the inner third.
fn k_spread_outer_over_inner(points: &[RestState]) -> (f64, f64, f64) {
    let reach = points
        .iter()
        .map(|p| f(p.angles_rad[0].abs()))
        .fold(0.0, f64::max);
    let spread = |keep: &dyn Fn(f64) -> bool| {
        let ks: Vec<f64> = points
            .iter()
            .filter(|p| keep(f(p.angles_rad[0].abs())))
            .map(|p| f(k_of(p, 0)))
            .collect();
        ks.iter().copied().fold(f64::MIN, f64::max) - ks.iter().copied().fold(f64::MAX, f64::min)
    };
    let inner = spread(&|a| a < reach / 3.0);
    let outer = spread(&|a| a > 2.0 * reach / 3.0);
    (outer / inner, outer, inner)
}

fn fig7(r: &Results<'_>) -> Vec<Claim> {
    let (base, small, large) = (
        r.fig("fig4"),
        r.fig("fig7_kp_small"),
        r.fig("fig7_kp_large"),
    );
    let (b, s, l) = (range(base, 0), range(small, 0), range(large, 0));
    let widths = |x: (Real, Real)| f(x.1 - x.0) / f(b.1 - b.0);
    let (spread_ratio, outer, inner) = k_spread_outer_over_inner(small);
    let k_means = |x: &[RestState]| {
        format!(
            "mean |k| {:.4} vs {:.4} N m/rad",
            mean_abs_k(x),
            mean_abs_k(base)
        )
    };
    vec![
        Claim::new(
            "Fig. 7",
            "Kp = 15 increases the stiffness",
            "mean |k|, Kp = 15 over the baseline",
            mean_abs_k(large) / mean_abs_k(base),
            Test::Above { bound: 1.0 },
            k_means(large),
        ),
        Claim::new(
            "Fig. 7",
            "Kp = 15 narrows the range of angles considerably",
            "angle range width, Kp = 15 over the baseline",
            widths(l),
            Test::Below { bound: 0.6 },
            format!(
                "[{:.4}, {:.4}] vs [{:.4}, {:.4}] rad; considerably: to under 0.6 of it",
                l.0, l.1, b.0, b.1
            ),
        ),
        Claim::new(
            "Fig. 7",
            "Kp = 3.25 lowers the stiffness",
            "mean |k|, Kp = 3.25 over the baseline",
            mean_abs_k(small) / mean_abs_k(base),
            Test::Below { bound: 1.0 },
            k_means(small),
        ),
        Claim::new(
            "Fig. 7",
            "Kp = 3.25 widens the range of angles",
            "angle range width, Kp = 3.25 over the baseline",
            widths(s),
            Test::Above { bound: 1.0 },
            format!(
                "[{:.4}, {:.4}] vs [{:.4}, {:.4}] rad; {} of {} rests held at a joint limit",
                s.0,
                s.1,
                b.0,
                b.1,
                small
                    .iter()
                    .filter(|p| p.kind() == RestKind::AtLimit)
                    .count(),
                small.len()
            ),
        )
        .or_without("without the rows held at a joint limit", {
            let free = off_limits(small);
            widths(range(&free, 0))
        }),
        Claim::new(
            "Fig. 7",
            "with Kp = 3.25 the extreme angles are unstable equilibria with positive stiffness",
            "rests with k > 0",
            positive_k(small) as f64,
            Test::Above { bound: 0.0 },
            format!(
                "of {} rests; {}",
                small.len(),
                r.beyond.unstable_scan_text("fig7_kp_small")
            ),
        ),
        Claim::new(
            "Fig. 7",
            "with Kp = 3.25 the range of stiffnesses grows with the joint angle",
            "spread of k over the outer third of |theta| over that of the inner third",
            spread_ratio,
            Test::Above { bound: 1.0 },
            format!("{outer:.4} vs {inner:.4} N m/rad"),
        )
        .or_without("without the rows held at a joint limit", {
            let free = off_limits(small);
            k_spread_outer_over_inner(&free).0
        }),
        Claim::new(
            "Fig. 7",
            "with Kp = 3.25 the available range of stiffnesses is increased",
            "width of the stiffness range, Kp = 3.25 over the baseline",
            k_width(small) / k_width(base),
            Test::Above { bound: 1.0 },
            format!("{:.4} vs {:.4} N m/rad", k_width(small), k_width(base)),
        )
        .or_without("without the rows held at a joint limit", {
            let free = off_limits(small);
            k_width(&free) / k_width(base)
        }),
    ]
}

fn fig8(r: &Results<'_>) -> Vec<Claim> {
    let (base, fig8) = (r.fig("fig4"), r.fig8);
    let mut worst_outer: f64 = 0.0;
    for p in fig8 {
        let same = base.iter().find(|b| {
            (b.activations[0] - p.activations[2]).abs() < 1e-12
                && (b.activations[1] - p.activations[3]).abs() < 1e-12
        });
        if let Some(one) = same {
            worst_outer = worst_outer.max(f((one.angles_rad[0] - p.angles_rad[1]).abs()));
        }
    }
    let mut spread: f64 = 0.0;
    for p in fig8 {
        for q in fig8
            .iter()
            .filter(|q| q.activations[..2] == p.activations[..2])
        {
            spread = spread.max(f((p.angles_rad[0] - q.angles_rad[0]).abs()));
        }
    }
    let max_off = fig8
        .iter()
        .map(|p| f(p.stiffness.matrix[0][1].abs()))
        .fold(0.0, f64::max);
    let cluster = fig8
        .iter()
        .filter(|p| p.angles_rad[0].abs() < 0.05 && (-0.05..=-0.04).contains(&k_of(p, 0)))
        .count();
    let levels = r.levels_2dof;
    vec![
        Claim::new("Fig. 8", "the outer joint's results are more or less identical to the 1DOF arm's", "largest outer-angle difference to the 1DOF arm at the same activations (rad)", worst_outer, Test::Below { bound: 1e-6 }, "over the grid points the two sweeps share".into()),
        Claim::new("Fig. 8", "the outer muscles disturb the base joint (cross-coupling), widening its range", "largest base-angle change over the outer activations at fixed base activations (rad)", spread, Test::Above { bound: 1e-6 }, format!("{levels}^2 outer activations each; |k_base,outer| <= {max_off:.1e} N m/rad: the outer muscles' origin and via point sit on the base limb, so at rest they exert no torque about the base joint (virtual work); biarticular muscles (`two-dof-biarticular`) do couple the joints")),
        Claim::new("Fig. 8(a)", "a small number of activations give a base angle near 0 rad with stiffness in [-0.05, -0.04] N m/rad", "rests with |theta_base| < 0.05 rad and k_base in [-0.05, -0.04] N m/rad", cluster as f64, Test::Above { bound: 0.0 }, format!("of {} rests; the paper explains them by the cross-coupling, which this geometry does not have", fig8.len())),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_order_is_within_twice_either_way_with_the_same_sign() {
        let seeds = |paper, lowest, highest| Test::SameOrderEverySeed {
            paper,
            lowest,
            highest,
        };
        let t = seeds(1.18e-2, 1.18e-2, 1.18e-2);
        assert!(t.passes(1.18e-2) && t.passes(2.36e-2) && t.passes(0.59e-2));
        // Table II's 3.83e-2 against 1.18e-2 (3.2x) is not the paper's order.
        assert!(!t.passes(3.83e-2) && !t.passes(0.5e-2));
        assert!(!seeds(-2.893, -2.893, -2.893).passes(2.893));
        assert!(!t.passes(f64::NAN));
        // A median at 1.92x passes only if every seed does: Table IV's base angle error
        // (seeds 0.015 to 0.030 against the paper's 0.0109) does not.
        assert!(seeds(1.09e-2, 1.09e-2, 1.09e-2).passes(2.09e-2));
        assert!(!seeds(1.09e-2, 1.5e-2, 3.0e-2).passes(2.09e-2));
    }

    #[test]
    fn a_verdict_follows_from_the_quantity_and_its_test() {
        let c = Claim::new(
            "Fig. 1",
            "x",
            "q",
            3.0,
            Test::Below { bound: 2.0 },
            String::new(),
        );
        assert!(!c.met);
        let c = Claim::new(
            "Fig. 1",
            "x",
            "q",
            0.02,
            Test::SameOrderEverySeed {
                paper: 0.01,
                lowest: 0.015,
                highest: 0.02,
            },
            String::new(),
        );
        assert!(c.met && c.ratio_to_paper == Some(2.0));
    }
}
