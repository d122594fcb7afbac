//! `B Bᵀ`, the Gram matrix of the map's minimum-norm force correction,
//! over the DOFs the mapped bars touch — a sum of one dense block per bar,
//! as a tangent is ([`BlockPattern`]), analysed once per map and
//! refactorised per round of its active set — and the source's normal
//! equations `(AᵀA + λ_L I) θ = Aᵀ b`, a sum of one block per DOF over the
//! bars touching it, through the same pattern builder.

use super::MapError;
use super::columns::Column;
use crate::assembly::BlockPattern;
use crate::solver::{FactorStorage, Factorization, LinearOptions, OrderingState, SparseCholesky};
use faer::sparse::SymbolicSparseColMat;

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// `B Bᵀ` over the DOFs a set of bars touches, analysed once for the
/// bounded map: each round of its active set refactorises the same pattern
/// with the pinned bars' products left out (a pinned bar only removes
/// values), so the ordering and symbolic factorisation are paid once per
/// map, not once per round.
pub(super) struct Gram {
    /// Per global DOF: its index among the touched DOFs, or `usize::MAX`.
    pub touched: Vec<usize>,
    /// Per touched DOF: the global DOF.
    pub order: Vec<usize>,
    /// Positions of the diagonal entries.
    diag: Vec<usize>,
    /// Per bar, from `slot_start[j]`: the value slot of each product of
    /// its gradient entries `(p, q)` (`p ≤ q` in the bar's row order).
    slot_start: Vec<usize>,
    slots: Vec<u32>,
    pub values: Vec<f64>,
    /// Per touched DOF: whether a free bar of the last assembly reaches it.
    live: Vec<bool>,
    pub chol: SparseCholesky,
}

impl Gram {
    /// The pattern of `B Bᵀ` for bars `cols` over the `ndofs` global DOFs
    /// they touch — a sum of one dense block per bar, as a tangent is
    /// ([`BlockPattern`]) — analysed with `previous`'s ordering if given.
    /// Every diagonal is present.
    pub fn new(
        cols: &[Column],
        ndofs: usize,
        previous: Option<&OrderingState>,
        storage: FactorStorage,
    ) -> Result<Self, MapError> {
        // the touched DOFs in ascending order: a local index means the same
        // DOF from one map to the next, so an inherited ordering fits
        let mut touched = vec![usize::MAX; ndofs];
        for c in cols {
            c.rows.iter().for_each(|&(r, _)| touched[r] = 0);
        }
        let order: Vec<usize> = (0..ndofs).filter(|&r| touched[r] == 0).collect();
        for (k, &r) in order.iter().enumerate() {
            touched[r] = k;
        }
        let n = order.len();
        // every bar's touched indices, bar after bar
        let mut loc_start = Vec::with_capacity(cols.len() + 1);
        loc_start.push(0usize);
        let mut loc: Vec<u32> = Vec::new();
        for c in cols {
            loc.extend(c.rows.iter().map(|&(r, _)| touched[r] as u32));
            loc_start.push(loc.len());
        }
        let blocks = BlockPattern::new(n, &loc, &loc_start);
        let values = vec![0.0; blocks.rows.len()];
        let pattern = SymbolicSparseColMat::new_checked(n, n, blocks.col_ptr, None, blocks.rows);
        let options = LinearOptions::default();
        let chol = match previous {
            Some(p) => SparseCholesky::with_ordering_in(pattern.as_ref(), options, p, storage),
            None => SparseCholesky::with_options_in(pattern.as_ref(), options, storage),
        }
        .map_err(|e| MapError::Singular(format!("{e:?}")))?;
        Ok(Gram {
            touched,
            order,
            diag: blocks.diagonal,
            slot_start: blocks.pair_start,
            slots: blocks.pairs,
            values,
            live: Vec::new(),
            chol,
        })
    }

    /// Assembles `B W Bᵀ` over the bars not `pinned`, bar `j` weighted by
    /// `weights[j]` (1 for the minimum-norm correction): the matrix the
    /// next [`Gram::solve`]s use.
    pub fn assemble(&mut self, cols: &[Column], pinned: &[bool], weights: &[f64]) {
        self.values.fill(0.0);
        self.live.clear();
        self.live.resize(self.order.len(), false);
        for (j, c) in cols.iter().enumerate() {
            if pinned[j] {
                continue;
            }
            let w = weights[j];
            let mut slot = self.slots[self.slot_start[j]..].iter();
            for (p, &(rp, vp)) in c.rows.iter().enumerate() {
                self.live[self.touched[rp]] = true;
                for &(_, vq) in &c.rows[p..] {
                    if let Some(&k) = slot.next() {
                        self.values[k as usize] += w * vp * vq;
                    }
                }
            }
        }
    }

    /// The mean diagonal of the assembled `B W Bᵀ` over the DOFs a free
    /// bar reaches: the scale a regularisation weight is relative to.
    pub fn scale(&self) -> f64 {
        let (sum, n) = self
            .diag
            .iter()
            .zip(&self.live)
            .filter(|(_, l)| **l)
            .fold((0.0, 0usize), |(s, n), (&p, _)| (s + self.values[p], n + 1));
        if n == 0 { 0.0 } else { sum / n as f64 }
    }

