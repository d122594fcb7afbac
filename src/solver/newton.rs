//! Newton–Raphson: the loop, with its policies as seams (argmin's style) —
//! a linear solver ([`LinearSolver`]), a line search ([`LineSearch`]) and
//! a convergence test ([`ConvergenceTest`]) — full (a tangent factorised
//! at every iteration) or modified (a factorisation kept while the
//! residual contracts fast enough).

use super::convergence::{ConvergenceTest, Progress, Tolerances, Verdict};
use super::floor::{ROUND_OFF, at_floor, at_measured_floor, measured_floor, norm, round_off_scale};
use super::line_search::{Armijo, LineSearch, LineStart};
use super::linear::LinearSolver;
use super::problem::Problem;
use super::report::{Iteration, NewtonReport, Observer, SolveError, Stop};
use super::trust_region::{self, Radius, TrustRegion};

/// Steps along negative curvature at most in one solve from states that
/// met the convergence test at a saddle (and one more from its start, in
/// the trust region's hard case).
const MAX_ESCAPES: usize = 20;

/// The options of the default Newton ([`newton`], [`crate::system::System::solve`]).
#[derive(Clone, Debug, PartialEq)]
pub struct NewtonOptions {
    /// When it has converged (default: relative to the gross force, see
    /// [`Tolerances`]).
    pub tolerances: Tolerances,
    /// At most this many Newton iterations.
    pub max_iterations: usize,
    /// Backtrack on the energy (Armijo) when a full step does not decrease
    /// it; `None`: always the full step.
    pub line_search: Option<Armijo>,
    /// Modified Newton: `Some(c)` keeps the last tangent's factorisation
    /// while every iteration shrinks `‖g‖₂` to at most `c` times its last
    /// value (`0 < c < 1`), and assembles and factorises a fresh tangent at
    /// the first iteration that does not, or after a step the line search
    /// cut (an iteration on a kept factor evaluates only the residual).
    /// Worth it where a factorisation costs far more than a residual (large
    /// models); the rate drops from quadratic to linear. `None` (default):
    /// full Newton.
    pub keep_factorization: Option<f64>,
    /// Modified Newton only for problems of at least this many unknowns:
    /// below, full Newton whatever `keep_factorization` says (0, the
    /// default: at every size). The built-in scenes keep a factorisation
    /// from [`MODIFIED_FROM_UNKNOWNS`].
    pub keep_factorization_from: usize,
    /// A trust region instead of the line search: steps `(K + μ I) p = −g`
    /// with `μ` driven by the ratio of actual to predicted decrease
    /// ([`TrustRegion`]; rotation- and stiffness-scale-invariant, for
    /// indefinite and singular tangents). `None` (default): the line
    /// search with a shifted tangent, which leaves a start in the hard
    /// case (an indefinite tangent, a gradient with no component along its
    /// lowest eigenvector) along that eigenvector as the trust region
    /// does. With a trust region every trial is
    /// factorised afresh: `keep_factorization` is not used.
    pub trust_region: Option<TrustRegion>,
}

/// The size from which the built-in scenes use modified Newton
/// ([`NewtonOptions::keep_factorization_from`]): faster at every size
/// measured (docs/BENCHMARKS.md §11: 1.7× at 4 096 cells, 1.6× at 10 000),
/// and full Newton kept below, where the source's iteration counts are
/// what the tests compare.
pub const MODIFIED_FROM_UNKNOWNS: usize = 5_000;

/// The contraction with which the built-in scenes keep a factorisation
/// ([`NewtonOptions::keep_factorization`]).
pub const MODIFIED_CONTRACTION: f64 = 0.5;

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            tolerances: Tolerances::default(),
            max_iterations: 50,
            line_search: Some(Armijo::default()),
            keep_factorization: None,
            keep_factorization_from: 0,
            trust_region: None,
        }
    }
}

impl NewtonOptions {
    /// The source's criterion (absolute `10⁻¹⁰` on `‖g‖` and on the step,
    /// [`Tolerances::source`]), otherwise the defaults: what the scenes of
    /// the source study use.
    pub fn source() -> Self {
        Self {
            tolerances: Tolerances::source(),
            ..Self::default()
        }
    }

