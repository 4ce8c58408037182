//! [`Rig::from_spec`]: the spec's world (integration parameters, gravity), its limbs on
//! multibody revolute joints, where each joint sits in the multibody, and the muscles.

use super::{mb_ref, Rig, RigJoint};
use crate::arm::game::JointHandle;
use crate::arm::spec::{length_range_model, with_length_range, ArmSpec, SpecError, GROUND};
use crate::math::Vector;
use crate::muscle::{MuscleHandle, MuscleSet};
use crate::rapier::dynamics::{
    MultibodyIndex, MultibodyJointHandle, RevoluteJointBuilder, RigidBodyBuilder, RigidBodyHandle,
};
use crate::rapier::pipeline::PhysicsWorld;
use crate::rapier::prelude::MassProperties;

/// Internal PGS iterations used when Coulomb joint friction is on (friction creeps at fewer when
/// load reaches two coupled joints).
const FRICTION_PGS_ITERATIONS: usize = 16;

/// A joint inserted into the world: its index in the spec, its handle, its child body.
type Inserted = (usize, MultibodyJointHandle, RigidBodyHandle);

impl Rig {
    /// Builds the world described by `spec` (validated first), at zero joint angles.
    pub fn from_spec(spec: &ArmSpec) -> Result<Self, SpecError> {
        spec.validate()?;
        let mut world = empty_world(spec)?;
        let (bodies, inserted) = insert_limbs(spec, &mut world)?;
        let multibody = settle_multibody(spec, &mut world, &inserted)?;
        let joints = rig_joints(spec, &world, multibody, &inserted)?;
        set_joint_damping(spec, &mut world, multibody, &joints);
        let (muscles, muscle_handles) = insert_muscles(spec, &world, &bodies, &joints)?;
        Ok(Self {
            world,
            muscles,
            spec: spec.clone(),
            joints,
            muscle_handles,
            bodies,
            multibody,
            intact_at_epoch: None,
        })
    }
}

/// A world with the spec's gravity, time step and solver iterations (more with joint friction,
/// which Rapier 0.35 lacks: refused there).
fn empty_world(spec: &ArmSpec) -> Result<PhysicsWorld, SpecError> {
    let sim = &spec.simulation;
    let mut world = PhysicsWorld::new();
    world.gravity = sim.gravity.map_or(Vector::ZERO, Vector::from);
    world.integration_parameters.dt = sim.dt_secs;
    world.integration_parameters.num_solver_iterations = sim.substeps;
    let any_friction = sim.joint_friction > 0.0
        || spec
            .joints
            .iter()
            .any(|j| j.friction.is_some_and(|f| f > 0.0));
    if any_friction {
        if cfg!(feature = "f32-rapier-0-35") {
            return Err(SpecError::NeedsRapier036 {
                what: "joint friction",
                fix: "set simulation.joint_friction and every joint's friction to 0",
            });
        }
        world.integration_parameters.num_internal_pgs_iterations = FRICTION_PGS_ITERATIONS;
    }
    Ok(world)
}

/// The ground and every limb (root first), each hung on its parent by a multibody revolute
/// joint at zero angles: the bodies by name, and the joints inserted.
#[allow(clippy::type_complexity)]
fn insert_limbs(
    spec: &ArmSpec,
    world: &mut PhysicsWorld,
) -> Result<(Vec<(String, RigidBodyHandle)>, Vec<Inserted>), SpecError> {
    let ground = world.bodies.insert(RigidBodyBuilder::fixed());
    let mut bodies: Vec<(String, RigidBodyHandle)> = vec![(GROUND.to_string(), ground)];
    // Body origins in world at zero angles (every frame is aligned with the world's).
    let mut origins: Vec<Vector> = vec![Vector::ZERO];
    let mut inserted = Vec::with_capacity(spec.joints.len());
    for index in spec.joint_order()? {
        let joint = &spec.joints[index];
        let not_a_tree = || SpecError::NotATree {
            joint: joint.name.clone(),
        };
        let parent_slot = bodies
            .iter()
            .position(|(n, _)| *n == joint.parent)
            .ok_or_else(not_a_tree)?;
        let body_spec = spec
            .bodies
            .iter()
            .find(|b| b.name == joint.child)
            .ok_or_else(not_a_tree)?;
        let parent_anchor = Vector::from(joint.parent_anchor);
        let child_anchor = Vector::from(joint.child_anchor);
        let origin = origins[parent_slot] + parent_anchor - child_anchor;
        let com = Vector::from(body_spec.center_of_mass());
        let body = world.bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(origin)
                .additional_mass_properties(MassProperties::new(
                    com,
                    body_spec.mass_kg,
                    body_spec.inertia(),
                ))
                .can_sleep(false),
        );
        let revolute = RevoluteJointBuilder::new()
            .local_anchor1(parent_anchor)
            .local_anchor2(child_anchor)
            .limits(joint.limits_rad);
        let handle = world
            .multibody_joints
            .insert(bodies[parent_slot].1, body, revolute, true)
            .ok_or_else(not_a_tree)?;
        // Rapier derives a body's mass properties from `additional_mass_properties` only at
        // its first step: do it now, so centres of mass and Jacobians are right from the start.
        world.bodies[body].recompute_mass_properties_from_colliders(&world.colliders);
        bodies.push((joint.child.clone(), body));
        origins.push(origin);
        inserted.push((index, handle, body));
    }
    Ok((bodies, inserted))
}

