//! A trust region for Newton's steps, the other globalisation beside the
//! line search: where the tangent is indefinite or singular (a mechanism,
//! a buckling sheet, a floppy network) the step is `(K + μ I) p = −g` with
//! the smallest `μ ≥ 0` the ratio of actual to predicted decrease allows,
//! instead of a full Newton direction of a shifted tangent cut back along
//! its line.
//!
//! The radius is implicit in `μ`, as in Levenberg–Marquardt (Moré 1978;
//! Nocedal & Wright §4.3; Ceres Solver's `LEVENBERG_MARQUARDT` strategy):
//! `‖p(μ)‖` falls as `μ` grows, so a rejected step (ratio `ρ ≤ η`) raises
//! `μ` by a growing factor `ν` and an accepted one lowers it by
//! `max(⅓, 1 − (2ρ − 1)³)` (Nielsen 1999, Ceres' rule), down to the pure
//! Newton step `μ = 0` once the model is trusted, where Newton's quadratic
//! rate returns. Each trial costs one factorisation of `K + μ I`; a matrix
//! that is not positive definite at `μ` raises `μ` and costs no energy.
//!
//! **Invariance.** `μ` multiplies the identity and is measured against the
//! tangent's mean diagonal `tr K / n`: the trace and the identity are
//! unchanged by a rigid rotation of the geometry (an orthogonal change of
//! the coordinates of every node), and both scale with a uniform scaling
//! of the stiffness, so the iterates are rotated or unchanged with them.
//! (A shift measured against `max|K_ii|`, the line search's fallback, is
//! not: the largest diagonal entry of a rotated tangent is another one.)
//!
//! **Units.** Where the unknowns mix units — node coordinates (lengths)
//! and relaxed vertices' barycentric `ξ` (dimensionless) — one `μ I`
//! would weigh them by the length unit: the shift is `μ_rel D` instead,
//! `D` each unit's own mean diagonal ([`super::Problem::units`]), which a
//! change of the length unit scales as it scales the tangent, so that the
//! steps in the new unit are the old ones converted (tests/invariance.rs).
//! With one unit `D = (tr K / n) I`, the shift above.
//!
//! **Symmetric saddles** are invariant too. A sheet flat in a plane and
//! compressed across it has negative curvature out of its plane and no
//! gradient there: in the plane `z = 0` exactly none, on a tilted plane
//! round-off — which the shifted steps amplify by `μ / (μ + λ_min) > 1`
//! an iteration, so that the same physics converged to the flat saddle at
//! one tilt and buckled at another (S5 stretched on tilted planes: 31–39
//! iterations in step 1, a cut step at 0 and π/2). Where the tangent is
//! indefinite and the gradient has no component along its lowest
//! eigenvector (the *hard case* of the trust-region subproblem, Moré &
//! Sorensen 1983; Nocedal & Wright §4.3), Newton first steps along that
//! eigenvector ([`escape`]), resolved tightly enough that the step does
//! not depend on the coordinates it is computed in: every tilt then
//! leaves the saddle by the same step, rotated, and S5 takes the same
//! iterations at every step on planes tilted by 0, 0.3, 0.7 and π/2
//! (tests/hard_cases.rs).
//!
//! The predicted decrease needs no product with `K`: with
//! `(K + μ I) p = −g`, the model's decrease `−gᵀp − ½ pᵀK p` is
//! `½ (−gᵀp + μ ‖p‖²)`.

use super::line_search::step_to;
use super::linear::LinearSolver;
use super::problem::Problem;

/// The trust region's parameters ([`super::NewtonOptions::trust_region`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrustRegion {
    /// The shift of the first trial after a rejected or indefinite one,
    /// relative to the tangent's mean diagonal `tr K / n` (default 10⁻⁸).
    pub initial: f64,
    /// A step is accepted when its actual decrease is at least `eta` times
    /// the predicted one (`ρ > η`, default 10⁻⁴), less the energy's
    /// round-off.
    pub eta: f64,
    /// Below this shift, relative to `tr K / n`, the next trial is the
    /// pure Newton step `μ = 0` (default 10⁻¹²).
    pub newton_below: f64,
    /// At most this many trials (factorisations) in one iteration before
    /// it fails (default 60: `μ` then spans far more than `f64`'s range
    /// of useful shifts).
    pub max_trials: usize,
}

