//! Zero-energy modes and their penalty (MODEL.md §13).
//!
//! A network of bars on a curved surface has no bending stiffness: its
//! tangent `K` is singular or nearly so (out-of-surface mechanisms). The
//! source penalises the soft modes,
//!
//! ```text
//! W_c(x) = W(x) + (p_r / 2) Σ_l (κ_lᵀ (x − x₀))²,    K_c = K + p_r V Vᵀ,
//! ```
//!
//! `V = [κ_1 … κ_m]` the eigenvectors of `K` with eigenvalue below `δ`.
//! Here:
//!
//! * **finding `κ_l`** ([`soft_modes`]): block shift-invert subspace
//!   iteration on the sparse factor of `K + δ I` (one factorisation, then
//!   `m + 4` solves per sweep), the block doubled until its largest Ritz
//!   value clears `δ`; at the start of each load step (`x₀`), where the
//!   penalty is measured from — the energy the penalty adds is zero there;
//! * **applying the penalty without densifying** ([`PenalisedSolver`]): the
//!   sparse tangent is factorised as `K + δ I` and `(K + p_r V Vᵀ) δx = −g`
//!   is solved by conjugate gradients with the deflated preconditioner
//!   `(I − VVᵀ)(K + δI)⁻¹(I − VVᵀ) + V diag(1/(λ_l + p_r)) Vᵀ` (exact when
//!   `V` holds exact eigenvectors: CG then takes one or two iterations);
//!   where `K + δI` is not positive definite (a buckling, compressed
//!   network) the factorisation's diagonal shift `μ` is added to the
//!   operator too, as on the plain path; a direction of negative curvature
//!   left stops CG with a descent direction.
//!
//! `δ` and `p_r` are given relative to the largest diagonal entry of `K`
//! ([`ModePenalty`]).

use super::linear::{LinearSolver, SparseCholesky};
use super::problem::Problem;
use faer::sparse::SymbolicSparseColMatRef;
use monolayer_elements::nalgebra::{DMatrix, DVector};

/// The penalty on soft modes: what counts as soft and how hard to hold it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModePenalty {
    /// `p_r`, relative to the largest diagonal entry of `K`.
    pub penalty: f64,
    /// `δ`, relative to the largest diagonal entry of `K`: modes with an
    /// eigenvalue below it are penalised.
    pub threshold: f64,
    /// The most modes the eigen-solve may find (beyond it: an error).
    pub max_modes: usize,
}

impl Default for ModePenalty {
    /// `p_r = 10⁻⁴`, `δ = 10⁻⁶` (of the largest diagonal entry), at most
    /// 512 modes. A smaller `p_r` departs less from the unpenalised
    /// equilibrium (the penalty's force at the solution is about
    /// proportional to it: 1.3e-3, 4.7e-4, 1.2e-5 of a reaction of 0.26 at
    /// `p_r = 1, 10⁻², 10⁻⁴` on S4's first step) while `K + p_r VVᵀ` stays
    /// well conditioned (`p_r ≫ δ`), Newton quadratic.
    fn default() -> Self {
        Self {
            penalty: 1e-4,
            threshold: 1e-6,
            max_modes: 512,
        }
    }
}

/// Why the soft modes could not be found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ModeError {
    /// `K + δ I` could not be factorised.
    #[error("the shifted tangent K + δI could not be factorised")]
    Factorization,
    /// More soft modes than allowed.
    #[error("more than {max} soft modes (eigenvalues below δ = {threshold:.3e})")]
    TooMany {
        /// The limit.
        max: usize,
        /// The absolute threshold.
        threshold: f64,
    },
    /// The subspace iteration did not converge.
    #[error("the soft-mode eigen-solve did not converge in {sweeps} sweeps")]
    NotConverged {
        /// Sweeps made.
        sweeps: usize,
    },
    /// A parameter is out of range.
    #[error("mode penalty `{name}` = {value} is out of range (expected {why})")]
    Invalid {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
}

