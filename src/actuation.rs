//! How the muscles' forces reach a Rapier world, and how the user's own forces and joint springs
//! are kept.
//!
//! Every step, [`crate::muscle::MuscleSet::step`] evaluates each muscle once and adds its
//! tension to the set's sums, which are then written into the world in one place. Where a
//! muscle's force goes:
//!
//! - **Joint channel** ([`ForceChannel::Automatic`], links of a multibody whose root does not
//!   move by itself): generalized forces `tau = J^T w` (what Rapier's multibody solver makes of a
//!   force on a link), carried by each joint's implicit spring (`MultibodyJoint::set_spring`),
//!   with a rest position that makes the spring's force `tau` in the present pose. Rigid bodies
//!   are not touched: Rapier marks a body modified on every mutable access and rebuilds cached
//!   solver data for it.
//! - **Joint-space paths**: on the joint channel, a muscle whose segments each lie on one link or
//!   span one revolute joint is evaluated from the joints' poses in their parents' frames, with
//!   no world poses or Jacobians; the same physics to rounding (`tests/channels.rs`).
//! - **Impulse revolute joints** ([`crate::muscle::MuscleSet::step_world`]): a muscle whose
//!   segments each lie on one body or span one such joint drives the joint's velocity motor
//!   (`MotorModel::ForceBased`, damping `k dt`, target velocity `tau / (k dt)`; a joint with no
//!   restoring stiffness gets a body torque pair instead) and does not push on its bodies. A
//!   joint whose motor the user set is left to body forces.
//! - **Body channel** (every other body, or all with [`ForceChannel::BodyForces`]): the bodies'
//!   user force and torque.
//!
//! **Joint plan.** Which loads sit on which links of which multibody is an immutable plan made
//! from the world; each step checks it against the world once, and anything it relies on
//! changing (a body moved to another link, a link added or removed, a root made dynamic, the
//! channel) makes a new one.
//!
//! **Coupling.** With [`Coupling::Implicit`] (the default of a [`crate::muscle::MuscleSet`]) a
//! muscle over one step is a spring: its tension is affine in the length change with the slope
//! of the exact Hill step (about `Ks`), so each spanned joint gets the stiffness
//! `s (dl/dq)^2 + T d^2l/dq^2` about its present angle and Rapier solves it implicitly; after the
//! step the tension is made again from the length change the step really had. Rest states are
//! fixed points of both couplings. These stay explicit (a constant force over the step): cross
//! terms between joints (a muscle over two joints), a negative (destabilising) stiffness, paths
//! evaluated in world space (segments over two joints, over prismatic or free joints, between
//! bodies no revolute joint joins) and the body channel.
//!
//! **Free roots.** A multibody whose root is dynamic takes body forces, and Rapier's free-root
//! multibody lets internal forces move its centre of mass; on impulse joints the same creature
//! keeps it to rounding (`tests/free_root.rs`, `docs/game-worlds.md`). Build free-floating
//! creatures on impulse joints.
//!
//! **Substeps.** With several solver substeps, a body force is projected through each substep's
//! Jacobian while the joint channel holds the step's generalized force: transients differ by
//! O(dt), rest poses agree to rounding.
//!
//! The set **replaces** its previous contribution and keeps yours: Rapier keeps user forces and
//! joint springs across steps, so the set remembers what it wrote and what was yours.
//! - Body channel: forces you add to a body on top of the muscles' are kept; a body whose forces you
//!   clear with `reset_forces` gets the muscles' alone at the next step. If you clear a body's
//!   forces **and** add new ones before the next muscle step, call
//!   [`crate::muscle::MuscleSet::forget_applied_forces`] for it.
//! - Joint channel: a spring you set on a joint (`set_spring`) is kept and acts together with the
//!   muscles' generalized force; read it back with [`crate::muscle::MuscleSet::user_spring`].
//!   When no muscle acts on a joint any more, your spring (or none) is restored exactly.

