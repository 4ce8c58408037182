//! Analysis from the physics world: rest states (and, later, stiffness, equilibria, sweeps).

pub mod rest;

pub use rest::{simulate_to_rest, RestCriterion, RestState, StepChanges};
