//! Modified locally linear embedding (MLLE) of points sampled on a surface.
//!
//! # Why this module exists
//!
//! The nodes of a curved monolayer (scene S4: a half-cylinder; sphere caps)
//! lie on a 2-manifold in ℝ³. Their connectivity is computed in the plane:
//! the points are mapped to ℝ² by MLLE with `k = 8` neighbours, the planar
//! Delaunay triangulation + boundary filter of MODEL.md §7 is computed on the
//! embedded points, and the triangles are attached back to the 3D points
//! (MODEL.md §13). Only the *connectivity* of the embedding is used: it has
//! no metric meaning, and by default the coordinates returned here have zero
//! mean and unit covariance. As the planar Delaunay triangulation depends on
//! the metric, [`Normalisation::NeighbourDistances`] optionally rescales the
//! embedding so that neighbour distances match the 3D ones.
//!
//! # Algorithm
//!
//! Zhang, Z. & Wang, J., *MLLE: Modified Locally Linear Embedding Using
//! Multiple Weights*, Advances in Neural Information Processing Systems 19
//! (NIPS 2006), MIT Press 2007, pp. 1593–1600. The steps follow scikit-learn's
//! `locally_linear_embedding(method="modified")`
//! (`sklearn/manifold/_locally_linear.py`), with `d = 2` output coordinates:
//!
//! 1. **Neighbours.** The exact `k` nearest neighbours `N(i)` of every point
//!    (the point itself excluded; ties broken by index): brute force for
//!    small sets, rstar's R*-tree otherwise (its candidates re-ranked by
//!    `(distance², index)`, so that ties are broken as by brute force).
//! 2. **Local Gram.** `X_i` is the `k × D` matrix of the offsets
//!    `x_j − x_i`, `j ∈ N(i)`; `G_i = X_i X_iᵀ` is eigen-decomposed (faer's
//!    self-adjoint eigen-solver, as every eigenproblem here), eigenvalues `λ_1 ≥ … ≥ λ_k` and orthonormal eigenvectors `V_i`
//!    (`k × k`); only the first `min(D, k)` eigenvalues can be non-zero and
//!    the others are taken as exactly zero (the SVD route of scikit-learn).
//!    For `D < k` this is computed from the `D × D` matrix `X_iᵀX_i` (its
//!    eigenvectors give the left singular vectors `X_i v / σ`, completed to
//!    an orthonormal basis by a Householder QR): cheaper than decomposing
//!    the `k × k` matrix (5× against the Jacobi solver it once had), and
//!    equal to it to 3e-14 in `Φ` (tested). `Φ` does not depend on the signs
//!    of the eigenvectors or on the basis chosen in a repeated eigenvalue's
//!    space: `W_i W_iᵀ` is built from `V_i⁽ˢ⁾V_i⁽ˢ⁾ᵀ` and `V_i⁽ˢ⁾V_i⁽ˢ⁾ᵀ 1`.
//! 3. **Regularised weights.** `w_i = (G_i + r_i I)⁻¹ 1 / 1ᵀ(G_i + r_i I)⁻¹ 1`
//!    with `r_i = reg · Σ λ_j` (`reg = 1e-3`), through the eigenbasis.
//!    (scikit-learn hard-codes `1e-3` here for `method="modified"`; here
//!    [`MlleOptions::reg`] is honoured.)
//! 4. **Size of the almost-null space.** `ρ_i = Σ_{j>d} λ_j / Σ_{j≤d} λ_j`,
//!    `η = median_i ρ_i`; `s_i` is `k − min(D,k)` plus the number of `l`
//!    (`1 ≤ l < min(D,k)`) with `Σ_{j>l} λ_j / Σ_{j≤l} λ_j < η`; here it is
//!    also capped at `k − d`, so that the `d` leading (tangent) directions
//!    never enter the weight space. scikit-learn has no cap; it only matters
//!    where `(λ_2 + λ_3)/λ_1 < η`, an almost one-dimensional neighbourhood,
//!    and never triggered on the test surfaces (`s_i ∈ {5, 6}` for `k = 8`).
//! 5. **Multiple weights.** `V_i⁽ˢ⁾` = the `s_i` bottom eigenvectors,
//!    `α_i = ‖V_i⁽ˢ⁾ᵀ 1‖ / √s_i`; the Householder reflection `H_i` maps
//!    `V_i⁽ˢ⁾ᵀ 1` to `α_i 1_s`; the `s_i` weight vectors are the columns of
//!    `W_i = V_i⁽ˢ⁾ H_i + (1 − α_i) w_i 1_sᵀ`, each summing to one.
//! 6. **Alignment matrix.** `Φ = Σ_i Ŵ_i Ŵ_iᵀ`, where `Ŵ_i` (`n × s_i`) is
//!    `W_i` on the rows `N(i)` and `−1` on row `i`. `Φ` is sparse, symmetric
//!    positive semi-definite, and `Φ 1 = 0` exactly (each column of `W_i`
//!    sums to one), so the constant vector is deflated explicitly.
//! 7. **Bottom eigenvectors.** The embedding is the two eigenvectors of `Φ`
//!    with the smallest eigenvalues in `1⊥`, scaled by `√n` (zero mean, unit
//!    covariance). Up to 48 points (measured crossover): a dense
//!    self-adjoint eigen-decomposition of
//!    `Φ + c 11ᵀ/n` (faer), `c ≥ λ_max(Φ)` moving the constant vector to the
//!    top. Large sets: block subspace iteration on the shift-inverted,
//!    deflated operator `P (Φ + σI)⁻¹ P` (`P = I − 11ᵀ/n`, sparse Cholesky of
//!    faer, `σ = 10⁻¹² ‖Φ‖_∞`, raised if the factorisation fails) with a
//!    Rayleigh–Ritz step on `Φ` itself; converged when
//!    `‖Φx − θx‖ ≤ eigen_tol · ‖Φ‖_∞` for both vectors (a backward-error
//!    test, attainable whatever the shift).
//!
//! # Failure modes reported, never panicking
//!
//! Fewer than `k + 1` points, `k < d + 1`, an input dimension below 2,
//! non-finite or overflowing coordinates, coincident points, a disconnected `k`-NN graph
//! (separate clusters: the bottom eigenvectors would be cluster indicators,
//! a degenerate embedding), invalid options, and eigen-solver failures.