use crate::impulse::{ImpulseDrive, ImpulsePath};
use crate::joint_path::JointPath;
use crate::joint_plan::{JointPlan, PlannedDof, PlannedMultibody};
use crate::math::{all_finite, cross, Real, Vector};
use crate::path::{self, MovingFrame};
use crate::rapier::dynamics::{
    ImpulseJointSet, Multibody, MultibodyJoint, MultibodyJointSet, MultibodyLinkId,
    RigidBodyHandle, RigidBodySet,
};
use serde::{Deserialize, Serialize};

/// The stiffness (N m/rad for a revolute degree of freedom, N/m for a prismatic one) of the
/// spring that carries the muscles' generalized force on a joint without a spring of its own.
///
/// Rapier adds `k dt^2` to the joint's inertia and `k dt` to its damping for an implicit spring:
/// at `1e-20` that is below half an ulp of any inertia above `1e-7 kg m^2`, so the joint feels the
/// generalized force alone. The rest position `q + tau / k` stays finite for generalized forces
/// up to about `1e18` (f32); a force beyond that is not written (never a non-finite value).
pub(crate) const CARRIER_STIFFNESS: Real = 1e-20;

/// Which Rapier input the muscle forces are written to (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceChannel {
    /// Generalized forces through the joint springs for links of multibodies with a fixed or
    /// kinematic root; user forces for every other body.
    #[default]
    Automatic,
    /// User forces on every body (what `RigidBody::user_force` shows), e.g. to read the muscle
    /// forces back from the bodies.
    BodyForces,
}

/// How a muscle's dependence on the motion within a step reaches Rapier's solver (see the
/// module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Coupling {
    /// Each muscle over a step is a spring about the joints' present angles, of the Hill step's
    /// stiffness, solved implicitly by Rapier (the joint spring on multibodies, a force-based
    /// motor on impulse joints); what cannot go there is a constant force over the step.
    #[default]
    Implicit,
    /// The tension of the step's start acts as a constant force over the step.
    Explicit,
}

/// One body the muscles attach to: its state read for the step, and what the set added to it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct BodyLoad {
    body: Option<RigidBodyHandle>,
    /// This step: the body exists.
    #[serde(skip)]
    present: bool,
    /// This step: the body is dynamic (forces act on it).
    #[serde(skip)]
    dynamic: bool,
    /// This step: the body sleeps.
    #[serde(skip)]
    sleeping: bool,
    /// This step: the body's pose and motion (read for loads a world-space path uses).
    #[serde(skip)]
    frame: MovingFrame,
    /// This step: the world position of the body's centre of mass, m.
    #[serde(skip)]
    center_of_mass: Vector,
    /// This step: the body's multibody link, if the joint channel may carry its load.
    #[serde(skip)]
    link: Option<MultibodyLinkId>,
    /// This step: the joint plan carries its load (a link of a driven multibody).
    #[serde(skip)]
    carried: bool,
    /// Muscle force accumulated this step, N.
    force: Vector,
    /// Muscle torque about the body's centre of mass accumulated this step, N m.
    torque: Real,
    /// The muscle force and torque written into the body's user force at the last write.
    applied_force: Vector,
    applied_torque: Real,
    /// The user's own force and torque on the body, as last seen.
    user_force: Vector,
    user_torque: Real,
    /// The body's total user force and torque right after the last write (to detect changes by
    /// the user).
    written_force: Vector,
    written_torque: Real,
    /// The body holds a contribution of the set (body channel).
    has_written: bool,
    /// Still referenced by a muscle; unreferenced loads are retracted once, then dropped.
    referenced: bool,
    /// A muscle evaluated in world space attaches to it: its pose and motion are read.
    #[serde(skip)]
    world_space: bool,
}

impl BodyLoad {
    fn new(body: RigidBodyHandle) -> Self {
        Self {
            body: Some(body),
            world_space: true,
            ..Self::default()
        }
    }

