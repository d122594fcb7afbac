//! 3D Delaunay tetrahedralisation and the filtered bar topology of a cell
//! aggregate (spec §13, S2).
//!
//! # Why this module exists
//!
//! Aggregates connect their nodes by bars along the edges of the 3D
//! Delaunay tetrahedralisation, minus the flat "sliver" tetrahedra of the
//! hull. The source used Qhull; the `qhull` crate needs libclang at build
//! time (bindgen), which breaks the "no system library" promise, and the
//! pure-Rust `delaunay` crate either does not build on the project's
//! toolchain (0.7, 0.8) or (0.6.2) violated the empty-circumsphere
//! property on every perturbed lattice and random set tried and silently
//! dropped most points beyond a few dozen. So this module is a small,
//! exact, self-contained implementation on Shewchuk's adaptive predicates
//! (`robust`); the evaluation is in the docs.
//!
//! # What it gives
//!
//! * [`delaunay_3d`]: the Delaunay tetrahedralisation of the convex hull —
//!   Bowyer–Watson insertion in a biased randomised order sorted along a
//!   Hilbert curve, located by a stochastic visibility walk, with exact
//!   `orient3d`/`insphere`; correct on nearly and exactly cospherical
//!   input (exact ties are resolved consistently by the insertion order);
//! * [`tet_quality`]: the normalised quality `q = 3 r / R ∈ [0, 1]`;
//! * [`Tetrahedra`]: the filtered complex — hull tetrahedra with
//!   `q < tol` peeled repeatedly, keeping a 3-ball — with its edges (the
//!   bars), outward boundary triangles, boundary and isolated nodes, edge
//!   diffs, and an exact "unchanged topology" test for moved points;
//! * [`check_delaunay`], [`check_ball`]: checkers for tests.
//!
//! # Conventions
//!
//! Node `i` is the caller's point `i`. A tetrahedron `[a, b, c, d]` is
//! *positively oriented*: its signed volume `det[b − a, c − a, d − a] / 6`
//! is positive, i.e. `robust::orient3d(a, b, c, d) < 0` in Shewchuk's sign
//! convention (which is positive when `d` is *below* a counter-clockwise
//! `a, b, c`). Tetrahedron lists are *canonical*: each tetrahedron rotated
//! by an even permutation so that its smallest node comes first and the
//! smallest of the other three second, and the list sorted — so numbering
//! depends only on the set of tetrahedra. `neighbours[t][k]` is the
//! tetrahedron across the face opposite vertex `k`, [`NO_TET`] on the
//! boundary. Triangles are counter-clockwise seen from outside, rotated
//! so that their smallest node comes first, and sorted.
//!
//! # Exactness and input range
//!
//! Every combinatorial decision is an exact sign. Shewchuk's predicates
//! are exact as long as no intermediate underflows or overflows; with
//! every non-zero coordinate magnitude in `[MIN_ABS_COORD, MAX_ABS_COORD]`
//! (1e-40, 1e50) the degree-5 in-sphere expansion stays far inside the
//! normal `f64` range, so such inputs are accepted and others rejected
//! ([`Delaunay3Error::OutOfRange`]).
//!
//! Files: `tetra/order.rs` (BRIO + Hilbert), `tetra/insert.rs`
//! (Bowyer–Watson), `tetra/filter.rs` (quality, peeling with the ball
//! guard), `tetra/check.rs` (checkers, unchanged-topology test),
//! `tetra/predicates.rs` (sign conventions), `tetra/tests.rs`.

// Local indices `k` name a vertex and the face opposite it across parallel
// arrays (vertices, neighbours), so index loops read better than zips here.
#![allow(clippy::needless_range_loop)]

mod check;
mod filter;
mod insert;
mod order;
mod predicates;
#[cfg(test)]
mod tests;

use std::cmp::Ordering;
use std::sync::Arc;

/// Marks a missing neighbour (a face on the boundary).
pub const NO_TET: u32 = u32::MAX;

