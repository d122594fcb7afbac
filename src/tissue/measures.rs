//! What a tissue state measures: reactions, energies per network, cell
//! areas, and the equilibrium measures `E_D`, `E_V` (spec §9).

use super::builder::Tissue;
use super::spec::TissueLaw;
use crate::dofs::Constraints;
use crate::model::{Model, SetHandle};
use monolayer_elements::law::BarLaw;
use monolayer_elements::{NodalBarN, VertexBarN};

/// Energy of each network at a state, and of every other set of the
/// model (a user's own elements) by name.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Energies {
    /// Nodal bars.
    pub nodal: f64,
    /// Vertex bars.
    pub vertex: f64,
    /// Cell areas.
    pub area: f64,
    /// ξ-penalties.
    pub xi: f64,
    /// The model's other sets, by name, in the order they were added.
    pub other: Vec<(String, f64)>,
}

impl Energies {
    /// The sum.
    pub fn total(&self) -> f64 {
        self.nodal + self.vertex + self.area + self.xi + self.other.iter().map(|o| o.1).sum::<f64>()
    }
}

/// Points whose bars carry less than this fraction of the mean total
/// traction are slack: their ratio `‖Σ t‖ / Σ ‖t‖` is 0/0 in the limit and
/// measures round-off, not equilibrium, so the mean skips them.
pub const SLACK_FRACTION: f64 = 1e-2;

/// `‖Σ t‖ / Σ ‖t‖` per point, averaged over the points that `include`
/// accepts and whose bars are not slack.
fn mean_imbalance<const D: usize>(
    sum: &[[f64; D]],
    mag: &[f64],
    include: impl Fn(usize) -> bool,
) -> f64 {
    let loaded: Vec<usize> = (0..mag.len())
        .filter(|&k| mag[k] > 0.0 && include(k))
        .collect();
    if loaded.is_empty() {
        return 0.0;
    }
    let mean = loaded.iter().map(|&k| mag[k]).sum::<f64>() / loaded.len() as f64;
    let (mut total, mut count) = (0.0, 0usize);
    for &k in &loaded {
        if mag[k] >= SLACK_FRACTION * mean {
            total += norm(sum[k]) / mag[k];
            count += 1;
        }
    }
    if count == 0 {
        0.0
    } else {
        total / count as f64
    }
}

/// Signed area of a polygon (counter-clockwise positive), by the shoelace
/// formula relative to its first corner (no cancellation far from the
/// origin).
pub fn polygon_area(p: &[[f64; 2]]) -> f64 {
    let Some(&o) = p.first() else { return 0.0 };
    0.5 * p
        .windows(2)
        .map(|w| (w[0][0] - o[0]) * (w[1][1] - o[1]) - (w[0][1] - o[1]) * (w[1][0] - o[0]))
        .sum::<f64>()
}

/// The Euclidean norm of a vector.
#[inline]
fn norm<const D: usize>(v: [f64; D]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[inline]
fn sub<const D: usize>(a: [f64; D], b: [f64; D]) -> [f64; D] {
    std::array::from_fn(|k| a[k] - b[k])
}

/// The area of a closed ring of points: the signed shoelace area in the
/// plane (counter-clockwise positive), the norm of the vector area
/// `½ Σ y_k × y_(k+1)` in space.
pub fn ring_area<const D: usize>(p: &[[f64; D]]) -> f64 {
    match D {
        2 => polygon_area(&p.iter().map(|q| [q[0], q[1]]).collect::<Vec<_>>()),
        _ => norm(vector_area(p)),
    }
}

/// `½ Σ (y_k − y_0) × (y_(k+1) − y_0)` of a ring in space (the first three
/// coordinates; zero for fewer than three points).
fn vector_area<const D: usize>(p: &[[f64; D]]) -> [f64; 3] {
    let mut a = [0.0; 3];
    let Some(&o) = p.first() else { return a };
    for w in p.windows(2) {
        let (u, v) = (sub(w[0], o), sub(w[1], o));
        let c = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        (0..3).for_each(|i| a[i] += 0.5 * c[i]);
    }
    a
}

/// `∂A/∂y_k` of a ring's area ([`ring_area`]) for every point `k`.
fn ring_area_gradient<const D: usize>(y: &[[f64; D]]) -> Vec<[f64; D]> {
    let m = y.len();
    let n = (D == 3).then(|| {
        let a = vector_area(y);
        let l = norm(a);
        a.map(|x| x / l)
    });
    (0..m)
        .map(|k| {
            let v = sub(y[(k + 1) % m], y[(k + m - 1) % m]);
            match n {
                // ½ v × n
                Some(n) => std::array::from_fn(|i| {
                    let (j, l) = ((i + 1) % 3, (i + 2) % 3);
                    0.5 * (v[j] * n[l] - v[l] * n[j])
                }),
                // ½ (v_y, −v_x)
                None => std::array::from_fn(|i| if i == 0 { 0.5 * v[1] } else { -0.5 * v[0] }),
            }
        })
        .collect()
}

/// A bar element whose law the measures can read.
pub(crate) trait BarElement: monolayer_elements::Element + 'static {
    fn law(&self) -> &TissueLaw;
}

