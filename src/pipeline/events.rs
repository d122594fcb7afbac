//! Topology events inside a step (MODEL.md §12b.9): a remodelled step
//! changes its topology where its motion does, not once at its end.
//!
//! After the step's solve, the converged end state is asked whether it
//! would remodel ([`Body::topology_changes_at`]). If so, the first change
//! along the straight path from the step's start to its end is located by
//! bisection (to [`EVENT_RESOLUTION`] of the part of the step left); the
//! step is solved again to that fraction of its load and of `Δt`,
//! committed, remodelled and mapped there, and the rest of the step is
//! solved on the new topology — which may again meet an event. An event in
//! the last [`EVENT_RESOLUTION`] of the step is taken at that part's start.
//! Once [`MAX_EVENTS_PER_STEP`] events have been taken, when an event
//! cannot be reached, or when an event gives birth to a nodal bar an
//! earlier event of the step gave birth to (a flip cycle: with the nodal
//! network inhibited, a quad's flip can move the equilibrium back across
//! its own in-circle test, and its diagonal would flip back and forth until
//! the step's events are spent — table 4.2's vertex-only cells; unless the
//! step's end is folded, when the events go on undoing the fold), the rest
//! waits for the remodel stage after the step;
//! a step whose end was found unchanged skips that stage (its check is
//! the one made here). A step cut in halves by a failed solve remodels
//! after it, as before.
//!
//! Folds (MODEL.md §12b.10): the rest of a step is solved from the event's state when the old end, carried over, is
//! folded (from it Newton finds the new topology's folded equilibrium).
//! Where the equilibrium at an event keeps its topology and the end is
//! folded, the path jumps there (past a limit point of the old topology
//! its equilibrium folds): the fold is undone from the folded end, as once
//! per step, and the rest solved on the topology that undoes it. S7
//! (`monolayer run s7`) meets that three times.
//!
//! The event fraction is that of the straight path, not of the
//! equilibrium path: the solve to it may stop short of the change (then
//! nothing remodels there and the search goes on from it) or beyond it.
//! Either way the change falls within a fraction of the step of where the
//! motion makes it, so the flip rate follows the motion: the event times
//! converge as `Δt` does, where once per step they were late by up to a
//! step.

use super::remodel_stage::{carried_over, remodel_stage};
use super::solve_stage::advance;
use super::{Body, Cancel, Hooks, Protocol, Remodelling, SceneError, Simulation, Solved};
use crate::solver::SolveError;
use std::time::Instant;

/// The resolution of the event search: a fraction of the part of the step
/// left (2⁻⁶: six bisections).
pub const EVENT_RESOLUTION: f64 = 1.0 / 64.0;

/// Most events one step takes inside it (each one more solve); the rest
/// wait for the step's end.
pub const MAX_EVENTS_PER_STEP: usize = 16;

/// What the events of a step did.
#[derive(Default)]
pub(super) struct StepEvents {
    /// One per remodelling inside the step, in order.
    pub remodellings: Vec<Remodelling>,
    /// Wall time of the solves to and after the events (s).
    pub solve_seconds: f64,
    /// Wall time of the remodellings and of the checks for events (s).
    pub remodel_seconds: f64,
    /// Whether the step's end was checked and keeps its topology: the
    /// remodel stage after the step has nothing to do.
    pub settled: bool,
    /// Whether the step was split at an event (its last part then ran with
    /// a fraction of `Δt`).
    pub split: bool,
}

