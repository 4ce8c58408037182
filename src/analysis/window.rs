//! [`ArmModel::stiffness_window`]: which joint stiffness the muscles can hold a pose with.
//!
//! At a fixed pose each muscle's steady tension and its slope are affine in its activation (for
//! either muscle model), so the joint torques and the diagonal stiffness `k_jj` are too. The
//! activations that hold the pose (every torque zero, gravity included) with every joint
//! restoring (`k_jj < 0`) form a union of polytopes, one per set of slack muscles (a muscle
//! shortened below its slack length adds nothing until its activation makes it pull, and its
//! taut slope from there on); `k_jj`'s extremes over each are at its vertices, which are
//! enumerated exactly (arms of a few muscles per joint: 45 small systems per set for the 2DOF
//! arm).
//!
//! | quantity | meaning | unit |
//! |---|---|---|
//! | most restoring `k_min` | the stiffest the muscles hold the pose with | N m/rad |
//! | least restoring `k_max` | the most compliant (still `< 0`) | N m/rad |
//! | window `k_min / k_max` | how far co-contraction moves the stiffness there | 1 |

use crate::math::{na, Real};
use crate::model::{ArmModel, ModelError};
use crate::muscle::MuscleModel;

/// The stiffness the muscles can hold one pose with.
#[derive(Clone, Debug, PartialEq)]
pub struct StiffnessWindow {
    /// The joint angles, rad.
    pub angles_rad: Vec<Real>,
    /// Some activations hold the pose (every torque zero), whatever the stiffness.
    pub balanced: bool,
    /// Per joint: `[most restoring, least restoring]` `k_jj` (N m/rad) over the activations
    /// that hold the pose with every joint restoring; `None` if no activation does.
    pub stiffness: Vec<Option<[Real; 2]>>,
    /// Per joint: the `k_jj` those activations hold the pose with, as disjoint `[low, high]`
    /// ranges (N m/rad), most restoring first; their hull is `stiffness`. A muscle's slack
    /// threshold can leave a gap: a slack muscle adds nothing, a taut one its whole slope, so
    /// the stiffness jumps where it starts to pull, and a stiffness in the gap is held by no
    /// activations.
    pub ranges: Vec<Vec<[Real; 2]>>,
}

impl StiffnessWindow {
    /// `true` if some activations hold the pose with every joint restoring.
    #[must_use]
    pub fn held_stably(&self) -> bool {
        self.stiffness.iter().all(Option::is_some)
    }

    /// The smallest window over the joints (1 where a joint cannot be held stably).
    #[must_use]
    pub fn smallest_ratio(&self) -> Real {
        (0..self.stiffness.len())
            .map(|j| self.ratio(j).unwrap_or(1.0))
            .fold(Real::INFINITY, Real::min)
    }

    /// The stiffness `fraction` (0 to 1) of the way through joint `j`'s held ranges from the
    /// most compliant end (0) to the stiffest (1), gaps skipped (`None` if the pose cannot be
    /// held with the joint restoring). Where a range is a single stiffness it takes no part
    /// of the way: it is met only at an end.
    #[must_use]
    pub fn at_fraction(&self, j: usize, fraction: Real) -> Option<Real> {
        let ranges = self.ranges.get(j).filter(|r| !r.is_empty())?;
        let width: Real = ranges.iter().map(|[low, high]| high - low).sum();
        let mut left = fraction.clamp(0.0, 1.0) * width;
        for &[low, high] in ranges.iter().rev() {
            if left <= high - low {
                return Some(high - left);
            }
            left -= high - low;
        }
        // Past the last range by rounding: the stiffest.
        Some(ranges[0][0])
    }

