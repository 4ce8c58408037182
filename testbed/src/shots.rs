//! Scripted runs for the screenshot test: each scene runs by itself, is photographed before and
//! after a scripted change of its activations or goals, and each photograph gets a JSON file of
//! where every muscle (with its colour) and limb is drawn, in window pixels.

use crate::draw::Overlay;
use crate::ui::Panel;
use rapier_muscles::math::Real;
use rapier_muscles_testbed::overlay::{muscle_polylines, to_pixel};
use rapier_muscles_testbed::{Drive, Scene, SceneKind};
use rapier_testbed2d::TestbedViewer;
use serde_json::json;
use std::path::Path;

/// Frames before the first photograph, and between the change and the second.
const FRAMES_BEFORE: usize = 300;
const FRAMES_AFTER: usize = 480;
/// Frames drawn without stepping before a photograph, so the picture shows the world as it is.
const STILL_FRAMES: usize = 3;
/// The goal control scene's second goal angles (reachable at its stiffnesses), rad.
const SECOND_GOAL_RAD: [Real; 2] = [-0.2, -0.4];

pub async fn take(
    viewer: &mut TestbedViewer,
    dir: &Path,
    scenes: &[SceneKind],
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    for &kind in scenes {
        let mut scene = kind.build().map_err(|e| e.to_string())?;
        crate::show(viewer, &mut scene);
        let mut overlay = Overlay::default();
        let mut panel = Panel::default();
        for shot in 1..=2 {
            let frames = if shot == 1 {
                FRAMES_BEFORE
            } else {
                FRAMES_AFTER
            };
            for frame in 0..frames + STILL_FRAMES {
                if !viewer.render_frame(&mut scene.world).await {
                    return Err("the window closed".into());
                }
                overlay.frame(viewer, &mut scene, &mut panel);
                if frame < frames {
                    scene.step().map_err(|e| format!("{}: {e}", kind.name()))?;
                }
            }
            let stem = dir.join(format!("{}-{shot}", kind.slug()));
            let image = viewer.window().snap_image();
            let png = stem.with_extension("png");
            image
                .save(&png)
                .map_err(|e| format!("cannot write {}: {e}", png.display()))?;
            let size = [image.width(), image.height()];
            let record = describe(viewer, &scene, size, &overlay);
            let file = stem.with_extension("json");
            let text = serde_json::to_string_pretty(&record).map_err(|e| e.to_string())?;
            std::fs::write(&file, text)
                .map_err(|e| format!("cannot write {}: {e}", file.display()))?;
            eprintln!("{}: {}", kind.name(), png.display());
            if shot == 1 {
                change(&mut scene);
            }
        }
    }
    Ok(())
}

/// The scripted change between the photographs: the paper arms' activations swap flexors and
/// extensors, the goal arm gets [`SECOND_GOAL_RAD`]; the ragdolls, the humanoid and the crowd change their
/// goals by their own scripts.
fn change(scene: &mut Scene) {
    let scripted = scene.is_scripted();
    match &mut scene.arms[0].drive {
        Drive::Held(activations) => {
            for pair in activations.chunks_mut(2) {
                pair.swap(0, 1);
            }
        }
        Drive::Goal(goal) if !scripted => {
            for (g, angle) in goal.goals.iter_mut().zip(SECOND_GOAL_RAD) {
                g.angle_rad = angle;
            }
        }
        Drive::Goal(_) => {}
    }
}

/// Where the scene is drawn in a `size` px window: muscles (points, colour, whether a panel
/// covers each point) and limbs, with the demo's own time per frame (drawing and panel) so far.
fn describe(
    viewer: &TestbedViewer,
    scene: &Scene,
    size: [u32; 2],
    overlay: &Overlay,
) -> serde_json::Value {
    // The panels drawn over the scene (the testbed's and ours), in window pixels; an area as
    // large as the window is egui's background, not a panel.
    let ctx = viewer.egui_context();
    let per_point = ctx.pixels_per_point();
    let panels: Vec<[f32; 4]> = ctx.memory(|memory| {
        memory
            .areas()
            .visible_layer_ids()
            .into_iter()
            .filter_map(|layer| memory.area_rect(layer.id))
            .map(|r| [r.min.x, r.min.y, r.max.x, r.max.y].map(|v| v * per_point))
            .filter(|r| r[2] - r[0] < 0.9 * size[0] as f32)
            .collect()
    });
    let pixel = |p| {
        let [x, y] = to_pixel(&scene.look.view, size, p);
        let covered = panels
            .iter()
            .any(|r| x >= r[0] - 4.0 && x <= r[2] + 4.0 && y >= r[1] - 4.0 && y <= r[3] + 4.0);
        json!({"x": x, "y": y, "covered": covered})
    };
    let muscles: Vec<_> = muscle_polylines(scene)
        .into_iter()
        .map(|m| {
            json!({
                "tension_n": m.tension_n as f64,
                "colour": m.colour,
                "points": m.points.iter().map(|&p| pixel(p)).collect::<Vec<_>>(),
            })
        })
        .collect();
    let limbs: Vec<_> = (0..scene.arms.len())
        .flat_map(|arm| scene.limbs_at(arm, &scene.angles(arm)))
        .map(|(from, to)| json!([pixel(from), pixel(to)]))
        .collect();
    json!({
        "scene": scene.kind.name(),
        "time_s": scene.time_s as f64,
        "size_px": size,
        "panels_px": panels,
        "muscles": muscles,
        "limbs": limbs,
        "overlay_ms": {
            "frames": overlay.frames,
            "mean": overlay.total_ms / overlay.frames.max(1) as f64,
            "largest": overlay.largest_ms,
        },
        "angles_rad": (0..scene.arms.len()).map(|a| scene.angles(a)).collect::<Vec<Vec<Real>>>(),
    })
}
