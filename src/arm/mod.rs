//! Arms: the serde model ([`ArmSpec`]), the paper's presets, a humanoid's arm and leg for games,
//! and the [`Rig`] built from a spec.

mod game;
mod humanoid;
mod presets;
mod rig;
mod spec;

pub use game::{ArmBuilder, ArmHandles, JointHandle, JointKind};
pub use humanoid::{humanoid_arm, humanoid_leg, HUMAN_LINEAR};
pub use presets::{
    chain, one_dof, preset, two_dof, two_dof_biarticular, LIMB_LENGTH_M, LIMB_MASS_KG, PRESET_NAMES,
};
pub use rig::{flush_subnormal_velocities, Rig, RigError, RigJoint};
pub use spec::{
    ArmSpec, BodySpec, JointSpec, ModelKind, MujocoSpec, MuscleParam, MuscleSpec, PathPointSpec,
    SimulationSpec, SpecError, DEFAULT_DT_SECS, DEFAULT_JOINT_DAMPING, DEFAULT_SUBSTEPS, GROUND,
};