/// The soft modes of a tangent.
#[derive(Clone, Debug, PartialEq)]
pub struct SoftModes {
    /// Orthonormal columns `κ_l` (`n × m`).
    pub vectors: DMatrix<f64>,
    /// Their eigenvalues `λ_l < δ`, ascending.
    pub eigenvalues: Vec<f64>,
    /// The largest diagonal entry of `K` (what `δ`, `p_r` are relative to).
    pub scale: f64,
    /// The absolute threshold `δ`.
    pub threshold: f64,
    /// Subspace sweeps made.
    pub sweeps: usize,
    /// Linear solves made.
    pub solves: usize,
}

impl SoftModes {
    /// How many.
    pub fn len(&self) -> usize {
        self.eigenvalues.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.eigenvalues.is_empty()
    }
}

/// `y = K x` for the symmetric `K` whose lower triangle is `values` on the
/// pattern `(col_ptr, row_idx)`.
pub(super) fn symmetric_product(
    col_ptr: &[usize],
    row_idx: &[usize],
    values: &[f64],
    x: &[f64],
    y: &mut [f64],
) {
    y.iter_mut().for_each(|v| *v = 0.0);
    for c in 0..col_ptr.len() - 1 {
        for p in col_ptr[c]..col_ptr[c + 1] {
            let r = row_idx[p];
            y[r] += values[p] * x[c];
            if r != c {
                y[c] += values[p] * x[r];
            }
        }
    }
}

/// A deterministic pseudo-random start (SplitMix64).
fn start_block(n: usize, cols: usize, seed: u64) -> DMatrix<f64> {
    let mut s = seed;
    DMatrix::from_fn(n, cols, |_, _| {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    })
}

/// Guard vectors beyond the soft modes in the block (they speed up
/// convergence and certify the first eigenvalue above `δ`).
const GUARD: usize = 4;
/// The most subspace sweeps.
const MAX_SWEEPS: usize = 300;
/// Sweeps after which a block that has not converged grows.
const SLOW_SWEEPS: usize = 25;
/// Residual `‖K κ − λ κ‖` of a converged mode, relative to the scale.
const MODE_TOL: f64 = 1e-9;

