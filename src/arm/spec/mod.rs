//! [`ArmSpec`]: a serde model of an arm (bodies, revolute joints, muscles), read from TOML or JSON.
//!
//! # Model file format (TOML)
//! ```toml
//! name = "one-dof"
//!
//! [simulation]            # all optional
//! dt_secs = 0.0333333     # physics and muscle step, s
//! substeps = 1            # Rapier solver substeps per step
//! joint_damping = 0.003   # default viscous joint damping, N m s/rad
//! joint_friction = 0.0    # default Coulomb joint friction, N m
//! coupling = "explicit"   # or "implicit" (see `actuation::Coupling`)
//! # gravity = [0.0, -9.81] # m/s^2 (default none: a horizontal plane)
//!
//! [[bodies]]              # the ground is the implicit fixed body "ground" at the origin
//! name = "base"
//! length_m = 0.4          # for drawing; the default centre of mass is at (length_m/2, 0)
//! mass_kg = 1.0
//! inertia_kg_m2 = 0.01333 # about the centre of mass (default: a uniform rod, m L^2 / 12)
//! # com = [0.2, 0.0]      # body-frame centre of mass, m (optional)
//!
//! [[joints]]              # revolute; at zero angle the child frame is aligned with the parent's
//! name = "base"
//! parent = "ground"
//! child = "base"
//! parent_anchor = [0.0, 0.0]   # joint position in the parent frame, m
//! child_anchor = [0.0, 0.0]    # joint position in the child frame, m (default origin)
//! limits_rad = [-1.5707963267948966, 1.5707963267948966]
//! # damping = 0.1       # overrides simulation.joint_damping for this joint
//! # friction = 0.0      # overrides simulation.joint_friction
//!
//! [[muscles]]
//! name = "flexor"
//! kp = 7.5                # N/m (default 7.5)
//! ks = 13.6               # N/m (default 13.6)
//! b = 5.0                 # N s/m (default 5)
//! # rest_length = 0.3     # m; omit for "balanced" (the path length at zero angles)
//! max_activation = 1.0    # N (default 1)
//! path = [ { body = "ground", point = [0.0, 0.1] }, { body = "base", point = [0.3, 0.0] } ]
//!
//! [[muscles]]             # MuJoCo's muscle: MuJoCo's names and defaults (see `mujoco`)
//! name = "extensor"
//! model = "mujoco"        # default "linear" (kp, ks, b, rest_length)
//! force = 20.0            # N; or force = -1 with scale and acc0
//! range = [0.65, 0.95]    # also lmin, lmax, vmax, fpmax, fvmax, timeconst, tausmooth
//! # lengthrange = [0.25, 0.35] # m; omit to compute it from the joint limits
//! path = [ { body = "ground", point = [0.0, -0.1] }, { body = "base", point = [0.3, 0.0] } ]
//! ```

mod muscle;
mod validate;

pub(crate) use muscle::{length_range_model, with_length_range};
pub use muscle::{ModelKind, MujocoSpec, MuscleSpec};

use crate::actuation::Coupling;
use crate::error::ParameterError;
use crate::math::Real;
use crate::mujoco::MujocoMuscle;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Name of the implicit fixed body at the origin.
pub const GROUND: &str = "ground";

/// A whole arm: its bodies, joints, muscles and simulation settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmSpec {
    /// Name of the arm (used in reports).
    pub name: String,
    /// Step size, substeps, damping and friction defaults.
    #[serde(default)]
    pub simulation: SimulationSpec,
    /// The movable bodies (the ground is implicit).
    pub bodies: Vec<BodySpec>,
    /// Revolute joints forming a tree rooted at the ground.
    pub joints: Vec<JointSpec>,
    /// The muscles, in the order activations are given.
    pub muscles: Vec<MuscleSpec>,
}