/// The default filter tolerance on `q = 3 r / R`, from a quality study of
/// perturbed cubic lattices (test `quality_study`): the largest round value
/// that, at perturbation amplitudes up to 0.1 of the spacing, never removed
/// a proper tetrahedron (one of non-zero volume in the unperturbed
/// lattice) while peeling all but a handful of the flat boundary slivers.
/// Proper tetrahedra there have `q ≥ 0.31` (1 % quantile 0.51), slivers
/// `q ≤ 0.39`; at amplitude 0.2 the two overlap and no tolerance separates
/// them.
pub const DEFAULT_TOL_Q: f64 = 0.35;

/// The smallest non-zero coordinate magnitude accepted (module docs).
pub const MIN_ABS_COORD: f64 = 1e-40;

/// The largest coordinate magnitude accepted (module docs).
pub const MAX_ABS_COORD: f64 = 1e50;

/// The most points accepted: `2^31 − 1`, so that node ids, and the visit
/// stamps of the construction, fit in `u32`.
pub const MAX_POINTS: usize = (1 << 31) - 1;

/// Why a tetrahedralisation could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Delaunay3Error {
    /// Fewer than four points.
    #[error("a tetrahedralisation needs at least 4 points, got {count}")]
    TooFewPoints {
        /// The number of points given.
        count: usize,
    },
    /// More than [`MAX_POINTS`] points.
    #[error("too many points ({count}): at most 2^31 - 1")]
    TooManyPoints {
        /// The number of points given.
        count: usize,
    },
    /// More tetrahedra than `u32` ids can number (only for enormous,
    /// pathological inputs: the Delaunay tetrahedralisation of `n` points
    /// can have `O(n²)` tetrahedra).
    #[error("the tetrahedralisation has more tetrahedra than u32 ids can number")]
    TooManyTetrahedra,
    /// A coordinate is NaN or infinite.
    #[error("point {index} has a non-finite coordinate (NaN or infinite)")]
    NonFinite {
        /// The offending point.
        index: usize,
    },
    /// A finite coordinate outside the range where the exact predicates
    /// are guaranteed: magnitude above [`MAX_ABS_COORD`] or non-zero below
    /// [`MIN_ABS_COORD`].
    #[error(
        "point {index} has a coordinate out of range ({value:e}): |x| must be 0 or in [1e-40, 1e50]"
    )]
    OutOfRange {
        /// The offending point.
        index: usize,
        /// The offending coordinate.
        value: f64,
    },
    /// Two points at the same position.
    #[error("points {first} and {second} are coincident")]
    Coincident {
        /// The smaller index.
        first: usize,
        /// The larger index.
        second: usize,
    },
    /// All points on one line.
    #[error("all {count} points are collinear: no tetrahedron exists")]
    Collinear {
        /// The number of points given.
        count: usize,
    },
    /// All points in one plane.
    #[error("all {count} points are coplanar: no tetrahedron exists")]
    Coplanar {
        /// The number of points given.
        count: usize,
    },
    /// The filter tolerance is not a finite number in `[0, 1]`.
    #[error("filter tolerance {tol} is not in [0, 1]")]
    InvalidTolerance {
        /// The tolerance given.
        tol: f64,
    },
    /// The reference positions of [`SliverMeasure::Reference`] are not one
    /// finite point per node.
    #[error(
        "the reference positions for the sliver rule are {reference} points for {points} nodes, or not finite: give each node's initial position"
    )]
    BadReference {
        /// The nodes.
        points: usize,
        /// The reference positions given.
        reference: usize,
    },
    /// An invariant of the construction failed (a bug, not bad input).
    #[error("internal tetrahedralisation error: {0}")]
    Internal(String),
}

/// The input errors common to every entry point.
fn check_input(points: &[[f64; 3]]) -> Result<(), Delaunay3Error> {
    let count = points.len();
    if count < 4 {
        return Err(Delaunay3Error::TooFewPoints { count });
    }
    if count > MAX_POINTS {
        return Err(Delaunay3Error::TooManyPoints { count });
    }
    check_range(points)
}

