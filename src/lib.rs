#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// Index loops read best in the matrix code; casts to `Real` are no-ops in one precision only.
#![allow(clippy::needless_range_loop, clippy::unnecessary_cast)]

#[cfg(all(feature = "f32", feature = "f64"))]
compile_error!("enable exactly one of the features `f32` and `f64` (use `default-features = false` to drop `f64`)");
#[cfg(not(any(feature = "f32", feature = "f64")))]
compile_error!("enable one of the features `f32` (rapier2d) or `f64` (rapier2d-f64)");

/// The selected Rapier build (`rapier2d-f64` with `f64`, `rapier2d` with `f32`).
#[cfg(all(feature = "f32", not(feature = "f64")))]
pub use rapier2d as rapier;
/// The selected Rapier build (`rapier2d-f64` with `f64`, `rapier2d` with `f32`).
#[cfg(feature = "f64")]
pub use rapier2d_f64 as rapier;

pub mod actuation;
pub mod analysis;
pub mod arm;
pub mod draw;
pub mod error;
pub mod hill;
pub(crate) mod impulse;
pub(crate) mod joint_path;
pub(crate) mod joint_plan;
pub mod math;
pub mod muscle;
pub mod path;

pub mod prelude;
