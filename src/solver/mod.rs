//! Nonlinear and linear solvers, blind to elements.
//!
//! Newton sees one small trait, [`Problem`]: an energy, a residual and a
//! sparse symmetric tangent over `n` unknowns with a fixed pattern. It knows
//! nothing of elements, meshes or tissues; iteration logs go to an
//! [`Observer`]. Its policies are seams ([`Newton`]): the linear solver
//! ([`LinearSolver`]: [`SparseCholesky`] by default, [`SparseLdlt`] for
//! indefinite tangents), the line search ([`LineSearch`]: [`Armijo`] or
//! [`FullStep`]) and the convergence test ([`ConvergenceTest`]:
//! [`Tolerances`], relative to the gross force by default). The inertia of
//! a tangent ([`inertia()`]: its negative, zero and positive eigenvalues)
//! tells a floppy or a saddle state from a minimum.

mod convergence;
mod floor;
pub mod inertia;
mod line_search;
mod linear;
pub mod modes;
mod newton;
mod problem;
mod proximal;
mod report;
mod rigid;
mod trust_region;

pub use convergence::{ConvergenceTest, ForceScale, Progress, Tolerances, Verdict};
pub use floor::{MEASURED_FLOOR, RESOLVED, ROUND_OFF};
pub use inertia::{Inertia, InertiaError, inertia};
pub use line_search::{Armijo, FullStep, LineSearch, LineStart};
pub use linear::{
    Factor, FactorStorage, Factorization, INHERITED_FILL_MAX, LinearOptions, LinearSolver,
    LinearStats, NESTED_DISSECTION_MIN, Ordering, OrderingState, PARALLEL_MIN,
    PARALLEL_MIN_THREADS, Precision, SUPERNODAL_MIN, SeparatorTree, SparseCholesky, SparseLdlt,
    Threads, nested_dissection,
};
pub use modes::{ModeError, ModePenalty, Penalised, PenalisedSolver, SoftModes, soft_modes};
pub use newton::{MODIFIED_CONTRACTION, MODIFIED_FROM_UNKNOWNS, Newton, NewtonOptions, newton};
pub use problem::Problem;
pub use proximal::{PROXIMAL_SWEEPS, Proximal};
pub use report::{Iteration, NewtonReport, Observer, SolveError, Stop};
pub use rigid::{FreeRotation, RigidModes, component_name, free_rigid_modes};
pub use trust_region::TrustRegion;
