//! What the demo draws over Rapier's bodies, as data: each muscle's polyline coloured by its
//! tension, the limbs of a predicted pose, and where world points land in the window.

use crate::scene::{Scene, View};
use rapier_muscles::math::{Real, Vector};

/// An RGB colour, each channel in `[0, 1]`.
pub type Rgb = [f32; 3];

/// The tension colour scale (sRGB, as seen), from slack to [`Scene::tension_scale_n`] and
/// beyond: blue, green, orange, red, saturated all along (legible on the testbed's light
/// background and apart from its grey bodies).
pub const TENSION_STOPS: [Rgb; 4] = [
    [0.12, 0.30, 0.95],
    [0.05, 0.65, 0.25],
    [0.98, 0.60, 0.05],
    [0.85, 0.05, 0.05],
];

/// The colour (sRGB) of `tension_n` on a scale whose hottest colour is at `scale_n` (clamped
/// there).
#[must_use]
pub fn tension_colour(tension_n: Real, scale_n: Real) -> Rgb {
    let x = if scale_n > 0.0 && tension_n.is_finite() {
        (tension_n / scale_n).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let spans = (TENSION_STOPS.len() - 1) as f32;
    let segment = ((x * spans) as usize).min(TENSION_STOPS.len() - 2);
    let t = x * spans - segment as f32;
    let (a, b) = (TENSION_STOPS[segment], TENSION_STOPS[segment + 1]);
    [0, 1, 2].map(|i| a[i] + (b[i] - a[i]) * t)
}

/// An sRGB channel as the linear value a renderer with an sRGB target wants (kiss3d's lines).
#[must_use]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A muscle as drawn: its path through its attachment and via points, and its colour.
#[derive(Clone, Debug, PartialEq)]
pub struct MusclePolyline {
    /// Attachment and via points in world coordinates, m.
    pub points: Vec<Vector>,
    /// Tension, N.
    pub tension_n: Real,
    /// Its colour on the scene's tension scale (sRGB).
    pub colour: Rgb,
}

/// Every muscle of the scene whose bodies are in the world, in world coordinates.
#[must_use]
pub fn muscle_polylines(scene: &Scene) -> Vec<MusclePolyline> {
    let bodies = &scene.world.bodies;
    scene
        .muscles
        .iter()
        .filter_map(|(_, muscle)| {
            let points = muscle
                .attachments()
                .iter()
                .map(|a| {
                    bodies
                        .get(a.body)
                        .map(|b| b.position().transform_point(a.local_point))
                })
                .collect::<Option<Vec<_>>>()?;
            Some(MusclePolyline {
                points,
                tension_n: muscle.tension(),
                colour: tension_colour(muscle.tension(), scene.look.tension_scale_n),
            })
        })
        .collect()
}

/// The pixel (from the window's top left, y down) where world point `p` is drawn by a 2D
/// camera looking at `view` in a window `size_px` wide and high.
#[must_use]
pub fn to_pixel(view: &View, size_px: [u32; 2], p: Vector) -> [f32; 2] {
    [
        size_px[0] as f32 / 2.0 + (p.x - view.at[0]) * view.zoom_px_per_m,
        size_px[1] as f32 / 2.0 - (p.y - view.at[1]) * view.zoom_px_per_m,
    ]
}
