//! A goal controller for an arm in your own world: a wanted angle and stiffness per joint become
//! activations, fast enough to run every frame for many arms.
//!
//! At a goal pose the static model ([`ArmModel`]) is affine in the activations: each taut muscle
//! pulls with `T = T0 + T1 A` and stiffens by `dT/dl = S0 + S1 A` (the linear Hill muscle:
//! `T = g (Kp x + A)`, `dT/dl = keff`), so the torque balance `sum_m -T_m dl_m/dq_j + G_j = 0` and
//! the stiffness `k_jj = sum_m (-dT_m/dl (dl_m/dq_j)^2 - T_m d^2l_m/dq_j^2) + Kg_jj` (see
//! [`crate::model`], gravity included) are linear equations in `A`. They are solved by least
//! squares with the bounds `0 <= A <= A_max` (an active set, started from the last solve's) and
//! slack muscles taken out. The pose is the goal, so nothing is iterated over angles: the answer
//! is exact for the static model, and the arm rests at the goal wherever that rest is stable.

use crate::math::{na, within, Real};
use crate::model::{steady_affine, steady_muscle};
use crate::model::{ArmModel, ModelError, PathGeometry};
use crate::muscle::MuscleSet;
use crate::rapier::dynamics::RigidBody;
use crate::rapier::pipeline::PhysicsWorld;

/// The controller's answer for one set of goals.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlOutput {
    /// Activations, N, in the order of the arm's muscles.
    pub activations: Vec<Real>,
    /// Every goal is met by the static model within the precision's tolerance.
    pub reachable: bool,
    /// The largest remaining torque at the goal pose, N m (0 when reachable).
    pub torque_residual_nm: Real,
    /// The largest remaining stiffness error, N m/rad.
    pub stiffness_residual_nm_per_rad: Real,
}

/// A goal at or below this relative residual counts as reached: about the rounding of the
/// equations in the precision.
pub const CONTROL_TOLERANCE: Real = if cfg!(feature = "f64") { 1e-9 } else { 1e-4 };

/// Goals to activations for one arm, warm-started from its last answer (see the module docs).
///
/// # Example
/// ```
/// use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
/// use rapier_muscles::prelude::*;
/// use rapier_muscles::rapier::prelude::*;
///
/// let mut world = PhysicsWorld::new();
/// let mut muscles = MuscleSet::new();
/// let arm = ArmBuilder::new(two_dof()).joint_kind(JointKind::Impulse).build(&mut world, &mut muscles).unwrap();
/// let model = ArmModel::new(&world, &muscles, &arm.joints, &arm.muscles).unwrap();
/// let mut controller = GoalController::new(model);
/// // Each frame: synced with the world, goals in, activations out (the nearest within the
/// // bounds if unreachable).
/// controller.sync(&mut world, &mut muscles).unwrap();
/// let output = controller.solve(&[(-0.8, -8.0), (-0.3, -6.0)]).unwrap();
/// controller.apply(&output, &mut muscles).unwrap();
/// muscles.step_world(&mut world).unwrap();
/// world.step();
/// println!("reachable: {}, activations {:?}", output.reachable, output.activations);
/// ```
#[derive(Clone, Debug)]
pub struct GoalController {
    model: ArmModel,
    /// The muscles held at a bound by the last solve: `Some(false)` at 0, `Some(true)` at max.
    held: Vec<Option<bool>>,
    /// Muscles the controller leaves off (at 0) whatever the goals.
    off: Vec<bool>,
    /// Where the model's joints and muscles are in the arm as first read, once
    /// [`Self::sync`] dropped some (`None` while the model is the whole arm).
    parts: Option<ArmParts>,
    /// The last solve's goal angles (the model's joints, rad), if it reached them.
    reached_goal: Option<Vec<Real>>,
    /// The arm's bodies are marked held at rest in the muscle set ([`MuscleSet::set_at_rest`]).
    at_rest: bool,
    /// The last solve (the same goals on the same model have the same answer).
    last: Option<LastSolve>,
}

