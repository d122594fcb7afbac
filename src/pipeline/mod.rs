//! One step pipeline for every scene, with user hooks.
//!
//! Every scene of the source study runs the same sequence per step; a scene
//! is a [`Protocol`] — what it loads, what it records, when its tissue
//! changes — and [`run`] is the one loop, in named stages:
//!
//! 1. **begin** — the protocol's events ([`Protocol::begin`]: an
//!    ablation replaces the tissue and its model, a contractility boost
//!    edits laws);
//! 2. **load and solve** ([`solve_step`]) — the loading at the end of the
//!    step ([`Protocol::load`]), Newton, and on failure the step cut in
//!    two halves (half the load increment and half `Δt`, each a full step
//!    of the laws), recursively, [`Protocol::max_cuts`] deep;
//! 3. **record** — the protocol's row of measures ([`Protocol::record`]),
//!    shown to the observer with the converged state
//!    ([`StepObserver::converged`]) and to the hooks
//!    ([`Hooks::after_step`], which may end the run there);
//! 4. **commit** — the laws' history moves forward;
//! 5. **remodel** — with [`Protocol::remodel`], the topology is updated,
//!    the state transferred, the user's and the protocol's element sets
//!    added to the new model, the Equilibrium-Preserving Map run, and the
//!    system rebuilt; the row learns the events ([`Protocol::remodelled`])
//!    and goes to the observer complete ([`StepObserver::completed`]).
//!
//! **Hooks.** A user adds element sets of their own to any scene with
//! [`Hooks::add_elements`]: it is called whenever the scene builds a model
//! for a tissue (at the start, at an ablation, after every remodelling), so
//! the sets follow every topology change; the tissue gives each cell's ring
//! with its local DOFs ([`Tissue::cell_ring`]). Their energies appear in
//! every row's [`crate::tissue::Energies::other`], by set name.

use crate::dofs::Constraints;
use crate::model::{Model, SetState};
use crate::output::Frame;
use crate::remodel::{EquilibriumMap, MapReport};
use crate::solver::{Iteration, NewtonOptions, NewtonReport, Observer, OrderingState, SolveError};
use crate::system::System;
use crate::tissue::Tissue;
use std::ops::ControlFlow;
use std::time::Instant;

mod bodies;
mod error;
mod events;
mod export_hook;
mod remodel_stage;
mod solve_stage;
mod tissue_remodel;

pub use error::{HookError, SceneError};
use remodel_stage::remodel_stage;
pub use solve_stage::{PREDICTOR_HISTORY, solve_step};
pub use tissue_remodel::Remodel;

/// What a scene simulates: a planar tissue ([`Tissue`]), a monolayer on a
/// surface in space (`Tissue<3>`), a 3D aggregate
/// ([`crate::aggregate::Aggregate`]). The pipeline needs of it its state,
/// its model, its picture and its remodelling.
pub trait Body: Sized {
    /// How it remodels after a step (a policy for new bars, a map).
    type Remodel: Clone;

    /// The initial state: positions (and any extra DOFs).
    fn initial_state(&self) -> Vec<f64>;

    /// Its own element sets, stress-free at the state `u` where they have
    /// a rest length to take (the body remembers the handles).
    fn build_model_at(&mut self, u: &[f64]) -> Result<Model, SceneError>;

    /// The time step `Δt` of its laws.
    fn time_step(&self) -> f64;

    /// Its picture at the state `u` (for the VTK frames and figures).
    fn frame(&self, model: &Model, u: &[f64], time: f64) -> Frame;

    /// What a checkpoint keeps of the body beyond the scene it was built
    /// from (its topology, what the protocol changed).
    type Saved: serde::Serialize + serde::de::DeserializeOwned;

    /// The body as a checkpoint keeps it.
    fn save(&self) -> Result<Self::Saved, SceneError>;

    /// The body `saved` was saved from, `self` being the one the same
    /// scene builds at its start (its DOF layout; the pipeline then builds
    /// its model and puts back the elements' state).
    fn restored(&self, saved: Self::Saved) -> Result<Self, SceneError>;