    /// This step's muscle force and torque, or none if they are not finite (e.g. a body pose
    /// set to NaN): nothing non-finite is ever written into the world.
    fn muscle_load(&self) -> (Vector, Real) {
        if all_finite([self.force.x, self.force.y, self.torque]) {
            (self.force, self.torque)
        } else {
            (Vector::ZERO, 0.0)
        }
    }

    /// Reads the body for this step (its pose and motion only if a world-space path uses it)
    /// and clears the sums.
    #[inline]
    fn read(&mut self, bodies: &RigidBodySet, multibodies: &MultibodyJointSet, joints: bool) {
        self.force = Vector::ZERO;
        self.torque = 0.0;
        self.present = false;
        self.link = None;
        self.carried = false;
        let Some(handle) = self.body else { return };
        let Some(body) = bodies.get(handle) else {
            return;
        };
        self.present = true;
        self.dynamic = body.is_dynamic();
        self.sleeping = body.is_sleeping();
        let link = (!body.is_fixed())
            .then(|| multibodies.rigid_body_link(handle))
            .flatten()
            .copied();
        if self.world_space {
            let multibody = link.and_then(|l| multibodies.get_multibody(l.multibody));
            let twist = path::body_twist_in(body, multibody.zip(link.map(|l| l.id)));
            self.center_of_mass = twist.center_of_mass;
            self.frame = MovingFrame::new(body.position(), &twist);
        }
        if joints && self.dynamic && self.referenced {
            // A link of a multibody that is gone is left out of the plan (body channel).
            self.link = link;
        }
    }
}

/// One degree of freedom of a multibody joint the set drives through its spring.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct JointLoad {
    /// The joint's child body (a `MultibodyJointHandle` is this body's handle).
    body: RigidBodyHandle,
    /// The spatial axis of the degree of freedom (2 for a revolute joint).
    axis: usize,
    /// The muscles' generalized force at the last write.
    applied: Real,
    /// The user's own spring `(stiffness, rest)`, as last seen.
    user_spring: (Real, Real),
    /// The joint's spring right after the last write.
    written_spring: (Real, Real),
}

/// The muscles' loads on the world's bodies and joints: what the muscle pass adds to, and the
/// one writer that hands it to Rapier.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct Actuation {
    loads: Vec<BodyLoad>,
    #[serde(default)]
    joints: Vec<JointLoad>,
    #[serde(default)]
    channel: ForceChannel,
    #[serde(default)]
    coupling: Coupling,
    /// How the loads map onto multibody joints; `None` until made (and after a restore).
    #[serde(skip)]
    plan: Option<JointPlan>,
    /// This step's sums per driven multibody of the plan.
    #[serde(skip)]
    driven: Vec<DrivenStep>,
    /// The impulse joints the muscles drive (planned again after a restore).
    #[serde(skip)]
    impulse: ImpulseDrive,
}

/// One step's sums for a planned multibody.
#[derive(Clone, Debug, Default)]
struct DrivenStep {
    /// Generalized forces, per degree of freedom.
    tau: Vec<Real>,
    /// Stiffness `-dtau/dq` over the step, per degree of freedom (see
    /// `JointPath::add_step_stiffness`).
    stiffness: Vec<Real>,
    /// The joint load of each planned degree of freedom, once a muscle force has reached it.
    joints: Vec<Option<usize>>,
}

impl Actuation {
    pub(crate) fn channel(&self) -> ForceChannel {
        self.channel
    }

    /// Chooses the channel; the next step makes a new plan for it (loads' links change).
    pub(crate) fn set_channel(&mut self, channel: ForceChannel) {
        self.channel = channel;
    }

    pub(crate) fn coupling(&self) -> Coupling {
        self.coupling
    }

    /// Chooses the coupling; the next step plans the impulse paths again.
    pub(crate) fn set_coupling(&mut self, coupling: Coupling) {
        if coupling != self.coupling {
            self.coupling = coupling;
            self.impulse.invalidate();
        }
    }

