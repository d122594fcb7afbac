//! The regularised map ([`super::MapVariant::Regularised`]): the force
//! correction `δf` of the transferred forces minimises
//! `‖B δf − r‖² + α ‖δf‖²_(W⁻¹)` — the imbalance it leaves against the
//! size of the change, measured by a [`Prior`] — and `α` is not a solver
//! constant but follows from a stated [`Criterion`], searched over
//! `α = a · s`, `a ∈ [10⁻¹⁰, 10²]`, `s` the mean diagonal of `B W Bᵀ`.
//! What a near-mechanism of the new bars could match only with large
//! forces is then left to Newton, by a rule of the problem rather than of
//! the linear solver (docs/STABILITY.md, "The map's regularisation").

use super::MapError;

/// A regularised map's prior and criterion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Regularisation {
    /// What a change costs.
    pub prior: Prior,
    /// How its weight is chosen.
    pub criterion: Criterion,
}

impl Regularisation {
    /// The wound scenes' map: the minimum-norm map's measure of a change
    /// (so that the regularisation alone differs), and Morozov's
    /// conventional factor `τ = 1.1` — on S7 over 5 seeds it ran every
    /// full and split map through, with the fewest and the least scattered
    /// Newton iterations of the settings measured (docs/STABILITY.md).
    pub const WOUND: Regularisation = Regularisation {
        prior: Prior::Forces,
        criterion: Criterion::Discrepancy(Criterion::DEFAULT_FACTOR),
    };
}

/// What a force change of the map costs (the norm `‖δf‖_(W⁻¹)`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prior {
    /// Every bar's force change alike (`W = I`): the minimum-norm map's
    /// measure, so that the regularised map differs from it only in how it
    /// treats near-mechanisms.
    Forces,
    /// The change of the transferred rest lengths, weighted by the bars'
    /// axial stiffness: `½ Σ (k/L²) δL²`, the energy of the eigenstrain the
    /// change imposes (linearised: `W = (k/L²)(2l/L − 1)²`). Stiff bars
    /// then take the correction.
    RestLengths,
}

/// How the regularised map's weight is chosen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Criterion {
    /// The corner of the L-curve: on the curve `(ln ρ(α), ln η(α))`
    /// (imbalance left, size of the change), sampled at 4 points per
    /// decade, the point of largest curvature where it turns from falling
    /// (a near-mechanism's change shrinking at a constant imbalance) to
    /// flat (the imbalance growing at a constant change) — when that turn
    /// is tighter than a radius of one e-fold; a curve with no such corner
    /// has no near-mechanism to damp, and the smallest weight is taken.
    LCurve,
    /// Morozov's discrepancy principle, the noise level being what no
    /// force of the new bars can carry: the largest weight whose imbalance
    /// left is at most `τ ρ₀` (`τ > 1`, the value), `ρ₀` the imbalance at
    /// the smallest weight. A consistent problem has `ρ₀ ≈ 10⁻¹⁰ ‖r‖` and
    /// is matched; an infeasible one keeps its unavoidable imbalance and
    /// gives up `τ − 1` of it more to damp the near-mechanisms, whose exact
    /// match would need large forces for little gain.
    Discrepancy(f64),
}

/// Smallest and largest relative weight `a` searched (decades).
const LOG_A: (f64, f64) = (-10.0, 2.0);

/// L-curve samples per decade.
const PER_DECADE: f64 = 4.0;

/// The least curvature of an L-curve corner (a radius of one e-fold).
const MIN_CORNER_CURVATURE: f64 = 1.0;

/// Bisection steps of the discrepancy principle (a precision of
/// `12 / 2¹⁶` decades).
const BISECTIONS: usize = 16;

/// One sample: the imbalance left `ρ` and the rest-length change `η`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Sample {
    pub imbalance: f64,
    pub change: f64,
}

impl Criterion {
    /// The discrepancy principle's factor `τ` when none is given.
    pub const DEFAULT_FACTOR: f64 = 1.1;

