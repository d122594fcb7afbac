//! What changed between two topologies, by node ids.

use super::Topology;
use std::cmp::Ordering;

/// Edges and triangles born and died from one topology to a newer one,
/// identified by their nodes (edges as `[a, b]` with `a < b`, triangles in
/// canonical form, see [`Topology::triangles`]); each list ascending.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TopologyDiff {
    /// Edges of the newer topology that the older one lacks.
    pub edges_born: Vec<[u32; 2]>,
    /// Edges of the older topology that the newer one lacks.
    pub edges_died: Vec<[u32; 2]>,
    /// Triangles of the newer topology that the older one lacks.
    pub triangles_born: Vec<[u32; 3]>,
    /// Triangles of the older topology that the newer one lacks.
    pub triangles_died: Vec<[u32; 3]>,
}

impl TopologyDiff {
    /// Nothing changed.
    pub fn is_empty(&self) -> bool {
        self.edges_born.is_empty()
            && self.edges_died.is_empty()
            && self.triangles_born.is_empty()
            && self.triangles_died.is_empty()
    }

    /// The number of topological events: edges born plus edges died (one
    /// edge flip counts 2).
    pub fn events(&self) -> usize {
        self.edges_born.len() + self.edges_died.len()
    }
}

pub(super) fn diff(older: &Topology, newer: &Topology) -> TopologyDiff {
    let old_edges: Vec<[u32; 2]> = older.edges().iter().map(|e| e.nodes).collect();
    let new_edges: Vec<[u32; 2]> = newer.edges().iter().map(|e| e.nodes).collect();
    let (edges_died, edges_born) = sorted_difference(&old_edges, &new_edges);
    let (triangles_died, triangles_born) = sorted_difference(older.triangles(), newer.triangles());
    TopologyDiff {
        edges_born,
        edges_died,
        triangles_born,
        triangles_died,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn difference_of_sorted_lists() {
        let (a, b) = sorted_difference(&[1, 3, 5, 7], &[2, 3, 7, 8, 9]);
        assert_eq!(a, vec![1, 5]);
        assert_eq!(b, vec![2, 8, 9]);
        let (a, b) = sorted_difference::<u8>(&[], &[]);
        assert!(a.is_empty() && b.is_empty());
    }
}
