//! Tests of the sparse Cholesky: threads, the shift, inherited and
//! repaired orderings, the factor's storage handed on.

use super::*;
use crate::solver::linear::{PARALLEL_MIN_THREADS, Threads, nested_dissection};

/// The lower pattern of a 5-point Laplacian on a `side × side` grid.
fn grid(side: usize) -> SymbolicSparseColMat<usize> {
    let n = side * side;
    let mut col_ptr = vec![0];
    let mut row_idx = Vec::new();
    for c in 0..n {
        row_idx.push(c);
        if c % side + 1 < side {
            row_idx.push(c + 1);
        }
        if c + side < n {
            row_idx.push(c + side);
        }
        col_ptr.push(row_idx.len());
    }
    SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx)
}

/// `4.5 I − adjacency` on `p`, and its diagonal positions.
fn laplacian(p: &SymbolicSparseColMat<usize>) -> (Vec<f64>, Vec<usize>) {
    let values = (0..p.ncols())
        .flat_map(|c| {
            p.row_idx_of_col(c)
                .map(move |r| if r == c { 4.5 } else { -1.0 })
        })
        .collect();
    (values, p.col_ptr()[..p.ncols()].to_vec())
}

/// The largest difference between the solutions of `K x = b` (`K` from
/// `values`, `b_k = rhs(k)`) by two analyses `a`, `b` of its pattern.
fn solution_difference(
    values: &[f64],
    diagonal: &[usize],
    a: &mut SparseCholesky,
    b: &mut SparseCholesky,
    rhs: fn(f64) -> f64,
) -> f64 {
    let solve = |c: &mut SparseCholesky| {
        let mut x: Vec<f64> = (0..diagonal.len()).map(|k| rhs(k as f64)).collect();
        c.factor(values, diagonal, false)
            .unwrap()
            .solve_in_place(&mut x);
        x
    };
    let (x, y) = (solve(a), solve(b));
    x.iter()
        .zip(&y)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
}

/// The factorisation's threads: `Auto` is one thread in a pool of
/// fewer than `PARALLEL_MIN_THREADS` and faer's threads from there (at
/// and above `PARALLEL_MIN` unknowns); one thread and the pool solve
/// alike to round-off.
#[test]
fn the_factorisation_runs_on_one_thread_or_the_pool_alike() {
    let (large, small) = (grid(150), grid(20));
    assert!(large.ncols() >= PARALLEL_MIN && small.ncols() < PARALLEL_MIN);
    let with = |p: &SymbolicSparseColMat<usize>, threads, pool: usize| {
        let options = LinearOptions {
            threads,
            ..LinearOptions::default()
        };
        rayon::ThreadPoolBuilder::new()
            .num_threads(pool)
            .build()
            .unwrap()
            .install(|| SparseCholesky::with_options(p.as_ref(), options).unwrap())
    };
    let threads = |c: &SparseCholesky| c.stats().threads;
    assert_eq!(threads(&with(&large, Threads::Auto, 2)), 1);
    let auto = with(&large, Threads::Auto, PARALLEL_MIN_THREADS);
    assert_eq!(threads(&auto), PARALLEL_MIN_THREADS);
    assert_eq!(threads(&with(&large, Threads::One, 8)), 1);
    assert_eq!(threads(&with(&small, Threads::Pool, 2)), 1);
    let (mut one, mut pool) = (
        with(&large, Threads::One, 2),
        with(&large, Threads::Pool, 2),
    );
    assert_eq!(threads(&pool), 2);
    // ‖x‖∞ ≈ 2 (the smallest eigenvalue of 4.5 I − adjacency is 0.5)
    let (values, diagonal) = laplacian(&large);
    let d = solution_difference(&values, &diagonal, &mut one, &mut pool, |k| {
        (k * 0.37).sin()
    });
    assert!(d < 1e-13, "{d:e}");
}

