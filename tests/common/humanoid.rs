//! The humanoid presets hung from a fixed torso, for the tests of their goals.

use rapier_muscles::arm::{ArmBuilder, ArmSpec, JointKind};
use rapier_muscles::math::Real;
use rapier_muscles::model::ArmModel;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::prelude::*;

/// Hanging straight down: the base turned by -pi/2.
pub const HANG_RAD: Real = -std::f64::consts::FRAC_PI_2 as Real;

/// `spec` hung from a fixed base on joints of `kind`, and its static model.
pub fn built(spec: &ArmSpec, kind: JointKind) -> (PhysicsWorld, MuscleSet, ArmModel) {
    let mut world = PhysicsWorld::new();
    let mut muscles = MuscleSet::new();
    let arm = ArmBuilder::new(spec.clone())
        .joint_kind(kind)
        .strength(1.0)
        .turned(HANG_RAD)
        .build(&mut world, &mut muscles)
        .unwrap();
    let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
    (world, muscles, model)
}
