//! Muscles drawn with gizmos (feature `gizmos`): each path a line strip, blue when slack to red
//! at the strongest muscle's tension.

use crate::world::MuscleWorld;
use bevy::prelude::*;
use bevy_rapier2d::prelude::*;
use rapier_muscles::muscle::MuscleSet;
use rapier_muscles::rapier::dynamics::RigidBodySet;

/// Draws every muscle of the default context's set along its path; runs in `Update` once the
/// plugin is built with the feature `gizmos` (add Bevy's `GizmoPlugin`, part of
/// `DefaultPlugins`).
pub fn draw_muscles(
    mut gizmos: Gizmos,
    world: Res<MuscleWorld>,
    context: Query<&RapierRigidBodySet, With<DefaultRapierContext>>,
    mut points: Local<Vec<Vec2>>,
) {
    let Ok(bodies) = context.single() else {
        return;
    };
    muscle_strips(
        world.muscles(),
        &bodies.bodies,
        &mut points,
        |strip, colour| {
            gizmos.linestrip_2d(strip.iter().copied(), colour);
        },
    );
}

/// Calls `draw` with each muscle's path in world points (m) and its colour: the share of the
/// strongest tension, from blue (slack) to red. Muscles on a body that is gone are left out.
pub fn muscle_strips(
    muscles: &MuscleSet,
    bodies: &RigidBodySet,
    points: &mut Vec<Vec2>,
    mut draw: impl FnMut(&[Vec2], Color),
) {
    let peak = muscles.iter().map(|(_, m)| m.tension()).fold(0.0, f32::max);
    for (_, muscle) in muscles.iter() {
        points.clear();
        for attachment in muscle.attachments() {
            let Some(body) = bodies.get(attachment.body) else {
                break;
            };
            let point = body.position().transform_point(attachment.local_point);
            points.push(Vec2::new(point.x, point.y));
        }
        if points.len() < muscle.attachments().len() {
            continue;
        }
        let share = if peak > 0.0 {
            muscle.tension() / peak
        } else {
            0.0
        };
        draw(points, Color::srgb(share, 0.2, 1.0 - share));
    }
}
