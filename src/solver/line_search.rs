//! How far along a Newton direction to go: a line search is a policy of
//! the Newton loop ([`super::newton_with`]).
//!
//! [`Armijo`] (the default) backtracks on the energy; [`FullStep`] always
//! takes the whole step — plain Newton–Raphson, which also converges to
//! equilibria that are not minima (with an indefinite-capable linear
//! solver such as [`super::SparseLdlt`]).

use super::problem::Problem;

/// Where a line search starts: the iterate's energy, the slope `g·δ` of
/// the energy along the direction and `‖g‖₂`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineStart {
    /// Energy at `x`.
    pub energy: f64,
    /// `g·δ`: negative for a descent direction.
    pub slope: f64,
    /// `‖g‖₂` at `x`.
    pub residual_norm: f64,
}

/// A line search: the step fraction `α` of `x + α δ`.
pub trait LineSearch {
    /// Chooses `α ∈ (0, 1]`, leaving `x + α δ` in `trial`; `None` if no
    /// fraction is acceptable. `g_trial` is scratch of the problem's
    /// dimension.
    fn search<P: Problem + ?Sized>(
        &mut self,
        problem: &mut P,
        x: &[f64],
        delta: &[f64],
        start: &LineStart,
        trial: &mut [f64],
        g_trial: &mut [f64],
    ) -> Option<f64>;

    /// The smallest fraction it tries (for the error message).
    fn min_step(&self) -> f64;
}

/// `trial = x + α δ`.
pub(super) fn step_to(trial: &mut [f64], x: &[f64], delta: &[f64], alpha: f64) {
    trial
        .iter_mut()
        .zip(x.iter().zip(delta))
        .for_each(|(t, (xi, di))| *t = xi + alpha * di);
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Backtracking on the energy with Armijo's condition
/// `W(x + α δ) ≤ W(x) + c α g·δ`, halving `α` from 1, allowing round-off
/// (`10 ε |W|`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Armijo {
    /// Armijo's sufficient-decrease constant `c ∈ (0, 1)`.
    pub c: f64,
    /// Smallest step fraction tried, in `(0, 1]`.
    pub min_step: f64,
}

impl Default for Armijo {
    fn default() -> Self {
        Self {
            c: 1e-4,
            min_step: 1e-10,
        }
    }
}

impl LineSearch for Armijo {
    fn search<P: Problem + ?Sized>(
        &mut self,
        problem: &mut P,
        x: &[f64],
        delta: &[f64],
        start: &LineStart,
        trial: &mut [f64],
        g_trial: &mut [f64],
    ) -> Option<f64> {
        let (energy, slope) = (start.energy, start.slope);
        let slack = 10.0 * f64::EPSILON * energy.abs();
        let mut alpha = 1.0;
        loop {
            step_to(trial, x, delta, alpha);
            let e = problem.energy(trial);
            if e.is_finite() && e <= energy + self.c * alpha * slope.min(0.0) + slack {
                return Some(alpha);
            }
            // Near convergence the energy's round-off (which grows like √W
            // per element, not like |W|, and with the coordinates: each
            // force times the round-off of the coordinates it acts on, at
            // most ε ‖Σ_e |g_e|‖ ‖x‖) can hide the decrease of a good
            // Newton step: accept the full step if it halves the residual
            // and raises the energy by no more than round-off or the
            // predicted decrease.
            if alpha == 1.0 && e.is_finite() {
                let placed = problem.force_scale().unwrap_or(0.0) * norm(x);
                let noise = 1e3 * f64::EPSILON * energy.abs().max(e.abs())
                    + 10.0 * f64::EPSILON * placed
                    + slope.abs();
                let r = problem.residual(trial, g_trial);
                if r.is_finite()
                    && e - energy <= noise
                    && norm(g_trial) <= 0.5 * start.residual_norm
                {
                    return Some(alpha);
                }
            }
            alpha *= 0.5;
            if alpha < self.min_step {
                return None;
            }
        }
    }

    fn min_step(&self) -> f64 {
        self.min_step
    }
}

/// Always the full step `α = 1`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FullStep;

impl LineSearch for FullStep {
    fn search<P: Problem + ?Sized>(
        &mut self,
        _problem: &mut P,
        x: &[f64],
        delta: &[f64],
        _start: &LineStart,
        trial: &mut [f64],
        _g_trial: &mut [f64],
    ) -> Option<f64> {
        step_to(trial, x, delta, 1.0);
        Some(1.0)
    }

    fn min_step(&self) -> f64 {
        1.0
    }
}
