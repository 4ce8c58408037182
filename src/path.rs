//! Muscle paths: polylines of attachment points fixed on rigid bodies.
//!
//! | quantity | formula | unit |
//! |---|---|---|
//! | world point | `p_i = pose(body_i) * local_point_i` | m |
//! | segment direction | `u_i = (p_{i+1} - p_i) / |p_{i+1} - p_i|` (zero for a zero-length segment) | 1 |
//! | length | `l = sum_i |p_{i+1} - p_i|` | m |
//! | force direction at point i | `d_i = u_i - u_{i-1}` (towards its neighbours) | 1 |
//! | force at point i | `T d_i` | N |
//! | lengthening velocity | `dl/dt = -sum_i d_i . v(p_i)` | m/s |
//! | moment arm about a coordinate q | `r = -dl/dq = sum_i d_i . dp_i/dq` | m |
//!
//! The forces `T d_i` do virtual work `T r dq` for a coordinate change `dq`: the generalized torque
//! of a muscle is `T r`, which is what the physics engine sees when it maps the applied forces
//! through the multibody Jacobian.
//!
//! Velocities of multibody links are taken from the multibody's generalized velocities and body
//! Jacobians (exact at the end of a step), not from the rigid bodies' velocities, which lag one
//! substep for multibody links.

use crate::math::{angular_cross, cross, Pose, Real, Vector};
use crate::rapier::dynamics::{
    Multibody, MultibodyJointSet, RigidBody, RigidBodyHandle, RigidBodySet,
};
use serde::{Deserialize, Serialize};

/// A point of a muscle path fixed on a rigid body (the ground is a fixed body).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Attachment {
    /// The body the point is fixed on.
    pub body: RigidBodyHandle,
    /// The point in the body's local frame, m.
    pub local_point: Vector,
}

impl Attachment {
    /// A point fixed at `local_point` (m, body frame) on `body`.
    #[must_use]
    pub fn new(body: RigidBodyHandle, local_point: Vector) -> Self {
        Self { body, local_point }
    }
}

/// One evaluated path point: where it is and where the muscle pulls it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PathSample {
    /// The point in world coordinates, m.
    pub point_in_world: Vector,
    /// Sum of the unit vectors towards the point's neighbours; the force on the point is
    /// `tension * force_direction`.
    pub force_direction: Vector,
}

/// Evaluates a path in the current pose of `bodies`: fills `samples` (one per attachment) and
/// returns the path length in m, or the index of the first attachment whose body is missing.
///
/// `samples` must have the same length as `attachments`.
pub(crate) fn sample_path(
    attachments: &[Attachment],
    bodies: &RigidBodySet,
    samples: &mut [PathSample],
) -> Result<Real, usize> {
    sample_path_with(
        attachments,
        |i| bodies.get(attachments[i].body).map(|b| *b.position()),
        samples,
    )
}

/// [`sample_path`] with the pose of each attachment's body given by `pose_of(index)` (`None`
/// for a missing body), e.g. from poses cached once per step.
pub(crate) fn sample_path_with(
    attachments: &[Attachment],
    pose_of: impl Fn(usize) -> Option<Pose>,
    samples: &mut [PathSample],
) -> Result<Real, usize> {
    let state_of = |i| pose_of(i).map(|pose| (pose, BodyTwist::default()));
    sample_moving_path(attachments, state_of, samples).map(|(length_m, _)| length_m)
}

/// Samples a path whose bodies move, in one pass: `state_of(index)` gives the pose and motion of
/// each attachment's body (`None` for a missing body). Returns the length (m) and the exact
/// lengthening velocity `dl/dt = sum over segments of direction . (v_end - v_start)` (m/s), or
/// the index of the first attachment whose body is missing.
#[inline]
pub(crate) fn sample_moving_path(
    attachments: &[Attachment],
    state_of: impl Fn(usize) -> Option<(Pose, BodyTwist)>,
    samples: &mut [PathSample],
) -> Result<(Real, Real), usize> {
    debug_assert_eq!(attachments.len(), samples.len());
    let points =
        attachments
            .iter()
            .zip(samples.iter_mut())
            .enumerate()
            .map(|(i, (attachment, sample))| {
                let frame = state_of(i).map(|(pose, twist)| MovingFrame::new(&pose, &twist));
                (attachment.local_point, frame, sample)
            });
    sample_moving_points(points)
}