/// A solve: the model's revision, the goals (the model's joints) and the answer.
#[derive(Clone, Debug)]
struct LastSolve {
    revision: u64,
    goals: Vec<(Real, Real)>,
    output: ControlOutput,
}

/// How far from a reached goal, rad, [`GoalController::sync`] keeps an arm awake: above the
/// rest's rounding in either precision (1e-13 rad in f64, 2e-6 in f32 on impulse joints).
pub const GOAL_REST_TOLERANCE_RAD: Real = 1e-5;

/// The model's joints and muscles as indices into the arm the controller was made for.
#[derive(Clone, Debug)]
struct ArmParts {
    joints: Vec<usize>,
    muscles: Vec<usize>,
    joint_count: usize,
    muscle_count: usize,
}

impl GoalController {
    /// A controller for `model`.
    #[must_use]
    pub fn new(model: ArmModel) -> Self {
        let held = vec![None; model.muscle_count()];
        let off = vec![false; model.muscle_count()];
        Self {
            model,
            held,
            off,
            parts: None,
            reached_goal: None,
            at_rest: false,
            last: None,
        }
    }

    /// A controller that uses only the muscles `used` marks (the model's muscle order); the
    /// others stay at 0 (their passive tension still counts).
    #[must_use]
    pub(crate) fn using(model: ArmModel, used: &[bool]) -> Self {
        let mut controller = Self::new(model);
        for (off, &used) in controller.off.iter_mut().zip(used) {
            *off = !used;
        }
        controller
    }

    /// The arm's model.
    #[must_use]
    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    /// The arm's model, to move it with its root ([`ArmModel::follow_root`]).
    pub fn model_mut(&mut self) -> &mut ArmModel {
        self.last = None;
        &mut self.model
    }

    /// Brings the controller up to date with the world; call it once a frame before
    /// [`Self::solve`]. It takes the world's gravity and a moving root's pose
    /// ([`ArmModel::refresh`]), and drops the joints and muscles of the arm that are gone (a
    /// despawned limb, a muscle removed from the set) so that the rest of the arm keeps its
    /// goals. Returns `true` if it dropped anything. Goals and activations keep the order of
    /// the arm the controller was made for; a dropped joint's goal is not used, a dropped
    /// muscle's activation is 0.
    ///
    /// It also keeps the arm awake while the last solve's goals are reachable and the arm is
    /// more than [`GOAL_REST_TOLERANCE_RAD`] from them: Rapier puts a body to sleep once it has
    /// moved slower than its threshold for `time_until_sleep`, and the last of an approach to a
    /// goal is that slow. At its goal the arm sleeps (the muscles leave a sleeping arm at rest
    /// asleep), and anything that wakes it (a hit, a new goal) gets it back to its goal.
    ///
    /// Errors: [`ModelError::MissingRoot`] once the arm's root is gone, [`ModelError::NoJoints`]
    /// once no joint of the arm is left.
    pub fn sync(
        &mut self,
        world: &mut PhysicsWorld,
        muscles: &mut MuscleSet,
    ) -> Result<bool, ModelError> {
        let dropped = self.sync_parts(world, muscles)?;
        let at_rest = self.keep_awake_off_goal(world);
        if at_rest != self.at_rest {
            for body in self.model.child_bodies().chain([self.model.root]) {
                muscles.set_at_rest(body, at_rest);
            }
            self.at_rest = at_rest;
        }
        Ok(dropped)
    }