//!
//! # Files
//!
//! `neighbours.rs` finds the `k` nearest neighbours and checks them
//! (duplicates, connectivity); `local.rs` solves the local Gram eigenproblems
//! and builds each point's block `Ŵ_i Ŵ_iᵀ` (steps 2–5); `alignment.rs`
//! assembles them into the sparse `Φ` (step 6); `eigen.rs` finds its bottom
//! eigenvectors (step 7). This file holds the options, the errors and the
//! entry points.

mod alignment;
mod eigen;
mod local;
mod neighbours;
#[cfg(test)]
mod tests;

use std::time::{Duration, Instant};

use alignment::assemble;
use eigen::{SUBSPACE_BLOCK, dense_bottom, sparse_bottom};
use local::local_blocks;
use neighbours::{check_connected, check_duplicates, dist2, k_nearest_neighbours};

/// Dimension of the embedding (the manifold dimension `d`).
pub const EMBEDDING_DIM: usize = 2;
/// Which eigen-solver computes the bottom eigenvectors of `Φ`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum EigenSolver {
    /// Dense up to [`MlleOptions::dense_max_points`] points, sparse above.
    #[default]
    Auto,
    /// Dense self-adjoint eigen-decomposition (`O(n³)` time, `O(n²)` memory).
    Dense,
    /// Shift-invert subspace iteration with a sparse Cholesky factorisation.
    /// Needs more than 8 points.
    Sparse,
}

/// How the two embedding coordinates are scaled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Normalisation {
    /// The eigenvectors as they come: zero mean, unit covariance (MODEL.md
    /// §13, scikit-learn up to the factor `√n`). The image of a surface is
    /// then stretched or squeezed anisotropically (a half-cylinder 11 long
    /// and 15.7 around becomes a square), which changes the planar Delaunay
    /// triangulation of near-cocircular points and the quality `q` of §7.
    #[default]
    UnitCovariance,
    /// After the unit-covariance embedding, the symmetric positive definite
    /// 2×2 map `A` that best matches the neighbour distances is applied:
    /// `G = AᵀA` minimises `Σ_{i, j∈N(i)} (Δyᵀ G Δy / |Δx|² − 1)²` (linear
    /// least squares in the three entries of `G`). The embedding of a
    /// developable surface is then close to isometric. Falls back to
    /// `UnitCovariance` if the fitted `G` is not positive definite.
    NeighbourDistances,
}

