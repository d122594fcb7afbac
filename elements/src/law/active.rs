//! The active (contractile) rest-length law.

use super::{
    BarLaw, LawError, Validate, stored_dt, strain_energy, strain_energy_derivatives,
    strain_energy_with,
};
use crate::ad::Scalar;
use crate::sensitivity::{Seed, SensitivityError};

/// Active, contractile bar: the rest length chases the current length,
///
/// ```text
/// L̇/L = γ (ε − ε_c),  ε = l/L − 1,   i.e.   L̇ = γ (l − (1 + ε_c) L),
/// ```
///
/// so a held bar relaxes (rate ≈ `γ`) to the homeostatic strain `ε = ε_c`
/// (`L → l/(1 + ε_c)`); with `ε_c = 0` it behaves like a Maxwell fluid.
/// The θ-scheme makes the new rest length linear in the current length:
///
/// ```text
/// L_(n+1)(l) = [L_n (1 − (1−θ) Δt γ (1+ε_c)) + Δt γ ((1−θ) l_n + θ l)]
///              / (1 + θ Δt γ (1+ε_c)),
/// ∂L_(n+1)/∂l = θ Δt γ / (1 + θ Δt γ (1+ε_c)),
/// ```
///
/// and the step's energy is `W(l) = ½ k (l/L_(n+1)(l) − 1)²`, whose total
/// derivatives are the residual and the consistent tangent (the update is
/// written generically, so AD carries `∂L/∂l`; the hand derivatives carry it
/// too). Units: `k` energy, `γ` 1/time, `ε_c` dimensionless, lengths as the
/// mesh. A non-positive `L_(n+1)` (possible for `θ < 1` when
/// `(1−θ) Δt γ (1+ε_c) > 1`) gives a NaN energy: the step fails and can be
/// retried with a smaller `Δt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Active {
    /// Stiffness `k ≥ 0` (energy).
    pub k: f64,
    /// Rate `γ ≥ 0` (1/time); 0 gives an elastic bar.
    pub gamma: f64,
    /// Homeostatic (contractile) strain `ε_c > −1`.
    pub eps_c: f64,
    /// θ of the θ-scheme, in `(0, 1]`.
    pub theta: f64,
    /// Time step `Δt > 0` of the step under way.
    pub dt: f64,
    /// History: the committed rest length `L_n > 0`.
    pub rest: f64,
    /// History: the committed current length `l_n > 0`.
    pub length: f64,
    /// `true` (the default): the hand tangent is the consistent one. `false`
    /// — **for tests and teaching only** — makes [`BarLaw::derivatives_hand`]
    /// drop the `∂L/∂l` terms from the tangent (it returns the tangent of
    /// a bar whose rest length is frozen at `L_(n+1)`, `k/L²`), while the
    /// residual stays exact: Newton still converges to the right answer,
    /// but only linearly. The AD path is always consistent, and the tangent
    /// checker reports the defect.
    pub consistent: bool,
}

impl Active {
    /// An active law with stiffness `k`, rate `gamma`, homeostatic strain
    /// `eps_c`, scheme parameter `theta`, time step `dt`, and initial rest
    /// length `rest` (history `L_n = l_n = rest`: a stress-free start; see
    /// [`Active::with_history`]).
    pub fn new(
        k: f64,
        gamma: f64,
        eps_c: f64,
        theta: f64,
        dt: f64,
        rest: f64,
    ) -> Result<Self, LawError> {
        let law = Self {
            k,
            gamma,
            eps_c,
            theta,
            dt,
            rest,
            length: rest,
            consistent: true,
        };
        law.validate()?;
        Ok(law)
    }

    /// The same law with history `L_n = rest`, `l_n = length`.
    pub fn with_history(mut self, rest: f64, length: f64) -> Result<Self, LawError> {
        (self.rest, self.length) = (rest, length);
        self.validate()?;
        Ok(self)
    }

    /// Checks every parameter and the history.
    pub fn validate(&self) -> Result<(), LawError> {
        let c = Validate("active");
        c.non_negative("k", self.k)?;
        c.non_negative("gamma", self.gamma)?;
        c.strain("eps_c", self.eps_c)?;
        c.theta(self.theta)?;
        c.positive("dt", self.dt)?;
        c.positive("rest", self.rest)?;
        c.positive("length", self.length)?;
        Ok(())
    }

    /// `∂L_(n+1)/∂l = θ Δt γ / (1 + θ Δt γ (1+ε_c))`.
    pub fn rest_slope(&self) -> f64 {
        let c = self.theta * self.dt * self.gamma;
        c / (1.0 + c * (1.0 + self.eps_c))
    }

