//! The bodies the muscles attach to: what is read from each every step, and the writer of the
//! body channel, which replaces the set's part of a body's user force and keeps the user's.

use crate::math::{all_finite, Real, Vector};
use crate::path::{self, MovingFrame};
use crate::rapier::dynamics::{
    MultibodyJointSet, MultibodyLinkId, RigidBody, RigidBodyHandle, RigidBodySet,
};
use serde::{Deserialize, Serialize};

/// The largest change of a joint's rest angle (a motor's or a spring's), rad, that leaves a
/// sleeping arm held at rest asleep: what the tensions still settle by once Rapier finds the
/// bodies at rest.
pub(super) const SLEEPING_REST_TOLERANCE_RAD: Real = 1e-5;

/// How a body sleeps, as the writers of its joints see it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Sleep {
    Awake,
    /// Asleep: any change of its muscles' forces wakes it.
    Asleep,
    /// Asleep and held at rest: only a change that moves a rest wakes it.
    AtRest,
}

/// One body the muscles attach to: what the step read of it, what the muscles add to it, and
/// what the set wrote into it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(super) struct BodyLoad {
    pub(super) body: Option<RigidBodyHandle>,
    /// What this step read of the body.
    #[serde(skip)]
    pub(super) now: BodyNow,
    /// Muscle force accumulated this step, N.
    pub(super) force: Vector,
    /// Muscle torque about the body's centre of mass accumulated this step, N m.
    pub(super) torque: Real,
    /// The body channel's last write, and the user's part of the body's user force.
    #[serde(flatten)]
    pub(super) written: WrittenLoad,
    /// Still referenced by a muscle; unreferenced loads are retracted once, then dropped.
    pub(super) referenced: bool,
    /// A muscle evaluated in world space attaches to it: its pose and motion are read.
    #[serde(skip)]
    pub(super) world_space: bool,
    /// Held at rest by its owner ([`crate::muscle::MuscleSet::set_at_rest`]): while it sleeps,
    /// the muscles wake it only for a change that would move a joint's rest by more than
    /// [`SLEEPING_REST_TOLERANCE_RAD`] (otherwise for any change).
    #[serde(default)]
    pub(super) at_rest: bool,
    /// The body's linear (m/s) and angular (rad/s) velocity at the last step it was awake:
    /// what Rapier zeroes when it puts the body to sleep.
    #[serde(skip)]
    pub(super) awake_velocity: (Vector, Real),
}

/// What a step read of a body.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct BodyNow {
    /// The body exists.
    pub(super) present: bool,
    /// The body is dynamic (forces act on it).
    pub(super) dynamic: bool,
    /// The body sleeps.
    pub(super) sleeping: bool,
    /// The body slept at the last step and is awake now: the step gives it back its
    /// `awake_velocity` on top of what woke it.
    pub(super) woke: bool,
    /// The body's additional solver iterations (Rapier's extra substeps for it).
    pub(super) extra_substeps: usize,
    /// The body's pose and motion (read for loads a world-space path uses).
    pub(super) frame: MovingFrame,
    /// The world position of the body's centre of mass, m.
    pub(super) center_of_mass: Vector,
    /// The body's multibody link, if the joint channel may carry its load.
    pub(super) link: Option<MultibodyLinkId>,
    /// The joint plan carries its load (a link of a driven multibody).
    pub(super) carried: bool,
}

/// What the body channel last wrote into a body's user force and torque, and the user's part.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(super) struct WrittenLoad {
    /// The muscle force and torque written at the last write.
    pub(super) applied_force: Vector,
    pub(super) applied_torque: Real,
    /// The user's own force and torque on the body, as last seen.
    pub(super) user_force: Vector,
    pub(super) user_torque: Real,
    /// The body's total user force and torque right after the last write (to detect changes by
    /// the user).
    pub(super) written_force: Vector,
    pub(super) written_torque: Real,
    /// The body holds a contribution of the set.
    pub(super) has_written: bool,
}

impl BodyLoad {
    pub(super) fn new(body: RigidBodyHandle) -> Self {
        Self {
            body: Some(body),
            world_space: true,
            ..Self::default()
        }
    }

    /// This step's muscle force and torque, or none if they are not finite (e.g. a body pose
    /// set to NaN): nothing non-finite is ever written into the world.
    pub(super) fn muscle_load(&self) -> (Vector, Real) {
        if all_finite([self.force.x, self.force.y, self.torque]) {
            (self.force, self.torque)
        } else {
            (Vector::ZERO, 0.0)
        }
    }

