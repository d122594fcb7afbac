// Kept by hand: the Householder QR that completes a few singular vectors to an orthonormal basis, a dozen lines on the points' shared scratch (no allocation per point).
//! The local fits of MLLE (steps 2–5 of the module doc): the eigenbasis of
//! each point's local Gram matrix, its regularised weights, the size of its
//! almost-null space and the block `Ŵ_i Ŵ_iᵀ` it adds to `Φ`.

use faer::{MatRef, Side};

use super::{EMBEDDING_DIM, EmbeddingError, MlleOptions};

/// Median as numpy computes it (mean of the two middle values for even n).
fn median(values: &mut [f64]) -> f64 {
    let n = values.len();
    let mid = n / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    let upper = *m;
    if n % 2 == 1 {
        upper
    } else {
        let lower = values[..mid]
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        0.5 * (lower + upper)
    }
}

/// Eigen-decomposition of the symmetric `m × m` matrix `a` (column-major;
/// its lower triangle is read) by faer's self-adjoint eigen-solver:
/// eigenvalues in `w` (ascending), orthonormal eigenvectors in the columns of
/// `v`. Returns `false` if the solver fails or a value is not finite.
pub(super) fn symmetric_eigen(a: &[f64], m: usize, w: &mut [f64], v: &mut [f64]) -> bool {
    let Ok(evd) =
        MatRef::from_column_major_slice(&a[..m * m], m, m).self_adjoint_eigen(Side::Lower)
    else {
        return false;
    };
    let (s, u) = (evd.S().column_vector(), evd.U());
    for j in 0..m {
        w[j] = s[j];
        for i in 0..m {
            v[j * m + i] = u[(i, j)];
        }
    }
    w[..m].iter().all(|x| x.is_finite()) && v[..m * m].iter().all(|x| x.is_finite())
}

/// Scratch space of the local eigen-decompositions.
struct LocalScratch {
    mat: Vec<f64>,
    vecs: Vec<f64>,
    vals: Vec<f64>,
    work: Vec<f64>,
    order: Vec<usize>,
}

impl LocalScratch {
    fn new(m: usize) -> Self {
        Self {
            mat: vec![0.0; m * m],
            vecs: vec![0.0; m * m],
            vals: vec![0.0; m],
            work: vec![0.0; m * m],
            order: vec![0; m],
        }
    }
}

