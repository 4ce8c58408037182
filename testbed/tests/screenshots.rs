//! The demo as a person sees it: every scene runs in the testbed under a virtual X display
//! (`xvfb-run`, Debian's `xvfb`, with Mesa's software drivers), photographed before and after a
//! scripted change. Each photograph is not blank, shows the tension colours where the muscles'
//! projected positions are, and the limbs have moved between the two.
//!
//! Needs `xvfb-run` (`apt-get install xvfb mesa-vulkan-drivers libgl1-mesa-dri libegl1
//! libxkbcommon-x11-0`); set `RAPIER_MUSCLES_SHOTS` to a folder to keep the photographs.

use image::{Rgb, RgbImage};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const SCENES: [&str; 6] = [
    "paper-1dof",
    "paper-2dof",
    "goal-control",
    "ragdoll",
    "humanoid",
    "crowd",
];

/// A drawn muscle pixel matches its colour within this per-channel distance (of 255): the
/// line's edges are blended with what is under them.
const COLOUR_TOLERANCE: i32 = 40;
/// How far from a muscle's projected point its colour is looked for, px (a 3 px line).
const SEARCH_RADIUS_PX: i32 = 2;

fn shots_dir() -> PathBuf {
    match std::env::var_os("RAPIER_MUSCLES_SHOTS") {
        Some(dir) => PathBuf::from(dir),
        None => std::env::temp_dir().join(format!("rapier-muscles-shots-{}", std::process::id())),
    }
}

/// Runs the demo's scripted mode under Xvfb, in a fresh working folder (the testbed keeps its
/// UI state in the working folder, and a saved camera would move the picture).
fn take_shots(dir: &Path) {
    let work = dir.join("work");
    std::fs::create_dir_all(&work).unwrap();
    let status = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x720x24"])
        .arg(env!("CARGO_BIN_EXE_rapier-muscles-testbed"))
        .arg("--shots")
        .arg(dir)
        .current_dir(&work)
        .status()
        .unwrap_or_else(|e| panic!("cannot run xvfb-run ({e}): install Debian's xvfb and Mesa drivers (see this file's docs)"));
    assert!(status.success(), "the scripted demo failed: {status}");
}

fn load(dir: &Path, scene: &str, shot: usize) -> (RgbImage, Value) {
    let stem = dir.join(format!("{scene}-{shot}"));
    let image = image::open(stem.with_extension("png")).unwrap().to_rgb8();
    let text = std::fs::read_to_string(stem.with_extension("json")).unwrap();
    (image, serde_json::from_str(&text).unwrap())
}

fn xy(point: &Value) -> (f64, f64) {
    (point["x"].as_f64().unwrap(), point["y"].as_f64().unwrap())
}

/// Not blank: many colours, and much of the window is not its most common colour.
fn assert_not_blank(image: &RgbImage, name: &str) {
    let mut counts = std::collections::HashMap::new();
    for pixel in image.pixels() {
        *counts.entry(pixel.0).or_insert(0usize) += 1;
    }
    let most = counts.values().max().copied().unwrap_or(0);
    let total = image.pixels().len();
    assert!(counts.len() > 100, "{name}: only {} colours", counts.len());
    assert!(
        most < total * 97 / 100,
        "{name}: {most} of {total} pixels are one colour"
    );
}

fn near_colour(image: &RgbImage, (x, y): (f64, f64), colour: [u8; 3]) -> bool {
    let (cx, cy) = (x.round() as i32, y.round() as i32);
    (-SEARCH_RADIUS_PX..=SEARCH_RADIUS_PX).any(|dy| {
        (-SEARCH_RADIUS_PX..=SEARCH_RADIUS_PX).any(|dx| {
            let (px, py) = (cx + dx, cy + dy);
            if px < 0 || py < 0 || px >= image.width() as i32 || py >= image.height() as i32 {
                return false;
            }
            let Rgb(p) = *image.get_pixel(px as u32, py as u32);
            (0..3).all(|i| (i32::from(p[i]) - i32::from(colour[i])).abs() <= COLOUR_TOLERANCE)
        })
    })
}

