//! A face's linear equations in its free activations and their solve: the torque balance in
//! least squares first, the stiffness goals in what it leaves free (see [`super`]); the warm
//! square case by elimination, the rest by SVDs with NumPy's rank cut.

use crate::math::{na, Real};

/// A face's equations in the free activations `A_f`, row-major, kept by the controller between
/// solves so that a warm solve allocates little.
#[derive(Clone, Debug, Default)]
pub(super) struct FaceEquations {
    /// Free activations (columns).
    pub(super) free: usize,
    /// `torque_j = torque[j] . A_f - torque_rhs[j]`, times joint `j`'s weight.
    pub(super) torque: Vec<Real>,
    pub(super) torque_rhs: Vec<Real>,
    /// `k_jj = stiffness[j] . A_f + stiffness_fixed[j]`.
    pub(super) stiffness: Vec<Real>,
    pub(super) stiffness_fixed: Vec<Real>,
    /// The stiffness goals `goal[r] . A_f = goal_rhs[r]`, times their joint's weight.
    pub(super) goal: Vec<Real>,
    pub(super) goal_rhs: Vec<Real>,
    /// The stacked square system of [`square_solve`], augmented with its right-hand side.
    square: Vec<Real>,
}

impl FaceEquations {
    /// Zeroed equations for `joints` joints and `free` free activations, no goal rows.
    pub(super) fn reset(&mut self, joints: usize, free: usize) {
        self.free = free;
        for (buffer, len) in [
            (&mut self.torque, joints * free),
            (&mut self.stiffness, joints * free),
            (&mut self.torque_rhs, joints),
            (&mut self.stiffness_fixed, joints),
        ] {
            buffer.clear();
            buffer.resize(len, 0.0);
        }
        self.goal.clear();
        self.goal_rhs.clear();
    }

    fn torque_rows(&self) -> usize {
        self.torque_rhs.len()
    }

    fn goal_rows(&self) -> usize {
        self.goal_rhs.len()
    }
}

/// The least-norm `a` (written to `solution`, one per free activation) that solves
/// `torque a = torque_rhs` in least squares and, among those, `goal a = goal_rhs` in least
/// squares: the torque balance comes first.
pub(super) fn torque_first(eq: &mut FaceEquations, solution: &mut [Real]) {
    let free = eq.free;
    if free == 0 {
        return;
    }
    if !square_solve(eq, solution) {
        svd_solve(eq, solution);
    }
}

/// [`torque_first`] by SVDs, whatever the shape and rank of the equations (NumPy's `lstsq`
/// rank cut).
fn svd_solve(eq: &FaceEquations, solution: &mut [Real]) {
    let free = eq.free;
    let torque = na::DMatrix::from_row_slice(eq.torque_rows(), free, &eq.torque);
    let torque_rhs = na::DVector::from_column_slice(&eq.torque_rhs);
    let goal = na::DMatrix::from_row_slice(eq.goal_rows(), free, &eq.goal);
    let goal_rhs = na::DVector::from_column_slice(&eq.goal_rhs);
    let svd = torque.clone().svd(true, true);
    let cut = rank_cut(&svd.singular_values, torque.nrows().max(free));
    let balanced = svd
        .solve(&torque_rhs, cut)
        .unwrap_or_else(|_| na::DVector::zeros(free));
    let rank = svd.singular_values.iter().filter(|&&s| s > cut).count();
    let answer = if goal.nrows() == 0 || rank == free {
        balanced
    } else {
        // The projector on the torque rows' null space: what the balance leaves free.
        let mut null = na::DMatrix::<Real>::identity(free, free);
        if let Some(v_t) = &svd.v_t {
            for (i, &sigma) in svd.singular_values.iter().enumerate() {
                if sigma > cut {
                    let v = v_t.row(i);
                    null -= v.transpose() * v;
                }
            }
        }
        let remaining = &goal_rhs - &goal * &balanced;
        let reduced = &goal * &null;
        // Rank relative to the goal rows themselves: the projection's rounding is no direction.
        // That rounding is a few EPS per term of each product; the margin keeps it below the cut
        // (a goal row along a torque row leaves 0.75 of `size EPS` in f64, 1.6 in f32).
        let goal_size = goal.nrows().max(free) as Real;
        let cut =
            (goal.norm() * goal_size * PROJECTION_ROUNDING * Real::EPSILON).max(Real::MIN_POSITIVE);
        let svd = reduced.svd(true, true);
        let step = svd
            .solve(&remaining, cut)
            .unwrap_or_else(|_| na::DVector::zeros(free));
        balanced + null * step
    };
    solution.copy_from_slice(answer.as_slice());
}

