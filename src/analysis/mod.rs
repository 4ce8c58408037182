//! Analysis from the physics world: rest states by simulation, stiffness, static equilibria,
//! sweeps.

pub mod controller;
pub mod equilibrium;
pub mod inverse;
pub mod pps;
pub mod rest;
pub mod sweep;
pub mod trajectory;

pub use equilibrium::{
    analyse_rest_state, count_kinds, scan_equilibria, solve_equilibrium, solve_equilibrium_from,
    Equilibrium, RestKind, SolverSettings, Stability,
};
pub use rest::{simulate_to_rest, RestCriterion, RestState, StepChanges};
pub use sweep::{
    activation_grid, analyse_point, apply_overrides, max_activations, random_activations,
    run_sweep, shard_range, Override, RestMethod, SweepError, SweepPlan, SweepPoint, SweepSettings,
    Variant,
};
pub use trajectory::{simulate_schedule, ActivationSchedule, Trajectory, TrajectorySample};
