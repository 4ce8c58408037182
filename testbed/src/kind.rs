//! [`SceneKind`]: which scene, and its names in the example list.

/// The scenes in the testbed's example list.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneKind {
    /// The paper's 1DOF arm, gravity off, activations from sliders.
    PaperOneDof,
    /// The paper's 2DOF arm, gravity off, activations from sliders.
    PaperTwoDof,
    /// A game-strength 2DOF arm under gravity held at goal angles and stiffnesses.
    GoalControl,
    /// The same arm with MuJoCo's muscles on the ascending limb: co-contraction sets the
    /// stiffness over a wide window.
    CoContraction,
    /// Impulse-jointed arms on torsos falling onto a ground, then posing.
    Ragdoll,
    /// A hung figure's humanoid arm and leg (MuJoCo muscles) holding poses.
    Humanoid,
    /// 100 arms swaying, with the frame's timings.
    Crowd,
}

impl SceneKind {
    /// Every scene, in the example list's order.
    pub const ALL: [SceneKind; 7] = [
        SceneKind::PaperOneDof,
        SceneKind::PaperTwoDof,
        SceneKind::GoalControl,
        SceneKind::CoContraction,
        SceneKind::Ragdoll,
        SceneKind::Humanoid,
        SceneKind::Crowd,
    ];

    /// The name in the example list.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::PaperOneDof => "Paper arm, 1DOF",
            SceneKind::PaperTwoDof => "Paper arm, 2DOF",
            SceneKind::GoalControl => "Goal control",
            SceneKind::CoContraction => "Co-contraction (MuJoCo muscles)",
            SceneKind::Ragdoll => "Ragdoll",
            SceneKind::Humanoid => "Humanoid arm and leg",
            SceneKind::Crowd => "Crowd",
        }
    }

    /// The group in the example list.
    #[must_use]
    pub fn group(self) -> &'static str {
        match self {
            SceneKind::PaperOneDof | SceneKind::PaperTwoDof => "Paper",
            _ => "Game worlds",
        }
    }

    /// A short file-name form of the name (`paper-1dof`, ...).
    #[must_use]
    pub fn slug(self) -> &'static str {
        match self {
            SceneKind::PaperOneDof => "paper-1dof",
            SceneKind::PaperTwoDof => "paper-2dof",
            SceneKind::GoalControl => "goal-control",
            SceneKind::CoContraction => "co-contraction",
            SceneKind::Ragdoll => "ragdoll",
            SceneKind::Humanoid => "humanoid",
            SceneKind::Crowd => "crowd",
        }
    }

    /// The scene of an example-list name or slug.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == name || k.slug() == name)
    }
}
