//! Three two-link arms of entities on impulse joints (how Rapier ragdolls are built), muscles
//! 300x the paper's, gravity, a ground: each holds its pose through `ArmGoals`, its muscles drawn
//! from blue (slack) to red (the strongest). Drag a limb with the left mouse button.
//!
//! `cargo run --release --manifest-path bevy/Cargo.toml --features demo --example ragdoll`
//!
//! With `RAPIER_MUSCLES_SCREENSHOT=file.png` it saves a screenshot after 3 s and exits.

use bevy::prelude::*;
use bevy::render::view::screenshot::{save_to_disk, Screenshot};
use bevy::window::PrimaryWindow;
use bevy_rapier2d::prelude::*;
use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
use rapier_muscles::control::JointGoal;
use rapier_muscles::math::Vector;
use rapier_muscles_bevy::{spawn_arm, ArmGoals, MusclePlugin};

/// Pixels per metre of the view.
const ZOOM: f32 = 320.0;
/// How far apart the arms' shoulders are, m.
const SPACING: f32 = 1.2;

fn main() {
    App::new()
        .insert_resource(ClearColor(Color::srgb(0.97, 0.97, 1.0)))
        .add_plugins((
            DefaultPlugins,
            RapierPhysicsPlugin::<NoUserData>::default(),
            // The bodies' shapes; the muscles are drawn by the plugin's gizmos.
            RapierDebugRenderPlugin {
                mode: DebugRenderMode::COLLIDER_SHAPES,
                ..default()
            },
            MusclePlugin::default(),
        ))
        .add_systems(Startup, setup)
        .add_systems(Update, (drag_limb, screenshot_and_exit))
        .run();
}

fn setup(mut commands: Commands) {
    commands.spawn((
        Camera2d,
        Projection::from(OrthographicProjection {
            scale: 1.0 / ZOOM,
            ..OrthographicProjection::default_2d()
        }),
        Transform::from_xyz(SPACING + 0.4, -0.3, 0.0),
    ));
    commands.spawn((
        RigidBody::Fixed,
        Transform::from_xyz(SPACING, -1.2, 0.0),
        Collider::cuboid(4.0, 0.1),
    ));
    let mut spec = two_dof();
    for body in &mut spec.bodies {
        body.mass_kg = 0.96;
    }
    for i in 0..3 {
        let builder = ArmBuilder::new(spec.clone())
            .joint_kind(JointKind::Impulse)
            .strength(300.0)
            .origin(Vector::new(SPACING * i as f32, 0.0));
        let arm = spawn_arm(&mut commands, &builder).expect("the preset arm builds");
        for &body in &arm.bodies {
            commands
                .entity(body)
                .insert((Draggable, ExternalForce::default()));
        }
        // Shoulder and elbow: an angle (rad) and a stiffness (N m/rad) each.
        let offset = 0.3 * i as f32;
        let goals = vec![
            JointGoal::exact(0.1 + offset, -20.0),
            JointGoal::exact(-0.3 - offset, -16.0),
        ];
        commands.spawn(ArmGoals::new(arm, goals));
    }
}

/// A limb the mouse can pull.
#[derive(Component)]
struct Draggable;

/// The limb being dragged.
#[derive(Default)]
struct Dragged(Option<Entity>);

/// While the left button is down, a spring pulls the limb nearest to where it was pressed
/// towards the cursor (through `ExternalForce`, which the muscles keep beside their own).
fn drag_limb(
    buttons: Res<ButtonInput<MouseButton>>,
    windows: Query<&Window, With<PrimaryWindow>>,
    cameras: Query<(&Camera, &GlobalTransform)>,
    mut limbs: Query<(Entity, &GlobalTransform, &mut ExternalForce), With<Draggable>>,
    mut dragged: Local<Dragged>,
) {
    let cursor = windows
        .single()
        .ok()
        .and_then(|w| w.cursor_position())
        .zip(cameras.single().ok())
        .and_then(|(at, (camera, view))| camera.viewport_to_world_2d(view, at).ok());
    if buttons.just_released(MouseButton::Left) {
        if let Some((_, _, mut force)) = dragged.0.take().and_then(|e| limbs.get_mut(e).ok()) {
            *force = ExternalForce::default();
        }
    }
    let Some(cursor) = cursor else {
        return;
    };
    if buttons.just_pressed(MouseButton::Left) {
        let distance = |t: &GlobalTransform| t.translation().truncate().distance(cursor);
        dragged.0 = limbs
            .iter()
            .filter(|(_, t, _)| distance(t) < 0.4)
            .min_by(|a, b| distance(a.1).total_cmp(&distance(b.1)))
            .map(|(entity, _, _)| entity);
    }
    if let Some((_, transform, mut force)) = dragged.0.and_then(|e| limbs.get_mut(e).ok()) {
        // 40 N per metre of pull, on the limb's origin.
        force.force = 40.0 * (cursor - transform.translation().truncate());
    }
}

/// With `RAPIER_MUSCLES_SCREENSHOT` set: a screenshot after 3 s, then exit.
fn screenshot_and_exit(
    mut commands: Commands,
    time: Res<Time>,
    mut taken: Local<Option<f32>>,
    mut exit: MessageWriter<AppExit>,
) {
    let Ok(path) = std::env::var("RAPIER_MUSCLES_SCREENSHOT") else {
        return;
    };
    let now = time.elapsed_secs();
    match *taken {
        None if now > 3.0 => {
            commands
                .spawn(Screenshot::primary_window())
                .observe(save_to_disk(path));
            *taken = Some(now);
        }
        Some(at) if now > at + 1.0 => {
            exit.write(AppExit::Success);
        }
        _ => {}
    }
}