/// Simulation settings of an arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulationSpec {
    /// Physics and muscle step, s.
    pub dt_secs: Real,
    /// Rapier solver substeps per step (`num_solver_iterations`). With more than one, the joint
    /// and body force channels give slightly different transients (see [`crate::actuation`]).
    pub substeps: usize,
    /// Default viscous joint damping, N m s/rad.
    pub joint_damping: Real,
    /// Default Coulomb joint friction, N m (0: none). Friction stops the arm anywhere in its
    /// stiction band, so keep it 0 for equilibrium and stiffness analysis.
    pub joint_friction: Real,
    /// How the muscles' dependence on the motion within a step reaches the solver (default
    /// `explicit`, the paper's protocol: its outputs do not depend on this choice at true rests,
    /// but the dynamics-dependent rests of slack intervals do; `implicit` is what strong muscles
    /// on light limbs need, see [`crate::actuation::Coupling`]).
    pub coupling: Coupling,
    /// Gravity, m/s^2 (default none: the paper's arms move in a horizontal plane). The rest
    /// states, stiffness, static solver, inverse and PPS all include it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gravity: Option<[Real; 2]>,
}

/// A rigid limb.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Unique name (not `ground`).
    pub name: String,
    /// Length along the body's +x axis from its frame origin, m (for drawing and the default
    /// centre of mass).
    pub length_m: Real,
    /// Mass, kg.
    pub mass_kg: Real,
    /// Moment of inertia about the centre of mass, kg m^2 (default: uniform rod `m L^2 / 12`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inertia_kg_m2: Option<Real>,
    /// Centre of mass in the body frame, m (default `(length_m / 2, 0)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub com: Option<[Real; 2]>,
}

impl BodySpec {
    /// The centre of mass in the body frame, m.
    #[must_use]
    pub fn center_of_mass(&self) -> [Real; 2] {
        self.com.unwrap_or([0.5 * self.length_m, 0.0])
    }

    /// The moment of inertia about the centre of mass, kg m^2.
    #[must_use]
    pub fn inertia(&self) -> Real {
        self.inertia_kg_m2
            .unwrap_or(self.mass_kg * self.length_m * self.length_m / 12.0)
    }
}

/// A revolute joint between a parent body (or the ground) and a child body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Unique joint name.
    pub name: String,
    /// Parent body name (`ground` for the root).
    pub parent: String,
    /// Child body name; each body has exactly one parent joint.
    pub child: String,
    /// Joint position in the parent frame, m.
    pub parent_anchor: [Real; 2],
    /// Joint position in the child frame, m.
    #[serde(default)]
    pub child_anchor: [Real; 2],
    /// Lower and upper angle limits, rad.
    pub limits_rad: [Real; 2],
    /// Viscous damping of this joint, N m s/rad (default: `simulation.joint_damping`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<Real>,
    /// Coulomb friction of this joint, N m (default: `simulation.joint_friction`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction: Option<Real>,
}

/// One attachment point of a muscle path.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathPointSpec {
    /// Body name (`ground` for a fixed point).
    pub body: String,
    /// Point in the body frame, m.
    pub point: [Real; 2],
}

/// A muscle parameter that can be overridden (`--set [MUSCLE.]PARAM=VALUE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MuscleParam {
    /// `kp`, N/m.
    Kp,
    /// `ks`, N/m.
    Ks,
    /// `b`, N s/m.
    B,
    /// `rest_length`, m.
    RestLength,
    /// MuJoCo's `force`, N.
    Force,
    /// MuJoCo's `scale`.
    Scale,
    /// MuJoCo's `range[0]`.
    Range0,
    /// MuJoCo's `range[1]`.
    Range1,
    /// MuJoCo's `lmin`.
    Lmin,
    /// MuJoCo's `lmax`.
    Lmax,
    /// MuJoCo's `vmax`, `L0`/s.
    Vmax,
    /// MuJoCo's `fpmax`.
    Fpmax,
    /// MuJoCo's `fvmax`.
    Fvmax,
    /// MuJoCo's `timeconst[0]` (activation), s.
    Timeconst0,
    /// MuJoCo's `timeconst[1]` (deactivation), s.
    Timeconst1,
    /// MuJoCo's `tausmooth`.
    Tausmooth,
}

