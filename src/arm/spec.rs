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
//! ```

use crate::actuation::Coupling;
use crate::error::ParameterError;
use crate::hill::HillParams;
use crate::math::Real;
use crate::math::Vector;
use crate::muscle::{MuscleBuilder, RestLength};
use crate::rapier::dynamics::RigidBodyHandle;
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

/// A muscle of an arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    /// Unique muscle name.
    pub name: String,
    /// Parallel spring constant, N/m.
    #[serde(default = "default_kp")]
    pub kp: Real,
    /// Serial spring constant, N/m.
    #[serde(default = "default_ks")]
    pub ks: Real,
    /// Damping constant, N s/m.
    #[serde(default = "default_b")]
    pub b: Real,
    /// Rest length, m; `None` = balanced (the path length at zero joint angles).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rest_length: Option<Real>,
    /// Largest accepted activation, N.
    #[serde(default = "default_max_activation")]
    pub max_activation: Real,
    /// Attachment points, origin first (at least two).
    pub path: Vec<PathPointSpec>,
}

fn default_kp() -> Real {
    HillParams::CAT_FEMUR.kp
}
fn default_ks() -> Real {
    HillParams::CAT_FEMUR.ks
}
fn default_b() -> Real {
    HillParams::CAT_FEMUR.b
}
fn default_max_activation() -> Real {
    1.0
}

impl MuscleSpec {
    /// The Hill constants of this muscle (not validated).
    #[must_use]
    pub fn params(&self) -> HillParams {
        HillParams {
            kp: self.kp,
            ks: self.ks,
            b: self.b,
        }
    }

    /// A builder of this muscle, its path on the bodies `bodies` names (spec name, handle).
    pub(crate) fn builder(
        &self,
        bodies: &[(&str, RigidBodyHandle)],
    ) -> Result<MuscleBuilder, SpecError> {
        let mut builder = MuscleBuilder::new(self.name.clone())
            .params(self.params())
            .max_activation(self.max_activation)
            .rest_length(match self.rest_length {
                Some(m) => RestLength::Meters(m),
                None => RestLength::Balanced,
            });
        for point in &self.path {
            let &(_, body) = bodies
                .iter()
                .find(|(n, _)| *n == point.body)
                .ok_or_else(|| SpecError::UnknownBody {
                    place: format!("muscle `{}`", self.name),
                    body: point.body.clone(),
                    known: bodies
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", "),
                })?;
            builder = builder.attach(body, Vector::from(point.point));
        }
        Ok(builder)
    }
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
}

impl MuscleParam {
    /// All parameters, with their names.
    pub const ALL: [(MuscleParam, &'static str); 4] = [
        (MuscleParam::Kp, "kp"),
        (MuscleParam::Ks, "ks"),
        (MuscleParam::B, "b"),
        (MuscleParam::RestLength, "rest_length"),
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
    #[error("unknown muscle parameter `{name}`: use kp, ks, b or rest_length")]
    UnknownParam {
        /// The unknown name.
        name: String,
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
                match param {
                    MuscleParam::Kp => m.kp = value,
                    MuscleParam::Ks => m.ks = value,
                    MuscleParam::B => m.b = value,
                    MuscleParam::RestLength => m.rest_length = Some(value),
                }
            }
        }
        self.validate()
    }

    /// Checks names, references, the joint tree and every numeric value.
    pub fn validate(&self) -> Result<(), SpecError> {
        self.validate_simulation()?;
        if self.joints.is_empty() {
            return Err(SpecError::Empty { what: "joint" });
        }
        if self.muscles.is_empty() {
            return Err(SpecError::Empty { what: "muscle" });
        }
        unique("body", self.bodies.iter().map(|b| b.name.as_str()))?;
        unique("joint", self.joints.iter().map(|j| j.name.as_str()))?;
        unique("muscle", self.muscles.iter().map(|m| m.name.as_str()))?;
        self.validate_bodies()?;
        self.validate_joints()?;
        self.validate_muscles()
    }

