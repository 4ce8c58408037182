//! The static model of an arm in your own world: a chain (or tree) of revolute joints, impulse
//! or multibody, from a fixed body, read from the world once ([`ArmModel::new`]) with frames,
//! masses and centres of mass as Rapier has them and the muscles' attachments and constants.
//! It gives the static torques and stiffness at any pose ([`ArmModel::static_state`]) and the
//! static rest for held activations ([`ArmModel::rest`]); [`super::controller`] inverts it.

use crate::arm::GameJoint;
use crate::math::{cross, na, Real, Vector};
use crate::muscle::{MuscleHandle, MuscleSet};
use crate::rapier::math::{Pose, Rotation};
use crate::rapier::prelude::*;
use thiserror::Error;

/// Why an [`ArmModel`] cannot be made.
#[derive(Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum ControllerError {
    /// A joint handle is not in the world.
    #[error("joint {index} of the arm is not in the world; pass the arm's joints, root first")]
    MissingJoint {
        /// Its index in the list given.
        index: usize,
    },
    /// A joint is not revolute.
    #[error("joint {index} of the arm is not a revolute joint; the controller drives revolute joints only")]
    NotRevolute {
        /// Its index in the list given.
        index: usize,
    },
    /// A joint's parent body is neither the root nor the child of an earlier joint.
    #[error("joint {index}'s parent body is not on the arm; list the joints root first")]
    NotAChain {
        /// Its index in the list given.
        index: usize,
    },
    /// The root body moves by itself.
    #[error("the arm's root body is dynamic; the static model needs a fixed or kinematic root (ArmModel::on_moving_root models an arm on a root at rest)")]
    FreeRoot,
    /// A muscle handle is not in the set.
    #[error("muscle {index} of the arm is not in the muscle set")]
    MissingMuscle {
        /// Its index in the list given.
        index: usize,
    },
    /// A muscle attaches to a body that is neither the root nor on the arm.
    #[error("muscle `{muscle}` attaches to a body off the arm")]
    AttachmentOffArm {
        /// The muscle's name.
        muscle: String,
    },
    /// The goals do not match the joints.
    #[error("{got} goals for an arm of {expected} joints")]
    WrongGoalCount {
        /// Goals given.
        got: usize,
        /// Joints of the arm.
        expected: usize,
    },
    /// A goal is not finite.
    #[error("goal {index} is not finite: give an angle in rad and a stiffness in N m/rad")]
    NonFiniteGoal {
        /// Its joint.
        index: usize,
    },
}

#[derive(Clone, Debug)]
struct ModelJoint {
    /// The joint whose child carries this joint (`None`: the root).
    parent: Option<usize>,
    /// The joint's frames in its parent and child body.
    frame1: Pose,
    frame2: Pose,
    handle: GameJoint,
    /// The child body: mass (kg) and centre of mass in its frame (m).
    mass: Real,
    local_com: Vector,
    /// The angle limits, rad (infinite without limits).
    limits_rad: [Real; 2],
}

#[derive(Clone, Debug)]
pub(super) struct ModelMuscle {
    pub(super) handle: MuscleHandle,
    /// Attachment points: the body (`None` the root, else the joint whose child it is) and the
    /// point in its frame.
    points: Vec<(Option<usize>, Vector)>,
    pub(super) rest_length_m: Real,
    pub(super) kp: Real,
    pub(super) gain: Real,
    pub(super) effective_stiffness: Real,
    pub(super) max_activation: Real,
}

/// The static model of an arm in a world: its kinematics, masses and muscles.
#[derive(Clone, Debug)]
pub struct ArmModel {
    root: RigidBodyHandle,
    root_pose: Pose,
    gravity: Vector,
    joints: Vec<ModelJoint>,
    pub(super) muscles: Vec<ModelMuscle>,
}

/// A static rest of an [`ArmModel`] (see [`ArmModel::rest`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelRest {
    /// Joint angles, rad.
    pub angles_rad: Vec<Real>,
    /// Remaining static torques, N m (zero at free joints; at a limit, the push into it).
    pub torques_nm: Vec<Real>,
    /// The stiffness matrix there, N m/rad.
    pub stiffness: Vec<Vec<Real>>,
    /// Per joint: held at a limit.
    pub at_limit: Vec<bool>,
    /// Every free direction is restoring (eigenvalues of the symmetric stiffness negative).
    pub stable: bool,
    /// The torques fell below the tolerance within the iteration cap.
    pub converged: bool,
    /// Newton iterations.
    pub iterations: usize,
}

