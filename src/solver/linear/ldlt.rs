//! An indefinite-capable solver: `LBLᵀ` factorisation with Bunch–Kaufman
//! pivoting inside supernodes (faer's intranode `LBLᵀ`), on the same
//! ordering and symbolic analysis as [`SparseCholesky`].
//!
//! Where Cholesky needs a positive-definite tangent (and shifts one that is
//! not, which changes the step), this factorises a symmetric indefinite
//! tangent as it is, so a Newton step is the true Newton step: with
//! [`FullStep`](crate::solver::FullStep) Newton converges to equilibria
//! that are not energy minima — the unstable branch of a snap-through
//! under displacement control, a saddle of the energy — and the inertia
//! ([`LinearSolver::negative_eigenvalues`]) tells whether an equilibrium
//! is stable (no negative eigenvalue of the tangent on the free DOFs).
//! Pivoting is local to supernodes: a tangent that needs pivots across
//! them can still fail (reported as a singular tangent).

use super::{Factor, LinearOptions, LinearSolver, SparseCholesky};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{IntranodeLbltRef, SymbolicCholeskyRaw};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, Side};
use std::time::Instant;

/// A sparse `LBLᵀ` solver for one pattern (supernodal, Bunch–Kaufman
/// pivoting inside supernodes).
pub struct SparseLdlt {
    analysis: SparseCholesky,
    subdiag: Vec<f64>,
    fwd: Vec<usize>,
    inv: Vec<usize>,
    workspace: MemBuffer,
    /// Negative eigenvalues of the last factorised matrix (`None`: nothing
    /// factorised, or the last factorisation failed).
    negative: Option<usize>,
}

impl SparseLdlt {
    /// Analyses `pattern` (lower triangle) with `options`, the factor
    /// forced supernodal (pivoting needs the dense blocks).
    pub fn with_options(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: LinearOptions,
    ) -> Result<Self, faer::sparse::FaerError> {
        let options = LinearOptions {
            factor: Factor::Supernodal,
            ..options
        };
        let analysis = SparseCholesky::with_options(pattern, options)?;
        let n = pattern.ncols();
        let scratch = analysis
            .symbolic
            .factorize_numeric_intranode_lblt_scratch::<f64>(analysis.par, Default::default());
        let workspace =
            MemBuffer::try_new(scratch).map_err(|_| faer::sparse::FaerError::OutOfMemory)?;
        Ok(Self {
            analysis,
            subdiag: vec![0.0; n],
            fwd: vec![0; n],
            inv: vec![0; n],
            workspace,
            negative: None,
        })
    }

    /// Analyses `pattern` with the default ordering.
    pub fn new(
        pattern: SymbolicSparseColMatRef<'_, usize>,
    ) -> Result<Self, faer::sparse::FaerError> {
        Self::with_options(pattern, LinearOptions::default())
    }

    /// Timings and sizes so far.
    pub fn stats(&self) -> super::LinearStats {
        self.analysis.stats()
    }

    /// The inertia of the factorised `B`: negative eigenvalues, counted on
    /// its 1×1 and 2×2 diagonal blocks (Sylvester's law of inertia);
    /// `None` if a pivot is zero or not finite (a singular matrix).
    fn count_negative(&self) -> Option<usize> {
        let values = &self.analysis.l_values;
        let sn = match self.analysis.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(sn) => sn,
            // a factor without off-diagonal work (a diagonal matrix, one
            // unknown) is simplicial whatever was asked: faer factorises it
            // as `LDLᵀ` without pivoting, `D` first in each column
            SymbolicCholeskyRaw::Simplicial(simplicial) => {
                let col_ptr = simplicial.col_ptr();
                let mut negative = 0;
                for j in 0..col_ptr.len() - 1 {
                    let d = values[col_ptr[j]];
                    if !(d.is_finite() && d != 0.0) {
                        return None;
                    }
                    negative += usize::from(d < 0.0);
                }
                return Some(negative);
            }
        };
        let (begin, end) = (sn.supernode_begin(), sn.supernode_end());
        let (val_ptr, row_ptr) = (sn.col_ptr_for_val(), sn.col_ptr_for_row_idx());
        let mut negative = 0;
        for s in 0..sn.n_supernodes() {
            let (start, ncols) = (begin[s], end[s] - begin[s]);
            let nrows = ncols + (row_ptr[s + 1] - row_ptr[s]);
            let block = &values[val_ptr[s]..val_ptr[s + 1]];
            let diag = |j: usize| block[j * nrows + j];
            let mut j = 0;
            while j < ncols {
                let b = self.subdiag[start + j];
                if b == 0.0 {
                    let d = diag(j);
                    if !(d.is_finite() && d != 0.0) {
                        return None;
                    }
                    negative += usize::from(d < 0.0);
                    j += 1;
                } else {
                    let (a, c) = (diag(j), diag(j + 1));
                    let det = a * c - b * b;
                    if !(det.is_finite() && det != 0.0) {
                        return None;
                    }
                    negative += if det < 0.0 {
                        1
                    } else if a + c < 0.0 {
                        2
                    } else {
                        0
                    };
                    j += 2;
                }
            }
        }
        Some(negative)
    }
}

