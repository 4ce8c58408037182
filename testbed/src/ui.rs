//! The scene's panel (egui, top right): its controls, live readouts and the tension legend.

use rapier_muscles::control::StiffnessGoal;
use rapier_muscles::math::Real;
use rapier_muscles_testbed::overlay::tension_colour;
use rapier_muscles_testbed::{Drive, Method, Scene, SceneKind};
use rapier_testbed2d::egui;

/// The panel's own state.
#[derive(Default)]
pub struct Panel {
    /// The error that stopped the scene, shown until the scene restarts.
    pub error: Option<String>,
}

impl Panel {
    /// Shows the panel of `scene`; `timings` = (frame, the demo's own drawing and panel), ms.
    pub fn show(&mut self, ctx: &egui::Context, scene: &mut Scene, timings: (f64, f64)) {
        egui::Window::new(scene.kind.name())
            .id(egui::Id::new("rapier-muscles panel"))
            .anchor(egui::Align2::RIGHT_TOP, [-8.0, 8.0])
            .resizable(false)
            .collapsible(true)
            .show(ctx, |ui| {
                if let Some(error) = &self.error {
                    ui.colored_label(egui::Color32::RED, format!("stopped: {error}"));
                }
                match scene.kind {
                    SceneKind::PaperOneDof | SceneKind::PaperTwoDof => paper(ui, scene),
                    SceneKind::GoalControl | SceneKind::CoContraction => goal(ui, scene),
                    SceneKind::Ragdoll => ragdoll(ui, scene),
                    SceneKind::Humanoid => humanoid(ui, scene),
                    SceneKind::Crowd => crowd(ui, scene, timings),
                }
                ui.separator();
                legend(ui, scene.look.tension_scale_n);
            });
    }
}

/// Activation sliders, the readouts and the stiffness matrix of the paper arm.
fn paper(ui: &mut egui::Ui, scene: &mut Scene) {
    ui.label("Activations (N): the ghost is the static solver's rest for them.");
    let maxima = scene.arms[0].model.max_activations();
    let names = scene.arms[0].muscle_names.clone();
    if let Drive::Held(activations) = &mut scene.arms[0].drive {
        for ((a, name), max) in activations.iter_mut().zip(&names).zip(maxima) {
            ui.add(egui::Slider::new(a, 0.0..=max).text(name.as_str()));
        }
    }
    ui.separator();
    joint_table(ui, scene, 0);
    muscle_table(ui, scene, 0);
    let arm = &scene.arms[0];
    let stiffness = arm
        .model
        .state(&scene.angles(0), &scene.activations(0))
        .map(|state| state.stiffness.matrix)
        .unwrap_or_default();
    ui.label("Stiffness matrix d tau_i / d q_j at the current state (N m/rad):");
    egui::Grid::new("stiffness").striped(true).show(ui, |ui| {
        for row in &stiffness {
            for k in row {
                ui.monospace(format!("{k:+.5}"));
            }
            ui.end_row();
        }
    });
    let (_, converged) = scene.predicted_rest(0);
    if !converged {
        ui.label("The static solver finds no stable rest for these activations.");
    }
}

/// Goal sliders, the method switch and how well the arm holds the goal.
fn goal(ui: &mut egui::Ui, scene: &mut Scene) {
    ui.label("Goal per joint: angle (rad) and stiffness (N m/rad; more negative is stiffer),");
    ui.label(
        "or the fraction of the way from the most compliant to the stiffest the muscles hold.",
    );
    ui.label("Drag the arm with the mouse and let go: stiffer goals resist more.");
    let names = scene.arms[0].joint_names.clone();
    let angles = scene.angles(0);
    if let Drive::Goal(goal) = &mut scene.arms[0].drive {
        let held = goal.held.clone();
        for (j, (g, name)) in goal.goals.iter_mut().zip(&names).enumerate() {
            let angle = angles.get(j).copied().unwrap_or(Real::NAN);
            ui.add(egui::Slider::new(&mut g.angle_rad, -1.5..=1.5).text(format!("{name} angle")));
            match &mut g.stiffness {
                StiffnessGoal::Exact(k) => {
                    ui.add(egui::Slider::new(k, -60.0..=-2.0).text(format!("{name} stiffness")));
                }
                StiffnessGoal::WindowFraction(f) => {
                    ui.add(egui::Slider::new(f, 0.0..=1.0).text(format!("{name} of its window")));
                }
                _ => {}
            }
            let k = held.get(j).map_or(Real::NAN, |h| h.stiffness_nm_per_rad);
            ui.monospace(format!(
                "{name}: now {angle:+.5} rad, off by {:+.2e}; held with {k:+.2} N m/rad",
                angle - g.angle_rad
            ));
        }
        ui.horizontal(|ui| {
            ui.label("Activations from:");
            ui.radio_value(&mut goal.method, Method::Inverse, "exact inverse");
            if goal.pps().is_some() {
                ui.radio_value(&mut goal.method, Method::Pps, "PPS (linear)");
            }
        });
        ui.label(if goal.reachable {
            "the goal is reachable"
        } else {
            "out of reach: the nearest the muscles allow"
        });
    }
    muscle_table(ui, scene, 0);
}

