//! Tetrahedron quality and the boundary filter ("peeling") that removes
//! hull slivers while keeping the complex a 3-ball.
//!
//! # Why a guard
//!
//! The 2D rule — repeatedly remove a boundary triangle of low quality —
//! applied as such to tetrahedra can pinch the complex: removing a
//! tetrahedron `t` leaves a 3-ball only if `t` meets the boundary `∂K` of
//! the current complex `K` in a disk, namely exactly in the closure of its
//! `k` exposed faces (and then it meets the rest of `K` in the closure of
//! the other faces — the inverse of an elementary shelling step). Anything
//! else of `t` on `∂K` becomes a pinch:
//!
//! * `k = 1` (face opposite vertex `v` exposed): `v` must not be on `∂K`
//!   (else the new boundary touches the old one at `v`: a pinched vertex);
//! * `k = 2` (the exposed faces share edge `e`, the other two share edge
//!   `e'`): no other tetrahedron may hold `e` (else two parts of the
//!   boundary meet along `e`: a pinched edge), and `e'` must not be on
//!   `∂K`;
//! * `k = 3` (the exposed faces share vertex `v`): no other tetrahedron
//!   may hold `v` — and then removing `t` would cut `v` off (no bar would
//!   hold it), so it is never removed (below);
//! * `k = 4`: `t` is all that is left; it is kept, so the result is never
//!   empty.
//!
//! Removals that fail the test are skipped (counted in
//! [`PeelOutcome::blocked`]) and retried after any later removal around
//! them.
//!
//! # No node cut off
//!
//! Only a `k = 3` removal can leave a node in no kept tetrahedron (with
//! `k = 1` or `2` the kept face neighbours of `t` hold all four of its
//! vertices), and [`peel`] never makes it. The tetrahedron left at such a
//! node is whatever the lowest-quality-first order reached last, often a
//! flat sliver (S2 at force 20: `q` from 0.0008 to 0.06) that holds the
//! node by three nearly coplanar bars — a near-mechanism. So [`filter`]
//! runs the peel again with, for every node the first run would have cut
//! off, the best-shaped tetrahedron of its Delaunay star (highest `q`,
//! ties by index) protected from removal, and repeats while a run cuts
//! off a node without one (at most [`MAX_ROUNDS`] runs; a node cut off in
//! the last keeps its sliver). Protection only refuses removals, so the
//! result is still a 3-ball; one tetrahedron per node (fewer when nodes
//! share their best one) is the fewest that attaches them. The tetrahedra
//! kept so are counted in [`PeelOutcome::attaching`]. Where no node would
//! be cut off (every undeformed perturbed lattice at the default
//! tolerance), the first run is the outcome, unchanged. On perturbed lattices at the default tolerance the plain rule
//! happens to give a ball too, but at lower tolerances or larger
//! perturbations it often does not (the quality study in the docs counts
//! it), while the guarded filter always does (checked by
//! [`super::check_ball`] in the tests).
//!
//! # Material persists
//!
//! The sliver rule exists to drop the flat tetrahedra the Delaunay
//! tetrahedralisation of the *current* positions puts across the hull,
//! not material because the material is stretched. When a remodelled
//! aggregate is re-tetrahedralised ([`super::Tetrahedra::rebuild`]), a
//! tetrahedron whose four nodes were a kept tetrahedron of the previous
//! complex is material: [`filter_with`] never removes it, whatever its
//! current quality (as a protected one above, so the result is still a
//! ball). Only the new tetrahedra face the sliver rule, measured on the
//! current positions or on the nodes' reference ones
//! ([`super::SliverMeasure`]). Without this, S2 on the force-20 ramp
//! peeled stretched material from step 66 on (bars 1 250 → 1 102 by
//! step 78), softened, stretched more and ran away (displacement 74.8
//! at step 78, frozen 4.19) until Newton failed at step 79; with it all
//! 80 steps run (the plain rule would peel up to 49 kept tetrahedra a
//! step), the kept complex's reference volume within +1.5 % of the first.
//! Measured on the reference positions instead, new tetrahedra born of
//! flips in stretched material are flat in `X` and get peeled: the
//! reference volume falls by 7.2 % by step 80 (`tests/aggregate_material.rs`).
//!
//! # Order
//!
//! With the guard the outcome can depend on the order of removals
//! (removing one tetrahedron can raise a neighbour's `k`), so the order is
//! fixed: always the removable boundary tetrahedron of lowest quality,
//! ties by index (a binary heap; a refused tetrahedron waits until a
//! removal touches one of its vertices). The result is a function of the
//! input alone.

