//! Muscle torques on impulse revolute joints, solved implicitly through force-based motors.
//!
//! A muscle whose every segment lies on one body or spans one revolute joint of the
//! `ImpulseJointSet` (how Rapier ragdolls are built) does not push on its bodies. Per spanned
//! joint, its generalized torque `tau = -T dl/dq` and its stiffness over the step
//! `k = s (dl/dq)^2 + T d^2l/dq^2` (`s` the Hill step's slope in the length, see
//! [`super::hinge_path`]) make the muscle's torque linearised in the motion over the step,
//! `tau - k (q' - q) = tau - k dt q_dot'`. That is the joint's velocity motor
//! ([`MotorModel::ForceBased`], damping `d = k dt`, target velocity `tau / d`), whose force
//! `d (tau / d - q_dot')` Rapier solves implicitly; with the tension made again from the motion
//! at the next step, this is implicit Euler on the muscle's spring. Only a restoring stiffness
//! can go there; with none the torque stays explicit, as a torque pair on the two bodies.
//!
//! A velocity motor needs no joint angle: neither this writer nor Rapier's solver (which
//! measures a position target's error with an `atan2` per motor and substep) computes one.
//!
//! Such a path (a [`HingePath`]) is evaluated in each spanned joint's first-body frame, as a
//! multibody's is in its links' frames: one relative rotation and rate per joint and step, the
//! second body turned about the joint's anchor, then per segment one point moved into that
//! frame. The path is the one of a rigid joint at the joint's angle: Rapier's joints give a
//! little between their anchors under load (about a millimetre for a limb held against
//! gravity), which the muscle, acting through the joint's angle alone, leaves out; so the arm
//! rests where the static model ([`crate::model::ArmModel`]) says.
//!
//! Rapier solves a step in substeps of a few Gauss-Seidel passes, in which the joints'
//! position correction moves the bodies with velocities of their own: at rest under gravity a
//! joint's motor sees a steady rate while the angle stays, and its damping (large for a muscle's
//! force-velocity curve) pushes against it. The motor's impulse, read back the next step, says
//! what rate it saw; less the rate the angle really turned at, that is the joint's drift rate,
//! which the next motor's target velocity carries (see [`drift_rate`]). The muscles' torque is
//! then what the joint gets at rest, to rounding (`tests/mujoco_arms.rs`: dt 1/240 to 1/30 s,
//! 1 to 4 substeps; at dt 0.1 s and 1 substep Rapier's impulse joints come apart).
//!
//! A joint's anchor is read when the paths are planned (joints or muscles added or removed, or a
//! driven joint disabled or moved to other bodies). A disabled joint carries no motor: its
//! muscles push on the bodies, and take the joint back at a later plan once it is enabled.
//!
//! The muscle's forces at its points equal that torque pair plus a force pair at the joint,
//! which the joint takes up; so the motion is the muscle's. A joint with a motor of the user's
//! own is left to body forces: one there when the paths are planned, or one set later (a motor
//! the set did not write; that step's torque goes to the bodies, the next step's paths avoid
//! the joint). The muscles take such a joint back at a later plan, once its motor is gone. Data
//! assigned over a driven joint (bevy_rapier does it for a changed component) looks like such a
//! change, unless the set is told ([`crate::muscle::MuscleSet::impulse_joint_replaced`]).

use super::body_load::{Sleep, SLEEPING_REST_TOLERANCE_RAD};
use super::hinge_path::{Hinge, HingePath, JointSums};
use crate::math::{all_finite, within, Real, Vector};
use crate::path::MovingFrame;
use crate::rapier::dynamics::{
    GenericJoint, ImpulseJointHandle, ImpulseJointSet, JointAxesMask, JointAxis, JointMotor,
    MotorModel, RigidBodyHandle,
};
use serde::{Deserialize, Serialize};

