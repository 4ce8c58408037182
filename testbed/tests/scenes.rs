//! Every scene builds and steps 600 frames (10 s at Rapier's default 60 Hz) without a display:
//! everything stays finite, tensions stay within what the muscles can pull, and the scenes that
//! should come to rest do, where their static models say.

use rapier_muscles::analysis::{SolverSettings, Stability};
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::rapier::prelude::*;
use rapier_muscles_testbed::overlay::muscle_polylines;
use rapier_muscles_testbed::{Drive, Scene, SceneKind};

const FRAMES: usize = 600;

fn run(kind: SceneKind, frames: usize) -> Scene {
    let mut scene = kind.build().unwrap();
    for frame in 0..frames {
        scene
            .step()
            .unwrap_or_else(|e| panic!("{}: frame {frame}: {e}", kind.name()));
        for (_, body) in scene.world.bodies.iter() {
            assert!(
                body.translation().is_finite() && body.angvel().is_finite(),
                "{}: frame {frame}: a body is not finite",
                kind.name()
            );
        }
        for (_, muscle) in scene.muscles.iter() {
            let t = muscle.tension();
            // Far above any steady tension of these arms (hundreds of N at most).
            assert!(
                t.is_finite() && t < 1e4,
                "{}: frame {frame}: tension {t}",
                kind.name()
            );
        }
    }
    scene
}

/// Largest difference between two angle lists, rad.
fn largest_gap(a: &[Real], b: &[Real]) -> Real {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, Real::max)
}

#[test]
fn the_paper_arms_come_to_the_rest_their_static_model_predicts() {
    for kind in [SceneKind::PaperOneDof, SceneKind::PaperTwoDof] {
        // The paper's muscles make the arm overdamped (its slowest mode decays by e in about
        // 2 s): 30 s, not 10, to come to rest to f32's resolution.
        let scene = run(kind, 3 * FRAMES);
        let angular = scene.largest_joint_rate();
        assert!(
            angular < 1e-3,
            "{}: still turning at {angular} rad/s",
            kind.name()
        );
        let angles = scene.angles(0);
        let rest = scene.arms[0]
            .model
            .equilibrium(&scene.activations(0), &angles, &SolverSettings::default())
            .unwrap();
        assert!(rest.converged && rest.stability == Stability::Stable);
        // f32 resolves a rest to about 1e-5 rad.
        let gap = largest_gap(&angles, &rest.angles_rad);
        assert!(
            gap < 1e-4,
            "{}: {angles:?} vs {:?}",
            kind.name(),
            rest.angles_rad
        );
        // The predicted rest, drawn as the ghost arm, is where the limbs are.
        let (ghost, converged) = scene.predicted_rest(0);
        assert!(converged);
        for ((from, to), &body) in ghost.iter().zip(&scene.arms[0].arm.bodies) {
            let pose = scene.world.bodies[body].position();
            assert!((*from - pose.translation).length() < 1e-4);
            assert!(to.is_finite());
        }
    }
}

#[test]
fn the_goal_arm_holds_its_goal_and_switches_to_pps() {
    let mut scene = run(SceneKind::GoalControl, FRAMES);
    let Drive::Goal(goal) = &scene.arms[0].drive else {
        panic!("the goal scene is driven by goals");
    };
    assert!(goal.reachable);
    let wanted: Vec<Real> = goal.goals.iter().map(|g| g.angle_rad).collect();
    let angles = scene.angles(0);
    // Multibody joints: the simulated rest is the static model's to f32 rounding.
    assert!(
        largest_gap(&angles, &wanted) < 1e-3,
        "{angles:?} vs {wanted:?}"
    );
    let angular = scene.largest_joint_rate();
    assert!(angular < 1e-3, "{angular} rad/s");
    // The linear law is an approximation: near the goal, not on it.
    if let Drive::Goal(goal) = &mut scene.arms[0].drive {
        goal.method = rapier_muscles_testbed::Method::Pps;
    }
    for _ in 0..FRAMES {
        scene.step().unwrap();
    }
    let pps_angles = scene.angles(0);
    assert!(
        largest_gap(&pps_angles, &wanted) < 0.2,
        "{pps_angles:?} vs {wanted:?}"
    );
    assert!(
        largest_gap(&pps_angles, &angles) > 1e-4,
        "PPS left the arm where it was"
    );
}

