//! A prescribed nodal force, as an element.

use crate::ad::Scalar;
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

    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        g[..2].copy_from_slice(&[-self.force[0], -self.force[1]]);
        h[..4].fill(0.0);
        Some(-(u[0] * self.force[0] + u[1] * self.force[1]))
    }
}
