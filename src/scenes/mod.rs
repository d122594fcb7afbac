//! The scenes of the source study as library builders (spec §10).

pub mod single_bar;
pub mod stretch;
