//! The inverse's nearest reachable point is the nearest in its stated metric: checked against a
//! brute-force scan of the reachable envelope on the paper's 1DOF and 2DOF arms.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

use rapier_muscles::analysis::inverse::{Inverse, InverseSettings};
use rapier_muscles::analysis::SolverSettings;
use rapier_muscles::arm::{one_dof, ArmSpec, Rig};
use rapier_muscles::math::Real;
use rapier_muscles::model::ArmModel;
use rayon::prelude::*;

/// How far the inverse's answer may lie beyond the scan's nearest point: the static solver's
/// rounding (about 1e-14 in f64; f32 rests settle to about 1e-5).
const DISTANCE_SLACK: Real = if cfg!(feature = "f64") { 1e-9 } else { 1e-4 };

/// `(theta, k)` per joint of every rest of a `levels`-per-muscle activation grid.
fn envelope(spec: &ArmSpec, levels: usize) -> Vec<Vec<(Real, Real)>> {
    let model = ArmModel::of_rig(&Rig::from_spec(spec).unwrap()).unwrap();
    let max = model.max_activations();
    let count = levels.pow(max.len() as u32);
    (0..count)
        .into_par_iter()
        .map(|i| {
            let activations: Vec<Real> = (0..max.len())
                .map(|m| {
                    let level = (i / levels.pow(m as u32)) % levels;
                    max[m] * level as Real / (levels - 1) as Real
                })
                .collect();
            let start = vec![0.0; model.joint_count()];
            let rest = model
                .equilibrium(&activations, &start, &SolverSettings::default())
                .unwrap();
            (0..rest.angles_rad.len())
                .map(|j| (rest.angles_rad[j], rest.stiffness.matrix[j][j]))
                .collect()
        })
        .collect()
}

fn distance(goals: &[(Real, Real)], point: &[(Real, Real)]) -> Real {
    let k_scale = InverseSettings::default().k_scale;
    goals
        .iter()
        .zip(point)
        .map(|(g, p)| (p.0 - g.0).powi(2) + ((p.1 - g.1) / k_scale).powi(2))
        .sum::<Real>()
        .sqrt()
}

/// A reproducible stream of uniform numbers in [0, 1).
fn uniform(state: &mut u64) -> Real {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*state >> 11) as f64 / (1u64 << 53) as f64) as Real
}

/// 1000 unreachable goals drawn from `box_per_joint` (angle range, stiffness range): the
/// inverse's nearest point is no farther than the nearest point of the scan, and the goals it
/// calls reachable it meets.
fn check_nearest(spec: &ArmSpec, levels: usize, box_per_joint: [(Real, Real); 2], seed: u64) {
    let scan = envelope(spec, levels);
    let inverse =
        Inverse::of_rig(&Rig::from_spec(spec).unwrap(), InverseSettings::default()).unwrap();
    let mut state = seed;
    let (mut unreachable, mut worse) = (0, Vec::new());
    while unreachable < 1000 {
        let batch: Vec<Vec<(Real, Real)>> = (0..250)
            .map(|_| {
                let [(t0, t1), (k0, k1)] = box_per_joint;
                (0..spec.joints.len())
                    .map(|_| {
                        let theta = t0 + (t1 - t0) * uniform(&mut state);
                        (theta, k0 + (k1 - k0) * uniform(&mut state))
                    })
                    .collect()
            })
            .collect();
        let answers: Vec<_> = batch
            .par_iter()
            .map(|goals| inverse.solve(goals).unwrap())
            .collect();
        for (goals, found) in batch.iter().zip(answers) {
            let ours = distance(goals, &found.reached);
            if found.reachable {
                let tolerance = InverseSettings::default().tolerance;
                assert!(ours < 2.0 * tolerance / InverseSettings::default().k_scale);
                continue;
            }
            if unreachable == 1000 {
                break;
            }
            unreachable += 1;
            let scanned = scan
                .iter()
                .map(|p| distance(goals, p))
                .fold(Real::MAX, Real::min);
            if ours > scanned + DISTANCE_SLACK {
                worse.push(format!(
                    "goal {goals:?}: inverse {ours} at {:?}, scan {scanned}",
                    found.reached
                ));
            }
        }
    }
    assert!(
        worse.is_empty(),
        "{} goals:\n{}",
        worse.len(),
        worse.join("\n")
    );
}

#[test]
fn the_one_dof_inverse_finds_the_nearest_reachable_point() {
    check_nearest(&one_dof(), 201, [(-1.5, 1.5), (-0.15, 0.05)], 1);
}

/// f64 only: in f32 a joint whose muscles are all off is not a well-defined rest. Its muscles
/// sit at their rest length at 0 rad, so rounding decides whether they are slack (stiffness 0)
/// or taut (-0.0435 N m/rad), and the static solver may leave the free joint at its limit
/// (activations [0, 0, 0.3, 1] rest at 1.5708 rad). Such rests are where 2DOF nearest points
/// often lie.
#[cfg(feature = "f64")]
#[test]
fn the_two_dof_inverse_finds_the_nearest_reachable_point() {
    check_nearest(
        &rapier_muscles::arm::two_dof(),
        17,
        [(-1.2, 1.2), (-0.12, 0.02)],
        7,
    );
}

/// The paper's goal-range end (0 rad, -0.0423 N m/rad) lies outside the 1DOF arm (whose
/// stiffness at 0 rad spans -0.0870 to -0.0503 when taut, 0 when slack): the nearest point is
/// the most compliant taut rest, not the slack one.
#[test]
fn the_paper_goal_range_end_maps_to_the_most_compliant_taut_rest() {
    let rig = Rig::from_spec(&one_dof()).unwrap();
    let inverse = Inverse::of_rig(&rig, InverseSettings::default()).unwrap();
    for goal in [(0.0, -0.0423), (0.01, -0.04)] {
        let found = inverse.solve(&[goal]).unwrap();
        assert!(!found.reachable);
        let (theta, k) = found.reached[0];
        let tolerance = if cfg!(feature = "f64") { 1e-9 } else { 1e-4 };
        assert!(theta.abs() < tolerance, "{goal:?}: nearest at {theta} rad");
        assert!(
            (k - -0.0503258).abs() < 1e-6,
            "{goal:?}: nearest stiffness {k}"
        );
    }
}
