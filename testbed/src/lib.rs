//! The scenes of the rapier-muscles testbed demo, without a window.
//!
//! A [`Scene`] is a Rapier [`PhysicsWorld`](rapier_muscles::rapier::prelude::PhysicsWorld), its
//! [`MuscleSet`](rapier_muscles::muscle::MuscleSet) and the arms in it, each driven by held
//! activations or by goals through a controller. The binary shows them in Rapier's testbed
//! (`src/main.rs`); the tests step them without a display. [`overlay`] is what the demo draws
//! on top of Rapier's bodies, as plain data.

pub mod overlay;
pub mod scene;
mod scenes;

pub use scene::{Drive, GoalDrive, Method, Scene, SceneArm, SceneError, SceneKind, View};
