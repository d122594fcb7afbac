//! Delaunay updates with hysteresis: the Delaunay triangulation of the new
//! positions, with the previous triangulation's edges restored wherever
//! they violate the empty-circle condition by less than a set angle.
//!
//! A perturbed square grid is nearly cocircular everywhere: every unit
//! square's diagonal is on the verge of flipping, so re-triangulating from
//! scratch after each step flips edges back and forth on deformations far
//! below the cell size (a remodelling storm that is numerical, not
//! biological). Vertex models guard T1 transitions with a threshold for the
//! same reason. An edge `ab` with opposite nodes `c`, `d` is Delaunay when
//! the opposite angles satisfy `α + β ≤ π`; here it flips only when
//! `α + β > π + excess`.

use super::{Topology, TopologyError, cells, triangulate};
use std::f64::consts::PI;

/// Most flip rounds (each restores every independent candidate, and each
/// restoring flip adds an edge of the previous topology, so the rounds
/// end; this only bounds the work).
const MAX_ROUNDS: usize = 1000;

fn orient(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The angle at `c` subtended by `a`, `b`.
fn angle(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let (u, v) = ([a[0] - c[0], a[1] - c[1]], [b[0] - c[0], b[1] - c[1]]);
    (u[0] * v[1] - u[1] * v[0])
        .abs()
        .atan2(u[0] * v[0] + u[1] * v[1])
}

/// Counter-clockwise and rotated so that the smallest node comes first.
fn canonical(mut t: [u32; 3], points: &[[f64; 2]]) -> [u32; 3] {
    let p = |i: u32| points[i as usize];
    if orient(p(t[0]), p(t[1]), p(t[2])) < 0.0 {
        t.swap(1, 2);
    }
    triangulate::canonical(t)
}

fn opposite(t: [u32; 3], a: u32, b: u32) -> u32 {
    t.into_iter().find(|&n| n != a && n != b).unwrap_or(a)
}

impl Topology {
    /// The filtered Delaunay triangulation of `points` ([`Topology::build`]),
    /// with every edge of `previous` that it dropped restored by a flip
    /// whenever the restored edge violates the empty-circle condition by at
    /// most `excess` (radians): `previous`'s edges survive small
    /// deformations, and only edges whose opposite angles exceed `π +
    /// excess` change. Starting from the Delaunay triangulation keeps every
    /// triangle valid even where `previous` has inverted ones (a restoring
    /// flip is taken only across a strictly convex quad). With
    /// `excess = 0` the result is [`Topology::build`]'s.
    ///
    /// Errors: those of [`Topology::build`], `previous` not over the same
    /// nodes, `excess` negative or not finite.
    pub fn build_with_hysteresis(
        previous: &Topology,
        points: &[[f64; 2]],
        tol_r: f64,
        excess: f64,
    ) -> Result<Topology, TopologyError> {
        Ok(Self::updated(previous, points, tol_r, excess)?.unwrap_or_else(|| previous.clone()))
    }

    /// [`Topology::build_with_hysteresis`], or `None` when the result is
    /// `previous` again — the remodelling step that changes nothing. The
    /// Delaunay triangulation it starts from comes from `previous`'s
    /// triangulation before filtering whenever that still holds or repairs
    /// exactly ([`Topology::rebuilt_for`]), so a small motion costs no
    /// re-triangulation, with or without hysteresis.
    ///
    /// Errors: those of [`Topology::build_with_hysteresis`].
    pub fn updated(
        previous: &Topology,
        points: &[[f64; 2]],
        tol_r: f64,
        excess: f64,
    ) -> Result<Option<Topology>, TopologyError> {
        if previous.n_nodes != points.len() {
            return Err(TopologyError::Internal(format!(
                "{} points for a previous topology of {} nodes",
                points.len(),
                previous.n_nodes
            )));
        }
        if !(excess.is_finite() && excess >= 0.0) {
            return Err(TopologyError::Internal(format!(
                "flip hysteresis {excess} is not a finite angle ≥ 0"
            )));
        }
        // the filtered Delaunay triangulation, from `previous`'s
        // triangulation before filtering where it holds or repairs exactly
        let (delaunay, unfiltered) = previous.filtered_delaunay(points, tol_r)?;
        if excess == 0.0 {
            return previous.with_triangles(delaunay, unfiltered);
        }
        let p = |i: u32| points[i as usize];
        let mut triangles = delaunay;
        for _ in 0..MAX_ROUNDS {
            let (edges, _) = cells::connectivity(&triangles)?;
            let mut candidates: Vec<(f64, usize)> = edges
                .iter()
                .enumerate()
                .filter(|(_, e)| {
                    e.is_interior() && previous.find_edge(e.nodes[0], e.nodes[1]).is_none()
                })
                .filter_map(|(k, e)| {
                    let [a, b] = e.nodes;
                    let [t1, t2] = e.triangles.map(|t| triangles[t as usize]);
                    let (c, d) = (opposite(t1, a, b), opposite(t2, a, b));
                    previous.find_edge(c.min(d), c.max(d))?;
                    // the restored edge cd, seen from a and b
                    let violation = angle(p(c), p(d), p(a)) + angle(p(c), p(d), p(b)) - PI;
                    let convex = orient(p(c), p(d), p(a)) * orient(p(c), p(d), p(b)) < 0.0;
                    (violation <= excess && convex).then_some((violation, k))
                })
                .collect();
            if candidates.is_empty() {
                break;
            }
            // the least violating first; one flip per triangle per round
            candidates.sort_by(|x, y| x.0.total_cmp(&y.0));
            let mut touched = vec![false; triangles.len()];
            for (_, k) in candidates {
                let e = &edges[k];
                let [i, j] = e.triangles.map(|t| t as usize);
                if touched[i] || touched[j] {
                    continue;
                }
                (touched[i], touched[j]) = (true, true);
                let [a, b] = e.nodes;
                let (c, d) = (opposite(triangles[i], a, b), opposite(triangles[j], a, b));
                triangles[i] = canonical([c, d, a], points);
                triangles[j] = canonical([d, c, b], points);
            }
            triangles.sort_unstable();
        }
        // the result keeps the Delaunay triangulation it started from: the
        // next update starts from it too
        previous.with_triangles(triangles, unfiltered)
    }
}