    /// The fraction of the way through joint `j`'s held ranges (as [`Self::at_fraction`]) at
    /// `stiffness`, N m/rad: 0 at or above the most compliant end, 1 at or below the stiffest,
    /// the nearer range's end in a gap (`None` if the pose cannot be held with the joint
    /// restoring).
    #[must_use]
    pub fn fraction_of(&self, j: usize, stiffness: Real) -> Option<Real> {
        let ranges = self.ranges.get(j).filter(|r| !r.is_empty())?;
        let width: Real = ranges.iter().map(|[low, high]| high - low).sum();
        if width <= 0.0 {
            return Some(if stiffness <= ranges[0][0] { 1.0 } else { 0.0 });
        }
        let mut along = 0.0;
        for &[low, high] in ranges.iter().rev() {
            if stiffness >= low {
                return Some(((along + high - stiffness.min(high)) / width).clamp(0.0, 1.0));
            }
            along += high - low;
        }
        Some(1.0)
    }

    /// Joint `j`'s window, the ratio of the most to the least restoring stiffness (`None` if the
    /// pose cannot be held; infinite if the least restoring is 0 to rounding).
    #[must_use]
    pub fn ratio(&self, j: usize) -> Option<Real> {
        let [stiffest, softest] = self.stiffness.get(j).copied().flatten()?;
        Some(if softest < 0.0 {
            stiffest / softest
        } else {
            Real::INFINITY
        })
    }
}

impl ArmModel {
    /// The window of joint stiffness the muscles can hold `angles_rad` with (see the module
    /// docs): a restoring margin of the solves' rounding keeps `k_jj < 0` strict.
    pub fn stiffness_window(&self, angles_rad: &[Real]) -> Result<StiffnessWindow, ModelError> {
        self.stiffness_window_within(angles_rad, &self.max_activations())
    }

    /// [`Self::stiffness_window`] with the activations bounded by `max_activations` (N, the
    /// model's muscle order, each within `[0, max]`) instead of the muscles' maxima.
    pub(crate) fn stiffness_window_within(
        &self,
        angles_rad: &[Real],
        max_activations: &[Real],
    ) -> Result<StiffnessWindow, ModelError> {
        let n = self.joint_count();
        self.check_angles(angles_rad)?;
        // A muscle that is slack below an activation adds nothing there, not its taut slope:
        // the held activations are a union of polytopes, one per set of slack muscles.
        let taut = Programme::at(self, angles_rad, max_activations, &[]);
        let can_slack: Vec<usize> = (0..taut.low.len())
            .filter(|&i| taut.low[i] > 0.0 && taut.low[i] < taut.high[i])
            .collect();
        let mut balanced = false;
        let mut ranges: Vec<Vec<[Real; 2]>> = vec![Vec::new(); n];
        for set in 0..1usize << can_slack.len() {
            let slack: Vec<usize> = (0..can_slack.len())
                .filter(|b| set >> b & 1 == 1)
                .map(|b| can_slack[b])
                .collect();
            let programme = Programme::at(self, angles_rad, max_activations, &slack);
            balanced = balanced || !programme.vertices(false).is_empty();
            // Each set's polytope is convex: its stiffness at a joint is one range.
            let mut set_ranges: Vec<Option<[Real; 2]>> = vec![None; n];
            for a in programme.vertices(true) {
                for (j, range) in set_ranges.iter_mut().enumerate() {
                    let k = programme.stiffness_at(j, &a) as Real;
                    let [low, high] = range.get_or_insert([k, k]);
                    *low = low.min(k);
                    *high = high.max(k);
                }
            }
            for (j, range) in set_ranges.into_iter().enumerate() {
                ranges[j].extend(range);
            }
        }
        for joint in &mut ranges {
            merge_ranges(joint, taut.scale);
        }
        let stiffness = ranges
            .iter()
            .map(|r| Some([r.first()?[0], r.last()?[1]]))
            .collect();
        Ok(StiffnessWindow {
            angles_rad: angles_rad.to_vec(),
            balanced,
            stiffness,
            ranges,
        })
    }

    /// The same model with every MuJoCo muscle's operating `range` replaced (linear muscles
    /// unchanged), e.g. to compare ranges without building the arm again.
    #[must_use]
    pub fn with_mujoco_range(&self, range: [Real; 2]) -> Self {
        let mut model = self.clone();
        for muscle in &mut model.muscles {
            if let MuscleModel::Mujoco(m) = &mut muscle.model {
                m.range = range;
            }
        }
        model
    }

