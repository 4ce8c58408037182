//! The muscles of a model file ([`MuscleSpec`], MuJoCo's parameters in [`MujocoSpec`]), how
//! they become [`MuscleBuilder`]s (length ranges from the joint limits included), and the arm-wide
//! muscle edits ([`ArmSpec::with_mujoco_muscles`], [`ArmSpec::with_strength`]).

use super::{ArmSpec, PathPointSpec, SpecError};
use crate::hill::HillParams;
use crate::math::{Real, Vector};
use crate::mujoco::MujocoMuscle;
use crate::muscle::{MuscleBuilder, MuscleModel, RestLength};
use crate::rapier::dynamics::RigidBodyHandle;
use serde::{Deserialize, Serialize};

/// Which force law a muscle of a model file follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// The paper's linear Hill model ([`crate::hill`]): `kp`, `ks`, `b`, `rest_length`.
    #[default]
    Linear,
    /// MuJoCo's muscle ([`crate::mujoco`]): `range`, `force`, `scale`, `acc0`, `lmin`, `lmax`,
    /// `vmax`, `fpmax`, `fvmax`, `timeconst`, `tausmooth`, `lengthrange`.
    Mujoco,
}

impl ModelKind {
    fn is_linear(&self) -> bool {
        *self == Self::Linear
    }
}

/// A muscle of an arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    /// Unique muscle name.
    pub name: String,
    /// The force law (default `linear`).
    #[serde(default, skip_serializing_if = "ModelKind::is_linear")]
    pub model: ModelKind,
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
    /// MuJoCo's parameters (`model = "mujoco"` only), each MuJoCo's default when omitted.
    #[serde(flatten)]
    pub mujoco: MujocoSpec,
    /// Attachment points, origin first (at least two).
    pub path: Vec<PathPointSpec>,
}

/// The parameters of a MuJoCo muscle in a model file, MuJoCo's names (see [`MujocoMuscle`]):
/// each omitted one takes MuJoCo's default, an omitted `lengthrange` is computed from the joint
/// limits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[allow(missing_docs)]
pub struct MujocoSpec {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<[Real; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub force: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acc0: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lmin: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lmax: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vmax: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fpmax: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fvmax: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub timeconst: Option<[Real; 2]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tausmooth: Option<Real>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lengthrange: Option<[Real; 2]>,
}

impl MujocoSpec {
    /// The names of the parameters given.
    #[must_use]
    pub fn given(&self) -> Vec<&'static str> {
        let scalars = [
            ("force", self.force),
            ("scale", self.scale),
            ("acc0", self.acc0),
            ("lmin", self.lmin),
            ("lmax", self.lmax),
            ("vmax", self.vmax),
            ("fpmax", self.fpmax),
            ("fvmax", self.fvmax),
            ("tausmooth", self.tausmooth),
        ];
        let pairs = [
            ("range", self.range),
            ("timeconst", self.timeconst),
            ("lengthrange", self.lengthrange),
        ];
        let scalars = scalars.into_iter().filter(|(_, v)| v.is_some());
        let pairs = pairs.into_iter().filter(|(_, v)| v.is_some());
        scalars
            .map(|(n, _)| n)
            .chain(pairs.map(|(n, _)| n))
            .collect()
    }

    /// The muscle: MuJoCo's defaults where nothing is given.
    #[must_use]
    pub fn muscle(&self) -> MujocoMuscle {
        let d = MujocoMuscle::default();
        MujocoMuscle {
            range: self.range.unwrap_or(d.range),
            force: self.force.unwrap_or(d.force),
            scale: self.scale.unwrap_or(d.scale),
            acc0: self.acc0,
            lmin: self.lmin.unwrap_or(d.lmin),
            lmax: self.lmax.unwrap_or(d.lmax),
            vmax: self.vmax.unwrap_or(d.vmax),
            fpmax: self.fpmax.unwrap_or(d.fpmax),
            fvmax: self.fvmax.unwrap_or(d.fvmax),
            timeconst: self.timeconst.unwrap_or(d.timeconst),
            tausmooth: self.tausmooth.unwrap_or(d.tausmooth),
            lengthrange: self.lengthrange,
        }
    }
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
    /// A linear-model muscle with the paper's constants over `path`.
    #[must_use]
    pub fn linear(name: &str, path: Vec<PathPointSpec>) -> Self {
        let params = HillParams::CAT_FEMUR;
        Self {
            name: name.to_string(),
            model: ModelKind::Linear,
            kp: params.kp,
            ks: params.ks,
            b: params.b,
            rest_length: None,
            max_activation: 1.0,
            mujoco: MujocoSpec::default(),
            path,
        }
    }