    /// The remodel stage after the converged, committed step `step` at
    /// state `u` with model `model`: a new topology from the current
    /// positions, the state carried over, `add` adding the hooks' and the
    /// protocol's sets to the new model, then any map. `None` when the
    /// topology did not change.
    fn remodel(
        &self,
        how: &Self::Remodel,
        model: &Model,
        u: &[f64],
        step: usize,
        mapper: &mut EquilibriumMap,
        add: &mut AddSets<'_, Self>,
    ) -> Result<Option<Remodelled<Self>>, SceneError>;

    /// Whether remodelling would change the topology at the state `u`
    /// (an equilibrium or a point on the straight path to one): what a
    /// step asks to find the events of its motion and remodel there
    /// (`pipeline/events.rs`). `None` (the default): the body remodels once after
    /// every step.
    fn topology_changes_at(&self, u: &[f64]) -> Result<Option<bool>, SceneError> {
        let _ = u;
        Ok(None)
    }

    /// What makes the converged state `u` inadmissible, with why it fails
    /// the run: a tissue's inverted triangles or cells, when its spec asks
    /// so or it is `remodelled` with its events inside the step (no folded
    /// state is an equilibrium of the model, MODEL.md §12b.10); `None`:
    /// admissible, or not checked.
    fn inadmissible(&self, u: &[f64], remodelled: bool) -> Option<String> {
        let _ = (u, remodelled);
        None
    }

    /// The solve stage: Newton on `system` from `state` (a body whose
    /// networks have zero-energy modes penalises them here), `cancel`
    /// asked between its iterations ([`Observer::cancelled`]) by every
    /// Newton solve the stage makes.
    fn solve(
        &self,
        system: &mut System,
        state: &mut [f64],
        newton: &NewtonOptions,
        cancel: &mut dyn Observer,
    ) -> Result<NewtonReport, SolveError> {
        system.solve(state, newton, cancel)
    }
}

/// What adds the hooks' and the protocol's sets to a body's new model.
pub type AddSets<'a, B> = dyn FnMut(&B, &[f64], &mut Model) -> Result<(), SceneError> + 'a;

/// A remodelled body: what [`Body::remodel`] hands back.
pub struct Remodelled<B = Tissue> {
    /// The body on its new topology.
    pub tissue: B,
    /// Its model, state carried over and mapped.
    pub model: Model,
    /// The state in the new DOF layout.
    pub state: Vec<f64>,
    /// Nodal bars born + died.
    pub nodal_events: usize,
    /// The nodal bars born (their end nodes).
    pub nodal_born: Vec<[u32; 2]>,
    /// Vertex bars born + died.
    pub vertex_events: usize,
    /// The map, if one ran.
    pub map: Option<MapReport>,
    /// Wall time of the map, when one ran (s): the part of the body's
    /// remodelling the pipeline reports apart ([`RemodelTimes`]).
    pub map_seconds: f64,
}

/// The state a scene carries from step to step.
pub struct Simulation<B = Tissue> {
    /// The tissue (the body): topology, DOF layout, the handles of its
    /// sets.
    pub tissue: B,
    /// Its model, constraints, assembler and linear solver.
    pub system: System,
    /// The state (the last converged one between steps).
    pub state: Vec<f64>,
    /// The converged states of the steps before, newest first, at most
    /// [`PREDICTOR_HISTORY`], in the same DOF layout (none at the start
    /// and after any change of the model but a remodelling): what the
    /// load-step predictor extrapolates from.
    previous: Vec<Vec<f64>>,
    mapper: EquilibriumMap,
}

/// A tissue with a new model, to replace the simulation's (an ablation).
pub struct Replacement<B = Tissue> {
    /// The new tissue.
    pub tissue: B,
    /// Its model (the tissue's own sets only: the hooks add theirs).
    pub model: Model,
    /// The state in its DOF layout.
    pub state: Vec<f64>,
}

/// What the solve stage did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Solved {
    /// Newton iterations (summed over the converged sub-steps of a cut
    /// step).
    pub iterations: usize,
    /// Numeric factorisations of the tangent Newton attempted in the step:
    /// those of failed sub-steps and the retries of an indefinite tangent
    /// with a shift included (modified Newton: fewer than the iterations).
    pub factorizations: usize,
    /// How many times a failed (sub-)step was halved.
    pub cuts: u32,
}

