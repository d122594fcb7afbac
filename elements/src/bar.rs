//! The nodal bar: a bar between two nodes (cell centres).

use crate::ad::{Scalar, scalar_derivatives};
use crate::element::Element;
use crate::law::{BarLaw, Elastic};

/// A bar between two nodes, local DOFs `[x_i, y_i, x_j, y_j]`, with energy
/// `W = ψ(l)` given by its law (elastic by default: `½ k (l/L − 1)²`).
#[derive(Clone, Debug, PartialEq)]
pub struct NodalBar<L = Elastic> {
    /// The constitutive law.
    pub law: L,
}

impl<L: BarLaw> NodalBar<L> {
    /// A bar with the given law.
    pub fn new(law: L) -> Self {
        Self { law }
    }

    /// Writes `g`, `h` from the law's derivatives `(w, w', w'')` at length
    /// `l` along the unit vector `e = (x_i − x_j)/l`.
    #[inline]
    fn fill(l: f64, e: [f64; 2], dw: f64, d2w: f64, g: &mut [f64], h: &mut [f64]) {
        let s = [e[0], e[1], -e[0], -e[1]];
        let t = dw / l;
        // (I − eeᵀ) t on the blocks [P, −P; −P, P]
        let p = [
            [t * (1.0 - e[0] * e[0]), -t * e[0] * e[1]],
            [-t * e[0] * e[1], t * (1.0 - e[1] * e[1])],
        ];
        for i in 0..4 {
            g[i] = dw * s[i];
            for j in 0..4 {
                let sign = if (i < 2) == (j < 2) { 1.0 } else { -1.0 };
                h[4 * i + j] = d2w * s[i] * s[j] + sign * p[i % 2][j % 2];
            }
        }
    }

    /// The bar's current length.
    #[inline]
    pub fn length(u: &[f64]) -> (f64, [f64; 2]) {
        let d = [u[0] - u[2], u[1] - u[3]];
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        (l, [d[0] / l, d[1] / l])
    }
}

impl<L: BarLaw> Element for NodalBar<L> {
    fn name(&self) -> &'static str {
        "nodal_bar"
    }

    fn ndofs(&self) -> usize {
        4
    }

    #[inline]
    fn energy<D: Scalar>(&self, u: &[D]) -> D {
        let (dx, dy) = (u[0] - u[2], u[1] - u[3]);
        self.law.energy((dx * dx + dy * dy).sqrt())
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
        g[..4].copy_from_slice(&[dw * e[0], dw * e[1], -dw * e[0], -dw * e[1]]);
        Some(w)
    }

    fn commit(&mut self, u: &[f64]) {
        self.law.commit(Self::length(u).0);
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
        assert!((h[0] - 2.0).abs() < 1e-15 && (h[5] - 1.0 / 1.5).abs() < 1e-15);
    }
}
