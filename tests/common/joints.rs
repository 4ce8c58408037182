//! Helpers of the joint-channel tests: rigs and sets with explicit coupling (so the channels
//! can be compared with the tension held over the step), joint springs, and stepping.
#![allow(dead_code)]

use rapier_muscles::actuation::Coupling;
use rapier_muscles::arm::{ArmSpec, Rig};
use rapier_muscles::math::Real;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

/// The revolute axis of a 2D joint in Rapier's spatial layout.
pub const ANGULAR: usize = 2;

/// A rig whose muscles act explicitly: the body channel has no implicit terms, so the two
/// channels (and the user-spring bookkeeping) are compared with the tension held over the step.
pub fn explicit_rig(spec: &ArmSpec) -> Result<Rig, rapier_muscles::arm::SpecError> {
    let mut rig = Rig::from_spec(spec)?;
    rig.muscles.set_coupling(Coupling::Explicit);
    Ok(rig)
}

pub fn explicit_set() -> MuscleSet {
    let mut muscles = MuscleSet::new();
    muscles.set_coupling(Coupling::Explicit);
    muscles
}

pub fn spring(rig: &Rig, joint_body: RigidBodyHandle) -> (Real, Real) {
    spring_of(&rig.world, joint_body)
}

/// The multibody link of `body` (its id and the link itself), wherever the world holds it now.
pub fn link_of(world: &PhysicsWorld, body: RigidBodyHandle) -> (usize, &MultibodyLink) {
    let link = *world.multibody_joints.rigid_body_link(body).unwrap();
    let multibody = world
        .multibody_joints
        .get_multibody(link.multibody)
        .unwrap();
    (link.id, multibody.link(link.id).unwrap())
}

/// The spring on the revolute axis of the joint whose child is `joint_body`.
pub fn spring_of(world: &PhysicsWorld, joint_body: RigidBodyHandle) -> (Real, Real) {
    link_of(world, joint_body).1.joint().spring(ANGULAR)
}

/// The generalized force of the joint's spring in the current pose.
pub fn spring_force(rig: &Rig, joint_body: RigidBodyHandle) -> Real {
    let (stiffness, rest) = spring(rig, joint_body);
    let index = rig
        .joints()
        .iter()
        .position(|j| j.child == joint_body)
        .unwrap();
    -stiffness * (rig.joint_angle(index).unwrap() - rest)
}

pub fn step_muscles(rig: &mut Rig) {
    let dt = rig.dt_secs();
    rig.muscles
        .step(dt, &mut rig.world.bodies, &mut rig.world.multibody_joints)
        .unwrap();
}

/// One muscle step in a plain world, with the world's time step.
pub fn step_muscles_in(muscles: &mut MuscleSet, world: &mut PhysicsWorld) {
    let dt = world.integration_parameters.dt;
    muscles
        .step(dt, &mut world.bodies, &mut world.multibody_joints)
        .unwrap();
}
