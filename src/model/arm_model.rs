//! [`ArmModel`]: an arm's kinematics, masses and muscles, read from a Rapier world once.

use super::error::ModelError;
use crate::arm::{JointHandle, Rig};
use crate::math::{Pose, Real, Rotation, Vector};
use crate::muscle::{Attachment, MuscleHandle, MuscleModel, MuscleSet};
use crate::rapier::prelude::*;

/// One revolute joint of the model and the body it carries.
#[derive(Clone, Debug)]
pub(super) struct ModelJoint {
    /// The joint whose child carries this joint (`None`: the root).
    pub(super) parent: Option<usize>,
    /// The joints that turn this joint's child body, as a bit mask (itself included).
    pub(super) chain: u64,
    /// Depth in the tree (0 on the root).
    pub(super) depth: usize,
    /// The joint's frames in its parent and child body.
    frame1: Pose,
    frame2: Pose,
    handle: JointHandle,
    /// The child body.
    pub(super) child: RigidBodyHandle,
    /// The child body: mass (kg) and centre of mass in its frame (m).
    pub(super) mass: Real,
    pub(super) local_com: Vector,
    /// The angle limits, rad (infinite without limits).
    pub(super) limits_rad: [Real; 2],
}

/// One muscle of the model: its path on the model's bodies and its constants.
#[derive(Clone, Debug)]
pub(crate) struct ModelMuscle {
    pub(crate) handle: MuscleHandle,
    /// Attachment points: the body (`None` the root, else the joint whose child it is) and the
    /// point in its frame.
    pub(super) points: Vec<(Option<usize>, Vector)>,
    pub(crate) model: MuscleModel,
    pub(crate) rest_length_m: Real,
    pub(crate) max_activation: Real,
}

/// The joints and muscles of an [`ArmModel`] that are still whole in the world, as indices in
/// the model's order (see [`ArmModel::refresh`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WholeParts {
    /// The whole joints.
    pub joints: Vec<usize>,
    /// The whole muscles.
    pub muscles: Vec<usize>,
}

/// The static model of an arm in a world: revolute joints (impulse or multibody) forming a tree
/// on one fixed or kinematic root, the bodies' masses and centres of mass as Rapier has them,
/// the world's gravity, and the muscles' paths and constants. Read once; ask it at any pose.
///
/// # Example
/// ```
/// use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
/// use rapier_muscles::model::ArmModel;
/// use rapier_muscles::prelude::*;
/// use rapier_muscles::rapier::prelude::*;
///
/// let mut world = PhysicsWorld::new();
/// let mut muscles = MuscleSet::new();
/// let arm = ArmBuilder::new(two_dof()).joint_kind(JointKind::Impulse).build(&mut world, &mut muscles).unwrap();
/// let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
/// let state = model.state(&[0.3, -0.2], &[50.0, 0.0, 20.0, 20.0]).unwrap();
/// println!("torques {:?} N m, stiffness {:?} N m/rad", state.torques_nm, state.stiffness.matrix);
/// ```
#[derive(Clone, Debug)]
pub struct ArmModel {
    pub(crate) root: RigidBodyHandle,
    root_pose: Pose,
    /// Read by [`Self::on_moving_root`]: [`Self::follow_root`] is meaningful.
    moving_root: bool,
    /// Changes whenever the root's pose or the gravity does (answers for one revision hold).
    revision: u64,
    gravity: Vector,
    pub(super) joints: Vec<ModelJoint>,
    /// Joint indices, parents before children.
    pub(super) order: Vec<usize>,
    pub(crate) muscles: Vec<ModelMuscle>,
}

impl ArmModel {
    /// Reads the arm of `joints` (revolute joints forming a tree on one root body, in any order;
    /// the model's joint order is this list's) and its muscles `arm_muscles` from the world. The
    /// root must be fixed or kinematic ([`ModelError::FreeRoot`]; see [`Self::on_moving_root`]).
    pub fn new(
        world: &PhysicsWorld,
        muscles: &MuscleSet,
        joints: &[JointHandle],
        arm_muscles: &[MuscleHandle],
    ) -> Result<Self, ModelError> {
        Self::read(world, muscles, joints, arm_muscles, false)
    }

