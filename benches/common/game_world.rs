//! The game world of `benches/game.rs` and `benches/game_loop.rs`: 100 two-link arms (0.96 kg
//! limbs, colliders, a ground, gravity, 400 muscles at 300x: the paper's linear ones or MuJoCo's
//! of 300 N) in Rapier's default loop, driven by muscles with activations that change every
//! frame or by hand-written joint torques.

use rapier_muscles::arm::{two_dof, ArmBuilder, ArmHandles, JointHandle, JointKind};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

pub const ARMS: usize = 100;

/// 100 arms in a row over a ground, activated and settled for a second.
pub fn world_of_arms(kind: JointKind) -> (PhysicsWorld, MuscleSet, Vec<ArmHandles>) {
    world_of(kind, false)
}

/// [`world_of_arms`] with MuJoCo muscles of 1 N peak force times the strength, over the range
/// [0.65, 0.95], if `mujoco`.
pub fn world_of(kind: JointKind, mujoco: bool) -> (PhysicsWorld, MuscleSet, Vec<ArmHandles>) {
    let mut world = PhysicsWorld::new();
    let ground = world.insert_body(RigidBodyBuilder::fixed().translation(Vector::new(0.0, -1.5)));
    world.insert_collider(ColliderBuilder::cuboid(200.0, 0.1), Some(ground));
    let mut muscles = MuscleSet::new();
    let mut spec = if mujoco {
        two_dof().with_mujoco_muscles(1.0, [0.65, 0.95])
    } else {
        two_dof()
    };
    for body in &mut spec.bodies {
        body.mass_kg = 0.96;
    }
    let arms: Vec<ArmHandles> = (0..ARMS)
        .map(|i| {
            ArmBuilder::new(spec.clone())
                .joint_kind(kind)
                .strength(300.0)
                .origin(Vector::new(2.0 * i as Real, 0.0))
                .build(&mut world, &mut muscles)
                .unwrap()
        })
        .collect();
    for frame in 0..60 {
        drive(&mut muscles, &arms, frame);
        muscles.step_world(&mut world).unwrap();
        world.step();
    }
    (world, muscles, arms)
}

/// Activations that change every frame (a slow sway per arm): `(0.5 +- phase / 3)` of each
/// muscle's maximum.
pub fn drive(muscles: &mut MuscleSet, arms: &[ArmHandles], frame: usize) {
    for (i, arm) in arms.iter().enumerate() {
        let phase = (frame as Real * 0.05 + i as Real).sin();
        for (k, &m) in arm.muscles.iter().enumerate() {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            let max = muscles[m].max_activation();
            let activation = max * (150.0 + 100.0 * sign * phase) / 300.0;
            muscles.set_activation(m, activation).unwrap();
        }
    }
}

/// Takes the muscles' motors and springs out of `arms`' joints: only hand torques act then.
pub fn remove_muscle_drives(world: &mut PhysicsWorld, arms: &[ArmHandles]) {
    for arm in arms {
        for joint in &arm.joints {
            match *joint {
                JointHandle::Impulse(h) => {
                    if let Some(j) = world.impulse_joints.get_mut(h, true) {
                        j.data.motor_axes = JointAxesMask::empty();
                    }
                }
                JointHandle::Multibody(h) => {
                    if let Some((mb, link)) = world.multibody_joints.get_mut(h) {
                        if let Some(link) = mb.link_mut(link) {
                            link.joint.set_spring(2, 0.0, 0.0);
                        }
                    }
                }
            }
        }
    }
}

/// Hand-written actuation: per joint a PD torque pair on its two bodies.
pub fn hand_torques(world: &mut PhysicsWorld, arms: &[ArmHandles], frame: usize) {
    for (i, arm) in arms.iter().enumerate() {
        let target = 0.3 * (frame as Real * 0.05 + i as Real).sin();
        let mut parent = arm.base;
        for &child in &arm.bodies {
            let (angle, rate) = {
                let (p, c) = (&world.bodies[parent], &world.bodies[child]);
                (
                    c.rotation().angle() - p.rotation().angle(),
                    c.angvel() - p.angvel(),
                )
            };
            let torque = -60.0 * (angle - target) - 2.0 * rate;
            for (body, t) in [(child, torque), (parent, -torque)] {
                let body = &mut world.bodies[body];
                if body.is_dynamic() {
                    body.reset_torques(false);
                    body.add_torque(t, true);
                }
            }
            parent = child;
        }
    }
}
