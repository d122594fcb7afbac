//! Why a scene could not run: the one error of the pipeline and of every
//! scene that runs through it. It lives here, below the scenes, so that the
//! pipeline returns it without importing a scene.

use crate::remodel::epm::MapError;
use crate::solver::SolveError;
use crate::system::SetupError;
use crate::tissue::TissueError;

/// Why a scene could not run.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The tissue could not be built.
    #[error(transparent)]
    Tissue(#[from] TissueError),
    /// The system could not be set up.
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The Equilibrium-Preserving Map failed.
    #[error("step {step}: {source}")]
    Map {
        /// The step.
        step: usize,
        /// The map's error.
        source: MapError,
    },
    /// A step did not converge.
    #[error("step {step}: {source}")]
    Solve {
        /// The step.
        step: usize,
        /// The solver's error.
        source: SolveError,
    },
    /// A user's hook failed.
    #[error("a hook failed: {0}")]
    Hook(HookError),
    /// The aggregate could not be built.
    #[error(transparent)]
    Aggregate(#[from] crate::aggregate::AggregateError),
    /// A converged step left the tissue inverted and the scene asks that
    /// this fail the run (`tissue.fail_on_inversion`).
    #[error("step {step}: {what}")]
    Inverted {
        /// The step.
        step: usize,
        /// What is inverted.
        what: String,
    },
    /// What the scene asks for is not available.
    #[error("not supported: {0}")]
    Unsupported(&'static str),
    /// A checkpoint does not fit the scene it is resumed with.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
    /// A scene's key does not fit the tissue it builds (the grips of a
    /// narrow tissue overlap, a wound ablates every cell).
    #[error("{key}: {why}")]
    Invalid {
        /// The key at fault (`wound.ablated_cells`).
        key: &'static str,
        /// What is wrong.
        why: String,
    },
    /// A scene parameter is out of range.
    #[error("scene parameter {name} = {value} is invalid: {why}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
}

/// Why a hook failed (its own message).
pub type HookError = Box<dyn std::error::Error + Send + Sync>;