    /// The built-in scenes' solver: the source's criterion
    /// ([`NewtonOptions::source`]), full Newton below
    /// [`MODIFIED_FROM_UNKNOWNS`] unknowns (the source's solver, on the
    /// source's sizes) and modified Newton from there.
    pub fn scenes() -> Self {
        Self {
            keep_factorization: Some(MODIFIED_CONTRACTION),
            keep_factorization_from: MODIFIED_FROM_UNKNOWNS,
            ..Self::source()
        }
    }

    /// The first option out of range, as `(name, value, what it must be)`:
    /// the tolerances and scales finite and positive, Armijo's constant in
    /// (0, 1), the smallest step in (0, 1], at least one iteration, a kept
    /// factorisation's contraction in (0, 1).
    pub fn first_invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        self.tolerances
            .first_invalid()
            .or_else(|| self.line_search.and_then(|a| a.first_invalid()))
            .or_else(|| self.trust_region.and_then(|t| t.first_invalid()))
            .or_else(|| loop_invalid(self.max_iterations, self.keep_factorization))
    }
}

impl Armijo {
    /// The first parameter out of range, as in [`NewtonOptions::first_invalid`].
    pub fn first_invalid(&self) -> Option<(&'static str, f64, &'static str)> {
        if !(self.c > 0.0 && self.c < 1.0) {
            return Some(("newton.armijo", self.c, "in (0, 1)"));
        }
        if !(self.min_step > 0.0 && self.min_step <= 1.0) {
            return Some(("newton.min_step", self.min_step, "in (0, 1]"));
        }
        None
    }
}

fn loop_invalid(
    max_iterations: usize,
    keep: Option<f64>,
) -> Option<(&'static str, f64, &'static str)> {
    if max_iterations == 0 {
        return Some(("newton.max_iterations", 0.0, "≥ 1"));
    }
    if let Some(c) = keep
        && !(c > 0.0 && c < 1.0)
    {
        return Some(("newton.keep_factorization", c, "in (0, 1)"));
    }
    None
}

/// Iterations in a row that do not halve the smallest `‖g‖₂` seen: no
/// progress (any convergence, even a slow linear one, halves it in fewer).
const STALLED: usize = 3;

impl<S: LineSearch> LineSearch for Option<S> {
    /// `None`: the full step.
    fn search<P: Problem + ?Sized>(
        &mut self,
        problem: &mut P,
        x: &[f64],
        delta: &[f64],
        start: &LineStart,
        trial: &mut [f64],
        g_trial: &mut [f64],
    ) -> Option<f64> {
        match self {
            Some(s) => s.search(problem, x, delta, start, trial, g_trial),
            None => super::FullStep.search(problem, x, delta, start, trial, g_trial),
        }
    }

    fn min_step(&self) -> f64 {
        self.as_ref().map_or(1.0, |s| s.min_step())
    }
}

impl<L: LinearSolver + ?Sized> LinearSolver for &mut L {
    fn fits(&self, pattern: faer::sparse::SymbolicSparseColMatRef<'_, usize>) -> bool {
        (**self).fits(pattern)
    }

    fn factorize(&mut self, values: &[f64], diagonal: &[usize], force_shift: bool) -> Option<f64> {
        (**self).factorize(values, diagonal, force_shift)
    }

    fn factorize_definite(&mut self, values: &[f64], diagonal: &[usize]) -> bool {
        (**self).factorize_definite(values, diagonal)
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        (**self).solve_in_place(b)
    }

    fn begin_solve(&mut self) {
        (**self).begin_solve()
    }

    fn negative_eigenvalues(&self) -> Option<usize> {
        (**self).negative_eigenvalues()
    }
}

