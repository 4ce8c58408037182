//! `window`: the stiffness window the muscles can hold each pose of a grid with
//! (`ArmModel::stiffness_window`) -> window.csv, and an envelope plot per joint: over each
//! joint's angle, the most and the least restoring stiffness held (over the other joints' grid).

use crate::args::WindowArgs;
use crate::output::{number, OutputDir};
use crate::plot::{write_series_figure, SeriesPanel};
use anyhow::{bail, Result};
use rapier_muscles::analysis::StiffnessWindow;
use rapier_muscles::arm::{ArmSpec, ModelKind, Rig};
use rapier_muscles::math::Real;
use rapier_muscles::model::ArmModel;

/// The most grid poses a run computes (each is a small linear programme).
const MAX_POSES: usize = 1_000_000;

/// The grid's angles per joint: `points` over `[-span, span]` clipped to the joint's limits.
fn axes(model: &ArmModel, points: usize, span: Real) -> Vec<Vec<Real>> {
    (0..model.joint_count())
        .map(|j| {
            let [low, high] = model.limits_rad(j);
            let (low, high) = (low.max(-span), high.min(span));
            (0..points)
                .map(|i| low + (high - low) * i as Real / (points - 1).max(1) as Real)
                .collect()
        })
        .collect()
}

/// Every pose of the grid, the first joint slowest.
fn poses(axes: &[Vec<Real>]) -> Vec<Vec<Real>> {
    let mut poses = vec![Vec::new()];
    for axis in axes {
        poses = poses
            .into_iter()
            .flat_map(|pose| {
                axis.iter().map(move |&q| {
                    let mut next = pose.clone();
                    next.push(q);
                    next
                })
            })
            .collect();
    }
    poses
}

/// The arms of the command line, each followed by its MuJoCo version if asked for.
fn arms(args: &WindowArgs, load: impl Fn(&str) -> Result<ArmSpec>) -> Result<Vec<ArmSpec>> {
    let range = match &args.also_mujoco {
        Some(text) => {
            let numbers = crate::parse_numbers(text, "--also-mujoco")?;
            let [low, high] = numbers[..] else {
                bail!("--also-mujoco: give the range as two numbers, e.g. 0.65,0.95");
            };
            Some([low, high])
        }
        None => None,
    };
    if !(args.strength.is_finite() && args.strength > 0.0) {
        bail!("--strength {}: give a finite factor above 0", args.strength);
    }
    let mut arms = Vec::new();
    for name in &args.arms {
        let spec = load(name)?;
        if let Some(range) = range {
            let mut mujoco = spec.with_mujoco_muscles(1.0, range);
            mujoco.name = format!("{} (MuJoCo {range:?})", spec.name);
            arms.push(spec);
            arms.push(mujoco);
        } else {
            arms.push(spec);
        }
    }
    for spec in &mut arms {
        *spec = spec.with_strength(args.strength);
        spec.validate()?;
    }
    Ok(arms)
}

