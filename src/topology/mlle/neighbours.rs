// Kept by hand: the brute-force search (the reference, and faster below 64 points) and a 20-line union-find no dependency does better.
//! The exact `k` nearest neighbours of every point (step 1 of the module
//! doc: brute force for small sets, rstar's R*-tree otherwise, ties broken
//! by index), and the checks on them: coincident points and a
//! disconnected neighbourhood graph are errors, not degenerate embeddings.

use rstar::primitives::GeomWithData;
use rstar::{Point, RTree};

use super::EmbeddingError;

/// Up to this many points the neighbours are found by brute force, above it
/// by an R*-tree (the crossover measured for the k-d tree this module once
/// had; both are exact, so it only moves the time).
const BRUTE_FORCE_MAX_POINTS: usize = 64;

#[inline]
pub(super) fn dist2<const D: usize>(a: &[f64; D], b: &[f64; D]) -> f64 {
    let mut s = 0.0;
    for c in 0..D {
        let t = a[c] - b[c];
        s += t * t;
    }
    s
}

/// Inserts `(d2, j)` into the sorted candidate list if it beats the worst
/// entry; order is lexicographic on `(d2, j)` so ties are broken by index.
#[inline]
fn push_candidate(best_d: &mut [f64], best_i: &mut [usize], d2: f64, j: usize) {
    let last = best_d.len() - 1;
    if d2 > best_d[last] || (d2 == best_d[last] && j >= best_i[last]) {
        return;
    }
    let mut pos = last;
    while pos > 0 && (best_d[pos - 1] > d2 || (best_d[pos - 1] == d2 && best_i[pos - 1] > j)) {
        best_d[pos] = best_d[pos - 1];
        best_i[pos] = best_i[pos - 1];
        pos -= 1;
    }
    best_d[pos] = d2;
    best_i[pos] = j;
}

/// Exact `k` nearest neighbours of every point (itself excluded), nearest
/// first, ties broken by index. Returns indices and squared distances, both
/// `n × k` row-major. Needs `n > k`.
pub(super) fn k_nearest_neighbours<const D: usize>(
    points: &[[f64; D]],
    k: usize,
) -> (Vec<usize>, Vec<f64>) {
    if points.len() <= BRUTE_FORCE_MAX_POINTS {
        knn_brute(points, k)
    } else {
        knn_rtree(points, k)
    }
}

pub(super) fn knn_brute<const D: usize>(points: &[[f64; D]], k: usize) -> (Vec<usize>, Vec<f64>) {
    let n = points.len();
    let mut idx = vec![usize::MAX; n * k];
    let mut d2 = vec![f64::INFINITY; n * k];
    for i in 0..n {
        let bi = &mut idx[i * k..(i + 1) * k];
        let bd = &mut d2[i * k..(i + 1) * k];
        for j in 0..n {
            if j != i {
                push_candidate(bd, bi, dist2(&points[i], &points[j]), j);
            }
        }
    }
    (idx, d2)
}

/// A point of `ℝᴰ` as rstar sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Coords<const D: usize>([f64; D]);

impl<const D: usize> Point for Coords<D> {
    type Scalar = f64;
    const DIMENSIONS: usize = D;

    fn generate(mut generator: impl FnMut(usize) -> f64) -> Self {
        Coords(std::array::from_fn(&mut generator))
    }

    fn nth(&self, index: usize) -> f64 {
        self.0[index]
    }

    fn nth_mut(&mut self, index: usize) -> &mut f64 {
        &mut self.0[index]
    }
}

/// The exact neighbours from an R*-tree (rstar), the same as
/// [`knn_brute`]'s bit for bit. The tree yields points by increasing
/// distance but orders ties its own way, so every point up to a hair
/// (`1e-12` relative) beyond the `k`-th distance is taken, and the
/// candidates are ranked by `(dist2, index)` with [`dist2`] itself.
pub(super) fn knn_rtree<const D: usize>(points: &[[f64; D]], k: usize) -> (Vec<usize>, Vec<f64>) {
    let n = points.len();
    let tree = RTree::bulk_load(
        points
            .iter()
            .enumerate()
            .map(|(i, p)| GeomWithData::new(Coords(*p), i))
            .collect(),
    );
    let mut idx = vec![usize::MAX; n * k];
    let mut d2 = vec![f64::INFINITY; n * k];
    let mut candidates: Vec<(f64, usize)> = Vec::with_capacity(2 * k);
    for i in 0..n {
        candidates.clear();
        let mut reach = f64::INFINITY;
        for (item, tree_d2) in tree.nearest_neighbor_iter_with_distance_2(&Coords(points[i])) {
            if tree_d2 > reach {
                break;
            }
            let j = item.data;
            if j == i {
                continue;
            }
            candidates.push((dist2(&points[i], &points[j]), j));
            if candidates.len() == k {
                reach = tree_d2 * (1.0 + 1e-12);
            }
        }
        candidates.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (a, &(d, j)) in candidates.iter().take(k).enumerate() {
            idx[i * k + a] = j;
            d2[i * k + a] = d;
        }
    }
    (idx, d2)
}

pub(super) fn check_duplicates<const D: usize>(
    points: &[[f64; D]],
    k: usize,
    neighbours: &[usize],
    dist2: &[f64],
    duplicate_tol: f64,
) -> Result<(), EmbeddingError> {
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    for p in points {
        for c in 0..D {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    let diag = (0..D).map(|c| (hi[c] - lo[c]).powi(2)).sum::<f64>().sqrt();
    if !diag.is_finite() {
        return Err(EmbeddingError::CoordinatesTooLarge);
    }
    let tol = duplicate_tol * diag;
    for i in 0..points.len() {
        let d = dist2[i * k].sqrt();
        if d <= tol {
            let j = neighbours[i * k];
            return Err(EmbeddingError::DuplicatePoints {
                first: i.min(j),
                second: i.max(j),
                distance: d,
                tolerance: tol,
            });
        }
    }
    Ok(())
}

fn uf_find(parent: &mut [usize], mut a: usize) -> usize {
    while parent[a] != a {
        parent[a] = parent[parent[a]];
        a = parent[a];
    }
    a
}

pub(super) fn check_connected(
    n: usize,
    k: usize,
    neighbours: &[usize],
) -> Result<(), EmbeddingError> {
    let mut parent: Vec<usize> = (0..n).collect();
    for i in 0..n {
        for &j in &neighbours[i * k..(i + 1) * k] {
            let (a, b) = (uf_find(&mut parent, i), uf_find(&mut parent, j));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut size = vec![0usize; n];
    for i in 0..n {
        let r = uf_find(&mut parent, i);
        size[r] += 1;
    }
    let sizes: Vec<usize> = size.into_iter().filter(|&s| s > 0).collect();
    if sizes.len() > 1 {
        return Err(EmbeddingError::DisconnectedNeighbourhoodGraph {
            k,
            components: sizes.len(),
            largest: *sizes.iter().max().unwrap_or(&0),
            smallest: *sizes.iter().min().unwrap_or(&0),
        });
    }
    Ok(())
}