/// An indefinite matrix gets the smallest working decade of shift in a
/// few attempts, fewer still when the previous factorisation of the
/// solve needed one; a new solve forgets it; the factor solves the
/// shifted system.
#[test]
fn the_shift_is_found_by_bisection_and_remembered_within_a_solve() {
    let p = grid(12);
    let (mut values, diagonal) = laplacian(&p);
    // −1.5 I − adjacency: eigenvalues in (−5.5, 2.5), max|K_ii| = 1.5;
    // 1.5e-8 · 10^k > 5.4 first at k = 9
    diagonal.iter().for_each(|&d| values[d] = -1.5);
    let mut c = SparseCholesky::new(p.as_ref()).unwrap();
    let attempts = |c: &SparseCholesky| c.stats().factorizations;
    let shift = c.factorize(&values, &diagonal, false).unwrap();
    assert!((shift / 15.0 - 1.0).abs() < 1e-12, "{shift}");
    // the unshifted try, at most 4 bisection steps and a redo (the
    // climb from k = 0 took 11)
    assert!(attempts(&c) <= 6, "{}", attempts(&c));
    let mut x = vec![1.0; p.ncols()];
    c.solve_in_place(&mut x);
    let mut r = vec![1.0; p.ncols()];
    crate::solver::linear::subtract_symmetric_product(p.as_ref(), &values, &x, &mut r);
    x.iter().zip(&mut r).for_each(|(xi, ri)| *ri -= shift * xi);
    assert!(r.iter().all(|ri| ri.abs() < 1e-12), "{r:?}");
    // the next iteration of the same solve: unshifted, 10⁻¹ μ', μ'
    let before = attempts(&c);
    assert_eq!(c.factorize(&values, &diagonal, false), Some(shift));
    assert_eq!(attempts(&c) - before, 3);
    // a new solve starts afresh
    c.begin_solve();
    let before = attempts(&c);
    assert_eq!(c.factorize(&values, &diagonal, false), Some(shift));
    assert!(attempts(&c) - before > 3);
}

/// A matrix known singular (a graph Laplacian: the constants in its
/// null space), factorised with a forced shift: the floor
/// `10⁻⁸ max|K_ii|`, found in one attempt (the bisection from the
/// middle of the decades took 4).
#[test]
fn a_forced_shift_tries_the_floor_first() {
    let p = grid(12);
    let (mut values, diagonal) = laplacian(&p);
    // each diagonal the number of its unknown's neighbours
    let mut degree = vec![0.0; p.ncols()];
    for c in 0..p.ncols() {
        for r in p.row_idx_of_col(c).filter(|&r| r != c) {
            degree[r] += 1.0;
            degree[c] += 1.0;
        }
    }
    diagonal
        .iter()
        .zip(&degree)
        .for_each(|(&d, &k)| values[d] = k);
    let max = degree.iter().copied().fold(0.0, f64::max);
    let mut c = SparseCholesky::new(p.as_ref()).unwrap();
    let shift = c.factorize(&values, &diagonal, true).unwrap();
    assert_eq!(shift, 1e-8 * max);
    assert_eq!(c.stats().factorizations, 1);
}

/// A pattern that changed locally (one coupling added) inherits the
/// ordering, fills about as much and solves as exactly; another size
/// gets a fresh ordering.
#[test]
fn inherited_ordering_solves_and_falls_back() {
    let before = grid(30);
    let first = SparseCholesky::new(before.as_ref()).unwrap();
    // couple unknown 0 with unknown 2: a changed pattern, same size
    let mut col_ptr = before.col_ptr().to_vec();
    let mut rows = before.row_idx().to_vec();
    rows.insert(2, 2);
    col_ptr.iter_mut().skip(1).for_each(|c| *c += 1);
    let after = SymbolicSparseColMat::new_checked(900, 900, col_ptr, None, rows);
    let mut fresh = SparseCholesky::new(after.as_ref()).unwrap();
    let mut reused = SparseCholesky::with_ordering_of(after.as_ref(), &first).unwrap();
    assert!(reused.stats().inherited && !fresh.stats().inherited);
    let fill = reused.stats().factor_nnz as f64 / fresh.stats().factor_nnz as f64;
    assert!(fill < INHERITED_FILL_MAX, "fill ratio {fill}");
    let (values, diagonal) = laplacian(&after);
    let diff = solution_difference(&values, &diagonal, &mut fresh, &mut reused, f64::sin);
    assert!(diff < 1e-12, "{diff}");
    // another size: a fresh ordering
    let other = grid(20);
    let c = SparseCholesky::with_ordering_of(other.as_ref(), &first).unwrap();
    assert!(!c.stats().inherited);
}

