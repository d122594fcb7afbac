//! The element trait: one energy, its residual and its tangent.

use crate::ad::{self, Scalar};
use crate::sensitivity::{Param, Seed, SensitivityError};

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

    /// The energy [`Element::energy`] with the element's scalar parameters
    /// read through [`Seed::param`] (`seed.param("k", self.k)`) and its
    /// history through [`Seed::history`], for parameter sensitivities
    /// (`crate::sensitivity`): its residual's derivative `∂g/∂p` and the
    /// energy's `∂W/∂p` then come from AD with the parameter as the dual
    /// direction, with no hand code. It must equal [`Element::energy`] in
    /// value. The default — an element that does not opt in — fails with
    /// [`SensitivityError::NotDifferentiable`] naming the element: a run
    /// asked for sensitivities refuses it rather than take a zero.
    fn energy_with<S: Scalar>(&self, seed: &Seed<'_, S>, u: &[S]) -> Result<S, SensitivityError> {
        let _ = u;
        Err(SensitivityError::NotDifferentiable {
            element: self.name(),
            parameter: seed.parameter().map(str::to_string),
        })
    }

    /// How many history values [`Element::commit`] moves forward that the
    /// energy depends on (a power-law bar's `L_n, l_n`: 2; at most
    /// [`ad::MAX_HISTORY`]). Default: none.
    fn history_len(&self) -> usize {
        0
    }

    /// The history [`Element::commit`] would set at the converged state
    /// `u`, written for any scalar (into `out`, [`Element::history_len`]
    /// values, in the order [`Seed::history`] reads them): its tangent
    /// `ḣ_(n+1)` comes from AD. Default: no history, nothing written.
    fn next_history_with<S: Scalar>(
        &self,
        seed: &Seed<'_, S>,
        u: &[S],
        out: &mut [S],
    ) -> Result<(), SensitivityError> {
        let _ = (seed, u, out);
        Ok(())
    }

    /// The residual's derivative along a parameter direction at `u`:
    /// `ġ = ∂g/∂p + ∂g/∂h · ḣ` into `g_dot` (length `ndofs()`), `p` the
    /// parameter `param` (none: the history alone moves) and `ḣ`
    /// `history_dot` (empty, or [`Element::history_len`] values); returns
    /// `∂W/∂p + ∂W/∂h · ḣ`. By default hyper-dual AD of
    /// [`Element::energy_with`], one evaluation per DOF
    /// ([`ad::seeded_residual`]); bars and areas compose through their
    /// scalar piece.
    fn residual_sensitivity(
        &self,
        param: Option<Param<'_>>,
        history_dot: &[f64],
        u: &[f64],
        g_dot: &mut [f64],
    ) -> Result<f64, SensitivityError> {
        self.check_history_dot(history_dot)?;
        ad::seeded_residual(
            |x, dir| {
                Seed::evaluate(param, dir, history_dot, self.name(), |s| {
                    self.energy_with(s, x)
                })
            },
            u,
            g_dot,
        )
    }

    /// The tangent `ḣ_(n+1)` of the history the step commits at `u` (into
    /// `out`, [`Element::history_len`] values) along the state's tangent
    /// `u_dot` (`du/dp`), the parameter `param` and the history's tangent
    /// `history_dot`: dual AD of [`Element::next_history_with`] — through
    /// a local Newton by iterating it in dual arithmetic from its root.
    fn history_sensitivity(
        &self,
        param: Option<Param<'_>>,
        history_dot: &[f64],
        u: &[f64],
        u_dot: &[f64],
        out: &mut [f64],
    ) -> Result<(), SensitivityError> {
        self.check_history_dot(history_dot)?;
        let m = self.history_len();
        if m == 0 {
            return Ok(());
        }
        ad::seeded_directional(
            |x, dir, y| {
                let seed = Seed::new(param, dir, history_dot);
                self.next_history_with(&seed, x, y)
            },
            u,
            u_dot,
            &mut out[..m],
        )
    }

    /// `Ok` if `history_dot` is empty or of [`Element::history_len`].
    fn check_history_dot(&self, history_dot: &[f64]) -> Result<(), SensitivityError> {
        let m = self.history_len();
        if history_dot.is_empty() || history_dot.len() == m {
            Ok(())
        } else {
            Err(SensitivityError::HistoryLength {
                element: self.name(),
                expected: m,
                given: history_dot.len(),
            })
        }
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
