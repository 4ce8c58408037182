//! The paper's arms as the paper has them, activations from sliders.

use super::common::{add_arm, empty};
use crate::drive::Drive;
use crate::error::SceneError;
use crate::scene::{Scene, View};
use crate::SceneKind;
use rapier_muscles::arm::{one_dof, two_dof, ArmBuilder, ArmSpec, JointKind};
use rapier_muscles::math::Real;

/// The 1DOF arm.
pub(super) fn one_dof_arm() -> Result<Scene, SceneError> {
    paper(SceneKind::PaperOneDof, one_dof(), &[0.6, 0.2])
}

/// The 2DOF arm.
pub(super) fn two_dof_arm() -> Result<Scene, SceneError> {
    paper(SceneKind::PaperTwoDof, two_dof(), &[0.6, 0.2, 0.3, 0.5])
}

/// A paper arm as the paper has it (strength 1, 30 g limbs, no gravity) on multibody joints,
/// its activations held at `activations` until the sliders move them.
fn paper(kind: SceneKind, spec: ArmSpec, activations: &[Real]) -> Result<Scene, SceneError> {
    // The shoulder left of centre and low: the arm clear of the testbed's panel (top left)
    // and ours (top right).
    let view = View {
        at: [0.48, 0.18],
        zoom_px_per_m: 500.0,
    };
    let mut scene = empty(kind, false, view, 0.5);
    let builder = ArmBuilder::new(spec)
        .joint_kind(JointKind::Multibody)
        .strength(1.0);
    let held = activations.to_vec();
    add_arm(&mut scene, &builder, false, |_, _| Ok(Drive::Held(held)))?;
    Ok(scene)
}
