//! A synthetic hybrid model on a regular triangulated grid: nodal bars on
//! every edge, vertex bars across every interior edge (barycentric
//! vertices), an area penalty per interior node — the coupling of the
//! hybrid tangent without the topology machinery, for benchmarks and
//! solver tests at any size; and a seeded random fibre (Mikado) network
//! under shear ([`mikado`]), the floppy hard case of Newton.

use crate::dofs::{Constraints, DofMap};
use crate::model::{ConnectivityError, ElementSet, Model};
use monolayer_elements::law::Elastic;
use monolayer_elements::{CellArea, NodalBar, Vertex, VertexBar, Xi};
use std::collections::HashMap;

#[cfg(feature = "simulator")]
pub mod mikado;

/// The grid of `m × m` unit squares, each split along its diagonal:
/// `(m+1)²` nodes, `(m−1)²` cells. Returns the model, the initial state and
/// the constraints (left column fixed, right column fixed at `stretch`).
pub fn hybrid_grid(
    m: usize,
    stretch: f64,
) -> Result<(Model, Vec<f64>, Constraints), ConnectivityError> {
    let side = m + 1;
    let id = |i: usize, j: usize| j * side + i;
    let dofs = DofMap::planar(side * side);
    let mut u = Vec::with_capacity(dofs.len());
    for j in 0..side {
        for i in 0..side {
            // a small deterministic perturbation keeps the grid generic
            let p = ((i * 7919 + j * 104_729) % 1000) as f64 / 1000.0 - 0.5;
            u.extend_from_slice(&[i as f64 + 0.1 * p, j as f64 - 0.1 * p]);
        }
    }
    let mut tris = Vec::with_capacity(2 * m * m);
    for j in 0..m {
        for i in 0..m {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    let at = |k: usize| dofs.position::<2>(&u, k);
    let len = |a: usize, b: usize| {
        let (p, q) = (at(a), at(b));
        (p[0] - q[0]).hypot(p[1] - q[1])
    };
    // edges → triangles
    let mut edges: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (t, tri) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            edges.entry((a.min(b), a.max(b))).or_default().push(t);
        }
    }
    let mut edge_list: Vec<_> = edges.into_iter().collect();
    edge_list.sort_unstable();
    let centroid = |t: usize| {
        let c = |k: usize| (0..3).map(|v| at(tris[t][v])[k]).sum::<f64>() / 3.0;
        [c(0), c(1)]
    };
    let mut nodal = ElementSet::on("nodal bars", &dofs);
    let mut vertex = ElementSet::on("vertex bars", &dofs);
    for ((a, b), ts) in &edge_list {
        nodal.push_nodes(
            NodalBar::new(Elastic::new(1.0, len(*a, *b))),
            &dofs,
            &[*a, *b],
            &[],
        )?;
        if let [ti, tj] = ts[..] {
            let mut nodes: Vec<usize> = tris[ti].to_vec();
            nodes.extend(tris[tj].iter().filter(|n| !tris[ti].contains(n)));
            let slot = |n: usize| nodes.iter().position(|&k| k == n).unwrap_or(0) as u8;
            let vert = |t: usize| Vertex {
                nodes: tris[t].map(slot),
                xi: Xi::BARYCENTRE,
            };
            let (ci, cj) = (centroid(ti), centroid(tj));
            let rest = (ci[0] - cj[0]).hypot(ci[1] - cj[1]);
            vertex.push_nodes(
                VertexBar::new(vert(ti), vert(tj), Elastic::new(0.1, rest)),
                &dofs,
                &nodes,
                &[],
            )?;
        }
    }
    // cells: interior nodes, ring of their triangles counter-clockwise
    let mut around: Vec<Vec<usize>> = vec![Vec::new(); side * side];
    for (t, tri) in tris.iter().enumerate() {
        for &n in tri {
            around[n].push(t);
        }
    }
    let mut areas = ElementSet::on("cell areas", &dofs);
    for j in 1..m {
        for i in 1..m {
            let c = id(i, j);
            let mut ring = around[c].clone();
            let angle = |t: usize| {
                let p = centroid(t);
                let o = at(c);
                (p[1] - o[1]).atan2(p[0] - o[0])
            };
            ring.sort_by(|&s, &t| angle(s).total_cmp(&angle(t)));
            let mut nodes = vec![c];
            for &t in &ring {
                nodes.extend(tris[t].iter().filter(|&&n| n != c));
            }
            nodes.sort_unstable();
            nodes.dedup();
            let slot = |n: usize| nodes.iter().position(|&k| k == n).unwrap_or(0) as u8;
            let verts: Vec<Vertex> = ring
                .iter()
                .map(|&t| Vertex {
                    nodes: tris[t].map(slot),
                    xi: Xi::BARYCENTRE,
                })
                .collect();
            let mut cell = CellArea::new(verts, 0.5, 0.0);
            let local: Vec<f64> = nodes.iter().flat_map(|&k| at(k)).collect();
            cell.area0 = cell.area(&local);
            areas.push_nodes(cell, &dofs, &nodes, &[])?;
        }
    }
    let mut model = Model::new(dofs);
    model.add(nodal)?;
    model.add(vertex)?;
    model.add(areas)?;
    let mut constraints = dofs.constraints();
    for j in 0..side {
        constraints.fix_node(id(0, j));
        constraints.fix_node(id(m, j));
        u[dofs.node(id(m, j), 0)] += stretch;
    }
    Ok((model, u, constraints))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::System;

    #[test]
    fn counts_and_a_stretch_that_converges() {
        let (model, mut u, c) = hybrid_grid(6, 0.6).unwrap();
        let counts: Vec<usize> = model.groups().iter().map(|g| g.len()).collect();
        // 6×6 squares: edges 2·6·7 + 36 = 120; interior edges 120 − 24 = 96; cells 25
        assert_eq!(counts, vec![120, 96, 25]);
        let mut sys = System::new(model, c).unwrap();
        let r = sys.solve(&mut u, &Default::default(), &mut ()).unwrap();
        assert!(r.iterations <= 8, "{r:?}");
        // the stretched state stores energy in every network
        for (name, w) in sys.model().energies(&u) {
            assert!(w > 1e-6 && w.is_finite(), "{name}: {w}");
        }
    }
}