    /// The time step, substeps, gravity and joint constants.
    fn validate_simulation(&self) -> Result<(), SpecError> {
        let sim = &self.simulation;
        positive("simulation", "dt_secs", sim.dt_secs)?;
        if sim.substeps == 0 {
            return Err(SpecError::Parameter {
                place: "simulation".into(),
                problem: ParameterError::NotPositive {
                    name: "substeps",
                    value: 0.0,
                },
            });
        }
        at_most("simulation", "dt_secs", sim.dt_secs, MAX_DT_SECS)?;
        if sim.substeps > MAX_SUBSTEPS {
            return Err(SpecError::OutOfRange {
                place: "simulation".into(),
                what: "substeps",
                value: sim.substeps as Real,
                max: MAX_SUBSTEPS as Real,
            });
        }
        if let Some(gravity) = sim.gravity {
            finite2("simulation", "gravity", gravity)?;
            for g in gravity {
                at_most("simulation", "gravity", g.abs(), MAX_MAGNITUDE)?;
            }
        }
        non_negative("simulation", "joint_damping", sim.joint_damping)?;
        non_negative("simulation", "joint_friction", sim.joint_friction)?;
        at_most(
            "simulation",
            "joint_damping",
            sim.joint_damping,
            MAX_MAGNITUDE,
        )?;
        at_most(
            "simulation",
            "joint_friction",
            sim.joint_friction,
            MAX_MAGNITUDE,
        )?;
        Ok(())
    }

    /// Each body's size, mass and inertia.
    fn validate_bodies(&self) -> Result<(), SpecError> {
        for body in &self.bodies {
            if body.name == GROUND {
                return Err(SpecError::GroundRedefined);
            }
            let place = format!("body `{}`", body.name);
            positive(&place, "length_m", body.length_m)?;
            positive(&place, "mass_kg", body.mass_kg)?;
            positive(&place, "inertia_kg_m2", body.inertia())?;
            finite2(&place, "com", body.center_of_mass())?;
            at_most(&place, "length_m", body.length_m, MAX_COORDINATE_M)?;
            at_most2(&place, "com", body.center_of_mass(), MAX_COORDINATE_M)?;
            at_most(&place, "mass_kg", body.mass_kg, MAX_MAGNITUDE)?;
            at_most(&place, "inertia_kg_m2", body.inertia(), MAX_MAGNITUDE)?;
            if body.mass_kg < MIN_MASS || body.inertia() < MIN_MASS * MIN_MASS {
                return Err(SpecError::Parameter {
                    place,
                    problem: ParameterError::NotPositive {
                        name: if body.mass_kg < MIN_MASS {
                            "mass_kg (at least 1e-6)"
                        } else {
                            "inertia_kg_m2 (at least 1e-12)"
                        },
                        value: if body.mass_kg < MIN_MASS {
                            body.mass_kg
                        } else {
                            body.inertia()
                        },
                    },
                });
            }
        }
        Ok(())
    }

    /// Each joint's bodies, anchors, limits and constants, and that the joints make a tree on
    /// the ground.
    fn validate_joints(&self) -> Result<(), SpecError> {
        for joint in &self.joints {
            let place = format!("joint `{}`", joint.name);
            self.check_body(&place, &joint.parent)?;
            self.check_body(&place, &joint.child)?;
            finite2(&place, "parent_anchor", joint.parent_anchor)?;
            finite2(&place, "child_anchor", joint.child_anchor)?;
            finite2(&place, "limits_rad", joint.limits_rad)?;
            at_most2(
                &place,
                "parent_anchor",
                joint.parent_anchor,
                MAX_COORDINATE_M,
            )?;
            at_most2(&place, "child_anchor", joint.child_anchor, MAX_COORDINATE_M)?;
            at_most2(&place, "limits_rad", joint.limits_rad, MAX_MAGNITUDE)?;
            let [lower, upper] = joint.limits_rad;
            if lower > upper {
                return Err(SpecError::BadLimits {
                    joint: joint.name.clone(),
                    lower,
                    upper,
                });
            }
            if let Some(d) = joint.damping {
                non_negative(&place, "damping", d)?;
                at_most(&place, "damping", d, MAX_MAGNITUDE)?;
            }
            if let Some(f) = joint.friction {
                non_negative(&place, "friction", f)?;
                at_most(&place, "friction", f, MAX_MAGNITUDE)?;
            }
        }
        for body in &self.bodies {
            let count = self.joints.iter().filter(|j| j.child == body.name).count();
            if count != 1 {
                return Err(SpecError::ParentCount {
                    body: body.name.clone(),
                    count,
                });
            }
        }
        if let Some(joint) = self.joints.iter().find(|j| j.child == GROUND) {
            return Err(SpecError::NotATree {
                joint: joint.name.clone(),
            });
        }
        // Every body must reach the ground through its parents.
        self.joint_order()?;
        Ok(())
    }

