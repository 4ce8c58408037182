//! [`ArmModel::length_range`]: a path's shortest and longest length over the box of the joint
//! limits (MuJoCo's actuator `lengthrange`, which its muscle normalises lengths with).

use super::arm_model::ArmModel;
use super::error::ModelError;
use crate::math::{Real, Vector};
use crate::muscle::Attachment;

/// Grid points per spanned joint, by the number of spanned joints (at most about 10^5 paths).
fn grid_points(spanned: usize) -> usize {
    match spanned {
        0 | 1 => 1025,
        2 => 129,
        3 => 33,
        4 => 17,
        _ => (100_000f64.powf(1.0 / spanned as f64) as usize).max(3),
    }
}

impl ArmModel {
    /// The shortest and longest length (m) of the path through `attachments` (bodies of this
    /// arm) over the box of the joint limits (a joint without limits turns over `[-pi, pi]`): a
    /// grid over the joints the path spans, then each end polished by golden-section search
    /// along each joint. Joints that turn every point of the path together do not change it.
    ///
    /// # Example
    /// ```
    /// use rapier_muscles::arm::{preset, Rig};
    /// use rapier_muscles::model::ArmModel;
    ///
    /// let rig = Rig::from_spec(&preset("one-dof").unwrap()).unwrap();
    /// let model = ArmModel::of_rig(&rig).unwrap();
    /// let flexor = &rig.muscles[rig.muscle("flexor").unwrap()];
    /// let [shortest, longest] = model.length_range(flexor.attachments()).unwrap();
    /// assert!(shortest < flexor.rest_length_m() && flexor.rest_length_m() < longest);
    /// ```
    pub fn length_range(&self, attachments: &[Attachment]) -> Result<[Real; 2], ModelError> {
        let points = self.model_points(attachments)?;
        let chains: Vec<u64> = points
            .iter()
            .map(|&(body, _)| self.chain_of(body))
            .collect();
        let all = chains.iter().fold(0, |a, c| a | c);
        let common = chains.iter().fold(u64::MAX, |a, c| a & c);
        let spanned: Vec<usize> = (0..self.joint_count())
            .filter(|&j| (all & !common) & (1 << j) != 0)
            .collect();
        let bounds: Vec<[Real; 2]> = spanned
            .iter()
            .map(|&j| {
                let [low, high] = self.limits_rad(j);
                [
                    if low.is_finite() {
                        low
                    } else {
                        -std::f64::consts::PI as Real
                    },
                    if high.is_finite() {
                        high
                    } else {
                        std::f64::consts::PI as Real
                    },
                ]
            })
            .collect();
        let length = |free: &[Real]| {
            let mut angles = vec![0.0; self.joint_count()];
            for (&j, &q) in spanned.iter().zip(free) {
                angles[j] = q;
            }
            self.path_length(&points, &angles)
        };
        let n = grid_points(spanned.len());
        let total = n.pow(spanned.len() as u32);
        let (mut shortest, mut longest) =
            ((Real::INFINITY, Vec::new()), (-Real::INFINITY, Vec::new()));
        for index in 0..total {
            let mut rest = index;
            let at: Vec<Real> = bounds
                .iter()
                .map(|[low, high]| {
                    let step = rest % n;
                    rest /= n;
                    low + (high - low) * step as Real / (n - 1) as Real
                })
                .collect();
            let l = length(&at);
            if l < shortest.0 {
                shortest = (l, at.clone());
            }
            if l > longest.0 {
                longest = (l, at);
            }
        }
        let cell: Vec<Real> = bounds
            .iter()
            .map(|[l, h]| (h - l) / (n - 1) as Real)
            .collect();
        let shortest = polish(&length, shortest.1, &bounds, &cell, 1.0);
        let longest = polish(&length, longest.1, &bounds, &cell, -1.0);
        if !(shortest.is_finite() && longest.is_finite() && shortest < longest) {
            return Err(ModelError::FixedLength {
                shortest_m: shortest,
                longest_m: longest,
            });
        }
        Ok([shortest, longest])
    }

    /// The length of a path of model points at `angles`, m.
    fn path_length(&self, points: &[(Option<usize>, Vector)], angles: &[Real]) -> Real {
        let (poses, _) = self.forward(angles);
        let world: Vec<Vector> = points
            .iter()
            .map(|&(body, local)| self.world_point(&poses, body, local))
            .collect();
        world.windows(2).map(|w| (w[1] - w[0]).length()).sum()
    }
}

/// The smallest of `sign * length` near `start` (within a grid cell of it, inside `bounds`), by
/// golden-section search along each coordinate in turn; returns the length there.
fn polish(
    length: &impl Fn(&[Real]) -> Real,
    mut at: Vec<Real>,
    bounds: &[[Real; 2]],
    cell: &[Real],
    sign: Real,
) -> Real {
    let inverse_phi = (5.0_f64.sqrt() - 1.0) as Real / 2.0;
    let f = |x: &[Real]| sign * length(x);
    for _sweep in 0..3 {
        for j in 0..at.len() {
            let (mut a, mut b) = (
                (at[j] - cell[j]).max(bounds[j][0]),
                (at[j] + cell[j]).min(bounds[j][1]),
            );
            let mut probe = at.clone();
            let mut value_at = |q: Real| {
                probe[j] = q;
                f(&probe)
            };
            for _ in 0..80 {
                let c = b - inverse_phi * (b - a);
                let d = a + inverse_phi * (b - a);
                if value_at(c) < value_at(d) {
                    b = d;
                } else {
                    a = c;
                }
            }
            // The interval closes on a limit where the extremum sits there.
            let found = 0.5 * (a + b);
            if value_at(found) <= value_at(at[j]) {
                at[j] = found;
            }
        }
    }
    sign * f(&at)
}
