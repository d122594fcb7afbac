//! The map's force problems: the consistent minimum-norm correction of
//! the transferred forces, bounded at the largest compression any rest
//! length gives by an active set; and the source's published formulation.

use super::columns::{Column, force_residual, imbalance};
use super::gram::{Gram, solve_normal_equations};
use super::regularisation::{Prior, Regularisation, Sample};
use super::{MapError, MapVariant};
use crate::solver::{FactorStorage, OrderingState};

/// Most rounds of the bounded map's active set (each pins at least one bar).
const MAX_ACTIVE_SET_ROUNDS: usize = 50;

/// What one mapping problem gives.
pub(super) struct Forces {
    /// Per bar: `(rest length, clamped)`.
    pub rests: Vec<(f64, bool)>,
    /// Whether the bars matched the target (relative residual ≤ 1e-9).
    pub consistent: bool,
    /// The regularised map: the relative weight `a` its criterion chose.
    pub weight: Option<f64>,
    /// `‖c − B f‖` over all DOFs: the imbalance the bars' forces leave.
    pub imbalance: f64,
}

/// One mapping problem: bars `cols` match `target` (over all DOFs).
///
/// `previous` holds the previous Gram analysis of this kind of problem (its
/// ordering is inherited) and receives this one's.
pub(super) fn solve_forces(
    cols: &[Column],
    target: &[f64],
    variant: MapVariant,
    previous: &mut Option<OrderingState>,
    storage: &mut FactorStorage,
) -> Result<Forces, MapError> {
    let ndofs = target.len();
    match variant {
        MapVariant::Consistent | MapVariant::Regularised(_) => {
            // f_ref: the static force each bar has now
            let f_ref: Vec<f64> = cols
                .iter()
                .map(|c| c.law.static_tension(c.length).unwrap_or(0.0))
                .collect();
            // the largest compression any rest length gives (at L = 2l)
            let f_min: Vec<f64> = cols
                .iter()
                .map(|c| -c.law.stiffness() / (4.0 * c.length))
                .collect();
            let regularisation = match variant {
                MapVariant::Regularised(r) => Some(r),
                _ => None,
            };
            // the measure of a force change: every force alike (minimum
            // norm), or the stiffness-weighted change of the rest length
            // that makes it
            let weights: Vec<f64> = match regularisation.map(|r| r.prior) {
                None | Some(Prior::Forces) => vec![1.0; cols.len()],
                Some(Prior::RestLengths) => cols.iter().map(rest_length_weight).collect(),
            };
            // the correction, bounded by an active set: a bar whose force
            // falls below its bound is pinned there and the others
            // re-solved, until no free bar violates its bound
            let mut f = f_ref.clone();
            let mut pinned = vec![false; cols.len()];
            let mut gram = Gram::new(cols, ndofs, previous.as_ref(), std::mem::take(storage))?;
            let mut alpha = None;
            let mut weight = None;
            for _ in 0..MAX_ACTIVE_SET_ROUNDS {
                if pinned.iter().all(|&p| p) {
                    break;
                }
                // rhs = c − B f
                let mut rhs = target.to_vec();
                for (c, &fc) in cols.iter().zip(&f) {
                    for &(r, v) in &c.rows {
                        rhs[r] -= v * fc;
                    }
                }
                gram.assemble(cols, &pinned, &weights);
                if let (Some(Regularisation { criterion, .. }), None) = (regularisation, alpha) {
                    // the weight, chosen once on the unbounded problem (relative
                    // to 1 when no bar can change: the correction is then 0)
                    let scale = Some(gram.scale()).filter(|&s| s > 0.0).unwrap_or(1.0);
                    let a = criterion.choose(|a| {
                        let lambda = gram.solve(cols, &pinned, &weights, &rhs, Some(a * scale))?;
                        Ok(sample(cols, &weights, &lambda, &rhs))
                    })?;
                    weight = Some(a);
                    alpha = Some(a * scale);
                }
                let lambda = gram.solve(cols, &pinned, &weights, &rhs, alpha)?;
                let mut violated = false;
                for (j, c) in cols.iter().enumerate() {
                    if pinned[j] {
                        continue;
                    }
                    f[j] += weights[j] * c.rows.iter().map(|&(r, v)| v * lambda[r]).sum::<f64>();
                    if f[j] < f_min[j] {
                        (f[j], pinned[j], violated) = (f_min[j], true, true);
                    }
                }
                if !violated {
                    break;
                }
            }
            *previous = gram.chol.ordering_state();
            *storage = gram.chol.take_storage();
            let consistent = force_residual(cols, &f, target) <= 1e-9;
            // a pinned bar sits at the bound: reported like a clamped one
            let rests = cols
                .iter()
                .zip(&f)
                .zip(&pinned)
                .map(|((c, &fc), &p)| {
                    c.law
                        .rest_for_tension(fc, c.length)
                        .map_or((c.length, true), |(rest, clamped)| (rest, clamped || p))
                })
                .collect();
            Ok(Forces {
                rests,
                consistent,
                weight,
                imbalance: imbalance(cols, &f, target),
            })
        }
        MapVariant::Source => {
            // A θ = b with A = B diag(k l), b = c + B k; (AᵀA + λ_L I) θ = Aᵀ b + λ_L / l
            const LAMBDA_L: f64 = 1e-12;
            let k: Vec<f64> = cols.iter().map(|c| c.law.stiffness()).collect();
            let mut b = target.to_vec();
            for (c, &kc) in cols.iter().zip(&k) {
                for &(r, v) in &c.rows {
                    b[r] += v * kc;
                }
            }
            // rows of A by DOF: (bar, value)
            let mut by_dof: Vec<Vec<(usize, f64)>> = vec![Vec::new(); ndofs];
            for (j, (c, &kc)) in cols.iter().zip(&k).enumerate() {
                for &(r, v) in &c.rows {
                    by_dof[r].push((j, v * kc * c.length));
                }
            }
            let mut rhs: Vec<f64> = cols.iter().map(|c| LAMBDA_L / c.length).collect();
            for (row, br) in by_dof.iter().zip(&b) {
                for &(j, a) in row {
                    rhs[j] += a * br;
                }
            }
            // the source solves its normal equations once, as published
            solve_normal_equations(cols.len(), &by_dof, LAMBDA_L, &mut rhs)?;
            // the simplified traction of the source's own model
            let f: Vec<f64> = cols
                .iter()
                .zip(&rhs)
                .zip(&k)
                .map(|((c, &th), &kc)| kc * (c.length * th - 1.0))
                .collect();
            let consistent = force_residual(cols, &f, target) <= 1e-9;
            let rests = cols
                .iter()
                .zip(&rhs)
                .map(|(c, &theta)| {
                    if theta > 0.0 && theta.is_finite() {
                        (1.0 / theta, false)
                    } else {
                        (c.law.committed_rest().unwrap_or(c.length), true)
                    }
                })
                .collect();
            Ok(Forces {
                rests,
                consistent,
                weight: None,
                imbalance: imbalance(cols, &f, target),
            })
        }
    }
}

