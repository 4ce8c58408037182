//! Property tests over random parameters, activations, poses and paths.
#![cfg(feature = "f64")]

mod common;

use proptest::prelude::*;
use rapier_muscles::arm::{preset, Rig};
use rapier_muscles::hill::HillParams;
use rapier_muscles::math::Vector;
use rapier_muscles::muscle::{MuscleBuilder, MuscleSet, RestLength};
use rapier_muscles::rapier::prelude::*;

fn params() -> impl Strategy<Value = HillParams> {
    (0.1f64..100.0, 0.1f64..100.0, 0.05f64..50.0).prop_map(|(kp, ks, b)| HillParams { kp, ks, b })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    /// The exact step never pushes, never overflows, and stays within the drive's reach.
    #[test]
    fn hill_tension_is_finite_non_negative_and_bounded(
        p in params(),
        tension in 0.0f64..10.0,
        stretch in -1.0f64..1.0,
        rate in -10.0f64..10.0,
        activation in 0.0f64..5.0,
        dt in 1e-6f64..10.0,
    ) {
        let t = p.step_tension(tension, stretch, rate, activation, dt);
        prop_assert!(t.is_finite() && t >= 0.0);
        // The forcing g (Kp x(t) + b v + A) over the step bounds how high T can go.
        let g = p.gain();
        let drive_max = g * (p.kp * (stretch + rate.max(0.0) * dt) + p.b * rate + activation);
        prop_assert!(t <= tension.max(drive_max) + 1e-9 * (1.0 + tension.abs() + drive_max.abs()));
    }
}

/// A random point in a body frame.
fn point() -> impl Strategy<Value = [f64; 2]> {
    [-0.5f64..0.5, -0.5f64..0.5]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// A muscle between two free dynamic bodies exerts no net force and no net torque on the pair
    /// (internal force, Newton's third law), and every force is finite.
    #[test]
    fn a_muscle_between_dynamic_bodies_is_an_internal_force(
        pose_a in (-1.0f64..1.0, -1.0f64..1.0, -3.0f64..3.0),
        pose_b in (-1.0f64..1.0, -1.0f64..1.0, -3.0f64..3.0),
        points in prop::collection::vec((any::<bool>(), point()), 2..5),
        activation in 0.0f64..1.0,
        rest in 0.05f64..2.0,
    ) {
        let mut bodies = RigidBodySet::new();
        let mut make = |(x, y, angle): (f64, f64, f64)| {
            bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(x, y))
                    .rotation(angle)
                    .additional_mass_properties(MassProperties::new(Vector::new(0.1, 0.0), 1.0, 0.1)),
            )
        };
        let (a, b) = (make(pose_a), make(pose_b));
        let mut multibodies = MultibodyJointSet::new();
        let mut builder = MuscleBuilder::new("m").rest_length(RestLength::Meters(rest)).activation(activation);
        for (on_a, p) in &points {
            builder = builder.attach(if *on_a { a } else { b }, Vector::from(*p));
        }
        let Ok(muscle) = builder.build(&bodies) else {
            return Ok(()); // coincident points: refused at build time (tested elsewhere)
        };
        let mut muscles = MuscleSet::new();
        let handle = muscles.insert(muscle);
        // Pre-load a tension so the muscle pulls even when slack by the drive.
        muscles.get_mut(handle).unwrap().set_tension(0.5).unwrap();
        muscles.step(0.01, &mut bodies, &mut multibodies).unwrap();
        let tension = muscles[handle].tension();
        prop_assert!(tension.is_finite() && tension >= 0.0);
        let mut net_force = Vector::ZERO;
        let mut net_torque = 0.0;
        for h in [a, b] {
            let body = &bodies[h];
            let f = body.user_force();
            let t = body.user_torque();
            prop_assert!(f.x.is_finite() && f.y.is_finite() && t.is_finite());
            net_force += f;
            // Torque about the world origin: own torque about the COM plus COM x F.
            net_torque += t + common::bodies::center_of_mass_in_world(body).perp_dot(f);
        }
        let scale = 1e-12 * (1.0 + tension) * points.len() as f64;
        prop_assert!(net_force.length() <= scale, "net force {net_force:?}, T = {tension}");
        prop_assert!(net_torque.abs() <= 10.0 * scale, "net torque {net_torque}, T = {tension}");
    }

    /// The generalized joint torques of the applied forces equal their virtual work:
    /// tau_j = -sum_m T_m dl_m/dtheta_j, checked against central differences of the path lengths.
    #[test]
    fn joint_torques_equal_the_virtual_work_of_the_forces(
        theta in [-1.5f64..1.5, -1.5f64..1.5],
        tensions in prop::collection::vec(0.0f64..2.0, 6),
    ) {
        let mut rig = Rig::from_spec(&preset("two-dof-biarticular").unwrap()).unwrap();
        rig.set_joint_angles(&theta).unwrap();
        let torques = rig.joint_torques_for(&tensions).unwrap();
        let h = 1e-6;
        for j in 0..2 {
            let mut plus = theta;
            plus[j] += h;
            rig.set_joint_angles(&plus).unwrap();
            let lp = rig.muscle_lengths().unwrap();
            let mut minus = theta;
            minus[j] -= h;
            rig.set_joint_angles(&minus).unwrap();
            let lm = rig.muscle_lengths().unwrap();
            let work: f64 = tensions.iter().zip(lp.iter().zip(&lm)).map(|(t, (a, b))| -t * (a - b) / (2.0 * h)).sum();
            prop_assert!((torques[j] - work).abs() <= 1e-8 * (1.0 + work.abs()), "joint {j}: {} vs {work}", torques[j]);
        }
    }
}
