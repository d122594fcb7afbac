//! Incremental Bowyer–Watson insertion with exact predicates.
//!
//! The triangulation is closed by *ghost* tetrahedra: one per hull
//! triangle, joining it to a vertex at infinity ([`INF`]), so every
//! tetrahedron has four neighbours. Vertex `k` of a tetrahedron faces
//! neighbour `k`. Finite tetrahedra are positively oriented
//! ([`orient`] > 0); a ghost is oriented as if its infinite vertex were a
//! point far outside its hull triangle.
//!
//! Inserting `p`:
//!
//! 1. *locate* — a visibility walk from the last tetrahedron created (the
//!    insertion order makes it close): cross any face that has `p`
//!    strictly on its far side, starting the test at a random face (a
//!    stochastic walk); stop in the finite tetrahedron whose closure holds
//!    `p`, or in the ghost of the hull triangle `p` sees;
//! 2. *cavity* — the tetrahedra in conflict with `p`, grown by adjacency
//!    from the located one: a finite tetrahedron whose circumsphere holds
//!    `p` **strictly** inside; a ghost whose hull triangle has `p`
//!    strictly on its outer side, or in its plane and strictly inside its
//!    circumcircle (equivalently: in conflict with the finite tetrahedron
//!    behind it);
//! 3. *star* — replace the cavity by the tetrahedra joining `p` to its
//!    boundary triangles.
//!
//! With exact predicates and the strict conflict test, the cavity is
//! star-shaped from `p` and every new tetrahedron is non-degenerate (a
//! boundary triangle coplanar with `p` would have `p` strictly inside the
//! circle it shares with the cavity's sphere, putting its other tetrahedron
//! in conflict too), so the result is *a* Delaunay triangulation at every
//! step, also for exactly cospherical or coplanar subsets (a lattice):
//! ties (`in_sphere == 0`) are left as they are, a consistent tie-break
//! that depends only on the insertion order, which depends only on the
//! input. No symbolic perturbation is needed because nothing is decided by
//! a zero determinant.

use rand::rngs::StdRng;
use rand::{RngCore, SeedableRng};

use super::order::brio;
use super::predicates::{collinear, in_sphere, orient};
use super::{Delaunay3Error, NO_TET};

/// The vertex at infinity of ghost tetrahedra.
pub(super) const INF: u32 = u32::MAX;

/// Marks a free slot (in its first vertex).
const DEAD: u32 = u32::MAX - 1;

/// The triangulation being built.
pub(super) struct Builder<'a> {
    pts: &'a [[f64; 3]],
    /// Vertices; `INF` in ghosts, `[DEAD; 4]` for a free slot.
    tv: Vec<[u32; 4]>,
    /// `tn[t][k]`: the tetrahedron across the face opposite `tv[t][k]`.
    tn: Vec<[u32; 4]>,
    free: Vec<u32>,
    /// Visit stamps of the current insertion (`2 gen`: in conflict,
    /// `2 gen + 1`: tested, not in conflict).
    mark: Vec<u32>,
    generation: u32,
    /// Which face the walk tries first (seeded: reproducible for the rand
    /// version Cargo.lock pins).
    rng: StdRng,
    last: u32,
    // scratch, kept between insertions
    stack: Vec<u32>,
    cavity: Vec<u32>,
    boundary: Vec<(u32, usize)>,
    fresh: Vec<([u32; 4], usize, u32, u32)>,
    created: Vec<u32>,
    table: EdgeLinks,
}

/// The four faces of a tetrahedron `[v0, v1, v2, v3]`: face `k` (opposite
/// `v_k`) as local indices, ordered so that it is counter-clockwise seen
/// from outside when the tetrahedron is positively oriented.
pub(super) const FACE_OUT: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// Pairs up the new tetrahedra's faces through the inserted point: face
/// `(p, u, v)` is keyed by its edge `(u, v)`, `u < v` (so `u` is finite:
/// `INF` is the largest id), in a short list per `u` (its cavity-boundary
/// degree, about 3). Internal ids follow the insertion order, so the
/// `head` entries touched by one cavity are close together.
struct EdgeLinks {
    /// Per node: first entry of its list, or `NONE`.
    head: Vec<u32>,
    /// `(v, tetrahedron, face, next entry)`; `face == u8::MAX` once paired.
    entries: Vec<(u32, u32, u8, u32)>,
    /// The `u` of each entry, to reset `head`.
    owners: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl EdgeLinks {
    fn new(n: usize) -> Self {
        EdgeLinks {
            head: vec![NONE; n],
            entries: Vec::new(),
            owners: Vec::new(),
        }
    }

    /// Files face `val` under edge `(a, b)`, or returns (and marks paired)
    /// the face filed under it before.
    #[inline]
    fn pair(&mut self, a: u32, b: u32, val: (u32, u8)) -> Option<(u32, u8)> {
        let (u, v) = if a < b { (a, b) } else { (b, a) };
        let mut e = self.head[u as usize];
        while e != NONE {
            let entry = &mut self.entries[e as usize];
            if entry.0 == v && entry.2 != u8::MAX {
                let found = (entry.1, entry.2);
                entry.2 = u8::MAX;
                return Some(found);
            }
            e = entry.3;
        }
        let id = self.entries.len() as u32;
        self.entries.push((v, val.0, val.1, self.head[u as usize]));
        self.owners.push(u);
        self.head[u as usize] = id;
        None
    }

    /// Whether every face got its partner, then empties the lists.
    fn clear(&mut self) -> bool {
        let all_paired = self.entries.iter().all(|e| e.2 == u8::MAX);
        for &u in &self.owners {
            self.head[u as usize] = NONE;
        }
        self.entries.clear();
        self.owners.clear();
        all_paired
    }
}

impl<'a> Builder<'a> {
    /// The point of vertex `v` (finite).
    #[inline(always)]
    fn p(&self, v: u32) -> &'a [f64; 3] {
        &self.pts[v as usize]
    }

