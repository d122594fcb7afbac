//! The nodal bar: a bar between two nodes (cell centres), in any dimension.

use crate::ad::{Scalar, scalar_derivatives};
use crate::element::Element;
use crate::geometry::{length_and_direction, length_hessian};
use crate::law::{BarLaw, Elastic};
use crate::sensitivity::{Param, Seed, SensitivityError};
use nalgebra::SVector;

/// A bar between two nodes in `ℝ^D`, local DOFs `[x_i, x_j]` (`D`
/// coordinates each: `[x_i, y_i, x_j, y_j]` in the plane), with energy
/// `W = ψ(l)`, `l = ‖x_i − x_j‖`, given by its law (elastic by default:
/// `½ k (l/L − 1)²`; see [`crate::law`] for the conventions). Use the
/// aliases [`NodalBar`] (plane) and [`NodalBar3`] (space); generic code
/// builds one with [`NodalBarN::of`].
#[derive(Clone, Debug, PartialEq)]
pub struct NodalBarN<L, const D: usize> {
    /// The constitutive law.
    pub law: L,
}

/// A nodal bar in the plane.
pub type NodalBar<L = Elastic> = NodalBarN<L, 2>;
/// A nodal bar in space.
pub type NodalBar3<L = Elastic> = NodalBarN<L, 3>;

impl<L: BarLaw> NodalBar<L> {
    /// A bar with the given law.
    pub fn new(law: L) -> Self {
        Self::of(law)
    }
}

impl<L: BarLaw> NodalBar3<L> {
    /// A bar with the given law.
    pub fn new(law: L) -> Self {
        Self::of(law)
    }
}

impl<L: BarLaw, const D: usize> NodalBarN<L, D> {
    /// A bar with the given law, in any dimension.
    pub fn of(law: L) -> Self {
        Self { law }
    }

    /// Writes `g`, `h` from the law's derivatives `(w', w'')` at length
    /// `l` along the unit vector `e = (x_i − x_j)/l`.
    #[inline]
    fn fill(l: f64, e: [f64; D], dw: f64, d2w: f64, g: &mut [f64], h: &mut [f64]) {
        let n = 2 * D;
        // (I − eeᵀ) w'/l on the blocks [P, −P; −P, P], plus w'' s sᵀ
        let p = length_hessian(l, e).map(|row| row.map(|x| dw * x));
        for a in 0..n {
            let sa = if a < D { e[a] } else { -e[a - D] };
            g[a] = dw * sa;
            for b in 0..n {
                let sb = if b < D { e[b] } else { -e[b - D] };
                let sign = if (a < D) == (b < D) { 1.0 } else { -1.0 };
                h[n * a + b] = d2w * sa * sb + sign * p[a % D][b % D];
            }
        }
    }

    /// The bar's current length and unit direction `(x_i − x_j)/l`.
    #[inline]
    pub fn length(u: &[f64]) -> (f64, [f64; D]) {
        length_and_direction(std::array::from_fn(|k| u[k] - u[D + k]))
    }

    /// The bar's current length, for any scalar.
    #[inline]
    fn length_of<S: Scalar>(u: &[S]) -> S {
        SVector::<S, D>::from_fn(|k, _| u[k] - u[D + k]).norm()
    }
}

impl<L: BarLaw, const D: usize> Element for NodalBarN<L, D> {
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
        "nodal_bar"
    }

    fn ndofs(&self) -> usize {
        2 * D
    }

    #[inline]
    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        self.law.energy(Self::length_of(u))
    }

    #[inline]
    fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        let (l, e) = Self::length(u);
        let (w, dw, d2w) = scalar_derivatives(|x| self.law.energy(x), l);
        Self::fill(l, e, dw, d2w, g, h);
        w
    }

    #[inline]
    fn evaluate_residual(&self, u: &[f64], g: &mut [f64]) -> Option<f64> {
        let (l, e) = Self::length(u);
        let (w, dw) = match self.law.derivatives_hand(l) {
            Some((w, dw, _)) => (w, dw),
            None => {
                let (w, dw, _) = scalar_derivatives(|x| self.law.energy(x), l);
                (w, dw)
            }
        };
        for k in 0..D {
            g[k] = dw * e[k];
            g[D + k] = -dw * e[k];
        }
        Some(w)
    }

    fn commit(&mut self, u: &[f64]) {
        self.law.commit(Self::length(u).0);
    }

    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, u: &[S]) -> Result<S, SensitivityError> {
        self.law.energy_with(seed, Self::length_of(u))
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
        self.law.next_history_with(seed, Self::length_of(u), out)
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
        let (l, e) = Self::length(u);
        let (dw, ddw) = self
            .law
            .seeded_derivatives(self.name(), param, history_dot, l)?;
        for k in 0..D {
            g_dot[k] = ddw * e[k];
            g_dot[D + k] = -ddw * e[k];
        }
        Ok(dw)
    }

    fn set_time_step(&mut self, dt: f64) {
        self.law.set_time_step(dt);
    }

    #[inline]
    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        let (l, e) = Self::length(u);
        let (w, dw, d2w) = self.law.derivatives_hand(l)?;
        Self::fill(l, e, dw, d2w, g, h);
        Some(w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    #[test]
    fn traction_is_k_eps_over_l_along_the_bar() {
        let bar = NodalBar::new(Elastic::new(2.0, 1.0));
        let u = [1.5, 0.0, 0.0, 0.0];
        let (mut g, mut h) = ([0.0; 4], [0.0; 16]);
        let w = bar.evaluate_hand(&u, &mut g, &mut h).unwrap();
        // ε = 0.5: W = ½·2·0.25, t = kε/L = 1
        assert_eq!(w, 0.25);
        assert_eq!(g, [1.0, 0.0, -1.0, 0.0]);
        // axial stiffness k/L² = 2, transverse t/l = 1/1.5
        assert_abs_diff_eq!(h[0], 2.0, epsilon = 1e-15);
        assert_abs_diff_eq!(h[5], 1.0 / 1.5, epsilon = 1e-15);
    }

    #[test]
    fn a_bar_in_space_pulls_along_itself() {
        let bar = NodalBar3::new(Elastic::new(2.0, 1.0));
        // x_i − x_j = (0, 0.9, 1.2): l = 1.5
        let u = [1.0, 0.9, 1.2, 1.0, 0.0, 0.0];
        let (mut g, mut h) = ([0.0; 6], [0.0; 36]);
        let w = bar.evaluate_hand(&u, &mut g, &mut h).unwrap();
        assert_eq!(w, 0.25);
        let e = [0.0, 0.6, 0.8];
        for k in 0..3 {
            assert_abs_diff_eq!(g[k], e[k], epsilon = 1e-15);
            assert_abs_diff_eq!(g[3 + k], -e[k], epsilon = 1e-15);
        }
        // along e: k/L² = 2; across (x): t/l = 1/1.5
        let along: f64 = (0..3)
            .flat_map(|a| (0..3).map(move |b| (a, b)))
            .map(|(a, b)| e[a] * h[6 * a + b] * e[b])
            .sum();
        assert_abs_diff_eq!(along, 2.0, epsilon = 1e-14);
        assert_abs_diff_eq!(h[0], 1.0 / 1.5, epsilon = 1e-15);
    }
}
