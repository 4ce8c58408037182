//! [`ArmSpec::validate`]: every name, reference and number of a model checked before anything
//! is built, each error saying where and what to fix.

use super::{ArmSpec, ModelKind, MuscleSpec, SpecError, GROUND};
use crate::error::ParameterError;
use crate::math::Real;

impl ArmSpec {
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

    /// A muscle sets only its own model's parameters, within range.
    fn validate_model_params(muscle: &MuscleSpec) -> Result<(), SpecError> {
        let other = |param, owner, model| SpecError::ParamOfOtherModel {
            muscle: muscle.name.clone(),
            param,
            owner,
            model,
        };
        match muscle.model {
            ModelKind::Linear => match muscle.mujoco.given().first() {
                Some(param) => Err(other(param, "mujoco", "linear")),
                None => Ok(()),
            },
            ModelKind::Mujoco => {
                if muscle.rest_length.is_some() {
                    return Err(other("rest_length", "linear", "mujoco"));
                }
                let place = format!("muscle `{}`", muscle.name);
                let model = muscle.mujoco.muscle();
                at_most(&place, "force", model.force.abs(), MAX_MAGNITUDE)?;
                at_most(&place, "scale", model.scale.abs(), MAX_MAGNITUDE)?;
                if muscle.max_activation > 1.0 {
                    return Err(SpecError::Parameter {
                        place,
                        problem: ParameterError::Invalid {
                            name: "max_activation",
                            value: muscle.max_activation,
                            rule: "a MuJoCo muscle's control is in [0, 1]: make it stronger \
                                   with `force`",
                        },
                    });
                }
                Ok(())
            }
        }
    }

    /// Each muscle's constants and path.
    fn validate_muscles(&self) -> Result<(), SpecError> {
        for muscle in &self.muscles {
            let place = format!("muscle `{}`", muscle.name);
            Self::validate_model_params(muscle)?;
            muscle
                .model()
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
