use super::predicates::{in_sphere, orient};
use super::*;
use approx::{assert_abs_diff_eq, assert_relative_eq};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// An `nx × ny × nz` lattice of unit spacing, each node moved uniformly in
/// `[-amp, amp]³` (node `i + nx (j + ny k)` at about `(i, j, k)`).
pub(super) fn lattice(nx: usize, ny: usize, nz: usize, amp: f64, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut pts = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let mut d = [0.0; 3];
                if amp > 0.0 {
                    for x in &mut d {
                        *x = rng.random_range(-amp..amp);
                    }
                }
                pts.push([i as f64 + d[0], j as f64 + d[1], k as f64 + d[2]]);
            }
        }
    }
    pts
}

/// `n` points uniform in the unit cube.
pub(super) fn random_points(n: usize, seed: u64) -> Vec<[f64; 3]> {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| [rng.random(), rng.random(), rng.random()])
        .collect()
}

fn volume(points: &[[f64; 3]], t: &[u32; 4]) -> f64 {
    let p = |i: usize| points[t[i] as usize];
    let (a, b, c, d) = (p(0), p(1), p(2), p(3));
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0]))
        / 6.0
}

/// Independent evidence that `tets` cover the convex hull of `points`
/// exactly once, every point a vertex: every boundary triangle has all
/// points on its inner side or in its plane (so the boundary lies on the
/// hull), and random points strictly inside one tetrahedron lie strictly
/// inside no other (the covering degree is 1). `O(H n)`: tests only.
fn assert_covers_hull_once(points: &[[f64; 3]], tets: &[[u32; 4]]) {
    let mut used = vec![false; points.len()];
    for &v in tets.iter().flatten() {
        used[v as usize] = true;
    }
    assert!(used.iter().all(|&u| u), "a point is not a vertex");
    let adj = super::check::adjacency(tets).expect("adjacency");
    let p = |v: u32| &points[v as usize];
    for (t, tet) in tets.iter().enumerate() {
        for k in 0..4 {
            if adj.neighbours[t][k] != NO_TET {
                continue;
            }
            let [a, b, c] = super::check::outward_face(tet, k);
            for (i, x) in points.iter().enumerate() {
                assert!(
                    orient(p(a), p(b), p(c), x) <= 0.0,
                    "point {i} beyond boundary triangle {:?}",
                    [a, b, c]
                );
            }
        }
    }
    let mut rng = StdRng::seed_from_u64(99);
    for _ in 0..20 {
        let t = rng.random_range(0..tets.len());
        let w: [f64; 4] = std::array::from_fn(|_| 0.1 + rng.random::<f64>());
        let s: f64 = w.iter().sum();
        let mut x = [0.0; 3];
        for (i, &v) in tets[t].iter().enumerate() {
            for d in 0..3 {
                x[d] += w[i] / s * points[v as usize][d];
            }
        }
        let strictly_in = |tet: &[u32; 4]| {
            (0..4).all(|k| {
                let mut q = [p(tet[0]), p(tet[1]), p(tet[2]), p(tet[3])];
                q[k] = &x;
                orient(q[0], q[1], q[2], q[3]) > 0.0
            })
        };
        if !strictly_in(&tets[t]) {
            continue; // rounding put it on a face: try another
        }
        let count = tets.iter().filter(|tet| strictly_in(tet)).count();
        assert_eq!(
            count, 1,
            "a point inside tetrahedron {t} is covered {count} times"
        );
    }
}

/// The global empty-sphere property by brute force: no point strictly
/// inside any circumsphere. `O(T n)`: small inputs only.
fn assert_globally_delaunay(points: &[[f64; 3]], tets: &[[u32; 4]]) {
    let p = |v: u32| &points[v as usize];
    for tet in tets {
        let [a, b, c, d] = *tet;
        for (i, x) in points.iter().enumerate() {
            assert!(
                in_sphere(p(a), p(b), p(c), p(d), x) <= 0.0,
                "point {i} strictly inside the circumsphere of {tet:?}"
            );
        }
    }
}

fn assert_canonical(tets: &[[u32; 4]]) {
    for t in tets {
        assert!(
            t[0] < t[1] && t[0] < t[2] && t[0] < t[3] && t[1] < t[2] && t[1] < t[3],
            "{t:?}"
        );
    }
    assert!(tets.windows(2).all(|w| w[0] < w[1]), "not sorted");
}

// ---------------------------------------------------------------- predicates

#[test]
fn sign_conventions_of_the_predicates() {
    let (a, b, c, d) = (
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    );
    // right-handed: positive signed volume, robust's orient3d negative
    assert!(orient(&a, &b, &c, &d) > 0.0);
    let co = |p: [f64; 3]| robust::Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    };
    assert!(robust::orient3d(co(a), co(b), co(c), co(d)) < 0.0);
    assert!(orient(&b, &a, &c, &d) < 0.0);
    assert_eq!(orient(&a, &b, &c, &[1.0, 1.0, 0.0]), 0.0);
    // in-sphere for a positive tetrahedron
    assert!(in_sphere(&a, &b, &c, &d, &[0.2, 0.2, 0.2]) > 0.0);
    assert!(in_sphere(&a, &b, &c, &d, &[2.0, 2.0, 2.0]) < 0.0);
    assert_eq!(in_sphere(&a, &b, &c, &d, &[1.0, 1.0, 1.0]), 0.0); // cube corner: cospherical
    assert!(super::predicates::collinear(
        &a,
        &[1.0, 1.0, 1.0],
        &[3.0, 3.0, 3.0]
    ));
    assert!(!super::predicates::collinear(&a, &b, &c));
}

