//! Topology of the tissue from node positions: Delaunay triangulation,
//! boundary filtering, cells and vertex rings, diffs between topologies.
//!
//! A [`Topology`] is an immutable value computed from node positions
//! (spec §7). Its ids are stable and owned by the caller:
//!
//! * node `i` is the caller's point `i` (and the id of cell `i`, if `i` is an
//!   interior node);
//! * triangle `I` is an index into [`Topology::triangles`]; every triangle is
//!   counter-clockwise and *canonical* (rotated so that its smallest node
//!   comes first), and the list is sorted, so the numbering depends only on
//!   the set of triangles, never on the triangulator's internal order;
//! * edges are sorted by their node pair.
//!
//! The triangulator (`spade`) never shows through this module's interface.
//!
//! ```
//! use monolayer::topology::{DEFAULT_TOL_R, Topology};
//!
//! // A 3 × 3 grid of unit squares: 16 nodes, 18 triangles, 4 cells.
//! let points: Vec<[f64; 2]> = (0..16)
//!     .map(|k| [(k % 4) as f64, (k / 4) as f64])
//!     .collect();
//! let topo = Topology::build(&points, DEFAULT_TOL_R)?;
//! assert_eq!(topo.triangles().len(), 18);
//! assert_eq!(topo.cells().len(), 4);
//! assert_eq!(topo.cells()[0].node, 5);
//! assert!(topo.is_boundary_node(0) && !topo.is_boundary_node(5));
//! # Ok::<(), monolayer::topology::TopologyError>(())
//! ```
//!
//! Files: `triangulate.rs` (input checks, spade → canonical triangles),
//! `filter.rs` (triangle quality and boundary peeling), `cells.rs` (edges,
//! neighbours, boundary, cell rings), `diff.rs` (what changed between two
//! topologies), `voronoi.rs` (Voronoi cells for cell-centred output).

mod cells;
mod diff;
mod filter;
mod flip;
mod kinetic;
pub mod mlle;
pub mod tetra;
mod triangulate;
mod voronoi;

pub use diff::TopologyDiff;
pub use filter::triangle_quality;
pub use voronoi::voronoi_cells;

/// Marks the missing side of a boundary edge, or a missing neighbour.
pub const NO_TRIANGLE: u32 = u32::MAX;

/// The default filter tolerance `tol_R` on the normalised quality
/// `q = 2r/R` (spec §7.2, §12.1).
pub const DEFAULT_TOL_R: f64 = 0.54;

/// An edge of the (filtered) triangulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Edge {
    /// The two nodes, `nodes[0] < nodes[1]`.
    pub nodes: [u32; 2],
    /// `triangles[0]` lies to the left of the directed edge
    /// `nodes[0] → nodes[1]`, `triangles[1]` to its right; [`NO_TRIANGLE`] on
    /// the open side of a boundary edge.
    pub triangles: [u32; 2],
}

impl Edge {
    /// Whether a triangle lies on each side (such an edge carries a vertex
    /// bar).
    pub fn is_interior(&self) -> bool {
        self.triangles[0] != NO_TRIANGLE && self.triangles[1] != NO_TRIANGLE
    }
}

/// A cell: an interior node and the closed ring of its triangles.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Cell {
    /// The node (= the cell id).
    pub node: u32,
    /// The triangles around `node`, counter-clockwise, closed (the last one
    /// shares an edge with the first); it starts at the smallest triangle
    /// index. The cell's boundary is the polygon of these triangles'
    /// vertices.
    pub ring: Vec<u32>,
}

