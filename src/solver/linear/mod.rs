//! The linear solvers of Newton's steps, behind one seam
//! ([`LinearSolver`]): the sparse symmetric tangent of a pattern analysed
//! once, factorised numerically at each iteration.
//!
//! * [`SparseCholesky`] (`cholesky.rs`, the default): `LLᵀ` with a
//!   diagonal-shift fallback for tangents that are not positive definite —
//!   a descent direction for the energy line search;
//! * [`SparseLdlt`] (`ldlt.rs`): `LBLᵀ` with Bunch–Kaufman pivoting inside
//!   supernodes — factorises symmetric *indefinite* tangents as they are
//!   and reports their inertia, for equilibria that are not minima
//!   (unstable branches, snap-through) and stability checks;
//! * the fill-reducing orderings (`ordering.rs`): faer's AMD on small
//!   patterns, a graph nested dissection ([`nested_dissection`]) on large
//!   ones;
//! * mixed precision (`mixed.rs`): an `f32` factor with `f64` iterative
//!   refinement, for comparison in `monolayer bench`.
//!
//! Timings of every stage are kept in [`LinearStats`].

mod cholesky;
mod ldlt;
mod mixed;
mod ordering;

pub use cholesky::{
    FactorStorage, Factorization, INHERITED_FILL_MAX, OrderingState, SparseCholesky,
};
pub use ldlt::SparseLdlt;
pub use ordering::{SeparatorTree, nested_dissection};

use faer::sparse::SymbolicSparseColMatRef;

/// A linear solver of Newton's steps: the symmetric matrix of one sparsity
/// pattern (its lower triangle, CSC), factorised numerically as often as
/// asked, solved with the last factorisation.
pub trait LinearSolver {
    /// Whether it was analysed for `pattern`.
    fn fits(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> bool;

    /// Factorises the matrix whose lower-triangle values (in the pattern's
    /// order) are `values`, `diagonal` the positions of its diagonal. A
    /// solver that needs a positive-definite matrix factorises `K + μ I`
    /// instead when `K` is not (or when `force_shift`). Returns the shift
    /// `μ` used (0: none), or `None` if no factorisation could be made.
    fn factorize(&mut self, values: &[f64], diagonal: &[usize], force_shift: bool) -> Option<f64>;

    /// Factorises the matrix exactly as given — no shift of its own — and
    /// says whether it is positive definite (for a solver of indefinite
    /// matrices: whether it has no negative eigenvalue). The trust region
    /// ([`crate::solver::TrustRegion`]) chooses its shifts itself. The
    /// default asks [`LinearSolver::factorize`] for an unshifted factor;
    /// a solver whose fallback searches shifts should try the matrix once
    /// instead.
    fn factorize_definite(&mut self, values: &[f64], diagonal: &[usize]) -> bool {
        self.factorize(values, diagonal, false) == Some(0.0)
            && self.negative_eigenvalues().is_none_or(|k| k == 0)
    }

    /// Solves `(K + μ I) x = b` in place with the last factorisation.
    ///
    /// # Panics
    /// If nothing was factorised yet.
    fn solve_in_place(&mut self, b: &mut [f64]);

    /// A new solve (a Newton run) begins: forget what was learnt from the
    /// last one's matrices (e.g. the shift they needed), so that each solve
    /// factorises as it would on a fresh solver.
    fn begin_solve(&mut self) {}

    /// The number of negative eigenvalues of the last factorised matrix,
    /// if the solver knows it (its inertia).
    fn negative_eigenvalues(&self) -> Option<usize> {
        None
    }
}

/// `r −= K x` for the symmetric `K` whose lower triangle is `values` on
/// `pattern`.
pub(crate) fn subtract_symmetric_product(
    pattern: SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
    x: &[f64],
    r: &mut [f64],
) {
    for c in 0..pattern.ncols() {
        for (p, row) in pattern.col_range(c).zip(pattern.row_idx_of_col(c)) {
            r[row] -= values[p] * x[c];
            if row != c {
                r[c] -= values[p] * x[row];
            }
        }
    }
}

/// Below this many unknowns [`Ordering::Auto`] uses AMD, above it nested
/// dissection.
pub const NESTED_DISSECTION_MIN: usize = 20_000;

/// From this many unknowns [`Factor::Auto`] is supernodal.
pub const SUPERNODAL_MIN: usize = 100;

/// Below this many unknowns factorisation and solves run on one thread.
pub const PARALLEL_MIN: usize = 20_000;

/// With [`Threads::Auto`], the factorisation runs on faer's threads only
/// when rayon's pool has at least this many: on 2 cores its two threads
/// are slower than one at every size measured (docs/BENCHMARKS.md §16).
pub const PARALLEL_MIN_THREADS: usize = 4;

/// The threads of the numeric factorisation and the triangular solves
/// (the assembly's are rayon's, whatever this says).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Threads {
    /// [`Threads::Pool`] when rayon's pool has at least
    /// [`PARALLEL_MIN_THREADS`] threads, else [`Threads::One`]. On the 2
    /// cores measured, one thread factorised in 0.68–0.93× the time of
    /// faer's two from 10⁵ to 10⁶ cells (their synchronisation costs more
    /// than the second core gives); with more cores the dense kernels are
    /// expected to pay, as faer is built for, but that is not measured
    /// here.
    #[default]
    Auto,
    /// One thread at every size.
    One,
    /// faer's global parallelism (rayon's pool) from [`PARALLEL_MIN`]
    /// unknowns.
    Pool,
}