    /// Starts a new table of loads: every load is unreferenced until [`Self::attach`] claims
    /// it, and the plans are made again.
    pub(crate) fn begin_attachments(&mut self) {
        self.plan = None;
        self.impulse.invalidate();
        for load in &mut self.loads {
            load.referenced = false;
            load.world_space = true;
        }
    }

    /// The load slot of `body`, made if new.
    pub(crate) fn attach(&mut self, body: RigidBodyHandle) -> usize {
        let slot = match self.loads.iter().position(|l| l.body == Some(body)) {
            Some(slot) => slot,
            None => {
                self.loads.push(BodyLoad::new(body));
                self.loads.len() - 1
            }
        };
        self.loads[slot].referenced = true;
        slot
    }

    /// Reads the loads' bodies and checks the joint plan against the world; makes a new plan
    /// if it does not hold. Returns `true` then: the muscles' joint-space paths must be made
    /// again (see [`Self::joint_path`], then [`Self::set_world_space`]).
    pub(crate) fn prepare(
        &mut self,
        bodies: &RigidBodySet,
        multibodies: &mut MultibodyJointSet,
    ) -> bool {
        let joints = self.channel == ForceChannel::Automatic;
        for load in &mut self.loads {
            load.read(bodies, multibodies, joints);
        }
        let holds = self
            .plan
            .as_ref()
            .is_some_and(|plan| plan.holds(self.loads.iter().map(|l| l.link), bodies, multibodies));
        if !holds {
            for load in &mut self.loads {
                // Every pose, for the muscles planned again this step.
                load.world_space = true;
                load.read(bodies, multibodies, joints);
            }
            let links = self.loads.iter().map(|l| l.link);
            self.plan = Some(JointPlan::new(links, bodies, multibodies));
            self.release_undriven_joints(multibodies);
            let plan = self.plan.as_ref().expect("just made");
            let joint_of = |dof: &PlannedDof| {
                let same = |j: &JointLoad| j.body == dof.body && j.axis == dof.axis;
                self.joints.iter().position(same)
            };
            self.driven = plan
                .multibodies
                .iter()
                .map(|planned| DrivenStep {
                    joints: planned.dofs.iter().map(joint_of).collect(),
                    ..DrivenStep::default()
                })
                .collect();
        }
        let plan = self.plan.as_ref().expect("made above");
        for (planned, step) in plan.multibodies.iter().zip(&mut self.driven) {
            for sums in [&mut step.tau, &mut step.stiffness] {
                sums.resize(planned.ndofs, 0.0);
                sums.fill(0.0);
            }
            if !planned.free {
                for &(slot, _) in &planned.loads {
                    self.loads[slot].carried = true;
                }
            }
        }
        !holds
    }

    /// Marks the loads a world-space path uses (`slots`), after the paths were planned: only
    /// their bodies' poses and motions are read from the next step on.
    pub(crate) fn set_world_space(&mut self, slots: impl Iterator<Item = usize>) {
        for load in &mut self.loads {
            // A load no muscle uses any more is withdrawn through the body channel.
            load.world_space = !load.referenced;
        }
        for slot in slots {
            if let Some(load) = self.loads.get_mut(slot) {
                load.world_space = true;
            }
        }
    }

