// Kept by hand: the shift-invert subspace iteration around faer's sparse Cholesky; every dense eigenproblem is faer's.
//! The two bottom eigenvectors of `Φ` in `1⊥` (step 7 of the module doc):
//! a dense self-adjoint eigen-decomposition for small sets, shift-invert
//! block subspace iteration with a sparse Cholesky factorisation otherwise.

use std::time::{Duration, Instant};

use faer::linalg::solvers::Solve;
use faer::sparse::SparseColMatRef;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::{Mat, MatMut, Side};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

use super::alignment::Alignment;
use super::local::symmetric_eigen;
use super::{EmbeddingError, MlleOptions};

/// Block size of the sparse subspace iteration (2 wanted vectors + guards).
pub(super) const SUBSPACE_BLOCK: usize = 8;

/// Shifts tried for the sparse Cholesky of `Φ + σI`, relative to `‖Φ‖_∞`.
const RELATIVE_SHIFTS: [f64; 4] = [1e-12, 1e-10, 1e-8, 1e-6];

pub(super) struct Bottom {
    /// Two eigenvectors, column-major `n × 2`, unit norm, orthogonal to 1.
    pub(super) vectors: Vec<f64>,
    pub(super) values: [f64; 2],
    pub(super) relative_residual: f64,
    pub(super) iterations: usize,
    pub(super) factorisation: Duration,
}

/// Largest `‖Φx_c − θ_c x_c‖ / ‖Φ‖_∞` over the two columns.
fn relative_residual(phi: &Alignment, x: &[f64], theta: [f64; 2]) -> f64 {
    let n = phi.n();
    let mut px = vec![0.0; 2 * n];
    phi.mul(x, &mut px, 2);
    let mut worst: f64 = 0.0;
    for c in 0..2 {
        let r: f64 = (0..n)
            .map(|i| (px[c * n + i] - theta[c] * x[c * n + i]).powi(2))
            .sum();
        worst = worst.max(r.sqrt() / phi.norm_inf.max(f64::MIN_POSITIVE));
    }
    worst
}

pub(super) fn dense_bottom(phi: &Alignment) -> Result<Bottom, EmbeddingError> {
    let n = phi.n();
    // Φ + c 11ᵀ/n: the constant eigenvector moves to c >= λ_max(Φ).
    let c = 2.0 * phi.norm_inf.max(f64::MIN_POSITIVE);
    let mut m = Mat::<f64>::from_fn(n, n, |_, _| c / n as f64);
    let symbolic = phi.matrix.symbolic();
    let (col_ptr, row_idx, vals) = (symbolic.col_ptr(), symbolic.row_idx(), phi.matrix.val());
    for j in 0..n {
        for p in col_ptr[j]..col_ptr[j + 1] {
            m[(row_idx[p], j)] += vals[p];
        }
    }
    let evd = m
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| EmbeddingError::EigenSolverFailed {
            solver: "dense",
            detail: format!("{e:?}"),
        })?;
    let u = evd.U();
    let s = evd.S().column_vector();
    let mut vectors = vec![0.0; 2 * n];
    for c in 0..2 {
        for i in 0..n {
            vectors[c * n + i] = u[(i, c)];
        }
    }
    let values = [s[0], s[1]];
    if !values.iter().all(|v| v.is_finite()) {
        return Err(EmbeddingError::EigenSolverFailed {
            solver: "dense",
            detail: "non-finite eigenvalues".into(),
        });
    }
    let relative_residual = relative_residual(phi, &vectors, values);
    Ok(Bottom {
        vectors,
        values,
        relative_residual,
        iterations: 0,
        factorisation: Duration::ZERO,
    })
}

/// Orthonormalises the `p` columns of `x` (`n` rows, column-major) against
/// the constant vector and each other (classical Gram–Schmidt, twice).
/// Columns that collapse are replaced by random vectors; returns `false` if
/// that failed too (a zero column is left).
fn orthonormalise(x: &mut [f64], n: usize, p: usize, rng: &mut StdRng) -> bool {
    for j in 0..p {
        let (done, rest) = x.split_at_mut(j * n);
        let col = &mut rest[..n];
        for attempt in 0..4 {
            let norm0 = col.iter().map(|v| v * v).sum::<f64>().sqrt();
            for _ in 0..2 {
                let mean = col.iter().sum::<f64>() / n as f64;
                col.iter_mut().for_each(|v| *v -= mean);
                for i in 0..j {
                    let q = &done[i * n..(i + 1) * n];
                    let r: f64 = q.iter().zip(col.iter()).map(|(a, b)| a * b).sum();
                    col.iter_mut().zip(q).for_each(|(v, a)| *v -= r * a);
                }
            }
            let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
            if norm > 1e-8 * norm0 && norm > 0.0 && norm.is_finite() {
                col.iter_mut().for_each(|v| *v /= norm);
                break;
            }
            if attempt == 3 {
                col.iter_mut().for_each(|v| *v = 0.0);
                return false;
            }
            col.iter_mut()
                .for_each(|v| *v = rng.random_range(-1.0..1.0));
        }
    }
    true
}

