//! The Delaunay triangulation of moved points from the one before the
//! move: recognised as unchanged, or repaired by local operations, without
//! triangulating from scratch.
//!
//! Remodelling re-triangulates after every step; most steps change nothing
//! and the others change a few edges. A triangulation of the points' convex
//! hull (all of them vertices) is *the* Delaunay triangulation of the moved
//! points when
//!
//! 1. every triangle is strictly counter-clockwise and the boundary a
//!    strictly convex polygon, winding once — then, by the degree
//!    argument, the triangles tile the convex hull exactly once;
//! 2. every interior edge is strictly locally Delaunay (the opposite point
//!    outside the circumcircle by a margin above round-off) — locally
//!    Delaunay everywhere is Delaunay, and strictly so it is unique, so
//!    the triangulator would return the same triangles.
//!
//! [`Unfiltered::holds_for`] checks that on the previous triangulation
//! (then the filter is re-run; if it keeps the same triangles the topology
//! is unchanged). [`Unfiltered::repaired`] first mends what a small motion
//! breaks — a hull point that moved inside the hull gets the ear triangle
//! that covers it, a triangle turned over by a point crossing its hull
//! edge is dropped, non-Delaunay edges are flipped (Lawson) — and the
//! result must pass the same check. Any doubt (a margin not met, a
//! triangle turned over elsewhere, a non-finite coordinate) answers "no"
//! and the caller triangulates from scratch, so every answer is exact.

use super::{NO_TRIANGLE, filter, triangulate};
use std::f64::consts::TAU;
use std::sync::{Arc, Mutex, PoisonError};

/// Margins relative to the size of the terms, far above round-off.
const MARGIN: f64 = 1e-10;

/// Most flips of one repair, per triangle: a motion that needs more is not
/// small; triangulate from scratch.
const MAX_FLIPS_PER_TRIANGLE: usize = 2;

/// The unfiltered Delaunay triangulation a filtered topology came from.
#[derive(Clone, Debug)]
pub(super) struct Unfiltered {
    /// Canonical counter-clockwise triangles.
    pub triangles: Vec<[u32; 3]>,
    /// `neighbours[t][k]`: across edge `t[k] → t[k+1]`, or [`NO_TRIANGLE`].
    pub neighbours: Vec<[u32; 3]>,
    /// Which of them the filter kept.
    pub keep: Vec<bool>,
    /// The filter tolerance.
    pub tol_r: f64,
}

/// A topology's [`Unfiltered`] triangulation (a clone of the topology
/// copies the handle; the triangulation itself is shared). It is replaced
/// through a shared reference when a rebuild finds the same
/// filtered topology from a different unfiltered one (a sliver the filter
/// removes came or went): without that, every later step would miss the
/// cheap check against the stale triangulation and rebuild again.
#[derive(Debug, Default)]
pub(super) struct Cache(Mutex<Option<Arc<Unfiltered>>>);

impl Clone for Cache {
    fn clone(&self) -> Self {
        Cache(Mutex::new(self.get()))
    }
}

impl Cache {
    pub fn new(unfiltered: Unfiltered) -> Self {
        Cache(Mutex::new(Some(Arc::new(unfiltered))))
    }

    /// The triangulation, if any (a poisoned lock still holds a valid one:
    /// it is only ever swapped whole).
    pub fn get(&self) -> Option<Arc<Unfiltered>> {
        self.0
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone()
    }

    /// Takes `other`'s triangulation.
    pub fn adopt(&self, other: &Cache) {
        let new = other.get();
        *self.0.lock().unwrap_or_else(PoisonError::into_inner) = new;
    }
}

/// `orient(a, b, c) > 0` by a margin: `c` strictly left of `a → b`.
fn strictly_left(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    let (p, q) = (u[0] * v[1], u[1] * v[0]);
    p - q > MARGIN * (p.abs() + q.abs())
}

