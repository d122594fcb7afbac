//! The scenes of the source study as library builders (spec §10).

pub mod extension;
pub mod single_bar;
pub mod stretch;
pub mod wound;

/// What a scene shows an observer after every converged step: the tissue,
/// its model, the state and the step's record (for output while running).
pub type StepObserver<'a, S> =
    dyn FnMut(&crate::tissue::Tissue, &crate::model::Model, &[f64], &S) + 'a;