/// Orthonormal eigenbasis `v` (`k × k`, columns by decreasing eigenvalue)
/// of the local Gram matrix `X Xᵀ` of the offsets `x` (`k` rows of `D`),
/// and its `min(D, k)` leading eigenvalues `ev` (the others are zero).
///
/// For `D < k` (the usual case) it works on the `D × D` matrix `XᵀX`: the
/// leading eigenvectors are `u_j = X v_j / σ_j` (re-orthonormalised), and
/// the rest of the basis is the orthogonal complement from a Householder QR
/// of those — the left singular vectors of `X`, as scikit-learn's SVD. For
/// `D >= k`, or with `gram`, the `k × k` Gram matrix is decomposed directly.
fn local_eigen<const D: usize>(
    x: &[[f64; D]],
    k: usize,
    gram: bool,
    scratch: &mut LocalScratch,
    v: &mut [f64],
    ev: &mut [f64],
) -> bool {
    let nev = D.min(k);
    if gram || D >= k {
        let m = &mut scratch.mat;
        for a in 0..k {
            for b in 0..=a {
                let s: f64 = (0..D).map(|c| x[a][c] * x[b][c]).sum();
                m[a * k + b] = s;
                m[b * k + a] = s;
            }
        }
        if !symmetric_eigen(m, k, &mut scratch.vals, &mut scratch.vecs) {
            return false;
        }
        let order = &mut scratch.order[..k];
        order.iter_mut().enumerate().for_each(|(i, o)| *o = i);
        let vals = &scratch.vals;
        order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
        for (col, &src) in order.iter().enumerate() {
            v[col * k..(col + 1) * k].copy_from_slice(&scratch.vecs[src * k..(src + 1) * k]);
        }
        for j in 0..nev {
            ev[j] = vals[order[j]].max(0.0);
        }
        return true;
    }
    // D < k: covariance XᵀX (D × D).
    let m = &mut scratch.mat;
    for a in 0..D {
        for b in 0..=a {
            let s: f64 = (0..k).map(|r| x[r][a] * x[r][b]).sum();
            m[a * D + b] = s;
            m[b * D + a] = s;
        }
    }
    if !symmetric_eigen(m, D, &mut scratch.vals, &mut scratch.vecs) {
        return false;
    }
    let order = &mut scratch.order[..D];
    order.iter_mut().enumerate().for_each(|(i, o)| *o = i);
    let vals = &scratch.vals;
    order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
    for j in 0..nev {
        ev[j] = vals[order[j]].max(0.0);
    }
    // Leading left singular vectors, kept while they are numerically sound.
    let mut r = 0;
    for j in 0..nev {
        if ev[j] <= 0.0 {
            break; // ev[j] >= 0 by construction
        }
        let sigma = ev[j].sqrt();
        let rv = &scratch.vecs[order[j] * D..(order[j] + 1) * D];
        let (done, rest) = v.split_at_mut(r * k);
        let u = &mut rest[..k];
        for a in 0..k {
            u[a] = (0..D).map(|c| x[a][c] * rv[c]).sum::<f64>() / sigma;
        }
        for _ in 0..2 {
            for i in 0..r {
                let q = &done[i * k..(i + 1) * k];
                let dot: f64 = q.iter().zip(u.iter()).map(|(p, t)| p * t).sum();
                u.iter_mut().zip(q).for_each(|(t, p)| *t -= dot * p);
            }
        }
        let nrm = u.iter().map(|t| t * t).sum::<f64>().sqrt();
        if nrm.is_nan() || nrm <= 0.5 {
            break; // σ_j at rounding level: its direction joins the complement
        }
        u.iter_mut().for_each(|t| *t /= nrm);
        r += 1;
    }
    // Orthogonal complement of span(u_1..u_r): Householder QR of U = H_0…H_{r−1} R,
    // complement = H_0…H_{r−1} [0; I].
    let hv = &mut scratch.mat; // r Householder vectors of length k (r·k <= m²)
    let uwork = &mut scratch.work[..r * k];
    uwork.copy_from_slice(&v[..r * k]);
    for j in 0..r {
        let col = &uwork[j * k..(j + 1) * k];
        let alpha = col[j..].iter().map(|t| t * t).sum::<f64>().sqrt();
        let sign = if col[j] >= 0.0 { 1.0 } else { -1.0 };
        let h = &mut hv[j * k..(j + 1) * k];
        h.iter_mut().for_each(|t| *t = 0.0);
        h[j..].copy_from_slice(&col[j..]);
        h[j] += sign * alpha;
        let hn = h.iter().map(|t| t * t).sum::<f64>().sqrt();
        if hn > 0.0 {
            h.iter_mut().for_each(|t| *t /= hn);
        }
        for c in j..r {
            let colc = &mut uwork[c * k..(c + 1) * k];
            let dot: f64 = (j..k).map(|a| h[a] * colc[a]).sum();
            (j..k).for_each(|a| colc[a] -= 2.0 * dot * h[a]);
        }
    }
    for c in r..k {
        let col = &mut v[c * k..(c + 1) * k];
        col.iter_mut().for_each(|t| *t = 0.0);
        col[c] = 1.0;
        for j in (0..r).rev() {
            let h = &hv[j * k..(j + 1) * k];
            let dot: f64 = (j..k).map(|a| h[a] * col[a]).sum();
            (j..k).for_each(|a| col[a] -= 2.0 * dot * h[a]);
        }
    }
    true
}