use super::NO_TET;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// `a × b`.
#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// The normalised quality `q = 3 r / R` of a tetrahedron (module docs of
/// the parent).
pub(super) fn quality(p: [[f64; 3]; 4]) -> f64 {
    let [a, b, c, d] = p;
    let (u, v, w) = (sub(b, a), sub(c, a), sub(d, a));
    // six times the signed volume
    let six_v = dot(u, cross(v, w));
    // sum of the face areas
    let area = 0.5
        * (norm(cross(u, v))
            + norm(cross(u, w))
            + norm(cross(v, w))
            + norm(cross(sub(c, b), sub(d, b))));
    let inradius = 0.5 * six_v.abs() / area; // 3V / S
    // circumcentre relative to `a`: (|u|² v×w + |v|² w×u + |w|² u×v) / (2 u·(v×w))
    let (vw, wu, uv) = (cross(v, w), cross(w, u), cross(u, v));
    let (uu, vv, ww) = (dot(u, u), dot(v, v), dot(w, w));
    let num = [
        uu * vw[0] + vv * wu[0] + ww * uv[0],
        uu * vw[1] + vv * wu[1] + ww * uv[1],
        uu * vw[2] + vv * wu[2] + ww * uv[2],
    ];
    let circumradius = norm(num) / (2.0 * six_v.abs());
    let q = 3.0 * inradius / circumradius;
    if six_v != 0.0 && q.is_finite() {
        q.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// What the filter did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct PeelOutcome {
    /// Per tetrahedron: kept.
    pub keep: Vec<bool>,
    /// Tetrahedra removed.
    pub removed: usize,
    /// Removals skipped by the ball guard (a tetrahedron may count more
    /// than once).
    pub blocked: usize,
    /// The removed tetrahedra in the order of removal.
    pub order: Vec<u32>,
    /// The nodes whose last tetrahedron the quality rule asked to remove
    /// (a `k = 3` removal refused because it would cut the node off),
    /// ascending, unique.
    pub cut_off: Vec<u32>,
    /// Tetrahedra kept to attach a node ([`filter`]): those protected as a
    /// cut-off node's best-shaped one, plus one for each node of
    /// [`Self::cut_off`] in the last run.
    pub attaching: usize,
    /// Tetrahedra kept as material ([`filter_with`]'s `persistent`): all
    /// of them, since they are never removed.
    pub persisted: usize,
}

/// The most peels [`filter`] runs (module docs): the first, and one per
/// round of protections.
pub(super) const MAX_ROUNDS: usize = 4;

/// The guarded peel (module docs) that never leaves a node outside every
/// kept tetrahedron and attaches each node it would have cut off by its
/// best-shaped tetrahedron: [`peel`] re-run with protections. Identical
/// to `peel(…, true, &[])` where that cuts no node off.
pub(super) fn filter(
    points: &[[f64; 3]],
    tets: &[[u32; 4]],
    neighbours: &[[u32; 4]],
    tol: f64,
) -> PeelOutcome {
    filter_with(points, points, tets, neighbours, tol, &[])
}

/// [`filter`] of a remodelled complex (module docs, "Material
/// persists"): the tetrahedra marked in `persistent` (which may be
/// shorter than `tets`: the rest unmarked) are never removed, and the
/// quality rule measures the others on `measure` (the current `points`,
/// or the nodes' reference positions; same length). A cut-off node is
/// attached by the tetrahedron of its star best shaped in `points` — the
/// shape its bars have now. With `measure == points` and nothing
/// persistent, [`filter`].
pub(super) fn filter_with(
    points: &[[f64; 3]],
    measure: &[[f64; 3]],
    tets: &[[u32; 4]],
    neighbours: &[[u32; 4]],
    tol: f64,
    persistent: &[bool],
) -> PeelOutcome {
    let mut protected: Vec<bool> = (0..tets.len())
        .map(|t| persistent.get(t) == Some(&true))
        .collect();
    let persisted = protected.iter().filter(|&&p| p).count();
    let mut out = peel(measure, tets, neighbours, tol, true, &protected);
    out.persisted = persisted;
    if out.cut_off.is_empty() {
        return out;
    }
    let (_, stars) = Csr::node_stars(tets);
    let q_of = |t: u32| {
        let p = |i: u32| points.get(i as usize).copied().unwrap_or([f64::NAN; 3]);
        quality(tets[t as usize].map(p))
    };
    for _ in 1..MAX_ROUNDS {
        if out.cut_off.is_empty() {
            break;
        }
        for &v in &out.cut_off {
            // the highest quality, the lowest index among equals
            let best = stars.of(v).iter().copied().fold(None, |best, t| {
                let q = q_of(t);
                match best {
                    Some((_, bq)) if bq >= q => best,
                    _ => Some((t, q)),
                }
            });
            if let Some((t, _)) = best {
                protected[t as usize] = true;
            }
        }
        out = peel(measure, tets, neighbours, tol, true, &protected);
    }
    // a node in a persistent tetrahedron is never cut off, so the
    // protections beyond the persistent ones are all attaching
    out.attaching = protected.iter().filter(|&&p| p).count() - persisted + out.cut_off.len();
    out.persisted = persisted;
    out
}

/// A list per node (compressed rows: node `v`'s entries are
/// `list[start[v]..start[v + 1]]`).
#[derive(Clone, Debug, Default)]
pub(super) struct Csr {
    pub start: Vec<usize>,
    pub list: Vec<u32>,
}

impl Csr {
    /// From `(node, entry)` pairs with nodes below `n_nodes` (others
    /// ignored); entries keep their order within a node.
    pub fn from_pairs(n_nodes: usize, pairs: &[(u32, u32)]) -> Self {
        let mut start = vec![0usize; n_nodes + 1];
        for &(v, _) in pairs {
            if let Some(s) = start.get_mut(v as usize + 1) {
                *s += 1;
            }
        }
        for i in 0..n_nodes {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut list = vec![0u32; start[n_nodes]];
        for &(v, e) in pairs {
            if let Some(f) = fill.get_mut(v as usize) {
                list[*f] = e;
                *f += 1;
            }
        }
        Csr { start, list }
    }

    /// The nodes `tets` uses (one past the largest index) and the
    /// tetrahedra around each of them ([`Csr::stars`]).
    pub fn node_stars(tets: &[[u32; 4]]) -> (usize, Self) {
        let n_nodes = tets
            .iter()
            .flatten()
            .map(|&v| v as usize + 1)
            .max()
            .unwrap_or(0);
        (n_nodes, Self::stars(n_nodes, tets))
    }

    /// The tetrahedra around each node, ascending.
    pub fn stars(n_nodes: usize, tets: &[[u32; 4]]) -> Self {
        let pairs: Vec<(u32, u32)> = (0u32..)
            .zip(tets)
            .flat_map(|(t, tet)| tet.iter().map(move |&v| (v, t)))
            .collect();
        Self::from_pairs(n_nodes, &pairs)
    }

    #[inline]
    pub fn of(&self, v: u32) -> &[u32] {
        let v = v as usize;
        match (self.start.get(v), self.start.get(v + 1)) {
            (Some(&a), Some(&b)) => &self.list[a..b],
            _ => &[],
        }
    }
}

/// The edges `[a, b]` (`a < b`) of `tets` over nodes `0..n_nodes`, sorted,
/// unique; built node by node from the stars (cheaper than sorting the
/// `6 T` edge copies).
pub(super) fn edges(n_nodes: usize, tets: &[[u32; 4]]) -> Vec<[u32; 2]> {
    let stars = Csr::stars(n_nodes, tets);
    let mut mark = vec![u32::MAX; n_nodes];
    let mut out = Vec::with_capacity(tets.len() + tets.len() / 4 + 16);
    let mut buf = Vec::new();
    for v in 0..n_nodes as u32 {
        buf.clear();
        for &t in stars.of(v) {
            for &w in &tets[t as usize] {
                if w > v && mark[w as usize] != v {
                    mark[w as usize] = v;
                    buf.push(w);
                }
            }
        }
        buf.sort_unstable();
        out.extend(buf.iter().map(|&w| [v, w]));
    }
    out
}

/// The two local indices other than `i` and `j`.
fn others(i: usize, j: usize) -> [usize; 2] {
    let mut out = [0; 2];
    let mut n = 0;
    for m in 0..4 {
        if m != i && m != j && n < 2 {
            out[n] = m;
            n += 1;
        }
    }
    out
}

/// The filter: repeatedly remove the tetrahedron of lowest quality among
/// those with a face on the current boundary, quality below `tol`, and
/// (with `guard`) whose removal keeps the complex a 3-ball (module docs).
/// `neighbours[t][k]` is across the face opposite vertex `k`, `NO_TET` on
/// the hull. Without `guard` it is the plain rule, for comparison (it
/// cuts nodes off). With it, a removal that would cut a node off is never
/// made (the node goes to [`PeelOutcome::cut_off`]), and the tetrahedra
/// marked in `protected` (which may be shorter than `tets`: the rest
/// unmarked) are never removed.
pub(super) fn peel(
    points: &[[f64; 3]],
    tets: &[[u32; 4]],
    neighbours: &[[u32; 4]],
    tol: f64,
    guard: bool,
    protected: &[bool],
) -> PeelOutcome {
    let n_tets = tets.len();
    let mut keep = vec![true; n_tets];
    let mut q_cache = vec![f64::NAN; n_tets];
    let mut q_of = |t: usize| -> f64 {
        if q_cache[t].is_nan() {
            let p = |i: u32| points.get(i as usize).copied().unwrap_or([f64::NAN; 3]);
            let [a, b, c, d] = tets[t];
            q_cache[t] = quality([p(a), p(b), p(c), p(d)]);
        }
        q_cache[t]
    };
    // min-heap on (quality, index); quality in [0, 1], so its bits order it
    let mut heap: BinaryHeap<Reverse<(u64, u32)>> = BinaryHeap::new();
    for t in 0..n_tets {
        if neighbours[t].contains(&NO_TET) {
            let q = q_of(t);
            if q < tol {
                heap.push(Reverse((q.to_bits(), t as u32)));
            }
        }
    }
    if heap.is_empty() {
        return PeelOutcome {
            keep,
            removed: 0,
            blocked: 0,
            order: Vec::new(),
            cut_off: Vec::new(),
            attaching: 0,
            persisted: 0,
        };
    }
    let (n_nodes, stars) = Csr::node_stars(tets);
    let mut vertex_use: Vec<u32> = (0..n_nodes)
        .map(|v| stars.of(v as u32).len() as u32)
        .collect();
    // whether face k of kept tetrahedron s is on the current boundary
    let exposed_face = |keep: &[bool], s: usize, k: usize| {
        let n = neighbours[s][k];
        n == NO_TET || !keep[n as usize]
    };
    let on_boundary_vertex = |keep: &[bool], stars: &Csr, v: u32| {
        stars.of(v).iter().any(|&s| {
            let s = s as usize;
            keep[s] && (0..4).any(|k| tets[s][k] != v && exposed_face(keep, s, k))
        })
    };
    let on_boundary_edge = |keep: &[bool], stars: &Csr, a: u32, b: u32| {
        stars.of(a).iter().any(|&s| {
            let s = s as usize;
            keep[s]
                && tets[s].contains(&b)
                && (0..4).any(|k| tets[s][k] != a && tets[s][k] != b && exposed_face(keep, s, k))
        })
    };
    let (mut removed, mut blocked) = (0, 0);
    let mut order = Vec::new();
    // refused by the guard, waiting for a change around them
    let mut waiting = vec![false; n_tets];
    let mut cut_off = Vec::new();
    while let Some(Reverse((_, t))) = heap.pop() {
        let ti = t as usize;
        if !keep[ti] || (guard && protected.get(ti) == Some(&true)) {
            continue;
        }
        let tet = tets[ti];
        let mut exposed = [0usize; 4];
        let mut k = 0;
        for f in 0..4 {
            if exposed_face(&keep, ti, f) {
                exposed[k] = f;
                k += 1;
            }
        }
        let removable = match k {
            0 => false,
            _ if !guard => true,
            4 => false,
            1 => {
                // the vertex opposite the exposed face must be interior:
                // otherwise t meets the boundary in a triangle and a point
                !on_boundary_vertex(&keep, &stars, tet[exposed[0]])
            }
            2 => {
                // the edge of the two exposed faces must be in no other
                // tetrahedron, the edge of the two others not on the boundary
                let (i, j) = (exposed[0], exposed[1]);
                let [m, n] = others(i, j);
                let (a, b) = (tet[m], tet[n]);
                !stars
                    .of(a)
                    .iter()
                    .any(|&s| s != t && keep[s as usize] && tets[s as usize].contains(&b))
                    && !on_boundary_edge(&keep, &stars, tet[i], tet[j])
            }
            _ => {
                // three exposed faces share the fourth vertex, which must be
                // in no other tetrahedron (else a pinch) — but then it would
                // be cut off, so t is kept (module docs); the vertex's use
                // never rises again, so neither case ever allows it
                let m = 6 - exposed[0] - exposed[1] - exposed[2];
                if vertex_use.get(tet[m] as usize) == Some(&1) {
                    cut_off.push(tet[m]);
                    continue;
                }
                false
            }
        };
        if !removable {
            if (1..4).contains(&k) {
                blocked += 1;
                waiting[ti] = true;
            }
            continue;
        }
        keep[ti] = false;
        removed += 1;
        order.push(t);
        for &v in &tet {
            if let Some(u) = vertex_use.get_mut(v as usize) {
                *u -= 1;
            }
        }
        // newly exposed: the face neighbours; possibly unblocked: the
        // waiting tetrahedra around t's vertices (the guard looks no further)
        for &n in &neighbours[ti] {
            if n != NO_TET && keep[n as usize] {
                let q = q_of(n as usize);
                if q < tol {
                    heap.push(Reverse((q.to_bits(), n)));
                }
            }
        }
        for &v in &tet {
            for &s in stars.of(v) {
                let si = s as usize;
                if keep[si] && waiting[si] {
                    waiting[si] = false;
                    heap.push(Reverse((q_of(si).to_bits(), s)));
                }
            }
        }
    }
    cut_off.sort_unstable();
    cut_off.dedup();
    PeelOutcome {
        keep,
        removed,
        blocked,
        order,
        attaching: cut_off.len(),
        cut_off,
        persisted: 0,
    }
}
