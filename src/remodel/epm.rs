//! The Equilibrium-Preserving Map (spec §8, §12.2): after a topology
//! change, choose the rest lengths of the new bars so that the nodal forces
//! match those before remodelling.
//!
//! **Ours (the default)** works with the traction law the elements use.
//! Nodal equilibrium is linear in the bar forces `f` (`t = f ∂l/∂u`):
//! `B f = c`, with `B` the bars' length gradients and `c` the target minus
//! the forces of what is not mapped (areas, ξ-penalties). We take the
//! minimum-norm correction of the forces the transfer gave
//! (`f_ref`: a surviving bar's old force, zero for a bar born stress-free),
//! `f = f_ref + Bᵀ (B Bᵀ)⁻¹ (c − B f_ref)` — a sparse SPD solve the size of
//! the DOFs, no tiny regulariser — and recover each rest length from the
//! element law, `1/L = (k + √(k² + 4klf)) / (2kl)`. No rest length gives a
//! compression beyond `−k/(4l)`: the correction is bounded there by an
//! active set (a bar that falls below is pinned at the bound and the rest
//! re-solved; reported). When the forces cannot be matched and the map
//! would leave the equilibrium error above what the transfer alone gave,
//! it falls back to no map ([`MapReport::fell_back`]). On an unchanged
//! topology `B f_ref = c` already and the map is an exact no-op. `B Bᵀ` always has the rigid motions in its null space, so it is
//! factorised with the shift `μ = 10⁻⁸ max|diag|` straight away and the
//! shift's bias refined out.
//!
//! The **balanced split** map ([`MapNetworks::SplitBalanced`]) solves the
//! vertex network first (target
//! `r_V = g_V + g_A` before): after a neighbour change its new bars cannot
//! always carry that force field exactly (a node may lose every vertex bar;
//! the degree-3 vertex network has fewer bars than the nodes have DOFs).
//! The least-squares remainder is handed to the nodal network's target
//! (`r_D` plus the remainder), and if the total force is still off — the
//! soft nodal network had to clamp compressions — a full minimum-norm
//! correction from the split's forces follows. When each network can match
//! its own target both steps do nothing and the split is the plain
//! two-problem map of spec §8; otherwise the total equilibrium is kept as
//! far as the full map would keep it, and the stress contrast as far as the
//! vertex network can carry it ([`MapReport::transferred`],
//! [`MapReport::corrected`]).
//!
//! **Source** reproduces the published formulation for comparison: the
//! simplified traction `t = k(l/L − 1)` (a factor `1/L` off the element
//! law), unknowns `θ = 1/L`, Tikhonov `λ_L Σ (θ − 1/l)²` with
//! `λ_L = 10⁻¹²`, solved through the normal equations.

use crate::assembly::BlockPattern;
use crate::model::Model;
use crate::solver::{Factorization, SparseCholesky};
use crate::tissue::{Tissue, TissueLaw, sets};
use faer::sparse::SymbolicSparseColMat;
use monolayer_elements::geometry::segment_length_gradient;
use monolayer_elements::{EvalPath, MAX_DOFS, NodalBar, VertexBar};

/// Which bars one mapping problem holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MapNetworks {
    /// Nodal and vertex bars together match the total nodal force.
    Full,
    /// Nodal bars match the old nodal-network force, vertex bars the old
    /// vertex-network (plus area) force: the stress contrast of the two
    /// networks survives (spec §8). When the new vertex bars cannot carry
    /// their target the total force is not matched.
    Split,
    /// [`MapNetworks::Split`], then what the vertex bars could not carry
    /// goes to the nodal bars' target, and what is still off (clamped
    /// nodal bars) to a full correction (see the module docs): the total
    /// force is kept as far as the full map keeps it.
    SplitBalanced,
}

/// Which formulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MapVariant {
    /// Consistent with the element law; minimum-norm force correction.
    Consistent,
    /// The source's published formulation.
    Source,
}

/// The forces to match, per global node DOF, recorded on the old topology.
#[derive(Clone, Debug, PartialEq)]
pub struct MapTargets {
    /// `g_D`: the nodal network's residual at each node DOF.
    pub nodal: Vec<f64>,
    /// `g_V + g_A` (+ anything else not nodal): the rest of the residual.
    pub rest: Vec<f64>,
}

