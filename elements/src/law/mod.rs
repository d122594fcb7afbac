//! Constitutive laws of a bar: the energy as a function of the current length.
//!
//! A bar element (nodal or vertex) owns a law and asks it for `W(l)`. The
//! law is the part of an element most worth differentiating automatically:
//! rest-length evolution (rheology) makes `W` depend on `l` through the
//! update `L_(n+1)(l)`, and AD of `W(l, L(l))` in the single variable `l`
//! gives the consistent tangent for a few nanoseconds.
//!
//! ## The laws (MODEL.md §4)
//!
//! | law | history | energy of the step |
//! |---|---|---|
//! | [`Elastic`] | — | `½ k (l/L − 1)²` |
//! | [`Active`] | `L_n`, `l_n` | `½ k (l/L_(n+1)(l) − 1)²`, `L_(n+1)` linear in `l` |
//! | [`PowerLaw`] | `L_n`, `l_n` | `½ k (l/L_(n+1)(l) − 1)²`, `L_(n+1)` from a local Newton solve |
//! | [`Maxwell`] | `ε_n`, `σ_n` | `½ a k Δε² + b σ_n Δε` |
//! | [`Dashpot`] | `l_n` | `(η / 2Δt) ((l − l_n)/L_0)²` |
//!
//! A Kelvin–Voigt bar is an [`Elastic`] element plus a [`Dashpot`] element
//! on the same DOFs; any "double-branched" bar is two elements on the same
//! DOFs.
//!
//! ## The one convention: `k` multiplies the squared *strain*
//!
//! Every law here writes its energy in the engineering strain
//! `ε = l/L − 1`: an elastic bar is `W = ½ k ε² = ½ k (l/L − 1)²`, so its
//! force is `t = k ε / L` and its axial stiffness `k / L²` (the source's
//! convention, MODEL.md §3). A vertex-model spring is usually written in
//! the length instead, `W = ½ k_s (l − l0)²`: that is the same law with
//! `k = k_s l0²`, and [`Elastic::spring`] builds it from `(k_s, l0)` —
//! with [`Elastic::new`]`(k_s, l0)` a vertex-model user would get a
//! stiffness `k_s / l0²`, off by the factor `l0²`.
//!
//! ## Units
//!
//! * Strain is engineering strain on the rest length, `ε = l/L − 1` (on the
//!   fixed reference length `L_0` for [`Maxwell`] and [`Dashpot`]).
//! * `k` has the units of energy (`W = ½ k ε²`). The *stress* of a bar is
//!   `σ = k ε` — energy, i.e. force × length — and its *tension* (the bar
//!   force, [`BarLaw::tension`]) is `t = dW/dl`, which is `σ/L` for an
//!   elastic bar. The spec's held-bar solutions (`σ(t) = A t^(−α) + B`,
//!   `σ0 exp(−k t/η)`) are in this `σ`.
//! * Viscosities `η` have the units of `k` × time; `γ` is a rate (1/time).
//! * Time is discretised by the θ-scheme `(·)_(n+θ) = (1−θ)(·)_n + θ(·)_(n+1)`
//!   with `θ ∈ (0, 1]` (½: Crank–Nicolson, second order; 1: backward Euler).
//!
//! ## Life cycle of a step
//!
//! [`BarLaw::set_time_step`] sets `Δt`; the solver evaluates the energy at
//! trial lengths `l` (no state changes); once the step converged
//! [`BarLaw::commit`] moves the history forward. A failed step leaves the
//! history untouched and can be retried (with a smaller `Δt`, say).
//!
//! Parameters are validated by each law's constructor (`Result<Self,
//! LawError>`); the fields stay public so that a scene may change them
//! mid-run (ablation, a contractility boost, a remodelling map of rest
//! lengths) — call the law's `validate` after such an edit.
//! [`BarLaw::set_time_step`] cannot return an error: a `Δt` that is not
//! finite and positive is stored as NaN, so the next energy is NaN and the
//! solver reports a typed non-finite error.

use crate::ad::{Scalar, scalar_derivatives, seeded_scalar};
use crate::sensitivity::{Param, Seed, SensitivityError};
use std::fmt;

mod active;
mod any;
mod dashpot;
mod maxwell;
mod power;

pub use active::Active;
pub use any::{AnyLaw, Material};
pub use dashpot::Dashpot;
pub use maxwell::Maxwell;
pub use power::{PowerLaw, Relaxation};

