//! Wall-clock cost of the muscles on a step, measured against the same world without them in one
//! process: `cargo run --release --example step_ab -- ARM [ROUNDS]` with `ARM` a preset name or
//! `chain-N`.
//!
//! Six worlds of the arm are stepped in interleaved chunks of 5000 steps, `ROUNDS` times each
//! (default 400), in a rotating order, so that the machine's drifts and bursts of load hit all
//! six alike:
//! - `rapier`: the world alone, at its initial pose (what the criterion `rapier_only` benches
//!   step);
//! - `muscles`: `Rig::step` (muscles, world, subnormal flush) with the activations of
//!   `step_loop` (0.7/0.3 alternating), brought to rest first;
//! - `frozen`: a world brought to rest by its muscles as `muscles`, then stepped without them (the
//!   physics step and the subnormal flush `Rig::step` does, without which a resting arm's step
//!   slows down, see `arm::flush_subnormal_velocities`): the joint springs keep the muscles' last
//!   generalized forces, so this is Rapier's own step in the muscle world, at the rest pose;
//! - `posed`: the world alone, posed at the angles where `muscles` rests (whether Rapier's own
//!   step depends on the pose);
//! - `twice`: as `muscles`, with one more `MuscleSet::step` right before `Rig::step`'s. The
//!   second call finds the muscle step's code and data where the first left them, so
//!   `twice - muscles` is what a muscle step costs in a warm cache, and `muscles - frozen` what
//!   it costs between physics steps (with `Rig::step`'s own work). At rest the extra Hill step
//!   holds each tension where it is (the rest tension is the fixed point of either), so the arm
//!   rests where `muscles` does;
//! - `floor`: as `frozen`, with the muscles stepped by `Floor` before each physics step: the
//!   same physics as `MuscleSet::step` (the joint-space paths, the exact Hill steps, the carrier
//!   springs), compiled for this arm into flat arrays and checking nothing. No step of these
//!   muscles can do less, so `floor / rapier` bounds what any implementation of the muscle step
//!   can reach on this machine. Only for arms whose muscles each span one revolute joint of one
//!   multibody (every preset but the biarticular one, and the chains); the others skip it.
//!
//! It prints the per-step time of each (the fastest chunk, and the 10th and 50th percentiles),
//! the ratios `muscles / rapier`, `frozen / rapier`, `muscles / frozen`, `posed / rapier` and
//! `floor / rapier`, the differences `muscles - frozen`, `twice - muscles` and `floor - frozen`
//! in ns, and how far the `floor` world rests from the `muscles` one (it fails if that is more
//! than rounding: the floor would not be the same physics). On a shared machine
//! criterion's separate runs of each bench drift by more than the effect; chunks interleaved in
//! one process do not (see BENCHMARKS.md).
use rapier_muscles::actuation::CARRIER_STIFFNESS;
use rapier_muscles::arm::{
    flush_subnormal_velocities, preset_or_chain, ArmSpec, Rig, PRESET_NAMES,
};
use rapier_muscles::hill::HillStep;
use rapier_muscles::math::{cross, Real, Vector};
use rapier_muscles::rapier::dynamics::{
    JointAxesMask, Multibody, MultibodyIndex, MultibodyJointSet, MultibodyLink,
};
use std::process::ExitCode;
use std::time::Instant;

const CHUNK_STEPS: usize = 5000;

/// How far the `floor` world may rest from the `muscles` one, rad: 64 ulps of 1 rad (1.4e-14 in
/// f64, 7.6e-6 in f32). Both evaluate the same formulas, so an order of operations that differs
/// would move a rest by a few ulps, and they rest at the same angles to the bit in both
/// precisions. A physics that differs moves it by far more: an error of 1 um in one two-dof
/// muscle's stretch moves the floor world 7.6e-6 rad within one round (f64).
const FLOOR_REST_TOLERANCE_RAD: Real = 64.0 * Real::EPSILON;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (arm, rounds) = match args.as_slice() {
        [arm] => (arm, "400"),
        [arm, rounds] => (arm, rounds.as_str()),
        _ => {
            eprintln!("usage: step_ab ARM (preset or chain-N) [ROUNDS]");
            return ExitCode::from(2);
        }
    };
    let Ok(rounds @ 1..) = rounds.parse::<usize>() else {
        eprintln!("ROUNDS must be a whole number above 0, got {rounds:?}");
        return ExitCode::from(2);
    };
    let Some(spec) = preset_or_chain(arm) else {
        eprintln!(
            "unknown arm {arm:?}: a preset ({}) or chain-N",
            PRESET_NAMES.join(", ")
        );
        return ExitCode::from(2);
    };
    match measure(&spec, rounds) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}