impl Default for TrustRegion {
    fn default() -> Self {
        Self {
            initial: 1e-8,
            eta: 1e-4,
            newton_below: 1e-12,
            max_trials: 60,
        }
    }
}

impl TrustRegion {
    /// The first parameter out of range, as
    /// [`super::NewtonOptions::first_invalid`] reports it.
    pub fn first_invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        if !(self.initial.is_finite() && self.initial > 0.0) {
            return Some((
                "newton.trust_region.initial",
                self.initial,
                "finite and > 0",
            ));
        }
        if !(self.eta > 0.0 && self.eta < 0.25) {
            return Some(("newton.trust_region.eta", self.eta, "in (0, 0.25)"));
        }
        if !(self.newton_below.is_finite() && self.newton_below >= 0.0) {
            let why = "finite and ≥ 0";
            return Some(("newton.trust_region.newton_below", self.newton_below, why));
        }
        if self.max_trials == 0 {
            return Some(("newton.trust_region.max_trials", 0.0, "≥ 1"));
        }
        None
    }
}

/// The state a trust region keeps from one iteration to the next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Radius {
    /// The shift of the next trial, relative to `tr K / n` (0: Newton's).
    relative: f64,
    /// The factor by which a rejection raises it next.
    nu: f64,
    /// Whether the last iteration met a tangent that was not positive
    /// definite (a trial refused as such, or a shifted step accepted):
    /// a state that then meets the convergence test may be a saddle.
    pub indefinite: bool,
}

impl Default for Radius {
    fn default() -> Self {
        Self {
            relative: 0.0,
            nu: 2.0,
            indefinite: false,
        }
    }
}

/// The work space of [`step`], kept across iterations (no allocation in
/// the loop).
#[derive(Default)]
pub(super) struct Scratch {
    /// `K + μ I`.
    shifted: Vec<f64>,
    /// The problem's diagonal positions.
    diagonal: Vec<usize>,
    /// The shift's weight on each unknown: its unit's mean diagonal
    /// ([`weights`]); empty for a problem of one unit.
    weights: Vec<f64>,
}

/// An accepted trust-region step.
pub(super) struct Accepted {
    /// The shift `μ` of the accepted step.
    pub shift: f64,
    /// `‖p‖₂`.
    pub step_norm: f64,
    /// The factorisations this iteration made.
    pub factorizations: usize,
    /// Whether a trial before it was rejected (or not positive definite):
    /// the step was cut back from Newton's.
    pub cut: bool,
}

/// Why no step was accepted: every trial of the iteration was refused.
pub(super) struct Refused {
    /// The factorisations this iteration made.
    pub factorizations: usize,
    /// Whether any shift tried gave a positive-definite matrix (if none
    /// did, the tangent is singular beyond every shift tried).
    pub definite: bool,
}

/// The mean diagonal `tr K / n` of the tangent whose lower-triangle values
/// are `values` (`diagonal` their diagonal positions), or 1 when it is not
/// positive (a tangent whose diagonal sums to ≤ 0 has no scale of its own).
fn scale(values: &[f64], diagonal: &[usize]) -> f64 {
    let trace: f64 = diagonal.iter().map(|&p| values[p]).sum();
    let mean = trace / diagonal.len().max(1) as f64;
    if mean.is_finite() && mean > 0.0 {
        mean
    } else {
        diagonal
            .iter()
            .map(|&p| values[p].abs())
            .sum::<f64>()
            .max(f64::MIN_POSITIVE)
            / diagonal.len().max(1) as f64
    }
}

/// The mean diagonal of each unit's unknowns ([`Problem::units`]; [`scale`]
/// over them alone) into `weights`, one per unknown: the shift of a trial
/// is `μ_rel` times it, so that a change of the length unit (which scales
/// the coordinates' diagonal by its inverse square and leaves that of a
/// dimensionless `ξ` as it is) scales the shift with it. Empty for a
/// problem of one unit (the shift is then `μ_rel tr K / n`).
fn weights(values: &[f64], diagonal: &[usize], units: Option<&[usize]>, weights: &mut Vec<f64>) {
    weights.clear();
    let Some(units) = units else {
        return;
    };
    let count = units.iter().max().map_or(0, |&m| m + 1);
    let mut sums = vec![(0.0f64, 0.0f64, 0usize); count];
    for (&p, &k) in diagonal.iter().zip(units) {
        sums[k].0 += values[p];
        sums[k].1 += values[p].abs();
        sums[k].2 += 1;
    }
    let means: Vec<f64> = sums
        .iter()
        .map(|&(sum, abs, n)| {
            let n = n.max(1) as f64;
            if sum / n > 0.0 && (sum / n).is_finite() {
                sum / n
            } else {
                abs.max(f64::MIN_POSITIVE) / n
            }
        })
        .collect();
    weights.extend(units.iter().map(|&k| means[k]));
}