/// One impulse joint the muscles drive. Saved: the joint and the motor the set wrote on it, so
/// that a restored set knows that motor as its own; the rest is made again by the next plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct DrivenJoint {
    handle: ImpulseJointHandle,
    body1: RigidBodyHandle,
    body2: RigidBodyHandle,
    /// The two bodies' slots in the muscle set's load table (the plan is made again whenever
    /// that table is).
    #[serde(skip)]
    slots: (usize, usize),
    /// The joint anchors on the first and the second body, in their frames, m.
    #[serde(skip)]
    anchors: (Vector, Vector),
    /// The motor the set last wrote (its warm-start impulse left at 0: Rapier's own).
    written: Option<JointMotor>,
    /// The joint's rotation `(cos, sin)` at the last write, and the step that followed.
    #[serde(default)]
    last_rotation: Option<((Real, Real), SolverSteps)>,
    /// The last estimate of the rate the motor saw the joint turn at that was not motion, rad/s
    /// (see [`drift_rate`]).
    #[serde(default)]
    last_estimate: Real,
    /// The drift rate the last motor carried, rad/s.
    #[serde(default)]
    drift: Real,
    /// The torque of the last write the motor does not carry, N m (on the second body; its
    /// opposite on the first).
    #[serde(skip)]
    remainder: Real,
    /// Still used by a muscle (joints no muscle uses get their motor removed, then dropped).
    #[serde(skip)]
    used: bool,
}

/// The impulse joints the muscles drive, and the per-step sums for them. A restored drive makes
/// a new plan at its first step.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct ImpulseDrive {
    joints: Vec<DrivenJoint>,
    /// This step, per joint: the second body's pose and motion in the first body's frame, and
    /// the anchor there (m); `None` if a body is gone or no muscle uses the joint.
    #[serde(skip)]
    relative: Vec<Option<(MovingFrame, Vector)>>,
    /// This step's sums per joint: torque on the second body relative to the first (N m) and
    /// stiffness (N m/rad).
    #[serde(skip)]
    sums: Vec<JointSums>,
    /// The number of impulse joints when the paths were planned (a change makes a new plan).
    #[serde(skip)]
    planned_joint_count: Option<usize>,
}

impl ImpulseDrive {
    /// `true` if the paths must be planned again for `impulse_joints`: joints were added or
    /// removed, or a driven joint is gone, disabled or joins other bodies
    /// (`ImpulseJointSet::set_bodies`).
    pub(crate) fn needs_plan(&self, impulse_joints: &ImpulseJointSet) -> bool {
        let moved = |j: &DrivenJoint| {
            impulse_joints.get(j.handle).is_none_or(|joint| {
                (joint.body1(), joint.body2()) != (j.body1, j.body2) || !joint.data.is_enabled()
            })
        };
        self.planned_joint_count != Some(impulse_joints.len())
            || self.joints.iter().any(|j| j.used && moved(j))
    }

    /// Starts a new plan: every joint is unused until a path claims it.
    pub(crate) fn begin_plan(&mut self, impulse_joints: &ImpulseJointSet) {
        self.planned_joint_count = Some(impulse_joints.len());
        // Only here, before the paths take their joints' places: joints that hold no motor of
        // the set's are dropped (the others until their motor is taken off).
        self.joints
            .retain(|j| j.written.is_some() && impulse_joints.contains(j.handle));
        for joint in &mut self.joints {
            joint.used = false;
        }
    }

    /// `handle`'s data may have been replaced by its owner. If the set's motor there is gone, it
    /// is forgotten (a motor there now is the owner's), so is the impulse the next drift
    /// estimate would read, and the anchors are read again; a joint that still holds the set's
    /// motor is left as it is.
    pub(crate) fn joint_replaced(&mut self, handle: ImpulseJointHandle, joints: &ImpulseJointSet) {
        let Some(joint) = joints.get(handle) else {
            return;
        };
        let replaced =
            |j: &&mut DrivenJoint| j.handle == handle && !holds(&joint.data, j.written.as_ref());
        for driven in self.joints.iter_mut().filter(replaced) {
            driven.written = None;
            driven.last_rotation = None;
            driven.anchors = (
                joint.data.local_frame1.translation,
                joint.data.local_frame2.translation,
            );
        }
    }

    /// Forgets the plan (the next step makes a new one).
    pub(crate) fn invalidate(&mut self) {
        self.planned_joint_count = None;
    }

