//! Both methods on every figure grid: the simulation and the static solver should agree on the
//! kind of every state. Where they do not, the row is listed with the reason, read off the two
//! states.

use anyhow::Result;
use rapier_muscles::analysis::{run_sweep, RestKind, RestMethod, RestState, SweepSettings};
use rapier_muscles::arm::ArmSpec;

/// Farther apart than this, two rests are different equilibria, rad.
const SAME_POSE_RAD: f64 = 1e-3;

/// One figure grid under both methods.
pub struct MethodCheck {
    pub stem: &'static str,
    pub rows: usize,
    /// `(simulated, static, why they differ)` for each row whose kinds differ.
    pub differing: Vec<(RestState, RestState, String)>,
}

/// Runs the method `settings` did not use on each grid (`(stem, arm, states)`) and compares.
pub fn cross_check(
    grids: &[(&'static str, &ArmSpec, &[RestState])],
    settings: &SweepSettings,
) -> Result<Vec<MethodCheck>> {
    let other = SweepSettings {
        method: match settings.method {
            RestMethod::Simulate => RestMethod::Static,
            RestMethod::Static => RestMethod::Simulate,
        },
        ..*settings
    };
    grids
        .iter()
        .map(|&(stem, spec, states)| {
            let activations: Vec<Vec<_>> = states.iter().map(|s| s.activations.clone()).collect();
            let others = run_sweep(spec, &activations, &other, None)?;
            let differing = states
                .iter()
                .zip(others)
                .filter(|(ours, theirs)| ours.kind() != theirs.kind())
                .map(|(ours, theirs)| {
                    let (simulated, solved) = match settings.method {
                        RestMethod::Simulate => (ours.clone(), theirs),
                        RestMethod::Static => (theirs, ours.clone()),
                    };
                    let why = reason(&simulated, &solved);
                    (simulated, solved, why)
                })
                .collect();
            Ok(MethodCheck {
                stem,
                rows: states.len(),
                differing,
            })
        })
        .collect()
}

/// Why the simulation's state and the solver's differ in kind.
fn reason(simulated: &RestState, solved: &RestState) -> String {
    let apart = simulated
        .angles_rad
        .iter()
        .zip(&solved.angles_rad)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs() as f64));
    // The least restoring direction's stiffness (eigenvalues ascend).
    let k = |s: &RestState| s.eigenvalues.last().copied().unwrap_or(0.0);
    match (simulated.kind(), solved.kind()) {
        (RestKind::Unconverged, RestKind::Marginal) => format!(
            "a marginal rest: taut muscles with zero linear stiffness, so the torque near it is \
             of higher order and the simulation approaches it ever more slowly; at its cap it \
             was {apart:.3e} rad short, where the stiffness is {:.3e} N m/rad",
            k(simulated)
        ),
        (RestKind::Unconverged, _) => {
            format!("the simulation's cap came first, {apart:.3e} rad from the solver's rest")
        }
        (_, RestKind::Unconverged) => "the solver's iteration cap came first".to_string(),
        _ if apart > SAME_POSE_RAD => format!(
            "different equilibria {apart:.3} rad apart: the dynamics led the simulation into \
             another basin"
        ),
        _ => format!(
            "the same pose ({apart:.1e} rad apart) classified differently: largest stiffness \
             eigenvalue {:.3e} (simulated) against {:.3e} N m/rad (solved)",
            k(simulated),
            k(solved)
        ),
    }
}
