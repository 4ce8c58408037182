//! [`Route`]: one muscle's way to Rapier, chosen when the plan is made, and what the step keeps
//! of its path.

use super::hinge_path::HingePath;
use crate::hill::HillStep;
use crate::math::Vector;
use crate::path::PathSample;

/// How one muscle's force reaches Rapier (see the [`super`] docs).
// An explicit tag: matched twice per muscle and step, a byte compare instead of a niche decode.
#[derive(Clone, Debug, PartialEq)]
#[repr(u8)]
pub(crate) enum Route {
    /// Forces at the path's world points on its bodies: user forces, or generalized forces
    /// through a multibody's Jacobians when the joint channel carries the body.
    BodyForces,
    /// A hinge path over revolute joints of the plan's driven multibody `driven`: their springs.
    JointSpring {
        /// The multibody in the joint plan.
        driven: usize,
        /// The path in joint coordinates.
        path: HingePath,
    },
    /// A hinge path over revolute impulse joints: their motors.
    Motor(HingePath),
}

/// One attachment point as the step sees it: where its body's state is, and its last sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StepPoint {
    /// The attachment's body in the load table.
    pub(crate) load_slot: usize,
    /// The attachment point in the body's frame, m.
    pub(crate) local_point: Vector,
    /// The last world-space sample.
    pub(crate) sample: PathSample,
}

/// A muscle as the actuation drives it: its points and its route.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MuscleRoute {
    pub(crate) points: Vec<StepPoint>,
    pub(crate) route: Route,
    /// The linear model's step constants for the last `(params, dt)` (the step's one cache:
    /// see BENCHMARKS.md), made again when either changes.
    pub(crate) hill_step: Option<HillStep>,
}

impl MuscleRoute {
    /// `true` if the route is a joint-space one (its bodies' world poses are not needed for it).
    pub(crate) fn is_joint_spring(&self) -> bool {
        matches!(self.route, Route::JointSpring { .. })
    }
}
