//! A ragdoll hit, dropped on and teleported: a 30 kg box torso resting on a ground with a
//! two-link arm on impulse revolute joints (limits +-pi/2, 0.96 kg limbs, muscles 300x) held at
//! a goal by a synced `GoalController` in Rapier's default loop, with the paper's muscles and
//! with MuJoCo's. After each disturbance the arm must come back to its goal angles within 3 s
//! and not stay at a joint limit; the controller cancels half of the muscles' damping
//! (`GoalController::set_damping_compensation`), without which the return takes up to 4.1 s.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;

use common::game::game_arm_of;
use rapier_muscles::arm::{two_dof, ArmBuilder, ArmHandles, JointKind};
use rapier_muscles::control::{GoalController, JointGoal};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

/// Per joint the goal angle (rad) and stiffness (N m/rad): inside the linear muscles' window.
const GOALS: [(Real, Real); 2] = [(0.1, -20.0), (-0.3, -16.0)];

/// MuJoCo's muscles hold the goal angles with -9.2 N m/rad at the most (the linear muscles'
/// -20 is out of their reach): they get this fraction of their window.
const MUJOCO_WINDOW_FRACTION: Real = 0.9;

/// The fraction of the muscles' damping the controller cancels.
const DAMPING_COMPENSATION: Real = 0.5;

struct Ragdoll {
    world: PhysicsWorld,
    muscles: MuscleSet,
    arm: ArmHandles,
    controller: GoalController,
    goals: [JointGoal; 2],
}

fn ragdoll(mujoco: bool, damping_compensation: Real) -> Ragdoll {
    let mut world = PhysicsWorld::new();
    let ground = world.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(0.0, -0.2)));
    world.insert_collider(ColliderBuilder::cuboid(20.0, 0.1), Some(ground));
    let mut spec = if mujoco {
        two_dof().with_mujoco_muscles(1.0, [0.65, 0.95])
    } else {
        two_dof()
    };
    for body in &mut spec.bodies {
        body.mass_kg = 0.96;
    }
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(spec)
        .joint_kind(JointKind::Impulse)
        .strength(300.0)
        .origin(Vector::new(0.0, 0.8))
        .build(&mut world, &mut muscles)
        .unwrap();
    // The arm's base becomes the torso: a box hanging left of the shoulder, on the ground.
    world.bodies[arm.base].set_body_type(RigidBodyType::Dynamic, true);
    let (half_width, half_height, torso_kg) = (0.25, 0.4, 30.0);
    let torso = ColliderBuilder::cuboid(half_width, half_height)
        .translation(Vector::new(-half_width, -0.3))
        .density(torso_kg / (4.0 * half_width * half_height));
    world.insert_collider(torso, Some(arm.base));
    let colliders = &world.colliders;
    world.bodies[arm.base].recompute_mass_properties_from_colliders(colliders);
    let model = ArmModel::on_moving_root(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let mut controller = GoalController::new(model);
    controller
        .set_damping_compensation(damping_compensation)
        .unwrap();
    let goals = GOALS.map(|(angle, stiffness)| {
        if mujoco {
            JointGoal::window_fraction(angle, MUJOCO_WINDOW_FRACTION)
        } else {
            JointGoal::exact(angle, stiffness)
        }
    });
    Ragdoll {
        world,
        muscles,
        arm,
        controller,
        goals,
    }
}

impl Ragdoll {
    /// One frame of the game loop; the joint angles after it.
    fn frame(&mut self) -> Vec<Real> {
        self.controller
            .sync(&mut self.world, &mut self.muscles)
            .unwrap();
        let output = self.controller.solve_goals(&self.goals).unwrap();
        self.controller.apply(&output, &mut self.muscles).unwrap();
        self.muscles.step_world(&mut self.world).unwrap();
        self.world.step();
        self.controller.model().joint_angles(&self.world)
    }
}

