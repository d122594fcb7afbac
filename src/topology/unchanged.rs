//! Recognising, without re-triangulating, that moved points still have
//! the filtered Delaunay triangulation a topology was built from.
//!
//! Remodelling re-triangulates after every step, and most steps change
//! nothing. A triangulation of the previous points' convex hull (all of
//! them vertices) stays *the* Delaunay triangulation of the moved points
//! when
//!
//! 1. every triangle is still strictly counter-clockwise and the boundary
//!    still a strictly convex polygon — then, by the degree argument, the
//!    triangles still tile the convex hull of the points exactly once;
//! 2. every interior edge is strictly locally Delaunay (the opposite point
//!    outside the circumcircle by a margin above round-off) — locally
//!    Delaunay everywhere is Delaunay, and strictly so it is unique, so
//!    the triangulator would return the same triangles.
//!
//! Filtering is then re-run on those triangles with the new positions; if
//! it keeps the same ones, the topology is unchanged. Any doubt (a margin
//! not met, a collinear hull point, a non-finite coordinate) answers "no"
//! and the caller triangulates from scratch, so the answer "yes" is exact.

use super::{NO_TRIANGLE, filter};
use std::sync::{Arc, Mutex, PoisonError};

/// Margins relative to the size of the terms, far above round-off.
const MARGIN: f64 = 1e-10;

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

/// A topology's [`Unfiltered`] triangulation, shared by its clones. It is
/// replaced through a shared reference when a rebuild finds the same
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

/// `d` strictly outside the circumcircle of the counter-clockwise `a, b, c`
/// by a margin.
fn strictly_outside(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let r = |p: [f64; 2]| {
        let (x, y) = (p[0] - d[0], p[1] - d[1]);
        (x, y, x * x + y * y)
    };
    let ((ax, ay, a2), (bx, by, b2), (cx, cy, c2)) = (r(a), r(b), r(c));
    let terms = [
        ax * (by * c2 - b2 * cy),
        -ay * (bx * c2 - b2 * cx),
        a2 * (bx * cy - by * cx),
    ];
    let size = ax.abs() * (by.abs() * c2 + b2 * cy.abs())
        + ay.abs() * (bx.abs() * c2 + b2 * cx.abs())
        + a2 * (bx.abs() * cy.abs() + by.abs() * cx.abs());
    terms.iter().sum::<f64>() < -MARGIN * size
}

impl Unfiltered {
    /// Whether `points` (as many as the triangulation's nodes) have exactly
    /// this triangulation as their Delaunay triangulation and the filter
    /// with `tol_r` keeps the same triangles.
    pub fn holds_for(&self, points: &[[f64; 2]], tol_r: f64) -> bool {
        if tol_r != self.tol_r || points.iter().flatten().any(|x| !x.is_finite()) {
            return false;
        }
        let p = |i: u32| points.get(i as usize).copied();
        let mut next = vec![u32::MAX; points.len()];
        for (tri, nbrs) in self.triangles.iter().zip(&self.neighbours) {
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
                } else if i < j {
                    // each interior edge once: the far corner of the other side
                    let Some(other) = self.triangles.get(n as usize) else {
                        return false;
                    };
                    let far = other.iter().copied().find(|&v| v != i && v != j);
                    let Some(d) = far.and_then(p) else {
                        return false;
                    };
                    if !strictly_outside(a, b, c, d) {
                        return false;
                    }
                }
            }
        }
        // the hull strictly convex at every corner
        for (i, &j) in next.iter().enumerate() {
            if j == u32::MAX {
                continue;
            }
            let Some(&k) = next.get(j as usize) else {
                return false;
            };
            let (Some(a), Some(b), Some(c)) = (p(i as u32), p(j), p(k)) else {
                return false;
            };
            if !strictly_left(a, b, c) {
                return false;
            }
        }
        filter::peel(points, &self.triangles, &self.neighbours, tol_r) == self.keep
    }
}
