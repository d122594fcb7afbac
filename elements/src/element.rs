//! The element trait: one energy, its residual and its tangent.

use crate::ad::{self, Scalar};

/// Which derivation an evaluation uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum EvalPath {
    /// The element's hand-derived residual and tangent where it has them,
    /// its AD path otherwise (the default for solving).
    Fast,
    /// The element's AD path ([`Element::evaluate_ad`]).
    Ad,
    /// Plain forward AD of [`Element::energy`] over every local DOF pair — the
    /// reference every other path is checked against; slow.
    FullAd,
}

/// An energy-based element.
///
/// An element reads `ndofs()` local DOFs `u` (the global layer decides what
/// they are: node coordinates, parametric vertex coordinates ξ, …) and
/// supplies its energy `W(u)`. Residual `∂W/∂u` and tangent `∂²W/∂u²` come
/// from automatic differentiation of that one energy; an element may add a
/// hand-derived version ([`Element::evaluate_hand`]), which the tangent
/// checker ([`crate::check`]) verifies against AD and finite differences.
///
/// The trait is not object-safe (its energy is generic over the AD scalar);
/// the global layer erases types per homogeneous group of elements.
pub trait Element: Send + Sync {
    /// Whether the element is an external load: a force that does not
    /// depend on the state (its tangent is zero), such as
    /// [`NodalLoadN`](crate::NodalLoadN). Newton measures what it can
    /// resolve against the loads: a round-off floor above them means the
    /// loads are lost in round-off, where a floor above the forces of a
    /// problem driven by displacements alone means those forces vanish.
    /// Default: not a load.
    const IS_LOAD: bool = false;

    /// A short, stable name used in reports (`"nodal_bar"`, …).
    fn name(&self) -> &'static str;

    /// Number of local DOFs, at most [`MAX_DOFS`](crate::MAX_DOFS).
    fn ndofs(&self) -> usize;

    /// The energy, written once for any scalar: `f64` or a num-dual number.
    fn energy<D: Scalar>(&self, u: &[D]) -> D;

    /// Energy, residual (into `g`, length `n`) and tangent (into `h`,
    /// row-major `n × n`) by automatic differentiation. The default
    /// differentiates [`Element::energy`] with hyper-dual numbers per DOF
    /// pair; an element whose energy is a scalar function of a geometric
    /// piece (a length, an area) overrides it to differentiate only that
    /// scalar function and compose with the piece's exact derivatives.
    fn evaluate_ad(&self, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        ad::full_hessian(|x| self.energy(x), u, g, h)
    }

    /// Energy and residual only (no tangent) — what a line search, a
    /// reaction or a measure needs — if the element has a cheaper way than
    /// [`Element::evaluate`]. Returns `None` (the default) when it does not;
    /// the caller then evaluates the tangent too and drops it. The tangent
    /// checker verifies it against the AD residual.
    fn evaluate_residual(&self, _u: &[f64], _g: &mut [f64]) -> Option<f64> {
        None
    }

    /// Hand-derived energy, residual and tangent, if the element has them.
    /// Returns `None` (the default) when it does not.
    fn evaluate_hand(&self, _u: &[f64], _g: &mut [f64], _h: &mut [f64]) -> Option<f64> {
        None
    }

    /// Accepts the converged state `u` of a step: an element with history
    /// (a rest length evolving by a rheological law, the previous ξ of a
    /// ξ-penalty) moves it forward here. Called only after a step
    /// converged, so a failed step leaves the history untouched and can be
    /// retried. Default: no history.
    fn commit(&mut self, _u: &[f64]) {}

    /// Sets the time step `Δt` of the next step (laws discretised in time
    /// read it). Default: time-independent.
    fn set_time_step(&mut self, _dt: f64) {}

    /// Appends the element's parameters and history — everything
    /// [`Element::commit`], [`Element::set_time_step`] or an edit may
    /// change, connectivity aside — for a checkpoint ([`crate::state`]).
    /// Default: nothing (an element whose parameters never change).
    fn save_state(&self, _out: &mut Vec<f64>) {}

    /// Puts back what [`Element::save_state`] wrote, reading it in the same
    /// order. Default: nothing.
    fn restore_state(
        &mut self,
        _from: &mut crate::state::StateReader<'_>,
    ) -> Result<(), crate::state::StateError> {
        Ok(())
    }

    /// Energy, residual and tangent along the chosen path. `g` and `h` are
    /// overwritten (not accumulated).
    #[inline]
    fn evaluate(&self, path: EvalPath, u: &[f64], g: &mut [f64], h: &mut [f64]) -> f64 {
        match path {
            EvalPath::Fast => match self.evaluate_hand(u, g, h) {
                Some(w) => w,
                None => self.evaluate_ad(u, g, h),
            },
            EvalPath::Ad => self.evaluate_ad(u, g, h),
            EvalPath::FullAd => ad::full_hessian(|x| self.energy(x), u, g, h),
        }
    }
}
