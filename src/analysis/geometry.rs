//! Path geometry in joint space: length, gradient and Hessian of each muscle path with respect to
//! the rig's revolute joint angles, from the world poses of the rig.
//!
//! | quantity | formula |
//! |---|---|
//! | point derivative | `dp/dq_j = z x (p - a_j)` for every joint `j` on the point's body chain (`a_j`: joint position in world) |
//! | second derivative | `d2p/dq_j dq_k = -(p - a_deeper(j,k))` when both are on the chain, else 0 |
//! | segment length | `s = |d|`, `d = p_b - p_a`, `u = d / s` |
//! | its gradient | `ds/dq_j = u . dd/dq_j` |
//! | its Hessian | `d2s/dq_j dq_k = dd/dq_j . (I - u u^T) dd/dq_k / s + u . d2d/dq_j dq_k` |
//!
//! The moment arm is `r = -dl/dq`; its derivative `dr/dq = -Hessian(l)` is symmetric. The
//! Jacobian-based moment arms of [`crate::arm::Rig::moment_arms`] (what the physics applies) and
//! `-gradient` here are computed independently and agree (see the tests).

use crate::arm::Rig;
use crate::math::{angular_cross, Real, Vector};
use crate::rapier::dynamics::RigidBodyHandle;

/// Length, gradient and Hessian of one muscle path at the rig's current pose.
#[derive(Clone, Debug, PartialEq)]
pub struct PathDerivatives {
    /// Path length, m.
    pub length_m: Real,
    /// `dl/dtheta_j`, m/rad, one per rig joint (spec order).
    pub gradient: Vec<Real>,
    /// `d2l/dtheta_j dtheta_k`, m/rad^2, `[j][k]`.
    pub hessian: Vec<Vec<Real>>,
}

impl PathDerivatives {
    /// The moment arms `r = -dl/dtheta`, m.
    #[must_use]
    pub fn moment_arms(&self) -> Vec<Real> {
        self.gradient.iter().map(|g| -g).collect()
    }
}

/// Joint-space kinematics of one world point: its derivatives per joint.
struct PointJet {
    point: Vector,
    /// `dp/dq_j` per joint.
    first: Vec<Vector>,
    /// `d2p/dq_j dq_k`, row-major `n x n`.
    second: Vec<Vector>,
}

/// The chain of rig joints (indices) from the root to the joint that carries `body`; empty for
/// the ground or a body that is not in the rig's tree.
fn joint_chain(rig: &Rig, body: RigidBodyHandle) -> Vec<usize> {
    let joints = rig.joints();
    let mut chain = Vec::new();
    let mut current = joints.iter().position(|j| j.child == body);
    while let Some(index) = current {
        chain.push(index);
        current = joints[index].parent_joint;
    }
    chain.reverse();
    chain
}

/// World position of every rig joint in the current pose.
fn joint_positions(rig: &Rig) -> Vec<Vector> {
    rig.joints()
        .iter()
        .zip(&rig.spec().joints)
        .map(|(joint, spec)| {
            rig.world.bodies[joint.child]
                .position()
                .transform_point(Vector::from(spec.child_anchor))
        })
        .collect()
}

fn point_jet(rig: &Rig, anchors: &[Vector], body: RigidBodyHandle, local: Vector) -> PointJet {
    let n = rig.joints().len();
    let point = rig.world.bodies[body].position().transform_point(local);
    let chain = joint_chain(rig, body);
    let mut first = vec![Vector::ZERO; n];
    let mut second = vec![Vector::ZERO; n * n];
    for (depth_j, &j) in chain.iter().enumerate() {
        first[j] = angular_cross(1.0, point - anchors[j]);
        for (depth_k, &k) in chain.iter().enumerate() {
            let deeper = if depth_j >= depth_k { j } else { k };
            second[j * n + k] = -(point - anchors[deeper]);
        }
    }
    PointJet {
        point,
        first,
        second,
    }
}

/// Length, gradient and Hessian of every muscle path (spec order) at the rig's current pose.
#[must_use]
pub fn path_derivatives(rig: &Rig) -> Vec<PathDerivatives> {
    let n = rig.joints().len();
    let anchors = joint_positions(rig);
    rig.muscle_handles()
        .iter()
        .map(|&handle| {
            let jets: Vec<PointJet> = rig.muscles[handle]
                .attachments()
                .iter()
                .map(|a| point_jet(rig, &anchors, a.body, a.local_point))
                .collect();
            let mut result = PathDerivatives {
                length_m: 0.0,
                gradient: vec![0.0; n],
                hessian: vec![vec![0.0; n]; n],
            };
            for pair in jets.windows(2) {
                let (a, b) = (&pair[0], &pair[1]);
                let d = b.point - a.point;
                let s = d.length();
                result.length_m += s;
                if s <= 0.0 {
                    continue;
                }
                let u = d / s;
                let dd: Vec<Vector> = (0..n).map(|j| b.first[j] - a.first[j]).collect();
                for j in 0..n {
                    result.gradient[j] += u.dot(dd[j]);
                    // (I - u u^T) dd_j / s
                    let projected = (dd[j] - u * u.dot(dd[j])) / s;
                    for k in 0..n {
                        let d2 = b.second[j * n + k] - a.second[j * n + k];
                        result.hessian[j][k] += projected.dot(dd[k]) + u.dot(d2);
                    }
                }
            }
            result
        })
        .collect()
}
