//! # monolayer-elements — the local layer
//!
//! Everything here is a pure function of an element's *local* degrees of
//! freedom and its parameters: no global numbering, no mesh, no solver.
//! The global layer (the `monolayer` crate) gathers local DOFs, calls
//! [`Element::evaluate`] and scatters the results.
//!
//! * [`Element`] — the one trait: an energy written once, generic over the
//!   automatic-differentiation scalar; residual and tangent by AD by default,
//!   optionally by hand.
//! * The element library: [`NodalBar`], [`VertexBar`], [`CellArea`],
//!   [`XiPenalty`], [`NodalLoad`], [`PointSpring`], [`FibreBend`] (the
//!   angle between a fibre's bars), with bar constitutive
//!   laws in [`law`]. Elements on nodes are generic over the dimension
//!   `D` of the space (2 by default; [`NodalBar3`], [`VertexBar3`],
//!   [`CellArea3`] in space), with geometric pieces in [`geometry`].
//! * [`check`] — the tangent checker (hand vs AD vs finite differences).
//!
//! ## Sign convention
//! `W(u)` is the element's (incremental) energy, the residual is
//! `g = ∂W/∂u` (internal minus external force) and the tangent is
//! `H = ∂²W/∂u²`, stored row-major `n × n`. Equilibrium is `Σ g = 0`.
#![warn(missing_docs)]

pub mod ad;
mod bar;
mod cell_area;
pub mod check;
mod element;
mod fibre_bend;
pub mod geometry;
pub mod law;
mod load;
pub mod sensitivity;
pub mod state;
mod vertex_bar;
mod xi_penalty;

pub use ad::{MAX_DOFS, Scalar};
pub use bar::{NodalBar, NodalBar3, NodalBarN};
pub use cell_area::{CellArea, CellArea3, CellAreaN};
pub use element::{Element, EvalPath};
pub use fibre_bend::FibreBend;
pub use geometry::{Vertex, Xi};
pub use load::{NodalLoad, NodalLoad3, NodalLoadN, PointSpring, PointSpring3, PointSpringN};
pub use nalgebra;
pub use sensitivity::{Param, Seed, SensitivityError};
pub use state::{StateError, StateReader};
pub use vertex_bar::{VertexBar, VertexBar3, VertexBarN};
pub use xi_penalty::XiPenalty;
