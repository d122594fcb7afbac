//! Sparse Cholesky with the ordering and symbolic analysis done once per
//! pattern, the factor's storage reused by every numeric factorisation, and
//! a diagonal-shift fallback for tangents that are not positive definite.
//!
//! The fill-reducing ordering is faer's approximate minimum degree (AMD) on
//! small patterns and a graph nested dissection ([`nested_dissection`]) on
//! large ones, where it cuts the factor's fill and flops (see
//! `monolayer bench`, scaling section). Timings of every stage are kept in
//! [`LinearStats`].

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
    factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, Par, Side};
use std::cell::Cell;
use std::time::Instant;

/// Below this many unknowns [`Ordering::Auto`] uses AMD, above it nested
/// dissection.
pub const NESTED_DISSECTION_MIN: usize = 20_000;

/// From this many unknowns [`Factor::Auto`] is supernodal.
pub const SUPERNODAL_MIN: usize = 100;

/// Below this many unknowns factorisation and solves run on one thread.
pub const PARALLEL_MIN: usize = 20_000;

/// The fill-reducing ordering of the factorisation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Ordering {
    /// AMD below [`NESTED_DISSECTION_MIN`] unknowns, nested dissection above.
    #[default]
    Auto,
    /// faer's approximate minimum degree.
    Amd,
    /// Graph nested dissection ([`nested_dissection`]), leaves by AMD.
    NestedDissection,
}

/// Simplicial (column by column) or supernodal (dense blocks) factor.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Factor {
    /// Supernodal from [`SUPERNODAL_MIN`] unknowns, else faer's choice.
    /// (faer's own heuristic picks simplicial on the hybrid tangent up to
    /// a few thousand unknowns, where supernodal is 2–3× faster.)
    #[default]
    Auto,
    /// Always simplicial.
    Simplicial,
    /// Always supernodal.
    Supernodal,
}

/// How [`SparseCholesky`] analyses a pattern.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinearOptions {
    /// The fill-reducing ordering.
    pub ordering: Ordering,
    /// Simplicial or supernodal factor.
    pub factor: Factor,
    /// The factor's arithmetic.
    pub precision: Precision,
}

/// The arithmetic of the factorisation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Precision {
    /// Factor and solve in `f64`.
    #[default]
    Double,
    /// Factor in `f32` (half the memory traffic and twice the SIMD width of
    /// the dense kernels), solve by iterative refinement in `f64` against
    /// the `f64` matrix: as accurate as [`Precision::Double`] while
    /// `cond(K) · 6e-8 ≪ 1`, each refinement step costing one more `f32`
    /// solve and one matrix product. For comparison in `monolayer bench`.
    Mixed,
}

/// Mixed precision: refinement stops when `‖b − K x‖ ≤ REFINE_TOL ‖b‖`…
const REFINE_TOL: f64 = 1e-13;
/// … or after this many steps.
const REFINE_MAX: usize = 8;

/// What the solver did and how long it took (s), accumulated.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LinearStats {
    /// Unknowns.
    pub n: usize,
    /// Stored entries of the matrix (lower triangle).
    pub nnz: usize,
    /// Stored entries of the factor `L`.
    pub factor_nnz: usize,
    /// Whether the factor is supernodal.
    pub supernodal: bool,
    /// Which ordering was used (never `Auto`).
    pub ordering: Ordering,
    /// Whether the ordering was inherited from a previous analysis
    /// ([`SparseCholesky::with_ordering_of`]) rather than computed.
    pub inherited: bool,
    /// Computing the fill-reducing ordering.
    pub ordering_seconds: f64,
    /// The symbolic factorisation (elimination tree, supernodes), after
    /// the ordering.
    pub symbolic_seconds: f64,
    /// Numeric factorisations attempted (shifted retries included).
    pub factorizations: usize,
    /// Their total time.
    pub factor_seconds: f64,
    /// Triangular solves.
    pub solves: usize,
    /// Their total time.
    pub solve_seconds: f64,
    /// Mixed precision: iterative-refinement steps over all solves.
    pub refinements: usize,
}

