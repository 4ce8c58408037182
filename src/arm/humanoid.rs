//! A humanoid's limbs for games, as [`ArmSpec`]s: an arm (shoulder, elbow) and a leg (hip,
//! knee) with named muscles of human peak forces and plausible moment arms, in the sagittal
//! plane, in either muscle model. Build them with [`crate::arm::ArmBuilder`] at
//! `.strength(1.0)` (their forces are in N already) and `.turned(-pi/2)` to hang them down.
//!
//! Frames: the ground is the torso (arm) or the pelvis (leg), the joint at its origin; at zero
//! angles the limb points along the ground's +x, the front of the body is its +y side (turned
//! by `-pi/2`, +x is down and +y forward). Positive angles turn towards +y: they flex the
//! shoulder, the elbow and the hip, and extend the knee (the knee flexes at negative angles).
//!
//! | limb | bodies (length, mass) | joints (limits, rad) |
//! |---|---|---|
//! | arm | `upper_arm` 0.30 m 2.0 kg, `forearm` (with the hand) 0.35 m 1.6 kg | `shoulder` [-1.0, 1.1], `elbow` [-0.05, 2.1] |
//! | leg | `thigh` 0.42 m 8.0 kg, `shank` (with the foot) 0.45 m 4.5 kg | `hip` [-0.5, 1.7], `knee` [-1.9, 0.05] |
//!
//! | muscle | joints it turns | peak force, N | moment arm at zero angles |
//! |---|---|---|---|
//! | `deltoid_anterior` | shoulder flexor | 700 | 4.3 cm |
//! | `deltoid_posterior` | shoulder extensor | 700 | 4.3 cm |
//! | `biceps` | shoulder and elbow flexor | 600 | 3.0, 2.0 cm |
//! | `brachialis` | elbow flexor | 700 | 1.5 cm |
//! | `triceps` | shoulder and elbow extensor | 1000 | 3.0, 2.4 cm |
//! | `iliopsoas` | hip flexor | 1500 | 3.2 cm |
//! | `gluteus` | hip extensor | 2000 | 7.2 cm |
//! | `rectus_femoris` | hip flexor, knee extensor | 1200 | 4.1, 4.0 cm |
//! | `vasti` | knee extensor | 3500 | 4.0 cm |
//! | `hamstrings` | hip extensor, knee flexor | 2500 | 7.4, 3.0 cm |
//!
//! The paths are straight lines between their points (a via point stands for the patella and
//! for the bones the tendons pass over): the limits are where every muscle keeps its action
//! with a moment arm of 6 mm at least (`tests/humanoid.rs`); the shoulder stops at 1.1 rad of
//! flexion because the deltoid's line would cross the joint beyond it.
//!
//! Holding a pose: [`crate::control::GoalController::stability`] says whether an answer is a
//! stable rest (a goal met on every joint can be unstable through the joints' coupling, as
//! for the linear leg at many flexed poses); a limb far from its goal can fall into another
//! rest of the goal's activations, so move goals gradually.
//!
//! Linear muscles get [`HUMAN_LINEAR`]'s constants scaled so that the steady tension at full
//! activation and rest length is the peak force, balanced at zero angles; MuJoCo muscles get the peak force as `force`, MuJoCo's default `range`
//! [0.75, 1.05], and length ranges from the joint limits.

use super::presets::path;
use super::spec::{ArmSpec, BodySpec, JointSpec, ModelKind, MuscleSpec, SimulationSpec, GROUND};
use crate::hill::HillParams;
use crate::math::Real;

/// The linear muscles' constants per newton of maximum activation: the paper's series spring
/// and damping, a parallel spring a quarter of the paper's. A human muscle's length moves by
/// about 10 cm over its joints' range; with the paper's `Kp` (7.5 N/m per N) that stretch would
/// pull as hard as full activation, and a hung leg could hold few poses.
pub const HUMAN_LINEAR: HillParams = HillParams {
    kp: 1.875,
    ks: 13.6,
    b: 5.0,
};

fn body(name: &str, length_m: Real, mass_kg: Real) -> BodySpec {
    BodySpec {
        name: name.to_string(),
        length_m,
        mass_kg,
        inertia_kg_m2: None,
        com: None,
    }
}

fn joint(name: &str, parent: &str, child: &str, at: Real, limits_rad: [Real; 2]) -> JointSpec {
    JointSpec {
        name: name.to_string(),
        parent: parent.to_string(),
        child: child.to_string(),
        parent_anchor: [at, 0.0],
        child_anchor: [0.0, 0.0],
        limits_rad,
        damping: None,
        friction: None,
    }
}

