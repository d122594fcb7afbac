//! Checkers: combinatorial (a 3-ball), geometric (exactly Delaunay), and
//! the exact "still the same Delaunay tetrahedralisation" test behind
//! [`super::Tetrahedra::is_still_delaunay`].

use super::NO_TET;
use super::insert::FACE_OUT;
use super::predicates::{in_sphere, orient};

/// Union–find with path halving.
struct Dsu(Vec<u32>);

impl Dsu {
    fn new(n: usize) -> Self {
        Dsu((0..n as u32).collect())
    }
    fn find(&mut self, mut x: u32) -> u32 {
        while self.0[x as usize] != x {
            let up = self.0[self.0[x as usize] as usize];
            self.0[x as usize] = up;
            x = up;
        }
        x
    }
    fn union(&mut self, a: u32, b: u32) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra as usize] = rb;
        }
    }
}

/// The outward triangle of face `k` of `tet`, rotated so that its
/// smallest node comes first (same cyclic order, same orientation).
pub(super) fn outward_face(tet: &[u32; 4], k: usize) -> [u32; 3] {
    let f = FACE_OUT[k];
    rotate_min_first([tet[f[0]], tet[f[1]], tet[f[2]]])
}

/// A triangle rotated cyclically so that its smallest node comes first.
pub(super) fn rotate_min_first(t: [u32; 3]) -> [u32; 3] {
    let [a, b, c] = t;
    if a <= b && a <= c {
        [a, b, c]
    } else if b <= a && b <= c {
        [b, c, a]
    } else {
        [c, a, b]
    }
}

/// Face adjacency of a tetrahedron list, checked: every face in one or two
/// tetrahedra, with opposite orientations when two.
pub(super) struct Adjacency {
    /// `neighbours[t][k]`: across the face opposite vertex `k`, or `NO_TET`.
    pub neighbours: Vec<[u32; 4]>,
    /// The number of distinct faces.
    pub n_faces: usize,
}

pub(super) fn adjacency(tets: &[[u32; 4]]) -> Result<Adjacency, String> {
    let mut faces: Vec<([u32; 3], u32, u8)> = Vec::with_capacity(4 * tets.len());
    for (t, tet) in (0u32..).zip(tets) {
        for k in 0..4u8 {
            let mut f = outward_face(tet, k as usize);
            f.sort_unstable();
            faces.push((f, t, k));
        }
    }
    faces.sort_unstable();
    let mut neighbours = vec![[NO_TET; 4]; tets.len()];
    let mut n_faces = 0;
    let mut i = 0;
    while i < faces.len() {
        let mut j = i + 1;
        while j < faces.len() && faces[j].0 == faces[i].0 {
            j += 1;
        }
        n_faces += 1;
        match j - i {
            1 => {}
            2 => {
                let (_, t1, k1) = faces[i];
                let (_, t2, k2) = faces[i + 1];
                let a = outward_face(&tets[t1 as usize], k1 as usize);
                let b = outward_face(&tets[t2 as usize], k2 as usize);
                if a != [b[0], b[2], b[1]] {
                    return Err(format!(
                        "face {:?} of tetrahedra {t1} and {t2} has the same orientation in both \
                         (they overlap, or one is inverted)",
                        faces[i].0
                    ));
                }
                neighbours[t1 as usize][k1 as usize] = t2;
                neighbours[t2 as usize][k2 as usize] = t1;
            }
            m => {
                return Err(format!(
                    "face {:?} is shared by {m} tetrahedra (at most 2 allowed)",
                    faces[i].0
                ));
            }
        }
        i = j;
    }
    Ok(Adjacency {
        neighbours,
        n_faces,
    })
}

/// Local indices `[k, l]` of the two faces of a tetrahedron that contain
/// the edge of local vertices `i`, `j` (faces are named by their opposite
/// vertex, so these are the other two indices).
fn faces_around_edge(i: usize, j: usize) -> [usize; 2] {
    let mut out = [0; 2];
    let mut n = 0;
    for m in 0..4 {
        if m != i && m != j {
            out[n] = m;
            n += 1;
        }
    }
    out
}

