//! Sparse Cholesky with the ordering and symbolic analysis done once per
//! pattern, the factor's storage reused by every numeric factorisation, and
//! a diagonal-shift fallback for tangents that are not positive definite.

use super::mixed::{refined_solve, solve_with};
use super::ordering::{SeparatorTree, nested_dissection_tree};
use super::{
    Factor, LinearOptions, LinearSolver, LinearStats, NESTED_DISSECTION_MIN, Ordering,
    PARALLEL_MIN, Precision, SUPERNODAL_MIN,
};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Par, Side};
use std::cell::Cell;
use std::time::Instant;

/// The decades of diagonal shift tried, `10⁻⁸ … 10⁴ · max|K_ii|`.
const SHIFT_DECADES: usize = 13;
/// A sparse `LLᵀ` solver for one pattern: the fill-reducing ordering and
/// symbolic factorisation are computed once in [`SparseCholesky::new`] and
/// reused by every numeric factorisation, which also reuses the factor's
/// storage and its workspace.
pub struct SparseCholesky {
    pub(super) pattern: SymbolicSparseColMat<usize>,
    pub(super) symbolic: SymbolicCholesky<usize>,
    pub(super) l_values: Vec<f64>,
    workspace: MemBuffer,
    pub(super) par: Par,
    shifted: Vec<f64>,
    pub(super) stats: Cell<LinearStats>,
    precision: Precision,
    /// Mixed precision: the `f32` factor, the `f32` matrix, and the `f64`
    /// matrix that was factorised (for the refinement's residuals).
    l32: Vec<f32>,
    a32: Vec<f32>,
    a64: Vec<f64>,
    /// The options it was analysed with.
    options: LinearOptions,
    /// `nnz(L)` of the last analysis that computed its own ordering (an
    /// inherited ordering is dropped when its fill grows past
    /// [`INHERITED_FILL_MAX`] times this).
    fresh_factor_nnz: usize,
    /// The nested dissection's tree of pieces (`None`: another ordering),
    /// by which a later analysis repairs the ordering it inherits.
    tree: Option<SeparatorTree>,
    /// The shift of the last successful factorisation (`None`: none yet,
    /// or the last one failed).
    last_shift: Option<f64>,
    /// The shift the last factorisation needed, if it needed one, until
    /// [`LinearSolver::begin_solve`] forgets it.
    remembered_shift: Option<f64>,
}

/// The storage of a factor, handed from an analysis that is done with it
/// to the next ([`SparseCholesky::take_storage`],
/// [`SparseCholesky::with_ordering_in`]): at 10⁵ cells a factor holds
/// half a gigabyte, whose first touch in fresh memory — a page fault per
/// 4 KiB — costs more than its numeric factorisation's share of a
/// remodelled step. Only its capacity is reused: the analysis sizes it.
#[derive(Default)]
pub struct FactorStorage {
    l64: Vec<f64>,
    l32: Vec<f32>,
}

/// An ordering inherited by [`SparseCholesky::with_ordering_of`] is
/// recomputed once its factor holds this many times the entries of the
/// last freshly ordered one.
pub const INHERITED_FILL_MAX: f64 = 1.2;

/// An ordering handed from one analysis to the next.
/// The fill-reducing ordering of an analysis: what a later analysis of a
/// locally changed pattern inherits ([`SparseCholesky::with_ordering`]) and
/// what a checkpoint saves ([`SparseCholesky::restored`]).
#[derive(Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "simulator", derive(serde::Serialize, serde::Deserialize))]
pub struct OrderingState {
    /// The permutation (new index → old index).
    pub fwd: Vec<usize>,
    /// `nnz(L)` of the fresh ordering it descends from.
    pub fresh_factor_nnz: usize,
    /// Whether the analysis had inherited it.
    pub inherited: bool,
    /// The nested dissection's tree of pieces, if the ordering is one:
    /// a later analysis repairs the inherited ordering where the pattern's
    /// new couplings cross its separators ([`SeparatorTree::repaired`]).
    #[cfg_attr(feature = "simulator", serde(default))]
    pub tree: Option<SeparatorTree>,
}