/// `W`'s entry for a bar: a force change `δf` needs the rest-length change
/// `δL = δf / (∂f/∂L)`, which costs `½ (k/L²) δL²` (the bar's axial
/// stiffness on the eigenstrain), so `‖δf‖²_(W⁻¹)` with
/// `W = (∂f/∂L)² / (k/L²) = (k/L²)(2l/L − 1)²` for `f = k(l/L − 1)/L`. A
/// bar at the compression bound (`L = 2l`) cannot change its force: 0.
fn rest_length_weight(c: &Column) -> f64 {
    let k = c.law.stiffness();
    match c.law.committed_rest() {
        Some(rest) if k > 0.0 && rest > 0.0 => {
            let d = 2.0 * c.length / rest - 1.0;
            k / (rest * rest) * d * d
        }
        _ => 0.0,
    }
}

/// The imbalance `‖r − B δf‖` the correction `δf = W Bᵀ λ` leaves, and its
/// rest-length change `‖δf‖_(W⁻¹)` (bars of weight 0 do not change).
fn sample(cols: &[Column], weights: &[f64], lambda: &[f64], rhs: &[f64]) -> Sample {
    let mut left = rhs.to_vec();
    let mut change = 0.0;
    for (c, &w) in cols.iter().zip(weights) {
        let s: f64 = c.rows.iter().map(|&(r, v)| v * lambda[r]).sum();
        let df = w * s;
        change += w * s * s;
        c.rows.iter().for_each(|&(r, v)| left[r] -= v * df);
    }
    Sample {
        imbalance: super::norm(&left),
        change: change.sqrt(),
    }
}