/// See [`super::check_ball`]. Node ids far above the number of
/// tetrahedra are renumbered densely first (the checks allocate per node).
pub(super) fn check_ball(tets: &[[u32; 4]]) -> Result<Adjacency, String> {
    let max_id = tets.iter().flatten().copied().max().unwrap_or(0) as usize;
    if max_id > 16 * tets.len() + 1024 {
        let mut ids: Vec<u32> = tets.iter().flatten().copied().collect();
        ids.sort_unstable();
        ids.dedup();
        let dense: Vec<[u32; 4]> = tets
            .iter()
            .map(|t| t.map(|v| ids.binary_search(&v).unwrap_or(0) as u32))
            .collect();
        return check_ball_dense(&dense)
            .map_err(|e| format!("(node ids renumbered densely, in ascending order) {e}"));
    }
    check_ball_dense(tets)
}

fn check_ball_dense(tets: &[[u32; 4]]) -> Result<Adjacency, String> {
    if tets.is_empty() {
        return Err("no tetrahedra".into());
    }
    for (t, tet) in tets.iter().enumerate() {
        let mut s = *tet;
        s.sort_unstable();
        if s.windows(2).any(|w| w[0] == w[1]) {
            return Err(format!("tetrahedron {t} {tet:?} repeats a vertex"));
        }
    }
    {
        let sets = super::node_sets(tets);
        if let Some(w) = sets.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("tetrahedron {:?} occurs twice", w[0]));
        }
    }
    let adj = adjacency(tets)?;
    let nb = &adj.neighbours;
    // connected through faces
    let mut dsu = Dsu::new(tets.len());
    for (t, n) in (0u32..).zip(nb) {
        for &m in n {
            if m != NO_TET {
                dsu.union(t, m);
            }
        }
    }
    let root = dsu.find(0);
    if let Some(t) = (0..tets.len() as u32).find(|&t| dsu.find(t) != root) {
        return Err(format!(
            "not connected through faces: tetrahedron {t} is apart from tetrahedron 0"
        ));
    }
    // edges, and the link of each edge: one cycle (interior) or one path
    let mut edges: Vec<(u32, u32, u32, u8, u8)> = Vec::with_capacity(6 * tets.len());
    for (t, tet) in (0u32..).zip(tets) {
        for i in 0..4u8 {
            for j in (i + 1)..4 {
                let (a, b) = (tet[i as usize], tet[j as usize]);
                let (lo, hi, li, lj) = if a < b { (a, b, i, j) } else { (b, a, j, i) };
                edges.push((lo, hi, t, li, lj));
            }
        }
    }
    edges.sort_unstable();
    let mut n_edges = 0;
    let mut i = 0;
    while i < edges.len() {
        let mut j = i + 1;
        while j < edges.len() && edges[j].0 == edges[i].0 && edges[j].1 == edges[i].1 {
            j += 1;
        }
        n_edges += 1;
        let (a, b, s, _, _) = edges[i];
        let group = j - i;
        // the two neighbours of `t` around edge (a, b)
        let around = |t: u32| -> [u32; 2] {
            let tet = &tets[t as usize];
            let li = tet.iter().position(|&v| v == a).unwrap_or(0);
            let lj = tet.iter().position(|&v| v == b).unwrap_or(0);
            let [k, l] = faces_around_edge(li, lj);
            [nb[t as usize][k], nb[t as usize][l]]
        };
        let mut count = 1;
        for dir in 0..2 {
            let mut prev = s;
            let mut cur = around(s)[dir];
            while cur != NO_TET && cur != s {
                count += 1;
                if count > group {
                    return Err(format!(
                        "the tetrahedra around edge ({a}, {b}) do not form a fan"
                    ));
                }
                let [n1, n2] = around(cur);
                let next = if n1 == prev { n2 } else { n1 };
                prev = cur;
                cur = next;
            }
            if cur == s {
                break; // a closed fan: interior edge
            }
        }
        if count != group {
            return Err(format!(
                "edge ({a}, {b}): its {group} tetrahedra form more than one fan (pinched edge)"
            ));
        }
        i = j;
    }
    // vertices, and the link of each vertex: a sphere or a disk
    let (n_nodes, stars) = super::filter::Csr::node_stars(tets);
    let mut on_boundary = vec![false; n_nodes];
    let mut boundary_tris: Vec<[u32; 3]> = Vec::new();
    for (t, tet) in tets.iter().enumerate() {
        for k in 0..4 {
            if nb[t][k] == NO_TET {
                let f = outward_face(tet, k);
                for &v in &f {
                    on_boundary[v as usize] = true;
                }
                boundary_tris.push(f);
            }
        }
    }
    let mut edges_at = vec![0i64; n_nodes];
    {
        let mut i = 0;
        while i < edges.len() {
            let (a, b) = (edges[i].0, edges[i].1);
            edges_at[a as usize] += 1;
            edges_at[b as usize] += 1;
            while i < edges.len() && edges[i].0 == a && edges[i].1 == b {
                i += 1;
            }
        }
    }
    // faces at v: each face counted once (interior faces from the lower
    // tetrahedron index)
    let mut faces_at = vec![0i64; n_nodes];
    for (t, tet) in tets.iter().enumerate() {
        for k in 0..4 {
            let n = nb[t][k];
            if n == NO_TET || (n as usize) > t {
                for (m, &v) in tet.iter().enumerate() {
                    if m != k {
                        faces_at[v as usize] += 1;
                    }
                }
            }
        }
    }
    let mut n_vertices = 0;
    let mut dsu = Dsu::new(stars.list.len());
    for v in 0..n_nodes as u32 {
        let star = stars.of(v);
        if star.is_empty() {
            continue;
        }
        n_vertices += 1;
        let base = stars.start[v as usize] as u32;
        for (pos, &t) in star.iter().enumerate() {
            let tet = &tets[t as usize];
            for k in 0..4 {
                let n = nb[t as usize][k];
                if tet[k] == v || n == NO_TET {
                    continue;
                }
                if let Some(pn) = star.iter().position(|&s| s == n) {
                    dsu.union(base + pos as u32, base + pn as u32);
                }
            }
        }
        let r = dsu.find(base);
        if (1..star.len() as u32).any(|p| dsu.find(base + p) != r) {
            return Err(format!(
                "the tetrahedra around vertex {v} form more than one cluster (pinched vertex)"
            ));
        }
        let chi = edges_at[v as usize] - faces_at[v as usize] + star.len() as i64;
        let want = if on_boundary[v as usize] { 1 } else { 2 };
        if chi != want {
            return Err(format!(
                "the link of vertex {v} has Euler characteristic {chi}, not {want} (not a {})",
                if want == 1 { "disk" } else { "sphere" }
            ));
        }
    }
    // the boundary: a closed, oriented, connected surface of χ = 2
    let mut directed: Vec<(u32, u32, u32)> = Vec::with_capacity(3 * boundary_tris.len());
    for (f, tri) in (0u32..).zip(&boundary_tris) {
        for m in 0..3 {
            directed.push((tri[m], tri[(m + 1) % 3], f));
        }
    }
    directed.sort_unstable();
    if let Some(w) = directed
        .windows(2)
        .find(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
    {
        return Err(format!(
            "boundary edge ({}, {}) is used twice in the same direction",
            w[0].0, w[0].1
        ));
    }
    let mut dsu = Dsu::new(boundary_tris.len());
    for &(a, b, f) in &directed {
        match directed.binary_search_by(|e| (e.0, e.1).cmp(&(b, a))) {
            Ok(p) => dsu.union(f, directed[p].2),
            Err(_) => {
                return Err(format!(
                    "boundary edge ({a}, {b}) has no opposite triangle: the boundary is not closed"
                ));
            }
        }
    }
    if !boundary_tris.is_empty() {
        let r = dsu.find(0);
        if (0..boundary_tris.len() as u32).any(|f| dsu.find(f) != r) {
            return Err("the boundary surface is not connected".into());
        }
    }
    let vb = on_boundary.iter().filter(|&&b| b).count() as i64;
    let chi_b = vb - (directed.len() / 2) as i64 + boundary_tris.len() as i64;
    if chi_b != 2 {
        return Err(format!(
            "the boundary surface has Euler characteristic {chi_b}, not 2 (not a sphere)"
        ));
    }
    let chi = n_vertices - n_edges as i64 + adj.n_faces as i64 - tets.len() as i64;
    if chi != 1 {
        return Err(format!(
            "Euler characteristic V - E + F - T = {chi}, not 1 (not a ball)"
        ));
    }
    Ok(adj)
}

