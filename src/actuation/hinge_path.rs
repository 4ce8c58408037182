//! Hinge paths: muscle paths whose every segment lies on one body or spans one revolute joint,
//! evaluated in joint coordinates. One type for both of Rapier's joint sets: a multibody's
//! joints (the joint channel's springs) and impulse joints (their motors).
//!
//! A segment from `a` on the joint's parent (first) body to `b` on its child (second) body, with
//! `b` in the parent's frame `b_p` and the joint's anchor there `c`, has
//!
//! - length `l = |b_p - a|` (rigid-motion invariant, so the parent's own motion does not enter),
//! - `dl/dq = (b_p - c) x (b_p - a) / l` for the joint angle `q` (the child turns about `c`),
//! - `d2l/dq2 = (|b_p - c|^2 - (b_p - c) . (b_p - a) - (dl/dq)^2) / l`,
//! - generalized force `-T dl/dq` on that joint alone: an ancestor joint turns both ends together
//!   and does no virtual work on the segment,
//! - stiffness over a step `s (dl/dq)^2 + T d2l/dq2` (`s` the tension's slope in the length).
//!
//! On a multibody the child's pose in its parent comes from the link (`local_to_parent`) and the
//! lengthening velocity is `dl/dq q_dot` (exact coordinates); over impulse joints it comes from
//! the two bodies' relative rotation and rate, the child turned about the joint's anchor (the
//! joint's drift between its anchors left out, see [`super::motors`]). Either is what the body
//! Jacobians give of a rigid joint, to rounding (`tests/channels.rs`, `tests/impulse_motors.rs`).

use crate::math::{cross, Real, Vector};
use crate::path::MovingFrame;
use crate::rapier::dynamics::{JointAxesMask, Multibody, MultibodyLink};

/// A segment that spans one revolute joint, from a point on the joint's parent body to one on
/// its child body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Hinge {
    /// Where the joint is: the multibody link of the child, or the joint's entry in the motor
    /// table.
    pub(super) joint: usize,
    /// The joint's entry in the sums this path adds to: the multibody degree of freedom, or
    /// the motor table entry.
    pub(super) sums: usize,
    /// The end on the parent body, in its frame, m.
    pub(super) parent_point: Vector,
    /// The end on the child body, in its frame, m.
    pub(super) child_point: Vector,
    /// This step: `dl/dq`, m/rad.
    dl_dq: Real,
    /// This step: `d^2 l / dq^2`, m/rad^2.
    d2l_dq2: Real,
}

impl Hinge {
    pub(super) fn new(
        joint: usize,
        sums: usize,
        parent_point: Vector,
        child_point: Vector,
    ) -> Self {
        Self {
            joint,
            sums,
            parent_point,
            child_point,
            dl_dq: 0.0,
            d2l_dq2: 0.0,
        }
    }
}

/// One step's sums of the muscles on one joint degree of freedom.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct JointSums {
    /// Generalized force, N m.
    pub(super) tau: Real,
    /// Stiffness `-d tau / dq` over the step, N m/rad.
    pub(super) stiffness: Real,
}

/// A muscle path in joint coordinates (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct HingePath {
    /// The total length of the segments that lie on one body, m.
    pub(super) fixed_length_m: Real,
    pub(super) hinges: Vec<Hinge>,
}

/// `true` if the link's joint is a revolute joint (one angular degree of freedom).
pub(crate) fn is_revolute(link: &MultibodyLink) -> bool {
    link.joint().ndofs() == 1 && link.joint.data.locked_axes == JointAxesMask::LOCKED_REVOLUTE_AXES
}

