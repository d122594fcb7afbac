//! Tissues: node sets, their topology, and the element model of exactly
//! the effects a scene asks for — nodal bars, vertex bars, cell areas,
//! ξ-relaxed vertices with their penalties — plus what a state measures,
//! and where a remodelling puts the wound-edge vertices it creates.

mod builder;
pub mod measures;
mod plane;
pub mod points;
pub mod saved;
mod snapshot;
mod spec;
mod wound_outline;

pub use builder::{Tissue, TissueSets};
pub use measures::Energies;
pub(crate) use plane::planar_points;
pub use spec::{
    AreaTransfer, Branch, Network, Relaxed, RemodelEvents, TissueError, TissueLaw, TissueSpec,
    Wound, WoundPart, XI_BOUND_FACTOR, XI_MARGIN, sets,
};
pub use wound_outline::{WoundEdgeMapping, WoundOutline};