    /// The path of a muscle with `attachments` (in order: body, load slot, point in the body's
    /// frame), if it spans at least one joint and every segment lies on one body or spans one
    /// enabled revolute impulse joint the set may drive.
    pub(crate) fn plan_path(
        &mut self,
        impulse_joints: &ImpulseJointSet,
        attachments: &[(RigidBodyHandle, usize, Vector)],
    ) -> Option<HingePath> {
        let mut fixed_length_m = 0.0;
        let mut hinges = Vec::new();
        for pair in attachments.windows(2) {
            let ((a, slot_a, point_a), (b, slot_b, point_b)) = (pair[0], pair[1]);
            if a == b {
                fixed_length_m += (point_b - point_a).length();
                continue;
            }
            let (handle, joint) = impulse_joints.joints_between(a, b).find(|(_, j)| {
                j.data.locked_axes == JointAxesMask::LOCKED_REVOLUTE_AXES && j.data.is_enabled()
            })?;
            // The load table may have been made again since the joint was first planned: its
            // slots, bodies and anchor are taken afresh.
            let slots = if joint.body1() == a {
                (slot_a, slot_b)
            } else {
                (slot_b, slot_a)
            };
            let (body1, body2) = (joint.body1(), joint.body2());
            let anchors = (
                joint.data.local_frame1.translation,
                joint.data.local_frame2.translation,
            );
            let known = self.joints.iter().position(|j| j.handle == handle);
            if !holds(
                &joint.data,
                known.and_then(|entry| self.joints[entry].written.as_ref()),
            ) {
                // The user's own motor: not ours to write.
                return None;
            }
            let entry = match known {
                Some(entry) => {
                    let known = &mut self.joints[entry];
                    (known.body1, known.body2, known.slots, known.anchors) =
                        (body1, body2, slots, anchors);
                    entry
                }
                None => {
                    self.joints.push(DrivenJoint {
                        handle,
                        body1,
                        body2,
                        slots,
                        anchors,
                        written: None,
                        last_rotation: None,
                        last_estimate: 0.0,
                        drift: 0.0,
                        remainder: 0.0,
                        used: false,
                    });
                    self.joints.len() - 1
                }
            };
            let (point1, point2) = if b == self.joints[entry].body2 {
                (point_a, point_b)
            } else {
                (point_b, point_a)
            };
            hinges.push(Hinge::new(entry, entry, point1, point2));
        }
        if hinges.is_empty() {
            return None;
        }
        for hinge in &hinges {
            self.joints[hinge.joint].used = true;
        }
        Some(HingePath {
            fixed_length_m,
            hinges,
        })
    }

