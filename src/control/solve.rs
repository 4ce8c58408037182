//! The controller's solve at one pose: bounded, weighted least squares on the torque balance
//! first and the stiffness goals in what freedom the balance leaves (see [`super`]).

use super::equations::torque_first;
use super::{GoalController, CONTROL_TOLERANCE};
use crate::math::Real;
use crate::model::{steady_affine, PathGeometry};
use crate::muscle::SteadyAffine;

/// Where a solve holds a muscle's activation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Bound {
    /// At 0 (slack if its stretch cannot make it pull).
    Off,
    /// Where it starts to pull: zero tension, the taut slope.
    Threshold,
    /// At its maximum.
    Max,
}

/// A joint's stiffness equation in a solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Target {
    /// No equation: the stiffness is what the least activation gives.
    Free,
    /// `k_jj` = this, N m/rad.
    Exact(Real),
    /// `k_jj` in `[low, high]`, N m/rad: an equation at the nearer end once it falls outside.
    Within(Real, Real),
}

impl Target {
    /// How far `stiffness` is from the target, N m/rad.
    pub(super) fn miss(self, stiffness: Real) -> Real {
        match self {
            Self::Free => 0.0,
            Self::Exact(k) => (stiffness - k).abs(),
            Self::Within(low, high) => (low - stiffness).max(stiffness - high).max(0.0),
        }
    }
}

/// The static model of an answer at a pose, per joint.
#[derive(Clone, Debug)]
pub(super) struct Balance {
    /// Remaining torque, N m.
    pub torques_nm: Vec<Real>,
    /// `k_jj`, N m/rad.
    pub stiffness: Vec<Real>,
    /// The unit of the tolerances, N m: gravity's and the tensions' terms.
    pub scale_nm: Real,
}

impl Balance {
    /// The torque at joints of nonzero weight is balanced to the tolerance.
    pub(super) fn balanced(&self, weights: &[Real]) -> bool {
        self.torques_nm
            .iter()
            .zip(weights)
            .all(|(t, &w)| w == 0.0 || t.abs() <= CONTROL_TOLERANCE * self.scale_nm)
    }

    /// Joint `j`'s stiffness meets `target` to the tolerance.
    pub(super) fn meets(&self, j: usize, target: Target) -> bool {
        target.miss(self.stiffness[j]) <= CONTROL_TOLERANCE * self.scale_nm
    }
}

/// Arms of up to this many muscles get the exhaustive solve where the active set misses (up
/// to `4^m` faces: 256 for four muscles, 4096 for six).
pub const EXHAUSTIVE_MAX_MUSCLES: usize = 6;

/// A muscle whose tension is this far below 0, relative to its tension's range, is at its
/// taut threshold to rounding.
const TAUT_ROUNDING: Real = 64.0 * Real::EPSILON;

/// One face's solve: the activations (the held at their bounds) and the stiffness per joint.
/// The controller keeps one, so that a solve allocates no face.
#[derive(Clone, Debug, Default)]
pub(super) struct Face {
    activations: Vec<Real>,
    /// `k_jj` of the affine model, N m/rad.
    stiffness: Vec<Real>,
    /// Free activations, in the muscles' order.
    free: Vec<usize>,
    /// The free activations' least-squares solution.
    solution: Vec<Real>,
}

/// How good an answer is: the weighted torque left first, then the weighted stiffness
/// misses, then the activation (all squared sums).
#[derive(Clone, Copy, Debug)]
struct Score {
    torque: Real,
    stiffness: Real,
    activation: Real,
    /// The tolerance unit, N m.
    scale: Real,
}

impl Score {
    fn better_than(&self, other: &Score) -> bool {
        let tolerance = (CONTROL_TOLERANCE * self.scale.max(other.scale)).powi(2);
        if (self.torque - other.torque).abs() > tolerance {
            return self.torque < other.torque;
        }
        if (self.stiffness - other.stiffness).abs() > tolerance {
            return self.stiffness < other.stiffness;
        }
        self.activation < other.activation
    }
}

