//! Goals taken from the stiffness window of the humanoid presets hung under gravity: fractions
//! of several joints' windows asked together, poses with no restoring window, and the stable
//! search (`GoalController::set_stable_search`) where an answer rests unstably.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;

use common::humanoid::built;
use rapier_muscles::analysis::Stability;
use rapier_muscles::arm::{humanoid_arm, humanoid_leg, JointKind, ModelKind};
use rapier_muscles::control::{
    GoalController, JointGoal, Reach, STABLE_MARGIN_SHARE, STABLE_SEARCH_STEPS,
};
use rapier_muscles::math::{na, Real};

/// Each joint's window ([`GoalController::reachable`]) is its own range with the other joints'
/// stiffness free: fractions of it asked of both joints at once can lie outside what the muscles
/// hold together. The MuJoCo leg hung at (-0.3, -0.2) rad holds 0.85 of the hip's window with
/// 0.75 of the knee's and the reverse, not 0.85 of both. The controller then holds the goal
/// angles with stiffnesses inside each window, says so (`Reach::StiffnessMoved`), and its
/// activations have the stiffness it reports, at a rest of the static model.
#[test]
fn window_fractions_out_of_reach_together_are_moved_inside_the_windows_and_said() {
    let (_, _, model) = built(&humanoid_leg(ModelKind::Mujoco), JointKind::Impulse);
    let mut controller = GoalController::new(model.clone());
    let pose = [-0.3, -0.2];
    let window = controller.reachable(&pose).unwrap();
    let solve = |controller: &mut GoalController, fractions: [Real; 2]| {
        let goals: Vec<JointGoal> = pose
            .iter()
            .zip(fractions)
            .map(|(&angle, f)| JointGoal::window_fraction(angle, f))
            .collect();
        controller.solve_goals(&goals).unwrap()
    };
    for fractions in [[0.85, 0.75], [0.75, 0.85], [0.8, 0.8]] {
        let output = solve(&mut controller, fractions);
        assert!(output.reachable, "{fractions:?}: {:?}", output.held);
    }
    let output = solve(&mut controller, [0.85, 0.85]);
    assert!(!output.reachable);
    let state = model.state(&pose, &output.activations).unwrap();
    let stiffness = state.stiffness.diagonal();
    for (j, held) in output.held.iter().enumerate() {
        assert_eq!(held.reach, Reach::StiffnessMoved, "joint {j}");
        assert_eq!(held.angle_rad, pose[j]);
        let [stiff, soft] = window.stiffness[j].unwrap();
        let k = held.stiffness_nm_per_rad;
        assert!(
            stiff <= k && k <= soft,
            "joint {j}: {k} outside [{stiff}, {soft}]"
        );
        // The reported stiffness is the activations' (equal in f64; 1e-7 apart in f32).
        assert!(
            (stiffness[j] - k).abs() <= 1e-6 * stiff.abs(),
            "joint {j}: {} vs {k}",
            stiffness[j]
        );
        // At a rest: the torques balance (1e-16 of the scale in f64, 1.6e-7 in f32).
        assert!(
            state.torques_nm[j].abs() <= 1e-6 * state.torque_scale_nm,
            "joint {j}: {} N m",
            state.torques_nm[j]
        );
    }
}

/// Where the muscles balance a pose but no activations hold it with every joint restoring (the
/// MuJoCo arm hung at (0.8, 1.5) rad: an elbow this flexed has no restoring window), a goal
/// taken from the window has no stiffness to take: the answer balances the pose with the least
/// activation and says that the stiffness is not what was asked.
#[test]
fn window_goals_at_a_pose_with_no_restoring_window_are_said_moved() {
    let (_, _, model) = built(&humanoid_arm(ModelKind::Mujoco), JointKind::Impulse);
    let mut controller = GoalController::new(model);
    let pose = [0.8, 1.5];
    let window = controller.reachable(&pose).unwrap();
    assert!(window.balanced);
    assert_eq!(window.stiffness, vec![None, None]);
    for goal in [
        JointGoal::stiffest as fn(Real) -> JointGoal,
        JointGoal::most_compliant,
        |angle| JointGoal::window_fraction(angle, 0.5),
    ] {
        let goals = pose.map(goal);
        let output = controller.solve_goals(&goals).unwrap();
        assert!(!output.reachable, "{goals:?}");
        for (held, angle) in output.held.iter().zip(pose) {
            assert_eq!(held.reach, Reach::StiffnessMoved, "{goals:?}");
            assert_eq!(held.angle_rad, angle);
        }
        assert!(output.torque_residual_nm < 1e-6, "{output:?}");
    }
}

