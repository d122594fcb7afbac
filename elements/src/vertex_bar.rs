//! The vertex bar: a piece of cell boundary between two vertices.

use crate::ad::{Scalar, compose_in_place, scalar_derivatives};
use crate::element::{Element, MAX_DOFS};
use crate::geometry::{Vertex, segment_length, segment_length_gradient};
use crate::law::{BarLaw, Elastic};

/// A bar between two vertices `y_I`, `y_J`, each interpolated in its own
/// triangle; `W = ψ(‖y_I − y_J‖)` with ψ the bar law. Its local DOFs are the
/// distinct nodes of the two triangles (usually 4, i.e. 8 DOFs) followed by
/// the ξ of relaxed vertices.
#[derive(Clone, Debug, PartialEq)]
pub struct VertexBar<L = Elastic> {
    /// The two end vertices.
    pub ends: [Vertex; 2],
    /// The constitutive law.
    pub law: L,
    ndofs: usize,
}

impl<L: BarLaw> VertexBar<L> {
    /// A bar between vertices `vi` and `vj`; the local DOF count is the
    /// extent of the DOFs they read.
    pub fn new(vi: Vertex, vj: Vertex, law: L) -> Self {
        let ndofs = vi.dof_extent().max(vj.dof_extent());
        assert!(ndofs <= MAX_DOFS);
        Self {
            ends: [vi, vj],
            law,
            ndofs,
        }
    }

    /// The bar's current length.
    pub fn length(&self, u: &[f64]) -> f64 {
        let [yi, yj] = [self.ends[0].position(u), self.ends[1].position(u)];
        let (dx, dy) = (yi[0] - yj[0], yi[1] - yj[1]);
        (dx * dx + dy * dy).sqrt()
    }

    #[inline]
    fn eval_with(
        &self,
        u: &[f64],
        g: &mut [f64],
        h: &mut [f64],
        psi: impl Fn(f64) -> Option<(f64, f64, f64)>,
    ) -> Option<f64> {
        let n = self.ndofs;
        let (g, h) = (&mut g[..n], &mut h[..n * n]);
        let l = segment_length(&self.ends[0], &self.ends[1], u, g, h);
        let (w, dw, d2w) = psi(l)?;
        compose_in_place(dw, d2w, g, h);
        Some(w)
    }
}

impl<L: BarLaw> Element for VertexBar<L> {
    fn name(&self) -> &'static str {
        "vertex_bar"
    }

    fn ndofs(&self) -> usize {
        self.ndofs
    }

    fn energy<D: Scalar>(&self, u: &[D]) -> D {
        let [yi, yj] = [self.ends[0].position(u), self.ends[1].position(u)];
        let (dx, dy) = (yi[0] - yj[0], yi[1] - yj[1]);
        self.law.energy((dx * dx + dy * dy).sqrt())
    }

    fn evaluate_residual(&self, u: &[f64], g: &mut [f64]) -> Option<f64> {
        let g = &mut g[..self.ndofs];
        let l = segment_length_gradient(&self.ends[0], &self.ends[1], u, g);
        let (w, dw) = match self.law.derivatives_hand(l) {
            Some((w, dw, _)) => (w, dw),
            None => {
                let (w, dw, _) = scalar_derivatives(|x| self.law.energy(x), l);
                (w, dw)
            }
        };
        g.iter_mut().for_each(|x| *x *= dw);
        Some(w)
    }

    fn commit(&mut self, u: &[f64]) {
        self.law.commit(self.length(u));
    }

    fn set_time_step(&mut self, dt: f64) {
        self.law.set_time_step(dt);
    }

    fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        let psi = |l| Some(scalar_derivatives(|x| self.law.energy(x), l));
        self.eval_with(u, g, h, psi).unwrap_or(f64::NAN)
    }

    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        self.eval_with(u, g, h, |l| self.law.derivatives_hand(l))
    }
}
