//! What Newton needs of a problem, and nothing more.

use faer::sparse::SymbolicSparseColMatRef;

/// A smooth energy minimisation problem over `dim()` unknowns.
///
/// Requirements: `residual_tangent` returns the energy, writes its gradient
/// into `g` and the lower triangle of its Hessian, in the order of
/// `pattern()`, into `values`. The pattern does not change over the
/// problem's life (it may be shared across steps); every column holds its
/// diagonal entry.
pub trait Problem {
    /// Number of unknowns.
    fn dim(&self) -> usize;

    /// The tangent's lower-triangle pattern, CSC.
    fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize>;

    /// Positions of the diagonal entries in the value array.
    fn diagonal(&self) -> &[usize];

    /// The energy at `x` (for the line search).
    fn energy(&mut self, x: &[f64]) -> f64;

    /// Energy; gradient into `g` (no tangent).
    fn residual(&mut self, x: &[f64], g: &mut [f64]) -> f64;

    /// Energy; gradient into `g`; tangent values into `values`.
    fn residual_tangent(&mut self, x: &[f64], g: &mut [f64], values: &mut [f64]) -> f64;

    /// The gross force of the last [`Problem::residual_tangent`]: the norm
    /// over the unknowns of `Σ_e |g_e|`, the magnitudes of the pieces the
    /// residual sums (what round-off in `g` is relative to; see
    /// [`crate::solver::Tolerances`]). `None` (the default) if the problem
    /// has no such measure: a relative test then uses the scale 1.
    fn force_scale(&self) -> Option<f64> {
        None
    }

    /// The norm over the unknowns of the external loads — the forces that
    /// do not depend on the state ([`crate::elements::Element::IS_LOAD`]):
    /// what a stop at the round-off floor must resolve. `Some(0)` for a
    /// problem driven by displacements alone; `None` (the default) if the
    /// problem does not tell loads apart, and Newton then measures the
    /// floor against the gross force.
    fn load_scale(&self) -> Option<f64> {
        None
    }

    /// Which unknowns share a unit, when they do not all: `units()[i]`
    /// labels unknown `i` (equal labels, one unit — a node's coordinates,
    /// lengths; an extra DOF such as a relaxed vertex's barycentric `ξ`,
    /// dimensionless). The trust region measures its shift on each unit's
    /// own diagonal ([`crate::solver::TrustRegion`]), so that its steps
    /// do not depend on the length unit. `None` (the default): one unit.
    fn units(&self) -> Option<&[usize]> {
        None
    }
}