impl MuscleParam {
    /// All parameters, with their names (a pair's ends as `range0`, `range1`, ...).
    pub const ALL: [(MuscleParam, &'static str); 16] = [
        (MuscleParam::Kp, "kp"),
        (MuscleParam::Ks, "ks"),
        (MuscleParam::B, "b"),
        (MuscleParam::RestLength, "rest_length"),
        (MuscleParam::Force, "force"),
        (MuscleParam::Scale, "scale"),
        (MuscleParam::Range0, "range0"),
        (MuscleParam::Range1, "range1"),
        (MuscleParam::Lmin, "lmin"),
        (MuscleParam::Lmax, "lmax"),
        (MuscleParam::Vmax, "vmax"),
        (MuscleParam::Fpmax, "fpmax"),
        (MuscleParam::Fvmax, "fvmax"),
        (MuscleParam::Timeconst0, "timeconst0"),
        (MuscleParam::Timeconst1, "timeconst1"),
        (MuscleParam::Tausmooth, "tausmooth"),
    ];

    /// The parameter's name as written in model files.
    #[must_use]
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(p, _)| *p == self)
            .map_or("?", |(_, n)| n)
    }
}

impl std::str::FromStr for MuscleParam {
    type Err = SpecError;

    fn from_str(s: &str) -> Result<Self, SpecError> {
        Self::ALL
            .iter()
            .find(|(_, n)| *n == s)
            .map(|(p, _)| *p)
            .ok_or_else(|| SpecError::UnknownParam {
                name: s.to_string(),
            })
    }
}