/// Parameters of [`mlle`]. `Default` gives scikit-learn's values.
#[derive(Clone, Debug, PartialEq)]
pub struct MlleOptions {
    /// Regularisation of the local Gram matrices: `r_i = reg · trace(G_i)`.
    /// scikit-learn's default `1e-3`; must be finite and `> 0`.
    pub reg: f64,
    /// Below this norm the Householder vector is taken as zero (`H_i = I`);
    /// scikit-learn's `modified_tol = 1e-12`.
    pub modified_tol: f64,
    /// Convergence of the sparse eigen-solver: `‖Φx − θx‖ ≤ eigen_tol ·
    /// ‖Φ‖_∞` for both embedding vectors. Default `1e-10`; must be `> 0`.
    pub eigen_tol: f64,
    /// Largest number of subspace iterations of the sparse eigen-solver.
    pub max_iter: usize,
    /// Eigen-solver choice.
    pub eigen_solver: EigenSolver,
    /// With [`EigenSolver::Auto`], the largest point count solved densely.
    pub dense_max_points: usize,
    /// Two points closer than `duplicate_tol` times the diagonal of the
    /// bounding box are reported as duplicates. Default `1e-12`; `>= 0`.
    pub duplicate_tol: f64,
    /// Scaling of the embedding coordinates.
    pub normalisation: Normalisation,
}

impl Default for MlleOptions {
    fn default() -> Self {
        Self {
            reg: 1e-3,
            modified_tol: 1e-12,
            eigen_tol: 1e-10,
            max_iter: 300,
            eigen_solver: EigenSolver::Auto,
            dense_max_points: 48,
            duplicate_tol: 1e-12,
            normalisation: Normalisation::UnitCovariance,
        }
    }
}

/// Why an embedding could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EmbeddingError {
    /// MLLE with `k` neighbours needs at least `k + 1` points.
    #[error("MLLE with k = {k} neighbours needs at least k + 1 = {needed} points, got {got}")]
    TooFewPoints {
        /// Number of neighbours asked for.
        k: usize,
        /// Points needed (`k + 1`).
        needed: usize,
        /// Points given.
        got: usize,
    },
    /// `k` is too small for a 2D embedding.
    #[error("k = {k} neighbours is out of range: a {dim}-dimensional embedding needs k >= {min}")]
    InvalidNeighbourCount {
        /// Number of neighbours asked for.
        k: usize,
        /// Smallest admissible `k` (`d + 1`).
        min: usize,
        /// Output dimension `d`.
        dim: usize,
    },
    /// The input points have fewer coordinates than the embedding.
    #[error("input dimension {input} is below the embedding dimension {output}")]
    InputDimensionTooSmall {
        /// Input dimension `D`.
        input: usize,
        /// Output dimension `d`.
        output: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("coordinate {axis} of point {index} is not finite ({value})")]
    NonFiniteCoordinate {
        /// Index of the point.
        index: usize,
        /// Index of the coordinate.
        axis: usize,
        /// The offending value.
        value: f64,
    },
    /// The coordinates are finite but so large that squared distances
    /// overflow `f64`.
    #[error("the coordinates are too large: squared distances overflow f64 (rescale the points)")]
    CoordinatesTooLarge,
    /// Two points coincide (their local Gram matrices would be singular and
    /// the embedding would put them at the same place).
    #[error(
        "points {first} and {second} coincide (distance {distance:e} <= tolerance {tolerance:e})"
    )]
    DuplicatePoints {
        /// Smaller index of the pair.
        first: usize,
        /// Larger index of the pair.
        second: usize,
        /// Their distance.
        distance: f64,
        /// The absolute tolerance used.
        tolerance: f64,
    },
    /// The symmetrised `k`-nearest-neighbour graph is not connected: the
    /// points form separate clusters, `Φ` is block diagonal, and its bottom
    /// eigenvectors would be cluster indicators (a degenerate embedding).
    #[error(
        "the {k}-nearest-neighbour graph is disconnected: {components} components \
         (largest {largest} points, smallest {smallest}); the embedding would be degenerate"
    )]
    DisconnectedNeighbourhoodGraph {
        /// Number of neighbours.
        k: usize,
        /// Number of connected components.
        components: usize,
        /// Size of the largest component.
        largest: usize,
        /// Size of the smallest component.
        smallest: usize,
    },
    /// An option is out of its range.
    #[error("invalid option {name} = {value}: {reason}")]
    InvalidOption {
        /// Field name in [`MlleOptions`].
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is required.
        reason: &'static str,
    },
    /// The eigen-solver failed or did not converge.
    #[error("the {solver} eigen-solver did not converge: {detail}")]
    EigenSolverFailed {
        /// `"dense"`, `"sparse"` or `"local"` (a local Gram matrix).
        solver: &'static str,
        /// What happened.
        detail: String,
    },
}

