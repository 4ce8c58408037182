//! Why an [`super::ArmModel`] cannot be read from a world, or a question put to it is malformed.

use crate::math::Real;
use thiserror::Error;

/// Why an arm model cannot be read, or cannot answer.
#[derive(Clone, Debug, Error, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A joint handle is not in the world.
    #[error("joint {index} of the arm is not in the world; pass the arm's joints as they are in the world")]
    MissingJoint {
        /// Its index in the list given.
        index: usize,
    },
    /// A joint is not revolute.
    #[error(
        "joint {index} of the arm is not a revolute joint; the model covers revolute joints only"
    )]
    NotRevolute {
        /// Its index in the list given.
        index: usize,
    },
    /// The joints do not form one tree on one root body.
    #[error("joint {index}'s parent body is neither the arm's root nor the child of another of its joints: give the joints of one tree")]
    NotAChain {
        /// Its index in the list given.
        index: usize,
    },
    /// More joints than the model handles.
    #[error("{count} joints: the model handles arms of at most 64 joints")]
    TooManyJoints {
        /// The joints given.
        count: usize,
    },
    /// The arm has no joints.
    #[error("an arm model needs at least one joint")]
    NoJoints,
    /// The root body is not in the world.
    #[error("the arm's root body is not in the world (was it removed?): a model needs the body its joints hang on")]
    MissingRoot,
    /// The root body moves by itself.
    #[error("the arm's root body is dynamic; the static model needs a fixed or kinematic root (ArmModel::on_moving_root models an arm on a root at rest)")]
    FreeRoot,
    /// A muscle handle is not in the set.
    #[error("muscle {index} of the arm is not in the muscle set")]
    MissingMuscle {
        /// Its index in the list given.
        index: usize,
    },
    /// A muscle attaches to a body that is neither the root nor on the arm.
    #[error("muscle `{muscle}` attaches to a body off the arm")]
    AttachmentOffArm {
        /// The muscle's name.
        muscle: String,
    },
    /// A list of per-joint or per-muscle values has the wrong length.
    #[error("{what}: got {got} value(s), the arm has {expected}")]
    WrongCount {
        /// What the values are (`angles`, `activations`, `goals`).
        what: &'static str,
        /// Values given.
        got: usize,
        /// Joints or muscles of the arm.
        expected: usize,
    },
    /// A joint angle that is not finite.
    #[error("angle {index} is {value} rad: give finite angles")]
    NonFiniteAngle {
        /// Its joint.
        index: usize,
        /// The rejected angle.
        value: Real,
    },
    /// An activation outside `[0, max]` (or not finite).
    #[error(
        "activation {index} is {value} N: it must lie in [0, {max}] (the muscle's max_activation)"
    )]
    ActivationOutOfRange {
        /// Its muscle, in the model's order.
        index: usize,
        /// The rejected value.
        value: Real,
        /// The muscle's maximum activation, N.
        max: Real,
    },
    /// A scan of equilibria from more start poses than can be run.
    #[error("{total} start poses: use fewer samples per joint")]
    TooManyStarts {
        /// The starts asked for.
        total: u128,
    },
    /// A goal is not finite.
    #[error("goal {index} is not finite: give an angle in rad and a stiffness in N m/rad")]
    NonFiniteGoal {
        /// Its joint.
        index: usize,
    },
    /// A goal that cannot be asked for (a negative weight, an empty stiffness range).
    #[error("goal {index}: {reason}")]
    InvalidGoal {
        /// Its joint.
        index: usize,
        /// What is wrong and what to give instead.
        reason: String,
    },
    /// A joint index past the arm's joints.
    #[error("joint {index}: the arm has {count} joint(s), numbered from 0")]
    NoSuchJoint {
        /// The index given.
        index: usize,
        /// The arm's joints.
        count: usize,
    },
    /// A damping compensation outside `[0, 1)`.
    #[error("the damping compensation is {fraction}: give a fraction in [0, 1) of the muscles' damping to cancel (0 cancels none)")]
    InvalidDampingCompensation {
        /// The fraction given.
        fraction: Real,
    },
    /// A path whose length does not change over the joint limits (or is not finite): it has
    /// no length range.
    #[error("the path's length is {shortest_m} to {longest_m} m over the joint limits: a muscle needs a path that spans a joint with room to turn (and finite points)")]
    FixedLength {
        /// The shortest length found, m.
        shortest_m: Real,
        /// The longest length found, m.
        longest_m: Real,
    },
}
