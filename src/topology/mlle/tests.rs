use super::neighbours::{knn_brute, knn_rtree};
use super::*;
use approx::abs_diff_eq;
use faer::{Mat, Side};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

// ----- helpers ---------------------------------------------------------

/// 3D points, reference 2D coordinates (developed / parameter), and a
/// reference triangulation.
type Surface = (Vec<[f64; 3]>, Vec<[f64; 2]>, Vec<[usize; 3]>);

/// `nx × ny` grid of spacing `(hx, hy)` with uniform perturbations of
/// `amp` spacings; index `iy * nx + ix`.
fn perturbed_grid(nx: usize, ny: usize, hx: f64, hy: f64, amp: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        for ix in 0..nx {
            out.push([
                hx * (ix as f64 + rng.random_range(-amp..amp)),
                hy * (iy as f64 + rng.random_range(-amp..amp)),
            ]);
        }
    }
    out
}

/// Two counter-clockwise triangles per cell of an `nx × ny` grid.
fn grid_triangles(nx: usize, ny: usize) -> Vec<[usize; 3]> {
    let mut t = Vec::new();
    for iy in 0..ny - 1 {
        for ix in 0..nx - 1 {
            let a = iy * nx + ix;
            let (b, c, d) = (a + 1, a + nx, a + nx + 1);
            t.push([a, b, d]);
            t.push([a, d, c]);
        }
    }
    t
}

fn signed_area(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
}

/// (number of positive, number of negative triangles, smallest
/// |area| / mean |area|) in the embedding.
fn orientation(tris: &[[usize; 3]], xy: &[[f64; 2]]) -> (usize, usize, f64) {
    let areas: Vec<f64> = tris
        .iter()
        .map(|t| signed_area(xy[t[0]], xy[t[1]], xy[t[2]]))
        .collect();
    let pos = areas.iter().filter(|&&a| a > 0.0).count();
    let neg = areas.iter().filter(|&&a| a < 0.0).count();
    let mean = areas.iter().map(|a| a.abs()).sum::<f64>() / areas.len() as f64;
    let min = areas.iter().map(|a| a.abs()).fold(f64::INFINITY, f64::min);
    (pos, neg, min / mean)
}

/// Asserts that every reference triangle has the same, non-zero
/// orientation in the embedding (no fold); returns min |area|/mean.
fn assert_no_fold(tris: &[[usize; 3]], xy: &[[f64; 2]], what: &str) -> f64 {
    let (pos, neg, min_rel) = orientation(tris, xy);
    assert!(
        (pos == tris.len() || neg == tris.len()) && min_rel > 0.0,
        "{what}: {pos} positive and {neg} negative of {} triangles (fold)",
        tris.len()
    );
    min_rel
}

/// Solves the symmetric positive definite 3×3 system `a x = b`
/// (Cramer's rule; the test systems are well conditioned).
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&a);
    assert!(d > 0.0, "singular normal equations");
    [0, 1, 2].map(|c| {
        let mut m = a;
        for r in 0..3 {
            m[r][c] = b[r];
        }
        det(&m) / d
    })
}

/// Relative residual of the least-squares affine fit `emb ≈ A param + t`
/// (centred coordinates, so the normal equations are well conditioned).
fn affine_residual(param: &[[f64; 2]], emb: &[[f64; 2]]) -> f64 {
    let n = param.len() as f64;
    let pm = [0, 1].map(|c| param.iter().map(|p| p[c]).sum::<f64>() / n);
    let rows: Vec<[f64; 3]> = param
        .iter()
        .map(|p| [p[0] - pm[0], p[1] - pm[1], 1.0])
        .collect();
    let mut ata = [[0.0; 3]; 3];
    for r in &rows {
        for a in 0..3 {
            for b in 0..3 {
                ata[a][b] += r[a] * r[b];
            }
        }
    }
    let (mut res, mut tot) = (0.0, 0.0);
    for c in [0, 1] {
        let mut atb = [0.0; 3];
        for (r, y) in rows.iter().zip(emb) {
            for a in 0..3 {
                atb[a] += r[a] * y[c];
            }
        }
        let beta = solve3(ata, atb);
        let mean = emb.iter().map(|y| y[c]).sum::<f64>() / n;
        for (r, y) in rows.iter().zip(emb) {
            res += (y[c] - (beta[0] * r[0] + beta[1] * r[1] + beta[2])).powi(2);
            tot += (y[c] - mean).powi(2);
        }
    }
    (res / tot).sqrt()
}

