//! A tissue state as an output frame: geometry and per-element fields for
//! ParaView and pictures.

use super::builder::Tissue;
use super::spec::{TissueLaw, WoundPart};
use crate::model::Model;
use crate::output::{Field, Frame};
use crate::topology::{NO_TRIANGLE, Topology};
use monolayer_elements::law::BarLaw;

/// A point of the frame: in space, `z = 0` for a planar tissue.
fn lift<const D: usize>(p: [f64; D]) -> [f64; 3] {
    std::array::from_fn(|k| if k < D { p[k] } else { 0.0 })
}

impl<const D: usize> Tissue<D> {
    /// The frame of state `u` at `time`: nodes, nodal bars, vertices (one per
    /// triangle), vertex bars, cell polygons; fields `rest_length`,
    /// `strain` and `tension` per bar (first branch; 0 for a law without a
    /// rest length), `relaxed` (0/1) per vertex, `node` (id) and
    /// `displacement` (position − initial position) per node. A wounded
    /// tissue adds the flags `ablated` per cell and per nodal bar (an end
    /// ablated) and `wound_ring` per vertex bar (between an ablated and an
    /// intact cell: the wound's outline).
    ///
    /// The cells are the tissue's cells, not the topology's: one per node
    /// that is or has been a cell centre (a finite [`Tissue::area0`]), in
    /// node order, so that a cell keeps its row while its node lives. Their
    /// fields: `cell_id` (the node), `open` (0/1), `area` (the model's cell
    /// area, signed in the plane, as the area elements see it) and
    /// `area_change` (`A/A0 − 1`). A cell whose ring is open at this step —
    /// its node on the boundary, e.g. after the boundary filter peeled a
    /// flattened triangle between it and the clamped edge (S7 per-step:
    /// cell 64 at steps 84–90 and 92) — is the polygon of its triangles' vertices
    /// in their order around the node (counter-clockwise, from the
    /// boundary; fans one after the other; none for an isolated node),
    /// flagged `open` = 1, with `area` and `area_change` 0: it has no area
    /// element then, and a frame holds no NaN.
    pub fn frame(&self, model: &Model, u: &[f64], time: f64) -> Frame {
        let n = self.nodes.len();
        let nodes: Vec<[f64; D]> = (0..n).map(|i| self.node_position(u, i)).collect();
        let nodal_bars: Vec<[u32; 2]> = self.topology.edges().iter().map(|e| e.nodes).collect();
        let vertices: Vec<[f64; D]> = (0..self.topology.triangles().len())
            .map(|t| self.vertex_position(u, t))
            .collect();
        let vertex_bars: Vec<[u32; 2]> = self
            .topology
            .interior_edges()
            .map(|e| e.triangles)
            .collect();
        let rows = self.cell_rows();
        let cells: Vec<Vec<u32>> = rows
            .iter()
            .map(|r| match r {
                CellRow::Closed(c) => self.topology.cells()[*c].ring.clone(),
                CellRow::Open(node) => open_fans(&self.topology, *node),
            })
            .collect();
        let dist =
            |p: [f64; D], q: [f64; D]| (0..D).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt();
        let bar_fields = |laws: Option<Vec<TissueLaw>>, lengths: Vec<f64>| {
            let laws = laws.unwrap_or_default();
            let (mut rest, mut strain, mut tension) = (Vec::new(), Vec::new(), Vec::new());
            for (k, &l) in lengths.iter().enumerate() {
                let (r, t) = laws.get(k).map_or((0.0, 0.0), |law| {
                    (law.committed_rest().unwrap_or(0.0), law.tension(l))
                });
                rest.push(r);
                strain.push(if r > 0.0 { l / r - 1.0 } else { 0.0 });
                tension.push(if t.is_finite() { t } else { 0.0 });
            }
            vec![
                Field::new("rest_length", rest),
                Field::new("strain", strain),
                Field::new("tension", tension),
            ]
        };
        let nodal_lengths = nodal_bars
            .iter()
            .map(|b| dist(nodes[b[0] as usize], nodes[b[1] as usize]))
            .collect();
        let nodal_laws: Option<Vec<TissueLaw>> = self
            .sets
            .nodal
            .first()
            .map(|&h| model[h].elements().iter().map(|e| e.law.clone()).collect());
        let vertex_lengths = vertex_bars
            .iter()
            .map(|b| dist(vertices[b[0] as usize], vertices[b[1] as usize]))
            .collect();
        let vertex_laws: Option<Vec<TissueLaw>> = self
            .sets
            .vertex
            .first()
            .map(|&h| model[h].elements().iter().map(|e| e.law.clone()).collect());
        let closed_areas = self.cell_areas(u);
        let cell_nodes: Vec<u32> = rows.iter().map(|r| r.node(self)).collect();
        let areas: Vec<f64> = rows
            .iter()
            .map(|r| match r {
                CellRow::Closed(c) => closed_areas[*c],
                CellRow::Open(_) => 0.0,
            })
            .collect();
        let change = areas
            .iter()
            .zip(&rows)
            .zip(&cell_nodes)
            .map(|((a, r), &node)| {
                let a0 = self.area0[node as usize];
                if matches!(r, CellRow::Closed(_)) && a0.is_finite() && a0 > 0.0 {
                    a / a0 - 1.0
                } else {
                    0.0
                }
            })
            .collect();
        let ids = cell_nodes.iter().map(|&c| c as i32);
        let open = rows.iter().map(|r| matches!(r, CellRow::Open(_)));
        let relaxed = self.xi_dof.iter().map(Option::is_some);
        let mut nodal_bar_fields = Vec::new();
        let mut vertex_bar_fields = Vec::new();
        let mut cell_fields = vec![
            Field::new("area_change", change),
            Field::integer("cell_id", ids),
            Field::flag("open", open),
            Field::new("area", areas),
        ];
        if nodal_laws.is_some() {
            nodal_bar_fields = bar_fields(nodal_laws, nodal_lengths);
        }
        if vertex_laws.is_some() {
            vertex_bar_fields = bar_fields(vertex_laws, vertex_lengths);
        }
        if !self.spec.wound.ablated.is_empty() {
            cell_fields.push(Field::flag(
                "ablated",
                cell_nodes.iter().map(|&c| self.is_ablated(c)),
            ));
            let edges = self.topology.edges().iter();
            nodal_bar_fields.push(Field::flag(
                "ablated",
                edges.map(|e| self.nodal_part(e.nodes) == WoundPart::Interior),
            ));
            let edges = self.topology.interior_edges();
            vertex_bar_fields.push(Field::flag(
                "wound_ring",
                edges.map(|e| self.vertex_part(e.nodes) == WoundPart::Ring),
            ));
        }
        let displacement: Vec<[f64; 3]> = nodes
            .iter()
            .zip(&self.nodes)
            .map(|(p, x)| lift::<D>(std::array::from_fn(|k| p[k] - x[k])))
            .collect();
        Frame {
            time,
            nodal_bar_fields: if self.sets.nodal.is_empty() {
                Vec::new()
            } else {
                nodal_bar_fields
            },
            vertex_bar_fields: if self.sets.vertex.is_empty() {
                Vec::new()
            } else {
                vertex_bar_fields
            },
            cell_fields,
            vertex_fields: vec![Field::flag("relaxed", relaxed)],
            node_fields: vec![
                Field::integer("node", 0..n as i32),
                Field::vectors("displacement", &displacement),
            ],
            nodes: nodes.into_iter().map(lift).collect(),
            nodal_bars: if self.sets.nodal.is_empty() {
                Vec::new()
            } else {
                nodal_bars
            },
            vertices: vertices.into_iter().map(lift).collect(),
            vertex_bars: if self.sets.vertex.is_empty() {
                Vec::new()
            } else {
                vertex_bars
            },
            cells,
            ..Frame::default()
        }
    }
}