/// What the remodel stage did after a step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Remodelling {
    /// Nodal bars born + died.
    pub nodal_events: usize,
    /// The nodal bars born (their end nodes).
    pub nodal_born: Vec<[u32; 2]>,
    /// Vertex bars born + died.
    pub vertex_events: usize,
    /// The map, if one ran.
    pub map: Option<MapReport>,
    /// Wall time of the map (s; 0 without one).
    pub map_seconds: f64,
    /// Wall time of the new system: pattern, scatter map, ordering
    /// inherited or redone, symbolic analysis (s).
    pub rebuild_seconds: f64,
}

impl Remodelling {
    /// `later` added to the remodellings of a step so far (`into`): the
    /// events summed, the bars born in order, the map with the largest
    /// error after it (the one a row should own up to), the times summed.
    fn absorb(into: &mut Option<Remodelling>, later: Remodelling) {
        let Some(r) = into else {
            *into = Some(later);
            return;
        };
        r.nodal_events += later.nodal_events;
        r.nodal_born.extend(later.nodal_born);
        r.vertex_events += later.vertex_events;
        r.map = match (r.map.take(), later.map) {
            (Some(a), Some(b)) => Some(if b.error_after > a.error_after { b } else { a }),
            (a, b) => a.or(b),
        };
        r.map_seconds += later.map_seconds;
        r.rebuild_seconds += later.rebuild_seconds;
    }
}

/// Where the remodel stage's wall time went over a run (s): the three
/// parts sum to [`Run::remodel_seconds`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct RemodelTimes {
    /// Re-triangulation, transfer, the new model — and the checks of the
    /// steps that changed nothing.
    pub remesh_seconds: f64,
    /// The Equilibrium-Preserving Map.
    pub map_seconds: f64,
    /// The new system ([`System::rebuilt_in`]).
    pub rebuild_seconds: f64,
}

/// A user's extension of a scene whose body is `B`.
pub trait Hooks<B = Tissue> {
    /// The state a remodelling is about to start from: a converged,
    /// committed state on the body's current topology — the end of a step,
    /// or an event inside one ([`Body::topology_changes_at`]), which no
    /// [`StepObserver`] sees. Called whether or not the topology then
    /// changes (a step's end the search for events already found unchanged
    /// is not tried again); [`Hooks::add_elements`] follows when it does.
    /// Default: nothing.
    fn before_remodel(&mut self, tissue: &B, state: &[f64]) {
        let _ = (tissue, state);
    }

    /// Adds the user's element sets to `model`, the model the scene just
    /// built for `tissue` at the state `state` (at the start, after an
    /// ablation, after every remodelling): the sets follow every topology
    /// change. Keep the handles `Model::add` returns to reach them later.
    fn add_elements(
        &mut self,
        tissue: &B,
        state: &[f64],
        model: &mut Model,
    ) -> Result<(), HookError> {
        let _ = (tissue, state, model);
        Ok(())
    }

    /// Sees every converged step before it is committed (its system: the
    /// model, constraints, reactions, tangent). `ControlFlow::Break` ends
    /// the run after this step (committed, not remodelled).
    fn after_step(
        &mut self,
        step: usize,
        tissue: &B,
        system: &System,
        state: &[f64],
    ) -> ControlFlow<()> {
        let _ = (step, tissue, system, state);
        ControlFlow::Continue(())
    }

    /// Whether to abandon step `step` now: asked between its Newton
    /// iterations and before each sub-step of a cut step, so that a
    /// deadline or an interrupt need not wait for a long step. `true` ends
    /// the run after step `step − 1`, its last completed one: the abandoned
    /// step leaves no row and the state goes back to its start (a cut
    /// step's committed first half stays in the elements' history; the
    /// run's outputs are of the completed steps only). A run's first step
    /// abandoned ends it with [`SceneError::Solve`] carrying
    /// [`SolveError::Cancelled`]. Default: never.
    fn cancelled(&mut self, step: usize) -> bool {
        let _ = step;
        false
    }
}

/// The [`Observer`] of a step's Newton solves: iterations unseen, its
/// [`Observer::cancelled`] the hooks' [`Hooks::cancelled`].
struct Cancel<'a>(&'a mut dyn FnMut() -> bool);

impl Observer for Cancel<'_> {
    fn iteration(&mut self, _: &Iteration) {}

    fn cancelled(&mut self) -> bool {
        (self.0)()
    }
}