/// A factor's storage handed from one analysis to the next is reused
/// in place (its memory, not a copy) and solves as a fresh one; the
/// analysis it was taken from, or given back to, factorises again.
#[test]
fn factor_storage_is_handed_on_and_back() {
    let big = grid(30);
    let (values, diagonal) = laplacian(&big);
    let mut first = SparseCholesky::new(big.as_ref()).unwrap();
    assert!(first.factor(&values, &diagonal, false).is_some());
    let storage = first.take_storage();
    let (address, capacity) = (storage.l64.as_ptr(), storage.l64.capacity());
    assert!(first.last().is_none(), "the taken factorisation is gone");
    // a smaller pattern fits in the storage handed on
    let small = grid(20);
    let state = first.ordering_state().unwrap();
    let mut second =
        SparseCholesky::with_ordering_in(small.as_ref(), first.options(), &state, storage).unwrap();
    assert_eq!(second.l_values.as_ptr(), address, "the same memory");
    let (small_values, small_diagonal) = laplacian(&small);
    let mut fresh = SparseCholesky::new(small.as_ref()).unwrap();
    let diff = solution_difference(
        &small_values,
        &small_diagonal,
        &mut second,
        &mut fresh,
        f64::cos,
    );
    assert!(diff < 1e-12, "{diff}");
    // the analysis without storage allocates anew; given it back, reuses it
    let mut again = SparseCholesky::new(big.as_ref()).unwrap();
    let diff = solution_difference(&values, &diagonal, &mut first, &mut again, f64::sin);
    assert!(diff < 1e-12, "{diff}");
    first.give_storage(second.take_storage());
    let mut again = SparseCholesky::new(big.as_ref()).unwrap();
    let diff = solution_difference(&values, &diagonal, &mut first, &mut again, f64::sin);
    assert!(diff < 1e-12, "{diff}");
    assert_eq!(first.l_values.as_ptr(), address, "the memory given back");
    assert_eq!(first.l_values.capacity(), capacity);
}

/// The lower pattern of a triangulated `side × side` grid: each square
/// split by one diagonal, chosen by a hash of the square and `seed`
/// for the squares `flip` selects (the others: the `\` diagonal).
fn triangulated(side: usize, flip: impl Fn(usize) -> bool) -> SymbolicSparseColMat<usize> {
    let n = side * side;
    let mut cols: Vec<Vec<usize>> = (0..n).map(|c| vec![c]).collect();
    for c in 0..n {
        let (i, j) = (c % side, c / side);
        if i + 1 < side {
            cols[c].push(c + 1);
        }
        if j + 1 < side {
            cols[c].push(c + side);
        }
        if i + 1 < side && j + 1 < side {
            if flip(c) {
                cols[c + 1].push(c + side);
            } else {
                cols[c].push(c + side + 1);
            }
        }
    }
    let mut col_ptr = vec![0];
    let mut row_idx = Vec::new();
    for mut rows in cols {
        rows.sort_unstable();
        row_idx.extend(rows);
        col_ptr.push(row_idx.len());
    }
    SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx)
}

