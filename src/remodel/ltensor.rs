//! The L-tensor of a node (spec §8, §13): the symmetric tensor that best
//! maps each of its bar directions to that bar's rest length, used to give
//! bars born in a topology change a rest length consistent with their
//! neighbourhood. The same least-squares problem in the plane (2×2) and in
//! space (3×3), solved with nalgebra's Cholesky factorisation.

use monolayer_elements::nalgebra::{DMatrix, DVector, SMatrix, SVector};

/// Why a node has no L-tensor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LTensorError {
    /// The node's bar directions do not span the space (fewer than
    /// `D(D+1)/2` independent conditions, e.g. coplanar bars in 3D): the
    /// tensor is not unique.
    #[error(
        "the bar directions at the node do not span the space ({bars} bars): its L-tensor is not unique"
    )]
    RankDeficient {
        /// The bars at the node.
        bars: usize,
    },
}

/// The symmetric `D×D` tensor `𝐋` minimising `½ Σ_j ‖𝐋 n_j − L_j n_j‖²`
/// over unit directions `n_j` with rest lengths `L_j` (`bars`: direction,
/// rest length; directions need not be unit, they are normalised; zero
/// ones are skipped). The unknowns are the `D(D+1)/2` entries of the upper
/// triangle; the normal equations are solved by Cholesky, and a system
/// whose smallest pivot is below `1e-10` of its largest is rank-deficient.
pub fn fit<const D: usize>(
    bars: &[(SVector<f64, D>, f64)],
) -> Result<SMatrix<f64, D, D>, LTensorError> {
    // unknown k ↔ entry (r, c), r ≤ c
    let entries: Vec<(usize, usize)> = (0..D).flat_map(|r| (r..D).map(move |c| (r, c))).collect();
    let m = entries.len();
    let mut normal = DMatrix::<f64>::zeros(m, m);
    let mut rhs = DVector::<f64>::zeros(m);
    let mut used = 0;
    for (d, rest) in bars {
        let l = d.norm();
        if !(l > 0.0 && rest.is_finite()) {
            continue;
        }
        used += 1;
        let n = d / l;
        // (𝐋 n)_i = Σ_k A_ik θ_k: row i of the design matrix
        let mut a = DMatrix::<f64>::zeros(D, m);
        for (k, &(r, c)) in entries.iter().enumerate() {
            a[(r, k)] += n[c];
            if r != c {
                a[(c, k)] += n[r];
            }
        }
        normal += a.transpose() * &a;
        let target = DVector::from_iterator(D, n.iter().map(|v| rest * v));
        rhs += a.transpose() * target;
    }
    let rank_deficient = LTensorError::RankDeficient { bars: used };
    let scale = normal.diagonal().max();
    let chol = normal.clone().cholesky().ok_or(rank_deficient)?;
    let l = chol.l();
    let smallest = l
        .diagonal()
        .iter()
        .map(|v| v * v)
        .fold(f64::INFINITY, f64::min);
    if !(scale > 0.0 && smallest > 1e-10 * scale) {
        return Err(rank_deficient);
    }
    let theta = chol.solve(&rhs);
    let mut tensor = SMatrix::<f64, D, D>::zeros();
    for (k, &(r, c)) in entries.iter().enumerate() {
        tensor[(r, c)] = theta[k];
        tensor[(c, r)] = theta[k];
    }
    Ok(tensor)
}

/// Per node its L-tensor (`None` where [`fit`] finds it rank-deficient).
pub struct LTensors<const D: usize = 2> {
    tensors: Vec<Option<SMatrix<f64, D, D>>>,
}

impl<const D: usize> LTensors<D> {
    /// Fits each of `n` nodes' tensors to the bars `bars` (end nodes,
    /// current direction `x_j − x_i`, committed rest length).
    pub fn fit_bars(
        n: usize,
        bars: impl IntoIterator<Item = ([usize; 2], SVector<f64, D>, f64)>,
    ) -> Self {
        let mut at: Vec<Vec<(SVector<f64, D>, f64)>> = vec![Vec::new(); n];
        for ([i, j], d, rest) in bars {
            at[i].push((d, rest));
            at[j].push((d, rest));
        }
        let tensors = at.iter().map(|b| fit(b).ok()).collect();
        Self { tensors }
    }

    /// The tensor of node `i`, if its bars span the space.
    pub fn tensor(&self, i: usize) -> Option<SMatrix<f64, D, D>> {
        self.tensors.get(i).copied().flatten()
    }

