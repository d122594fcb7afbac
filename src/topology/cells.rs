//! Connectivity of a triangle list: edges with the triangle on each side,
//! triangle neighbours, boundary and isolated nodes, cell rings.

use super::{Cell, Edge, NO_TRIANGLE, TopologyError};

/// Edges (sorted by nodes) and per-triangle neighbours of a
/// counter-clockwise triangle list. `O(T log T)`.
///
/// Errors (internal invariants, never bad user input): an edge used twice
/// in the same direction or by more than two triangles.
pub(super) fn connectivity(
    triangles: &[[u32; 3]],
) -> Result<(Vec<Edge>, Vec<[u32; 3]>), TopologyError> {
    // One half-edge per (triangle, local edge): key = the sorted node pair,
    // then the triangle and the local edge index.
    let mut half: Vec<(u64, u32, u8)> = Vec::with_capacity(3 * triangles.len());
    for (t, tri) in (0u32..).zip(triangles) {
        for k in 0..3u8 {
            let (a, b) = local_edge(tri, k);
            let key = (u64::from(a.min(b)) << 32) | u64::from(a.max(b));
            half.push((key, t, k));
        }
    }
    half.sort_unstable();

    let mut edges = Vec::with_capacity(half.len() / 2 + 2);
    let mut neighbours = vec![[NO_TRIANGLE; 3]; triangles.len()];
    let mut i = 0;
    while let Some(&(key, t, k)) = half.get(i) {
        let second = half.get(i + 1).filter(|h| h.0 == key).copied();
        if half.get(i + 2).is_some_and(|h| h.0 == key) {
            return Err(TopologyError::Internal(format!(
                "edge {:?} is shared by more than two triangles",
                unpack(key)
            )));
        }
        let nodes = unpack(key);
        let mut sides = [NO_TRIANGLE; 2];
        for &(_, t, k) in [(key, t, k)].iter().chain(second.iter()) {
            // The triangle lies to the left of its own directed edge a → b.
            let (a, _) = triangles
                .get(t as usize)
                .map(|tri| local_edge(tri, k))
                .unwrap_or_default();
            let side = usize::from(a != nodes[0]);
            if sides[side] != NO_TRIANGLE {
                return Err(TopologyError::Internal(format!(
                    "edge {nodes:?} is used twice in the same direction"
                )));
            }
            sides[side] = t;
        }
        if let Some((_, t2, k2)) = second {
            set(&mut neighbours, t, k, t2);
            set(&mut neighbours, t2, k2, t);
        }
        edges.push(Edge {
            nodes,
            triangles: sides,
        });
        i += if second.is_some() { 2 } else { 1 };
    }
    Ok((edges, neighbours))
}

/// Local edge `k` of a triangle: `tri[k] → tri[k + 1]`.
fn local_edge(tri: &[u32; 3], k: u8) -> (u32, u32) {
    match k {
        0 => (tri[0], tri[1]),
        1 => (tri[1], tri[2]),
        _ => (tri[2], tri[0]),
    }
}

fn unpack(key: u64) -> [u32; 2] {
    // Both halves fit in u32 by construction of the key.
    [(key >> 32) as u32, (key & 0xffff_ffff) as u32]
}

fn set(neighbours: &mut [[u32; 3]], t: u32, k: u8, value: u32) {
    if let Some(slot) = neighbours
        .get_mut(t as usize)
        .and_then(|n| n.get_mut(usize::from(k)))
    {
        *slot = value;
    }
}

/// Per node: (on the boundary, isolated).
pub(super) fn node_flags(
    n_nodes: usize,
    triangles: &[[u32; 3]],
    edges: &[Edge],
) -> (Vec<bool>, Vec<bool>) {
    let mut isolated = vec![true; n_nodes];
    for &v in triangles.iter().flatten() {
        if let Some(f) = isolated.get_mut(v as usize) {
            *f = false;
        }
    }
    let mut boundary = vec![false; n_nodes];
    for e in edges.iter().filter(|e| !e.is_interior()) {
        for &v in &e.nodes {
            if let Some(f) = boundary.get_mut(v as usize) {
                *f = true;
            }
        }
    }
    (boundary, isolated)
}

/// The cells: for every interior node, its triangles counter-clockwise,
/// starting at the smallest triangle index. `O(T)`.
pub(super) fn rings(
    n_nodes: usize,
    triangles: &[[u32; 3]],
    neighbours: &[[u32; 3]],
    boundary: &[bool],
    isolated: &[bool],
) -> Result<Vec<Cell>, TopologyError> {
    // The first (smallest) incident triangle and the degree of every node.
    let mut first = vec![NO_TRIANGLE; n_nodes];
    let mut degree = vec![0u32; n_nodes];
    for (t, tri) in (0u32..).zip(triangles) {
        for &v in tri {
            if let (Some(f), Some(d)) = (first.get_mut(v as usize), degree.get_mut(v as usize)) {
                if *f == NO_TRIANGLE {
                    *f = t;
                }
                *d += 1;
            }
        }
    }
    let mut cells = Vec::new();
    for (v, ((&b, &iso), (&start, &deg))) in
        (0u32..).zip(boundary.iter().zip(isolated).zip(first.iter().zip(&degree)))
    {
        if b || iso {
            continue;
        }
        let broken = || TopologyError::Internal(format!("the ring of node {v} is not closed"));
        let mut ring = Vec::with_capacity(deg as usize);
        let mut t = start;
        loop {
            ring.push(t);
            let tri = triangles.get(t as usize).ok_or_else(broken)?;
            let k = tri.iter().position(|&x| x == v).ok_or_else(broken)?;
            // Triangle (v, p, q) counter-clockwise: the next one around v
            // lies across the edge q → v, local edge k + 2.
            let next = neighbours
                .get(t as usize)
                .and_then(|n| n.get((k + 2) % 3))
                .copied()
                .ok_or_else(broken)?;
            if next == NO_TRIANGLE || ring.len() > deg as usize {
                return Err(broken());
            }
            if next == start {
                break;
            }
            t = next;
        }
        if ring.len() != deg as usize {
            return Err(TopologyError::Internal(format!(
                "node {v} has {deg} triangles but a ring of {}",
                ring.len()
            )));
        }
        cells.push(Cell { node: v, ring });
    }
    Ok(cells)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hexagon fan around node 0: six triangles, one cell.
    #[test]
    fn fan_gives_one_closed_ring() {
        let tris = vec![
            [0, 1, 2],
            [0, 2, 3],
            [0, 3, 4],
            [0, 4, 5],
            [0, 5, 6],
            [0, 6, 1],
        ];
        let (edges, nbrs) = connectivity(&tris).unwrap();
        assert_eq!(edges.len(), 12);
        assert_eq!(edges.iter().filter(|e| e.is_interior()).count(), 6);
        let (b, iso) = node_flags(7, &tris, &edges);
        assert_eq!(b, [false, true, true, true, true, true, true]);
        assert!(iso.iter().all(|&x| !x));
        let cells = rings(7, &tris, &nbrs, &b, &iso).unwrap();
        assert_eq!(cells.len(), 1);
        assert_eq!(cells[0].ring, vec![0, 1, 2, 3, 4, 5]);
        // Edge 0–1: triangle 0 = (0,1,2) is left of 0 → 1, (0,6,1) right.
        let e01 = edges.iter().find(|e| e.nodes == [0, 1]).unwrap();
        assert_eq!(e01.triangles, [0, 5]);
    }

    #[test]
    fn same_direction_twice_is_an_error() {
        assert!(connectivity(&[[0, 1, 2], [0, 1, 3]]).is_err());
    }
}