impl<const D: usize> BarElement for NodalBarN<TissueLaw, D> {
    fn law(&self) -> &TissueLaw {
        &self.law
    }
}

impl<const D: usize> BarElement for VertexBarN<TissueLaw, D> {
    fn law(&self) -> &TissueLaw {
        &self.law
    }
}

impl<const D: usize> Tissue<D> {
    /// Σ of the `x` components of the global residual over `nodes`: the
    /// total reaction on a pulled side (spec §5).
    pub fn reaction_x(&self, residual: &[f64], nodes: &[usize]) -> f64 {
        nodes.iter().map(|&i| residual[self.dofs.node(i, 0)]).sum()
    }

    /// Energy of each network of `model` (the tissue's own, see
    /// [`Tissue::sets`]) at `u` — all branches of a network together — and
    /// of every other set by name.
    pub fn energies(&self, model: &Model, u: &[f64]) -> Energies {
        let s = &self.sets;
        let mine: Vec<usize> = s
            .nodal
            .iter()
            .map(SetHandle::index)
            .chain(s.vertex.iter().map(SetHandle::index))
            .chain(s.area.iter().map(SetHandle::index))
            .chain(s.xi.iter().map(SetHandle::index))
            .collect();
        let w: Vec<(String, f64)> = model.energies(u);
        let of = |k: usize| w[k].1;
        Energies {
            nodal: s.nodal.iter().map(|h| of(h.index())).sum(),
            vertex: s.vertex.iter().map(|h| of(h.index())).sum(),
            area: s.area.map_or(0.0, |h| of(h.index())),
            xi: s.xi.map_or(0.0, |h| of(h.index())),
            other: w
                .iter()
                .enumerate()
                .filter(|(k, _)| !mine.contains(k))
                .map(|(_, e)| e.clone())
                .collect(),
        }
    }

    /// The tension `dW/dl` of every bar of a network (summed over the
    /// branches `handles`) at the lengths `lengths` (in the network's bar
    /// order), or `None` without such bars.
    pub(crate) fn network_tensions<E: BarElement>(
        &self,
        model: &Model,
        handles: &[SetHandle<E>],
        lengths: &[f64],
    ) -> Option<Vec<f64>> {
        let mut t: Option<Vec<f64>> = None;
        for &h in handles {
            let acc = t.get_or_insert_with(|| vec![0.0; lengths.len()]);
            for ((ti, e), &l) in acc.iter_mut().zip(model[h].elements()).zip(lengths) {
                *ti += e.law().tension(l);
            }
        }
        t
    }

    /// The smallest barycentric coordinate (`ξ1`, `ξ2`, `1 − ξ1 − ξ2`) of
    /// the relaxed vertices in state `u` — negative when one has left its
    /// triangle (MODEL.md §6 requires it inside); `None` without relaxed
    /// vertices.
    pub fn min_barycentric(&self, u: &[f64]) -> Option<f64> {
        self.xi_dof
            .iter()
            .flatten()
            .map(|&d| u[d].min(u[d + 1]).min(1.0 - u[d] - u[d + 1]))
            .reduce(f64::min)
    }

    /// The nodal triangles whose orientation in state `u` is opposite to
    /// the topology's (counter-clockwise) one, or degenerate — inverted
    /// triangles, for a tissue in the plane; `None` on a surface in space
    /// (no orientation of the plane to compare with).
    pub fn inverted_triangles(&self, u: &[f64]) -> Option<usize> {
        self.inverted_triangle_list(u).map(|list| list.len())
    }

    /// The inverted (or degenerate) nodal triangles of
    /// [`Tissue::inverted_triangles`], as triangle indices.
    pub fn inverted_triangle_list(&self, u: &[f64]) -> Option<Vec<usize>> {
        if D != 2 {
            return None;
        }
        let list = (0..self.topology.triangles().len())
            .filter(|&t| {
                let [a, b, c] =
                    self.topology.triangles()[t].map(|i| self.node_position(u, i as usize));
                let signed = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                signed.is_nan() || signed <= 0.0
            })
            .collect();
        Some(list)
    }

    /// The cells whose area in state `u` is ≤ 0 (or not a number): cells
    /// turned inside out, for a tissue in the plane; `None` on a surface
    /// (an area in space has no sign).
    pub fn nonpositive_cells(&self, u: &[f64]) -> Option<usize> {
        if D != 2 {
            return None;
        }
        Some(
            self.cell_areas(u)
                .iter()
                .filter(|a| a.is_nan() || **a <= 0.0)
                .count(),
        )
    }

    /// Current area of every cell (in the order of `topology.cells()`).
    pub fn cell_areas(&self, u: &[f64]) -> Vec<f64> {
        self.topology
            .cells()
            .iter()
            .map(|c| {
                let ring: Vec<[f64; D]> = c
                    .ring
                    .iter()
                    .map(|&t| self.vertex_position(u, t as usize))
                    .collect();
                ring_area(&ring)
            })
            .collect()
    }