impl MapTargets {
    /// Records the targets of `model` at its converged state `u` (only node
    /// DOFs, `2 n_nodes` of them, survive a topology change).
    pub fn record(tissue: &Tissue, model: &Model, u: &[f64]) -> Self {
        let n = 2 * tissue.nodes.len();
        let nodal = residual_of(model, u, |name| name.starts_with(sets::NODAL));
        let rest = residual_of(model, u, |name| !name.starts_with(sets::NODAL));
        Self {
            nodal: nodal[..n].to_vec(),
            rest: rest[..n].to_vec(),
        }
    }

    /// The total force `g_D + g_V + g_A`.
    pub fn total(&self) -> Vec<f64> {
        self.nodal
            .iter()
            .zip(&self.rest)
            .map(|(a, b)| a + b)
            .collect()
    }
}

/// How a mapping went.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MapReport {
    /// `‖g − r‖ / max(‖r‖, 1)` on the new topology before mapping.
    pub error_before: f64,
    /// The same after mapping.
    pub error_after: f64,
    /// Split map: the nodal network's error after mapping.
    pub nodal_error_after: Option<f64>,
    /// Split map: the vertex network's (with areas) error after mapping.
    pub vertex_error_after: Option<f64>,
    /// Bars whose force is held at the largest compression `−k/(4l)` any
    /// rest length gives (consistent: the bound of its active set) or
    /// whose rest length came out non-positive and was left unchanged
    /// (source).
    pub infeasible_bars: usize,
    /// Largest relative change of a rest length.
    pub max_relative_change: f64,
    /// Bars mapped.
    pub bars: usize,
    /// Split maps: the part of the vertex network's target (`r_V` at the
    /// nodes) its new bars could not carry — handed to the nodal network's
    /// target by the balanced split so that the total force is matched —
    /// `‖r_V − g_V‖ / max(‖r‖, 1)`; 0 when the vertex problem is feasible.
    pub transferred: f64,
    /// Balanced split: whether the total force was still off after both
    /// networks (the nodal one had to clamp), and a full minimum-norm
    /// correction from the split's forces followed.
    pub corrected: bool,
    /// Consistent map: whether it made the equilibrium error worse than no
    /// map, so every rest length was put back as the transfer left it (then
    /// `error_after == error_before`).
    pub fell_back: bool,
    /// Whether the bar forces matched the target exactly with positive rest
    /// lengths: every linear problem consistent (relative residual ≤ 1e-9),
    /// bars held at the compression bound included (consistent map); for
    /// the source's map, also no rest length non-positive. Only then is
    /// `error_after` at round-off level.
    pub feasible: bool,
}

/// Why a map could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// A network has several branches or a law without a rest length.
    #[error(
        "the map handles single-branch networks of rest-length laws (elastic, active, power); {0}"
    )]
    Unsupported(String),
    /// The linear system could not be factorised.
    #[error("the mapping system is singular: {0}")]
    Singular(String),
}

/// Split map: total equilibrium error above which the full correction runs.
const CORRECTION_TOL: f64 = 1e-9;

