//! Tissues: node sets, their topology, and the element model of exactly
//! the effects a scene asks for — nodal bars, vertex bars, cell areas,
//! ξ-relaxed vertices with their penalties — plus what a state measures.

mod builder;
pub mod measures;
pub mod points;
pub mod saved;
mod snapshot;

pub(crate) use builder::planar_points;
pub use builder::{
    AreaTransfer, Branch, Network, Relaxed, Tissue, TissueError, TissueLaw, TissueSets, TissueSpec,
    Wound, WoundPart, XI_BOUND_FACTOR, XI_MARGIN, sets,
};
pub use measures::Energies;
