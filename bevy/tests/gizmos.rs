//! The muscles' gizmo strips (feature `gizmos`): each path through its world points, the
//! strongest muscle red, a slack one blue.
#![cfg(feature = "gizmos")]

use bevy::prelude::*;
use rapier_muscles::math::Vector;
use rapier_muscles::muscle::{MuscleBuilder, MuscleSet, RestLength};
use rapier_muscles::rapier::prelude as rp;
use rapier_muscles_bevy::muscle_strips;

#[test]
fn each_muscle_is_a_strip_through_its_points_coloured_by_its_share_of_the_peak() {
    let mut bodies = rp::RigidBodySet::new();
    let ground = bodies.insert(rp::RigidBodyBuilder::fixed());
    let limb = bodies.insert(
        rp::RigidBodyBuilder::dynamic()
            .translation(Vector::new(1.0, 0.0))
            .rotation(std::f32::consts::FRAC_PI_2),
    );
    let mut muscles = MuscleSet::new();
    for (name, stretched) in [("taut", 0.5), ("slack", 2.0)] {
        let mut muscle = MuscleBuilder::new(name)
            .attach(ground, Vector::new(0.0, 1.0))
            .attach(limb, Vector::new(0.5, 0.0))
            .rest_length(RestLength::Meters(stretched))
            .build(&bodies)
            .unwrap();
        if name == "taut" {
            muscle.set_tension(3.0).unwrap();
        }
        muscles.insert(muscle);
    }
    let mut strips = Vec::new();
    muscle_strips(&muscles, &bodies, &mut Vec::new(), |points, colour| {
        strips.push((points.to_vec(), colour.to_srgba()));
    });
    assert_eq!(strips.len(), 2);
    // The limb's local (0.5, 0) turned a quarter and moved to (1, 0).
    for (points, _) in &strips {
        assert_eq!(points[0], Vec2::new(0.0, 1.0));
        assert!(
            (points[1] - Vec2::new(1.0, 0.5)).length() < 1e-6,
            "{:?}",
            points[1]
        );
    }
    assert_eq!((strips[0].1.red, strips[0].1.blue), (1.0, 0.0));
    assert_eq!((strips[1].1.red, strips[1].1.blue), (0.0, 1.0));
}