    /// Each muscle's constants and path.
    fn validate_muscles(&self) -> Result<(), SpecError> {
        for muscle in &self.muscles {
            let place = format!("muscle `{}`", muscle.name);
            muscle
                .params()
                .validate()
                .map_err(|problem| SpecError::Parameter {
                    place: place.clone(),
                    problem,
                })?;
            positive(&place, "max_activation", muscle.max_activation)?;
            for (what, value) in [
                ("kp", muscle.kp),
                ("ks", muscle.ks),
                ("b", muscle.b),
                ("max_activation", muscle.max_activation),
            ] {
                at_most(&place, what, value, MAX_MAGNITUDE)?;
            }
            if let Some(rest) = muscle.rest_length {
                positive(&place, "rest_length", rest)?;
                at_most(&place, "rest_length", rest, MAX_COORDINATE_M)?;
            }
            if muscle.path.len() < 2 {
                return Err(SpecError::TooFewPoints {
                    muscle: muscle.name.clone(),
                    count: muscle.path.len(),
                });
            }
            for (i, point) in muscle.path.iter().enumerate() {
                let place = format!("muscle `{}` path point {i}", muscle.name);
                self.check_body(&place, &point.body)?;
                finite2(&place, "point", point.point)?;
                at_most2(&place, "point", point.point, MAX_COORDINATE_M)?;
            }
        }
        Ok(())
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

    fn check_body(&self, place: &str, body: &str) -> Result<(), SpecError> {
        if body == GROUND || self.bodies.iter().any(|b| b.name == body) {
            Ok(())
        } else {
            let mut known = vec![GROUND];
            known.extend(self.bodies.iter().map(|b| b.name.as_str()));
            Err(SpecError::UnknownBody {
                place: place.to_string(),
                body: body.to_string(),
                known: known.join(", "),
            })
        }
    }
}

/// Largest coordinate or length accepted in a model, m (Rapier's arithmetic overflows long
/// before `f64::MAX`, and an arm this size is a units mistake).
pub const MAX_COORDINATE_M: Real = 1e3;
/// Largest mass, inertia, spring, damper, activation or joint damping/friction value accepted.
pub const MAX_MAGNITUDE: Real = 1e6;
/// Smallest mass (kg) and inertia (kg m^2) accepted.
pub const MIN_MASS: Real = 1e-6;
/// Largest step accepted, s.
pub const MAX_DT_SECS: Real = 1.0;
/// Largest number of substeps accepted.
pub const MAX_SUBSTEPS: usize = 100;

fn at_most(place: &str, what: &'static str, value: Real, max: Real) -> Result<(), SpecError> {
    if value.abs() <= max {
        Ok(())
    } else {
        Err(SpecError::OutOfRange {
            place: place.to_string(),
            what,
            value,
            max,
        })
    }
}

fn at_most2(place: &str, what: &'static str, value: [Real; 2], max: Real) -> Result<(), SpecError> {
    at_most(place, what, value[0], max)?;
    at_most(place, what, value[1], max)
}

fn unique<'a>(kind: &'static str, names: impl Iterator<Item = &'a str>) -> Result<(), SpecError> {
    let mut seen: Vec<&str> = Vec::new();
    for name in names {
        if seen.contains(&name) {
            return Err(SpecError::DuplicateName {
                kind,
                name: name.to_string(),
            });
        }
        seen.push(name);
    }
    Ok(())
}

fn positive(place: &str, name: &'static str, value: Real) -> Result<(), SpecError> {
    ParameterError::check_positive(name, value).map_err(|problem| SpecError::Parameter {
        place: place.to_string(),
        problem,
    })
}

fn non_negative(place: &str, name: &'static str, value: Real) -> Result<(), SpecError> {
    ParameterError::check_non_negative(name, value).map_err(|problem| SpecError::Parameter {
        place: place.to_string(),
        problem,
    })
}

fn finite2(place: &str, what: &'static str, value: [Real; 2]) -> Result<(), SpecError> {
    if value.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(SpecError::NotFinite {
            place: place.to_string(),
            what,
        })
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
