//! The exact `k` nearest neighbours of every point (step 1 of the module
//! doc: brute force for small sets, a median-split k-d tree otherwise, ties
//! broken by index), and the checks on them: coincident points and a
//! disconnected neighbourhood graph are errors, not degenerate embeddings.

use super::EmbeddingError;

/// Up to this many points the neighbours are found by brute force, above it
/// by a k-d tree (measured crossover: equal at 64 points, 0.05 ms; the tree
/// is 1.5× faster at 128, 9× at 2048).
const BRUTE_FORCE_MAX_POINTS: usize = 64;

/// Largest leaf of the k-d tree.
const KD_LEAF_SIZE: usize = 12;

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
        knn_kdtree(points, k)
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

#[derive(Clone, Copy)]
struct KdNode {
    start: usize,
    end: usize,
    /// Split axis, or `usize::MAX` for a leaf.
    axis: usize,
    split: f64,
    left: usize,
    right: usize,
}

struct KdTree {
    perm: Vec<usize>,
    nodes: Vec<KdNode>,
}

impl KdTree {
    fn new<const D: usize>(points: &[[f64; D]]) -> Self {
        let mut tree = KdTree {
            perm: (0..points.len()).collect(),
            nodes: Vec::new(),
        };
        tree.build(points, 0, points.len());
        tree
    }

    fn build<const D: usize>(&mut self, points: &[[f64; D]], start: usize, end: usize) -> usize {
        let id = self.nodes.len();
        self.nodes.push(KdNode {
            start,
            end,
            axis: usize::MAX,
            split: 0.0,
            left: 0,
            right: 0,
        });
        if end - start <= KD_LEAF_SIZE {
            return id;
        }
        let mut lo = [f64::INFINITY; D];
        let mut hi = [f64::NEG_INFINITY; D];
        for &p in &self.perm[start..end] {
            for c in 0..D {
                lo[c] = lo[c].min(points[p][c]);
                hi[c] = hi[c].max(points[p][c]);
            }
        }
        let axis = (0..D)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap_or(0);
        if hi[axis] <= lo[axis] {
            return id; // all points coincide: keep as a (large) leaf
        }
        let mid = start + (end - start) / 2;
        self.perm[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
            points[a][axis].total_cmp(&points[b][axis])
        });
        let split = points[self.perm[mid]][axis];
        let left = self.build(points, start, mid);
        let right = self.build(points, mid, end);
        self.nodes[id] = KdNode {
            start,
            end,
            axis,
            split,
            left,
            right,
        };
        id
    }

    fn search<const D: usize>(
        &self,
        points: &[[f64; D]],
        node: usize,
        q: &[f64; D],
        skip: usize,
        best_d: &mut [f64],
        best_i: &mut [usize],
    ) {
        let nd = self.nodes[node];
        if nd.axis == usize::MAX {
            for &j in &self.perm[nd.start..nd.end] {
                if j != skip {
                    push_candidate(best_d, best_i, dist2(q, &points[j]), j);
                }
            }
            return;
        }
        // Left holds coordinates <= split, right >= split.
        let diff = q[nd.axis] - nd.split;
        let (first, second) = if diff < 0.0 {
            (nd.left, nd.right)
        } else {
            (nd.right, nd.left)
        };
        self.search(points, first, q, skip, best_d, best_i);
        if diff * diff <= best_d[best_d.len() - 1] {
            self.search(points, second, q, skip, best_d, best_i);
        }
    }
}

pub(super) fn knn_kdtree<const D: usize>(points: &[[f64; D]], k: usize) -> (Vec<usize>, Vec<f64>) {
    let n = points.len();
    let tree = KdTree::new(points);
    let mut idx = vec![usize::MAX; n * k];
    let mut d2 = vec![f64::INFINITY; n * k];
    // Query in tree order: consecutive queries touch the same leaves.
    for &i in &tree.perm {
        let bi = &mut idx[i * k..(i + 1) * k];
        let bd = &mut d2[i * k..(i + 1) * k];
        tree.search(points, 0, &points[i], i, bd, bi);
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