impl HingePath {
    /// The path of the points `(link id, point in the link body's frame)` of one multibody, in
    /// order, if every segment lies on one link or spans one revolute joint.
    pub(super) fn over_multibody(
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
                hinges.push(Hinge::new(
                    child_id,
                    child.assembly_id(),
                    parent_point,
                    child_point,
                ));
            }
            previous = Some((link_id, point));
        }
        Some(Self {
            fixed_length_m,
            hinges,
        })
    }

    /// The path's length (m) and lengthening velocity (m/s) in the multibody's current pose and
    /// motion; keeps each hinge's derivatives for [`Self::add`]. `None` if the multibody no
    /// longer has a planned link.
    #[inline(always)]
    pub(super) fn sample_multibody(&mut self, multibody: &Multibody) -> Option<(Real, Real)> {
        let velocities = multibody.generalized_velocity();
        let velocities = velocities.as_slice();
        let mut length_m = self.fixed_length_m;
        let mut velocity = 0.0;
        for hinge in &mut self.hinges {
            let link = multibody.link(hinge.joint)?;
            let child = link.local_to_parent().transform_point(hinge.child_point);
            let anchor = link.joint.data.local_frame1.translation;
            let segment = HingeSegment::new(hinge.parent_point, child, anchor);
            (hinge.dl_dq, hinge.d2l_dq2) = (segment.dl_dq, segment.d2l_dq2);
            length_m += segment.length_m;
            velocity += hinge.dl_dq * velocities.get(hinge.sums).copied().unwrap_or(0.0);
        }
        Some((length_m, velocity))
    }

    /// [`Self::sample_multibody`] over impulse joints, with `relative[joint]` each joint's child
    /// body pose and motion in its parent's frame and the joint's anchor there (`None` if a
    /// body is gone).
    #[inline]
    pub(super) fn sample_relative(
        &mut self,
        relative: &[Option<(MovingFrame, Vector)>],
    ) -> Option<(Real, Real)> {
        let mut length_m = self.fixed_length_m;
        let mut velocity = 0.0;
        for hinge in &mut self.hinges {
            let (frame, anchor) = relative.get(hinge.joint)?.as_ref()?;
            let (child, child_velocity) = frame.point_and_velocity(hinge.child_point);
            let segment = HingeSegment::new(hinge.parent_point, child, *anchor);
            (hinge.dl_dq, hinge.d2l_dq2) = (segment.dl_dq, segment.d2l_dq2);
            length_m += segment.length_m;
            if segment.length_m > 0.0 {
                velocity += (child - hinge.parent_point).dot(child_velocity) / segment.length_m;
            }
        }
        Some((length_m, velocity))
    }

    /// Adds the last sample's generalized forces `-tension dl/dq` (N m) and, if `implicit`,
    /// each spanned joint's stiffness over the step `slope (dl/dq)^2 + tension d^2l/dq^2`
    /// (N m/rad, `slope` in N/m) to the joints' `(torque, stiffness)` sums. Cross terms between
    /// joints are not added (they stay explicit).
    #[inline]
    pub(super) fn add(&self, tension: Real, slope: Real, implicit: bool, sums: &mut [JointSums]) {
        for hinge in &self.hinges {
            if let Some(sum) = sums.get_mut(hinge.sums) {
                sum.tau -= tension * hinge.dl_dq;
                if implicit {
                    sum.stiffness += slope * hinge.dl_dq * hinge.dl_dq + tension * hinge.d2l_dq2;
                }
            }
        }
    }
}

/// The geometry of a segment over a revolute joint, in the joint's parent frame: from
/// `parent_point` (fixed there) to `child_point` (turned by the joint angle `q` about `anchor`).
#[derive(Clone, Copy, Debug, PartialEq)]
struct HingeSegment {
    /// `l`, m.
    length_m: Real,
    /// `dl/dq`, m/rad (zero for a zero-length segment).
    dl_dq: Real,
    /// `d^2 l / dq^2`, m/rad^2 (zero for a zero-length segment).
    d2l_dq2: Real,
}

impl HingeSegment {
    #[inline(always)]
    fn new(parent_point: Vector, child_point: Vector, anchor: Vector) -> Self {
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