    /// The path of a muscle's points `(load slot, point in the body's frame)` in joint space, if
    /// all of them lie on links of one multibody the joint channel drives and every segment lies
    /// on one link or spans one revolute joint (see [`crate::joint_path`]).
    pub(crate) fn joint_path(
        &self,
        multibodies: &MultibodyJointSet,
        points: impl Iterator<Item = (usize, Vector)> + Clone,
    ) -> Option<JointPath> {
        let plan = self.plan.as_ref()?;
        let link_of = |slot: usize| -> Option<MultibodyLinkId> {
            let load = self.loads.get(slot)?;
            // A driven link carries its link; a fixed root (the ground) is found directly.
            load.link.or_else(|| {
                (load.present && !load.dynamic)
                    .then(|| multibodies.rigid_body_link(load.body?).copied())
                    .flatten()
            })
        };
        let (first_slot, _) = points.clone().next()?;
        let index = link_of(first_slot)?.multibody;
        let driven = plan
            .multibodies
            .iter()
            .position(|d| d.index == index && !d.free)?;
        let multibody = multibodies.get_multibody(index)?;
        let links: Option<Vec<(usize, Vector)>> = points
            .map(|(slot, point)| {
                let link = link_of(slot)?;
                (link.multibody == index).then_some((link.id, point))
            })
            .collect();
        JointPath::new(driven, multibody, links?.into_iter())
    }

