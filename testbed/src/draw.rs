//! The demo's drawing over Rapier's bodies each frame: muscles, the predicted or wanted pose,
//! and the panel; with the time it takes.

use crate::ui::Panel;
use kiss3d::color::Color;
use kiss3d::glamx::Vec2;
use kiss3d::window::Window;
use rapier_muscles::math::Vector;
use rapier_muscles_testbed::overlay::{muscle_polylines, srgb_to_linear};
use rapier_muscles_testbed::{Drive, Scene, SceneKind};
use rapier_testbed2d::TestbedViewer;
use std::time::Instant;

/// Muscle line width, px.
const MUSCLE_WIDTH_PX: f32 = 3.0;
/// The ghost arm: the static solver's predicted rest (paper scenes) or the goal pose.
const GHOST_COLOUR: Color = Color::new(0.35, 0.1, 0.55, 0.35);
const GHOST_WIDTH_PX: f32 = 7.0;

/// The per-frame work of the demo and its timing.
#[derive(Default)]
pub struct Overlay {
    /// The last frame's drawing and panel, ms (the demo's own work, not Rapier's).
    pub last_ms: f64,
    /// The time between the last two frames, ms.
    pub frame_ms: f64,
    /// Over every frame so far: the demo's own work, summed and the largest, ms, and frames.
    pub total_ms: f64,
    pub largest_ms: f64,
    pub frames: usize,
    last_frame: Option<Instant>,
}

impl Overlay {
    /// Draws the scene's overlay and panel for the frame `render_frame` just began (call it
    /// before stepping, so the drawing shows the world Rapier's bodies are drawn at).
    pub fn frame(&mut self, viewer: &mut TestbedViewer, scene: &mut Scene, panel: &mut Panel) {
        let start = Instant::now();
        if let Some(last) = self.last_frame.replace(start) {
            self.frame_ms = (start - last).as_secs_f64() * 1e3;
        }
        let window = viewer.window_mut();
        draw_ghosts(window, scene);
        draw_muscles(window, scene);
        let timings = (self.frame_ms, self.last_ms);
        window.draw_ui(|ctx| panel.show(ctx, scene, timings));
        self.last_ms = start.elapsed().as_secs_f64() * 1e3;
        self.total_ms += self.last_ms;
        self.largest_ms = self.largest_ms.max(self.last_ms);
        self.frames += 1;
    }
}

fn point(p: Vector) -> Vec2 {
    Vec2::new(p.x, p.y)
}

fn draw_muscles(window: &mut Window, scene: &Scene) {
    for line in muscle_polylines(scene) {
        let [r, g, b] = line.colour.map(srgb_to_linear);
        let colour = Color::new(r, g, b, 1.0);
        for pair in line.points.windows(2) {
            window.draw_line_2d(point(pair[0]), point(pair[1]), colour, MUSCLE_WIDTH_PX);
        }
    }
}

/// Paper scenes: where the static solver says the arm comes to rest with its activations.
/// Goal control and co-contraction: the goal pose. The others pose by themselves and show none.
fn draw_ghosts(window: &mut Window, scene: &Scene) {
    let limbs = match scene.kind {
        SceneKind::PaperOneDof | SceneKind::PaperTwoDof => scene.predicted_rest(0).0,
        SceneKind::GoalControl | SceneKind::CoContraction => match &scene.arms[0].drive {
            Drive::Goal(goal) => {
                let angles: Vec<_> = goal.goals.iter().map(|g| g.angle_rad).collect();
                scene.limbs_at(0, &angles)
            }
            Drive::Held(_) => Vec::new(),
        },
        SceneKind::Ragdoll | SceneKind::Humanoid | SceneKind::Crowd => Vec::new(),
    };
    for (from, to) in limbs {
        window.draw_line_2d(point(from), point(to), GHOST_COLOUR, GHOST_WIDTH_PX);
    }
}