#[test]
fn the_mujoco_arm_holds_a_stiffness_from_the_middle_of_its_window() {
    // MuJoCo's force-velocity curve (vmax 1.5 optimal lengths per second) damps the approach
    // heavily: it takes tens of seconds.
    let scene = run(SceneKind::CoContraction, 10 * FRAMES);
    let Drive::Goal(goal) = &scene.arms[0].drive else {
        panic!("the co-contraction scene is driven by goals");
    };
    assert!(goal.reachable);
    let wanted: Vec<Real> = goal.goals.iter().map(|g| g.angle_rad).collect();
    let angles = scene.angles(0);
    assert!(
        largest_gap(&angles, &wanted) < 1e-3,
        "{angles:?} vs {wanted:?}"
    );
    assert!(scene.largest_joint_rate() < 1e-3);
    // Stiff or floppy on command: the window at the goal pose is wide.
    let window = scene.arms[0].model.stiffness_window(&wanted).unwrap();
    for j in 0..wanted.len() {
        assert!(window.ratio(j).unwrap() > 2.0, "{window:?}");
    }
}

#[test]
fn the_ragdolls_land_and_hold_their_poses() {
    let scene = run(SceneKind::Ragdoll, FRAMES);
    for (i, arm) in scene.arms.iter().enumerate() {
        let torso = &scene.world.bodies[arm.arm.base];
        // Dropped with its shoulder 1.2 m or more up: standing on the ground (its bottom 0.7 m
        // below the shoulder, the ground's top at -0.1 m), upright.
        let shoulder = torso.translation();
        assert!((shoulder.y - 0.6).abs() < 1e-3, "torso {i} at {shoulder:?}");
        assert!(torso.rotation().angle().abs() < 1e-3, "torso {i} tipped");
        assert!(torso.linvel().length() < 1e-2, "torso {i} moves");
        let Drive::Goal(goal) = &arm.drive else {
            panic!("ragdolls are driven by goals");
        };
        let wanted: Vec<Real> = goal.goals.iter().map(|g| g.angle_rad).collect();
        let angles = scene.angles(i);
        assert!(
            largest_gap(&angles, &wanted) < 1e-2,
            "arm {i}: {angles:?} vs {wanted:?}"
        );
    }
}

#[test]
fn the_hung_humanoid_takes_each_of_its_poses() {
    // Each limb starts hanging straight and has 12 s to reach each pose (the goal moves there
    // over 8 s): within 1e-2 rad by the end of each, as the ragdolls (the rest's precision is
    // `tests/humanoid.rs`'s). The first pose is checked by `run`'s bounds as well.
    let mut frame = 700;
    let mut scene = run(SceneKind::Humanoid, frame);
    assert_eq!(scene.arms.len(), 2);
    for pose in 0..3 {
        // 30 s a pose at 60 Hz; a third of a second before the next one starts.
        while frame < 1800 * (pose + 1) - 20 {
            scene.step().unwrap();
            frame += 1;
        }
        for (i, arm) in scene.arms.iter().enumerate() {
            let Drive::Goal(goal) = &arm.drive else {
                panic!("the humanoid is driven by goals");
            };
            assert!(goal.reachable, "limb {i}, pose {pose}");
            let wanted: Vec<Real> = goal.goals.iter().map(|g| g.angle_rad).collect();
            let angles = scene.angles(i);
            let gap = largest_gap(&angles, &wanted);
            eprintln!("limb {i}, pose {pose}: {gap:.1e} rad off {wanted:?}");
            assert!(
                gap < 1e-2,
                "limb {i}, pose {pose}: {angles:?} vs {wanted:?}"
            );
        }
    }
}

