//! A rotation-invariant regularisation for mechanisms: the proximal step,
//! re-anchored until it carries nothing — a linear-solver policy around
//! any [`LinearSolver`] (MODEL.md §5, issue 37 item 3).
//!
//! Where the tangent `K` is singular (a mechanism, the zero out-of-plane
//! stiffness of a flat, stress-free sheet of bars) the factorisation
//! shifts it, and the step `(K + μ I) p = −g` is the minimiser of the
//! linearised energy plus a spring `½ μ ‖p‖²` to the current iterate: a
//! proximal step. The spring holds back every component of the step, the
//! stiff ones too, and Newton's rate drops to linear, `μ / (λ + μ)` per
//! iteration on an eigenvalue `λ` (0.33 per iteration on the hanging sheet,
//! whose residual then stalls at 5e-11 with the reactions 3e-8 off).
//! Here the spring is re-anchored at the step itself,
//!
//! ```text
//! p₀ = (K + μI)⁻¹ (−g),    p_{k+1} = (K + μI)⁻¹ (−g + μ p_k)
//!                                  = p_k + (K + μI)⁻¹ (−g − K p_k),
//! ```
//!
//! (iterated Tikhonov; one factorisation, a solve and a product with `K`
//! per re-anchoring) while the linear residual `‖g + K p_k‖` at least
//! halves: on the range of `K` the spring's pull then vanishes
//! geometrically and the step is Newton's, along a null space the
//! residual's component stays (a consistent singular system keeps the
//! minimum-norm step), and along a negative curvature (`λ < 0`, where the
//! re-anchoring grows the step) the linear residual grows and the loop
//! stops before it. `μ I` is unchanged by a rigid rotation of the
//! geometry, so the policy is rotation-invariant; a factorisation that
//! needed no shift is solved as the inner solver solves it, bit for bit.
//!
//! With a trust region ([`super::TrustRegion`]) the shift is the trust
//! region's own (`factorize_definite`) and is kept: it bounds the step on
//! purpose.

use super::linear::LinearSolver;
use super::modes::symmetric_product;
use faer::sparse::SymbolicSparseColMatRef;

/// Re-anchorings per solve at most, by default: the contraction asked
/// (½ per re-anchoring) reaches `2⁻⁸` of the shifted step's residual.
pub const PROXIMAL_SWEEPS: usize = 8;

/// [`LinearSolver`] that re-anchors the shift of `inner` (see the module
/// docs).
pub struct Proximal<L> {
    inner: L,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    shift: f64,
    /// Re-anchorings per solve at most ([`PROXIMAL_SWEEPS`] by default).
    pub max_sweeps: usize,
    /// Re-anchorings made over all solves.
    pub sweeps: usize,
    rhs: Vec<f64>,
    residual: Vec<f64>,
    correction: Vec<f64>,
    trial: Vec<f64>,
}

impl<L: LinearSolver> Proximal<L> {
    /// Around `inner`, analysed for `pattern`.
    pub fn new(inner: L, pattern: SymbolicSparseColMatRef<'_, usize>) -> Self {
        Self {
            inner,
            col_ptr: pattern.col_ptr().to_vec(),
            row_idx: pattern.row_idx().to_vec(),
            values: Vec::new(),
            shift: 0.0,
            max_sweeps: PROXIMAL_SWEEPS,
            sweeps: 0,
            rhs: Vec::new(),
            residual: Vec::new(),
            correction: Vec::new(),
            trial: Vec::new(),
        }
    }

    /// The inner solver back.
    pub fn into_inner(self) -> L {
        self.inner
    }

    /// `residual = rhs − K x`, and its norm.
    fn residual_of(&mut self, x: &[f64]) -> f64 {
        symmetric_product(
            &self.col_ptr,
            &self.row_idx,
            &self.values,
            x,
            &mut self.residual,
        );
        for (r, b) in self.residual.iter_mut().zip(&self.rhs) {
            *r = b - *r;
        }
        norm(&self.residual)
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl<L: LinearSolver> LinearSolver for Proximal<L> {
    fn fits(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> bool {
        self.inner.fits(pattern)
    }

    fn factorize(&mut self, values: &[f64], diagonal: &[usize], force_shift: bool) -> Option<f64> {
        let shift = self.inner.factorize(values, diagonal, force_shift)?;
        self.shift = shift;
        if shift > 0.0 {
            self.values.clear();
            self.values.extend_from_slice(values);
        }
        Some(shift)
    }

    fn factorize_definite(&mut self, values: &[f64], diagonal: &[usize]) -> bool {
        // the trust region's shift is its radius: kept
        self.shift = 0.0;
        self.inner.factorize_definite(values, diagonal)
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        if self.shift == 0.0 {
            self.inner.solve_in_place(b);
            return;
        }
        let n = b.len();
        self.rhs.clear();
        self.rhs.extend_from_slice(b);
        for v in [&mut self.residual, &mut self.correction, &mut self.trial] {
            v.resize(n, 0.0);
        }
        let target = 1e-14 * norm(&self.rhs);
        self.inner.solve_in_place(b);
        let mut rho = self.residual_of(b);
        for _ in 0..self.max_sweeps {
            // converged (or a NaN: nothing to refine)
            if rho <= target || rho.is_nan() {
                break;
            }
            self.correction.copy_from_slice(&self.residual);
            self.inner.solve_in_place(&mut self.correction);
            for ((t, x), d) in self.trial.iter_mut().zip(b.iter()).zip(&self.correction) {
                *t = x + d;
            }
            let trial = std::mem::take(&mut self.trial);
            let next = self.residual_of(&trial);
            self.trial = trial;
            // not halving: a null space or a negative curvature
            if next > 0.5 * rho || next.is_nan() {
                break;
            }
            b.copy_from_slice(&self.trial);
            rho = next;
            self.sweeps += 1;
        }
    }

    fn begin_solve(&mut self) {
        self.inner.begin_solve()
    }

    fn negative_eigenvalues(&self) -> Option<usize> {
        self.inner.negative_eigenvalues()
    }
}
