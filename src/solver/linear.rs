//! Sparse Cholesky with the symbolic analysis done once per pattern, and a
//! diagonal-shift fallback for tangents that are not positive definite.

use faer::Side;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::LltError;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};

/// A sparse `LLᵀ` solver for one pattern: the fill-reducing ordering and
/// symbolic factorisation are computed once in [`SparseCholesky::new`] and
/// reused by every numeric factorisation.
pub struct SparseCholesky {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLlt<usize>,
    shifted: Vec<f64>,
}

/// A numeric factorisation, ready to solve.
pub struct Factorization {
    llt: Llt<usize, f64>,
    /// The diagonal shift `μ` that made the matrix positive definite
    /// (0 when none was needed): the factorisation is of `K + μ I`.
    pub shift: f64,
}

impl Factorization {
    /// Solves `(K + μ I) x = b` in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let n = b.len();
        self.llt
            .solve_in_place(faer::MatMut::from_column_major_slice_mut(b, n, 1));
    }
}

impl SparseCholesky {
    /// Analyses `pattern` (lower triangle). Fails only if faer cannot
    /// allocate its symbolic structure.
    pub fn new(
        pattern: SymbolicSparseColMatRef<'_, usize>,
    ) -> Result<Self, faer::sparse::FaerError> {
        let symbolic = SymbolicLlt::try_new(pattern, Side::Lower)?;
        Ok(Self {
            pattern: pattern.to_owned()?,
            symbolic,
            shifted: Vec::new(),
        })
    }

    /// Whether this solver was analysed for `pattern`.
    pub fn fits(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> bool {
        self.pattern.col_ptr() == pattern.col_ptr() && self.pattern.row_idx() == pattern.row_idx()
    }

    /// Factorises `K` (its lower-triangle `values`). If `K` is not positive
    /// definite (or `force_shift`), factorises `K + μ I` instead with
    /// `μ = 10⁻⁸ · 10^k · max|K_ii|`, `k = 0, 1, …` until it is (the
    /// Levenberg–Marquardt fallback: a descent direction for the line
    /// search, Newton's direction as `μ → 0`). Returns `None` — a singular
    /// tangent — if the diagonal is zero or not finite, or no shift up to
    /// `10⁴ max|K_ii|` works.
    pub fn factor(
        &mut self,
        values: &[f64],
        diagonal: &[usize],
        force_shift: bool,
    ) -> Option<Factorization> {
        if !force_shift && let Ok(llt) = self.try_factor(values) {
            return Some(Factorization { llt, shift: 0.0 });
        }
        let scale = diagonal
            .iter()
            .map(|&p| values[p].abs())
            .fold(0.0f64, f64::max);
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        let mut shifted = std::mem::take(&mut self.shifted);
        let mut mu = 1e-8 * scale;
        let mut result = None;
        while mu <= 1e4 * scale {
            shifted.clear();
            shifted.extend_from_slice(values);
            for &p in diagonal {
                shifted[p] += mu;
            }
            if let Ok(llt) = self.try_factor(&shifted) {
                result = Some(Factorization { llt, shift: mu });
                break;
            }
            mu *= 10.0;
        }
        self.shifted = shifted;
        result
    }

    fn try_factor(&self, values: &[f64]) -> Result<Llt<usize, f64>, LltError> {
        let mat = SparseColMatRef::new(self.pattern.as_ref(), values);
        Llt::try_new_with_symbolic(self.symbolic.clone(), mat, Side::Lower)
    }
}
