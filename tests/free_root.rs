//! Free-floating creatures: two 1 kg segments joined by one revolute joint, no ground, no
//! gravity, a flexor and an extensor across the joint driven back and forth for 10 s. Internal
//! forces cannot move the centre of mass; how far it drifts measures each channel. Measured (f64):
//! impulse joints keep it to 1e-15 m with the muscles on the motor or on the bodies; a multibody
//! with a free root drifts 1.6 cm (x1), 9.8 cm (x100) and blows up (x1000) under the same
//! muscles, which there can only push on the links (Rapier's free-root multibody; hand-written
//! springs drift alike). So free-floating creatures belong on impulse joints.
#![allow(clippy::unnecessary_cast)] // casts are needed in the f32 build

use rapier_muscles::actuation::Coupling;
use rapier_muscles::math::{Real, Vector};
use rapier_muscles::muscle::{MuscleBuilder, MuscleSet};
use rapier_muscles::rapier::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq)]
enum Channel {
    /// Impulse joint; the muscles drive its motor.
    ImpulseMotor,
    /// Impulse joint; the muscles push on the bodies.
    ImpulseBodyForces,
    /// Multibody joint with a free (dynamic) root; the muscles push on the links.
    MultibodyBodyForces,
}

/// The largest distance (m) the centre of mass moves from where it starts, and whether every
/// state stayed finite.
fn drift(channel: Channel, strength: Real) -> (Real, bool) {
    let mut world = PhysicsWorld::new();
    world.gravity = Vector::ZERO;
    let segment = |world: &mut PhysicsWorld, x: Real| {
        let body = world.insert_body(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(x, 0.0))
                .can_sleep(false),
        );
        let shape = ColliderBuilder::cuboid(0.2, 0.02).translation(Vector::new(0.2, 0.0));
        world.insert_collider(shape.density(125.0), Some(body));
        body
    };
    let (first, second) = (segment(&mut world, 0.0), segment(&mut world, 0.4));
    let hinge = RevoluteJointBuilder::new()
        .local_anchor1(Vector::new(0.4, 0.0))
        .limits([-1.5, 1.5])
        .contacts_enabled(false);
    match channel {
        Channel::MultibodyBodyForces => {
            world.insert_multibody_joint(first, second, hinge);
        }
        _ => {
            world.insert_impulse_joint(first, second, hinge);
        }
    }
    let mut muscles = MuscleSet::new();
    muscles.set_coupling(if channel == Channel::ImpulseMotor {
        Coupling::Implicit
    } else {
        Coupling::Explicit
    });
    let pair: Vec<_> = [0.1, -0.1]
        .into_iter()
        .map(|y| {
            let muscle = MuscleBuilder::new(if y > 0.0 { "flexor" } else { "extensor" })
                .attach(first, Vector::new(0.1, y))
                .attach(first, Vector::new(0.4, y))
                .attach(second, Vector::new(0.3, 0.0))
                .strength(strength)
                .build(&world.bodies)
                .unwrap();
            muscles.insert(muscle)
        })
        .collect();
    let com = |world: &PhysicsWorld| {
        let (a, b) = (&world.bodies[first], &world.bodies[second]);
        (a.center_of_mass() * a.mass() + b.center_of_mass() * b.mass()) / (a.mass() + b.mass())
    };
    let start = com(&world);
    let mut largest: Real = 0.0;
    let mut finite = true;
    let dt = world.integration_parameters.dt;
    for frame in 0..(10.0 / dt) as usize {
        let phase = (frame as Real * dt * 3.0).sin();
        muscles
            .set_activation(pair[0], strength * (0.5 + 0.5 * phase))
            .unwrap();
        muscles
            .set_activation(pair[1], strength * (0.5 - 0.5 * phase))
            .unwrap();
        muscles.step_world(&mut world).unwrap();
        world.step();
        let now = com(&world);
        finite &= now.is_finite();
        largest = largest.max((now - start).length());
    }
    (largest, finite)
}

#[test]
fn internal_muscles_leave_the_centre_of_mass_of_a_free_creature_in_place() {
    let mut rows = Vec::new();
    for strength in [1.0, 100.0, 1000.0] {
        let motor = drift(Channel::ImpulseMotor, strength);
        let forces = drift(Channel::ImpulseBodyForces, strength);
        let multibody = drift(Channel::MultibodyBodyForces, strength);
        rows.push(format!(
            "x{strength}: impulse motor {:.1e} m, impulse body forces {:.1e} m{}, multibody body forces {:.1e} m{}",
            motor.0,
            forces.0,
            if forces.1 { "" } else { " (blew up)" },
            multibody.0,
            if multibody.1 { "" } else { " (blew up)" },
        ));
        assert!(motor.1, "x{strength}: the motor channel blew up");
        // Impulse joints conserve momentum to rounding (measured 1e-15 m in f64).
        let tolerance = if cfg!(feature = "f64") { 1e-9 } else { 1e-4 };
        assert!(motor.0 < tolerance, "x{strength}: {rows:?}");
    }
    eprintln!("{}", rows.join("\n"));
}