    /// Orientation of tetrahedron `v` with its vertex `k` replaced by `x`
    /// (the other three finite).
    #[inline]
    fn orient_with(&self, v: &[u32; 4], k: usize, x: &[f64; 3]) -> f64 {
        let q = |i: usize| if i == k { x } else { self.p(v[i]) };
        orient(q(0), q(1), q(2), q(3))
    }

    /// Whether tetrahedron `t` is in conflict with `x` (module docs).
    #[inline]
    fn conflict(&self, t: u32, x: &[f64; 3]) -> bool {
        let v = &self.tv[t as usize];
        match v.iter().position(|&w| w == INF) {
            None => in_sphere(self.p(v[0]), self.p(v[1]), self.p(v[2]), self.p(v[3]), x) > 0.0,
            Some(k) => {
                let o = self.orient_with(v, k, x);
                if o != 0.0 {
                    return o > 0.0;
                }
                let n = self.tn[t as usize][k];
                let w = &self.tv[n as usize];
                in_sphere(self.p(w[0]), self.p(w[1]), self.p(w[2]), self.p(w[3]), x) > 0.0
            }
        }
    }

    #[inline]
    fn is_ghost(&self, t: u32) -> bool {
        self.tv[t as usize].contains(&INF)
    }

    fn alloc(&mut self) -> Result<u32, Delaunay3Error> {
        if let Some(t) = self.free.pop() {
            return Ok(t);
        }
        let t = u32::try_from(self.tv.len())
            .ok()
            .filter(|&t| t < DEAD)
            .ok_or(Delaunay3Error::TooManyTetrahedra)?;
        self.tv.push([DEAD; 4]);
        self.tn.push([NO_TET; 4]);
        self.mark.push(0);
        Ok(t)
    }

