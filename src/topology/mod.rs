//! Topology of the tissue from node positions: Delaunay triangulation,
//! boundary filtering, cells and vertex rings, diffs between topologies.
