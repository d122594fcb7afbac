//! The plane a tissue is triangulated in: its nodes themselves in the
//! plane; on a surface in space, their coordinates in their plane when they
//! lie in one, else their 2D embedding (MLLE), oriented like the last one.

use super::spec::{TissueError, TissueSpec};
use crate::topology::mlle::{self, MlleOptions};

/// The points a tissue's topology is computed from: the nodes themselves
/// in the plane; on a surface in space their 2D embedding (MLLE with
/// `spec.embedding_neighbours` neighbours; coordinates in their plane when
/// they all lie in one), oriented like `previous` if
/// given (an embedding is defined up to a reflection; a mirrored one would
/// turn every triangle).
pub(crate) fn planar_points<const D: usize>(
    points: &[[f64; D]],
    spec: &TissueSpec,
    previous: Option<&[[f64; 2]]>,
) -> Result<Vec<[f64; 2]>, TissueError> {
    match D {
        2 => Ok(points.iter().map(|p| [p[0], p[1]]).collect()),
        3 => {
            let mut planar = match plane_coordinates(points) {
                Some(p) => p,
                None => {
                    let options = MlleOptions {
                        normalisation: spec.embedding_normalisation,
                        ..MlleOptions::default()
                    };
                    embedding(points, spec.embedding_neighbours, &options)?
                }
            };
            if let Some(old) = previous.filter(|o| o.len() == planar.len()) {
                // the sign of the 2×2 cross-covariance's determinant: a
                // reflection between the embeddings when negative
                let (mut c, n) = ([[0.0f64; 2]; 2], planar.len() as f64);
                let mean = |v: &[[f64; 2]]| {
                    v.iter()
                        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n])
                };
                let (mo, mp) = (mean(old), mean(&planar));
                for (o, p) in old.iter().zip(&planar) {
                    for (i, ci) in c.iter_mut().enumerate() {
                        for (j, cij) in ci.iter_mut().enumerate() {
                            *cij += (o[i] - mo[i]) * (p[j] - mp[j]);
                        }
                    }
                }
                if c[0][0] * c[1][1] - c[0][1] * c[1][0] < 0.0 {
                    planar.iter_mut().for_each(|p| p[1] = -p[1]);
                }
            }
            Ok(planar)
        }
        _ => Err(TissueError::Parameter {
            name: "dimension",
            value: D as f64,
            why: "a tissue lies in the plane (2) or on a surface in space (3)",
        }),
    }
}

/// The MLLE embedding of `points` with `k` neighbours, or — where the
/// `k`-nearest-neighbour graph falls apart — with the fewest more that
/// connect it (`k + 2`, `k + 4`, … at most [`MAX_EXTRA_NEIGHBOURS`]
/// more). A sheet stretched far along one direction has its nearest
/// neighbours along the other: `s4-keep` with seed 4 after step 99
/// (`u_x = 19.8`, 2.8 × its length; Newton limited to 50 iterations), its
/// 8-nearest-neighbour graph splits into 68 and 64 nodes, and 14
/// neighbours connect it. A connected graph is embedded with `k` itself,
/// as before.
fn embedding<const D: usize>(
    points: &[[f64; D]],
    k: usize,
    options: &MlleOptions,
) -> Result<Vec<[f64; 2]>, mlle::EmbeddingError> {
    let mut with = k;
    loop {
        match mlle::mlle(points, with, options) {
            Err(mlle::EmbeddingError::DisconnectedNeighbourhoodGraph { .. })
                if with + 2 <= k + MAX_EXTRA_NEIGHBOURS && with + 2 < points.len() =>
            {
                with += 2
            }
            // the first error is the one to report
            Err(_) if with > k => return mlle::mlle(points, k, options),
            result => return result,
        }
    }
}

/// The most neighbours [`embedding`] adds to connect the graph.
const MAX_EXTRA_NEIGHBOURS: usize = 8;

/// Points in space that lie in one plane (to `1e-12` of their extent) in
/// orthonormal coordinates of that plane: the exact isometric embedding,
/// whose Delaunay triangulation is the planar one (MLLE's is only nearly
/// a similarity, which can flip a nearly cocircular quad). `None` for
/// points off a plane.
fn plane_coordinates<const D: usize>(points: &[[f64; D]]) -> Option<Vec<[f64; 2]>> {
    use monolayer_elements::nalgebra::{Matrix3, Vector3};
    if D != 3 || points.len() < 3 {
        return None;
    }
    let v = |p: &[f64; D]| Vector3::new(p[0], p[1], p[2]);
    let n = points.len() as f64;
    let centre = points.iter().fold(Vector3::zeros(), |a, p| a + v(p)) / n;
    let mut covariance = Matrix3::zeros();
    for p in points {
        let d = v(p) - centre;
        covariance += d * d.transpose();
    }
    let eigen = covariance.symmetric_eigen();
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let axis = |k: usize| eigen.eigenvectors.column(order[k]).into_owned();
    let (e1, e2, normal) = (axis(0), axis(1), axis(2));
    let extent = points
        .iter()
        .map(|p| (v(p) - centre).norm())
        .fold(0.0, f64::max);
    let off = points
        .iter()
        .map(|p| (v(p) - centre).dot(&normal).abs())
        .fold(0.0, f64::max);
    (extent > 0.0 && off <= 1e-12 * extent).then(|| {
        points
            .iter()
            .map(|p| {
                let d = v(p) - centre;
                [d.dot(&e1), d.dot(&e2)]
            })
            .collect()
    })
}