/// The arm's multibody, its links placed by forward kinematics (the root, the ground, fixed).
fn settle_multibody(
    spec: &ArmSpec,
    world: &mut PhysicsWorld,
    inserted: &[Inserted],
) -> Result<MultibodyIndex, SpecError> {
    let not_a_tree = || SpecError::NotATree {
        joint: spec.joints[0].name.clone(),
    };
    let first_child = inserted[0].2;
    let multibody = world
        .multibody_joints
        .rigid_body_link(first_child)
        .map(|l| l.multibody)
        .ok_or_else(not_a_tree)?;
    let mb = world
        .multibody_joints
        .get_multibody_mut(multibody)
        .ok_or_else(not_a_tree)?;
    mb.forward_kinematics(&world.bodies, true);
    mb.update_rigid_bodies(&mut world.bodies, true);
    Ok(multibody)
}

/// Each joint of the spec (in the spec's order) with its place in the multibody.
fn rig_joints(
    spec: &ArmSpec,
    world: &PhysicsWorld,
    multibody: MultibodyIndex,
    inserted: &[Inserted],
) -> Result<Vec<RigJoint>, SpecError> {
    let mut joints: Vec<RigJoint> = Vec::with_capacity(spec.joints.len());
    for (index, joint_spec) in spec.joints.iter().enumerate() {
        let not_a_tree = || SpecError::NotATree {
            joint: joint_spec.name.clone(),
        };
        let &(_, handle, child) = inserted
            .iter()
            .find(|(i, _, _)| *i == index)
            .ok_or_else(not_a_tree)?;
        let (link_id, parent_link, dof) = world
            .multibody_joints
            .rigid_body_link(child)
            .and_then(|l| Some((l.id, mb_ref(world, multibody)?.link(l.id)?)))
            .and_then(|(id, l)| Some((id, l.parent_id()?, l.assembly_id())))
            .ok_or_else(not_a_tree)?;
        let parent_joint = spec
            .joints
            .iter()
            .position(|j| j.child == joint_spec.parent);
        joints.push(RigJoint {
            name: joint_spec.name.clone(),
            handle,
            child,
            link_id,
            parent_link,
            dof,
            parent_joint,
            limits_rad: joint_spec.limits_rad,
        });
    }
    Ok(joints)
}

/// Each joint's damping and Coulomb friction (the joint's own, else the simulation's).
fn set_joint_damping(
    spec: &ArmSpec,
    world: &mut PhysicsWorld,
    multibody: MultibodyIndex,
    joints: &[RigJoint],
) {
    let sim = &spec.simulation;
    let Some(mb) = world.multibody_joints.get_multibody_mut(multibody) else {
        return;
    };
    for (joint, joint_spec) in joints.iter().zip(&spec.joints) {
        mb.damping_mut()[joint.dof] = joint_spec.damping.unwrap_or(sim.joint_damping);
        // Rapier 0.35 has no joint friction; the spec was refused by `empty_world` if it asks
        // for any.
        #[cfg(not(feature = "f32-rapier-0-35"))]
        {
            mb.frictions_mut()[joint.dof] = joint_spec.friction.unwrap_or(sim.joint_friction);
        }
    }
}

/// The spec's muscles on the named bodies (their length ranges from the joints' limits where
/// the spec asks for it), in the spec's order.
fn insert_muscles(
    spec: &ArmSpec,
    world: &PhysicsWorld,
    bodies: &[(String, RigidBodyHandle)],
    joints: &[RigJoint],
) -> Result<(MuscleSet, Vec<MuscleHandle>), SpecError> {
    let mut muscles = MuscleSet::new();
    muscles.set_coupling(spec.simulation.coupling);
    let mut muscle_handles = Vec::with_capacity(spec.muscles.len());
    let named: Vec<(&str, RigidBodyHandle)> =
        bodies.iter().map(|(n, h)| (n.as_str(), *h)).collect();
    let arm_joints: Vec<JointHandle> = joints
        .iter()
        .map(|j| JointHandle::Multibody(j.handle))
        .collect();
    let range_model = length_range_model(spec, world, &arm_joints)?;
    for muscle_spec in &spec.muscles {
        let builder = with_length_range(muscle_spec.builder(&named, 1.0)?, range_model.as_ref())?;
        muscle_handles.push(muscles.insert(builder.build(&world.bodies)?));
    }
    Ok((muscles, muscle_handles))
}