#[test]
fn quality_of_known_tetrahedra() {
    let s = 1.0 / 2f64.sqrt();
    let regular = [
        [1.0, 0.0, -s],
        [-1.0, 0.0, -s],
        [0.0, 1.0, s],
        [0.0, -1.0, s],
    ];
    assert_abs_diff_eq!(tet_quality(regular), 1.0, epsilon = 1e-14);
    // the cube-corner tetrahedron: q = sqrt(3) - 1 exactly
    let corner = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    assert_abs_diff_eq!(tet_quality(corner), 3f64.sqrt() - 1.0, epsilon = 1e-14);
    // orientation and scale invariant
    let flipped = [corner[1], corner[0], corner[2], corner[3]];
    assert_abs_diff_eq!(tet_quality(flipped), tet_quality(corner), epsilon = 1e-15);
    let big = corner.map(|p| p.map(|x| 1e3 * x + 7.0));
    assert_abs_diff_eq!(tet_quality(big), tet_quality(corner), epsilon = 1e-12);
    // degenerate and non-finite
    let flat = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    ];
    assert_eq!(tet_quality(flat), 0.0);
    assert_eq!(
        tet_quality([corner[0], corner[0], corner[2], corner[3]]),
        0.0
    );
    assert_eq!(
        tet_quality([[f64::NAN, 0.0, 0.0], corner[1], corner[2], corner[3]]),
        0.0
    );
    // against Crelle's closed form R = sqrt(P) / (24 V), P the product of
    // (aA + bB + cC) and its three sign variants (a, A opposite edges),
    // and r = 3V / S, on random tetrahedra
    let mut rng = StdRng::seed_from_u64(5);
    for _ in 0..100 {
        let p: [[f64; 3]; 4] = std::array::from_fn(|_| [rng.random(), rng.random(), rng.random()]);
        let d = |i: usize, j: usize| {
            ((p[i][0] - p[j][0]).powi(2)
                + (p[i][1] - p[j][1]).powi(2)
                + (p[i][2] - p[j][2]).powi(2))
            .sqrt()
        };
        let (x, y, z) = (d(0, 1) * d(2, 3), d(0, 2) * d(1, 3), d(0, 3) * d(1, 2));
        let prod = (x + y + z) * (x + y - z) * (x - y + z) * (-x + y + z);
        let vol = volume(&p, &[0, 1, 2, 3]).abs();
        let heron = |a: f64, b: f64, c: f64| {
            let s = 0.5 * (a + b + c);
            (s * (s - a) * (s - b) * (s - c)).max(0.0).sqrt()
        };
        let area = heron(d(0, 1), d(0, 2), d(1, 2))
            + heron(d(0, 1), d(0, 3), d(1, 3))
            + heron(d(0, 2), d(0, 3), d(2, 3))
            + heron(d(1, 2), d(1, 3), d(2, 3));
        let q = 3.0 * (3.0 * vol / area) / (prod.sqrt() / (24.0 * vol));
        assert_abs_diff_eq!(tet_quality(p), q, epsilon = 1e-9 * (1.0 + q));
        assert!((0.0..=1.0).contains(&tet_quality(p)));
    }
    // a sliver: the four corners of a unit square, one lifted by 0.01
    let sliver = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.01],
        [0.0, 1.0, 0.0],
    ];
    assert!(tet_quality(sliver) < 0.05, "{}", tet_quality(sliver));
}

// ---------------------------------------------------------------- delaunay_3d

#[test]
fn perturbed_lattice_5x5x9_amplitude_0_1() {
    for seed in 0..10 {
        let pts = lattice(5, 5, 9, 0.1, seed);
        let tets = delaunay_3d(&pts).unwrap();
        assert_canonical(&tets);
        check_delaunay(&pts, &tets).unwrap();
        assert_globally_delaunay(&pts, &tets);
        assert_covers_hull_once(&pts, &tets);
    }
}

#[test]
fn perturbed_lattice_10x10x10_amplitude_1e_3() {
    for seed in 0..3 {
        let pts = lattice(10, 10, 10, 1e-3, seed);
        let tets = delaunay_3d(&pts).unwrap();
        check_delaunay(&pts, &tets).unwrap();
        assert_covers_hull_once(&pts, &tets);
        // 5 or 6 per cube (729 cubes) plus the slivers between nearly
        // cospherical cubes: about 6.6 per node
        let per_node = tets.len() as f64 / 1000.0;
        assert!(
            (6.0..7.0).contains(&per_node),
            "{per_node} tetrahedra per node"
        );
    }
}

#[test]
fn tiny_perturbations_are_still_exact() {
    for (amp, seed) in [(1e-6, 1), (1e-9, 2), (1e-12, 3), (1e-15, 4)] {
        let pts = lattice(6, 6, 6, amp, seed);
        let tets = delaunay_3d(&pts).unwrap();
        check_delaunay(&pts, &tets).unwrap();
        assert_covers_hull_once(&pts, &tets);
    }
}

#[test]
fn random_points_1000_and_10000() {
    for (n, seed) in [(1000, 1), (1000, 2), (10_000, 3)] {
        let pts = random_points(n, seed);
        let tets = delaunay_3d(&pts).unwrap();
        assert_canonical(&tets);
        check_delaunay(&pts, &tets).unwrap();
        if n <= 1000 {
            assert_globally_delaunay(&pts, &tets);
        }
        assert_covers_hull_once(&pts, &tets);
        // about 6.5 tetrahedra per point for uniform points
        let per_point = tets.len() as f64 / n as f64;
        assert!((6.0..7.0).contains(&per_point), "{per_point}");
    }
}