/// Newton's loop with its three policies. [`newton`] builds the default
/// one from [`NewtonOptions`]; build your own to plug in another linear
/// solver, line search or convergence test:
///
/// ```no_run
/// # use monolayer::prelude::*;
/// # use monolayer::solver::{Newton, FullStep, SparseLdlt};
/// # fn demo(system: &mut System, u: &mut [f64]) -> Result<(), Box<dyn std::error::Error>> {
/// let ldlt = SparseLdlt::new(system.assembler().pattern())?;
/// let mut plain = Newton::new(ldlt).with_line_search(FullStep);
/// let report = system.solve_with(u, &mut plain, &mut ())?;
/// println!("negative eigenvalues: {:?}", report.negative_eigenvalues);
/// # Ok(()) }
/// ```
pub struct Newton<L, S = Option<Armijo>, C = Tolerances> {
    /// The linear solver of each step.
    pub linear: L,
    /// The line search.
    pub line_search: S,
    /// The convergence test.
    pub convergence: C,
    /// At most this many iterations.
    pub max_iterations: usize,
    /// Modified Newton (see [`NewtonOptions::keep_factorization`]).
    pub keep_factorization: Option<f64>,
    /// The problem size from which modified Newton runs (see
    /// [`NewtonOptions::keep_factorization_from`]).
    pub keep_factorization_from: usize,
    /// A trust region instead of the line search (see
    /// [`NewtonOptions::trust_region`]).
    pub trust_region: Option<TrustRegion>,
}

impl<L: LinearSolver> Newton<L> {
    /// The default policies around `linear`: Armijo backtracking, the
    /// relative residual test, 50 iterations, full Newton.
    pub fn new(linear: L) -> Self {
        Self::from_options(linear, &NewtonOptions::default())
    }

    /// The policies `options` describe, around `linear`.
    pub fn from_options(linear: L, options: &NewtonOptions) -> Self {
        Self {
            linear,
            line_search: options.line_search,
            convergence: options.tolerances,
            max_iterations: options.max_iterations,
            keep_factorization: options.keep_factorization,
            keep_factorization_from: options.keep_factorization_from,
            trust_region: options.trust_region,
        }
    }
}

impl<L: LinearSolver, S: LineSearch, C: ConvergenceTest> Newton<L, S, C> {
    /// The same loop with another line search.
    pub fn with_line_search<T: LineSearch>(self, line_search: T) -> Newton<L, T, C> {
        Newton {
            linear: self.linear,
            line_search,
            convergence: self.convergence,
            max_iterations: self.max_iterations,
            keep_factorization: self.keep_factorization,
            keep_factorization_from: self.keep_factorization_from,
            trust_region: self.trust_region,
        }
    }

    /// The same loop with another convergence test.
    pub fn with_convergence<T: ConvergenceTest>(self, convergence: T) -> Newton<L, S, T> {
        Newton {
            linear: self.linear,
            line_search: self.line_search,
            convergence,
            max_iterations: self.max_iterations,
            keep_factorization: self.keep_factorization,
            keep_factorization_from: self.keep_factorization_from,
            trust_region: self.trust_region,
        }
    }

    /// Minimises `problem`'s energy from `x` (see [`newton`] for the loop).
    pub fn solve<P: Problem + ?Sized, O: Observer + ?Sized>(
        &mut self,
        problem: &mut P,
        x: &mut [f64],
        observer: &mut O,
    ) -> Result<NewtonReport, SolveError> {
        let invalid = self
            .trust_region
            .and_then(|t| t.first_invalid())
            .or_else(|| loop_invalid(self.max_iterations, self.keep_factorization));
        if let Some((name, value, why)) = invalid {
            return Err(SolveError::InvalidOption { name, value, why });
        }
        if !self.linear.fits(problem.pattern()) {
            return Err(SolveError::PatternMismatch);
        }
        run(self, problem, x, observer)
    }
}