    /// A tetrahedron in conflict with `x`: the finite one whose closure
    /// holds `x`, or the ghost of a hull triangle that has `x` strictly
    /// outside.
    fn locate(&mut self, x: &[f64; 3]) -> u32 {
        let mut t = self.last;
        if let Some(k) = self.tv[t as usize].iter().position(|&w| w == INF) {
            t = self.tn[t as usize][k];
        }
        let budget = 64 + self.tv.len() as u64;
        let mut prev = NO_TET;
        let mut steps = 0u64;
        'walk: loop {
            steps += 1;
            if steps > budget {
                return self.scan(x);
            }
            let v = self.tv[t as usize];
            let r = self.rng.next_u64() as usize;
            for i in 0..4 {
                let k = (r + i) & 3;
                let n = self.tn[t as usize][k];
                if n == prev {
                    continue;
                }
                if self.orient_with(&v, k, x) < 0.0 {
                    prev = t;
                    t = n;
                    if self.is_ghost(t) {
                        break 'walk;
                    }
                    continue 'walk;
                }
            }
            break;
        }
        t
    }

    /// [`Builder::locate`] by brute force (a safety net: a visibility walk
    /// in a Delaunay triangulation terminates, so this is not expected).
    fn scan(&self, x: &[f64; 3]) -> u32 {
        let mut ghost = None;
        for (t, v) in (0u32..).zip(&self.tv) {
            if v[0] == DEAD {
                continue;
            }
            if v.contains(&INF) {
                if ghost.is_none() && self.conflict(t, x) {
                    ghost = Some(t);
                }
            } else if (0..4).all(|k| self.orient_with(v, k, x) >= 0.0) {
                return t;
            }
        }
        ghost.unwrap_or(self.last)
    }

    /// Inserts point `id` (not yet in the triangulation).
    fn insert(&mut self, id: u32) -> Result<(), Delaunay3Error> {
        let x = self.p(id);
        let t0 = self.locate(x);
        if self.tv[t0 as usize]
            .iter()
            .any(|&w| w != INF && self.p(w) == x)
        {
            // (ids here are internal: the caller reports the input's pair)
            return Err(Delaunay3Error::Coincident {
                first: 0,
                second: 0,
            });
        }
        self.generation += 1;
        let yes = 2 * self.generation;
        let no = yes + 1;
        self.stack.clear();
        self.cavity.clear();
        self.boundary.clear();
        self.mark[t0 as usize] = yes;
        self.stack.push(t0);
        self.cavity.push(t0);
        while let Some(c) = self.stack.pop() {
            for k in 0..4 {
                let n = self.tn[c as usize][k];
                let m = self.mark[n as usize];
                if m == yes {
                    continue;
                }
                if m != no {
                    if self.conflict(n, x) {
                        self.mark[n as usize] = yes;
                        self.stack.push(n);
                        self.cavity.push(n);
                        continue;
                    }
                    self.mark[n as usize] = no;
                }
                self.boundary.push((c, k));
            }
        }
        // the new tetrahedra, before their slots are taken
        self.fresh.clear();
        // (with the slot of the outside neighbour's back link: found now,
        // before slots are reused, since a reused id may equal another
        // cavity tetrahedron's)
        for &(c, k) in &self.boundary {
            let mut v = self.tv[c as usize];
            v[k] = id;
            let n = self.tn[c as usize][k];
            let Some(j) = self.tn[n as usize].iter().position(|&w| w == c) else {
                return Err(internal("cavity boundary without back link"));
            };
            self.fresh.push((v, k, n, j as u32));
        }
        for &c in &self.cavity {
            self.tv[c as usize] = [DEAD; 4];
            self.free.push(c);
        }
        self.created.clear();
        for i in 0..self.fresh.len() {
            let (v, k, n, back) = self.fresh[i];
            let t = self.alloc()?;
            self.tv[t as usize] = v;
            self.tn[t as usize] = [NO_TET; 4];
            self.tn[t as usize][k] = n;
            self.tn[n as usize][back as usize] = t;
            for j in 0..4 {
                if j == k {
                    continue;
                }
                // face j holds `id` and the edge of the other two corners
                let [a, b] = OTHER_TWO[j][k];
                if let Some((t2, j2)) = self.table.pair(v[a], v[b], (t, j as u8)) {
                    self.tn[t as usize][j] = t2;
                    self.tn[t2 as usize][j2 as usize] = t;
                }
            }
            self.created.push(t);
        }
        if !self.table.clear() {
            return Err(internal("cavity boundary is not a closed surface"));
        }
        if let Some(&t) = self.created.first() {
            self.last = t;
        }
        Ok(())
    }
}

/// `OTHER_TWO[j][k]`: the two local indices other than `j` and `k`
/// (unused when `j == k`).
const OTHER_TWO: [[[usize; 2]; 4]; 4] = [
    [[2, 3], [2, 3], [1, 3], [1, 2]],
    [[2, 3], [0, 3], [0, 3], [0, 2]],
    [[1, 3], [0, 3], [0, 1], [0, 1]],
    [[1, 2], [0, 2], [0, 1], [0, 1]],
];

fn internal(what: &str) -> Delaunay3Error {
    Delaunay3Error::Internal(what.to_string())
}

/// The Delaunay tetrahedralisation of `pts` (checked: finite, in range,
/// at least 4): its finite tetrahedra and their neighbours (`NO_TET` on the
/// hull), in the builder's slot order (not canonical).
pub(super) fn triangulate(pts: &[[f64; 3]]) -> Result<super::TetsAndNeighbours, Delaunay3Error> {
    let order = brio(pts);
    let (simplex, rest) = initial_simplex(pts, &order)?;
    // internal ids follow the insertion order, so that points and
    // tetrahedra created together are also close in memory
    let seq: Vec<u32> = simplex.iter().chain(&rest).copied().collect();
    let local: Vec<[f64; 3]> = seq.iter().map(|&i| pts[i as usize]).collect();
    let mut b = Builder {
        pts: &local,
        tv: Vec::with_capacity(7 * pts.len() + 16),
        tn: Vec::with_capacity(7 * pts.len() + 16),
        free: Vec::new(),
        mark: Vec::with_capacity(7 * pts.len() + 16),
        generation: 0,
        rng: StdRng::seed_from_u64(0xD1B5_4A32_D192_ED03),
        last: 0,
        stack: Vec::new(),
        cavity: Vec::new(),
        boundary: Vec::new(),
        fresh: Vec::new(),
        created: Vec::new(),
        table: EdgeLinks::new(local.len()),
    };
    // the first tetrahedron and its four ghosts: ghost k replaces vertex k
    // by INF and swaps two others, so that INF stands where an outside
    // point would give a positive orientation
    let [a, b0, c, d] = [0, 1, 2, 3];
    let cells: [[u32; 4]; 5] = [
        [a, b0, c, d],
        [INF, c, b0, d],
        [c, INF, a, d],
        [b0, a, INF, d],
        [b0, a, c, INF],
    ];
    for v in cells {
        let t = b.alloc()?;
        b.tv[t as usize] = v;
    }
    link_by_faces(&b.tv, &mut b.tn)?;
    for id in 4..seq.len() as u32 {
        match b.insert(id) {
            Err(Delaunay3Error::Coincident { .. }) => {
                return Err(first_coincident(pts, &order)
                    .unwrap_or_else(|| internal("coincident points not found again")));
            }
            r => r?,
        }
    }
    // finite tetrahedra, renumbered densely
    let mut new_id = vec![NO_TET; b.tv.len()];
    let mut next = 0u32;
    for (t, v) in b.tv.iter().enumerate() {
        if v[0] != DEAD && !v.contains(&INF) {
            new_id[t] = next;
            next += 1;
        }
    }
    let mut tets = Vec::with_capacity(next as usize);
    let mut nbrs = Vec::with_capacity(next as usize);
    for (t, v) in b.tv.iter().enumerate() {
        if new_id[t] != NO_TET {
            tets.push(v.map(|w| seq[w as usize]));
            nbrs.push(b.tn[t].map(|n| new_id[n as usize]));
        }
    }
    Ok((tets, nbrs))
}