#[test]
fn the_crowd_sways_after_its_goals() {
    let scene = run(SceneKind::Crowd, FRAMES);
    assert_eq!(scene.arms.len(), 100);
    assert_eq!(muscle_polylines(&scene).len(), 400);
    // The arms are overdamped (the muscles' dashpots) and follow the swaying goal (amplitudes
    // 0.1 and 0.4 rad, period 10 s) about 1 s behind: the error stays below 1.2 s x the
    // goal's largest speed, plus a margin.
    let omega = std::f64::consts::TAU as Real / 10.0;
    let bounds = [1.2 * omega * 0.1 + 0.02, 1.2 * omega * 0.4 + 0.02];
    for (i, arm) in scene.arms.iter().enumerate() {
        let Drive::Goal(goal) = &arm.drive else {
            panic!("the crowd is driven by goals");
        };
        for ((g, angle), bound) in goal.goals.iter().zip(scene.angles(i)).zip(bounds) {
            assert!(
                (angle - g.angle_rad).abs() < bound,
                "arm {i}: {angle} rad, goal {} rad",
                g.angle_rad
            );
        }
    }
}

#[test]
fn the_ghost_follows_the_activations() {
    // The predicted rest is solved again when the activations change, and only then.
    let mut scene = SceneKind::PaperTwoDof.build().unwrap();
    let solve = |scene: &Scene| {
        let rest = scene.arms[0]
            .model
            .equilibrium(
                &scene.activations(0),
                &scene.angles(0),
                &SolverSettings::default(),
            )
            .unwrap();
        scene.limbs_at(0, &rest.angles_rad)
    };
    let (first, _) = scene.predicted_rest(0);
    assert_eq!(first, solve(&scene));
    let Drive::Held(activations) = &mut scene.arms[0].drive else {
        panic!("the paper arm holds its activations");
    };
    activations[0] += 0.3;
    scene.step().unwrap();
    let (moved, converged) = scene.predicted_rest(0);
    assert!(converged);
    assert_eq!(moved, solve(&scene));
    assert!(
        (moved[0].1 - first[0].1).length() > 1e-3,
        "the ghost did not move"
    );
}

#[test]
fn the_crowd_shares_the_first_arms_pps_calibration() {
    // The arms are one arm translated: the first arm's calibration (nearest the origin, where
    // f32 positions are finest) serves all of them.
    use rapier_muscles::analysis::pps::{calibrate_model, joint_pairs, CalibrationSettings};
    let scene = SceneKind::Crowd.build().unwrap();
    let spec = rapier_muscles::arm::two_dof();
    let pairs: Vec<(usize, usize)> = joint_pairs(&spec)
        .unwrap()
        .iter()
        .map(|p| (p.flexor, p.extensor))
        .collect();
    let first = &scene.arms[0].model;
    let own = calibrate_model(first, &pairs, &CalibrationSettings::default()).unwrap();
    for arm in &scene.arms {
        let Drive::Goal(goal) = &arm.drive else {
            panic!("the crowd's arms follow goals");
        };
        assert_eq!(goal.pps(), Some(&own.controller));
    }
}

#[test]
fn every_scene_is_in_the_list_by_name_and_slug() {
    for kind in SceneKind::ALL {
        assert_eq!(SceneKind::from_name(kind.name()), Some(kind));
        assert_eq!(SceneKind::from_name(kind.slug()), Some(kind));
    }
}