    /// As [`Self::new`] for an arm on a dynamic root (a character's torso), modelled relative to
    /// the root's pose when read; [`Self::follow_root`] moves the model with it. The model is
    /// quasi-static: right while the root is at rest (standing, or lying on the ground), not
    /// while it accelerates (in free fall the arm weighs nothing, which the model does not know).
    pub fn on_moving_root(
        world: &PhysicsWorld,
        muscles: &MuscleSet,
        joints: &[JointHandle],
        arm_muscles: &[MuscleHandle],
    ) -> Result<Self, ModelError> {
        Self::read(world, muscles, joints, arm_muscles, true)
    }

    /// The model of a [`Rig`]'s arm: its joints and muscles in spec order.
    pub fn of_rig(rig: &Rig) -> Result<Self, ModelError> {
        let joints: Vec<JointHandle> = rig
            .joints()
            .iter()
            .map(|j| JointHandle::Multibody(j.handle))
            .collect();
        Self::new(&rig.world, &rig.muscles, &joints, rig.muscle_handles())
    }

    /// Takes the root body's pose from `world` (for an arm on a moving root).
    pub fn follow_root(&mut self, world: &PhysicsWorld) -> Result<(), ModelError> {
        let root = world.bodies.get(self.root).ok_or(ModelError::MissingRoot)?;
        self.set_root_pose(*root.position());
        Ok(())
    }

    fn set_root_pose(&mut self, pose: Pose) {
        if pose != self.root_pose {
            self.root_pose = pose;
            self.revision += 1;
        }
    }

    /// A number that changes whenever the root's pose or the gravity does: answers computed
    /// for one revision (and the same inputs) hold.
    #[must_use]
    pub fn revision(&self) -> u64 {
        self.revision
    }

    /// The gravity the model weighs the bodies with, m/s^2 (the world's when read).
    #[must_use]
    pub fn gravity(&self) -> Vector {
        self.gravity
    }

    /// Sets the gravity, m/s^2 (e.g. after the game changed its world's).
    pub fn set_gravity(&mut self, gravity: Vector) {
        if gravity != self.gravity {
            self.gravity = gravity;
            self.revision += 1;
        }
    }

