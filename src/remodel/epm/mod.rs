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

//!
//! Files: `columns.rs` (the mapped bars, `B`'s columns), `gram.rs` (`B Bᵀ`
//! and the source's normal equations), `active_set.rs` (the force
//! problems), this file (targets, reports, the map's orchestration).

mod active_set;
mod columns;
mod gram;
mod local;
mod regularisation;

pub use local::{MapScope, changed_nodes};
pub use regularisation::{Criterion, Prior, Regularisation};

use crate::assembly::residual_of;
use crate::model::Model;
use crate::solver::{FactorStorage, OrderingState};
use crate::tissue::{Tissue, TissueLaw, TissueSets};
#[cfg(test)]
use columns::columns;
use columns::{Net, bar_dofs, set_law};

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
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MapVariant {
    /// Consistent with the element law; minimum-norm force correction.
    Consistent,
    /// Consistent with the element law; the force correction regularised
    /// against the size of the change its [`Prior`] measures (every force
    /// alike, or the stiffness-weighted change of the transferred rest
    /// lengths), its weight chosen by its [`Criterion`] (see
    /// [`Regularisation`] and docs/STABILITY.md): what a near-mechanism
    /// cannot carry is left to Newton instead of being matched by large
    /// forces.
    Regularised(Regularisation),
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
    /// Records the targets of `model` (the tissue's) at its converged
    /// state `u` (only node DOFs survive a topology change).
    pub fn record(tissue: &Tissue, model: &Model, u: &[f64]) -> Self {
        let n = tissue.dofs.dim() * tissue.nodes.len();
        let is_nodal = |k: usize| tissue.sets.nodal.iter().any(|h| h.index() == k);
        let nodal = residual_of(model, u, is_nodal);
        let rest = residual_of(model, u, |k| !is_nodal(k));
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
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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
    /// Regularised map: the relative weight `a` (of `α = a · mean diag
    /// B W Bᵀ`) its criterion chose — the largest over the problems of a
    /// split map; `None` for the other variants.
    pub weight: Option<f64>,
    /// Whether the bar forces matched the target exactly with positive rest
    /// lengths: every linear problem consistent (relative residual ≤ 1e-9),
    /// bars held at the compression bound included (consistent map); for
    /// the source's map, also no rest length non-positive. Only then is
    /// `error_after` at round-off level.
    pub feasible: bool,
    /// Local map ([`MapScope::Local`]): the bars held at their transferred
    /// rest lengths (0 for a global map).
    #[serde(default)]
    pub held: usize,
    /// Local map: the most rings a problem took (its rings grow while its
    /// bars cannot match the target); `None` when a problem was solved
    /// over all its bars, or for a global map.
    #[serde(default)]
    pub rings: Option<usize>,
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
    /// A regularisation's parameter is out of range.
    #[error("the map's regularisation: {0}")]
    Parameter(String),
}

/// Split map: total equilibrium error above which the full correction runs.
const CORRECTION_TOL: f64 = 1e-9;

pub(super) fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn relative(g: &[f64], r: &[f64]) -> f64 {
    let d: Vec<f64> = g.iter().zip(r).map(|(a, b)| a - b).collect();
    norm(&d) / norm(r).max(1.0)
}

/// Maps the rest lengths of `model` (the sets `sets`, on the new topology,
/// at state `u`) so that its nodal forces match `targets`, in place — a
/// one-off [`EquilibriumMap::map`].
pub fn map_rest_lengths(
    sets: &TissueSets,
    model: &mut Model,
    u: &[f64],
    targets: &MapTargets,
    networks: MapNetworks,
    variant: MapVariant,
) -> Result<MapReport, MapError> {
    EquilibriumMap::default().map(sets, model, u, targets, networks, variant)
}

/// The static force `k(l/L − 1)/L` of every bar of the first nodal and
/// vertex branches at the state `u`, nodal bars first — what two maps of
/// the same input are compared by (`monolayer bench --local-map`).
pub fn bar_forces(sets: &TissueSets, model: &Model, u: &[f64]) -> Result<Vec<f64>, MapError> {
    Ok(columns::columns(model, sets, u, true, true, &|_, _| true)?
        .iter()
        .map(|c| c.law.static_tension(c.length).unwrap_or(0.0))
        .collect())
}

/// The map for a run that remodels again and again: each mapping problem
/// (full, nodal network, vertex network) keeps the ordering of its last
/// Gram analysis, and the next map of that kind inherits it
/// ([`crate::solver::SparseCholesky::with_ordering`]) — a topology change alters `B Bᵀ`
/// only locally, and the ordering costs more than the rest of the analysis
/// on small tissues. The result is the same as [`map_rest_lengths`]'s to
/// round-off (which a network with near-mechanisms can amplify, see
/// docs/STABILITY.md).
#[derive(Default)]
pub struct EquilibriumMap {
    /// Per problem kind (both networks, vertex only, nodal only).
    grams: [Option<OrderingState>; 3],
    /// A factor's storage for the next Gram analysis, and where the last
    /// one leaves its own ([`EquilibriumMap::lend_storage`]).
    storage: FactorStorage,
}

impl EquilibriumMap {
    /// A map with nothing to inherit yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The orderings it would pass on, per problem kind — what a
    /// checkpoint saves.
    pub fn orderings(&self) -> &[Option<OrderingState>; 3] {
        &self.grams
    }

    /// A map that passes on `orderings` (those of [`EquilibriumMap::orderings`]).
    pub fn with_orderings(orderings: [Option<OrderingState>; 3]) -> Self {
        Self {
            grams: orderings,
            storage: FactorStorage::default(),
        }
    }

    /// Gives the next maps a factor's storage to factorise their Gram
    /// matrices in — from a system about to be replaced
    /// ([`crate::system::System::take_factor_storage`]); the last map
    /// leaves its own here, for [`EquilibriumMap::take_storage`] to hand
    /// to the new system ([`crate::system::System::rebuilt_in`]).
    pub fn lend_storage(&mut self, storage: FactorStorage) {
        self.storage = storage;
    }

    /// The storage [`EquilibriumMap::lend_storage`] gave, or the last
    /// map's.
    pub fn take_storage(&mut self) -> FactorStorage {
        std::mem::take(&mut self.storage)
    }

    /// [`map_rest_lengths`], inheriting the orderings of the previous map.
    pub fn map(
        &mut self,
        sets: &TissueSets,
        model: &mut Model,
        u: &[f64],
        targets: &MapTargets,
        networks: MapNetworks,
        variant: MapVariant,
    ) -> Result<MapReport, MapError> {
        self.map_in(
            sets,
            model,
            u,
            targets,
            networks,
            variant,
            MapScope::Global,
            &[],
        )
    }

    /// [`EquilibriumMap::map`] over the bars `scope` says: a local map
    /// ([`MapScope::Local`]) changes only the bars within its rings of the
    /// `changed` nodes ([`changed_nodes`]) and of every DOF whose
    /// transferred force is off its target, and holds the others. A
    /// global map inherits its orderings; a local one analyses its small
    /// Gram matrices afresh and leaves the inherited orderings alone.
    #[allow(clippy::too_many_arguments)]
    pub fn map_in(
        &mut self,
        sets: &TissueSets,
        model: &mut Model,
        u: &[f64],
        targets: &MapTargets,
        networks: MapNetworks,
        variant: MapVariant,
        scope: MapScope,
        changed: &[usize],
    ) -> Result<MapReport, MapError> {
        if let MapVariant::Regularised(r) = variant {
            r.criterion.validate().map_err(MapError::Parameter)?;
        }
        scope.validate().map_err(MapError::Parameter)?;
        let mut fresh: [Option<OrderingState>; 3] = Default::default();
        let grams = match scope {
            MapScope::Global => &mut self.grams,
            MapScope::Local { .. } => &mut fresh,
        };
        let n = u.len();
        let pad = |v: &[f64]| {
            let mut t = v.to_vec();
            t.resize(n, 0.0);
            t
        };
        let total = pad(&targets.total());
        // what is not mapped (areas, ξ-penalties, a user's sets) stays as it
        // is: assembled once (areas are the costly elements), the bars' part
        // per network
        let is_nodal = |k: usize| sets.nodal.iter().any(|h| h.index() == k);
        let is_vertex = |k: usize| sets.vertex.iter().any(|h| h.index() == k);
        let fixed = residual_of(model, u, |k| !is_nodal(k) && !is_vertex(k));
        let networks_residual = |model: &Model| {
            let nodal = residual_of(model, u, is_nodal);
            let vertex = residual_of(model, u, is_vertex);
            let all: Vec<f64> = nodal
                .iter()
                .zip(&vertex)
                .zip(&fixed)
                .map(|((a, b), c)| a + b + c)
                .collect();
            (nodal, vertex, all)
        };
        let (nodal_before, vertex_before, all_before) = networks_residual(model);
        let error_before = relative(&all_before, &total);
        // both networks together carry the total less what is not mapped
        let full_target: Vec<f64> = total.iter().zip(&fixed).map(|(a, b)| a - b).collect();
        // a local map: the seeds (the changed nodes, and every DOF whose
        // transferred force is off its target) and the bars around them
        let local = match scope {
            MapScope::Global => None,
            MapScope::Local { rings } => {
                let node_dofs = targets.nodal.len();
                let tol = local::SEED_TOL * norm(&total).max(1.0);
                let off = |a: &[f64], b: &[f64]| -> Vec<usize> {
                    a.iter()
                        .zip(b)
                        .enumerate()
                        .filter(|(_, (x, y))| (*x - *y).abs() > tol)
                        .map(|(d, _)| d)
                        .collect()
                };
                // off the total, and off each network's own target (a
                // split map's problems)
                let mut seeds = off(&all_before, &total);
                if networks != MapNetworks::Full {
                    let rest_now: Vec<f64> = vertex_before
                        .iter()
                        .zip(&fixed)
                        .map(|(a, b)| a + b)
                        .collect();
                    seeds.extend(off(&nodal_before, &pad(&targets.nodal)));
                    seeds.extend(off(&rest_now, &pad(&targets.rest)));
                }
                // (the map is planar: 2 DOFs per node, first)
                seeds.extend(
                    changed
                        .iter()
                        .flat_map(|&i| [2 * i, 2 * i + 1])
                        .filter(|&d| d < node_dofs),
                );
                let incidence =
                    local::Incidence::new(bar_dofs(model, sets, true, true), n, node_dofs);
                Some((incidence, seeds, rings))
            }
        };
        let local = local.as_ref().map(|(i, s, r)| (i, &s[..], *r));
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
        // the plain split's two problems are independent — the nodal
        // target is not the vertex problem's remainder, and neither network's
        // columns depend on the other's laws — so they are solved at once,
        // each factorisation on its own core, and their results taken in
        // order below (the same numbers as one after the other)
        let mut presolved = std::collections::VecDeque::new();
        if networks == MapNetworks::Split {
            debug_assert!(matches!(problems[..], [(false, true, _), (true, false, _)]));
            let [_, vertex_gram, nodal_gram] = &mut *grams;
            let storage = &mut self.storage;
            let mut spare = FactorStorage::default();
            let model = &*model;
            let solve = |nodal: bool,
                         target: &[f64],
                         gram: &mut Option<OrderingState>,
                         storage: &mut FactorStorage| {
                local::solve_scoped(
                    local, model, sets, u, nodal, !nodal, target, variant, gram, storage,
                )
            };
            let (vertex_solved, nodal_solved) = rayon::join(
                || solve(false, &problems[0].2, vertex_gram, storage),
                || solve(true, &problems[1].2, nodal_gram, &mut spare),
            );
            presolved.push_back(vertex_solved?);
            presolved.push_back(nodal_solved?);
        }
        let mut problems = std::collections::VecDeque::from(problems);
        let mut correction = false;
        while let Some((nodal, vertex, mut target)) = problems.pop_front() {
            if let (true, false, Some(extra), true) = (nodal, vertex, &unmatched, balanced) {
                target.iter_mut().zip(extra).for_each(|(t, e)| *t += e);
            }
            let kind = match (nodal, vertex) {
                (true, true) => 0,
                (false, true) => 1,
                _ => 2,
            };
            let solved = match presolved.pop_front() {
                Some(done) => done,
                None => local::solve_scoped(
                    local,
                    model,
                    sets,
                    u,
                    nodal,
                    vertex,
                    &target,
                    variant,
                    &mut grams[kind],
                    &mut self.storage,
                )?,
            };
            if let Some(forces) = solved.forces {
                let cols = solved.cols;
                if !correction {
                    report.held += solved.held;
                    report.rings = report.rings.max(solved.rings);
                }
                if !correction {
                    report.feasible &= forces.consistent;
                    report.bars += cols.len();
                }
                if let Some(w) = forces.weight {
                    report.weight = Some(report.weight.map_or(w, |v: f64| v.max(w)));
                }
                for (c, (rest, infeasible)) in cols.iter().zip(forces.rests) {
                    let slots = &mut saved[usize::from(c.net == Net::Vertex)];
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
                    set_law(model, sets, c.net, c.index, law);
                }
            }
            if vertex && !nodal {
                let g = residual_of(model, u, is_vertex);
                let mut rest: Vec<f64> = target.iter().zip(&g).map(|(t, g)| t - g).collect();
                rest.truncate(targets.nodal.len());
                report.transferred = norm(&rest) / norm(&total).max(1.0);
                unmatched = Some(rest);
            }
            if balanced && nodal && !vertex && !correction && variant != MapVariant::Source {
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
        if variant != MapVariant::Source && report.error_after > report.error_before.max(1e-9) {
            // an infeasible map that made things worse: no map at all (the
            // source's variant is kept as published, for comparison)
            for (net, slots) in [Net::Nodal, Net::Vertex].into_iter().zip(saved) {
                for (index, law) in slots.into_iter().enumerate() {
                    if let Some(law) = law {
                        set_law(model, sets, net, index, law);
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
    use approx::{abs_diff_eq, assert_relative_eq};

    /// The Gram matrix the slots assemble is `B Bᵀ`, entry by entry, on
    /// the hybrid S5 network (vertex bars share nodes between their ends).
    #[test]
    fn gram_slots_assemble_b_bt() {
        let scene = crate::scenes::stretch::Stretch::s5(1.0, 0.1, 0.0);
        let points = crate::tissue::points::perturbed_grid(scene.grid, scene.amplitude, 3);
        let mut tissue = Tissue::new(points, scene.spec.clone()).unwrap();
        let model = tissue.build_model().unwrap();
        let u = tissue.initial_state();
        let cols = columns(&model, &tissue.sets, &u, true, true, &|_, _| true).unwrap();
        assert!(
            cols.iter().any(|c| c.rows.len() == 8),
            "vertex bars over 4 nodes"
        );
        let mut gram = gram::Gram::new(&cols, u.len(), None, FactorStorage::default()).unwrap();
        let pinned = vec![false; cols.len()];
        // assemble through the slots
        gram.assemble(&cols, &pinned, &vec![1.0; cols.len()]);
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
                    abs_diff_eq!(
                        gram.values[k],
                        expected,
                        epsilon = 1e-12 * (1.0 + expected.abs())
                    ),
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

    /// On a consistent full map (a sheared S5: the new bars can carry the
    /// old forces) the discrepancy principle matches them: the force prior
    /// gives the minimum-norm map's rest lengths, the rest-length prior
    /// other ones (its stiff vertex bars take the correction) that match
    /// as well.
    #[test]
    fn a_regularised_map_matches_a_consistent_problem() {
        use crate::remodel::{RestPolicy, remesh};
        let scene = crate::scenes::stretch::Stretch::s5(1.0, 0.1, 0.0);
        let points = crate::tissue::points::perturbed_grid(scene.grid, scene.amplitude, 5);
        let mut tissue = Tissue::new(points, scene.spec.clone()).unwrap();
        let model = tissue.build_model().unwrap();
        let mut u = tissue.initial_state();
        for i in 0..tissue.nodes.len() {
            u[tissue.dofs.node(i, 0)] += 0.3 * tissue.nodes[i][1];
        }
        let targets = MapTargets::record(&tissue, &model, &u);
        let mapped = |variant| {
            let mut r = remesh(&tissue, &model, &u, RestPolicy::Refresh)
                .unwrap()
                .expect("the shear changes neighbours");
            let report = map_rest_lengths(
                &r.tissue.sets,
                &mut r.model,
                &r.state,
                &targets,
                MapNetworks::Full,
                variant,
            )
            .unwrap();
            let cols =
                columns(&r.model, &r.tissue.sets, &r.state, true, true, &|_, _| true).unwrap();
            let rests: Vec<f64> = cols
                .iter()
                .map(|c| c.law.committed_rest().unwrap())
                .collect();
            (report, rests)
        };
        let (plain, reference) = mapped(MapVariant::Consistent);
        assert!(
            plain.error_after < 1e-8 && plain.error_before > 1e-2,
            "{plain:?}"
        );
        let discrepancy = |prior| {
            MapVariant::Regularised(Regularisation {
                prior,
                criterion: Criterion::Discrepancy(1.1),
            })
        };
        let (forces, same) = mapped(discrepancy(Prior::Forces));
        assert!(forces.error_after < 1e-8, "{forces:?}");
        assert!(forces.weight.unwrap() < 1e-8, "{forces:?}");
        for (a, b) in reference.iter().zip(&same) {
            assert_relative_eq!(a, b, max_relative = 1e-6);
        }
        let (stiff, other) = mapped(discrepancy(Prior::RestLengths));
        assert!(stiff.error_after < 1e-8, "{stiff:?}");
        let moved = reference
            .iter()
            .zip(&other)
            .map(|(a, b)| (b / a - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(moved > 1e-3, "the prior changed nothing: {moved}");
        // a factor not above 1 is an error naming it
        let bad = MapVariant::Regularised(Regularisation {
            prior: Prior::Forces,
            criterion: Criterion::Discrepancy(1.0),
        });
        let mut again = tissue.build_model().unwrap();
        let e = map_rest_lengths(
            &tissue.sets,
            &mut again,
            &u,
            &targets,
            MapNetworks::Full,
            bad,
        );
        assert!(matches!(e, Err(MapError::Parameter(m)) if m.contains("factor")));
    }

    /// A map kept across remodelling steps inherits its Gram ordering on
    /// the next topology and maps the same rest lengths as a one-off map.
    #[test]
    fn a_kept_map_inherits_its_ordering_and_maps_the_same() {
        use crate::remodel::{RestPolicy, remesh};
        let scene = crate::scenes::stretch::Stretch::s5(1.0, 0.1, 0.0);
        let points = crate::tissue::points::perturbed_grid(scene.grid, scene.amplitude, 5);
        let mut tissue = Tissue::new(points, scene.spec.clone()).unwrap();
        let model = tissue.build_model().unwrap();
        let sheared = |s: f64| {
            let mut u = tissue.initial_state();
            for i in 0..tissue.nodes.len() {
                u[tissue.dofs.node(i, 0)] += s * tissue.nodes[i][1];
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
                    &r.tissue.sets,
                    &mut r.model,
                    &r.state,
                    &targets,
                    MapNetworks::Full,
                    MapVariant::Consistent,
                )
            } else {
                map_rest_lengths(
                    &r.tissue.sets,
                    &mut r.model,
                    &r.state,
                    &targets,
                    MapNetworks::Full,
                    MapVariant::Consistent,
                )
            }
            .unwrap();
            assert!(report.error_after < 1e-8, "{report:?}");
            let state = mapper.grams[0].as_ref().unwrap();
            if kept {
                assert_eq!(state.inherited, shear > 0.3);
            }
            let cols =
                columns(&r.model, &r.tissue.sets, &r.state, true, true, &|_, _| true).unwrap();
            rests.push(
                cols.iter()
                    .map(|c| c.law.committed_rest().unwrap())
                    .collect::<Vec<_>>(),
            );
        }
        assert_ne!(rests[0].len(), 0);
        for (a, b) in rests[1].iter().zip(&rests[2]) {
            assert_relative_eq!(a, b, max_relative = 1e-9);
        }
    }
}