/// A rig of `spec` whose muscles at `step_loop`'s activations have brought it to rest.
fn resting_rig(spec: &ArmSpec) -> Result<Rig, String> {
    let mut rig = Rig::from_spec(spec).map_err(|e| e.to_string())?;
    let activations: Vec<Real> = (0..spec.muscles.len())
        .map(|i| if i % 2 == 0 { 0.7 } else { 0.3 })
        .collect();
    rig.set_activations(&activations)
        .map_err(|e| e.to_string())?;
    for _ in 0..3000 {
        rig.step().map_err(|e| e.to_string())?;
    }
    Ok(rig)
}

/// The multibody of `rig`'s arm (the one its first joint is in).
fn arm_multibody(rig: &Rig) -> Result<MultibodyIndex, String> {
    rig.joints()
        .first()
        .and_then(|joint| rig.world.multibody_joints.rigid_body_link(joint.child))
        .map(|link| link.multibody)
        .ok_or_else(|| "the arm has no joint".to_string())
}

fn measure(spec: &ArmSpec, rounds: usize) -> Result<(), String> {
    let mut bare = Rig::from_spec(spec).map_err(|e| e.to_string())?;
    let mut muscles = resting_rig(spec)?;
    let mut frozen = resting_rig(spec)?;
    let frozen_arm = arm_multibody(&frozen)?;
    let mut posed = Rig::from_spec(spec).map_err(|e| e.to_string())?;
    let rest_angles = muscles.joint_angles().map_err(|e| e.to_string())?;
    posed
        .set_joint_angles(&rest_angles)
        .map_err(|e| e.to_string())?;
    let mut twice = resting_rig(spec)?;
    let dt_secs = twice.dt_secs();
    let mut floor_rig = resting_rig(spec)?;
    let mut floor = match Floor::new(&floor_rig) {
        Ok(floor) => Some(floor),
        Err(why) => {
            println!("no floor world for {}: {why}", spec.name);
            None
        }
    };
    let names = ["rapier", "muscles", "frozen", "posed", "twice", "floor"];
    let worlds = if floor.is_some() { 6 } else { 5 };
    let mut times_us: [Vec<f64>; 6] = Default::default();
    for round in 0..rounds {
        for offset in 0..worlds {
            let which = (round + offset) % worlds;
            let start = Instant::now();
            for _ in 0..CHUNK_STEPS {
                match which {
                    0 => bare.world.step(),
                    1 => muscles.step().map_err(|e| e.to_string())?,
                    2 => {
                        frozen.world.step();
                        flush_subnormal_velocities(&mut frozen.world.multibody_joints, frozen_arm);
                    }
                    3 => posed.world.step(),
                    4 => {
                        let world = &mut twice.world;
                        twice
                            .muscles
                            .step(dt_secs, &mut world.bodies, &mut world.multibody_joints)
                            .map_err(|e| e.to_string())?;
                        twice.step().map_err(|e| e.to_string())?;
                    }
                    _ => {
                        if let Some(floor) = &mut floor {
                            let world = &mut floor_rig.world;
                            floor.step(&mut world.multibody_joints);
                            world.step();
                            flush_subnormal_velocities(
                                &mut world.multibody_joints,
                                floor.multibody,
                            );
                        }
                    }
                }
            }
            times_us[which].push(start.elapsed().as_secs_f64() / CHUNK_STEPS as f64 * 1e6);
        }
    }
    for times in &mut times_us {
        times.sort_by(f64::total_cmp);
    }
    let at = |which: usize, fraction: f64| {
        let times = &times_us[which];
        times[((times.len() - 1) as f64 * fraction) as usize]
    };
    println!("us per step over {rounds} chunks of {CHUNK_STEPS} steps each:");
    for (which, name) in names.iter().enumerate().take(worlds) {
        println!(
            "  {name:8} fastest {:.4}  p10 {:.4}  p50 {:.4}",
            at(which, 0.0),
            at(which, 0.1),
            at(which, 0.5)
        );
    }
    for (label, fraction) in [("fastest", 0.0), ("p10", 0.1), ("p50", 0.5)] {
        println!(
            "  {label:8} muscles / rapier {:.4}  frozen / rapier {:.4}  muscles / frozen {:.4}  \
             posed / rapier {:.4}",
            at(1, fraction) / at(0, fraction),
            at(2, fraction) / at(0, fraction),
            at(1, fraction) / at(2, fraction),
            at(3, fraction) / at(0, fraction)
        );
        println!(
            "  {:8} muscles - frozen {:.1} ns  twice - muscles {:.1} ns",
            "",
            (at(1, fraction) - at(2, fraction)) * 1e3,
            (at(4, fraction) - at(1, fraction)) * 1e3
        );
        if floor.is_some() {
            println!(
                "  {:8} floor / rapier {:.4}  floor - frozen {:.1} ns",
                "",
                at(5, fraction) / at(0, fraction),
                (at(5, fraction) - at(2, fraction)) * 1e3
            );
        }
    }
    if floor.is_some() {
        // The floor is the same physics: it rests where the muscles do (to rounding).
        let muscle_angles = muscles.joint_angles().map_err(|e| e.to_string())?;
        let floor_angles = floor_rig.joint_angles().map_err(|e| e.to_string())?;
        let apart_rad = muscle_angles
            .iter()
            .zip(&floor_angles)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, Real::max);
        println!("  the floor world rests {apart_rad:e} rad from the muscles one (largest joint)");
        let all_finite = floor_angles
            .iter()
            .chain(&muscle_angles)
            .all(|a| a.is_finite());
        if !all_finite || apart_rad > FLOOR_REST_TOLERANCE_RAD {
            return Err(format!(
                "the floor world rests at {floor_angles:?} rad, the muscles one at \
                 {muscle_angles:?}: the floor is not the muscle step's physics, and its figures \
                 mean nothing"
            ));
        }
    }
    Ok(())
}