#[test]
fn unperturbed_lattices_exact_ties() {
    for (nx, ny, nz) in [(2, 2, 2), (3, 3, 3), (4, 4, 4), (5, 5, 9), (7, 3, 5)] {
        let pts = lattice(nx, ny, nz, 0.0, 0);
        let tets = delaunay_3d(&pts).unwrap();
        check_delaunay(&pts, &tets).unwrap();
        assert_covers_hull_once(&pts, &tets);
        let cubes = ((nx - 1) * (ny - 1) * (nz - 1)) as f64;
        let per_cube = tets.len() as f64 / cubes;
        assert!(
            (5.0..=6.0).contains(&per_cube),
            "{per_cube} tetrahedra per cube"
        );
        // each tetrahedron inside one unit cube, and the volumes add up
        for t in &tets {
            for d in 0..3 {
                let xs = t.map(|v| pts[v as usize][d]);
                let span = xs.iter().cloned().fold(f64::MIN, f64::max)
                    - xs.iter().cloned().fold(f64::MAX, f64::min);
                assert!(span <= 1.0, "{t:?} spans more than a cube");
            }
        }
        let vol: f64 = tets.iter().map(|t| volume(&pts, t)).sum();
        assert_relative_eq!(vol, cubes, max_relative = 1e-12);
        // the filter finds nothing to remove: every tetrahedron of a cube
        // triangulation has q >= sqrt(3) - 1 > the default tolerance
        let topo = Tetrahedra::build(&pts, DEFAULT_TOL_Q).unwrap();
        assert_eq!(topo.tetrahedra(), &tets[..]);
        assert!(topo.isolated_nodes().is_empty());
    }
}

#[test]
fn exactly_cospherical_points() {
    // every integer point at squared distance 50 from the origin (exactly
    // cospherical: 4-point cocircular and coplanar subsets abound), the
    // centre, and the same shell scaled by 2 around it
    let mut pts = vec![[0.0, 0.0, 0.0]];
    for x in -7i32..=7 {
        for y in -7i32..=7 {
            for z in -7i32..=7 {
                if x * x + y * y + z * z == 50 {
                    pts.push([f64::from(x), f64::from(y), f64::from(z)]);
                    pts.push([f64::from(2 * x), f64::from(2 * y), f64::from(2 * z)]);
                }
            }
        }
    }
    assert!(pts.len() > 100);
    let tets = delaunay_3d(&pts).unwrap();
    check_delaunay(&pts, &tets).unwrap();
    assert_globally_delaunay(&pts, &tets);
    assert_covers_hull_once(&pts, &tets);
    // and the cube corners plus its centre: 8 cospherical points
    let mut cube: Vec<[f64; 3]> = (0..8)
        .map(|i| {
            [
                f64::from(i & 1),
                f64::from((i >> 1) & 1),
                f64::from((i >> 2) & 1),
            ]
        })
        .collect();
    let t = delaunay_3d(&cube).unwrap();
    check_delaunay(&cube, &t).unwrap();
    assert!(t.len() == 5 || t.len() == 6, "{}", t.len());
    cube.push([0.5, 0.5, 0.5]);
    let t = delaunay_3d(&cube).unwrap();
    check_delaunay(&cube, &t).unwrap();
    assert_eq!(t.len(), 12); // the centre sees each face, split in two
}

#[test]
fn output_depends_on_the_point_set_only() {
    // Delaunay is unique for points in general position: a permuted input
    // gives the same tetrahedra, renamed
    let pts = lattice(5, 5, 9, 0.1, 7);
    let tets = delaunay_3d(&pts).unwrap();
    assert_eq!(delaunay_3d(&pts).unwrap(), tets); // deterministic
    let n = pts.len();
    let perm: Vec<usize> = (0..n).map(|i| (i * 97 + 13) % n).collect(); // 97 coprime to 225
    let permuted: Vec<[f64; 3]> = perm.iter().map(|&i| pts[i]).collect();
    let mut back: Vec<[u32; 4]> = delaunay_3d(&permuted)
        .unwrap()
        .iter()
        .map(|t| {
            let mut s = t.map(|v| perm[v as usize] as u32);
            s.sort_unstable();
            s
        })
        .collect();
    back.sort_unstable();
    let mut orig: Vec<[u32; 4]> = tets
        .iter()
        .map(|t| {
            let mut s = *t;
            s.sort_unstable();
            s
        })
        .collect();
    orig.sort_unstable();
    assert_eq!(back, orig);
}

#[test]
fn error_cases() {
    use Delaunay3Error as E;
    let ok = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    assert_eq!(delaunay_3d(&ok).unwrap().len(), 1);
    assert_eq!(delaunay_3d(&ok[..3]), Err(E::TooFewPoints { count: 3 }));
    assert_eq!(delaunay_3d(&[]), Err(E::TooFewPoints { count: 0 }));
    let mut dup = lattice(3, 3, 3, 0.1, 1);
    dup.push(dup[13]);
    dup.push(dup[5]);
    assert_eq!(
        delaunay_3d(&dup),
        Err(E::Coincident {
            first: 5,
            second: 28
        })
    );
    assert_eq!(
        delaunay_3d(&[ok[0], ok[1], ok[0], ok[3]]),
        Err(E::Coincident {
            first: 0,
            second: 2
        })
    );
    assert_eq!(
        delaunay_3d(&[ok[0]; 5]),
        Err(E::Coincident {
            first: 0,
            second: 1
        })
    );
    let line: Vec<[f64; 3]> = (0..6)
        .map(|i| [f64::from(i), 2.0 * f64::from(i), 1.0])
        .collect();
    assert_eq!(delaunay_3d(&line), Err(E::Collinear { count: 6 }));
    let plane: Vec<[f64; 3]> = (0..30)
        .map(|i| {
            [
                f64::from(i % 6),
                f64::from(i / 6),
                0.5 * f64::from(i % 6) + 0.25 * f64::from(i / 6),
            ]
        })
        .collect();
    assert_eq!(delaunay_3d(&plane), Err(E::Coplanar { count: 30 }));
    let mut plane_dup = plane.clone();
    plane_dup.push(plane[3]);
    assert_eq!(
        delaunay_3d(&plane_dup),
        Err(E::Coincident {
            first: 3,
            second: 30
        })
    );
    let mut bad = ok.to_vec();
    bad[2][1] = f64::NAN;
    assert_eq!(delaunay_3d(&bad), Err(E::NonFinite { index: 2 }));
    bad[2][1] = f64::INFINITY;
    assert_eq!(delaunay_3d(&bad), Err(E::NonFinite { index: 2 }));
    bad[2][1] = 1e60;
    assert_eq!(
        delaunay_3d(&bad),
        Err(E::OutOfRange {
            index: 2,
            value: 1e60
        })
    );
    bad[2][1] = 1e-300;
    assert_eq!(
        delaunay_3d(&bad),
        Err(E::OutOfRange {
            index: 2,
            value: 1e-300
        })
    );
    bad[2][1] = -0.0;
    assert!(delaunay_3d(&bad).is_err()); // now coincident with point 0
    for tol in [-0.1, 1.5, f64::NAN] {
        assert!(matches!(
            Tetrahedra::build(&ok, tol),
            Err(E::InvalidTolerance { .. })
        ));
    }
    // messages name the cause
    let msg = delaunay_3d(&plane).unwrap_err().to_string();
    assert!(msg.contains("coplanar"), "{msg}");
    let msg = delaunay_3d(&dup).unwrap_err().to_string();
    assert!(
        msg.contains("5") && msg.contains("28") && msg.contains("coincident"),
        "{msg}"
    );
}