/// The global residual of the groups whose name `pick` accepts.
pub fn residual_of(model: &Model, u: &[f64], pick: impl Fn(&str) -> bool) -> Vec<f64> {
    let mut g = vec![0.0; u.len()];
    for group in model.groups().iter().filter(|g| pick(g.name())) {
        group.assemble(u, EvalPath::Fast, 0..group.len(), &mut g, None);
    }
    g
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn relative(g: &[f64], r: &[f64]) -> f64 {
    let d: Vec<f64> = g.iter().zip(r).map(|(a, b)| a - b).collect();
    norm(&d) / norm(r).max(1.0)
}

/// One mapped bar: its set, index, length and length gradient.
struct Column {
    /// [`sets::NODAL`] or [`sets::VERTEX`] (the only sets mapped).
    set: &'static str,
    index: usize,
    length: f64,
    rows: Vec<(usize, f64)>,
    law: TissueLaw,
}

fn columns(model: &Model, u: &[f64], nodal: bool, vertex: bool) -> Result<Vec<Column>, MapError> {
    let mut cols = Vec::new();
    for group in model.groups() {
        let name = group.name();
        let is_nodal = name.starts_with(sets::NODAL);
        let is_vertex = name.starts_with(sets::VERTEX);
        if !((is_nodal && nodal) || (is_vertex && vertex)) {
            continue;
        }
        if name != sets::NODAL && name != sets::VERTEX {
            return Err(MapError::Unsupported(format!(
                "set '{name}' is a second branch"
            )));
        }
        let mut local = [0.0; MAX_DOFS];
        let mut ds = [0.0; MAX_DOFS];
        for k in 0..group.len() {
            let dofs = group.dofs(k);
            let n = dofs.len();
            for (l, &d) in local.iter_mut().zip(dofs) {
                *l = u[d as usize];
            }
            let (length, law) = if is_nodal {
                let Some(set) = model.set::<NodalBar<TissueLaw>>(name) else {
                    continue;
                };
                let (l, e) = NodalBar::<TissueLaw>::length(&local[..4]);
                ds[..4].copy_from_slice(&[e[0], e[1], -e[0], -e[1]]);
                (l, set.elements()[k].law.clone())
            } else {
                let Some(set) = model.set::<VertexBar<TissueLaw>>(name) else {
                    continue;
                };
                let bar = &set.elements()[k];
                let l =
                    segment_length_gradient(&bar.ends[0], &bar.ends[1], &local[..n], &mut ds[..n]);
                (l, bar.law.clone())
            };
            if law.committed_rest().is_none() {
                return Err(MapError::Unsupported(format!(
                    "set '{name}' has a {} law",
                    law_name(&law)
                )));
            }
            // (an element reads each DOF once: the model rejects repeats)
            let rows = dofs
                .iter()
                .zip(&ds[..n])
                .map(|(&d, &v)| (d as usize, v))
                .collect();
            cols.push(Column {
                set: if is_nodal { sets::NODAL } else { sets::VERTEX },
                index: k,
                length,
                rows,
                law,
            });
        }
    }
    Ok(cols)
}

fn law_name(law: &TissueLaw) -> &'static str {
    use monolayer_elements::law::BarLaw;
    law.name()
}

/// A symmetric matrix from lower-triangle entries `(row ≥ col, value)`
/// (duplicates summed), every diagonal present: pattern, values, diagonal
/// positions.
fn lower_csc(
    n: usize,
    entries: Vec<(usize, usize, f64)>,
) -> (SymbolicSparseColMat<usize>, Vec<f64>, Vec<usize>) {
    // bucket by column, then sort and merge each (short) column
    let mut columns: Vec<Vec<(usize, f64)>> = (0..n).map(|k| vec![(k, 0.0)]).collect();
    for (r, c, v) in entries {
        columns[c].push((r, v));
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0usize);
    let (mut rows, mut values): (Vec<usize>, Vec<f64>) = (Vec::new(), Vec::new());
    let mut diag = vec![0usize; n];
    for (c, col) in columns.iter_mut().enumerate() {
        col.sort_unstable_by_key(|e| e.0);
        for &(r, v) in col.iter() {
            if rows.len() > col_ptr[c] && rows.last() == Some(&r) {
                if let Some(x) = values.last_mut() {
                    *x += v;
                }
                continue;
            }
            if r == c {
                diag[c] = rows.len();
            }
            rows.push(r);
            values.push(v);
        }
        col_ptr.push(rows.len());
    }
    (
        SymbolicSparseColMat::new_checked(n, n, col_ptr, None, rows),
        values,
        diag,
    )
}

/// `B Bᵀ` over the DOFs a set of bars touches, analysed once for the
/// bounded map: each round of its active set refactorises the same pattern
/// with the pinned bars' products left out (a pinned bar only removes
/// values), so the ordering and symbolic factorisation are paid once per
/// map, not once per round.
struct Gram {
    /// Per global DOF: its index among the touched DOFs, or `usize::MAX`.
    touched: Vec<usize>,
    /// Per touched DOF: the global DOF.
    order: Vec<usize>,
    /// Positions of the diagonal entries.
    diag: Vec<usize>,
    /// Per bar, from `slot_start[j]`: the value slot of each product of
    /// its gradient entries `(p, q)` (`p ≤ q` in the bar's row order).
    slot_start: Vec<usize>,
    slots: Vec<u32>,
    values: Vec<f64>,
    chol: SparseCholesky,
}

