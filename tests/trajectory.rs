//! Trajectories: a constant schedule is the rest protocol's motion step for step, a stepped
//! schedule moves the arm to the next rest, the sampled spindle signals are what the muscles
//! measure, and bad schedules are errors.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

mod common;
use common::tol;
use rapier_muscles::analysis::trajectory::TrajectoryError;
use rapier_muscles::analysis::{
    simulate_schedule, simulate_to_rest, ActivationSchedule, RestCriterion,
};
use rapier_muscles::arm::{preset, Rig};
use rapier_muscles::math::Real;

const FIRST: [Real; 4] = [0.8, 0.2, 0.3, 0.6];
const SECOND: [Real; 4] = [0.2, 0.7, 0.6, 0.1];

fn rig() -> Rig {
    Rig::from_spec(&preset("two-dof").unwrap()).unwrap()
}

#[test]
fn a_constant_schedule_is_the_rest_protocols_motion_step_for_step() {
    let mut rig = rig();
    let rest = simulate_to_rest(&mut rig, &FIRST, &RestCriterion::default()).unwrap();
    assert!(rest.converged);
    let duration = rest.steps as Real * rig.dt_secs();
    let run = simulate_schedule(
        &mut rig,
        &ActivationSchedule::constant(FIRST.to_vec()),
        duration,
        7,
    )
    .unwrap();
    let last = run.samples.last().unwrap();
    // The same steps from the same start: the same bits.
    assert_eq!(last.angles_rad, rest.angles_rad);
    assert_eq!(last.tensions_n, rest.tensions_n);
    assert_eq!(run.samples[0].time_secs, 0.0);
    assert!(run.samples[0].angles_rad.iter().all(|&q| q == 0.0));
    assert_eq!(run.samples.len(), rest.steps.div_ceil(7) + 1);
    assert!(run
        .samples
        .windows(2)
        .all(|w| w[1].time_secs > w[0].time_secs));
    // At rest the arm and its muscles are still.
    for v in last.velocities_rad_per_sec.iter() {
        assert!(v.abs() < tol(1e-9, 1e-4), "{v}");
    }
    for s in &last.spindles {
        assert!(s.lengthening_velocity.abs() < tol(1e-9, 1e-4), "{s:?}");
    }
}

#[test]
fn a_stepped_schedule_follows_the_first_activations_then_rests_where_the_second_hold_it() {
    let mut rig = rig();
    let change_secs = 2.0;
    let schedule =
        ActivationSchedule::steps(vec![(0.0, FIRST.to_vec()), (change_secs, SECOND.to_vec())])
            .unwrap();
    let stepped = simulate_schedule(&mut rig, &schedule, 90.0, 1).unwrap();
    let constant = simulate_schedule(
        &mut rig,
        &ActivationSchedule::constant(FIRST.to_vec()),
        change_secs,
        1,
    )
    .unwrap();
    // Up to the change, the same motion to the bit.
    for (a, b) in stepped.samples.iter().zip(&constant.samples) {
        assert_eq!(a.angles_rad, b.angles_rad, "t = {}", a.time_secs);
        assert_eq!(a.activations, FIRST);
    }
    assert_eq!(stepped.samples.last().unwrap().activations, SECOND);
    let rest = simulate_to_rest(&mut rig, &SECOND, &RestCriterion::default()).unwrap();
    for (q, q_rest) in stepped
        .samples
        .last()
        .unwrap()
        .angles_rad
        .iter()
        .zip(&rest.angles_rad)
    {
        assert!((q - q_rest).abs() < tol(1e-8, 1e-4), "{q} vs {q_rest}");
    }
}

#[test]
fn sampled_spindles_are_what_the_muscles_measure_at_the_next_step() {
    let mut rig = rig();
    let steps = 40;
    let duration = steps as Real * rig.dt_secs();
    let run = simulate_schedule(
        &mut rig,
        &ActivationSchedule::constant(FIRST.to_vec()),
        duration,
        1,
    )
    .unwrap();
    let mut manual = self::rig();
    manual.set_activations(&FIRST).unwrap();
    let mut largest: Real = 0.0;
    for sample in &run.samples[..steps] {
        // A muscle's spindle is measured at the start of a step, from the pose and motion the
        // last step left: the sample's state.
        manual.step().unwrap();
        for (&h, s) in manual.muscle_handles().iter().zip(&sample.spindles) {
            let measured = manual.muscles[h].spindle();
            largest = largest.max((measured.length_m - s.length_m).abs());
            largest = largest.max((measured.lengthening_velocity - s.lengthening_velocity).abs());
        }
    }
    assert!(largest < tol(1e-12, 1e-5), "{largest}");
    assert!(run.samples[10].spindles[0].lengthening_velocity.abs() > 1e-4);
}

#[test]
fn bad_schedules_and_runs_are_errors() {
    let schedule = |text: &str| ActivationSchedule::from_csv_str(text);
    assert!(schedule("time_s,a,b\n0,0.1,0.2\n1.5,0.3,0.4\n").is_ok());
    for (text, needle) in [
        ("", "no rows"),
        ("0.5,0.1,0.2\n", "start at 0 s"),
        ("0,0.1,0.2\n1,0.3,0.4\n1,0.5,0.5\n", "must increase"),
        ("0,0.1,0.2\n1,0.3\n", "activations"),
        ("0,0.1,0.2\n1,x,0.4\n", "line 2"),
        ("0,0.1,0.2\nNaN,0.1,0.2\n", "must increase"),
    ] {
        let err = schedule(text).unwrap_err().to_string();
        assert!(err.contains(needle), "{text:?}: {err}");
    }
    let mut rig = rig();
    let constant = ActivationSchedule::constant(FIRST.to_vec());
    for duration in [Real::NAN, -1.0, Real::INFINITY] {
        assert!(simulate_schedule(&mut rig, &constant, duration, 1).is_err());
    }
    assert!(matches!(
        simulate_schedule(&mut rig, &constant, 1e9, 1),
        Err(TrajectoryError::TooManySamples { .. })
    ));
    // Activations the arm refuses (a count that does not match, or out of range).
    let wrong = ActivationSchedule::constant(vec![0.5; 3]);
    assert!(simulate_schedule(&mut rig, &wrong, 1.0, 1).is_err());
    let negative = ActivationSchedule::constant(vec![-0.1, 0.2, 0.3, 0.4]);
    assert!(simulate_schedule(&mut rig, &negative, 1.0, 1).is_err());
}