/// A body's pose and motion for one step, in the form the path evaluation uses: a world point
/// is `rotation * local + translation`, its velocity `velocity_at_origin + angular x point`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct MovingFrame {
    cos: Real,
    sin: Real,
    translation: Vector,
    /// The velocity of the body-fixed point at the world origin, m/s.
    velocity_at_origin: Vector,
    angular: Real,
}

impl MovingFrame {
    #[inline]
    pub(crate) fn new(pose: &Pose, twist: &BodyTwist) -> Self {
        let com = twist.center_of_mass;
        Self {
            cos: pose.rotation.re,
            sin: pose.rotation.im,
            translation: pose.translation,
            velocity_at_origin: twist.linear - angular_cross(twist.angular, com),
            angular: twist.angular,
        }
    }

    /// This relative frame (see [`Self::relative_to`]) with its rotation and angular velocity
    /// kept and the point `anchor2` of the body put on the parent's `anchor1`: the body on a
    /// rigid revolute joint at the angle it has (an impulse joint's drift, the solver's give
    /// between its anchors, left out).
    #[inline]
    pub(crate) fn hinged(&self, anchor1: Vector, anchor2: Vector) -> MovingFrame {
        let turned = Vector::new(
            self.cos * anchor2.x - self.sin * anchor2.y,
            self.sin * anchor2.x + self.cos * anchor2.y,
        );
        MovingFrame {
            translation: anchor1 - turned,
            velocity_at_origin: angular_cross(self.angular, -anchor1),
            ..*self
        }
    }

    /// The rotation as `(cos, sin)`.
    #[inline(always)]
    pub(crate) fn rotation(&self) -> (Real, Real) {
        (self.cos, self.sin)
    }

    /// The angle this frame is turned by from a rotation `(cos, sin)`, rad, for a step's small
    /// turn: `asin` of the turn's sine to third order (`s + s^3 / 6`; 7.5e-6 relative at 0.1 rad,
    /// exact at rest), instead of an `atan2` per joint and step.
    #[inline]
    pub(crate) fn angle_from(&self, (cos, sin): (Real, Real)) -> Real {
        let s = self.sin * cos - self.cos * sin;
        s + s * s * s / 6.0
    }

    /// This frame seen from `parent`'s: the body's pose in the parent body's frame, and the
    /// velocity of its points relative to the parent body, in the parent's axes (a point fixed
    /// on the parent has none). Lengths between points of the two bodies are the same in it.
    #[inline]
    pub(crate) fn relative_to(&self, parent: &MovingFrame) -> MovingFrame {
        let (cos, sin) = (parent.cos, parent.sin);
        // The parent's rotation undone: R^T v.
        let unrotate = |v: Vector| Vector::new(cos * v.x + sin * v.y, cos * v.y - sin * v.x);
        let angular = self.angular - parent.angular;
        let origin = parent.translation;
        let relative_velocity = self.velocity_at_origin - parent.velocity_at_origin;
        MovingFrame {
            cos: cos * self.cos + sin * self.sin,
            sin: cos * self.sin - sin * self.cos,
            translation: unrotate(self.translation - origin),
            velocity_at_origin: unrotate(relative_velocity + angular_cross(angular, origin)),
            angular,
        }
    }

    /// The world point of `local` and its velocity.
    #[inline(always)]
    pub(crate) fn point_and_velocity(&self, local: Vector) -> (Vector, Vector) {
        let x = self.cos * local.x - self.sin * local.y + self.translation.x;
        let y = self.sin * local.x + self.cos * local.y + self.translation.y;
        let vx = self.velocity_at_origin.x - self.angular * y;
        let vy = self.velocity_at_origin.y + self.angular * x;
        (Vector::new(x, y), Vector::new(vx, vy))
    }
}

