//! A hung figure: a fixed torso with the humanoid arm and leg (MuJoCo muscles), holding poses;
//! drag a limb with the mouse and it comes back.

use super::common::{add_arm, empty, goal_drive};
use crate::error::SceneError;
use crate::scene::{Scene, Script, View};
use crate::SceneKind;
use rapier_muscles::arm::{humanoid_arm, humanoid_leg, ArmBuilder, JointKind, ModelKind};
use rapier_muscles::control::JointGoal;
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::rapier::prelude::*;

/// Per limb (arm, leg) the poses it takes in turn (joint angles, rad), each held for
/// [`POSE_SECS`]: stable rests of the static model at [`WINDOW_FRACTION`] of each joint's
/// stiffness window (`tests/humanoid.rs`). The MuJoCo elbow holds (0.3, 0.5) with at most -1.0
/// N m/rad and comes to it slowly: each pose gets 30 s.
const POSES: [[[Real; 2]; 3]; 2] = [
    [[-0.5, 0.2], [0.3, 0.5], [0.0, 1.0]],
    [[-0.3, -0.2], [0.3, -0.6], [0.6, -0.8]],
];
/// The stiffness of every goal: this fraction of the way from the most compliant to the
/// stiffest the muscles hold the pose with, so that it follows the window as the pose moves
/// (a fixed stiffness that suits one pose of the arm is unstable at the next).
const WINDOW_FRACTION: Real = 0.75;
const POSE_SECS: Real = 30.0;
/// How long the goal angles take to move from one pose to the next, s: a limb whose goal jumps
/// far can fall into another rest of the new goal's activations.
const MOVE_SECS: Real = 8.0;

/// The goals at `time_s`: the pose's angles moved to smoothly from the last pose's (from
/// hanging straight at first).
fn humanoid_goals(time_s: Real, limb: usize, _joints: usize) -> Vec<JointGoal> {
    let poses = &POSES[limb];
    let step = (time_s / POSE_SECS) as usize;
    let pose = poses[step % poses.len()];
    let from = if step == 0 {
        [0.0; 2]
    } else {
        poses[(step - 1) % poses.len()]
    };
    let t = ((time_s - step as Real * POSE_SECS) / MOVE_SECS).min(1.0);
    let along = t * t * (3.0 - 2.0 * t);
    pose.iter()
        .zip(from)
        .map(|(&angle, start)| {
            JointGoal::window_fraction(start + (angle - start) * along, WINDOW_FRACTION)
        })
        .collect()
}

/// The torso fixed in the air, the arm from its shoulder and the leg from its hip, hanging
/// down (facing +x), on impulse joints.
pub(super) fn humanoid() -> Result<Scene, SceneError> {
    let view = View {
        at: [0.2, 0.7],
        zoom_px_per_m: 260.0,
    };
    let mut scene = empty(SceneKind::Humanoid, true, view, 1500.0);
    scene.script = Some(humanoid_goals as Script);
    let (shoulder, hip) = (Vector::new(0.0, 1.4), Vector::new(0.0, 0.85));
    for (limb, (spec, at)) in [
        (humanoid_arm(ModelKind::Mujoco), shoulder),
        (humanoid_leg(ModelKind::Mujoco), hip),
    ]
    .into_iter()
    .enumerate()
    {
        let builder = ArmBuilder::new(spec)
            .joint_kind(JointKind::Impulse)
            .strength(1.0)
            .origin(at)
            .turned(-std::f64::consts::FRAC_PI_2 as Real);
        let goals = humanoid_goals(0.0, limb, 2);
        let arm = add_arm(&mut scene, &builder, false, |model, _| {
            Ok(goal_drive(model, None, goals))
        })?;
        // The figure's limbs pass each other (the arm in front of the leg), as a ragdoll's.
        let limbs =
            InteractionGroups::new(Group::GROUP_1, !Group::GROUP_1, InteractionTestMode::And);
        for &body in &arm.bodies {
            for &collider in scene.world.bodies[body].colliders() {
                scene.world.colliders[collider].set_collision_groups(limbs);
            }
        }
        if limb == 0 {
            // The torso, to see the figure by: a sensor from the shoulder down to the hip (the
            // base is turned: its +x points down).
            let half_height = 0.5 * (shoulder.y - hip.y);
            let torso = ColliderBuilder::cuboid(half_height + 0.05, 0.12)
                .translation(Vector::new(half_height, 0.0))
                .sensor(true);
            scene.world.insert_collider(torso, Some(arm.base));
        }
    }
    Ok(scene)
}
