//! Cells of a 3D aggregate drawn as Voronoi regions of the nodes (MODEL.md
//! §13, source eq. 2.13) — for output only. A hull node's region is
//! unbounded; it is closed by offset nodes: for every hull triangle around
//! a hull node, a node at distance `ε` along the triangle's outward normal.
//! The regions are then those of the Delaunay tetrahedralisation of the
//! nodes and the offset nodes: the face between nodes `i` and `j` is the
//! polygon of the circumcentres of the tetrahedra around the edge `i–j`.

use crate::topology::tetra::{Delaunay3Error, delaunay_3d};
use monolayer_elements::nalgebra::{Matrix3, Vector3};
use std::collections::HashMap;

/// Voronoi regions of the first `n` of a tetrahedralisation's points.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VoronoiCells {
    /// The regions' corners: circumcentres of the tetrahedra.
    pub vertices: Vec<[f64; 3]>,
    /// Every face of every bounded region, a polygon of corner indices.
    pub faces: Vec<Vec<u32>>,
    /// The node whose region each face bounds (a face between two nodes
    /// appears once for each).
    pub cell: Vec<u32>,
}

fn circumcentre(p: [Vector3<f64>; 4]) -> Option<Vector3<f64>> {
    // 2 (p_k − p_0)·c = |p_k|² − |p_0|², k = 1..3
    let rows: Vec<Vector3<f64>> = (1..4).map(|k| p[k] - p[0]).collect();
    let a = Matrix3::from_rows(&[
        rows[0].transpose(),
        rows[1].transpose(),
        rows[2].transpose(),
    ]);
    let b = Vector3::new(
        0.5 * rows[0].norm_squared(),
        0.5 * rows[1].norm_squared(),
        0.5 * rows[2].norm_squared(),
    );
    a.lu().solve(&b).map(|c| p[0] + c)
}

/// The Voronoi regions of `nodes` whose hull is `hull` (outward triangles of
/// the filtered tetrahedralisation), closed with offset nodes at distance
/// `epsilon`. A region is drawn when all of its faces close (the ring of
/// tetrahedra around each of its edges is complete).
pub fn voronoi_cells(
    nodes: &[[f64; 3]],
    hull: &[[u32; 3]],
    epsilon: f64,
) -> Result<VoronoiCells, Delaunay3Error> {
    let n = nodes.len();
    let v = |i: u32| Vector3::from(nodes[i as usize]);
    let mut points = nodes.to_vec();
    for t in hull {
        let normal = (v(t[1]) - v(t[0])).cross(&(v(t[2]) - v(t[0])));
        let length = normal.norm();
        if length > 0.0 {
            for &i in t {
                let q = v(i) + normal * (epsilon / length);
                points.push([q.x, q.y, q.z]);
            }
        }
    }
    let tets = delaunay_3d(&points)?;
    // the tetrahedra around each edge with a node among the first n
    let mut around: HashMap<(u32, u32), Vec<usize>> = HashMap::new();
    for (k, t) in tets.iter().enumerate() {
        for a in 0..4 {
            for b in a + 1..4 {
                let (i, j) = (t[a].min(t[b]), t[a].max(t[b]));
                if (i as usize) < n {
                    around.entry((i, j)).or_default().push(k);
                }
            }
        }
    }
    let mut centre_of = vec![u32::MAX; tets.len()];
    let mut out = VoronoiCells::default();
    let mut faces_of: Vec<Vec<Vec<u32>>> = vec![Vec::new(); n];
    let mut closed = vec![true; n];
    let mut keys: Vec<_> = around.keys().copied().collect();
    keys.sort_unstable();
    for (i, j) in keys {
        let ring = &around[&(i, j)];
        let Some(order) = cyclic_order(&tets, ring, i, j) else {
            closed[i as usize] = false;
            if (j as usize) < n {
                closed[j as usize] = false;
            }
            continue;
        };
        let mut face = Vec::with_capacity(order.len());
        for k in order {
            if centre_of[k] == u32::MAX {
                let t = tets[k].map(|m| Vector3::from(points[m as usize]));
                let Some(c) = circumcentre(t) else {
                    continue;
                };
                centre_of[k] = out.vertices.len() as u32;
                out.vertices.push([c.x, c.y, c.z]);
            }
            face.push(centre_of[k]);
        }
        if face.len() >= 3 {
            faces_of[i as usize].push(face.clone());
            if (j as usize) < n {
                faces_of[j as usize].push(face);
            }
        }
    }
    for (i, faces) in faces_of.into_iter().enumerate() {
        if closed[i] {
            for f in faces {
                out.faces.push(f);
                out.cell.push(i as u32);
            }
        }
    }
    Ok(out)
}

/// The tetrahedra `ring` around edge `i–j` in cyclic order (consecutive
/// ones share a face), or `None` if the ring is open (a hull edge).
fn cyclic_order(tets: &[[u32; 4]], ring: &[usize], i: u32, j: u32) -> Option<Vec<usize>> {
    let others = |k: usize| {
        let mut o = tets[k].iter().copied().filter(|&m| m != i && m != j);
        [o.next().unwrap_or(u32::MAX), o.next().unwrap_or(u32::MAX)]
    };
    let mut order = vec![ring[0]];
    let [_, mut next] = others(ring[0]);
    let first = others(ring[0])[0];
    while next != first {
        let current = *order.last()?;
        let k = *ring
            .iter()
            .find(|&&k| k != current && others(k).contains(&next))?;
        if order.contains(&k) {
            return None;
        }
        let o = others(k);
        next = if o[0] == next { o[1] } else { o[0] };
        order.push(k);
        if order.len() > ring.len() {
            return None;
        }
    }
    (order.len() == ring.len()).then_some(order)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::tetra::Tetrahedra;

    #[test]
    fn an_interior_lattice_node_has_a_unit_cube_region() {
        // a slightly perturbed 4×4×4 lattice: the regions of interior nodes
        // tile the space between them; their volumes (divergence theorem
        // over the faces) sum to about the interior's
        let p = crate::aggregate::perturbed_lattice(4, 4, 4, 0.05, 2);
        let t = Tetrahedra::build(&p, 0.35).unwrap();
        let cells = voronoi_cells(&p, t.boundary_triangles(), 0.3).unwrap();
        let mut volume = vec![0.0f64; p.len()];
        for (f, &c) in cells.faces.iter().zip(&cells.cell) {
            let centre = Vector3::from(p[c as usize]);
            let q: Vec<Vector3<f64>> = f
                .iter()
                .map(|&k| Vector3::from(cells.vertices[k as usize]))
                .collect();
            for k in 1..q.len() - 1 {
                volume[c as usize] += ((q[0] - centre).cross(&(q[k] - centre)))
                    .dot(&(q[k + 1] - centre))
                    .abs()
                    / 6.0;
            }
        }
        // every node gets a closed region
        let drawn: std::collections::BTreeSet<u32> = cells.cell.iter().copied().collect();
        assert_eq!(drawn.len(), p.len(), "every node's region closes");
        // an interior node (1,1,1) has a region of about a unit cube
        let interior = 1 + 4 + 16;
        assert!((volume[interior] - 1.0).abs() < 0.2, "{}", volume[interior]);
    }
}
