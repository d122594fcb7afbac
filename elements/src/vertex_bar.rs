//! The vertex bar: a piece of cell boundary between two vertices.

use crate::ad::{MAX_DOFS, Scalar, compose_in_place, scalar_derivatives};
use crate::element::Element;
use crate::geometry::{Vertex, segment_length, segment_length_gradient};
use crate::law::{BarLaw, Elastic};
use crate::sensitivity::{Param, Seed, SensitivityError};
use nalgebra::SVector;

/// A bar between two points `y_I`, `y_J` of `ℝ^D`, each a vertex
/// interpolated in its own triangle (or a plain node);
/// `W = ψ(‖y_I − y_J‖)` with ψ the bar law. Its local DOFs are the
/// distinct nodes of the two triangles (usually 4, i.e. `4 D` DOFs)
/// followed by the ξ of relaxed vertices. Aliases [`VertexBar`] (plane),
/// [`VertexBar3`] (space); generic code builds one with
/// [`VertexBarN::of`].
#[derive(Clone, Debug, PartialEq)]
pub struct VertexBarN<L, const D: usize> {
    /// The two end vertices.
    pub ends: [Vertex; 2],
    /// The constitutive law.
    pub law: L,
    ndofs: usize,
}

/// A vertex bar in the plane.
pub type VertexBar<L = Elastic> = VertexBarN<L, 2>;
/// A vertex bar in space (a curved monolayer's cell boundary).
pub type VertexBar3<L = Elastic> = VertexBarN<L, 3>;

impl<L: BarLaw> VertexBar<L> {
    /// A bar between vertices `vi` and `vj` (see [`VertexBarN::of`]).
    pub fn new(vi: Vertex, vj: Vertex, law: L) -> Self {
        Self::of(vi, vj, law)
    }
}

impl<L: BarLaw> VertexBar3<L> {
    /// A bar between vertices `vi` and `vj` (see [`VertexBarN::of`]).
    pub fn new(vi: Vertex, vj: Vertex, law: L) -> Self {
        Self::of(vi, vj, law)
    }
}

impl<L: BarLaw, const D: usize> VertexBarN<L, D> {
    /// A bar between vertices `vi` and `vj`, in any dimension; the local
    /// DOF count is the extent of the DOFs they read.
    ///
    /// # Panics
    /// If the vertices read more than [`MAX_DOFS`] local DOFs (a
    /// programming error of the caller's local numbering).
    pub fn of(vi: Vertex, vj: Vertex, law: L) -> Self {
        let ndofs = vi.dof_extent::<D>().max(vj.dof_extent::<D>());
        assert!(
            ndofs <= MAX_DOFS,
            "a vertex bar reads {ndofs} local DOFs, more than MAX_DOFS = {MAX_DOFS}"
        );
        Self {
            ends: [vi, vj],
            law,
            ndofs,
        }
    }

    /// The bar's current length.
    pub fn length(&self, u: &[f64]) -> f64 {
        let [yi, yj] = [self.ends[0].position::<D, f64>(u), self.ends[1].position(u)];
        (0..D).map(|k| (yi[k] - yj[k]).powi(2)).sum::<f64>().sqrt()
    }

    /// The bar's length for any scalar.
    fn length_of<S: Scalar>(&self, u: &[S]) -> S {
        let [yi, yj] = [self.ends[0].position::<D, S>(u), self.ends[1].position(u)];
        SVector::<S, D>::from_fn(|k, _| yi[k] - yj[k]).norm()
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
        g.fill(0.0);
        h.fill(0.0);
        let (l, _) = segment_length::<D>(&self.ends[0], &self.ends[1], u, g, h);
        let (w, dw, d2w) = psi(l)?;
        compose_in_place(dw, d2w, g, h);
        Some(w)
    }
}

impl<L: BarLaw, const D: usize> Element for VertexBarN<L, D> {
    fn save_state(&self, out: &mut Vec<f64>) {
        self.law.save_state(out);
    }

    fn restore_state(
        &mut self,
        from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        self.law.restore_state(from)
    }

    fn name(&self) -> &'static str {
        "vertex_bar"
    }

    fn ndofs(&self) -> usize {
        self.ndofs
    }

    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        let [yi, yj] = [self.ends[0].position::<D, S>(u), self.ends[1].position(u)];
        let d = SVector::<S, D>::from_fn(|k, _| yi[k] - yj[k]);
        self.law.energy(d.norm())
    }

    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, u: &[S]) -> Result<S, SensitivityError> {
        self.law.energy_with(seed, self.length_of(u))
    }

    fn history_len(&self) -> usize {
        self.law.history_len()
    }

    fn next_history_with<S: Scalar>(
        &self,
        seed: &Seed<'_, S>,
        u: &[S],
        out: &mut [S],
    ) -> Result<(), SensitivityError> {
        self.law.next_history_with(seed, self.length_of(u), out)
    }

    /// Through the length: `ġ = (∂ψ'/∂p) ∇l`, one hyper-dual evaluation of
    /// the law.
    fn residual_sensitivity(
        &self,
        param: Option<Param<'_>>,
        history_dot: &[f64],
        u: &[f64],
        g_dot: &mut [f64],
    ) -> Result<f64, SensitivityError> {
        self.check_history_dot(history_dot)?;
        let g_dot = &mut g_dot[..self.ndofs];
        g_dot.fill(0.0);
        let (l, _) = segment_length_gradient::<D>(&self.ends[0], &self.ends[1], u, g_dot);
        let (dw, ddw) = self
            .law
            .seeded_derivatives(self.name(), param, history_dot, l)?;
        g_dot.iter_mut().for_each(|x| *x *= ddw);
        Ok(dw)
    }

    fn evaluate_residual(&self, u: &[f64], g: &mut [f64]) -> Option<f64> {
        let g = &mut g[..self.ndofs];
        g.fill(0.0);
        let (l, _) = segment_length_gradient::<D>(&self.ends[0], &self.ends[1], u, g);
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
