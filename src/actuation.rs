//! How the muscles' forces reach a Rapier world, and how the user's own forces and joint springs
//! are kept.
//!
//! A [`crate::muscle::MuscleSet`] sums, per body, the force and the torque (about the body's centre
//! of mass) its muscles exert, then hands each body's sum to Rapier through one of two channels:
//!
//! - **Joint channel** ([`ForceChannel::Automatic`], for a link of a multibody whose root does not
//!   move by itself, i.e. is fixed or kinematic): the sums become the multibody's generalized
//!   forces `tau = J^T w`, with `J` Rapier's body Jacobian of each link and `w` the link's force
//!   and torque — what Rapier's multibody solver does with a user force on a link — and
//!   reach the solver as the force term of each joint's implicit spring
//!   (`MultibodyJoint::set_spring`). The spring is written with [`CARRIER_STIFFNESS`] (plus any
//!   stiffness of your own) and a rest position that makes its force `tau` in the current pose;
//!   the carrier stiffness is far below the last bit of any inertia and damping term it enters,
//!   so the joint feels a pure generalized force. A write whose inputs are those of the last one
//!   (the same force and joint coordinate, and the joint still holding that write, as a resting
//!   arm's often are) is left out: it would write the same bits. Rigid bodies are never touched,
//!   which matters for speed: Rapier marks a body modified on every mutable access, and the next
//!   physics step then rebuilds cached solver data (about 10% of a two-link arm's step).
//! - **Body channel** (every other body, or every body with [`ForceChannel::BodyForces`]): the
//!   sums are written into the bodies' user force and torque.
//!
//! **Joint-space paths.** On the joint channel, a muscle whose path segments each lie on one link
//! or span one revolute joint (from a link to its child) skips the per-body sums: its length,
//! lengthening velocity and generalized forces come straight from each spanned joint's pose in
//! its parent's frame (`dl/dq` by the joint's rotation about its anchor, `tau = -T dl/dq`), which
//! needs no world poses, body velocities or Jacobians. It is the same physics to rounding
//! (`tests/joint_channel.rs` compares the two in random poses and motions), and it took 30%
//! (two-dof arm) to 53% (16-link chain) off `MuscleSet::step`. Any other path (a segment over
//! two joints, over a prismatic or free joint, or to a body outside the multibody) goes through
//! the sums as above. The bodies only joint-space paths use are read by the joint plan's check,
//! which looks at every link of a driven multibody anyway (a body is in one multibody at most, so
//! while its planned link holds it, that is its link). The geometry is the multibody's
//! own (`MultibodyLink::local_to_parent`, what Rapier integrates), not the rigid bodies' poses,
//! which Rapier overwrites from it at every step.
//!
//! **Solver substeps.** With one solver substep (`IntegrationParameters::num_solver_iterations`
//! = 1, the rig's default) both channels are the same computation and move an arm alike to
//! rounding. With more, Rapier projects a body force through the Jacobian of every substep's
//! pose, while the joint channel holds the generalized force of the step's start for the whole
//! step. Both are first-order ways of holding a force over a step, but they are not the same:
//! the transients differ by O(dt), and the rest poses agree to rounding. Measured at 4 substeps
//! and dt = 1/30 s, the two-dof arm's angles differ by up to 0.04 rad while it moves; the
//! difference halves with dt. It is within the time step's own error: against the same motion at
//! dt / 64, the angles are off by up to 0.020 rad through the joint channel and 0.031 rad through
//! body forces (0.029 rad through either at one substep).
//!
//! **Coupling.** A muscle's tension depends on how its length moves: handed to Rapier as a
//! constant force for the step, a strong muscle on a light limb rings or runs away (above all on
//! impulse joints). With [`Coupling::Implicit`] (the default of a [`crate::muscle::MuscleSet`])
//! a muscle over one step is a spring: its end tension is affine in the length change, with the
//! slope of the exact Hill step (about `Ks`), so each spanned joint gets the stiffness
//! `s (dl/dq)^2 + T d^2l/dq^2` about its present angle and Rapier solves it implicitly. After the
//! step the tension is made again from the length change the step really had, so the state
//! follows the motion the solver made. Rest states are fixed points of both couplings.
//! - Multibody joints: the stiffness goes into the joint spring (with the constant torque in its
//!   rest position; the carrier stiffness stands in when there is none).
//! - Impulse revolute joints ([`crate::muscle::MuscleSet::step_world`]): a muscle whose segments
//!   each lie on one body or span one such joint drives the joint's motor, with
//!   `MotorModel::ForceBased`, target `q + tau / k` (at most 1 rad away: Rapier wraps angle
//!   errors; the rest is a body torque pair), and does not push on its bodies. The muscle's
//!   forces are that torque pair plus a force pair at the joint, which the joint takes up. A
//!   joint whose motor the user set is left to body forces.
//! - Explicit everywhere: cross terms between joints (a muscle over two joints), a negative
//!   (destabilising) stiffness, world-space paths (segments over two joints, over prismatic or
//!   free joints, or between bodies no revolute joint joins) and the body channel. Their
//!   tensions act as constant forces over the step.
//!
//! **Free roots.** A multibody whose root is dynamic (a free-floating creature) takes body forces,
//! and Rapier's free-root multibody lets internal forces move its centre of mass (1.6 cm in 10 s
//! at the paper's strength, a blow-up at 1000x, `tests/free_root.rs`); on impulse joints the same
//! creature keeps it to rounding with either coupling. Build free-floating creatures on impulse
//! joints.
//!
//! Either way the set **replaces** its previous contribution and keeps yours: Rapier keeps user
//! forces and joint springs across steps, so the set remembers what it wrote and what was yours.
//! - Body channel: forces you add to a body on top of the muscles' are kept; a body whose forces you
//!   clear with `reset_forces` gets the muscles' alone at the next step. If you clear a body's
//!   forces **and** add new ones before the next muscle step, call
//!   [`crate::muscle::MuscleSet::forget_applied_forces`] for it.
//! - Joint channel: a spring you set on a joint (`set_spring`) is kept and acts together with the
//!   muscles' generalized force; read it back as the set's last write minus the muscles' part
//!   ([`crate::muscle::MuscleSet::user_spring`]). When no muscle acts on a joint any more, your
//!   spring (or none) is restored exactly.

