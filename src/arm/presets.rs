//! The paper's arms (Figs. 2 and 3) as [`ArmSpec`]s.
//!
//! Geometry (from the paper): limbs of 0.4 m; base limb hinged at the origin along +x at zero
//! angle; base muscles from the ground points `(0, +-0.1)` to the base limb at 0.3 m; outer limb
//! hinged at the base limb's end; outer muscles from base-local `(0.1, 0)` via base-local
//! `(0.4, +-0.1)` to outer-local `(0.3, 0)`. Balanced rest lengths (the path length at zero
//! angles: `sqrt(0.1)` m for base muscles, `2 sqrt(0.1)` m for outer ones). Hill constants: the
//! cat-femur baseline. Joint limits `[-pi/2, pi/2]`.
//!
//! Not given by the paper (our choices): each limb is a uniform 0.4 m rod of [`LIMB_MASS_KG`]
//! (inertia `m L^2 / 12` about its centre), no gravity (a horizontal plane), viscous joint
//! damping [`crate::arm::DEFAULT_JOINT_DAMPING`], no Coulomb friction.

use super::spec::{
    ArmSpec, BodySpec, JointSpec, MuscleSpec, PathPointSpec, SimulationSpec, GROUND,
};
use crate::math::Real;

/// Mass of each limb of the presets, kg (not given by the paper). The muscles' forces are a few
/// tenths of a newton, so light limbs; the mass does not move any rest angle, and 30 g keeps the
/// fastest mode (the series springs against the limb inertia) well inside the stability range
/// of the default step.
pub const LIMB_MASS_KG: Real = 0.03;
/// Limb length, m.
pub const LIMB_LENGTH_M: Real = 0.4;

/// Names of the built-in arms.
pub const PRESET_NAMES: [&str; 3] = ["one-dof", "two-dof", "two-dof-biarticular"];

/// A built-in arm by name (`one-dof`, `two-dof`, `two-dof-biarticular`).
#[must_use]
pub fn preset(name: &str) -> Option<ArmSpec> {
    match name {
        "one-dof" => Some(one_dof()),
        "two-dof" => Some(two_dof()),
        "two-dof-biarticular" => Some(two_dof_biarticular()),
        _ => None,
    }
}

const HALF_PI: Real = core::f64::consts::FRAC_PI_2 as Real;

fn limb(name: &str) -> BodySpec {
    BodySpec {
        name: name.to_string(),
        length_m: LIMB_LENGTH_M,
        mass_kg: LIMB_MASS_KG,
        inertia_kg_m2: None,
        com: None,
    }
}

fn joint(name: &str, parent: &str, child: &str, parent_anchor: [Real; 2]) -> JointSpec {
    JointSpec {
        name: name.to_string(),
        parent: parent.to_string(),
        child: child.to_string(),
        parent_anchor,
        child_anchor: [0.0, 0.0],
        limits_rad: [-HALF_PI, HALF_PI],
        damping: None,
        friction: None,
    }
}

/// A path of `(body, point)` pairs, origin first.
pub(super) fn path(points: &[(&str, [Real; 2])]) -> Vec<PathPointSpec> {
    points
        .iter()
        .map(|(body, point)| PathPointSpec {
            body: body.to_string(),
            point: *point,
        })
        .collect()
}

fn muscle(name: &str, points: &[(&str, [Real; 2])]) -> MuscleSpec {
    MuscleSpec::linear(name, path(points))
}

/// The paper's 1DOF arm (Fig. 2): muscles `flexor`, `extensor`; joint `base`.
#[must_use]
pub fn one_dof() -> ArmSpec {
    ArmSpec {
        name: "one-dof".into(),
        simulation: SimulationSpec::default(),
        bodies: vec![limb("base")],
        joints: vec![joint("base", GROUND, "base", [0.0, 0.0])],
        muscles: vec![
            muscle("flexor", &[(GROUND, [0.0, 0.1]), ("base", [0.3, 0.0])]),
            muscle("extensor", &[(GROUND, [0.0, -0.1]), ("base", [0.3, 0.0])]),
        ],
    }
}