    /// The multibody of the plan's driven multibody `driven` (a [`JointPath::driven`]).
    #[inline]
    pub(crate) fn driven_multibody<'m>(
        &self,
        multibodies: &'m MultibodyJointSet,
        driven: usize,
    ) -> Option<&'m Multibody> {
        let index = self.plan.as_ref()?.multibodies.get(driven)?.index;
        multibodies.get_multibody(index)
    }

    /// The world pose and motion of the load `slot`'s body this step, if it exists.
    #[inline]
    pub(crate) fn frame(&self, slot: usize) -> Option<&MovingFrame> {
        self.loads.get(slot).filter(|l| l.present).map(|l| &l.frame)
    }

    /// Adds a muscle force `force` (N) acting at `point_in_world` to the load `slot`'s body, if
    /// it is dynamic. Sums that are not finite are never written into the world.
    #[inline]
    pub(crate) fn add_force_at(&mut self, slot: usize, force: Vector, point_in_world: Vector) {
        if let Some(load) = self.loads.get_mut(slot).filter(|l| l.dynamic) {
            load.force += force;
            load.torque += cross(point_in_world - load.center_of_mass, force);
        }
    }

    /// Adds a joint-space path's generalized forces at `tension` (N) to this step's sums, with
    /// `step_stiffness` (N/m) the tension's slope in the path length over the step (see
    /// [`crate::hill::HillStep::step_tension_with_slope`]; unused when explicit).
    #[inline]
    pub(crate) fn add_joint_path_tension(
        &mut self,
        path: &JointPath,
        tension: Real,
        step_stiffness: Real,
    ) {
        if let Some(step) = self.driven.get_mut(path.driven) {
            path.add_generalized_forces(tension, &mut step.tau);
            if self.coupling == Coupling::Implicit {
                path.add_step_stiffness(tension, step_stiffness, &mut step.stiffness);
            }
        }
    }

    /// Starts planning which muscles drive impulse joints, if the joints changed since the last
    /// plan or `replanned`: `true` if the muscles' impulse paths must be made again (then
    /// [`Self::impulse_path`] for each).
    pub(crate) fn begin_impulse_plan(
        &mut self,
        impulse_joints: &ImpulseJointSet,
        replanned: bool,
    ) -> bool {
        let again = replanned || self.impulse.needs_plan(impulse_joints);
        if again {
            self.impulse.begin_plan(impulse_joints);
        }
        again
    }

    /// The impulse path of a muscle with attachments `(body, load slot)`, if it is implicit and
    /// every segment lies on one body or spans one revolute impulse joint the set may drive.
    pub(crate) fn impulse_path(
        &mut self,
        impulse_joints: &ImpulseJointSet,
        attachments: &[(RigidBodyHandle, usize)],
    ) -> Option<ImpulsePath> {
        (self.coupling == Coupling::Implicit)
            .then(|| self.impulse.plan_path(impulse_joints, attachments))
            .flatten()
    }

    /// Adds a muscle on impulse joints at `tension` (N) to the motors' sums, from its sampled
    /// world points `point_in_world(attachment)` and the slots of its attachments' loads (see
    /// [`ImpulseDrive::add`]); `slope` is the tension's slope in the length (N/m).
    #[inline]
    pub(crate) fn add_impulse_path_tension(
        &mut self,
        path: &ImpulsePath,
        point_in_world: impl Fn(usize) -> Vector,
        slot_of: impl Fn(usize) -> usize,
        tension: Real,
        slope: Real,
    ) {
        let loads = &self.loads;
        let point_on = |i: usize, local| loads[slot_of(i)].frame.point(local);
        self.impulse
            .add(path, point_in_world, point_on, tension, slope);
    }

    /// Writes this step's sums into the world (impulse motors, multibody joint springs, body
    /// forces), replacing the previous contribution. Returns `true` if loads were dropped (the
    /// muscles' load slots must then be made again).
    #[must_use]
    pub(crate) fn write(
        &mut self,
        dt_secs: Real,
        bodies: &mut RigidBodySet,
        impulse_joints: Option<&mut ImpulseJointSet>,
        multibodies: &mut MultibodyJointSet,
    ) -> bool {
        if let Some(impulse_joints) = impulse_joints {
            let loads = &self.loads;
            let sleeps = |slot: usize| Some(loads.get(slot).filter(|l| l.present)?.sleeping);
            self.impulse.write(dt_secs, sleeps, impulse_joints);
            for (slot, torque) in self.impulse.remainders() {
                if let Some(load) = self.loads.get_mut(slot) {
                    load.torque += torque;
                }
            }
        }
        if let Some(plan) = &self.plan {
            let driven = plan.multibodies.iter().zip(&mut self.driven);
            for (planned, step) in driven.filter(|(planned, _)| !planned.free) {
                if let Some(multibody) = multibodies.get_multibody_mut(planned.index) {
                    drive_multibody(
                        planned,
                        step,
                        multibody,
                        &self.loads,
                        &mut self.joints,
                        bodies,
                    );
                }
            }
        }
        self.write_bodies(bodies)
    }

    /// Clears this step's impulse sums (call before the muscle pass).
    pub(crate) fn clear_impulse(&mut self) {
        self.impulse.clear();
    }

    /// The user's own spring `(stiffness, rest)` on `axis` of the joint whose child body is
    /// `body`, if the set drives that joint.
    pub(crate) fn user_spring(&self, body: RigidBodyHandle, axis: usize) -> Option<(Real, Real)> {
        self.joints
            .iter()
            .find(|j| j.body == body && j.axis == axis)
            .map(|j| j.user_spring)
    }

    pub(crate) fn forget_applied_forces(&mut self, body: RigidBodyHandle) {
        for load in &mut self.loads {
            if load.body == Some(body) {
                load.has_written = false;
            }
        }
    }

    /// Gives the joints the new plan does not drive their user's spring back, and forgets them.
    fn release_undriven_joints(&mut self, multibodies: &mut MultibodyJointSet) {
        let Some(plan) = &self.plan else { return };
        let driven = |joint: &JointLoad| {
            plan.multibodies
                .iter()
                .filter(|d| !d.free)
                .flat_map(|d| &d.dofs)
                .any(|d| d.body == joint.body && d.axis == joint.axis)
        };
        self.joints.retain(|joint| {
            if driven(joint) {
                return true;
            }
            let link = multibodies.rigid_body_link(joint.body).copied();
            let multibody = link.and_then(|l| multibodies.get_multibody_mut(l.multibody));
            if let Some(target) = multibody.and_then(|m| m.link_mut(link?.id)) {
                if target.joint.spring(joint.axis) == joint.written_spring {
                    let (stiffness, rest) = joint.user_spring;
                    target.joint.set_spring(joint.axis, stiffness, rest);
                }
            }
            false
        });
    }

    fn write_bodies(&mut self, bodies: &mut RigidBodySet) -> bool {
        let mut any_dropped = false;
        for load in &mut self.loads {
            let Some(handle) = load.body else { continue };
            if load.present && !load.dynamic {
                // Forces on fixed or kinematic bodies do nothing: never touch them.
                continue;
            }
            if load.carried && !load.has_written {
                // The joint channel carries this body's load and the body holds nothing of ours.
                if !load.referenced {
                    load.body = None;
                    any_dropped = true;
                }
                continue;
            }
            // What the body should hold of ours: nothing if the joint channel carries it.
            let (force, torque) = if load.carried || !load.referenced {
                (Vector::ZERO, 0.0)
            } else {
                load.muscle_load()
            };
            // Nothing of ours on the body before or after (e.g. its muscles drive impulse motors):
            // whatever the user's forces are, there is nothing to write.
            let zero = force == Vector::ZERO && torque == 0.0;
            let none_before = load.applied_force == Vector::ZERO && load.applied_torque == 0.0;
            if zero && none_before && load.referenced && load.present {
                continue;
            }
            // Nothing to change (same muscle force, the user left the body's force alone): do not
            // touch the body. Rapier's mutable access marks a body modified, and the next physics
            // step rebuilds its cached solver data.
            let unchanged = load.has_written
                && load.referenced
                && !load.carried
                && force == load.applied_force
                && torque == load.applied_torque
                && bodies.get(handle).is_some_and(|b| {
                    b.user_force() == load.written_force && b.user_torque() == load.written_torque
                });
            if unchanged {
                continue;
            }
            let Some(body) = bodies.get_mut(handle) else {
                load.body = None;
                any_dropped = true;
                continue;
            };
            if !body.is_dynamic() {
                continue;
            }
            write_body(load, body, force, torque);
            if !load.referenced {
                load.body = None;
                any_dropped = true;
            }
        }
        if any_dropped {
            self.loads.retain(|l| l.body.is_some());
        }
        any_dropped
    }
}