/// The linear leg hung at (0.6, -0.8) rad, asked for 0.75 of each joint's window: each joint
/// restores, their coupling does not (the hip's and the knee's muscles pull on both).
const UNSTABLE_POSE: [Real; 2] = [0.6, -0.8];

fn window_goals(pose: [Real; 2], fraction: Real) -> Vec<JointGoal> {
    pose.iter()
        .map(|&angle| JointGoal::window_fraction(angle, fraction))
        .collect()
}

/// How firmly `activations` rest the arm at `pose`: minus the least restoring eigenvalue of the
/// stiffness matrix's symmetric part, N m/rad (0 unless stable).
fn margin(controller: &GoalController, pose: &[Real], activations: &[Real]) -> Real {
    let model = controller.model();
    if model.stability(pose, activations).unwrap() != Stability::Stable {
        return 0.0;
    }
    let k = model.state(pose, activations).unwrap().stiffness.matrix;
    let n = pose.len();
    let symmetric = na::DMatrix::from_fn(n, n, |a, b| 0.5 * (k[a][b] + k[b][a]));
    -symmetric.symmetric_eigenvalues().max()
}

/// With the stable search on, an answer that rests unstably at the goal angles is replaced by
/// the nearest stiffnesses of the windows whose answer rests stably with at least
/// [`STABLE_MARGIN_SHARE`] of the best margin: checked against every candidate of the grid,
/// solved one by one. Where none is stable (the leg at (1.5, -0.3)) the answer is the one
/// without the search.
#[test]
fn the_stable_search_finds_the_nearest_firmly_stable_stiffness_in_the_windows() {
    let (_, _, model) = built(&humanoid_leg(ModelKind::Linear), JointKind::Impulse);
    let mut plain = GoalController::new(model.clone());
    let mut searching = GoalController::new(model);
    searching.set_stable_search(true);
    let goals = window_goals(UNSTABLE_POSE, 0.75);
    let first = plain.solve_goals(&goals).unwrap();
    assert!(first.reachable);
    assert_ne!(plain.stability(&first).unwrap(), Stability::Stable);
    let stable = searching.solve_goals(&goals).unwrap();
    assert!(!stable.reachable);
    for (held, angle) in stable.held.iter().zip(UNSTABLE_POSE) {
        assert_eq!(held.angle_rad, angle);
        assert_eq!(held.reach, Reach::StiffnessMoved, "{:?}", stable.held);
    }
    // Its stiffness error is against the goals asked (which the first answer met).
    let moved = (0..2)
        .map(|j| (stable.held[j].stiffness_nm_per_rad - first.held[j].stiffness_nm_per_rad).abs())
        .fold(0.0, Real::max);
    assert!(moved > 1.0);
    assert!((stable.stiffness_residual_nm_per_rad - moved).abs() <= 1e-4 * moved);
    let window = plain.reachable(&UNSTABLE_POSE).unwrap();
    let fractions = |held: &[rapier_muscles::control::HeldGoal]| -> Vec<Real> {
        (0..2)
            .map(|j| window.fraction_of(j, held[j].stiffness_nm_per_rad).unwrap())
            .collect()
    };
    let (asked, found) = (fractions(&first.held), fractions(&stable.held));
    let distance = |f: &[Real]| (0..2).map(|j| (f[j] - asked[j]).powi(2)).sum::<Real>();
    // Every candidate of the grid, solved with its exact stiffnesses: its distance, margin.
    let steps = STABLE_SEARCH_STEPS;
    let grid: Vec<(Real, Real)> = (0..=steps)
        .flat_map(|i| (0..=steps).map(move |k| [i, k].map(|s| s as Real / steps as Real)))
        .map(|f| {
            let exact: Vec<JointGoal> = (0..2)
                .map(|j| JointGoal::exact(UNSTABLE_POSE[j], window.at_fraction(j, f[j]).unwrap()))
                .collect();
            let output = plain.solve_goals(&exact).unwrap();
            let firm = if output.reachable {
                margin(&plain, &UNSTABLE_POSE, &output.activations)
            } else {
                0.0
            };
            (distance(&f), firm)
        })
        .collect();
    let best = grid.iter().map(|g| g.1).fold(0.0, Real::max);
    let found_margin = margin(&plain, &UNSTABLE_POSE, &stable.activations);
    eprintln!(
        "asked {asked:?}, taken {found:?}: margin {found_margin:.2} of the best {best:.2} N m/rad"
    );
    assert!(found_margin >= STABLE_MARGIN_SHARE * best);
    // The taken stiffnesses are a point of the grid (to rounding); every nearer one is not
    // firm enough.
    let taken: Vec<Real> = found
        .iter()
        .map(|f| (f * steps as Real).round() / steps as Real)
        .collect();
    assert!(found.iter().zip(&taken).all(|(f, t)| (f - t).abs() < 1e-4));
    for &(d, firm) in &grid {
        if d < distance(&taken) {
            assert!(
                firm < STABLE_MARGIN_SHARE * best,
                "a nearer candidate is firm: {firm}"
            );
        }
    }
    // No stable candidate: the answer as without the search.
    let goals = window_goals([1.5, -0.3], 0.75);
    assert_eq!(
        searching.solve_goals(&goals).unwrap(),
        plain.solve_goals(&goals).unwrap()
    );
}