/// A bar law: energy of the current length `l`, generic over the AD scalar.
pub trait BarLaw: Send + Sync {
    /// A short name for reports.
    fn name(&self) -> &'static str;

    /// The (incremental) energy at current length `l`.
    fn energy<D: Scalar>(&self, l: D) -> D;

    /// Hand-derived `(W, dW/dl, d²W/dl²)`, if the law has them.
    fn derivatives_hand(&self, _l: f64) -> Option<(f64, f64, f64)> {
        None
    }

    /// The rest length the law gives at current length `l` for the step
    /// under way (`L_(n+1)(l)`; constant for an elastic bar).
    fn rest_length(&self, l: f64) -> f64;

    /// Accepts the converged length `l` of the step: history moves forward.
    fn commit(&mut self, _l: f64) {}

    /// Sets the time step of the next step.
    fn set_time_step(&mut self, _dt: f64) {}

    /// Appends the law's parameters and history (see [`crate::state`]).
    fn save_state(&self, out: &mut Vec<f64>);

    /// Puts back what [`BarLaw::save_state`] wrote.
    fn restore_state(
        &mut self,
        from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError>;

    /// The energy [`BarLaw::energy`] with the law's parameters read through
    /// `seed` ([`Seed::param`]: `"k"`, `"gamma"`, `"eps_c"`, `"n"`) and its
    /// history through [`Seed::history`], for parameter sensitivities (see
    /// [`crate::Element::energy_with`]). Default: the law does not opt in
    /// ([`SensitivityError::NotDifferentiable`] naming it).
    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, l: S) -> Result<S, SensitivityError> {
        let _ = l;
        Err(SensitivityError::NotDifferentiable {
            element: self.name(),
            parameter: seed.parameter().map(str::to_string),
        })
    }

    /// How many history values [`BarLaw::commit`] moves forward. Default:
    /// none.
    fn history_len(&self) -> usize {
        0
    }

    /// The history [`BarLaw::commit`] would set at length `l`, for any
    /// scalar (see [`crate::Element::next_history_with`]). Default:
    /// nothing.
    fn next_history_with<S: Scalar>(
        &self,
        seed: &Seed<'_, S>,
        l: S,
        out: &mut [S],
    ) -> Result<(), SensitivityError> {
        let _ = (seed, l, out);
        Ok(())
    }

    /// At length `l`, the seeded energy's derivative along the seed
    /// (`∂W/∂p + ∂W/∂h · ḣ`, `p` the parameter `param`, `ḣ`
    /// `history_dot`) and its derivative in `l` (`∂ψ'/∂p + …`): one
    /// hyper-dual evaluation of [`BarLaw::energy_with`], the seed checked
    /// to have been read (errors name `element`). A bar element's
    /// residual sensitivity is the second times its length's gradient.
    fn seeded_derivatives(
        &self,
        element: &'static str,
        param: Option<Param<'_>>,
        history_dot: &[f64],
        l: f64,
    ) -> Result<(f64, f64), SensitivityError>
    where
        Self: Sized,
    {
        let (_, dw, ddw) = seeded_scalar(
            |x, dir| Seed::evaluate(param, dir, history_dot, element, |s| self.energy_with(s, x)),
            l,
        )?;
        Ok((dw, ddw))
    }

    /// The bar force (tension) `t = dW/dl` at current length `l` — positive
    /// in tension — for output. By the hand derivatives where the law has
    /// them, by AD of [`BarLaw::energy`] otherwise.
    fn tension(&self, l: f64) -> f64
    where
        Self: Sized,
    {
        match self.derivatives_hand(l) {
            Some((_, dw, _)) => dw,
            None => scalar_derivatives(|x| self.energy(x), l).1,
        }
    }
}

/// Linear elastic bar in engineering strain: `W = ½ k ε²`, `ε = l/L − 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Elastic {
    /// Stiffness `k` (energy units; `k ε²/2` is the energy).
    pub k: f64,
    /// Rest length `L > 0`.
    pub rest: f64,
}

impl Elastic {
    /// A law with stiffness `k` and rest length `rest` (not validated; see
    /// [`Elastic::checked`]).
    pub fn new(k: f64, rest: f64) -> Self {
        Self { k, rest }
    }

