//! When Newton stops: a convergence test is a policy, plugged into the
//! loop ([`super::newton_with`]) like the linear solver and the line
//! search.
//!
//! The default, [`Tolerances::default`], is *relative*: `‖g‖₂ ≤ 10⁻¹⁰ ·
//! ‖Σ_e |g_e|‖₂`, the residual against the gross force — the norm, over
//! the unknowns, of the magnitudes of every element's contribution to the
//! residual (bar forces, area forces, loads). It is what round-off in `g`
//! is relative to: a sum of forces that cancel at equilibrium carries an
//! error of a few ε times the forces summed, so the test can be met at any
//! size, where an absolute `10⁻¹⁰` cannot on a network whose forces sum to
//! `10⁴` (the tolerance would lie below its round-off). The source's
//! absolute test on both `‖g‖` and the step is [`Tolerances::source`].
//! Either test alone is `residual: None` or `step: None`.
//!
//! Newton itself recognises the *round-off floor* whatever the test: below
//! `10⁴ ε (‖Σ_e |g_e|‖₂ + ‖diag K‖₂ max|x_i|)` ([`super::ROUND_OFF`]:
//! the forces summed, and the coordinates' round-off turned into force by
//! the stiffness), three iterations in a row that do not halve the
//! smallest `‖g‖` seen mean the residual may be round-off — it is, if it
//! lies within [`super::MEASURED_FLOOR`] of the floor measured there
//! (one residual at coordinates moved by an ulp), or every force lies
//! within the estimate (a stress-free state); otherwise Newton has
//! stagnated ([`super::SolveError::Stagnated`]). At the floor Newton stops
//! and says so ([`super::Stop::RoundOffFloor`]) instead of running to its
//! iteration limit — provided the floor hides nothing the problem asks to
//! resolve: the residual lies within [`super::RESOLVED`] (10⁻⁴) of the
//! external loads ([`super::Problem::load_scale`]), or, with no loads, of
//! the gross force unless every force lies within the floor. A floor above
//! the loads (a stiffness of 10¹⁵ on coordinates of order 1 turns their
//! round-off into forces of 0.2, above a load of 0.1) is
//! [`super::SolveError::Unresolved`], not an equilibrium.

/// What a convergence test sees at an iterate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// 0 for the initial state, then 1, 2, …
    pub iteration: usize,
    /// `‖g‖₂` over the unknowns.
    pub residual_norm: f64,
    /// `‖Σ_e |g_e|‖₂` over the unknowns at the last tangent assembly, if
    /// the problem provides it ([`super::Problem::force_scale`]).
    pub gross_norm: Option<f64>,
    /// `‖α δ‖₂` of the step that led here (`∞` at the start).
    pub last_step: f64,
}

/// A convergence test's answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Keep iterating.
    Continue,
    /// Converged.
    Converged,
}

/// A convergence test: when the iterate is an equilibrium.
pub trait ConvergenceTest {
    /// Whether the iterate `p` has converged.
    fn verdict(&self, p: &Progress) -> Verdict;

    /// The tolerance on `‖g‖₂` at `p` (`∞` without a residual test): the
    /// loop's round-off rules use it.
    fn residual_tolerance(&self, p: &Progress) -> f64;

    /// Which criterion `p` does not meet, in words, for the error when the
    /// iteration limit is reached.
    fn unmet(&self, p: &Progress) -> String;
}

/// What the residual is measured against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ForceScale {
    /// The gross force `‖Σ_e |g_e|‖₂` the problem reports (the default);
    /// a problem without one is measured against 1.
    Gross,
    /// A fixed force (e.g. 1: the source's absolute tolerance).
    Fixed(f64),
}

/// The built-in test: a residual test, a step test, or both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// `‖g‖₂ ≤ residual · scale`; `None`: no residual test.
    pub residual: Option<f64>,
    /// The scale of the residual test.
    pub force_scale: ForceScale,
    /// The last step `‖α δ‖₂ ≤ step · length_scale`; `None`: no step test.
    /// With a residual test too, a start that meets it needs no step; alone,
    /// it is met only after a step.
    pub step: Option<f64>,
    /// The length a step is measured against (1: the cell spacing).
    pub length_scale: f64,
}