/// Minimises `problem`'s energy from `x` by Newton–Raphson with the
/// policies of `options` and the linear solver `linear`.
///
/// Each iteration assembles `g` and `K`, factorises `K` with `linear` (whose
/// symbolic analysis is reused; [`super::SparseCholesky`] shifts a `K`
/// that is not positive definite), solves `K δ = −g` and lets the line
/// search choose `x + α δ` (Armijo on the energy by default). It stops
/// when the convergence test is met ([`Stop::Converged`]), when `‖g‖₂` is
/// a thousand times below its tolerance, when `‖g‖₂` meets its tolerance,
/// did not halve over the last step, and the next step would change the
/// energy by less than its round-off (`|g·δ| ≤ 10 ε |W|`: a soft direction),
/// or at the round-off floor ([`Stop::RoundOffFloor`]). With
/// [`NewtonOptions::keep_factorization`], an iteration after one that
/// factorised evaluates `g` alone and steps with the kept factorisation as
/// long as `‖g‖₂` contracts fast enough (modified Newton).
pub fn newton<P: Problem + ?Sized, L: LinearSolver, O: Observer + ?Sized>(
    problem: &mut P,
    x: &mut [f64],
    linear: &mut L,
    options: &NewtonOptions,
    observer: &mut O,
) -> Result<NewtonReport, SolveError> {
    if let Some((name, value, why)) = options.first_invalid() {
        return Err(SolveError::InvalidOption { name, value, why });
    }
    Newton::from_options(linear, options).solve(problem, x, observer)
}