/// The eigenpairs of the symmetric `K` (lower triangle `values` on
/// `pattern`, diagonal positions `diagonal`) with eigenvalue below
/// `threshold` times its largest diagonal entry — at most `max_modes`.
pub fn soft_modes(
    pattern: SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
    diagonal: &[usize],
    threshold: f64,
    max_modes: usize,
) -> Result<SoftModes, ModeError> {
    if !(threshold.is_finite() && threshold > 0.0 && threshold < 1.0) {
        return Err(ModeError::Invalid {
            name: "threshold",
            value: threshold,
            why: "in (0, 1)",
        });
    }
    let n = pattern.ncols();
    let (col_ptr, row_idx) = (pattern.col_ptr(), pattern.row_idx());
    let scale = diagonal
        .iter()
        .map(|&d| values[d].abs())
        .fold(0.0, f64::max);
    let delta = threshold * scale;
    let empty = |sweeps| SoftModes {
        vectors: DMatrix::zeros(n, 0),
        eigenvalues: Vec::new(),
        scale,
        threshold: delta,
        sweeps,
        solves: 0,
    };
    if n == 0 || scale == 0.0 {
        return Ok(empty(0));
    }
    let mut factor = SparseCholesky::new(pattern).map_err(|_| ModeError::Factorization)?;
    let mut shifted = values.to_vec();
    diagonal.iter().for_each(|&d| shifted[d] += delta);
    factor
        .factorize(&shifted, diagonal, false)
        .ok_or(ModeError::Factorization)?;
    let mut x = start_block(n, (8 + GUARD).min(n), 1);
    let (mut solves, mut column) = (0, vec![0.0; n]);
    let mut ky = DMatrix::<f64>::zeros(n, x.ncols());
    for sweep in 1..=MAX_SWEEPS {
        // y = (K + δI)⁻¹ x, orthonormalised
        for j in 0..x.ncols() {
            column.copy_from_slice(x.column(j).as_slice());
            factor.solve_in_place(&mut column);
            x.column_mut(j).copy_from_slice(&column);
        }
        solves += x.ncols();
        let y = x.clone().qr().q();
        // Rayleigh–Ritz with K
        ky.resize_mut(n, y.ncols(), 0.0);
        for j in 0..y.ncols() {
            symmetric_product(
                col_ptr,
                row_idx,
                values,
                y.column(j).as_slice(),
                &mut column,
            );
            ky.column_mut(j).copy_from_slice(&column);
        }
        let h = y.transpose() * &ky;
        let h = (&h + h.transpose()) * 0.5;
        let eigen = h.symmetric_eigen();
        let mut order: Vec<usize> = (0..eigen.eigenvalues.len()).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
        let theta: Vec<f64> = order.iter().map(|&k| eigen.eigenvalues[k]).collect();
        let rotation = DMatrix::from_fn(order.len(), order.len(), |r, c| {
            eigen.eigenvectors[(r, order[c])]
        });
        x = &y * &rotation;
        let kx = &ky * &rotation;
        let residual = |j: usize| (kx.column(j) - x.column(j) * theta[j]).norm();
        let soft = theta.iter().filter(|&&t| t < delta).count();
        // a slow sweep (eigenvalues clustered about δ): more guard vectors
        let slow = sweep % SLOW_SWEEPS == 0;
        if soft + GUARD > x.ncols() || slow {
            // the block may not hold every soft mode: grow it
            if soft > max_modes {
                return Err(ModeError::TooMany {
                    max: max_modes,
                    threshold: delta,
                });
            }
            let wanted = if slow {
                x.ncols() + 2 * GUARD
            } else {
                2 * x.ncols()
            };
            let grown = wanted.min(n).min(max_modes + 1 + 4 * GUARD);
            if grown > x.ncols() {
                let extra = start_block(n, grown - x.ncols(), sweep as u64 + 7);
                let mut wider = DMatrix::zeros(n, grown);
                wider.columns_mut(0, x.ncols()).copy_from(&x);
                wider
                    .columns_mut(x.ncols(), extra.ncols())
                    .copy_from(&extra);
                x = wider;
                continue;
            }
        }
        let converged = (0..soft).all(|j| residual(j) <= MODE_TOL * scale);
        // the first Ritz value above δ is certified: no eigenvalue within
        // its residual below δ
        let certified = soft == x.ncols()
            || theta[soft] - residual(soft) >= delta
            || residual(soft) <= MODE_TOL * scale;
        if converged && certified {
            return Ok(SoftModes {
                vectors: x.columns(0, soft).into_owned(),
                eigenvalues: theta[..soft].to_vec(),
                scale,
                threshold: delta,
                sweeps: sweep,
                solves,
            });
        }
    }
    Err(ModeError::NotConverged { sweeps: MAX_SWEEPS })
}

/// A problem with its soft modes penalised from `x₀` (see the module
/// docs): energy and residual gain the penalty, the sparse tangent stays
/// `K` (the penalty's `p_r V Vᵀ` is applied by [`PenalisedSolver`]).
pub struct Penalised<'a, P: ?Sized> {
    inner: &'a mut P,
    modes: &'a SoftModes,
    penalty: f64,
    x0: Vec<f64>,
    c: DVector<f64>,
}

impl<'a, P: Problem + ?Sized> Penalised<'a, P> {
    /// `inner` with `modes` penalised by `penalty` (relative to the
    /// modes' scale) from `x0`.
    pub fn new(inner: &'a mut P, modes: &'a SoftModes, penalty: f64, x0: &[f64]) -> Self {
        Self {
            inner,
            modes,
            penalty: penalty * modes.scale,
            x0: x0.to_vec(),
            c: DVector::zeros(modes.len()),
        }
    }

    /// `c = Vᵀ (x − x₀)`; returns the penalty energy.
    fn coordinates(&mut self, x: &[f64]) -> f64 {
        let d = DVector::from_iterator(x.len(), x.iter().zip(&self.x0).map(|(a, b)| a - b));
        self.c = self.modes.vectors.transpose() * d;
        0.5 * self.penalty * self.c.norm_squared()
    }

