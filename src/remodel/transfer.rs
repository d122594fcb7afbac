//! Re-triangulation between converged steps and the transfer of state to
//! the new topology: surviving bars keep their law and history, relaxed
//! vertices their ξ, cells their reference area; new bars get rest lengths
//! by a policy; new wound-edge vertices are placed on the wound's previous
//! outline (the source's §6.1).

use super::ltensor::LTensors;
use crate::model::Model;
use crate::tissue::planar_points;
use crate::tissue::{AreaTransfer, Relaxed, Tissue, TissueError, WoundEdgeMapping};
use crate::topology::{Topology, TopologyDiff};
use monolayer_elements::nalgebra::SVector;
use std::collections::HashMap;

/// Rest lengths of bars born in a topology change (spec §8, table 4.1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum RestPolicy {
    /// `L = l`: a new bar is born stress-free.
    #[default]
    Refresh,
    /// `L = L_0`: the distance of its ends in the reference configuration.
    Keep,
    /// Nodal bars from the L-tensors of their end nodes (vertex bars
    /// refresh).
    LTensor,
}

/// The tissue on its new topology, with the state carried over.
pub struct Remeshed<const D: usize = 2> {
    /// The new tissue.
    pub tissue: Tissue<D>,
    /// Its model: surviving bars with their old laws and histories.
    pub model: Model,
    /// The state in the new DOF layout.
    pub state: Vec<f64>,
    /// What changed.
    pub diff: TopologyDiff,
    /// Nodal bars born + died.
    pub nodal_events: usize,
    /// Vertex bars born + died.
    pub vertex_events: usize,
    /// How the relaxed wound-edge vertices of new triangles were placed on
    /// the wound's previous outline (all zero without a wound).
    pub wound_edge: WoundEdgeMapping,
}

/// A vertex bar's identity: its two triangles (sorted node triples), in order.
type VertexKey = ([u32; 3], [u32; 3]);

fn sorted(t: [u32; 3]) -> [u32; 3] {
    let mut t = t;
    t.sort_unstable();
    t
}

fn vertex_keys(topo: &Topology) -> Vec<VertexKey> {
    let tris = topo.triangles();
    topo.interior_edges()
        .map(|e| {
            let (a, b) = (
                sorted(tris[e.triangles[0] as usize]),
                sorted(tris[e.triangles[1] as usize]),
            );
            if a <= b { (a, b) } else { (b, a) }
        })
        .collect()
}

fn direction<const D: usize>(p: [f64; D], q: [f64; D]) -> SVector<f64, D> {
    SVector::from(q) - SVector::from(p)
}

fn distance<const D: usize>(p: [f64; D], q: [f64; D]) -> f64 {
    direction(p, q).norm()
}

/// Re-triangulates the nodes at their positions in `u` (the converged state
/// of `old` with its model `old_model`, history committed) and carries the
/// state over. Returns `None` when the topology did not change, or when
/// the new one would split the tissue into more pieces than it has (see
/// `pieces`). On a surface in space the triangulation is that of the
/// current positions' embedding (re-embedded at every remodelling,
/// oriented like the last).
pub fn remesh<const D: usize>(
    old: &Tissue<D>,
    old_model: &Model,
    u: &[f64],
    policy: RestPolicy,
) -> Result<Option<Remeshed<D>>, TissueError> {
    let Some((topology, planar)) = retriangulated(old, u)? else {
        return Ok(None);
    };
    let mut r = remesh_onto(old, old_model, u, topology, policy)?;
    r.tissue.planar = planar;
    Ok(Some(r))
}

/// A new topology and the planar points it was built from.
pub type Retriangulated = (Topology, Vec<[f64; 2]>);

/// The topology [`remesh`] would give `old` at the state `u`, with the
/// planar points it came from; `None` when it is `old`'s own (nothing
/// changed, or the change would tear the tissue apart). It is what a step
/// asks along its path to find where the topology first changes.
pub fn retriangulated<const D: usize>(
    old: &Tissue<D>,
    u: &[f64],
) -> Result<Option<Retriangulated>, TissueError> {
    let n = old.nodes.len();
    let positions: Vec<[f64; D]> = (0..n).map(|i| old.node_position(u, i)).collect();
    let planar = planar_points(&positions, &old.spec, Some(&old.planar))?;
    let Some(topology) = Topology::updated(
        &old.topology,
        &planar,
        old.spec.tol_r,
        old.spec.flip_hysteresis,
    )?
    else {
        return Ok(None);
    };
    // a re-triangulation that tears the tissue apart is no neighbour
    // change: the step keeps its topology
    if pieces(&topology, n) > pieces(&old.topology, n) {
        return Ok(None);
    }
    Ok(Some((topology, planar)))
}