    /// The linear spring `W = ½ k_s (l − l0)²` of vertex models (force
    /// `k_s (l − l0)`, stiffness `k_s` in force per length): the strain law
    /// with `k = k_s l0²` and `L = l0` (see the module's convention).
    pub fn spring(k_s: f64, l0: f64) -> Self {
        Self {
            k: k_s * l0 * l0,
            rest: l0,
        }
    }

    /// A law with stiffness `k ≥ 0` and rest length `rest > 0`, both finite.
    pub fn checked(k: f64, rest: f64) -> Result<Self, LawError> {
        let law = Self { k, rest };
        law.validate()?;
        Ok(law)
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), LawError> {
        let c = Validate("elastic");
        c.non_negative("k", self.k)?;
        c.positive("rest", self.rest)?;
        Ok(())
    }
}

impl BarLaw for Elastic {
    crate::state::fields_state!(Elastic { k, rest });

    fn name(&self) -> &'static str {
        "elastic"
    }

    #[inline]
    fn energy<D: Scalar>(&self, l: D) -> D {
        let eps = l * self.rest.recip() - 1.0;
        eps * eps * (0.5 * self.k)
    }

    fn rest_length(&self, _l: f64) -> f64 {
        self.rest
    }

    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, l: S) -> Result<S, SensitivityError> {
        let eps = l * self.rest.recip() - 1.0;
        Ok(eps * eps * seed.param("k", self.k) * 0.5)
    }

    #[inline]
    fn derivatives_hand(&self, l: f64) -> Option<(f64, f64, f64)> {
        let inv = self.rest.recip();
        let eps = l * inv - 1.0;
        Some((
            0.5 * self.k * eps * eps,
            self.k * eps * inv,
            self.k * inv * inv,
        ))
    }
}

/// An invalid law parameter, or a local update that has no solution.
#[derive(Clone, Debug, PartialEq)]
pub enum LawError {
    /// A parameter is NaN, infinite or outside its admissible range.
    Invalid {
        /// The law (`"active"`, `"power_law"`, …).
        law: &'static str,
        /// The parameter's name as in the constructor (`"k"`, `"dt"`, …).
        parameter: &'static str,
        /// The value given.
        value: f64,
        /// What was expected (`"finite and ≥ 0"`, …).
        expected: &'static str,
    },
    /// The power law's local equation for `L_(n+1)` has no admissible
    /// solution (or its iteration failed) at current length `length`.
    LocalSolve {
        /// The current length the update was asked for.
        length: f64,
        /// Why.
        reason: &'static str,
    },
}

impl fmt::Display for LawError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LawError::Invalid {
                law,
                parameter,
                value,
                expected,
            } => write!(
                f,
                "{law} law: parameter `{parameter}` = {value} is invalid (expected {expected})"
            ),
            LawError::LocalSolve { length, reason } => write!(
                f,
                "power law: no rest length L_(n+1) at l = {length}: {reason}"
            ),
        }
    }
}

impl std::error::Error for LawError {}