/// The paper's 2DOF arm (Fig. 3): muscles `base_flexor`, `base_extensor`, `outer_flexor`,
/// `outer_extensor`; joints `base`, `outer`.
#[must_use]
pub fn two_dof() -> ArmSpec {
    ArmSpec {
        name: "two-dof".into(),
        simulation: SimulationSpec::default(),
        bodies: vec![limb("base"), limb("outer")],
        joints: vec![
            joint("base", GROUND, "base", [0.0, 0.0]),
            joint("outer", "base", "outer", [LIMB_LENGTH_M, 0.0]),
        ],
        muscles: vec![
            muscle("base_flexor", &[(GROUND, [0.0, 0.1]), ("base", [0.3, 0.0])]),
            muscle(
                "base_extensor",
                &[(GROUND, [0.0, -0.1]), ("base", [0.3, 0.0])],
            ),
            muscle(
                "outer_flexor",
                &[
                    ("base", [0.1, 0.0]),
                    ("base", [0.4, 0.1]),
                    ("outer", [0.3, 0.0]),
                ],
            ),
            muscle(
                "outer_extensor",
                &[
                    ("base", [0.1, 0.0]),
                    ("base", [0.4, -0.1]),
                    ("outer", [0.3, 0.0]),
                ],
            ),
        ],
    }
}

/// The 2DOF arm plus `bi_flexor` and `bi_extensor`, which span both joints: ground `(0, +-0.1)`
/// -> via base-local `(0.4, +-0.1)` -> outer-local `(0.3, 0)`.
#[must_use]
pub fn two_dof_biarticular() -> ArmSpec {
    let mut spec = two_dof();
    spec.name = "two-dof-biarticular".into();
    spec.muscles.push(muscle(
        "bi_flexor",
        &[
            (GROUND, [0.0, 0.1]),
            ("base", [0.4, 0.1]),
            ("outer", [0.3, 0.0]),
        ],
    ));
    spec.muscles.push(muscle(
        "bi_extensor",
        &[
            (GROUND, [0.0, -0.1]),
            ("base", [0.4, -0.1]),
            ("outer", [0.3, 0.0]),
        ],
    ));
    spec
}

/// A planar chain of `links` limbs (0.4 m each, joints `j0`, `j1`, ...) with one antagonist pair
/// per joint: `j0` like the 1DOF arm's pair, every further joint like the 2DOF arm's outer pair.
/// For benchmarks and scaling tests. `links` is at least 1.
#[must_use]
pub fn chain(links: usize) -> ArmSpec {
    let links = links.max(1);
    let name = |i: usize| format!("link{i}");
    let mut bodies = Vec::with_capacity(links);
    let mut joints = Vec::with_capacity(links);
    let mut muscles = Vec::with_capacity(2 * links);
    for i in 0..links {
        bodies.push(limb(&name(i)));
        let joint_name = format!("j{i}");
        let child = name(i);
        if i == 0 {
            joints.push(joint(&joint_name, GROUND, &child, [0.0, 0.0]));
            muscles.push(muscle(
                "j0_flexor",
                &[(GROUND, [0.0, 0.1]), (&child, [0.3, 0.0])],
            ));
            muscles.push(muscle(
                "j0_extensor",
                &[(GROUND, [0.0, -0.1]), (&child, [0.3, 0.0])],
            ));
        } else {
            let parent = name(i - 1);
            joints.push(joint(&joint_name, &parent, &child, [LIMB_LENGTH_M, 0.0]));
            for (side, y) in [("flexor", 0.1), ("extensor", -0.1)] {
                muscles.push(muscle(
                    &format!("j{i}_{side}"),
                    &[
                        (&parent, [0.1, 0.0]),
                        (&parent, [0.4, y]),
                        (&child, [0.3, 0.0]),
                    ],
                ));
            }
        }
    }
    ArmSpec {
        name: format!("chain-{links}"),
        simulation: SimulationSpec::default(),
        bodies,
        joints,
        muscles,
    }
}