/// The leg that leaves [`UNSTABLE_POSE`] without the search (0.21 rad off after a minute,
/// `hung_limbs_rest_at_goals_whose_answer_is_stable_and_leave_the_others`) rests there with
/// it: the goal moved there over 10 s from hanging straight and held, on both joint kinds. It
/// creeps there: the taken answer's margin, 3.6 N m/rad, against the muscles' damping is
/// about 10 s per e-fold (2.5e-3 rad off after 60 s), so it is held for 150 s.
#[test]
fn a_hung_leg_rests_where_the_stable_search_holds_it() {
    for kind in [JointKind::Impulse, JointKind::Multibody] {
        let (mut world, mut muscles, model) = built(&humanoid_leg(ModelKind::Linear), kind);
        let mut controller = GoalController::new(model.clone());
        controller.set_stable_search(true);
        for frame in 0..9000 {
            let ramp = (frame as Real / 600.0).min(1.0);
            let pose = UNSTABLE_POSE.map(|q| q * ramp);
            controller.sync(&mut world, &mut muscles).unwrap();
            let output = controller.solve_goals(&window_goals(pose, 0.75)).unwrap();
            controller.apply(&output, &mut muscles).unwrap();
            muscles.step_world(&mut world).unwrap();
            world.step();
            if frame % 300 == 0 {
                eprintln!(
                    "{} s: {:?} held {:?} {:?}",
                    frame / 60,
                    model.joint_angles(&world),
                    output
                        .held
                        .iter()
                        .map(|h| (h.stiffness_nm_per_rad, h.reach))
                        .collect::<Vec<_>>(),
                    controller.stability(&output).unwrap()
                );
            }
        }
        let angles = model.joint_angles(&world);
        let error = (0..2)
            .map(|j| (angles[j] - UNSTABLE_POSE[j]).abs())
            .fold(0.0, Real::max);
        eprintln!("{kind:?}: {angles:?}, off by {error:.1e} rad");
        let tolerance = match kind {
            JointKind::Impulse => 2e-3,
            JointKind::Multibody => 1e-4,
        };
        assert!(error < tolerance, "{kind:?}: {angles:?}");
    }
}
