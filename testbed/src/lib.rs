//! The scenes of the rapier-muscles testbed demo, without a window.
//!
//! A [`Scene`] is a Rapier [`PhysicsWorld`](rapier_muscles::rapier::prelude::PhysicsWorld), its
//! [`MuscleSet`](rapier_muscles::muscle::MuscleSet) and the arms in it, each driven by held
//! activations or by goals through a controller ([`drive`]). Each scene is built in a file of its
//! own under `scenes/`, listed in one registry ([`SceneKind::build`]). The binary shows them in
//! Rapier's testbed
//! (`src/main.rs`); the tests step them without a display. [`overlay`] is what the demo draws
//! on top of Rapier's bodies, as plain data.

pub mod drive;
mod error;
mod kind;
pub mod overlay;
pub mod scene;
mod scenes;

pub use drive::{Drive, GoalDrive, Method};
pub use error::SceneError;
pub use kind::SceneKind;
pub use scene::{Look, Scene, SceneArm, View};