/// The testbed's mouse joint (`rapier_testbed2d`'s `grab.rs`, private there): no axis locked,
/// a position motor on each linear axis of 1000 N/m and 50 N s/m pulling the picked point to
/// a kinematic body at the cursor.
fn mouse_joint(local_anchor: Vector) -> GenericJoint {
    GenericJointBuilder::new(JointAxesMask::empty())
        .local_anchor2(local_anchor)
        .motor_position(JointAxis::LinX, 0.0, 1000.0, 50.0)
        .motor_position(JointAxis::LinY, 0.0, 1000.0, 50.0)
        .into()
}

#[test]
fn a_dragged_humanoid_limb_comes_back_to_its_pose() {
    // Pose 0 is held from 8 s to 30 s. At 12 s both limbs are grabbed at their tips as the
    // testbed's mouse does, pulled 0.25 m forward (+x, the way the figure faces) over 0.5 s,
    // held there 0.5 s and let go. Each comes back within 1e-2 rad of its goal for good within
    // 8 s (watched for 9 s, which ends before the next pose). It is the muscles' own decay:
    // the MuJoCo elbow holds this pose with at most -8.9 N m/rad against its force-velocity
    // damping, about 2 s per e-fold (the arm is back in 6.9 s, the leg in 3.1 s; damping
    // compensation makes the leg ring for longer, so the scene does not use it).
    const SECOND: usize = 60;
    let mut scene = run(SceneKind::Humanoid, 12 * SECOND);
    let wanted: Vec<Vec<Real>> = scene
        .arms
        .iter()
        .map(|arm| {
            let Drive::Goal(goal) = &arm.drive else {
                panic!("the humanoid is driven by goals");
            };
            goal.goals.iter().map(|g| g.angle_rad).collect()
        })
        .collect();
    let mut grabs = Vec::new();
    for (limb, wanted) in wanted.iter().enumerate() {
        let angles = scene.angles(limb);
        assert!(
            largest_gap(&angles, wanted) < 1e-2,
            "limb {limb} not at its pose"
        );
        let tip_body = *scene.arms[limb].arm.bodies.last().unwrap();
        let (_, tip) = *scene.limbs_at(limb, &angles).last().unwrap();
        let local = scene.world.bodies[tip_body]
            .position()
            .inverse_transform_point(tip);
        let mouse = scene
            .world
            .insert_body(RigidBodyBuilder::kinematic_position_based().translation(tip));
        scene
            .world
            .insert_impulse_joint(mouse, tip_body, mouse_joint(local));
        grabs.push((mouse, tip));
    }
    let mut farthest: [Real; 2] = [0.0; 2];
    for frame in 1..=SECOND {
        let along = (frame as Real / (SECOND / 2) as Real).min(1.0);
        for &(mouse, tip) in &grabs {
            let target = tip + Vector::new(0.25 * along, 0.0);
            scene.world.bodies[mouse].set_next_kinematic_translation(target);
        }
        scene.step().unwrap();
        for (limb, far) in farthest.iter_mut().enumerate() {
            *far = far.max(largest_gap(&scene.angles(limb), &wanted[limb]));
        }
    }
    for &(mouse, _) in &grabs {
        scene.world.remove_body(mouse);
    }
    // Per limb, the start of its last stretch within 1e-2 rad, s after the release.
    let mut back_s: [Option<Real>; 2] = [None; 2];
    for frame in 1..=9 * SECOND {
        scene.step().unwrap();
        for (limb, back) in back_s.iter_mut().enumerate() {
            if largest_gap(&scene.angles(limb), &wanted[limb]) >= 1e-2 {
                *back = None;
            } else if back.is_none() {
                *back = Some(frame as Real / SECOND as Real);
            }
        }
    }
    for limb in 0..2 {
        let (far, back) = (farthest[limb], back_s[limb]);
        eprintln!("limb {limb}: dragged {far:.2} rad off, back in {back:?} s");
        assert!(far > 0.2, "limb {limb}: the drag moved it only {far} rad");
        assert!(
            back.is_some_and(|s| s <= 8.0),
            "limb {limb}: back in {back:?} s after the drag"
        );
    }
}