pub fn run(args: &WindowArgs, load: impl Fn(&str) -> Result<ArmSpec>) -> Result<()> {
    if args.points < 2 || !(args.span.is_finite() && args.span > 0.0) {
        bail!("--points must be at least 2 and --span a finite angle above 0 (rad)");
    }
    let arms = arms(args, load)?;
    let out = OutputDir::create(&args.out)?;
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record([
        "arm",
        "pose",
        "joint",
        "angle_rad",
        "balanced",
        "held_stably",
        "k_most_restoring_nm_per_rad",
        "k_least_restoring_nm_per_rad",
        "window_ratio",
        "held_ranges",
        "gaps_nm_per_rad",
    ])?;
    let mut panels: Vec<SeriesPanel> = Vec::new();
    for spec in &arms {
        let model = ArmModel::of_rig(&Rig::from_spec(spec)?)?;
        let axes = axes(&model, args.points, args.span);
        let count = axes
            .iter()
            .map(Vec::len)
            .try_fold(1usize, |a, n| a.checked_mul(n));
        if count.is_none_or(|c| c > MAX_POSES) {
            bail!(
                "--points {} over {} joints is more than {MAX_POSES} poses: use fewer points",
                args.points,
                axes.len()
            );
        }
        let poses = poses(&axes);
        let windows: Vec<StiffnessWindow> = poses
            .iter()
            .map(|q| model.stiffness_window(q))
            .collect::<Result<_, _>>()?;
        let central: Vec<usize> = (0..poses.len())
            .filter(|&i| poses[i].iter().all(|a| a.abs() <= args.span / 3.0 + 1e-12))
            .collect();
        for (i, w) in windows.iter().enumerate() {
            for (j, joint) in spec.joints.iter().enumerate() {
                let (low, high) = w.stiffness[j].map_or((Real::NAN, Real::NAN), |[a, b]| (a, b));
                let ratio = w.ratio(j).unwrap_or(Real::NAN);
                // The stiffness in the hull that no activations hold (slack thresholds).
                let held_width: Real = w.ranges[j].iter().map(|[a, b]| b - a).sum();
                let gaps = if w.ranges[j].is_empty() {
                    Real::NAN
                } else {
                    (high - low) - held_width
                };
                csv.write_record([
                    spec.name.clone(),
                    i.to_string(),
                    joint.name.clone(),
                    number(w.angles_rad[j]),
                    w.balanced.to_string(),
                    w.held_stably().to_string(),
                    number(low),
                    number(high),
                    number(ratio),
                    w.ranges[j].len().to_string(),
                    number(gaps),
                ])?;
            }
        }
        let held = windows.iter().filter(|w| w.balanced).count();
        let stably = windows.iter().filter(|w| w.held_stably()).count();
        let mut smallest: Vec<Real> = central
            .iter()
            .map(|&i| windows[i].smallest_ratio())
            .collect();
        smallest.sort_by(Real::total_cmp);
        outln!(
            "{}: {held} of {} poses held, {stably} stably; central windows (|angles| <= {:.3} rad) {:.3} at the least, median {:.3}",
            spec.name,
            poses.len(),
            args.span / 3.0,
            smallest.first().copied().unwrap_or(Real::NAN),
            smallest.get(smallest.len() / 2).copied().unwrap_or(Real::NAN)
        )?;
        let has_mujoco = spec.muscles.iter().any(|m| m.model == ModelKind::Mujoco);
        if args.best_range && has_mujoco {
            let (range, _) = model.best_mujoco_range(0.3, &poses, &central)?;
            outln!("{}: best MuJoCo range {range:.2?}", spec.name)?;
        }
        for (j, joint) in spec.joints.iter().enumerate() {
            if panels.len() <= j {
                panels.push(SeriesPanel {
                    title: format!(
                        "joint `{}`: stiffness the muscles hold, x{}",
                        joint.name, args.strength
                    ),
                    x_label: format!("{} angle (rad)", joint.name),
                    y_label: "k_jj (N m/rad, negative = restoring)".into(),
                    series: Vec::new(),
                });
            }
            let (mut stiffest, mut softest) = (Vec::new(), Vec::new());
            for &q in &axes[j] {
                let at = windows.iter().filter(|w| w.angles_rad[j] == q);
                let bands: Vec<[Real; 2]> = at.filter_map(|w| w.stiffness[j]).collect();
                if bands.is_empty() {
                    continue;
                }
                stiffest.push((
                    q as f64,
                    bands.iter().map(|b| b[0]).fold(Real::INFINITY, Real::min) as f64,
                ));
                softest.push((
                    q as f64,
                    bands.iter().map(|b| b[1]).fold(-Real::INFINITY, Real::max) as f64,
                ));
            }
            panels[j]
                .series
                .push((format!("{} most restoring", spec.name), stiffest));
            panels[j]
                .series
                .push((format!("{} least restoring", spec.name), softest));
        }
    }
    let csv = String::from_utf8(
        csv.into_inner()
            .map_err(|e| anyhow::anyhow!("{}", e.error()))?,
    )?;
    out.write_csv("window.csv", &csv)?;
    for (j, panel) in panels.iter().enumerate() {
        let name = format!("envelope_joint{j}");
        write_series_figure(
            &out.staged_path(&format!("{name}.svg")),
            &out.staged_path(&format!("{name}.png")),
            std::slice::from_ref(panel),
        )?;
    }
    for file in out.commit()? {
        outln!("wrote {file}")?;
    }
    Ok(())
}
