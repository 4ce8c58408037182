//! How the muscles' forces reach a Rapier world, and how the user's own forces, springs and
//! motors are kept.
//!
//! When the plan is made, each muscle gets one route to Rapier (`Route`: a joint spring, an
//! impulse-joint motor, or body forces). Every step, [`crate::muscle::MuscleSet::step`]
//! prepares the actuation (reads the bodies, checks the plan), then per muscle samples its path
//! through its route, steps its Hill model and adds the tension to the route's sums, and finally
//! writes every sum into the world in one place. Where a muscle's force goes:
//!
//! - **Joint channel** ([`ForceChannel::Joints`], links of a multibody whose root does not
//!   move by itself): generalized forces `tau = J^T w` (what Rapier's multibody solver makes of a
//!   force on a link), carried by each joint's implicit spring (`MultibodyJoint::set_spring`),
//!   with a rest position that makes the spring's force `tau` in the present pose. Rigid bodies
//!   are not touched: Rapier marks a body modified on every mutable access and rebuilds cached
//!   solver data for it.
//! - **Hinge paths** (`hinge_path`): on the joint channel, a muscle whose segments each lie on
//!   one link or span one revolute joint is evaluated from the joints' poses in their parents'
//!   frames, with no world poses or Jacobians; the same physics to rounding
//!   (`tests/channels.rs`).
//! - **Impulse revolute joints** ([`crate::muscle::MuscleSet::step_world`], joint channel): a muscle whose
//!   segments each lie on one body or span one such joint is a hinge path too, evaluated in each
//!   spanned joint's first-body frame (one relative pose per joint and step) and drives the
//!   joint's velocity
//!   motor (`MotorModel::ForceBased`, damping `k dt`, target velocity `tau / (k dt)`; a joint
//!   with no restoring stiffness gets a body torque pair instead) and does not push on its
//!   bodies. A joint whose motor the user set is left to body forces.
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

mod body_load;
mod hinge_path;
mod joint_plan;
mod motors;
mod pass;
mod route;
mod springs;

pub(crate) use hinge_path::is_revolute;

use crate::math::{Real, Vector};
use crate::path::{Attachment, PathSample};
use crate::rapier::dynamics::{
    ImpulseJointHandle, ImpulseJointSet, MultibodyJointSet, MultibodyLinkId, RigidBodyHandle,
    RigidBodySet,
};
use body_load::{BodyLoad, Sleep};
use hinge_path::{HingePath, JointSums};
use joint_plan::{JointPlan, PlannedDof};
use motors::ImpulseDrive;
pub(crate) use motors::SolverSteps;
use route::{MuscleRoute, Route, StepPoint};
use serde::{Deserialize, Serialize};
use springs::{drive_multibody, JointLoad};
/// Which Rapier input the muscle forces are written to (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceChannel {
    /// Generalized forces through the joint springs for links of multibodies with a fixed or
    /// kinematic root; user forces for every other body.
    #[default]
    #[serde(alias = "automatic")]
    Joints,
    /// User forces on every body (what `RigidBody::user_force` shows; no joint spring or motor),
    /// e.g. to read the muscle forces back from the bodies.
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

/// The muscles' loads on the world's bodies and joints: each muscle's route, the sums the
/// muscle pass adds to, and the one writer that hands them to Rapier.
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
    /// The impulse joints the muscles drive and the motors the set wrote on them (the plan is
    /// made again after a restore).
    #[serde(default)]
    impulse: ImpulseDrive,
    /// Each muscle's points and route, in the muscle arena's order (made again after a
    /// restore).
    #[serde(skip)]
    routes: Vec<MuscleRoute>,
}

/// One step's sums for a planned multibody.
#[derive(Clone, Debug, Default)]
struct DrivenStep {
    /// Generalized forces and stiffness `-dtau/dq` over the step, per degree of freedom (see
    /// [`HingePath::add`]).
    sums: Vec<JointSums>,
    /// The joint load of each planned degree of freedom, once a muscle force has reached it.
    joints: Vec<Option<usize>>,
}

impl Actuation {
    pub(crate) fn channel(&self) -> ForceChannel {
        self.channel
    }

    /// Chooses the channel; the next step makes a new plan for it (loads' links change).
    /// Chooses the channel; the next step plans the motor routes again (the body channel
    /// drives no motor).
    pub(crate) fn set_channel(&mut self, channel: ForceChannel) {
        if channel != self.channel {
            self.channel = channel;
            self.impulse.invalidate();
        }
    }

    pub(crate) fn coupling(&self) -> Coupling {
        self.coupling
    }