/// The connected pieces of `topology`'s triangles over `n` nodes
/// (triangles sharing a node are connected; a node in no triangle is a
/// piece of its own). A sheet stretched far along one direction has every
/// triangle of low quality, and the boundary filter (MODEL.md §7, `q <
/// tol_r` peeled from the boundary inwards) can eat through it: `s4-keep`
/// with seed 4, re-triangulated after step 99 (`u_x = 19.8`, 2.8 × its
/// length), kept 33 of its 208 triangles, in 77 pieces of its 132 nodes;
/// the bars lost carried most of the energy (7.8 → 0.16), the pieces
/// parted under the grips in step 100, and its remodelling could not embed
/// them. [`remesh`] refuses such a topology (`s4-keep`, seeds 1–5: 3, 0,
/// 0, 2 and 2 refusals).
fn pieces(topology: &Topology, n: usize) -> usize {
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in topology.triangles() {
        for k in 1..3 {
            let (a, b) = (
                root(&mut parent, t[0] as usize),
                root(&mut parent, t[k] as usize),
            );
            parent[a] = b;
        }
    }
    (0..n).filter(|&i| root(&mut parent, i) == i).count()
}

/// [`remesh`] onto a changed `topology` already computed from the nodes'
/// positions in `u` (by [`Topology::updated`] with `old`'s spec): the new
/// tissue (its relaxed set carried over by triangle) and the state.
pub fn remesh_onto<const D: usize>(
    old: &Tissue<D>,
    old_model: &Model,
    u: &[f64],
    topology: Topology,
    policy: RestPolicy,
) -> Result<Remeshed<D>, TissueError> {
    // the relaxed set on the new topology
    let mut spec = old.spec.clone();
    if let Relaxed::Triangles(list) = &spec.relaxed {
        let old_tris = old.topology.triangles();
        let kept = list
            .iter()
            .filter_map(|&t| {
                topology
                    .find_triangle(old_tris[t as usize])
                    .map(|k| k as u32)
            })
            .collect();
        spec.relaxed = Relaxed::Triangles(kept);
    }
    let mut tissue = Tissue::with_topology(old.nodes.clone(), topology, spec, old.area0.clone())?;
    tissue.planar = old.planar.clone();
    rebuild(old, old_model, u, tissue, policy)
}

/// Carries the state of `old` (model `old_model`, converged state `u`) over
/// to `tissue` — a new topology, or the same one with another spec (an
/// ablation relaxing more vertices): node positions, ξ of surviving
/// relaxed vertices, new relaxed vertices on the wound edge placed on the
/// wound's outline in `old` (when `old` has a wound and is not folded: no
/// inverted nodal triangle, no cell of area ≤ 0; see
/// [`Tissue::place_new_wound_edge_vertices`]), other new ones at the
/// barycentre, every surviving bar's law
/// and history (new bars by `policy`), ξ-penalties braking from the
/// carried-over ξ, cells' reference areas by node.
pub fn rebuild<const D: usize>(
    old: &Tissue<D>,
    old_model: &Model,
    u: &[f64],
    tissue: Tissue<D>,
    policy: RestPolicy,
) -> Result<Remeshed<D>, TissueError> {
    let n = old.nodes.len();
    let diff = old.topology.diff(&tissue.topology);
    // state: node positions; ξ of surviving relaxed vertices, barycentres otherwise
    let mut state = u[..old.dofs.dim() * n].to_vec();
    state.resize(tissue.dofs.len(), 1.0 / 3.0);
    let mut new_vertices = Vec::new();
    for (t, tri) in tissue.topology.triangles().iter().enumerate() {
        let Some(d) = tissue.xi_dof[t] else { continue };
        match old.topology.find_triangle(*tri).and_then(|k| old.xi_dof[k]) {
            Some(dk) => {
                state[d] = u[dk];
                state[d + 1] = u[dk + 1];
            }
            None => new_vertices.push(t),
        }
    }
    // new wound-edge vertices on the outline the wound had, unless that
    // state was folded: then the outline crosses itself and bounds no
    // wound (S7 remodelled without this guard: s7-full's projected
    // vertices from folded states end in 38 inverted triangles and Newton
    // fails at step 86), and they start at the barycentre as before
    let folded =
        || old.inverted_triangles(u).unwrap_or(0) + old.nonpositive_cells(u).unwrap_or(0) > 0;
    let outline = (!new_vertices.is_empty())
        .then(|| old.wound_outline(u))
        .flatten()
        .filter(|_| !folded());
    let wound_edge = match outline {
        Some(outline) => tissue.place_new_wound_edge_vertices(&mut state, new_vertices, &outline),
        None => WoundEdgeMapping::default(),
    };
    let mut tissue = tissue;
    if tissue.spec.area_transfer == AreaTransfer::KeepPressure {
        keep_area_pressure(old, u, &mut tissue, &state);
    }
    born_cells_at_rest(&mut tissue, &state);
    // a stress-free model at the current state, then the old laws where bars survive
    let mut model = tissue.build_model_at(&state)?;
    let nodal_events = diff.events();
    transfer_nodal(old, old_model, &tissue, &mut model, &state, policy);
    let vertex_events = transfer_vertex(old, old_model, &tissue, &mut model, &state, policy);
    // the ξ-penalties brake from the carried-over ξ
    if let Some(h) = tissue.sets.xi {
        let relaxed = tissue.xi_dof.iter().flatten();
        for (p, &d) in model[h].elements_mut().iter_mut().zip(relaxed) {
            p.prev = [state[d], state[d + 1]];
        }
    }
    Ok(Remeshed {
        tissue,
        model,
        state,
        diff,
        nodal_events,
        vertex_events,
        wound_edge,
    })
}