/// The geometry of the model at one pose: joint anchors and every muscle's length and
/// derivatives per joint.
pub(super) struct PoseGeometry {
    /// Per muscle: length (m), `dl/dq_j` (m/rad), `d^2 l/dq_j^2` (m/rad^2).
    pub(super) muscles: Vec<(Real, Vec<Real>, Vec<Real>)>,
    /// Per joint: gravity's torque (N m) and stiffness diagonal (N m/rad).
    pub(super) gravity: Vec<(Real, Real)>,
}

fn perp(v: Vector) -> Vector {
    Vector::new(-v.y, v.x)
}

impl ArmModel {
    /// Reads the arm of `joints` (root first; each joint's parent body is the root or an earlier
    /// joint's child) and its muscles `arm_muscles` from the world. The root must be fixed or
    /// kinematic ([`ControllerError::FreeRoot`]; see [`Self::on_moving_root`]).
    pub fn new(
        world: &PhysicsWorld,
        muscles: &MuscleSet,
        joints: &[GameJoint],
        arm_muscles: &[MuscleHandle],
    ) -> Result<Self, ControllerError> {
        Self::read(world, muscles, joints, arm_muscles, false)
    }

    /// As [`Self::new`] for an arm on a dynamic root (a character's torso), modelled relative to
    /// the root's pose when read; [`Self::follow_root`] moves the model with it. The model is
    /// quasi-static: right while the root is at rest (standing, or lying on the ground), not
    /// while it accelerates (in free fall the arm weighs nothing, which the model does not know).
    pub fn on_moving_root(
        world: &PhysicsWorld,
        muscles: &MuscleSet,
        joints: &[GameJoint],
        arm_muscles: &[MuscleHandle],
    ) -> Result<Self, ControllerError> {
        Self::read(world, muscles, joints, arm_muscles, true)
    }

    /// Takes the root body's pose from `world` (for an arm on a moving root).
    pub fn follow_root(&mut self, world: &PhysicsWorld) -> Result<(), ControllerError> {
        let root = world
            .bodies
            .get(self.root)
            .ok_or(ControllerError::MissingJoint { index: 0 })?;
        self.root_pose = *root.position();
        Ok(())
    }

