//! Tissues: node sets, their topology, and the element model of exactly
//! the effects a scene asks for — nodal bars, vertex bars, cell areas,
//! ξ-relaxed vertices with their penalties — plus what a state measures.

mod builder;
pub mod measures;
mod plane;
pub mod points;
pub mod saved;
mod snapshot;
mod spec;

pub use builder::{Tissue, TissueSets};
pub use measures::Energies;
pub(crate) use plane::planar_points;
pub use spec::{
    AreaTransfer, Branch, Network, Relaxed, RemodelEvents, TissueError, TissueLaw, TissueSpec,
    Wound, WoundPart, XI_BOUND_FACTOR, XI_MARGIN, sets,
};