/// The `(k+1) × (k+1)` blocks `Ŵ_i Ŵ_iᵀ` (column-major; local index 0 is
/// the point, `1 + a` its `a`-th neighbour), one after the other. `gram`
/// forces the `k × k` Gram eigen-decomposition (reference path for tests).
pub(super) fn local_blocks<const D: usize>(
    points: &[[f64; D]],
    k: usize,
    neighbours: &[usize],
    o: &MlleOptions,
    gram: bool,
) -> Result<Vec<f64>, EmbeddingError> {
    let n = points.len();
    let d = EMBEDDING_DIM;
    let nev = D.min(k);
    // Eigenvectors (columns, eigenvalues descending) and eigenvalues.
    let mut vs = vec![0.0; n * k * k];
    let mut evals = vec![0.0; n * nev];
    let mut rho = vec![0.0; n];
    let mut offsets = vec![[0.0; D]; k];
    let mut scratch = LocalScratch::new(k.max(D));
    for i in 0..n {
        let nb = &neighbours[i * k..(i + 1) * k];
        for (a, &j) in nb.iter().enumerate() {
            for c in 0..D {
                offsets[a][c] = points[j][c] - points[i][c];
            }
        }
        let v = &mut vs[i * k * k..(i + 1) * k * k];
        let ev = &mut evals[i * nev..(i + 1) * nev];
        if !local_eigen(&offsets, k, gram, &mut scratch, v, ev) {
            return Err(EmbeddingError::EigenSolverFailed {
                solver: "local",
                detail: format!("eigen-decomposition of the local Gram matrix of point {i}"),
            });
        }
        let head: f64 = ev[..d.min(nev)].iter().sum();
        let tail: f64 = ev[d.min(nev)..].iter().sum();
        rho[i] = if head > 0.0 { tail / head } else { 0.0 };
    }
    let eta = median(&mut rho);

    let kk = k + 1;
    let mut blocks = vec![0.0; n * kk * kk];
    let mut w = vec![0.0; k];
    let mut tmp = vec![0.0; k];
    let mut wi = vec![0.0; k * k]; // k × s, column-major
    let mut vt1 = vec![0.0; k];
    let mut h = vec![0.0; k];
    for i in 0..n {
        let v = &vs[i * k * k..(i + 1) * k * k];
        let ev = &evals[i * nev..(i + 1) * nev];
        let total: f64 = ev.iter().sum();
        let r = if total > 0.0 { o.reg * total } else { o.reg };
        // Regularised barycentric weights through the eigenbasis.
        for c in 0..k {
            let col_sum: f64 = v[c * k..(c + 1) * k].iter().sum();
            tmp[c] = col_sum / if c < nev { ev[c] + r } else { r };
        }
        let mut wsum = 0.0;
        for a in 0..k {
            w[a] = (0..k).map(|c| v[c * k + a] * tmp[c]).sum();
            wsum += w[a];
        }
        for x in w.iter_mut() {
            *x /= wsum;
        }
        // Size of the almost-null space.
        let mut count = 0;
        let mut cum = 0.0;
        for &e in &ev[..nev.saturating_sub(1)] {
            cum += e;
            if total / cum - 1.0 < eta {
                count += 1;
            }
        }
        let s = (k - nev + count).min(k - d).max(1);
        // Bottom s eigenvectors, Householder, weight vectors.
        let vi = &v[(k - s) * k..];
        for c in 0..s {
            vt1[c] = vi[c * k..(c + 1) * k].iter().sum();
        }
        let (vt1, h) = (&vt1[..s], &mut h[..s]);
        let alpha = vt1.iter().map(|x| x * x).sum::<f64>().sqrt() / (s as f64).sqrt();
        h.iter_mut().zip(vt1).for_each(|(hc, x)| *hc = alpha - x);
        let nh = h.iter().map(|x| x * x).sum::<f64>().sqrt();
        if nh < o.modified_tol {
            h.iter_mut().for_each(|x| *x = 0.0);
        } else {
            h.iter_mut().for_each(|x| *x /= nh);
        }
        for a in 0..k {
            let vh: f64 = (0..s).map(|c| vi[c * k + a] * h[c]).sum();
            for c in 0..s {
                wi[c * k + a] = vi[c * k + a] - 2.0 * vh * h[c] + (1.0 - alpha) * w[a];
            }
        }
        let b = &mut blocks[i * kk * kk..(i + 1) * kk * kk];
        b[0] = s as f64;
        for a in 0..k {
            let row_sum: f64 = (0..s).map(|c| wi[c * k + a]).sum();
            b[1 + a] = -row_sum; // column 0
            b[(1 + a) * kk] = -row_sum; // row 0
            for bb in 0..=a {
                let g: f64 = (0..s).map(|c| wi[c * k + a] * wi[c * k + bb]).sum();
                b[(1 + bb) * kk + 1 + a] = g;
                b[(1 + a) * kk + 1 + bb] = g;
            }
        }
    }
    Ok(blocks)
}
