//! The local map (issue #38, item 4): the Equilibrium-Preserving Map
//! restricted to the bars within a few topological rings of a topology
//! change, the rest of the network held at its transferred rest lengths.
//!
//! The global map's matrix `B Bᵀ` has the tangent's size and pattern, so
//! one map costs a factorisation the size of the tissue's even when a
//! step flipped a handful of edges. Away from the changes the transferred
//! forces already balance the old ones (a surviving bar keeps its law, at
//! the same positions), so what the map has to correct lives where the
//! topology changed. The local map's unknowns are the forces of the bars
//! within `rings` rings of the *seeds* — the nodes of the triangles born
//! or died ([`changed_nodes`]) and every DOF where the transferred state
//! does not match its target to `SEED_TOL` — and its rows those the
//! local bars touch; the held bars' forces move to the target side. Its
//! cost then scales with the changed bars, not with the tissue (a fresh
//! ordering of a small Gram matrix instead of an inherited one of the
//! tissue's size).
//!
//! Rings are counted over bars, either network: ring 1 is every bar that
//! touches a seed's DOFs, ring `k + 1` every bar that touches a DOF of a
//! ring-`k` bar. A nodal bar reaches its two nodes, a vertex bar the
//! nodes of its two triangles (and their `ξ`).

use super::active_set::{Forces, solve_forces};
use super::columns::{Column, Net, columns, held_forces};
use super::{MapError, MapVariant};
use crate::model::Model;
use crate::solver::{FactorStorage, OrderingState};
use crate::tissue::TissueSets;
use crate::topology::TopologyDiff;

/// Which bars a map may change.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum MapScope {
    /// Every bar of the mapped networks (spec §8 as written).
    #[default]
    Global,
    /// The bars within `rings ≥ 1` rings of the changes; the others are
    /// held at their transferred rest lengths.
    Local {
        /// Rings of bars around the seeds.
        rings: usize,
    },
}

impl MapScope {
    /// The local map's rings when none are given. On the first
    /// remodelled step of S5 remodelled at 10³, 10⁴ and 10⁵ cells
    /// (`monolayer bench --local-map`, 2026-12-25) both maps match the
    /// forces to round-off (relative error 2·10⁻¹⁵–2·10⁻¹⁴), and the bar
    /// forces differ from the global map's by 0.27–0.57 % RMS, 6–12 % at
    /// most, of the mean bar force (1 ring: 0.6–1.2 %, 23–41 %; 4 rings:
    /// 0.12–0.25 %, 2–4 %); the map's time hardly grows with the rings
    /// (at 10⁵ cells 0.35 s at 1 ring, 0.47 s at 2, 0.68 s at 4, against
    /// 7.2 s for the global map on a loaded machine).
    pub const DEFAULT_RINGS: usize = 2;

    /// The local scope with [`MapScope::DEFAULT_RINGS`].
    pub const LOCAL: MapScope = MapScope::Local {
        rings: Self::DEFAULT_RINGS,
    };

    /// Checks the rings (at least 1: a local map of no bars maps nothing).
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            MapScope::Local { rings: 0 } => Err(
                "a local map needs at least 1 ring of bars around the changes (map_rings ≥ 1)"
                    .into(),
            ),
            _ => Ok(()),
        }
    }
}

/// A seed DOF's transferred force differs from its target by more than
/// this, relative to `max(‖r‖, 1)`: the rows left out below it add at most
/// `√(rows) · 10⁻¹²` to the map's relative force error (`3 · 10⁻¹⁰` at
/// 10⁵ cells).
pub(super) const SEED_TOL: f64 = 1e-12;

/// The nodes of the triangles `diff` says were born or died: every node
/// whose bars, vertices or cell a topology change altered.
pub fn changed_nodes(diff: &TopologyDiff) -> Vec<usize> {
    let mut nodes: Vec<usize> = diff
        .triangles_born
        .iter()
        .chain(&diff.triangles_died)
        .flatten()
        .chain(diff.edges_born.iter().chain(&diff.edges_died).flatten())
        .map(|&i| i as usize)
        .collect();
    nodes.sort_unstable();
    nodes.dedup();
    nodes
}

/// The bars a local map changes, per network (nodal, vertex) by index.
pub(super) struct Region {
    /// `local[net][index]`: whether the bar is mapped.
    pub local: [Vec<bool>; 2],
}

impl Region {
    /// Whether bar `index` of network `net` is mapped.
    pub fn keeps(&self, net: Net, index: usize) -> bool {
        self.local[usize::from(net == Net::Vertex)][index]
    }