#[test]
fn extreme_but_accepted_coordinates() {
    for scale in [1e-30, 1e-10, 1e10, 1e40] {
        let pts: Vec<[f64; 3]> = lattice(4, 4, 4, 0.1, 5)
            .iter()
            .map(|p| p.map(|x| (x + 1.0) * scale))
            .collect();
        let tets = delaunay_3d(&pts).unwrap();
        check_delaunay(&pts, &tets).unwrap();
        assert_covers_hull_once(&pts, &tets);
    }
}

// ---------------------------------------------------------------- checkers

#[test]
fn checkers_reject_broken_complexes() {
    let pts = lattice(4, 4, 4, 0.1, 3);
    let tets = delaunay_3d(&pts).unwrap();
    check_delaunay(&pts, &tets).unwrap();
    // an inverted tetrahedron
    let mut inv = tets.clone();
    inv[5].swap(2, 3);
    assert!(
        check_delaunay(&pts, &inv)
            .unwrap_err()
            .contains("positive volume")
    );
    assert!(check_ball(&inv).is_err());
    // a duplicated tetrahedron
    let mut dupl = tets.clone();
    dupl.push(tets[0]);
    assert!(check_ball(&dupl).is_err());
    // an edge flipped against Delaunay: take two tetrahedra sharing a face
    // and replace them by the three around the segment of their apexes,
    // if those are positive (a valid 2-3 flip that breaks Delaunay)
    let adj = super::check::adjacency(&tets).unwrap();
    let mut found = false;
    'search: for (t, nb) in adj.neighbours.iter().enumerate() {
        for k in 0..4 {
            let n = nb[k];
            if n == NO_TET {
                continue;
            }
            let a = tets[t][k];
            let e = *tets[n as usize]
                .iter()
                .find(|v| !tets[t].contains(v))
                .unwrap();
            let [x, y, z] = super::check::outward_face(&tets[t], k);
            // the face seen from outside t is (x, y, z); a is behind it, e in front
            let mut new = [[x, y, e, a], [y, z, e, a], [z, x, e, a]];
            let p = |v: u32| &pts[v as usize];
            let signs = new.map(|q| orient(p(q[0]), p(q[1]), p(q[2]), p(q[3])));
            if signs.iter().all(|&s| s < 0.0) {
                for q in &mut new {
                    q.swap(2, 3);
                }
            }
            if signs.iter().all(|&s| s > 0.0) || signs.iter().all(|&s| s < 0.0) {
                let mut flipped: Vec<[u32; 4]> = tets
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i != t && i != n as usize)
                    .map(|(_, q)| *q)
                    .collect();
                flipped.extend(new);
                check_ball(&flipped).unwrap();
                let err = check_delaunay(&pts, &flipped).unwrap_err();
                assert!(err.contains("circumsphere"), "{err}");
                found = true;
                break 'search;
            }
        }
    }
    assert!(found);
    // a pinched complex: two tetrahedra sharing only a vertex
    let two = [[0, 1, 2, 3], [0, 4, 5, 6]];
    assert!(check_ball(&two).is_err());
    // two sharing only an edge
    let two = [[0, 1, 2, 3], [0, 1, 4, 5]];
    assert!(check_ball(&two).is_err());
    assert!(check_ball(&[]).is_err());
    // huge node ids are fine (renumbered), and a single tetrahedron is a ball
    check_ball(&[[u32::MAX - 3, u32::MAX - 2, u32::MAX - 1, 7]]).unwrap();
    let far = [[0, 1, 2, u32::MAX - 1], [0, 4, 5, 6]];
    assert!(check_ball(&far).unwrap_err().contains("renumbered"));
}

// ---------------------------------------------------------------- filter

/// The node is on the surface of its `nx × ny × nz` lattice box.
fn on_box_surface(i: usize, nx: usize, ny: usize, nz: usize) -> bool {
    let (x, y, z) = (i % nx, (i / nx) % ny, i / (nx * ny));
    x == 0 || y == 0 || z == 0 || x == nx - 1 || y == ny - 1 || z == nz - 1
}

