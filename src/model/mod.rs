//! The static model of an arm: what its muscles and gravity do at any pose and activations.
//!
//! One type, [`ArmModel`], read from a Rapier world (the paper's [`crate::arm::Rig`], a game arm
//! on impulse or multibody joints, your own bodies), answers every static question:
//!
//! | question | call | unit |
//! |---|---|---|
//! | joint torques of steady tensions plus gravity | [`ArmModel::state`] `.torques_nm` | N m |
//! | stiffness matrix `d tau_i / d q_j` and its elastic, geometric, gravity terms | [`ArmModel::state`] `.stiffness` | N m/rad |
//! | each muscle's steady tension and its slope `dT/dl` | [`ArmModel::state`] `.muscles` | N, N/m |
//! | path lengths, moment arms, path Hessians | [`ArmModel::geometry`] | m, m/rad, m/rad^2 |
//!
//! The static solver ([`crate::analysis::equilibrium`]), the inverse, PPS, the goal controller
//! and the sweeps all ask it; simulating to rest stays in the world.

mod arm_model;
mod error;
mod geometry;
mod length_range;
mod state;

pub use crate::muscle::THRESHOLD_TOLERANCE_N;
pub use arm_model::{ArmModel, WholeParts};
pub use error::ModelError;
pub use geometry::PathGeometry;
pub(crate) use state::steady_affine;
pub use state::{StaticMuscle, StaticState, Stiffness};
