//! Elements on one node: a prescribed force, and a spring to a fixed point.

use crate::ad::Scalar;
use crate::element::Element;
use crate::sensitivity::{Seed, SensitivityError};
use nalgebra::SVector;

/// A constant force `F` on a node of `ℝ^D`: `W = −F·x`, local DOFs the
/// node's `D` coordinates. Aliases [`NodalLoad`] (plane), [`NodalLoad3`]
/// (space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodalLoadN<const D: usize> {
    /// The force.
    pub force: SVector<f64, D>,
}

/// A nodal force in the plane.
pub type NodalLoad = NodalLoadN<2>;
/// A nodal force in space.
pub type NodalLoad3 = NodalLoadN<3>;

impl NodalLoad {
    /// A load `force` (`[fx, fy]` or a nalgebra vector).
    pub fn new(force: impl Into<SVector<f64, 2>>) -> Self {
        Self::of(force)
    }
}

impl NodalLoad3 {
    /// A load `force` (`[fx, fy, fz]` or a nalgebra vector).
    pub fn new(force: impl Into<SVector<f64, 3>>) -> Self {
        Self::of(force)
    }
}

impl<const D: usize> NodalLoadN<D> {
    /// A load `force`, in any dimension.
    pub fn of(force: impl Into<SVector<f64, D>>) -> Self {
        Self {
            force: force.into(),
        }
    }
}

impl<const D: usize> Element for NodalLoadN<D> {
    const IS_LOAD: bool = true;

    fn save_state(&self, out: &mut Vec<f64>) {
        out.extend(self.force.iter());
    }

    fn restore_state(
        &mut self,
        from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        self.force = from.take_array::<D>("nodal load")?.into();
        Ok(())
    }

    fn name(&self) -> &'static str {
        "nodal_load"
    }

    /// No parameter, no history.
    fn energy_with<S: Scalar>(&self, _seed: &Seed<'_, S>, u: &[S]) -> Result<S, SensitivityError> {
        Ok(self.energy(u))
    }

    fn ndofs(&self) -> usize {
        D
    }

    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        let x = SVector::<S, D>::from_fn(|k, _| u[k]);
        -x.dot(&self.force.map(S::from))
    }

    fn evaluate_residual(&self, u: &[f64], g: &mut [f64]) -> Option<f64> {
        for (gk, fk) in g.iter_mut().zip(self.force.iter()) {
            *gk = -fk;
        }
        Some(
            -u.iter()
                .zip(self.force.iter())
                .map(|(x, f)| x * f)
                .sum::<f64>(),
        )
    }

    /// The energy is linear: `g = −F`, `H = 0`.
    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        h[..D * D].fill(0.0);
        self.evaluate_residual(u, g)
    }
}

/// A linear spring from a node of `ℝ^D` to a fixed point `p`:
/// `W = ½ k ‖x − p‖²` — an elastic support, a penalty tie, or a soft
/// pin of a rigid mode. Aliases [`PointSpring`] (plane),
/// [`PointSpring3`] (space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointSpringN<const D: usize> {
    /// Stiffness `k ≥ 0` (force per length).
    pub k: f64,
    /// The anchor `p`.
    pub anchor: SVector<f64, D>,
}

/// A spring to a point in the plane.
pub type PointSpring = PointSpringN<2>;
/// A spring to a point in space.
pub type PointSpring3 = PointSpringN<3>;

impl PointSpring {
    /// A spring of stiffness `k` to `anchor`.
    pub fn new(k: f64, anchor: impl Into<SVector<f64, 2>>) -> Self {
        Self::of(k, anchor)
    }
}

impl PointSpring3 {
    /// A spring of stiffness `k` to `anchor`.
    pub fn new(k: f64, anchor: impl Into<SVector<f64, 3>>) -> Self {
        Self::of(k, anchor)
    }
}

impl<const D: usize> PointSpringN<D> {
    /// A spring of stiffness `k` to `anchor`, in any dimension.
    pub fn of(k: f64, anchor: impl Into<SVector<f64, D>>) -> Self {
        Self {
            k,
            anchor: anchor.into(),
        }
    }
}

impl<const D: usize> Element for PointSpringN<D> {
    fn save_state(&self, out: &mut Vec<f64>) {
        out.push(self.k);
        out.extend(self.anchor.iter());
    }

    fn restore_state(
        &mut self,
        from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        self.k = from.take("point spring: k")?;
        self.anchor = from.take_array::<D>("point spring: anchor")?.into();
        Ok(())
    }

    fn name(&self) -> &'static str {
        "point_spring"
    }

    /// `k` is the parameter `"k"`; no history.
    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, u: &[S]) -> Result<S, SensitivityError> {
        let d = SVector::<S, D>::from_fn(|k, _| u[k] - self.anchor[k]);
        Ok(d.norm_squared() * seed.param("k", self.k) * 0.5)
    }

    fn ndofs(&self) -> usize {
        D
    }

    fn energy<S: Scalar>(&self, u: &[S]) -> S {
        let d = SVector::<S, D>::from_fn(|k, _| u[k] - self.anchor[k]);
        d.norm_squared() * (0.5 * self.k)
    }

    fn evaluate_residual(&self, u: &[f64], g: &mut [f64]) -> Option<f64> {
        let mut w = 0.0;
        for ((gk, x), p) in g.iter_mut().zip(u).zip(self.anchor.iter()) {
            let d = x - p;
            *gk = self.k * d;
            w += d * d;
        }
        Some(0.5 * self.k * w)
    }

    /// The energy is quadratic: `g = k (x − p)`, `H = k I`.
    fn evaluate_hand(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> Option<f64> {
        h[..D * D].fill(0.0);
        for k in 0..D {
            h[k * D + k] = self.k;
        }
        self.evaluate_residual(u, g)
    }
}
