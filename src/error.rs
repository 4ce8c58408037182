//! Error types of the muscle layer. Each message says what is wrong and what to do about it.

use crate::math::Real;
use thiserror::Error;

/// A model constant that is out of its domain.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum ParameterError {
    /// The value must be finite and strictly positive.
    #[error("parameter `{name}` is {value}: it must be a finite number greater than 0")]
    NotPositive {
        /// Which parameter (`kp`, `ks`, `b`, `rest_length`, `max_activation`, ...).
        name: &'static str,
        /// The rejected value.
        value: Real,
    },
    /// The value must be finite and not negative.
    #[error("parameter `{name}` is {value}: it must be a finite number of at least 0")]
    Negative {
        /// Which parameter.
        name: &'static str,
        /// The rejected value.
        value: Real,
    },
    /// A pair must be finite and strictly increasing.
    #[error("parameter `{name}` is [{low}, {high}]: it must be two finite numbers, the first less than the second")]
    NotIncreasing {
        /// Which parameter (`range`, `lengthrange`, ...).
        name: &'static str,
        /// The first value.
        low: Real,
        /// The second value.
        high: Real,
    },
    /// A value that breaks a rule the message states.
    #[error("parameter `{name}` is {value}: {rule}")]
    Invalid {
        /// Which parameter.
        name: &'static str,
        /// The rejected value.
        value: Real,
        /// What the value must be, and how to fix it.
        rule: &'static str,
    },
}

impl ParameterError {
    /// `Ok` if `pair` is finite and strictly increasing, else [`Self::NotIncreasing`].
    pub(crate) fn check_increasing(name: &'static str, pair: [Real; 2]) -> Result<(), Self> {
        let [low, high] = pair;
        if low.is_finite() && high.is_finite() && low < high {
            Ok(())
        } else {
            Err(Self::NotIncreasing { name, low, high })
        }
    }

    /// `Ok` if `value` is finite and strictly positive, else [`Self::NotPositive`] naming it.
    pub(crate) fn check_positive(name: &'static str, value: Real) -> Result<(), Self> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(Self::NotPositive { name, value })
        }
    }

    /// `Ok` if `value` is finite and not negative, else [`Self::Negative`] naming it.
    pub(crate) fn check_non_negative(name: &'static str, value: Real) -> Result<(), Self> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(Self::Negative { name, value })
        }
    }
}

/// Why a muscle could not be built, changed or stepped.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum MuscleError {
    /// A Hill constant or the rest length is out of range.
    #[error("muscle `{muscle}`: {problem}")]
    Parameter {
        /// The muscle's name.
        muscle: String,
        /// What is wrong with the value.
        problem: ParameterError,
    },
    /// A path needs an origin and an insertion at least.
    #[error("muscle `{muscle}` has {count} attachment point(s): give at least two (origin and insertion)")]
    TooFewPoints {
        /// The muscle's name.
        muscle: String,
        /// How many points were given.
        count: usize,
    },
    /// Two consecutive attachment points coincide, so the segment between them has no direction.
    #[error(
        "muscle `{muscle}`: attachment points {first} and {second} coincide (segment length {length_m} m): \
         move one of them or drop the duplicate"
    )]
    CoincidentPoints {
        /// The muscle's name.
        muscle: String,
        /// Index of the first point of the segment.
        first: usize,
        /// Index of the second point.
        second: usize,
        /// The segment length found, m.
        length_m: Real,
    },
    /// An attachment point has a non-finite coordinate.
    #[error("muscle `{muscle}`: attachment point {index} has a non-finite coordinate: give finite numbers")]
    NonFinitePoint {
        /// The muscle's name.
        muscle: String,
        /// Index of the point.
        index: usize,
    },
    /// An attachment point's body is not in the rigid-body set.
    #[error(
        "muscle `{muscle}`: the body of attachment point {index} is not in the world (removed?): \
         attach the point to an existing body or remove the muscle"
    )]
    MissingBody {
        /// The muscle's name.
        muscle: String,
        /// Index of the point.
        index: usize,
    },
    /// An activation outside `[0, max_activation]` or not finite.
    #[error(
        "muscle `{muscle}`: activation {value} is outside [0, {max}]: give a finite value in that range"
    )]
    ActivationOutOfRange {
        /// The muscle's name.
        muscle: String,
        /// The rejected activation, N.
        value: Real,
        /// The muscle's maximum activation, N.
        max: Real,
    },
    /// The handle does not (or no longer) name a muscle of this set.
    #[error("no muscle with this handle (it was removed, or belongs to another set)")]
    StaleHandle,
    /// A time step that is zero, negative or not finite.
    #[error("time step {dt_secs} s: it must be a finite number greater than 0")]
    InvalidTimeStep {
        /// The rejected step, s.
        dt_secs: Real,
    },
    /// Some muscles could not be stepped because a body they attach to is gone; the other
    /// muscles were stepped and their forces applied.
    #[error(
        "muscles {muscles:?} attach to bodies that are no longer in the world: they were skipped \
         (tension 0, no force); remove them or re-attach them"
    )]
    MissingBodies {
        /// Names of the skipped muscles.
        muscles: Vec<String>,
    },
}