impl OrderingState {
    /// What an analysis of `n` unknowns inherits (`None`: another size, or
    /// not a permutation of `0..n`).
    fn inherited_by(&self, n: usize) -> Option<Inherited> {
        if self.fwd.len() != n {
            return None;
        }
        let mut inv = vec![usize::MAX; n];
        for (new, &old) in self.fwd.iter().enumerate() {
            if old >= n || inv[old] != usize::MAX {
                return None;
            }
            inv[old] = new;
        }
        Some(Inherited {
            fwd: self.fwd.clone(),
            inv,
            fresh_factor_nnz: self.fresh_factor_nnz,
            tree: self.tree.clone(),
        })
    }
}

struct Inherited {
    fwd: Vec<usize>,
    inv: Vec<usize>,
    /// The fill of the fresh ordering it descends from.
    fresh_factor_nnz: usize,
    tree: Option<SeparatorTree>,
}

impl Inherited {
    /// The ordering repaired for `pattern` where its tree says how
    /// ([`SeparatorTree::repaired`]); as it was otherwise.
    fn repaired_for(self, pattern: SymbolicSparseColMatRef<'_, usize>) -> Self {
        match self
            .tree
            .as_ref()
            .and_then(|t| t.repaired(pattern, &self.inv))
        {
            Some((tree, fwd, inv, _)) => Self {
                fwd,
                inv,
                tree: Some(tree),
                ..self
            },
            None => self,
        }
    }
}

/// A numeric factorisation, ready to solve.
pub struct Factorization<'a> {
    symbolic: &'a SymbolicCholesky<usize>,
    values: &'a [f64],
    /// Mixed precision: the `f32` factor and the `f64` matrix.
    mixed: Option<(&'a [f32], SymbolicSparseColMatRef<'a, usize>, &'a [f64])>,
    par: Par,
    stats: &'a Cell<LinearStats>,
    /// The diagonal shift `μ` that made the matrix positive definite
    /// (0 when none was needed): the factorisation is of `K + μ I`.
    pub shift: f64,
}

impl Factorization<'_> {
    /// Solves `(K + μ I) x = b` in place.
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let t = Instant::now();
        let refinements = match self.mixed {
            None => {
                solve_with(self.symbolic, self.values, b, self.par);
                0
            }
            Some((l32, pattern, a)) => refined_solve(self.symbolic, l32, pattern, a, b, self.par),
        };
        let mut s = self.stats.get();
        s.solves += 1;
        s.refinements += refinements;
        s.solve_seconds += t.elapsed().as_secs_f64();
        self.stats.set(s);
    }
}

impl SparseCholesky {
    /// Analyses `pattern` (lower triangle) with the default options. Fails
    /// only if faer cannot allocate its symbolic structure.
    pub fn new(
        pattern: SymbolicSparseColMatRef<'_, usize>,
    ) -> Result<Self, faer::sparse::FaerError> {
        Self::with_options(pattern, LinearOptions::default())
    }

    /// Analyses `pattern` (lower triangle) as `options` say.
    pub fn with_options(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: LinearOptions,
    ) -> Result<Self, faer::sparse::FaerError> {
        Self::with_options_in(pattern, options, FactorStorage::default())
    }

    /// [`SparseCholesky::with_options`], its factor in `storage` (taken
    /// from an analysis done with it: [`SparseCholesky::take_storage`]).
    pub fn with_options_in(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: LinearOptions,
        storage: FactorStorage,
    ) -> Result<Self, faer::sparse::FaerError> {
        Self::analyse(pattern, options, None, storage)
    }

    /// Analyses `pattern` with `previous`'s options and, when it has as
    /// many unknowns, its fill-reducing ordering — for a pattern that
    /// changed only locally (a remodelled topology over the same DOFs),
    /// where computing an ordering costs more than the symbolic analysis
    /// itself. A nested dissection is first repaired where new couplings
    /// cross its separators ([`SeparatorTree::repaired`]). The inherited
    /// ordering is dropped for a fresh one when the factor grows past
    /// [`INHERITED_FILL_MAX`] times the fill of the last fresh ordering
    /// ([`LinearStats::inherited`] says which was used).
    pub fn with_ordering_of(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        previous: &SparseCholesky,
    ) -> Result<Self, faer::sparse::FaerError> {
        Self::with_ordering_of_in(pattern, previous, FactorStorage::default())
    }

