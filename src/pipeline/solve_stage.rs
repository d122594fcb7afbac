//! The load-and-solve stage of a step (stage 2 of [`super::run`]): the
//! loading, the predictor, Newton, and a failed step cut in halves.

use super::{Body, Protocol, Simulation, Solved};
use crate::solver::{Observer, SolveError};

/// The load-and-solve stage of step `step` with time step `dt`: the
/// loading at the end of [`Protocol::span`], Newton; a failed solve is
/// retried from the step's start as two halves, each a full step of the
/// laws with its own commit, recursively, at most [`Protocol::max_cuts`]
/// halvings deep. The last (sub-)step is left uncommitted, as a plain step
/// is: the pipeline records, then commits. `cancel` is asked between
/// Newton iterations and before every sub-step of a cut
/// ([`Observer::cancelled`]): `true` ends the step with
/// [`SolveError::Cancelled`], never retried.
pub fn solve_step<P: Protocol + ?Sized>(
    protocol: &mut P,
    sim: &mut Simulation<P::Body>,
    step: usize,
    dt: f64,
    cancel: &mut dyn Observer,
) -> Result<Solved, SolveError> {
    let mut solved = Solved::default();
    let span = protocol.span(step);
    // the step's start: what a cut step restarts from, and the newest
    // equilibrium the next step's predictor extrapolates from
    let predictor = protocol.predictor();
    let start = (predictor || protocol.max_cuts() > 0).then(|| sim.state.clone());
    let factorized = |sim: &Simulation<P::Body>| sim.system.linear().stats().factorizations;
    let before = factorized(sim);
    let advanced = advance(
        protocol,
        sim,
        step,
        span,
        dt,
        0,
        predictor,
        start.as_deref(),
        &mut solved,
        cancel,
    );
    solved.factorizations = factorized(sim) - before;
    advanced?;
    if let Some(start) = start.filter(|_| predictor) {
        sim.previous.insert(0, start);
        sim.previous.truncate(PREDICTOR_HISTORY);
    }
    Ok(solved)
}

/// How many equilibria the load-step predictor keeps besides the step's
/// start ([`System::predict_extrapolated`](crate::system::System::predict_extrapolated)): two, for a quadratic in the
/// grips' progress.
pub const PREDICTOR_HISTORY: usize = 2;

/// One (sub-)step over `span` from the state `start` (the current one,
/// when a cut or the predictor needs it), `depth` halvings into a cut step;
/// `predict`: the load-step predictor guesses its end first (a whole step
/// only: the predictor's history is one of whole steps). The system's time
/// step is the caller's (`dt` is what a cut halves).
#[allow(clippy::too_many_arguments)]
pub(super) fn advance<P: Protocol + ?Sized>(
    protocol: &mut P,
    sim: &mut Simulation<P::Body>,
    step: usize,
    span: (f64, f64),
    dt: f64,
    depth: u32,
    predict: bool,
    start: Option<&[f64]>,
    solved: &mut Solved,
    cancel: &mut dyn Observer,
) -> Result<(), SolveError> {
    // a sub-step of a cut: the deadline is asked before it starts (a step
    // cut 30 deep has up to 2³⁰ of them)
    if depth > 0 && cancel.cancelled() {
        return Err(SolveError::Cancelled { iteration: 0 });
    }
    protocol.load(step, span.1, sim);
    if predict && let Some(start) = start {
        if sim.previous.is_empty() {
            sim.system.predict_linear(start, &mut sim.state);
        } else {
            sim.system
                .predict_extrapolated(&sim.previous, start, &mut sim.state);
        }
    }
    let newton = protocol.newton().clone();
    let error = match sim
        .tissue
        .solve(&mut sim.system, &mut sim.state, &newton, cancel)
    {
        Ok(report) => {
            solved.iterations += report.iterations;
            return Ok(());
        }
        Err(e) => e,
    };
    let recoverable = !matches!(
        error,
        SolveError::PatternMismatch
            | SolveError::InvalidOption { .. }
            | SolveError::StateLength { .. }
            | SolveError::Cancelled { .. }
    );
    let Some(start) = start.filter(|_| recoverable && depth < protocol.max_cuts()) else {
        return Err(error);
    };
    sim.state.copy_from_slice(start);
    solved.cuts += 1;
    let (mid, half) = (0.5 * (span.0 + span.1), 0.5 * dt);
    sim.system.set_time_step(half);
    // the first half starts where this step did
    advance(
        protocol,
        sim,
        step,
        (span.0, mid),
        half,
        depth + 1,
        false,
        Some(start),
        solved,
        cancel,
    )?;
    sim.system.commit(&sim.state);
    sim.system.set_time_step(half);
    let halfway = (depth + 1 < protocol.max_cuts()).then(|| sim.state.clone());
    advance(
        protocol,
        sim,
        step,
        (mid, span.1),
        half,
        depth + 1,
        false,
        halfway.as_deref(),
        solved,
        cancel,
    )
}