impl Gram {
    /// The pattern of `B Bᵀ` for bars `cols` over the `ndofs` global DOFs
    /// they touch — a sum of one dense block per bar, as a tangent is
    /// ([`BlockPattern`]) — analysed with `previous`'s ordering if given.
    /// Every diagonal is present.
    fn new(
        cols: &[Column],
        ndofs: usize,
        previous: Option<&SparseCholesky>,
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
        let chol = match previous {
            Some(p) => SparseCholesky::with_ordering_of(pattern.as_ref(), p),
            None => SparseCholesky::new(pattern.as_ref()),
        }
        .map_err(|e| MapError::Singular(format!("{e:?}")))?;
        Ok(Gram {
            touched,
            order,
            diag: blocks.diagonal,
            slot_start: blocks.pair_start,
            slots: blocks.pairs,
            values,
            chol,
        })
    }

    /// The multipliers `λ` (one per global DOF, zero where no free bar
    /// reaches) of the minimum-norm force correction `δf = Bᵀ λ` of the
    /// bars not `pinned`, with `B δf = rhs`: `(B Bᵀ) λ = rhs` over the
    /// DOFs they touch (always singular — a rigid motion of everything the
    /// bars touch changes no length — so factorised with the shift and
    /// refined).
    fn multipliers(
        &mut self,
        cols: &[Column],
        pinned: &[bool],
        rhs: &[f64],
    ) -> Result<Vec<f64>, MapError> {
        self.values.fill(0.0);
        let mut live = vec![false; self.order.len()];
        for (j, c) in cols.iter().enumerate() {
            if pinned[j] {
                continue;
            }
            let mut slot = self.slots[self.slot_start[j]..].iter();
            for (p, &(rp, vp)) in c.rows.iter().enumerate() {
                live[self.touched[rp]] = true;
                for &(_, vq) in &c.rows[p..] {
                    if let Some(&k) = slot.next() {
                        self.values[k as usize] += vp * vq;
                    }
                }
            }
        }
        // a DOF only pinned bars reach is not the correction's to match
        let mut lambda: Vec<f64> = self
            .order
            .iter()
            .zip(&live)
            .map(|(&r, &l)| if l { rhs[r] } else { 0.0 })
            .collect();
        let touched = &self.touched;
        // B Bᵀ v over the free bars, applied through B
        let apply = |v: &[f64]| {
            let mut out = vec![0.0; v.len()];
            for (c, _) in cols.iter().zip(pinned).filter(|(_, p)| !**p) {
                let w: f64 = c.rows.iter().map(|&(r, x)| x * v[touched[r]]).sum();
                c.rows.iter().for_each(|&(r, x)| out[touched[r]] += x * w);
            }
            out
        };
        // `B Bᵀ` is always singular — a rigid motion of everything the bars
        // touch changes no length — so an unshifted factorisation only
        // fails: go straight to the shift
        let factor = self
            .chol
            .factor(&self.values, &self.diag, true)
            .ok_or_else(|| {
                MapError::Singular("no diagonal shift makes it positive definite".into())
            })?;
        refined_solve(&factor, &mut lambda, 4, apply);
        let mut full = vec![0.0; rhs.len()];
        for (&r, &l) in self.order.iter().zip(&lambda) {
            full[r] = l;
        }
        Ok(full)
    }
}

