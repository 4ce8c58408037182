//! Muscle paths evaluated in joint coordinates, for the joint channel's commonest case.
//!
//! When every segment of a muscle's path either lies on one link or spans one revolute joint
//! from a link to its child (the paper's arms and most limbs), the muscle's length, its
//! lengthening velocity and its generalized forces follow from each joint's pose in its parent's
//! frame, without world poses, body velocities or body Jacobians. A segment from `a` on the
//! parent to `b` on the child, with the child point in the parent's frame `b_p` and the joint's
//! anchor there `c`, has
//!
//! - length `l = |b_p - a|` (rigid-motion invariant, so the parent's own motion does not enter),
//! - `dl/dq = (b_p - c) x (b_p - a) / l` for the joint angle `q` (the child turns about `c`),
//! - lengthening velocity `dl/dq q_dot`, and generalized force `-T dl/dq` on that joint alone: an
//!   ancestor joint turns both ends together and does no virtual work on the segment.
//!
//! This is what the body Jacobians give ([`crate::path`] and [`crate::actuation`]), to rounding;
//! `tests/channels.rs` checks the two against each other. A path with any other segment
//! (two joints, a prismatic or free joint, a body outside the multibody) is evaluated in world
//! space as before.

use crate::math::{cross, Real, Vector};
use crate::rapier::dynamics::{JointAxesMask, Multibody, MultibodyLink};

/// A segment that spans one revolute joint, from a point on the joint's parent link to one on
/// its child link.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Hinge {
    /// The child link (its joint is the one spanned).
    link_id: usize,
    /// The joint's degree of freedom among the multibody's coordinates.
    dof: usize,
    /// The end on the parent, in the parent body's frame, m.
    parent_point: Vector,
    /// The end on the child, in the child body's frame, m.
    child_point: Vector,
    /// This step: `dl/dq`, m/rad.
    dl_dq: Real,
    /// This step: `d^2 l / dq^2`, m/rad^2.
    d2l_dq2: Real,
}

/// A muscle path in joint coordinates (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct JointPath {
    /// The driven multibody in the joint plan.
    pub(crate) driven: usize,
    /// The total length of the segments that lie on one link, m.
    fixed_length_m: Real,
    hinges: Vec<Hinge>,
}

/// `true` if the link's joint is a revolute joint (one angular degree of freedom).
pub(crate) fn is_revolute(link: &MultibodyLink) -> bool {
    link.joint().ndofs() == 1 && link.joint.data.locked_axes == JointAxesMask::LOCKED_REVOLUTE_AXES
}

impl JointPath {
    /// The path of the points `(link id, point in the link body's frame)` of one multibody, in
    /// order, if every segment lies on one link or spans one revolute joint.
    pub(crate) fn new(
        driven: usize,
        multibody: &Multibody,
        points: impl Iterator<Item = (usize, Vector)>,
    ) -> Option<Self> {
        let mut fixed_length_m = 0.0;
        let mut hinges = Vec::new();
        let mut previous: Option<(usize, Vector)> = None;
        for (link_id, point) in points {
            let link = multibody.link(link_id)?;
            if let Some((previous_id, previous_point)) = previous {
                let previous_link = multibody.link(previous_id)?;
                let (child_id, child, parent_point, child_point) = if previous_id == link_id {
                    fixed_length_m += (point - previous_point).length();
                    previous = Some((link_id, point));
                    continue;
                } else if link.parent_id() == Some(previous_id) {
                    (link_id, link, previous_point, point)
                } else if previous_link.parent_id() == Some(link_id) {
                    (previous_id, previous_link, point, previous_point)
                } else {
                    return None;
                };
                if !is_revolute(child) {
                    return None;
                }
                hinges.push(Hinge {
                    link_id: child_id,
                    dof: child.assembly_id(),
                    parent_point,
                    child_point,
                    dl_dq: 0.0,
                    d2l_dq2: 0.0,
                });
            }
            previous = Some((link_id, point));
        }
        Some(Self {
            driven,
            fixed_length_m,
            hinges,
        })
    }