    /// The MuJoCo operating range of width `width` (normalised length; MuJoCo's default is 0.3)
    /// that holds the most of `poses` stably and, among those, has the widest smallest window
    /// over `central` (indices into `poses`): a scan of the range's lower end over `[0.3, 1.2]`
    /// in steps of 0.01. Returns the range and the windows at its poses.
    pub fn best_mujoco_range(
        &self,
        width: Real,
        poses: &[Vec<Real>],
        central: &[usize],
    ) -> Result<([Real; 2], Vec<StiffnessWindow>), ModelError> {
        // (poses held stably, smallest central window), the range, its windows.
        type Candidate = ((usize, Real), [Real; 2], Vec<StiffnessWindow>);
        let mut best: Option<Candidate> = None;
        for step in 0..=90 {
            let low = 0.3 + 0.01 * step as Real;
            let range = [low, low + width];
            let model = self.with_mujoco_range(range);
            let windows: Vec<StiffnessWindow> = poses
                .iter()
                .map(|q| model.stiffness_window(q))
                .collect::<Result<_, _>>()?;
            let held = windows.iter().filter(|w| w.held_stably()).count();
            let smallest = central
                .iter()
                .filter_map(|&i| windows.get(i))
                .map(StiffnessWindow::smallest_ratio)
                .fold(Real::INFINITY, Real::min);
            let score = (held, smallest);
            if best.as_ref().is_none_or(|(b, _, _)| score > *b) {
                best = Some((score, range, windows));
            }
        }
        let (_, range, windows) = best.ok_or(ModelError::NoJoints)?;
        Ok((range, windows))
    }
}

/// The linear programme of one pose: `torque = t0 + T a = 0`, `k = k0 + K a <= -margin`,
/// `low <= a <= high`. Solved in f64 in either build (the vertices' small systems lose the
/// stiffest ones to f32 rounding).
struct Programme {
    t0: na::DVector<f64>,
    t: na::DMatrix<f64>,
    k0: na::DVector<f64>,
    k: na::DMatrix<f64>,
    low: Vec<f64>,
    high: Vec<f64>,
    /// The unit of the feasibility tolerances, N m.
    scale: f64,
}

impl Programme {
    /// The programme at `angles`, the muscles `slack` lists held slack (at 0, adding
    /// nothing); the others taut from where they start to pull.
    fn at(model: &ArmModel, angles: &[Real], max_activations: &[Real], slack: &[usize]) -> Self {
        let (n, m) = (model.joint_count(), model.muscle_count());
        let geometry = model.geometry_with(angles, false);
        let mut t0 = na::DVector::from_fn(n, |j, _| geometry.gravity_torque_nm(j) as f64);
        let mut k0 = na::DVector::from_fn(n, |j, _| geometry.gravity_stiffness(j, j) as f64);
        let (mut t, mut k) = (na::DMatrix::zeros(n, m), na::DMatrix::zeros(n, m));
        let mut high: Vec<f64> = max_activations.iter().map(|&a| a as f64).collect();
        let mut low = vec![0.0; m];
        let mut scale: f64 = t0.iter().chain(k0.iter()).map(|v| v.abs()).sum();
        for (i, muscle) in model.muscles.iter().enumerate() {
            let affine = muscle
                .model
                .steady_affine(geometry.length_m(i), muscle.rest_length_m);
            let (t_0, t_a) = (
                affine.tension_n as f64,
                affine.tension_per_activation as f64,
            );
            let (s_0, s_a) = (
                affine.slope_n_per_m as f64,
                affine.slope_per_activation as f64,
            );
            if slack.contains(&i) {
                high[i] = 0.0;
                continue;
            }
            // Taut from the activation where it starts to pull.
            if t_0 < 0.0 && t_a > 0.0 {
                low[i] = (-t_0 / t_a).min(high[i]);
            }
            if t_0 + t_a * high[i] <= 0.0 {
                continue;
            }
            let gradient = geometry.gradient(i);
            for j in 0..n {
                let (g, h) = (gradient[j] as f64, geometry.hessian(i, j, j) as f64);
                t0[j] -= t_0 * g;
                t[(j, i)] = -t_a * g;
                k0[j] -= s_0 * g * g + t_0 * h;
                k[(j, i)] = -s_a * g * g - t_a * h;
                scale += (t_0 + t_a * high[i]).abs() * (g.abs() + h.abs());
            }
        }
        Self {
            t0,
            t,
            k0,
            k,
            low,
            high,
            scale: scale.max(f64::MIN_POSITIVE),
        }
    }

