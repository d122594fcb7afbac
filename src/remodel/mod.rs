//! Remodelling between converged steps (spec §8): re-triangulate, carry the
//! state over to the new topology, give new bars rest lengths (refresh,
//! keep, L-tensor) and, for the hybrid model, map them with the
//! Equilibrium-Preserving Map.

pub mod epm;
pub mod ltensor;
mod transfer;

pub use epm::{
    Criterion, EquilibriumMap, MapNetworks, MapReport, MapScope, MapTargets, MapVariant, Prior,
    Regularisation, bar_forces, changed_nodes, map_rest_lengths,
};
pub use transfer::{Remeshed, RestPolicy, rebuild, remesh, remesh_onto, retriangulated};
