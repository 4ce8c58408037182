//! [`MuscleWorld`]: the core's muscle set behind the muscle entities, and the map between them.

use bevy::platform::collections::HashMap;
use bevy::prelude::*;
use rapier_muscles::error::MuscleError;
use rapier_muscles::muscle::{MissingBodyPolicy, MuscleHandle, MuscleSet};
use rapier_muscles::rapier::pipeline::PhysicsWorld;

/// The muscles of the default Rapier context: one core [`MuscleSet`], stepped by the plugin,
/// and which entity each of its muscles is.
#[derive(Resource)]
pub struct MuscleWorld {
    pub(crate) set: MuscleSet,
    pub(crate) handles: HashMap<Entity, MuscleHandle>,
    pub(crate) entities: HashMap<MuscleHandle, Entity>,
    pub(crate) last_error: Option<MuscleError>,
    /// The set was lent out mutably since the last write-back (a controller may have changed
    /// activations): the activation components are brought up to date then.
    pub(crate) lent: bool,
    /// An empty world that bevy_rapier's sets are lent to for the core's world calls.
    pub(crate) scratch: PhysicsWorld,
}

impl MuscleWorld {
    pub(crate) fn new(policy: MissingBodyPolicy) -> Self {
        let mut set = MuscleSet::new();
        set.set_missing_body_policy(policy);
        Self {
            set,
            handles: HashMap::default(),
            entities: HashMap::default(),
            last_error: None,
            lent: false,
            scratch: PhysicsWorld::new(),
        }
    }

    /// The core muscle set (tensions, paths, moment arms, the force channel).
    pub fn muscles(&self) -> &MuscleSet {
        &self.set
    }

    /// The core muscle set, to change its coupling or force channel. Add and remove muscles
    /// through their entities: the plugin owns the set's membership.
    pub fn muscles_mut(&mut self) -> &mut MuscleSet {
        self.lent = true;
        &mut self.set
    }

    /// The core handle of the muscle on `entity`, once it is built.
    pub fn handle(&self, entity: Entity) -> Option<MuscleHandle> {
        self.handles.get(&entity).copied()
    }

    /// The entity of a core muscle.
    pub fn entity(&self, handle: MuscleHandle) -> Option<Entity> {
        self.entities.get(&handle).copied()
    }

    /// The error of the last muscle step other than missing bodies (which the muscles' own
    /// [`crate::MuscleFault`] components report), if it failed.
    pub fn last_error(&self) -> Option<&MuscleError> {
        self.last_error.as_ref()
    }

    pub(crate) fn insert(&mut self, entity: Entity, handle: MuscleHandle) {
        self.handles.insert(entity, handle);
        self.entities.insert(handle, entity);
    }

    /// Forgets `entity`'s muscle and removes it from the set, if it is there.
    pub(crate) fn remove(&mut self, entity: Entity) {
        if let Some(handle) = self.handles.remove(&entity) {
            self.entities.remove(&handle);
            self.set.remove(handle);
        }
    }
}