/// No hooks.
impl<B> Hooks<B> for () {}

/// Hooks for every scene [`crate::run::run_scene_with_hooks`] runs: on
/// planar tissues, on surfaces and on aggregates (implement [`Hooks`] for
/// the bodies you extend; an empty `impl` leaves a body alone).
pub trait SceneHooks:
    Hooks<Tissue> + Hooks<Tissue<3>> + Hooks<crate::aggregate::Aggregate>
{
}

impl<T: Hooks<Tissue> + Hooks<Tissue<3>> + Hooks<crate::aggregate::Aggregate> + ?Sized> SceneHooks
    for T
{
}

/// Sees the steps of a run (for output while running).
pub trait StepObserver<R, B = Tissue> {
    /// A converged step, before commit and remodelling: its system (model
    /// and constraints), its state and its row (without the remodelling
    /// events yet).
    fn converged(&mut self, tissue: &B, system: &System, state: &[f64], record: &R) {
        let _ = (tissue, system, state, record);
    }

    /// The step's complete row, after the remodel stage.
    fn completed(&mut self, record: &R) {
        let _ = record;
    }

    /// Whether it wants the simulation saved after completed step `step`
    /// (a checkpoint; see [`StepObserver::checkpoint`]).
    fn checkpoint_wanted(&self, step: usize) -> bool {
        let _ = step;
        false
    }

    /// The simulation after a completed step it asked for
    /// ([`StepObserver::checkpoint_wanted`]), remodelling done: what
    /// [`run_from`] continues from, bit for bit.
    fn checkpoint(&mut self, saved: SavedSimulation<B::Saved>)
    where
        B: Body,
    {
        let _ = saved;
    }
}

/// A simulation after a completed step, as a checkpoint keeps it:
/// everything the next steps depend on, and nothing a rebuild from the
/// scene gives back (connectivity, DOF layout, factorisations).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct SavedSimulation<S> {
    /// The last step completed.
    pub step: usize,
    /// The body (topology, what the protocol changed).
    pub body: S,
    /// The state.
    pub state: Vec<f64>,
    /// The converged states of the steps before, newest first, when the
    /// load-step predictor extrapolates from them ([`System::predict_extrapolated`]).
    pub previous: Vec<Vec<f64>>,
    /// Every element's parameters and history, set by set.
    pub elements: Vec<SetState>,
    /// The linear solver's fill-reducing ordering (inherited orderings
    /// make round-off depend on the run's history).
    pub ordering: Option<OrderingState>,
    /// The orderings the Equilibrium-Preserving Map passes on.
    pub map: [Option<OrderingState>; 3],
    /// The protocol's own state ([`Protocol::save`]).
    pub protocol: Vec<f64>,
}

impl<R, B> StepObserver<R, B> for () {}

impl<R, B, F: FnMut(&B, &System, &[f64], &R) + ?Sized> StepObserver<R, B> for F {
    fn converged(&mut self, tissue: &B, system: &System, state: &[f64], record: &R) {
        self(tissue, system, state, record)
    }
}

/// A scene, as the pipeline runs it.
pub trait Protocol {
    /// One row of the scene's series.
    type Record;
    /// What it simulates.
    type Body: Body;

    /// The tissue it starts from.
    fn tissue(&mut self) -> Result<Self::Body, SceneError>;

    /// Steps in all.
    fn steps(&self) -> usize;

    /// Newton's options.
    fn newton(&self) -> &NewtonOptions;

    /// How many halvings deep a failed step may be cut (0: none).
    fn max_cuts(&self) -> u32 {
        0
    }

    /// Whether a step's Newton starts from the load-step predictor's state
    /// (see [`System::predict_extrapolated`], [`System::predict_linear`])
    /// rather than from the last equilibrium with only the grips moved.
    fn predictor(&self) -> bool {
        false
    }

    /// Remodelling after every step, if any.
    fn remodel(&self) -> Option<<Self::Body as Body>::Remodel> {
        None
    }

    /// The constraints on a tissue's DOF layout (called for every new
    /// system).
    fn constraints(&self, tissue: &Self::Body) -> Constraints;