    /// [`SparseCholesky::with_ordering_of`], its factor in `storage`
    /// (taken from an analysis done with it:
    /// [`SparseCholesky::take_storage`]).
    pub fn with_ordering_of_in(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        previous: &SparseCholesky,
        storage: FactorStorage,
    ) -> Result<Self, faer::sparse::FaerError> {
        match previous.ordering_state() {
            Some(state) => Self::with_ordering_in(pattern, previous.options, &state, storage),
            None => Self::analyse(pattern, previous.options, None, storage),
        }
    }

    /// [`SparseCholesky::with_ordering_of`] from a saved
    /// [`OrderingState`] of the previous analysis, with `options`.
    pub fn with_ordering(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: LinearOptions,
        previous: &OrderingState,
    ) -> Result<Self, faer::sparse::FaerError> {
        Self::with_ordering_in(pattern, options, previous, FactorStorage::default())
    }

    /// [`SparseCholesky::with_ordering`], its factor in `storage` (taken
    /// from an analysis done with it: [`SparseCholesky::take_storage`]).
    pub fn with_ordering_in(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: LinearOptions,
        previous: &OrderingState,
        storage: FactorStorage,
    ) -> Result<Self, faer::sparse::FaerError> {
        let Some(inherited) = previous.inherited_by(pattern.ncols()) else {
            return Self::analyse(pattern, options, None, storage);
        };
        let fresh = inherited.fresh_factor_nnz;
        let t = Instant::now();
        let repaired = inherited.repaired_for(pattern);
        let repair_seconds = t.elapsed().as_secs_f64();
        let reused = Self::analyse(pattern, options, Some(repaired), storage)?;
        // the repair is this analysis's ordering work
        let mut stats = reused.stats.get();
        stats.ordering_seconds += repair_seconds;
        reused.stats.set(stats);
        if reused.symbolic.len_val() as f64 > INHERITED_FILL_MAX * fresh as f64 {
            let mut reused = reused;
            return Self::analyse(pattern, options, None, reused.take_storage());
        }
        Ok(reused)
    }

    /// This analysis's ordering, as a later one would inherit it and as a
    /// checkpoint saves it (`None`: faer kept no permutation).
    pub fn ordering_state(&self) -> Option<OrderingState> {
        let (fwd, _) = self.symbolic.perm()?.arrays();
        Some(OrderingState {
            fwd: fwd.to_vec(),
            fresh_factor_nnz: self.fresh_factor_nnz,
            inherited: self.stats.get().inherited,
            tree: self.tree.clone(),
        })
    }

    /// The analysis of `pattern` exactly as the one `state` was saved from
    /// (same pattern and `options`): its ordering again if it had inherited
    /// one, a fresh analysis — the same, by determinism — if not. A
    /// restarted run factorises bit for bit as the run did.
    pub fn restored(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: LinearOptions,
        state: &OrderingState,
    ) -> Result<Self, faer::sparse::FaerError> {
        let inherited = state
            .inherited
            .then(|| state.inherited_by(pattern.ncols()))
            .flatten();
        Self::analyse(pattern, options, inherited, FactorStorage::default())
    }

    /// Hands its factor's storage to the next analysis
    /// ([`SparseCholesky::with_ordering_in`]) — for a solver done with (a
    /// remodelled system's, a map's). Its last factorisation is gone; a
    /// later one allocates the storage anew.
    pub fn take_storage(&mut self) -> FactorStorage {
        self.last_shift = None;
        FactorStorage {
            l64: std::mem::take(&mut self.l_values),
            l32: std::mem::take(&mut self.l32),
        }
    }