/// Where `d` lies with respect to the circumcircle of the counter-clockwise
/// `a, b, c`: `Some(true)` strictly inside, `Some(false)` strictly outside
/// (both by a margin), `None` too close to tell.
fn inside_circle(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> Option<bool> {
    let r = |p: [f64; 2]| {
        let (x, y) = (p[0] - d[0], p[1] - d[1]);
        (x, y, x * x + y * y)
    };
    let ((ax, ay, a2), (bx, by, b2), (cx, cy, c2)) = (r(a), r(b), r(c));
    let det = ax * (by * c2 - b2 * cy) - ay * (bx * c2 - b2 * cx) + a2 * (bx * cy - by * cx);
    let size = ax.abs() * (by.abs() * c2 + b2 * cy.abs())
        + ay.abs() * (bx.abs() * c2 + b2 * cx.abs())
        + a2 * (bx.abs() * cy.abs() + by.abs() * cx.abs());
    if det > MARGIN * size {
        Some(true)
    } else if det < -MARGIN * size {
        Some(false)
    } else {
        None
    }
}

/// Whether `triangles` (with `neighbours`) is exactly the Delaunay
/// triangulation of `points`: every point a vertex, and conditions 1 and 2
/// of the module docs.
pub(super) fn is_delaunay(
    triangles: &[[u32; 3]],
    neighbours: &[[u32; 3]],
    points: &[[f64; 2]],
) -> bool {
    if triangles.len() != neighbours.len() || points.iter().flatten().any(|x| !x.is_finite()) {
        return false;
    }
    let p = |i: u32| points.get(i as usize).copied();
    // every point a vertex (the Delaunay triangulation leaves none out)
    let mut vertex = vec![false; points.len()];
    for &c in triangles.iter().flatten() {
        match vertex.get_mut(c as usize) {
            Some(v) => *v = true,
            None => return false,
        }
    }
    if vertex.contains(&false) {
        return false;
    }
    let mut next = vec![u32::MAX; points.len()];
    let mut hull = 0usize;
    for (tri, nbrs) in triangles.iter().zip(neighbours) {
        let (Some(a), Some(b), Some(c)) = (p(tri[0]), p(tri[1]), p(tri[2])) else {
            return false;
        };
        if !strictly_left(a, b, c) {
            return false;
        }
        for k in 0..3 {
            let (i, j) = (tri[k], tri[(k + 1) % 3]);
            let n = nbrs[k];
            if n == NO_TRIANGLE {
                // the hull, counter-clockwise: i → j
                match next.get_mut(i as usize) {
                    Some(slot) if *slot == u32::MAX => *slot = j,
                    _ => return false,
                }
                hull += 1;
            } else if i < j {
                // each interior edge once: the far corner of the other side
                let Some(other) = triangles.get(n as usize) else {
                    return false;
                };
                let far = other.iter().copied().find(|&v| v != i && v != j);
                let Some(d) = far.and_then(p) else {
                    return false;
                };
                if inside_circle(a, b, c, d) != Some(false) {
                    return false;
                }
            }
        }
    }
    // the hull: one loop through every hull vertex, strictly convex at
    // every corner, turning once
    let Some(start) = next.iter().position(|&j| j != u32::MAX) else {
        return false;
    };
    let (mut i, mut turning, mut corners) = (start, 0.0, 0);
    loop {
        let j = next[i] as usize;
        let Some(&k) = next.get(j) else {
            return false;
        };
        let (Some(a), Some(b), Some(c)) = (p(i as u32), p(j as u32), p(k)) else {
            return false;
        };
        if !strictly_left(a, b, c) {
            return false;
        }
        let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
        turning += (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1]);
        corners += 1;
        i = j;
        if i == start || corners > hull {
            break;
        }
    }
    corners == hull && (turning - TAU).abs() < 1e-6
}

/// The slot of `t`'s edge `i → j`, if it has one.
fn slot_of(t: [u32; 3], i: u32, j: u32) -> Option<usize> {
    (0..3).find(|&k| t[k] == i && t[(k + 1) % 3] == j)
}

/// Points the slot of `t`'s neighbour list that names `old` at `new`.
fn relink(neighbours: &mut [[u32; 3]], t: u32, old: u32, new: u32) -> Option<()> {
    if t == NO_TRIANGLE {
        return Some(());
    }
    let slot = neighbours
        .get_mut(t as usize)?
        .iter_mut()
        .find(|n| **n == old)?;
    *slot = new;
    Some(())
}

