//! Newton–Raphson with a backtracking line search on the energy: full
//! (a tangent factorised at every iteration) or modified (a factorisation
//! kept while the residual contracts fast enough).

use super::linear::{Factorization, SparseCholesky};
use super::problem::Problem;

/// Tolerances and limits of [`newton`].
#[derive(Clone, Debug, PartialEq)]
pub struct NewtonOptions {
    /// Converged when `‖g‖₂ ≤ residual_tol · force_scale` …
    pub residual_tol: f64,
    /// … and the last step `‖δ‖₂ ≤ step_tol · length_scale`.
    pub step_tol: f64,
    /// The force a residual is measured against (default 1: unit stiffness
    /// and unit cell spacing, so the defaults are the source's absolute
    /// 1e-10).
    pub force_scale: f64,
    /// The length a step is measured against (default 1: the cell spacing).
    pub length_scale: f64,
    /// At most this many Newton iterations.
    pub max_iterations: usize,
    /// Backtrack on the energy (Armijo) when a full step does not decrease it.
    pub line_search: bool,
    /// Armijo's sufficient-decrease constant.
    pub armijo: f64,
    /// Smallest step fraction the line search tries.
    pub min_step: f64,
    /// Modified Newton: `Some(c)` keeps the last tangent's factorisation
    /// while every iteration shrinks `‖g‖₂` to at most `c` times its last
    /// value (`0 < c < 1`), and assembles and factorises a fresh tangent at
    /// the first iteration that does not, or after a step the line search
    /// cut (an iteration on a kept factor evaluates only the residual). Worth it where a factorisation costs
    /// far more than a residual (large models); the rate drops from
    /// quadratic to linear. `None` (default): full Newton.
    pub keep_factorization: Option<f64>,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            residual_tol: 1e-10,
            step_tol: 1e-10,
            force_scale: 1.0,
            length_scale: 1.0,
            max_iterations: 50,
            line_search: true,
            armijo: 1e-4,
            min_step: 1e-10,
            keep_factorization: None,
        }
    }
}

impl NewtonOptions {
    /// The first option out of range, as `(name, value, what it must be)`:
    /// the tolerances and scales finite and positive, Armijo's constant in
    /// (0, 1), the smallest step in (0, 1], at least one iteration, a kept
    /// factorisation's contraction in (0, 1).
    pub fn first_invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        for (name, value) in [
            ("newton.residual_tol", self.residual_tol),
            ("newton.step_tol", self.step_tol),
            ("newton.force_scale", self.force_scale),
            ("newton.length_scale", self.length_scale),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Some((name, value, "finite and > 0"));
            }
        }
        if !(self.armijo > 0.0 && self.armijo < 1.0) {
            return Some(("newton.armijo", self.armijo, "in (0, 1)"));
        }
        if !(self.min_step > 0.0 && self.min_step <= 1.0) {
            return Some(("newton.min_step", self.min_step, "in (0, 1]"));
        }
        if self.max_iterations == 0 {
            return Some(("newton.max_iterations", 0.0, "≥ 1"));
        }
        if let Some(c) = self.keep_factorization
            && !(c > 0.0 && c < 1.0)
        {
            return Some(("newton.keep_factorization", c, "in (0, 1)"));
        }
        None
    }
}

/// One Newton iteration as seen by an [`Observer`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Iteration {
    /// 0 for the initial state, then 1, 2, …
    pub iteration: usize,
    /// Energy at the iterate.
    pub energy: f64,
    /// `‖g‖₂` at the iterate.
    pub residual_norm: f64,
    /// `‖δ‖₂` of the Newton direction taken from here (0 once converged).
    pub step_norm: f64,
    /// The line search's step fraction `α` (1 for a full Newton step).
    pub step_length: f64,
    /// The diagonal shift the factorisation needed (0 if positive definite).
    pub shift: f64,
}

/// Receives every Newton iteration.
pub trait Observer {
    /// Called once per iterate, after its step was chosen.
    fn iteration(&mut self, it: &Iteration);
}

impl Observer for () {
    fn iteration(&mut self, _: &Iteration) {}
}

impl Observer for Vec<Iteration> {
    fn iteration(&mut self, it: &Iteration) {
        self.push(*it);
    }
}

impl<F: FnMut(&Iteration)> Observer for F {
    fn iteration(&mut self, it: &Iteration) {
        self(it)
    }
}

/// How a converged solve went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonReport {
    /// Newton iterations taken (0 if the start was already converged).
    pub iterations: usize,
    /// Final energy.
    pub energy: f64,
    /// Final `‖g‖₂` (meets the tolerance).
    pub residual_norm: f64,
    /// Iterations whose tangent needed a diagonal shift.
    pub shifted_iterations: usize,
    /// Iterations whose line search cut the step.
    pub cut_iterations: usize,
    /// Iterations that assembled and factorised a fresh tangent (all of
    /// them for full Newton; fewer when
    /// [`NewtonOptions::keep_factorization`] kept one).
    pub factorizations: usize,
}

