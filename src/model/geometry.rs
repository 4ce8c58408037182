//! [`PathGeometry`]: every muscle path's length, gradient and Hessian in joint space, and
//! gravity's torques and stiffness, at one pose of an [`ArmModel`].
//!
//! | quantity | formula |
//! |---|---|
//! | point derivative | `dp/dq_j = z x (p - a_j)` for every joint `j` turning the point (`a_j`: the joint's anchor in world) |
//! | second derivative | `d2p/dq_j dq_k = -(p - a_deeper(j,k))` when both turn it, else 0 |
//! | segment length | `s = |d|`, `d = p_b - p_a`, `u = d / s` |
//! | its gradient | `ds/dq_j = u . dd/dq_j` |
//! | its Hessian | `d2s/dq_j dq_k = dd/dq_j . (I - u u^T) dd/dq_k / s + u . d2d/dq_j dq_k` |
//! | gravity torque | `tau_g,j = sum_b (c_b - a_j) x m_b g` over the bodies `j` turns (`c_b`: centre of mass) |
//! | gravity stiffness | `-sum_b m_b g . (c_b - a_deeper(i,j))` over the bodies both turn |
//!
//! The moment arm is `r = -dl/dq`; its derivative `dr/dq = -Hessian(l)` is symmetric.

use super::arm_model::ArmModel;
use crate::math::{angular_cross, cross, Pose, Real, Vector};

/// The joint-space geometry of an arm at one pose (see the module docs for the formulas).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PathGeometry {
    joints: usize,
    /// Per muscle, m.
    lengths_m: Vec<Real>,
    /// `dl_m/dq_j` at `[m * n + j]`, m/rad.
    gradients: Vec<Real>,
    /// `d2l_m/dq_j dq_k` at `[(m * n + j) * n + k]`, m/rad^2 (only `j == k` without the full
    /// Hessian).
    hessians: Vec<Real>,
    /// Gravity's joint torques, N m.
    pub(super) gravity_torques_nm: Vec<Real>,
    /// Gravity's stiffness `[i * n + j]`, N m/rad.
    pub(super) gravity_stiffness: Vec<Real>,
    /// Each joint's child body's world pose and the joint's world anchor at the pose.
    poses: Vec<Pose>,
    anchors: Vec<Vector>,
    /// Per joint `dd/dq_j` of the segment at hand (scratch).
    segment_derivatives: Vec<Vector>,
}

impl PathGeometry {
    /// The arm's joints.
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.joints
    }

    /// Muscle `m`'s path length, m.
    #[must_use]
    pub fn length_m(&self, m: usize) -> Real {
        self.lengths_m[m]
    }

    /// Muscle `m`'s `dl/dq_j` over the joints, m/rad (minus its moment arms).
    #[must_use]
    pub fn gradient(&self, m: usize) -> &[Real] {
        let n = self.joints;
        &self.gradients[m * n..(m + 1) * n]
    }

    /// Muscle `m`'s moment arms `r = -dl/dq`, m.
    #[must_use]
    pub fn moment_arms(&self, m: usize) -> Vec<Real> {
        self.gradient(m).iter().map(|g| -g).collect()
    }

    /// Muscle `m`'s `d2l/dq_j dq_k`, m/rad^2.
    #[must_use]
    pub fn hessian(&self, m: usize, j: usize, k: usize) -> Real {
        let n = self.joints;
        self.hessians[(m * n + j) * n + k]
    }

    /// Gravity's torque on joint `j`, N m.
    #[must_use]
    pub fn gravity_torque_nm(&self, j: usize) -> Real {
        self.gravity_torques_nm[j]
    }

    /// Gravity's stiffness `d tau_g,i / d q_j`, N m/rad.
    #[must_use]
    pub fn gravity_stiffness(&self, i: usize, j: usize) -> Real {
        self.gravity_stiffness[i * self.joints + j]
    }
}

/// A point of a path in world space and the joints that turn it.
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

    /// `d2p/dq_j dq_k`, with `deeper` the deeper of the two joints.
    #[inline]
    fn second(&self, anchors: &[Vector], j: usize, k: usize, deeper: usize) -> Vector {
        let both = (1 << j) | (1 << k);
        if self.chain & both == both {
            -(self.point - anchors[deeper])
        } else {
            Vector::ZERO
        }
    }
}