/// Four affinely independent points, the first found along `order`,
/// positively oriented; and the other points in order.
fn initial_simplex(
    pts: &[[f64; 3]],
    order: &[u32],
) -> Result<([u32; 4], Vec<u32>), Delaunay3Error> {
    let p = |i: u32| &pts[i as usize];
    let count = pts.len();
    let a = *order
        .first()
        .ok_or(Delaunay3Error::TooFewPoints { count })?;
    let b = *order.iter().find(|&&i| p(i) != p(a)).ok_or_else(|| {
        first_coincident(pts, order).unwrap_or(Delaunay3Error::TooFewPoints { count })
    })?;
    let c = *order
        .iter()
        .find(|&&i| !collinear(p(a), p(b), p(i)))
        .ok_or_else(|| {
            first_coincident(pts, order).unwrap_or(Delaunay3Error::Collinear { count })
        })?;
    let d = *order
        .iter()
        .find(|&&i| orient(p(a), p(b), p(c), p(i)) != 0.0)
        .ok_or_else(|| {
            first_coincident(pts, order).unwrap_or(Delaunay3Error::Coplanar { count })
        })?;
    let simplex = if orient(p(a), p(b), p(c), p(d)) > 0.0 {
        [a, b, c, d]
    } else {
        [b, a, c, d]
    };
    let rest = order
        .iter()
        .copied()
        .filter(|i| !simplex.contains(i))
        .collect();
    Ok((simplex, rest))
}

/// The first pair of coincident points (smallest indices), if any — the
/// error preferred to "collinear" or "coplanar" when both hold. `O(n log n)`.
pub(super) fn first_coincident(pts: &[[f64; 3]], order: &[u32]) -> Option<Delaunay3Error> {
    let mut ids: Vec<u32> = order.to_vec();
    let key = |i: &u32| pts[*i as usize];
    ids.sort_unstable_by(|i, j| {
        key(i)
            .partial_cmp(&key(j))
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(i.cmp(j))
    });
    ids.windows(2)
        .filter(|w| key(&w[0]) == key(&w[1]))
        .map(|w| (w[0].min(w[1]), w[0].max(w[1])))
        .min()
        .map(|(first, second)| Delaunay3Error::Coincident {
            first: first as usize,
            second: second as usize,
        })
}

/// Fills `tn` by matching the faces of the live tetrahedra `tv` (vertex
/// `INF` allowed). Each face must occur exactly twice.
fn link_by_faces(tv: &[[u32; 4]], tn: &mut [[u32; 4]]) -> Result<(), Delaunay3Error> {
    let mut faces: Vec<([u32; 3], u32, usize)> = Vec::new();
    for (t, v) in (0u32..).zip(tv) {
        if v[0] == DEAD {
            continue;
        }
        for k in 0..4 {
            let mut f = [v[(k + 1) & 3], v[(k + 2) & 3], v[(k + 3) & 3]];
            f.sort_unstable();
            faces.push((f, t, k));
        }
    }
    faces.sort_unstable();
    for pair in faces.chunks(2) {
        match pair {
            [(f1, t1, k1), (f2, t2, k2)] if f1 == f2 => {
                tn[*t1 as usize][*k1] = *t2;
                tn[*t2 as usize][*k2] = *t1;
            }
            _ => return Err(internal("initial faces do not pair up")),
        }
    }
    Ok(())
}
