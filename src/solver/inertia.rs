//! The inertia of a tangent — how many of its eigenvalues on the free DOFs
//! are negative, zero or positive — so that "converged, with `k`
//! zero-energy modes" (a floppy network, a mechanism) and "a saddle with
//! `k` negative directions" can be told from one another and counted,
//! without an eigen-solve.
//!
//! By Sylvester's law of inertia, the negative pivots of an `LBLᵀ`
//! factorisation of a symmetric matrix count its negative eigenvalues
//! ([`SparseLdlt`]). Factorising `K + τ I` and `K − τ I` gives the
//! eigenvalues below `−τ` and below `τ`; their difference is the number
//! within `±τ`: two sparse factorisations on the pattern already analysed.
//!
//! **The threshold `τ`** is [`ZERO_RELATIVE`] (10⁻¹⁰) times the largest
//! Frobenius norm of a node's diagonal block of `K` (the rows and columns
//! of one node's free components): invariant under a rigid rotation of the
//! geometry (a rotation of every node's coordinates leaves each block's
//! Frobenius norm as it is; a largest diagonal *entry* would not be) and
//! proportional to a uniform scaling of the stiffness, so the counts are
//! unchanged by either. 10⁻¹⁰ lies well above the round-off of a zero
//! eigenvalue in an assembled tangent and well below the soft but finite
//! stiffnesses of a floppy network. Measured on the sheared Mikado network
//! of 1 464 bars (tests/mikado.rs, dense eigenvalues): stretching only, the
//! 982 zero eigenvalues are below 3.3·10⁻¹² and the next is 2.4·10⁻², the
//! largest block norm 1.5·10²; with bending κ = 10⁻³, the 110 zero
//! eigenvalues are below 1.7·10⁻¹⁴, the next 2.8·10⁻⁶, the largest block
//! norm 1.3·10³ (so τ = 1.3·10⁻⁷; 10⁻⁸ of it would have counted the two
//! soft modes at 2.8·10⁻⁶ and 8.1·10⁻⁶ as zero).
//!
//! Pivoting in [`SparseLdlt`] stays inside supernodes; a shifted matrix
//! whose factorisation meets a zero pivot is reported as such
//! ([`InertiaError::Singular`]) rather than counted.

use super::linear::{LinearSolver, SparseLdlt};
use faer::sparse::SymbolicSparseColMatRef;

/// The threshold `τ` of a zero eigenvalue relative to the largest
/// Frobenius norm of a node's diagonal block of the tangent ([`inertia`];
/// see the module's text for the spectra it was chosen from).
pub const ZERO_RELATIVE: f64 = 1e-10;

/// The inertia of a symmetric matrix: its eigenvalues below `−τ`, within
/// `±τ` and above `τ`, `τ` = [`Inertia::tolerance`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Eigenvalues `λ < −τ`: directions of negative curvature (a saddle).
    pub negative: usize,
    /// Eigenvalues `|λ| ≤ τ`: zero-energy (floppy) modes.
    pub zero: usize,
    /// Eigenvalues `λ > τ`.
    pub positive: usize,
    /// The threshold `τ`: [`ZERO_RELATIVE`] times the largest Frobenius
    /// norm of a node's diagonal block.
    pub tolerance: f64,
}

impl Inertia {
    /// Whether the matrix is positive definite beyond `τ` (a strict
    /// minimum: no zero mode, no negative direction).
    pub fn is_definite(&self) -> bool {
        self.negative == 0 && self.zero == 0
    }
}

/// Why an inertia could not be counted.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InertiaError {
    /// The tangent holds a NaN or an infinity.
    #[error(
        "the tangent holds a non-finite value: no inertia (a zero-length bar or a bad parameter)"
    )]
    NonFinite,
    /// The pattern, the values and the blocks do not fit one another.
    #[error(
        "the tangent's values ({values}), pattern ({nnz} entries) and node blocks ({blocks} for {n} unknowns) do not fit: build them from one assembler"
    )]
    Mismatch {
        /// Values given.
        values: usize,
        /// Entries of the pattern.
        nnz: usize,
        /// Block labels given.
        blocks: usize,
        /// Unknowns of the pattern.
        n: usize,
    },
    /// A shifted tangent met a zero pivot (an eigenvalue at `±τ` to
    /// round-off, or pivoting that supernodes could not hold).
    #[error(
        "K {sign} τI (τ = {tolerance:.3e}) could not be factorised (a zero pivot): an eigenvalue sits at ±τ; count the inertia at a nearby state"
    )]
    Singular {
        /// `+` or `−`.
        sign: char,
        /// The threshold.
        tolerance: f64,
    },
    /// The sparse analysis failed (out of memory).
    #[error("sparse analysis for the inertia failed: {0:?}")]
    Analysis(faer::sparse::FaerError),
}

