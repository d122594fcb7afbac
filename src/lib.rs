//! # monolayer — the global layer
//!
//! Planar cell monolayers with the hybrid cell-centred/vertex model, on a
//! generic energy-based element-assembly framework.
//!
//! * [`dofs`] — global DOF numbering, constraints, free DOFs;
//! * [`model`] — homogeneous element sets erased into groups, the model;
//! * [`assembly`] — the sparse tangent, pattern analysed once per topology;
//! * [`solver`] — Newton (blind to elements) and sparse Cholesky;
//! * [`system`] — a model with its constraints, ready to solve.
//!
//! The local layer (element trait, element library, tangent checker) is the
//! `monolayer-elements` crate, re-exported as [`elements`].
#![warn(missing_docs)]

pub mod assembly;
pub mod bench;
pub mod dofs;
pub mod model;
pub mod network;
pub mod output;
pub mod remodel;
pub mod run;
pub mod scene_file;
pub mod scenes;
pub mod solver;
pub mod synthetic;
pub mod system;
pub mod tissue;
pub mod topology;

pub use monolayer_elements as elements;

/// Everything a typical program needs: `use monolayer::prelude::*;`.
pub mod prelude {
    pub use crate::assembly::Assembler;
    pub use crate::dofs::{Constraints, DofMap, FreeDofs};
    pub use crate::model::{ElementGroup, ElementSet, Model};
    pub use crate::network::BarNetwork;
    pub use crate::solver::{Iteration, NewtonOptions, NewtonReport, Observer, SolveError};
    pub use crate::system::System;
    pub use monolayer_elements::law::{BarLaw, Elastic};
    pub use monolayer_elements::{
        CellArea, Element, EvalPath, NodalBar, NodalLoad, Scalar, Vertex, VertexBar, Xi, XiPenalty,
        check,
    };
}
