//! Sparse Cholesky with the ordering and symbolic analysis done once per
//! pattern, the factor's storage reused by every numeric factorisation, and
//! a diagonal-shift fallback for tangents that are not positive definite.

use super::mixed::refined_solve;
use super::ordering::{SeparatorTree, nested_dissection_tree};
use super::{
    Factor, LinearOptions, LinearSolver, LinearStats, NESTED_DISSECTION_MIN, Ordering,
    PARALLEL_MIN, Precision, SUPERNODAL_MIN,
};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, Par, Side};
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
mod tests {
    use super::*;
    use crate::solver::linear::{PARALLEL_MIN_THREADS, Threads, nested_dissection};

    /// The lower pattern of a 5-point Laplacian on a `side × side` grid.
    fn grid(side: usize) -> SymbolicSparseColMat<usize> {
        let n = side * side;
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        for c in 0..n {
            row_idx.push(c);
            if c % side + 1 < side {
                row_idx.push(c + 1);
            }
            if c + side < n {
                row_idx.push(c + side);
            }
            col_ptr.push(row_idx.len());
        }
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx)
    }

    /// `4.5 I − adjacency` on `p`, and its diagonal positions.
    fn laplacian(p: &SymbolicSparseColMat<usize>) -> (Vec<f64>, Vec<usize>) {
        let values = (0..p.ncols())
            .flat_map(|c| {
                p.row_idx_of_col(c)
                    .map(move |r| if r == c { 4.5 } else { -1.0 })
            })
            .collect();
        (values, p.col_ptr()[..p.ncols()].to_vec())
    }

    /// The largest difference between the solutions of `K x = b` (`K` from
    /// `values`, `b_k = rhs(k)`) by two analyses `a`, `b` of its pattern.
    fn solution_difference(
        values: &[f64],
        diagonal: &[usize],
        a: &mut SparseCholesky,
        b: &mut SparseCholesky,
        rhs: fn(f64) -> f64,
    ) -> f64 {
        let solve = |c: &mut SparseCholesky| {
            let mut x: Vec<f64> = (0..diagonal.len()).map(|k| rhs(k as f64)).collect();
            c.factor(values, diagonal, false)
                .unwrap()
                .solve_in_place(&mut x);
            x
        };
        let (x, y) = (solve(a), solve(b));
        x.iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max)
    }

    /// The factorisation's threads: `Auto` is one thread in a pool of
    /// fewer than `PARALLEL_MIN_THREADS` and faer's threads from there (at
    /// and above `PARALLEL_MIN` unknowns); one thread and the pool solve
    /// alike to round-off.
    #[test]
    fn the_factorisation_runs_on_one_thread_or_the_pool_alike() {
        let (large, small) = (grid(150), grid(20));
        assert!(large.ncols() >= PARALLEL_MIN && small.ncols() < PARALLEL_MIN);
        let with = |p: &SymbolicSparseColMat<usize>, threads, pool: usize| {
            let options = LinearOptions {
                threads,
                ..LinearOptions::default()
            };
            rayon::ThreadPoolBuilder::new()
                .num_threads(pool)
                .build()
                .unwrap()
                .install(|| SparseCholesky::with_options(p.as_ref(), options).unwrap())
        };
        let threads = |c: &SparseCholesky| c.stats().threads;
        assert_eq!(threads(&with(&large, Threads::Auto, 2)), 1);
        let auto = with(&large, Threads::Auto, PARALLEL_MIN_THREADS);
        assert_eq!(threads(&auto), PARALLEL_MIN_THREADS);
        assert_eq!(threads(&with(&large, Threads::One, 8)), 1);
        assert_eq!(threads(&with(&small, Threads::Pool, 2)), 1);
        let (mut one, mut pool) = (
            with(&large, Threads::One, 2),
            with(&large, Threads::Pool, 2),
        );
        assert_eq!(threads(&pool), 2);
        // ‖x‖∞ ≈ 2 (the smallest eigenvalue of 4.5 I − adjacency is 0.5)
        let (values, diagonal) = laplacian(&large);
        let d = solution_difference(&values, &diagonal, &mut one, &mut pool, |k| {
            (k * 0.37).sin()
        });
        assert!(d < 1e-13, "{d:e}");
    }

    /// An indefinite matrix gets the smallest working decade of shift in a
    /// few attempts, fewer still when the previous factorisation of the
    /// solve needed one; a new solve forgets it; the factor solves the
    /// shifted system.
    #[test]
    fn the_shift_is_found_by_bisection_and_remembered_within_a_solve() {
        let p = grid(12);
        let (mut values, diagonal) = laplacian(&p);
        // −1.5 I − adjacency: eigenvalues in (−5.5, 2.5), max|K_ii| = 1.5;
        // 1.5e-8 · 10^k > 5.4 first at k = 9
        diagonal.iter().for_each(|&d| values[d] = -1.5);
        let mut c = SparseCholesky::new(p.as_ref()).unwrap();
        let attempts = |c: &SparseCholesky| c.stats().factorizations;
        let shift = c.factorize(&values, &diagonal, false).unwrap();
        assert!((shift / 15.0 - 1.0).abs() < 1e-12, "{shift}");
        // the unshifted try, at most 4 bisection steps and a redo (the
        // climb from k = 0 took 11)
        assert!(attempts(&c) <= 6, "{}", attempts(&c));
        let mut x = vec![1.0; p.ncols()];
        c.solve_in_place(&mut x);
        let mut r = vec![1.0; p.ncols()];
        crate::solver::linear::subtract_symmetric_product(p.as_ref(), &values, &x, &mut r);
        x.iter().zip(&mut r).for_each(|(xi, ri)| *ri -= shift * xi);
        assert!(r.iter().all(|ri| ri.abs() < 1e-12), "{r:?}");
        // the next iteration of the same solve: unshifted, 10⁻¹ μ', μ'
        let before = attempts(&c);
        assert_eq!(c.factorize(&values, &diagonal, false), Some(shift));
        assert_eq!(attempts(&c) - before, 3);
        // a new solve starts afresh
        c.begin_solve();
        let before = attempts(&c);
        assert_eq!(c.factorize(&values, &diagonal, false), Some(shift));
        assert!(attempts(&c) - before > 3);
    }

    /// A matrix known singular (a graph Laplacian: the constants in its
    /// null space), factorised with a forced shift: the floor
    /// `10⁻⁸ max|K_ii|`, found in one attempt (the bisection from the
    /// middle of the decades took 4).
    #[test]
    fn a_forced_shift_tries_the_floor_first() {
        let p = grid(12);
        let (mut values, diagonal) = laplacian(&p);
        // each diagonal the number of its unknown's neighbours
        let mut degree = vec![0.0; p.ncols()];
        for c in 0..p.ncols() {
            for r in p.row_idx_of_col(c).filter(|&r| r != c) {
                degree[r] += 1.0;
                degree[c] += 1.0;
            }
        }
        diagonal
            .iter()
            .zip(&degree)
            .for_each(|(&d, &k)| values[d] = k);
        let max = degree.iter().copied().fold(0.0, f64::max);
        let mut c = SparseCholesky::new(p.as_ref()).unwrap();
        let shift = c.factorize(&values, &diagonal, true).unwrap();
        assert_eq!(shift, 1e-8 * max);
        assert_eq!(c.stats().factorizations, 1);
    }

    /// A pattern that changed locally (one coupling added) inherits the
    /// ordering, fills about as much and solves as exactly; another size
    /// gets a fresh ordering.
    #[test]
    fn inherited_ordering_solves_and_falls_back() {
        let before = grid(30);
        let first = SparseCholesky::new(before.as_ref()).unwrap();
        // couple unknown 0 with unknown 2: a changed pattern, same size
        let mut col_ptr = before.col_ptr().to_vec();
        let mut rows = before.row_idx().to_vec();
        rows.insert(2, 2);
        col_ptr.iter_mut().skip(1).for_each(|c| *c += 1);
        let after = SymbolicSparseColMat::new_checked(900, 900, col_ptr, None, rows);
        let mut fresh = SparseCholesky::new(after.as_ref()).unwrap();
        let mut reused = SparseCholesky::with_ordering_of(after.as_ref(), &first).unwrap();
        assert!(reused.stats().inherited && !fresh.stats().inherited);
        let fill = reused.stats().factor_nnz as f64 / fresh.stats().factor_nnz as f64;
        assert!(fill < INHERITED_FILL_MAX, "fill ratio {fill}");
        let (values, diagonal) = laplacian(&after);
        let diff = solution_difference(&values, &diagonal, &mut fresh, &mut reused, f64::sin);
        assert!(diff < 1e-12, "{diff}");
        // another size: a fresh ordering
        let other = grid(20);
        let c = SparseCholesky::with_ordering_of(other.as_ref(), &first).unwrap();
        assert!(!c.stats().inherited);
    }

    /// A factor's storage handed from one analysis to the next is reused
    /// in place (its memory, not a copy) and solves as a fresh one; the
    /// analysis it was taken from, or given back to, factorises again.
    #[test]
    fn factor_storage_is_handed_on_and_back() {
        let big = grid(30);
        let (values, diagonal) = laplacian(&big);
        let mut first = SparseCholesky::new(big.as_ref()).unwrap();
        assert!(first.factor(&values, &diagonal, false).is_some());
        let storage = first.take_storage();
        let (address, capacity) = (storage.l64.as_ptr(), storage.l64.capacity());
        assert!(first.last().is_none(), "the taken factorisation is gone");
        // a smaller pattern fits in the storage handed on
        let small = grid(20);
        let state = first.ordering_state().unwrap();
        let mut second =
            SparseCholesky::with_ordering_in(small.as_ref(), first.options(), &state, storage)
                .unwrap();
        assert_eq!(second.l_values.as_ptr(), address, "the same memory");
        let (small_values, small_diagonal) = laplacian(&small);
        let mut fresh = SparseCholesky::new(small.as_ref()).unwrap();
        let diff = solution_difference(
            &small_values,
            &small_diagonal,
            &mut second,
            &mut fresh,
            f64::cos,
        );
        assert!(diff < 1e-12, "{diff}");
        // the analysis without storage allocates anew; given it back, reuses it
        let mut again = SparseCholesky::new(big.as_ref()).unwrap();
        let diff = solution_difference(&values, &diagonal, &mut first, &mut again, f64::sin);
        assert!(diff < 1e-12, "{diff}");
        first.give_storage(second.take_storage());
        let mut again = SparseCholesky::new(big.as_ref()).unwrap();
        let diff = solution_difference(&values, &diagonal, &mut first, &mut again, f64::sin);
        assert!(diff < 1e-12, "{diff}");
        assert_eq!(first.l_values.as_ptr(), address, "the memory given back");
        assert_eq!(first.l_values.capacity(), capacity);
    }

    /// The lower pattern of a triangulated `side × side` grid: each square
    /// split by one diagonal, chosen by a hash of the square and `seed`
    /// for the squares `flip` selects (the others: the `\` diagonal).
    fn triangulated(side: usize, flip: impl Fn(usize) -> bool) -> SymbolicSparseColMat<usize> {
        let n = side * side;
        let mut cols: Vec<Vec<usize>> = (0..n).map(|c| vec![c]).collect();
        for c in 0..n {
            let (i, j) = (c % side, c / side);
            if i + 1 < side {
                cols[c].push(c + 1);
            }
            if j + 1 < side {
                cols[c].push(c + side);
            }
            if i + 1 < side && j + 1 < side {
                if flip(c) {
                    cols[c + 1].push(c + side);
                } else {
                    cols[c].push(c + side + 1);
                }
            }
        }
        let mut col_ptr = vec![0];
        let mut row_idx = Vec::new();
        for mut rows in cols {
            rows.sort_unstable();
            row_idx.extend(rows);
            col_ptr.push(row_idx.len());
        }
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx)
    }

    /// A remodelled pattern (5 % of a triangulated grid's diagonals
    /// flipped) inherits a nested dissection repaired along its tree: its
    /// factor fills about as little as a fresh ordering's, less than the
    /// ordering inherited whole, and solves as exactly.
    #[test]
    fn a_repaired_dissection_fills_as_a_fresh_one() {
        let side = 120;
        let nd = LinearOptions {
            ordering: Ordering::NestedDissection,
            ..LinearOptions::default()
        };
        let hash = |c: usize| (c.wrapping_mul(2654435761) >> 7) % 100;
        let before = triangulated(side, |c| hash(c) < 50);
        let after = triangulated(side, |c| (hash(c) < 50) != (hash(c + 17) < 5));
        let first = SparseCholesky::with_options(before.as_ref(), nd).unwrap();
        let state = first.ordering_state().unwrap();
        assert!(state.tree.is_some());
        let mut fresh = SparseCholesky::with_options(after.as_ref(), nd).unwrap();
        let mut repaired = SparseCholesky::with_ordering(after.as_ref(), nd, &state).unwrap();
        let whole = OrderingState {
            tree: None,
            ..state.clone()
        };
        let whole = SparseCholesky::analyse(
            after.as_ref(),
            nd,
            whole.inherited_by(side * side),
            FactorStorage::default(),
        )
        .unwrap();
        let fill = |c: &SparseCholesky| c.stats().factor_nnz as f64;
        let (f, r, w) = (fill(&fresh), fill(&repaired), fill(&whole));
        // measured: 713 998, 724 440 (1.015×), 955 685 (1.34×: past the
        // guard, so the run would have analysed the pattern twice)
        assert!(repaired.stats().inherited);
        assert!(r < 1.03 * f, "repaired {r} against fresh {f}");
        assert!(
            w > INHERITED_FILL_MAX * f,
            "inherited whole {w} against fresh {f}"
        );
        // the old tree is crossed by the flips, the repaired one is not;
        // an unchanged pattern keeps its ordering
        let tree = state.tree.as_ref().unwrap();
        let new_tree = repaired.ordering_state().unwrap().tree.unwrap();
        // (38 of the ≈ 43 000 couplings cross: a third more fill)
        assert!(tree.crossings(after.as_ref()) > 10);
        assert_eq!(new_tree.crossings(after.as_ref()), 0);
        let inv = state.inherited_by(side * side).unwrap().inv;
        let (same, fwd, _, moved) = tree.repaired(before.as_ref(), &inv).unwrap();
        assert_eq!((&same, &fwd, moved), (tree, &state.fwd, 0));
        // 6.5 I − adjacency (degrees up to 6): positive definite
        let (mut values, diagonal) = laplacian(&after);
        diagonal.iter().for_each(|&d| values[d] = 6.5);
        let diff = solution_difference(&values, &diagonal, &mut fresh, &mut repaired, f64::cos);
        assert!(diff < 1e-12, "{diff}");
    }

    #[test]
    fn nested_dissection_is_a_permutation_and_every_ordering_solves() {
        let p = grid(40);
        let (fwd, inv) = nested_dissection(p.as_ref());
        let mut seen = vec![false; fwd.len()];
        for (new, &old) in fwd.iter().enumerate() {
            assert!(!seen[old]);
            seen[old] = true;
            assert_eq!(inv[old], new);
        }
        // K = 4.5 I − adjacency: positive definite
        let values: Vec<f64> = (0..p.ncols())
            .flat_map(|c| {
                p.row_idx_of_col(c)
                    .map(move |r| if r == c { 4.5 } else { -1.0 })
            })
            .collect();
        let diagonal: Vec<usize> = p.col_ptr()[..p.ncols()].to_vec();
        let mut solutions = Vec::new();
        for ordering in [Ordering::Amd, Ordering::NestedDissection] {
            for (factor, precision) in [
                (Factor::Simplicial, Precision::Double),
                (Factor::Supernodal, Precision::Double),
                (Factor::Supernodal, Precision::Mixed),
            ] {
                let options = LinearOptions {
                    ordering,
                    factor,
                    precision,
                    ..LinearOptions::default()
                };
                let mut chol = SparseCholesky::with_options(p.as_ref(), options).unwrap();
                let f = chol.factor(&values, &diagonal, false).unwrap();
                assert_eq!(f.shift, 0.0);
                let mut x: Vec<f64> = (0..p.ncols()).map(|i| (i % 7) as f64).collect();
                f.solve_in_place(&mut x);
                solutions.push(x);
                let s = chol.stats();
                assert_eq!((s.factorizations, s.solves), (1, 1));
            }
        }
        for x in &solutions[1..] {
            let d = x
                .iter()
                .zip(&solutions[0])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(d < 1e-10, "{d}");
        }
    }
}