/// How many `size EPS` of the goal rows' norm count as rounding in the goal rows projected on
/// what the torque balance leaves free.
const PROJECTION_ROUNDING: Real = 64.0;

/// Pivots of [`square_solve`]'s elimination below this share of the largest make it give way to
/// the SVD: the stacked system is then too near singular for its one answer to be the
/// least-squares one to rounding.
const SQUARE_PIVOT_RATIO: Real = if cfg!(feature = "f64") { 1e-8 } else { 1e-3 };

/// [`torque_first`]'s answer where torques and goals together are as many equations as free
/// activations and independent: the one exact solution, by Gaussian elimination with partial
/// pivoting (the warm case of a reachable goal: no SVD), written to `solution`; `false` where
/// they are not (`solution` is then scratch).
fn square_solve(eq: &mut FaceEquations, solution: &mut [Real]) -> bool {
    let free = eq.free;
    let split = eq.torque_rows();
    if split + eq.goal_rows() != free {
        return false;
    }
    // The stacked system, augmented with its right-hand side, row by row.
    let width = free + 1;
    let rows = &mut eq.square;
    rows.clear();
    for r in 0..free {
        let (row, rhs) = if r < split {
            (&eq.torque[r * free..(r + 1) * free], eq.torque_rhs[r])
        } else {
            let g = r - split;
            (&eq.goal[g * free..(g + 1) * free], eq.goal_rhs[g])
        };
        rows.extend_from_slice(row);
        rows.push(rhs);
    }
    let (mut smallest, mut largest) = (Real::INFINITY, 0.0);
    for c in 0..free {
        let mut pivot = c;
        for r in c + 1..free {
            if rows[r * width + c].abs() > rows[pivot * width + c].abs() {
                pivot = r;
            }
        }
        if pivot != c {
            for k in c..width {
                rows.swap(c * width + k, pivot * width + k);
            }
        }
        let p = rows[c * width + c];
        (smallest, largest) = (smallest.min(p.abs()), Real::max(largest, p.abs()));
        if p == 0.0 {
            return false;
        }
        for r in c + 1..free {
            let factor = rows[r * width + c] / p;
            for k in c..width {
                rows[r * width + k] -= factor * rows[c * width + k];
            }
        }
    }
    // NaN pivots pass here; the answer's finiteness below catches them.
    if smallest <= SQUARE_PIVOT_RATIO * largest {
        return false;
    }
    for r in (0..free).rev() {
        let known: Real = (r + 1..free)
            .map(|k| rows[r * width + k] * solution[k])
            .sum();
        solution[r] = (rows[r * width + free] - known) / rows[r * width + r];
    }
    solution.iter().all(|v| v.is_finite())
}