use crate::joint_path::JointPath;
use crate::math::{all_finite, cross, Real, Vector};
use crate::path::{self, MovingFrame};
use crate::rapier::dynamics::{
    Multibody, MultibodyIndex, MultibodyJointSet, MultibodyLinkId, RigidBodyHandle, RigidBodySet,
};
use crate::rapier::math::SPATIAL_DIM;
use serde::{Deserialize, Serialize};

/// The stiffness (N m/rad for a revolute degree of freedom, N/m for a prismatic one) of the
/// spring that carries the muscles' generalized force on a joint without a spring of its own.
///
/// Rapier adds `k dt^2` to the joint's inertia and `k dt` to its damping for an implicit spring.
/// At `1e-20` and `dt = 1/30 s` that is `1.1e-23 kg m^2`, below half an ulp of any inertia above
/// `1e-7 kg m^2` in f64 (and far below in f32): the joint feels the generalized force and nothing
/// else. The rest position `q + tau / k` stays finite for generalized forces up to about `1e18`
/// (f32) or `1e288` (f64); a force beyond that is not written (never a non-finite value).
pub const CARRIER_STIFFNESS: Real = 1e-20;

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
pub(crate) struct BodyLoad {
    pub(crate) body: Option<RigidBodyHandle>,
    /// This step: the body exists.
    #[serde(skip)]
    pub(crate) present: bool,
    /// This step: the body is dynamic (forces act on it).
    #[serde(skip)]
    pub(crate) dynamic: bool,
    /// This step: the body sleeps.
    #[serde(skip)]
    sleeping: bool,
    /// This step: the body's pose and motion, as the path evaluation uses them.
    #[serde(skip)]
    pub(crate) frame: MovingFrame,
    /// This step: the world position of the body's centre of mass, m.
    #[serde(skip)]
    center_of_mass: Vector,
    /// This step: the multibody link its load goes to (joint channel), if any.
    #[serde(skip)]
    link: Option<MultibodyLinkId>,
    /// Muscle force accumulated this step, N.
    pub(crate) force: Vector,
    /// Muscle torque about the body's centre of mass accumulated this step, N m.
    pub(crate) torque: Real,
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
    pub(crate) referenced: bool,
    /// A muscle evaluated in world space attaches to it: `read_bodies` reads its pose and motion
    /// (a body only joint-space paths use needs neither).
    #[serde(skip)]
    pub(crate) world_space: bool,
}

impl BodyLoad {
    pub(crate) fn new(body: RigidBodyHandle) -> Self {
        Self {
            body: Some(body),
            world_space: true,
            ..Self::default()
        }
    }

    /// Adds a muscle force `force` (N) acting at `point_in_world`. Sums that are not finite are
    /// never written into the world (see [`Self::muscle_load`]).
    #[inline]
    pub(crate) fn add_force_at(&mut self, force: Vector, point_in_world: Vector) {
        self.force += force;
        self.torque += cross(point_in_world - self.center_of_mass, force);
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
}

/// One degree of freedom of a multibody joint the set drives through its spring.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct JointLoad {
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
    /// The inputs of the last write besides the user's spring: the generalized force it carried
    /// (N m) and the joint's coordinate then. NaN before the first (and after a restore).
    #[serde(skip, default = "no_input")]
    written_tau: Real,
    #[serde(skip, default = "no_input")]
    written_coordinate: Real,
    /// The muscles' stiffness of the last write, N m/rad.
    #[serde(skip, default = "no_input")]
    written_stiffness: Real,
}

fn no_input() -> Real {
    Real::NAN
}