impl GoalController {
    /// The activations that balance the torques at `geometry`'s pose (weighted by `weights`)
    /// and, within what that leaves free, meet `targets` (weighted alike) with the least
    /// activation, within the bounds `0 <= A <= A_max`: an active set on the bounds, started
    /// from the held bounds `self.held` (each round holds the worst violation at its bound),
    /// and on the `Within` ranges. Fast, but it can miss the best answer; see
    /// [`Self::solve_exhaustive`].
    pub(super) fn solve_at(
        &mut self,
        geometry: &PathGeometry,
        weights: &[Real],
        targets: &[Target],
    ) -> Vec<Real> {
        let (affine, mut face) = self.take_buffers(geometry);
        let (n, m) = (targets.len(), affine.len());
        self.hold_off();
        // The end of each `Within` range its stiffness is held at, once outside it.
        let mut pinned: Vec<Option<Real>> = vec![None; n];
        self.face(geometry, &affine, weights, targets, &pinned, &mut face);
        for _ in 0..=m + n {
            // The worst bound violation is held at its bound, and the rest solved again.
            let muscles = &self.model.muscles;
            let worst = face
                .free
                .iter()
                .map(|&k| {
                    let a = face.activations[k];
                    let over = (a - muscles[k].max_activation).max(-a);
                    let bound = if a > muscles[k].max_activation {
                        Bound::Max
                    } else {
                        Bound::Off
                    };
                    (k, over, bound)
                })
                .filter(|(_, over, _)| *over > 0.0)
                .max_by(|x, y| x.1.total_cmp(&y.1));
            if let Some((k, _, bound)) = worst {
                self.held[k] = Some(bound);
            } else if !pin_outside(targets, &mut pinned, &face.stiffness) {
                break;
            }
            self.face(geometry, &affine, weights, targets, &pinned, &mut face);
        }
        let answer = self.clamped(face.activations.clone());
        (self.affine, self.face) = (affine, face);
        answer
    }

    /// The best answer over every face of the activation box (each muscle free and taut, at
    /// 0, at its maximum, or where it starts to pull if its stretch leaves it slack at 0): the
    /// exact optimum of [`Self::solve_at`]'s problem, at up to `4^m` small solves; `None` for
    /// arms of more than [`EXHAUSTIVE_MAX_MUSCLES`] muscles. Leaves the best face's bounds
    /// held, for the next warm start.
    pub(super) fn solve_exhaustive(
        &mut self,
        geometry: &PathGeometry,
        weights: &[Real],
        targets: &[Target],
    ) -> Option<Vec<Real>> {
        let m = self.model.muscles.len();
        if m > EXHAUSTIVE_MAX_MUSCLES {
            return None;
        }
        let (affine, mut face) = self.take_buffers(geometry);
        let thresholds: Vec<Option<Real>> = (0..m)
            .map(|k| threshold(&affine[k], self.model.muscles[k].max_activation))
            .collect();
        let states: Vec<usize> = (0..m)
            .map(|k| match (self.off[k], thresholds[k]) {
                (true, _) => 1,
                (false, None) => 3,
                (false, Some(_)) => 4,
            })
            .collect();
        let faces: usize = states.iter().product();
        let mut best: Option<(Score, Vec<Option<Bound>>, Vec<Real>)> = None;
        for code in 0..faces {
            let mut digits = code;
            for k in 0..m {
                self.held[k] = if self.off[k] {
                    Some(Bound::Off)
                } else {
                    [
                        None,
                        Some(Bound::Off),
                        Some(Bound::Max),
                        Some(Bound::Threshold),
                    ][digits % states[k]]
                };
                digits /= states[k];
            }
            let mut pinned: Vec<Option<Real>> = vec![None; targets.len()];
            self.face(geometry, &affine, weights, targets, &pinned, &mut face);
            while pin_outside(targets, &mut pinned, &face.stiffness) {
                self.face(geometry, &affine, weights, targets, &pinned, &mut face);
            }
            let muscles = &self.model.muscles;
            let slack = 1e-9
                * muscles
                    .iter()
                    .map(|mu| mu.max_activation)
                    .fold(1.0, Real::max);
            // Free muscles are taut: from where they start to pull to their maximum.
            let inside = face.free.iter().all(|&k| {
                let a = face.activations[k];
                let low = thresholds[k].unwrap_or(0.0);
                a >= low - slack && a <= muscles[k].max_activation + slack
            });
            if !inside {
                continue;
            }
            let activations = self.clamped(face.activations.clone());
            let score = self.score(geometry, &activations, weights, targets);
            if best.as_ref().is_none_or(|(b, _, _)| score.better_than(b)) {
                best = Some((score, self.held.clone(), activations));
            }
        }
        (self.affine, self.face) = (affine, face);
        let (_, held, activations) = best?;
        self.held = held;
        Some(activations)
    }

