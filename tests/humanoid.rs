//! The humanoid presets (`arm::humanoid_arm`, `arm::humanoid_leg`): each muscle turns the joints
//! it is named for the way its name says over the whole box of joint limits, at a moment arm a
//! human's could have; linear muscles pull their peak force at full activation and rest length;
//! hung from a fixed torso under gravity, both limbs in both muscle models are held by the goal
//! controller at poses across their range.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;

use common::humanoid::{built, HANG_RAD};
use rapier_muscles::analysis::Stability;
use rapier_muscles::arm::{humanoid_arm, humanoid_leg, ArmBuilder, ArmSpec, JointKind, ModelKind};
use rapier_muscles::control::{GoalController, JointGoal};
use rapier_muscles::math::Real;
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

/// Per muscle of each preset, the sign of its moment arm on each joint: +1 turns the joint to
/// positive angles (flexes the shoulder, elbow and hip; extends the knee), 0 spans it not.
fn named_actions(spec: &ArmSpec) -> Vec<[Real; 2]> {
    spec.muscles
        .iter()
        .map(|m| match m.name.as_str() {
            "deltoid_anterior" | "iliopsoas" => [1.0, 0.0],
            "deltoid_posterior" | "gluteus" => [-1.0, 0.0],
            "biceps" => [1.0, 1.0],
            "brachialis" | "vasti" => [0.0, 1.0],
            "triceps" | "hamstrings" => [-1.0, -1.0],
            "rectus_femoris" => [1.0, 1.0],
            other => panic!("no action named for {other}"),
        })
        .collect()
}

