//! Gravity in the analysis: an arm with `[simulation] gravity` rests where the static solver
//! says, its stiffness has gravity's term (checked against finite differences of the world's
//! torques), gravity's torques are minus the gradient of the potential energy, and the inverse
//! under gravity reaches its goal when simulated (to 1e-8 rad in f64, 1e-4 in f32).
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build
#![allow(clippy::needless_range_loop)] // index loops read best over matrices

mod common;
use rapier_muscles::analysis::inverse::{inverse, InverseSettings};
use rapier_muscles::analysis::{
    simulate_to_rest, solve_equilibrium, RestCriterion, SolverSettings, Stability,
};
use rapier_muscles::arm::{preset, ArmSpec, Rig};
use rapier_muscles::math::Real;

/// The 2DOF arm under a tilted gravity weak enough for the paper's muscles to hold it.
fn arm() -> ArmSpec {
    let mut spec = preset("two-dof").unwrap();
    spec.simulation.gravity = Some([0.3, -1.0]);
    spec
}

const ACTIVATIONS: [[Real; 4]; 4] = [
    [0.8, 0.2, 0.3, 0.6],
    [0.5, 0.5, 0.5, 0.5],
    [0.2, 0.9, 0.7, 0.1],
    [1.0, 0.4, 0.0, 0.6],
];

/// Agreement expected of two computations of one rest angle, rad.
const ANGLE_TOLERANCE: Real = if cfg!(feature = "f64") { 1e-8 } else { 1e-4 };

/// Differences of the potential and of the world's torques resolve these only in f64.
#[cfg(feature = "f64")]
mod exact {
    use super::*;
    use crate::common::bodies::center_of_mass_in_world;
    use crate::common::stiffness::finite_difference_stiffness;

    /// Potential energy `-sum m g . p_com`, J, at `angles`.
    fn potential(rig: &mut Rig, angles: &[Real]) -> Real {
        rig.set_joint_angles(angles).unwrap();
        let gravity = rig.world.gravity;
        rig.spec()
            .bodies
            .iter()
            .map(|b| {
                let body = &rig.world.bodies[rig.body(&b.name).unwrap()];
                -body.mass() * gravity.dot(center_of_mass_in_world(body))
            })
            .sum()
    }

    #[test]
    fn gravity_torques_are_minus_the_gradient_of_the_potential() {
        let mut rig = Rig::from_spec(&arm()).unwrap();
        for pose in [[0.0, 0.0], [0.7, -0.4], [-1.2, 1.1]] {
            rig.set_joint_angles(&pose).unwrap();
            let torques = rig.gravity_torques().unwrap();
            assert!(torques.iter().any(|t| t.abs() > 1e-3), "{torques:?}");
            let h = 1e-4;
            for j in 0..2 {
                let at = |rig: &mut Rig, d: Real| {
                    let mut q = pose;
                    q[j] += d;
                    potential(rig, &q)
                };
                let gradient = (-at(&mut rig, 2.0 * h) + 8.0 * at(&mut rig, h)
                    - 8.0 * at(&mut rig, -h)
                    + at(&mut rig, -2.0 * h))
                    / (12.0 * h);
                // Fourth-order differences of a smooth potential: about 1e-12 N m.
                assert!(
                    (torques[j] + gradient).abs() < 1e-10,
                    "{pose:?} joint {j}: {} vs {}",
                    torques[j],
                    -gradient
                );
            }
        }
    }

    #[test]
    fn the_analytic_stiffness_with_gravity_equals_finite_differences() {
        let mut rig = Rig::from_spec(&arm()).unwrap();
        for (activations, pose) in
            ACTIVATIONS
                .iter()
                .zip([[0.2, 0.1], [0.7, -0.4], [-1.0, 1.2], [0.0, 0.5]])
        {
            rig.set_activations(activations).unwrap();
            rig.set_joint_angles(&pose).unwrap();
            let analytic = rig.static_state().unwrap().stiffness;
            assert!(analytic.gravity.iter().flatten().any(|k| k.abs() > 1e-3));
            let numeric = finite_difference_stiffness(&mut rig, &pose, 1e-3).unwrap();
            let scale = analytic
                .matrix
                .iter()
                .flatten()
                .map(|k| k.abs())
                .fold(0.0, Real::max);
            for i in 0..2 {
                for j in 0..2 {
                    let (a, n) = (analytic.matrix[i][j], numeric[i][j]);
                    assert!(
                        (a - n).abs() < 1e-8 * scale,
                        "{pose:?} k[{i}][{j}]: {a} vs {n}"
                    );
                }
                // Symmetric: gravity and the muscles are conservative at steady tension.
                assert!((analytic.gravity[i][1 - i] - analytic.gravity[1 - i][i]).abs() < 1e-15);
            }
        }
    }
}

#[test]
fn the_static_equilibrium_under_gravity_is_the_simulated_rest() {
    let mut rig = Rig::from_spec(&arm()).unwrap();
    let mut compared = 0;
    for activations in ACTIVATIONS {
        let rest =
            simulate_to_rest(&mut rig, &activations, &RestCriterion::for_precision()).unwrap();
        let solved = solve_equilibrium(&mut rig, &activations, &SolverSettings::default()).unwrap();
        if !(rest.converged && solved.converged && solved.stability == Stability::Stable)
            || solved.at_limit.iter().any(|&l| l)
        {
            continue;
        }
        compared += 1;
        for (a, b) in rest.angles_rad.iter().zip(&solved.angles_rad) {
            assert!(
                (a - b).abs() < ANGLE_TOLERANCE,
                "{activations:?}: {a} vs {b}"
            );
        }
        // Gravity moved it: the same activations without gravity rest elsewhere.
        let mut flat = Rig::from_spec(&preset("two-dof").unwrap()).unwrap();
        let level = solve_equilibrium(&mut flat, &activations, &SolverSettings::default()).unwrap();
        assert!((level.angles_rad[0] - solved.angles_rad[0]).abs() > 1e-2);
    }
    assert!(compared >= 3, "only {compared} free, stable rests");
}

#[test]
fn the_inverse_under_gravity_reaches_its_goal_when_simulated() {
    let mut rig = Rig::from_spec(&arm()).unwrap();
    // A goal known to be reachable: the rest of some activations, angle and stiffness per joint.
    let source =
        solve_equilibrium(&mut rig, &[0.6, 0.3, 0.4, 0.5], &SolverSettings::default()).unwrap();
    let goals: Vec<(Real, Real)> = (0..2)
        .map(|j| (source.angles_rad[j], source.stiffness.matrix[j][j]))
        .collect();
    let found = inverse(&rig, &goals, &InverseSettings::default()).unwrap();
    assert!(found.reachable, "{found:?}");
    let rest = simulate_to_rest(
        &mut rig,
        &found.activations,
        &RestCriterion::for_precision(),
    )
    .unwrap();
    assert!(rest.converged);
    for (angle, goal) in rest.angles_rad.iter().zip(&goals) {
        assert!(
            (angle - goal.0).abs() < ANGLE_TOLERANCE,
            "{angle} vs {}",
            goal.0
        );
    }
}