#[derive(Clone, Copy, Debug)]
enum Disturbance {
    /// An impulse of 50 N s, upward, at the forearm's centre of mass.
    Impulse,
    /// A 5 kg ball dropped from 2 m above the forearm.
    Ball,
    /// One body moved by (0.3, 0.3) m: 0 the torso, 1 the upper arm, 2 the forearm.
    Teleport(usize),
}

/// What a disturbance did: seconds from the hit until the arm stayed within 1e-2 rad of its
/// goal angles, the longest time spent at a joint limit, s.
#[derive(Debug)]
struct Recovery {
    back_secs: Real,
    longest_at_limit_secs: Real,
}

fn disturb(mujoco: bool, disturbance: Disturbance, damping_compensation: Real) -> Recovery {
    let mut ragdoll = ragdoll(mujoco, damping_compensation);
    for _ in 0..300 {
        ragdoll.frame();
    }
    let fore = ragdoll.arm.bodies[1];
    let bodies = [ragdoll.arm.base, ragdoll.arm.bodies[0], fore];
    let world = &mut ragdoll.world;
    let mut hit = Some(0);
    match disturbance {
        Disturbance::Impulse => world.bodies[fore].apply_impulse(Vector::new(0.0, 50.0), true),
        Disturbance::Ball => {
            let above = world.bodies[fore].translation() + Vector::new(0.0, 2.0);
            let ball = world.insert_body(RigidBodyBuilder::dynamic().translation(above));
            world.insert_collider(ColliderBuilder::ball(0.1).mass(5.0), Some(ball));
            hit = None;
        }
        Disturbance::Teleport(b) => {
            let mut pose = *world.bodies[bodies[b]].position();
            pose.translation += Vector::new(0.3, 0.3);
            world.bodies[bodies[b]].set_position(pose, true);
        }
    }
    let dt = ragdoll.world.integration_parameters.dt;
    let (mut last_off, mut at_limit, mut longest_at_limit) = (0, 0, 0);
    for frame in 0..(8.0 / dt) as usize {
        let angles = ragdoll.frame();
        assert!(angles.iter().all(|q| q.is_finite()), "{angles:?}");
        // The ball's hit: when the forearm first turns.
        if hit.is_none() && ragdoll.world.bodies[fore].angvel().abs() > 0.5 {
            hit = Some(frame);
        }
        let off = angles
            .iter()
            .zip(GOALS)
            .any(|(q, (goal, _))| (q - goal).abs() > 1e-2);
        if off {
            last_off = frame + 1;
        }
        let limit = std::f64::consts::FRAC_PI_2 as Real - 0.02;
        at_limit = if angles.iter().any(|q| q.abs() > limit) {
            at_limit + 1
        } else {
            0
        };
        longest_at_limit = longest_at_limit.max(at_limit);
    }
    let hit = hit.expect("the ball hits the forearm");
    Recovery {
        back_secs: last_off.saturating_sub(hit) as Real * dt,
        longest_at_limit_secs: longest_at_limit as Real * dt,
    }
}

/// The slowest return allowed, s. The muscles return with the time constant of their damping
/// over the goal stiffness (0.89 s at -16 N m/rad, see
/// [`the_return_is_the_muscles_time_constant_on_either_joint_kind`]): an excursion of 0.5 rad
/// takes 3.5 s to come within 1e-2, and the slowest return measured without compensation is
/// 4.1 s (the torso moved under its arm). With half the damping cancelled the slowest are
/// 2.90 s (linear) and 2.83 s (MuJoCo), both the torso moved.
const RETURN_BOUND_SECS: Real = 3.0;

/// The longest a joint may stay at its limit, s: a hit can throw it there, the muscles must
/// take it off (measured at most 0.63 s, the torso moved under its arm).
const AT_LIMIT_BOUND_SECS: Real = 1.0;