/// Which solver produced the embedding.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SolverUsed {
    /// Dense self-adjoint eigen-decomposition.
    Dense,
    /// Sparse shift-invert subspace iteration.
    Sparse,
}

/// Wall-clock time of the phases of [`mlle_detailed`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MlleTimings {
    /// Validation, nearest neighbours, duplicate and connectivity checks.
    pub neighbours: Duration,
    /// Local Gram eigen-decompositions, weights and local blocks of `Φ`.
    pub weights: Duration,
    /// Assembly of the sparse `Φ`.
    pub assembly: Duration,
    /// Bottom eigenvectors (factorisation and iterations, or dense solve).
    pub eigen: Duration,
    /// Part of `eigen` spent in the sparse Cholesky factorisation (symbolic
    /// and numeric; zero for the dense solver).
    pub factorisation: Duration,
}

/// The embedding with diagnostics.
#[derive(Clone, Debug)]
pub struct MlleOutput {
    /// Embedded points, zero mean; unit covariance unless
    /// [`MlleOptions::normalisation`] says otherwise.
    pub embedding: Vec<[f64; 2]>,
    /// Neighbours: those of point `i` are `neighbours[i*k..(i+1)*k]`,
    /// nearest first.
    pub neighbours: Vec<usize>,
    /// The two eigenvalues of `Φ` belonging to the embedding coordinates.
    pub eigenvalues: [f64; 2],
    /// Largest `‖Φx − θx‖ / ‖Φ‖_∞` of the two embedding vectors.
    pub relative_residual: f64,
    /// Solver used.
    pub solver: SolverUsed,
    /// Subspace iterations (0 for the dense solver).
    pub iterations: usize,
    /// Stored entries of `Φ` (both triangles).
    pub nnz: usize,
    /// Time per phase.
    pub timings: MlleTimings,
}

/// Embeds `points` (in ℝᴰ, `D ≥ 2`) in the plane by MLLE with `k`
/// neighbours; returns one 2D point per input point, in input order (zero
/// mean, unit covariance by default; the embedding is defined up to an
/// orthogonal transform, and is deterministic for a given input).
///
/// ```text
/// let xy = mlle(&points3d, 8, &MlleOptions::default())?;
/// ```
pub fn mlle<const D: usize>(
    points: &[[f64; D]],
    k: usize,
    options: &MlleOptions,
) -> Result<Vec<[f64; 2]>, EmbeddingError> {
    mlle_detailed(points, k, options).map(|out| out.embedding)
}

/// As [`mlle`], with the neighbours, eigenvalues, residual and timings.
pub fn mlle_detailed<const D: usize>(
    points: &[[f64; D]],
    k: usize,
    options: &MlleOptions,
) -> Result<MlleOutput, EmbeddingError> {
    let d = EMBEDDING_DIM;
    let t0 = Instant::now();
    validate_options(options)?;
    if D < d {
        return Err(EmbeddingError::InputDimensionTooSmall {
            input: D,
            output: d,
        });
    }
    if k < d + 1 {
        return Err(EmbeddingError::InvalidNeighbourCount {
            k,
            min: d + 1,
            dim: d,
        });
    }
    let n = points.len();
    if n < k + 1 {
        return Err(EmbeddingError::TooFewPoints {
            k,
            needed: k + 1,
            got: n,
        });
    }
    for (index, p) in points.iter().enumerate() {
        for (axis, &value) in p.iter().enumerate() {
            if !value.is_finite() {
                return Err(EmbeddingError::NonFiniteCoordinate { index, axis, value });
            }
        }
    }
    if options.eigen_solver == EigenSolver::Sparse && n <= SUBSPACE_BLOCK {
        return Err(EmbeddingError::InvalidOption {
            name: "eigen_solver",
            value: n as f64,
            reason: "the sparse solver needs more than 8 points",
        });
    }

    let (neighbours, dist2) = k_nearest_neighbours(points, k);
    check_duplicates(points, k, &neighbours, &dist2, options.duplicate_tol)?;
    check_connected(n, k, &neighbours)?;
    let t1 = Instant::now();

    let blocks = local_blocks(points, k, &neighbours, options, false)?;
    let t2 = Instant::now();

    let phi = assemble(n, k, &neighbours, &blocks);
    drop(blocks);
    let t3 = Instant::now();

    let use_dense = match options.eigen_solver {
        EigenSolver::Dense => true,
        EigenSolver::Sparse => false,
        EigenSolver::Auto => n <= options.dense_max_points.max(SUBSPACE_BLOCK),
    };
    let bottom = if use_dense {
        dense_bottom(&phi)?
    } else {
        sparse_bottom(&phi, options)?
    };
    let t4 = Instant::now();

    let scale = (n as f64).sqrt();
    let mut embedding: Vec<[f64; 2]> = (0..n)
        .map(|i| [scale * bottom.vectors[i], scale * bottom.vectors[n + i]])
        .collect();
    if options.normalisation == Normalisation::NeighbourDistances
        && let Some(a) = neighbour_metric(points, &embedding, k, &neighbours)
    {
        for y in embedding.iter_mut() {
            *y = [
                a[0][0] * y[0] + a[0][1] * y[1],
                a[1][0] * y[0] + a[1][1] * y[1],
            ];
        }
    }
    Ok(MlleOutput {
        embedding,
        neighbours,
        eigenvalues: bottom.values,
        relative_residual: bottom.relative_residual,
        solver: if use_dense {
            SolverUsed::Dense
        } else {
            SolverUsed::Sparse
        },
        iterations: bottom.iterations,
        nnz: phi.matrix.compute_nnz(),
        timings: MlleTimings {
            neighbours: t1 - t0,
            weights: t2 - t1,
            assembly: t3 - t2,
            eigen: t4 - t3,
            factorisation: bottom.factorisation,
        },
    })
}