/// Why a topology could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TopologyError {
    /// Fewer than three points.
    #[error("a triangulation needs at least 3 points, got {count}")]
    TooFewPoints {
        /// The number of points given.
        count: usize,
    },
    /// More than `2^31 − 1` points: triangle ids (about `2n`) would not
    /// fit in `u32`.
    #[error("too many points ({count}): at most 2^31 - 1, so that triangle ids fit in u32")]
    TooManyPoints {
        /// The number of points given.
        count: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("point {index} has a non-finite coordinate (NaN or infinite)")]
    NonFinite {
        /// The offending point.
        index: usize,
    },
    /// A finite coordinate the exact predicates cannot handle: magnitude
    /// above `spade::MAX_ALLOWED_VALUE` (≈ 3.2e60) or non-zero below
    /// `spade::MIN_ALLOWED_VALUE` (≈ 1.8e-43).
    #[error(
        "point {index} has a coordinate out of range ({value:e}): |x| must be 0 or in [1.8e-43, 3.2e60]"
    )]
    OutOfRange {
        /// The offending point.
        index: usize,
        /// The offending coordinate.
        value: f64,
    },
    /// Two points at the same position (the triangulator would merge them).
    #[error("points {first} and {second} are coincident")]
    Coincident {
        /// The smaller index.
        first: usize,
        /// The larger index.
        second: usize,
    },
    /// All points on one line: no triangle exists.
    #[error("all {count} points are collinear: no triangle exists")]
    Collinear {
        /// The number of points given.
        count: usize,
    },
    /// The filter tolerance is not a finite number in (0, 1).
    #[error("filter tolerance tol_r = {tol_r} is not in (0, 1)")]
    InvalidTolerance {
        /// The tolerance given.
        tol_r: f64,
    },
    /// The Voronoi offset distance is not a finite positive number.
    #[error("Voronoi boundary offset {offset} is not a finite positive distance")]
    InvalidOffset {
        /// The offset given.
        offset: f64,
    },
    /// The points do not match the topology's nodes.
    #[error("{points} points given for a topology of {nodes} nodes")]
    PointCountMismatch {
        /// The number of points given.
        points: usize,
        /// The topology's number of nodes.
        nodes: usize,
    },
    /// An invariant of the triangulation failed (a bug, not bad input).
    #[error("internal topology error: {0}")]
    Internal(String),
}

/// The topology of a monolayer: (filtered) Delaunay triangles, edges,
/// boundary, cells. Immutable; build it with [`Topology::delaunay`] or
/// [`Topology::build`]. Two topologies are equal when their nodes and
/// triangles are (whatever they were built from).
#[derive(Clone, Debug)]
pub struct Topology {
    n_nodes: usize,
    /// Canonical, sorted, counter-clockwise.
    triangles: Vec<[u32; 3]>,
    /// `neighbours[t][k]`: the triangle across edge `t[k] → t[k+1]`.
    neighbours: Vec<[u32; 3]>,
    /// Sorted by `nodes`.
    edges: Vec<Edge>,
    /// Per node: on the boundary of the kept triangles.
    boundary: Vec<bool>,
    /// Per node: touched by no kept triangle.
    isolated: Vec<bool>,
    /// One per interior node, sorted by node.
    cells: Vec<Cell>,
    /// [`Topology::build`]: the triangulation before filtering, to
    /// recognise an unchanged topology cheaply.
    unfiltered: kinetic::Cache,
}

impl PartialEq for Topology {
    fn eq(&self, other: &Self) -> bool {
        // everything else follows from the nodes and the triangles
        self.n_nodes == other.n_nodes && self.triangles == other.triangles
    }
}

impl Eq for Topology {}

impl Topology {
    /// Delaunay triangulation of all points (it covers their convex hull),
    /// without filtering.
    ///
    /// Errors: fewer than 3 points, non-finite or out-of-range coordinates,
    /// coincident points, all points collinear.
    pub fn delaunay(points: &[[f64; 2]]) -> Result<Self, TopologyError> {
        let triangles = triangulate::delaunay_triangles(points)?;
        Self::from_triangles(points.len(), triangles)
    }

    /// Delaunay triangulation with boundary filtering (spec §7.2, §12.1):
    /// repeatedly remove the triangles that have an edge on the current
    /// boundary and whose normalised quality [`triangle_quality`] is below
    /// `tol_r`, until none is removed. The source's value is
    /// [`DEFAULT_TOL_R`] = 0.54.
    ///
    /// The result does not depend on the order of removal. Filtering may
    /// leave nodes that no triangle touches ([`Topology::isolated_nodes`]),
    /// or, for a degenerate input, no triangle at all.
    ///
    /// Errors: those of [`Topology::delaunay`], and `tol_r` not a finite
    /// number in (0, 1).
    pub fn build(points: &[[f64; 2]], tol_r: f64) -> Result<Self, TopologyError> {
        let (kept, unfiltered) = Self::filtered_by_spade(points, tol_r)?;
        let mut topology = Self::from_triangles(points.len(), kept)?;
        topology.unfiltered = unfiltered;
        Ok(topology)
    }

    /// The triangles the filter keeps of the Delaunay triangulation of
    /// `points` (spade), with that triangulation for [`Self::rebuilt_for`].
    ///
    /// Errors: those of [`Topology::build`].
    fn filtered_by_spade(
        points: &[[f64; 2]],
        tol_r: f64,
    ) -> Result<(Vec<[u32; 3]>, kinetic::Cache), TopologyError> {
        if !(tol_r > 0.0 && tol_r < 1.0) {
            return Err(TopologyError::InvalidTolerance { tol_r });
        }
        let triangles = triangulate::delaunay_triangles(points)?;
        let (_, neighbours) = cells::connectivity(&triangles)?;
        Ok(Self::filtered(points, triangles, neighbours, tol_r))
    }

