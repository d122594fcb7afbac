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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::SparseCholesky;
    use faer::sparse::SymbolicSparseColMat;
    use monolayer_elements::nalgebra::{DMatrix, DVector};

    /// The free–free chain of `n` unit springs (singular: the constant
    /// vector is its null space), lower triangle, CSC.
    fn chain(n: usize) -> (SymbolicSparseColMat<usize>, Vec<f64>, Vec<usize>) {
        let (mut col_ptr, mut row_idx, mut values, mut diagonal) =
            (vec![0], vec![], vec![], vec![]);
        for c in 0..n {
            diagonal.push(row_idx.len());
            row_idx.push(c);
            values.push(if c == 0 || c == n - 1 { 1.0 } else { 2.0 });
            if c + 1 < n {
                row_idx.push(c + 1);
                values.push(-1.0);
            }
            col_ptr.push(row_idx.len());
        }
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        (pattern, values, diagonal)
    }

    /// On a consistent singular system (a right-hand side orthogonal to
    /// the null space) the re-anchored shift gives, on the range of `K`,
    /// the dense pseudo-inverse's solution to 1e-14, where the shifted
    /// solve alone is 6.8e-8 off (the shift's pull, `μ / λ`); a
    /// right-hand side along the null space stops the re-anchoring (the
    /// linear residual no longer halves).
    #[test]
    fn the_re_anchored_shift_solves_a_consistent_singular_system() {
        let n = 8;
        let (pattern, values, diagonal) = chain(n);
        let dense = DMatrix::from_fn(n, n, |r, c| {
            if r == c {
                if r == 0 || r == n - 1 { 1.0 } else { 2.0 }
            } else if r.abs_diff(c) == 1 {
                -1.0
            } else {
                0.0
            }
        });
        let b: Vec<f64> = (0..n).map(|i| ((i * 5) % 7) as f64 - 3.0).collect();
        let mean = b.iter().sum::<f64>() / n as f64;
        let b: Vec<f64> = b.iter().map(|v| v - mean).collect();
        let exact = dense.clone().pseudo_inverse(1e-12).unwrap() * DVector::from_column_slice(&b);
        let solve = |sweeps: usize, rhs: &[f64]| {
            let mut linear = Proximal::new(
                SparseCholesky::new(pattern.as_ref()).unwrap(),
                pattern.as_ref(),
            );
            linear.max_sweeps = sweeps;
            let shift = linear.factorize(&values, &diagonal, true).unwrap();
            assert!(shift > 0.0);
            let mut x = rhs.to_vec();
            linear.solve_in_place(&mut x);
            (DVector::from_vec(x), linear.sweeps)
        };
        // on the range of K (the null-space component is b's round-off
        // over μ, which no re-anchoring removes)
        let error = |x: &DVector<f64>| {
            let range = x.add_scalar(-x.mean());
            (range - &exact).norm() / exact.norm()
        };
        let (shifted, _) = solve(0, &b);
        let (refined, sweeps) = solve(60, &b);
        assert!(error(&shifted) > 1e-8, "shifted {:e}", error(&shifted));
        assert!(
            error(&refined) < 1e-14,
            "refined {:e} in {sweeps}",
            error(&refined)
        );
        // along the null space: nothing to refine
        let (_, sweeps) = solve(60, &vec![1.0; n]);
        assert_eq!(sweeps, 0);
    }
}