    /// Takes `storage` for its factor (what [`SparseCholesky::take_storage`]
    /// gave, or another's): its next factorisation sizes and fills it.
    pub fn give_storage(&mut self, storage: FactorStorage) {
        self.last_shift = None;
        let FactorStorage { mut l64, mut l32 } = storage;
        l64.clear();
        l32.clear();
        (self.l_values, self.l32) = (l64, l32);
    }

    /// The options it was analysed with.
    pub fn options(&self) -> LinearOptions {
        self.options
    }

    /// The analysis, with an inherited ordering if given.
    fn analyse(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: LinearOptions,
        inherited: Option<Inherited>,
        storage: FactorStorage,
    ) -> Result<Self, faer::sparse::FaerError> {
        let n = pattern.ncols();
        let ordering = match options.ordering {
            Ordering::Auto if n >= NESTED_DISSECTION_MIN => Ordering::NestedDissection,
            Ordering::Auto => Ordering::Amd,
            o => o,
        };
        let t = Instant::now();
        let (perm, fresh, tree) = match inherited {
            Some(i) => (Some((i.fwd, i.inv)), Some(i.fresh_factor_nnz), i.tree),
            None if ordering == Ordering::NestedDissection => {
                let (fwd, inv, tree) = nested_dissection_tree(pattern);
                (Some((fwd, inv)), None, Some(tree))
            }
            None => (None, None, None),
        };
        let ordering_seconds = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let ord = match (&perm, ordering) {
            (Some((fwd, inv)), _) => SymmetricOrdering::Custom(PermRef::new_checked(fwd, inv, n)),
            _ => SymmetricOrdering::Amd,
        };
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: match options.factor {
                Factor::Auto if n >= SUPERNODAL_MIN => SupernodalThreshold::FORCE_SUPERNODAL,
                Factor::Auto => SupernodalThreshold::AUTO,
                Factor::Simplicial => SupernodalThreshold::FORCE_SIMPLICIAL,
                Factor::Supernodal => SupernodalThreshold::FORCE_SUPERNODAL,
            },
            ..Default::default()
        };
        let symbolic = factorize_symbolic_cholesky(pattern, Side::Lower, ord, params)?;
        let elapsed = t.elapsed().as_secs_f64();
        // faer's AMD runs inside the symbolic factorisation: not separable.
        let (ordering_seconds, symbolic_seconds) = (ordering_seconds, elapsed);
        // Threads pay only on large dense blocks; on a small pattern their
        // dispatch costs more than the factorisation, and on 2 cores their
        // synchronisation more than the second core gives.
        let par = if options.threads.pool() && n >= PARALLEL_MIN {
            faer::get_global_parallelism()
        } else {
            Par::Seq
        };
        fn oom<E>(_: E) -> faer::sparse::FaerError {
            faer::sparse::FaerError::OutOfMemory
        }
        let mixed = options.precision == Precision::Mixed;
        let workspace = MemBuffer::try_new(if mixed {
            symbolic.factorize_numeric_llt_scratch::<f32>(par, Default::default())
        } else {
            symbolic.factorize_numeric_llt_scratch::<f64>(par, Default::default())
        })
        .map_err(oom)?;
        // the storage handed over, when large enough, is already in memory
        let FactorStorage {
            l64: mut l_values,
            mut l32,
        } = storage;
        l_values.clear();
        l32.clear();
        if mixed {
            l32.try_reserve_exact(symbolic.len_val()).map_err(oom)?;
            l32.resize(symbolic.len_val(), 0.0);
            l_values = Vec::new();
        } else {
            l_values
                .try_reserve_exact(symbolic.len_val())
                .map_err(oom)?;
            l_values.resize(symbolic.len_val(), 0.0);
            l32 = Vec::new();
        }
        let stats = LinearStats {
            n,
            nnz: pattern.row_idx().len(),
            factor_nnz: symbolic.len_val(),
            supernodal: matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)),
            threads: par.degree(),
            ordering,
            inherited: fresh.is_some(),
            ordering_seconds,
            symbolic_seconds,
            ..LinearStats::default()
        };
        Ok(Self {
            pattern: pattern.to_owned()?,
            symbolic,
            l_values,
            workspace,
            par,
            shifted: Vec::new(),
            stats: Cell::new(stats),
            precision: options.precision,
            l32,
            a32: Vec::new(),
            a64: Vec::new(),
            options,
            fresh_factor_nnz: fresh.unwrap_or(stats.factor_nnz),
            tree,
            last_shift: None,
            remembered_shift: None,
        })
    }

    /// Whether this solver was analysed for `pattern`.
    pub fn fits(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> bool {
        self.pattern.col_ptr() == pattern.col_ptr() && self.pattern.row_idx() == pattern.row_idx()
    }

    /// The pattern it was analysed for (lower triangle).
    pub fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.pattern.as_ref()
    }

    /// Timings and sizes so far.
    pub fn stats(&self) -> LinearStats {
        self.stats.get()
    }

    /// Factorises `K` (its lower-triangle `values`). If `K` is not positive
    /// definite (or `force_shift`), factorises `K + μ I` instead with
    /// `μ = 10⁻⁸ · 10^k · max|K_ii|` for the smallest `k` in `0..=12` that
    /// works (the Levenberg–Marquardt fallback: a descent direction for the
    /// line search, Newton's direction as `μ → 0`), found by bisection over
    /// `k` — about 4 attempts where climbing from `k = 0` took up to 13,
    /// each costing up to a factorisation. When the previous factorisation
    /// of the same solve ([`LinearSolver::begin_solve`]) needed a shift
    /// `μ'`, `μ'/10` and `μ'` are tried first (consecutive Newton tangents
    /// need shifts of one order); otherwise, with `force_shift` (a matrix
    /// known singular, not indefinite), `k = 0` is. Returns `None` — a
    /// singular tangent — if the diagonal is zero or not finite, or no
    /// shift up to `10⁴ max|K_ii|` works.
    pub fn factor(
        &mut self,
        values: &[f64],
        diagonal: &[usize],
        force_shift: bool,
    ) -> Option<Factorization<'_>> {
        // the shift the previous factorisation of this solve needed, if any
        let remembered = self.remembered_shift.take();
        self.last_shift = None;
        if !force_shift && self.try_factor(values) {
            self.last_shift = Some(0.0);
            return Some(self.factorization(0.0));
        }
        let scale = diagonal
            .iter()
            .map(|&p| values[p].abs())
            .fold(0.0f64, f64::max);
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        // the shifts tried: μ_k = 10⁻⁸ · 10^k · max|K_ii|, k = 0..=12; the
        // smallest that works is found by bisection (K + μI is positive
        // definite for every μ above the smallest), from a decade below the
        // remembered shift when there is one (consecutive Newton tangents
        // need shifts of one order)
        let floor = 1e-8 * scale;
        let mu = |k: usize| floor * 10f64.powi(k as i32);
        let mut shifted = std::mem::take(&mut self.shifted);
        let mut found = None;
        // every k below `lo` fails; `hi`: the smallest k known to work
        let (mut lo, mut hi) = (0usize, SHIFT_DECADES);
        if let Some(m) = remembered {
            let h = ((m / floor).log10().round().max(0.0) as usize).min(SHIFT_DECADES - 1);
            for k in [h.saturating_sub(1), h] {
                if k >= lo && self.try_shift(values, diagonal, mu(k), &mut shifted) {
                    found = Some(k);
                    break;
                }
                lo = k + 1;
            }
        }
        // asked for a shift (a singular, not an indefinite, matrix: a Gram
        // matrix's rigid motions, a step that came out non-finite), the
        // floor is the likely one: tried first
        if found.is_none() && force_shift && remembered.is_none() {
            if self.try_shift(values, diagonal, mu(0), &mut shifted) {
                found = Some(0);
            }
            lo = 1;
        }
        if found.is_none() {
            let mut last = None;
            while lo < hi {
                let mid = (lo + hi) / 2;
                let ok = self.try_shift(values, diagonal, mu(mid), &mut shifted);
                last = Some(ok);
                if ok {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            if hi < SHIFT_DECADES {
                // the factor held is the last attempt's: redo the smallest
                // working shift if that attempt failed
                if last == Some(false) {
                    self.try_shift(values, diagonal, mu(hi), &mut shifted);
                }
                found = Some(hi);
            }
        }
        let found = found.map(mu);
        self.shifted = shifted;
        self.last_shift = found;
        self.remembered_shift = found;
        found.map(|mu| self.factorization(mu))
    }

    /// Factorises `K + μ I` (`shifted` the work space); whether it is
    /// positive definite.
    fn try_shift(
        &mut self,
        values: &[f64],
        diagonal: &[usize],
        mu: f64,
        shifted: &mut Vec<f64>,
    ) -> bool {
        shifted.clear();
        shifted.extend_from_slice(values);
        for &p in diagonal {
            shifted[p] += mu;
        }
        self.try_factor(shifted)
    }

    /// The last successful factorisation, if the last attempt succeeded.
    pub fn last(&self) -> Option<Factorization<'_>> {
        self.last_shift.map(|mu| self.factorization(mu))
    }

    fn factorization(&self, shift: f64) -> Factorization<'_> {
        Factorization {
            symbolic: &self.symbolic,
            values: &self.l_values,
            mixed: (self.precision == Precision::Mixed).then(|| {
                (
                    self.l32.as_slice(),
                    self.pattern.as_ref(),
                    self.a64.as_slice(),
                )
            }),
            par: self.par,
            stats: &self.stats,
            shift,
        }
    }

    /// The numeric factorisation into the reused storage; `false` if the
    /// matrix is not numerically positive definite.
    fn try_factor(&mut self, values: &[f64]) -> bool {
        let t = Instant::now();
        // storage handed on ([`SparseCholesky::take_storage`]): allocated
        // anew (a no-op for storage of the factor's size)
        let len = self.symbolic.len_val();
        let ok = if self.precision == Precision::Mixed {
            self.l32.resize(len, 0.0);
            self.a64.clear();
            self.a64.extend_from_slice(values);
            self.a32.clear();
            self.a32.extend(values.iter().map(|&v| v as f32));
            let mat = SparseColMatRef::new(self.pattern.as_ref(), self.a32.as_slice());
            numeric_llt(
                &self.symbolic,
                &mut self.l32,
                mat,
                self.par,
                &mut self.workspace,
            )
        } else {
            self.l_values.resize(len, 0.0);
            let mat = SparseColMatRef::new(self.pattern.as_ref(), values);
            numeric_llt(
                &self.symbolic,
                &mut self.l_values,
                mat,
                self.par,
                &mut self.workspace,
            )
        };
        let mut s = self.stats.get();
        s.factorizations += 1;
        s.factor_seconds += t.elapsed().as_secs_f64();
        self.stats.set(s);
        ok
    }
}

