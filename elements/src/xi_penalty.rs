//! The ξ-penalty: a viscous-like brake on a relaxed vertex sliding in its
//! triangle.

use crate::ad::{Scalar, scalar_derivatives};
use crate::element::Element;

/// `W = ½ λ_ξ ‖ξ − ξ_prev‖²` over the two local DOFs `ξ = (ξ1, ξ2)`;
/// `λ_ξ ≈ η/Δt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct XiPenalty {
    /// Penalty `λ_ξ ≥ 0`.
    pub lambda: f64,
    /// `ξ` at the previous converged step.
    pub prev: [f64; 2],
}

impl XiPenalty {
    /// A penalty `lambda` towards `prev`.
    pub fn new(lambda: f64, prev: [f64; 2]) -> Self {
        Self { lambda, prev }
    }

    #[inline]
    fn psi<D: Scalar>(&self, s: D) -> D {
        s * s * (0.5 * self.lambda)
    }
}

impl Element for XiPenalty {
    fn name(&self) -> &'static str {
        "xi_penalty"
    }

    fn ndofs(&self) -> usize {
        2
    }

    fn energy<D: Scalar>(&self, u: &[D]) -> D {
        self.psi(u[0] - self.prev[0]) + self.psi(u[1] - self.prev[1])
    }

    /// The converged ξ becomes the reference of the next step.
    fn commit(&mut self, u: &[f64]) {
        self.prev = [u[0], u[1]];
    }

    /// Two scalar pieces `s_c = ξ_c − ξ_prev,c`, each with `∂s/∂ξ = 1`.
    fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        let (w0, d0, dd0) = scalar_derivatives(|x| self.psi(x), u[0] - self.prev[0]);
        let (w1, d1, dd1) = scalar_derivatives(|x| self.psi(x), u[1] - self.prev[1]);
        g[..2].copy_from_slice(&[d0, d1]);
        h[..4].copy_from_slice(&[dd0, 0.0, 0.0, dd1]);
        w0 + w1
    }

    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        let s = [u[0] - self.prev[0], u[1] - self.prev[1]];
        g[..2].copy_from_slice(&[self.lambda * s[0], self.lambda * s[1]]);
        h[..4].copy_from_slice(&[self.lambda, 0.0, 0.0, self.lambda]);
        Some(0.5 * self.lambda * (s[0] * s[0] + s[1] * s[1]))
    }
}