/// Finite coordinates in the exact range.
fn check_range(points: &[[f64; 3]]) -> Result<(), Delaunay3Error> {
    for (index, p) in points.iter().enumerate() {
        for &value in p {
            if !value.is_finite() {
                return Err(Delaunay3Error::NonFinite { index });
            }
            let a = value.abs();
            if a > MAX_ABS_COORD || (a != 0.0 && a < MIN_ABS_COORD) {
                return Err(Delaunay3Error::OutOfRange { index, value });
            }
        }
    }
    Ok(())
}

/// Even permutations bringing local index `m` to the front.
const TO_FRONT: [[usize; 4]; 4] = [[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]];

/// The canonical rotation of a tetrahedron (module docs) as a permutation
/// of its local indices (even, so the orientation is kept).
fn canonical_perm(t: &[u32; 4]) -> [usize; 4] {
    let m = (0..4).min_by_key(|&i| t[i]).unwrap_or(0);
    let p = TO_FRONT[m];
    let (b, c, d) = (t[p[1]], t[p[2]], t[p[3]]);
    if b <= c && b <= d {
        p
    } else if c <= b && c <= d {
        [p[0], p[2], p[3], p[1]]
    } else {
        [p[0], p[3], p[1], p[2]]
    }
}

/// Canonical, sorted tetrahedra with their neighbours renumbered.
fn canonical(tets: Vec<[u32; 4]>, nbrs: Vec<[u32; 4]>) -> (Vec<[u32; 4]>, Vec<[u32; 4]>) {
    let rotated: Vec<([u32; 4], [u32; 4])> = tets
        .iter()
        .zip(&nbrs)
        .map(|(t, n)| {
            let p = canonical_perm(t);
            (p.map(|i| t[i]), p.map(|i| n[i]))
        })
        .collect();
    let mut order: Vec<u32> = (0..rotated.len() as u32).collect();
    order.sort_unstable_by_key(|&i| rotated[i as usize].0);
    let mut new_of_old = vec![NO_TET; rotated.len()];
    for (new, &old) in (0u32..).zip(&order) {
        new_of_old[old as usize] = new;
    }
    let remap = |n: u32| {
        if n == NO_TET {
            NO_TET
        } else {
            new_of_old[n as usize]
        }
    };
    let sorted_tets = order.iter().map(|&i| rotated[i as usize].0).collect();
    let sorted_nbrs = order
        .iter()
        .map(|&i| rotated[i as usize].1.map(remap))
        .collect();
    (sorted_tets, sorted_nbrs)
}

/// Tetrahedra with their neighbours (`neighbours[t][k]` across the face
/// opposite vertex `k`, [`NO_TET`] on the hull).
type TetsAndNeighbours = (Vec<[u32; 4]>, Vec<[u32; 4]>);

/// The Delaunay tetrahedralisation (canonical) with its neighbours.
fn delaunay_with_neighbours(points: &[[f64; 3]]) -> Result<TetsAndNeighbours, Delaunay3Error> {
    check_input(points)?;
    let (tets, nbrs) = insert::triangulate(points)?;
    Ok(canonical(tets, nbrs))
}

/// The Delaunay tetrahedralisation of `points`: tetrahedra covering their
/// convex hull, every point a vertex, no point strictly inside any
/// tetrahedron's circumsphere. Each tetrahedron is positively oriented
/// (positive signed volume; `robust::orient3d < 0`); the list is canonical
/// (module docs). Exact: correct for nearly cospherical points, and a
/// valid Delaunay tetrahedralisation for exactly cospherical ones (an
/// unperturbed lattice), the tie broken by the insertion order, which is a
/// function of the input. `O(n log n)` expected.
///
/// Errors: fewer than 4 points, too many, a non-finite or out-of-range
/// coordinate, coincident points (the smallest pair), all points collinear
/// or coplanar.
pub fn delaunay_3d(points: &[[f64; 3]]) -> Result<Vec<[u32; 4]>, Delaunay3Error> {
    delaunay_with_neighbours(points).map(|(t, _)| t)
}