/// Sets the reference area of every cell that survives so that its area
/// excess `A − A_0` (the pressure `λ_A (A − A_0)`) is what it was before
/// remodelling; a cell whose ring changed would otherwise jump in pressure
/// with its new vertices. A reference area that would not be positive is
/// left as it was.
fn keep_area_pressure<const D: usize>(
    old: &Tissue<D>,
    u: &[f64],
    tissue: &mut Tissue<D>,
    state: &[f64],
) {
    let old_areas = old.cell_areas(u);
    let new_areas = tissue.cell_areas(state);
    // cells are sorted by node
    let old_cells = old.topology.cells();
    for (c, &area) in tissue.topology.cells().iter().zip(&new_areas) {
        let m = c.node as usize;
        let k = old_cells.binary_search_by_key(&c.node, |o| o.node).ok();
        if let (Some(k), Some(&a0)) = (k, old.area0.get(m)) {
            let reference = area - (old_areas[k] - a0);
            if reference > 0.0
                && let Some(slot) = tissue.area0.get_mut(m)
            {
                *slot = reference;
            }
        }
    }
}

/// A cell the old topology did not have (a node that was not a cell
/// centre) is born at rest: its reference area is its area now — what its
/// area element would take anyway — recorded in [`Tissue::area0`] so that
/// the area changes reported against it are those of the element.
fn born_cells_at_rest<const D: usize>(tissue: &mut Tissue<D>, state: &[f64]) {
    let areas = tissue.cell_areas(state);
    for (c, &area) in tissue.topology.cells().iter().zip(&areas) {
        if let Some(slot) = tissue.area0.get_mut(c.node as usize)
            && !slot.is_finite()
        {
            *slot = area;
        }
    }
}

/// The L-tensors of `old`'s nodes from its first nodal branch at state `u`.
fn fit_ltensors<const D: usize>(old: &Tissue<D>, old_model: &Model, u: &[f64]) -> LTensors<D> {
    let bars = old.sets.nodal.first().into_iter().flat_map(|&h| {
        old_model[h]
            .elements()
            .iter()
            .zip(old.topology.edges())
            .filter_map(|(bar, e)| {
                let rest = bar.law.committed_rest()?;
                let [i, j] = e.nodes.map(|k| k as usize);
                let d = direction(old.node_position(u, i), old.node_position(u, j));
                Some(([i, j], d, rest))
            })
    });
    LTensors::fit_bars(old.nodes.len(), bars)
}

fn transfer_nodal<const D: usize>(
    old: &Tissue<D>,
    old_model: &Model,
    new: &Tissue<D>,
    model: &mut Model,
    u: &[f64],
    policy: RestPolicy,
) {
    let tensors = (policy == RestPolicy::LTensor).then(|| fit_ltensors(old, old_model, u));
    let edges: Vec<[u32; 2]> = new.topology.edges().iter().map(|e| e.nodes).collect();
    for (&old_set, &set) in old.sets.nodal.iter().zip(&new.sets.nodal) {
        let old_bars = old_model[old_set].elements();
        for (bar, nodes) in model[set].elements_mut().iter_mut().zip(&edges) {
            if let Some(old_bar) = old
                .topology
                .find_edge(nodes[0], nodes[1])
                .and_then(|k| old_bars.get(k))
            {
                bar.law = old_bar.law.clone();
                continue;
            }
            let [a, c] = nodes.map(|i| i as usize);
            let d = direction(new.node_position(u, a), new.node_position(u, c));
            let l = d.norm();
            let rest = match policy {
                RestPolicy::Refresh => l,
                RestPolicy::Keep => distance(old.nodes[a], old.nodes[c]),
                RestPolicy::LTensor => tensors.as_ref().map_or(l, |t| t.rest_length(a, c, d)),
            };
            bar.law.reset_rest(rest, l);
        }
    }
}

