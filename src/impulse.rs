//! Muscle torques on impulse revolute joints, solved implicitly through force-based motors.
//!
//! A muscle whose every segment lies on one body or spans one revolute joint of the
//! `ImpulseJointSet` (how Rapier ragdolls are built) does not push on its bodies. Per spanned
//! joint, its generalized torque `tau = -T dl/dq` and its stiffness over the step
//! `k = s (dl/dq)^2 + T d^2l/dq^2` (`s` the Hill step's slope in the length, see
//! [`crate::joint_path`]) become the joint's motor with [`MotorModel::ForceBased`] and target
//! `q0 + tau / k`: Rapier solves its force `k (q_target - q')` at the end of each substep, which
//! is `tau - k (q' - q0)`, the muscle's torque linearised in the motion. Only a restoring
//! stiffness can go there; with none, and beyond a target [`MAX_TARGET_OFFSET_RAD`] away (Rapier
//! wraps angle errors to `[-pi, pi]`), the torque stays explicit, as a torque pair on the two
//! bodies.
//!
//! The muscle's forces at its points equal that torque pair plus a force pair at the joint,
//! which the joint takes up; so the motion is the muscle's. A joint with a motor of the user's
//! own is left to body forces.

use crate::math::{cross, Real, Vector};
use crate::rapier::dynamics::{
    ImpulseJointHandle, ImpulseJointSet, JointAxesMask, JointAxis, JointMotor, MotorModel,
    RigidBodyHandle, RigidBodySet,
};

/// The farthest a motor's target angle is put from the current angle, rad; a constant torque
/// beyond `k` times this is applied as body torques.
pub(crate) const MAX_TARGET_OFFSET_RAD: Real = 1.0;

/// One segment of a muscle path that spans an impulse revolute joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ImpulseHinge {
    /// The joint in [`ImpulseDrive::joints`].
    entry: usize,
    /// The segment's first attachment (the second is the next one).
    first: usize,
    /// The segment's second attachment is on the joint's second body (the child).
    second_on_child: bool,
}

/// A muscle path over impulse revolute joints (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ImpulsePath {
    hinges: Vec<ImpulseHinge>,
}

/// One impulse joint the muscles drive.
#[derive(Clone, Debug, PartialEq)]
struct DrivenJoint {
    handle: ImpulseJointHandle,
    body1: RigidBodyHandle,
    body2: RigidBodyHandle,
    /// The two bodies' slots in the muscle set's load table (the plan is made again whenever
    /// that table is).
    slots: (usize, usize),
    /// The joint anchor on the second body, in its frame, m.
    anchor2: Vector,
    /// This step's sums: torque on the second body relative to the first (N m) and stiffness
    /// (N m/rad).
    tau: Real,
    stiffness: Real,
    /// The motor the set last wrote.
    written: Option<JointMotor>,
    /// Still used by a muscle (joints no muscle uses get their motor removed, then dropped).
    used: bool,
}

/// The impulse joints the muscles drive, and the per-step sums for them.
#[derive(Clone, Debug, Default)]
pub(crate) struct ImpulseDrive {
    joints: Vec<DrivenJoint>,
    /// The number of impulse joints when the paths were planned (a change makes a new plan).
    planned_joint_count: Option<usize>,
}

impl ImpulseDrive {
    /// `true` if the paths must be planned again for `impulse_joints`.
    pub(crate) fn needs_plan(&self, impulse_joints: &ImpulseJointSet) -> bool {
        self.planned_joint_count != Some(impulse_joints.len())
            || self
                .joints
                .iter()
                .any(|j| j.used && impulse_joints.get(j.handle).is_none())
    }

    /// Starts a new plan: every joint is unused until a path claims it.
    pub(crate) fn begin_plan(&mut self, impulse_joints: &ImpulseJointSet) {
        self.planned_joint_count = Some(impulse_joints.len());
        for joint in &mut self.joints {
            joint.used = false;
        }
    }

    /// Forgets the plan (the next step makes a new one).
    pub(crate) fn invalidate(&mut self) {
        self.planned_joint_count = None;
    }

    /// The path of a muscle with attachments on `bodies` (in order: handle and load slot), if
    /// every segment lies on one body or spans one revolute impulse joint the set may drive.
    pub(crate) fn plan_path(
        &mut self,
        impulse_joints: &ImpulseJointSet,
        bodies: &[(RigidBodyHandle, usize)],
    ) -> Option<ImpulsePath> {
        let mut hinges = Vec::new();
        for (first, pair) in bodies.windows(2).enumerate() {
            let ((a, slot_a), (b, slot_b)) = (pair[0], pair[1]);
            if a == b {
                continue;
            }
            let (handle, joint) = impulse_joints
                .joints_between(a, b)
                .find(|(_, j)| j.data.locked_axes == JointAxesMask::LOCKED_REVOLUTE_AXES)?;
            let entry = match self.joints.iter().position(|j| j.handle == handle) {
                Some(entry) => entry,
                None => {
                    if joint.data.motor_axes.contains(JointAxesMask::ANG_X) {
                        // The user's own motor: not ours to write.
                        return None;
                    }
                    self.joints.push(DrivenJoint {
                        handle,
                        body1: joint.body1(),
                        body2: joint.body2(),
                        slots: if joint.body1() == a {
                            (slot_a, slot_b)
                        } else {
                            (slot_b, slot_a)
                        },
                        anchor2: joint.data.local_frame2.translation,
                        tau: 0.0,
                        stiffness: 0.0,
                        written: None,
                        used: false,
                    });
                    self.joints.len() - 1
                }
            };
            hinges.push(ImpulseHinge {
                entry,
                first,
                second_on_child: b == self.joints[entry].body2,
            });
        }
        for hinge in &hinges {
            self.joints[hinge.entry].used = true;
        }
        Some(ImpulsePath { hinges })
    }