/// The numeric `LLᵀ` of `mat` into `l` (storage and workspace reused);
/// `false` if `mat` is not numerically positive definite.
fn numeric_llt<T: faer::traits::ComplexField>(
    symbolic: &SymbolicCholesky<usize>,
    l: &mut [T],
    mat: SparseColMatRef<'_, usize, T>,
    par: Par,
    workspace: &mut MemBuffer,
) -> bool {
    symbolic
        .factorize_numeric_llt::<T>(
            l,
            mat,
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(workspace),
            Default::default(),
        )
        .is_ok()
}

impl LinearSolver for SparseCholesky {
    fn fits(&self, pattern: SymbolicSparseColMatRef<'_, usize>) -> bool {
        SparseCholesky::fits(self, pattern)
    }

    fn factorize(&mut self, values: &[f64], diagonal: &[usize], force_shift: bool) -> Option<f64> {
        self.factor(values, diagonal, force_shift).map(|f| f.shift)
    }

    fn factorize_definite(&mut self, values: &[f64], _diagonal: &[usize]) -> bool {
        self.last_shift = None;
        let definite = self.try_factor(values);
        if definite {
            self.last_shift = Some(0.0);
        }
        definite
    }

    fn begin_solve(&mut self) {
        self.remembered_shift = None;
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        self.last()
            .expect("solve_in_place before a successful factorisation")
            .solve_in_place(b);
    }
}

#[cfg(test)]
mod tests;