/// Replaces the set's part of `body`'s user force and torque with `force` and `torque`, keeping
/// the user's part.
fn write_body(
    load: &mut BodyLoad,
    body: &mut crate::rapier::dynamics::RigidBody,
    force: Vector,
    torque: Real,
) {
    let last_write = load.has_written;
    load.user_force = users_part(
        body.user_force(),
        last_write.then_some((load.written_force, load.applied_force)),
        load.user_force,
        Vector::ZERO,
    );
    load.user_torque = users_part(
        body.user_torque(),
        last_write.then_some((load.written_torque, load.applied_torque)),
        load.user_torque,
        0.0,
    );
    let changed = force != load.applied_force || torque != load.applied_torque;
    body.reset_forces(false);
    body.reset_torques(false);
    body.add_force(load.user_force + force, changed);
    body.add_torque(load.user_torque + torque, changed);
    load.applied_force = force;
    load.applied_torque = torque;
    load.written_force = body.user_force();
    load.written_torque = body.user_torque();
    // Once retracted for the joint channel the body is the user's alone again.
    load.has_written = !load.carried;
}

/// Writes one planned multibody's generalized forces and stiffnesses into its joint springs:
/// the joint-space paths' part (already in `step.tau`) plus every carried load's `J^T w`.
fn drive_multibody(
    planned: &PlannedMultibody,
    step: &mut DrivenStep,
    multibody: &mut Multibody,
    loads: &[BodyLoad],
    joints: &mut Vec<JointLoad>,
    bodies: &mut RigidBodySet,
) {
    let mut asleep = false;
    for &(slot, link_id) in &planned.loads {
        let load = &loads[slot];
        asleep |= load.sleeping;
        if load.force == Vector::ZERO && load.torque == 0.0 {
            continue;
        }
        let (force, torque) = load.muscle_load();
        // Column-major 3 x ndofs: each column is one DoF's (vx, vy, w).
        let jacobian = multibody.body_jacobian(link_id).as_slice();
        for (tau, column) in step.tau.iter_mut().zip(jacobian.chunks_exact(3)) {
            *tau += column[0] * force.x + column[1] * force.y + column[2] * torque;
        }
    }
    let mut changed = false;
    for (planned_dof, joint_slot) in planned.dofs.iter().zip(&mut step.joints) {
        let tau = step.tau.get(planned_dof.dof).copied().unwrap_or(0.0);
        // The solver takes only a restoring stiffness: a destabilising part stays explicit.
        let stiffness = step
            .stiffness
            .get(planned_dof.dof)
            .map_or(0.0, |k| k.max(0.0));
        let Some(link) = multibody.link_mut(planned_dof.link_id) else {
            continue;
        };
        let slot = match *joint_slot {
            Some(slot) => slot,
            None if tau == 0.0 && stiffness == 0.0 => continue,
            None => {
                let spring = link.joint.spring(planned_dof.axis);
                joints.push(JointLoad {
                    body: planned_dof.body,
                    axis: planned_dof.axis,
                    applied: 0.0,
                    user_spring: spring,
                    written_spring: spring,
                });
                *joint_slot.insert(joints.len() - 1)
            }
        };
        let joint = &mut joints[slot];
        changed |= tau != joint.applied;
        write_spring(&mut link.joint, joint, tau, stiffness);
    }
    if asleep && changed {
        // Rapier does not wake a body for a spring change: wake the multibody's links.
        for &(slot, _) in &planned.loads {
            if let Some(body) = loads[slot].body.and_then(|h| bodies.get_mut(h)) {
                body.wake_up(true);
            }
        }
    }
}