    /// The triangles the filter keeps of the Delaunay triangulation
    /// `triangles` (canonical, sorted, with their `neighbours`) of `points`,
    /// with that triangulation kept.
    fn filtered(
        points: &[[f64; 2]],
        triangles: Vec<[u32; 3]>,
        neighbours: Vec<[u32; 3]>,
        tol_r: f64,
    ) -> (Vec<[u32; 3]>, kinetic::Cache) {
        let keep = filter::peel(points, &triangles, &neighbours, tol_r);
        let unfiltered = kinetic::Unfiltered {
            triangles,
            neighbours,
            keep,
            tol_r,
        };
        (unfiltered.kept(), kinetic::Cache::new(unfiltered))
    }

    /// The triangles the filter keeps of the Delaunay triangulation of
    /// moved `points` ([`Topology::build`]'s), with that triangulation:
    /// the one `self` keeps if it still holds, else its repair if the
    /// repair is exactly Delaunay, else spade's.
    ///
    /// Errors: those of [`Topology::build`].
    fn filtered_delaunay(
        &self,
        points: &[[f64; 2]],
        tol_r: f64,
    ) -> Result<(Vec<[u32; 3]>, kinetic::Cache), TopologyError> {
        // (a cache only matches a valid tolerance: an invalid one falls
        // through to the triangulator's error)
        let cached = self
            .unfiltered
            .get()
            .filter(|u| points.len() == self.n_nodes && u.tol_r == tol_r);
        if let Some(unfiltered) = cached {
            // the input errors of `build` (a triangulation that passes the
            // check has no coincident points: it covers each once)
            triangulate::check_range(points)?;
            if unfiltered.holds_for(points, tol_r) {
                return Ok((unfiltered.kept(), self.unfiltered.clone()));
            }
            if let Some(triangles) = unfiltered.repaired(points)
                && let Ok((_, neighbours)) = cells::connectivity(&triangles)
                && kinetic::is_delaunay(&triangles, &neighbours, points)
            {
                return Ok(Self::filtered(points, triangles, neighbours, tol_r));
            }
        }
        Self::filtered_by_spade(points, tol_r)
    }

    /// [`Topology::build`] of moved `points`, or `None` when that equals
    /// `self`. The triangulation before filtering that `self` keeps (from
    /// [`Topology::build`] or an update) is checked first: every triangle
    /// still strictly counter-clockwise, the hull strictly convex, every
    /// interior edge strictly Delaunay — so the Delaunay triangulation is
    /// the same — and the filter keeps the same triangles. Otherwise it is
    /// repaired by local operations (hull ears, Lawson flips) and used if
    /// the result passes the same check; only then does it triangulate from
    /// scratch. The result is exact either way; any doubt re-triangulates.
    /// An unchanged `self` takes over the new triangulation before
    /// filtering (a sliver the filter removes may have come or gone), so
    /// that the next check starts from it.
    ///
    /// Errors: those of [`Topology::build`].
    pub fn rebuilt_for(
        &self,
        points: &[[f64; 2]],
        tol_r: f64,
    ) -> Result<Option<Self>, TopologyError> {
        let (kept, unfiltered) = self.filtered_delaunay(points, tol_r)?;
        self.with_triangles(kept, unfiltered)
    }

    /// `None` if `triangles` are `self`'s (which then takes over
    /// `unfiltered`), else the topology of `triangles` (canonical, sorted)
    /// keeping `unfiltered`.
    fn with_triangles(
        &self,
        triangles: Vec<[u32; 3]>,
        unfiltered: kinetic::Cache,
    ) -> Result<Option<Self>, TopologyError> {
        if triangles == self.triangles {
            self.unfiltered.adopt(&unfiltered);
            return Ok(None);
        }
        let mut topology = Self::from_triangles(self.n_nodes, triangles)?;
        topology.unfiltered = unfiltered;
        Ok(Some(topology))
    }

    /// The topology of `triangles` over nodes `0..n_nodes` as
    /// [`Topology::triangles`] lists them (canonical, sorted,
    /// counter-clockwise) — a topology saved by a checkpoint.
    ///
    /// Errors: a node out of range, a triangle not rotated to its smallest
    /// node, the list not strictly sorted, not edge-manifold.
    pub fn from_triangle_list(
        n_nodes: usize,
        triangles: Vec<[u32; 3]>,
    ) -> Result<Self, TopologyError> {
        let canonical = triangles.iter().all(|t| {
            t.iter().all(|&i| (i as usize) < n_nodes) && t[0] < t[1] && t[0] < t[2] && t[1] != t[2]
        });
        if !canonical || triangles.windows(2).any(|w| w[0] >= w[1]) {
            return Err(TopologyError::Internal(format!(
                "a triangle list over {n_nodes} nodes that is not canonical and sorted"
            )));
        }
        Self::from_triangles(n_nodes, triangles)
    }

