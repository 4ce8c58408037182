//! An [`ArmSpec`] inserted into a game's own world: cuboid colliders, impulse or multibody
//! revolute joints, muscles scaled to game strength, several arms per world.

use super::spec::{length_range_model, with_length_range, ArmSpec, SpecError, GROUND};
use crate::error::ParameterError;
use crate::math::{Real, Vector};
use crate::muscle::{MuscleHandle, MuscleSet};
use crate::rapier::prelude::*;

/// Which of Rapier's joint sets an arm's revolute joints go in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum JointKind {
    /// `ImpulseJointSet`: how Rapier ragdolls are built; the muscles drive the joints' motors.
    #[default]
    Impulse,
    /// `MultibodyJointSet`: reduced coordinates; the muscles drive the joints' springs.
    Multibody,
}

/// Builds an arm of an [`ArmSpec`] into a [`PhysicsWorld`] the way a game would.
///
/// Each body gets a cuboid collider along its length whose density gives the spec's mass; the
/// spec's ground becomes a new fixed body at [`Self::origin`] (so many arms can share a world);
/// joints keep the spec's anchors and limits, with contacts between jointed bodies off. Muscles
/// are the spec's made [`Self::strength`] times as strong (time constants unchanged), linear
/// ones balanced at the spec's zero pose, MuJoCo ones with length ranges from the joint limits.
///
/// # Example
/// ```
/// use rapier_muscles::arm::{two_dof, ArmBuilder, JointKind};
/// use rapier_muscles::prelude::*;
/// use rapier_muscles::rapier::prelude::*;
///
/// let mut world = PhysicsWorld::new();
/// let mut muscles = MuscleSet::new();
/// let arm = ArmBuilder::new(two_dof())
///     .joint_kind(JointKind::Impulse)
///     .strength(100.0)
///     .build(&mut world, &mut muscles)
///     .unwrap();
/// assert_eq!(arm.muscles.len(), 4);
/// muscles.step_world(&mut world).unwrap();
/// world.step();
/// ```
#[must_use]
#[derive(Clone, Debug, PartialEq)]
pub struct ArmBuilder {
    /// The arm. Its `simulation` settings are not used (the world has its own).
    pub spec: ArmSpec,
    /// The joint set. Default: [`JointKind::Impulse`].
    pub joint_kind: JointKind,
    /// World position of the spec's ground origin, m. Default: the origin.
    pub origin: Vector,
    /// How far the whole arm is turned about its ground origin, rad (counter-clockwise): at
    /// zero joint angles the first limb points along `(cos, sin)` of it. Default 0 (along +x);
    /// `-pi/2` hangs the arm down.
    pub turn_rad: Real,
    /// Factor on every muscle's strength ([`crate::muscle::MuscleBuilder::strength`]: a linear
    /// muscle's Kp, Ks, b and maximum activation, a MuJoCo muscle's `force`). Default 100, the
    /// paper's muscles at game scale: set 1 for a spec whose MuJoCo forces are already in N.
    pub strength: Real,
    /// Half the thickness of each limb's cuboid collider, m. Default 0.02.
    pub half_width_m: Real,
}

/// The handles of an arm built by [`ArmBuilder`].
#[derive(Clone, Debug, PartialEq)]
pub struct ArmHandles {
    /// The fixed body standing for the spec's ground.
    pub base: RigidBodyHandle,
    /// The spec's bodies, in spec order.
    pub bodies: Vec<RigidBodyHandle>,
    /// The joints in spec order (impulse-joint handles or multibody-joint handles).
    pub joints: Vec<JointHandle>,
    /// The muscles, in spec order.
    pub muscles: Vec<MuscleHandle>,
}

/// A joint of a [`ArmHandles`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum JointHandle {
    /// In the world's `ImpulseJointSet`.
    Impulse(ImpulseJointHandle),
    /// In the world's `MultibodyJointSet`.
    Multibody(MultibodyJointHandle),
}

impl ArmBuilder {
    /// A builder for `spec` with the defaults.
    pub fn new(spec: ArmSpec) -> Self {
        Self {
            spec,
            joint_kind: JointKind::default(),
            origin: Vector::ZERO,
            turn_rad: 0.0,
            strength: 100.0,
            half_width_m: 0.02,
        }
    }

    /// Sets the joint set.
    pub fn joint_kind(mut self, joint_kind: JointKind) -> Self {
        self.joint_kind = joint_kind;
        self
    }

    /// Sets the world position of the spec's ground origin, m.
    pub fn origin(mut self, origin: Vector) -> Self {
        self.origin = origin;
        self
    }

    /// Sets how far the arm is turned about its ground origin, rad.
    pub fn turned(mut self, turn_rad: Real) -> Self {
        self.turn_rad = turn_rad;
        self
    }

