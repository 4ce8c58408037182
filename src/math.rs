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
pub(crate) fn cross(a: Vector, b: Vector) -> Real {
    a.x * b.y - a.y * b.x
}

/// `w x r` for an angular velocity `w` about the z axis: the velocity of a point at offset `r`.
#[inline]
#[must_use]
pub(crate) fn angular_cross(angular: Real, offset: Vector) -> Vector {
    Vector::new(-angular * offset.y, angular * offset.x)
}

/// `true` if the value is finite (neither NaN nor infinite).
#[inline]
#[must_use]
pub(crate) fn is_finite_vector(v: Vector) -> bool {
    v.x.is_finite() && v.y.is_finite()
}

/// `true` if every value is finite. `0 x` is exactly zero (of either sign) for a finite `x` and
/// NaN for an infinite or NaN one, so a single comparison checks them all, without a branch per
/// value.
#[inline]
#[must_use]
pub(crate) fn all_finite<const N: usize>(values: [Real; N]) -> bool {
    values.iter().fold(0.0, |sum, &v| sum + 0.0 * v) == 0.0
}

/// `true` if `|value| <= tolerance`; `false` for NaN (a NaN is never within a tolerance).
#[inline]
pub(crate) fn within(value: Real, tolerance: Real) -> bool {
    value.abs() <= tolerance
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_finite_rejects_exactly_the_non_finite_values() {
        let finite = [
            0.0,
            -0.0,
            1.0,
            -Real::MAX,
            Real::MAX,
            Real::MIN_POSITIVE * 0.5,
        ];
        for &a in &finite {
            for &b in &finite {
                assert!(all_finite([a, b]), "{a} {b}");
                assert!(all_finite([a, b, Real::MAX]), "{a} {b}");
            }
            for bad in [Real::NAN, Real::INFINITY, Real::NEG_INFINITY] {
                assert!(!all_finite([a, bad]), "{a} {bad}");
                assert!(!all_finite([bad, a]), "{bad} {a}");
                assert!(!all_finite([a, a, bad]), "{a} {bad}");
            }
        }
        assert!(!all_finite([Real::INFINITY, Real::NEG_INFINITY]));
        assert!(all_finite::<0>([]));
    }
}