/// See [`super::check_delaunay`].
pub(super) fn check_delaunay(points: &[[f64; 3]], tets: &[[u32; 4]]) -> Result<(), String> {
    for (t, tet) in tets.iter().enumerate() {
        if let Some(&v) = tet.iter().find(|&&v| v as usize >= points.len()) {
            return Err(format!(
                "tetrahedron {t} {tet:?}: node {v} out of range ({} points)",
                points.len()
            ));
        }
    }
    if let Some(i) = points.iter().position(|p| p.iter().any(|x| !x.is_finite())) {
        return Err(format!("point {i} has a non-finite coordinate"));
    }
    let p = |v: u32| &points[v as usize];
    for (t, tet) in tets.iter().enumerate() {
        let [a, b, c, d] = *tet;
        if orient(p(a), p(b), p(c), p(d)) <= 0.0 {
            return Err(format!("tetrahedron {t} {tet:?} has no positive volume"));
        }
    }
    let adj = check_ball(tets)?;
    for (t, tet) in tets.iter().enumerate() {
        for k in 0..4 {
            let n = adj.neighbours[t][k];
            if n == NO_TET || (n as usize) < t {
                continue;
            }
            let other = &tets[n as usize];
            let Some(&e) = other.iter().find(|v| !tet.contains(v)) else {
                return Err(format!("tetrahedra {t} and {n} have the same vertices"));
            };
            let [a, b, c, d] = *tet;
            if in_sphere(p(a), p(b), p(c), p(d), p(e)) > 0.0 {
                return Err(format!(
                    "node {e} of tetrahedron {n} lies strictly inside the circumsphere of \
                     its neighbour {t} {tet:?}: not Delaunay"
                ));
            }
        }
    }
    Ok(())
}

