//! A prescribed nodal force, as an element.

use crate::ad::{Scalar, scalar_derivatives};
use crate::element::Element;

/// A constant force `F` on a node: `W = −F·x`, local DOFs `[x, y]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodalLoad {
    /// The force.
    pub force: [f64; 2],
}

impl NodalLoad {
    /// A load `force`.
    pub fn new(force: [f64; 2]) -> Self {
        Self { force }
    }
}

impl Element for NodalLoad {
    fn name(&self) -> &'static str {
        "nodal_load"
    }

    fn ndofs(&self) -> usize {
        2
    }

    fn energy<D: Scalar>(&self, u: &[D]) -> D {
        -(u[0] * self.force[0] + u[1] * self.force[1])
    }

    /// The energy is separable, `W = ψ_x(x) + ψ_y(y)` with `ψ_c(s) = −F_c s`:
    /// two scalar pieces, each differentiated by a second-order dual.
    fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        let (w0, g0, h0) = scalar_derivatives(|s| -(s * self.force[0]), u[0]);
        let (w1, g1, h1) = scalar_derivatives(|s| -(s * self.force[1]), u[1]);
        g[..2].copy_from_slice(&[g0, g1]);
        h[..4].copy_from_slice(&[h0, 0.0, 0.0, h1]);
        w0 + w1
    }

    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        g[..2].copy_from_slice(&[-self.force[0], -self.force[1]]);
        h[..4].fill(0.0);
        Some(-(u[0] * self.force[0] + u[1] * self.force[1]))
    }
}