    /// `L_ij = ½ (n·𝐋_i n + n·𝐋_j n)` along the direction `d` of a new bar
    /// `i–j` of current length `|d|`: one tensor alone where only one
    /// exists; the current length (a stress-free bar) where neither does,
    /// or where the projection is not positive (a least-squares tensor
    /// need not be positive definite) — the documented fallback.
    pub fn rest_length(&self, i: usize, j: usize, d: SVector<f64, D>) -> f64 {
        let l = d.norm();
        let n = d / l;
        let project = |t: SMatrix<f64, D, D>| n.dot(&(t * n));
        let rest = match (self.tensor(i), self.tensor(j)) {
            (Some(a), Some(b)) => 0.5 * (project(a) + project(b)),
            (Some(a), None) | (None, Some(a)) => project(a),
            (None, None) => l,
        };
        if rest.is_finite() && rest > 0.0 {
            rest
        } else {
            l
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use monolayer_elements::nalgebra::{Matrix3, Vector3};

    fn directions() -> Vec<Vector3<f64>> {
        // the 13 edge directions of a cube's neighbourhood (faces, edges,
        // corners): they span every symmetric tensor
        let mut d = Vec::new();
        for x in -1i32..=1 {
            for y in -1i32..=1 {
                for z in -1i32..=1 {
                    let v = Vector3::new(x as f64, y as f64, z as f64);
                    if v.norm() > 0.0 && (x, y, z) > (0, 0, 0) {
                        d.push(v);
                    }
                }
            }
        }
        d
    }

    #[test]
    fn a_uniform_tensor_is_recovered_exactly_in_3d() {
        // rest lengths L_j = n·𝐋 n of a uniform, anisotropic 𝐋 are fitted
        // exactly only if 𝐋 n = L_j n for each bar: true for 𝐋 = c I; an
        // anisotropic 𝐋 is the best fit of its own projections only in
        // the least-squares sense — check the isotropic one exactly and
        // the normal equations' residual for a general one
        let bars: Vec<_> = directions().into_iter().map(|d| (d * 1.7, 0.8)).collect();
        let t = fit::<3>(&bars).unwrap();
        assert_relative_eq!(t, Matrix3::identity() * 0.8, epsilon = 1e-13);
        // a general symmetric 𝐋: with L_j n_j = 𝐋 n_j impossible, the fit
        // minimises; its gradient (the normal equations) vanishes
        let target = Matrix3::new(1.0, 0.2, -0.1, 0.2, 0.7, 0.05, -0.1, 0.05, 1.3);
        let bars: Vec<_> = directions()
            .into_iter()
            .map(|d| {
                let n = d.normalize();
                (d, n.dot(&(target * n)))
            })
            .collect();
        let t = fit::<3>(&bars).unwrap();
        let mut gradient = Matrix3::zeros();
        for (d, rest) in &bars {
            let n = d.normalize();
            let r = t * n - n * *rest;
            gradient += r * n.transpose() + n * r.transpose();
        }
        assert!(gradient.norm() < 1e-12, "{gradient}");
        assert_relative_eq!(t, t.transpose(), epsilon = 0.0);
    }

    #[test]
    fn a_uniform_tensor_is_recovered_exactly_in_2d() {
        let bars: Vec<_> = [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -0.5]]
            .iter()
            .map(|d| (SVector::<f64, 2>::from(*d), 0.6))
            .collect();
        let t = fit::<2>(&bars).unwrap();
        assert_relative_eq!(t, SMatrix::<f64, 2, 2>::identity() * 0.6, epsilon = 1e-13);
    }

    #[test]
    fn coplanar_bars_in_3d_are_rank_deficient_and_fall_back_to_the_length() {
        // every direction in the plane z = 0: the zz, xz, yz entries are
        // undetermined
        let bars: Vec<_> = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
            [1.0, -2.0, 0.0],
        ]
        .iter()
        .map(|d| (Vector3::from(*d), 0.9))
        .collect();
        assert_eq!(
            fit::<3>(&bars),
            Err(LTensorError::RankDeficient { bars: 4 })
        );
        let tensors = LTensors::<3>::fit_bars(3, bars.iter().map(|(d, r)| ([0, 1], *d, *r)));
        assert!(tensors.tensor(0).is_none());
        // neither end has a tensor: a new bar 0–2 is born stress-free
        let d = Vector3::new(0.0, 0.0, 2.5);
        assert_relative_eq!(tensors.rest_length(0, 2, d), 2.5, epsilon = 0.0);
        assert_eq!(fit::<3>(&[]), Err(LTensorError::RankDeficient { bars: 0 }));
    }
}
