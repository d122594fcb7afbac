//! One type for every law of the library, so that one element set holds
//! bars of different laws and a network changes law without changing type.

use super::{Active, BarLaw, Dashpot, Elastic, LawError, Maxwell, PowerLaw};
use crate::ad::Scalar;
use crate::sensitivity::{Seed, SensitivityError};

/// Any built-in bar law (dispatch by `match`: one predictable branch per
/// evaluation).
#[derive(Clone, Debug, PartialEq)]
pub enum AnyLaw {
    /// Linear elastic.
    Elastic(Elastic),
    /// Active / contractile.
    Active(Active),
    /// Power-law rest-length evolution.
    PowerLaw(PowerLaw),
    /// Maxwell viscoelastic.
    Maxwell(Maxwell),
    /// Viscous dashpot (the branch of a Kelvin–Voigt bar).
    Dashpot(Dashpot),
}

/// A law without its rest length and time step: what a network is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Material {
    /// `½ k ε²`.
    Elastic,
    /// `L̇ = γ (l − (1+ε_c) L)`.
    Active {
        /// Rate γ (1/time).
        gamma: f64,
        /// Homeostatic strain ε_c.
        eps_c: f64,
    },
    /// `L̇/L = γ/(ε+1) · s(ε − ε_c)`, `s(z) = sign(z)|z|^n`.
    PowerLaw {
        /// Rate γ.
        gamma: f64,
        /// Homeostatic strain ε_c.
        eps_c: f64,
        /// Exponent n.
        n: f64,
    },
    /// `σ̇ = k (ε̇ − σ/η)`.
    Maxwell {
        /// Viscosity η.
        eta: f64,
    },
    /// `W = (η/2Δt)((l − l_n)/L0)²` (the stiffness is not used).
    Dashpot {
        /// Viscosity η.
        eta: f64,
    },
}

impl Material {
    /// The law of this material with stiffness `k`, rest length `rest`,
    /// scheme `theta` and time step `dt`.
    pub fn law(&self, k: f64, rest: f64, theta: f64, dt: f64) -> Result<AnyLaw, LawError> {
        Ok(match *self {
            Material::Elastic => AnyLaw::Elastic(Elastic::checked(k, rest)?),
            Material::Active { gamma, eps_c } => {
                AnyLaw::Active(Active::new(k, gamma, eps_c, theta, dt, rest)?)
            }
            Material::PowerLaw { gamma, eps_c, n } => {
                AnyLaw::PowerLaw(PowerLaw::new(k, gamma, eps_c, n, theta, dt, rest)?)
            }
            Material::Maxwell { eta } => AnyLaw::Maxwell(Maxwell::new(k, eta, theta, dt, rest)?),
            Material::Dashpot { eta } => AnyLaw::Dashpot(Dashpot::new(eta, dt, rest)?),
        })
    }
}

macro_rules! dispatch {
    ($self:expr, $law:ident => $e:expr) => {
        match $self {
            AnyLaw::Elastic($law) => $e,
            AnyLaw::Active($law) => $e,
            AnyLaw::PowerLaw($law) => $e,
            AnyLaw::Maxwell($law) => $e,
            AnyLaw::Dashpot($law) => $e,
        }
    };
}

impl AnyLaw {
    /// The stiffness-like parameter that scales the law's tension (for the
    /// elastic, active, power and Maxwell laws `k`; for a dashpot `η`).
    pub fn stiffness(&self) -> f64 {
        match self {
            AnyLaw::Elastic(l) => l.k,
            AnyLaw::Active(l) => l.k,
            AnyLaw::PowerLaw(l) => l.k,
            AnyLaw::Maxwell(l) => l.k,
            AnyLaw::Dashpot(l) => l.eta,
        }
    }

    /// Multiplies the homeostatic strain `ε_c` of an active or power law by
    /// `factor` (other laws have none).
    pub fn scale_contractility(&mut self, factor: f64) {
        match self {
            AnyLaw::Active(l) => l.eps_c *= factor,
            AnyLaw::PowerLaw(l) => l.eps_c *= factor,
            _ => {}
        }
    }

    /// Multiplies the stiffness-like parameter by `factor` (ablation).
    pub fn scale_stiffness(&mut self, factor: f64) {
        match self {
            AnyLaw::Elastic(l) => l.k *= factor,
            AnyLaw::Active(l) => l.k *= factor,
            AnyLaw::PowerLaw(l) => l.k *= factor,
            AnyLaw::Maxwell(l) => l.k *= factor,
            AnyLaw::Dashpot(l) => l.eta *= factor,
        }
    }
}

impl AnyLaw {
    /// The committed rest length of a rest-length law (elastic, active,
    /// power law); `None` for Maxwell and dashpot branches, whose state is
    /// a stress history, not a rest length.
    pub fn committed_rest(&self) -> Option<f64> {
        match self {
            AnyLaw::Elastic(l) => Some(l.rest),
            AnyLaw::Active(l) => Some(l.rest),
            AnyLaw::PowerLaw(l) => Some(l.rest),
            AnyLaw::Maxwell(_) | AnyLaw::Dashpot(_) => None,
        }
    }