/// The normalised quality `q = 3 r / R` of a tetrahedron, `r` its inradius
/// and `R` its circumradius: 1 for a regular tetrahedron, 0 for a
/// degenerate one (coplanar or coincident corners) and for non-finite
/// coordinates; independent of orientation and scale.
///
/// Closed forms, with `u, v, w` the edges from the first corner:
/// `r = 3V / S` (`V` the volume, `S` the sum of the face areas) and
/// `R = |u|² (v × w) + |v|² (w × u) + |w|² (u × v)| / (12 V)` (the
/// circumcentre relative to the first corner), so
/// `q = 3 (6V)² / (S · |…|)`.
pub fn tet_quality(p: [[f64; 3]; 4]) -> f64 {
    filter::quality(p)
}

/// Checks that `tets` is a Delaunay tetrahedralisation of (some of)
/// `points` forming a 3-ball, exactly; the error names the first failure.
///
/// * every node id in range, coordinates finite;
/// * every tetrahedron of positive volume (exact `orient3d`);
/// * the combinatorial checks of [`check_ball`] (every face in one or two
///   tetrahedra, with opposite orientations when two; a 3-ball with
///   Euler characteristic `V − E + F − T = 1`, bounded by a sphere);
/// * the empty-circumsphere property across every interior face: the
///   opposite vertex of the neighbour is not strictly inside the
///   circumsphere (exact `insphere`) — locally Delaunay everywhere.
///
/// It does not check that the tetrahedra cover the convex hull (a filtered
/// complex does not), nor that every point is used.
pub fn check_delaunay(points: &[[f64; 3]], tets: &[[u32; 4]]) -> Result<(), String> {
    check::check_delaunay(points, tets)
}

/// Checks, combinatorially, that `tets` form a 3-ball: no repeated vertex
/// or tetrahedron; every face in one or two tetrahedra, with opposite
/// orientations when two; connected through faces; the tetrahedra around
/// every edge one fan; the link of every vertex connected with Euler
/// characteristic 2 (a sphere) or, on the boundary, 1 (a disk); the
/// boundary a closed, consistently oriented, connected surface with Euler
/// characteristic 2 (a sphere); and `V − E + F − T = 1`. (A 3-manifold in
/// ℝ³ bounded by one sphere is a ball.) `O(T log T)`.
pub fn check_ball(tets: &[[u32; 4]]) -> Result<(), String> {
    check::check_ball(tets).map(|_| ())
}

/// Edges born and died from one [`Tetrahedra`] to another, each list
/// ascending, each edge `[a, b]` with `a < b`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct EdgeDiff {
    /// Edges of the newer complex that the older one lacks.
    pub born: Vec<[u32; 2]>,
    /// Edges of the older complex that the newer one lacks.
    pub died: Vec<[u32; 2]>,
}

impl EdgeDiff {
    /// Nothing changed.
    pub fn is_empty(&self) -> bool {
        self.born.is_empty() && self.died.is_empty()
    }

    /// Edges born plus edges died.
    pub fn events(&self) -> usize {
        self.born.len() + self.died.len()
    }
}

/// `(a \ b, b \ a)` of two ascending lists without duplicates. `O(a + b)`.
fn sorted_difference<T: Ord + Copy>(a: &[T], b: &[T]) -> (Vec<T>, Vec<T>) {
    let (mut only_a, mut only_b) = (Vec::new(), Vec::new());
    let (mut i, mut j) = (0, 0);
    loop {
        match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) => match x.cmp(y) {
                Ordering::Less => {
                    only_a.push(*x);
                    i += 1;
                }
                Ordering::Greater => {
                    only_b.push(*y);
                    j += 1;
                }
                Ordering::Equal => {
                    i += 1;
                    j += 1;
                }
            },
            (Some(x), None) => {
                only_a.push(*x);
                i += 1;
            }
            (None, Some(y)) => {
                only_b.push(*y);
                j += 1;
            }
            (None, None) => break,
        }
    }
    (only_a, only_b)
}