    /// `E_D`: mean over nodes without prescribed DOFs of
    /// `‖Σ_j t_ij‖ / Σ_j ‖t_ij‖` over their nodal-bar tractions (0 without
    /// nodal bars; slack nodes skipped, see [`SLACK_FRACTION`]).
    pub fn e_nodal(&self, model: &Model, u: &[f64], constraints: &Constraints) -> f64 {
        let edges = self.topology.edges();
        let geometry: Vec<([usize; 2], [f64; D], f64)> = edges
            .iter()
            .map(|e| {
                let [a, b] = e.nodes.map(|k| k as usize);
                let d = sub(self.node_position(u, a), self.node_position(u, b));
                ([a, b], d, norm(d))
            })
            .collect();
        let lengths: Vec<f64> = geometry.iter().map(|g| g.2).collect();
        let Some(tensions) = self.network_tensions(model, &self.sets.nodal, &lengths) else {
            return 0.0;
        };
        let n = self.nodes.len();
        let (mut sum, mut mag) = (vec![[0.0; D]; n], vec![0.0; n]);
        for (([a, b], d, l), t) in geometry.into_iter().zip(tensions) {
            for k in 0..D {
                let f = t * d[k] / l;
                sum[a][k] += f;
                sum[b][k] -= f;
            }
            mag[a] += t.abs();
            mag[b] += t.abs();
        }
        mean_imbalance(&sum, &mag, |i| !constraints.is_node_constrained(i))
    }

    /// `E_V`: mean over vertices of `‖Σ_J t_IJ‖ / Σ_J ‖t_IJ‖` over their
    /// vertex-bar tractions (0 without vertex bars; slack vertices skipped,
    /// see [`SLACK_FRACTION`]).
    pub fn e_vertex(&self, model: &Model, u: &[f64]) -> f64 {
        self.e_vertex_over(model, u, |_| true)
    }

    /// `E_V` averaged over the vertices of the triangles `include` accepts
    /// (e.g. the relaxed ones, or the tissue boundary's).
    pub fn e_vertex_over(&self, model: &Model, u: &[f64], include: impl Fn(usize) -> bool) -> f64 {
        let (sum, mag) = self.vertex_forces(model, u, false);
        mean_imbalance(&sum, &mag, include)
    }

    /// `E_V` with the cell-area forces on each vertex counted among its
    /// contributions: the balance of *every* force on a vertex, which is
    /// what vanishes at a vertex-model equilibrium with area elasticity.
    /// Averaged over the vertices of the triangles `include` accepts.
    pub fn e_vertex_with_areas(
        &self,
        model: &Model,
        u: &[f64],
        include: impl Fn(usize) -> bool,
    ) -> f64 {
        let (sum, mag) = self.vertex_forces(model, u, true);
        mean_imbalance(&sum, &mag, include)
    }

    /// Per vertex: the sum of the forces on it and the sum of their
    /// magnitudes — vertex-bar tractions, and area forces if asked.
    fn vertex_forces(&self, model: &Model, u: &[f64], areas: bool) -> (Vec<[f64; D]>, Vec<f64>) {
        let nt = self.topology.triangles().len();
        let (mut sum, mut mag) = (vec![[0.0; D]; nt], vec![0.0; nt]);
        let mut add = |k: usize, f: [f64; D]| {
            (0..D).for_each(|c| sum[k][c] += f[c]);
            mag[k] += norm(f);
        };
        let geometry: Vec<([usize; 2], [f64; D], f64)> = self
            .topology
            .interior_edges()
            .map(|e| {
                let [i, j] = e.triangles.map(|t| t as usize);
                let d = sub(self.vertex_position(u, i), self.vertex_position(u, j));
                ([i, j], d, norm(d))
            })
            .collect();
        let lengths: Vec<f64> = geometry.iter().map(|g| g.2).collect();
        if let Some(tensions) = self.network_tensions(model, &self.sets.vertex, &lengths) {
            for (([i, j], d, l), t) in geometry.into_iter().zip(tensions) {
                // the force the bar exerts on each end (minus ∂W/∂y)
                add(i, d.map(|x| -t * x / l));
                add(j, d.map(|x| t * x / l));
            }
        }
        if areas && let Some(h) = self.sets.area {
            for (cell, c) in model[h].elements().iter().zip(
                self.topology
                    .cells()
                    .iter()
                    .filter(|c| self.has_area_term(c.node)),
            ) {
                let ring: Vec<usize> = c.ring.iter().map(|&t| t as usize).collect();
                let y: Vec<[f64; D]> = ring.iter().map(|&t| self.vertex_position(u, t)).collect();
                let p = cell.lambda * (ring_area(&y) - cell.area0);
                // −∂W/∂y_k = −p ∂A/∂y_k
                for (&t, g) in ring.iter().zip(ring_area_gradient(&y)) {
                    add(t, g.map(|x| -p * x));
                }
            }
        }
        (sum, mag)
    }
}