impl ArmModel {
    /// The path and gravity geometry at joint `angles` (rad, the model's joint order; missing
    /// angles count as 0).
    #[must_use]
    pub fn geometry(&self, angles: &[Real]) -> PathGeometry {
        self.geometry_with(angles, true)
    }

    /// [`Self::geometry`], with only the Hessians' diagonals unless `full_hessian`.
    pub(crate) fn geometry_with(&self, angles: &[Real], full_hessian: bool) -> PathGeometry {
        let mut geometry = PathGeometry::default();
        self.geometry_into(angles, full_hessian, &mut geometry);
        geometry
    }

    /// [`Self::geometry_with`] written over `geometry`, reusing its buffers (a solve a frame
    /// allocates nothing for it).
    pub(crate) fn geometry_into(
        &self,
        angles: &[Real],
        full_hessian: bool,
        geometry: &mut PathGeometry,
    ) {
        let n = self.joints.len();
        let count = self.muscles.len();
        geometry.joints = n;
        for (buffer, len) in [
            (&mut geometry.lengths_m, count),
            (&mut geometry.gradients, count * n),
            (&mut geometry.hessians, count * n * n),
            (&mut geometry.gravity_torques_nm, n),
            (&mut geometry.gravity_stiffness, n * n),
        ] {
            buffer.clear();
            buffer.resize(len, 0.0);
        }
        let mut poses = std::mem::take(&mut geometry.poses);
        let mut anchors = std::mem::take(&mut geometry.anchors);
        let mut dd = std::mem::take(&mut geometry.segment_derivatives);
        self.forward_into(angles, &mut poses, &mut anchors);
        dd.clear();
        dd.resize(n, Vector::ZERO);
        let deeper = |j: usize, k: usize| {
            if self.joints[j].depth >= self.joints[k].depth {
                j
            } else {
                k
            }
        };

        for (m, muscle) in self.muscles.iter().enumerate() {
            let at = |(body, local): (Option<usize>, Vector)| PointOnChain {
                point: self.world_point(&poses, body, local),
                chain: self.chain_of(body),
            };
            let Some(&first) = muscle.points.first() else {
                continue;
            };
            let mut a = at(first);
            for &next in &muscle.points[1..] {
                let b = at(next);
                let d = b.point - a.point;
                let s = d.length();
                geometry.lengths_m[m] += s;
                if s > 0.0 && (a.chain | b.chain) != 0 {
                    let u = d / s;
                    for (j, ddj) in dd.iter_mut().enumerate() {
                        *ddj = b.first(&anchors, j) - a.first(&anchors, j);
                    }
                    for j in 0..n {
                        geometry.gradients[m * n + j] += u.dot(dd[j]);
                        // (I - u u^T) dd_j / s
                        let projected = (dd[j] - u * u.dot(dd[j])) / s;
                        for k in 0..n {
                            if !full_hessian && k != j {
                                continue;
                            }
                            let deep = deeper(j, k);
                            let d2 =
                                b.second(&anchors, j, k, deep) - a.second(&anchors, j, k, deep);
                            geometry.hessians[(m * n + j) * n + k] +=
                                projected.dot(dd[k]) + u.dot(d2);
                        }
                    }
                }
                a = b;
            }
        }
        if self.gravity() != Vector::ZERO {
            for (b, body) in self.joints.iter().enumerate() {
                let weight = body.mass * self.gravity();
                let com = poses[b].transform_point(body.local_com);
                for i in 0..n {
                    if body.chain & (1 << i) == 0 {
                        continue;
                    }
                    geometry.gravity_torques_nm[i] += cross(com - anchors[i], weight);
                    for j in 0..n {
                        if body.chain & (1 << j) != 0 {
                            geometry.gravity_stiffness[i * n + j] -=
                                weight.dot(com - anchors[deeper(i, j)]);
                        }
                    }
                }
            }
        }
        geometry.poses = poses;
        geometry.anchors = anchors;
        geometry.segment_derivatives = dd;
    }
}