    /// Reads the body for this step (its pose and motion only if a world-space path uses it)
    /// and clears the sums.
    #[inline(always)]
    pub(super) fn read(
        &mut self,
        bodies: &RigidBodySet,
        multibodies: &MultibodyJointSet,
        joints: bool,
    ) {
        self.force = Vector::ZERO;
        self.torque = 0.0;
        self.now.present = false;
        self.now.link = None;
        self.now.carried = false;
        let Some(handle) = self.body else { return };
        let Some(body) = bodies.get(handle) else {
            return;
        };
        let link = (!body.is_fixed())
            .then(|| multibodies.rigid_body_link(handle))
            .flatten()
            .copied();
        self.now.present = true;
        self.now.dynamic = body.is_dynamic();
        let slept = self.now.sleeping;
        self.now.sleeping = body.is_sleeping();
        self.now.woke = slept && !self.now.sleeping && link.is_none();
        if !self.now.sleeping {
            let (linear, angular) = self.awake_velocity;
            self.awake_velocity = if self.now.woke {
                (body.linvel() + linear, body.angvel() + angular)
            } else {
                (body.linvel(), body.angvel())
            };
        }
        self.now.extra_substeps = body.additional_solver_iterations();
        if self.world_space {
            let multibody = link.and_then(|l| multibodies.get_multibody(l.multibody));
            let twist = path::body_twist_in(body, multibody.zip(link.map(|l| l.id)));
            self.now.center_of_mass = twist.center_of_mass;
            self.now.frame = MovingFrame::new(body.position(), &twist);
        }
        if joints && self.now.dynamic && self.referenced {
            // A link of a multibody that is gone is left out of the plan (body channel).
            self.now.link = link;
        }
    }
}

/// Writes the body channel: each load's muscle force (none if the joint channel carries it) in
/// place of the set's last one. Returns `true` if loads were dropped (bodies gone, or no muscle
/// uses them any more).
#[inline]
pub(super) fn write_loads(loads: &mut Vec<BodyLoad>, bodies: &mut RigidBodySet) -> bool {
    let mut any_dropped = false;
    for load in loads.iter_mut() {
        let Some(handle) = load.body else { continue };
        if load.now.woke && load.now.dynamic {
            // Rapier zeroed the body's velocity when it fell asleep; at rest on impulse joints
            // the solver's velocities are not zero, so starting from zero would jolt the arm.
            if let Some(body) = bodies.get_mut(handle) {
                let (linear, angular) = load.awake_velocity;
                body.set_linvel(linear, false);
                body.set_angvel(angular, false);
            }
        }
        if load.now.present && !load.now.dynamic {
            // Forces on fixed or kinematic bodies do nothing: never touch them.
            continue;
        }
        if load.now.carried && !load.written.has_written {
            // The joint channel carries this body's load and the body holds nothing of ours.
            if !load.referenced {
                load.body = None;
                any_dropped = true;
            }
            continue;
        }
        // What the body should hold of ours: nothing if the joint channel carries it.
        let (force, torque) = if load.now.carried || !load.referenced {
            (Vector::ZERO, 0.0)
        } else {
            load.muscle_load()
        };
        // Nothing of ours on the body before or after (e.g. its muscles drive impulse motors):
        // whatever the user's forces are, there is nothing to write.
        let zero = force == Vector::ZERO && torque == 0.0;
        let none_before =
            load.written.applied_force == Vector::ZERO && load.written.applied_torque == 0.0;
        if zero && none_before && load.referenced && load.now.present {
            continue;
        }
        // Nothing to change (same muscle force, the user left the body's force alone): do not
        // touch the body. Rapier's mutable access marks a body modified, and the next physics
        // step rebuilds its cached solver data.
        let unchanged = load.written.has_written
            && load.referenced
            && !load.now.carried
            && force == load.written.applied_force
            && torque == load.written.applied_torque
            && bodies.get(handle).is_some_and(|b| {
                b.user_force() == load.written.written_force
                    && b.user_torque() == load.written.written_torque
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
        loads.retain(|l| l.body.is_some());
    }
    any_dropped
}

/// Replaces the set's part of `body`'s user force and torque with `force` and `torque`, keeping
/// the user's part.
pub(super) fn write_body(load: &mut BodyLoad, body: &mut RigidBody, force: Vector, torque: Real) {
    let last_write = load.written.has_written;
    load.written.user_force = users_part(
        body.user_force(),
        last_write.then_some((load.written.written_force, load.written.applied_force)),
        load.written.user_force,
        Vector::ZERO,
    );
    load.written.user_torque = users_part(
        body.user_torque(),
        last_write.then_some((load.written.written_torque, load.written.applied_torque)),
        load.written.user_torque,
        0.0,
    );
    let changed = force != load.written.applied_force || torque != load.written.applied_torque;
    body.reset_forces(false);
    body.reset_torques(false);
    body.add_force(load.written.user_force + force, changed);
    body.add_torque(load.written.user_torque + torque, changed);
    load.written.applied_force = force;
    load.written.applied_torque = torque;
    load.written.written_force = body.user_force();
    load.written.written_torque = body.user_torque();
    // Once retracted for the joint channel the body is the user's alone again.
    load.written.has_written = !load.now.carried;
}

/// The user's own part of a body's user force (or torque), given what the body holds now.
///
/// `last_write` is `(value right after our last write, our contribution in it)`. Unchanged since
/// our write: the user's part is what it was (exactly). Cleared to zero: the user reset it.
/// Otherwise the user added to it: their part is what is there minus our contribution.
pub(super) fn users_part<T>(
    current: T,
    last_write: Option<(T, T)>,
    previous_users_part: T,
    zero: T,
) -> T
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