pub(super) fn sparse_bottom(phi: &Alignment, o: &MlleOptions) -> Result<Bottom, EmbeddingError> {
    let n = phi.n();
    let t_start = Instant::now();
    let fail = |detail: String| EmbeddingError::EigenSolverFailed {
        solver: "sparse",
        detail,
    };
    let symbolic = phi.matrix.symbolic();
    let symbolic_llt = SymbolicLlt::try_new(symbolic, Side::Lower)
        .map_err(|e| fail(format!("symbolic Cholesky: {e:?}")))?;
    let mut shifted = phi.matrix.val().to_vec();
    let mut llt = None;
    let mut last_err = String::new();
    for rel in RELATIVE_SHIFTS {
        let sigma = rel * phi.norm_inf;
        shifted.copy_from_slice(phi.matrix.val());
        for &q in &phi.diag_pos {
            shifted[q] += sigma;
        }
        match Llt::try_new_with_symbolic(
            symbolic_llt.clone(),
            SparseColMatRef::new(symbolic, &shifted),
            Side::Lower,
        ) {
            Ok(f) => {
                llt = Some(f);
                break;
            }
            Err(e) => last_err = format!("{e:?}"),
        }
    }
    let llt = llt.ok_or_else(|| {
        fail(format!(
            "Cholesky of Φ + σI failed for every shift: {last_err}"
        ))
    })?;
    let factorisation = t_start.elapsed();

    let p = SUBSPACE_BLOCK.min(n - 1);
    // A fixed seed: the start block, and so the embedding, is a function of
    // the input alone. StdRng's stream is reproducible for the rand version
    // Cargo.lock pins (rand documents it as not portable across versions).
    let mut rng = StdRng::seed_from_u64(0x5EED_F31E);
    let mut x: Vec<f64> = (0..n * p).map(|_| rng.random_range(-1.0..1.0)).collect();
    if !orthonormalise(&mut x, n, p, &mut rng) {
        return Err(fail("could not build an orthonormal start block".into()));
    }
    let mut px = vec![0.0; n * p];
    let mut xr = vec![0.0; n * p];
    let mut pxr = vec![0.0; n * p];
    let (mut g, mut gz, mut gw) = (vec![0.0; p * p], vec![0.0; p * p], vec![0.0; p]);
    let tol = o.eigen_tol * phi.norm_inf;
    let mut last_res = f64::INFINITY;
    for it in 1..=o.max_iter {
        // x <- P (Φ + σI)⁻¹ x, orthonormalised.
        llt.solve_in_place(MatMut::from_column_major_slice_mut(&mut x, n, p));
        if !x.iter().all(|v| v.is_finite()) {
            return Err(fail(format!(
                "non-finite values after the solve in iteration {it}"
            )));
        }
        if !orthonormalise(&mut x, n, p, &mut rng) {
            return Err(fail(format!(
                "the iterated block lost rank in iteration {it}"
            )));
        }
        // Rayleigh–Ritz on Φ.
        phi.mul(&x, &mut px, p);
        for a in 0..p {
            for b in 0..=a {
                let s: f64 = x[a * n..(a + 1) * n]
                    .iter()
                    .zip(&px[b * n..(b + 1) * n])
                    .map(|(u, v)| u * v)
                    .sum();
                let t: f64 = x[b * n..(b + 1) * n]
                    .iter()
                    .zip(&px[a * n..(a + 1) * n])
                    .map(|(u, v)| u * v)
                    .sum();
                g[a * p + b] = 0.5 * (s + t);
                g[b * p + a] = 0.5 * (s + t);
            }
        }
        if !symmetric_eigen(&g, p, &mut gw, &mut gz) {
            return Err(fail(format!(
                "Rayleigh–Ritz eigen-decomposition in iteration {it}"
            )));
        }
        let mut order: Vec<usize> = (0..p).collect();
        order.sort_by(|&a, &b| gw[a].total_cmp(&gw[b]));
        xr.iter_mut().for_each(|v| *v = 0.0);
        pxr.iter_mut().for_each(|v| *v = 0.0);
        for (c, &src) in order.iter().enumerate() {
            for a in 0..p {
                let z = gz[src * p + a];
                if z == 0.0 {
                    continue;
                }
                let (xa, pa) = (&x[a * n..(a + 1) * n], &px[a * n..(a + 1) * n]);
                let (xc, pc) = (&mut xr[c * n..(c + 1) * n], &mut pxr[c * n..(c + 1) * n]);
                for i in 0..n {
                    xc[i] += z * xa[i];
                    pc[i] += z * pa[i];
                }
            }
        }
        std::mem::swap(&mut x, &mut xr);
        std::mem::swap(&mut px, &mut pxr);
        let theta = [gw[order[0]], gw[order[1]]];
        let mut res: f64 = 0.0;
        for c in 0..2 {
            let r: f64 = (0..n)
                .map(|i| (px[c * n + i] - theta[c] * x[c * n + i]).powi(2))
                .sum();
            res = res.max(r.sqrt());
        }
        last_res = res;
        if res <= tol {
            let vectors = x[..2 * n].to_vec();
            return Ok(Bottom {
                vectors,
                values: theta,
                relative_residual: res / phi.norm_inf,
                iterations: it,
                factorisation,
            });
        }
    }
    Err(fail(format!(
        "{} subspace iterations reached; relative residual {:e} > eigen_tol {:e}",
        o.max_iter,
        last_res / phi.norm_inf,
        o.eigen_tol
    )))
}