/// A remodelled pattern (5 % of a triangulated grid's diagonals
/// flipped) inherits a nested dissection repaired along its tree: its
/// factor fills about as little as a fresh ordering's, less than the
/// ordering inherited whole, and solves as exactly.
#[test]
fn a_repaired_dissection_fills_as_a_fresh_one() {
    let side = 120;
    let nd = LinearOptions {
        ordering: Ordering::NestedDissection,
        ..LinearOptions::default()
    };
    let hash = |c: usize| (c.wrapping_mul(2654435761) >> 7) % 100;
    let before = triangulated(side, |c| hash(c) < 50);
    let after = triangulated(side, |c| (hash(c) < 50) != (hash(c + 17) < 5));
    let first = SparseCholesky::with_options(before.as_ref(), nd).unwrap();
    let state = first.ordering_state().unwrap();
    assert!(state.tree.is_some());
    let mut fresh = SparseCholesky::with_options(after.as_ref(), nd).unwrap();
    let mut repaired = SparseCholesky::with_ordering(after.as_ref(), nd, &state).unwrap();
    let whole = OrderingState {
        tree: None,
        ..state.clone()
    };
    let whole = SparseCholesky::analyse(
        after.as_ref(),
        nd,
        whole.inherited_by(side * side),
        FactorStorage::default(),
    )
    .unwrap();
    let fill = |c: &SparseCholesky| c.stats().factor_nnz as f64;
    let (f, r, w) = (fill(&fresh), fill(&repaired), fill(&whole));
    // measured: 713 998, 724 440 (1.015×), 955 685 (1.34×: past the
    // guard, so the run would have analysed the pattern twice)
    assert!(repaired.stats().inherited);
    assert!(r < 1.03 * f, "repaired {r} against fresh {f}");
    assert!(
        w > INHERITED_FILL_MAX * f,
        "inherited whole {w} against fresh {f}"
    );
    // the old tree is crossed by the flips, the repaired one is not;
    // an unchanged pattern keeps its ordering
    let tree = state.tree.as_ref().unwrap();
    let new_tree = repaired.ordering_state().unwrap().tree.unwrap();
    // (38 of the ≈ 43 000 couplings cross: a third more fill)
    assert!(tree.crossings(after.as_ref()) > 10);
    assert_eq!(new_tree.crossings(after.as_ref()), 0);
    let inv = state.inherited_by(side * side).unwrap().inv;
    let (same, fwd, _, moved) = tree.repaired(before.as_ref(), &inv).unwrap();
    assert_eq!((&same, &fwd, moved), (tree, &state.fwd, 0));
    // 6.5 I − adjacency (degrees up to 6): positive definite
    let (mut values, diagonal) = laplacian(&after);
    diagonal.iter().for_each(|&d| values[d] = 6.5);
    let diff = solution_difference(&values, &diagonal, &mut fresh, &mut repaired, f64::cos);
    assert!(diff < 1e-12, "{diff}");
}

#[test]
fn nested_dissection_is_a_permutation_and_every_ordering_solves() {
    let p = grid(40);
    let (fwd, inv) = nested_dissection(p.as_ref());
    let mut seen = vec![false; fwd.len()];
    for (new, &old) in fwd.iter().enumerate() {
        assert!(!seen[old]);
        seen[old] = true;
        assert_eq!(inv[old], new);
    }
    // K = 4.5 I − adjacency: positive definite
    let values: Vec<f64> = (0..p.ncols())
        .flat_map(|c| {
            p.row_idx_of_col(c)
                .map(move |r| if r == c { 4.5 } else { -1.0 })
        })
        .collect();
    let diagonal: Vec<usize> = p.col_ptr()[..p.ncols()].to_vec();
    let mut solutions = Vec::new();
    for ordering in [Ordering::Amd, Ordering::NestedDissection] {
        for (factor, precision) in [
            (Factor::Simplicial, Precision::Double),
            (Factor::Supernodal, Precision::Double),
            (Factor::Supernodal, Precision::Mixed),
        ] {
            let options = LinearOptions {
                ordering,
                factor,
                precision,
                ..LinearOptions::default()
            };
            let mut chol = SparseCholesky::with_options(p.as_ref(), options).unwrap();
            let f = chol.factor(&values, &diagonal, false).unwrap();
            assert_eq!(f.shift, 0.0);
            let mut x: Vec<f64> = (0..p.ncols()).map(|i| (i % 7) as f64).collect();
            f.solve_in_place(&mut x);
            solutions.push(x);
            let s = chol.stats();
            assert_eq!((s.factorizations, s.solves), (1, 1));
        }
    }
    for x in &solutions[1..] {
        let d = x
            .iter()
            .zip(&solutions[0])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-10, "{d}");
    }
}