    /// Sets the strength factor.
    pub fn strength(mut self, strength: Real) -> Self {
        self.strength = strength;
        self
    }

    /// An error naming the builder's setting that is out of its domain.
    fn validate(&self) -> Result<(), SpecError> {
        let setting = |name: &str, problem| SpecError::Parameter {
            place: format!("ArmBuilder::{name}"),
            problem,
        };
        ParameterError::check_positive("strength", self.strength)
            .map_err(|p| setting("strength", p))?;
        ParameterError::check_positive("half_width_m", self.half_width_m)
            .map_err(|p| setting("half_width_m", p))?;
        if !crate::math::is_finite_vector(self.origin) {
            return Err(SpecError::NotFinite {
                place: "ArmBuilder::origin".to_string(),
                what: "the origin",
            });
        }
        if !self.turn_rad.is_finite() {
            return Err(SpecError::NotFinite {
                place: "ArmBuilder::turned".to_string(),
                what: "the turn",
            });
        }
        Ok(())
    }

    /// Inserts the arm at zero joint angles into `world` and its muscles into `muscles`.
    pub fn build(
        &self,
        world: &mut PhysicsWorld,
        muscles: &mut MuscleSet,
    ) -> Result<ArmHandles, SpecError> {
        let spec = &self.spec;
        spec.validate()?;
        self.validate()?;
        let turn = Rotation::new(self.turn_rad);
        // Where a point of the unturned arm (relative to the ground origin) is in the world.
        let placed = |local: Vector| self.origin + turn * local;
        let base = world.insert_body(
            RigidBodyBuilder::fixed()
                .translation(self.origin)
                .rotation(self.turn_rad),
        );
        // Each body's origin in the unturned arm, relative to the ground origin.
        let mut named: Vec<(&str, RigidBodyHandle, Vector)> = vec![(GROUND, base, Vector::ZERO)];
        let mut bodies = vec![base; spec.bodies.len()];
        let mut joints = Vec::with_capacity(spec.joints.len());
        let not_a_tree = |name: &str| SpecError::NotATree {
            joint: name.to_string(),
        };
        for index in spec.joint_order()? {
            let joint = &spec.joints[index];
            let &(_, parent, parent_origin) = named
                .iter()
                .find(|(n, _, _)| *n == joint.parent)
                .ok_or_else(|| not_a_tree(&joint.name))?;
            let slot = spec
                .bodies
                .iter()
                .position(|b| b.name == joint.child)
                .ok_or_else(|| not_a_tree(&joint.name))?;
            let body_spec = &spec.bodies[slot];
            let parent_anchor = Vector::from(joint.parent_anchor);
            let child_anchor = Vector::from(joint.child_anchor);
            let origin = parent_origin + parent_anchor - child_anchor;
            let body = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .translation(placed(origin))
                    .rotation(self.turn_rad),
            );
            let half_length = 0.5 * body_spec.length_m;
            let area = 4.0 * half_length * self.half_width_m;
            world.insert_collider(
                ColliderBuilder::cuboid(half_length, self.half_width_m)
                    .translation(Vector::new(half_length, 0.0))
                    .density(body_spec.mass_kg / area),
                Some(body),
            );
            world.bodies[body].recompute_mass_properties_from_colliders(&world.colliders);
            let revolute = RevoluteJointBuilder::new()
                .local_anchor1(parent_anchor)
                .local_anchor2(child_anchor)
                .limits(joint.limits_rad)
                .contacts_enabled(false);
            joints.push((
                index,
                match self.joint_kind {
                    JointKind::Impulse => {
                        JointHandle::Impulse(world.insert_impulse_joint(parent, body, revolute))
                    }
                    JointKind::Multibody => JointHandle::Multibody(
                        world
                            .insert_multibody_joint(parent, body, revolute)
                            .ok_or_else(|| not_a_tree(&joint.name))?,
                    ),
                },
            ));
            bodies[slot] = body;
            named.push((joint.child.as_str(), body, origin));
        }
        joints.sort_by_key(|(index, _)| *index);
        let joints: Vec<JointHandle> = joints.into_iter().map(|(_, j)| j).collect();
        let range_model = length_range_model(spec, world, &joints)?;
        let mut handles = Vec::with_capacity(spec.muscles.len());
        let named: Vec<(&str, RigidBodyHandle)> = named.iter().map(|&(n, h, _)| (n, h)).collect();
        for muscle in &spec.muscles {
            let builder =
                with_length_range(muscle.builder(&named, self.strength)?, range_model.as_ref())?;
            handles.push(muscles.insert(builder.build(&world.bodies)?));
        }
        Ok(ArmHandles {
            base,
            bodies,
            joints,
            muscles: handles,
        })
    }
}