    fn read(
        world: &PhysicsWorld,
        muscles: &MuscleSet,
        joints: &[GameJoint],
        arm_muscles: &[MuscleHandle],
        moving_root: bool,
    ) -> Result<Self, ControllerError> {
        let mut model = Vec::with_capacity(joints.len());
        let mut children = Vec::with_capacity(joints.len());
        let mut root = None;
        for (index, &handle) in joints.iter().enumerate() {
            let (body1, body2, data) = match handle {
                GameJoint::Impulse(h) => {
                    let joint = world
                        .impulse_joints
                        .get(h)
                        .ok_or(ControllerError::MissingJoint { index })?;
                    (joint.body1(), joint.body2(), joint.data)
                }
                GameJoint::Multibody(h) => {
                    let (multibody, link) = world
                        .multibody_joints
                        .get(h)
                        .ok_or(ControllerError::MissingJoint { index })?;
                    let link = multibody
                        .link(link)
                        .ok_or(ControllerError::MissingJoint { index })?;
                    let parent = link
                        .parent_id()
                        .and_then(|p| multibody.link(p))
                        .ok_or(ControllerError::NotAChain { index })?;
                    (
                        parent.rigid_body_handle(),
                        link.rigid_body_handle(),
                        link.joint.data,
                    )
                }
            };
            if data.locked_axes != JointAxesMask::LOCKED_REVOLUTE_AXES {
                return Err(ControllerError::NotRevolute { index });
            }
            let parent = match children.iter().position(|&c| c == body1) {
                Some(p) => Some(p),
                None if index == 0 => None,
                None if root == Some(body1) => None,
                None => return Err(ControllerError::NotAChain { index }),
            };
            if index == 0 {
                root = Some(body1);
            }
            let child = world
                .bodies
                .get(body2)
                .ok_or(ControllerError::MissingJoint { index })?;
            model.push(ModelJoint {
                parent,
                frame1: data.local_frame1,
                frame2: data.local_frame2,
                handle,
                mass: child.mass(),
                local_com: child.mass_properties().local_mprops.local_com,
                limits_rad: data
                    .limits(JointAxis::AngX)
                    .map_or([-Real::INFINITY, Real::INFINITY], |l| [l.min, l.max]),
            });
            children.push(body2);
        }
        let root = root.ok_or(ControllerError::MissingJoint { index: 0 })?;
        let root_body = world.bodies.get(root).ok_or(ControllerError::FreeRoot)?;
        if root_body.is_dynamic() && !moving_root {
            return Err(ControllerError::FreeRoot);
        }
        let mut model_muscles = Vec::with_capacity(arm_muscles.len());
        for (index, &handle) in arm_muscles.iter().enumerate() {
            let muscle = muscles
                .get(handle)
                .ok_or(ControllerError::MissingMuscle { index })?;
            let points = muscle
                .attachments()
                .iter()
                .map(|a| {
                    if a.body == root {
                        Ok((None, a.local_point))
                    } else {
                        let joint =
                            children.iter().position(|&c| c == a.body).ok_or_else(|| {
                                ControllerError::AttachmentOffArm {
                                    muscle: muscle.name().to_string(),
                                }
                            })?;
                        Ok((Some(joint), a.local_point))
                    }
                })
                .collect::<Result<Vec<_>, _>>()?;
            let params = muscle.params();
            model_muscles.push(ModelMuscle {
                handle,
                points,
                rest_length_m: muscle.rest_length_m(),
                kp: params.kp,
                gain: params.gain(),
                effective_stiffness: params.effective_stiffness(),
                max_activation: muscle.max_activation(),
            });
        }
        Ok(Self {
            root,
            root_pose: *root_body.position(),
            gravity: world.gravity,
            joints: model,
            muscles: model_muscles,
        })
    }