    /// Wakes the arm's bodies that sleep, or would at the next step, while the arm is off a
    /// reached goal (see [`Self::sync`]); returns whether the arm rests at its goal (as last
    /// found when it was about to doze off).
    fn keep_awake_off_goal(&self, world: &mut PhysicsWorld) -> bool {
        let Some(goal) = &self.reached_goal else {
            return false;
        };
        let dt = world.integration_parameters.dt;
        let dozing = |body: &RigidBody| {
            let activation = body.activation();
            activation.sleeping
                || activation.time_since_can_sleep + dt >= activation.time_until_sleep
        };
        let bodies = &world.bodies;
        if !self
            .model
            .child_bodies()
            .any(|h| bodies.get(h).is_some_and(dozing))
        {
            return self.at_rest;
        }
        let angles = self.model.joint_angles(world);
        let off = angles
            .iter()
            .zip(goal)
            .any(|(angle, goal)| !within(angle - goal, GOAL_REST_TOLERANCE_RAD));
        if off {
            for handle in self.model.child_bodies() {
                if let Some(body) = world.bodies.get_mut(handle) {
                    body.wake_up(true);
                }
            }
        }
        !off
    }

    /// The structural part of [`Self::sync`]: drops what is gone, returns `true` if it did.
    fn sync_parts(
        &mut self,
        world: &PhysicsWorld,
        muscles: &MuscleSet,
    ) -> Result<bool, ModelError> {
        let Some(whole) = self.model.refresh(world, muscles)? else {
            return Ok(false);
        };
        let model = self.model.with_parts(world, muscles, &whole)?;
        let (n, m) = (self.model.joint_count(), self.model.muscle_count());
        let parts = self.parts.get_or_insert_with(|| ArmParts {
            joints: (0..n).collect(),
            muscles: (0..m).collect(),
            joint_count: n,
            muscle_count: m,
        });
        parts.joints = whole.joints.iter().map(|&j| parts.joints[j]).collect();
        parts.muscles = whole.muscles.iter().map(|&k| parts.muscles[k]).collect();
        self.off = whole.muscles.iter().map(|&k| self.off[k]).collect();
        self.held = vec![None; whole.muscles.len()];
        self.reached_goal = None;
        self.last = None;
        self.model = model;
        Ok(true)
    }

    /// The activations that hold the arm at `goals` (per joint: angle in rad, stiffness
    /// `k_jj` in N m/rad, negative = restoring), or the nearest the bounds allow (least squares,
    /// torque in N m and stiffness in N m/rad weighed alike) with `reachable = false`.
    ///
    /// After [`Self::sync`] dropped parts of the arm, goals and activations stay in the order
    /// of the whole arm: the dropped joints' goals are not used, the dropped muscles get 0.
    pub fn solve(&mut self, goals: &[(Real, Real)]) -> Result<ControlOutput, ModelError> {
        let Some(parts) = &self.parts else {
            return self.solve_model(goals);
        };
        if goals.len() != parts.joint_count {
            return Err(ModelError::WrongCount {
                what: "goals",
                got: goals.len(),
                expected: parts.joint_count,
            });
        }
        let kept: Vec<(Real, Real)> = parts.joints.iter().map(|&j| goals[j]).collect();
        let mut activations = vec![0.0; parts.muscle_count];
        let muscles = parts.muscles.clone();
        let mut output = self.solve_model(&kept).map_err(|error| match error {
            ModelError::NonFiniteGoal { index } => ModelError::NonFiniteGoal {
                index: parts_index(&self.parts, index),
            },
            other => other,
        })?;
        for (&k, &activation) in muscles.iter().zip(&output.activations) {
            activations[k] = activation;
        }
        output.activations = activations;
        Ok(output)
    }

    /// [`Self::solve`] with a goal per joint of the model: the last answer again if the goals
    /// and the model's revision are the last solve's (a game's goals hold for many frames).
    fn solve_model(&mut self, goals: &[(Real, Real)]) -> Result<ControlOutput, ModelError> {
        let revision = self.model.revision();
        if let Some(last) = self
            .last
            .as_ref()
            .filter(|l| l.revision == revision && l.goals.as_slice() == goals)
        {
            return Ok(last.output.clone());
        }
        let output = self.solve_anew(goals)?;
        match &mut self.last {
            // In place: a game whose goals move every frame allocates nothing more.
            Some(last) => {
                last.revision = revision;
                last.goals.clear();
                last.goals.extend_from_slice(goals);
                last.output.activations.clone_from(&output.activations);
                last.output.reachable = output.reachable;
                last.output.torque_residual_nm = output.torque_residual_nm;
                last.output.stiffness_residual_nm_per_rad = output.stiffness_residual_nm_per_rad;
            }
            None => {
                self.last = Some(LastSolve {
                    revision,
                    goals: goals.to_vec(),
                    output: output.clone(),
                })
            }
        }
        Ok(output)
    }