fn assert_filtered_lattice(nx: usize, ny: usize, nz: usize, amp: f64, seed: u64) -> Tetrahedra {
    let pts = lattice(nx, ny, nz, amp, seed);
    let topo = Tetrahedra::build(&pts, DEFAULT_TOL_Q).unwrap();
    check_delaunay(&pts, topo.tetrahedra()).unwrap();
    assert!(topo.isolated_nodes().is_empty());
    // boundary nodes are exactly the lattice's surface nodes
    for i in 0..pts.len() {
        assert_eq!(
            topo.is_boundary_node(i),
            on_box_surface(i, nx, ny, nz),
            "node {i} (seed {seed})"
        );
    }
    // no hull sliver left: every boundary triangle is nearly in a box face
    // (its nodes share an extreme lattice coordinate)
    for tri in topo.boundary_triangles() {
        let c = |v: u32, d: usize| {
            [
                v as usize % nx,
                (v as usize / nx) % ny,
                v as usize / (nx * ny),
            ][d]
        };
        let ext = [nx - 1, ny - 1, nz - 1];
        let same_face = (0..3)
            .any(|d| tri.iter().all(|&v| c(v, d) == 0) || tri.iter().all(|&v| c(v, d) == ext[d]));
        assert!(
            same_face,
            "boundary triangle {tri:?} cuts a corner (seed {seed})"
        );
    }
    // volume close to the box's
    let vol: f64 = topo.tetrahedra().iter().map(|t| volume(&pts, t)).sum();
    let box_vol = ((nx - 1) * (ny - 1) * (nz - 1)) as f64;
    assert_abs_diff_eq!(vol, box_vol, epsilon = 0.1 * box_vol);
    topo
}

#[test]
fn filtered_perturbed_lattices_lose_only_hull_slivers() {
    for seed in 0..10 {
        let topo = assert_filtered_lattice(5, 5, 9, 0.1, seed);
        assert!(topo.removed_count() > 0);
    }
    for seed in 0..3 {
        assert_filtered_lattice(10, 10, 10, 1e-3, seed);
    }
    assert_filtered_lattice(20, 20, 20, 0.1, 1);
}

#[test]
fn filtered_complex_is_a_ball_even_for_aggressive_tolerances() {
    for (pts, name) in [
        (random_points(1000, 4), "random 1000"),
        (random_points(10_000, 5), "random 10000"),
        (lattice(5, 5, 9, 0.1, 2), "lattice"),
        (lattice(8, 8, 8, 0.3, 3), "lattice 0.3"),
    ] {
        for tol in [0.0, DEFAULT_TOL_Q, 0.5, 0.8, 1.0] {
            let topo = Tetrahedra::build(&pts, tol).unwrap();
            check_delaunay(&pts, topo.tetrahedra())
                .unwrap_or_else(|e| panic!("{name}, tol {tol}: {e}"));
            assert_eq!(
                topo.removed_count() + topo.tetrahedra().len(),
                topo.unfiltered().len()
            );
            // edges: sorted, unique, those of the kept tetrahedra
            let e = topo.edges();
            assert!(e.windows(2).all(|w| w[0] < w[1]) && e.iter().all(|&[a, b]| a < b));
            for t in topo.tetrahedra() {
                for (i, j) in [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)] {
                    assert!(topo.find_edge(t[i], t[j]).is_some());
                    assert!(topo.find_edge(t[j], t[i]).is_some());
                }
            }
            // isolated = in no kept tetrahedron; boundary = on a boundary triangle
            for v in topo.isolated_nodes() {
                assert!(!topo.tetrahedra().iter().flatten().any(|&w| w == v));
                assert!(!topo.is_boundary_node(v as usize));
            }
            // boundary triangles face outward: their normal points away
            // from the tetrahedron behind them
            for (tet, nb) in topo.tetrahedra().iter().zip(topo.neighbours()) {
                for k in 0..4 {
                    if nb[k] == NO_TET {
                        let f = super::check::outward_face(tet, k);
                        assert!(topo.boundary_triangles().binary_search(&f).is_ok());
                        let p = |v: u32| &pts[v as usize];
                        assert!(orient(p(f[0]), p(f[1]), p(f[2]), p(tet[k])) < 0.0);
                    }
                }
            }
            if tol == 0.0 {
                assert_eq!(topo.removed_count(), 0);
            }
        }
    }
}

#[test]
fn the_filter_never_cuts_a_node_off() {
    // aggressive tolerances peel deep enough that the guarded peel alone
    // would leave nodes in no tetrahedron; the filter attaches each by
    // the best-shaped tetrahedron of its Delaunay star and stays a ball
    let mut inputs = vec![random_points(1000, 4), lattice(8, 8, 8, 0.3, 3)];
    inputs.extend((0..4).map(|s| lattice(5, 5, 9, 0.25, s)));
    let (mut cut, mut cases) = (0, 0);
    for pts in &inputs {
        let (tets, nbrs) = delaunay_with_neighbours(pts).unwrap();
        let stars = super::filter::Csr::stars(pts.len(), &tets);
        let q = |t: u32| tet_quality(tets[t as usize].map(|v| pts[v as usize]));
        for tol in [0.5, 0.8, 1.0] {
            let first = super::filter::peel(pts, &tets, &nbrs, tol, true, &[]);
            let topo = Tetrahedra::build(pts, tol).unwrap();
            assert!(topo.isolated_nodes().is_empty(), "tol {tol}");
            check_delaunay(pts, topo.tetrahedra()).unwrap();
            assert_eq!(
                topo.removed_count() + topo.tetrahedra().len(),
                topo.unfiltered().len()
            );
            if first.cut_off.is_empty() {
                assert_eq!(topo.attaching_count(), 0);
                continue;
            }
            cases += 1;
            cut += first.cut_off.len();
            let mut best_tets = Vec::new();
            for &v in &first.cut_off {
                let star = stars.of(v);
                let best = star
                    .iter()
                    .copied()
                    .max_by(|&a, &b| q(a).total_cmp(&q(b)).then(b.cmp(&a)))
                    .unwrap();
                // kept, and no tetrahedron at v is better shaped
                assert!(
                    topo.tetrahedra()
                        .binary_search(&tets[best as usize])
                        .is_ok()
                );
                assert!(star.iter().all(|&t| q(t) <= q(best)));
                best_tets.push(best);
            }
            best_tets.sort_unstable();
            best_tets.dedup();
            // one per node at most, and each of them counted
            assert!(topo.attaching_count() >= best_tets.len());
            assert!(topo.attaching_count() <= pts.len());
        }
    }
    eprintln!("{cut} nodes the guarded peel alone cuts off, in {cases} of 18 cases");
    assert!(cases >= 3 && cut >= 10, "{cases} cases, {cut} nodes");
}

