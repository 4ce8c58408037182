//! The paper's protocol and the analyses on it: rest states by simulation in the world
//! ([`rest`], [`trajectory`]), the static solver on the arm's model ([`equilibrium`]), sweeps
//! ([`sweep`]), the PPS controller and its tables ([`pps`]), the inverse and its audit
//! ([`inverse`]), and the stiffness window the muscles can hold a pose with ([`window`]). The
//! game layer's goal controller is [`crate::control`].

pub mod equilibrium;
pub mod inverse;
pub mod pps;
pub mod rest;
pub mod sweep;
pub mod trajectory;
pub mod window;

pub use equilibrium::{
    analyse_rest_state, count_kinds, scan_equilibria, solve_equilibrium, solve_equilibrium_from,
    RestKind, RestState, SolverSettings, Stability,
};
pub use rest::{simulate_to_rest, RestCriterion, SimulatedRest, StepChanges};
pub use sweep::{
    activation_grid, analyse_point, apply_overrides, max_activations, random_activations,
    run_sweep, shard_range, Override, RestMethod, SweepError, SweepPlan, SweepSettings, Variant,
};
pub use trajectory::{simulate_schedule, ActivationSchedule, Trajectory, TrajectorySample};
pub use window::StiffnessWindow;
