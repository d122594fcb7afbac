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

/// A scene of any kind: what a scene file or a built-in name stands for.
/// The library's kinds are variants; a kind registered from outside it
/// ([`kind::register`]) is a [`Scene::Custom`].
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
    /// A scene of a kind registered from outside the library.
    Custom(Custom),
}

/// A scene of a kind registered from outside the library
/// ([`kind::KindEntry`]): its parameters behind the trait. Two are equal
/// when their `Debug` texts are (what a run folder's scene hash compares).
#[derive(Clone)]
pub struct Custom(pub std::sync::Arc<dyn kind::SceneKind>);

impl Custom {
    /// The scene `kind`.
    pub fn new(kind: impl kind::SceneKind + 'static) -> Self {
        Custom(std::sync::Arc::new(kind))
    }
}

impl std::fmt::Debug for Custom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl PartialEq for Custom {
    fn eq(&self, other: &Self) -> bool {
        format!("{self:?}") == format!("{other:?}")
    }
}

/// A run folder, as a kind's [`kind::SceneKind::run_in`] sees it: the
/// runner of each of the library's kinds (`crate::run` writes its series,
/// pictures and summary), and [`RunFolder::rows`] for a kind of its own.
pub trait RunFolder {
    /// Runs a stretch scene.
    fn stretch(&mut self, scene: &stretch::Stretch);
    /// Runs a wound-healing scene.
    fn wound(&mut self, scene: &wound::WoundHealing);
    /// Runs an extension scene (S1).
    fn extension(&mut self, scene: &extension::Extension);
    /// Runs an aggregate scene (S2).
    fn aggregate(&mut self, scene: &aggregate::AggregateExtension);
    /// Runs a kind of its own: `run` runs its protocol with the hooks
    /// given, showing the observer every step ([`kind::run_rows`]); the
    /// folder writes the frames, `series.csv` with `columns` after `step`
    /// (a row's values), a picture of the final tissue and the summary.
    fn rows(&mut self, columns: &'static [&'static str], run: &mut kind::RunRows<'_>);
}

impl Scene {
    /// The scene's kind: what the simulator asks of it.
    pub fn kind(&self) -> &dyn kind::SceneKind {
        match self {
            Scene::Stretch(s) => s,
            Scene::Wound(w) => w,
            Scene::Extension(e) => e,
            Scene::Aggregate(a) => a,
            Scene::Custom(c) => &*c.0,
        }
    }

    /// The steps of the scene's last phase, to lengthen (`resume --extend`;
    /// [`kind::SceneKind::last_phase`]); a custom scene shared with another
    /// copy has none to change.
    pub fn last_phase(&mut self) -> Option<&mut usize> {
        match self {
            Scene::Stretch(s) => kind::SceneKind::last_phase(s),
            Scene::Wound(w) => kind::SceneKind::last_phase(w),
            Scene::Extension(e) => kind::SceneKind::last_phase(e),
            Scene::Aggregate(a) => kind::SceneKind::last_phase(a),
            Scene::Custom(c) => std::sync::Arc::get_mut(&mut c.0)?.last_phase(),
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