impl LinearSolver for SparseLdlt {
    fn fits(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> bool {
        self.analysis.fits(pattern)
    }

    /// Factorises `K` as it is (no shift, `force_shift` ignored: an
    /// indefinite matrix is factorised, not shifted); `None` if it is
    /// singular.
    fn factorize(
        &mut self,
        values: &[f64],
        _diagonal: &[usize],
        _force_shift: bool,
    ) -> Option<f64> {
        let t = Instant::now();
        let a = &mut self.analysis;
        let mat = SparseColMatRef::new(a.pattern.as_ref(), values);
        a.symbolic.factorize_numeric_intranode_lblt::<f64>(
            &mut a.l_values,
            &mut self.subdiag,
            &mut self.fwd,
            &mut self.inv,
            mat,
            Side::Lower,
            a.par,
            MemStack::new(&mut self.workspace),
            Default::default(),
        );
        let mut s = a.stats.get();
        s.factorizations += 1;
        s.factor_seconds += t.elapsed().as_secs_f64();
        a.stats.set(s);
        self.negative = self.count_negative();
        self.negative.map(|_| 0.0)
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        assert!(
            self.negative.is_some(),
            "solve_in_place before a successful factorisation"
        );
        let t = Instant::now();
        let a = &self.analysis;
        let n = b.len();
        let perm = PermRef::new_checked(&self.fwd, &self.inv, n);
        let factor = IntranodeLbltRef::new(&a.symbolic, &a.l_values, &self.subdiag, perm);
        let mut buffer = MemBuffer::new(a.symbolic.solve_in_place_scratch::<f64>(1, a.par));
        factor.solve_in_place_with_conj(
            Conj::No,
            faer::MatMut::from_column_major_slice_mut(b, n, 1),
            a.par,
            MemStack::new(&mut buffer),
        );
        let mut s = a.stats.get();
        s.solves += 1;
        s.solve_seconds += t.elapsed().as_secs_f64();
        a.stats.set(s);
    }

    fn negative_eigenvalues(&self) -> Option<usize> {
        self.negative
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::SymbolicSparseColMat;

    /// `LBLᵀ` of an `n × n` lower-triangle CSC matrix: the solution of
    /// `A x = b` and the negative eigenvalues counted.
    fn solve(
        n: usize,
        col_ptr: Vec<usize>,
        rows: Vec<usize>,
        values: &[f64],
        b: &[f64],
    ) -> (Vec<f64>, Option<usize>) {
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows);
        let mut ldlt = SparseLdlt::new(pattern.as_ref()).unwrap();
        assert_eq!(ldlt.factorize(values, &[], false), Some(0.0));
        let mut x = b.to_vec();
        ldlt.solve_in_place(&mut x);
        (x, ldlt.negative_eigenvalues())
    }

    #[test]
    fn indefinite_matrices_are_solved_with_their_inertia() {
        // one unknown, negative (faer's factor is simplicial here)
        let (x, negative) = solve(1, vec![0, 1], vec![0], &[-0.25], &[1.0]);
        assert_eq!((x, negative), (vec![-4.0], Some(1)));
        // a diagonal matrix of mixed signs (simplicial too)
        let (x, negative) = solve(
            3,
            vec![0, 1, 2, 3],
            vec![0, 1, 2],
            &[2.0, -4.0, 0.5],
            &[1.0; 3],
        );
        assert_eq!((x, negative), (vec![0.5, -0.25, 2.0], Some(1)));
        // [[1, 2], [2, -1]]: eigenvalues ±√5, x = A⁻¹ [1, 1] = [0.6, 0.2]
        let (x, negative) = solve(
            2,
            vec![0, 2, 3],
            vec![0, 1, 1],
            &[1.0, 2.0, -1.0],
            &[1.0, 1.0],
        );
        assert!(
            (x[0] - 0.6).abs() < 1e-15 && (x[1] - 0.2).abs() < 1e-15,
            "{x:?}"
        );
        assert_eq!(negative, Some(1));
    }
}
