//! [`MusclePass`]: one step's pass over the muscles' routes, each sampled, advanced by the
//! muscle's model and added to its route's sums.

use super::route::Route;
use super::{Actuation, Coupling};
use crate::hill::HillStep;
use crate::math::{cross, Real};
use crate::path::{sample_moving_points, MovingFrame};
use crate::rapier::dynamics::{Multibody, MultibodyJointSet};

impl Actuation {
    /// The muscle pass of a step (after [`Actuation::prepare`]): [`MusclePass::drive`] per muscle,
    /// in the muscle arena's order. `motors`: the step drives the
    /// world's impulse joints (else motor routes push on their bodies).
    pub(crate) fn pass<'a, 'm>(
        &'a mut self,
        multibodies: &'m MultibodyJointSet,
        motors: bool,
    ) -> MusclePass<'a, 'm> {
        MusclePass {
            actuation: self,
            multibodies,
            motors,
            last_multibody: None,
        }
    }
}

/// One step's muscle pass over the routes (see [`Actuation::pass`]).
pub(crate) struct MusclePass<'a, 'm> {
    actuation: &'a mut Actuation,
    multibodies: &'m MultibodyJointSet,
    motors: bool,
    /// The multibody of the last joint-spring route (muscles usually share one).
    last_multibody: Option<(usize, &'m Multibody)>,
}

impl MusclePass<'_, '_> {
    /// Drives muscle `index` (the muscle arena's order) for one step through its route: samples
    /// its path length (m) and lengthening velocity (m/s), hands them to `advance` with whether
    /// the coupling is implicit on this route (it returns the new tension, N, and its slope in
    /// the length over the step, N/m), and adds the tension to the route's sums. `false` if a
    /// body of the path is gone (nothing is added).
    #[inline]
    pub(crate) fn drive(
        &mut self,
        index: usize,
        advance: impl FnOnce((Real, Real), bool, &mut Option<HillStep>) -> (Real, Real),
    ) -> bool {
        let Actuation {
            loads,
            coupling,
            plan,
            driven,
            impulse,
            routes,
            ..
        } = &mut *self.actuation;
        let Some(muscle) = routes.get_mut(index) else {
            return false;
        };
        let implicit = *coupling == Coupling::Implicit;
        // The path sampled through the route, and whether the route is coupled implicitly.
        let sampled = match &mut muscle.route {
            Route::JointSpring { driven, path } => {
                let multibody = match self.last_multibody {
                    Some((last, multibody)) if last == *driven => Some(multibody),
                    _ => plan
                        .as_ref()
                        .and_then(|plan| plan.multibodies.get(*driven))
                        .and_then(|planned| self.multibodies.get_multibody(planned.index)),
                };
                multibody.and_then(|multibody| {
                    self.last_multibody = Some((*driven, multibody));
                    Some((path.sample_multibody(multibody)?, implicit))
                })
            }
            Route::Motor(path) if self.motors => impulse.sample(path).map(|s| (s, implicit)),
            _ => {
                let points = muscle.points.iter_mut().map(|point| {
                    let load = loads.get(point.load_slot).filter(|l| l.now.present);
                    (
                        point.local_point,
                        load.map(|l| &l.now.frame),
                        &mut point.sample,
                    )
                });
                sample_moving_points::<&MovingFrame>(points)
                    .ok()
                    .map(|s| (s, false))
            }
        };
        let Some((spindle, implicit)) = sampled else {
            return false;
        };
        let (tension, slope) = advance(spindle, implicit, &mut muscle.hill_step);
        if tension == 0.0 {
            // A slack muscle adds nothing, its slope included.
            return true;
        }
        match &muscle.route {
            Route::JointSpring { driven: d, path } => {
                if let Some(step) = driven.get_mut(*d) {
                    path.add(tension, slope, implicit, &mut step.sums);
                }
            }
            Route::Motor(path) if self.motors => impulse.add(path, tension, slope),
            _ => {
                for point in &muscle.points {
                    if let Some(load) = loads.get_mut(point.load_slot).filter(|l| l.now.dynamic) {
                        let sample = &point.sample;
                        let force = tension * sample.force_direction;
                        load.force += force;
                        load.torque +=
                            cross(sample.point_in_world - load.now.center_of_mass, force);
                    }
                }
            }
        }
        true
    }
}