fn transfer_vertex<const D: usize>(
    old: &Tissue<D>,
    old_model: &Model,
    new: &Tissue<D>,
    model: &mut Model,
    u: &[f64],
    policy: RestPolicy,
) -> usize {
    if new.spec.vertex.branches.is_empty() {
        // no vertex network: no vertex bar is born or dies
        return 0;
    }
    let old_keys = vertex_keys(&old.topology);
    let new_keys = vertex_keys(&new.topology);
    let old_index: HashMap<VertexKey, usize> = old_keys
        .iter()
        .enumerate()
        .map(|(k, key)| (*key, k))
        .collect();
    let born = new_keys
        .iter()
        .filter(|k| !old_index.contains_key(k))
        .count();
    let survivors = new_keys.len() - born;
    let died = old_keys.len() - survivors;
    let reference = new.initial_state();
    let ends: Vec<[usize; 2]> = new
        .topology
        .interior_edges()
        .map(|e| e.triangles.map(|t| t as usize))
        .collect();
    for (&old_set, &set) in old.sets.vertex.iter().zip(&new.sets.vertex) {
        let old_bars = old_model[old_set].elements();
        for ((bar, key), &[i, j]) in model[set]
            .elements_mut()
            .iter_mut()
            .zip(&new_keys)
            .zip(&ends)
        {
            if let Some(old_bar) = old_index.get(key).and_then(|&k| old_bars.get(k)) {
                bar.law = old_bar.law.clone();
                continue;
            }
            let l = distance(new.vertex_position(u, i), new.vertex_position(u, j));
            let rest = match policy {
                RestPolicy::Refresh | RestPolicy::LTensor => l,
                RestPolicy::Keep => distance(
                    new.vertex_position(&reference, i),
                    new.vertex_position(&reference, j),
                ),
            };
            bar.law.reset_rest(rest, l);
        }
    }
    born + died
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tissue::TissueSpec;
    use crate::tissue::points::perturbed_grid;
    use approx::abs_diff_eq;

    fn grid_tissue() -> (Tissue, Model, Vec<f64>) {
        let spec = TissueSpec {
            area_penalty: 1.0,
            relaxed: Relaxed::TissueBoundary,
            ..TissueSpec::default()
        };
        let mut t = Tissue::new(perturbed_grid(6, 0.1, 2), spec).unwrap();
        let m = t.build_model().unwrap();
        let u = t.initial_state();
        (t, m, u)
    }

    #[test]
    fn an_unchanged_topology_is_not_remeshed() {
        let (t, m, u) = grid_tissue();
        assert!(remesh(&t, &m, &u, RestPolicy::Refresh).unwrap().is_none());
    }

    #[test]
    fn surviving_bars_keep_their_law_and_new_ones_follow_the_policy() {
        let (t, mut m, mut u) = grid_tissue();
        // pre-stress every nodal bar so that survival is visible
        for bar in m[t.sets.nodal[0]].elements_mut() {
            let r = bar.law.committed_rest().unwrap();
            bar.law.reset_rest(0.9 * r, r);
        }
        // move node 15 (an interior node of the 7×7 grid) to flip edges
        u[t.dofs.node(15, 0)] += 0.45;
        u[t.dofs.node(15, 1)] += 0.45;
        let r = remesh(&t, &m, &u, RestPolicy::Refresh)
            .unwrap()
            .expect("topology changes");
        assert!(
            r.nodal_events >= 2 && r.vertex_events >= 2,
            "{} {}",
            r.nodal_events,
            r.vertex_events
        );
        let new = &r.model[r.tissue.sets.nodal[0]];
        let old_edges: Vec<[u32; 2]> = t.topology.edges().iter().map(|e| e.nodes).collect();
        let (mut survived, mut born) = (0, 0);
        for (bar, e) in new.elements().iter().zip(r.tissue.topology.edges()) {
            let [a, b] = e.nodes.map(|n| n as usize);
            let l = distance(t.node_position(&u, a), t.node_position(&u, b));
            let rest = bar.law.committed_rest().unwrap();
            if let Some(k) = old_edges.iter().position(|&o| o == e.nodes) {
                let old_rest = m[t.sets.nodal[0]].elements()[k]
                    .law
                    .committed_rest()
                    .unwrap();
                assert_eq!(rest, old_rest);
                survived += 1;
            } else {
                assert!(abs_diff_eq!(rest, l, epsilon = 1e-15), "refresh: L = l");
                born += 1;
            }
        }
        assert!(survived > 0 && born > 0);
        assert_eq!(r.state.len(), r.tissue.dofs.len());
        // cells keep their reference area by node
        for c in r.tissue.topology.cells() {
            if t.area0[c.node as usize].is_finite() {
                assert_eq!(r.tissue.area0[c.node as usize], t.area0[c.node as usize]);
            }
        }
    }
}
