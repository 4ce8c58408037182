//! Scalar and vector types of the selected Rapier build.
//!
//! With the `f64` feature (the default) these come from `rapier2d-f64`; with `f32` from
//! `rapier2d`. Write `Real` and `Vector`, never a bare `f32`/`f64`/`Vec2`, so one source serves both.

pub use crate::rapier::math::{Pose, Real, Rotation, Vector};

/// nalgebra as used by the selected Rapier (reached through Rapier so the versions cannot drift).
pub use crate::rapier::na;

/// The 2D cross product `a x b` (a scalar: the z component).
#[inline]
#[must_use]
pub fn cross(a: Vector, b: Vector) -> Real {
    a.x * b.y - a.y * b.x
}

/// `w x r` for an angular velocity `w` about the z axis: the velocity of a point at offset `r`.
#[inline]
#[must_use]
pub fn angular_cross(angular: Real, offset: Vector) -> Vector {
    Vector::new(-angular * offset.y, angular * offset.x)
}

/// `true` if the value is finite (neither NaN nor infinite).
#[inline]
#[must_use]
pub fn is_finite_vector(v: Vector) -> bool {
    v.x.is_finite() && v.y.is_finite()
}
