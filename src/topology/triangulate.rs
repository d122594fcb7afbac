//! Input checks and the Delaunay triangulation: `spade` → canonical
//! triangles. Nothing of `spade` leaves this file.

use super::TopologyError;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

/// A triangulation vertex carrying the caller's index, so that ids survive
/// spade's reordering during bulk loading.
struct Node {
    position: Point2<f64>,
    id: u32,
}

impl HasPosition for Node {
    type Scalar = f64;

    fn position(&self) -> Point2<f64> {
        self.position
    }
}

/// The most points a topology takes: `2^31 − 1`, so that triangle ids
/// (fewer than `2n`) fit in `u32` below [`super::NO_TRIANGLE`].
const MAX_POINTS: usize = (1 << 31) - 1;

/// The checks of [`check_points`] but coincidence: count, finiteness, the
/// range spade's exact predicates accept. O(n).
pub(super) fn check_range(points: &[[f64; 2]]) -> Result<(), TopologyError> {
    let count = points.len();
    if count < 3 {
        return Err(TopologyError::TooFewPoints { count });
    }
    // Triangle ids are u32 with u32::MAX reserved for NO_TRIANGLE, and a
    // triangulation of n points has fewer than 2n triangles.
    if count > MAX_POINTS {
        return Err(TopologyError::TooManyPoints { count });
    }
    for (index, p) in points.iter().enumerate() {
        for &value in p {
            if !value.is_finite() {
                return Err(TopologyError::NonFinite { index });
            }
            let a = value.abs();
            if a > spade::MAX_ALLOWED_VALUE || (a < spade::MIN_ALLOWED_VALUE && a != 0.0) {
                return Err(TopologyError::OutOfRange { index, value });
            }
        }
    }
    Ok(())
}

/// Checks the points: count, finiteness, the range spade's exact
/// predicates accept, no two coincident.
pub(super) fn check_points(points: &[[f64; 2]]) -> Result<(), TopologyError> {
    check_range(points)?;
    // Coincident points: sort by position (+0.0 maps -0.0 to 0.0, the same
    // position), then compare neighbours. O(n log n).
    let mut keyed: Vec<([f64; 2], usize)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| ([p[0] + 0.0, p[1] + 0.0], i))
        .collect();
    keyed.sort_unstable_by(|(a, i), (b, j)| {
        a[0].total_cmp(&b[0])
            .then(a[1].total_cmp(&b[1]))
            .then(i.cmp(j))
    });
    for w in keyed.windows(2) {
        if let [(a, i), (b, j)] = *w
            && a == b
        {
            return Err(TopologyError::Coincident {
                first: i.min(j),
                second: i.max(j),
            });
        }
    }
    Ok(())
}

/// Rotates a counter-clockwise triangle so that its smallest node comes
/// first (orientation kept).
pub(super) fn canonical(t: [u32; 3]) -> [u32; 3] {
    let [a, b, c] = t;
    if a <= b && a <= c {
        [a, b, c]
    } else if b <= a && b <= c {
        [b, c, a]
    } else {
        [c, a, b]
    }
}

/// The Delaunay triangles of `points`, counter-clockwise, canonical, sorted.
pub(super) fn delaunay_triangles(points: &[[f64; 2]]) -> Result<Vec<[u32; 3]>, TopologyError> {
    check_points(points)?;
    let nodes: Vec<Node> = (0u32..)
        .zip(points)
        .map(|(id, p)| Node {
            position: Point2::new(p[0], p[1]),
            id,
        })
        .collect();
    // Plain bulk loading (O(n log n)); it reorders vertices, hence the id
    // carried in `Node`. Coincident points were rejected above, so no
    // vertex is merged.
    let dt: DelaunayTriangulation<Node> = DelaunayTriangulation::bulk_load(nodes)
        .map_err(|e| TopologyError::Internal(format!("spade rejected the points: {e}")))?;
    if dt.num_vertices() != points.len() {
        return Err(TopologyError::Internal(format!(
            "spade kept {} of {} distinct points",
            dt.num_vertices(),
            points.len()
        )));
    }
    if dt.num_inner_faces() == 0 {
        return Err(TopologyError::Collinear {
            count: points.len(),
        });
    }
    let mut triangles: Vec<[u32; 3]> = dt
        .inner_faces()
        .map(|f| {
            // spade returns a face's vertices counter-clockwise.
            let [a, b, c] = f.vertices();
            canonical([a.data().id, b.data().id, c.data().id])
        })
        .collect();
    triangles.sort_unstable();
    Ok(triangles)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_keeps_the_cyclic_order() {
        assert_eq!(canonical([4, 1, 7]), [1, 7, 4]);
        assert_eq!(canonical([7, 4, 1]), [1, 7, 4]);
        assert_eq!(canonical([1, 7, 4]), [1, 7, 4]);
    }

    #[test]
    fn ids_survive_bulk_loading() {
        // Points far from sorted order; triangle ids must refer to them.
        let pts = [
            [5.0, 5.0],
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
            [0.0, 10.0],
        ];
        let t = delaunay_triangles(&pts).unwrap();
        assert_eq!(t, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1]]);
    }

    #[test]
    fn negative_zero_is_the_same_position() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [-0.0, 0.0]];
        assert_eq!(
            check_points(&pts),
            Err(TopologyError::Coincident {
                first: 0,
                second: 2
            })
        );
    }
}