    /// Everything else from a canonical, sorted, counter-clockwise,
    /// edge-manifold triangle list over nodes `0..n_nodes`.
    fn from_triangles(n_nodes: usize, triangles: Vec<[u32; 3]>) -> Result<Self, TopologyError> {
        let (edges, neighbours) = cells::connectivity(&triangles)?;
        let (boundary, isolated) = cells::node_flags(n_nodes, &triangles, &edges);
        let cells = cells::rings(n_nodes, &triangles, &neighbours, &boundary, &isolated)?;
        Ok(Topology {
            n_nodes,
            triangles,
            neighbours,
            edges,
            boundary,
            isolated,
            cells,
            unfiltered: kinetic::Cache::default(),
        })
    }

    /// The number of nodes (= the number of points given, isolated ones
    /// included).
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }

    /// The triangles: counter-clockwise, each rotated so that its smallest
    /// node comes first, the list sorted lexicographically. Triangle `I` is
    /// `triangles()[I]`; it carries vertex `I`.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// `neighbours()[t][k]` is the triangle across the edge
    /// `triangles()[t][k] → triangles()[t][(k + 1) % 3]`, or [`NO_TRIANGLE`]
    /// if that edge is on the boundary.
    pub fn neighbours(&self) -> &[[u32; 3]] {
        &self.neighbours
    }

    /// Every edge of the triangles (the nodal bars), sorted by `nodes`.
    pub fn edges(&self) -> &[Edge] {
        &self.edges
    }

    /// The index in [`Topology::edges`] of the edge between `a` and `b` (in
    /// either order), if there is one. `O(log E)`.
    pub fn find_edge(&self, a: u32, b: u32) -> Option<usize> {
        let key = if a < b { [a, b] } else { [b, a] };
        self.edges.binary_search_by(|e| e.nodes.cmp(&key)).ok()
    }

    /// The index in [`Topology::triangles`] of the triangle with these
    /// nodes (in any order), if there is one. `O(log T)`.
    pub fn find_triangle(&self, nodes: [u32; 3]) -> Option<usize> {
        let mut key = nodes;
        key.sort_unstable();
        // Canonical counter-clockwise form is either the sorted triple or
        // its odd permutation [min, max, mid].
        let alt = [key[0], key[2], key[1]];
        [key, alt]
            .into_iter()
            .find_map(|k| self.triangles.binary_search(&k).ok())
    }

    /// The interior edges: a triangle on each side. They carry the vertex
    /// bars (between `triangles[0]` and `triangles[1]`).
    pub fn interior_edges(&self) -> impl Iterator<Item = &Edge> {
        self.edges.iter().filter(|e| e.is_interior())
    }

    /// Whether node `i` lies on the boundary of the kept triangles (false
    /// for isolated nodes and for `i >= n_nodes()`).
    pub fn is_boundary_node(&self, i: usize) -> bool {
        self.boundary.get(i).copied().unwrap_or(false)
    }

    /// Whether no kept triangle touches node `i` (false for
    /// `i >= n_nodes()`).
    pub fn is_isolated_node(&self, i: usize) -> bool {
        self.isolated.get(i).copied().unwrap_or(false)
    }

    /// The nodes no kept triangle touches (e.g. removed by filtering),
    /// ascending.
    pub fn isolated_nodes(&self) -> Vec<u32> {
        (0u32..)
            .zip(&self.isolated)
            .filter(|&(_, &iso)| iso)
            .map(|(i, _)| i)
            .collect()
    }

    /// The boundary nodes, ascending.
    pub fn boundary_nodes(&self) -> Vec<u32> {
        (0u32..)
            .zip(&self.boundary)
            .filter(|&(_, &b)| b)
            .map(|(i, _)| i)
            .collect()
    }

    /// The cells: one per interior node (neither boundary nor isolated),
    /// sorted by node.
    pub fn cells(&self) -> &[Cell] {
        &self.cells
    }

    /// The triangles with an edge on the boundary, ascending (their
    /// vertices are the "tissue-boundary vertices", spec §8b).
    pub fn boundary_triangles(&self) -> Vec<u32> {
        (0u32..)
            .zip(&self.neighbours)
            .filter(|(_, n)| n.contains(&NO_TRIANGLE))
            .map(|(t, _)| t)
            .collect()
    }

    /// What changed from `self` to `newer`, by node ids: edges and
    /// triangles born and died.
    pub fn diff(&self, newer: &Topology) -> TopologyDiff {
        diff::diff(self, newer)
    }
}