/// Solves the symmetric positive definite system given by lower-triangle
/// entries (duplicates summed) once, without refinement (the source's
/// normal equations, as published).
fn solve_spd(n: usize, entries: Vec<(usize, usize, f64)>, rhs: &mut [f64]) -> Result<(), MapError> {
    let (pattern, values, diag) = lower_csc(n, entries);
    let mut chol =
        SparseCholesky::new(pattern.as_ref()).map_err(|e| MapError::Singular(format!("{e:?}")))?;
    let factor = chol
        .factor(&values, &diag, false)
        .ok_or_else(|| MapError::Singular("no diagonal shift makes it positive definite".into()))?;
    factor.solve_in_place(rhs);
    Ok(())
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

/// Relative residual `‖B f − c‖ / max(‖c‖, 1)` of bar forces `f`.
fn force_residual(cols: &[Column], f: &[f64], target: &[f64]) -> f64 {
    let mut r = target.to_vec();
    for (c, &fc) in cols.iter().zip(f) {
        for &(row, v) in &c.rows {
            r[row] -= v * fc;
        }
    }
    // rows no mapped bar touches are not the map's to match
    let mut touched = vec![false; target.len()];
    cols.iter()
        .flat_map(|c| &c.rows)
        .for_each(|&(row, _)| touched[row] = true);
    let mut num = 0.0;
    for (ri, t) in r.iter().zip(&touched) {
        if *t {
            num += ri * ri;
        }
    }
    num.sqrt() / norm(target).max(1.0)
}

/// Most rounds of the bounded map's active set (each pins at least one bar).
const MAX_ACTIVE_SET_ROUNDS: usize = 50;

/// One mapping problem: bars `cols` match `target` (over all DOFs). Returns
/// each bar's `(rest length, clamped)` and whether the linear problem was
/// consistent.
///
/// `previous` holds the previous Gram analysis of this kind of problem (its
/// ordering is inherited) and receives this one's.
fn solve_forces(
    cols: &[Column],
    target: &[f64],
    variant: MapVariant,
    previous: &mut Option<SparseCholesky>,
) -> Result<(Vec<(f64, bool)>, bool), MapError> {
    let ndofs = target.len();
    match variant {
        MapVariant::Consistent => {
            // f_ref: the static force each bar has now
            let f_ref: Vec<f64> = cols
                .iter()
                .map(|c| c.law.static_tension(c.length).unwrap_or(0.0))
                .collect();
            // the largest compression any rest length gives (at L = 2l)
            let f_min: Vec<f64> = cols
                .iter()
                .map(|c| -c.law.stiffness() / (4.0 * c.length))
                .collect();
            // the minimum-norm correction, bounded by an active set: a bar
            // whose force falls below its bound is pinned there and the
            // others re-solved, until no free bar violates its bound
            let mut f = f_ref.clone();
            let mut pinned = vec![false; cols.len()];
            let mut gram = Gram::new(cols, ndofs, previous.as_ref())?;
            for _ in 0..MAX_ACTIVE_SET_ROUNDS {
                if pinned.iter().all(|&p| p) {
                    break;
                }
                // rhs = c − B f
                let mut rhs = target.to_vec();
                for (c, &fc) in cols.iter().zip(&f) {
                    for &(r, v) in &c.rows {
                        rhs[r] -= v * fc;
                    }
                }
                let lambda = gram.multipliers(cols, &pinned, &rhs)?;
                let mut violated = false;
                for (j, c) in cols.iter().enumerate() {
                    if pinned[j] {
                        continue;
                    }
                    f[j] += c.rows.iter().map(|&(r, v)| v * lambda[r]).sum::<f64>();
                    if f[j] < f_min[j] {
                        (f[j], pinned[j], violated) = (f_min[j], true, true);
                    }
                }
                if !violated {
                    break;
                }
            }
            *previous = Some(gram.chol);
            let consistent = force_residual(cols, &f, target) <= 1e-9;
            // a pinned bar sits at the bound: reported like a clamped one
            let rests = cols
                .iter()
                .zip(&f)
                .zip(&pinned)
                .map(|((c, &fc), &p)| {
                    c.law
                        .rest_for_tension(fc, c.length)
                        .map_or((c.length, true), |(rest, clamped)| (rest, clamped || p))
                })
                .collect();
            Ok((rests, consistent))
        }
        MapVariant::Source => {
            // A θ = b with A = B diag(k l), b = c + B k; (AᵀA + λ_L I) θ = Aᵀ b + λ_L / l
            const LAMBDA_L: f64 = 1e-12;
            let k: Vec<f64> = cols.iter().map(|c| c.law.stiffness()).collect();
            let mut b = target.to_vec();
            for (c, &kc) in cols.iter().zip(&k) {
                for &(r, v) in &c.rows {
                    b[r] += v * kc;
                }
            }
            // rows of A by DOF: (bar, value)
            let mut by_dof: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ndofs];
            for (j, (c, &kc)) in cols.iter().zip(&k).enumerate() {
                for &(r, v) in &c.rows {
                    by_dof[r].push((j, v * kc * c.length));
                }
            }
            let mut entries = Vec::new();
            let mut rhs: Vec<f64> = cols.iter().map(|c| LAMBDA_L / c.length).collect();
            for (row, br) in by_dof.iter().zip(&b) {
                for &(j1, a1) in row {
                    rhs[j1] += a1 * br;
                    for &(j2, a2) in row {
                        if j1 >= j2 {
                            entries.push((j1, j2, a1 * a2));
                        }
                    }
                }
            }
            entries.extend((0..cols.len()).map(|j| (j, j, LAMBDA_L)));
            // the source solves its normal equations once, as published
            solve_spd(cols.len(), entries, &mut rhs)?;
            // the simplified traction of the source's own model
            let f: Vec<f64> = cols
                .iter()
                .zip(&rhs)
                .zip(&k)
                .map(|((c, &th), &kc)| kc * (c.length * th - 1.0))
                .collect();
            let consistent = force_residual(cols, &f, target) <= 1e-9;
            let rests = cols
                .iter()
                .zip(&rhs)
                .map(|(c, &theta)| {
                    if theta > 0.0 && theta.is_finite() {
                        (1.0 / theta, false)
                    } else {
                        (c.law.committed_rest().unwrap_or(c.length), true)
                    }
                })
                .collect();
            Ok((rests, consistent))
        }
    }
}