/// A muscle of peak force `force_n` over `path` in `model`.
fn muscle(model: ModelKind, name: &str, force_n: Real, points: &[(&str, [Real; 2])]) -> MuscleSpec {
    let mut spec = MuscleSpec::linear(name, path(points));
    match model {
        ModelKind::Linear => {
            // The steady tension at rest length is `Ks / (Ks + Kp) A`: full activation gives
            // the peak force.
            let HillParams { kp, ks, b } = HUMAN_LINEAR;
            let factor = force_n * (ks + kp) / ks;
            (spec.kp, spec.ks, spec.b) = (kp * factor, ks * factor, b * factor);
            spec.max_activation = factor;
        }
        ModelKind::Mujoco => {
            spec.model = ModelKind::Mujoco;
            spec.mujoco.force = Some(force_n);
            spec.mujoco.range = Some([0.75, 1.05]);
        }
    }
    spec
}

/// The humanoid arm (see the module docs): joints `shoulder`, `elbow`; muscles
/// `deltoid_anterior`, `deltoid_posterior`, `biceps`, `brachialis`, `triceps`.
#[must_use]
pub fn humanoid_arm(model: ModelKind) -> ArmSpec {
    let m = |name, force, path: &[(&str, [Real; 2])]| muscle(model, name, force, path);
    ArmSpec {
        name: "humanoid-arm".into(),
        simulation: SimulationSpec::default(),
        bodies: vec![body("upper_arm", 0.30, 2.0), body("forearm", 0.35, 1.6)],
        joints: vec![
            joint("shoulder", GROUND, "upper_arm", 0.0, [-1.0, 1.1]),
            joint("elbow", "upper_arm", "forearm", 0.30, [-0.05, 2.1]),
        ],
        muscles: vec![
            m(
                "deltoid_anterior",
                700.0,
                &[(GROUND, [-0.02, 0.05]), ("upper_arm", [0.12, 0.01])],
            ),
            m(
                "deltoid_posterior",
                700.0,
                &[(GROUND, [-0.02, -0.05]), ("upper_arm", [0.12, -0.01])],
            ),
            m(
                "biceps",
                600.0,
                &[
                    (GROUND, [0.0, 0.03]),
                    ("upper_arm", [0.27, 0.035]),
                    ("forearm", [0.04, 0.005]),
                ],
            ),
            m(
                "brachialis",
                700.0,
                &[
                    ("upper_arm", [0.15, 0.02]),
                    ("upper_arm", [0.28, 0.03]),
                    ("forearm", [0.03, 0.0]),
                ],
            ),
            m(
                "triceps",
                1000.0,
                &[
                    (GROUND, [0.0, -0.03]),
                    ("upper_arm", [0.20, -0.03]),
                    ("forearm", [-0.02, -0.025]),
                ],
            ),
        ],
    }
}

/// The humanoid leg (see the module docs): joints `hip`, `knee`; muscles `iliopsoas`,
/// `gluteus`, `rectus_femoris`, `vasti`, `hamstrings`.
#[must_use]
pub fn humanoid_leg(model: ModelKind) -> ArmSpec {
    let m = |name, force, path: &[(&str, [Real; 2])]| muscle(model, name, force, path);
    ArmSpec {
        name: "humanoid-leg".into(),
        simulation: SimulationSpec::default(),
        bodies: vec![body("thigh", 0.42, 8.0), body("shank", 0.45, 4.5)],
        joints: vec![
            joint("hip", GROUND, "thigh", 0.0, [-0.5, 1.7]),
            joint("knee", "thigh", "shank", 0.42, [-1.9, 0.05]),
        ],
        muscles: vec![
            m(
                "iliopsoas",
                1500.0,
                &[(GROUND, [-0.08, 0.05]), ("thigh", [0.08, 0.015])],
            ),
            m(
                "gluteus",
                2000.0,
                &[
                    (GROUND, [-0.08, -0.08]),
                    (GROUND, [0.0, -0.08]),
                    ("thigh", [0.10, -0.03]),
                ],
            ),
            m(
                "rectus_femoris",
                1200.0,
                &[
                    (GROUND, [-0.05, 0.04]),
                    ("thigh", [0.40, 0.05]),
                    ("shank", [0.0, 0.05]),
                    ("shank", [0.06, 0.02]),
                ],
            ),
            m(
                "vasti",
                3500.0,
                &[
                    ("thigh", [0.15, 0.03]),
                    ("thigh", [0.40, 0.05]),
                    ("shank", [0.0, 0.05]),
                    ("shank", [0.06, 0.02]),
                ],
            ),
            m(
                "hamstrings",
                2500.0,
                &[
                    (GROUND, [0.05, -0.07]),
                    ("thigh", [0.38, -0.04]),
                    ("shank", [0.05, -0.02]),
                ],
            ),
        ],
    }
}