/// Residual of the best orthogonal 2×2 map `b ≈ Q a` (least squares,
/// relative): both embeddings agree up to rotation/reflection. The best
/// rotation and the best reflection have closed forms in 2D.
fn orthogonal_residual(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let mut m = [[0.0; 2]; 2]; // Σ b aᵀ
    for (p, q) in a.iter().zip(b) {
        for r in 0..2 {
            for c in 0..2 {
                m[r][c] += q[r] * p[c];
            }
        }
    }
    let rot = (m[1][0] - m[0][1]).atan2(m[0][0] + m[1][1]);
    let refl = (m[1][0] + m[0][1]).atan2(m[0][0] - m[1][1]);
    let (sr, cr) = rot.sin_cos();
    let (sf, cf) = refl.sin_cos();
    let candidates = [[[cr, -sr], [sr, cr]], [[cf, sf], [sf, -cf]]];
    let tot: f64 = b.iter().map(|t| t[0] * t[0] + t[1] * t[1]).sum();
    candidates
        .iter()
        .map(|q| {
            let res: f64 = a
                .iter()
                .zip(b)
                .map(|(p, t)| {
                    (q[0][0] * p[0] + q[0][1] * p[1] - t[0]).powi(2)
                        + (q[1][0] * p[0] + q[1][1] * p[1] - t[1]).powi(2)
                })
                .sum();
            (res / tot).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Edge-length distortion over the reference edges: spread
/// `max(r)/min(r)` of `r = |Δy| / |Δx|` (x: reference coordinates), for
/// the embedding as returned and after the best 2×2 linear map
/// (fitted by least squares on the squared lengths).
fn distortion(tris: &[[usize; 3]], reference: &[[f64; 2]], xy: &[[f64; 2]]) -> (f64, f64) {
    let mut edges = Vec::new();
    for t in tris {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            edges.push((a.min(b), a.max(b)));
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let spread = |r: &[f64]| {
        let mx = r.iter().copied().fold(0.0, f64::max);
        let mn = r.iter().copied().fold(f64::INFINITY, f64::min);
        mx / mn
    };
    let d = |p: [f64; 2], q: [f64; 2]| [q[0] - p[0], q[1] - p[1]];
    let raw: Vec<f64> = edges
        .iter()
        .map(|&(a, b)| {
            let (u, v) = (d(xy[a], xy[b]), d(reference[a], reference[b]));
            (u[0].hypot(u[1])) / (v[0].hypot(v[1]))
        })
        .collect();
    // |Δx|² ≈ Δyᵀ G Δy, G symmetric: 3 unknowns.
    let mut ata = [[0.0; 3]; 3];
    let mut atb = [0.0; 3];
    for &(a, b) in &edges {
        let (u, v) = (d(xy[a], xy[b]), d(reference[a], reference[b]));
        let row = [u[0] * u[0], 2.0 * u[0] * u[1], u[1] * u[1]];
        for r in 0..3 {
            for c in 0..3 {
                ata[r][c] += row[r] * row[c];
            }
            atb[r] += row[r] * (v[0] * v[0] + v[1] * v[1]);
        }
    }
    let g = solve3(ata, atb);
    let fitted: Vec<f64> = edges
        .iter()
        .map(|&(a, b)| {
            let (u, v) = (d(xy[a], xy[b]), d(reference[a], reference[b]));
            let q = g[0] * u[0] * u[0] + 2.0 * g[1] * u[0] * u[1] + g[2] * u[1] * u[1];
            q.max(0.0).sqrt() / (v[0].hypot(v[1]))
        })
        .collect();
    (spread(&raw), spread(&fitted))
}

fn rotate(p: [f64; 3], axis: [f64; 3], angle: f64) -> [f64; 3] {
    let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
    let k = [axis[0] / n, axis[1] / n, axis[2] / n];
    let (s, c) = angle.sin_cos();
    let kxp = [
        k[1] * p[2] - k[2] * p[1],
        k[2] * p[0] - k[0] * p[2],
        k[0] * p[1] - k[1] * p[0],
    ];
    let kdp = k[0] * p[0] + k[1] * p[1] + k[2] * p[2];
    [0, 1, 2].map(|i| p[i] * c + kxp[i] * s + k[i] * kdp * (1.0 - c))
}

fn options(solver: EigenSolver) -> MlleOptions {
    MlleOptions {
        eigen_solver: solver,
        ..MlleOptions::default()
    }
}

/// Half-cylinder of radius 5, axis x: perturbed 12 × 11 grid of
/// (x, arc length) with x in [0, 11], φ in [0, π]: projection covers
/// 0 ≤ X ≤ 11, 0 ≤ Y ≤ 10 (Y = 5 − 5 cos φ, Z = 5 sin φ).
/// Returns (3D points, developed coordinates (x, 5φ), triangles).
fn half_cylinder(nx: usize, ny: usize, seed: u64) -> Surface {
    let r = 5.0;
    let hx = 11.0 / (nx - 1) as f64;
    let hphi = std::f64::consts::PI / (ny - 1) as f64;
    let param = perturbed_grid(nx, ny, hx, hphi, 0.15, seed);
    let pts = param
        .iter()
        .map(|&[x, phi]| [x, r - r * phi.cos(), r * phi.sin()])
        .collect();
    let developed = param.iter().map(|&[x, phi]| [x, r * phi]).collect();
    (pts, developed, grid_triangles(nx, ny))
}

/// As `half_cylinder` but the grid is uniform in the *projected* Y
/// (Y = 0..10, spacing 1, perturbed), so arc-length spacing grows to
/// 3.2 at the two edges.
fn half_cylinder_projected(seed: u64) -> Surface {
    let r = 5.0;
    let (nx, ny) = (12, 11);
    let param = perturbed_grid(nx, ny, 1.0, 1.0, 0.15, seed);
    let mut pts = Vec::new();
    let mut developed = Vec::new();
    for &[x, y] in &param {
        let y = y.clamp(0.0, 10.0);
        let phi = (1.0 - y / r).clamp(-1.0, 1.0).acos();
        pts.push([x, r - r * phi.cos(), r * phi.sin()]);
        developed.push([x, r * phi]);
    }
    (pts, developed, grid_triangles(nx, ny))
}

/// Sphere cap of radius 5 and half-angle 60°: perturbed grid of spacing
/// `h` in azimuthal-equidistant coordinates (|uv| = geodesic distance
/// from the pole), restricted to the cap; triangles = grid triangles
/// with all three vertices kept.
fn sphere_cap(h: f64, seed: u64) -> Surface {
    let r = 5.0;
    let rho_max = r * std::f64::consts::FRAC_PI_3;
    let m = (rho_max / h).ceil() as usize + 1;
    let nx = 2 * m + 1;
    let grid = perturbed_grid(nx, nx, h, h, 0.15, seed);
    let centre = (m as f64) * h;
    let mut index = vec![usize::MAX; nx * nx];
    let mut uv = Vec::new();
    for (i, &[u, v]) in grid.iter().enumerate() {
        let (u, v) = (u - centre, v - centre);
        if u.hypot(v) <= rho_max {
            index[i] = uv.len();
            uv.push([u, v]);
        }
    }
    let tris = grid_triangles(nx, nx)
        .into_iter()
        .filter(|t| t.iter().all(|&a| index[a] != usize::MAX))
        .map(|t| t.map(|a| index[a]))
        .collect();
    let pts = uv
        .iter()
        .map(|&[u, v]| {
            let theta = u.hypot(v) / r;
            let psi = v.atan2(u);
            [
                r * theta.sin() * psi.cos(),
                r * theta.sin() * psi.sin(),
                r * theta.cos(),
            ]
        })
        .collect();
    (pts, uv, tris)
}

/// Dense copy of the alignment matrix built with either local path.
fn phi_dense<const D: usize>(points: &[[f64; D]], k: usize, gram: bool) -> (Mat<f64>, f64) {
    let (nb, _) = k_nearest_neighbours(points, k);
    let blocks = local_blocks(points, k, &nb, &MlleOptions::default(), gram).unwrap();
    let phi = assemble(points.len(), k, &nb, &blocks);
    let m = phi.matrix.to_dense();
    (m, phi.norm_inf)
}

#[test]
fn alignment_matrix_is_symmetric_with_constant_null_vector_and_paths_agree() {
    let (p, _, _) = half_cylinder(12, 11, 7);
    let (fast, norm) = phi_dense(&p, 8, false);
    let (gram, _) = phi_dense(&p, 8, true);
    let n = p.len();
    let amax = |m: Mat<f64>| {
        m.col_iter()
            .flat_map(|c| c.iter().map(|v| v.abs()).collect::<Vec<_>>())
            .fold(0.0, f64::max)
    };
    let asym = amax(&fast - fast.transpose());
    let row_sum = (0..n)
        .map(|i| (0..n).map(|j| fast[(i, j)]).sum::<f64>().abs())
        .fold(0.0, f64::max);
    let diff = amax(&fast - &gram);
    println!(
        "‖Φ‖∞ = {norm:.3}, asymmetry {asym:e}, max |Φ1| {row_sum:e}, fast vs Gram path {diff:e}"
    );
    assert!(asym <= 1e-14 * norm, "Φ not symmetric: {asym:e}");
    assert!(row_sum <= 1e-12 * norm, "Φ 1 != 0: {row_sum:e}");
    assert!(
        diff <= 1e-9 * norm,
        "D×D and k×k local paths disagree: {diff:e}"
    );
    // PSD: smallest eigenvalue >= -rounding.
    let ev = fast.self_adjoint_eigenvalues(Side::Lower).unwrap();
    let min = ev.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(min >= -1e-12 * norm, "Φ not PSD: {min:e}");
}

/// Lawson flips of a valid triangulation of `xy` until every interior
/// edge is locally Delaunay (the Delaunay triangulation of the points,
/// constrained by the boundary of the region); returns its sorted edges.
fn delaunay_by_flips(tris: &[[usize; 3]], xy: &[[f64; 2]]) -> Vec<(usize, usize)> {
    let mut t: Vec<[usize; 3]> = tris
        .iter()
        .map(|&[a, b, c]| {
            if signed_area(xy[a], xy[b], xy[c]) > 0.0 {
                [a, b, c]
            } else {
                [a, c, b]
            }
        })
        .collect();
    let incircle = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]| {
        let m = |p: [f64; 2]| {
            [
                p[0] - d[0],
                p[1] - d[1],
                (p[0] - d[0]).powi(2) + (p[1] - d[1]).powi(2),
            ]
        };
        let (a, b, c) = (m(a), m(b), m(c));
        a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0])
    };
    for _pass in 0..10_000 {
        let mut owner = std::collections::HashMap::new();
        for (ti, tr) in t.iter().enumerate() {
            for e in 0..3 {
                owner
                    .entry((tr[e].min(tr[(e + 1) % 3]), tr[e].max(tr[(e + 1) % 3])))
                    .or_insert_with(Vec::new)
                    .push((ti, e));
            }
        }
        let mut flipped = false;
        for (_, v) in owner.iter() {
            if v.len() != 2 {
                continue;
            }
            let ((t1, e1), (t2, e2)) = (v[0], v[1]);
            let (a, b, c) = (t[t1][e1], t[t1][(e1 + 1) % 3], t[t1][(e1 + 2) % 3]);
            let d = t[t2][(e2 + 2) % 3];
            let scale = [a, b, c, d]
                .iter()
                .map(|&p| xy[p][0].abs() + xy[p][1].abs())
                .fold(0.0, f64::max);
            if incircle(xy[a], xy[b], xy[c], xy[d]) > 1e-12 * scale.powi(4) {
                t[t1] = [a, d, c];
                t[t2] = [d, b, c];
                flipped = true;
                break;
            }
        }
        if !flipped {
            break;
        }
    }
    let mut edges: Vec<(usize, usize)> = t
        .iter()
        .flat_map(|tr| {
            (0..3).map(move |e| (tr[e].min(tr[(e + 1) % 3]), tr[e].max(tr[(e + 1) % 3])))
        })
        .collect();
    edges.sort_unstable();
    edges.dedup();
    edges
}

/// Edges in one sorted list and not in the other.
fn edges_differing(a: &[(usize, usize)], b: &[(usize, usize)]) -> usize {
    let sb: std::collections::HashSet<_> = b.iter().collect();
    a.iter().filter(|e| !sb.contains(e)).count()
}

fn err<const D: usize>(points: &[[f64; D]], k: usize, o: &MlleOptions) -> EmbeddingError {
    mlle(points, k, o).expect_err("bad input must be rejected")
}

// ----- neighbours ------------------------------------------------------

#[test]
fn tree_neighbours_equal_brute_force_including_ties() {
    let mut rng = StdRng::seed_from_u64(11);
    let random: Vec<[f64; 3]> = (0..3000)
        .map(|_| {
            [
                rng.random_range(0.0..10.0),
                rng.random_range(0.0..10.0),
                rng.random_range(0.0..1.0),
            ]
        })
        .collect();
    // Integer lattice: many exactly equal distances, broken by index.
    let lattice: Vec<[f64; 3]> = (0..1000)
        .map(|i| [(i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64])
        .collect();
    for pts in [&random, &lattice] {
        for k in [1, 8, 20] {
            let (bi, bd) = knn_brute(pts, k);
            let (ti, td) = knn_rtree(pts, k);
            assert_eq!(bi, ti, "k = {k}: neighbour indices differ");
            assert_eq!(bd, td, "k = {k}: distances differ");
        }
    }
    // Sorted nearest first, self excluded.
    let (ti, td) = knn_rtree(&lattice, 8);
    for i in 0..lattice.len() {
        assert!(!ti[i * 8..(i + 1) * 8].contains(&i));
        assert!(td[i * 8..(i + 1) * 8].windows(2).all(|w| w[0] <= w[1]));
    }
}

// ----- plane -----------------------------------------------------------

/// A perturbed 15 × 15 grid in z = 0, rotated by 1.1 rad about
/// (0.3, −1, 0.7) and shifted: the embedding is an affine image of the
/// grid coordinates up to the regularisation bias (relative residual
/// 2.6e-4 at reg = 1e-3; 2.7e-10 (dense) and 9.4e-10 (sparse, limited
/// by eigen_tol) at reg = 1e-9: it scales as reg), and no triangle of the
/// grid triangulation flips; dense and sparse agree up to rotation.
#[test]
fn plane_is_embedded_as_an_affine_image() {
    let param = perturbed_grid(15, 15, 1.0, 1.0, 0.2, 3);
    let p3: Vec<[f64; 3]> = param
        .iter()
        .map(|&[u, v]| {
            let r = rotate([u, v, 0.0], [0.3, -1.0, 0.7], 1.1);
            [r[0] + 3.0, r[1] - 7.0, r[2] + 1.0]
        })
        .collect();
    let tris = grid_triangles(15, 15);
    let mut by_solver = Vec::new();
    for solver in [EigenSolver::Dense, EigenSolver::Sparse] {
        let out = mlle_detailed(&p3, 8, &options(solver)).unwrap();
        let res = affine_residual(&param, &out.embedding);
        println!(
            "plane {solver:?}: affine residual {res:e}, eigenvalues {:?}",
            out.eigenvalues
        );
        assert!(
            res < 1e-3,
            "{solver:?}: affine residual {res:e} at reg = 1e-3"
        );
        assert_no_fold(&tris, &out.embedding, "plane");
        let tight = MlleOptions {
            reg: 1e-9,
            ..options(solver)
        };
        let res9 = affine_residual(&param, &mlle(&p3, 8, &tight).unwrap());
        println!("plane {solver:?}: affine residual {res9:e} at reg = 1e-9");
        assert!(
            res9 < 1e-7,
            "{solver:?}: affine residual {res9:e} at reg = 1e-9"
        );
        by_solver.push(out.embedding);
    }
    let diff = orthogonal_residual(&by_solver[0], &by_solver[1]);
    assert!(
        diff < 1e-6,
        "dense and sparse embeddings differ by {diff:e}"
    );
}

/// The input dimension is generic: the same perturbed grid given as 2D
/// points and embedded in ℝ⁵ (D = 2 and D = 5 with k = 8 take the D × D
/// local path, k = 4 < D = 5 the k × k Gram path) is embedded as an
/// affine image (relative residual 2.2e-4, 2.5e-4, 5.0e-4; asserted
/// < 1e-3 at reg = 1e-3) without fold.
#[test]
fn other_input_dimensions_work() {
    let param = perturbed_grid(12, 12, 1.0, 1.0, 0.2, 8);
    let tris = grid_triangles(12, 12);
    let p5: Vec<[f64; 5]> = param
        .iter()
        .map(|&[u, v]| [0.6 * u + 0.8 * v, 2.0, -0.8 * u + 0.6 * v, 1.0, 0.0])
        .collect();
    for (label, y) in [
        (
            "D = 2, k = 8",
            mlle(&param, 8, &MlleOptions::default()).unwrap(),
        ),
        (
            "D = 5, k = 8",
            mlle(&p5, 8, &MlleOptions::default()).unwrap(),
        ),
        (
            "D = 5, k = 4",
            mlle(&p5, 4, &MlleOptions::default()).unwrap(),
        ),
    ] {
        let res = affine_residual(&param, &y);
        println!("{label}: affine residual {res:e}");
        assert!(res < 1e-3, "{label}: affine residual {res:e}");
        assert_no_fold(&tris, &y, label);
    }
}

/// Unit covariance and zero mean of the returned coordinates.
#[test]
fn embedding_has_zero_mean_and_unit_covariance() {
    let (p, _, _) = half_cylinder(12, 11, 4);
    for solver in [EigenSolver::Dense, EigenSolver::Sparse] {
        let y = mlle(&p, 8, &options(solver)).unwrap();
        let n = y.len() as f64;
        let mean = [0, 1].map(|c| y.iter().map(|q| q[c]).sum::<f64>() / n);
        let cov =
            [(0, 0), (0, 1), (1, 1)].map(|(a, b)| y.iter().map(|q| q[a] * q[b]).sum::<f64>() / n);
        assert!(
            abs_diff_eq!(mean[..], [0.0, 0.0][..], epsilon = 1e-9),
            "{solver:?}: mean {mean:?}"
        );
        assert!(
            abs_diff_eq!(cov[..], [1.0, 0.0, 1.0][..], epsilon = 1e-9),
            "{solver:?}: covariance {cov:?}"
        );
    }
}

// ----- curved surfaces ---------------------------------------------------

/// S4's half-cylinder (R = 5, 12 × 11 grid uniform in arc length,
/// perturbed by ±0.15 spacing): no fold with either solver; the
/// embedding is an affine image of the developed coordinates (x, 5φ) to
/// 0.45 %; edge lengths spread by 1.48 (max/min ratio) with unit
/// covariance, 1.04 after the best 2×2 linear map.
#[test]
fn half_cylinder_embeds_without_fold() {
    let (p, developed, tris) = half_cylinder(12, 11, 1);
    let mut by_solver = Vec::new();
    for solver in [EigenSolver::Dense, EigenSolver::Sparse] {
        let out = mlle_detailed(&p, 8, &options(solver)).unwrap();
        let min_rel = assert_no_fold(&tris, &out.embedding, "half-cylinder");
        let affine = affine_residual(&developed, &out.embedding);
        let (raw, fitted) = distortion(&tris, &developed, &out.embedding);
        println!(
            "half-cylinder {solver:?}: min area/mean {min_rel:.3}, affine residual vs developed {affine:.2e}, \
             edge spread {raw:.3} raw, {fitted:.3} after linear fit; λ = {:?}, iterations {}",
            out.eigenvalues, out.iterations
        );
        assert!(affine < 1e-2, "not close to a development: {affine:e}");
        assert!(fitted < 1.1, "edge-length spread after linear fit {fitted}");
        assert!(min_rel > 0.3, "a triangle nearly collapsed: {min_rel}");
        by_solver.push(out.embedding);
    }
    let diff = orthogonal_residual(&by_solver[0], &by_solver[1]);
    assert!(
        diff < 1e-6,
        "dense and sparse embeddings differ by {diff:e}"
    );
}

/// The half-cylinder with the grid uniform in the *projected* Y (arc
/// spacing 1.0 in the middle, 3.2 at the edges): no fold either.
#[test]
fn half_cylinder_with_projected_grid_embeds_without_fold() {
    let (p, developed, tris) = half_cylinder_projected(1);
    let out = mlle_detailed(&p, 8, &MlleOptions::default()).unwrap();
    let min_rel = assert_no_fold(&tris, &out.embedding, "projected half-cylinder");
    let affine = affine_residual(&developed, &out.embedding);
    let (raw, fitted) = distortion(&tris, &developed, &out.embedding);
    println!(
        "projected half-cylinder: min area/mean {min_rel:.3}, affine {affine:.2e}, edge spread {raw:.3} raw, {fitted:.3} fitted"
    );
    assert!(affine < 2e-2, "not close to a development: {affine:e}");
    assert!(min_rel > 0.2);
}

/// Sphere cap (R = 5, half-angle 60°, 345 points of a perturbed grid in
/// azimuthal-equidistant coordinates): no fold; edge lengths spread by
/// about 1.2 (a cap is not developable, so some distortion is intrinsic).
#[test]
fn sphere_cap_embeds_without_fold() {
    let (p, uv, tris) = sphere_cap(0.5, 2);
    assert_eq!(p.len(), 345);
    for solver in [EigenSolver::Dense, EigenSolver::Sparse] {
        let out = mlle_detailed(&p, 8, &options(solver)).unwrap();
        let min_rel = assert_no_fold(&tris, &out.embedding, "sphere cap");
        let (raw, fitted) = distortion(&tris, &uv, &out.embedding);
        println!(
            "sphere cap {solver:?}: min area/mean {min_rel:.3}, edge spread {raw:.3} raw, {fitted:.3} fitted; λ = {:?}",
            out.eigenvalues
        );
        assert!(
            raw < 1.4 && fitted < 1.4,
            "edge-length spread {raw} / {fitted}"
        );
    }
}

/// 5000 points (100 × 50 half-cylinder): the default solver is the
/// sparse one, it converges to the tolerance, and nothing folds.
#[test]
fn large_half_cylinder_uses_sparse_solver_without_fold() {
    let (p, developed, tris) = half_cylinder(100, 50, 9);
    let out = mlle_detailed(&p, 8, &MlleOptions::default()).unwrap();
    assert_eq!(out.solver, SolverUsed::Sparse);
    assert!(out.relative_residual <= 1e-10);
    assert_no_fold(&tris, &out.embedding, "large half-cylinder");
    let affine = affine_residual(&developed, &out.embedding);
    println!(
        "5000-point half-cylinder: {} iterations, affine {affine:.2e}, timings {:?}",
        out.iterations, out.timings
    );
    assert!(affine < 1e-2);
}

/// The neighbour-distance normalisation makes the half-cylinder's
/// embedding nearly isometric, and its Delaunay triangulation (Lawson
/// flips) then differs from that of the developed coordinates in fewer
/// edges than with unit covariance.
#[test]
fn neighbour_distance_normalisation_restores_the_metric() {
    for (label, (p, developed, tris)) in [
        ("arc-uniform", half_cylinder(12, 11, 1)),
        ("projected", half_cylinder_projected(1)),
    ] {
        let unit = mlle_detailed(&p, 8, &MlleOptions::default()).unwrap();
        let o = MlleOptions {
            normalisation: Normalisation::NeighbourDistances,
            ..MlleOptions::default()
        };
        let fitted = mlle(&p, 8, &o).unwrap();
        assert_no_fold(&tris, &fitted, "normalised");
        let dev = delaunay_by_flips(&tris, &developed);
        let d_unit = edges_differing(&dev, &delaunay_by_flips(&tris, &unit.embedding));
        let d_fit = edges_differing(&dev, &delaunay_by_flips(&tris, &fitted));
        // Lengths: |Δy| / |Δx| over the neighbour pairs.
        let ratio = |y: &[[f64; 2]]| {
            let r: Vec<f64> = (0..p.len())
                .flat_map(|i| {
                    unit.neighbours[i * 8..(i + 1) * 8]
                        .iter()
                        .map(move |&j| (i, j))
                })
                .map(|(i, j)| {
                    (y[i][0] - y[j][0]).hypot(y[i][1] - y[j][1]) / dist2(&p[i], &p[j]).sqrt()
                })
                .collect();
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            (
                mean,
                (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / r.len() as f64).sqrt() / mean,
            )
        };
        let (m_unit, cv_unit) = ratio(&unit.embedding);
        let (m_fit, cv_fit) = ratio(&fitted);
        println!(
            "{label}: Delaunay edges differing from the developed surface's: {d_unit} of {} (unit covariance), {d_fit} (normalised); \
             |Δy|/|Δx| mean {m_unit:.3} cv {cv_unit:.3} -> mean {m_fit:.3} cv {cv_fit:.3}",
            dev.len()
        );
        assert!(
            abs_diff_eq!(m_fit, 1.0, epsilon = 0.05),
            "normalised lengths off by {m_fit}"
        );
        assert!(
            cv_fit < cv_unit,
            "normalisation did not reduce the length spread"
        );
        assert!(d_fit <= d_unit);
    }
}

/// Timing of the D×D and k×k local paths (`--ignored --nocapture`).
#[test]
#[ignore]
fn local_path_timing() {
    let (p, _, _) = half_cylinder(100, 100, 1);
    let (nb, _) = k_nearest_neighbours(&p, 8);
    for gram in [false, true, false, true] {
        let t = Instant::now();
        std::hint::black_box(local_blocks(&p, 8, &nb, &MlleOptions::default(), gram).unwrap());
        println!(
            "gram = {gram}: {:.1} ms for 10^4 points",
            t.elapsed().as_secs_f64() * 1e3
        );
    }
}

/// Timing of brute force vs the R*-tree (run with `--ignored --nocapture`).
#[test]
#[ignore]
fn knn_crossover_timing() {
    for n in [32usize, 64, 128, 256, 512, 1024, 2048] {
        let side = (n as f64).sqrt().ceil() as usize;
        let (p, _, _) = half_cylinder(side, side, 1);
        let p = &p[..n];
        let reps = 20;
        let t = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(knn_brute(p, 8));
        }
        let brute = t.elapsed().as_secs_f64() / reps as f64 * 1e3;
        let t = Instant::now();
        for _ in 0..reps {
            std::hint::black_box(knn_rtree(p, 8));
        }
        let tree = t.elapsed().as_secs_f64() / reps as f64 * 1e3;
        println!("| {n} | {brute:.4} | {tree:.4} |");
    }
}

/// Writes test surfaces and their embeddings to /tmp for a comparison
/// with scikit-learn (`--ignored`).
#[test]
#[ignore]
fn dump_for_sklearn() {
    use std::io::Write;
    let cases = [
        ("cylinder", half_cylinder(12, 11, 1).0),
        ("projected", half_cylinder_projected(1).0),
        ("cap", sphere_cap(0.5, 2).0),
    ];
    for (name, p) in cases {
        let out = mlle_detailed(&p, 8, &options(EigenSolver::Dense)).unwrap();
        let mut f = std::fs::File::create(format!("/tmp/mlle_{name}.csv")).unwrap();
        writeln!(
            f,
            "# eigenvalues {:e} {:e}",
            out.eigenvalues[0], out.eigenvalues[1]
        )
        .unwrap();
        for (q, y) in p.iter().zip(&out.embedding) {
            writeln!(f, "{:e},{:e},{:e},{:e},{:e}", q[0], q[1], q[2], y[0], y[1]).unwrap();
        }
    }
}

/// The sum of the two eigenvalues agrees with scikit-learn 1.9.1
/// (`locally_linear_embedding(method="modified", eigen_solver="dense")`
/// on the points written by `dump_for_sklearn`; the embeddings agree up
/// to an orthogonal map with relative residuals 2e-11, 5e-10, 2e-12).
/// The points come from rand 0.9's `StdRng` stream.
#[test]
fn matches_scikit_learn_reference() {
    let cases = [
        ("cylinder", half_cylinder(12, 11, 1).0, 2.316391341031e-05),
        (
            "projected",
            half_cylinder_projected(1).0,
            1.519714385268e-05,
        ),
        ("cap", sphere_cap(0.5, 2).0, 2.123547457688e-04),
    ];
    for (name, p, reference) in cases {
        for solver in [EigenSolver::Dense, EigenSolver::Sparse] {
            let out = mlle_detailed(&p, 8, &options(solver)).unwrap();
            let sum = out.eigenvalues[0] + out.eigenvalues[1];
            let rel = (sum - reference).abs() / reference;
            assert!(
                rel < 1e-7,
                "{name} {solver:?}: Σλ = {sum:e}, scikit-learn {reference:e} (rel {rel:e})"
            );
        }
    }
}

#[test]
fn output_is_deterministic() {
    let (p, _, _) = sphere_cap(0.5, 5);
    let a = mlle(&p, 8, &MlleOptions::default()).unwrap();
    let b = mlle(&p, 8, &MlleOptions::default()).unwrap();
    assert_eq!(a, b);
}

// ----- errors ------------------------------------------------------------

#[test]
fn too_few_points_and_bad_k_are_rejected() {
    let (p, _, _) = half_cylinder(3, 3, 1); // 9 points
    let o = MlleOptions::default();
    assert!(mlle(&p, 8, &o).is_ok(), "n = k + 1 is enough");
    let e = err(&p[..8], 8, &o);
    assert_eq!(
        e,
        EmbeddingError::TooFewPoints {
            k: 8,
            needed: 9,
            got: 8
        }
    );
    assert!(
        e.to_string().contains("at least k + 1 = 9 points, got 8"),
        "{e}"
    );
    assert!(matches!(
        err(&p, 9, &o),
        EmbeddingError::TooFewPoints { .. }
    ));
    assert!(matches!(
        err::<3>(&[], 8, &o),
        EmbeddingError::TooFewPoints { got: 0, .. }
    ));
    for k in [0, 1, 2] {
        let e = err(&p, k, &o);
        assert_eq!(
            e,
            EmbeddingError::InvalidNeighbourCount { k, min: 3, dim: 2 }
        );
        assert!(e.to_string().contains("needs k >= 3"), "{e}");
    }
    let line: Vec<[f64; 1]> = (0..20).map(|i| [i as f64]).collect();
    assert!(matches!(
        err(&line, 8, &o),
        EmbeddingError::InputDimensionTooSmall {
            input: 1,
            output: 2
        }
    ));
}

#[test]
fn non_finite_coordinates_are_rejected() {
    let (mut p, _, _) = half_cylinder(12, 11, 1);
    p[17][1] = f64::NAN;
    let e = err(&p, 8, &MlleOptions::default());
    assert!(
        matches!(
            e,
            EmbeddingError::NonFiniteCoordinate {
                index: 17,
                axis: 1,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("point 17 is not finite"), "{e}");
    p[17][1] = 0.0;
    p[3][2] = f64::NEG_INFINITY;
    assert!(matches!(
        err(&p, 8, &MlleOptions::default()),
        EmbeddingError::NonFiniteCoordinate {
            index: 3,
            axis: 2,
            ..
        }
    ));
    // Finite but overflowing squared distances.
    p[3][2] = 0.0;
    let huge: Vec<[f64; 3]> = p.iter().map(|q| q.map(|c| c * 1e200)).collect();
    assert_eq!(
        err(&huge, 8, &MlleOptions::default()),
        EmbeddingError::CoordinatesTooLarge
    );
}

#[test]
fn duplicate_points_are_rejected() {
    let (mut p, _, _) = half_cylinder(12, 11, 1);
    p[40] = p[100];
    let e = err(&p, 8, &MlleOptions::default());
    assert!(
        matches!(
            e,
            EmbeddingError::DuplicatePoints {
                first: 40,
                second: 100,
                ..
            }
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("points 40 and 100 coincide"), "{e}");
    // Also on the R*-tree path (n > 64) and with a near-duplicate.
    let (mut q, _, _) = half_cylinder(30, 20, 2);
    q[5] = [q[500][0] + 1e-14, q[500][1], q[500][2]];
    assert!(matches!(
        err(&q, 8, &MlleOptions::default()),
        EmbeddingError::DuplicatePoints {
            first: 5,
            second: 500,
            ..
        }
    ));
}

#[test]
fn disconnected_clusters_are_rejected() {
    // Two perturbed 8 × 8 patches 100 apart.
    let (a, _, _) = half_cylinder(8, 8, 1);
    let mut p = a.clone();
    p.extend(a.iter().map(|q| [q[0] + 100.0, q[1], q[2]]));
    let e = err(&p, 8, &MlleOptions::default());
    assert_eq!(
        e,
        EmbeddingError::DisconnectedNeighbourhoodGraph {
            k: 8,
            components: 2,
            largest: 64,
            smallest: 64
        }
    );
    assert!(e.to_string().contains("disconnected: 2 components"), "{e}");
    // A small far-away blob of 9 points (its own 8-NN graph).
    let mut q = half_cylinder(12, 11, 3).0;
    q.extend((0..9).map(|i| {
        [
            50.0 + (i % 3) as f64 * 0.1,
            50.0 + (i / 3) as f64 * 0.1,
            0.0,
        ]
    }));
    assert!(matches!(
        err(&q, 8, &MlleOptions::default()),
        EmbeddingError::DisconnectedNeighbourhoodGraph {
            components: 2,
            smallest: 9,
            ..
        }
    ));
}

#[test]
fn invalid_options_are_rejected() {
    let (p, _, _) = half_cylinder(12, 11, 1);
    for o in [
        MlleOptions {
            reg: 0.0,
            ..MlleOptions::default()
        },
        MlleOptions {
            reg: f64::NAN,
            ..MlleOptions::default()
        },
        MlleOptions {
            eigen_tol: -1.0,
            ..MlleOptions::default()
        },
        MlleOptions {
            max_iter: 0,
            ..MlleOptions::default()
        },
        MlleOptions {
            duplicate_tol: f64::INFINITY,
            ..MlleOptions::default()
        },
        MlleOptions {
            modified_tol: -1.0,
            ..MlleOptions::default()
        },
    ] {
        assert!(
            matches!(err(&p, 8, &o), EmbeddingError::InvalidOption { .. }),
            "{o:?}"
        );
    }
    // The sparse solver needs more points than its block of 8 vectors.
    assert!(matches!(
        err(&p[..8], 3, &options(EigenSolver::Sparse)),
        EmbeddingError::InvalidOption {
            name: "eigen_solver",
            ..
        }
    ));
    assert!(mlle(&p[..9], 3, &options(EigenSolver::Sparse)).is_ok());
}

#[test]
fn eigen_solver_failure_is_reported() {
    let (p, _, _) = half_cylinder(12, 11, 1);
    let o = MlleOptions {
        max_iter: 1,
        eigen_tol: 1e-300,
        ..options(EigenSolver::Sparse)
    };
    let e = err(&p, 8, &o);
    assert!(
        matches!(
            e,
            EmbeddingError::EigenSolverFailed {
                solver: "sparse",
                ..
            }
        ),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("1 subspace iterations reached"),
        "{e}"
    );
}