#[test]
fn a_hit_ragdoll_comes_back_to_its_goal_and_does_not_stay_at_a_limit() {
    for mujoco in [false, true] {
        for disturbance in [
            Disturbance::Impulse,
            Disturbance::Ball,
            Disturbance::Teleport(0),
            Disturbance::Teleport(1),
            Disturbance::Teleport(2),
        ] {
            let recovery = disturb(mujoco, disturbance, DAMPING_COMPENSATION);
            let model = if mujoco { "MuJoCo" } else { "linear" };
            eprintln!(
                "{model} muscles, {disturbance:?}: back within 1e-2 rad after {:.2} s, at a limit for {:.2} s at most",
                recovery.back_secs, recovery.longest_at_limit_secs
            );
            assert!(
                recovery.back_secs <= RETURN_BOUND_SECS,
                "{model}, {disturbance:?}: {recovery:?}"
            );
            assert!(
                recovery.longest_at_limit_secs <= AT_LIMIT_BOUND_SECS,
                "{model}, {disturbance:?}: {recovery:?}"
            );
        }
    }
}

/// Seconds until the arm on a fixed base (joints of `kind`) comes within 1e-2 rad of its
/// outer joint's goal stepped by 0.5 rad, with `damping_compensation`.
fn return_after_a_step(kind: JointKind, damping_compensation: Real) -> Real {
    let (mut world, mut muscles, arm) = game_arm_of(kind);
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    let mut controller = GoalController::new(model);
    controller
        .set_damping_compensation(damping_compensation)
        .unwrap();
    let dt = world.integration_parameters.dt;
    // Seconds until the arm stays within 1e-2 rad of `goals`, over `secs`.
    let mut hold = |goals: [(Real, Real); 2], secs: Real| {
        let mut last_off = 0;
        for frame in 0..(secs / dt) as usize {
            controller.sync(&mut world, &mut muscles).unwrap();
            let output = controller.solve(&goals).unwrap();
            assert!(output.reachable);
            controller.apply(&output, &mut muscles).unwrap();
            muscles.step_world(&mut world).unwrap();
            world.step();
            let angles = controller.model().joint_angles(&world);
            if angles
                .iter()
                .zip(goals)
                .any(|(q, (goal, _))| (q - goal).abs() > 1e-2)
            {
                last_off = frame + 1;
            }
        }
        last_off as Real * dt
    };
    hold(GOALS, 20.0);
    let stepped = [GOALS[0], (GOALS[1].0 + 0.5, GOALS[1].1)];
    hold(stepped, 10.0)
}

/// The arm on a fixed base, its outer joint's goal stepped by 0.5 rad: the return takes as
/// long on impulse joints (the muscles on the motors) as on multibody joints (on the joint
/// springs), within 3 % (measured 3.58 and 3.53 s), so the impulse route adds no damping of
/// its own; both are the muscles' decay, about 0.89 s per e-fold. Cancelling half of the
/// muscles' damping takes the return to 0.65 of that on both kinds (measured 2.32 and 2.28
/// s): between the half of a decay set by the dampers alone and the whole of one they take no
/// part in (the series springs' relaxation, `1 / lambda` = 0.24 s, stays).
#[test]
fn the_return_is_the_muscles_time_constant_on_either_joint_kind() {
    let [impulse, multibody] = [JointKind::Impulse, JointKind::Multibody].map(|kind| {
        let times = [0.0, 0.5].map(|compensation| return_after_a_step(kind, compensation));
        eprintln!(
            "{kind:?} joints: within 1e-2 rad of a goal 0.5 rad away after {times:.2?} s (damping compensation 0, 0.5)"
        );
        times
    });
    for (i, (a, b)) in impulse.iter().zip(multibody).enumerate() {
        assert!(
            (a - b).abs() <= 0.03 * b,
            "compensation {i}: {impulse:?} {multibody:?}"
        );
    }
    // Three to four e-folds of the muscles' decay: 0.5 rad to 1e-2 is 3.9 of them.
    assert!((3.0..4.0).contains(&multibody[0]), "{multibody:?}");
    for [whole, compensated] in [impulse, multibody] {
        let ratio = compensated / whole;
        assert!(
            (0.6..0.7).contains(&ratio),
            "{whole} -> {compensated}: {ratio}"
        );
    }
}