    fn read(
        world: &PhysicsWorld,
        muscles: &MuscleSet,
        joints: &[JointHandle],
        arm_muscles: &[MuscleHandle],
        moving_root: bool,
    ) -> Result<Self, ModelError> {
        if joints.is_empty() {
            return Err(ModelError::NoJoints);
        }
        if joints.len() > 64 {
            return Err(ModelError::TooManyJoints {
                count: joints.len(),
            });
        }
        let read: Vec<(RigidBodyHandle, RigidBodyHandle, GenericJoint)> = joints
            .iter()
            .enumerate()
            .map(|(index, &handle)| read_joint(world, handle, index))
            .collect::<Result<_, _>>()?;
        let children: Vec<RigidBodyHandle> = read.iter().map(|r| r.1).collect();
        let mut root = None;
        let mut parents = Vec::with_capacity(joints.len());
        for (index, (body1, _, _)) in read.iter().enumerate() {
            let parent = children.iter().position(|c| c == body1);
            if parent.is_none() && *root.get_or_insert(*body1) != *body1 {
                return Err(ModelError::NotAChain { index });
            }
            parents.push(parent);
        }
        let root = root.ok_or(ModelError::NotAChain { index: 0 })?;
        let depths = tree_depths(&parents)?;
        let mut order: Vec<usize> = (0..joints.len()).collect();
        order.sort_by_key(|&j| depths[j]);
        let mut model: Vec<ModelJoint> = Vec::with_capacity(joints.len());
        for (index, ((_, body2, data), &handle)) in read.iter().zip(joints).enumerate() {
            let child = world
                .bodies
                .get(*body2)
                .ok_or(ModelError::MissingJoint { index })?;
            model.push(ModelJoint {
                parent: parents[index],
                chain: 0,
                depth: depths[index],
                frame1: data.local_frame1,
                frame2: data.local_frame2,
                handle,
                child: *body2,
                mass: child.mass(),
                local_com: child.mass_properties().local_mprops.local_com,
                limits_rad: data
                    .limits(JointAxis::AngX)
                    .map_or([-Real::INFINITY, Real::INFINITY], |l| [l.min, l.max]),
            });
        }
        for &j in &order {
            model[j].chain = (1 << j) | model[j].parent.map_or(0, |p| model[p].chain);
        }
        let root_body = world.bodies.get(root).ok_or(ModelError::MissingRoot)?;
        if root_body.is_dynamic() && !moving_root {
            return Err(ModelError::FreeRoot);
        }
        let mut arm = Self {
            root,
            root_pose: *root_body.position(),
            moving_root,
            revision: 0,
            gravity: world.gravity,
            joints: model,
            order,
            muscles: Vec::with_capacity(arm_muscles.len()),
        };
        for (index, &handle) in arm_muscles.iter().enumerate() {
            let muscle = muscles
                .get(handle)
                .ok_or(ModelError::MissingMuscle { index })?;
            let points = arm.model_points(muscle.attachments()).map_err(|_| {
                ModelError::AttachmentOffArm {
                    muscle: muscle.name().to_string(),
                }
            })?;
            arm.muscles.push(ModelMuscle {
                handle,
                points,
                model: *muscle.model(),
                rest_length_m: muscle.rest_length_m(),
                max_activation: muscle.max_activation(),
            });
        }
        Ok(arm)
    }

    /// Attachment points as model points: the body (`None` the root, else the joint whose child
    /// it is) and the point in its frame; an error for a body off the arm.
    pub(super) fn model_points(
        &self,
        attachments: &[Attachment],
    ) -> Result<Vec<(Option<usize>, Vector)>, ModelError> {
        attachments
            .iter()
            .map(|a| {
                if a.body == self.root {
                    return Ok((None, a.local_point));
                }
                let joint = self.joints.iter().position(|j| j.child == a.body);
                let joint = joint.ok_or_else(|| ModelError::AttachmentOffArm {
                    muscle: String::new(),
                })?;
                Ok((Some(joint), a.local_point))
            })
            .collect()
    }

    /// Takes what the world can change between frames: its gravity and, for an arm on a moving
    /// root, the root's pose. Returns which of the model's joints and muscles are still whole in
    /// `world` and `muscles` (indices in the model's order), or `None` when all are.
    ///
    /// A joint is whole while it and its child body are in the world and its parent joint is
    /// whole; a muscle while it is in the set and every body it attaches to is the root or a
    /// whole joint's child.
    pub fn refresh(
        &mut self,
        world: &PhysicsWorld,
        muscles: &MuscleSet,
    ) -> Result<Option<WholeParts>, ModelError> {
        let root = world.bodies.get(self.root).ok_or(ModelError::MissingRoot)?;
        if self.moving_root {
            self.set_root_pose(*root.position());
        }
        self.set_gravity(world.gravity);
        let mut whole = vec![false; self.joints.len()];
        for &j in &self.order {
            let joint = &self.joints[j];
            let parent_body = joint.parent.map_or(self.root, |p| self.joints[p].child);
            let parent_whole = joint.parent.is_none_or(|p| whole[p]);
            whole[j] = parent_whole
                && world.bodies.contains(joint.child)
                && read_joint(world, joint.handle, j)
                    .is_ok_and(|(body1, body2, _)| body1 == parent_body && body2 == joint.child);
        }
        let muscle_whole = |muscle: &ModelMuscle| {
            muscles.get(muscle.handle).is_some()
                && muscle
                    .points
                    .iter()
                    .all(|(body, _)| body.is_none_or(|j| whole[j]))
        };
        if whole.iter().all(|&w| w) && self.muscles.iter().all(muscle_whole) {
            return Ok(None);
        }
        let joints = (0..whole.len()).filter(|&j| whole[j]).collect();
        let kept = (0..self.muscles.len()).filter(|&k| muscle_whole(&self.muscles[k]));
        Ok(Some(WholeParts {
            joints,
            muscles: kept.collect(),
        }))
    }