fn ragdoll(ui: &mut egui::Ui, scene: &Scene) {
    ui.label("Torsos with an impulse-jointed arm each, dropped onto the ground;");
    ui.label("their controllers step through three poses, 10 s each.");
    for i in 0..scene.arms.len() {
        if let Some(gap) = goal_gap(scene, i) {
            ui.monospace(format!("arm {i}: largest |angle - goal| {gap:.2e} rad"));
        }
    }
}

/// Arm `i`'s largest distance from its goal angles, rad (`None` without goals).
fn goal_gap(scene: &Scene, i: usize) -> Option<Real> {
    let Drive::Goal(goal) = &scene.arms[i].drive else {
        return None;
    };
    let angles = scene.angles(i);
    Some(
        goal.goals
            .iter()
            .zip(&angles)
            .map(|(g, a)| (g.angle_rad - a).abs())
            .fold(0.0, Real::max),
    )
}

/// Each limb's distance from its pose.
fn humanoid(ui: &mut egui::Ui, scene: &Scene) {
    ui.label("A fixed torso's arm and leg (MuJoCo muscles) step through three poses, 30 s");
    ui.label("each, at three quarters of the stiffness window the muscles hold each with;");
    ui.label("drag a limb with the left mouse button and it comes back.");
    for (i, limb) in ["arm", "leg"].iter().enumerate() {
        if let Some(gap) = goal_gap(scene, i) {
            ui.monospace(format!("{limb}: largest |angle - goal| {gap:.2e} rad"));
        }
    }
    muscle_table(ui, scene, 0);
    muscle_table(ui, scene, 1);
}

/// The crowd's timings: what the muscles cost next to Rapier.
fn crowd(ui: &mut egui::Ui, scene: &Scene, (frame_ms, overlay_ms): (f64, f64)) {
    let t = scene.times();
    ui.label(format!(
        "{} arms, {} muscles",
        scene.arms.len(),
        scene.muscles.len()
    ));
    egui::Grid::new("timings").striped(true).show(ui, |ui| {
        let mut row = |name: &str, ms: f64| {
            ui.label(name);
            ui.monospace(format!("{ms:7.3} ms"));
            ui.end_row();
        };
        row("frame", frame_ms);
        row("controllers", t.control_ms);
        row("muscle step", t.muscles_ms);
        row("Rapier step", t.physics_ms);
        row("drawing and panel", overlay_ms);
    });
    let share = t.muscles_ms / (t.muscles_ms + t.physics_ms).max(1e-9);
    ui.label(format!(
        "muscles' share of the physics: {:.1}%",
        100.0 * share
    ));
}

fn joint_table(ui: &mut egui::Ui, scene: &Scene, arm: usize) {
    let angles = scene.angles(arm);
    egui::Grid::new(("joints", arm))
        .striped(true)
        .show(ui, |ui| {
            ui.label("joint");
            ui.label("angle (rad)");
            ui.end_row();
            for (name, angle) in scene.arms[arm].joint_names.iter().zip(&angles) {
                ui.label(name.as_str());
                ui.monospace(format!("{angle:+.6}"));
                ui.end_row();
            }
        });
}

fn muscle_table(ui: &mut egui::Ui, scene: &Scene, arm: usize) {
    egui::Grid::new(("muscles", arm))
        .striped(true)
        .show(ui, |ui| {
            for head in [
                "muscle",
                "act. (N)",
                "tension (N)",
                "length (m)",
                "velocity (m/s)",
            ] {
                ui.label(head);
            }
            ui.end_row();
            for (name, &handle) in scene.arms[arm]
                .muscle_names
                .iter()
                .zip(&scene.arms[arm].arm.muscles)
            {
                let Some(muscle) = scene.muscles.get(handle) else {
                    continue;
                };
                let spindle = muscle.spindle();
                ui.label(name.as_str());
                ui.monospace(format!("{:.4}", muscle.activation()));
                ui.monospace(format!("{:.4}", muscle.tension()));
                ui.monospace(format!("{:.5}", spindle.length_m));
                ui.monospace(format!("{:+.2e}", spindle.lengthening_velocity));
                ui.end_row();
            }
        });
}

/// The tension colour scale with its numbers.
fn legend(ui: &mut egui::Ui, scale_n: Real) {
    ui.label("Muscle colour: tension");
    let (rect, _) = ui.allocate_exact_size(egui::vec2(220.0, 14.0), egui::Sense::hover());
    let steps = 44;
    for i in 0..steps {
        let x = i as f32 / steps as f32;
        let [r, g, b] = tension_colour(x * scale_n, scale_n);
        let left = rect.left() + x * rect.width();
        let cell = egui::Rect::from_min_max(
            egui::pos2(left, rect.top()),
            egui::pos2(left + rect.width() / steps as f32 + 0.5, rect.bottom()),
        );
        let colour =
            egui::Color32::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8);
        ui.painter().rect_filled(cell, 0.0, colour);
    }
    ui.horizontal(|ui| {
        ui.monospace(format!(
            "0 N{:>14}{:>13}",
            format!("{} N", scale_n / 2.0),
            format!(">= {scale_n} N")
        ));
    });
}