    /// Checks the criterion's parameter.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Criterion::LCurve => Ok(()),
            Criterion::Discrepancy(tau) if tau > 1.0 && tau.is_finite() => Ok(()),
            Criterion::Discrepancy(tau) => Err(format!(
                "the discrepancy factor must be a number > 1, got {tau}"
            )),
        }
    }

    /// The relative weight `a` the criterion picks, given `eval(a)`.
    pub(super) fn choose(
        &self,
        mut eval: impl FnMut(f64) -> Result<Sample, MapError>,
    ) -> Result<f64, MapError> {
        let a = |t: f64| 10f64.powf(t);
        match *self {
            Criterion::Discrepancy(tau) => {
                let allowed = tau * eval(a(LOG_A.0))?.imbalance;
                if eval(a(LOG_A.1))?.imbalance <= allowed {
                    return Ok(a(LOG_A.1));
                }
                // ρ grows with α: bisect for the largest that stays within
                let (mut lo, mut hi) = LOG_A;
                for _ in 0..BISECTIONS {
                    let mid = 0.5 * (lo + hi);
                    if eval(a(mid))?.imbalance <= allowed {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                Ok(a(lo))
            }
            Criterion::LCurve => {
                let n = ((LOG_A.1 - LOG_A.0) * PER_DECADE).round() as usize + 1;
                let h = 1.0 / PER_DECADE;
                let mut pts = Vec::with_capacity(n);
                for k in 0..n {
                    let s = eval(a(LOG_A.0 + k as f64 * h))?;
                    // a point with nothing left or nothing changed is at
                    // an end of the curve
                    pts.push((
                        s.imbalance.max(f64::MIN_POSITIVE).ln(),
                        s.change.max(f64::MIN_POSITIVE).ln(),
                    ));
                }
                // the corner turns the curve from downwards (change
                // falling) to rightwards (imbalance growing): the largest
                // positive signed curvature, if tight enough
                let mut best = (MIN_CORNER_CURVATURE, LOG_A.0);
                for k in 1..n - 1 {
                    let (x0, y0) = pts[k - 1];
                    let (x1, y1) = pts[k];
                    let (x2, y2) = pts[k + 1];
                    let (dx, dy) = ((x2 - x0) / (2.0 * h), (y2 - y0) / (2.0 * h));
                    let (ddx, ddy) = (
                        (x2 - 2.0 * x1 + x0) / (h * h),
                        (y2 - 2.0 * y1 + y0) / (h * h),
                    );
                    let speed = (dx * dx + dy * dy).powf(1.5);
                    if speed > 0.0 {
                        let kappa = (dx * ddy - dy * ddx) / speed;
                        if kappa > best.0 {
                            best = (kappa, LOG_A.0 + k as f64 * h);
                        }
                    }
                }
                Ok(a(best.1))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A problem with one well-determined mode (`σ = 1`, `r = 1`), one
    /// near-mechanism (`σ = 10⁻⁸`, `r = 0.1`) and a part no force carries
    /// (0.3): `ρ(α)² = 0.3² + Σ (α r/(σ + α))²`, `η² = Σ σ r²/(σ + α)²`.
    fn toy(a: f64) -> Result<Sample, MapError> {
        let modes = [(1.0, 1.0), (1e-8, 0.1)];
        let rho2: f64 = 0.09
            + modes
                .iter()
                .map(|(s, r)| (a * r / (s + a)).powi(2))
                .sum::<f64>();
        let eta2: f64 = modes.iter().map(|(s, r)| s * r * r / (s + a).powi(2)).sum();
        Ok(Sample {
            imbalance: rho2.sqrt(),
            change: eta2.sqrt(),
        })
    }

    /// A consistent problem: one well-determined mode, nothing that no
    /// force carries.
    fn consistent(a: f64) -> Result<Sample, MapError> {
        Ok(Sample {
            imbalance: a / (1.0 + a),
            change: 1.0 / (1.0 + a),
        })
    }

    #[test]
    fn the_discrepancy_principle_leaves_tau_times_the_unavoidable_imbalance() {
        let a = Criterion::Discrepancy(1.1).choose(toy).unwrap();
        let floor = toy(1e-10).unwrap().imbalance;
        let left = toy(a).unwrap().imbalance;
        assert!(
            (left / (1.1 * floor) - 1.0).abs() < 1e-3,
            "{left} vs {floor}"
        );
        // analytically: 0.09 + 0.01 + (a/(1+a))² = (1.1 · 0.3)², a ≈ 0.1042
        let exact = {
            let x = (0.33f64.powi(2) - 0.1).sqrt();
            x / (1.0 - x)
        };
        assert!((a / exact - 1.0).abs() < 0.01, "{a} vs {exact}");
        // a consistent problem (nothing unavoidable) is matched
        let a = Criterion::Discrepancy(1.1).choose(consistent).unwrap();
        assert!(consistent(a).unwrap().imbalance < 2e-10, "{a}");
    }

    #[test]
    fn the_l_curve_corner_damps_the_near_mechanism_and_keeps_the_determined_mode() {
        let a = Criterion::LCurve.choose(toy).unwrap();
        // filter factors σ/(σ + a): the near-mechanism's below 1 %, the
        // determined mode's above 99 %
        assert!(1e-8 / (1e-8 + a) < 0.01, "{a}");
        assert!(1.0 / (1.0 + a) > 0.99, "{a}");
        // a curve with no corner (nothing ill-determined): the smallest
        // weight, so the problem is matched
        assert_eq!(Criterion::LCurve.choose(consistent).unwrap(), 1e-10);
    }

    #[test]
    fn a_discrepancy_factor_not_above_one_is_rejected() {
        for tau in [1.0, 0.5, f64::NAN, f64::INFINITY] {
            let e = Criterion::Discrepancy(tau).validate().unwrap_err();
            assert!(e.contains("factor"), "{e}");
        }
        assert!(Criterion::Discrepancy(1.1).validate().is_ok());
    }
}