/// Along every muscle segment in view and not under a panel, the muscle's tension colour.
/// Returns (points checked, points matched).
fn muscle_colours(image: &RgbImage, record: &Value) -> (usize, usize) {
    let (w, h) = (f64::from(image.width()), f64::from(image.height()));
    let mut checked = 0;
    let mut matched = 0;
    for muscle in record["muscles"].as_array().unwrap() {
        let colour: Vec<u8> = muscle["colour"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c.as_f64().unwrap() * 255.0).round() as u8)
            .collect();
        let colour = [colour[0], colour[1], colour[2]];
        let points = muscle["points"].as_array().unwrap();
        for pair in points.windows(2) {
            let (a, b) = (xy(&pair[0]), xy(&pair[1]));
            let length = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
            // Segments a few pixels long are covered by their ends' joints and limbs.
            if length < 12.0 {
                continue;
            }
            for t in [0.3, 0.5, 0.7] {
                let p = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
                let inside = p.0 > 3.0 && p.1 > 3.0 && p.0 < w - 3.0 && p.1 < h - 3.0;
                let covered =
                    pair[0]["covered"].as_bool().unwrap() || pair[1]["covered"].as_bool().unwrap();
                if inside && !covered {
                    checked += 1;
                    matched += usize::from(near_colour(image, p, colour));
                }
            }
        }
    }
    (checked, matched)
}

/// The limbs' far ends moved by this many pixels at least, and the picture changed there.
fn assert_moved(scene: &str, before: (&RgbImage, &Value), after: (&RgbImage, &Value)) {
    let ends = |record: &Value| -> Vec<(f64, f64)> {
        record["limbs"]
            .as_array()
            .unwrap()
            .iter()
            .map(|limb| xy(&limb[1]))
            .collect()
    };
    let (a, b) = (ends(before.1), ends(after.1));
    let moved = a
        .iter()
        .zip(&b)
        .map(|(p, q)| ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(
        moved > 10.0,
        "{scene}: the limbs moved {moved:.1} px at most"
    );
    // Around each end as it was and as it is, the pixels changed.
    let changed = a
        .iter()
        .chain(&b)
        .filter(|&&(x, y)| {
            let (x, y) = (x.round() as i64, y.round() as i64);
            (-4..=4).any(|d: i64| {
                let (px, py) = (x + d, y);
                if px < 0
                    || py < 0
                    || px >= i64::from(before.0.width())
                    || py >= i64::from(before.0.height())
                {
                    return false;
                }
                let (p, q) = (
                    before.0.get_pixel(px as u32, py as u32),
                    after.0.get_pixel(px as u32, py as u32),
                );
                (0..3).any(|i| (i32::from(p[i]) - i32::from(q[i])).abs() > 60)
            })
        })
        .count();
    assert!(
        changed > 0,
        "{scene}: the picture did not change where the limbs' ends were"
    );
}

#[test]
fn every_scene_shows_its_muscles_in_their_tension_colours_and_moves() {
    let dir = shots_dir();
    take_shots(&dir);
    for scene in SCENES {
        let shots: Vec<(RgbImage, Value)> = (1..=2).map(|shot| load(&dir, scene, shot)).collect();
        for (shot, (image, record)) in shots.iter().enumerate() {
            let name = format!("{scene}-{}", shot + 1);
            assert_not_blank(image, &name);
            let (checked, matched) = muscle_colours(image, record);
            assert!(checked >= 6, "{name}: only {checked} muscle points in view");
            // Where muscles cross, the one drawn last wins.
            assert!(
                matched * 10 >= checked * 9,
                "{name}: {matched} of {checked} muscle points in their colour"
            );
            eprintln!("{name}: {matched} of {checked} muscle points in their tension colour");
        }
        assert_moved(
            scene,
            (&shots[0].0, &shots[0].1),
            (&shots[1].0, &shots[1].1),
        );
    }
    if std::env::var_os("RAPIER_MUSCLES_SHOTS").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
}