    /// Starts a step: zeroes the sums and takes each used joint's relative pose and motion
    /// from `frame_of(load slot)`, its bodies' world frames this step (`None` if gone).
    pub(crate) fn begin_step<'f>(&mut self, frame_of: impl Fn(usize) -> Option<&'f MovingFrame>) {
        let count = self.joints.len();
        self.sums.resize(count, JointSums::default());
        self.relative.resize(count, None);
        for ((joint, sums), relative) in self
            .joints
            .iter()
            .zip(&mut self.sums)
            .zip(&mut self.relative)
        {
            *sums = JointSums::default();
            *relative = None;
            if !joint.used {
                continue;
            }
            if let (Some(first), Some(second)) = (frame_of(joint.slots.0), frame_of(joint.slots.1))
            {
                let frame = second.relative_to(first);
                let (anchor1, anchor2) = joint.anchors;
                *relative = Some((frame.hinged(anchor1, anchor2), anchor1));
            }
        }
    }

    /// A path's length (m) and lengthening velocity (m/s) this step; keeps each segment's
    /// derivatives for [`Self::add`]. `None` if a body of a spanned joint is gone.
    #[inline]
    pub(crate) fn sample(&self, path: &mut HingePath) -> Option<(Real, Real)> {
        path.sample_relative(&self.relative)
    }

    /// Adds a muscle at `tension` (N) to the sums, from its path's last [`Self::sample`] and the
    /// tension's slope in the length over the step (N/m).
    #[inline]
    pub(crate) fn add(&mut self, path: &HingePath, tension: Real, slope: Real) {
        path.add(tension, slope, true, &mut self.sums);
    }

    /// Writes each driven joint's motor for a step of `solver`, with `read(load slot)` whether
    /// each of its bodies sleeps and its additional solver iterations (`None` if gone). The
    /// torques the motors cannot carry are then in [`Self::remainders`] (to be applied as body
    /// torques). A joint whose motor is not the
    /// one last written is left to the user, and a joint whose motor came off because no muscle
    /// uses it any more is let go: either makes a new plan at the next step.
    pub(crate) fn write(
        &mut self,
        solver: SolverSteps,
        read: impl Fn(usize) -> Option<(Sleep, usize)>,
        impulse_joints: &mut ImpulseJointSet,
    ) {
        let dt_secs = solver.dt_secs;
        // A joint left to the user, or one whose motor was taken off because no muscle uses it
        // any more: the next plan leaves it out.
        let mut replan = false;
        for (entry, joint) in self.joints.iter_mut().enumerate() {
            joint.remainder = 0.0;
            let JointSums { tau, stiffness } = self.sums.get(entry).copied().unwrap_or_default();
            let (Some((sleep1, extra1)), Some((sleep2, extra2))) =
                (read(joint.slots.0), read(joint.slots.1))
            else {
                continue;
            };
            let (asleep1, asleep2) = (sleep1 != Sleep::Awake, sleep2 != Sleep::Awake);
            let relative = self.relative.get(entry).copied().flatten();
            let frame = relative.map(|(frame, _)| frame);
            let current = impulse_joints.get(joint.handle).map(|j| &j.data);
            let steps = solver.with_extra(extra1.max(extra2));
            let drift = joint.drift(frame, asleep1 || asleep2, current, steps);
            let (motor, remainder) = if joint.used {
                motor_for(tau, stiffness, dt_secs, drift)
            } else {
                (None, 0.0)
            };
            if motor == joint.written {
                // Nothing to change (no restoring stiffness, or a world at rest): the joint is
                // only read, as Rapier rebuilds a joint it hands out mutably.
                let Some(current) = impulse_joints.get(joint.handle) else {
                    continue;
                };
                if holds(&current.data, joint.written.as_ref()) {
                    if all_finite([remainder]) {
                        joint.remainder = remainder;
                    }
                } else {
                    joint.give_up(tau);
                    replan = true;
                }
                continue;
            }
            // Waking goes through a hash set in Rapier: only when a body sleeps (and for an arm
            // held at rest, only for a motor that would move the joint).
            let wake = asleep1 || asleep2;
            let at_rest = sleep1 != Sleep::Asleep && sleep2 != Sleep::Asleep;
            if wake && at_rest && !moves_rest(joint.written.as_ref(), motor.as_ref(), dt_secs) {
                continue;
            }
            let Some(target) = impulse_joints.get_mut(joint.handle, wake) else {
                continue;
            };
            let data = &mut target.data;
            if !holds(data, joint.written.as_ref()) {
                joint.give_up(tau);
                replan = true;
                continue;
            }
            match motor {
                Some(m) => {
                    data.motor_axes |= JointAxesMask::ANG_X;
                    // Rapier keeps the motor's last impulse to warm-start the next step: leave it.
                    let impulse = data.motors[JointAxis::AngX as usize].impulse;
                    data.motors[JointAxis::AngX as usize] = JointMotor { impulse, ..m };
                }
                None => {
                    data.motor_axes.remove(JointAxesMask::ANG_X);
                    data.motors[JointAxis::AngX as usize] = JointMotor::default();
                    replan |= !joint.used;
                }
            }
            joint.written = motor;
        }
        if replan {
            self.invalidate();
        }
    }

    /// The torques of the last [`Self::write`] its motors do not carry: `(load slot, torque)`
    /// pairs, N m, to be applied to the bodies.
    pub(crate) fn remainders(&self) -> impl Iterator<Item = (usize, Real)> + '_ {
        self.joints
            .iter()
            .filter(|j| j.remainder != 0.0)
            .flat_map(|j| [(j.slots.1, j.remainder), (j.slots.0, -j.remainder)])
    }
}

