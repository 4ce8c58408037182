//! Arms with MuJoCo's muscle through the whole stack: the analytic stiffness against finite
//! differences in the world, and the step in game worlds (both joint kinds and body forces, any
//! dt, the descending limb) staying finite, pulling only, and resting where the static model says.
#![cfg(feature = "f64")]

mod common;
use common::stiffness::finite_difference_stiffness;
use rapier_muscles::actuation::ForceChannel;
use rapier_muscles::analysis::SolverSettings;
use rapier_muscles::arm::{two_dof, ArmBuilder, ArmHandles, ArmSpec, JointKind, Rig};
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::{MuscleModel, MuscleSet};
use rapier_muscles::rapier::prelude::*;

fn model_file(path: &str, gravity: bool) -> ArmSpec {
    let mut spec = ArmSpec::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    spec.simulation.gravity = gravity.then_some([0.0, -9.81]);
    spec
}

/// `true` if a muscle's normalised length at the rig's pose is within `margin` of a break of
/// MuJoCo's piecewise curves (where the stiffness has a kink and finite differences are off).
fn near_a_break(rig: &Rig, margin: f64) -> bool {
    let lengths = rig.muscle_lengths().unwrap();
    rig.muscle_handles()
        .iter()
        .zip(lengths)
        .any(|(&h, length)| {
            let MuscleModel::Mujoco(m) = rig.muscles[h].model() else {
                return false;
            };
            let [lr0, lr1] = m.lengthrange.unwrap();
            let l0 = (lr1 - lr0) / (m.range[1] - m.range[0]);
            let normalised = m.range[0] + (length - lr0) / l0;
            let breaks = [
                m.lmin,
                0.5 * (m.lmin + 1.0),
                1.0,
                0.5 * (1.0 + m.lmax),
                m.lmax,
            ];
            breaks.iter().any(|b| (normalised - b).abs() < margin)
        })
}