    /// The model read again from the world with only the joints and muscles of `parts`
    /// (indices in this model's order), e.g. those [`Self::refresh`] found whole.
    pub fn with_parts(
        &self,
        world: &PhysicsWorld,
        muscles: &MuscleSet,
        parts: &WholeParts,
    ) -> Result<Self, ModelError> {
        let joint = |j: &usize| self.joints.get(*j).map(|joint| joint.handle);
        let joints: Option<Vec<JointHandle>> = parts.joints.iter().map(joint).collect();
        let muscle = |k: &usize| self.muscles.get(*k).map(|muscle| muscle.handle);
        let arm_muscles: Option<Vec<MuscleHandle>> = parts.muscles.iter().map(muscle).collect();
        let (Some(joints), Some(arm_muscles)) = (joints, arm_muscles) else {
            return Err(ModelError::WrongCount {
                what: "parts (an index beyond the model's joints or muscles)",
                got: parts.joints.len() + parts.muscles.len(),
                expected: self.joint_count() + self.muscle_count(),
            });
        };
        Self::read(world, muscles, &joints, &arm_muscles, self.moving_root)
    }

    /// Each joint's child body, in the model's joint order.
    pub fn child_bodies(&self) -> impl Iterator<Item = RigidBodyHandle> + '_ {
        self.joints.iter().map(|j| j.child)
    }

    /// The joints' handles, in the model's joint order.
    #[must_use]
    pub fn joint_handles(&self) -> Vec<JointHandle> {
        self.joints.iter().map(|j| j.handle).collect()
    }

    /// The number of joints.
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.joints.len()
    }

    /// The number of muscles.
    #[must_use]
    pub fn muscle_count(&self) -> usize {
        self.muscles.len()
    }

    /// The muscles' handles, in the model's muscle order.
    #[must_use]
    pub fn muscle_handles(&self) -> Vec<MuscleHandle> {
        self.muscles.iter().map(|m| m.handle).collect()
    }

    /// Each muscle's maximum activation (N), in the model's muscle order.
    #[must_use]
    pub fn max_activations(&self) -> Vec<Real> {
        self.muscles.iter().map(|m| m.max_activation).collect()
    }

    /// Joint `j`'s lower and upper limits, rad (infinite where it has none).
    #[must_use]
    pub fn limits_rad(&self, j: usize) -> [Real; 2] {
        self.joints
            .get(j)
            .map_or([-Real::INFINITY, Real::INFINITY], |joint| joint.limits_rad)
    }

    /// The joints' angles in `world` now (rad, Rapier's revolute angle of each joint; NaN for a
    /// joint or body no longer in the world).
    #[must_use]
    pub fn joint_angles(&self, world: &PhysicsWorld) -> Vec<Real> {
        self.joints
            .iter()
            .map(|joint| joint_angle(world, joint.handle).unwrap_or(Real::NAN))
            .collect()
    }

    /// The world pose of each joint's child body at joint `angles` (rad), e.g. to draw the pose
    /// a rest predicts.
    #[must_use]
    pub fn child_poses(&self, angles: &[Real]) -> Vec<Pose> {
        self.forward(angles).0
    }

    /// The world pose of each joint's child body and each joint's anchor at `angles`.
    pub(super) fn forward(&self, angles: &[Real]) -> (Vec<Pose>, Vec<Vector>) {
        let (mut poses, mut anchors) = (Vec::new(), Vec::new());
        self.forward_into(angles, &mut poses, &mut anchors);
        (poses, anchors)
    }

    /// [`Self::forward`] written over `poses` and `anchors` (missing angles count as 0).
    pub(super) fn forward_into(
        &self,
        angles: &[Real],
        poses: &mut Vec<Pose>,
        anchors: &mut Vec<Vector>,
    ) {
        let n = self.joints.len();
        poses.clear();
        poses.resize(n, Pose::IDENTITY);
        anchors.clear();
        anchors.resize(n, Vector::ZERO);
        for &j in &self.order {
            let joint = &self.joints[j];
            let parent = joint.parent.map_or(self.root_pose, |p| poses[p]);
            let at_joint = parent * joint.frame1;
            anchors[j] = at_joint.translation;
            let angle = angles.get(j).copied().unwrap_or(0.0);
            let turned = at_joint * Pose::from_rotation(Rotation::new(angle));
            poses[j] = turned * joint.frame2.inverse();
        }
    }

    /// The world position of a model point (`None`: on the root) at the poses `poses`.
    pub(super) fn world_point(&self, poses: &[Pose], body: Option<usize>, local: Vector) -> Vector {
        match body {
            None => self.root_pose.transform_point(local),
            Some(b) => poses[b].transform_point(local),
        }
    }

    /// The joints that turn a point on `body` (`None`: the root), as a bit mask.
    pub(super) fn chain_of(&self, body: Option<usize>) -> u64 {
        body.map_or(0, |b| self.joints[b].chain)
    }
}