    /// Chooses the coupling; the next step plans the motor routes again.
    pub(crate) fn set_coupling(&mut self, coupling: Coupling) {
        if coupling != self.coupling {
            self.coupling = coupling;
            self.impulse.invalidate();
        }
    }

    /// Gives every muscle (its attachments, in the muscle arena's order) its bodies' load slots
    /// and a route to be planned: after muscles were inserted or removed, or a restore.
    pub(crate) fn attach_muscles<'a>(&mut self, muscles: impl Iterator<Item = &'a [Attachment]>) {
        self.plan = None;
        self.impulse.invalidate();
        for load in &mut self.loads {
            load.referenced = false;
            load.world_space = true;
        }
        self.routes.clear();
        for attachments in muscles {
            let points = attachments
                .iter()
                .map(|attachment| StepPoint {
                    load_slot: self.attach(attachment.body),
                    local_point: attachment.local_point,
                    sample: PathSample::default(),
                })
                .collect();
            self.routes.push(MuscleRoute {
                points,
                route: Route::BodyForces,
                hill_step: None,
            });
        }
    }

    /// The load slot of `body`, made if new.
    fn attach(&mut self, body: RigidBodyHandle) -> usize {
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

    /// Starts a step: reads the loads' bodies, checks the joint plan and the motor routes
    /// against the world (`impulse_joints`: the world's impulse joints, if the step drives
    /// them) and makes new ones where they do not hold, and zeroes the sums.
    pub(crate) fn prepare(
        &mut self,
        bodies: &RigidBodySet,
        impulse_joints: Option<&ImpulseJointSet>,
        multibodies: &mut MultibodyJointSet,
    ) {
        let replanned = self.check_joint_plan(bodies, multibodies);
        if replanned {
            self.route_joint_springs(multibodies);
        }
        match impulse_joints {
            Some(joints) => self.route_motors(joints, replanned),
            // The motor routes were made over: plan them at the next step that has the joints.
            None if replanned => self.impulse.invalidate(),
            None => {}
        }
        let loads = &self.loads;
        let frame_of = |slot: usize| {
            loads
                .get(slot)
                .filter(|l| l.now.present)
                .map(|l| &l.now.frame)
        };
        self.impulse.begin_step(frame_of);
    }

    /// Reads the loads' bodies and checks the joint plan against the world; makes a new plan
    /// if it does not hold, and returns `true` then (the routes must be made again).
    fn check_joint_plan(
        &mut self,
        bodies: &RigidBodySet,
        multibodies: &mut MultibodyJointSet,
    ) -> bool {
        let joints = self.channel == ForceChannel::Joints;
        for load in &mut self.loads {
            load.read(bodies, multibodies, joints);
        }
        let holds = self.plan.as_ref().is_some_and(|plan| {
            plan.holds(self.loads.iter().map(|l| l.now.link), bodies, multibodies)
        });
        if !holds {
            for load in &mut self.loads {
                // Every pose, for the muscles planned again this step.
                load.world_space = true;
                load.read(bodies, multibodies, joints);
            }
            let links = self.loads.iter().map(|l| l.now.link);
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
            step.sums.clear();
            step.sums.resize(planned.ndofs, JointSums::default());
            if !planned.free {
                for &(slot, _) in &planned.loads {
                    self.loads[slot].now.carried = true;
                }
            }
        }
        !holds
    }

    /// After a new joint plan: each muscle whose path is a hinge path over a driven multibody
    /// gets the joint-spring route, every other one body forces (until a motor route is
    /// planned); only the bodies of those are read in world space from the next step on.
    fn route_joint_springs(&mut self, multibodies: &MultibodyJointSet) {
        for index in 0..self.routes.len() {
            let route = match self.hinge_path(multibodies, &self.routes[index].points) {
                Some((driven, path)) => Route::JointSpring { driven, path },
                None => Route::BodyForces,
            };
            self.routes[index].route = route;
        }
        for load in &mut self.loads {
            // A load no muscle uses any more is withdrawn through the body channel.
            load.world_space = !load.referenced;
        }
        let world_space = self.routes.iter().filter(|r| !r.is_joint_spring());
        for point in world_space.flat_map(|r| &r.points) {
            if let Some(load) = self.loads.get_mut(point.load_slot) {
                load.world_space = true;
            }
        }
    }

    /// The hinge path of a muscle's `points` over the plan's driven multibody that holds them
    /// all, if every segment lies on one link or spans one revolute joint.
    fn hinge_path(
        &self,
        multibodies: &MultibodyJointSet,
        points: &[StepPoint],
    ) -> Option<(usize, HingePath)> {
        let plan = self.plan.as_ref()?;
        let link_of = |slot: usize| -> Option<MultibodyLinkId> {
            let load = self.loads.get(slot)?;
            // A driven link carries its link; a fixed root (the ground) is found directly.
            load.now.link.or_else(|| {
                (load.now.present && !load.now.dynamic)
                    .then(|| multibodies.rigid_body_link(load.body?).copied())
                    .flatten()
            })
        };
        let index = link_of(points.first()?.load_slot)?.multibody;
        let driven = plan
            .multibodies
            .iter()
            .position(|d| d.index == index && !d.free)?;
        let multibody = multibodies.get_multibody(index)?;
        let links: Option<Vec<(usize, Vector)>> = points
            .iter()
            .map(|point| {
                let link = link_of(point.load_slot)?;
                (link.multibody == index).then_some((link.id, point.local_point))
            })
            .collect();
        let path = HingePath::over_multibody(multibody, links?.into_iter())?;
        Some((driven, path))
    }

    /// Plans the motor routes if the impulse joints changed since the last plan or the joint
    /// plan was made again (`replanned`): each muscle without a joint-spring route whose every
    /// segment lies on one body or spans one revolute impulse joint the set may drive gets one,
    /// if the coupling is implicit and the channel is the joints'.
    fn route_motors(&mut self, impulse_joints: &ImpulseJointSet, replanned: bool) {
        if !(replanned || self.impulse.needs_plan(impulse_joints)) {
            return;
        }
        self.impulse.begin_plan(impulse_joints);
        let implicit = self.coupling == Coupling::Implicit && self.channel == ForceChannel::Joints;
        let mut attachments = Vec::new();
        for muscle in &mut self.routes {
            if muscle.is_joint_spring() {
                continue;
            }
            attachments.clear();
            let mut known = true;
            for point in &muscle.points {
                match self.loads.get(point.load_slot).and_then(|l| l.body) {
                    Some(body) => attachments.push((body, point.load_slot, point.local_point)),
                    None => known = false,
                }
            }
            let path = (implicit && known)
                .then(|| self.impulse.plan_path(impulse_joints, &attachments))
                .flatten();
            muscle.route = path.map_or(Route::BodyForces, Route::Motor);
        }
    }

    /// Writes this step's sums into the world (impulse motors, multibody joint springs, body
    /// forces), replacing the previous contribution. Returns `true` if loads were dropped (the
    /// muscles' load slots must then be made again).
    #[must_use]
    pub(crate) fn write(
        &mut self,
        solver: SolverSteps,
        bodies: &mut RigidBodySet,
        impulse_joints: Option<&mut ImpulseJointSet>,
        multibodies: &mut MultibodyJointSet,
    ) -> bool {
        if let Some(impulse_joints) = impulse_joints {
            let loads = &self.loads;
            let read = |slot: usize| {
                let load = loads.get(slot).filter(|l| l.now.present)?;
                let sleep = match (load.now.sleeping, load.at_rest) {
                    (false, _) => Sleep::Awake,
                    (true, false) => Sleep::Asleep,
                    (true, true) => Sleep::AtRest,
                };
                Some((sleep, load.now.extra_substeps))
            };
            self.impulse.write(solver, read, impulse_joints);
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
        body_load::write_loads(&mut self.loads, bodies)
    }

    /// `true` if muscle `index` (the muscle arena's order) has a joint-spring route.
    #[cfg(test)]
    pub(crate) fn is_joint_spring(&self, index: usize) -> bool {
        self.routes
            .get(index)
            .is_some_and(MuscleRoute::is_joint_spring)
    }
    /// The user's own spring `(stiffness, rest)` on `axis` of the joint whose child body is
    /// `body`, if the set drives that joint.
    pub(crate) fn user_spring(&self, body: RigidBodyHandle, axis: usize) -> Option<(Real, Real)> {
        self.joints
            .iter()
            .find(|j| j.body == body && j.axis == axis)
            .map(|j| j.user_spring)
    }

    /// Marks `body`'s load as held at rest (see [`BodyLoad::at_rest`]), or not.
    pub(crate) fn set_at_rest(&mut self, body: RigidBodyHandle, at_rest: bool) {
        for load in &mut self.loads {
            if load.body == Some(body) {
                load.at_rest = at_rest;
            }
        }
    }

    pub(crate) fn joint_replaced(&mut self, joint: ImpulseJointHandle, joints: &ImpulseJointSet) {
        self.impulse.joint_replaced(joint, joints);
    }

    pub(crate) fn forget_applied_forces(&mut self, body: RigidBodyHandle) {
        for load in &mut self.loads {
            if load.body == Some(body) {
                load.written.has_written = false;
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
}