/// Writes the spring that carries the muscles' force law for the coming step,
/// `tau - stiffness (q' - q)` with `q` the coordinate now (N m, N m/rad), on `joint.axis`, on
/// top of the user's own spring.
fn write_spring(
    target: &mut MultibodyJoint,
    joint: &mut JointLoad,
    tau: Real,
    muscle_stiffness: Real,
) {
    let axis = joint.axis;
    let current = target.spring(axis);
    if current != joint.written_spring {
        // The user set a spring (or cleared it) since our last write: it is theirs.
        joint.user_spring = current;
    }
    let q = target.coords()[axis];
    let (user_stiffness, user_rest) = joint.user_spring;
    // -k (q' - rest) = -k_user (q' - rest_user) - k_muscle (q' - q) + tau, with
    // k = k_user + k_muscle (the carrier stiffness when the muscles have none).
    let carrier = if muscle_stiffness > 0.0 {
        muscle_stiffness
    } else {
        CARRIER_STIFFNESS
    };
    let stiffness = user_stiffness + carrier;
    let rest = if user_stiffness == 0.0 {
        q + tau / carrier
    } else {
        (user_stiffness * user_rest + carrier * q + tau) / stiffness
    };
    let idle = tau == 0.0 && muscle_stiffness == 0.0;
    let spring = if idle || !all_finite([stiffness, rest]) {
        // Nothing to carry (or nothing representable): the user's spring alone.
        joint.user_spring
    } else {
        (stiffness, rest)
    };
    target.set_spring(axis, spring.0, spring.1);
    joint.applied = if spring == joint.user_spring {
        0.0
    } else {
        tau
    };
    joint.written_spring = spring;
}

/// The user's own part of a body's user force (or torque), given what the body holds now.
///
/// `last_write` is `(value right after our last write, our contribution in it)`. Unchanged since
/// our write: the user's part is what it was (exactly). Cleared to zero: the user reset it.
/// Otherwise the user added to it: their part is what is there minus our contribution.
fn users_part<T>(current: T, last_write: Option<(T, T)>, previous_users_part: T, zero: T) -> T
where
    T: Copy + PartialEq + std::ops::Sub<Output = T>,
{
    match last_write {
        None => current,
        Some((written, _)) if current == written => previous_users_part,
        Some(_) if current == zero => zero,
        Some((_, applied)) => current - applied,
    }
}
