//! `simulate`: an activation schedule run as a time series -> trajectory.csv (and its .json),
//! a plot of angles and tensions over time, and an SVG strip of arm poses.

use crate::output::{number, OutputDir};
use crate::plot::{write_series_figure, SeriesPanel};
use anyhow::{Context, Result};
use rapier_muscles::analysis::{ActivationSchedule, Trajectory};
use rapier_muscles::arm::{ArmSpec, Rig};
use rapier_muscles::draw::arm_svg;
use serde_json::json;
use std::fmt::Write as _;
use std::io::Write as _;

/// How many poses the strip shows.
const POSES: usize = 6;

/// The CSV header: time, then per joint angle and velocity, per muscle tension and spindle.
fn header(spec: &ArmSpec) -> Vec<String> {
    let mut header = vec!["time_s".to_string()];
    header.extend(spec.muscles.iter().map(|m| format!("act_{}_n", m.name)));
    header.extend(spec.joints.iter().map(|j| format!("theta_{}_rad", j.name)));
    header.extend(
        spec.joints
            .iter()
            .map(|j| format!("omega_{}_rad_per_s", j.name)),
    );
    header.extend(spec.muscles.iter().map(|m| format!("tension_{}_n", m.name)));
    header.extend(spec.muscles.iter().map(|m| format!("length_{}_m", m.name)));
    header.extend(
        spec.muscles
            .iter()
            .map(|m| format!("lengthening_{}_m_per_s", m.name)),
    );
    header
}

/// Writes the run's files into `out` (staged; committed by the caller).
pub fn write(
    out: &OutputDir,
    spec: &ArmSpec,
    schedule: &ActivationSchedule,
    trajectory: &Trajectory,
    provenance: serde_json::Value,
) -> Result<()> {
    let path = out.staged_path("trajectory.csv");
    let cannot_write = || format!("cannot write {}", path.display());
    let file = std::fs::File::create(&path).with_context(cannot_write)?;
    let mut writer = csv::Writer::from_writer(std::io::BufWriter::new(file));
    writer
        .write_record(header(spec))
        .with_context(cannot_write)?;
    for s in &trajectory.samples {
        let mut row = vec![number(s.time_secs)];
        row.extend(s.activations.iter().map(|&v| number(v)));
        row.extend(s.angles_rad.iter().map(|&v| number(v)));
        row.extend(s.velocities_rad_per_sec.iter().map(|&v| number(v)));
        row.extend(s.tensions_n.iter().map(|&v| number(v)));
        row.extend(s.spindles.iter().map(|v| number(v.length_m)));
        row.extend(s.spindles.iter().map(|v| number(v.lengthening_velocity)));
        writer.write_record(row).with_context(cannot_write)?;
    }
    writer
        .into_inner()
        .map_err(|e| anyhow::anyhow!("cannot write {}: {}", path.display(), e.error()))?
        .flush()
        .with_context(cannot_write)?;
    let sidecar = json!({
        "format": "rapier-muscles trajectory 1", "build": crate::output::build_info(),
        "arm": serde_json::to_value(spec)?, "schedule": serde_json::to_value(schedule)?,
        "dt_secs": trajectory.dt_secs, "samples": trajectory.samples.len(), "run": provenance,
        "command": std::env::args().collect::<Vec<_>>(),
    });
    out.write_text("trajectory.json", &serde_json::to_string_pretty(&sidecar)?)?;
    let samples = &trajectory.samples;
    // One series per name, the `k`-th value of each sample over time.
    let over_time = |names: Vec<String>, value: &dyn Fn(usize, usize) -> f64| {
        names
            .into_iter()
            .enumerate()
            .map(|(k, name)| {
                let points = (0..samples.len())
                    .map(|i| (samples[i].time_secs as f64, value(i, k)))
                    .collect();
                (name, points)
            })
            .collect()
    };
    let joints = spec.joints.iter().map(|j| j.name.clone()).collect();
    let muscles = spec.muscles.iter().map(|m| m.name.clone()).collect();
    let panels = [
        SeriesPanel {
            title: format!("{}: joint angles", spec.name),
            x_label: "time (s)".into(),
            y_label: "angle (rad)".into(),
            series: over_time(joints, &|i, k| samples[i].angles_rad[k] as f64),
        },
        SeriesPanel {
            title: format!("{}: muscle tensions", spec.name),
            x_label: "time (s)".into(),
            y_label: "tension (N)".into(),
            series: over_time(muscles, &|i, k| samples[i].tensions_n[k] as f64),
        },
    ];
    write_series_figure(
        &out.staged_path("trajectory.svg"),
        &out.staged_path("trajectory.png"),
        &panels,
    )?;
    out.write_text("poses.svg", &pose_strip(spec, trajectory)?)?;
    Ok(())
}

/// An SVG strip of the arm at `POSES` times of the run, evenly spread, each labelled.
fn pose_strip(spec: &ArmSpec, trajectory: &Trajectory) -> Result<String> {
    let mut rig = Rig::from_spec(spec)?;
    let samples = &trajectory.samples;
    let picks: Vec<usize> = (0..POSES)
        .map(|k| k * (samples.len() - 1) / (POSES - 1).max(1))
        .collect();
    let size = 260;
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}">"#,
        size * POSES,
        size + 40
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    for (slot, &i) in picks.iter().enumerate() {
        let sample = &samples[i];
        rig.set_joint_angles(&sample.angles_rad)?;
        for (&h, &t) in rig.muscle_handles().to_vec().iter().zip(&sample.tensions_n) {
            if let Some(m) = rig.muscles.get_mut(h) {
                m.set_tension(t)?;
            }
        }
        let pose = arm_svg(&rig);
        let view_box = pose
            .split("viewBox=\"")
            .nth(1)
            .and_then(|rest| rest.split('"').next())
            .unwrap_or("0 0 500 500");
        let body = pose.split_once('>').map_or("", |(_, rest)| rest);
        let x = slot * size;
        let _ = writeln!(
            svg,
            r#"<svg x="{x}" y="0" width="{size}" height="{size}" viewBox="{view_box}">{body}"#
        );
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="{}" font-family="sans-serif" font-size="15" text-anchor="middle">t = {:.2} s</text>"#,
            x + size / 2,
            size + 25,
            sample.time_secs
        );
    }
    svg.push_str("</svg>\n");
    Ok(svg)
}