/// The threshold `τ` of [`inertia`]: [`ZERO_RELATIVE`] times the largest
/// Frobenius norm over the diagonal blocks of `K`, unknowns grouped by
/// `block` (`block[k]`: the node of unknown `k`; equal labels, one block).
/// `values` is the lower triangle of `K` on `pattern`.
pub fn zero_tolerance(
    pattern: SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
    block: &[usize],
) -> f64 {
    let labels = block.iter().max().map_or(0, |&m| m + 1);
    let mut squares = vec![0.0f64; labels];
    for c in 0..pattern.ncols() {
        for (p, r) in pattern.col_range(c).zip(pattern.row_idx_of_col(c)) {
            if block[r] == block[c] {
                // an off-diagonal entry stands for itself and its mirror
                let times = if r == c { 1.0 } else { 2.0 };
                squares[block[c]] += times * values[p] * values[p];
            }
        }
    }
    ZERO_RELATIVE * squares.into_iter().fold(0.0, f64::max).sqrt()
}

/// The inertia of the symmetric `K` (lower triangle `values` on
/// `pattern`, `diagonal` the positions of its diagonal entries), unknowns
/// grouped into node blocks by `block`, with `ldlt` analysed for
/// `pattern`: two `LBLᵀ` factorisations, of `K + τI` and `K − τI`.
pub fn inertia(
    pattern: SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
    diagonal: &[usize],
    block: &[usize],
    ldlt: &mut SparseLdlt,
) -> Result<Inertia, InertiaError> {
    let n = pattern.ncols();
    let nnz = pattern.row_idx().len();
    if values.len() != nnz || block.len() != n || diagonal.len() != n {
        return Err(InertiaError::Mismatch {
            values: values.len(),
            nnz,
            blocks: block.len(),
            n,
        });
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err(InertiaError::NonFinite);
    }
    let tolerance = zero_tolerance(pattern, values, block);
    let mut shifted = values.to_vec();
    let mut below = |shift: f64, sign: char| {
        shifted.copy_from_slice(values);
        for &d in diagonal {
            shifted[d] += shift;
        }
        ldlt.factorize(&shifted, diagonal, false)
            .and_then(|_| ldlt.negative_eigenvalues())
            .ok_or(InertiaError::Singular { sign, tolerance })
    };
    // eigenvalues below −τ, then below τ
    let negative = below(tolerance, '+')?;
    let not_positive = below(-tolerance, '−')?;
    Ok(Inertia {
        negative,
        zero: not_positive.saturating_sub(negative),
        positive: n - not_positive.max(negative),
        tolerance,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::SymbolicSparseColMat;

    /// The inertia of a block-diagonal 4 × 4: a node block diag(2, 0)
    /// rotated by 30°, and one with eigenvalues −1 and 10⁻¹⁴.
    #[test]
    fn zero_negative_and_positive_eigenvalues_are_counted() {
        let (s, c) = (0.5f64, 0.75f64.sqrt());
        // R diag(2, 0) Rᵀ
        let a = [2.0 * c * c, 2.0 * c * s, 2.0 * s * s];
        let pattern =
            SymbolicSparseColMat::new_checked(4, 4, vec![0, 2, 3, 4, 5], None, vec![0, 1, 1, 2, 3]);
        let values = [a[0], a[1], a[2], -1.0, 1e-14];
        let diagonal = [0, 2, 3, 4];
        let mut ldlt = SparseLdlt::new(pattern.as_ref()).unwrap();
        let block = [0, 0, 1, 1];
        let i = inertia(pattern.as_ref(), &values, &diagonal, &block, &mut ldlt).unwrap();
        // τ = 1e-10 · max(‖diag(2, 0)‖_F = 2, ‖diag(−1, 1e-14)‖_F ≈ 1)
        assert!((i.tolerance / 2e-10 - 1.0).abs() < 1e-12, "{i:?}");
        assert_eq!((i.negative, i.zero, i.positive), (1, 2, 1), "{i:?}");
        // scaled by 10⁶: the same counts, τ scaled with it
        let scaled: Vec<f64> = values.iter().map(|v| v * 1e6).collect();
        let j = inertia(pattern.as_ref(), &scaled, &diagonal, &block, &mut ldlt).unwrap();
        assert_eq!((j.negative, j.zero, j.positive), (1, 2, 1), "{j:?}");
        assert!((j.tolerance / 2e-4 - 1.0).abs() < 1e-12);
        // a NaN is named, not counted
        let mut bad = values;
        bad[3] = f64::NAN;
        let e = inertia(pattern.as_ref(), &bad, &diagonal, &block, &mut ldlt).unwrap_err();
        assert_eq!(e, InertiaError::NonFinite);
    }
}