    /// The Hill constants of this muscle (not validated).
    #[must_use]
    pub fn params(&self) -> HillParams {
        HillParams {
            kp: self.kp,
            ks: self.ks,
            b: self.b,
        }
    }

    /// The muscle model (not validated; a MuJoCo muscle's length range may still be unset).
    #[must_use]
    pub fn model(&self) -> MuscleModel {
        match self.model {
            ModelKind::Linear => MuscleModel::Linear(self.params()),
            ModelKind::Mujoco => MuscleModel::Mujoco(self.mujoco.muscle()),
        }
    }

    /// A builder of this muscle, its path on the bodies `bodies` names (spec name, handle), made
    /// `strength` times as strong (the spec's maximum activation with it, for the linear model).
    pub(crate) fn builder(
        &self,
        bodies: &[(&str, RigidBodyHandle)],
        strength: Real,
    ) -> Result<MuscleBuilder, SpecError> {
        let max_activation = match self.model {
            ModelKind::Linear => self.max_activation * strength,
            ModelKind::Mujoco => self.max_activation,
        };
        let mut builder = MuscleBuilder::new(self.name.clone())
            .model(self.model())
            .strength(strength)
            .max_activation(max_activation)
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

/// The arm of `joints` in `world` as a model without muscles, if a muscle of `spec` needs its
/// length range computed from the joint limits.
pub(crate) fn length_range_model(
    spec: &ArmSpec,
    world: &crate::rapier::pipeline::PhysicsWorld,
    joints: &[crate::arm::JointHandle],
) -> Result<Option<crate::model::ArmModel>, SpecError> {
    let needed = spec
        .muscles
        .iter()
        .any(|m| m.model == ModelKind::Mujoco && m.mujoco.lengthrange.is_none());
    if !needed {
        return Ok(None);
    }
    let muscles = crate::muscle::MuscleSet::new();
    crate::model::ArmModel::new(world, &muscles, joints, &[])
        .map(Some)
        .map_err(|problem| SpecError::LengthRange {
            muscle: String::new(),
            problem,
        })
}

/// `builder` with its MuJoCo muscle's length range computed over the joint limits of `model`
/// where it has none.
pub(crate) fn with_length_range(
    mut builder: MuscleBuilder,
    model: Option<&crate::model::ArmModel>,
) -> Result<MuscleBuilder, SpecError> {
    if let (Some(model), MuscleModel::Mujoco(muscle)) = (model, &mut builder.model) {
        if muscle.lengthrange.is_none() {
            let range = model
                .length_range(&builder.attachments)
                .map_err(|problem| SpecError::LengthRange {
                    muscle: builder.name.clone(),
                    problem,
                })?;
            muscle.lengthrange = Some(range);
        }
    }
    Ok(builder)
}

impl ArmSpec {
    /// The same arm with every muscle MuJoCo's, of peak force `force_n` (N) and operating
    /// `range` (normalised length over the length range, which is computed from the joint
    /// limits), every other parameter MuJoCo's default; activations become controls in
    /// `[0, 1]`.
    #[must_use]
    pub fn with_mujoco_muscles(&self, force_n: Real, range: [Real; 2]) -> Self {
        let mut spec = self.clone();
        for muscle in &mut spec.muscles {
            muscle.model = ModelKind::Mujoco;
            muscle.rest_length = None;
            muscle.max_activation = 1.0;
            muscle.mujoco = MujocoSpec {
                force: Some(force_n),
                range: Some(range),
                ..MujocoSpec::default()
            };
        }
        spec
    }

    /// The same arm with every muscle `factor` times as strong (a linear muscle's `kp`, `ks`,
    /// `b` and `max_activation`, a MuJoCo muscle's `force`, or `scale` when `force < 0`), as
    /// [`crate::arm::ArmBuilder::strength`] builds it.
    #[must_use]
    pub fn with_strength(&self, factor: Real) -> Self {
        let mut spec = self.clone();
        for muscle in &mut spec.muscles {
            match muscle.model {
                ModelKind::Linear => {
                    muscle.kp *= factor;
                    muscle.ks *= factor;
                    muscle.b *= factor;
                    muscle.max_activation *= factor;
                }
                ModelKind::Mujoco => {
                    let defaults = MujocoMuscle::default();
                    let force = muscle.mujoco.force.unwrap_or(defaults.force);
                    if force < 0.0 {
                        let scale = muscle.mujoco.scale.unwrap_or(defaults.scale);
                        muscle.mujoco.scale = Some(scale * factor);
                    } else {
                        muscle.mujoco.force = Some(force * factor);
                    }
                }
            }
        }
        spec
    }
}
