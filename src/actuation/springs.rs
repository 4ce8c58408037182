//! The joint channel's writer: each driven multibody joint's spring carries the muscles'
//! generalized force and step stiffness on top of the user's own spring.

use super::body_load::BodyLoad;
use super::body_load::SLEEPING_REST_TOLERANCE_RAD;
use super::joint_plan::PlannedMultibody;
use super::DrivenStep;
use crate::math::{all_finite, within, Real, Vector};
use crate::rapier::dynamics::{Multibody, MultibodyJoint, RigidBodyHandle, RigidBodySet};
use serde::{Deserialize, Serialize};

/// The stiffness (N m/rad for a revolute degree of freedom, N/m for a prismatic one) of the
/// spring that carries the muscles' generalized force on a joint without a spring of its own.
///
/// Rapier adds `k dt^2` to the joint's inertia and `k dt` to its damping for an implicit spring:
/// at `1e-20` that is below half an ulp of any inertia above `1e-7 kg m^2`, so the joint feels the
/// generalized force alone. The rest position `q + tau / k` stays finite for generalized forces
/// up to about `1e18` (f32); a force beyond that is not written (never a non-finite value).
const CARRIER_STIFFNESS: Real = 1e-20;

/// One degree of freedom of a multibody joint the set drives through its spring.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct JointLoad {
    /// The joint's child body (a `MultibodyJointHandle` is this body's handle).
    pub(super) body: RigidBodyHandle,
    /// The spatial axis of the degree of freedom (2 for a revolute joint).
    pub(super) axis: usize,
    /// The muscles' generalized force at the last write.
    pub(super) applied: Real,
    /// The user's own spring `(stiffness, rest)`, as last seen.
    pub(super) user_spring: (Real, Real),
    /// The joint's spring right after the last write.
    pub(super) written_spring: (Real, Real),
}

/// Writes one planned multibody's generalized forces and stiffnesses into its joint springs:
/// the hinge paths' part (already in `step.sums`) plus every carried load's `J^T w`.
#[inline]
pub(super) fn drive_multibody(
    planned: &PlannedMultibody,
    step: &mut DrivenStep,
    multibody: &mut Multibody,
    loads: &[BodyLoad],
    joints: &mut Vec<JointLoad>,
    bodies: &mut RigidBodySet,
) {
    let (mut asleep, mut at_rest) = (false, true);
    for &(slot, link_id) in &planned.loads {
        let load = &loads[slot];
        asleep |= load.now.sleeping;
        at_rest &= load.at_rest;
        if load.force == Vector::ZERO && load.torque == 0.0 {
            continue;
        }
        let (force, torque) = load.muscle_load();
        // Column-major 3 x ndofs: each column is one DoF's (vx, vy, w).
        let jacobian = multibody.body_jacobian(link_id).as_slice();
        for (sum, column) in step.sums.iter_mut().zip(jacobian.chunks_exact(3)) {
            sum.tau += column[0] * force.x + column[1] * force.y + column[2] * torque;
        }
    }
    let (mut changed, mut moved) = (false, false);
    for (planned_dof, joint_slot) in planned.dofs.iter().zip(&mut step.joints) {
        let sum = step.sums.get(planned_dof.dof).copied().unwrap_or_default();
        let tau = sum.tau;
        // The solver takes only a restoring stiffness: a destabilising part stays explicit.
        let stiffness = sum.stiffness.max(0.0);
        let Some(link) = multibody.link_mut(planned_dof.link_id) else {
            continue;
        };
        let slot = match *joint_slot {
            Some(slot) => slot,
            None if tau == 0.0 && stiffness == 0.0 => continue,
            None => {
                let spring = link.joint.spring(planned_dof.axis);
                joints.push(JointLoad {
                    body: planned_dof.body,
                    axis: planned_dof.axis,
                    applied: 0.0,
                    user_spring: spring,
                    written_spring: spring,
                });
                *joint_slot.insert(joints.len() - 1)
            }
        };
        let joint = &mut joints[slot];
        let rest_before = joint.written_spring.1;
        changed |= tau != joint.applied;
        write_spring(&mut link.joint, joint, tau, stiffness);
        moved |= !within(
            joint.written_spring.1 - rest_before,
            SLEEPING_REST_TOLERANCE_RAD,
        );
    }
    if asleep && (moved || (changed && !at_rest)) {
        // Rapier does not wake a body for a spring change: wake the multibody's links (not
        // for a change that leaves a sleeping arm at rest).
        for &(slot, _) in &planned.loads {
            if let Some(body) = loads[slot].body.and_then(|h| bodies.get_mut(h)) {
                body.wake_up(true);
            }
        }
    }
}

/// Writes the spring that carries the muscles' force law for the coming step,
/// `tau - stiffness (q' - q)` with `q` the coordinate now (N m, N m/rad), on `joint.axis`, on
/// top of the user's own spring.
#[inline]
fn write_spring(
    target: &mut MultibodyJoint,
    joint: &mut JointLoad,
    tau: Real,
    muscle_stiffness: Real,
) {
    let axis = joint.axis;
    let current = target.spring(axis);
    if current != joint.written_spring {
        // The user set a spring (or cleared it) since our last write: it is theirs.
        joint.user_spring = current;
    }
    let q = target.coords()[axis];
    let (user_stiffness, user_rest) = joint.user_spring;
    // -k (q' - rest) = -k_user (q' - rest_user) - k_muscle (q' - q) + tau, with
    // k = k_user + k_muscle (the carrier stiffness when the muscles have none).
    let carrier = if muscle_stiffness > 0.0 {
        muscle_stiffness
    } else {
        CARRIER_STIFFNESS
    };
    let stiffness = user_stiffness + carrier;
    let rest = if user_stiffness == 0.0 {
        q + tau / carrier
    } else {
        (user_stiffness * user_rest + carrier * q + tau) / stiffness
    };
    let idle = tau == 0.0 && muscle_stiffness == 0.0;
    let spring = if idle || !all_finite([stiffness, rest]) {
        // Nothing to carry (or nothing representable): the user's spring alone.
        joint.user_spring
    } else {
        (stiffness, rest)
    };
    target.set_spring(axis, spring.0, spring.1);
    joint.applied = if spring == joint.user_spring {
        0.0
    } else {
        tau
    };
    joint.written_spring = spring;
}