    /// The protocol's own element sets (loads), added to every model the
    /// pipeline builds, after the user's.
    fn add_elements(
        &mut self,
        tissue: &Self::Body,
        state: &[f64],
        model: &mut Model,
    ) -> Result<(), SceneError> {
        let _ = (tissue, state, model);
        Ok(())
    }

    /// Events at the start of step `step`: edit the simulation in place,
    /// or hand back a tissue to replace it with.
    fn begin(
        &mut self,
        step: usize,
        sim: &mut Simulation<Self::Body>,
    ) -> Result<Option<Replacement<Self::Body>>, SceneError> {
        let _ = (step, sim);
        Ok(None)
    }

    /// The load parameter at the start and at the end of step `step` (the
    /// span the cutting halves).
    fn span(&self, step: usize) -> (f64, f64) {
        ((step - 1) as f64, step as f64)
    }

    /// Puts the loading at the load parameter `at` (within
    /// [`Protocol::span`] of `step`) into the simulation: grip positions in
    /// the state, forces in the protocol's sets.
    fn load(&mut self, step: usize, at: f64, sim: &mut Simulation<Self::Body>);

    /// What a checkpoint keeps of the protocol's own state (what its
    /// steps change beyond the tissue: a reference measured at ablation,
    /// a load level); restored after [`Protocol::tissue`] on a restart.
    fn save(&self) -> Vec<f64> {
        Vec::new()
    }

    /// Puts back what [`Protocol::save`] wrote.
    fn restore(&mut self, saved: &[f64]) -> Result<(), SceneError> {
        match saved {
            [] => Ok(()),
            _ => Err(SceneError::Checkpoint(format!(
                "the saved protocol has {} numbers, this protocol none",
                saved.len()
            ))),
        }
    }

    /// The row of a converged step.
    fn record(
        &mut self,
        step: usize,
        sim: &Simulation<Self::Body>,
        solved: &Solved,
    ) -> Self::Record;

    /// Adds the remodel stage's events to the row.
    fn remodelled(&self, record: &mut Self::Record, remodelling: &Remodelling) {
        let _ = (record, remodelling);
    }
}

/// A finished run.
pub struct Run<R, B = Tissue> {
    /// The final tissue.
    pub tissue: B,
    /// Its system.
    pub system: System,
    /// The final state.
    pub state: Vec<f64>,
    /// One row per step.
    pub steps: Vec<R>,
    /// Wall time of the run (s).
    pub seconds: f64,
    /// Of which load and solve: the predictor, Newton, the cut sub-steps
    /// (s).
    pub solve_seconds: f64,
    /// Of which remodelling: re-triangulation, transfer, map, rebuild (s).
    pub remodel_seconds: f64,
    /// `remodel_seconds` by part.
    pub remodel_times: RemodelTimes,
    /// The steps whose remodelling changed the topology (a check that
    /// found nothing to change costs time but is not counted).
    pub remodelled_steps: usize,
}

/// Adds the hooks' and the protocol's sets to `model` and builds the
/// system (inheriting `previous`'s ordering when given).
fn install<P: Protocol + ?Sized, H: Hooks<P::Body> + ?Sized>(
    protocol: &mut P,
    hooks: &mut H,
    tissue: &P::Body,
    state: &[f64],
    mut model: Model,
    previous: Option<&System>,
) -> Result<System, SceneError> {
    hooks
        .add_elements(tissue, state, &mut model)
        .map_err(SceneError::Hook)?;
    protocol.add_elements(tissue, state, &mut model)?;
    let constraints = protocol.constraints(tissue);
    Ok(match previous {
        Some(p) => System::rebuilt(model, constraints, p)?,
        None => System::new(model, constraints)?,
    })
}

/// Everything a run does before its first step: the protocol's tissue, its
/// model with the hooks' and the protocol's sets, the system (pattern,
/// ordering, symbolic analysis). What [`run`] starts from, and what a dry
/// run ([`crate::run::dry_run`]) checks.
pub fn prepare<P, H>(protocol: &mut P, hooks: &mut H) -> Result<Simulation<P::Body>, SceneError>
where
    P: Protocol + ?Sized,
    H: Hooks<P::Body> + ?Sized,
{
    let mut tissue = protocol.tissue()?;
    let state = tissue.initial_state();
    let model = tissue.build_model_at(&state)?;
    let system = install(protocol, hooks, &tissue, &state, model, None)?;
    Ok(Simulation {
        tissue,
        system,
        state,
        previous: Vec::new(),
        mapper: EquilibriumMap::new(),
    })
}

