//! Passivity: with every activation 0 and the arm set moving, kinetic energy plus the muscles'
//! stored elastic energy (`HillParams::stored_energy`) never increases, over 1e5 steps, with the
//! tension held over each step (explicit) and with the muscles' linearisation solved by Rapier
//! (implicit).
#![cfg(feature = "f64")]

mod common;

use common::bodies::body_twist;
use rapier_muscles::actuation::Coupling;
use rapier_muscles::arm::{preset, Rig};

fn total_energy(rig: &Rig) -> f64 {
    let mut energy = 0.0;
    for spec in &rig.spec().bodies {
        let handle = rig.body(&spec.name).unwrap();
        let twist = body_twist(
            handle,
            &rig.world.bodies[handle],
            &rig.world.multibody_joints,
        );
        energy += 0.5 * spec.mass_kg * twist.linear.length_squared()
            + 0.5 * spec.inertia() * twist.angular * twist.angular;
    }
    let lengths = rig.muscle_lengths().unwrap();
    for (&h, length) in rig.muscle_handles().iter().zip(lengths) {
        let m = &rig.muscles[h];
        energy += m
            .model()
            .linear()
            .expect("the paper's arms are linear")
            .stored_energy(m.tension(), length - m.rest_length_m());
    }
    energy
}

#[test]
fn no_energy_from_nothing_with_either_coupling() {
    let arms = [
        ("one-dof", vec![0.0], vec![3.0]),
        ("one-dof", vec![0.6], vec![-2.0]),
        ("two-dof", vec![0.0, 0.0], vec![3.0, -2.0]),
        ("two-dof", vec![-0.5, 0.8], vec![1.0, 4.0]),
        ("two-dof-biarticular", vec![0.3, -0.3], vec![-2.5, 2.5]),
    ];
    let cases = [Coupling::Explicit, Coupling::Implicit]
        .into_iter()
        .flat_map(|c| arms.iter().cloned().map(move |a| (c, a)));
    for (coupling, (arm, pose, speeds)) in cases {
        let mut spec = preset(arm).unwrap();
        spec.simulation.coupling = coupling;
        let mut rig = Rig::from_spec(&spec).unwrap();
        rig.set_joint_angles(&pose).unwrap();
        let dofs: Vec<usize> = rig.joints().iter().map(|j| j.dof).collect();
        let multibody = rig.multibody();
        let mb = rig
            .world
            .multibody_joints
            .get_multibody_mut(multibody)
            .unwrap();
        for (dof, speed) in dofs.iter().zip(&speeds) {
            mb.generalized_velocity_mut()[*dof] = *speed;
        }
        let start = total_energy(&rig);
        assert!(start > 1e-3);
        let mut previous = start;
        let mut largest_increase: f64 = 0.0;
        for step in 0..100_000 {
            rig.step().unwrap();
            let now = total_energy(&rig);
            largest_increase = largest_increase.max(now - previous);
            assert!(
                now <= previous + 1e-12 * start,
                "{arm} {pose:?} {coupling:?}: energy rose from {previous} to {now} at step {step}"
            );
            previous = now;
        }
        assert!(
            previous < 1e-6 * start,
            "{arm}: energy did not dissipate ({previous})"
        );
        eprintln!("{arm} {pose:?} {coupling:?}: E0 = {start:.3e} J, largest one-step increase {largest_increase:.1e} J");
    }
}