    /// The multipliers `λ` (one per global DOF, zero where no free bar
    /// reaches) of the force correction `δf = W Bᵀ λ` of the bars of the
    /// last [`Gram::assemble`]:
    /// * `alpha = None` — the minimum-norm correction, `B δf = rhs`:
    ///   `(B W Bᵀ) λ = rhs` over the DOFs they touch (always singular — a
    ///   rigid motion of everything the bars touch changes no length — so
    ///   factorised with the shift `10⁻⁸ max|diag|` and refined 4 times);
    /// * `alpha = Some(α)` — the Tikhonov correction minimising
    ///   `‖B δf − rhs‖² + α ‖δf‖²_(W⁻¹)`: `(B W Bᵀ + α I) λ = rhs`, refined
    ///   against that operator (so the answer is the regularised problem's,
    ///   not the solver's).
    pub fn solve(
        &mut self,
        cols: &[Column],
        pinned: &[bool],
        weights: &[f64],
        rhs: &[f64],
        alpha: Option<f64>,
    ) -> Result<Vec<f64>, MapError> {
        // a DOF only pinned bars reach is not the correction's to match
        let mut lambda: Vec<f64> = self
            .order
            .iter()
            .zip(&self.live)
            .map(|(&r, &l)| if l { rhs[r] } else { 0.0 })
            .collect();
        let touched = &self.touched;
        let shift = alpha.unwrap_or(0.0);
        // (B W Bᵀ + α I) v over the free bars, applied through B
        let apply = |v: &[f64]| {
            let mut out: Vec<f64> = v.iter().map(|x| shift * x).collect();
            for ((c, _), &w) in cols
                .iter()
                .zip(pinned)
                .zip(weights)
                .filter(|((_, p), _)| !**p)
            {
                let s: f64 = w * c.rows.iter().map(|&(r, x)| x * v[touched[r]]).sum::<f64>();
                c.rows.iter().for_each(|&(r, x)| out[touched[r]] += x * s);
            }
            out
        };
        let factor = match alpha {
            // `B Bᵀ` is always singular, so an unshifted factorisation only
            // fails: go straight to the shift
            None => self.chol.factor(&self.values, &self.diag, true),
            Some(alpha) => {
                let mut shifted = self.values.clone();
                self.diag.iter().for_each(|&p| shifted[p] += alpha);
                self.chol.factor(&shifted, &self.diag, false)
            }
        }
        .ok_or_else(|| MapError::Singular("no diagonal shift makes it positive definite".into()))?;
        refined_solve(&factor, &mut lambda, 4, apply);
        let mut full = vec![0.0; rhs.len()];
        for (&r, &l) in self.order.iter().zip(&lambda) {
            full[r] = l;
        }
        Ok(full)
    }
}

/// Refinement stops at this residual relative to the right-hand side: the
/// map's forces then match to far below the `1e-9` it calls consistent.
const REFINED: f64 = 1e-13;

/// Solves `factor`'s system for `rhs` in place, then refines `refine`
/// times against `apply`, the exact operator (removes a shift's bias on
/// every consistent component).
fn refined_solve(
    factor: &Factorization<'_>,
    rhs: &mut [f64],
    refine: usize,
    apply: impl Fn(&[f64]) -> Vec<f64>,
) {
    let b = rhs.to_vec();
    factor.solve_in_place(rhs);
    for _ in 0..refine {
        let ax = apply(rhs);
        let mut r: Vec<f64> = b.iter().zip(&ax).map(|(bi, ai)| bi - ai).collect();
        if norm(&r) <= REFINED * norm(&b) {
            break;
        }
        factor.solve_in_place(&mut r);
        rhs.iter_mut().zip(&r).for_each(|(x, d)| *x += d);
    }
}

/// Solves the source's normal equations `(AᵀA + λ I) θ = rhs` in place,
/// once, without refinement (as published): `a_rows[r]` lists the entries
/// `(bar, A_rj)` of DOF row `r` (each bar once per row).
pub(super) fn solve_normal_equations(
    bars: usize,
    a_rows: &[Vec<(usize, f64)>],
    lambda: f64,
    rhs: &mut [f64],
) -> Result<(), MapError> {
    // one dense block per DOF row over its bars, plus the diagonal
    let mut loc_start = vec![0usize];
    let mut loc: Vec<u32> = Vec::new();
    for row in a_rows.iter().filter(|r| !r.is_empty()) {
        loc.extend(row.iter().map(|&(j, _)| j as u32));
        loc_start.push(loc.len());
    }
    let blocks = BlockPattern::new(bars, &loc, &loc_start);
    let mut values = vec![0.0; blocks.rows.len()];
    for &p in &blocks.diagonal {
        values[p] = lambda;
    }
    for (e, row) in a_rows.iter().filter(|r| !r.is_empty()).enumerate() {
        let mut slot = blocks.pairs[blocks.pair_start[e]..].iter();
        for (p, &(_, ap)) in row.iter().enumerate() {
            for &(_, aq) in &row[p..] {
                if let Some(&k) = slot.next() {
                    values[k as usize] += ap * aq;
                }
            }
        }
    }
    let pattern = SymbolicSparseColMat::new_checked(bars, bars, blocks.col_ptr, None, blocks.rows);
    let mut chol =
        SparseCholesky::new(pattern.as_ref()).map_err(|e| MapError::Singular(format!("{e:?}")))?;
    let factor = chol
        .factor(&values, &blocks.diagonal, false)
        .ok_or_else(|| MapError::Singular("no diagonal shift makes it positive definite".into()))?;
    factor.solve_in_place(rhs);
    Ok(())
}