/// Runs `protocol` with the user's `hooks`, `observer` seeing every step.
pub fn run<P, H, O>(
    protocol: &mut P,
    hooks: &mut H,
    observer: &mut O,
) -> Result<Run<P::Record, P::Body>, SceneError>
where
    P: Protocol + ?Sized,
    H: Hooks<P::Body> + ?Sized,
    O: StepObserver<P::Record, P::Body> + ?Sized,
{
    run_from(protocol, hooks, observer, None)
}

/// [`run`], continuing from `saved` (a checkpoint of a run of the same
/// protocol) when given: the steps after `saved.step`, bit for bit those
/// the run would have done. [`Run::steps`] holds the rows of those steps
/// only.
pub fn run_from<P, H, O>(
    protocol: &mut P,
    hooks: &mut H,
    observer: &mut O,
    saved: Option<SavedSimulation<<P::Body as Body>::Saved>>,
) -> Result<Run<P::Record, P::Body>, SceneError>
where
    P: Protocol + ?Sized,
    H: Hooks<P::Body> + ?Sized,
    O: StepObserver<P::Record, P::Body> + ?Sized,
{
    let started = Instant::now();
    let (mut solve_seconds, mut remodel_seconds, mut remodelled_steps) = (0.0, 0.0, 0);
    let mut times = RemodelTimes::default();
    let mut sim = prepare(protocol, hooks)?;
    let steps = protocol.steps();
    let first = match saved {
        Some(saved) => {
            let step = saved.step;
            // a checkpoint of the last step: no step to run, the run's
            // end (its outputs) from it
            if step > steps {
                return Err(SceneError::Checkpoint(format!(
                    "the checkpoint is of step {step}, the scene has {steps} steps: it is of a longer run"
                )));
            }
            sim = restore(protocol, hooks, &sim.tissue, saved)?;
            step + 1
        }
        None => 1,
    };
    let mut rows = Vec::with_capacity(steps.min(1 << 16));
    for step in first..=steps {
        // 1. begin
        if let Some(r) = protocol.begin(step, &mut sim)? {
            sim.system = install(protocol, hooks, &r.tissue, &r.state, r.model, None)?;
            (sim.tissue, sim.state, sim.previous) = (r.tissue, r.state, Vec::new());
        }
        // 2. load and solve
        let dt = sim.tissue.time_step();
        let t = Instant::now();
        // the step's start: what an abandoned step goes back to
        let start = sim.state.clone();
        let mut asked = || hooks.cancelled(step);
        let mut solved = match solve_step(protocol, &mut sim, step, dt, &mut Cancel(&mut asked)) {
            Ok(solved) => solved,
            // abandoned: the run ends after the step before (its first
            // step abandoned: an error, a run needs a step)
            Err(SolveError::Cancelled { .. }) if !rows.is_empty() => {
                sim.state = start;
                solve_seconds += t.elapsed().as_secs_f64();
                break;
            }
            Err(source) => return Err(SceneError::Solve { step, source }),
        };
        solve_seconds += t.elapsed().as_secs_f64();
        // the topology events inside the step
        let mut remodelled: Option<Remodelling> = None;
        let (mut settled, mut split) = (false, false);
        if let Some(remodel) = protocol.remodel().filter(|_| solved.cuts == 0) {
            let events = events::remodel_inside_step(
                protocol,
                hooks,
                &mut sim,
                &remodel,
                step,
                dt,
                &start,
                &mut solved,
            )?;
            solve_seconds += events.solve_seconds;
            remodel_seconds += events.remodel_seconds;
            (settled, split) = (events.settled, events.split);
            for r in events.remodellings {
                times.map_seconds += r.map_seconds;
                times.rebuild_seconds += r.rebuild_seconds;
                Remodelling::absorb(&mut remodelled, r);
            }
        }
        // 3. record
        let mut record = protocol.record(step, &sim, &solved);
        observer.converged(&sim.tissue, &sim.system, &sim.state, &record);
        if let Some(what) = sim
            .tissue
            .inadmissible(&sim.state, protocol.remodel().is_some())
        {
            return Err(SceneError::Inverted { step, what });
        }
        let flow = hooks.after_step(step, &sim.tissue, &sim.system, &sim.state);
        // 4. commit
        sim.system.commit(&sim.state);
        if solved.cuts > 0 || split {
            // the last sub-step ran (and was committed) with a fraction of
            // Δt (a cut, or the rest after an event: every remodelling so
            // far was at one); the next step has the full one
            sim.system.set_time_step(dt);
        }
        if flow.is_break() {
            if let Some(r) = &remodelled {
                protocol.remodelled(&mut record, r);
            }
            observer.completed(&record);
            rows.push(record);
            break;
        }
        // 5. remodel (unless the events' check found the end unchanged)
        if let Some(remodel) = protocol.remodel().filter(|_| !settled) {
            let t = Instant::now();
            if let Some(r) = remodel_stage(protocol, hooks, &mut sim, &remodel, step)? {
                times.map_seconds += r.map_seconds;
                times.rebuild_seconds += r.rebuild_seconds;
                Remodelling::absorb(&mut remodelled, r);
            }
            remodel_seconds += t.elapsed().as_secs_f64();
        }
        if let Some(r) = &remodelled {
            protocol.remodelled(&mut record, r);
            remodelled_steps += 1;
        }
        observer.completed(&record);
        rows.push(record);
        if observer.checkpoint_wanted(step) {
            observer.checkpoint(save(protocol, &sim, step)?);
        }
    }
    Ok(Run {
        tissue: sim.tissue,
        system: sim.system,
        state: sim.state,
        steps: rows,
        seconds: started.elapsed().as_secs_f64(),
        solve_seconds,
        remodel_seconds,
        remodel_times: RemodelTimes {
            remesh_seconds: (remodel_seconds - times.map_seconds - times.rebuild_seconds).max(0.0),
            ..times
        },
        remodelled_steps,
    })
}