/// A joint's bodies and data in the world, if it is revolute.
fn read_joint(
    world: &PhysicsWorld,
    handle: JointHandle,
    index: usize,
) -> Result<(RigidBodyHandle, RigidBodyHandle, GenericJoint), ModelError> {
    let (body1, body2, data) = match handle {
        JointHandle::Impulse(h) => {
            let joint = world
                .impulse_joints
                .get(h)
                .ok_or(ModelError::MissingJoint { index })?;
            (joint.body1(), joint.body2(), joint.data)
        }
        JointHandle::Multibody(h) => {
            let (multibody, link) = world
                .multibody_joints
                .get(h)
                .ok_or(ModelError::MissingJoint { index })?;
            let link = multibody
                .link(link)
                .ok_or(ModelError::MissingJoint { index })?;
            let parent = link
                .parent_id()
                .and_then(|p| multibody.link(p))
                .ok_or(ModelError::NotAChain { index })?;
            (
                parent.rigid_body_handle(),
                link.rigid_body_handle(),
                link.joint.data,
            )
        }
    };
    if data.locked_axes != JointAxesMask::LOCKED_REVOLUTE_AXES {
        return Err(ModelError::NotRevolute { index });
    }
    Ok((body1, body2, data))
}

/// Each joint's depth below the root, or the first joint on a cycle.
fn tree_depths(parents: &[Option<usize>]) -> Result<Vec<usize>, ModelError> {
    (0..parents.len())
        .map(|index| {
            let mut depth = 0;
            let mut at = parents[index];
            while let Some(p) = at {
                depth += 1;
                if depth > parents.len() {
                    return Err(ModelError::NotAChain { index });
                }
                at = parents[p];
            }
            Ok(depth)
        })
        .collect()
}

/// Rapier's revolute angle of a joint in `world`, rad.
fn joint_angle(world: &PhysicsWorld, handle: JointHandle) -> Option<Real> {
    match handle {
        JointHandle::Impulse(h) => {
            let joint = world.impulse_joints.get(h)?;
            let b1 = world.bodies.get(joint.body1())?;
            let b2 = world.bodies.get(joint.body2())?;
            let frame1 = b1.rotation() * joint.data.local_frame1.rotation;
            let frame2 = b2.rotation() * joint.data.local_frame2.rotation;
            Some((frame1.inverse() * frame2).angle())
        }
        JointHandle::Multibody(h) => {
            let (multibody, link) = world.multibody_joints.get(h)?;
            Some(multibody.link(link)?.joint().coords()[2])
        }
    }
}
