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
//!   segments each lie on one body or span one such joint is evaluated in each spanned joint's
//!   first-body frame (one relative pose per joint and step) and drives the joint's velocity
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
mod springs;

use crate::impulse::{ImpulseDrive, ImpulsePath};
use crate::joint_path::JointPath;
use crate::joint_plan::{JointPlan, PlannedDof};
use crate::math::{cross, Real, Vector};
use crate::path::MovingFrame;
use crate::rapier::dynamics::{
    ImpulseJointSet, Multibody, MultibodyJointSet, MultibodyLinkId, RigidBodyHandle, RigidBodySet,
};
use body_load::BodyLoad;
use serde::{Deserialize, Serialize};
use springs::{drive_multibody, JointLoad};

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
    /// The impulse joints the muscles drive and the motors the set wrote on them (the plan is
    /// made again after a restore).
    #[serde(default)]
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
    /// [`crate::hill::HillStep::step_tension_held_with_slope`]; unused when explicit).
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

    /// The impulse path of a muscle with attachments `(body, load slot, point in the body's
    /// frame)`, if it is implicit and every segment lies on one body or spans one revolute
    /// impulse joint the set may drive (see [`ImpulseDrive::plan_path`]).
    pub(crate) fn impulse_path(
        &mut self,
        impulse_joints: &ImpulseJointSet,
        attachments: &[(RigidBodyHandle, usize, Vector)],
    ) -> Option<ImpulsePath> {
        (self.coupling == Coupling::Implicit)
            .then(|| self.impulse.plan_path(impulse_joints, attachments))
            .flatten()
    }

    /// An impulse path's length (m) and lengthening velocity (m/s) this step (see
    /// [`ImpulseDrive::sample`]); `None` if a body is gone.
    #[inline]
    pub(crate) fn sample_impulse_path(&self, path: &mut ImpulsePath) -> Option<(Real, Real)> {
        self.impulse.sample(path)
    }

    /// Adds a muscle on impulse joints at `tension` (N) to the motors' sums, from its path's
    /// last sample; `slope` is the tension's slope in the length (N/m).
    #[inline]
    pub(crate) fn add_impulse_path_tension(
        &mut self,
        path: &ImpulsePath,
        tension: Real,
        slope: Real,
    ) {
        self.impulse.add(path, tension, slope);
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
        body_load::write_loads(&mut self.loads, bodies)
    }

    /// Starts this step's impulse sums and the driven joints' relative frames (call before the
    /// muscle pass, after [`Self::prepare`]).
    pub(crate) fn begin_impulse_step(&mut self) {
        let loads = &self.loads;
        let frame_of = |slot: usize| loads.get(slot).filter(|l| l.present).map(|l| &l.frame);
        self.impulse.begin_step(frame_of);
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
}
