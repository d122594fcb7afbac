//! Mixed precision: a factor in `f32` (half the memory traffic, twice
//! the SIMD width of the dense kernels) and solves refined in `f64`
//! against the `f64` matrix — as accurate as a double factor while
//! `cond(K) · 6e-8 ≪ 1`, each refinement step one more `f32` solve and one
//! matrix product. The one solve with a factor of either precision
//! ([`solve_with`]) is here too: the `f64` factor of `cholesky.rs` uses it.

use super::subtract_symmetric_product;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::cholesky::{LltRef, SymbolicCholesky};
use faer::{Conj, Par};

/// Refinement stops when `‖b − K x‖ ≤ REFINE_TOL ‖b‖`…
const REFINE_TOL: f64 = 1e-13;
/// … or after this many steps.
const REFINE_MAX: usize = 8;

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Solves `K x = b` in place with the `f32` factor `l32` of `K`, refined
/// against the `f64` matrix `a` on `pattern`; returns the refinement steps
/// taken (it stops early when the residual stalls: `cond(K)` too large for
/// `f32`).
pub(super) fn refined_solve(
    symbolic: &SymbolicCholesky<usize>,
    l32: &[f32],
    pattern: SymbolicSparseColMatRef<'_, usize>,
    a: &[f64],
    b: &mut [f64],
    par: Par,
) -> usize {
    let rhs = b.to_vec();
    let target = REFINE_TOL * norm(&rhs);
    let mut low: Vec<f32> = rhs.iter().map(|&v| v as f32).collect();
    solve_with(symbolic, l32, &mut low, par);
    b.iter_mut().zip(&low).for_each(|(x, &l)| *x = l as f64);
    let mut r = vec![0.0; b.len()];
    let mut last = f64::INFINITY;
    let mut refinements = 0;
    while refinements < REFINE_MAX {
        r.copy_from_slice(&rhs);
        subtract_symmetric_product(pattern, a, b, &mut r);
        let rn = norm(&r);
        if rn <= target || rn.is_nan() || rn >= 0.5 * last {
            break;
        }
        last = rn;
        low.iter_mut().zip(&r).for_each(|(l, &v)| *l = v as f32);
        solve_with(symbolic, l32, &mut low, par);
        b.iter_mut().zip(&low).for_each(|(x, &l)| *x += l as f64);
        refinements += 1;
    }
    refinements
}

/// One solve with a factor of any precision.
pub(super) fn solve_with<T: faer::traits::ComplexField>(
    symbolic: &SymbolicCholesky<usize>,
    values: &[T],
    b: &mut [T],
    par: Par,
) {
    let n = b.len();
    let mut buffer = MemBuffer::new(symbolic.solve_in_place_scratch::<T>(1, par));
    LltRef::new(symbolic, values).solve_in_place_with_conj(
        Conj::No,
        faer::MatMut::from_column_major_slice_mut(b, n, 1),
        par,
        MemStack::new(&mut buffer),
    );
}