/// Parameter checks of one law, with errors naming the parameter.
#[derive(Clone, Copy)]
pub(crate) struct Validate(pub(crate) &'static str);

impl Validate {
    fn check(
        self,
        parameter: &'static str,
        value: f64,
        ok: bool,
        expected: &'static str,
    ) -> Result<f64, LawError> {
        if ok && value.is_finite() {
            Ok(value)
        } else {
            Err(LawError::Invalid {
                law: self.0,
                parameter,
                value,
                expected,
            })
        }
    }

    /// Finite and `≥ 0`.
    pub(crate) fn non_negative(self, p: &'static str, v: f64) -> Result<f64, LawError> {
        self.check(p, v, v >= 0.0, "finite and ≥ 0")
    }

    /// Finite and `> 0`.
    pub(crate) fn positive(self, p: &'static str, v: f64) -> Result<f64, LawError> {
        self.check(p, v, v > 0.0, "finite and > 0")
    }

    /// `θ ∈ (0, 1]`.
    pub(crate) fn theta(self, v: f64) -> Result<f64, LawError> {
        self.check("theta", v, v > 0.0 && v <= 1.0, "in (0, 1]")
    }

    /// A homeostatic strain: finite and `> −1` (a positive rest length).
    pub(crate) fn strain(self, p: &'static str, v: f64) -> Result<f64, LawError> {
        self.check(p, v, v > -1.0, "finite and > −1")
    }

    /// Any finite value.
    pub(crate) fn finite(self, p: &'static str, v: f64) -> Result<f64, LawError> {
        self.check(p, v, true, "finite")
    }
}

/// The time step a law stores: `dt` if finite and positive, NaN otherwise
/// (so the next energy is NaN and the solver reports it).
pub(crate) fn stored_dt(dt: f64) -> f64 {
    if dt.is_finite() && dt > 0.0 {
        dt
    } else {
        f64::NAN
    }
}

/// `W = ½ k (l/L − 1)²` for any scalar; NaN unless `L > 0` (a rest length
/// that an update drove to zero or below fails the step instead of giving
/// a meaningless energy).
#[inline]
pub(crate) fn strain_energy<D: Scalar>(k: f64, l: D, rest: D) -> D {
    if rest.re() > 0.0 {
        let eps = l / rest - 1.0;
        eps * eps * (0.5 * k)
    } else {
        D::from(f64::NAN)
    }
}

/// [`strain_energy`] with the stiffness a scalar too (the sensitivities'
/// path).
#[inline]
pub(crate) fn strain_energy_with<D: Scalar>(k: D, l: D, rest: D) -> D {
    if rest.re() > 0.0 {
        let eps = l / rest - 1.0;
        eps * eps * k * 0.5
    } else {
        D::from(f64::NAN)
    }
}

/// `(W, W', W'')` of `W = ½ k ε²`, `ε = l/L(l) − 1`, from the rest length
/// `L` and its derivatives `L'`, `L''` at `l` (total derivatives in `l`):
/// `ε' = (L − l L')/L²`, `ε'' = −l L''/L² − 2 L' ε'/L`,
/// `W' = k ε ε'`, `W'' = k (ε'² + ε ε'')`.
pub(crate) fn strain_energy_derivatives(
    k: f64,
    l: f64,
    rest: f64,
    d_rest: f64,
    d2_rest: f64,
) -> (f64, f64, f64) {
    let eps = l / rest - 1.0;
    let d_eps = (rest - l * d_rest) / (rest * rest);
    let d2_eps = -l * d2_rest / (rest * rest) - 2.0 * d_rest * d_eps / rest;
    (
        0.5 * k * eps * eps,
        k * eps * d_eps,
        k * (d_eps * d_eps + eps * d2_eps),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn tension_is_k_eps_over_l_for_an_elastic_bar() {
        let law = Elastic::new(2.0, 1.0);
        assert_eq!(law.tension(1.5), 1.0);
    }

    #[test]
    fn the_generic_strain_energy_derivatives_match_ad() {
        // L(l) = 0.9 + 0.2 l + 0.05 l²
        let (k, l) = (3.0, 1.3);
        let rest = |x: f64| 0.9 + 0.2 * x + 0.05 * x * x;
        let (w, dw, d2w) = strain_energy_derivatives(k, l, rest(l), 0.2 + 0.1 * l, 0.1);
        let (wa, dwa, d2wa) = scalar_derivatives(
            |x| {
                let r = x * x * 0.05 + x * 0.2 + 0.9;
                let e = x / r - 1.0;
                e * e * (0.5 * k)
            },
            l,
        );
        assert_abs_diff_eq!(w, wa, epsilon = 1e-15);
        assert_abs_diff_eq!(dw, dwa, epsilon = 1e-14);
        assert_abs_diff_eq!(d2w, d2wa, epsilon = 1e-14);
    }

    #[test]
    fn a_spring_is_half_k_times_the_squared_extension() {
        let (k_s, l0, l) = (3.0, 0.577, 0.9);
        let (w, t, stiffness) = Elastic::spring(k_s, l0).derivatives_hand(l).unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-14 * b.abs();
        assert!(close(w, 0.5 * k_s * (l - l0) * (l - l0)), "{w}");
        assert!(close(t, k_s * (l - l0)), "{t}");
        assert!(close(stiffness, k_s), "{stiffness}");
    }

    #[test]
    fn elastic_checked_names_the_parameter() {
        let e = Elastic::checked(-1.0, 1.0).unwrap_err();
        assert!(e.to_string().contains("`k`"), "{e}");
        let e = Elastic::checked(1.0, f64::NAN).unwrap_err();
        assert!(e.to_string().contains("`rest`"), "{e}");
        assert!(Elastic::checked(0.0, 1.0).is_ok());
    }
}
