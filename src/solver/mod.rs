//! Nonlinear and linear solvers, blind to elements.
//!
//! Newton sees one small trait, [`Problem`]: an energy, a residual and a
//! sparse symmetric tangent over `n` unknowns with a fixed pattern. It knows
//! nothing of elements, meshes or tissues; iteration logs go to an
//! [`Observer`].

mod linear;
mod newton;
mod problem;

pub use linear::{
    Factor, Factorization, INHERITED_FILL_MAX, LinearOptions, LinearStats, NESTED_DISSECTION_MIN,
    Ordering, PARALLEL_MIN, Precision, SUPERNODAL_MIN, SparseCholesky, nested_dissection,
};
pub use newton::{Iteration, NewtonOptions, NewtonReport, Observer, SolveError, newton};
pub use problem::Problem;