impl Threads {
    /// Whether a pattern of at least [`PARALLEL_MIN`] unknowns is
    /// factorised on faer's threads (rather than one), in the current
    /// rayon pool.
    pub fn pool(self) -> bool {
        match self {
            Threads::Auto => rayon::current_num_threads() >= PARALLEL_MIN_THREADS,
            Threads::One => false,
            Threads::Pool => true,
        }
    }
}

/// The fill-reducing ordering of the factorisation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Ordering {
    /// AMD below [`NESTED_DISSECTION_MIN`] unknowns, nested dissection above.
    #[default]
    Auto,
    /// faer's approximate minimum degree.
    Amd,
    /// Graph nested dissection ([`nested_dissection`]), leaves by AMD.
    NestedDissection,
}

/// Simplicial (column by column) or supernodal (dense blocks) factor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Factor {
    /// Supernodal from [`SUPERNODAL_MIN`] unknowns, else faer's choice.
    /// (faer's own heuristic picks simplicial on the hybrid tangent up to
    /// a few thousand unknowns, where supernodal is 2–3× faster.)
    #[default]
    Auto,
    /// Always simplicial.
    Simplicial,
    /// Always supernodal.
    Supernodal,
}

/// How [`SparseCholesky`] analyses a pattern.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinearOptions {
    /// The fill-reducing ordering.
    pub ordering: Ordering,
    /// Simplicial or supernodal factor.
    pub factor: Factor,
    /// The factor's arithmetic.
    pub precision: Precision,
    /// The factorisation's and solves' threads.
    pub threads: Threads,
}

/// The arithmetic of the factorisation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// Factor and solve in `f64`.
    #[default]
    Double,
    /// Factor in `f32` (half the memory traffic and twice the SIMD width of
    /// the dense kernels), solve by iterative refinement in `f64` against
    /// the `f64` matrix: as accurate as [`Precision::Double`] while
    /// `cond(K) · 6e-8 ≪ 1`, each refinement step costing one more `f32`
    /// solve and one matrix product. For comparison in `monolayer bench`.
    Mixed,
}

/// What the solver did and how long it took (s), accumulated.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearStats {
    /// Unknowns.
    pub n: usize,
    /// Stored entries of the matrix (lower triangle).
    pub nnz: usize,
    /// Stored entries of the factor `L`.
    pub factor_nnz: usize,
    /// Whether the factor is supernodal.
    pub supernodal: bool,
    /// The threads the factorisation and solves run on ([`Threads`]).
    pub threads: usize,
    /// Which ordering was used (never `Auto`).
    pub ordering: Ordering,
    /// Whether the ordering was inherited from a previous analysis
    /// ([`SparseCholesky::with_ordering_of`]) rather than computed.
    pub inherited: bool,
    /// Computing the fill-reducing ordering.
    pub ordering_seconds: f64,
    /// The symbolic factorisation (elimination tree, supernodes), after
    /// the ordering.
    pub symbolic_seconds: f64,
    /// Numeric factorisations attempted (shifted retries included).
    pub factorizations: usize,
    /// Their total time.
    pub factor_seconds: f64,
    /// Triangular solves.
    pub solves: usize,
    /// Their total time.
    pub solve_seconds: f64,
    /// Mixed precision: iterative-refinement steps over all solves.
    pub refinements: usize,
}