    /// Bars mapped and held, of the networks asked for.
    pub fn counts(&self, nodal: bool, vertex: bool) -> (usize, usize) {
        let mut counts = (0, 0);
        for (on, net) in [(nodal, &self.local[0]), (vertex, &self.local[1])] {
            if on {
                let mapped = net.iter().filter(|l| **l).count();
                counts.0 += mapped;
                counts.1 += net.len() - mapped;
            }
        }
        counts
    }
}

/// Which bars touch which DOFs, grouped by node (a `ξ` DOF is a group of
/// its own): what a local map walks its rings over.
pub(super) struct Incidence {
    /// Nodal bars (their ids come first, the vertex bars' after).
    nodal: usize,
    /// Per bar id, from `bar_start[b]`: its DOFs.
    bar_start: Vec<usize>,
    bar_dofs: Vec<u32>,
    node_dofs: usize,
    /// Group → bar ids (CSR).
    start: Vec<usize>,
    incident: Vec<u32>,
}

impl Incidence {
    /// `bars[net][index]` each bar's DOFs, `node_dofs` the node DOFs (2
    /// per node, first: the map is planar), `ndofs` all DOFs.
    pub fn new(bars: [Vec<&[u32]>; 2], ndofs: usize, node_dofs: usize) -> Self {
        let mut bar_start = vec![0usize];
        let mut bar_dofs = Vec::new();
        for dofs in bars.iter().flatten() {
            bar_dofs.extend_from_slice(dofs);
            bar_start.push(bar_dofs.len());
        }
        let mut this = Self {
            nodal: bars[0].len(),
            bar_start,
            bar_dofs,
            node_dofs,
            start: Vec::new(),
            incident: Vec::new(),
        };
        let groups = node_dofs / 2 + ndofs.saturating_sub(node_dofs);
        let mut start = vec![0usize; groups + 1];
        for b in 0..this.bar_start.len() - 1 {
            this.groups_of(this.dofs(b), |g| start[g + 1] += 1);
        }
        for g in 0..groups {
            start[g + 1] += start[g];
        }
        let mut fill = start.clone();
        let mut incident = vec![0u32; start[groups]];
        for b in 0..this.bar_start.len() - 1 {
            this.groups_of(this.dofs(b), |g| {
                incident[fill[g]] = b as u32;
                fill[g] += 1;
            });
        }
        (this.start, this.incident) = (start, incident);
        this
    }

    fn dofs(&self, b: usize) -> &[u32] {
        &self.bar_dofs[self.bar_start[b]..self.bar_start[b + 1]]
    }

    fn group(&self, d: usize) -> usize {
        if d < self.node_dofs {
            d / 2
        } else {
            self.node_dofs / 2 + (d - self.node_dofs)
        }
    }

    /// Each group of `dofs` once (a node's components are adjacent in an
    /// element's DOFs, and an element reads each DOF once).
    fn groups_of(&self, dofs: &[u32], mut visit: impl FnMut(usize)) {
        let mut last = usize::MAX;
        for &d in dofs {
            let g = self.group(d as usize);
            if g != last {
                visit(g);
                last = g;
            }
        }
    }

    /// The bars within `rings` rings of the `seeds` (DOFs, repeats
    /// allowed).
    pub fn region(&self, seeds: &[usize], rings: usize) -> Region {
        let groups = self.start.len() - 1;
        let n0 = self.nodal;
        let mut reached = vec![false; groups];
        let mut frontier: Vec<usize> = Vec::new();
        for &d in seeds {
            let g = self.group(d);
            if g < groups && !reached[g] {
                reached[g] = true;
                frontier.push(g);
            }
        }
        let n1 = self.bar_start.len() - 1 - n0;
        let mut local = [vec![false; n0], vec![false; n1]];
        for _ in 0..rings {
            let mut next = Vec::new();
            for &g in &frontier {
                for &b in &self.incident[self.start[g]..self.start[g + 1]] {
                    let b = b as usize;
                    let slot = if b < n0 {
                        &mut local[0][b]
                    } else {
                        &mut local[1][b - n0]
                    };
                    if *slot {
                        continue;
                    }
                    *slot = true;
                    self.groups_of(self.dofs(b), |h| {
                        if !reached[h] {
                            reached[h] = true;
                            next.push(h);
                        }
                    });
                }
            }
            frontier = next;
        }
        Region { local }
    }
}