/// A row of a frame's cells: a cell of the topology (its index in
/// [`Topology::cells`]) or a node whose ring is open.
enum CellRow {
    Closed(usize),
    Open(u32),
}

impl CellRow {
    fn node<const D: usize>(&self, tissue: &Tissue<D>) -> u32 {
        match self {
            CellRow::Closed(c) => tissue.topology.cells()[*c].node,
            CellRow::Open(node) => *node,
        }
    }
}

impl<const D: usize> Tissue<D> {
    /// The rows of a frame's cells, in node order: every cell of the
    /// topology, and every other node that has been a cell (a finite
    /// reference area) as an open one.
    fn cell_rows(&self) -> Vec<CellRow> {
        let cells = self.topology.cells();
        let mut rows = Vec::with_capacity(cells.len());
        let mut next = 0;
        for node in 0..self.nodes.len() as u32 {
            if cells.get(next).is_some_and(|c| c.node == node) {
                rows.push(CellRow::Closed(next));
                next += 1;
            } else if self.area0.get(node as usize).is_some_and(|a| a.is_finite()) {
                rows.push(CellRow::Open(node));
            }
        }
        rows
    }
}

/// The triangles around `node`, counter-clockwise: each fan from the
/// triangle after a boundary edge to the one before the next, the fans in
/// the order of their smallest triangle; empty for an isolated node. For
/// an interior node, its closed ring from its smallest triangle.
fn open_fans(topology: &Topology, node: u32) -> Vec<u32> {
    let (triangles, neighbours) = (topology.triangles(), topology.neighbours());
    let corner = |t: u32| triangles[t as usize].iter().position(|&x| x == node);
    // across local edge k (node → p): the triangle before, clockwise;
    // across local edge k + 2 (q → node): the one after
    let step = |t: u32, ahead: bool| {
        corner(t).map_or(NO_TRIANGLE, |k| {
            neighbours[t as usize][if ahead { (k + 2) % 3 } else { k }]
        })
    };
    let mut left: Vec<u32> = (0u32..)
        .zip(triangles)
        .filter(|(_, tri)| tri.contains(&node))
        .map(|(t, _)| t)
        .collect();
    let mut ring = Vec::with_capacity(left.len());
    while let Some(&first) = left.first() {
        let mut start = first;
        let mut back = step(start, false);
        while back != NO_TRIANGLE && back != first && left.contains(&back) {
            start = back;
            back = step(start, false);
        }
        let mut t = start;
        while t != NO_TRIANGLE && left.contains(&t) {
            ring.push(t);
            left.retain(|&x| x != t);
            t = step(t, true);
        }
    }
    ring
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tissue::points::perturbed_grid;
    use crate::tissue::{Network, TissueSpec};

    /// Nodes 0 (a corner) and 1 (on the bottom edge) of a 10 × 10 grid
    /// given a reference area, as cells whose rings opened: they are rows
    /// of the frame, flagged open, their polygons their fans.
    #[test]
    fn a_cell_whose_ring_is_open_keeps_its_row() {
        let spec = TissueSpec {
            nodal: Network::elastic(1.0),
            vertex: Network::elastic(0.5),
            ..Default::default()
        };
        let mut tissue = Tissue::new(perturbed_grid(10, 0.1, 1), spec).unwrap();
        let model = tissue.build_model().unwrap();
        let u = tissue.initial_state();
        let closed = tissue.frame(&model, &u, 0.0);
        assert_eq!(closed.cells.len(), 81);
        tissue.area0[0] = 1.0;
        tissue.area0[1] = 1.0;
        let f = tissue.frame(&model, &u, 0.0);
        f.validate().unwrap();
        assert_eq!(f.cells.len(), 83);
        let field = |name: &str| f.cell_field(name).unwrap().values.clone();
        let (ids, open, area) = (field("cell_id"), field("open"), field("area"));
        assert_eq!(ids[..3], [0.0, 1.0, 12.0]);
        assert_eq!(open.iter().sum::<f64>(), 2.0);
        assert_eq!((open[0], open[1], open[2]), (1.0, 1.0, 0.0));
        assert_eq!((area[0], area[1]), (0.0, 0.0));
        assert_eq!(field("area_change")[..2], [0.0, 0.0]);
        // the closed rows are the cells of before, unchanged
        assert_eq!(f.cells[2..], closed.cells[..]);
        assert_eq!(area[2..], closed.cell_field("area").unwrap().values[..]);
        // node 1's fan: every triangle around it once, each the next
        // counter-clockwise, from the one after a boundary edge
        let tris = tissue.topology.triangles();
        let around: Vec<u32> = (0u32..)
            .zip(tris)
            .filter(|(_, t)| t.contains(&1))
            .map(|(t, _)| t)
            .collect();
        let fan = &f.cells[1];
        let mut sorted = fan.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, around);
        assert!(fan.len() >= 2, "{fan:?}");
        let next_of = |t: u32| {
            let tri = tris[t as usize];
            let k = tri.iter().position(|&x| x == 1).unwrap();
            tri[(k + 2) % 3]
        };
        let before_of = |t: u32| {
            let tri = tris[t as usize];
            let k = tri.iter().position(|&x| x == 1).unwrap();
            tri[(k + 1) % 3]
        };
        for w in fan.windows(2) {
            assert_eq!(next_of(w[0]), before_of(w[1]), "{fan:?}");
        }
        let first_edge = tissue.topology.find_edge(1, before_of(fan[0])).unwrap();
        let last_edge = tissue
            .topology
            .find_edge(1, next_of(fan[fan.len() - 1]))
            .unwrap();
        for e in [first_edge, last_edge] {
            assert!(!tissue.topology.edges()[e].is_interior());
        }
        // and it is written
        let dir = std::env::temp_dir().join(format!("monolayer-open-ring-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        crate::output::write_vtm(dir.join("f.vtm"), &f).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