#[test]
fn the_filter_is_the_plain_guarded_peel_where_no_node_is_cut_off() {
    // the default tolerance on perturbed lattices: identical outcomes
    for seed in 0..10 {
        let pts = lattice(5, 5, 9, 0.1, seed);
        let (tets, nbrs) = delaunay_with_neighbours(&pts).unwrap();
        let first = super::filter::peel(&pts, &tets, &nbrs, DEFAULT_TOL_Q, true, &[]);
        assert!(first.cut_off.is_empty());
        assert_eq!(
            super::filter::filter(&pts, &tets, &nbrs, DEFAULT_TOL_Q),
            first
        );
    }
}

#[test]
fn the_guard_matters() {
    // without the guard the plain rule can pinch the complex; count how
    // often over random and perturbed inputs, with the tolerance high
    // enough to peel deep
    let mut pinched = 0;
    let mut blocked = 0;
    for seed in 0..20 {
        for pts in [random_points(300, seed), lattice(5, 5, 9, 0.25, seed)] {
            let (tets, nbrs) = delaunay_with_neighbours(&pts).unwrap();
            let plain = super::filter::peel(&pts, &tets, &nbrs, 0.6, false, &[]);
            let kept: Vec<[u32; 4]> = tets
                .iter()
                .zip(&plain.keep)
                .filter(|(_, k)| **k)
                .map(|(t, _)| *t)
                .collect();
            if check_ball(&kept).is_err() {
                pinched += 1;
            }
            let guarded = super::filter::peel(&pts, &tets, &nbrs, 0.6, true, &[]);
            blocked += guarded.blocked;
            let kept: Vec<[u32; 4]> = tets
                .iter()
                .zip(&guarded.keep)
                .filter(|(_, k)| **k)
                .map(|(t, _)| *t)
                .collect();
            check_ball(&kept).unwrap();
        }
    }
    assert!(
        pinched > 0,
        "the plain rule never pinched: the guard is untested"
    );
    assert!(blocked > 0);
}

// ---------------------------------------------------------------- topology API