/// Why a solve failed. The state is left at the last accepted iterate.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// The iteration limit was reached.
    #[error(
        "Newton did not converge in {iterations} iterations: ‖g‖ = {residual:.3e} (tolerance {tolerance:.1e})"
    )]
    NotConverged {
        /// Iterations taken.
        iterations: usize,
        /// Last residual norm.
        residual: f64,
        /// The residual tolerance.
        tolerance: f64,
    },
    /// The energy, residual, tangent or step held NaN or infinity.
    #[error(
        "non-finite {what} at Newton iteration {iteration} (a zero-length bar, a degenerate cell, or a bad parameter)"
    )]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// At which iteration.
        iteration: usize,
    },
    /// The tangent could not be factorised even with a diagonal shift.
    #[error(
        "singular tangent at Newton iteration {iteration}: no diagonal shift made it positive definite"
    )]
    SingularTangent {
        /// At which iteration.
        iteration: usize,
    },
    /// No step fraction decreased the energy.
    #[error(
        "line search failed at Newton iteration {iteration}: no step down to α = {min_step:.0e} decreases the energy (‖g‖ = {residual:.3e})"
    )]
    LineSearchFailed {
        /// At which iteration.
        iteration: usize,
        /// The residual norm there.
        residual: f64,
        /// The smallest fraction tried.
        min_step: f64,
    },
    /// The state handed to a solve is not one value per DOF.
    #[error("the state has {given} values but the model has {expected} DOFs")]
    StateLength {
        /// The model's DOFs.
        expected: usize,
        /// Values given.
        given: usize,
    },
    /// An option of [`NewtonOptions`] is out of range.
    #[error("Newton option `{name}` = {value} is out of range (expected {why})")]
    InvalidOption {
        /// The option.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// The linear solver was analysed for another pattern.
    #[error("the linear solver was analysed for another sparsity pattern")]
    PatternMismatch,
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The report of a solve that converged at iterate `it`; `counts`:
/// (shifted iterations, cut iterations, factorisations).
fn converged(it: &Iteration, counts: (usize, usize, usize)) -> NewtonReport {
    NewtonReport {
        iterations: it.iteration,
        energy: it.energy,
        residual_norm: it.residual_norm,
        shifted_iterations: counts.0,
        cut_iterations: counts.1,
        factorizations: counts.2,
    }
}

/// Minimises `problem`'s energy from `x` by Newton–Raphson.
///
/// Each iteration assembles `g` and `K`, factorises `K` with `linear` (whose
/// symbolic analysis is reused; a not positive-definite `K` is shifted, see
/// [`SparseCholesky::factor`]), solves `K δ = −g` and backtracks
/// `x + α δ` with Armijo's condition on the energy, allowing round-off
/// (`10 ε |W|`). Converged when `‖g‖₂ ≤ residual_tol · force_scale` and the
/// last step `‖α δ‖₂ ≤ step_tol · length_scale`, or when `‖g‖₂` is a
/// thousand times below its tolerance (a start that already meets the
/// residual tolerance is converged with no step), or when `‖g‖₂` meets its
/// tolerance, did not halve over the last step, and the next step would
/// change the energy by less than its round-off (`|g·δ| ≤ 10 ε |W|`: a
/// soft direction, stagnating at round-off). With
/// [`NewtonOptions::keep_factorization`], an iteration after one that
/// factorised evaluates `g` alone and steps with the kept factorisation as
/// long as `‖g‖₂` contracts fast enough (modified Newton).
pub fn newton<P: Problem, O: Observer + ?Sized>(
    problem: &mut P,
    x: &mut [f64],
    linear: &mut SparseCholesky,
    options: &NewtonOptions,
    observer: &mut O,
) -> Result<NewtonReport, SolveError> {
    if let Some((name, value, why)) = options.first_invalid() {
        return Err(SolveError::InvalidOption { name, value, why });
    }
    if !linear.fits(problem.pattern()) {
        return Err(SolveError::PatternMismatch);
    }
    let n = problem.dim();
    let nnz = problem.pattern().row_idx().len();
    let (mut g, mut values, mut delta, mut trial) =
        (vec![0.0; n], vec![0.0; nnz], vec![0.0; n], vec![0.0; n]);
    let mut g_trial = vec![0.0; n];
    let g_tol = options.residual_tol * options.force_scale;
    let x_tol = options.step_tol * options.length_scale;
    let mut last_step = 0.0;
    let mut last_residual = f64::INFINITY;
    let (mut shifted_iterations, mut cut_iterations, mut factorizations) = (0, 0, 0);
    // modified Newton: the factorisation kept from an earlier iteration
    let mut kept: Option<Factorization<'_>> = None;
    for iteration in 0.. {
        // a kept factorisation is used while the residual contracts by `c`
        let reuse = match (options.keep_factorization, kept.take()) {
            (Some(c), Some(factor)) => {
                let energy = problem.residual(x, &mut g);
                (norm(&g) <= c * last_residual).then_some((factor, energy))
            }
            _ => None,
        };
        let energy = match &reuse {
            Some((_, energy)) => *energy,
            None => problem.residual_tangent(x, &mut g, &mut values),
        };
        let residual_norm = norm(&g);
        if !energy.is_finite() || !residual_norm.is_finite() {
            return Err(SolveError::NonFinite {
                what: "energy or residual",
                iteration,
            });
        }
        let mut it = Iteration {
            iteration,
            energy,
            residual_norm,
            step_norm: 0.0,
            step_length: 0.0,
            shift: 0.0,
        };
        // A residual far below its tolerance is converged whatever the step:
        // on a nearly singular tangent the last step can wander in a soft
        // direction at round-off level without moving the residual.
        if residual_norm <= g_tol && (last_step <= x_tol || residual_norm <= 1e-3 * g_tol) {
            observer.iteration(&it);
            return Ok(converged(
                &it,
                (shifted_iterations, cut_iterations, factorizations),
            ));
        }
        if iteration >= options.max_iterations {
            observer.iteration(&it);
            return Err(SolveError::NotConverged {
                iterations: iteration,
                residual: residual_norm,
                tolerance: g_tol,
            });
        }
        let mut step_norm = f64::NAN;
        if let Some((factor, _)) = reuse {
            it.shift = factor.shift;
            delta.iter_mut().zip(&g).for_each(|(d, gi)| *d = -gi);
            factor.solve_in_place(&mut delta);
            step_norm = norm(&delta);
            kept = Some(factor);
        } else {
            if values.iter().any(|v| !v.is_finite()) {
                return Err(SolveError::NonFinite {
                    what: "tangent",
                    iteration,
                });
            }
            // A factorisation that succeeds but yields a non-finite step (a
            // numerically singular K) is retried with a shift.
            let mut fresh = None;
            for force_shift in [false, true] {
                let factor = linear
                    .factor(&values, problem.diagonal(), force_shift)
                    .ok_or(SolveError::SingularTangent { iteration })?;
                it.shift = factor.shift;
                delta.iter_mut().zip(&g).for_each(|(d, gi)| *d = -gi);
                factor.solve_in_place(&mut delta);
                step_norm = norm(&delta);
                let done = step_norm.is_finite() || factor.shift > 0.0;
                fresh = Some(factor);
                if done {
                    break;
                }
            }
            factorizations += 1;
            kept = options.keep_factorization.and(fresh);
        }
        if !step_norm.is_finite() {
            return Err(SolveError::NonFinite {
                what: "Newton step",
                iteration,
            });
        }
        shifted_iterations += usize::from(it.shift > 0.0);
        it.step_norm = step_norm;
        // Backtracking line search on the energy (Armijo).
        let slope: f64 = g.iter().zip(&delta).map(|(a, b)| a * b).sum();
        let slack = 10.0 * f64::EPSILON * energy.abs();
        // Balanced to the residual tolerance, the last step did not reduce
        // the residual (stagnation at its round-off), and this one would
        // change the energy by less than its round-off: a soft (nearly
        // singular) direction, along which further steps only wander
        // without moving the residual. Converged.
        let stagnant = residual_norm >= 0.5 * last_residual;
        if residual_norm <= g_tol && stagnant && slope.abs() <= slack {
            observer.iteration(&it);
            return Ok(converged(
                &it,
                (shifted_iterations, cut_iterations, factorizations),
            ));
        }
        let mut alpha = 1.0;
        loop {
            trial
                .iter_mut()
                .zip(x.iter().zip(&delta))
                .for_each(|(t, (xi, di))| *t = xi + alpha * di);
            if !options.line_search {
                break;
            }
            let e = problem.energy(&trial);
            if e.is_finite() && e <= energy + options.armijo * alpha * slope.min(0.0) + slack {
                break;
            }
            // Near convergence the energy's round-off (which grows like √W
            // per element, not like |W|) can hide the decrease of a good
            // Newton step: accept the full step if it halves the residual
            // and raises the energy by no more than round-off or the
            // predicted decrease.
            if alpha == 1.0 && e.is_finite() {
                let noise = 1e3 * f64::EPSILON * energy.abs().max(e.abs()) + slope.abs();
                let r = problem.residual(&trial, &mut g_trial);
                if r.is_finite() && e - energy <= noise && norm(&g_trial) <= 0.5 * residual_norm {
                    break;
                }
            }
            alpha *= 0.5;
            if alpha < options.min_step {
                observer.iteration(&it);
                return Err(SolveError::LineSearchFailed {
                    iteration,
                    residual: residual_norm,
                    min_step: options.min_step,
                });
            }
        }
        cut_iterations += usize::from(alpha < 1.0);
        if alpha < 1.0 {
            // a cut step: the kept tangent no longer describes the energy
            kept = None;
        }
        it.step_length = alpha;
        observer.iteration(&it);
        x.copy_from_slice(&trial);
        last_step = alpha * step_norm;
        last_residual = residual_norm;
    }
    unreachable!("the iteration loop only ends by returning")
}