#[test]
fn every_muscle_turns_its_joints_as_named_over_the_whole_range() {
    for spec in [
        humanoid_arm(ModelKind::Linear),
        humanoid_leg(ModelKind::Linear),
    ] {
        let (_, _, model) = built(&spec, JointKind::Impulse);
        let actions = named_actions(&spec);
        let [a, b] = [spec.joints[0].limits_rad, spec.joints[1].limits_rad];
        let steps = 40;
        for i in 0..=steps {
            for k in 0..=steps {
                let t = |limits: [Real; 2], s: usize| {
                    limits[0] + (limits[1] - limits[0]) * s as Real / steps as Real
                };
                let pose = [t(a, i), t(b, k)];
                let geometry = model.geometry(&pose);
                for (m, action) in actions.iter().enumerate() {
                    let arms = geometry.moment_arms(m);
                    for j in 0..2 {
                        if action[j] == 0.0 {
                            // Zero to rounding: a few EPS of the paths' metre lengths.
                            assert!(
                                arms[j].abs() < 64.0 * Real::EPSILON,
                                "{} at {pose:?}: {} m",
                                spec.muscles[m].name,
                                arms[j]
                            );
                        } else {
                            // A human's moment arms: about 0.5 to 8 cm (measured 6.4 mm to
                            // 8.0 cm here).
                            let arm = arms[j] * action[j];
                            assert!(
                                (0.005..0.09).contains(&arm),
                                "{} on joint {j} at {pose:?}: {arm} m",
                                spec.muscles[m].name
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn a_linear_muscle_pulls_its_peak_force_at_full_activation_and_rest_length() {
    let peaks = [
        ("deltoid_anterior", 700.0),
        ("deltoid_posterior", 700.0),
        ("biceps", 600.0),
        ("brachialis", 700.0),
        ("triceps", 1000.0),
        ("iliopsoas", 1500.0),
        ("gluteus", 2000.0),
        ("rectus_femoris", 1200.0),
        ("vasti", 3500.0),
        ("hamstrings", 2500.0),
    ];
    for spec in [
        humanoid_arm(ModelKind::Linear),
        humanoid_leg(ModelKind::Linear),
    ] {
        let (_, _, model) = built(&spec, JointKind::Impulse);
        // Balanced at zero angles: every muscle at its rest length there.
        let full = model.max_activations();
        let state = model.state(&[0.0, 0.0], &full).unwrap();
        for (muscle, steady) in spec.muscles.iter().zip(&state.muscles) {
            let peak = peaks.iter().find(|(n, _)| *n == muscle.name).unwrap().1;
            assert!(
                (steady.tension_n - peak).abs() <= 8.0 * Real::EPSILON * peak,
                "{}: {} N",
                muscle.name,
                steady.tension_n
            );
        }
    }
    for spec in [
        humanoid_arm(ModelKind::Mujoco),
        humanoid_leg(ModelKind::Mujoco),
    ] {
        for muscle in &spec.muscles {
            let peak = peaks.iter().find(|(n, _)| *n == muscle.name).unwrap().1;
            assert_eq!(muscle.mujoco.force, Some(peak), "{}", muscle.name);
        }
    }
}

/// Goals at `pose` with each joint's stiffness three quarters of the way from the least to the
/// most restoring of its window (a compliant goal returns slowly), or `None` if the muscles
/// cannot hold the pose with every joint restoring.
fn stiff_goals(model: &ArmModel, pose: &[Real; 2]) -> Option<Vec<(Real, Real)>> {
    let window = model.stiffness_window(pose).unwrap();
    pose.iter()
        .zip(&window.stiffness)
        .map(|(&angle, range)| range.map(|[stiff, soft]| (angle, soft + 0.75 * (stiff - soft))))
        .collect()
}

/// Hung from a fixed torso under gravity, each limb is given goals at poses across its range
/// ([`stiff_goals`]), moved there over 10 s from hanging straight (slowly: a limb far from its goal can fall into another rest of the goal's activations) (through unstable answers on the
/// way for some: those are not asserted) and held for 90 s (a compliant knee takes a minute to settle to 1e-4 rad). Where the controller's answer is a stable rest of the static model
/// (`GoalController::stability`), the limb rests at the goal (impulse joints: to 2e-3 rad,
/// their compliance; multibody joints: to 1e-4 rad); where it is unstable (the diagonal
/// restores, the joints' coupling does not), the limb leaves the goal.
#[test]
fn hung_limbs_rest_at_goals_whose_answer_is_stable_and_leave_the_others() {
    // (The MuJoCo leg at (1.2, -1.5) is left out: the limb approaching it falls behind, out of
    // its rest's basin; `a_stable_answer_holds_a_limb_in_its_basin_not_one_left_behind`.)
    type Preset = fn(ModelKind) -> ArmSpec;
    let cases: [(Preset, &[[Real; 2]]); 2] = [
        (
            humanoid_arm,
            &[[0.3, 0.5], [0.8, 1.5], [-0.5, 0.2], [0.9, 0.3], [0.0, 1.0]],
        ),
        (
            humanoid_leg,
            &[[0.3, -0.6], [-0.3, -0.2], [1.5, -0.3], [0.6, -0.8]],
        ),
    ];
    for (preset, poses) in cases {
        for model_kind in [ModelKind::Linear, ModelKind::Mujoco] {
            let spec = preset(model_kind);
            let mut stable = 0;
            for kind in [JointKind::Impulse, JointKind::Multibody] {
                for &pose in poses {
                    let (mut world, mut muscles, model) = built(&spec, kind);
                    let Some(goals) = stiff_goals(&model, &pose) else {
                        continue;
                    };
                    let mut controller = GoalController::new(model.clone());
                    let mut verdict = None;
                    let mut wanted = goals.clone();
                    let mut unstable_on_the_way = false;
                    for frame in 0..6000 {
                        // The first 10 s move the goal there from hanging straight, as a game
                        // moves a pose; then it stays.
                        let ramp = (frame as Real / 600.0).min(1.0);
                        if ramp < 1.0 {
                            let between = [pose[0] * ramp, pose[1] * ramp];
                            if let Some(on_the_way) = stiff_goals(&model, &between) {
                                wanted = on_the_way;
                            }
                        } else {
                            wanted.clone_from(&goals);
                        }
                        controller.sync(&mut world, &mut muscles).unwrap();
                        let output = controller.solve(&wanted).unwrap();
                        let stability = controller.stability(&output).unwrap();
                        if ramp == 1.0 {
                            assert!(output.reachable, "{} at {pose:?}", spec.name);
                            verdict.get_or_insert(stability);
                        } else {
                            unstable_on_the_way |= stability != Stability::Stable;
                        }
                        controller.apply(&output, &mut muscles).unwrap();
                        muscles.step_world(&mut world).unwrap();
                        world.step();
                    }
                    let angles = model.joint_angles(&world);
                    let error = (0..2)
                        .map(|j| (angles[j] - pose[j]).abs())
                        .fold(0.0, Real::max);
                    let verdict = verdict.unwrap();
                    eprintln!(
                        "{} ({model_kind:?}, {kind:?}): {pose:?} at {:?} N m/rad, {verdict:?}{}: off by {error:.1e} rad",
                        spec.name,
                        goals.iter().map(|g| (g.1 * 10.0).round() / 10.0).collect::<Vec<_>>(),
                        if unstable_on_the_way { " (unstable on the way)" } else { "" },
                    );
                    let tolerance = match kind {
                        JointKind::Impulse => 2e-3,
                        JointKind::Multibody => 1e-4,
                    };
                    match verdict {
                        // An unstable pose on the way can have thrown the limb into another rest.
                        Stability::Stable if unstable_on_the_way => {
                            stable += usize::from(error < tolerance);
                        }
                        Stability::Stable => {
                            assert!(error < tolerance, "{} at {pose:?}: {angles:?}", spec.name);
                            stable += 1;
                        }
                        _ => assert!(error > 1e-2, "{} at {pose:?}: {angles:?}", spec.name),
                    }
                }
            }
            // Two poses or more on either joint kind (measured: the arm 4 of 5 in the linear
            // model and 3 in MuJoCo's, the leg 2 and 4 of 4).
            assert!(
                stable >= 4,
                "{} ({model_kind:?}): {stable} stable holds",
                spec.name
            );
        }
    }
}

/// Holds the arm at `goals` for 30 s: the first answer's reachability and stability, and the
/// farthest joint's distance from its goal angle at the end, rad.
fn hold_for_30_s(
    (world, muscles, model): (&mut PhysicsWorld, &mut MuscleSet, &ArmModel),
    controller: &mut GoalController,
    goals: &[JointGoal],
) -> ((bool, Stability), Real) {
    let mut verdict = None;
    for _ in 0..60 * 30 {
        controller.sync(world, muscles).unwrap();
        let output = controller.solve_goals(goals).unwrap();
        verdict.get_or_insert((output.reachable, controller.stability(&output).unwrap()));
        controller.apply(&output, muscles).unwrap();
        muscles.step_world(world).unwrap();
        world.step();
    }
    let angles = model.joint_angles(world);
    let error = goals
        .iter()
        .zip(&angles)
        .map(|(goal, angle)| (angle - goal.angle_rad).abs())
        .fold(0.0, Real::max);
    (verdict.unwrap(), error)
}

/// Goals that jump between poses of the hung arm (as a game's pose changes), each joint at
/// three quarters of its stiffness window there (`JointGoal::window_fraction`): every answer is
/// a stable rest (`GoalController::stability`), and the arm gets to each pose from the last. A
/// fixed stiffness (the first pose's) is an unstable answer at the second pose in MuJoCo's
/// model, and the arm falls into another rest there.
#[test]
fn goals_that_follow_the_window_take_the_arm_from_pose_to_pose() {
    let poses: [[Real; 2]; 4] = [[-0.5, 0.2], [0.3, 0.5], [0.0, 1.0], [-0.5, 0.2]];
    for model_kind in [ModelKind::Linear, ModelKind::Mujoco] {
        for kind in [JointKind::Impulse, JointKind::Multibody] {
            let (mut world, mut muscles, model) = built(&humanoid_arm(model_kind), kind);
            let mut controller = GoalController::new(model.clone());
            for pose in poses {
                let goals = pose.map(|angle| JointGoal::window_fraction(angle, 0.75));
                // 30 s at each pose: the linear elbow at (0, 1) returns slowly (measured: within
                // 1e-2 rad after 14 s at 0.9 of its window, 1.4e-2 off after 20 s at 0.75).
                let arm = (&mut world, &mut muscles, &model);
                let (verdict, error) = hold_for_30_s(arm, &mut controller, &goals);
                let what = format!("{model_kind:?} arm on {kind:?} joints at {pose:?}");
                assert_eq!(verdict, (true, Stability::Stable), "{what}");
                assert!(error < 1e-2, "{what}: {error:.1e} rad off");
            }
        }
    }
    // The first pose's stiffness held fixed, in MuJoCo's model: unstable at the second pose.
    let (mut world, mut muscles, model) =
        built(&humanoid_arm(ModelKind::Mujoco), JointKind::Impulse);
    let window = model.stiffness_window(&poses[0]).unwrap();
    let first: Vec<Real> = window
        .stiffness
        .iter()
        .map(|range| range.map_or(Real::NAN, |[stiff, soft]| soft + 0.75 * (stiff - soft)))
        .collect();
    let mut controller = GoalController::new(model.clone());
    for pose in &poses[..2] {
        let goals: Vec<JointGoal> = (0..2)
            .map(|j| JointGoal::exact(pose[j], first[j]))
            .collect();
        let arm = (&mut world, &mut muscles, &model);
        let ((_, stability), error) = hold_for_30_s(arm, &mut controller, &goals);
        // Measured: stable at the first pose (4e-6 rad off), unstable at the second, where the
        // arm rests at (0.397, 0.199), 0.30 rad off.
        let stable = *pose == poses[0];
        let expected = if stable {
            Stability::Stable
        } else {
            Stability::Unstable
        };
        assert_eq!(stability, expected, "a fixed stiffness at {pose:?}");
        assert_eq!(
            error < 1e-2,
            stable,
            "a fixed stiffness at {pose:?}: {error} rad off"
        );
    }
}

/// The most torque away from joint `j`'s limit `side` (0 lower, 1 upper) over every choice of
/// each muscle at 0 or at its maximum (what `largest_torque_nm` finds without the search).
fn largest_torque_by_search(model: &ArmModel, pose: &[Real], j: usize, side: usize) -> Real {
    let (m, max) = (model.muscle_count(), model.max_activations());
    let away = if side == 0 { 1.0 } else { -1.0 };
    (0..1u32 << m)
        .map(|choice| {
            let a: Vec<Real> = (0..m)
                .map(|k| if choice >> k & 1 == 1 { max[k] } else { 0.0 })
                .collect();
            away * model.state(pose, &a).unwrap().torques_nm[j]
        })
        .fold(Real::NEG_INFINITY, Real::max)
}

/// Hung under gravity, each joint of each preset at either limit with the other joint anywhere
/// in its range (21 poses): some activations turn it off the limit, in both models, so a hit
/// cannot leave a limb held at a limit by its own muscles. The paper's two-link arm with limits
/// of +-pi/2 (the game arm of the hit tests) cannot leave 44 of its 84 such poses: near its
/// limits a muscle's line crosses the joint or both of a joint's muscles go slack.
#[test]
fn every_limit_of_the_presets_can_be_left_at_every_pose() {
    let mut game = rapier_muscles::arm::two_dof();
    for body in &mut game.bodies {
        body.mass_kg = 0.96;
    }
    let limbs = [
        (humanoid_arm(ModelKind::Linear), 1.0, HANG_RAD),
        (humanoid_arm(ModelKind::Mujoco), 1.0, HANG_RAD),
        (humanoid_leg(ModelKind::Linear), 1.0, HANG_RAD),
        (humanoid_leg(ModelKind::Mujoco), 1.0, HANG_RAD),
        (game, 300.0, 0.0),
    ];
    for (limb, (spec, strength, turned)) in limbs.into_iter().enumerate() {
        let mut world = PhysicsWorld::new();
        let mut muscles = MuscleSet::new();
        let arm = ArmBuilder::new(spec.clone())
            .strength(strength)
            .turned(turned)
            .build(&mut world, &mut muscles)
            .unwrap();
        let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
        let mut trapped = 0;
        for j in 0..2 {
            let other = model.limits_rad(1 - j);
            for (side, limit) in model.limits_rad(j).into_iter().enumerate() {
                for step in 0..=20 {
                    let mut pose = [0.0; 2];
                    pose[j] = limit;
                    pose[1 - j] = other[0] + (other[1] - other[0]) * step as Real / 20.0;
                    let largest = model.largest_torque_nm(&pose, j, side == 0).unwrap();
                    let searched = largest_torque_by_search(&model, &pose, j, side);
                    // The same terms summed: rounding of the largest, a muscle's torque (at most
                    // the gluteus' 2 kN on its 7.4 cm moment arm, under 200 N m; measured equal).
                    let rounding: Real = if cfg!(feature = "f64") { 1e-12 } else { 1e-5 };
                    assert!(
                        (largest - searched).abs() <= rounding * 200.0,
                        "{}: {largest} against {searched}",
                        spec.name
                    );
                    // No torque off the limit beyond rounding (hanging straight down at a limit,
                    // the muscles slack, nothing turns the joint either way).
                    trapped += usize::from(largest <= rounding * 200.0);
                }
            }
        }
        let expected = if limb == 4 { 44 } else { 0 };
        let error = model.largest_torque_nm(&[0.0; 2], 2, true).unwrap_err();
        assert_eq!(
            error.to_string(),
            "joint 2: the arm has 2 joint(s), numbered from 0"
        );
        assert!(model.largest_torque_nm(&[Real::NAN, 0.0], 0, true).is_err());
        assert_eq!(trapped, expected, "{}: {trapped} of 84 poses", spec.name);
    }
}

/// The MuJoCo leg's answer at (1.2, -1.5) rad (0.75 of each window) is a stable rest, and a leg
/// placed there stays. Moved there over 10 s from hanging straight, the leg falls 0.4 rad behind
/// its goal (the muscles far from the lengths they are activated for), and the goal's
/// activations have another rest, on the knee's limit, that it falls into and keeps: a stable
/// answer holds a limb within its basin.
#[test]
fn a_stable_answer_holds_a_limb_in_its_basin_not_one_left_behind() {
    let goal: [Real; 2] = [1.2, -1.5];
    let spec = humanoid_leg(ModelKind::Mujoco);
    let knee_limit = spec.joints[1].limits_rad[1];
    for placed in [true, false] {
        let (mut world, mut muscles, model) = built(&spec, JointKind::Impulse);
        if placed {
            let bodies: Vec<_> = model.child_bodies().collect();
            for (pose, body) in model.child_poses(&goal).into_iter().zip(bodies) {
                world.bodies[body].set_position(pose, true);
            }
        }
        let mut controller = GoalController::new(model.clone());
        for frame in 0..60 * 30 {
            let ramp = if placed {
                1.0
            } else {
                (frame as Real / 600.0).min(1.0)
            };
            let goals = goal.map(|q| JointGoal::window_fraction(q * ramp, 0.75));
            controller.sync(&mut world, &mut muscles).unwrap();
            let output = controller.solve_goals(&goals).unwrap();
            if ramp == 1.0 {
                assert!(output.reachable);
                assert_eq!(controller.stability(&output).unwrap(), Stability::Stable);
            }
            controller.apply(&output, &mut muscles).unwrap();
            muscles.step_world(&mut world).unwrap();
            world.step();
        }
        let angles = model.joint_angles(&world);
        eprintln!("placed {placed}: {angles:?}");
        if placed {
            // Impulse joints: their compliance, 2e-3 rad at most (measured 1e-5 after 30 s).
            assert!(
                (0..2).all(|j| (angles[j] - goal[j]).abs() < 2e-3),
                "{angles:?}"
            );
        } else {
            // At the knee's upper limit, the hip at 0.17 rad: 1 rad and more off the goal.
            assert!((angles[1] - knee_limit).abs() < 1e-2, "{angles:?}");
            assert!((angles[0] - goal[0]).abs() > 1.0, "{angles:?}");
        }
    }
}
