//! The scenes of the source study as library builders (spec §10).

pub mod aggregate;
pub mod extension;
pub mod kind;
pub mod pull;
pub mod single_bar;
pub mod stretch;
pub mod wound;

/// The most steps a scene runs (a run of 10⁷ steps of the smallest scene
/// already takes days): beyond it a count is a typo or an overflow.
pub const MAX_STEPS: usize = 10_000_000;

/// A scene of either protocol: what a scene file or a built-in name
/// stands for.
#[derive(Clone, Debug, PartialEq)]
pub enum Scene {
    /// A stretch or hold of a tissue between grips.
    Stretch(stretch::Stretch),
    /// The wound-healing protocol.
    Wound(wound::WoundHealing),
    /// A cell-centred rectangle under a ramped end force (S1).
    Extension(extension::Extension),
    /// A 3D cell aggregate under a ramped end force (S2).
    Aggregate(aggregate::AggregateExtension),
}

impl Scene {
    /// The scene's kind: what the simulator asks of it.
    pub fn kind(&self) -> &dyn kind::SceneKind {
        match self {
            Scene::Stretch(s) => s,
            Scene::Wound(w) => w,
            Scene::Extension(e) => e,
            Scene::Aggregate(a) => a,
        }
    }

    /// [`Scene::kind`], to change (`resume --extend` lengthens its last
    /// phase).
    pub fn kind_mut(&mut self) -> &mut dyn kind::SceneKind {
        match self {
            Scene::Stretch(s) => s,
            Scene::Wound(w) => w,
            Scene::Extension(e) => e,
            Scene::Aggregate(a) => a,
        }
    }

    /// Checks the scene's parameters (the checks its protocol makes
    /// before it builds anything).
    pub fn validate(&self) -> Result<(), crate::pipeline::SceneError> {
        self.kind().validate()
    }

    /// Steps the scene runs.
    pub fn steps(&self) -> usize {
        self.kind().steps()
    }
}

/// What a scene's `run_*_with` shows a closure after every converged step:
/// the tissue, its system (model and constraints), the state and the
/// step's record (for output while running;
/// [`crate::pipeline::StepObserver`] sees more).
pub type OnStep<'a, S> = dyn FnMut(&crate::tissue::Tissue, &crate::system::System, &[f64], &S) + 'a;