/// The events of step `step` (time step `dt`) after its solve, from the
/// step's `start`: see the module doc. On return the state is the step's
/// converged, uncommitted end, on the topology of its last event, with the
/// system's time step that of the last part and the loads of the step's
/// end.
#[allow(clippy::too_many_arguments)]
pub(super) fn remodel_inside_step<P, H>(
    protocol: &mut P,
    hooks: &mut H,
    sim: &mut Simulation<P::Body>,
    remodel: &<P::Body as Body>::Remodel,
    step: usize,
    dt: f64,
    start: &[f64],
    solved: &mut Solved,
) -> Result<StepEvents, SceneError>
where
    P: Protocol + ?Sized,
    H: Hooks<P::Body> + ?Sized,
{
    let mut events = StepEvents::default();
    let span = protocol.span(step);
    let time_at = |fraction: f64| span.0 + fraction * (span.1 - span.0);
    let failed = |source: SolveError| SceneError::Solve { step, source };
    // the part of the step done (a fraction), and the state it ended at
    let (mut done, mut from) = (0.0, start.to_vec());
    let newton = protocol.newton().clone();
    // the nodal bars born by the step's events so far, and whether the
    // last event gave birth to one of them again
    let (mut born, mut cycle) = (std::collections::HashSet::new(), false);
    for _ in 0..MAX_EVENTS_PER_STEP {
        let t = Instant::now();
        let changes = sim.tissue.topology_changes_at(&sim.state)?;
        events.remodel_seconds += t.elapsed().as_secs_f64();
        if changes != Some(true) {
            events.settled = changes == Some(false);
            break;
        }
        let end = std::mem::take(&mut sim.state);
        // an event in the last part is taken at its start: the rest of
        // the step is then solved on the new topology
        let s = first_change(&sim.tissue, &from, &end)?.min(1.0 - EVENT_RESOLUTION);
        let at = done + s * (1.0 - done);
        // to the event: the straight path's point as the first guess
        sim.state = lerp(&from, &end, s);
        sim.system.set_time_step((at - done) * dt);
        let t = Instant::now();
        protocol.load(step, time_at(at), sim);
        let mut asked = || hooks.cancelled(step);
        let reached = sim.tissue.solve(
            &mut sim.system,
            &mut sim.state,
            &newton,
            &mut Cancel(&mut asked),
        );
        events.solve_seconds += t.elapsed().as_secs_f64();
        match reached {
            Ok(report) => solved.iterations += report.iterations,
            Err(cancelled @ SolveError::Cancelled { .. }) => return Err(failed(cancelled)),
            // the event cannot be reached: the step ends as solved, and
            // remodels after it
            Err(_) => {
                sim.state = end;
                sim.system.set_time_step((1.0 - done) * dt);
                protocol.load(step, span.1, sim);
                break;
            }
        }
        events.split = true;
        sim.system.commit(&sim.state);
        let t = Instant::now();
        let old = *sim.system.model().dofs();
        let mut remodelled = remodel_stage(protocol, hooks, sim, remodel, step)?;
        if remodelled.is_none() && sim.tissue.inadmissible(&end, true).is_some() {
            // the event's equilibrium keeps its topology and the end is
            // folded: the path jumps (past a limit point of the old
            // topology its equilibrium folds); the fold is undone from the
            // folded end (as once per step), and the rest of the step is
            // solved on the topology that undoes it
            let reached = std::mem::replace(&mut sim.state, end.clone());
            remodelled = remodel_stage(protocol, hooks, sim, remodel, step)?;
            if remodelled.is_none() {
                sim.state = reached;
            }
        }
        events.remodel_seconds += t.elapsed().as_secs_f64();
        // the rest of the step, on the new topology, from its old end (the
        // nodes carried over; a topology change is local) — unless that
        // end is folded: from it Newton finds the new topology's folded
        // equilibrium, from the event's state it does not
        (done, from) = (at, sim.state.clone());
        let guess = match remodelled {
            Some(r) => {
                // a diagonal born a second time in the step: a flip cycle
                cycle = r.nodal_born.iter().any(|b| !born.insert(*b));
                events.remodellings.push(r);
                carried_over(&end, &old, sim.system.model().dofs(), &from)
            }
            None => Some(end),
        };
        if let Some(guess) = guess.filter(|g| sim.tissue.inadmissible(g, true).is_none()) {
            sim.state = guess;
        }
        let rest = (1.0 - done) * dt;
        sim.system.set_time_step(rest);
        let t = Instant::now();
        let mut asked = || hooks.cancelled(step);
        let rest_solved = advance(
            protocol,
            sim,
            step,
            (time_at(done), span.1),
            rest,
            0,
            false,
            Some(&from),
            solved,
            &mut Cancel(&mut asked),
        );
        events.solve_seconds += t.elapsed().as_secs_f64();
        rest_solved.map_err(failed)?;
        // a flip cycle ends the search, unless the step's end is folded:
        // then the events go on undoing the fold
        if cycle && sim.tissue.inadmissible(&sim.state, true).is_none() {
            break;
        }
    }
    Ok(events)
}

/// The fraction `s ∈ (0, 1]` of the straight path from `from` (the
/// body's topology holds there) to `to` (it does not) where the topology
/// first changes, to [`EVENT_RESOLUTION`]: the end of the first of eight
/// equal parts where it has changed, bisected. A change only between the
/// samples is missed (the topology there changes back before `to`).
fn first_change<B: Body>(body: &B, from: &[f64], to: &[f64]) -> Result<f64, SceneError> {
    let changed = |s: f64| -> Result<bool, SceneError> {
        Ok(body.topology_changes_at(&lerp(from, to, s))? == Some(true))
    };
    const SAMPLES: usize = 8;
    let mut hi = 1.0;
    for k in 1..SAMPLES {
        let s = k as f64 / SAMPLES as f64;
        if changed(s)? {
            hi = s;
            break;
        }
    }
    let mut lo = hi - 1.0 / SAMPLES as f64;
    while hi - lo > EVENT_RESOLUTION {
        let mid = 0.5 * (lo + hi);
        if changed(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi)
}

/// `a + s (b − a)`.
fn lerp(a: &[f64], b: &[f64], s: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(a, b)| a + s * (b - a)).collect()
}