    /// The path's length (m) and lengthening velocity (m/s) in the multibody's current pose and
    /// motion; keeps each hinge's `dl/dq` for [`Self::add_generalized_forces`]. `None` if the
    /// multibody no longer has a planned link.
    #[inline(always)]
    pub(crate) fn sample(&mut self, multibody: &Multibody) -> Option<(Real, Real)> {
        let velocities = multibody.generalized_velocity();
        let velocities = velocities.as_slice();
        let mut length_m = self.fixed_length_m;
        let mut velocity = 0.0;
        for hinge in &mut self.hinges {
            let (segment_length, segment_velocity) = hinge.sample(multibody, velocities)?;
            length_m += segment_length;
            velocity += segment_velocity;
        }
        Some((length_m, velocity))
    }

    /// Adds the generalized forces `-tension dl/dq` (N m) of the last [`Self::sample`] to `tau`
    /// (one entry per degree of freedom of the multibody).
    #[inline]
    pub(crate) fn add_generalized_forces(&self, tension: Real, tau: &mut [Real]) {
        for hinge in &self.hinges {
            hinge.add_generalized_force(tension, tau);
        }
    }
}

impl JointPath {
    /// Adds, for the last [`Self::sample`], each spanned joint's stiffness over the step,
    /// `-dtau/dq = s (dl/dq)^2 + T d^2l/dq^2` (N m/rad), of `tau = -T dl/dq` with the tension's
    /// slope `s` (N/m) in the path length over the step. Cross terms between joints are not
    /// added (they stay explicit).
    #[inline]
    pub(crate) fn add_step_stiffness(&self, tension: Real, slope: Real, stiffness: &mut [Real]) {
        for hinge in &self.hinges {
            if let Some(k) = stiffness.get_mut(hinge.dof) {
                *k += slope * hinge.dl_dq * hinge.dl_dq + tension * hinge.d2l_dq2;
            }
        }
    }
}

/// The geometry of a segment over a revolute joint, in the joint's parent frame: from
/// `parent_point` (fixed there) to `child_point` (turned by the joint angle `q` about `anchor`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct HingeSegment {
    /// `l`, m.
    pub(crate) length_m: Real,
    /// `dl/dq`, m/rad (zero for a zero-length segment).
    pub(crate) dl_dq: Real,
    /// `d^2 l / dq^2`, m/rad^2 (zero for a zero-length segment).
    pub(crate) d2l_dq2: Real,
}

impl HingeSegment {
    #[inline(always)]
    pub(crate) fn new(parent_point: Vector, child_point: Vector, anchor: Vector) -> Self {
        let delta = child_point - parent_point;
        let length_m = delta.length();
        let (dl_dq, d2l_dq2) = if length_m > 0.0 {
            let arm = child_point - anchor;
            let dl_dq = cross(arm, delta) / length_m;
            // d/dq of (arm x delta) / l, with d(arm)/dq = d(delta)/dq = perp(arm).
            let d2l_dq2 = (arm.length_squared() - arm.dot(delta) - dl_dq * dl_dq) / length_m;
            (dl_dq, d2l_dq2)
        } else {
            (0.0, 0.0)
        };
        Self {
            length_m,
            dl_dq,
            d2l_dq2,
        }
    }
}

impl Hinge {
    /// The segment's length (m) and lengthening velocity (m/s) in the multibody's current pose
    /// and motion (`velocities` its generalized velocities); keeps `dl/dq`. `None` if the
    /// multibody no longer has the child link.
    #[inline]
    fn sample(&mut self, multibody: &Multibody, velocities: &[Real]) -> Option<(Real, Real)> {
        let link = multibody.link(self.link_id)?;
        let child_in_parent = link.local_to_parent().transform_point(self.child_point);
        let anchor = link.joint.data.local_frame1.translation;
        let segment = HingeSegment::new(self.parent_point, child_in_parent, anchor);
        let segment_length = segment.length_m;
        (self.dl_dq, self.d2l_dq2) = (segment.dl_dq, segment.d2l_dq2);
        let velocity = self.dl_dq * velocities.get(self.dof).copied().unwrap_or(0.0);
        Some((segment_length, velocity))
    }

    /// Adds `-tension dl/dq` (N m) to the joint's entry of `tau`.
    #[inline]
    fn add_generalized_force(&self, tension: Real, tau: &mut [Real]) {
        if let Some(total) = tau.get_mut(self.dof) {
            *total -= tension * self.dl_dq;
        }
    }
}