/// Chooses and takes one trust-region step from `x` (energy `energy`,
/// gradient `g`, tangent `values`): on success `trial` holds the accepted
/// iterate and `delta` its step.
#[allow(clippy::too_many_arguments)]
pub(super) fn step<P: Problem + ?Sized, L: LinearSolver>(
    tr: &TrustRegion,
    radius: &mut Radius,
    problem: &mut P,
    linear: &mut L,
    x: &[f64],
    energy: f64,
    g: &[f64],
    values: &[f64],
    delta: &mut [f64],
    trial: &mut [f64],
    scratch: &mut Scratch,
) -> Result<Accepted, Refused> {
    let Scratch {
        shifted,
        diagonal,
        weights: unit_scale,
    } = scratch;
    diagonal.clear();
    diagonal.extend_from_slice(problem.diagonal());
    let scale = scale(values, diagonal);
    weights(values, diagonal, problem.units(), unit_scale);
    let slack = 10.0 * f64::EPSILON * energy.abs();
    let mut factorizations = 0;
    let (mut cut, mut any_definite) = (false, false);
    radius.indefinite = false;
    for _ in 0..tr.max_trials {
        let mu = radius.relative * scale;
        if unit_scale.is_empty() {
            shift_into(shifted, values, diagonal, mu);
        } else {
            shifted.clear();
            shifted.extend_from_slice(values);
            for (&p, &w) in diagonal.iter().zip(unit_scale.iter()) {
                shifted[p] += radius.relative * w;
            }
        }
        factorizations += 1;
        if !linear.factorize_definite(shifted, diagonal) {
            radius.indefinite = true;
            cut = true;
            radius.relative = (radius.relative * radius.nu).max(tr.initial);
            radius.nu *= 2.0;
            continue;
        }
        any_definite = true;
        delta.iter_mut().zip(g).for_each(|(d, gi)| *d = -gi);
        linear.solve_in_place(delta);
        let step_norm = delta.iter().map(|d| d * d).sum::<f64>().sqrt();
        let slope: f64 = g.iter().zip(delta.iter()).map(|(a, b)| a * b).sum();
        // ½ (−gᵀp + pᵀ(μ D) p), D = I or the units' diagonals
        let shifted_square = if unit_scale.is_empty() {
            mu * step_norm * step_norm
        } else {
            let weighted: f64 = delta
                .iter()
                .zip(unit_scale.iter())
                .map(|(d, w)| w * d * d)
                .sum();
            radius.relative * weighted
        };
        let predicted = 0.5 * (-slope + shifted_square);
        step_to(trial, x, delta, 1.0);
        let e = problem.energy(trial);
        let usable = step_norm.is_finite() && predicted.is_finite() && e.is_finite();
        if usable && e <= energy - tr.eta * predicted + slack {
            // Nielsen's update of the shift, and back to Newton's step
            // once it is negligible
            let rho = if predicted > 0.0 {
                (energy - e) / predicted
            } else {
                1.0
            };
            let factor = (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
            radius.relative *= factor;
            if radius.relative < tr.newton_below {
                radius.relative = 0.0;
            }
            radius.nu = 2.0;
            radius.indefinite |= mu > 0.0;
            return Ok(Accepted {
                shift: mu,
                step_norm,
                factorizations,
                cut,
            });
        }
        cut = true;
        radius.relative = (radius.relative * radius.nu).max(tr.initial);
        radius.nu *= 2.0;
    }
    Err(Refused {
        factorizations,
        definite: any_definite,
    })
}

/// `shifted = K + μ I` for the lower-triangle `values` of `K`.
fn shift_into(shifted: &mut Vec<f64>, values: &[f64], diagonal: &[usize], mu: f64) {
    shifted.clear();
    shifted.extend_from_slice(values);
    for &p in diagonal {
        shifted[p] += mu;
    }
}

/// Factorises `K + μ I` for the first `μ` of `first · 4^k` (`k` from 0)
/// that makes it positive definite, `shifted` the work space, counting
/// the factorisations in `factorizations`; that `μ`, or `None` when none
/// up to `4⁶⁴` times `first` does.
fn shift_until_definite<L: LinearSolver>(
    linear: &mut L,
    values: &[f64],
    diagonal: &[usize],
    first: f64,
    shifted: &mut Vec<f64>,
    factorizations: &mut usize,
) -> Option<f64> {
    let mut mu = first;
    for _ in 0..64 {
        shift_into(shifted, values, diagonal, mu);
        *factorizations += 1;
        if linear.factorize_definite(shifted, diagonal) {
            return Some(mu);
        }
        mu *= 4.0;
    }
    None
}

/// Where [`escape`] may leave from: a balanced state (one that met the
/// convergence test), or a solve's start whose gradient has no component
/// along the direction of negative curvature (the trust region's *hard
/// case*, Moré & Sorensen 1983: the shifted steps `(K + μ I) p = −g`
/// then have none either — a symmetry of the start, which every shifted
/// step keeps — and converge to the saddle instead of leaving it). Only
/// the start is checked: a sheared Mikado network with bending (tests/
/// mikado.rs) meets such states inside its solves by the dozen, and
/// leaving each cost it up to 33 iterations a step where 30 are asked.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Leave {
    /// A state that met the convergence test.
    Balanced,
    /// A solve's start whose gradient `g` makes `|gᵀd| ≤ HARD_CASE ‖g‖`
    /// with the unit direction `d` of negative curvature.
    HardCase,
}

