//! The cell-area penalty: keeps a cell's area near its reference area.

use crate::ad::{Scalar, compose_in_place, scalar_derivatives};
use crate::element::{Element, MAX_DOFS};
use crate::geometry::{Vertex, ring_area, ring_area_derivatives, ring_area_gradient};

/// `W = ½ λ_A (A − A0)²` with `A` the shoelace area of the cell's vertex
/// ring, ordered counter-clockwise. Local DOFs: the nodes the ring's
/// triangles touch (the cell's node and its neighbours), then the ξ of
/// relaxed ring vertices. The ring is stored once; evaluation allocates
/// nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct CellArea {
    /// The ring of vertices, counter-clockwise.
    pub ring: Vec<Vertex>,
    /// Penalty `λ_A ≥ 0`.
    pub lambda: f64,
    /// Reference area `A0`.
    pub area0: f64,
    ndofs: usize,
}

impl CellArea {
    /// A penalty over `ring` (at least 3 vertices) towards `area0`.
    pub fn new(ring: Vec<Vertex>, lambda: f64, area0: f64) -> Self {
        assert!(ring.len() >= 3, "a cell ring needs at least 3 vertices");
        let ndofs = ring.iter().map(Vertex::dof_extent).max().unwrap_or(0);
        assert!(ndofs <= MAX_DOFS && ring.len() <= MAX_DOFS / 2);
        Self {
            ring,
            lambda,
            area0,
            ndofs,
        }
    }

    /// The current area of the ring.
    pub fn area(&self, u: &[f64]) -> f64 {
        ring_area(&self.ring, u)
    }

    #[inline]
    fn psi<D: Scalar>(&self, a: D) -> D {
        let d = a - self.area0;
        d * d * (0.5 * self.lambda)
    }

    #[inline]
    fn eval_with(
        &self,
        u: &[f64],
        g: &mut [f64],
        h: &mut [f64],
        psi: impl Fn(f64) -> (f64, f64, f64),
    ) -> f64 {
        let n = self.ndofs;
        let (g, h) = (&mut g[..n], &mut h[..n * n]);
        let a = ring_area_derivatives(&self.ring, u, g, h);
        let (w, dw, d2w) = psi(a);
        compose_in_place(dw, d2w, g, h);
        w
    }
}

impl Element for CellArea {
    fn name(&self) -> &'static str {
        "cell_area"
    }

    fn ndofs(&self) -> usize {
        self.ndofs
    }

    fn energy<D: Scalar>(&self, u: &[D]) -> D {
        self.psi(ring_area(&self.ring, u))
    }

    fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        self.eval_with(u, g, h, |a| scalar_derivatives(|x| self.psi(x), a))
    }

    fn evaluate_residual(&self, u: &[f64], g: &mut [f64]) -> Option<f64> {
        let g = &mut g[..self.ndofs];
        let d = ring_area_gradient(&self.ring, u, g) - self.area0;
        g.iter_mut().for_each(|x| *x *= self.lambda * d);
        Some(0.5 * self.lambda * d * d)
    }

    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        Some(self.eval_with(u, g, h, |a| {
            let d = a - self.area0;
            (0.5 * self.lambda * d * d, self.lambda * d, self.lambda)
        }))
    }
}
