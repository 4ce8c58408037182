//! Hill-type muscles for Bevy games on bevy_rapier2d: [`MusclePlugin`] keeps a
//! [`rapier_muscles`] muscle set in step with the ECS.
//!
//! A muscle is an entity with a [`Muscle`] component that names the body entities its path runs
//! through and the local points on them; set its [`MuscleActivation`], read its
//! [`MuscleTension`] and [`MuscleSpindle`]. The muscles drive revolute impulse joints through
//! their motors, multibody joints through their springs, and other bodies through user forces,
//! as the core does (`rapier_muscles::actuation`).
//!
//! - [`spawn_arm`] spawns the arm a core `ArmBuilder` makes (bodies, colliders, joints,
//!   muscles) as entities; [`ArmGoals`] holds it at goals with the core's `GoalController`.
//! - [`RapierMuscles`] lends bevy_rapier's sets to the core's calls that take a `PhysicsWorld`
//!   (the arm model, the controller, the analysis), for systems of your own.
//! - The feature `gizmos` draws the muscles, coloured by tension (the system `draw_muscles`).
//!
//! # System order
//! In Rapier's schedule (`PostUpdate` unless [`MusclePlugin::in_schedule`] says otherwise):
//! `PhysicsSet::SyncBackend` (bevy_rapier writes the components into Rapier) ->
//! [`MuscleSystems`] (sync, control, step, write back) -> `PhysicsSet::StepSimulation`. The muscles step
//! once a frame in every [`TimestepMode`]; their motors, springs and forces hold over all of the
//! frame's pipeline steps (substeps, or the interpolated mode catching up), so they step over the
//! frame's whole time ([`timestep::FrameSteps::muscle_step`]).
//!
//! # Living with bevy_rapier's sync
//! The muscles write into Rapier's sets after bevy_rapier's sync, so that sync never undoes
//! them. A changed `ExternalForce` makes bevy_rapier reset the body's force before adding its
//! own: the plugin tells the set, which keeps your force and adds the muscles'. A changed
//! `ImpulseJoint` component rewrites the joint, motor included: the plugin tells the set, which
//! drives it again in the same frame (unless the component holds a motor of its own).
//!
//! One Rapier context (the default one) is supported.
//!
//! [`TimestepMode`]: bevy_rapier2d::plugin::TimestepMode

// The README's example compiles and runs as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

mod arm;
mod components;
#[cfg(feature = "gizmos")]
mod gizmos;
mod goals;
mod rapier_world;
mod systems;
pub mod timestep;
mod world;

pub use arm::{spawn_arm, EntityArm};
pub use components::{
    Muscle, MuscleActivation, MuscleFault, MuscleSpindle, MuscleTension, RapierMuscleHandle,
    RejectedMuscle,
};
#[cfg(feature = "gizmos")]
pub use gizmos::{draw_muscles, muscle_strips};
pub use goals::{drive_goals, ArmGoals, GoalError};
pub use rapier_muscles;
pub use rapier_world::RapierMuscles;
pub use systems::{step_muscles, sync_muscles, write_back};
pub use world::MuscleWorld;

use bevy::app::{App, Plugin, PostUpdate};
use bevy::ecs::intern::Interned;
use bevy::ecs::schedule::{IntoScheduleConfigs, ScheduleLabel, SystemSet};
use bevy_rapier2d::plugin::PhysicsSet;
use rapier_muscles::muscle::MissingBodyPolicy;

/// The plugin's systems, in this order, between bevy_rapier's `SyncBackend` and
/// `StepSimulation`.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MuscleSystems {
    /// The muscle entities into the core set ([`sync_muscles`]).
    Sync,
    /// Controllers that set activations: [`drive_goals`], and yours (through
    /// [`RapierMuscles`] or the [`MuscleActivation`] components, which are read at the next
    /// frame's sync).
    Control,
    /// The core's muscle step ([`step_muscles`]).
    Step,
    /// Tensions, spindles and activations into the components ([`write_back`]).
    WriteBack,
}

/// Adds [`MuscleWorld`] and the muscle systems. Add it beside `RapierPhysicsPlugin`, in the
/// same schedule.
pub struct MusclePlugin {
    schedule: Interned<dyn ScheduleLabel>,
    policy: MissingBodyPolicy,
}

impl Default for MusclePlugin {
    fn default() -> Self {
        Self {
            schedule: PostUpdate.intern(),
            policy: MissingBodyPolicy::Remove,
        }
    }
}

impl MusclePlugin {
    /// Runs the muscles in `schedule`: the one `RapierPhysicsPlugin` runs in.
    pub fn in_schedule(mut self, schedule: impl ScheduleLabel) -> Self {
        self.schedule = schedule.intern();
        self
    }

    /// What happens to a muscle whose body is despawned: `Remove` (the default) despawns the
    /// muscle entity; `Skip` and `Error` keep it, with tension 0 and a [`MuscleFault`].
    pub fn missing_body_policy(mut self, policy: MissingBodyPolicy) -> Self {
        self.policy = policy;
        self
    }
}

impl Plugin for MusclePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(MuscleWorld::new(self.policy));
        app.configure_sets(
            self.schedule,
            (
                MuscleSystems::Sync,
                MuscleSystems::Control,
                MuscleSystems::Step,
                MuscleSystems::WriteBack,
            )
                .chain()
                .after(PhysicsSet::SyncBackend)
                .before(PhysicsSet::StepSimulation),
        );
        app.add_systems(
            self.schedule,
            (
                sync_muscles.in_set(MuscleSystems::Sync),
                drive_goals.in_set(MuscleSystems::Control),
                step_muscles.in_set(MuscleSystems::Step),
                write_back.in_set(MuscleSystems::WriteBack),
            ),
        );
        // Drawn where Bevy's GizmoPlugin is (not in a headless app).
        #[cfg(feature = "gizmos")]
        app.add_systems(
            bevy::app::Update,
            draw_muscles.run_if(
                bevy::ecs::schedule::common_conditions::resource_exists::<
                    bevy::gizmos::config::GizmoConfigStore,
                >,
            ),
        );
    }
}