    fn add_force(&self, g: &mut [f64]) {
        let f = &self.modes.vectors * &self.c * self.penalty;
        g.iter_mut().zip(f.iter()).for_each(|(a, b)| *a += b);
    }

    /// The penalty's force `‖p_r V Vᵀ (x − x₀)‖` at `x`.
    pub fn force_at(&mut self, x: &[f64]) -> f64 {
        self.coordinates(x);
        self.penalty * self.c.norm()
    }
}

impl<P: Problem + ?Sized> Problem for Penalised<'_, P> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.inner.pattern()
    }

    fn diagonal(&self) -> &[usize] {
        self.inner.diagonal()
    }

    fn energy(&mut self, x: &[f64]) -> f64 {
        self.inner.energy(x) + self.coordinates(x)
    }

    fn residual(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let e = self.inner.residual(x, g) + self.coordinates(x);
        self.add_force(g);
        e
    }

    fn residual_tangent(&mut self, x: &[f64], g: &mut [f64], values: &mut [f64]) -> f64 {
        let e = self.inner.residual_tangent(x, g, values) + self.coordinates(x);
        self.add_force(g);
        e
    }

    fn force_scale(&self) -> Option<f64> {
        self.inner.force_scale()
    }

    fn load_scale(&self) -> Option<f64> {
        self.inner.load_scale()
    }

    fn units(&self) -> Option<&[usize]> {
        self.inner.units()
    }
}

/// Solves `(K + p_r V Vᵀ) δx = b` without forming it: `K + δI` factorised
/// by `inner`, conjugate gradients with the deflated preconditioner of the
/// module docs.
pub struct PenalisedSolver<'a, L> {
    inner: &'a mut L,
    modes: &'a SoftModes,
    penalty: f64,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    /// The shift `μ` the last factorisation needed (an indefinite `K`):
    /// CG then solves with `K + μI + p_r VVᵀ`, as the plain path does.
    shift: f64,
    /// CG iterations over all solves.
    pub cg_iterations: usize,
    /// Solves made.
    pub solves: usize,
    /// Solves that CG stopped at a direction of negative curvature.
    pub truncated: usize,
}

/// CG's relative residual tolerance.
const CG_TOL: f64 = 1e-13;
/// CG's iteration limit per solve.
const CG_MAX: usize = 200;

impl<'a, L: LinearSolver> PenalisedSolver<'a, L> {
    /// Around `inner` (analysed for `pattern`), with `modes` penalised by
    /// `penalty` (relative to their scale).
    pub fn new(
        inner: &'a mut L,
        pattern: SymbolicSparseColMatRef<'_, usize>,
        modes: &'a SoftModes,
        penalty: f64,
    ) -> Self {
        Self {
            inner,
            modes,
            penalty: penalty * modes.scale,
            col_ptr: pattern.col_ptr().to_vec(),
            row_idx: pattern.row_idx().to_vec(),
            values: Vec::new(),
            shift: 0.0,
            cg_iterations: 0,
            solves: 0,
            truncated: 0,
        }
    }

    fn apply(&self, x: &DVector<f64>) -> DVector<f64> {
        let mut y = vec![0.0; x.len()];
        symmetric_product(
            &self.col_ptr,
            &self.row_idx,
            &self.values,
            x.as_slice(),
            &mut y,
        );
        let v = &self.modes.vectors;
        DVector::from_vec(y) + x * self.shift + v * (v.transpose() * x) * self.penalty
    }

    fn precondition(&mut self, r: &DVector<f64>) -> DVector<f64> {
        let v = &self.modes.vectors;
        let c = v.transpose() * r;
        let mut perp = (r - v * &c).as_slice().to_vec();
        self.inner.solve_in_place(&mut perp);
        let perp = DVector::from_vec(perp);
        let perp = &perp - v * (v.transpose() * &perp);
        let along = DVector::from_iterator(
            c.len(),
            c.iter()
                .zip(&self.modes.eigenvalues)
                .map(|(ci, l)| ci / (l.max(0.0) + self.shift + self.penalty)),
        );
        perp + v * along
    }
}