/// What is wrong with an arm model.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum SpecError {
    /// The file is not valid TOML or JSON for an arm model.
    #[error("cannot read the arm model: {message}")]
    Parse {
        /// The parser's message, with line and column where known.
        message: String,
    },
    /// Two bodies, joints or muscles share a name.
    #[error("{kind} name `{name}` is used twice: give every {kind} a unique name")]
    DuplicateName {
        /// `body`, `joint` or `muscle`.
        kind: &'static str,
        /// The repeated name.
        name: String,
    },
    /// A body named `ground` was declared.
    #[error("`ground` is the implicit fixed body: rename the body")]
    GroundRedefined,
    /// A joint or muscle names a body that is not defined.
    #[error("{place} refers to body `{body}`, which is not defined: add it under [[bodies]] or fix the name (known: {known})")]
    UnknownBody {
        /// Where the reference is.
        place: String,
        /// The missing body name.
        body: String,
        /// The defined names.
        known: String,
    },
    /// A body has no joint or more than one parent joint.
    #[error("body `{body}` has {count} parent joints: every body needs exactly one joint that names it as `child`")]
    ParentCount {
        /// The body.
        body: String,
        /// How many joints name it as child.
        count: usize,
    },
    /// The joints do not form a tree rooted at the ground.
    #[error("joint `{joint}` is part of a loop or not connected to the ground: joints must form a tree rooted at `ground`")]
    NotATree {
        /// A joint on the loop.
        joint: String,
    },
    /// The spec asks for what the selected Rapier release lacks (joint friction on 0.35).
    #[error("{what} needs Rapier 0.36, which the feature `f32-rapier-0-35` replaces: build with `f32` or `f64`, or {fix}")]
    NeedsRapier036 {
        /// What the spec asks for.
        what: &'static str,
        /// How to do without it.
        fix: &'static str,
    },
    /// A numeric value is out of its domain.
    #[error("{place}: {problem}")]
    Parameter {
        /// Where the value is.
        place: String,
        /// What is wrong with it.
        problem: ParameterError,
    },
    /// A value that must be finite is not.
    #[error("{place}: {what} must be finite")]
    NotFinite {
        /// Where the value is.
        place: String,
        /// Which value.
        what: &'static str,
    },
    /// A value beyond what the model accepts (a units mistake, or an overflow in the making).
    #[error("{place}: {what} = {value} is too large in magnitude: it must be within +-{max} (SI units: m, kg, s, N)")]
    OutOfRange {
        /// Where the value is.
        place: String,
        /// Which value.
        what: &'static str,
        /// The rejected value.
        value: Real,
        /// The largest magnitude accepted.
        max: Real,
    },
    /// Joint limits with lower > upper.
    #[error("joint `{joint}`: limits_rad = [{lower}, {upper}] must have lower <= upper")]
    BadLimits {
        /// The joint.
        joint: String,
        /// Lower limit, rad.
        lower: Real,
        /// Upper limit, rad.
        upper: Real,
    },
    /// A muscle path with fewer than two points.
    #[error(
        "muscle `{muscle}` has {count} path point(s): give at least two (origin and insertion)"
    )]
    TooFewPoints {
        /// The muscle.
        muscle: String,
        /// How many points.
        count: usize,
    },
    /// The model has no muscle or no joint.
    #[error("the arm has no {what}: add at least one")]
    Empty {
        /// `joint` or `muscle`.
        what: &'static str,
    },
    /// An override names a muscle that does not exist.
    #[error("no muscle named `{name}` in arm `{arm}` (muscles: {known})")]
    UnknownMuscle {
        /// The unknown name.
        name: String,
        /// The arm.
        arm: String,
        /// The defined muscle names.
        known: String,
    },
    /// An override names an unknown parameter.
    #[error("unknown muscle parameter `{name}`: use kp, ks, b or rest_length (linear model), or force, scale, range0, range1, lmin, lmax, vmax, fpmax, fvmax, timeconst0, timeconst1, tausmooth (MuJoCo's)")]
    UnknownParam {
        /// The unknown name.
        name: String,
    },
    /// A muscle sets a parameter its model does not have.
    #[error("muscle `{muscle}` sets `{param}`, a parameter of the {owner} model, but follows the {model} model: set `model = \"{owner}\"` or remove `{param}`")]
    ParamOfOtherModel {
        /// The muscle.
        muscle: String,
        /// The parameter.
        param: &'static str,
        /// The model that has it.
        owner: &'static str,
        /// The muscle's model.
        model: &'static str,
    },
    /// A MuJoCo muscle's length range could not be computed from the joint limits.
    #[error(
        "muscle `{muscle}`: no length range from the joint limits ({problem}): give `lengthrange`"
    )]
    LengthRange {
        /// The muscle.
        muscle: String,
        /// Why.
        problem: crate::model::ModelError,
    },
    /// Building the world failed for a muscle (e.g. coincident points in the start pose).
    #[error(transparent)]
    Muscle(#[from] crate::error::MuscleError),
}