fn validate_options(o: &MlleOptions) -> Result<(), EmbeddingError> {
    let bad = |name, value, reason| {
        Err(EmbeddingError::InvalidOption {
            name,
            value,
            reason,
        })
    };
    if !(o.reg.is_finite() && o.reg > 0.0) {
        return bad("reg", o.reg, "must be finite and > 0");
    }
    if !(o.modified_tol.is_finite() && o.modified_tol >= 0.0) {
        return bad("modified_tol", o.modified_tol, "must be finite and >= 0");
    }
    if !(o.eigen_tol.is_finite() && o.eigen_tol > 0.0) {
        return bad("eigen_tol", o.eigen_tol, "must be finite and > 0");
    }
    if o.max_iter == 0 {
        return bad("max_iter", 0.0, "must be >= 1");
    }
    if !(o.duplicate_tol.is_finite() && o.duplicate_tol >= 0.0) {
        return bad("duplicate_tol", o.duplicate_tol, "must be finite and >= 0");
    }
    Ok(())
}

/// The symmetric square root `A` of the 2×2 metric `G` fitted to the
/// neighbour distances (see [`Normalisation::NeighbourDistances`]), or
/// `None` if `G` is not positive definite.
fn neighbour_metric<const D: usize>(
    points: &[[f64; D]],
    emb: &[[f64; 2]],
    k: usize,
    neighbours: &[usize],
) -> Option<[[f64; 2]; 2]> {
    let mut ata = [[0.0f64; 3]; 3];
    let mut atb = [0.0f64; 3];
    for i in 0..points.len() {
        for &j in &neighbours[i * k..(i + 1) * k] {
            let l2 = dist2(&points[i], &points[j]);
            let (u0, u1) = (emb[j][0] - emb[i][0], emb[j][1] - emb[i][1]);
            let row = [u0 * u0 / l2, 2.0 * u0 * u1 / l2, u1 * u1 / l2];
            for a in 0..3 {
                for b in 0..3 {
                    ata[a][b] += row[a] * row[b];
                }
                atb[a] += row[a];
            }
        }
    }
    // Cramer's rule on the 3×3 normal equations.
    let det3 = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let det = det3(&ata);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let mut g = [0.0; 3];
    for c in 0..3 {
        let mut m = ata;
        for r in 0..3 {
            m[r][c] = atb[r];
        }
        g[c] = det3(&m) / det;
    }
    // Eigen-decomposition of [[g0, g1], [g1, g2]].
    let (a, b, c) = (g[0], g[1], g[2]);
    let mean = 0.5 * (a + c);
    let rad = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (mean + rad, mean - rad);
    if l2.is_nan() || l2 <= 0.0 || !l1.is_finite() {
        return None;
    }
    let theta = 0.5 * (2.0 * b).atan2(a - c);
    let (sn, cs) = theta.sin_cos();
    let (s1, s2) = (l1.sqrt(), l2.sqrt());
    // A = Q diag(s1, s2) Qᵀ with Q = [[cs, -sn], [sn, cs]].
    Some([
        [cs * cs * s1 + sn * sn * s2, cs * sn * (s1 - s2)],
        [cs * sn * (s1 - s2), sn * sn * s1 + cs * cs * s2],
    ])
}