impl Unfiltered {
    /// The triangles the filter kept (canonical, sorted).
    pub fn kept(&self) -> Vec<[u32; 3]> {
        self.triangles
            .iter()
            .zip(&self.keep)
            .filter(|&(_, &k)| k)
            .map(|(t, _)| *t)
            .collect()
    }

    /// Whether `points` (as many as the triangulation's nodes) have exactly
    /// this triangulation as their Delaunay triangulation and the filter
    /// with `tol_r` keeps the same triangles.
    pub fn holds_for(&self, points: &[[f64; 2]], tol_r: f64) -> bool {
        tol_r == self.tol_r
            && is_delaunay(&self.triangles, &self.neighbours, points)
            && filter::peel(points, &self.triangles, &self.neighbours, tol_r) == self.keep
    }

    /// This triangulation mended for the moved `points` (hull ears, turned
    /// hull triangles dropped, Lawson flips): canonical, sorted triangles
    /// that are a triangulation of the points' convex hull if the motion
    /// was small, `None` when a repair is in doubt. The caller must still
    /// check the result with [`is_delaunay`] (which a `None`-free repair
    /// of a large motion may fail).
    pub fn repaired(&self, points: &[[f64; 2]]) -> Option<Vec<[u32; 3]>> {
        let p = |i: u32| {
            points
                .get(i as usize)
                .copied()
                .filter(|q| q.iter().all(|x| x.is_finite()))
        };
        let mut tri = self.triangles.clone();
        let mut nb = self.neighbours.clone();
        let mut dropped = vec![false; tri.len()];
        let mut on_hull = vec![false; points.len()];
        for (t, n) in tri.iter().zip(&nb) {
            for k in (0..3).filter(|&k| n[k] == NO_TRIANGLE) {
                *on_hull.get_mut(t[k] as usize)? = true;
            }
        }
        // a triangle turned over by its opposite corner crossing its hull
        // edge is dropped: that corner joins the hull
        for t in 0..tri.len() {
            let [a, b, c] = tri[t];
            if strictly_left(p(a)?, p(b)?, p(c)?) {
                continue;
            }
            let mut open = (0..3).filter(|&k| nb[t][k] == NO_TRIANGLE);
            let (Some(k), None) = (open.next(), open.next()) else {
                return None;
            };
            let (i, j, d) = (tri[t][k], tri[t][(k + 1) % 3], tri[t][(k + 2) % 3]);
            if on_hull[d as usize] || !strictly_left(p(i)?, p(d)?, p(j)?) {
                return None;
            }
            on_hull[d as usize] = true;
            dropped[t] = true;
            for m in [(k + 1) % 3, (k + 2) % 3] {
                let n = nb[t][m];
                if dropped.get(n as usize).copied().unwrap_or(true) {
                    return None;
                }
                relink(&mut nb, n, t as u32, NO_TRIANGLE)?;
            }
        }
        // the hull as it is now: next / previous corner, the edge's slot
        let count = points.len();
        let (mut next, mut prev) = (vec![u32::MAX; count], vec![u32::MAX; count]);
        let mut edge_at = vec![(NO_TRIANGLE, 0usize); count];
        for t in (0..tri.len()).filter(|&t| !dropped[t]) {
            for k in (0..3).filter(|&k| nb[t][k] == NO_TRIANGLE) {
                let (i, j) = (tri[t][k] as usize, tri[t][(k + 1) % 3] as usize);
                if next[i] != u32::MAX {
                    return None;
                }
                (next[i], prev[j], edge_at[i]) = (j as u32, i as u32, (t as u32, k));
            }
        }
        // a hull corner that turned reflex gets the ear over it
        let mut queue: Vec<(u32, usize)> = Vec::new();
        let mut corners: Vec<u32> = (0u32..)
            .zip(&next)
            .filter(|(_, n)| **n != u32::MAX)
            .map(|(i, _)| i)
            .collect();
        while let Some(b) = corners.pop() {
            let bi = b as usize;
            if next[bi] == u32::MAX {
                continue;
            }
            let (a, c) = (prev[bi], next[bi]);
            if strictly_left(p(a)?, p(b)?, p(c)?) {
                continue;
            }
            if !strictly_left(p(a)?, p(c)?, p(b)?) {
                return None;
            }
            let ear = u32::try_from(tri.len())
                .ok()
                .filter(|&e| e != NO_TRIANGLE)?;
            let (ta, ka) = edge_at[a as usize];
            let (tb, kb) = edge_at[bi];
            *nb.get_mut(ta as usize)?.get_mut(ka)? = ear;
            *nb.get_mut(tb as usize)?.get_mut(kb)? = ear;
            tri.push([a, c, b]);
            nb.push([NO_TRIANGLE, tb, ta]);
            dropped.push(false);
            (next[a as usize], prev[c as usize], edge_at[a as usize]) = (c, a, (ear, 0));
            (next[bi], prev[bi]) = (u32::MAX, u32::MAX);
            queue.extend([(ear, 1), (ear, 2)]);
            corners.extend([a, c]);
        }
        // Lawson: flip every edge whose far corner is strictly inside the
        // circumcircle until none is
        for t in (0..tri.len()).filter(|&t| !dropped[t]) {
            for k in (0..3).filter(|&k| nb[t][k] != NO_TRIANGLE) {
                queue.push((t as u32, k));
            }
        }
        let mut flips = MAX_FLIPS_PER_TRIANGLE * tri.len();
        while let Some((t, k)) = queue.pop() {
            let (ti, n) = (t as usize, nb[t as usize][k]);
            if n == NO_TRIANGLE {
                continue;
            }
            let ni = n as usize;
            let (i, j, x) = (tri[ti][k], tri[ti][(k + 1) % 3], tri[ti][(k + 2) % 3]);
            let m = slot_of(*tri.get(ni)?, j, i)?;
            let y = tri[ni][(m + 2) % 3];
            if !inside_circle(p(i)?, p(j)?, p(x)?, p(y)?)? {
                continue;
            }
            flips = flips.checked_sub(1)?;
            // the quad i, y, j, x (counter-clockwise) gets the diagonal x–y
            let (across_jx, across_xi) = (nb[ti][(k + 1) % 3], nb[ti][(k + 2) % 3]);
            let (across_iy, across_yj) = (nb[ni][(m + 1) % 3], nb[ni][(m + 2) % 3]);
            tri[ti] = [i, y, x];
            nb[ti] = [across_iy, n, across_xi];
            tri[ni] = [y, j, x];
            nb[ni] = [across_yj, across_jx, t];
            relink(&mut nb, across_jx, t, n)?;
            relink(&mut nb, across_iy, n, t)?;
            if !strictly_left(p(i)?, p(y)?, p(x)?) || !strictly_left(p(y)?, p(j)?, p(x)?) {
                return None;
            }
            queue.extend([(t, 0), (t, 2), (n, 0), (n, 1)]);
        }
        let mut out: Vec<[u32; 3]> = tri
            .into_iter()
            .zip(dropped)
            .filter(|(_, d)| !d)
            .map(|(t, _)| triangulate::canonical(t))
            .collect();
        out.sort_unstable();
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::topology::{DEFAULT_TOL_R, Topology, cells};
    use rand::rngs::StdRng;
    use rand::{Rng as _, SeedableRng};

    /// rand's StdRng (reproducible for the version Cargo.lock pins),
    /// uniform in `[-h, h)`.
    struct Rng(StdRng);

    impl Rng {
        fn new(seed: u64) -> Self {
            Rng(StdRng::seed_from_u64(seed))
        }

        fn symmetric(&mut self, h: f64) -> f64 {
            self.0.random_range(-h..h)
        }
    }

    /// After every update (with or without hysteresis) a topology keeps the
    /// Delaunay triangulation of the current points as its triangulation
    /// before filtering, equal to spade's: in particular an unchanged
    /// topology takes over a new one when a sliver the filter removes came
    /// or went (without that, every later check would miss against the
    /// stale triangulation and rebuild).
    #[test]
    fn every_update_keeps_the_current_delaunay_triangulation() {
        let (mut adopted, mut kept_by_hysteresis) = (0, 0);
        for seed in 0..12u64 {
            for excess in [0.0, 0.3] {
                let mut rng = Rng::new(300 + seed);
                let mut pts: Vec<[f64; 2]> = (0..80)
                    .map(|k| {
                        [
                            (k % 10) as f64 + rng.symmetric(0.07),
                            (k / 10) as f64 + rng.symmetric(0.07),
                        ]
                    })
                    .collect();
                let mut topo = Topology::build(&pts, DEFAULT_TOL_R).unwrap();
                for _ in 0..60 {
                    for q in pts.iter_mut() {
                        q[0] += rng.symmetric(3e-3);
                        q[1] += rng.symmetric(3e-3);
                    }
                    let before = topo.unfiltered.get().unwrap();
                    let exact = triangulate::delaunay_triangles(&pts).unwrap();
                    let unchanged =
                        match Topology::updated(&topo, &pts, DEFAULT_TOL_R, excess).unwrap() {
                            Some(t) => {
                                topo = t;
                                false
                            }
                            None => true,
                        };
                    let after = topo.unfiltered.get().unwrap();
                    assert_eq!(after.triangles, exact, "seed {seed}, excess {excess}");
                    if unchanged && before.triangles != exact {
                        if excess == 0.0 {
                            adopted += 1;
                        } else {
                            kept_by_hysteresis += 1;
                        }
                    }
                }
            }
        }
        eprintln!("{adopted} triangulations adopted, {kept_by_hysteresis} kept by the hysteresis");
        assert!(
            adopted >= 5,
            "the walks must change what the filter removes: {adopted}"
        );
        assert!(kept_by_hysteresis >= 20, "{kept_by_hysteresis}");
    }

    /// Walks of jittered grids (nearly cocircular everywhere, hull points
    /// nearly collinear) and random point sets: on every step the
    /// triangulation before the step is repaired for the moved points.
    /// Whenever the repair passes the Delaunay check it equals spade's
    /// triangulation; on steps that change the triangulation it is what
    /// answers in 9 of 10 (hull ears and turned hull triangles included;
    /// the rest, mostly a hull point crossing into the hull under a stack
    /// of slivers, are left to the triangulator).
    #[test]
    fn repairs_equal_the_delaunay_triangulation() {
        let (mut changed, mut repaired, mut hull_changes) = (0, 0, 0);
        for seed in 0..16u64 {
            let mut rng = Rng::new(seed);
            let mut pts: Vec<[f64; 2]> = if seed % 4 == 3 {
                (0..120)
                    .map(|_| [rng.symmetric(5.0), rng.symmetric(5.0)])
                    .collect()
            } else {
                (0..80)
                    .map(|k| {
                        [
                            (k % 10) as f64 + rng.symmetric(0.05),
                            (k / 10) as f64 + rng.symmetric(0.05),
                        ]
                    })
                    .collect()
            };
            let mut topo = Topology::build(&pts, DEFAULT_TOL_R).unwrap();
            for step in 0..80 {
                let h = if step % 20 == 19 { 0.05 } else { 4e-3 };
                for q in pts.iter_mut() {
                    q[0] += rng.symmetric(h);
                    q[1] += rng.symmetric(h);
                }
                let before = topo.unfiltered.get().unwrap();
                let exact = triangulate::delaunay_triangles(&pts).unwrap();
                if exact == before.triangles {
                    continue;
                }
                changed += 1;
                if let Some(t) = before.repaired(&pts) {
                    let (_, nb) = cells::connectivity(&t).unwrap();
                    if is_delaunay(&t, &nb, &pts) {
                        assert_eq!(t, exact, "seed {seed} step {step}");
                        repaired += 1;
                        let hull = |tris: &[[u32; 3]]| {
                            let (_, nb) = cells::connectivity(tris).unwrap();
                            nb.iter().flatten().filter(|&&n| n == NO_TRIANGLE).count()
                        };
                        hull_changes += usize::from(hull(&t) != hull(&before.triangles));
                    }
                }
                topo = Topology::build(&pts, DEFAULT_TOL_R).unwrap();
            }
        }
        eprintln!(
            "{changed} changed triangulations, {repaired} repaired ({hull_changes} with the hull changed)"
        );
        assert!(changed >= 100, "{changed}");
        assert!(10 * repaired >= 8 * changed, "{repaired} of {changed}");
        assert!(hull_changes >= 10, "{hull_changes}");
    }
}