#[test]
fn diff_and_find_edge() {
    let pts = lattice(5, 5, 9, 0.1, 11);
    let a = Tetrahedra::build(&pts, DEFAULT_TOL_Q).unwrap();
    assert!(a.diff(&a).is_empty());
    assert_eq!(a.find_edge(0, 0), None);
    let [x, y] = a.edges()[17];
    assert_eq!(a.find_edge(x, y), Some(17));
    assert_eq!(a.find_edge(y, x), Some(17));
    // move node 112 (the centre) far along x: its edges change
    let mut moved = pts.clone();
    moved[112][0] += 0.6;
    let b = Tetrahedra::build(&moved, DEFAULT_TOL_Q).unwrap();
    let d = a.diff(&b);
    assert!(!d.is_empty());
    assert_eq!(d.events(), d.born.len() + d.died.len());
    for e in &d.born {
        assert!(b.find_edge(e[0], e[1]).is_some() && a.find_edge(e[0], e[1]).is_none());
    }
    for e in &d.died {
        assert!(a.find_edge(e[0], e[1]).is_some() && b.find_edge(e[0], e[1]).is_none());
    }
    assert!(d.born.windows(2).all(|w| w[0] < w[1]) && d.died.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(
        b.diff(&a),
        EdgeDiff {
            born: d.died.clone(),
            died: d.born.clone()
        }
    );
}

#[test]
fn unchanged_topology_fast_path() {
    for seed in 0..5 {
        let pts = lattice(5, 5, 9, 0.1, seed);
        let topo = Tetrahedra::build(&pts, DEFAULT_TOL_Q).unwrap();
        assert!(topo.is_still_delaunay(&pts), "seed {seed}: unmoved");
        // tiny motions: the answer must agree with a rebuild whenever it says yes
        let mut rng = StdRng::seed_from_u64(seed);
        for amp in [1e-9, 1e-6, 1e-4, 1e-3, 1e-2, 0.05] {
            let moved: Vec<[f64; 3]> = pts
                .iter()
                .map(|p| p.map(|x| x + rng.random_range(-amp..amp)))
                .collect();
            let rebuilt = Tetrahedra::build(&moved, DEFAULT_TOL_Q).unwrap();
            if topo.is_still_delaunay(&moved) {
                assert_eq!(rebuilt, topo, "seed {seed}, amp {amp}: fast path wrong");
                assert_eq!(rebuilt.unfiltered(), topo.unfiltered());
            } else {
                assert!(amp > 1e-6, "seed {seed}, amp {amp}: tiny motion refused");
            }
        }
        // a big motion is refused
        let mut far = pts.clone();
        far[112][0] += 0.6;
        assert!(!topo.is_still_delaunay(&far));
        // a node pushed out of the hull face is refused (hull changes)
        let mut out = pts.clone();
        out[2][1] -= 0.5;
        assert!(!topo.is_still_delaunay(&out));
        // bad input
        assert!(!topo.is_still_delaunay(&pts[1..]));
        let mut nan = pts.clone();
        nan[3][2] = f64::NAN;
        assert!(!topo.is_still_delaunay(&nan));
    }
    // exact ties (an unperturbed lattice) are never "strictly" Delaunay
    let grid = lattice(3, 3, 3, 0.0, 0);
    let topo = Tetrahedra::build(&grid, DEFAULT_TOL_Q).unwrap();
    assert!(!topo.is_still_delaunay(&grid));
}

#[test]
fn rebuild_keeps_the_material_the_plain_rule_peels() {
    let mut provoked = 0;
    for seed in 0..3 {
        let pts = lattice(9, 5, 5, 0.1, seed);
        let a = Tetrahedra::build(&pts, DEFAULT_TOL_Q).unwrap();
        assert_eq!(a.persisted_count(), 0);
        // the complex of unmoved points is its own rebuild, by either measure
        for m in [SliverMeasure::Current, SliverMeasure::Reference(&pts)] {
            assert!(a.rebuild_is_unchanged(&pts, m), "seed {seed}");
            assert_eq!(a.rebuild(&pts, m).unwrap(), a);
        }
        // squashed to 0.45 across z: tetrahedra flatten, hull ones fall
        // below the tolerance
        let squashed: Vec<[f64; 3]> = pts.iter().map(|p| [p[0], p[1], 0.45 * p[2]]).collect();
        let plain = super::node_sets(
            Tetrahedra::build(&squashed, DEFAULT_TOL_Q)
                .unwrap()
                .tetrahedra(),
        );
        let before = super::node_sets(a.tetrahedra());
        for m in [SliverMeasure::Current, SliverMeasure::Reference(&pts)] {
            let b = a.rebuild(&squashed, m).unwrap();
            check_ball(b.tetrahedra()).unwrap();
            assert!(b.isolated_nodes().is_empty());
            let kept = super::node_sets(b.tetrahedra());
            let material: Vec<[u32; 4]> = super::node_sets(b.unfiltered())
                .into_iter()
                .filter(|t| before.binary_search(t).is_ok())
                .collect();
            assert!(material.len() > 100, "{}", material.len());
            assert_eq!(b.persisted_count(), material.len());
            assert!(material.iter().all(|t| kept.binary_search(t).is_ok()));
            provoked += material
                .iter()
                .filter(|t| plain.binary_search(t).is_err())
                .count();
            assert!(!a.rebuild_is_unchanged(&squashed, m));
        }
        // tiny motions: the fast path agrees with a rebuild whenever it says yes
        let mut rng = StdRng::seed_from_u64(seed);
        for amp in [1e-9, 1e-6, 1e-3, 1e-2, 0.05] {
            let moved: Vec<[f64; 3]> = pts
                .iter()
                .map(|p| p.map(|x| x + rng.random_range(-amp..amp)))
                .collect();
            for m in [SliverMeasure::Current, SliverMeasure::Reference(&pts)] {
                if a.rebuild_is_unchanged(&moved, m) {
                    assert_eq!(a.rebuild(&moved, m).unwrap(), a, "seed {seed}, amp {amp}");
                } else {
                    assert!(amp > 1e-6, "seed {seed}, amp {amp}: tiny motion refused");
                }
            }
        }
        // bad input: a caller's wrong count, unusable reference positions
        assert!(matches!(
            a.rebuild(&pts[1..], SliverMeasure::Current),
            Err(Delaunay3Error::Internal(_))
        ));
        let mut nan = pts.clone();
        nan[7][1] = f64::NAN;
        for x in [&pts[1..], &nan[..]] {
            let e = a.rebuild(&pts, SliverMeasure::Reference(x)).unwrap_err();
            assert!(
                matches!(e, Delaunay3Error::BadReference { points: 225, .. }),
                "{e}"
            );
            assert!(e.to_string().contains("initial position"), "{e}");
            assert!(!a.rebuild_is_unchanged(&pts, SliverMeasure::Reference(x)));
        }
        assert!(!a.rebuild_is_unchanged(&nan, SliverMeasure::Current));
    }
    // the squash makes the plain rule peel material the rebuild keeps
    assert!(
        provoked > 0,
        "the squash peels no material: the test is void"
    );
    eprintln!("material tetrahedra the plain rule would peel (3 seeds, 2 measures): {provoked}");
}

#[test]
#[ignore]
fn quality_study() {
    let configs: Vec<(usize, usize, usize, f64, u64)> = vec![
        (5, 5, 9, 0.1, 40),
        (10, 10, 10, 0.1, 10),
        (20, 20, 20, 0.1, 3),
        (5, 5, 9, 0.05, 40),
        (5, 5, 9, 0.2, 40),
        (10, 10, 10, 0.2, 10),
        (10, 10, 10, 1e-3, 10),
    ];
    let edges: Vec<f64> = (0..=20).map(|i| f64::from(i) * 0.05).collect();
    let tols = [0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6];
    for (nx, ny, nz, amp, seeds) in configs {
        // classes: 0 hull sliver, 1 interior sliver, 2 hull proper, 3 interior proper
        let mut qs: [Vec<f64>; 4] = Default::default();
        let mut rows: Vec<[usize; 8]> = vec![[0; 8]; tols.len()];
        for seed in 0..seeds {
            let pts = lattice(nx, ny, nz, amp, 1000 + seed);
            let grid = lattice(nx, ny, nz, 0.0, 0);
            let (tets, nbrs) = delaunay_with_neighbours(&pts).unwrap();
            let g = |v: u32| &grid[v as usize];
            let sliver: Vec<bool> = tets
                .iter()
                .map(|t| orient(g(t[0]), g(t[1]), g(t[2]), g(t[3])) == 0.0)
                .collect();
            for (i, t) in tets.iter().enumerate() {
                let q = tet_quality(t.map(|v| pts[v as usize]));
                let hull = nbrs[i].contains(&NO_TET);
                let class = match (sliver[i], hull) {
                    (true, true) => 0,
                    (true, false) => 1,
                    (false, true) => 2,
                    (false, false) => 3,
                };
                qs[class].push(q);
            }
            for (r, &tol) in tols.iter().enumerate() {
                let out = super::filter::filter(&pts, &tets, &nbrs, tol);
                let removed_proper = (0..tets.len())
                    .filter(|&t| !out.keep[t] && !sliver[t])
                    .count();
                let removed_sliver = (0..tets.len())
                    .filter(|&t| !out.keep[t] && sliver[t])
                    .count();
                // kept slivers with a face on the final boundary
                let exposed_sliver = (0..tets.len())
                    .filter(|&t| {
                        out.keep[t]
                            && sliver[t]
                            && nbrs[t]
                                .iter()
                                .any(|&n| n == NO_TET || !out.keep[n as usize])
                    })
                    .count();
                let kept: Vec<[u32; 4]> = tets
                    .iter()
                    .zip(&out.keep)
                    .filter(|(_, k)| **k)
                    .map(|(t, _)| *t)
                    .collect();
                let ball = check_ball(&kept).is_ok();
                let adj = super::check::adjacency(&kept).unwrap();
                let mut bnode = vec![false; pts.len()];
                let mut used = vec![false; pts.len()];
                for (t, nb) in kept.iter().zip(&adj.neighbours) {
                    for k in 0..4 {
                        used[t[k] as usize] = true;
                        if nb[k] == NO_TET {
                            for m in 0..4 {
                                if m != k {
                                    bnode[t[m] as usize] = true;
                                }
                            }
                        }
                    }
                }
                let wrong_boundary = (0..pts.len())
                    .filter(|&i| bnode[i] != on_box_surface(i, nx, ny, nz))
                    .count();
                let isolated = used.iter().filter(|u| !**u).count();
                let row = &mut rows[r];
                row[0] += removed_sliver;
                row[1] += removed_proper;
                row[2] += exposed_sliver;
                row[3] += wrong_boundary;
                row[4] += isolated;
                row[5] += out.blocked;
                row[6] += usize::from(!ball);
                let plain = super::filter::peel(&pts, &tets, &nbrs, tol, false, &[]);
                let kept_plain: Vec<[u32; 4]> = tets
                    .iter()
                    .zip(&plain.keep)
                    .filter(|(_, k)| **k)
                    .map(|(t, _)| *t)
                    .collect();
                row[7] += usize::from(check_ball(&kept_plain).is_err());
            }
        }
        println!("\n### {nx}×{ny}×{nz} lattice, amplitude {amp}, {seeds} seeds\n");
        let names = [
            "hull slivers",
            "interior slivers",
            "hull proper",
            "interior proper",
        ];
        println!("| class | count | min | 1 % | 5 % | median | 95 % | max |");
        println!("|---|---|---|---|---|---|---|---|");
        for (c, name) in names.iter().enumerate() {
            let v = &mut qs[c];
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            if v.is_empty() {
                println!("| {name} | 0 | | | | | | |");
                continue;
            }
            let qt = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
            println!(
                "| {name} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
                v.len(),
                v[0],
                qt(0.01),
                qt(0.05),
                qt(0.5),
                qt(0.95),
                v[v.len() - 1]
            );
        }
        println!("\nhistogram of q (counts per bin of width 0.05):\n");
        println!("| q from | hull slivers | interior slivers | hull proper | interior proper |");
        println!("|---|---|---|---|---|");
        for b in 0..20 {
            let (lo, hi) = (edges[b], edges[b + 1]);
            let cnt = |c: usize| {
                qs[c]
                    .iter()
                    .filter(|&&q| q >= lo && (q < hi || (b == 19 && q <= hi)))
                    .count()
            };
            println!(
                "| {lo:.2} | {} | {} | {} | {} |",
                cnt(0),
                cnt(1),
                cnt(2),
                cnt(3)
            );
        }
        println!("\nfilter outcome per tolerance (totals over the seeds):\n");
        println!(
            "| tol | slivers removed | proper tets removed | slivers left on the boundary | nodes with wrong boundary flag | isolated nodes | guard refusals | non-balls (guarded) | non-balls without the guard |"
        );
        println!("|---|---|---|---|---|---|---|---|---|");
        for (r, &tol) in tols.iter().enumerate() {
            let x = rows[r];
            println!(
                "| {tol} | {} | {} | {} | {} | {} | {} | {} | {} of {seeds} |",
                x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7]
            );
        }
    }
}