    /// Which of two answers at `geometry` is better for the goals (see [`Score`]).
    pub(super) fn better(
        &self,
        geometry: &PathGeometry,
        a: &[Real],
        b: &[Real],
        weights: &[Real],
        targets: &[Target],
    ) -> bool {
        let (sa, sb) = (
            self.score(geometry, a, weights, targets),
            self.score(geometry, b, weights, targets),
        );
        sa.better_than(&sb)
    }

    fn score(
        &self,
        geometry: &PathGeometry,
        activations: &[Real],
        weights: &[Real],
        targets: &[Target],
    ) -> Score {
        let balance = self.balance(geometry, activations);
        let squared = |values: &mut dyn Iterator<Item = Real>| values.map(|v| v * v).sum();
        Score {
            torque: squared(&mut (0..targets.len()).map(|j| weights[j] * balance.torques_nm[j])),
            stiffness: squared(
                &mut (0..targets.len()).map(|j| weights[j] * targets[j].miss(balance.stiffness[j])),
            ),
            activation: squared(&mut activations.iter().copied()),
            scale: balance.scale_nm,
        }
    }

    /// The controller's buffers, taken out for a solve (put them back after it): each
    /// muscle's steady tension, affine in its activation, at `geometry`'s pose, and a face.
    fn take_buffers(&mut self, geometry: &PathGeometry) -> (Vec<SteadyAffine>, Face) {
        let mut affine = std::mem::take(&mut self.affine);
        affine.clear();
        let muscles = self.model.muscles.iter().enumerate();
        affine.extend(muscles.map(|(k, muscle)| steady_affine(muscle, geometry.length_m(k))));
        (affine, std::mem::take(&mut self.face))
    }

    /// Holds the muscles left off at 0.
    fn hold_off(&mut self) {
        for (held, &off) in self.held.iter_mut().zip(&self.off) {
            if off {
                *held = Some(Bound::Off);
            }
        }
    }

    fn clamped(&self, mut activations: Vec<Real>) -> Vec<Real> {
        for (a, muscle) in activations.iter_mut().zip(&self.model.muscles) {
            *a = a.clamp(0.0, muscle.max_activation);
        }
        activations
    }

    /// The least-squares answer with the bounds `self.held` holds and the free activations
    /// solved: torque balance first ([`torque_first`]), then the exact and the pinned
    /// stiffness targets.
    fn face(
        &mut self,
        geometry: &PathGeometry,
        affine: &[SteadyAffine],
        weights: &[Real],
        targets: &[Target],
        pinned: &[Option<Real>],
        face: &mut Face,
    ) {
        let n = targets.len();
        let muscles = &self.model.muscles;
        let m = muscles.len();
        let activations = &mut face.activations;
        activations.clear();
        activations.resize(m, 0.0);
        for (k, held) in self.held.iter().enumerate() {
            activations[k] = match held {
                None | Some(Bound::Off) => 0.0,
                Some(Bound::Max) => muscles[k].max_activation,
                Some(Bound::Threshold) => {
                    threshold(&affine[k], muscles[k].max_activation).unwrap_or(0.0)
                }
            };
        }
        face.free.clear();
        face.free.extend((0..m).filter(|&k| self.held[k].is_none()));
        let f = face.free.len();
        let eq = &mut self.equations;
        eq.reset(n, f);
        for j in 0..n {
            eq.torque_rhs[j] = -geometry.gravity_torque_nm(j);
            eq.stiffness_fixed[j] = geometry.gravity_stiffness(j, j);
        }
        let mut column = 0;
        for (k, steady) in affine.iter().enumerate() {
            let gradient = geometry.gradient(k);
            let is_free = self.held[k].is_none();
            let at_threshold = self.held[k] == Some(Bound::Threshold);
            // A muscle held at 0 whose stretch cannot make it pull is slack: no terms.
            if !is_free && !at_threshold && steady.tension_at(activations[k]) <= 0.0 {
                continue;
            }
            let held_activation = if is_free { 0.0 } else { activations[k] };
            let fixed_tension = if at_threshold {
                0.0
            } else {
                steady.tension_at(held_activation)
            };
            let fixed_slope = steady.slope_n_per_m + steady.slope_per_activation * held_activation;
            for j in 0..n {
                let curvature = geometry.hessian(k, j, j);
                eq.torque_rhs[j] += fixed_tension * gradient[j];
                eq.stiffness_fixed[j] -=
                    fixed_slope * gradient[j] * gradient[j] + fixed_tension * curvature;
                if is_free {
                    eq.torque[j * f + column] = -steady.tension_per_activation * gradient[j];
                    eq.stiffness[j * f + column] = -steady.tension_per_activation * curvature
                        - steady.slope_per_activation * gradient[j] * gradient[j];
                }
            }
            column += usize::from(is_free);
        }
        for j in 0..n {
            let goal = match (targets[j], pinned[j]) {
                (Target::Exact(k), _) | (Target::Within(..), Some(k)) => k,
                _ => continue,
            };
            let w = weights[j];
            for c in 0..f {
                let value = eq.stiffness[j * f + c] * w;
                eq.goal.push(value);
            }
            eq.goal_rhs.push((goal - eq.stiffness_fixed[j]) * w);
        }
        for j in 0..n {
            eq.torque[j * f..(j + 1) * f]
                .iter_mut()
                .for_each(|v| *v *= weights[j]);
            eq.torque_rhs[j] *= weights[j];
        }
        let solution = &mut face.solution;
        solution.clear();
        solution.resize(f, 0.0);
        torque_first(eq, solution);
        for (c, &k) in face.free.iter().enumerate() {
            face.activations[k] = solution[c];
        }
        face.stiffness.clear();
        face.stiffness.extend((0..n).map(|j| {
            let row = &eq.stiffness[j * f..(j + 1) * f];
            let held: Real = row.iter().zip(solution.iter()).map(|(r, a)| r * a).sum();
            held + eq.stiffness_fixed[j]
        }));
    }

