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

/// The joints (bit mask over rig joint indices) on the chain from the root to the joint that
/// carries `body`; 0 for the ground or a body outside the rig's tree.
fn chain_mask(rig: &Rig, body: RigidBodyHandle) -> u64 {
    let joints = rig.joints();
    let mut mask = 0u64;
    let mut current = joints.iter().position(|j| j.child == body);
    while let Some(index) = current {
        mask |= 1 << index;
        current = joints[index].parent_joint;
    }
    mask
}

/// Depth of every joint in the tree (the root joint has depth 0).
fn joint_depths(rig: &Rig) -> Vec<usize> {
    let joints = rig.joints();
    (0..joints.len())
        .map(|j| {
            let mut depth = 0;
            let mut current = joints[j].parent_joint;
            while let Some(parent) = current {
                depth += 1;
                current = joints[parent].parent_joint;
            }
            depth
        })
        .collect()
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

/// One attachment point in world space with the joints that move it.
#[derive(Clone, Copy)]
struct PointOnChain {
    point: Vector,
    chain: u64,
}

impl PointOnChain {
    /// `dp/dq_j`.
    #[inline]
    fn first(&self, anchors: &[Vector], j: usize) -> Vector {
        if self.chain & (1 << j) != 0 {
            angular_cross(1.0, self.point - anchors[j])
        } else {
            Vector::ZERO
        }
    }

    /// `d2p/dq_j dq_k`.
    #[inline]
    fn second(&self, anchors: &[Vector], depths: &[usize], j: usize, k: usize) -> Vector {
        if self.chain & (1 << j) != 0 && self.chain & (1 << k) != 0 {
            let deeper = if depths[j] >= depths[k] { j } else { k };
            -(self.point - anchors[deeper])
        } else {
            Vector::ZERO
        }
    }
}

/// Length, gradient and Hessian of every muscle path (spec order) at the rig's current pose.
/// Rigs of up to 64 joints.
#[must_use]
pub fn path_derivatives(rig: &Rig) -> Vec<PathDerivatives> {
    let n = rig.joints().len();
    let anchors = joint_positions(rig);
    let depths = joint_depths(rig);
    let mut dd = vec![Vector::ZERO; n];
    rig.muscle_handles()
        .iter()
        .map(|&handle| {
            let attachments = rig.muscles.get(handle).map_or(&[][..], |m| m.attachments());
            let at = |i: usize| {
                let a = &attachments[i];
                PointOnChain {
                    point: rig.world.bodies[a.body]
                        .position()
                        .transform_point(a.local_point),
                    chain: chain_mask(rig, a.body),
                }
            };
            let mut result = PathDerivatives {
                length_m: 0.0,
                gradient: vec![0.0; n],
                hessian: vec![vec![0.0; n]; n],
            };
            if attachments.is_empty() {
                return result; // a removed muscle: no path
            }
            let mut a = at(0);
            for i in 1..attachments.len() {
                let b = at(i);
                let d = b.point - a.point;
                let s = d.length();
                result.length_m += s;
                if s > 0.0 && (a.chain | b.chain) != 0 {
                    let u = d / s;
                    for (j, ddj) in dd.iter_mut().enumerate() {
                        *ddj = b.first(&anchors, j) - a.first(&anchors, j);
                    }
                    for j in 0..n {
                        result.gradient[j] += u.dot(dd[j]);
                        // (I - u u^T) dd_j / s
                        let projected = (dd[j] - u * u.dot(dd[j])) / s;
                        for k in 0..n {
                            let d2 = b.second(&anchors, &depths, j, k)
                                - a.second(&anchors, &depths, j, k);
                            result.hessian[j][k] += projected.dot(dd[k]) + u.dot(d2);
                        }
                    }
                }
                a = b;
            }
            result
        })
        .collect()
}