    /// Sets the committed state of a bar at current length `l` with rest
    /// length `rest`: `L_n = rest`, `l_n = l` (a Maxwell branch restarts
    /// stress-free with natural length `rest`; a dashpot forgets its rate).
    pub fn reset_rest(&mut self, rest: f64, l: f64) {
        match self {
            AnyLaw::Elastic(law) => law.rest = rest,
            AnyLaw::Active(law) => (law.rest, law.length) = (rest, l),
            AnyLaw::PowerLaw(law) => (law.rest, law.length) = (rest, l),
            AnyLaw::Maxwell(law) => {
                (law.rest, law.strain, law.stress) = (rest, l / rest - 1.0, 0.0)
            }
            AnyLaw::Dashpot(law) => law.length = l,
        }
    }

    /// Takes over `old`'s history — the committed state a time step starts
    /// from (`L_n, l_n`; a Maxwell branch's `ε_n, σ_n`; a dashpot's `l_n`)
    /// — when `old` is the same law; this law's parameters, time step and
    /// scheme stay. Returns whether the variants matched (an elastic bar
    /// has no history: `true`, nothing taken).
    pub fn continue_from(&mut self, old: &AnyLaw) -> bool {
        match (self, old) {
            (AnyLaw::Elastic(_), AnyLaw::Elastic(_)) => {}
            (AnyLaw::Active(new), AnyLaw::Active(old)) => {
                (new.rest, new.length) = (old.rest, old.length)
            }
            (AnyLaw::PowerLaw(new), AnyLaw::PowerLaw(old)) => {
                (new.rest, new.length) = (old.rest, old.length)
            }
            (AnyLaw::Maxwell(new), AnyLaw::Maxwell(old)) => {
                (new.strain, new.stress) = (old.strain, old.stress)
            }
            (AnyLaw::Dashpot(new), AnyLaw::Dashpot(old)) => new.length = old.length,
            _ => return false,
        }
        true
    }

    /// The static bar force of a rest-length law in its committed state at
    /// length `l`: `k (l/L − 1)/L` (`None` for Maxwell and dashpot).
    pub fn static_tension(&self, l: f64) -> Option<f64> {
        let rest = self.committed_rest()?;
        Some(self.stiffness() * (l / rest - 1.0) / rest)
    }

    /// The rest length that makes the static force `f` at length `l`:
    /// `1/L = (k + √(k² + 4 k l f)) / (2 k l)`, which exists while
    /// `f ≥ −k/(4l)` (the largest compression any rest length gives).
    /// Returns `(L, clamped)`: beyond that bound `f` is clamped to it.
    pub fn rest_for_tension(&self, f: f64, l: f64) -> Option<(f64, bool)> {
        self.committed_rest()?;
        let k = self.stiffness();
        if k <= 0.0 || l <= 0.0 {
            return None;
        }
        let limit = -k / (4.0 * l);
        let (f, clamped) = if f < limit { (limit, true) } else { (f, false) };
        let disc = (k * k + 4.0 * k * l * f).max(0.0);
        Some((2.0 * k * l / (k + disc.sqrt()), clamped))
    }
}

impl BarLaw for AnyLaw {
    fn name(&self) -> &'static str {
        dispatch!(self, l => l.name())
    }

    #[inline]
    fn energy<D: Scalar>(&self, l: D) -> D {
        dispatch!(self, law => law.energy(l))
    }

    #[inline]
    fn derivatives_hand(&self, l: f64) -> Option<(f64, f64, f64)> {
        dispatch!(self, law => law.derivatives_hand(l))
    }

    fn rest_length(&self, l: f64) -> f64 {
        dispatch!(self, law => law.rest_length(l))
    }

    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, l: S) -> Result<S, SensitivityError> {
        dispatch!(self, law => law.energy_with(seed, l))
    }

    fn history_len(&self) -> usize {
        dispatch!(self, law => law.history_len())
    }

    fn next_history_with<S: Scalar>(
        &self,
        seed: &Seed<'_, S>,
        l: S,
        out: &mut [S],
    ) -> Result<(), SensitivityError> {
        dispatch!(self, law => law.next_history_with(seed, l, out))
    }

    fn commit(&mut self, l: f64) {
        dispatch!(self, law => law.commit(l))
    }

    fn set_time_step(&mut self, dt: f64) {
        dispatch!(self, law => law.set_time_step(dt))
    }

    /// The variant's code, then its fields.
    fn save_state(&self, out: &mut Vec<f64>) {
        out.push(self.code());
        dispatch!(self, law => law.save_state(out))
    }

    /// Into the same variant only (a law's kind is not history).
    fn restore_state(
        &mut self,
        from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        from.expect("law kind", self.code())?;
        dispatch!(self, law => law.restore_state(from))
    }
}

impl AnyLaw {
    /// The variant as a number, for a saved state.
    fn code(&self) -> f64 {
        match self {
            AnyLaw::Elastic(_) => 0.0,
            AnyLaw::Active(_) => 1.0,
            AnyLaw::PowerLaw(_) => 2.0,
            AnyLaw::Maxwell(_) => 3.0,
            AnyLaw::Dashpot(_) => 4.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dispatch_matches_the_inner_law() {
        let inner = Active::new(2.0, 0.3, 0.1, 0.5, 0.2, 1.0).unwrap();
        let any = AnyLaw::Active(inner);
        for l in [0.8, 1.0, 1.3] {
            assert_eq!(any.energy(l), inner.energy(l));
            assert_eq!(any.derivatives_hand(l), inner.derivatives_hand(l));
            assert_eq!(any.rest_length(l), inner.rest_length(l));
        }
        let e = Material::Maxwell { eta: -1.0 }
            .law(1.0, 1.0, 0.5, 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("eta"), "{e}");
        let e = Material::Elastic
            .law(f64::NAN, 1.0, 0.5, 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains('k'), "{e}");
    }
}