/// The gradient's largest component along the unit direction of negative
/// curvature, relative to `‖g‖`, at which a state that is not balanced is
/// still the trust region's hard case ([`Leave::HardCase`]). A sheet
/// flat in a plane and compressed across (S5 stretched on a tilted plane)
/// has no gradient out of its plane: measured at the start of S5's first
/// step, `|gᵀd| / ‖g‖` is 1.1e-18 in the plane `z = 0`, 2.3e-9 and
/// 8.9e-9 on planes tilted by 0.3 and 0.7 (round-off, amplified by the
/// near-singular tangent of the stress-free state the step's predictor
/// solved with); the states of that run that are not the hard case lie at
/// 0.09 and 0.26.
pub(super) const HARD_CASE: f64 = 1e-6;

/// Escapes from a saddle: at a state that meets the convergence test
/// ([`Leave::Balanced`]) or a start that Newton's shifted steps cannot
/// leave ([`Leave::HardCase`]) but whose tangent is not positive semi-definite
/// (the flat state of a sheet under compression, an unstable symmetric
/// branch), a step along a direction of negative curvature that lowers
/// the energy, left in `trial`; `None` at a minimum (a positive-definite
/// tangent, or one whose most negative curvature is round-off: a
/// zero-energy mode), or where the gradient has a component along it
/// beyond [`HARD_CASE`] (the shifted steps then leave by themselves).
///
/// The direction is the tangent's lowest eigenvector, by inverse
/// iteration with `K + μ̂ I`: first for the first shift `μ̂` of
/// `tr.initial · tr K / n · 4^k` that makes it positive definite (its
/// lowest eigenvalue then dominates), until the Rayleigh quotient
/// `λ = dᵀK d` settles; then `μ̂` is bisected [`REFINE`] times between
/// `−λ` (not positive definite: `λ` lies above the lowest eigenvalue) and
/// the working shift, which brings it close above `−λ_min`, and the
/// iteration resumes until `‖K d − λ d‖ ≤ 10⁻¹⁰ tr K / n` — so that the
/// direction does not depend on the iteration's start vector (which is
/// fixed in the DOFs' coordinates, not in the geometry's): the escapes
/// from S5's flat state on planes of different tilts are one escape,
/// rotated. It is kept when `λ` is below `−10⁻⁸ tr K / n`, pointed
/// downhill (`gᵀd ≤ 0`), and followed by doubling `τ` in `x + τ d` from
/// the length whose predicted decrease `½ |λ| τ²` clears the energy's
/// round-off, while the energy falls. The factorisations it makes are
/// added to `factorizations`.
#[allow(clippy::too_many_arguments)]
pub(super) fn escape<P: Problem + ?Sized, L: LinearSolver>(
    tr: &TrustRegion,
    problem: &mut P,
    linear: &mut L,
    x: &[f64],
    (energy, g): (f64, &[f64]),
    values: &[f64],
    trial: &mut [f64],
    scratch: &mut Scratch,
    factorizations: &mut usize,
    leave: Leave,
) -> Option<NegativeCurvature> {
    let Scratch {
        shifted, diagonal, ..
    } = scratch;
    diagonal.clear();
    diagonal.extend_from_slice(problem.diagonal());
    *factorizations += 1;
    if linear.factorize_definite(values, diagonal) {
        return None;
    }
    let scale = scale(values, diagonal);
    let first = tr.initial * scale;
    let working = shift_until_definite(linear, values, diagonal, first, shifted, factorizations)?;
    let n = x.len();
    // a start with a component on every eigenvector, whatever the geometry
    let mut d: Vec<f64> = (0..n)
        .map(|i| 1.0 + ((i * 7919) % 13) as f64 / 13.0)
        .collect();
    let mut kd = vec![0.0; n];
    let pattern = problem.pattern();
    let settled =
        |lambda: f64, next: f64, _: &[f64], _: &[f64]| (next - lambda).abs() <= 1e-6 * next.abs();
    let lambda = inverse_iteration(linear, pattern, values, &mut d, &mut kd, settled)?;
    if lambda >= -1e-8 * scale {
        return None;
    }
    // the shift brought close above −λ_min: K + (−λ) I is not positive
    // definite (λ ≥ λ_min), K + working I is
    let (mut lo, mut hi) = (-lambda, working);
    let mut holds_hi = true;
    for _ in 0..REFINE {
        let mid = 0.5 * (lo + hi);
        shift_into(shifted, values, diagonal, mid);
        *factorizations += 1;
        holds_hi = linear.factorize_definite(shifted, diagonal);
        if holds_hi {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    if !holds_hi {
        shift_into(shifted, values, diagonal, hi);
        *factorizations += 1;
        if !linear.factorize_definite(shifted, diagonal) {
            return None;
        }
    }
    let resolved = |_: f64, next: f64, d: &[f64], kd: &[f64]| {
        // kd holds −K d
        let r2: f64 = d
            .iter()
            .zip(kd)
            .map(|(a, b)| (-b - next * a) * (-b - next * a))
            .sum();
        r2.sqrt() <= 1e-10 * scale
    };
    let lambda = inverse_iteration(linear, pattern, values, &mut d, &mut kd, resolved)?;
    if lambda >= -1e-8 * scale {
        return None;
    }
    let downhill: f64 = g.iter().zip(&d).map(|(a, b)| a * b).sum();
    if leave == Leave::HardCase {
        let g_norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        if downhill.abs() > HARD_CASE * g_norm {
            return None;
        }
    }
    if downhill > 0.0 {
        d.iter_mut().for_each(|v| *v = -*v);
    }
    let slack = 10.0 * f64::EPSILON * energy.abs();
    let mut tau = 10.0 * (2.0 * (slack + f64::MIN_POSITIVE) / -lambda).sqrt();
    let (mut best, mut best_energy) = (0.0, energy - slack);
    for _ in 0..64 {
        step_to(trial, x, &d, tau);
        let e = problem.energy(trial);
        if !(e.is_finite() && e < best_energy) {
            break;
        }
        (best, best_energy) = (tau, e);
        tau *= 2.0;
    }
    if best == 0.0 {
        return None;
    }
    step_to(trial, x, &d, best);
    Some(NegativeCurvature { step_norm: best })
}

/// Bisections of the inverse iteration's shift in [`escape`]: the shift
/// ends within `2⁻⁸` of its first bracket above `−λ_min`.
const REFINE: usize = 8;

/// Inverse iteration on the factorisation `linear` holds (of `K + μ̂ I`,
/// `K` the lower-triangle `values` on `pattern`) from `d`, normalised at
/// every iteration, until `done(λ_last, λ, d, −K d)` or
/// [`INVERSE_ITERATIONS`]: the Rayleigh quotient `λ = dᵀK d` of the unit
/// `d` it leaves, `kd` holding `−K d`; `None` if `d` vanished or stopped
/// being finite.
fn inverse_iteration<L: LinearSolver>(
    linear: &mut L,
    pattern: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
    d: &mut [f64],
    kd: &mut [f64],
    mut done: impl FnMut(f64, f64, &[f64], &[f64]) -> bool,
) -> Option<f64> {
    let mut lambda = f64::INFINITY;
    for _ in 0..INVERSE_ITERATIONS {
        linear.solve_in_place(d);
        let norm = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return None;
        }
        d.iter_mut().for_each(|v| *v /= norm);
        kd.iter_mut().for_each(|v| *v = 0.0);
        super::linear::subtract_symmetric_product(pattern, values, d, kd);
        let next: f64 = -d.iter().zip(kd.iter()).map(|(a, b)| a * b).sum::<f64>();
        let stop = done(lambda, next, d, kd);
        lambda = next;
        if stop {
            break;
        }
    }
    (!lambda.is_nan()).then_some(lambda)
}

/// Whether a start may be [`Leave::HardCase`], judged with the
/// factorisation of `K + μ I` the linear solver holds (the line search's
/// shifted tangent), so that it costs solves and no factorisation:
/// inverse iterations from [`escape`]'s start vector, until the Rayleigh
/// quotient settles to 10⁻⁸ (or [`SCREEN_ITERATIONS`]), or to 10⁻⁴ with
/// the gradient's part along the direction reached still above 10⁻² `‖g‖`
/// (a direction not yet converged carries other eigenvectors, by a part
/// of order the square root of the quotient's error). `false` when that
/// part ends above [`SCREEN`] `‖g‖`: measured, S5's flat start on tilted
/// planes has 4·10⁻¹⁷ – 6·10⁻⁹ (the hard case), S7's indefinite starts
/// (remodelled, 81 cells) 5·10⁻⁴ and more. `false` too when the quotient
/// reached, an upper bound of the lowest eigenvalue, is above
/// −[`SCREEN_CURVATURE`] `tr K / n`. `true` asks for the full [`escape`],
/// which decides with [`HARD_CASE`].
pub(super) fn may_be_hard_case<L: LinearSolver>(
    linear: &mut L,
    pattern: faer::sparse::SymbolicSparseColMatRef<'_, usize>,
    values: &[f64],
    diagonal: &[usize],
    g: &[f64],
) -> bool {
    let n = g.len();
    let g_norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    let along = |d: &[f64]| g.iter().zip(d).map(|(a, b)| a * b).sum::<f64>().abs() / g_norm;
    let mut d: Vec<f64> = (0..n)
        .map(|i| 1.0 + ((i * 7919) % 13) as f64 / 13.0)
        .collect();
    let mut kd = vec![0.0; n];
    let mut steps = 0;
    let settled = |lambda: f64, next: f64, d: &[f64], _: &[f64]| {
        steps += 1;
        let change = (next - lambda).abs();
        steps >= SCREEN_ITERATIONS
            || change <= 1e-8 * next.abs()
            || (change <= 1e-4 * next.abs() && along(d) > 1e-2)
    };
    if g_norm.is_nan() || g_norm <= 0.0 {
        return true;
    }
    let Some(lambda) = inverse_iteration(linear, pattern, values, &mut d, &mut kd, settled) else {
        return true;
    };
    lambda < -SCREEN_CURVATURE * scale(values, diagonal) && along(&d) <= SCREEN
}

/// Inverse iterations at most in [`may_be_hard_case`].
const SCREEN_ITERATIONS: usize = 50;

/// The gradient's part along [`may_be_hard_case`]'s direction, relative to
/// `‖g‖`, above which a start is not the hard case (10² [`HARD_CASE`]).
const SCREEN: f64 = 1e-4;

/// The curvature, relative to `tr K / n`, above which [`may_be_hard_case`]
/// leaves a start to the shifted steps (10² times [`escape`]'s threshold
/// of negative curvature): s4-keep's step 98 starts on a zero mode
/// resolved at −1.4·10⁻⁸ that the full escape finds above its threshold.
const SCREEN_CURVATURE: f64 = 1e-6;

/// Inverse iterations at most in [`escape`].
const INVERSE_ITERATIONS: usize = 50;

/// A step of [`escape`].
pub(super) struct NegativeCurvature {
    /// Its length.
    pub step_norm: f64,
}
