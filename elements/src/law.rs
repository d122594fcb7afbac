//! Constitutive laws of a bar: the energy as a function of the current length.
//!
//! A bar element (nodal or vertex) owns a law and asks it for `W(l)`. The
//! law is the part of an element most worth differentiating automatically:
//! rest-length evolution (rheology) makes `W` depend on `l` through the
//! update `L_(n+1)(l)`, and AD of `W(l, L(l))` in the single variable `l`
//! gives the consistent tangent for a few nanoseconds.

use crate::ad::Scalar;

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
    /// A law with stiffness `k` and rest length `rest`.
    pub fn new(k: f64, rest: f64) -> Self {
        Self { k, rest }
    }
}

impl BarLaw for Elastic {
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