impl<L: LinearSolver> LinearSolver for PenalisedSolver<'_, L> {
    fn fits(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> bool {
        self.inner.fits(pattern)
    }

    fn factorize(&mut self, values: &[f64], diagonal: &[usize], force_shift: bool) -> Option<f64> {
        self.values = values.to_vec();
        let mut shifted = values.to_vec();
        diagonal
            .iter()
            .for_each(|&d| shifted[d] += self.modes.threshold);
        let shift = self.inner.factorize(&shifted, diagonal, force_shift)?;
        self.shift = shift;
        Some(shift)
    }

    fn begin_solve(&mut self) {
        self.inner.begin_solve()
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        self.solves += 1;
        let rhs = DVector::from_column_slice(b);
        let target = CG_TOL * rhs.norm();
        let mut x = DVector::zeros(b.len());
        let mut r = rhs.clone();
        let mut z = self.precondition(&r);
        let mut d = z.clone();
        let mut rz = r.dot(&z);
        for k in 0..CG_MAX {
            let q = self.apply(&d);
            let curvature = d.dot(&q);
            if curvature <= 0.0 {
                // negative curvature: stop with a descent direction
                self.truncated += 1;
                if k == 0 {
                    x = z.clone();
                }
                break;
            }
            let alpha = rz / curvature;
            x += &d * alpha;
            r -= &q * alpha;
            self.cg_iterations += 1;
            if r.norm() <= target {
                break;
            }
            z = self.precondition(&r);
            let rz_next = r.dot(&z);
            d = &z + &d * (rz_next / rz);
            rz = rz_next;
        }
        b.copy_from_slice(x.as_slice());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::sparse::SymbolicSparseColMat;

    /// The free–free chain of `n` unit springs: `K` tridiagonal, singular
    /// with the constant vector its null space; eigenvalues
    /// `2 − 2 cos(kπ/n)`. Lower triangle, CSC.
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

    #[test]
    fn the_null_space_of_a_free_chain_is_found_and_penalised_exactly() {
        let n = 50;
        let (pattern, values, diagonal) = chain(n);
        // δ = 1e-3 × 2: below it only λ_0 = 0 (λ_1 = 3.9e-3)
        let modes = soft_modes(pattern.as_ref(), &values, &diagonal, 1e-3, 16).unwrap();
        assert_eq!(modes.len(), 1);
        assert!(
            modes.eigenvalues[0].abs() < 1e-12,
            "{:?}",
            modes.eigenvalues
        );
        let v = modes.vectors.column(0);
        let constant = 1.0 / (n as f64).sqrt();
        assert!(v.iter().all(|x| (x.abs() - constant).abs() < 1e-9), "{v}");
        // (K + p vvᵀ) x = b solved without forming it, against a dense solve
        let mut inner = SparseCholesky::new(pattern.as_ref()).unwrap();
        let mut solver = PenalisedSolver::new(&mut inner, pattern.as_ref(), &modes, 0.5);
        assert_eq!(solver.factorize(&values, &diagonal, false), Some(0.0));
        let b: Vec<f64> = (0..n).map(|i| ((i * 7) % 5) as f64 - 1.5).collect();
        let mut x = b.clone();
        solver.solve_in_place(&mut x);
        let p = 0.5 * modes.scale;
        let dense = DMatrix::from_fn(n, n, |r, c| {
            let k = if r == c {
                if r == 0 || r == n - 1 { 1.0 } else { 2.0 }
            } else if r.abs_diff(c) == 1 {
                -1.0
            } else {
                0.0
            };
            k + p * v[r] * v[c]
        });
        let exact = dense.lu().solve(&DVector::from_vec(b)).unwrap();
        let error = (DVector::from_vec(x) - &exact).norm() / exact.norm();
        assert!(error < 1e-10, "relative error {error:e}");
        assert!(
            solver.cg_iterations <= 20,
            "{} CG iterations",
            solver.cg_iterations
        );
    }
}