impl DrivenJoint {
    /// This step's drift rate of the joint (rad/s, see [`drift_rate`]) from its relative `frame`
    /// now (`None` if a body is gone) and its joint `data` as the last step left it; kept for
    /// the next step, which has `steps`. A step after one without a motor (no restoring
    /// stiffness: the torque went to the bodies, exactly) or asleep (no solve) keeps the
    /// estimate it had.
    fn drift(
        &mut self,
        frame: Option<MovingFrame>,
        asleep: bool,
        data: Option<&GenericJoint>,
        steps: SolverSteps,
    ) -> Real {
        let Some(frame) = frame else {
            (self.last_rotation, self.last_estimate, self.drift) = (None, 0.0, 0.0);
            return 0.0;
        };
        if asleep {
            self.last_rotation = None;
            return self.drift;
        }
        let seen = self.written.zip(data).zip(self.last_rotation);
        if let Some(((motor, data), (rotation, last_steps))) = seen {
            // The motor's torque over the last substep from its impulse (the solver pushes the
            // second body back for a positive one), the rate that torque says it saw, and the
            // rate the joint turned at.
            let impulse = data.motors[JointAxis::AngX as usize].impulse;
            let torque = -impulse / last_steps.substep_secs();
            let seen_rate = motor.target_vel - torque / motor.damping;
            let estimate = seen_rate - frame.angle_from(rotation) / last_steps.dt_secs;
            let estimate = if all_finite([estimate]) {
                estimate
            } else {
                0.0
            };
            self.drift = drift_rate(estimate, self.last_estimate);
            self.last_estimate = estimate;
        }
        self.last_rotation = Some((frame.rotation(), steps));
        self.drift
    }

    /// Leaves the joint to a motor the user set on it since the last write: this step's torque
    /// goes to the bodies, and the muscles' paths over it to body forces from the next plan on.
    fn give_up(&mut self, tau: Real) {
        self.written = None;
        if self.used && all_finite([tau]) {
            self.remainder = tau;
        }
    }
}

/// A physics step's time stepping as a joint's motor has it: Rapier solves a step in substeps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct SolverSteps {
    /// The step, s.
    pub(crate) dt_secs: Real,
    /// The substeps of a step (`IntegrationParameters::num_solver_iterations`, and for one
    /// joint its bodies' additional solver iterations).
    pub(crate) substeps: usize,
}

impl SolverSteps {
    /// The substep length, s.
    fn substep_secs(self) -> Real {
        self.dt_secs / self.substeps.max(1) as Real
    }

    /// The stepping of a joint whose bodies have `extra` additional solver iterations (Rapier
    /// takes the largest over an island; a body of more elsewhere in the island is not seen
    /// here, and leaves that joint's drift estimate off).
    fn with_extra(self, extra: usize) -> Self {
        Self {
            substeps: self.substeps.max(1) + extra,
            ..self
        }
    }
}

/// `true` if the joint's angular motor is `written` (the set's last write, `None` for none), its
/// warm-start impulse aside: anything else is a motor of the user's own.
fn holds(data: &GenericJoint, written: Option<&JointMotor>) -> bool {
    let driven = data.motor_axes.contains(JointAxesMask::ANG_X);
    let held = &data.motors[JointAxis::AngX as usize];
    match written {
        Some(m) => {
            driven
                && *held
                    == JointMotor {
                        impulse: held.impulse,
                        ..*m
                    }
        }
        None => !driven,
    }
}

/// The rate at which Rapier's solver has a joint's motor see the joint turn that is not its
/// motion, rad/s, from this step's and the last step's estimates (each the rate the motor saw
/// in the last substep, from its impulse, less the rate the joint really turned at over the
/// step). An impulse joint's position correction moves its bodies with velocities of their own
/// within the solve: at rest under gravity the motor sees a steady rate while the angle stays.
/// The motor's damping (large for a muscle's force-velocity curve) would push against it and
/// leave the arm off its rest; the target velocity carries it instead. A jump in one step only
/// (a hit or a teleport between steps) is not drift: the smaller of two estimates of one sign,
/// else 0.
fn drift_rate(now: Real, last: Real) -> Real {
    if !all_finite([now, last]) || now * last <= 0.0 {
        0.0
    } else if now.abs() < last.abs() {
        now
    } else {
        last
    }
}