impl Default for Tolerances {
    /// `‖g‖₂ ≤ 10⁻¹⁰ · ‖Σ_e |g_e|‖₂`, no step test.
    fn default() -> Self {
        Self {
            residual: Some(1e-10),
            force_scale: ForceScale::Gross,
            step: None,
            length_scale: 1.0,
        }
    }
}

impl Tolerances {
    /// The source's criterion (MODEL.md §5): `‖g‖₂ ≤ 10⁻¹⁰` and the last
    /// step `‖δ‖₂ ≤ 10⁻¹⁰`, absolute (unit stiffness, unit spacing).
    pub fn source() -> Self {
        Self::absolute(1e-10)
    }

    /// `‖g‖₂ ≤ tol` and the last step `‖δ‖₂ ≤ tol`, both absolute.
    pub fn absolute(tol: f64) -> Self {
        Self {
            residual: Some(tol),
            force_scale: ForceScale::Fixed(1.0),
            step: Some(tol),
            length_scale: 1.0,
        }
    }

    /// The residual test's scale at `p`.
    pub fn scale(&self, p: &Progress) -> f64 {
        match self.force_scale {
            ForceScale::Fixed(s) => s,
            ForceScale::Gross => p.gross_norm.unwrap_or(1.0),
        }
    }

    /// The first setting out of range, as `(name, value, what it must
    /// be)`: tolerances and scales finite and positive, at least one test.
    pub fn first_invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        let scale = match self.force_scale {
            ForceScale::Fixed(s) => s,
            ForceScale::Gross => 1.0,
        };
        for (name, value) in [
            ("newton.residual_tol", self.residual.unwrap_or(1.0)),
            ("newton.step_tol", self.step.unwrap_or(1.0)),
            ("newton.force_scale", scale),
            ("newton.length_scale", self.length_scale),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Some((name, value, "finite and > 0"));
            }
        }
        if self.residual.is_none() && self.step.is_none() {
            return Some((
                "newton.criterion",
                0.0,
                "a residual test, a step test or both",
            ));
        }
        None
    }
}

impl ConvergenceTest for Tolerances {
    fn verdict(&self, p: &Progress) -> Verdict {
        let residual_ok = self
            .residual
            .is_none_or(|_| p.residual_norm <= self.residual_tolerance(p));
        // a start that meets the residual test needs no step; a step test
        // alone has nothing to judge before the first step
        let step_ok = self.step.is_none_or(|s| {
            p.last_step <= s * self.length_scale || (p.iteration == 0 && self.residual.is_some())
        });
        if residual_ok && step_ok {
            Verdict::Converged
        } else {
            Verdict::Continue
        }
    }

    fn residual_tolerance(&self, p: &Progress) -> f64 {
        self.residual.map_or(f64::INFINITY, |r| r * self.scale(p))
    }

    fn unmet(&self, p: &Progress) -> String {
        let mut unmet = Vec::new();
        if let Some(r) = self.residual {
            let tol = self.residual_tolerance(p);
            if p.residual_norm > tol {
                let scale = match self.force_scale {
                    ForceScale::Fixed(s) => format!("{s:.1e}"),
                    ForceScale::Gross => {
                        format!("the gross force {:.3e}", self.scale(p))
                    }
                };
                unmet.push(format!(
                    "‖g‖ = {:.3e} > {tol:.3e} ({r:.1e} × {scale})",
                    p.residual_norm
                ));
            }
        }
        if let Some(s) = self.step {
            let tol = s * self.length_scale;
            if p.last_step > tol {
                unmet.push(format!(
                    "the last step ‖δ‖ = {:.3e} > {tol:.3e}",
                    p.last_step
                ));
            }
        }
        if unmet.is_empty() {
            "every criterion met at the limit".into()
        } else {
            unmet.join(" and ")
        }
    }
}