/// Where [`Tetrahedra::rebuild`] measures the quality of a *new*
/// tetrahedron (one whose nodes were not a kept tetrahedron before) for
/// the sliver rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SliverMeasure<'a> {
    /// On the current positions, as [`Tetrahedra::build`].
    Current,
    /// On these positions of the nodes (one per node: the reference
    /// configuration `X` of an aggregate).
    Reference(&'a [[f64; 3]]),
}

/// The node sets of `tets`, each sorted, in sorted order (for
/// [`persistent_in`], the checker and the tests).
fn node_sets(tets: &[[u32; 4]]) -> Vec<[u32; 4]> {
    let mut sets: Vec<[u32; 4]> = tets
        .iter()
        .map(|t| {
            let mut s = *t;
            s.sort_unstable();
            s
        })
        .collect();
    sets.sort_unstable();
    sets
}

/// Per tetrahedron of `tets`: whether its node set is one of `kept`
/// (sorted node sets, [`node_sets`]).
fn persistent_in(kept: &[[u32; 4]], tets: &[[u32; 4]]) -> Vec<bool> {
    tets.iter()
        .map(|t| {
            let mut s = *t;
            s.sort_unstable();
            kept.binary_search(&s).is_ok()
        })
        .collect()
}

/// The Delaunay tetrahedralisation before filtering, kept to recognise an
/// unchanged topology.
#[derive(Debug)]
struct Unfiltered {
    tets: Vec<[u32; 4]>,
    neighbours: Vec<[u32; 4]>,
    keep: Vec<bool>,
    /// Outward hull triangles.
    hull: Vec<[u32; 3]>,
    /// Hull neighbours of each node (empty for interior nodes).
    hull_adj: filter::Csr,
}

/// The filtered tetrahedral complex of an aggregate: the Delaunay
/// tetrahedralisation of the nodes with hull slivers peeled (spec §13),
/// its edges (the bars), boundary and isolated nodes. Immutable; two are
/// equal when their node counts and kept tetrahedra are.
///
/// The filter repeatedly removes, lowest quality first, a tetrahedron
/// that has a face on the boundary of what remains and quality
/// [`tet_quality`] below `tol` — but only if the removal keeps the complex
/// a 3-ball, i.e. the tetrahedron meets the boundary exactly in the
/// closure of its exposed faces: with one exposed face, its opposite
/// vertex must be interior; with two, no other tetrahedron may hold their
/// common edge and the edge of the other two faces must be interior; with
/// three, never (another tetrahedron at their common vertex makes a pinch;
/// none would cut the vertex off); the last tetrahedron is never removed.
/// Refused removals are retried after later removals around them. Where
/// the rule would have cut a node off, the filter is run again with the
/// node's best-shaped Delaunay tetrahedron (highest `q`) kept
/// ([`Tetrahedra::attaching_count`] counts those). So the kept complex is
/// always a ball bounded by a closed 2-manifold (a sphere), and every node
/// is in a kept tetrahedron. A remodelled complex comes from
/// [`Tetrahedra::rebuild`] of the one before: its material (tetrahedra
/// kept before) is never peeled.
#[derive(Clone, Debug)]
pub struct Tetrahedra {
    n_nodes: usize,
    tol: f64,
    tets: Vec<[u32; 4]>,
    neighbours: Vec<[u32; 4]>,
    edges: Vec<[u32; 2]>,
    boundary_triangles: Vec<[u32; 3]>,
    boundary: Vec<bool>,
    isolated: Vec<bool>,
    removed: usize,
    blocked: usize,
    attaching: usize,
    persisted: usize,
    unfiltered: Arc<Unfiltered>,
}

impl PartialEq for Tetrahedra {
    fn eq(&self, other: &Self) -> bool {
        self.n_nodes == other.n_nodes && self.tets == other.tets
    }
}

impl Eq for Tetrahedra {}

