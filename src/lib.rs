//! Hill-type muscle actuators for the Rapier 2D physics engine, and the analysis of
//! muscle-actuated arms: rest postures, the joint stiffness matrix, static equilibria and their
//! stability, parameter sweeps, the paper's PPS controller and an exact inverse from a wanted
//! angle and stiffness to activations.
//!
//! # Quick start
//! ```
//! use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
//! use rapier_muscles::prelude::*;
//! use rapier_muscles::rapier::prelude::*;
//!
//! // A two-link arm on impulse joints in your world, its muscles 100x the paper's.
//! let mut world = PhysicsWorld::new();
//! let mut muscles = MuscleSet::new();
//! let arm = ArmBuilder::new(two_dof()).joint_kind(JointKind::Impulse)
//!     .build(&mut world, &mut muscles).unwrap();
//! // Hold it at an angle and a stiffness per joint (rad, N m/rad).
//! let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
//! let mut controller = GoalController::new(model);
//! for _ in 0..60 {
//!     // The world's gravity, a despawned limb, sleep at the goal; then goals to activations.
//!     controller.sync(&mut world, &mut muscles).unwrap();
//!     let output = controller.solve(&[(0.3, -3.0), (-0.2, -2.0)]).unwrap();
//!     controller.apply(&output, &mut muscles).unwrap();
//!     muscles.step_world(&mut world).unwrap(); // muscles first, then the physics
//!     world.step();
//! }
//! ```
//!
//! # Where things happen
//! | question | module |
//! |---|---|
//! | how a muscle's tension evolves (the Hill model, its exact step) | [`hill`] |
//! | MuJoCo's muscle: its curves, activation dynamics and parameters | [`mujoco`] |
//! | which model a muscle follows | [`muscle::MuscleModel`] |
//! | what a muscle is, and the set the user steps each frame | [`muscle`] |
//! | how tensions reach Rapier (joint springs, impulse-joint motors, body forces) | [`actuation`] |
//! | what an arm does at a pose: torques, stiffness matrix, steady tensions | [`model`] |
//! | where an arm rests for held activations, and is that rest stable | [`analysis::equilibrium`] |
//! | which stiffness the muscles can hold a pose with | [`analysis::window`] |
//! | which activations hold a goal angle and stiffness, every frame | [`control`] |
//! | the paper's protocol: simulate to rest, sweeps, PPS, the inverse and its audit | [`analysis`] |
//! | an arm described as data (TOML/JSON), the paper's presets, the paper's world | [`arm`] |
//! | drawing arms and muscles as SVG | [`draw`] |
//!
//! Precision: feature `f64` (default, `rapier2d-f64`), `f32` (`rapier2d` 0.36) or
//! `f32-rapier-0-35` (`rapier2d` 0.35.0-glamx0.2, the release bevy_rapier2d 0.36 pins; it has no
//! joint friction); [`math`] has the types of the selected build. The game layer's names are in [`prelude`].

#![warn(missing_docs)]
// Index loops read best in the matrix code; casts to `Real` are no-ops in one precision only.
#![allow(clippy::needless_range_loop, clippy::unnecessary_cast)]

// The README's code blocks compile and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

// Exactly one of the precision/release features.
#[cfg(any(
    all(feature = "f32", feature = "f64"),
    all(feature = "f32", feature = "f32-rapier-0-35"),
    all(feature = "f64", feature = "f32-rapier-0-35"),
))]
compile_error!("enable exactly one of the features `f64`, `f32` and `f32-rapier-0-35` (use `default-features = false` to drop `f64`)");
#[cfg(not(any(feature = "f32", feature = "f64", feature = "f32-rapier-0-35")))]
compile_error!("enable one of the features `f64` (rapier2d-f64), `f32` (rapier2d 0.36) or `f32-rapier-0-35` (rapier2d 0.35.0-glamx0.2, for bevy_rapier2d 0.36)");

/// The selected Rapier build (`rapier2d-f64` with `f64`, `rapier2d` with `f32`).
#[cfg(all(feature = "f32", not(feature = "f64")))]
pub use rapier2d as rapier;
/// The selected Rapier build (`rapier2d` 0.35.0-glamx0.2 with `f32-rapier-0-35`).
#[cfg(all(
    feature = "f32-rapier-0-35",
    not(any(feature = "f32", feature = "f64"))
))]
pub use rapier2d_0_35 as rapier;
/// The selected Rapier build (`rapier2d-f64` with `f64`, `rapier2d` with `f32`).
#[cfg(feature = "f64")]
pub use rapier2d_f64 as rapier;

pub mod actuation;
pub mod analysis;
pub mod arm;
pub mod control;
pub mod draw;
pub mod error;
pub mod hill;
pub mod math;
pub mod model;
pub mod mujoco;
pub mod muscle;
pub(crate) mod path;

pub mod prelude;