/// Puts `law` on bar `index` of the nodal or vertex set `set`.
fn set_law(model: &mut Model, set: &str, index: usize, law: TissueLaw) {
    if set.starts_with(sets::NODAL) {
        if let Some(bar) = model
            .set_mut::<NodalBar<TissueLaw>>(set)
            .and_then(|s| s.elements_mut().get_mut(index))
        {
            bar.law = law;
        }
    } else if let Some(bar) = model
        .set_mut::<VertexBar<TissueLaw>>(set)
        .and_then(|s| s.elements_mut().get_mut(index))
    {
        bar.law = law;
    }
}

/// Maps the rest lengths of `model` (on the new topology, at state `u`) so
/// that its nodal forces match `targets`, in place — a one-off
/// [`EquilibriumMap::map`].
pub fn map_rest_lengths(
    model: &mut Model,
    u: &[f64],
    targets: &MapTargets,
    networks: MapNetworks,
    variant: MapVariant,
) -> Result<MapReport, MapError> {
    EquilibriumMap::default().map(model, u, targets, networks, variant)
}

/// The map for a run that remodels again and again: each mapping problem
/// (full, nodal network, vertex network) keeps its last Gram analysis, and
/// the next map of that kind inherits its fill-reducing ordering
/// ([`SparseCholesky::with_ordering_of`]) — a topology change alters `B Bᵀ`
/// only locally, and the ordering costs more than the rest of the analysis
/// on small tissues. The result is the same as [`map_rest_lengths`]'s to
/// round-off (which a network with near-mechanisms can amplify, see
/// docs/STABILITY.md).
#[derive(Default)]
pub struct EquilibriumMap {
    /// Per problem kind (both networks, vertex only, nodal only).
    grams: [Option<SparseCholesky>; 3],
}

