//! # monolayer — the global layer
//!
//! Cell monolayers and aggregates with the hybrid cell-centred/vertex
//! model, on a generic energy-based element-assembly framework.
//!
//! **The framework** (always built; a dependent that wants only it writes
//! `default-features = false` and pulls no topology, plotting, file-format
//! or command-line crate):
//! * [`dofs`] — DOF layout in any dimension, constraints (held or
//!   prescribed), free DOFs;
//! * [`model`] — homogeneous element sets erased into groups, typed set
//!   handles, the model;
//! * [`assembly`] — the sparse tangent, pattern analysed once per topology;
//! * [`solver`] — Newton (blind to elements) with its policies as seams:
//!   linear solvers (sparse Cholesky, indefinite `LBLᵀ`), line searches,
//!   convergence tests;
//! * [`system`] — a model with its constraints, ready to solve; reactions;
//!   the tangent as an `sprs` matrix;
//! * [`network`] — bar networks (trusses) in the plane or in space;
//! * [`export`] — Matrix Market files of a tangent and a residual;
//! * [`synthetic`] — a synthetic hybrid model at any size (benchmarks).
//!
//! **The simulator** (feature `simulator`, on by default): [`topology`],
//! [`tissue`], [`remodel`], [`scenes`], [`pipeline`], [`output`], [`run`],
//! [`scene_file`].
//!
//! The local layer (element trait, element library, tangent checker) is the
//! `monolayer-elements` crate, re-exported as [`elements`]; faer, whose
//! types appear in the solver's signatures, is re-exported as [`faer`],
//! and sprs as [`sprs`].
#![warn(missing_docs)]

pub mod assembly;
pub mod dofs;
pub mod export;
pub mod model;
pub mod network;
pub mod solver;
pub mod synthetic;
pub mod system;

#[cfg(feature = "simulator")]
pub mod aggregate;
#[cfg(feature = "simulator")]
pub mod fit;
#[cfg(feature = "simulator")]
pub mod output;
#[cfg(feature = "simulator")]
pub mod pipeline;
#[cfg(feature = "simulator")]
pub mod remodel;
#[cfg(feature = "simulator")]
pub mod run;
#[cfg(feature = "simulator")]
pub mod scene_file;
#[cfg(feature = "simulator")]
pub mod scenes;
#[cfg(feature = "simulator")]
pub mod sensitivity;
#[cfg(feature = "simulator")]
pub mod sweep;
#[cfg(feature = "simulator")]
pub mod tissue;
#[cfg(feature = "simulator")]
pub mod topology;

pub use faer;
pub use monolayer_elements as elements;
pub use sprs;

/// Everything a typical program needs: `use monolayer::prelude::*;`.
pub mod prelude {
    pub use crate::assembly::Assembler;
    pub use crate::dofs::{Constraints, DofMap, FreeDofs};
    pub use crate::model::{ElementGroup, ElementSet, Model, SetHandle};
    pub use crate::network::{BarNetwork, BarNetwork3};
    pub use crate::solver::{
        Iteration, Newton, NewtonOptions, NewtonReport, Observer, SolveError, Stop, Tolerances,
    };
    pub use crate::system::{Reactions, System};
    pub use monolayer_elements::law::{BarLaw, Elastic};
    pub use monolayer_elements::{
        CellArea, CellArea3, Element, EvalPath, NodalBar, NodalBar3, NodalLoad, NodalLoad3,
        PointSpring, PointSpring3, Scalar, Vertex, VertexBar, VertexBar3, Xi, XiPenalty, check,
    };
}
