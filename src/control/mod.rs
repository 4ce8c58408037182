//! A goal controller for an arm in your own world: a wanted angle and stiffness per joint become
//! activations, fast enough to run every frame for many arms.
//!
//! At a goal pose the static model ([`ArmModel`]) is affine in the activations: each taut muscle
//! pulls with `T = T0 + T1 A` and stiffens by `dT/dl = S0 + S1 A` (the linear Hill muscle:
//! `T = g (Kp x + A)`, `dT/dl = keff`), so the torque balance `sum_m -T_m dl_m/dq_j + G_j = 0` and
//! the stiffness `k_jj = sum_m (-dT_m/dl (dl_m/dq_j)^2 - T_m d^2l_m/dq_j^2) + Kg_jj` (see
//! [`crate::model`], gravity included) are linear equations in `A`. They are solved by least
//! squares with the bounds `0 <= A <= A_max`, the torque balance first and the stiffness in
//! what freedom it leaves, slack muscles taken out: an active set started from the last solve's,
//! and where that misses, every face of the activation box. The pose is the goal, so nothing is
//! iterated over angles: the answer is exact for the static model, and the arm rests at the goal
//! wherever that rest is stable.
//!
//! | goal ([`StiffnessGoal`]) | the stiffness held | cost (four muscles) |
//! |---|---|---|
//! | `Exact(k)` | `k`, or the nearest the muscles reach | one small solve |
//! | `Within([low, high])` | in the range, with the least activation | up to 256 face solves |
//! | `Stiffest`, `MostCompliant` | an end of [`GoalController::reachable`]'s range | the window, then as `Exact` |
//! | `WindowFraction(f)` | `f` of the way from its compliant end to its stiff end, gaps skipped | the same |
//!
//! Each goal has a weight: where the muscles cannot meet every joint's goal, a heavier joint's
//! errors count more. [`GoalController::reachable`] answers which stiffness the muscles can hold
//! a pose with, and whether they hold it at all, without a trial solve; an unreachable goal gets
//! a reachable one and says which ([`ControlOutput::held`], [`Reach`]). An answer can meet its
//! goals and rest unstably (the joints' coupling): [`GoalController::stability`] says so, and
//! [`GoalController::set_stable_search`] has the controller take the nearest stable one.

mod equations;
mod goal;
mod nearest;
mod solve;
mod stable;
mod sync;

pub use goal::{HeldGoal, JointGoal, Reach, StiffnessGoal};
pub use stable::{STABLE_MARGIN_SHARE, STABLE_SEARCH_STEPS};
pub use sync::GOAL_REST_TOLERANCE_RAD;

use crate::analysis::equilibrium::Stability;
use crate::analysis::window::StiffnessWindow;
use crate::math::Real;
use crate::model::{ArmModel, ModelError, PathGeometry};
use crate::muscle::{MuscleSet, SteadyAffine};
use equations::FaceEquations;
use solve::{Balance, Bound, Face, Target};
use sync::ArmParts;

/// The controller's answer for one set of goals.
#[derive(Clone, Debug, PartialEq)]
pub struct ControlOutput {
    /// Activations, N, in the order of the arm's muscles.
    pub activations: Vec<Real>,
    /// Every goal is met by the static model within the precision's tolerance.
    pub reachable: bool,
    /// The largest remaining torque at the goal pose, N m (0 when reachable).
    pub torque_residual_nm: Real,
    /// The largest remaining stiffness error at the goal pose, N m/rad (outside a range; 0
    /// for the stiffest and the most compliant).
    pub stiffness_residual_nm_per_rad: Real,
    /// Per joint, what the activations hold: the goal where reachable, else the nearest
    /// reachable one ([`Reach`] says which).
    pub held: Vec<HeldGoal>,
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
    /// The muscles held at a bound by the last solve (`None` where free).
    held: Vec<Option<Bound>>,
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
    /// The face solves' buffers.
    equations: FaceEquations,
    /// The goal pose's geometry's buffers.
    geometry: PathGeometry,
    /// The solves' buffers: the muscles' steady tensions at the goal pose, a face.
    affine: Vec<SteadyAffine>,
    face: Face,
    /// The fraction of the muscles' velocity-dependent force [`Self::apply`] cancels.
    damping_compensation: Real,
    /// Unstable answers are replaced by the nearest stable one ([`Self::set_stable_search`]).
    stable_search: bool,
}