    /// Zeroes the sums for a new step.
    pub(crate) fn clear(&mut self) {
        for joint in &mut self.joints {
            joint.tau = 0.0;
            joint.stiffness = 0.0;
        }
    }

    /// Adds a muscle at `tension` (N) to the sums, from its sampled world points and
    /// `point_on(attachment, local)`, the world position of a point fixed to an attachment's
    /// body (for the joints' anchors), and the tension's slope in the length over the step
    /// (N/m).
    pub(crate) fn add(
        &mut self,
        path: &ImpulsePath,
        points_in_world: impl Fn(usize) -> Vector,
        point_on: impl Fn(usize, Vector) -> Vector,
        tension: Real,
        slope: Real,
    ) {
        for hinge in &path.hinges {
            let joint = &mut self.joints[hinge.entry];
            let (a, b) = (
                points_in_world(hinge.first),
                points_in_world(hinge.first + 1),
            );
            // `child` on the second body, which the joint angle turns about the anchor.
            let (parent, child, child_attachment) = if hinge.second_on_child {
                (a, b, hinge.first + 1)
            } else {
                (b, a, hinge.first)
            };
            let anchor = point_on(child_attachment, joint.anchor2);
            let (arm, delta) = (child - anchor, child - parent);
            let length = delta.length();
            if length.is_nan() || length <= 0.0 {
                continue;
            }
            let dl_dq = cross(arm, delta) / length;
            let d2l_dq2 = (arm.length_squared() - arm.dot(delta) - dl_dq * dl_dq) / length;
            joint.tau -= tension * dl_dq;
            joint.stiffness += slope * dl_dq * dl_dq + tension * d2l_dq2;
        }
    }

    /// Writes each driven joint's motor; hands the torques the motors cannot carry to
    /// `explicit(load slot, torque)` (to be applied as body torques).
    pub(crate) fn write(
        &mut self,
        bodies: &RigidBodySet,
        impulse_joints: &mut ImpulseJointSet,
        mut explicit: impl FnMut(usize, Real),
    ) {
        for joint in &mut self.joints {
            let Some(current) = impulse_joints.get(joint.handle) else {
                continue;
            };
            let (Some(body1), Some(body2)) = (bodies.get(joint.body1), bodies.get(joint.body2))
            else {
                continue;
            };
            let data = &current.data;
            let frame1 = body1.rotation() * data.local_frame1.rotation;
            let frame2 = body2.rotation() * data.local_frame2.rotation;
            let angle = (frame1.inverse() * frame2).angle();
            let (motor, remainder) = if joint.used {
                motor_for(joint, angle)
            } else {
                (None, 0.0)
            };
            if remainder != 0.0 && remainder.is_finite() {
                explicit(joint.slots.1, remainder);
                explicit(joint.slots.0, -remainder);
            }
            let holds = data.motors[JointAxis::AngX as usize];
            // Rapier keeps the motor's last impulse to warm-start the next step: leave it.
            let wanted = motor.map(|m| JointMotor {
                impulse: holds.impulse,
                ..m
            });
            let unchanged = match (wanted, joint.written) {
                (Some(m), _) => holds == m && data.motor_axes.contains(JointAxesMask::ANG_X),
                // Not driven now: unchanged if we never wrote or the motor is gone already.
                (None, None) => true,
                (None, Some(_)) => !data.motor_axes.contains(JointAxesMask::ANG_X),
            };
            if unchanged {
                joint.written = wanted;
                continue;
            }
            // Waking goes through a hash set in Rapier: only when a body sleeps.
            let wake = body1.is_sleeping() || body2.is_sleeping();
            let Some(target) = impulse_joints.get_mut(joint.handle, wake) else {
                continue;
            };
            match wanted {
                Some(m) => {
                    target.data.motor_axes |= JointAxesMask::ANG_X;
                    target.data.motors[JointAxis::AngX as usize] = m;
                }
                None => {
                    target.data.motor_axes.remove(JointAxesMask::ANG_X);
                    target.data.motors[JointAxis::AngX as usize] = JointMotor::default();
                }
            }
            joint.written = wanted;
        }
        self.joints.retain(|j| j.used || j.written.is_some());
    }
}

/// The motor that carries a joint's sums at `angle` (rad), and the constant torque it cannot
/// carry (N m).
fn motor_for(joint: &DrivenJoint, angle: Real) -> (Option<JointMotor>, Real) {
    let stiffness = joint.stiffness.max(0.0);
    let finite = [joint.tau, stiffness, angle].iter().all(|v| v.is_finite());
    if stiffness <= 0.0 || !finite {
        return (
            None,
            if joint.tau.is_finite() {
                joint.tau
            } else {
                0.0
            },
        );
    }
    // tau - k (q' - q) = k (q + offset - q'), offset = tau / k.
    let offset = (joint.tau / stiffness).clamp(-MAX_TARGET_OFFSET_RAD, MAX_TARGET_OFFSET_RAD);
    let motor = JointMotor {
        target_pos: angle + offset,
        target_vel: 0.0,
        stiffness,
        damping: 0.0,
        max_force: Real::MAX,
        impulse: 0.0,
        model: MotorModel::ForceBased,
    };
    (Some(motor), joint.tau - stiffness * offset)
}