impl ArmSpec {
    /// Reads a TOML model.
    pub fn from_toml_str(text: &str) -> Result<Self, SpecError> {
        let spec: Self = toml::from_str(text).map_err(|e| SpecError::Parse {
            message: e.to_string(),
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// Writes the model as TOML.
    #[must_use]
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Names of the muscles, in order.
    #[must_use]
    pub fn muscle_names(&self) -> Vec<&str> {
        self.muscles.iter().map(|m| m.name.as_str()).collect()
    }

    /// Names of the joints, in order.
    #[must_use]
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }

    /// Overrides `param` for one muscle (`Some(name)`) or for all (`None`); the value is
    /// validated with the rest of the model.
    pub fn set_param(
        &mut self,
        muscle: Option<&str>,
        param: MuscleParam,
        value: Real,
    ) -> Result<(), SpecError> {
        if let Some(name) = muscle {
            if !self.muscles.iter().any(|m| m.name == name) {
                return Err(SpecError::UnknownMuscle {
                    name: name.to_string(),
                    arm: self.name.clone(),
                    known: self.muscle_names().join(", "),
                });
            }
        }
        for m in &mut self.muscles {
            if muscle.is_none_or(|name| name == m.name) {
                let mujoco = &mut m.mujoco;
                let defaults = MujocoMuscle::default();
                let end = |pair: Option<[Real; 2]>, default: [Real; 2], i: usize| {
                    let mut pair = pair.unwrap_or(default);
                    pair[i] = value;
                    Some(pair)
                };
                match param {
                    MuscleParam::Kp => m.kp = value,
                    MuscleParam::Ks => m.ks = value,
                    MuscleParam::B => m.b = value,
                    MuscleParam::RestLength => m.rest_length = Some(value),
                    MuscleParam::Force => mujoco.force = Some(value),
                    MuscleParam::Scale => mujoco.scale = Some(value),
                    MuscleParam::Range0 => mujoco.range = end(mujoco.range, defaults.range, 0),
                    MuscleParam::Range1 => mujoco.range = end(mujoco.range, defaults.range, 1),
                    MuscleParam::Lmin => mujoco.lmin = Some(value),
                    MuscleParam::Lmax => mujoco.lmax = Some(value),
                    MuscleParam::Vmax => mujoco.vmax = Some(value),
                    MuscleParam::Fpmax => mujoco.fpmax = Some(value),
                    MuscleParam::Fvmax => mujoco.fvmax = Some(value),
                    MuscleParam::Timeconst0 => {
                        mujoco.timeconst = end(mujoco.timeconst, defaults.timeconst, 0);
                    }
                    MuscleParam::Timeconst1 => {
                        mujoco.timeconst = end(mujoco.timeconst, defaults.timeconst, 1);
                    }
                    MuscleParam::Tausmooth => mujoco.tausmooth = Some(value),
                }
            }
        }
        self.validate()
    }

    /// Joint indices ordered so that every parent comes before its children.
    pub fn joint_order(&self) -> Result<Vec<usize>, SpecError> {
        let mut order = Vec::with_capacity(self.joints.len());
        let mut placed = vec![false; self.joints.len()];
        let mut known_bodies: Vec<&str> = vec![GROUND];
        while order.len() < self.joints.len() {
            let next = (0..self.joints.len())
                .find(|&i| !placed[i] && known_bodies.contains(&self.joints[i].parent.as_str()));
            match next {
                Some(i) => {
                    placed[i] = true;
                    order.push(i);
                    known_bodies.push(self.joints[i].child.as_str());
                }
                None => {
                    let i = (0..self.joints.len()).find(|&i| !placed[i]).unwrap_or(0);
                    return Err(SpecError::NotATree {
                        joint: self.joints[i].name.clone(),
                    });
                }
            }
        }
        Ok(order)
    }
}

impl Default for SimulationSpec {
    fn default() -> Self {
        Self {
            dt_secs: DEFAULT_DT_SECS,
            substeps: DEFAULT_SUBSTEPS,
            joint_damping: DEFAULT_JOINT_DAMPING,
            joint_friction: 0.0,
            coupling: Coupling::Explicit,
            gravity: None,
        }
    }
}

/// Default step, s. The rest is a fixed point of the stepping whatever the step, so the step only
/// sets how fast the protocol converges: the slowest mode of the muscle-limb system (rate about
/// `Kp / b = 1.5 /s` for the baseline) needs ~15-20 s of simulated time to meet the 1e-11 N
/// criterion, and 1/30 s halves the steps of 1/60 s with a wide stability margin.
pub const DEFAULT_DT_SECS: Real = 1.0 / 30.0;
/// Default solver substeps per step.
pub const DEFAULT_SUBSTEPS: usize = 1;
/// Default viscous joint damping, N m s/rad. Small against the muscles' own damping
/// (`Ks/(Ks+Kp) b r^2` = 0.03 N m s/rad per baseline muscle): more damping slows the approach to
/// rest, much less lets the light limbs ring.
pub const DEFAULT_JOINT_DAMPING: Real = 0.003;

impl ArmSpec {
    /// Reads a JSON model.
    pub fn from_json_str(text: &str) -> Result<Self, SpecError> {
        let spec: Self = serde_json::from_str(text).map_err(|e| SpecError::Parse {
            message: e.to_string(),
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// Writes the model as pretty JSON.
    #[must_use]
    pub fn to_json_string(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}