    fn stiffness_at(&self, j: usize, a: &na::DVector<f64>) -> f64 {
        self.k0[j] + (self.k.row(j) * a)[0]
    }

    /// The feasible vertices: every choice of `m - n` active inequalities (bounds and, if
    /// `restoring`, `k_jj <= -margin`) with the `n` equalities, solved and kept if feasible.
    fn vertices(&self, restoring: bool) -> Vec<na::DVector<f64>> {
        let (n, m) = (self.t0.len(), self.low.len());
        // A restoring joint is one below -1e-9 of the torque scale; a torque balanced to 1e-9.
        let margin = 1e-9 * self.scale;
        // Inequalities `row . a <= rhs`.
        let mut rows: Vec<(na::RowDVector<f64>, f64)> = Vec::with_capacity(2 * m + n);
        for i in 0..m {
            let mut unit = na::RowDVector::zeros(m);
            unit[i] = 1.0;
            rows.push((unit.clone(), self.high[i]));
            rows.push((-unit, -self.low[i]));
        }
        if restoring {
            for j in 0..n {
                rows.push((self.k.row(j).into_owned(), -margin - self.k0[j]));
            }
        }
        let feasible = |a: &na::DVector<f64>| {
            let torque_ok =
                (0..n).all(|j| (self.t0[j] + (self.t.row(j) * a)[0]).abs() <= 1e-9 * self.scale);
            let rows_ok = rows
                .iter()
                .all(|(row, rhs)| (row * a)[0] <= rhs + 1e-12 * self.scale.max(1.0));
            torque_ok && rows_ok
        };
        let mut vertices = Vec::new();
        if m < n {
            return vertices;
        }
        for active in combinations(rows.len(), m - n) {
            let mut system = na::DMatrix::<f64>::zeros(m, m);
            let mut rhs = na::DVector::<f64>::zeros(m);
            for j in 0..n {
                system.row_mut(j).copy_from(&self.t.row(j));
                rhs[j] = -self.t0[j];
            }
            for (r, &c) in active.iter().enumerate() {
                system.row_mut(n + r).copy_from(&rows[c].0);
                rhs[n + r] = rows[c].1;
            }
            if let Some(a) = system.lu().solve(&rhs) {
                if a.iter().all(|v| v.is_finite()) && feasible(&a) {
                    vertices.push(a);
                }
            }
        }
        vertices
    }
}

/// Sorts `ranges` by their low end and merges those that overlap or meet within the vertices'
/// rounding (1e-9 of `scale`, N m/rad).
fn merge_ranges(ranges: &mut Vec<[Real; 2]>, scale: f64) {
    let touch = (1e-9 * scale.max(1.0)) as Real;
    ranges.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut merged: Vec<[Real; 2]> = Vec::with_capacity(ranges.len());
    for &[low, high] in ranges.iter() {
        match merged.last_mut() {
            Some(last) if low <= last[1] + touch => last[1] = last[1].max(high),
            _ => merged.push([low, high]),
        }
    }
    *ranges = merged;
}

/// Every `k`-subset of `0..count`, in lexicographic order.
fn combinations(count: usize, k: usize) -> Vec<Vec<usize>> {
    let mut all = Vec::new();
    let mut chosen: Vec<usize> = (0..k).collect();
    if k > count {
        return all;
    }
    loop {
        all.push(chosen.clone());
        let Some(i) = (0..k).rev().find(|&i| chosen[i] < count - k + i) else {
            return all;
        };
        chosen[i] += 1;
        for j in i + 1..k {
            chosen[j] = chosen[j - 1] + 1;
        }
    }
}