/// A local map's problem grows its rings (doubling them) while its bars
/// cannot match their target; once its rings hold this share of the
/// problem's bars it is solved over all of them (the global map's
/// problem).
const GLOBAL_SHARE: f64 = 0.5;

/// A local problem that cannot match its target stops growing its rings
/// when doubling them lowers its imbalance by less than this share.
const PLATEAU: f64 = 1e-3;

/// One problem solved over the bars a scope gives.
pub(super) struct Scoped {
    pub cols: Vec<Column>,
    /// `None`: no bar to map.
    pub forces: Option<Forces>,
    /// Bars held.
    pub held: usize,
    /// The rings it took (`None`: all bars).
    pub rings: Option<usize>,
}

/// Solves the problem of the networks asked for (`nodal`, `vertex`)
/// against `target`: over every bar (`local = None`), or over the bars
/// within the rings of the seeds, the held bars' forces moved to the
/// target side — growing the rings while the bars cannot match their
/// target (see [`GLOBAL_SHARE`]).
#[allow(clippy::too_many_arguments)]
pub(super) fn solve_scoped(
    local: Option<(&Incidence, &[usize], usize)>,
    model: &Model,
    sets: &TissueSets,
    u: &[f64],
    nodal: bool,
    vertex: bool,
    target: &[f64],
    variant: MapVariant,
    gram: &mut Option<OrderingState>,
    storage: &mut FactorStorage,
) -> Result<Scoped, MapError> {
    let global = |gram: &mut Option<OrderingState>, storage: &mut FactorStorage| {
        let cols = columns(model, sets, u, nodal, vertex, &|_, _| true)?;
        let forces = match cols.is_empty() {
            true => None,
            false => Some(solve_forces(&cols, target, variant, gram, storage)?),
        };
        Ok(Scoped {
            cols,
            forces,
            held: 0,
            rings: None,
        })
    };
    let Some((incidence, seeds, mut rings)) = local else {
        return global(gram, storage);
    };
    // the last problem that could not match its target, and its imbalance
    let mut last: Option<Scoped> = None;
    loop {
        let region = incidence.region(seeds, rings);
        let (mapped, held) = region.counts(nodal, vertex);
        if mapped as f64 >= GLOBAL_SHARE * (mapped + held) as f64 {
            return global(gram, storage);
        }
        let keep = |net: Net, index: usize| region.keeps(net, index);
        let cols = columns(model, sets, u, nodal, vertex, &keep)?;
        if cols.is_empty() {
            return Ok(Scoped {
                cols,
                forces: None,
                held,
                rings: Some(rings),
            });
        }
        let mut less_held = held_forces(model, sets, u, nodal, vertex, &keep)?;
        less_held
            .iter_mut()
            .zip(target)
            .for_each(|(h, t)| *h = t - *h);
        // a small matrix of its own each time: a fresh ordering
        let forces = solve_forces(&cols, &less_held, variant, &mut None, storage)?;
        let done = forces.consistent;
        let this = Scoped {
            cols,
            forces: Some(forces),
            held,
            rings: Some(rings),
        };
        if done {
            return Ok(this);
        }
        // an imbalance that twice the rings no longer lower by PLATEAU is
        // what no bar can carry (the global map leaves it too)
        let left = |s: &Scoped| s.forces.as_ref().map_or(f64::INFINITY, |f| f.imbalance);
        if let Some(before) = last.take()
            && left(&this) >= (1.0 - PLATEAU) * left(&before)
        {
            return Ok(if left(&this) <= left(&before) {
                this
            } else {
                before
            });
        }
        last = Some(this);
        rings *= 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A chain of 5 nodes (2 DOFs each) joined by 4 nodal bars: one ring
    /// around node 2 is its two bars, two rings reach every bar.
    #[test]
    fn rings_grow_by_one_bar_around_the_seeds() {
        let dofs: Vec<[u32; 4]> = (0..4u32)
            .map(|i| [2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3])
            .collect();
        let incidence = Incidence::new([dofs.iter().map(|d| &d[..]).collect(), Vec::new()], 10, 10);
        let one = incidence.region(&[4, 5], 1);
        assert_eq!(one.local[0], [false, true, true, false]);
        assert_eq!(one.counts(true, true), (2, 2));
        let two = incidence.region(&[5], 2);
        assert_eq!(two.local[0], [true; 4]);
        assert!(MapScope::Local { rings: 0 }.validate().is_err());
        assert!(MapScope::LOCAL.validate().is_ok());
    }
}
