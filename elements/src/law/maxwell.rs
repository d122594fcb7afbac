//! The Maxwell (spring–dashpot in series) law.

use super::{BarLaw, LawError, Validate, stored_dt};
use crate::ad::Scalar;

/// Maxwell bar: a spring `k` in series with a dashpot `η`,
///
/// ```text
/// σ̇ = k (ε̇ − σ/η),   ε = (l − L_0)/L_0,
/// ```
///
/// discretised by the θ-scheme:
///
/// ```text
/// σ_(n+1) = a k Δε + b σ_n,   Δε = ε_(n+1) − ε_n,
/// a = (1 + k θ Δt/η)^(−1),   b = a (1 + k Δt (θ − 1)/η),
/// W(l) = ½ a k Δε² + b σ_n Δε      (MODEL.md §4, as written there).
/// ```
///
/// Units and scaling: `σ` is the stress in the sense of the other laws
/// (`σ = k ε`, energy units), `η` is `k` × time, and `dW/dΔε = σ_(n+1)`,
/// so the bar force is `dW/dl = σ_(n+1)/L_0` — the same convention as an
/// elastic bar, whose force is `k ε / L`. A held strain relaxes as
/// `σ_0 exp(−k t/η)` (second order in `Δt` for `θ = ½`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Maxwell {
    /// Spring stiffness `k ≥ 0` (energy).
    pub k: f64,
    /// Viscosity `η > 0` (energy × time).
    pub eta: f64,
    /// θ of the θ-scheme, in `(0, 1]`.
    pub theta: f64,
    /// Time step `Δt > 0` of the step under way.
    pub dt: f64,
    /// Reference length `L_0 > 0` of the strain.
    pub rest: f64,
    /// History: the committed strain `ε_n`.
    pub strain: f64,
    /// History: the committed stress `σ_n` (energy units).
    pub stress: f64,
}

impl Maxwell {
    /// A Maxwell law with stiffness `k`, viscosity `eta`, scheme parameter
    /// `theta`, time step `dt` and reference length `rest`, unstrained and
    /// unstressed (see [`Maxwell::with_history`]).
    pub fn new(k: f64, eta: f64, theta: f64, dt: f64, rest: f64) -> Result<Self, LawError> {
        let law = Self {
            k,
            eta,
            theta,
            dt,
            rest,
            strain: 0.0,
            stress: 0.0,
        };
        law.validate()?;
        Ok(law)
    }

    /// The same law with history `ε_n = strain`, `σ_n = stress` (e.g. the
    /// instantaneous elastic response `σ = k ε` of a sudden stretch).
    pub fn with_history(mut self, strain: f64, stress: f64) -> Result<Self, LawError> {
        (self.strain, self.stress) = (strain, stress);
        self.validate()?;
        Ok(self)
    }

    /// Checks every parameter and the history.
    pub fn validate(&self) -> Result<(), LawError> {
        let c = Validate("maxwell");
        c.non_negative("k", self.k)?;
        c.positive("eta", self.eta)?;
        c.theta(self.theta)?;
        c.positive("dt", self.dt)?;
        c.positive("rest", self.rest)?;
        c.finite("strain", self.strain)?;
        c.finite("stress", self.stress)?;
        Ok(())
    }

    /// The scheme's coefficients `(a, b)`.
    pub fn coefficients(&self) -> (f64, f64) {
        let r = self.k * self.dt / self.eta;
        let a = (1.0 + self.theta * r).recip();
        (a, a * (1.0 + r * (self.theta - 1.0)))
    }

    /// The stress `σ_(n+1)` at current length `l`.
    pub fn stress_at(&self, l: f64) -> f64 {
        let (a, b) = self.coefficients();
        a * self.k * self.increment(l) + b * self.stress
    }

    /// `Δε = (l − L_0)/L_0 − ε_n` for any scalar.
    #[inline]
    fn increment<D: Scalar>(&self, l: D) -> D {
        l * self.rest.recip() - (1.0 + self.strain)
    }
}

impl BarLaw for Maxwell {
    crate::state::fields_state!(Maxwell {
        k,
        eta,
        theta,
        dt,
        rest,
        strain,
        stress
    });

    fn name(&self) -> &'static str {
        "maxwell"
    }

    #[inline]
    fn energy<D: Scalar>(&self, l: D) -> D {
        let (a, b) = self.coefficients();
        let de = self.increment(l);
        de * (de * (0.5 * a * self.k) + b * self.stress)
    }

    #[inline]
    fn derivatives_hand(&self, l: f64) -> Option<(f64, f64, f64)> {
        let (a, b) = self.coefficients();
        let de = self.increment(l);
        let inv = self.rest.recip();
        Some((
            de * (0.5 * a * self.k * de + b * self.stress),
            (a * self.k * de + b * self.stress) * inv,
            a * self.k * inv * inv,
        ))
    }

    /// The spring's natural length given the dashpot's extension:
    /// `l − L_0 σ_(n+1)/k` (`L_0` when `k = 0`).
    fn rest_length(&self, l: f64) -> f64 {
        if self.k > 0.0 {
            l - self.rest * self.stress_at(l) / self.k
        } else {
            self.rest
        }
    }

    fn commit(&mut self, l: f64) {
        self.stress = self.stress_at(l);
        self.strain = l / self.rest - 1.0;
    }

    fn set_time_step(&mut self, dt: f64) {
        self.dt = stored_dt(dt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn an_infinite_viscosity_limit_is_elastic() {
        let mut law = Maxwell::new(2.0, 1e300, 0.5, 1.0, 1.0).unwrap();
        law.commit(1.2);
        assert_abs_diff_eq!(law.stress, 2.0 * 0.2, epsilon = 1e-15);
        // force = σ/L0, like an elastic bar with L = L0
        assert_abs_diff_eq!(law.tension(1.3), 2.0 * 0.3, epsilon = 1e-14);
    }
}
