//! The cell-area penalty: keeps a cell's area near its reference area.

use crate::ad::{MAX_DOFS, Scalar, compose_in_place, scalar_derivatives, seeded_scalar};
use crate::element::Element;
use crate::geometry::{
    MAX_RING, Vertex, ring_area, ring_area_3d, ring_area_3d_derivatives, ring_area_derivatives,
    ring_area_gradient,
};
use crate::sensitivity::{Param, Seed, SensitivityError};

/// `W = ½ λ_A (A − A0)²` with `A` the area of the cell's ring of points:
/// in the plane (`D = 2`, the default) the signed shoelace area of the
/// ring ordered counter-clockwise; in space (`D = 3`) the norm of its
/// vector area `½ ‖Σ y_k × y_(k+1)‖` (MODEL.md §13). Local DOFs: the nodes
/// the ring's triangles touch (the cell's node and its neighbours), then
/// the ξ of relaxed ring vertices. A polygon of plain nodes is
/// [`CellAreaN::polygon`]. The ring is stored once; evaluation allocates
/// nothing. Aliases [`CellArea`] (plane), [`CellArea3`] (space).
#[derive(Clone, Debug, PartialEq)]
pub struct CellAreaN<const D: usize> {
    /// The ring of points, counter-clockwise.
    pub ring: Vec<Vertex>,
    /// Penalty `λ_A ≥ 0`.
    pub lambda: f64,
    /// Reference area `A0`.
    pub area0: f64,
    ndofs: usize,
}

/// The area penalty of a planar cell.
pub type CellArea = CellAreaN<2>;
/// The area penalty of a cell on a surface in space.
pub type CellArea3 = CellAreaN<3>;

impl CellArea {
    /// A penalty over `ring` towards `area0` (see [`CellAreaN::of`]).
    pub fn new(ring: Vec<Vertex>, lambda: f64, area0: f64) -> Self {
        Self::of(ring, lambda, area0)
    }
}

impl CellArea3 {
    /// A penalty over `ring` towards `area0` (see [`CellAreaN::of`]).
    pub fn new(ring: Vec<Vertex>, lambda: f64, area0: f64) -> Self {
        Self::of(ring, lambda, area0)
    }
}

impl<const D: usize> CellAreaN<D> {
    /// A penalty over `ring` towards `area0`, in dimension `D`.
    ///
    /// # Panics
    /// If the ring has fewer than 3 points or more than
    /// [`MAX_RING`](crate::geometry::MAX_RING), reads more than
    /// [`MAX_DOFS`] local DOFs, or `D` is neither 2 nor 3 (programming
    /// errors of the caller's local numbering).
    pub fn of(ring: Vec<Vertex>, lambda: f64, area0: f64) -> Self {
        assert!(
            D == 2 || D == 3,
            "a cell area is planar (D = 2) or spatial (D = 3)"
        );
        assert!(ring.len() >= 3, "a cell ring needs at least 3 vertices");
        let ndofs = ring.iter().map(Vertex::dof_extent::<D>).max().unwrap_or(0);
        assert!(
            ndofs <= MAX_DOFS && ring.len() <= MAX_RING,
            "a cell ring of {} points reads {ndofs} local DOFs (at most {MAX_RING} points, {MAX_DOFS} DOFs)",
            ring.len()
        );
        Self {
            ring,
            lambda,
            area0,
            ndofs,
        }
    }

    /// The penalty on the polygon of plain nodes of local slots `0, 1, …,
    /// corners − 1` (counter-clockwise), local DOFs the corners'
    /// coordinates in that order.
    pub fn polygon(corners: usize, lambda: f64, area0: f64) -> Self {
        let ring = (0..corners)
            .map(|s| Vertex::at_node(u8::try_from(s).unwrap_or(u8::MAX)))
            .collect();
        Self::of(ring, lambda, area0)
    }

    /// The current area of the ring.
    pub fn area(&self, u: &[f64]) -> f64 {
        self.area_of(u)
    }

    #[inline]
    fn area_of<S: Scalar>(&self, u: &[S]) -> S {
        if D == 2 {
            ring_area(&self.ring, u)
        } else {
            ring_area_3d(&self.ring, u)
        }
    }

    #[inline]
    fn psi<S: Scalar>(&self, a: S) -> S {
        let d = a - self.area0;
        d * d * (0.5 * self.lambda)
    }

    /// [`Self::psi`] with `λ_A` read through `seed` (the parameter
    /// `"area_penalty"`).
    fn psi_with<S: Scalar>(&self, seed: &Seed<'_, S>, a: S) -> S {
        let d = a - self.area0;
        d * d * seed.param("area_penalty", self.lambda) * 0.5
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
        g.fill(0.0);
        h.fill(0.0);
        let a = if D == 2 {
            ring_area_derivatives(&self.ring, u, g, h)
        } else {
            ring_area_3d_derivatives(&self.ring, u, g, h)
        };
        let (w, dw, d2w) = psi(a);
        compose_in_place(dw, d2w, g, h);
        w
    }
}

impl<const D: usize> Element for CellAreaN<D> {
    fn save_state(&self, out: &mut Vec<f64>) {
        out.extend([self.lambda, self.area0]);
    }

    fn restore_state(
        &mut self,
        from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        [self.lambda, self.area0] = from.take_array("cell area: λ_A, A0")?;
        Ok(())
    }

    fn name(&self) -> &'static str {
        "cell_area"
    }

    fn ndofs(&self) -> usize {
        self.ndofs
    }

    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        self.psi(self.area_of(u))
    }

    /// `½ λ_A (A − A0)²` with `λ_A` the parameter `"area_penalty"`.
    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, u: &[S]) -> Result<S, SensitivityError> {
        Ok(self.psi_with(seed, self.area_of(u)))
    }

    /// In the plane through the area: `ġ = (∂ψ'/∂p) ∇A`.
    fn residual_sensitivity(
        &self,
        param: Option<Param<'_>>,
        history_dot: &[f64],
        u: &[f64],
        g_dot: &mut [f64],
    ) -> Result<f64, SensitivityError> {
        self.check_history_dot(history_dot)?;
        if D != 2 {
            return crate::ad::seeded_residual(
                |x, dir| {
                    Seed::evaluate(param, dir, history_dot, self.name(), |s| {
                        self.energy_with(s, x)
                    })
                },
                u,
                g_dot,
            );
        }
        let g_dot = &mut g_dot[..self.ndofs];
        g_dot.fill(0.0);
        let a = ring_area_gradient(&self.ring, u, g_dot);
        let (_, dw, ddw) = seeded_scalar(
            |x, dir| {
                Seed::evaluate(param, dir, history_dot, self.name(), |s| {
                    Ok(self.psi_with(s, x))
                })
            },
            a,
        )?;
        g_dot.iter_mut().for_each(|x| *x *= ddw);
        Ok(dw)
    }

    fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        self.eval_with(u, g, h, |a| scalar_derivatives(|x| self.psi(x), a))
    }

    fn evaluate_residual(&self, u: &[f64], g: &mut [f64]) -> Option<f64> {
        if D != 2 {
            return None;
        }
        let g = &mut g[..self.ndofs];
        g.fill(0.0);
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