/// A solve: the model's revision, the goals (the model's joints) and the answer.
#[derive(Clone, Debug)]
struct LastSolve {
    revision: u64,
    goals: Vec<JointGoal>,
    output: ControlOutput,
}

/// How close [`GoalController::solve_goals`] finds the nearest pose the muscles hold, rad.
pub const NEAREST_POSE_RESOLUTION_RAD: Real = 1e-8;

/// The step of [`GoalController::solve_goals`]'s walk to a pose the muscles hold, rad of the
/// joint that moves most: finer than the bands of held poses of the built-in arms.
pub const NEAREST_POSE_STEP_RAD: Real = 0.02;

/// How far from the goal [`GoalController::solve_goals`] looks for a pose the muscles hold,
/// rad of the joint that moves most: half a turn (joints without limits end there).
pub const NEAREST_POSE_REACH_RAD: Real = std::f64::consts::PI as Real;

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
            equations: FaceEquations::default(),
            geometry: PathGeometry::default(),
            affine: Vec::new(),
            face: Face::default(),
            damping_compensation: 0.0,
            stable_search: false,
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

    /// The activations that hold the arm at `goals` (per joint: angle in rad, stiffness
    /// `k_jj` in N m/rad, negative = restoring): [`Self::solve_goals`] with exact stiffness
    /// goals of weight 1.
    pub fn solve(&mut self, goals: &[(Real, Real)]) -> Result<ControlOutput, ModelError> {
        let goals: Vec<JointGoal> = goals
            .iter()
            .map(|&(angle, stiffness)| JointGoal::exact(angle, stiffness))
            .collect();
        self.solve_goals(&goals)
    }

    /// The activations that hold the arm at `goals` (one per joint), or at the nearest goal
    /// the muscles reach, with `reachable = false` and [`ControlOutput::held`] saying which:
    ///
    /// - at the goal angles, the torque balance comes first and the stiffness goals share what
    ///   it leaves free (least squares, each joint's errors times its weight; the least
    ///   activation where that leaves a choice);
    /// - where the muscles cannot balance the goal angles, a pose near it that they hold, with
    ///   the stiffness goals there ([`Reach::AngleMoved`]): the first found along the torque
    ///   they leave unbalanced or along the joints' axes and diagonals (not always the
    ///   nearest of all; see [`NEAREST_POSE_STEP_RAD`]).
    ///
    /// [`StiffnessGoal::Stiffest`], [`StiffnessGoal::MostCompliant`] and
    /// [`StiffnessGoal::WindowFraction`] take their stiffness from [`Self::reachable`] at the
    /// pose.
    ///
    /// After [`Self::sync`] dropped parts of the arm, goals and activations stay in the order
    /// of the whole arm: the dropped joints' goals are not used ([`Reach::Gone`]), the dropped
    /// muscles get 0.
    pub fn solve_goals(&mut self, goals: &[JointGoal]) -> Result<ControlOutput, ModelError> {
        let Some(parts) = &self.parts else {
            return self.solve_model(goals);
        };
        parts.check_joints("goals", goals.len())?;
        let kept: Vec<JointGoal> = parts.joints.iter().map(|&j| goals[j]).collect();
        let (joints, muscles) = (parts.joints.clone(), parts.muscles.clone());
        let mut activations = vec![0.0; parts.muscle_count];
        let mut output = self.solve_model(&kept).map_err(|error| match error {
            ModelError::NonFiniteGoal { index } => ModelError::NonFiniteGoal {
                index: joints[index],
            },
            ModelError::InvalidGoal { index, reason } => ModelError::InvalidGoal {
                index: joints[index],
                reason,
            },
            other => other,
        })?;
        for (&k, &activation) in muscles.iter().zip(&output.activations) {
            activations[k] = activation;
        }
        let mut held: Vec<HeldGoal> = goals
            .iter()
            .map(|goal| HeldGoal {
                angle_rad: goal.angle_rad,
                stiffness_nm_per_rad: 0.0,
                reach: Reach::Gone,
            })
            .collect();
        for (&j, &kept) in joints.iter().zip(&output.held) {
            held[j] = kept;
        }
        output.activations = activations;
        output.held = held;
        Ok(output)
    }

    /// The stiffness the muscles can hold `angles_rad` with (one angle per joint of the arm,
    /// rad), without a trial solve: whether any activations hold the pose, and per joint the
    /// range of `k_jj` over those that hold it with every joint restoring
    /// ([`ArmModel::stiffness_window`], the muscles the controller leaves off at 0). Each range
    /// is the joint's own, the other joints' stiffness free: not every combination of them is
    /// held together. A joint dropped by [`Self::sync`] has no range.
    pub fn reachable(&self, angles_rad: &[Real]) -> Result<StiffnessWindow, ModelError> {
        let Some(parts) = &self.parts else {
            return self.window_at(angles_rad);
        };
        parts.check_joints("angles", angles_rad.len())?;
        let kept: Vec<Real> = parts.joints.iter().map(|&j| angles_rad[j]).collect();
        let window = self.window_at(&kept)?;
        let mut stiffness = vec![None; parts.joint_count];
        let mut ranges = vec![Vec::new(); parts.joint_count];
        for (k, &j) in parts.joints.iter().enumerate() {
            stiffness[j] = window.stiffness[k];
            ranges[j].clone_from(&window.ranges[k]);
        }
        Ok(StiffnessWindow {
            angles_rad: angles_rad.to_vec(),
            balanced: window.balanced,
            stiffness,
            ranges,
        })
    }

    /// The model's stiffness window at `angles_rad`, the muscles left off at 0.
    fn window_at(&self, angles_rad: &[Real]) -> Result<StiffnessWindow, ModelError> {
        let max: Vec<Real> = self
            .model
            .muscles
            .iter()
            .zip(&self.off)
            .map(|(muscle, &off)| if off { 0.0 } else { muscle.max_activation })
            .collect();
        self.model.stiffness_window_within(angles_rad, &max)
    }

    /// [`Self::solve_goals`] with a goal per joint of the model: the last answer again if the
    /// goals and the model's revision are the last solve's (a game's goals hold for many
    /// frames).
    fn solve_model(&mut self, goals: &[JointGoal]) -> Result<ControlOutput, ModelError> {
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
                last.output.clone_from(&output);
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
    fn solve_anew(&mut self, goals: &[JointGoal]) -> Result<ControlOutput, ModelError> {
        let mut geometry = std::mem::take(&mut self.geometry);
        let mut output = self.solve_in(goals, &mut geometry);
        if self.stable_search {
            if let Ok(first) = &output {
                match self.stable_nearby(goals, first, &mut geometry) {
                    Ok(Some(stable)) => output = Ok(stable),
                    Ok(None) => {}
                    Err(error) => output = Err(error),
                }
            }
        }
        self.geometry = geometry;
        output
    }

    /// [`Self::solve_anew`] with `geometry`'s buffers for the goal pose's geometry.
    fn solve_in(
        &mut self,
        goals: &[JointGoal],
        geometry: &mut PathGeometry,
    ) -> Result<ControlOutput, ModelError> {
        let n = self.model.joint_count();
        if goals.len() != n {
            return Err(ModelError::WrongCount {
                what: "goals",
                got: goals.len(),
                expected: n,
            });
        }
        for (index, goal) in goals.iter().enumerate() {
            goal.check(index)?;
        }
        let angles: Vec<Real> = goals.iter().map(|g| g.angle_rad).collect();
        let weights: Vec<Real> = goals.iter().map(|g| g.weight).collect();
        self.model.geometry_into(&angles, false, geometry);
        let geometry = &*geometry;
        let targets = self.targets(goals, &angles)?;
        let (mut activations, balance) = self.solve_warm(geometry, &weights, &targets);
        // Per joint what is held: the pose, its stiffness, how the goal was met.
        let held_at = |pose: &[Real], balance: &Balance, reach: &dyn Fn(usize) -> Reach| {
            (0..n)
                .map(|j| HeldGoal {
                    angle_rad: pose[j],
                    stiffness_nm_per_rad: balance.stiffness[j],
                    reach: reach(j),
                })
                .collect::<Vec<_>>()
        };
        // The answer's balance at the goal angles.
        let mut at_goal = balance;
        let held = if at_goal.balanced(&weights) {
            held_at(&angles, &at_goal, &|j| {
                // A free target is a stiffness goal with no restoring window to take it from.
                if at_goal.meets(j, targets[j]) && targets[j] != Target::Free {
                    Reach::Met
                } else {
                    Reach::StiffnessMoved
                }
            })
        } else if let Some(hold) = self.nearest_held(goals, &angles, &weights, &at_goal)? {
            activations = hold.activations;
            at_goal = self.balance(geometry, &activations);
            held_at(&hold.pose, &hold.balance, &|_| Reach::AngleMoved)
        } else {
            held_at(&angles, &at_goal, &|_| Reach::NotHeld)
        };
        let weighed = |j: &usize| weights[*j] > 0.0;
        let torque_residual = (0..n)
            .filter(weighed)
            .map(|j| at_goal.torques_nm[j].abs())
            .fold(0.0, Real::max);
        let stiffness_residual = (0..n)
            .filter(weighed)
            .map(|j| targets[j].miss(at_goal.stiffness[j]))
            .fold(0.0, Real::max);
        let reachable = (0..n).filter(weighed).all(|j| held[j].reach == Reach::Met);
        // Where the arm will rest, for the sleep rule of `sync`.
        self.reached_goal = held
            .iter()
            .zip(&weights)
            .all(|(h, &w)| w > 0.0 && h.reach != Reach::NotHeld)
            .then(|| held.iter().map(|h| h.angle_rad).collect());
        Ok(ControlOutput {
            activations,
            reachable,
            torque_residual_nm: torque_residual,
            stiffness_residual_nm_per_rad: stiffness_residual,
            held,
        })
    }

    /// Each joint's stiffness equation at `angles` (the goals' or the pose the muscles hold
    /// instead): the stiffest and the most compliant from the stiffness window there.
    fn targets(&self, goals: &[JointGoal], angles: &[Real]) -> Result<Vec<Target>, ModelError> {
        let from_window = goals.iter().any(|g| {
            !matches!(
                g.stiffness,
                StiffnessGoal::Exact(_) | StiffnessGoal::Within(_)
            )
        });
        let window = if from_window {
            Some(self.window_at(angles)?)
        } else {
            None
        };
        Ok(targets_in(goals, window.as_ref()))
    }

    /// [`Self::solve_at`] from the bounds the last answer held, again from none if that does
    /// not meet the goals, and [`Self::solve_exhaustive`] if that does not either; with the
    /// answer's balance.
    fn solve_warm(
        &mut self,
        geometry: &PathGeometry,
        weights: &[Real],
        targets: &[Target],
    ) -> (Vec<Real>, Balance) {
        // Only exact goals have one answer; the least activation among many needs the
        // exhaustive solve.
        let exact = targets.iter().all(|t| matches!(t, Target::Exact(_)));
        let met = |balance: &Balance| {
            exact
                && balance.balanced(weights)
                && (0..targets.len()).all(|j| weights[j] == 0.0 || balance.meets(j, targets[j]))
        };
        let mut answer = self.solve_at(geometry, weights, targets);
        let mut balance = self.balance(geometry, &answer);
        if met(&balance) {
            return (answer, balance);
        }
        // Muscles left off are held by design: only the others' bounds make a warm start.
        let warm = self
            .held
            .iter()
            .zip(&self.off)
            .any(|(h, &off)| !off && h.is_some());
        if warm {
            self.held.iter_mut().for_each(|h| *h = None);
            answer = self.solve_at(geometry, weights, targets);
            balance = self.balance(geometry, &answer);
            if met(&balance) {
                return (answer, balance);
            }
        }
        // The active set may have missed: the exact optimum over every face, if better.
        let held = self.held.clone();
        match self.solve_exhaustive(geometry, weights, targets) {
            Some(best) if self.better(geometry, &best, &answer, weights, targets) => {
                let balance = self.balance(geometry, &best);
                (best, balance)
            }
            _ => {
                self.held = held;
                (answer, balance)
            }
        }
    }

    /// Whether the static model rests stably where `output` holds the arm (its held angles and
    /// activations, [`ArmModel::stability`]): [`Reach::Met`] says the torques balance and each
    /// joint's stiffness is the goal's, which can leave the joints' coupling unstable (the arm
    /// then leaves the goal for another rest). Dropped joints and muscles are left out.
    pub fn stability(&self, output: &ControlOutput) -> Result<Stability, ModelError> {
        let (n, m) = (self.model.joint_count(), self.model.muscle_count());
        let (joints, muscles, whole) = match &self.parts {
            Some(parts) => (
                parts.joints.clone(),
                parts.muscles.clone(),
                (parts.joint_count, parts.muscle_count),
            ),
            None => ((0..n).collect(), (0..m).collect(), (n, m)),
        };
        let count = |what, got, expected| ModelError::WrongCount {
            what,
            got,
            expected,
        };
        let pose: Vec<Real> = joints
            .iter()
            .map(|&j| output.held.get(j).map(|h| h.angle_rad))
            .collect::<Option<_>>()
            .ok_or_else(|| count("held goals", output.held.len(), whole.0))?;
        let activations: Vec<Real> = muscles
            .iter()
            .map(|&k| output.activations.get(k).copied())
            .collect::<Option<_>>()
            .ok_or_else(|| count("activations", output.activations.len(), whole.1))?;
        self.model.stability(&pose, &activations)
    }

    /// Sets the arm's muscles to `output`'s activations, less the damping compensation
    /// ([`Self::set_damping_compensation`]) of each muscle's lengthening velocity.
    pub fn apply(
        &self,
        output: &ControlOutput,
        muscles: &mut MuscleSet,
    ) -> Result<(), crate::error::MuscleError> {
        for (i, muscle) in self.model.muscles.iter().enumerate() {
            let k = self.parts.as_ref().map_or(i, |parts| parts.muscles[i]);
            if let Some(&activation) = output.activations.get(k) {
                let activation = if self.damping_compensation > 0.0 {
                    muscles
                        .get(muscle.handle)
                        .map_or(activation, |m| self.compensated(activation, m))
                } else {
                    activation
                };
                muscles.set_activation(muscle.handle, activation)?;
            }
        }
        Ok(())
    }

    /// `activation` of `muscle` less the damping compensation of its lengthening velocity,
    /// within its bounds.
    fn compensated(&self, activation: Real, muscle: &crate::muscle::Muscle) -> Real {
        let spindle = muscle.spindle();
        let compensated = muscle.model().damping_compensated(
            activation,
            spindle.length_m,
            spindle.lengthening_velocity,
            self.damping_compensation,
        );
        if compensated.is_finite() {
            compensated.clamp(0.0, muscle.max_activation())
        } else {
            activation
        }
    }

    /// Has [`Self::apply`] cancel `fraction` (in `[0, 1)`, 0 by default) of the muscles'
    /// velocity-dependent force by their activations, from each muscle's lengthening velocity
    /// over the last step ([`crate::muscle::MuscleModel::damping_compensated`]). The muscles'
    /// damping sets how fast an arm comes back to its goal (a time constant of damping over
    /// stiffness, about 0.9 s for the paper's muscles at game stiffnesses); cancelling half of
    /// it takes a 0.5 rad return to 0.65 of its time (the series springs' relaxation stays;
    /// docs/game-worlds.md). Rests are unchanged (no velocity, no compensation); the muscles
    /// still only pull, and an arm keeps the other half of its damping.
    pub fn set_damping_compensation(&mut self, fraction: Real) -> Result<(), ModelError> {
        if !(0.0..1.0).contains(&fraction) {
            return Err(ModelError::InvalidDampingCompensation { fraction });
        }
        self.damping_compensation = fraction;
        Ok(())
    }

    /// The fraction of the muscles' damping [`Self::apply`] cancels.
    #[must_use]
    pub fn damping_compensation(&self) -> Real {
        self.damping_compensation
    }
}

/// Each joint's stiffness equation, with `window` at the goal pose for the goals taken from it
/// (`None` where no goal is).
fn targets_in(goals: &[JointGoal], window: Option<&StiffnessWindow>) -> Vec<Target> {
    goals
        .iter()
        .enumerate()
        .map(|(j, goal)| match goal.stiffness {
            StiffnessGoal::Exact(k) => Target::Exact(k),
            StiffnessGoal::Within([low, high]) => Target::Within(low, high),
            extreme => match (window.and_then(|w| w.stiffness[j]), extreme) {
                (Some([stiffest, _]), StiffnessGoal::Stiffest) => Target::Exact(stiffest),
                (Some(_), StiffnessGoal::WindowFraction(f)) => window
                    .and_then(|w| w.at_fraction(j, f))
                    .map_or(Target::Free, Target::Exact),
                (Some([_, softest]), _) => Target::Exact(softest),
                // No activations hold the pose with every joint restoring.
                (None, _) => Target::Free,
            },
        })
        .collect()
}