/// The one-pass path evaluation behind [`sample_moving_path`], over `(local point, body frame,
/// sample to fill)` for each point of the path in order.
#[inline(always)]
pub(crate) fn sample_moving_points<'a, F: std::borrow::Borrow<MovingFrame>>(
    points: impl Iterator<Item = (Vector, Option<F>, &'a mut PathSample)>,
) -> Result<(Real, Real), usize> {
    let mut length_m = 0.0;
    let mut velocity = 0.0;
    let mut previous: Option<(Vector, &'a mut PathSample)> = None;
    for (i, (local_point, frame, sample)) in points.enumerate() {
        let (point, point_velocity) = frame.ok_or(i)?.borrow().point_and_velocity(local_point);
        sample.point_in_world = point;
        sample.force_direction = Vector::ZERO;
        if let Some((previous_velocity, previous_sample)) = previous {
            let delta = point - previous_sample.point_in_world;
            let segment_length = delta.length();
            length_m += segment_length;
            if segment_length > 0.0 {
                let direction = delta / segment_length;
                previous_sample.force_direction += direction;
                sample.force_direction = -direction;
                velocity += direction.dot(point_velocity - previous_velocity);
            }
        }
        previous = Some((point_velocity, sample));
    }
    Ok((length_m, velocity))
}

/// The motion of a rigid body: the velocity of its centre of mass and its angular velocity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyTwist {
    /// World position of the centre of mass, m.
    pub center_of_mass: Vector,
    /// Velocity of the centre of mass, m/s.
    pub linear: Vector,
    /// Angular velocity, rad/s.
    pub angular: Real,
}

/// The exact twist of a body: for a multibody link (`link`: its multibody and link id) `J q_dot`
/// from the multibody's body Jacobian and generalized velocities (the rigid body's own velocity
/// lags a substep); for any other moving body its rigid-body velocity; zero for a fixed body.
#[inline]
#[must_use]
pub(crate) fn body_twist_in(body: &RigidBody, link: Option<(&Multibody, usize)>) -> BodyTwist {
    let center_of_mass = center_of_mass_in_world(body);
    if body.is_fixed() {
        // A fixed body never moves (a multibody's fixed root has a zero Jacobian).
        return BodyTwist {
            center_of_mass,
            ..BodyTwist::default()
        };
    }
    if let Some((multibody, link_id)) = link {
        let jacobian = multibody.body_jacobian(link_id);
        let velocities = multibody.generalized_velocity();
        if jacobian.ncols() == velocities.len() && jacobian.nrows() == 3 {
            let mut twist: [Real; 3] = [0.0; 3];
            // Column-major 3 x ndofs: each column is one DoF's (vx, vy, w).
            let columns = jacobian.as_slice().chunks_exact(3);
            for (column, &q_dot) in columns.zip(velocities.as_slice()) {
                twist[0] += column[0] * q_dot;
                twist[1] += column[1] * q_dot;
                twist[2] += column[2] * q_dot;
            }
            return BodyTwist {
                center_of_mass,
                linear: Vector::new(twist[0], twist[1]),
                angular: twist[2],
            };
        }
    }
    BodyTwist {
        center_of_mass,
        linear: body.linvel(),
        angular: body.angvel(),
    }
}

/// The world position of a body's centre of mass, from its current pose.
///
/// Computed from the pose rather than read from the cached world mass properties, which Rapier
/// does not refresh for multibody links at the end of a step.
#[inline]
#[must_use]
pub fn center_of_mass_in_world(body: &RigidBody) -> Vector {
    body.position()
        .transform_point(body.mass_properties().local_mprops.local_com)
}

/// Adds to `generalized` (one entry per degree of freedom of the multibody) the generalized
/// forces of the force `force` (N) applied at `point_in_world` on `body`, by virtual work through
/// the multibody's body Jacobian. Does nothing if the body is not a link of that multibody.
pub(crate) fn add_generalized_force(
    multibodies: &MultibodyJointSet,
    multibody_of_interest: crate::rapier::dynamics::MultibodyIndex,
    body_handle: RigidBodyHandle,
    body: &RigidBody,
    point_in_world: Vector,
    force: Vector,
    generalized: &mut [Real],
) {
    let Some(link_id) = multibodies.rigid_body_link(body_handle) else {
        return;
    };
    if link_id.multibody != multibody_of_interest {
        return;
    }
    let Some(multibody) = multibodies.get_multibody(link_id.multibody) else {
        return;
    };
    let jacobian = multibody.body_jacobian(link_id.id);
    if jacobian.nrows() != 3 || jacobian.ncols() != generalized.len() {
        return;
    }
    let torque_about_com = cross(point_in_world - center_of_mass_in_world(body), force);
    for (dof, value) in generalized.iter_mut().enumerate() {
        *value += jacobian[(0, dof)] * force.x
            + jacobian[(1, dof)] * force.y
            + jacobian[(2, dof)] * torque_about_com;
    }
}