/// One muscle of [`Floor`]: a length on the links plus one segment over one revolute joint.
struct FloorMuscle {
    /// The joint's child link in the multibody.
    link_id: usize,
    /// The joint's degree of freedom (its index in the generalized velocities).
    dof: usize,
    /// The segment's end on the parent link, in the parent's frame, m.
    parent_point: Vector,
    /// The segment's end on the child link, in the child's frame, m.
    child_point: Vector,
    /// The joint's anchor in the parent's frame, m.
    anchor: Vector,
    /// The length of the segments that lie on one link, m.
    fixed_length_m: Real,
    rest_length_m: Real,
    activation: Real,
    tension: Real,
    hill: HillStep,
}

/// The muscle step of one arm compiled into flat arrays: for each muscle the joint-space path
/// (`rapier_muscles::joint_path`'s arithmetic), the exact Hill step and the generalized force,
/// then one carrier spring per joint, written as `MuscleSet::step` writes it when the user has
/// no spring of their own. It checks nothing: an edit of the world, a user spring or a NaN
/// would go unnoticed. It is a measuring stick, not an alternative.
struct Floor {
    multibody: MultibodyIndex,
    muscles: Vec<FloorMuscle>,
    /// The child link and the spring axis of each degree of freedom.
    dofs: Vec<(usize, usize)>,
    /// The generalized forces of this step, one per degree of freedom, N m.
    tau: Vec<Real>,
}