    /// The θ-scheme update `L_(n+1)(l)`, for any scalar.
    #[inline]
    fn update<D: Scalar>(&self, l: D) -> D {
        let (th, c, h) = (self.theta, self.dt * self.gamma, 1.0 + self.eps_c);
        let known = self.rest * (1.0 - (1.0 - th) * c * h) + c * (1.0 - th) * self.length;
        (l * (c * th) + known) * (1.0 + th * c * h).recip()
    }
}

impl Active {
    /// [`Active::update`] with `γ`, `ε_c` and the history `L_n, l_n` read
    /// through `seed` (the sensitivities' path).
    fn update_with<D: Scalar>(&self, seed: &Seed<'_, D>, l: D) -> D {
        let th = self.theta;
        let c = seed.param("gamma", self.gamma) * self.dt;
        let h = seed.param("eps_c", self.eps_c) + 1.0;
        let (rest, length) = (seed.history(0, self.rest), seed.history(1, self.length));
        let known = rest * (-(c * h) * (1.0 - th) + 1.0) + c * (1.0 - th) * length;
        (l * (c * th) + known) / (c * h * th + 1.0)
    }
}

impl BarLaw for Active {
    crate::state::fields_state!(
        Active {
            k,
            gamma,
            eps_c,
            theta,
            dt,
            rest,
            length
        },
        flags { consistent }
    );

    fn name(&self) -> &'static str {
        "active"
    }

    #[inline]
    fn energy<D: Scalar>(&self, l: D) -> D {
        strain_energy(self.k, l, self.update(l))
    }

    #[inline]
    fn derivatives_hand(&self, l: f64) -> Option<(f64, f64, f64)> {
        let rest = self.update(l);
        if rest.is_nan() || rest <= 0.0 {
            return Some((f64::NAN, f64::NAN, f64::NAN));
        }
        let (w, dw, d2w) = strain_energy_derivatives(self.k, l, rest, self.rest_slope(), 0.0);
        let d2w = if self.consistent {
            d2w
        } else {
            self.k / (rest * rest)
        };
        Some((w, dw, d2w))
    }

    fn rest_length(&self, l: f64) -> f64 {
        self.update(l)
    }

    fn energy_with<D: Scalar>(&self, seed: &Seed<'_, D>, l: D) -> Result<D, SensitivityError> {
        let k = seed.param("k", self.k);
        Ok(strain_energy_with(k, l, self.update_with(seed, l)))
    }

    /// `L_n, l_n`.
    fn history_len(&self) -> usize {
        2
    }

    fn next_history_with<D: Scalar>(
        &self,
        seed: &Seed<'_, D>,
        l: D,
        out: &mut [D],
    ) -> Result<(), SensitivityError> {
        out[0] = self.update_with(seed, l);
        out[1] = l;
        Ok(())
    }

    fn commit(&mut self, l: f64) {
        self.rest = self.update(l);
        self.length = l;
    }

    fn set_time_step(&mut self, dt: f64) {
        self.dt = stored_dt(dt);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ad::scalar_derivatives;
    use approx::assert_abs_diff_eq;

    #[test]
    fn ad_carries_the_rest_length_slope() {
        let law = Active::new(2.0, 0.7, 0.2, 0.5, 0.3, 1.0)
            .unwrap()
            .with_history(1.1, 1.05)
            .unwrap();
        let (_, d, d2) = scalar_derivatives(|x| law.update(x), 1.4);
        assert_abs_diff_eq!(d, law.rest_slope(), epsilon = 1e-15);
        assert_eq!(d2, 0.0);
        let (w, dw, d2w) = law.derivatives_hand(1.4).unwrap();
        let (wa, dwa, d2wa) = scalar_derivatives(|x| law.energy(x), 1.4);
        assert_abs_diff_eq!(w, wa, epsilon = 1e-15);
        assert_abs_diff_eq!(dw, dwa, epsilon = 1e-14);
        assert_abs_diff_eq!(d2w, d2wa, epsilon = 1e-14);
    }

    #[test]
    fn gamma_zero_is_elastic() {
        let law = Active::new(2.0, 0.0, 0.3, 0.5, 1.0, 1.2).unwrap();
        let e = super::super::Elastic::new(2.0, 1.2);
        assert_eq!(law.derivatives_hand(1.5), e.derivatives_hand(1.5));
    }

    #[test]
    fn the_inconsistent_variant_keeps_the_residual_and_freezes_the_tangent() {
        let mut law = Active::new(1.0, 1.0, 0.0, 0.5, 1.0, 1.0).unwrap();
        let exact = law.derivatives_hand(1.3).unwrap();
        law.consistent = false;
        let frozen = law.derivatives_hand(1.3).unwrap();
        let rest = law.rest_length(1.3);
        assert_eq!((exact.0, exact.1), (frozen.0, frozen.1));
        assert_eq!(frozen.2, 1.0 / (rest * rest));
        assert!((exact.2 - frozen.2).abs() > 0.1);
    }
}