/// `true` if motor `new` would hold the joint at a rest more than
/// [`SLEEPING_REST_TOLERANCE_RAD`] from `old`'s (or one of them is none): the motor's rest is
/// `tau / k` from the joint's angle, `dt target_vel` with the drift held.
fn moves_rest(old: Option<&JointMotor>, new: Option<&JointMotor>, dt_secs: Real) -> bool {
    match (old, new) {
        (Some(old), Some(new)) => !within(
            dt_secs * (new.target_vel - old.target_vel),
            SLEEPING_REST_TOLERANCE_RAD,
        ),
        _ => true,
    }
}

/// The motor that carries a joint's sums (torque `tau`, N m, and stiffness, N m/rad) over a
/// step of `dt_secs` on a joint whose reported rate drifts by `drift` (rad/s) from its motion,
/// and the constant torque it cannot carry (N m).
fn motor_for(tau: Real, stiffness: Real, dt_secs: Real, drift: Real) -> (Option<JointMotor>, Real) {
    let damping = stiffness * dt_secs;
    let target_vel = tau / damping + drift;
    if !(damping > 0.0 && all_finite([damping, target_vel])) {
        // No restoring stiffness (or nothing finite): the torque as it is, over the step.
        let explicit = if all_finite([tau]) { tau } else { 0.0 };
        return (None, explicit);
    }
    // d (tau / d + drift - q_dot') = tau - k dt (q_dot' - drift).
    let motor = JointMotor {
        target_pos: 0.0,
        target_vel,
        stiffness: 0.0,
        damping,
        max_force: Real::MAX,
        impulse: 0.0,
        model: MotorModel::ForceBased,
    };
    (Some(motor), 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_with_restoring_stiffness_gets_a_velocity_motor_and_no_remainder() {
        // `d (tau / d - q_dot)` with `d = k dt`: tau at rest, `-k dt` per rad/s, and no angle.
        let (tau, k, dt): (Real, Real, Real) = (0.7, 9.7, 1.0 / 60.0);
        let (motor, remainder) = motor_for(tau, k, dt, 0.0);
        assert_eq!(remainder, 0.0);
        let motor = motor.unwrap();
        assert_eq!((motor.stiffness, motor.damping), (0.0, k * dt));
        assert_eq!(motor.model, MotorModel::ForceBased);
        let torque_at = |rate: Real| motor.damping * (motor.target_vel - rate);
        assert!((torque_at(0.0) - tau).abs() <= 4.0 * Real::EPSILON * tau);
        assert!((torque_at(1.0) - (tau - k * dt)).abs() <= 4.0 * Real::EPSILON * tau);
        // No restoring stiffness: all of it is explicit, and nothing that is not finite.
        assert_eq!(motor_for(5.0, -1.0, dt, 0.0), (None, 5.0));
        assert_eq!(motor_for(5.0, 0.0, dt, 0.0), (None, 5.0));
        assert_eq!(motor_for(Real::NAN, 1.0, dt, 0.0), (None, 0.0));
        // A drift rate is carried by the target: the torque at the drift rate is tau.
        let (drifting, _) = motor_for(tau, k, dt, 0.3);
        let drifting = drifting.unwrap();
        let torque = drifting.damping * (drifting.target_vel - 0.3);
        assert!((torque - tau).abs() <= 8.0 * Real::EPSILON * tau);
    }

    #[test]
    fn a_drift_rate_is_the_smaller_of_two_estimates_of_one_sign() {
        assert_eq!(drift_rate(0.30, 0.31), 0.30);
        assert_eq!(drift_rate(-0.31, -0.30), -0.30);
        // A jump in one step (a hit, a teleport) is not drift, nor is a sign change.
        assert_eq!(drift_rate(20.0, 0.3), 0.3);
        assert_eq!(drift_rate(0.3, -0.3), 0.0);
        assert_eq!(drift_rate(0.3, 0.0), 0.0);
        assert_eq!(drift_rate(Real::NAN, 0.3), 0.0);
    }
}