impl Floor {
    /// The floor of `rig`'s muscles, with their current tensions and activations; an error names
    /// what it cannot compile.
    fn new(rig: &Rig) -> Result<Self, String> {
        let set = &rig.world.multibody_joints;
        let arm = arm_multibody(rig)?;
        let multibody = set.get_multibody(arm).ok_or("the arm has no multibody")?;
        let muscles = rig
            .muscles
            .iter()
            .map(|(_, muscle)| {
                let mut fixed_length_m = 0.0;
                let mut hinge = None;
                let mut previous: Option<(usize, Vector)> = None;
                for attachment in muscle.attachments() {
                    let link = set
                        .rigid_body_link(attachment.body)
                        .filter(|link| link.multibody == arm)
                        .ok_or_else(|| format!("{} pulls on a body off the arm", muscle.name()))?;
                    let point = attachment.local_point;
                    if let Some((previous_id, previous_point)) = previous {
                        if previous_id == link.id {
                            fixed_length_m += (point - previous_point).length();
                        } else if hinge.is_some() {
                            return Err(format!("{} spans more than one joint", muscle.name()));
                        } else {
                            hinge = Some(
                                floor_hinge(
                                    multibody,
                                    (previous_id, previous_point),
                                    (link.id, point),
                                )
                                .ok_or_else(|| {
                                    format!("{} spans more than a revolute joint", muscle.name())
                                })?,
                            );
                        }
                    }
                    previous = Some((link.id, point));
                }
                let (link_id, dof, parent_point, child_point, anchor) =
                    hinge.ok_or_else(|| format!("{} spans no joint", muscle.name()))?;
                Ok(FloorMuscle {
                    link_id,
                    dof,
                    parent_point,
                    child_point,
                    anchor,
                    fixed_length_m,
                    rest_length_m: muscle.rest_length_m(),
                    activation: muscle.activation(),
                    tension: muscle.tension(),
                    hill: HillStep::new(*muscle.params(), rig.dt_secs()),
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        if multibody.root().joint().ndofs() != 0 {
            return Err("the arm's root is free".into());
        }
        let mut dofs = vec![None; multibody.ndofs()];
        for (id, link) in multibody.links().enumerate().skip(1) {
            if !is_revolute(link) {
                return Err("the arm has a joint that is not revolute".into());
            }
            // The free axis of the joint: its spring's.
            let axis = (0..3).find(|axis| (link.joint.data.locked_axes.bits() >> axis) & 1 == 0);
            dofs[link.assembly_id()] = axis.map(|axis| (id, axis));
        }
        let dofs = dofs
            .into_iter()
            .collect::<Option<Vec<_>>>()
            .ok_or("a degree of freedom of the arm has no joint")?;
        Ok(Self {
            multibody: arm,
            muscles,
            tau: vec![0.0; dofs.len()],
            dofs,
        })
    }

    /// The muscle step: out of line, so that it is one piece of code as `MuscleSet::step` is.
    #[inline(never)]
    fn step(&mut self, multibodies: &mut MultibodyJointSet) {
        let Some(multibody) = multibodies.get_multibody_mut(self.multibody) else {
            return;
        };
        let tau = &mut self.tau[..];
        tau.fill(0.0);
        let velocities = multibody.generalized_velocity();
        let velocities = velocities.as_slice();
        for muscle in &mut self.muscles {
            let Some(link) = multibody.link(muscle.link_id) else {
                continue;
            };
            let child_in_parent = link.local_to_parent().transform_point(muscle.child_point);
            let delta = child_in_parent - muscle.parent_point;
            let segment_length_m = delta.length();
            let dl_dq = cross(child_in_parent - muscle.anchor, delta) / segment_length_m;
            let velocity = dl_dq * velocities[muscle.dof];
            let stretch_m = muscle.fixed_length_m + segment_length_m - muscle.rest_length_m;
            muscle.tension =
                muscle
                    .hill
                    .step_tension(muscle.tension, stretch_m, velocity, muscle.activation);
            tau[muscle.dof] -= muscle.tension * dl_dq;
        }
        for (&tau, &(link_id, axis)) in tau.iter().zip(&self.dofs) {
            if let Some(link) = multibody.link_mut(link_id) {
                let q = link.joint.coords()[axis];
                link.joint
                    .set_spring(axis, CARRIER_STIFFNESS, q + tau / CARRIER_STIFFNESS);
            }
        }
    }
}

/// The hinge between two consecutive attachment points `(link, point)` on two links of
/// `multibody`: (child link, its degree of freedom, the parent's point, the child's point, the
/// joint's anchor in the parent), if one link is the other's parent over a revolute joint.
fn floor_hinge(
    multibody: &Multibody,
    (first_id, first_point): (usize, Vector),
    (second_id, second_point): (usize, Vector),
) -> Option<(usize, usize, Vector, Vector, Vector)> {
    let second = multibody.link(second_id)?;
    let (child_id, parent_point, child_point) = if second.parent_id() == Some(first_id) {
        (second_id, first_point, second_point)
    } else if multibody.link(first_id)?.parent_id() == Some(second_id) {
        (first_id, second_point, first_point)
    } else {
        return None;
    };
    let child = multibody.link(child_id)?;
    is_revolute(child).then(|| {
        (
            child_id,
            child.assembly_id(),
            parent_point,
            child_point,
            child.joint.data.local_frame1.translation,
        )
    })
}

/// `true` if the link's joint is a revolute joint.
fn is_revolute(link: &MultibodyLink) -> bool {
    link.joint().ndofs() == 1 && link.joint.data.locked_axes == JointAxesMask::LOCKED_REVOLUTE_AXES
}