impl Tetrahedra {
    /// The Delaunay tetrahedralisation of `points` filtered with tolerance
    /// `tol` on `q = 3 r / R` (type docs; [`DEFAULT_TOL_Q`] for perturbed
    /// lattices, 0 for no filtering).
    ///
    /// Errors: those of [`delaunay_3d`], and `tol` not a finite number in
    /// `[0, 1]`.
    pub fn build(points: &[[f64; 3]], tol: f64) -> Result<Self, Delaunay3Error> {
        if !(0.0..=1.0).contains(&tol) {
            return Err(Delaunay3Error::InvalidTolerance { tol });
        }
        let (tets, nbrs) = delaunay_with_neighbours(points)?;
        let outcome = filter::filter(points, &tets, &nbrs, tol);
        Ok(Self::assemble(points.len(), tol, tets, nbrs, outcome))
    }

    /// The complex of the moved `points` after `self` (same nodes, same
    /// tolerance): their Delaunay tetrahedralisation filtered as by
    /// [`Tetrahedra::build`], except that a tetrahedron whose four nodes
    /// form a kept tetrahedron of `self` is material and stays kept
    /// whatever its quality, and the sliver rule measures the quality of
    /// the others by `measure` (the filter's module docs, "Material
    /// persists"). Still a ball, every node attached.
    ///
    /// Errors: those of [`Tetrahedra::build`], another number of points
    /// than `self` has nodes ([`Delaunay3Error::Internal`]: a caller's
    /// bug), and reference positions that are not one finite point per
    /// node ([`Delaunay3Error::BadReference`]).
    pub fn rebuild(
        &self,
        points: &[[f64; 3]],
        measure: SliverMeasure<'_>,
    ) -> Result<Self, Delaunay3Error> {
        let reference = self.reference_of(points, measure)?;
        let (tets, nbrs) = delaunay_with_neighbours(points)?;
        let persistent = persistent_in(&node_sets(&self.tets), &tets);
        let outcome = filter::filter_with(points, reference, &tets, &nbrs, self.tol, &persistent);
        Ok(Self::assemble(points.len(), self.tol, tets, nbrs, outcome))
    }

