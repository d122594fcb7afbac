//! Global assembly: energy, residual and the sparse symmetric tangent.
//!
//! The tangent's sparsity pattern (lower triangle, CSC, over the free DOFs)
//! and a scatter map — for every element and local pair `(a ≤ b)` the
//! position of its entry in the value array — are built once per topology
//! from the connectivity. Each Newton iteration then only refills values:
//! evaluate, add at precomputed positions; no search, no sort.

use crate::dofs::{Constraints, FreeDofs};
use crate::model::{ConnectivityError, Model};
use faer::sparse::{SymbolicSparseColMat, SymbolicSparseColMatRef};
use monolayer_elements::EvalPath;

/// Below this many elements assembly runs on one thread: splitting costs
/// more than it saves (see `monolayer bench`).
const PARALLEL_MIN_ELEMENTS: usize = 20_000;

/// The assembler of one model topology.
pub struct Assembler {
    free: FreeDofs,
    pattern: SymbolicSparseColMat<usize>,
    scatter: Vec<Vec<u32>>,
    diagonal: Vec<usize>,
    /// Which derivation elements use (default: [`EvalPath::Fast`]).
    pub path: EvalPath,
    /// Whether to assemble on several threads when the model is large.
    pub parallel: bool,
}

impl Assembler {
    /// Analyses the pattern of `model` with the DOFs of `constraints` fixed.
    /// Every free DOF gets a diagonal entry, touched by an element or not.
    pub fn new(model: &Model, constraints: &Constraints) -> Result<Self, ConnectivityError> {
        if model.ndofs() != constraints.len() {
            return Err(ConnectivityError::SizeMismatch {
                model: model.ndofs(),
                constraints: constraints.len(),
            });
        }
        let free = FreeDofs::new(constraints);
        let nf = free.len();
        // Rows of each column (lower triangle: row ≥ col), diagonal first.
        let mut cols: Vec<Vec<u32>> = (0..nf as u32).map(|k| vec![k]).collect();
        let mut local = Vec::new();
        for group in model.groups() {
            for k in 0..group.len() {
                local.clear();
                local.extend(group.dofs(k).iter().filter_map(|&d| free.index(d as usize)));
                for &a in &local {
                    for &b in &local {
                        if b > a {
                            cols[a].push(b as u32);
                        }
                    }
                }
            }
        }
        let mut col_ptr = Vec::with_capacity(nf + 1);
        col_ptr.push(0usize);
        let mut row_idx = Vec::new();
        for c in &mut cols {
            c.sort_unstable();
            c.dedup();
            row_idx.extend(c.iter().map(|&r| r as usize));
            col_ptr.push(row_idx.len());
        }
        drop(cols);
        let diagonal = col_ptr[..nf].to_vec();
        // Scatter map: for each element pair (a ≤ b), the value position.
        let find = |r: usize, c: usize| -> u32 {
            let (lo, hi) = (col_ptr[c], col_ptr[c + 1]);
            // The pattern holds every pair by construction.
            lo as u32
                + row_idx[lo..hi]
                    .binary_search(&r)
                    .map_or(u32::MAX - lo as u32, |p| p as u32)
        };
        let mut index: Vec<Option<usize>> = Vec::new();
        let scatter = model
            .groups()
            .iter()
            .map(|group| {
                let mut map = Vec::with_capacity(group.pair_offset(group.len()));
                for k in 0..group.len() {
                    index.clear();
                    index.extend(group.dofs(k).iter().map(|&d| free.index(d as usize)));
                    for (a, &ia) in index.iter().enumerate() {
                        for &ib in &index[a..] {
                            map.push(match (ia, ib) {
                                (Some(i), Some(j)) => find(i.max(j), i.min(j)),
                                _ => u32::MAX,
                            });
                        }
                    }
                }
                map
            })
            .collect();
        let pattern = SymbolicSparseColMat::new_checked(nf, nf, col_ptr, None, row_idx);
        Ok(Self {
            free,
            pattern,
            scatter,
            diagonal,
            path: EvalPath::Fast,
            parallel: true,
        })
    }

    /// The free DOFs (the unknowns, in the pattern's order).
    pub fn free(&self) -> &FreeDofs {
        &self.free
    }

    /// The tangent's lower-triangle pattern over the free DOFs.
    pub fn pattern(&self) -> SymbolicSparseColMatRef<'_, usize> {
        self.pattern.as_ref()
    }

    /// Positions of the diagonal entries in the value array.
    pub fn diagonal(&self) -> &[usize] {
        &self.diagonal
    }

    /// Number of stored (lower-triangle) entries.
    pub fn nnz(&self) -> usize {
        self.pattern.row_idx().len()
    }

    /// Total energy at the global state `u`.
    pub fn energy(&self, model: &Model, u: &[f64]) -> f64 {
        model.groups().iter().map(|g| g.energy(u, 0..g.len())).sum()
    }

    /// Energy; the global residual into `g` (length `ndofs`, overwritten:
    /// at prescribed DOFs it is the reaction); the tangent's values into
    /// `values` (length `nnz`, overwritten) if given.
    pub fn assemble(
        &self,
        model: &Model,
        u: &[f64],
        g: &mut [f64],
        values: Option<&mut [f64]>,
    ) -> f64 {
        g.fill(0.0);
        let threads = rayon::current_num_threads();
        if !self.parallel || threads < 2 || model.n_elements() < PARALLEL_MIN_ELEMENTS {
            let mut values = values;
            if let Some(v) = values.as_deref_mut() {
                v.fill(0.0);
            }
            let mut w = 0.0;
            for (group, scatter) in model.groups().iter().zip(&self.scatter) {
                let t = values.as_deref_mut().map(|v| (v, scatter.as_slice()));
                w += group.assemble(u, self.path, 0..group.len(), g, t);
            }
            return w;
        }
        // Parallel: thread t assembles the t-th slice of every group; thread 0
        // into the output, the others into private buffers added at the end.
        let slice = |n: usize, t: usize| n * t / threads..n * (t + 1) / threads;
        let run = |t: usize, g: &mut [f64], mut values: Option<&mut [f64]>| -> f64 {
            let mut w = 0.0;
            for (group, scatter) in model.groups().iter().zip(&self.scatter) {
                let tangent = values.as_deref_mut().map(|v| (v, scatter.as_slice()));
                w += group.assemble(u, self.path, slice(group.len(), t), g, tangent);
            }
            w
        };
        let nv = values.as_ref().map_or(0, |v| v.len());
        let mut private: Vec<(f64, Vec<f64>, Vec<f64>)> = (1..threads)
            .map(|_| (0.0, vec![0.0; g.len()], vec![0.0; nv]))
            .collect();
        let mut values = values;
        if let Some(v) = values.as_deref_mut() {
            v.fill(0.0);
        }
        let mut w = 0.0;
        rayon::scope(|s| {
            for (t, (wt, gt, vt)) in private.iter_mut().enumerate() {
                let run = &run;
                s.spawn(move |_| *wt = run(t + 1, gt, (nv > 0).then_some(vt.as_mut_slice())));
            }
            w = run(0, g, values.as_deref_mut());
        });
        for (wt, gt, vt) in &private {
            w += wt;
            g.iter_mut().zip(gt).for_each(|(a, b)| *a += b);
            if let Some(v) = values.as_deref_mut() {
                v.iter_mut().zip(vt).for_each(|(a, b)| *a += b);
            }
        }
        w
    }
}