#[test]
fn the_analytic_stiffness_equals_finite_differences_in_the_world_to_1e_7() {
    let mut checked = 0;
    for path in [
        "examples/models/one_dof_mujoco.toml",
        "examples/models/two_dof_mujoco.toml",
    ] {
        for gravity in [false, true] {
            let mut rig = Rig::from_spec(&model_file(path, gravity)).unwrap();
            let n = rig.joints().len();
            let m = rig.muscle_handles().len();
            for k in 0..12 {
                let angles: Vec<f64> = (0..n)
                    .map(|j| -1.2 + 0.2 * ((k * (j + 3) + 5 * j) % 13) as f64)
                    .collect();
                let activations: Vec<f64> =
                    (0..m).map(|i| ((k + 2 * i) % 7) as f64 / 6.0).collect();
                rig.set_activations(&activations).unwrap();
                rig.set_joint_angles(&angles).unwrap();
                if near_a_break(&rig, 1e-3) {
                    continue;
                }
                let analytic = rig.static_state().unwrap().stiffness.matrix;
                let fd = finite_difference_stiffness(&mut rig, &angles, 1e-5).unwrap();
                let scale = analytic
                    .iter()
                    .flatten()
                    .fold(0.0f64, |a, k| a.max(k.abs()));
                for i in 0..n {
                    for j in 0..n {
                        let tolerance = (1e-7 * analytic[i][j].abs()).max(1e-9 * scale);
                        assert!(
                            (analytic[i][j] - fd[i][j]).abs() <= tolerance,
                            "{path} gravity {gravity} at {angles:?} {activations:?}: k[{i}][{j}] {} vs {}",
                            analytic[i][j],
                            fd[i][j]
                        );
                    }
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 30, "{checked} poses checked");
}

/// The paper's 2DOF geometry as a game arm: 1 kg limbs under gravity, MuJoCo muscles of peak
/// force `force_n` over `range`.
fn game_arm(
    kind: JointKind,
    dt_secs: f64,
    iterations: usize,
    force_n: f64,
    range: [f64; 2],
) -> (PhysicsWorld, MuscleSet, ArmHandles) {
    let mut spec = two_dof().with_mujoco_muscles(force_n, range);
    for body in &mut spec.bodies {
        body.mass_kg = 1.0;
    }
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::new(0.0, -9.81);
    world.integration_parameters.dt = dt_secs;
    world.integration_parameters.num_solver_iterations = iterations;
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(spec)
        .joint_kind(kind)
        .strength(1.0)
        .build(&mut world, &mut muscles)
        .unwrap();
    // The force-velocity curve damps the approach to rest (a time constant of seconds), slower
    // than Rapier's sleep threshold: keep the limbs awake to see where they come to rest.
    for &body in &arm.bodies {
        *world.bodies[body].activation_mut() = RigidBodyActivation::cannot_sleep();
    }
    (world, muscles, arm)
}

struct Run {
    angles: Vec<f64>,
    /// The largest joint rate over the last second, rad/s.
    rate_last_second: f64,
    /// The largest tension over the run, N.
    tension_max: f64,
    /// The smallest tension over the run, N.
    tension_min: f64,
}

fn run(
    world: &mut PhysicsWorld,
    muscles: &mut MuscleSet,
    arm: &ArmHandles,
    activations: &[f64],
    secs: f64,
) -> Run {
    let model = ArmModel::new(world, muscles, &arm.joints, &arm.muscles).unwrap();
    for (&h, &a) in arm.muscles.iter().zip(activations) {
        muscles.set_activation(h, a).unwrap();
    }
    let dt = world.integration_parameters.dt;
    let steps = (secs / dt).round() as usize;
    let last = (1.0 / dt).round() as usize;
    let mut result = Run {
        angles: Vec::new(),
        rate_last_second: 0.0,
        tension_max: 0.0,
        tension_min: f64::INFINITY,
    };
    let mut previous = model.joint_angles(world);
    for step in 0..steps {
        muscles.step_world(world).unwrap();
        world.step();
        let angles = model.joint_angles(world);
        assert!(
            angles.iter().all(|a| a.is_finite()),
            "step {step}: {angles:?}"
        );
        for (_, m) in muscles.iter() {
            assert!(m.tension().is_finite());
            result.tension_max = result.tension_max.max(m.tension());
            result.tension_min = result.tension_min.min(m.tension());
        }
        if step + last >= steps {
            for (a, b) in angles.iter().zip(&previous) {
                result.rate_last_second = result.rate_last_second.max(((a - b) / dt).abs());
            }
        }
        previous = angles;
    }
    result.angles = previous;
    result
}

#[test]
fn a_mujoco_arm_comes_to_rest_at_any_dt_on_both_joint_kinds() {
    let activations = [0.8, 0.3, 0.5, 0.4];
    for kind in [JointKind::Multibody, JointKind::Impulse] {
        for (dt, iterations) in [
            (1.0 / 240.0, 4),
            (1.0 / 60.0, 4),
            (1.0 / 60.0, 1),
            (1.0 / 30.0, 1),
            (0.1, 1),
        ] {
            // At dt 0.1 and one solver iteration Rapier's impulse joints come apart under these
            // forces with either muscle model (their anchors end centimetres apart; the arm
            // swings at its joint limit).
            if kind == JointKind::Impulse && dt > 0.05 {
                continue;
            }
            let (mut world, mut muscles, arm) = game_arm(kind, dt, iterations, 200.0, [0.65, 0.95]);
            let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
            let rest = model
                .equilibrium(&activations, &[0.0, 0.0], &SolverSettings::default())
                .unwrap();
            let outcome = run(&mut world, &mut muscles, &arm, &activations, 30.0);
            assert!(outcome.tension_min >= 0.0, "a muscle pushed");
            // Peak force times fvmax plus the passive force at lmax bounds any tension.
            assert!(
                outcome.tension_max <= 200.0 * (1.2 + 1.3 * 1.5),
                "{}",
                outcome.tension_max
            );
            let off = outcome
                .angles
                .iter()
                .zip(&rest.angles_rad)
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            eprintln!("{kind:?} dt {dt:.4} iterations {iterations}: {off:.2e} rad off the static rest {:?}, rate {:.1e} rad/s, tension <= {:.1} N", rest.angles_rad, outcome.rate_last_second, outcome.tension_max);
            // Both joint kinds rest where the static model says (measured: 1e-13 rad), impulse
            // joints too: the motors carry the solver's drift rate and the paths leave out the
            // joints' give between their anchors (see `actuation::motors`).
            assert!(
                off <= 1e-9,
                "{kind:?} dt {dt} x{iterations}: {:?} vs {:?}",
                outcome.angles,
                rest.angles_rad
            );
            assert!(
                outcome.rate_last_second <= 1e-3,
                "{kind:?} dt {dt} x{iterations}: still moving at {} rad/s",
                outcome.rate_last_second
            );
        }
    }
}

#[test]
fn body_forces_drive_mujoco_muscles_to_the_same_rest() {
    let activations = [0.8, 0.3, 0.5, 0.4];
    let (mut world, mut muscles, arm) =
        game_arm(JointKind::Multibody, 1.0 / 240.0, 4, 200.0, [0.65, 0.95]);
    muscles.set_force_channel(ForceChannel::BodyForces);
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let rest = model
        .equilibrium(&activations, &[0.0, 0.0], &SolverSettings::default())
        .unwrap();
    let outcome = run(&mut world, &mut muscles, &arm, &activations, 20.0);
    let off = outcome
        .angles
        .iter()
        .zip(&rest.angles_rad)
        .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
    eprintln!("body forces: {off:.2e} rad off the static rest");
    assert!(off <= 1e-6, "{:?} vs {:?}", outcome.angles, rest.angles_rad);
}

#[test]
fn the_descending_limb_does_not_destabilise_the_step() {
    // Full co-contraction with every muscle past its optimum: the force-length slope is negative.
    for kind in [JointKind::Multibody, JointKind::Impulse] {
        for (dt, iterations) in [(1.0 / 60.0, 1), (1.0 / 30.0, 1), (1.0 / 30.0, 4)] {
            let rate_after = |secs: f64| {
                let (mut world, mut muscles, arm) =
                    game_arm(kind, dt, iterations, 400.0, [1.1, 1.5]);
                let outcome = run(&mut world, &mut muscles, &arm, &[1.0; 4], secs);
                assert!(outcome.tension_min >= 0.0);
                assert!(
                    outcome.tension_max <= 400.0 * (1.2 + 1.3 * 1.5),
                    "{}",
                    outcome.tension_max
                );
                outcome.rate_last_second
            };
            let (early, late) = (rate_after(60.0), rate_after(120.0));
            eprintln!("descending limb {kind:?} dt {dt:.4} x{iterations}: rate {early:.1e} rad/s after 60 s, {late:.1e} after 120 s");
            // At rest, except on impulse joints at one solver iteration and dt 1/30, where the arm
            // at its joint limit keeps a swing of Rapier's limit that does not grow.
            if kind == JointKind::Impulse && iterations == 1 && dt > 0.02 {
                assert!(late <= 1.01 * early && late < 1.0, "{late} after {early}");
            } else {
                assert!(late <= 1e-3, "{kind:?} dt {dt} x{iterations}: {late} rad/s");
            }
        }
    }
}

#[test]
fn the_goal_controller_holds_mujoco_arms_at_goals_inside_the_window() {
    use rapier_muscles::control::GoalController;
    let mut reached = 0;
    for pose in [[0.0, 0.0], [0.4, -0.4], [-0.4, 0.4], [0.8, 0.2]] {
        let (mut world, mut muscles, arm) =
            game_arm(JointKind::Multibody, 1.0 / 60.0, 4, 300.0, [0.65, 0.95]);
        let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
        let window = model.stiffness_window(&pose).unwrap();
        let Some(goals) = (0..2)
            .map(|j| window.stiffness[j].map(|[a, b]| (pose[j], 0.5 * (a + b))))
            .collect::<Option<Vec<_>>>()
        else {
            continue;
        };
        let mut controller = GoalController::new(model.clone());
        let output = controller.solve(&goals).unwrap();
        if !output.reachable {
            continue;
        }
        controller.apply(&output, &mut muscles).unwrap();
        let outcome = run(&mut world, &mut muscles, &arm, &output.activations, 20.0);
        let state = model.state(&outcome.angles, &output.activations).unwrap();
        for j in 0..2 {
            assert!(
                (outcome.angles[j] - pose[j]).abs() < 1e-6,
                "{pose:?}: {:?}",
                outcome.angles
            );
            let k = state.stiffness.matrix[j][j];
            assert!(
                (k - goals[j].1).abs() < 1e-6 * goals[j].1.abs(),
                "{k} vs {:?}",
                goals[j]
            );
        }
        reached += 1;
    }
    assert!(reached >= 3, "{reached} of 4 goals reached");
}

#[test]
fn a_set_of_mujoco_muscles_saves_and_restores_bit_for_bit() {
    let (mut world, mut muscles, arm) =
        game_arm(JointKind::Impulse, 1.0 / 60.0, 4, 300.0, [0.65, 0.95]);
    for (&h, a) in arm.muscles.iter().zip([0.7, 0.2, 0.5, 0.4]) {
        muscles.set_activation(h, a).unwrap();
    }
    for _ in 0..30 {
        muscles.step_world(&mut world).unwrap();
        world.step();
    }
    let saved = (
        serde_json::to_string(&world).unwrap(),
        serde_json::to_string(&muscles).unwrap(),
    );
    let mut restored_world: PhysicsWorld = serde_json::from_str(&saved.0).unwrap();
    let mut restored: MuscleSet = serde_json::from_str(&saved.1).unwrap();
    for _ in 0..30 {
        muscles.step_world(&mut world).unwrap();
        world.step();
        restored.step_world(&mut restored_world).unwrap();
        restored_world.step();
    }
    for ((_, a), (_, b)) in muscles.iter().zip(restored.iter()) {
        assert_eq!(a.tension().to_bits(), b.tension().to_bits());
        assert_eq!(a.act().to_bits(), b.act().to_bits());
        assert_eq!(a.model(), b.model());
    }
}

#[test]
fn equilibria_the_inverse_and_the_audit_take_mujoco_arms() {
    use rapier_muscles::analysis::inverse::{audit, inverse, InverseSettings};
    use rapier_muscles::analysis::pps::{calibrate, CalibrationSettings};
    use rapier_muscles::analysis::{scan_equilibria, solve_equilibrium, Stability};
    let spec = model_file("examples/models/one_dof_mujoco.toml", true);
    let mut rig = Rig::from_spec(&spec).unwrap();
    let activations = [0.9, 0.6];
    let rest = solve_equilibrium(&mut rig, &activations, &SolverSettings::default()).unwrap();
    // The scan finds the solver's rest among its equilibria.
    let all = scan_equilibria(&mut rig, &activations, 9).unwrap();
    assert!(
        all.iter().any(|e| e.stability == Stability::Stable
            && (e.angles_rad[0] - rest.angles_rad[0]).abs() < 1e-9),
        "{:?} not among {:?}",
        rest.angles_rad,
        all.iter().map(|e| e.angles_rad.clone()).collect::<Vec<_>>()
    );
    // The inverse of that rest's (angle, stiffness) reaches it.
    let goal = [(rest.angles_rad[0], rest.stiffness.matrix[0][0])];
    let found = inverse(&rig, &goal, &InverseSettings::default()).unwrap();
    assert!(found.reachable, "{found:?}");
    assert!(
        (found.reached[0].0 - goal[0].0).abs() < 1e-8
            && (found.reached[0].1 - goal[0].1).abs() < 1e-8 * goal[0].1.abs()
    );
    // PPS calibrates on it and its audit maps an envelope.
    let settings = CalibrationSettings {
        calibrations: 20,
        ..CalibrationSettings::default()
    };
    let calibration = calibrate(&spec, &settings).unwrap();
    let audited = audit(&spec, &calibration.controller, 6, 8, Some(1)).unwrap();
    assert!(!audited.samples.is_empty() && audited.envelopes.len() == 1);
}