/// The singular values below which a matrix of `size` rows or columns counts as rank
/// deficient: rounding's share of the largest (NumPy's `matrix_rank` default).
fn rank_cut(singular_values: &na::DVector<Real>, size: usize) -> Real {
    let largest = singular_values.iter().copied().fold(0.0, Real::max);
    (largest * size as Real * Real::EPSILON).max(Real::MIN_POSITIVE)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Square systems of torque and goal rows with entries from a fixed pseudo-random sequence.
    fn square_systems() -> impl Iterator<Item = FaceEquations> {
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as Real / (1u64 << 53) as Real - 0.5
        };
        (0..200).map(move |i| {
            let free = 1 + i % 6;
            // A face has a torque row per joint: one at least.
            let torque_rows = 1 + (i / 6) % free;
            let goal_rows = free - torque_rows;
            let mut eq = FaceEquations::default();
            eq.reset(torque_rows, free);
            eq.torque.iter_mut().for_each(|v| *v = next());
            eq.torque_rhs.iter_mut().for_each(|v| *v = next());
            eq.goal = (0..goal_rows * free).map(|_| next()).collect();
            eq.goal_rhs = (0..goal_rows).map(|_| next()).collect();
            eq
        })
    }

    #[test]
    fn the_square_solve_gives_the_svds_answer() {
        let (mut solved, mut worst, mut worst_backward) = (0, 0.0 as Real, 0.0 as Real);
        for mut eq in square_systems() {
            let mut by_svd = vec![0.0; eq.free];
            svd_solve(&eq, &mut by_svd);
            let mut by_elimination = vec![0.0; eq.free];
            if !square_solve(&mut eq, &mut by_elimination) {
                continue;
            }
            solved += 1;
            let stacked = na::DMatrix::from_row_slice(
                eq.free,
                eq.free,
                &[eq.torque.clone(), eq.goal.clone()].concat(),
            );
            let rhs = na::DVector::from_column_slice(
                &[eq.torque_rhs.clone(), eq.goal_rhs.clone()].concat(),
            );
            // The normwise backward error of an answer: the smallest relative change of the
            // system that it solves exactly.
            let row_norm = stacked
                .row_iter()
                .map(|r| r.abs().sum())
                .fold(0.0, Real::max);
            let backward = |x: &[Real]| {
                let x = na::DVector::from_column_slice(x);
                // Evaluated in the precision: no answer gets below its rounding.
                ((&stacked * &x - &rhs).amax() / (row_norm * x.amax() + rhs.amax()))
                    .max(Real::EPSILON)
            };
            let (elimination, svd) = (backward(&by_elimination), backward(&by_svd));
            // Solved to rounding: a few EPS per term.
            assert!(
                elimination <= 4.0 * eq.free as Real * Real::EPSILON,
                "backward error {elimination:e}"
            );
            // The two answers differ by what their backward errors allow: each is within
            // condition x backward error of the exact one (to first order, twice for safety; the
            // condition in the max norm is at most `free` times the 2-norm one).
            let sigma = stacked.singular_values();
            let condition = sigma.max() / sigma.min();
            let scale = by_svd.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
            for (a, b) in by_elimination.iter().zip(&by_svd) {
                let allowed = 2.0 * eq.free as Real * condition * (elimination + svd) * scale;
                worst = worst.max((a - b).abs() / allowed);
                assert!(
                    (a - b).abs() <= allowed,
                    "{a} against {b}: condition {condition:e}, backward errors {elimination:e}, {svd:e}"
                );
            }
            worst_backward = worst_backward.max(elimination / Real::EPSILON);
        }
        eprintln!(
            "largest difference {worst} of the allowed, largest backward error {worst_backward} EPS"
        );
        assert!(
            solved >= 150,
            "only {solved} of 200 systems were well conditioned"
        );
    }

    #[test]
    fn a_singular_square_system_goes_to_the_svd() {
        let mut eq = FaceEquations::default();
        eq.reset(1, 2);
        eq.torque.copy_from_slice(&[1.0, 2.0]);
        eq.torque_rhs[0] = 1.0;
        eq.goal = vec![2.0, 4.0];
        eq.goal_rhs = vec![2.0];
        assert!(!square_solve(&mut eq, &mut [0.0; 2]));
        let mut solution = [0.0; 2];
        torque_first(&mut eq, &mut solution);
        // The least-norm answer of a + 2b = 1: (1, 2) / 5.
        for (a, b) in solution.iter().zip([0.2, 0.4]) {
            assert!((a - b).abs() < 1e3 * Real::EPSILON, "{solution:?}");
        }
    }
}