    /// The static model of `activations` at `geometry`'s pose: each muscle's steady tension
    /// and slope (affine in its activation, as [`crate::model::ArmModel::state`] has them off
    /// the taut threshold), the diagonal of the stiffness.
    pub(super) fn balance(&self, geometry: &PathGeometry, activations: &[Real]) -> Balance {
        let n = geometry.joint_count();
        let mut torques: Vec<Real> = (0..n).map(|j| geometry.gravity_torque_nm(j)).collect();
        let mut stiffness: Vec<Real> = (0..n).map(|j| geometry.gravity_stiffness(j, j)).collect();
        let mut scale: Real = (0..n).map(|j| torques[j].abs() + stiffness[j].abs()).sum();
        for (k, muscle) in self.model.muscles.iter().enumerate() {
            let steady = steady_affine(muscle, geometry.length_m(k));
            let tension = steady.tension_at(activations[k]);
            // Taut from the activation where it starts to pull, as the stiffness window has
            // it: at that threshold the stiffness is the taut side's.
            let rounding = TAUT_ROUNDING
                * (steady.tension_n.abs() + steady.tension_per_activation * muscle.max_activation);
            if tension < -rounding {
                continue;
            }
            let tension = tension.max(0.0);
            let slope = steady.slope_n_per_m + steady.slope_per_activation * activations[k];
            let gradient = geometry.gradient(k);
            for j in 0..n {
                torques[j] -= tension * gradient[j];
                stiffness[j] -=
                    slope * gradient[j] * gradient[j] + tension * geometry.hessian(k, j, j);
                scale += tension * gradient[j].abs();
            }
        }
        Balance {
            torques_nm: torques,
            stiffness,
            scale_nm: scale.max(Real::MIN_POSITIVE),
        }
    }
}

/// The activation where a muscle shortened below its slack length starts to pull, if within
/// `(0, max)`.
fn threshold(steady: &SteadyAffine, max_activation: Real) -> Option<Real> {
    let at = -steady.tension_n / steady.tension_per_activation;
    (steady.tension_n < 0.0 && steady.tension_per_activation > 0.0 && at < max_activation)
        .then_some(at)
}

/// Pins each unpinned `Within` target whose `stiffness` is outside its range at the nearer
/// end; returns whether it pinned any.
fn pin_outside(targets: &[Target], pinned: &mut [Option<Real>], stiffness: &[Real]) -> bool {
    let mut any = false;
    for (j, (&target, pin)) in targets.iter().zip(pinned.iter_mut()).enumerate() {
        if let (Target::Within(low, high), None) = (target, &pin) {
            if stiffness[j] < low || stiffness[j] > high {
                *pin = Some(stiffness[j].clamp(low, high));
                any = true;
            }
        }
    }
    any
}
