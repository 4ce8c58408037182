//! Tables I-IV over several calibration seeds: each seed's controller and evaluation, and the
//! median and range over the seeds of every number the tables give.

use crate::output::paper_pps;
use rapier_muscles::analysis::pps::{Calibration, Evaluation};
use rapier_muscles::arm::ArmSpec;
use serde::Serialize;

/// Calibration seeds per arm (the first is `--seed`, the others follow it).
pub const SEEDS: u64 = 10;

/// One seed's controller and how it did.
pub struct PpsRun {
    /// The calibration seed; the evaluation's goals use `seed + 1`.
    pub seed: u64,
    pub calibration: Calibration,
    pub evaluation: Evaluation,
}

/// Median and range of one number over the seeds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Spread {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

impl Spread {
    /// Of `values` (the median of an even count is the mean of the middle two; NaN if empty).
    #[must_use]
    pub fn of(values: impl IntoIterator<Item = f64>) -> Self {
        let mut v: Vec<f64> = values.into_iter().collect();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n == 0 {
            return Spread {
                median: f64::NAN,
                min: f64::NAN,
                max: f64::NAN,
            };
        }
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Spread {
            median,
            min: v[0],
            max: v[n - 1],
        }
    }
}

/// A row of Table I/III: one muscle's controller coefficients.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamRow {
    pub joint: String,
    pub muscle: String,
    /// `flexor` or `extensor`.
    pub role: &'static str,
    /// K_off (N), K_theta (N/rad), K_k (N per N m/rad).
    pub ours: [Spread; 3],
    pub paper: Option<[f64; 3]>,
    /// The fit's coefficient of determination.
    pub r2: Spread,
}

/// A row of Table II/IV: one joint's errors over the evaluation goals.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PerfRow {
    pub joint: String,
    /// Mean and standard deviation of `|theta - theta_goal|`, rad.
    pub theta_err: Spread,
    pub theta_std: Spread,
    /// Mean and standard deviation of `|k - k_goal|`, N m/rad.
    pub k_err: Spread,
    pub k_std: Spread,
    /// Commands with a clamped activation of the joint's pair.
    pub clamped: Spread,
    /// The goals' range over every seed: `[lowest, highest]` angle (rad) and stiffness
    /// (N m/rad).
    pub theta_goal_range: [f64; 2],
    pub k_goal_range: [f64; 2],
    /// The paper's theta mean, theta std, k mean, k std.
    pub paper: Option<[f64; 4]>,
}

/// Tables I-II (1DOF) or III-IV (2DOF) of one arm, over the seeds.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PpsTables {
    pub arm: String,
    /// The paper's numbers of the two tables.
    pub tables: [usize; 2],
    pub seeds: Vec<u64>,
    pub calibrations: usize,
    pub targets: usize,
    pub params: Vec<ParamRow>,
    pub perf: Vec<PerfRow>,
}

impl PpsTables {
    /// "Table I", "Table II" and so on.
    #[must_use]
    pub fn table_names(&self) -> (&'static str, &'static str) {
        let name = |n: usize| match n {
            1 => "Table I",
            2 => "Table II",
            3 => "Table III",
            4 => "Table IV",
            _ => "Table",
        };
        (name(self.tables[0]), name(self.tables[1]))
    }
}

/// The tables of `spec`'s runs (pure: every number comes from `runs` and the paper's table).
#[must_use]
pub fn tables(spec: &ArmSpec, numbers: [usize; 2], runs: &[PpsRun]) -> PpsTables {
    let paper = paper_pps(&spec.name);
    let first = &runs[0];
    let mut params = Vec::new();
    let mut perf = Vec::new();
    for (j, joint) in first.calibration.controller.joints.iter().enumerate() {
        let published = paper.as_ref().and_then(|p| p.get(j));
        for (row, (muscle, role)) in [
            (joint.pair.flexor, "flexor"),
            (joint.pair.extensor, "extensor"),
        ]
        .into_iter()
        .enumerate()
        {
            let coefficient = |c: usize| {
                Spread::of(
                    runs.iter()
                        .map(|r| r.calibration.controller.joints[j].matrix[row][c] as f64),
                )
            };
            let r2 = Spread::of(runs.iter().map(|r| {
                let fit = &r.calibration.fits[j];
                (if row == 0 {
                    fit.flexor_r2
                } else {
                    fit.extensor_r2
                }) as f64
            }));
            params.push(ParamRow {
                joint: joint.pair.joint.clone(),
                muscle: spec.muscles[muscle].name.clone(),
                role,
                ours: [coefficient(0), coefficient(1), coefficient(2)],
                paper: published.map(|p| p.matrix[row].map(|v| v as f64)),
                r2,
            });
        }
        let over = |value: &dyn Fn(&rapier_muscles::analysis::pps::JointEvaluation) -> f64| {
            Spread::of(runs.iter().map(|r| value(&r.evaluation.joints[j])))
        };
        perf.push(PerfRow {
            joint: joint.pair.joint.clone(),
            theta_err: over(&|e| e.theta_err_mean as f64),
            theta_std: over(&|e| e.theta_err_std as f64),
            k_err: over(&|e| e.k_err_mean as f64),
            k_std: over(&|e| e.k_err_std as f64),
            clamped: over(&|e| e.clamped as f64),
            theta_goal_range: goal_range(runs, j, |e| e.theta_goal_range),
            k_goal_range: goal_range(runs, j, |e| e.k_goal_range),
            paper: published.map(|p| p.eval.map(|v| v as f64)),
        });
    }
    PpsTables {
        arm: spec.name.clone(),
        tables: numbers,
        seeds: runs.iter().map(|r| r.seed).collect(),
        calibrations: first.calibration.samples.len(),
        targets: first.evaluation.goals.len(),
        params,
        perf,
    }
}

/// The lowest and highest goal of joint `j` over every run, from each run's `range`.
fn goal_range(
    runs: &[PpsRun],
    j: usize,
    range: impl Fn(&rapier_muscles::analysis::pps::JointEvaluation) -> [rapier_muscles::math::Real; 2],
) -> [f64; 2] {
    runs.iter()
        .map(|r| range(&r.evaluation.joints[j]))
        .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], [a, b]| {
            [lo.min(a as f64), hi.max(b as f64)]
        })
}

#[cfg(test)]
mod tests {
    use super::Spread;

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        let s = Spread::of([4.0, 1.0, 3.0, 2.0]);
        assert_eq!((s.median, s.min, s.max), (2.5, 1.0, 4.0));
        assert_eq!(Spread::of([3.0, 1.0, 2.0]).median, 2.0);
        assert!(Spread::of([]).median.is_nan());
    }
}
