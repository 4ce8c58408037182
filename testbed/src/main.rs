//! The rapier-muscles scenes in Rapier's testbed.
//!
//! `cargo run --release --manifest-path testbed/Cargo.toml` opens the testbed with the scenes in
//! its example list. With `--shots DIR [--scene SLUG]` it runs each scene (or one) by itself,
//! saves a screenshot before and after a scripted change with a JSON file of where each muscle
//! and limb is drawn, and exits (see `tests/screenshots.rs`).

mod draw;
mod shots;
mod ui;

use clap::Parser;
use draw::Overlay;
use kiss3d::color::Color;
use kiss3d::glamx::Vec2;
use rapier_muscles_testbed::{Scene, SceneKind};
use rapier_testbed2d::{ExampleEntry, TestbedViewer};
use std::path::PathBuf;
use std::process::ExitCode;

/// Colour of the arms' limbs (the bodies the muscles move).
pub const LIMB_COLOUR: Color = Color::new(0.45, 0.47, 0.52, 1.0);
/// Colour of the shoulder plates.
pub const BASE_COLOUR: Color = Color::new(0.15, 0.15, 0.17, 1.0);

/// The rapier-muscles scenes in Rapier's testbed.
#[derive(Parser)]
#[command(name = "rapier-muscles-testbed", version)]
struct Cli {
    /// Run each scene by itself, save a screenshot before and after a scripted change with a
    /// JSON file of where each muscle and limb is drawn into DIR, and exit.
    #[arg(long, value_name = "DIR")]
    shots: Option<PathBuf>,
    /// With --shots: only this scene (paper-1dof, paper-2dof, goal-control, ragdoll, crowd).
    #[arg(long, value_name = "SCENE", requires = "shots", value_parser = scene_kind)]
    scene: Option<SceneKind>,
}

fn scene_kind(name: &str) -> Result<SceneKind, String> {
    SceneKind::from_name(name).ok_or_else(|| {
        let slugs: Vec<&str> = SceneKind::ALL.iter().map(|k| k.slug()).collect();
        format!("no scene `{name}`; the scenes are {}", slugs.join(", "))
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let mode = match cli.shots {
        Some(dir) => Mode::Shots {
            dir,
            scenes: cli.scene.map_or(SceneKind::ALL.to_vec(), |kind| vec![kind]),
        },
        None => Mode::Interactive,
    };
    kiss3d::pollster::block_on(run(mode))
}

enum Mode {
    Interactive,
    Shots {
        dir: PathBuf,
        scenes: Vec<SceneKind>,
    },
}

async fn run(mode: Mode) -> ExitCode {
    let examples = SceneKind::ALL
        .iter()
        .map(|k| ExampleEntry::new(k.group(), k.name()))
        .collect();
    let mut viewer = TestbedViewer::new(examples).await;
    let result = match mode {
        Mode::Interactive => interactive(&mut viewer).await,
        Mode::Shots { dir, scenes } => shots::take(&mut viewer, &dir, &scenes).await,
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

/// Shows `scene` in the viewer: its world, camera and limb colours.
pub fn show(viewer: &mut TestbedViewer, scene: &mut Scene) {
    viewer.clear_scene();
    viewer.set_world(&mut scene.world);
    viewer.look_at(
        Vec2::new(scene.look.view.at[0], scene.look.view.at[1]),
        scene.look.view.zoom_px_per_m,
    );
    for &body in &scene.look.limb_bodies {
        viewer.set_initial_body_color(body, LIMB_COLOUR);
    }
    for &body in &scene.look.base_bodies {
        viewer.set_initial_body_color(body, BASE_COLOUR);
    }
}

/// The testbed as a person uses it: the scene selected in the example list, until the window
/// closes.
async fn interactive(viewer: &mut TestbedViewer) -> Result<(), String> {
    let mut ui = ui::Panel::default();
    loop {
        let kind = SceneKind::ALL[viewer.selected()];
        let mut scene = kind.build().map_err(|e| e.to_string())?;
        show(viewer, &mut scene);
        ui.error = None;
        let mut overlay = Overlay::default();
        while viewer.render_frame(&mut scene.world).await {
            overlay.frame(viewer, &mut scene, &mut ui);
            // A step that failed stops the scene where it was, with the error in the panel.
            if viewer.simulating() && ui.error.is_none() {
                if let Err(error) = scene.step() {
                    ui.error = Some(error.to_string());
                }
            }
        }
        if viewer.quitting() {
            return Ok(());
        }
    }
}
