//! What MuJoCo's muscle buys: the stiffness window the muscles can hold each pose of a grid
//! with, for the paper's 1DOF arm and for a game arm (two links, 1 kg limbs, gravity), the
//! linear model against MuJoCo's.
#![cfg(feature = "f64")]

use rapier_muscles::analysis::StiffnessWindow;
use rapier_muscles::arm::{one_dof, two_dof, ArmSpec, Rig};
use rapier_muscles::model::ArmModel;

fn game_arm(strength: f64, mujoco_range: Option<[f64; 2]>) -> ArmSpec {
    let mut spec = match mujoco_range {
        Some(range) => two_dof().with_mujoco_muscles(1.0, range),
        None => two_dof(),
    };
    for body in &mut spec.bodies {
        body.mass_kg = 1.0;
    }
    spec.simulation.gravity = Some([0.0, -9.81]);
    spec.with_strength(strength)
}

fn windows(spec: &ArmSpec) -> Vec<StiffnessWindow> {
    let model = ArmModel::of_rig(&Rig::from_spec(spec).unwrap()).unwrap();
    let grid = [-1.2, -0.8, -0.4, 0.0, 0.4, 0.8, 1.2];
    let mut out = Vec::new();
    for &q0 in &grid {
        for &q1 in &grid {
            out.push(model.stiffness_window(&[q0, q1]).unwrap());
        }
    }
    out
}

/// (poses held, held stably, smallest central window, median central window).
fn summary(windows: &[StiffnessWindow]) -> (usize, usize, f64, f64) {
    let held = windows.iter().filter(|w| w.balanced).count();
    let stably = windows.iter().filter(|w| w.held_stably()).count();
    let mut central: Vec<f64> = windows
        .iter()
        .filter(|w| w.angles_rad.iter().all(|a| a.abs() <= 0.4 + 1e-12))
        .map(|w| {
            (0..2)
                .map(|j| w.ratio(j).unwrap_or(1.0))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    central.sort_by(f64::total_cmp);
    (held, stably, central[0], central[central.len() / 2])
}

fn grid() -> (Vec<Vec<f64>>, Vec<usize>) {
    let axis = [-1.2, -0.8, -0.4, 0.0, 0.4, 0.8, 1.2];
    let poses: Vec<Vec<f64>> = axis
        .iter()
        .flat_map(|&q0| axis.iter().map(move |&q1| vec![q0, q1]))
        .collect();
    let central = (0..poses.len())
        .filter(|&i| poses[i].iter().all(|a| a.abs() <= 0.4 + 1e-12))
        .collect();
    (poses, central)
}

#[test]
fn mujoco_muscles_hold_the_game_arm_over_the_grid_with_wide_windows() {
    // The linear model: 26 of 49 poses, central windows of 1.07 at the least (median 1.29).
    let (held, stably, smallest, median) = summary(&windows(&game_arm(300.0, None)));
    eprintln!("x300 linear: {held} held, {stably} stably, central windows >= {smallest:.3} (median {median:.3})");
    assert!(held == 26 && smallest < 1.1);
    // MuJoCo's default range: every pose held, few stably (co-contraction on the plateau and
    // the descending limb takes stiffness away).
    let (held, stably, ..) = summary(&windows(&game_arm(300.0, Some([0.75, 1.05]))));
    eprintln!("x300 mujoco [0.75, 1.05]: {held} held, {stably} stably");
    assert!(held == 49 && stably < 20);
    // The range the docs recommend, on the ascending limb.
    let (held, stably, smallest, median) = summary(&windows(&game_arm(300.0, Some([0.65, 0.95]))));
    eprintln!("x300 mujoco [0.65, 0.95]: {held} held, {stably} stably, central windows >= {smallest:.3} (median {median:.3})");
    assert!(held >= 45 && smallest > 2.0);
    let (held, stably, smallest, median) = summary(&windows(&game_arm(1000.0, Some([0.65, 0.95]))));
    eprintln!("x1000 mujoco [0.65, 0.95]: {held} held, {stably} stably, central windows >= {smallest:.3} (median {median:.3})");
    assert!(held == 49 && stably == 49 && smallest >= 5.0);
}

#[test]
fn the_best_range_holds_at_least_as_much_as_the_recommended_one() {
    let (poses, central) = grid();
    let spec = game_arm(1000.0, Some([0.65, 0.95]));
    let model = ArmModel::of_rig(&Rig::from_spec(&spec).unwrap()).unwrap();
    let (range, windows) = model.best_mujoco_range(0.3, &poses, &central).unwrap();
    let (held, stably, smallest, median) = summary(&windows);
    eprintln!("x1000 best range {range:?}: {held} held, {stably} stably, central windows >= {smallest:.3} (median {median:.3})");
    assert!(stably == 49 && smallest >= 6.9, "{range:?}");
}

#[test]
fn the_papers_1dof_arm_with_either_model() {
    let axis = [-1.2, -0.8, -0.4, 0.0, 0.4, 0.8, 1.2];
    let one = |spec: &ArmSpec| {
        let model = ArmModel::of_rig(&Rig::from_spec(spec).unwrap()).unwrap();
        axis.iter()
            .map(|&q| model.stiffness_window(&[q]).unwrap())
            .collect::<Vec<_>>()
    };
    let linear = one(&one_dof());
    let mujoco = one(&one_dof().with_mujoco_muscles(1.0, [0.65, 0.95]));
    for (l, m) in linear.iter().zip(&mujoco) {
        eprintln!(
            "1DOF q {:+.1}: linear {:?} (window {:.2}), mujoco {:?} (window {:.2})",
            l.angles_rad[0],
            l.stiffness[0],
            l.smallest_ratio(),
            m.stiffness[0],
            m.smallest_ratio()
        );
    }
    // The linear model at 0 rad: -0.0870 to -0.0503 N m/rad (a ratio of 1.7); it cannot be
    // made compliant. MuJoCo's muscles relax to no stiffness at all (no gravity to hold).
    let [stiffest, softest] = linear[3].stiffness[0].unwrap();
    assert!(
        (stiffest + 0.0870).abs() < 1e-4 && (softest + 0.0503).abs() < 1e-4,
        "{stiffest} {softest}"
    );
    let [_, softest] = mujoco[3].stiffness[0].unwrap();
    assert!(softest > -1e-8, "{softest}");
}
