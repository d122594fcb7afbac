//! A tissue state as an output frame: geometry and per-element fields for
//! ParaView and pictures.

use super::builder::Tissue;
use super::spec::{TissueLaw, WoundPart};
use crate::model::Model;
use crate::output::{Field, Frame};
use monolayer_elements::law::BarLaw;

/// A point of the frame: in space, `z = 0` for a planar tissue.
fn lift<const D: usize>(p: [f64; D]) -> [f64; 3] {
    std::array::from_fn(|k| if k < D { p[k] } else { 0.0 })
}

impl<const D: usize> Tissue<D> {
    /// The frame of state `u` at `time`: nodes, nodal bars, vertices (one per
    /// triangle), vertex bars, cell polygons; fields `rest_length`,
    /// `strain` and `tension` per bar (first branch; 0 for a law without a
    /// rest length), `area_change` (`A/A0 − 1`) and `cell` (node id) per
    /// cell, `relaxed` (0/1) per vertex, `node` (id) and `displacement`
    /// (position − initial position) per node. A wounded tissue adds the
    /// flags `ablated` per cell and per nodal bar (an end ablated) and
    /// `wound_ring` per vertex bar (between an ablated and an intact cell:
    /// the wound's outline).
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
        let cells: Vec<Vec<u32>> = self
            .topology
            .cells()
            .iter()
            .map(|c| c.ring.clone())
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
        let areas = self.cell_areas(u);
        let change = areas
            .iter()
            .zip(self.topology.cells())
            .map(|(a, c)| {
                let a0 = self.area0[c.node as usize];
                if a0.is_finite() && a0 > 0.0 {
                    a / a0 - 1.0
                } else {
                    0.0
                }
            })
            .collect();
        let ids = self.topology.cells().iter().map(|c| c.node as i32);
        let relaxed = self.xi_dof.iter().map(Option::is_some);
        let mut nodal_bar_fields = Vec::new();
        let mut vertex_bar_fields = Vec::new();
        let mut cell_fields = vec![
            Field::new("area_change", change),
            Field::integer("cell", ids),
        ];
        if nodal_laws.is_some() {
            nodal_bar_fields = bar_fields(nodal_laws, nodal_lengths);
        }
        if vertex_laws.is_some() {
            vertex_bar_fields = bar_fields(vertex_laws, vertex_lengths);
        }
        if !self.spec.wound.ablated.is_empty() {
            let cells = self.topology.cells().iter();
            cell_fields.push(Field::flag(
                "ablated",
                cells.map(|c| self.is_ablated(c.node)),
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