/// The muscles' loads on the world's bodies and joints, and the scratch space to write them.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct Actuation {
    pub(crate) loads: Vec<BodyLoad>,
    #[serde(default)]
    joints: Vec<JointLoad>,
    #[serde(default)]
    channel: ForceChannel,
    #[serde(default)]
    pub(crate) coupling: Coupling,
    /// How this step's loads map onto multibody joints (rebuilt when the topology changes).
    #[serde(skip)]
    plan: JointPlan,
}

/// Where a step's joint-space paths find their multibodies.
#[derive(Clone, Copy)]
pub(crate) enum DrivenMultibodies<'m> {
    /// The plan's only driven multibody (see [`Actuation::only_driven_multibody`]).
    One(&'m Multibody),
    /// The world's multibodies, looked up through the plan.
    Set(&'m MultibodyJointSet),
}

/// The multibodies the joint channel drives, compiled from the loads' links: which loads sit on
/// which link, and every free degree of freedom with the joint load that drives it. Checked
/// against the world every step (cheaply); rebuilt when anything it relies on changed.
#[derive(Clone, Debug, Default)]
struct JointPlan {
    /// Built at least once (a restored set starts without a plan).
    built: bool,
    /// Each load's link (as `read_bodies` found it) when the plan was built.
    links: Vec<Option<MultibodyLinkId>>,
    multibodies: Vec<DrivenMultibody>,
    /// Only joint-space paths use the loads: the plan check reads all their bodies, and
    /// `read_bodies` has nothing to do.
    only_joint_space_loads: bool,
    /// The last `write_bodies` touched no body and dropped no load, and nothing it looks at can
    /// change before the plan does: the next one has nothing to do either. Only set with
    /// `only_joint_space_loads` (every load's state then comes from the plan check, and any
    /// change of it makes a new plan).
    bodies_idle: bool,
    /// The plan's multibody while it drives exactly one, with a fixed root, for the automatic
    /// channel (set by `rebuild_plan`, cleared with the plan and by a change of channel). While
    /// it is set, the plan holds unless a load a world-space path uses moved to another link or
    /// the world changed: what [`Actuation::prepare_driving`] checks.
    single: Option<MultibodyIndex>,
}

#[derive(Clone, Debug)]
struct DrivenMultibody {
    index: MultibodyIndex,
    /// The root moves by itself: its links take body forces instead.
    free: bool,
    ndofs: usize,
    /// Every link, in Rapier's order (the root first).
    links: Vec<PlannedLink>,
    /// Every load on one of its links.
    loads: Vec<DrivenLoad>,
    dofs: Vec<DrivenDof>,
    /// Every load on its links is one only joint-space paths use: no `J^T w` pass.
    joint_space_only: bool,
    /// This step: a link with a load only joint-space paths use sleeps (from the plan check).
    asleep: bool,
    /// This step's generalized forces: those of the muscles evaluated in joint space (from
    /// `prepare`), then the other loads' `J^T w` (in `drive_multibody`, which takes them out as
    /// it writes them).
    tau: Vec<Real>,
    /// This step's stiffness `-dtau/dq` of the joint-space paths' generalized forces over the
    /// step, per degree of freedom (see `JointPath::add_step_stiffness`).
    stiffness: Vec<Real>,
    /// Every entry of `tau` is zero: the last `drive_multibody` took them all.
    tau_taken: bool,
}

/// One load on a link of a driven multibody.
#[derive(Clone, Copy, Debug)]
struct DrivenLoad {
    slot: usize,
    link_id: usize,
    /// The link's body-Jacobian columns that can be non-zero: those of the degrees of freedom up
    /// to and including the link's own. Rapier numbers a parent before its children and builds a
    /// link's Jacobian from its parent's, so the later columns (the descendants' and later
    /// branches' degrees of freedom) are exact zeros, and `J^T w` skips them without changing a
    /// bit. Fixed by the links' degrees of freedom, which the plan's checks cover.
    columns: usize,
}

/// One link of a driven multibody, as the plan was made for it.
#[derive(Clone, Copy, Debug)]
struct PlannedLink {
    /// The link's body (its joint's handle), locked axes and parent link, to recognise the link.
    body: RigidBodyHandle,
    locked_axes: u8,
    parent: Option<usize>,
    /// A load only joint-space paths use is on the link's body: the plan check reads that body
    /// instead of `read_bodies` (its sleep state goes into `DrivenMultibody::asleep`, not into
    /// the load).
    joint_space_load: bool,
    /// The plan drives the link: its body was dynamic when the plan was made (the root's never
    /// is).
    driven: bool,
}

/// One free degree of freedom of a driven multibody.
#[derive(Clone, Copy, Debug)]
struct DrivenDof {
    link_id: usize,
    /// The link's body (the joint's handle).
    body: RigidBodyHandle,
    /// The spatial axis and its index among the multibody's generalized coordinates.
    axis: usize,
    dof: usize,
    /// The joint load driving it, once a muscle force has reached it.
    joint: Option<usize>,
}

impl Actuation {
    pub(crate) fn channel(&self) -> ForceChannel {
        self.channel
    }

    pub(crate) fn set_channel(&mut self, channel: ForceChannel) {
        if channel != self.channel {
            self.channel = channel;
            // The next step makes a new plan for it.
            self.invalidate_plan();
        }
    }

    /// Reads the loads' bodies for this step (pose, motion, channel) and clears their sums:
    /// every load's if `every_load`, else the loads a world-space path uses (the plan check reads
    /// the others, see [`Self::prepare`]; no force is ever added to them, so their sums stay
    /// zero).
    #[inline]
    pub(crate) fn read_bodies(
        &mut self,
        bodies: &RigidBodySet,
        multibodies: &MultibodyJointSet,
        every_load: bool,
    ) {
        // Checked here, inline: with only joint-space loads the call costs nothing.
        if every_load || !self.plan.only_joint_space_loads {
            self.read_loads(bodies, multibodies, every_load);
        }
    }

    /// The pass of [`Self::read_bodies`].
    fn read_loads(
        &mut self,
        bodies: &RigidBodySet,
        multibodies: &MultibodyJointSet,
        every_load: bool,
    ) {
        for load in &mut self.loads {
            if !(every_load || load.world_space) {
                continue;
            }
            load.force = Vector::ZERO;
            load.torque = 0.0;
            load.present = false;
            load.link = None;
            let Some(handle) = load.body else { continue };
            let Some(body) = bodies.get(handle) else {
                continue;
            };
            load.present = true;
            load.dynamic = body.is_dynamic();
            load.sleeping = body.is_sleeping();
            if body.is_fixed() {
                let twist = path::body_twist_in(body, None);
                load.center_of_mass = twist.center_of_mass;
                load.frame = MovingFrame::new(body.position(), &twist);
                continue;
            }
            let link = multibodies.rigid_body_link(handle).copied();
            let multibody = link.and_then(|l| multibodies.get_multibody(l.multibody));
            let twist = path::body_twist_in(body, multibody.zip(link.map(|l| l.id)));
            load.center_of_mass = twist.center_of_mass;
            load.frame = MovingFrame::new(body.position(), &twist);
            if self.channel == ForceChannel::Automatic && load.dynamic && load.referenced {
                // A candidate: the joint plan checks the multibody's root (a free-floating one
                // leaves its links to body forces).
                load.link = link.filter(|_| multibody.is_some());
            }
        }
    }

    /// Writes this step's sums into the world, replacing the previous contribution. Returns
    /// `true` if loads were dropped (the muscles' load slots must then be rebuilt).
    #[must_use]
    pub(crate) fn write(
        &mut self,
        bodies: &mut RigidBodySet,
        multibodies: &mut MultibodyJointSet,
    ) -> bool {
        self.write_joints(bodies, multibodies);
        self.write_bodies(bodies)
    }

    /// [`Self::write`] when the plan drives only `multibody` (the multibody of
    /// [`Self::only_driven_multibody`], looked up once for the step).
    #[must_use]
    #[inline(always)]
    pub(crate) fn write_driving(
        &mut self,
        bodies: &mut RigidBodySet,
        multibody: &mut Multibody,
    ) -> bool {
        if let [driven] = self.plan.multibodies.as_mut_slice() {
            let matched =
                drive_multibody(driven, multibody, &mut self.loads, &mut self.joints, bodies);
            debug_assert!(
                matched,
                "`prepare` checked the joint plan against the world"
            );
        }
        self.write_bodies(bodies)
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

    fn write_joints(&mut self, bodies: &mut RigidBodySet, multibodies: &mut MultibodyJointSet) {
        let written = self.drive_joints(bodies, multibodies);
        debug_assert!(
            written,
            "`prepare` checked the joint plan against the world"
        );
    }

    /// Checks the joint plan against the world, reading the bodies of the loads only joint-space
    /// paths use on the way, and clears the joint-space generalized forces. If anything the plan
    /// relies on changed, reads every load and rebuilds the plan. Call it after `read_bodies`,
    /// before any joint-space path is sampled. Returns `true` if the plan was rebuilt: the
    /// joint-space paths must then be made again (then [`Self::plan_joint_space_loads`]).
    pub(crate) fn prepare(
        &mut self,
        bodies: &RigidBodySet,
        multibodies: &mut MultibodyJointSet,
    ) -> bool {
        let rebuilt = self.loads_moved() || !self.check_plan(bodies, multibodies);
        if rebuilt {
            self.read_bodies(bodies, multibodies, true);
            self.rebuild_plan(bodies, multibodies);
        }
        for driven in &mut self.plan.multibodies {
            clear_tau(driven);
        }
        rebuilt
    }

    /// [`Self::prepare`] when the plan drives only `multibody` (the multibody of
    /// [`Self::only_driven_multibody`], looked up once for the step), if the plan holds: `true`
    /// if it does, and the step goes on with it; `false` if anything it relies on changed
    /// (nothing was done: call [`Self::prepare`]).
    #[inline]
    pub(crate) fn prepare_driving(&mut self, bodies: &RigidBodySet, multibody: &Multibody) -> bool {
        // `single` is set: the plan was made for these loads and this channel, and drives one
        // multibody with a fixed root (see `JointPlan::single`).
        let world_space_moved = !self.plan.only_joint_space_loads && self.world_space_loads_moved();
        let [driven] = self.plan.multibodies.as_mut_slice() else {
            return false;
        };
        if world_space_moved || !check_driven(driven, multibody, bodies) {
            return false;
        }
        clear_tau(driven);
        true
    }

    /// `true` if the plan cannot hold: never made, made for other loads, for another channel, or
    /// a load a world-space path uses moved to another link.
    #[inline]
    fn loads_moved(&self) -> bool {
        !self.plan.built
            || self.plan.links.len() != self.loads.len()
            || (self.channel != ForceChannel::Automatic && !self.plan.multibodies.is_empty())
            || (!self.plan.only_joint_space_loads && self.world_space_loads_moved())
    }

    /// A load a world-space path uses is on another link than when the plan was made.
    fn world_space_loads_moved(&self) -> bool {
        self.plan
            .links
            .iter()
            .zip(&self.loads)
            .any(|(planned, load)| load.world_space && *planned != load.link)
    }

    /// Forgets the joint plan: the next `prepare` builds it again.
    pub(crate) fn invalidate_plan(&mut self) {
        self.plan.built = false;
        self.plan.single = None;
        self.plan.only_joint_space_loads = false;
        self.plan.bodies_idle = false;
    }

    /// `true` if every multibody and link of the plan is still what it was; reads the bodies of
    /// the loads only joint-space paths use (existence, type, sleep state), which the check
    /// needs anyway. Each such body is its planned link's: a body is in one multibody at most, so
    /// its link is the planned one while that link holds it.
    fn check_plan(&mut self, bodies: &RigidBodySet, multibodies: &MultibodyJointSet) -> bool {
        self.plan.multibodies.iter_mut().all(|driven| {
            let Some(multibody) = multibodies.get_multibody(driven.index) else {
                return false;
            };
            check_driven(driven, multibody, bodies)
        })
    }

    /// Records, after the joint paths were planned, which links carry a load only joint-space
    /// paths use (`world_space` unset): from the next step on the plan check reads those.
    pub(crate) fn plan_joint_space_loads(&mut self) {
        let mut on_a_link = vec![false; self.loads.len()];
        for driven in self.plan.multibodies.iter_mut().filter(|d| !d.free) {
            for planned in &mut driven.links {
                let slot = self
                    .loads
                    .iter()
                    .position(|l| !l.world_space && l.body == Some(planned.body));
                planned.joint_space_load = slot.is_some();
                planned.driven = false;
                if let Some(slot) = slot {
                    on_a_link[slot] = true;
                    planned.driven = self.plan.links.get(slot).copied().flatten().is_some();
                }
            }
        }
        for (load, on_a_link) in self.loads.iter_mut().zip(on_a_link) {
            // A joint-space path only uses links of driven multibodies; should a load be on none,
            // `read_bodies` reads it.
            load.world_space |= !on_a_link;
        }
        for driven in &mut self.plan.multibodies {
            let loads = driven.loads.iter().map(|planned| &self.loads[planned.slot]);
            driven.joint_space_only = loads.clone().all(|l| !l.world_space);
            // This step's (the loads were read in full for the new plan).
            driven.asleep = loads.clone().any(|l| !l.world_space && l.sleeping);
        }
        self.plan.only_joint_space_loads = self.loads.iter().all(|l| !l.world_space);
    }

    /// The path of a muscle's points `(load slot, point in the body's frame)` in joint space, if
    /// all of them lie on links of one multibody the joint channel drives and every segment lies
    /// on one link or spans one revolute joint (see [`crate::joint_path`]).
    pub(crate) fn joint_path(
        &self,
        multibodies: &MultibodyJointSet,
        points: impl Iterator<Item = (usize, Vector)> + Clone,
    ) -> Option<JointPath> {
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
        let driven = self
            .plan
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
        multibodies.get_multibody(self.plan.multibodies.get(driven)?.index)
    }

    /// The plan's multibody if it drives exactly one, with a fixed root (the usual case): the
    /// step then looks it up once, for the plan check ([`Self::prepare_driving`]), its
    /// joint-space paths ([`DrivenMultibodies::One`]) and its write ([`Self::write_driving`]).
    #[inline]
    pub(crate) fn only_driven_multibody(&self) -> Option<MultibodyIndex> {
        self.plan.single
    }

    /// Adds a joint-space path's generalized forces at `tension` (N) to this step's sums.
    #[inline]
    /// `step_stiffness` (N/m) is the tension's slope in the path length over the step (see
    /// [`crate::hill::HillStep::step_tension_with_slope`]), zero for an explicit muscle.
    pub(crate) fn add_joint_path_tension(
        &mut self,
        path: &JointPath,
        tension: Real,
        step_stiffness: Real,
    ) {
        if let Some(driven) = self.plan.multibodies.get_mut(path.driven) {
            path.add_generalized_forces(tension, &mut driven.tau);
            if self.coupling == Coupling::Implicit {
                path.add_step_stiffness(tension, step_stiffness, &mut driven.stiffness);
            }
        }
    }

    /// Writes the generalized forces through the plan (which `prepare` checked this step).
    /// Returns `false` if the world does not match the plan after all (what does not match is
    /// skipped, never written).
    fn drive_joints(
        &mut self,
        bodies: &mut RigidBodySet,
        multibodies: &mut MultibodyJointSet,
    ) -> bool {
        let mut matched = true;
        for driven in &mut self.plan.multibodies {
            let Some(multibody) = multibodies.get_multibody_mut(driven.index) else {
                matched = false;
                continue;
            };
            if driven.free {
                // A free-floating multibody: its links take body forces.
                for planned in &driven.loads {
                    self.loads[planned.slot].link = None;
                }
                continue;
            }
            matched &=
                drive_multibody(driven, multibody, &mut self.loads, &mut self.joints, bodies);
        }
        matched
    }

    /// Compiles the plan from the loads' links and the world; joints no muscle drives any more
    /// get the user's spring back.
    fn rebuild_plan(&mut self, bodies: &RigidBodySet, multibodies: &mut MultibodyJointSet) {
        self.plan.built = true;
        self.plan.single = None;
        // Until `plan_joint_space_loads` says otherwise.
        self.plan.only_joint_space_loads = false;
        self.plan.bodies_idle = false;
        self.plan.links.clear();
        self.plan.links.extend(self.loads.iter().map(|l| l.link));
        self.plan.multibodies.clear();
        for slot in 0..self.loads.len() {
            let Some(link) = self.loads[slot].link else {
                continue;
            };
            let position = self
                .plan
                .multibodies
                .iter()
                .position(|d| d.index == link.multibody);
            let driven = match position {
                Some(i) => &mut self.plan.multibodies[i],
                None => {
                    let Some(multibody) = multibodies.get_multibody(link.multibody) else {
                        // No such multibody (`read_bodies` saw one): the body channel carries it,
                        // and the plan is made again next step (its link differs from the load's).
                        self.loads[slot].link = None;
                        self.plan.links[slot] = None;
                        continue;
                    };
                    let mut dofs = Vec::new();
                    let mut links = Vec::new();
                    for (link_id, mb_link) in multibody.links().enumerate() {
                        let locked_axes = mb_link.joint.data.locked_axes.bits();
                        links.push(PlannedLink {
                            body: mb_link.rigid_body_handle(),
                            locked_axes,
                            parent: mb_link.parent_id(),
                            joint_space_load: false,
                            driven: false,
                        });
                        let mut dof = mb_link.assembly_id();
                        for axis in 0..SPATIAL_DIM {
                            if (locked_axes >> axis) & 1 != 0 {
                                continue;
                            }
                            dofs.push(DrivenDof {
                                link_id,
                                body: mb_link.rigid_body_handle(),
                                axis,
                                dof,
                                joint: None,
                            });
                            dof += 1;
                        }
                    }
                    self.plan.multibodies.push(DrivenMultibody {
                        index: link.multibody,
                        free: !root_stays_put(multibody, bodies),
                        ndofs: multibody.ndofs(),
                        links,
                        loads: Vec::new(),
                        dofs,
                        joint_space_only: false,
                        asleep: false,
                        tau: Vec::new(),
                        stiffness: Vec::new(),
                        tau_taken: false,
                    });
                    self.plan.multibodies.last_mut().expect("just pushed")
                }
            };
            let Some(columns) = multibodies
                .get_multibody(link.multibody)
                .and_then(|multibody| multibody.link(link.id))
                .map(|mb_link| mb_link.assembly_id() + mb_link.joint().ndofs())
            else {
                // No such link (`read_bodies` saw one): as for a missing multibody.
                self.loads[slot].link = None;
                self.plan.links[slot] = None;
                continue;
            };
            driven.loads.push(DrivenLoad {
                slot,
                link_id: link.id,
                columns,
            });
        }
        // Joints outside the plan (or on a free-floating multibody): give them back the user's
        // spring, then forget them.
        let driven_dofs = || {
            self.plan
                .multibodies
                .iter()
                .filter(|d| !d.free)
                .flat_map(|d| d.dofs.iter())
        };
        let kept: Vec<bool> = self
            .joints
            .iter()
            .map(|j| driven_dofs().any(|d| d.body == j.body && d.axis == j.axis))
            .collect();
        for (joint, _) in self.joints.iter().zip(&kept).filter(|(_, &k)| !k) {
            let Some(link_id) = multibodies.rigid_body_link(joint.body).copied() else {
                continue;
            };
            let Some(multibody) = multibodies.get_multibody_mut(link_id.multibody) else {
                continue;
            };
            let Some(link) = multibody.link_mut(link_id.id) else {
                continue;
            };
            if link.joint.spring(joint.axis) == joint.written_spring {
                let (stiffness, rest) = joint.user_spring;
                link.joint.set_spring(joint.axis, stiffness, rest);
            }
        }
        let mut kept = kept.into_iter();
        self.joints.retain(|_| kept.next().unwrap_or(false));
        for driven in self.plan.multibodies.iter_mut().filter(|d| !d.free) {
            for planned in &mut driven.dofs {
                planned.joint = self
                    .joints
                    .iter()
                    .position(|j| j.body == planned.body && j.axis == planned.axis);
            }
        }
        self.plan.single = match self.plan.multibodies.as_slice() {
            [driven] if !driven.free && self.channel == ForceChannel::Automatic => {
                Some(driven.index)
            }
            _ => None,
        };
    }

    fn write_bodies(&mut self, bodies: &mut RigidBodySet) -> bool {
        if self.plan.bodies_idle {
            return false;
        }
        let mut any_dropped = false;
        let mut any_written = false;
        for load in &mut self.loads {
            let Some(handle) = load.body else { continue };
            if load.present && !load.dynamic {
                // Forces on fixed or kinematic bodies do nothing: never touch them.
                continue;
            }
            let through_joint = load.link.is_some();
            if through_joint && !load.has_written {
                // The joint channel carries this body's load and the body holds nothing of ours.
                if !load.referenced {
                    load.body = None;
                    any_dropped = true;
                }
                continue;
            }
            any_written = true;
            // What the body should hold of ours: nothing if the joint channel carries it.
            let (force, torque) = if through_joint || !load.referenced {
                (Vector::ZERO, 0.0)
            } else {
                load.muscle_load()
            };
            // Nothing to change (same muscle force, the user left the body's force alone): do not
            // touch the body. Rapier's mutable access marks a body modified, which costs an
            // allocation and a rebuild of cached solver data in the next physics step.
            let unchanged = load.has_written
                && load.referenced
                && !through_joint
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
            let current_force = body.user_force();
            let current_torque = body.user_torque();
            load.user_force = users_part(
                current_force,
                load.has_written
                    .then_some((load.written_force, load.applied_force)),
                load.user_force,
                Vector::ZERO,
            );
            load.user_torque = users_part(
                current_torque,
                load.has_written
                    .then_some((load.written_torque, load.applied_torque)),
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
            load.has_written = !through_joint;
            if !load.referenced {
                load.body = None;
                any_dropped = true;
            }
        }
        self.plan.bodies_idle = self.plan.only_joint_space_loads && !any_written && !any_dropped;
        if any_dropped {
            self.loads.retain(|l| l.body.is_some());
        }
        any_dropped
    }
}

/// [`Actuation::check_plan`] for one driven multibody, `multibody` its multibody in the world.
#[inline(always)]
fn check_driven(
    driven: &mut DrivenMultibody,
    multibody: &Multibody,
    bodies: &RigidBodySet,
) -> bool {
    if multibody.ndofs() != driven.ndofs || multibody.num_links() != driven.links.len() {
        return false;
    }
    if driven.free {
        return !root_stays_put(multibody, bodies);
    }
    let asleep = &mut driven.asleep;
    *asleep = false;
    // A loop, not `all` with a closure: with two callers LLVM kept the closure's fold out of line.
    for (link, planned) in multibody.links().zip(&driven.links) {
        if link.rigid_body_handle() != planned.body
            || link.joint.data.locked_axes.bits() != planned.locked_axes
            || link.parent_id() != planned.parent
        {
            return false;
        }
        let is_root = planned.parent.is_none();
        if !is_root && !planned.joint_space_load {
            continue;
        }
        let Some(body) = bodies.get(planned.body) else {
            return false;
        };
        // A link is driven while its body is dynamic, and the root, never driven, must stay put
        // (see `root_stays_put`; that its joint has no degree of freedom was checked when the
        // plan was made, and its locked axes, which decide that, are checked above): else a new
        // plan. The presence, type and link of a load only joint-space paths use are then still
        // what the plan was made from (`read_loads` set them).
        if body.is_dynamic() != planned.driven {
            return false;
        }
        // As `drive_multibody` counts it: over the driven links (not the root).
        *asleep |= body.is_sleeping() && !is_root;
    }
    true
}

/// Zeroes a driven multibody's generalized forces for a new step (sized for its degrees of
/// freedom), unless the last step's write took them all out.
#[inline]
fn clear_tau(driven: &mut DrivenMultibody) {
    if driven.tau.len() != driven.ndofs || !driven.tau_taken {
        driven.tau.clear();
        driven.tau.resize(driven.ndofs, 0.0);
    }
    driven.stiffness.clear();
    driven.stiffness.resize(driven.ndofs, 0.0);
    driven.tau_taken = false;
}

/// [`Actuation::drive_joints`] for one driven multibody with a fixed root, `multibody` its
/// multibody in the world. Returns `false` if the world does not match the plan after all.
#[inline(always)]
fn drive_multibody(
    driven: &mut DrivenMultibody,
    multibody: &mut Multibody,
    loads: &mut [BodyLoad],
    joints: &mut Vec<JointLoad>,
    bodies: &mut RigidBodySet,
) -> bool {
    let mut matched = true;
    // tau = the joint-space paths' part + sum over the links of J^T (force, torque about
    // the centre of mass).
    let ndofs = driven.ndofs;
    // `prepare` sized it; a mismatch would only drop terms, never misplace them.
    let generalized = &mut driven.tau[..];
    let mut asleep = driven.asleep;
    let world_space_loads = if driven.joint_space_only {
        &[][..]
    } else {
        &driven.loads[..]
    };
    for planned in world_space_loads {
        let load = &loads[planned.slot];
        // A load only joint-space paths use is in `driven.asleep` (its own flag is the plan's).
        asleep |= load.sleeping && load.world_space;
        if load.force == Vector::ZERO && load.torque == 0.0 {
            // No world-space path pulls on it (joint-space paths are already in `tau`).
            continue;
        }
        let (force, torque) = load.muscle_load();
        // Column-major 3 x ndofs: each column is one DoF's (vx, vy, w).
        let jacobian = multibody.body_jacobian(planned.link_id).as_slice();
        if jacobian.len() != 3 * ndofs || planned.columns > ndofs {
            matched = false;
            continue;
        }
        let jacobian = &jacobian[..3 * planned.columns];
        for (tau, column) in generalized.iter_mut().zip(jacobian.chunks_exact(3)) {
            *tau += column[0] * force.x + column[1] * force.y + column[2] * torque;
        }
    }
    let mut changed = false;
    // Each entry of `tau` is one degree of freedom's (the plan has one per entry).
    let mut all_taken = driven.dofs.len() == driven.tau.len();
    for planned in &mut driven.dofs {
        // The solver takes only a restoring stiffness: a destabilising part of the linearisation
        // stays explicit.
        let stiffness = driven
            .stiffness
            .get(planned.dof)
            .map_or(0.0, |k| k.max(0.0));
        let Some(link) = multibody.link_mut(planned.link_id) else {
            matched = false;
            all_taken = false;
            continue;
        };
        // Taken out, so that the next step starts from zero (see `tau_taken`).
        let tau = driven.tau.get_mut(planned.dof).map_or(0.0, std::mem::take);
        let slot = match planned.joint {
            Some(slot) => slot,
            None if tau == 0.0 && stiffness == 0.0 => continue,
            None => {
                let spring = link.joint.spring(planned.axis);
                joints.push(JointLoad {
                    body: planned.body,
                    axis: planned.axis,
                    applied: 0.0,
                    user_spring: spring,
                    written_spring: spring,
                    written_tau: no_input(),
                    written_coordinate: no_input(),
                    written_stiffness: no_input(),
                });
                *planned.joint.insert(joints.len() - 1)
            }
        };
        let joint = &mut joints[slot];
        changed |= tau != joint.applied;
        write_spring(&mut link.joint, joint, tau, stiffness);
    }
    driven.tau_taken = all_taken;
    if asleep && changed {
        // Rapier does not wake a body for a spring change: wake the multibody's links.
        for planned in &driven.loads {
            if let Some(body) = loads[planned.slot].body.and_then(|h| bodies.get_mut(h)) {
                body.wake_up(true);
            }
        }
    }
    matched
}

/// `true` if the multibody's root neither is dynamic nor has degrees of freedom of its own: the
/// generalized forces of its joints then describe every effect of a force on its links.
fn root_stays_put(multibody: &Multibody, bodies: &RigidBodySet) -> bool {
    let root = multibody.root();
    root.joint().ndofs() == 0
        && bodies
            .get(root.rigid_body_handle())
            .is_some_and(|b| !b.is_dynamic())
}

/// Writes the spring that carries the muscles' force law for the coming step,
/// `tau - stiffness (q' - q)` with `q` the coordinate now (N m, N m/rad), on `joint.axis`, on
/// top of the user's own spring.
#[inline(always)]
fn write_spring(
    target: &mut crate::rapier::dynamics::MultibodyJoint,
    joint: &mut JointLoad,
    tau: Real,
    muscle_stiffness: Real,
) {
    let axis = joint.axis;
    let current = target.spring(axis);
    let q = target.coords()[axis];
    if current == joint.written_spring
        && tau == joint.written_tau
        && q == joint.written_coordinate
        && muscle_stiffness == joint.written_stiffness
    {
        // The joint holds what the last write left, so the user's spring is what it was then,
        // and the other inputs are the same: the write would be the same, bit for bit (a
        // resting arm's usually is).
        return;
    }
    if current != joint.written_spring {
        // The user set a spring (or cleared it) since our last write: it is theirs.
        joint.user_spring = current;
    }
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
    joint.written_tau = tau;
    joint.written_coordinate = q;
    joint.written_stiffness = muscle_stiffness;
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
