//! Helpers shared by the integration tests.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build
#![allow(dead_code)]

pub mod bodies;
#[cfg(feature = "cli")]
pub mod cli;
pub mod game;
pub mod humanoid;
pub mod joints;
pub mod stiffness;

use rapier_muscles::math::Real;

/// `f64` tolerance in the f64 build, `f32` tolerance in the f32 build.
pub fn tol(f64_tol: f64, f32_tol: f64) -> Real {
    if core::mem::size_of::<Real>() == 8 {
        f64_tol as Real
    } else {
        f32_tol as Real
    }
}

/// Asserts `|a - b| <= tolerance`, with a message naming the quantity.
#[track_caller]
pub fn assert_close(what: &str, actual: Real, expected: Real, tolerance: Real) {
    assert!(
        (actual - expected).abs() <= tolerance,
        "{what}: {actual} vs expected {expected} (|diff| {} > {tolerance})",
        (actual - expected).abs()
    );
}