    /// [`Self::solve_model`] without the last answer.
    fn solve_anew(&mut self, goals: &[(Real, Real)]) -> Result<ControlOutput, ModelError> {
        let n = self.model.joint_count();
        if goals.len() != n {
            return Err(ModelError::WrongCount {
                what: "goals",
                got: goals.len(),
                expected: n,
            });
        }
        if let Some(index) = goals
            .iter()
            .position(|g| !(g.0.is_finite() && g.1.is_finite()))
        {
            return Err(ModelError::NonFiniteGoal { index });
        }
        let angles: Vec<Real> = goals.iter().map(|g| g.0).collect();
        let geometry = self.model.geometry_with(&angles, false);
        // Warm: the bounds the last answer held; if that does not reach the goals, cold.
        let warm = self.solve_at(&geometry, goals);
        // Muscles left off are held by design: only the others' bounds make a warm start.
        let cold = self
            .held
            .iter()
            .zip(&self.off)
            .all(|(h, &off)| off || h.is_none());
        let output = if warm.reachable || cold {
            warm
        } else {
            self.held.iter_mut().for_each(|h| *h = None);
            self.solve_at(&geometry, goals)
        };
        self.reached_goal = output.reachable.then_some(angles);
        Ok(output)
    }

    /// [`Self::solve`] at the goal pose's geometry, from the held bounds `self.held`.
    fn solve_at(&mut self, geometry: &PathGeometry, goals: &[(Real, Real)]) -> ControlOutput {
        let n = goals.len();
        let muscles = &self.model.muscles;
        let m = muscles.len();
        let affine: Vec<_> = muscles
            .iter()
            .enumerate()
            .map(|(k, muscle)| steady_affine(muscle, geometry.length_m(k)))
            .collect();
        for (held, &off) in self.held.iter_mut().zip(&self.off) {
            if off {
                *held = Some(false);
            }
        }
        let mut activations = vec![0.0; m];
        for _ in 0..=m {
            for (k, held) in self.held.iter().enumerate() {
                if let Some(at_max) = held {
                    activations[k] = if *at_max {
                        muscles[k].max_activation
                    } else {
                        0.0
                    };
                }
            }
            let free: Vec<usize> = (0..m).filter(|&k| self.held[k].is_none()).collect();
            // Equations: torque_j = 0 and k_jj = goal, as `rows * A_free = rhs`.
            let mut rows = na::DMatrix::<Real>::zeros(2 * n, free.len());
            let mut rhs = na::DVector::<Real>::zeros(2 * n);
            for j in 0..n {
                rhs[j] = -geometry.gravity_torque_nm(j);
                rhs[n + j] = goals[j].1 - geometry.gravity_stiffness(j, j);
            }
            for (k, steady) in affine.iter().enumerate() {
                let gradient = geometry.gradient(k);
                let column = free.iter().position(|&f| f == k);
                // A muscle held at 0 whose stretch cannot make it pull is slack: no terms.
                if column.is_none() && steady.tension_at(activations[k]) <= 0.0 {
                    continue;
                }
                let held_activation = if column.is_some() {
                    0.0
                } else {
                    activations[k]
                };
                let fixed_tension = steady.tension_at(held_activation);
                let fixed_slope =
                    steady.slope_n_per_m + steady.slope_per_activation * held_activation;
                for j in 0..n {
                    let curvature = geometry.hessian(k, j, j);
                    rhs[j] += fixed_tension * gradient[j];
                    rhs[n + j] +=
                        fixed_slope * gradient[j] * gradient[j] + fixed_tension * curvature;
                    if let Some(c) = column {
                        rows[(j, c)] = -steady.tension_per_activation * gradient[j];
                        rows[(n + j, c)] = -steady.tension_per_activation * curvature
                            - steady.slope_per_activation * gradient[j] * gradient[j];
                    }
                }
            }
            let solution = if free.is_empty() {
                na::DVector::zeros(0)
            } else {
                rows.svd(true, true)
                    .solve(&rhs, Real::EPSILON)
                    .unwrap_or_else(|_| na::DVector::zeros(free.len()))
            };
            for (c, &k) in free.iter().enumerate() {
                activations[k] = solution[c];
            }
            // The worst bound violation is held at its bound, and the rest solved again.
            let worst = free
                .iter()
                .map(|&k| {
                    let a = activations[k];
                    let over = (a - muscles[k].max_activation).max(-a);
                    (k, over, a > muscles[k].max_activation)
                })
                .filter(|(_, over, _)| *over > 0.0)
                .max_by(|x, y| x.1.total_cmp(&y.1));
            match worst {
                Some((k, _, at_max)) => self.held[k] = Some(at_max),
                None => break,
            }
        }
        for (k, muscle) in muscles.iter().enumerate() {
            activations[k] = activations[k].clamp(0.0, muscle.max_activation);
        }
        let (torque_residual, stiffness_residual, scale) =
            self.residuals(geometry, &activations, goals);
        let reachable = torque_residual.max(stiffness_residual) <= CONTROL_TOLERANCE * scale;
        ControlOutput {
            activations,
            reachable,
            torque_residual_nm: torque_residual,
            stiffness_residual_nm_per_rad: stiffness_residual,
        }
    }