#[test]
fn nearly_degenerate_configurations() {
    // a coplanar grid and one apex: the initial simplex must find the apex
    let mut pyramid: Vec<[f64; 3]> = (0..200)
        .map(|i| [f64::from(i % 20), f64::from(i / 20), 0.0])
        .collect();
    pyramid.push([7.3, 4.1, 2.0]);
    // two exactly parallel lattice planes, and a thin slab of random points
    let slab: Vec<[f64; 3]> = random_points(500, 8)
        .iter()
        .map(|p| [p[0], p[1], 1e-9 * p[2]])
        .collect();
    // collinear points plus two off the line
    let mut line: Vec<[f64; 3]> = (0..50).map(|i| [f64::from(i), 0.0, 0.0]).collect();
    line.push([3.0, 1.0, 0.0]);
    line.push([5.0, 0.0, 1.0]);
    for (pts, name) in [
        (pyramid, "pyramid"),
        (lattice(10, 10, 2, 0.0, 0), "two planes"),
        (slab, "slab"),
        (line, "line + 2"),
    ] {
        let tets = delaunay_3d(&pts).unwrap_or_else(|e| panic!("{name}: {e}"));
        check_delaunay(&pts, &tets).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_covers_hull_once(&pts, &tets);
        let topo = Tetrahedra::build(&pts, DEFAULT_TOL_Q).unwrap();
        check_delaunay(&pts, topo.tetrahedra()).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}