    /// The positions `measure` names for `points` after `self`, checked.
    fn reference_of<'a>(
        &self,
        points: &'a [[f64; 3]],
        measure: SliverMeasure<'a>,
    ) -> Result<&'a [[f64; 3]], Delaunay3Error> {
        if points.len() != self.n_nodes {
            return Err(Delaunay3Error::Internal(format!(
                "a rebuild of a complex of {} nodes with {} points",
                self.n_nodes,
                points.len()
            )));
        }
        match measure {
            SliverMeasure::Current => Ok(points),
            SliverMeasure::Reference(x) => {
                let finite = x.iter().flatten().all(|c| c.is_finite());
                if x.len() != points.len() || !finite {
                    return Err(Delaunay3Error::BadReference {
                        points: points.len(),
                        reference: x.len(),
                    });
                }
                Ok(x)
            }
        }
    }

    /// The complex from a tetrahedralisation and what the filter did.
    fn assemble(
        n_nodes: usize,
        tol: f64,
        tets: Vec<[u32; 4]>,
        nbrs: Vec<[u32; 4]>,
        outcome: filter::PeelOutcome,
    ) -> Self {
        // the hull of the full tetrahedralisation, for the unchanged test
        let mut hull = Vec::new();
        for (tet, nb) in tets.iter().zip(&nbrs) {
            for k in 0..4 {
                if nb[k] == NO_TET {
                    hull.push(check::outward_face(tet, k));
                }
            }
        }
        hull.sort_unstable();
        let mut pairs: Vec<(u32, u32)> = hull
            .iter()
            .flat_map(|&[a, b, c]| [(a, b), (b, a), (b, c), (c, b), (c, a), (a, c)])
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        let hull_adj = filter::Csr::from_pairs(n_nodes, &pairs);
        // the kept complex
        let mut new_of_old = vec![NO_TET; tets.len()];
        let mut kept = Vec::new();
        for (t, &k) in outcome.keep.iter().enumerate() {
            if k {
                new_of_old[t] = kept.len() as u32;
                kept.push(t);
            }
        }
        let kept_tets: Vec<[u32; 4]> = kept.iter().map(|&t| tets[t]).collect();
        let kept_nbrs: Vec<[u32; 4]> = kept
            .iter()
            .map(|&t| {
                nbrs[t].map(|n| {
                    if n == NO_TET {
                        NO_TET
                    } else {
                        new_of_old[n as usize]
                    }
                })
            })
            .collect();
        let edges = filter::edges(n_nodes, &kept_tets);
        let mut boundary_triangles = Vec::new();
        for (tet, nb) in kept_tets.iter().zip(&kept_nbrs) {
            for k in 0..4 {
                if nb[k] == NO_TET {
                    boundary_triangles.push(check::outward_face(tet, k));
                }
            }
        }
        boundary_triangles.sort_unstable();
        let mut boundary = vec![false; n_nodes];
        for &v in boundary_triangles.iter().flatten() {
            boundary[v as usize] = true;
        }
        let mut isolated = vec![true; n_nodes];
        for &v in kept_tets.iter().flatten() {
            isolated[v as usize] = false;
        }
        let unfiltered = Unfiltered {
            tets,
            neighbours: nbrs,
            keep: outcome.keep,
            hull,
            hull_adj,
        };
        Tetrahedra {
            n_nodes,
            tol,
            tets: kept_tets,
            neighbours: kept_nbrs,
            edges,
            boundary_triangles,
            boundary,
            isolated,
            removed: outcome.removed,
            blocked: outcome.blocked,
            attaching: outcome.attaching,
            persisted: outcome.persisted,
            unfiltered: Arc::new(unfiltered),
        }
    }

    /// The number of nodes (= points given, isolated ones included).
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    /// The filter tolerance this complex was built with.
    pub fn tol(&self) -> f64 {
        self.tol
    }

    /// The kept tetrahedra: positively oriented, canonical, sorted.
    pub fn tetrahedra(&self) -> &[[u32; 4]] {
        &self.tets
    }

    /// `neighbours()[t][k]`: the kept tetrahedron across the face of
    /// `tetrahedra()[t]` opposite its vertex `k`, or [`NO_TET`] on the
    /// boundary.
    pub fn neighbours(&self) -> &[[u32; 4]] {
        &self.neighbours
    }

    /// The full Delaunay tetrahedralisation before filtering (canonical).
    pub fn unfiltered(&self) -> &[[u32; 4]] {
        &self.unfiltered.tets
    }

    /// The edges of the kept tetrahedra (the bars), `[a, b]` with `a < b`,
    /// sorted, unique.
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges
    }

    /// The index in [`Tetrahedra::edges`] of the edge between `a` and `b`
    /// (either order), if any. `O(log E)`.
    pub fn find_edge(&self, a: u32, b: u32) -> Option<usize> {
        let key = if a < b { [a, b] } else { [b, a] };
        self.edges.binary_search(&key).ok()
    }

    /// The boundary triangles of the kept complex: counter-clockwise seen
    /// from outside (the right-hand normal points out), smallest node
    /// first, sorted. They form a closed 2-manifold (a sphere).
    pub fn boundary_triangles(&self) -> &[[u32; 3]] {
        &self.boundary_triangles
    }

    /// Whether node `i` lies on the boundary of the kept complex (false
    /// for isolated nodes and `i >= n_nodes()`).
    pub fn is_boundary_node(&self, i: usize) -> bool {
        self.boundary.get(i).copied().unwrap_or(false)
    }

    /// Whether no kept tetrahedron touches node `i` (false for
    /// `i >= n_nodes()`).
    pub fn is_isolated_node(&self, i: usize) -> bool {
        self.isolated.get(i).copied().unwrap_or(false)
    }

    /// The boundary nodes, ascending.
    pub fn boundary_nodes(&self) -> Vec<u32> {
        (0u32..)
            .zip(&self.boundary)
            .filter(|&(_, &b)| b)
            .map(|(i, _)| i)
            .collect()
    }

    /// The nodes no kept tetrahedron touches, ascending: empty, since the
    /// filter keeps the last tetrahedron at every node (type docs) and
    /// every point is a vertex of the Delaunay tetrahedralisation.
    pub fn isolated_nodes(&self) -> Vec<u32> {
        (0u32..)
            .zip(&self.isolated)
            .filter(|&(_, &b)| b)
            .map(|(i, _)| i)
            .collect()
    }

    /// How many tetrahedra the filter removed.
    pub fn removed_count(&self) -> usize {
        self.removed
    }

    /// How many removals the ball guard refused (a tetrahedron refused,
    /// then retried, counts each time).
    pub fn blocked_count(&self) -> usize {
        self.blocked
    }

    /// How many tetrahedra the filter kept to attach a node the quality
    /// rule would have cut off (type docs): each such node's best-shaped
    /// Delaunay tetrahedron (one per node, fewer when nodes share it). 0
    /// on the undeformed perturbed lattices at [`DEFAULT_TOL_Q`], and on
    /// every step of S2 at force 20 since [`Tetrahedra::rebuild`] keeps
    /// the material (a rebuild by [`Tetrahedra::build`] attached 8 nodes
    /// after step 78).
    pub fn attaching_count(&self) -> usize {
        self.attaching
    }

    /// How many kept tetrahedra are material carried over from the
    /// complex [`Tetrahedra::rebuild`] started from (their nodes were a
    /// kept tetrahedron there), kept whatever their quality; 0 from
    /// [`Tetrahedra::build`].
    pub fn persisted_count(&self) -> usize {
        self.persisted
    }

    /// Edges born and died from `self` to `newer`.
    pub fn diff(&self, newer: &Tetrahedra) -> EdgeDiff {
        let (died, born) = sorted_difference(&self.edges, &newer.edges);
        EdgeDiff { born, died }
    }

    /// Whether [`Tetrahedra::build`] of the moved `points` (same count,
    /// same tolerance) would give exactly `self`, decided exactly without
    /// rebuilding: the full Delaunay tetrahedralisation `self` came from is
    /// checked to still be *the* Delaunay tetrahedralisation — every
    /// tetrahedron strictly positive, every interior face strictly locally
    /// Delaunay, the hull strictly convex at every hull vertex (then the
    /// tetrahedralisation covers the hull once and is the unique Delaunay
    /// one) — and the filter re-run must keep the same tetrahedra. A tie
    /// (cospherical or coplanar points) answers `false`, as do a wrong
    /// count or a non-finite or out-of-range coordinate. `O(n)`.
    pub fn is_still_delaunay(&self, points: &[[f64; 3]]) -> bool {
        let u = &self.unfiltered;
        if points.len() != self.n_nodes || check_range(points).is_err() {
            return false;
        }
        check::still_delaunay(points, &u.tets, &u.neighbours, &u.hull, &u.hull_adj)
            && filter::filter(points, &u.tets, &u.neighbours, self.tol).keep == u.keep
    }

    /// Whether [`Tetrahedra::rebuild`] of the moved `points` by `measure`
    /// would give exactly `self`, decided exactly without rebuilding (as
    /// [`Tetrahedra::is_still_delaunay`]: the Delaunay tetrahedralisation
    /// unchanged, and the filter re-run with `self`'s kept tetrahedra as
    /// the material keeping the same ones). `false` on a tie, a wrong
    /// count, a coordinate out of range or unusable reference positions.
    /// `O(n log n)`.
    pub fn rebuild_is_unchanged(&self, points: &[[f64; 3]], measure: SliverMeasure<'_>) -> bool {
        let u = &self.unfiltered;
        if check_range(points).is_err() {
            return false;
        }
        let Ok(reference) = self.reference_of(points, measure) else {
            return false;
        };
        check::still_delaunay(points, &u.tets, &u.neighbours, &u.hull, &u.hull_adj)
            && filter::filter_with(points, reference, &u.tets, &u.neighbours, self.tol, &u.keep)
                .keep
                == u.keep
    }
}