    /// The number of joints.
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.joints.len()
    }

    /// Each muscle's maximum activation (N), in the model's muscle order.
    #[must_use]
    pub fn max_activations(&self) -> Vec<Real> {
        self.muscles.iter().map(|m| m.max_activation).collect()
    }

    /// The joints' angles in `world` now (rad, Rapier's revolute angle of each joint).
    #[must_use]
    pub fn joint_angles(&self, world: &PhysicsWorld) -> Vec<Real> {
        self.joints
            .iter()
            .map(|joint| match joint.handle {
                GameJoint::Impulse(h) => {
                    world.impulse_joints.get(h).map_or(Real::NAN, |j| {
                        match (world.bodies.get(j.body1()), world.bodies.get(j.body2())) {
                            (Some(b1), Some(b2)) => {
                                let frame1 = b1.rotation() * j.data.local_frame1.rotation;
                                let frame2 = b2.rotation() * j.data.local_frame2.rotation;
                                (frame1.inverse() * frame2).angle()
                            }
                            _ => Real::NAN,
                        }
                    })
                }
                GameJoint::Multibody(h) => world
                    .multibody_joints
                    .get(h)
                    .and_then(|(mb, link)| mb.link(link))
                    .map_or(Real::NAN, |l| l.joint().coords()[2]),
            })
            .collect()
    }

    /// The world pose of each joint's child body at joint `angles` (rad), e.g. to draw the pose a
    /// [`Self::rest`] predicts.
    #[must_use]
    pub fn child_poses(&self, angles: &[Real]) -> Vec<Pose> {
        self.forward(angles).0
    }

    /// The world pose of each joint's child body and each joint's anchor at `angles`.
    fn forward(&self, angles: &[Real]) -> (Vec<Pose>, Vec<Vector>) {
        let mut poses: Vec<Pose> = Vec::with_capacity(self.joints.len());
        let mut anchors = Vec::with_capacity(self.joints.len());
        for (joint, &q) in self.joints.iter().zip(angles) {
            let parent = joint.parent.map_or(self.root_pose, |p| poses[p]);
            let at_joint = parent * joint.frame1;
            anchors.push(at_joint.translation);
            let turned = at_joint * Pose::from_rotation(Rotation::new(q));
            poses.push(turned * joint.frame2.inverse());
        }
        (poses, anchors)
    }

    /// The static torques (muscles at steady tension plus gravity, N m) and the stiffness
    /// diagonal `k_jj` (N m/rad) at joint `angles` (rad) for `activations` (N, the arm's muscle
    /// order): zero torques mean a rest.
    #[must_use]
    pub fn static_state(&self, angles: &[Real], activations: &[Real]) -> (Vec<Real>, Vec<Real>) {
        let eval = self.evaluate(angles);
        let n = self.joints.len();
        let mut torques: Vec<Real> = eval.gravity.iter().map(|g| g.0).collect();
        let mut stiffness: Vec<Real> = eval.gravity.iter().map(|g| g.1).collect();
        for ((muscle, (length, gradient, curvature)), &activation) in
            self.muscles.iter().zip(&eval.muscles).zip(activations)
        {
            let drive = muscle.kp * (length - muscle.rest_length_m) + activation;
            if drive <= 0.0 {
                continue;
            }
            let tension = muscle.gain * drive;
            for j in 0..n {
                torques[j] -= tension * gradient[j];
                stiffness[j] -=
                    muscle.effective_stiffness * gradient[j] * gradient[j] + tension * curvature[j];
            }
        }
        (torques, stiffness)
    }

    /// The full stiffness matrix `d tau_i / d q_j` (N m/rad) of the static torques at `angles`
    /// for `activations`, by central differences of [`Self::static_state`].
    #[must_use]
    pub fn stiffness_matrix(&self, angles: &[Real], activations: &[Real]) -> Vec<Vec<Real>> {
        let n = self.joints.len();
        let h: Real = if cfg!(feature = "f64") { 1e-6 } else { 1e-3 };
        let mut matrix = vec![vec![0.0; n]; n];
        for j in 0..n {
            let at = |d: Real| {
                let mut q = angles.to_vec();
                q[j] += d;
                self.static_state(&q, activations).0
            };
            let (plus, minus) = (at(h), at(-h));
            for i in 0..n {
                matrix[i][j] = (plus[i] - minus[i]) / (2.0 * h);
            }
        }
        matrix
    }

    /// The static rest of the arm for held `activations` (N, the arm's muscle order): the pose
    /// inside the joint limits where the muscles' steady torques balance gravity, by damped Newton
    /// steps from `start_rad` (a joint pushed into a limit is held there). The static solver of
    /// [`super::equilibrium`] for an arm in your own world.
    #[must_use]
    pub fn rest(&self, activations: &[Real], start_rad: &[Real]) -> ModelRest {
        let n = self.joints.len();
        let mut angles: Vec<Real> = (0..n)
            .map(|j| start_rad.get(j).copied().unwrap_or(0.0))
            .collect();
        // Relative to the torques in play: the rounding of sums of terms of about that size.
        let tolerance: Real = if cfg!(feature = "f64") { 1e-12 } else { 2e-5 };
        let gravity_scale: Real = self
            .evaluate(&angles)
            .gravity
            .iter()
            .map(|g| g.0.abs())
            .sum();
        let mut torques = self.static_state(&angles, activations).0;
        let norm = |t: &[Real], held: &[bool]| {
            t.iter()
                .zip(held)
                .filter(|(_, &h)| !h)
                .map(|(t, _)| t.abs())
                .fold(0.0, Real::max)
        };
        let mut held = vec![false; n];
        let mut iterations = 0;
        let mut converged = false;
        while iterations < 200 {
            // A joint at a limit whose torque pushes into it stays there.
            for j in 0..n {
                let [lo, hi] = self.joints[j].limits_rad;
                held[j] =
                    (angles[j] <= lo && torques[j] < 0.0) || (angles[j] >= hi && torques[j] > 0.0);
            }
            let scale = 1.0 + gravity_scale;
            if norm(&torques, &held) <= tolerance * scale {
                converged = true;
                break;
            }
            iterations += 1;
            let k = self.stiffness_matrix(&angles, activations);
            let free: Vec<usize> = (0..n).filter(|&j| !held[j]).collect();
            let jacobian = na::DMatrix::from_fn(free.len(), free.len(), |r, c| k[free[r]][free[c]]);
            let rhs = na::DVector::from_fn(free.len(), |r, _| -torques[free[r]]);
            let Some(step) = jacobian.lu().solve(&rhs) else {
                break;
            };
            // Backtracking: accept the first step that lowers the free torques.
            let before = norm(&torques, &held);
            let mut fraction = 1.0;
            let mut moved = false;
            for _ in 0..30 {
                let mut trial = angles.clone();
                for (r, &j) in free.iter().enumerate() {
                    let [lo, hi] = self.joints[j].limits_rad;
                    trial[j] = (trial[j] + fraction * step[r]).clamp(lo, hi);
                }
                let trial_torques = self.static_state(&trial, activations).0;
                if norm(&trial_torques, &held) < before {
                    angles = trial;
                    torques = trial_torques;
                    moved = true;
                    break;
                }
                fraction *= 0.5;
            }
            if !moved {
                break;
            }
        }
        let stiffness = self.stiffness_matrix(&angles, activations);
        let free: Vec<usize> = (0..n).filter(|&j| !held[j]).collect();
        let symmetric = na::DMatrix::from_fn(free.len(), free.len(), |r, c| {
            0.5 * (stiffness[free[r]][free[c]] + stiffness[free[c]][free[r]])
        });
        // Every joint held at a limit leaves no free direction to be unstable in (and nalgebra
        // cannot decompose an empty matrix).
        let stable = free.is_empty() || symmetric.symmetric_eigenvalues().iter().all(|&e| e < 0.0);
        ModelRest {
            angles_rad: angles,
            torques_nm: torques,
            stiffness,
            at_limit: held,
            stable,
            converged,
            iterations,
        }
    }

    /// `true` if joint `j` is `body`'s joint or one of its ancestors.
    fn moves(&self, j: usize, body: Option<usize>) -> bool {
        let mut at = body;
        while let Some(b) = at {
            if b == j {
                return true;
            }
            at = self.joints[b].parent;
        }
        false
    }

    pub(super) fn evaluate(&self, angles: &[Real]) -> PoseGeometry {
        let n = self.joints.len();
        let (poses, anchors) = self.forward(angles);
        let world_point = |body: Option<usize>, local: Vector| match body {
            None => self.root_pose.transform_point(local),
            Some(b) => poses[b].transform_point(local),
        };
        let muscles = self
            .muscles
            .iter()
            .map(|muscle| {
                let mut length = 0.0;
                let mut gradient = vec![0.0; n];
                let mut curvature = vec![0.0; n];
                for pair in muscle.points.windows(2) {
                    let (a, b) = (
                        world_point(pair[0].0, pair[0].1),
                        world_point(pair[1].0, pair[1].1),
                    );
                    let delta = b - a;
                    let l = delta.length();
                    length += l;
                    if l <= 0.0 {
                        continue;
                    }
                    let unit = delta / l;
                    for j in 0..n {
                        // d(point)/dq_j = perp(p - c_j) and d^2(point)/dq_j^2 = -(p - c_j) for a
                        // point the joint moves.
                        let d = |body, p: Vector| {
                            if self.moves(j, body) {
                                (perp(p - anchors[j]), anchors[j] - p)
                            } else {
                                (Vector::ZERO, Vector::ZERO)
                            }
                        };
                        let (da, dda) = d(pair[0].0, a);
                        let (db, ddb) = d(pair[1].0, b);
                        let (dd, ddd) = (db - da, ddb - dda);
                        let along = unit.dot(dd);
                        gradient[j] += along;
                        curvature[j] += (dd.length_squared() - along * along) / l + unit.dot(ddd);
                    }
                }
                (length, gradient, curvature)
            })
            .collect();
        let gravity = (0..n)
            .map(|j| {
                let mut torque = 0.0;
                let mut stiffness = 0.0;
                for (b, body) in self.joints.iter().enumerate() {
                    if self.moves(j, Some(b)) {
                        let weight = body.mass * self.gravity;
                        let arm = poses[b].transform_point(body.local_com) - anchors[j];
                        torque += cross(arm, weight);
                        stiffness -= weight.dot(arm);
                    }
                }
                (torque, stiffness)
            })
            .collect();
        PoseGeometry { muscles, gravity }
    }
}