impl EquilibriumMap {
    /// A map with nothing to inherit yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// [`map_rest_lengths`], inheriting the orderings of the previous map.
    pub fn map(
        &mut self,
        model: &mut Model,
        u: &[f64],
        targets: &MapTargets,
        networks: MapNetworks,
        variant: MapVariant,
    ) -> Result<MapReport, MapError> {
        let grams = &mut self.grams;
        let n = u.len();
        let pad = |v: &[f64]| {
            let mut t = v.to_vec();
            t.resize(n, 0.0);
            t
        };
        let total = pad(&targets.total());
        // what is not mapped (areas, ξ-penalties) stays as it is: assembled
        // once (areas are the costly elements), the bars' part per network
        let fixed = residual_of(model, u, |name| {
            !name.starts_with(sets::NODAL) && !name.starts_with(sets::VERTEX)
        });
        let networks_residual = |model: &Model| {
            let nodal = residual_of(model, u, |name| name.starts_with(sets::NODAL));
            let vertex = residual_of(model, u, |name| name.starts_with(sets::VERTEX));
            let all: Vec<f64> = nodal
                .iter()
                .zip(&vertex)
                .zip(&fixed)
                .map(|((a, b), c)| a + b + c)
                .collect();
            (nodal, vertex, all)
        };
        let error_before = relative(&networks_residual(model).2, &total);
        // both networks together carry the total less what is not mapped
        let full_target: Vec<f64> = total.iter().zip(&fixed).map(|(a, b)| a - b).collect();
        let problems: Vec<(bool, bool, Vec<f64>)> = match networks {
            MapNetworks::Full => vec![(true, true, full_target.clone())],
            // the vertex network first: what it cannot carry goes to the nodal
            // network's target below
            MapNetworks::Split | MapNetworks::SplitBalanced => {
                let rest = pad(&targets.rest);
                vec![
                    (
                        false,
                        true,
                        rest.iter().zip(&fixed).map(|(a, b)| a - b).collect(),
                    ),
                    (true, false, pad(&targets.nodal)),
                ]
            }
        };
        let mut report = MapReport {
            error_before,
            feasible: true,
            ..MapReport::default()
        };
        let balanced = networks == MapNetworks::SplitBalanced;
        // the vertex network's target it could not match, at node DOFs
        let mut unmatched: Option<Vec<f64>> = None;
        // each mapped bar's law before mapping, per set (nodal, vertex) by
        // bar index: its rest length measures the change, the fall-back
        // restores it
        let mut saved: [Vec<Option<TissueLaw>>; 2] = Default::default();
        let mut problems = std::collections::VecDeque::from(problems);
        let mut correction = false;
        while let Some((nodal, vertex, mut target)) = problems.pop_front() {
            if let (true, false, Some(extra), true) = (nodal, vertex, &unmatched, balanced) {
                target.iter_mut().zip(extra).for_each(|(t, e)| *t += e);
            }
            let cols = columns(model, u, nodal, vertex)?;
            if !cols.is_empty() {
                let kind = match (nodal, vertex) {
                    (true, true) => 0,
                    (false, true) => 1,
                    _ => 2,
                };
                let (solution, consistent) =
                    solve_forces(&cols, &target, variant, &mut grams[kind])?;
                if !correction {
                    report.feasible &= consistent;
                    report.bars += cols.len();
                }
                for (c, (rest, infeasible)) in cols.iter().zip(solution) {
                    let slots = &mut saved[usize::from(c.set == sets::VERTEX)];
                    if slots.len() <= c.index {
                        slots.resize(c.index + 1, None);
                    }
                    let old = slots[c.index]
                        .get_or_insert_with(|| c.law.clone())
                        .committed_rest()
                        .unwrap_or(rest);
                    if !correction {
                        report.infeasible_bars += usize::from(infeasible);
                    }
                    report.max_relative_change =
                        report.max_relative_change.max((rest / old - 1.0).abs());
                    let mut law = c.law.clone();
                    law.reset_rest(rest, c.length);
                    set_law(model, c.set, c.index, law);
                }
            }
            if vertex && !nodal {
                let g = residual_of(model, u, |name| name.starts_with(sets::VERTEX));
                let mut rest: Vec<f64> = target.iter().zip(&g).map(|(t, g)| t - g).collect();
                rest.truncate(targets.nodal.len());
                report.transferred = norm(&rest) / norm(&total).max(1.0);
                unmatched = Some(rest);
            }
            if balanced && nodal && !vertex && !correction && variant == MapVariant::Consistent {
                // what neither network could match on its own (the nodal one
                // clamped): a full minimum-norm correction from the split's
                // forces, a no-op when the split matched
                let all = networks_residual(model).2;
                if relative(&all, &total) > CORRECTION_TOL {
                    report.corrected = true;
                    correction = true;
                    problems.push_back((true, true, full_target.clone()));
                }
            }
        }
        // the consistent map's bound bars have valid rest lengths (L = 2l):
        // only the source's left-unchanged bars make a matched map infeasible
        if variant == MapVariant::Source {
            report.feasible &= report.infeasible_bars == 0;
        }
        let (mut nodal, mut vertex, all) = networks_residual(model);
        report.error_after = relative(&all, &total);
        if variant == MapVariant::Consistent && report.error_after > report.error_before.max(1e-9) {
            // an infeasible map that made things worse: no map at all (the
            // source's variant is kept as published, for comparison)
            for (set, slots) in [sets::NODAL, sets::VERTEX].into_iter().zip(saved) {
                for (index, law) in slots.into_iter().enumerate() {
                    if let Some(law) = law {
                        set_law(model, set, index, law);
                    }
                }
            }
            let back;
            (nodal, vertex, back) = networks_residual(model);
            report.error_after = relative(&back, &total);
            report.fell_back = true;
        }
        if networks != MapNetworks::Full {
            let rest: Vec<f64> = vertex.iter().zip(&fixed).map(|(a, b)| a + b).collect();
            report.nodal_error_after = Some(relative(&nodal, &pad(&targets.nodal)));
            report.vertex_error_after = Some(relative(&rest, &pad(&targets.rest)));
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Gram matrix the slots assemble is `B Bᵀ`, entry by entry, on
    /// the hybrid S5 network (vertex bars share nodes between their ends).
    #[test]
    fn gram_slots_assemble_b_bt() {
        let scene = crate::scenes::stretch::Stretch::s5(1.0, 0.1, 0.0);
        let points = crate::tissue::points::perturbed_grid(scene.grid, scene.amplitude, 3);
        let tissue = Tissue::new(points, scene.spec.clone()).unwrap();
        let model = tissue.build_model().unwrap();
        let u = tissue.initial_state();
        let cols = columns(&model, &u, true, true).unwrap();
        assert!(
            cols.iter().any(|c| c.rows.len() == 8),
            "vertex bars over 4 nodes"
        );
        let mut gram = Gram::new(&cols, u.len(), None).unwrap();
        let pinned = vec![false; cols.len()];
        // assemble through the slots (multipliers fills `values`)
        let rhs = vec![0.0; u.len()];
        gram.multipliers(&cols, &pinned, &rhs).unwrap();
        let n = gram.order.len();
        let mut dense = vec![0.0; n * n];
        for c in &cols {
            for &(r, v) in &c.rows {
                for &(s, w) in &c.rows {
                    dense[gram.touched[r] * n + gram.touched[s]] += v * w;
                }
            }
        }
        let pattern = gram.chol.pattern();
        let mut seen = 0;
        for col in 0..n {
            for (k, row) in pattern.col_range(col).zip(pattern.row_idx_of_col(col)) {
                assert!(row >= col);
                let expected = dense[row * n + col];
                assert!(
                    (gram.values[k] - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
                    "({row}, {col}): {} vs {expected}",
                    gram.values[k]
                );
                seen += usize::from(expected != 0.0);
            }
        }
        // every nonzero of the lower triangle is in the pattern
        let nonzero = (0..n)
            .flat_map(|c| (c..n).map(move |r| (r, c)))
            .filter(|&(r, c)| dense[r * n + c] != 0.0)
            .count();
        assert_eq!(seen, nonzero);
    }

    /// A map kept across remodelling steps inherits its Gram ordering on
    /// the next topology and maps the same rest lengths as a one-off map.
    #[test]
    fn a_kept_map_inherits_its_ordering_and_maps_the_same() {
        use crate::remodel::{RestPolicy, remesh};
        let scene = crate::scenes::stretch::Stretch::s5(1.0, 0.1, 0.0);
        let points = crate::tissue::points::perturbed_grid(scene.grid, scene.amplitude, 5);
        let tissue = Tissue::new(points, scene.spec.clone()).unwrap();
        let model = tissue.build_model().unwrap();
        let sheared = |s: f64| {
            let mut u = tissue.initial_state();
            for i in 0..tissue.nodes.len() {
                u[2 * i] += s * tissue.nodes[i][1];
            }
            u
        };
        let mut mapper = EquilibriumMap::new();
        let mut rests = Vec::new();
        for (shear, kept) in [(0.3, true), (0.45, true), (0.45, false)] {
            let u = sheared(shear);
            let targets = MapTargets::record(&tissue, &model, &u);
            let mut r = remesh(&tissue, &model, &u, RestPolicy::Refresh)
                .unwrap()
                .expect("the shear changes neighbours");
            let report = if kept {
                mapper.map(
                    &mut r.model,
                    &r.state,
                    &targets,
                    MapNetworks::Full,
                    MapVariant::Consistent,
                )
            } else {
                map_rest_lengths(
                    &mut r.model,
                    &r.state,
                    &targets,
                    MapNetworks::Full,
                    MapVariant::Consistent,
                )
            }
            .unwrap();
            assert!(report.error_after < 1e-8, "{report:?}");
            let stats = mapper.grams[0].as_ref().unwrap().stats();
            if kept {
                assert_eq!(stats.inherited, shear > 0.3);
            }
            let cols = columns(&r.model, &r.state, true, true).unwrap();
            rests.push(
                cols.iter()
                    .map(|c| c.law.committed_rest().unwrap())
                    .collect::<Vec<_>>(),
            );
        }
        assert_ne!(rests[0].len(), 0);
        for (a, b) in rests[1].iter().zip(&rests[2]) {
            assert!((a - b).abs() <= 1e-9 * a.abs(), "{a} vs {b}");
        }
    }
}
