//! The dashpot: the viscous branch of a Kelvin–Voigt bar.

use super::{BarLaw, LawError, Validate, stored_dt};
use crate::ad::Scalar;

/// A linear dashpot between two points, backward Euler in time:
///
/// ```text
/// W(l) = (η / 2Δt) ((l − l_n)/L_0)²,   dW/dl = η ε̇ / L_0,
/// ε̇ = (l − l_n)/(L_0 Δt),
/// ```
///
/// i.e. the bar force is `η ε̇ / L_0` — the viscous analogue of an elastic
/// bar's `k ε / L` (`η` in `k` × time). A Kelvin–Voigt bar is an
/// [`Elastic`](super::Elastic) element plus a `Dashpot` element on the same
/// DOFs; under a constant end force `F` its strain creeps as
/// `(F L_0/k)(1 − exp(−k t/η))` (first order in `Δt`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dashpot {
    /// Viscosity `η > 0` (energy × time).
    pub eta: f64,
    /// Time step `Δt > 0` of the step under way.
    pub dt: f64,
    /// Reference length `L_0 > 0` of the strain rate.
    pub rest: f64,
    /// History: the committed length `l_n > 0`.
    pub length: f64,
}

impl Dashpot {
    /// A dashpot of viscosity `eta`, time step `dt` and reference length
    /// `rest`, starting at `l_n = rest` (see [`Dashpot::with_length`]).
    pub fn new(eta: f64, dt: f64, rest: f64) -> Result<Self, LawError> {
        let law = Self {
            eta,
            dt,
            rest,
            length: rest,
        };
        law.validate()?;
        Ok(law)
    }

    /// The same dashpot with history `l_n = length`.
    pub fn with_length(mut self, length: f64) -> Result<Self, LawError> {
        self.length = length;
        self.validate()?;
        Ok(self)
    }

    /// Checks every parameter and the history.
    pub fn validate(&self) -> Result<(), LawError> {
        let c = Validate("dashpot");
        c.positive("eta", self.eta)?;
        c.positive("dt", self.dt)?;
        c.positive("rest", self.rest)?;
        c.positive("length", self.length)?;
        Ok(())
    }

    /// `η / (Δt L_0²)`, the dashpot's stiffness over the step.
    fn stiffness(&self) -> f64 {
        self.eta / (self.dt * self.rest * self.rest)
    }
}

impl BarLaw for Dashpot {
    crate::state::fields_state!(Dashpot {
        eta,
        dt,
        rest,
        length
    });

    fn name(&self) -> &'static str {
        "dashpot"
    }

    #[inline]
    fn energy<D: Scalar>(&self, l: D) -> D {
        let d = l - self.length;
        d * d * (0.5 * self.stiffness())
    }

    #[inline]
    fn derivatives_hand(&self, l: f64) -> Option<(f64, f64, f64)> {
        let (c, d) = (self.stiffness(), l - self.length);
        Some((0.5 * c * d * d, c * d, c))
    }

    /// The length at which the dashpot's force vanishes, `l_n`.
    fn rest_length(&self, _l: f64) -> f64 {
        self.length
    }

    fn commit(&mut self, l: f64) {
        self.length = l;
    }

    fn set_time_step(&mut self, dt: f64) {
        self.dt = stored_dt(dt);
    }
}