/// The simulation after completed step `step`, as a checkpoint keeps it.
fn save<P: Protocol + ?Sized>(
    protocol: &P,
    sim: &Simulation<P::Body>,
    step: usize,
) -> Result<SavedSimulation<<P::Body as Body>::Saved>, SceneError> {
    Ok(SavedSimulation {
        step,
        body: sim.tissue.save()?,
        state: sim.state.clone(),
        previous: sim.previous.clone(),
        elements: sim.system.model().save_state(),
        ordering: sim.system.ordering_state(),
        map: sim.mapper.orderings().clone(),
        protocol: protocol.save(),
    })
}

/// The simulation `saved` was saved from, `initial` being the body the
/// protocol builds at its start: the protocol's state put back, the body
/// restored, its model built with the hooks' and protocol's sets, every
/// element's state and the solvers' orderings put back.
fn restore<P: Protocol + ?Sized, H: Hooks<P::Body> + ?Sized>(
    protocol: &mut P,
    hooks: &mut H,
    initial: &P::Body,
    saved: SavedSimulation<<P::Body as Body>::Saved>,
) -> Result<Simulation<P::Body>, SceneError> {
    let mismatch = |what: String| SceneError::Checkpoint(what);
    protocol.restore(&saved.protocol)?;
    let mut tissue = initial.restored(saved.body)?;
    let state = saved.state;
    if state.len() != tissue.initial_state().len() {
        return Err(mismatch(format!(
            "the saved state has {} DOFs, the restored body {}",
            state.len(),
            tissue.initial_state().len()
        )));
    }
    if let Some(previous) = saved.previous.iter().find(|p| p.len() != state.len()) {
        return Err(mismatch(format!(
            "the saved previous state has {} DOFs, the state {}",
            previous.len(),
            state.len()
        )));
    }
    let model = tissue.build_model_at(&state)?;
    let mut system = install(protocol, hooks, &tissue, &state, model, None)?;
    system
        .restore_elements(&saved.elements)
        .map_err(|e| mismatch(e.to_string()))?;
    if let Some(ordering) = &saved.ordering {
        system.restore_ordering(ordering)?;
    }
    Ok(Simulation {
        tissue,
        system,
        state,
        previous: saved.previous,
        mapper: EquilibriumMap::with_orderings(saved.map),
    })
}