/// A sparse `LLᵀ` solver for one pattern: the fill-reducing ordering and
/// symbolic factorisation are computed once in [`SparseCholesky::new`] and
/// reused by every numeric factorisation, which also reuses the factor's
/// storage and its workspace.
pub struct SparseCholesky {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    workspace: MemBuffer,
    par: Par,
    shifted: Vec<f64>,
    stats: Cell<LinearStats>,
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
}

/// An ordering inherited by [`SparseCholesky::with_ordering_of`] is
/// recomputed once its factor holds this many times the entries of the
/// last freshly ordered one.
pub const INHERITED_FILL_MAX: f64 = 1.2;

/// An ordering handed from one analysis to the next.
struct Inherited {
    fwd: Vec<usize>,
    inv: Vec<usize>,
    /// The fill of the fresh ordering it descends from.
    fresh_factor_nnz: usize,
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
        let mut refinements = 0;
        match self.mixed {
            None => solve_with(self.symbolic, self.values, b, self.par),
            Some((l32, pattern, a)) => {
                let rhs = b.to_vec();
                let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
                let target = REFINE_TOL * norm(&rhs);
                let mut low: Vec<f32> = rhs.iter().map(|&v| v as f32).collect();
                solve_with(self.symbolic, l32, &mut low, self.par);
                b.iter_mut().zip(&low).for_each(|(x, &l)| *x = l as f64);
                let mut r = vec![0.0; b.len()];
                let mut last = f64::INFINITY;
                while refinements < REFINE_MAX {
                    // r = rhs − K x, K from its lower triangle
                    r.copy_from_slice(&rhs);
                    for c in 0..pattern.ncols() {
                        let range = pattern.col_range(c);
                        for (p, row) in range.zip(pattern.row_idx_of_col(c)) {
                            r[row] -= a[p] * b[c];
                            if row != c {
                                r[c] -= a[p] * b[row];
                            }
                        }
                    }
                    // converged, or stalled (cond(K) too large for f32)
                    let rn = norm(&r);
                    if rn <= target || rn.is_nan() || rn >= 0.5 * last {
                        break;
                    }
                    last = rn;
                    low.iter_mut().zip(&r).for_each(|(l, &v)| *l = v as f32);
                    solve_with(self.symbolic, l32, &mut low, self.par);
                    b.iter_mut().zip(&low).for_each(|(x, &l)| *x += l as f64);
                    refinements += 1;
                }
            }
        }
        let mut s = self.stats.get();
        s.solves += 1;
        s.refinements += refinements;
        s.solve_seconds += t.elapsed().as_secs_f64();
        self.stats.set(s);
    }
}