    /// The largest torque and stiffness errors of `activations` at the goal pose, and their
    /// scale (N m): the diagonal of [`ArmModel::state`]'s terms, with each muscle's steady state.
    fn residuals(
        &self,
        geometry: &PathGeometry,
        activations: &[Real],
        goals: &[(Real, Real)],
    ) -> (Real, Real, Real) {
        let n = goals.len();
        let mut torque: Vec<Real> = (0..n).map(|j| geometry.gravity_torque_nm(j)).collect();
        let mut stiffness: Vec<Real> = (0..n).map(|j| geometry.gravity_stiffness(j, j)).collect();
        let mut scale: Real = (0..n).map(|j| torque[j].abs() + stiffness[j].abs()).sum();
        for (k, muscle) in self.model.muscles.iter().enumerate() {
            let steady = steady_muscle(muscle, geometry.length_m(k), activations[k]);
            if !steady.taut {
                continue;
            }
            let gradient = geometry.gradient(k);
            for j in 0..n {
                torque[j] -= steady.tension_n * gradient[j];
                stiffness[j] -= steady.slope_n_per_m * gradient[j] * gradient[j]
                    + steady.tension_n * geometry.hessian(k, j, j);
                scale += steady.tension_n * gradient[j].abs();
            }
        }
        let torque_residual = torque.iter().map(|t| t.abs()).fold(0.0, Real::max);
        let stiffness_residual = stiffness
            .iter()
            .zip(goals)
            .map(|(k, g)| (k - g.1).abs())
            .fold(0.0, Real::max);
        (
            torque_residual,
            stiffness_residual,
            scale.max(Real::MIN_POSITIVE),
        )
    }

    /// Sets the arm's muscles to `output`'s activations.
    pub fn apply(
        &self,
        output: &ControlOutput,
        muscles: &mut MuscleSet,
    ) -> Result<(), crate::error::MuscleError> {
        for (i, muscle) in self.model.muscles.iter().enumerate() {
            let k = self.parts.as_ref().map_or(i, |parts| parts.muscles[i]);
            if let Some(&activation) = output.activations.get(k) {
                muscles.set_activation(muscle.handle, activation)?;
            }
        }
        Ok(())
    }
}

/// The whole arm's index of the model's joint `index`.
fn parts_index(parts: &Option<ArmParts>, index: usize) -> usize {
    parts.as_ref().map_or(index, |parts| parts.joints[index])
}
