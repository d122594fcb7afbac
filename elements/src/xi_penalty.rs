//! The ξ-penalty: a viscous-like brake on a relaxed vertex sliding in its
//! triangle.

use crate::ad::{Scalar, scalar_derivatives};
use crate::element::Element;
use crate::sensitivity::{Seed, SensitivityError};

/// `W = ½ λ_ξ ‖ξ − ξ_prev‖²` over the two local DOFs `ξ = (ξ1, ξ2)`;
/// `λ_ξ ≈ η/Δt` — plus, with a [bound](XiPenalty::with_bound), the
/// one-sided penalty `½ κ Σ_i max(0, δ − b_i)²` on the barycentric
/// coordinates `b = (ξ1, ξ2, 1 − ξ1 − ξ2)` of the vertex in its triangle,
/// which keeps a relaxed vertex inside it (MODEL.md §6): zero while every
/// `b_i ≥ δ`, stiff beyond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct XiPenalty {
    /// Penalty `λ_ξ ≥ 0`.
    pub lambda: f64,
    /// `ξ` at the previous converged step.
    pub prev: [f64; 2],
    /// Stiffness `κ ≥ 0` of the bound (0: no bound).
    pub bound: f64,
    /// The margin `δ`: the bound acts where a barycentric coordinate is
    /// below it.
    pub margin: f64,
}

/// The gradients of the barycentric coordinates `(ξ1, ξ2, 1 − ξ1 − ξ2)`
/// with respect to `ξ`.
const BARYCENTRIC: [[f64; 2]; 3] = [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]];

impl XiPenalty {
    /// A penalty `lambda` towards `prev`, no bound.
    pub fn new(lambda: f64, prev: [f64; 2]) -> Self {
        Self {
            lambda,
            prev,
            bound: 0.0,
            margin: 0.0,
        }
    }

    /// This penalty with the bound `½ κ Σ max(0, δ − b_i)²` of stiffness
    /// `kappa` and margin `margin`.
    pub fn with_bound(mut self, kappa: f64, margin: f64) -> Self {
        (self.bound, self.margin) = (kappa, margin);
        self
    }

    #[inline]
    fn psi<D: Scalar>(&self, s: D) -> D {
        s * s * (0.5 * self.lambda)
    }

    /// The bound's energy of one barycentric coordinate `b`.
    #[inline]
    fn phi<D: Scalar>(&self, b: D) -> D {
        let gap = -b + self.margin;
        if gap.re() > 0.0 {
            gap * gap * (0.5 * self.bound)
        } else {
            D::zero()
        }
    }

    /// The barycentric coordinates of `ξ`.
    fn barycentric<D: Scalar>(u: &[D]) -> [D; 3] {
        [u[0], u[1], -u[0] - u[1] + 1.0]
    }

    /// Adds the bound's residual and tangent at `ξ = u` (each coordinate a
    /// linear piece, composed with `φ`'s derivatives from `derivatives`).
    fn add_bound(
        &self,
        u: &[f64],
        g: &mut [f64],
        h: &mut [f64],
        derivatives: impl Fn(f64) -> (f64, f64, f64),
    ) -> f64 {
        if self.bound == 0.0 {
            return 0.0;
        }
        let mut w = 0.0;
        for (b, a) in Self::barycentric(u).into_iter().zip(BARYCENTRIC) {
            let (phi, d, dd) = derivatives(b);
            w += phi;
            for r in 0..2 {
                g[r] += d * a[r];
                for c in 0..2 {
                    h[2 * r + c] += dd * a[r] * a[c];
                }
            }
        }
        w
    }
}

impl Element for XiPenalty {
    fn save_state(&self, out: &mut Vec<f64>) {
        let XiPenalty {
            lambda,
            prev,
            bound,
            margin,
        } = *self;
        out.extend([lambda, prev[0], prev[1], bound, margin]);
    }

    fn restore_state(
        &mut self,
        from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        let [lambda, p0, p1, bound, margin] = from.take_array("ξ-penalty")?;
        *self = XiPenalty {
            lambda,
            prev: [p0, p1],
            bound,
            margin,
        };
        Ok(())
    }

    fn name(&self) -> &'static str {
        "xi_penalty"
    }

    fn ndofs(&self) -> usize {
        2
    }

    fn energy<D: Scalar>(&self, u: &[D]) -> D {
        let bound = if self.bound == 0.0 {
            D::zero()
        } else {
            let [b0, b1, b2] = Self::barycentric(u);
            self.phi(b0) + self.phi(b1) + self.phi(b2)
        };
        self.psi(u[0] - self.prev[0]) + self.psi(u[1] - self.prev[1]) + bound
    }

    /// The converged ξ becomes the reference of the next step.
    /// `λ_ξ` is the parameter `"xi_penalty"`; the history is `ξ_prev`.
    fn energy_with<D: Scalar>(&self, seed: &Seed<'_, D>, u: &[D]) -> Result<D, SensitivityError> {
        let bound = if self.bound == 0.0 {
            D::zero()
        } else {
            let [b0, b1, b2] = Self::barycentric(u);
            self.phi(b0) + self.phi(b1) + self.phi(b2)
        };
        let lambda = seed.param("xi_penalty", self.lambda);
        let (d0, d1) = (
            u[0] - seed.history(0, self.prev[0]),
            u[1] - seed.history(1, self.prev[1]),
        );
        Ok((d0 * d0 + d1 * d1) * lambda * 0.5 + bound)
    }

    /// `ξ_prev`.
    fn history_len(&self) -> usize {
        2
    }

    fn next_history_with<D: Scalar>(
        &self,
        _seed: &Seed<'_, D>,
        u: &[D],
        out: &mut [D],
    ) -> Result<(), SensitivityError> {
        out[..2].copy_from_slice(&u[..2]);
        Ok(())
    }

    fn commit(&mut self, u: &[f64]) {
        self.prev = [u[0], u[1]];
    }

    /// Two scalar pieces `s_c = ξ_c − ξ_prev,c`, each with `∂s/∂ξ = 1`.
    fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        let (w0, d0, dd0) = scalar_derivatives(|x| self.psi(x), u[0] - self.prev[0]);
        let (w1, d1, dd1) = scalar_derivatives(|x| self.psi(x), u[1] - self.prev[1]);
        g[..2].copy_from_slice(&[d0, d1]);
        h[..4].copy_from_slice(&[dd0, 0.0, 0.0, dd1]);
        w0 + w1 + self.add_bound(u, g, h, |b| scalar_derivatives(|x| self.phi(x), b))
    }

    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        let s = [u[0] - self.prev[0], u[1] - self.prev[1]];
        g[..2].copy_from_slice(&[self.lambda * s[0], self.lambda * s[1]]);
        h[..4].copy_from_slice(&[self.lambda, 0.0, 0.0, self.lambda]);
        let bound = self.add_bound(u, g, h, |b| {
            let gap = self.margin - b;
            if gap > 0.0 {
                (0.5 * self.bound * gap * gap, -self.bound * gap, self.bound)
            } else {
                (0.0, 0.0, 0.0)
            }
        });
        Some(0.5 * self.lambda * (s[0] * s[0] + s[1] * s[1]) + bound)
    }
}