/// One solve with a factor of any precision.
fn solve_with<T: faer::traits::ComplexField>(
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
        Self::analyse(pattern, options, None)
    }

    /// Analyses `pattern` with `previous`'s options and, when it has as
    /// many unknowns, its fill-reducing ordering — for a pattern that
    /// changed only locally (a remodelled topology over the same DOFs),
    /// where computing an ordering costs more than the symbolic analysis
    /// itself. The inherited ordering is dropped for a fresh one when the
    /// factor grows past [`INHERITED_FILL_MAX`] times the fill of the last
    /// fresh ordering ([`LinearStats::inherited`] says which was used).
    pub fn with_ordering_of(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        previous: &SparseCholesky,
    ) -> Result<Self, faer::sparse::FaerError> {
        let options = previous.options;
        let inherited = match previous.symbolic.perm() {
            Some(perm) if perm.len() == pattern.ncols() => {
                let (fwd, inv) = perm.arrays();
                Inherited {
                    fwd: fwd.to_vec(),
                    inv: inv.to_vec(),
                    fresh_factor_nnz: previous.fresh_factor_nnz,
                }
            }
            _ => return Self::analyse(pattern, options, None),
        };
        let fresh = inherited.fresh_factor_nnz;
        let reused = Self::analyse(pattern, options, Some(inherited))?;
        if reused.symbolic.len_val() as f64 > INHERITED_FILL_MAX * fresh as f64 {
            return Self::analyse(pattern, options, None);
        }
        Ok(reused)
    }

    /// The analysis, with an inherited ordering if given.
    fn analyse(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        options: LinearOptions,
        inherited: Option<Inherited>,
    ) -> Result<Self, faer::sparse::FaerError> {
        let n = pattern.ncols();
        let ordering = match options.ordering {
            Ordering::Auto if n >= NESTED_DISSECTION_MIN => Ordering::NestedDissection,
            Ordering::Auto => Ordering::Amd,
            o => o,
        };
        let t = Instant::now();
        let (perm, fresh) = match inherited {
            Some(i) => (Some((i.fwd, i.inv)), Some(i.fresh_factor_nnz)),
            None => (
                (ordering == Ordering::NestedDissection).then(|| nested_dissection(pattern)),
                None,
            ),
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
        // dispatch costs more than the factorisation.
        let par = if n >= PARALLEL_MIN {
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
        let (mut l_values, mut l32) = (Vec::new(), Vec::new());
        if mixed {
            l32.try_reserve_exact(symbolic.len_val()).map_err(oom)?;
            l32.resize(symbolic.len_val(), 0.0);
        } else {
            l_values
                .try_reserve_exact(symbolic.len_val())
                .map_err(oom)?;
            l_values.resize(symbolic.len_val(), 0.0);
        }
        let stats = LinearStats {
            n,
            nnz: pattern.row_idx().len(),
            factor_nnz: symbolic.len_val(),
            supernodal: matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_)),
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
    ) -> Option<Factorization<'_>> {
        if !force_shift && self.try_factor(values) {
            return Some(self.factorization(0.0));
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
        let mut found = None;
        while mu <= 1e4 * scale {
            shifted.clear();
            shifted.extend_from_slice(values);
            for &p in diagonal {
                shifted[p] += mu;
            }
            if self.try_factor(&shifted) {
                found = Some(mu);
                break;
            }
            mu *= 10.0;
        }
        self.shifted = shifted;
        found.map(|mu| self.factorization(mu))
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
        let ok = if self.precision == Precision::Mixed {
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

/// Leaves of the dissection at most this many (compressed) vertices are
/// ordered by AMD.
const ND_LEAF: usize = 256;

/// A nested-dissection ordering of the symmetric pattern whose lower
/// triangle is `pattern`: `(fwd, inv)` with `fwd[new] = old`.
///
/// Columns with identical neighbourhoods next to each other (the `x` and
/// `y` DOFs of a node) are merged into one vertex first. Each piece is split
/// by a level set of a breadth-first search from a pseudo-peripheral vertex
/// (the level where the count passes half: a vertex separator whatever the
/// coupling's reach); the two sides are ordered recursively, then the
/// separator. Disconnected pieces are ordered one by one; pieces of at most
/// `ND_LEAF` vertices by faer's AMD on their own subgraph.
pub fn nested_dissection(pattern: SymbolicSparseColMatRef<'_, usize>) -> (Vec<usize>, Vec<usize>) {
    let n = pattern.ncols();
    // full adjacency (both triangles, no diagonal)
    let mut deg = vec![0usize; n];
    for c in 0..n {
        for r in pattern.row_idx_of_col(c) {
            if r != c {
                deg[r] += 1;
                deg[c] += 1;
            }
        }
    }
    let mut ptr = vec![0usize; n + 1];
    for i in 0..n {
        ptr[i + 1] = ptr[i] + deg[i];
    }
    let mut adj = vec![0usize; ptr[n]];
    let mut fill = ptr[..n].to_vec();
    for c in 0..n {
        for r in pattern.row_idx_of_col(c) {
            if r != c {
                adj[fill[r]] = c;
                fill[r] += 1;
                adj[fill[c]] = r;
                fill[c] += 1;
            }
        }
    }
    for i in 0..n {
        adj[ptr[i]..ptr[i + 1]].sort_unstable();
    }
    // supervariables: runs of consecutive columns with equal closed
    // neighbourhoods
    let closed_eq = |a: usize, b: usize| {
        let (na, nb) = (&adj[ptr[a]..ptr[a + 1]], &adj[ptr[b]..ptr[b + 1]]);
        na.len() == nb.len()
            && na.binary_search(&b).is_ok()
            && na
                .iter()
                .filter(|&&x| x != b)
                .zip(nb.iter().filter(|&&x| x != a))
                .all(|(x, y)| x == y)
    };
    let mut group = vec![0usize; n];
    let mut members: Vec<Vec<usize>> = Vec::new();
    for i in 0..n {
        if i > 0 && closed_eq(i - 1, i) {
            group[i] = group[i - 1];
            members[group[i]].push(i);
        } else {
            group[i] = members.len();
            members.push(vec![i]);
        }
    }
    let m = members.len();
    let mut gptr = vec![0usize; m + 1];
    let mut gadj = Vec::new();
    for (g, mem) in members.iter().enumerate() {
        let i = mem[0];
        let mut nb: Vec<usize> = adj[ptr[i]..ptr[i + 1]]
            .iter()
            .map(|&j| group[j])
            .filter(|&h| h != g)
            .collect();
        nb.sort_unstable();
        nb.dedup();
        gadj.extend(nb);
        gptr[g + 1] = gadj.len();
    }
    drop(adj);
    let graph = Graph {
        ptr: gptr,
        adj: gadj,
    };
    let mut order = Vec::with_capacity(m);
    let mut state = Dissection {
        mark: vec![usize::MAX; m],
        level: vec![0; m],
        local: vec![usize::MAX; m],
        stamp: 0,
    };
    let all: Vec<usize> = (0..m).collect();
    state.dissect(&graph, all, &mut order);
    let mut fwd = Vec::with_capacity(n);
    for g in order {
        fwd.extend_from_slice(&members[g]);
    }
    let mut inv = vec![0usize; n];
    for (new, &old) in fwd.iter().enumerate() {
        inv[old] = new;
    }
    (fwd, inv)
}

struct Graph {
    ptr: Vec<usize>,
    adj: Vec<usize>,
}

impl Graph {
    fn neighbours(&self, v: usize) -> &[usize] {
        &self.adj[self.ptr[v]..self.ptr[v + 1]]
    }
}

struct Dissection {
    /// `mark[v] == stamp`: `v` belongs to the piece being processed.
    mark: Vec<usize>,
    level: Vec<usize>,
    local: Vec<usize>,
    stamp: usize,
}

impl Dissection {
    /// Breadth-first search inside the marked piece from `start`: the
    /// vertices reached, in order, with their level in `self.level`.
    fn bfs(&mut self, g: &Graph, start: usize, visit: usize) -> Vec<usize> {
        let mut queue = vec![start];
        self.mark[start] = visit;
        self.level[start] = 0;
        let mut head = 0;
        while head < queue.len() {
            let v = queue[head];
            head += 1;
            for &w in g.neighbours(v) {
                if self.mark[w] == visit - 1 {
                    self.mark[w] = visit;
                    self.level[w] = self.level[v] + 1;
                    queue.push(w);
                }
            }
        }
        queue
    }

    /// Appends an ordering of `piece` to `order` (explicit stack, no
    /// recursion depth limit).
    fn dissect(&mut self, g: &Graph, piece: Vec<usize>, order: &mut Vec<usize>) {
        // Work items: a piece to split, or a separator to emit after the
        // pieces pushed above it.
        enum Item {
            Piece(Vec<usize>),
            Emit(Vec<usize>),
        }
        let mut stack = vec![Item::Piece(piece)];
        while let Some(item) = stack.pop() {
            let piece = match item {
                Item::Emit(sep) => {
                    order.extend(sep);
                    continue;
                }
                Item::Piece(p) => p,
            };
            if piece.len() <= ND_LEAF {
                self.amd_leaf(g, &piece, order);
                continue;
            }
            // mark the piece: stamp (members), BFS visits use stamp+1, +2
            self.stamp += 3;
            let s = self.stamp;
            for &v in &piece {
                self.mark[v] = s;
            }
            // connected component of piece[0], pseudo-peripheral start
            let comp = self.bfs(g, piece[0], s + 1);
            if comp.len() < piece.len() {
                // several components: order each by itself
                let rest: Vec<usize> = piece
                    .iter()
                    .copied()
                    .filter(|&v| self.mark[v] == s)
                    .collect();
                stack.push(Item::Piece(rest));
                stack.push(Item::Piece(comp));
                continue;
            }
            let far = *comp.last().unwrap_or(&piece[0]);
            // second search from the far end (a pseudo-peripheral vertex)
            self.stamp += 3;
            let s = self.stamp;
            for &v in &piece {
                self.mark[v] = s;
            }
            let levels = self.bfs(g, far, s + 1);
            let depth = levels.last().map_or(0, |&v| self.level[v]);
            if depth < 2 {
                self.amd_leaf(g, &piece, order);
                continue;
            }
            // the level where the count passes half, kept off the ends
            let mut count = vec![0usize; depth + 1];
            for &v in &levels {
                count[self.level[v]] += 1;
            }
            let half = levels.len() / 2;
            let (mut acc, mut cut) = (0, 1);
            for (l, &c) in count.iter().enumerate() {
                acc += c;
                if acc >= half {
                    cut = l.clamp(1, depth - 1);
                    break;
                }
            }
            // among the levels near the middle, the smallest one
            let lo = cut.saturating_sub(2).max(1);
            let hi = (cut + 2).min(depth - 1);
            let mut best = cut;
            let mut acc_lo: usize = count[..lo].iter().sum();
            for l in lo..=hi {
                let below = acc_lo;
                let above = levels.len() - below - count[l];
                if count[l] < count[best] && below.min(above) * 3 >= levels.len() / 2 {
                    best = l;
                }
                acc_lo += count[l];
            }
            let (mut a, mut b, mut sep) = (Vec::new(), Vec::new(), Vec::new());
            for &v in &levels {
                match self.level[v].cmp(&best) {
                    std::cmp::Ordering::Less => a.push(v),
                    std::cmp::Ordering::Greater => b.push(v),
                    std::cmp::Ordering::Equal => sep.push(v),
                }
            }
            stack.push(Item::Emit(sep));
            stack.push(Item::Piece(b));
            stack.push(Item::Piece(a));
        }
    }

    /// Orders a small piece by AMD on its induced subgraph.
    fn amd_leaf(&mut self, g: &Graph, piece: &[usize], order: &mut Vec<usize>) {
        let k = piece.len();
        if k <= 2 {
            order.extend_from_slice(piece);
            return;
        }
        for (i, &v) in piece.iter().enumerate() {
            self.local[v] = i;
        }
        let mut col_ptr = vec![0usize; k + 1];
        let mut row_idx = Vec::new();
        for (i, &v) in piece.iter().enumerate() {
            let mut rows: Vec<usize> = g
                .neighbours(v)
                .iter()
                .filter_map(|&w| {
                    let j = self.local[w];
                    (j != usize::MAX && j > i && piece.get(j) == Some(&w)).then_some(j)
                })
                .collect();
            rows.push(i);
            rows.sort_unstable();
            row_idx.extend(rows);
            col_ptr[i + 1] = row_idx.len();
        }
        let nnz = row_idx.len();
        let mat = SymbolicSparseColMatRef::new_checked(k, k, &col_ptr, None, &row_idx);
        let (mut fwd, mut inv) = (vec![0usize; k], vec![0usize; k]);
        let mut buffer = MemBuffer::new(amd::order_scratch::<usize>(k, nnz));
        let ok = amd::order(
            &mut fwd,
            &mut inv,
            mat,
            amd::Control::default(),
            MemStack::new(&mut buffer),
        )
        .is_ok();
        for &v in piece {
            self.local[v] = usize::MAX;
        }
        if ok {
            order.extend(fwd.iter().map(|&i| piece[i]));
        } else {
            order.extend_from_slice(piece);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let solve = |c: &mut SparseCholesky| {
            let mut b: Vec<f64> = (0..900).map(|k| (k as f64).sin()).collect();
            c.factor(&values, &diagonal, false)
                .unwrap()
                .solve_in_place(&mut b);
            b
        };
        let (x, y) = (solve(&mut fresh), solve(&mut reused));
        let diff = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(diff < 1e-12, "{diff}");
        // another size: a fresh ordering
        let other = grid(20);
        let c = SparseCholesky::with_ordering_of(other.as_ref(), &first).unwrap();
        assert!(!c.stats().inherited);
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
