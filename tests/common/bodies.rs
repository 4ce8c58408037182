//! What the tests read of a body's motion, independently of the crate: the centre of mass from
//! the body's pose, and the exact twist of a multibody link (`J q_dot`).

use rapier_muscles::math::{Real, Vector};
use rapier_muscles::rapier::dynamics::{MultibodyJointSet, RigidBody, RigidBodyHandle};

/// The world position of a body's centre of mass, from its current pose.
pub fn center_of_mass_in_world(body: &RigidBody) -> Vector {
    body.position()
        .transform_point(body.mass_properties().local_mprops.local_com)
}

/// A body's motion: its centre of mass, the velocity there (m/s) and its angular velocity
/// (rad/s).
pub struct Twist {
    pub center_of_mass: Vector,
    pub linear: Vector,
    pub angular: Real,
}

impl Twist {
    /// The velocity of a world point moving with the body, m/s.
    pub fn point_velocity(&self, point: Vector) -> Vector {
        let r = point - self.center_of_mass;
        self.linear + Vector::new(-self.angular * r.y, self.angular * r.x)
    }
}

/// The exact twist of `body`: for a multibody link its body Jacobian times the generalized
/// velocities (the rigid body's own velocity lags a substep), else its rigid-body velocity.
pub fn body_twist(
    handle: RigidBodyHandle,
    body: &RigidBody,
    multibodies: &MultibodyJointSet,
) -> Twist {
    let center_of_mass = center_of_mass_in_world(body);
    let link = multibodies.rigid_body_link(handle);
    if let Some(multibody) = link.and_then(|l| multibodies.get_multibody(l.multibody)) {
        let twist = multibody.body_jacobian(link.unwrap().id) * multibody.generalized_velocity();
        return Twist {
            center_of_mass,
            linear: Vector::new(twist[0], twist[1]),
            angular: twist[2],
        };
    }
    Twist {
        center_of_mass,
        linear: body.linvel(),
        angular: body.angvel(),
    }
}