/// Whether `tets` (with `neighbours`, `NO_TET` on the hull), once the
/// Delaunay tetrahedralisation of some points, is exactly *the* Delaunay
/// tetrahedralisation of `points` (finite and in range, one per node, all
/// nodes vertices): every tetrahedron strictly positive, every interior
/// face strictly locally Delaunay, the hull strictly convex at every hull
/// vertex. `hull` are the outward hull triangles, `hull_adj` the hull
/// neighbours of each node (CSR over nodes, empty for interior ones).
///
/// Why that suffices: the hull surface is a combinatorial sphere; strictly
/// convex at each vertex it is locally convex, hence (closed, connected)
/// the boundary of a convex body (van Heijenoort 1952), which then contains
/// every vertex. The piecewise-linear map from the complex onto that body
/// has degree 1 (its boundary goes once around), and every tetrahedron
/// being positive, each interior point is covered exactly once: a
/// tetrahedralisation of the convex hull. Locally Delaunay at every face,
/// it is Delaunay (Delaunay's lemma); strictly, it is the unique one, so a
/// rebuild would return the same tetrahedra.
pub(super) fn still_delaunay(
    points: &[[f64; 3]],
    tets: &[[u32; 4]],
    neighbours: &[[u32; 4]],
    hull: &[[u32; 3]],
    hull_adj: &super::filter::Csr,
) -> bool {
    let p = |v: u32| &points[v as usize];
    for tet in tets {
        let [a, b, c, d] = *tet;
        if orient(p(a), p(b), p(c), p(d)) <= 0.0 {
            return false;
        }
    }
    for (t, (tet, nb)) in tets.iter().zip(neighbours).enumerate() {
        for &n in nb {
            if n == NO_TET || (n as usize) < t {
                continue;
            }
            let Some(&e) = tets[n as usize].iter().find(|v| !tet.contains(v)) else {
                return false;
            };
            let [a, b, c, d] = *tet;
            if in_sphere(p(a), p(b), p(c), p(d), p(e)) >= 0.0 {
                return false;
            }
        }
    }
    for tri in hull {
        let [a, b, c] = *tri;
        for &v in tri {
            for &w in hull_adj.of(v) {
                if w != a && w != b && w != c && orient(p(a), p(b), p(c), p(w)) >= 0.0 {
                    return false;
                }
            }
        }
    }
    true
}
