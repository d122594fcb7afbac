//! The scenes of the source study as library builders (spec §10).

pub mod stretch;