/// The loop itself.
fn run<P, L, S, C, O>(
    newton: &mut Newton<L, S, C>,
    problem: &mut P,
    x: &mut [f64],
    observer: &mut O,
) -> Result<NewtonReport, SolveError>
where
    P: Problem + ?Sized,
    L: LinearSolver,
    S: LineSearch,
    C: ConvergenceTest,
    O: Observer + ?Sized,
{
    newton.linear.begin_solve();
    let n = problem.dim();
    // modified Newton, if asked for and the problem is large enough (never
    // with a trust region: each of its trials is a factorisation)
    let keep = newton
        .keep_factorization
        .filter(|_| n >= newton.keep_factorization_from && newton.trust_region.is_none());
    let nnz = problem.pattern().row_idx().len();
    let (mut g, mut values, mut delta, mut trial) =
        (vec![0.0; n], vec![0.0; nnz], vec![0.0; n], vec![0.0; n]);
    let mut g_trial = vec![0.0; n];
    let mut last_step = f64::INFINITY;
    let mut last_residual = f64::INFINITY;
    let (mut shifted_iterations, mut cut_iterations, mut factorizations) = (0, 0, 0);
    // the smallest ‖g‖₂ so far, and the iterations since it last halved
    let (mut best, mut since_best) = (f64::INFINITY, 0usize);
    let mut gross: Option<f64> = None;
    // the round-off floor of ‖g‖₂ at the last tangent assembly
    let mut floor = 0.0;
    // modified Newton: whether the linear solver holds a kept factorisation
    let mut kept = false;
    let mut kept_shift = 0.0;
    // the trust region's shift, kept from one iteration to the next
    let mut radius = Radius::default();
    let mut scratch = trust_region::Scratch::default();
    let mut escapes = 0;
    // the start is not known to be a minimum: checked if it is balanced
    radius.indefinite = true;
    let report =
        |it: &Iteration, stop: Stop, counts: (usize, usize, usize), gross, negative| NewtonReport {
            iterations: it.iteration,
            energy: it.energy,
            residual_norm: it.residual_norm,
            force_scale: gross,
            stop,
            shifted_iterations: counts.0,
            cut_iterations: counts.1,
            factorizations: counts.2,
            negative_eigenvalues: negative,
        };
    for iteration in 0.. {
        if iteration > 0 && observer.cancelled() {
            return Err(SolveError::Cancelled { iteration });
        }
        // a kept factorisation is used while the residual contracts by `c`
        let reuse = match (keep, kept) {
            (Some(c), true) => {
                let energy = problem.residual(x, &mut g);
                (norm(&g) <= c * last_residual).then_some(energy)
            }
            _ => None,
        };
        let energy = match reuse {
            Some(energy) => energy,
            None => {
                let e = problem.residual_tangent(x, &mut g, &mut values);
                gross = problem.force_scale();
                floor = ROUND_OFF
                    * f64::EPSILON
                    * round_off_scale(gross, &values, problem.diagonal(), x);
                e
            }
        };
        let residual_norm = norm(&g);
        if !energy.is_finite() || !residual_norm.is_finite() {
            return Err(SolveError::NonFinite {
                what: "energy or residual",
                iteration,
            });
        }
        if residual_norm < 0.5 * best {
            (best, since_best) = (residual_norm, 0);
        } else {
            since_best += 1;
        }
        let mut it = Iteration {
            iteration,
            energy,
            residual_norm,
            step_norm: 0.0,
            step_length: 0.0,
            shift: 0.0,
        };
        let progress = Progress {
            iteration,
            residual_norm,
            gross_norm: gross,
            last_step,
        };
        let negative = newton.linear.negative_eigenvalues();
        // ∞ without a residual test: then no residual is "within" it
        let g_tol = newton.convergence.residual_tolerance(&progress);
        let within = |r: f64| g_tol.is_finite() && r <= g_tol;
        let converged = newton.convergence.verdict(&progress) == Verdict::Converged;
        // with a trust region, a state met on an indefinite tangent is left
        // along negative curvature if it is a saddle: a balanced one, or a
        // start whose gradient has no component along that curvature (the
        // hard case: a symmetry of the start, which every shifted step
        // keeps, so that they converge to the saddle instead of leaving it)
        let balanced = converged || within(1e3 * residual_norm);
        let check = if balanced {
            escapes < MAX_ESCAPES
        } else {
            iteration == 0
        };
        if let Some(tr) = &newton.trust_region
            && radius.indefinite
            && check
            && iteration < newton.max_iterations
        {
            let leave = if balanced {
                escapes += 1;
                trust_region::Leave::Balanced
            } else {
                trust_region::Leave::HardCase
            };
            radius.indefinite = false;
            let escaped = trust_region::escape(
                tr,
                problem,
                &mut newton.linear,
                x,
                (energy, &g),
                &values,
                &mut trial,
                &mut scratch,
                &mut factorizations,
                leave,
            );
            if let Some(step) = escaped {
                (it.step_norm, it.step_length) = (step.step_norm, 1.0);
                observer.iteration(&it);
                x.copy_from_slice(&trial);
                (last_step, last_residual) = (step.step_norm, residual_norm);
                // the saddle's neighbourhood is not Newton's: trust anew,
                // and measure progress from here
                radius = Radius::default();
                (best, since_best) = (f64::INFINITY, 0);
                continue;
            }
        }
        if converged {
            observer.iteration(&it);
            return Ok(report(
                &it,
                Stop::Converged,
                (shifted_iterations, cut_iterations, factorizations),
                gross,
                negative,
            ));
        }
        if within(1e3 * residual_norm) {
            observer.iteration(&it);
            return Ok(report(
                &it,
                Stop::FarBelowTolerance,
                (shifted_iterations, cut_iterations, factorizations),
                gross,
                negative,
            ));
        }
        // balanced, and the next step, estimated from the contraction of
        // the residual over the last one, meets the step test: converged
        // without taking it — where the residual's own round-off floor
        // (which grows with the coordinates) does not decide
        if within(residual_norm) && residual_norm < last_residual {
            let next = Progress {
                last_step: last_step * residual_norm / last_residual,
                ..progress
            };
            if newton.convergence.verdict(&next) == Verdict::Converged {
                observer.iteration(&it);
                return Ok(report(
                    &it,
                    Stop::NextStepBelowTolerance,
                    (shifted_iterations, cut_iterations, factorizations),
                    gross,
                    negative,
                ));
            }
        }
        // the round-off floor: iterations that no longer reduce a residual
        // this small
        if since_best >= STALLED && residual_norm <= floor {
            observer.iteration(&it);
            let Some(at) =
                at_measured_floor(problem, x, &g, (gross, floor), &mut trial, &mut g_trial)
            else {
                return Err(SolveError::Stagnated {
                    iteration,
                    residual: residual_norm,
                    floor: measured_floor(problem, x, &g, gross, &mut trial, &mut g_trial),
                    stalled: since_best,
                    trust_region: newton.trust_region.is_some(),
                });
            };
            at_floor(iteration, residual_norm, at)?;
            return Ok(report(
                &it,
                Stop::RoundOffFloor,
                (shifted_iterations, cut_iterations, factorizations),
                gross,
                negative,
            ));
        }
        if iteration >= newton.max_iterations {
            observer.iteration(&it);
            return Err(SolveError::NotConverged {
                iterations: iteration,
                residual: residual_norm,
                tolerance: g_tol,
                unmet: newton.convergence.unmet(&progress),
            });
        }
        if let Some(tr) = &newton.trust_region {
            if values.iter().any(|v| !v.is_finite()) {
                return Err(SolveError::NonFinite {
                    what: "tangent",
                    iteration,
                });
            }
            let stagnant = residual_norm >= 0.5 * last_residual;
            let taken = trust_region::step(
                tr,
                &mut radius,
                problem,
                &mut newton.linear,
                x,
                energy,
                &g,
                &values,
                &mut delta,
                &mut trial,
                &mut scratch,
            );
            let counts = (shifted_iterations, cut_iterations, factorizations);
            let accepted = match taken {
                Ok(accepted) => accepted,
                Err(refused) => {
                    observer.iteration(&it);
                    let counts = (counts.0, counts.1, counts.2 + refused.factorizations);
                    if within(residual_norm)
                        || (residual_norm <= floor
                            && at_measured_floor(
                                problem,
                                x,
                                &g,
                                (gross, floor),
                                &mut trial,
                                &mut g_trial,
                            )
                            .map(|at| at_floor(iteration, residual_norm, at))
                            .transpose()?
                            .is_some())
                    {
                        let negative = newton.linear.negative_eigenvalues();
                        return Ok(report(&it, Stop::RoundOffFloor, counts, gross, negative));
                    }
                    if !refused.definite {
                        return Err(SolveError::SingularTangent { iteration });
                    }
                    return Err(SolveError::TrustRegionFailed {
                        iteration,
                        residual: residual_norm,
                        trials: refused.factorizations,
                    });
                }
            };
            (it.shift, it.step_norm, it.step_length) = (accepted.shift, accepted.step_norm, 1.0);
            let slope: f64 = g.iter().zip(&delta).map(|(a, b)| a * b).sum();
            // as below: balanced, stagnant, and a step below the energy's
            // round-off — a soft direction, not a step to take
            if within(residual_norm)
                && stagnant
                && slope.abs() <= 10.0 * f64::EPSILON * energy.abs()
            {
                observer.iteration(&it);
                let c = (counts.0, counts.1, counts.2 + accepted.factorizations);
                let negative = newton.linear.negative_eigenvalues();
                return Ok(report(&it, Stop::SoftDirection, c, gross, negative));
            }
            factorizations += accepted.factorizations;
            shifted_iterations += usize::from(accepted.shift > 0.0);
            cut_iterations += usize::from(accepted.cut);
            observer.iteration(&it);
            x.copy_from_slice(&trial);
            last_step = accepted.step_norm;
            last_residual = residual_norm;
            continue;
        }
        delta.iter_mut().zip(&g).for_each(|(d, gi)| *d = -gi);
        let mut step_norm;
        if reuse.is_some() {
            it.shift = kept_shift;
            newton.linear.solve_in_place(&mut delta);
            step_norm = norm(&delta);
            kept = true;
        } else {
            if values.iter().any(|v| !v.is_finite()) {
                return Err(SolveError::NonFinite {
                    what: "tangent",
                    iteration,
                });
            }
            // A factorisation that succeeds but yields a non-finite step (a
            // numerically singular K) is retried with a shift.
            step_norm = f64::NAN;
            for force_shift in [false, true] {
                let shift = newton
                    .linear
                    .factorize(&values, problem.diagonal(), force_shift)
                    .ok_or(SolveError::SingularTangent { iteration })?;
                it.shift = shift;
                delta.iter_mut().zip(&g).for_each(|(d, gi)| *d = -gi);
                newton.linear.solve_in_place(&mut delta);
                step_norm = norm(&delta);
                if step_norm.is_finite() || shift > 0.0 {
                    break;
                }
            }
            factorizations += 1;
            kept = keep.is_some();
            kept_shift = it.shift;
            // the line search's start on an indefinite tangent: the hard
            // case (a gradient with no component along the negative
            // curvature, a symmetry of the start) is left along it as the
            // trust region leaves it, since every shifted step keeps the
            // symmetry and its path to the saddle depends on round-off;
            // checked only where the start needed a shift, so a definite
            // start costs nothing more
            if iteration == 0
                && it.shift > 0.0
                && trust_region::may_be_hard_case(
                    &mut newton.linear,
                    problem.pattern(),
                    &values,
                    problem.diagonal(),
                    &g,
                )
            {
                // the linear solver no longer holds this iteration's factor
                kept = false;
                let escaped = trust_region::escape(
                    &TrustRegion::default(),
                    problem,
                    &mut newton.linear,
                    x,
                    (energy, &g),
                    &values,
                    &mut trial,
                    &mut scratch,
                    &mut factorizations,
                    trust_region::Leave::HardCase,
                );
                if let Some(step) = escaped {
                    (it.step_norm, it.step_length) = (step.step_norm, 1.0);
                    observer.iteration(&it);
                    x.copy_from_slice(&trial);
                    (last_step, last_residual) = (step.step_norm, residual_norm);
                    (best, since_best) = (f64::INFINITY, 0);
                    continue;
                }
            }
        }
        if !step_norm.is_finite() {
            return Err(SolveError::NonFinite {
                what: "Newton step",
                iteration,
            });
        }
        shifted_iterations += usize::from(it.shift > 0.0);
        it.step_norm = step_norm;
        let slope: f64 = g.iter().zip(&delta).map(|(a, b)| a * b).sum();
        let slack = 10.0 * f64::EPSILON * energy.abs();
        // Balanced to the residual tolerance, the last step did not reduce
        // the residual (stagnation at its round-off), and this one would
        // change the energy by less than its round-off: a soft (nearly
        // singular) direction, along which further steps only wander
        // without moving the residual. Converged.
        let stagnant = residual_norm >= 0.5 * last_residual;
        if within(residual_norm) && stagnant && slope.abs() <= slack {
            observer.iteration(&it);
            return Ok(report(
                &it,
                Stop::SoftDirection,
                (shifted_iterations, cut_iterations, factorizations),
                gross,
                newton.linear.negative_eigenvalues(),
            ));
        }
        let start = LineStart {
            energy,
            slope,
            residual_norm,
        };
        let Some(alpha) =
            newton
                .line_search
                .search(problem, x, &delta, &start, &mut trial, &mut g_trial)
        else {
            observer.iteration(&it);
            // no fraction decreases the energy: at the round-off floor (or
            // already within tolerance) that is the floor, not a failure
            if within(residual_norm)
                || (residual_norm <= floor
                    && at_measured_floor(problem, x, &g, (gross, floor), &mut trial, &mut g_trial)
                        .map(|at| at_floor(iteration, residual_norm, at))
                        .transpose()?
                        .is_some())
            {
                return Ok(report(
                    &it,
                    Stop::RoundOffFloor,
                    (shifted_iterations, cut_iterations, factorizations),
                    gross,
                    newton.linear.negative_eigenvalues(),
                ));
            }
            return Err(SolveError::LineSearchFailed {
                iteration,
                residual: residual_norm,
                min_step: newton.line_search.min_step(),
            });
        };
        cut_iterations += usize::from(alpha < 1.0);
        if alpha < 1.0 {
            // a cut step: the kept tangent no longer describes the energy
            kept = false;
        }
        it.step_length = alpha;
        observer.iteration(&it);
        x.copy_from_slice(&trial);
        last_step = alpha * step_norm;
        last_residual = residual_norm;
    }
    unreachable!("the iteration loop only ends by returning")
}
