//! Assembly of the alignment matrix `Φ = Σ_i Ŵ_i Ŵ_iᵀ` (step 6 of the
//! module doc) from the local blocks, as a symmetric sparse matrix: faer's
//! compressed-column matrix, the type its sparse Cholesky factorises.

use faer::sparse::{SparseColMat, SymbolicSparseColMat};

/// `Φ` with what the eigen-solvers need of it.
pub(super) struct Alignment {
    /// `Φ`, both triangles stored, compressed columns with sorted row
    /// indices; every column holds its diagonal entry.
    pub(super) matrix: SparseColMat<usize, f64>,
    /// Position of the diagonal entry of each column in the row indices.
    pub(super) diag_pos: Vec<usize>,
    /// `‖Φ‖_∞` (largest absolute column sum), an upper bound of `λ_max`.
    pub(super) norm_inf: f64,
}

impl Alignment {
    /// The order `n` of `Φ`.
    pub(super) fn n(&self) -> usize {
        self.matrix.ncols()
    }

    /// `out = Φ x` for each of the `ncols` columns (column-major, `n` rows).
    ///
    /// Written out rather than faer's sparse × dense product so that the sums
    /// run in the same order as they always have: the embedding, and so the
    /// triangulation of near-cocircular points, is bitwise reproducible.
    pub(super) fn mul(&self, x: &[f64], out: &mut [f64], ncols: usize) {
        let n = self.n();
        let symbolic = self.matrix.symbolic();
        let (col_ptr, row_idx) = (symbolic.col_ptr(), symbolic.row_idx());
        let vals = self.matrix.val();
        out[..n * ncols].iter_mut().for_each(|v| *v = 0.0);
        for c in 0..ncols {
            let xc = &x[c * n..(c + 1) * n];
            let oc = &mut out[c * n..(c + 1) * n];
            for (j, &xj) in xc.iter().enumerate() {
                for p in col_ptr[j]..col_ptr[j + 1] {
                    oc[row_idx[p]] += vals[p] * xj;
                }
            }
        }
    }
}

pub(super) fn assemble(n: usize, k: usize, neighbours: &[usize], blocks: &[f64]) -> Alignment {
    let kk = k + 1;
    let member = |p: usize, a: usize| if a == 0 { p } else { neighbours[p * k + a - 1] };
    // Patches containing each point, with the point's local index.
    let mut count = vec![0usize; n + 1];
    for p in 0..n {
        for a in 0..kk {
            count[member(p, a) + 1] += 1;
        }
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let mut fill = count.clone();
    let mut patches = vec![(0usize, 0usize); count[n]];
    for p in 0..n {
        for a in 0..kk {
            let m = member(p, a);
            patches[fill[m]] = (p, a);
            fill[m] += 1;
        }
    }
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0);
    let mut row_idx = Vec::new();
    let mut vals = Vec::new();
    let mut diag_pos = vec![0usize; n];
    let mut pos = vec![usize::MAX; n];
    let mut norm_inf: f64 = 0.0;
    for j in 0..n {
        let start = row_idx.len();
        for &(p, _) in &patches[count[j]..count[j + 1]] {
            for a in 0..kk {
                let r = member(p, a);
                if pos[r] == usize::MAX {
                    pos[r] = 0;
                    row_idx.push(r);
                }
            }
        }
        row_idx[start..].sort_unstable();
        for (q, &r) in row_idx[start..].iter().enumerate() {
            pos[r] = start + q;
        }
        vals.resize(row_idx.len(), 0.0);
        for &(p, lj) in &patches[count[j]..count[j + 1]] {
            let b = &blocks[p * kk * kk..(p + 1) * kk * kk];
            for a in 0..kk {
                vals[pos[member(p, a)]] += b[lj * kk + a];
            }
        }
        diag_pos[j] = pos[j];
        let mut colsum = 0.0;
        for q in start..row_idx.len() {
            colsum += vals[q].abs();
            pos[row_idx[q]] = usize::MAX;
        }
        norm_inf = norm_inf.max(colsum);
        col_ptr.push(row_idx.len());
    }
    Alignment {
        matrix: SparseColMat::new(
            SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx),
            vals,
        ),
        diag_pos,
        norm_inf,
    }
}
