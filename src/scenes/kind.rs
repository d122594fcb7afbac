//! What the simulator asks of a scene kind, in one trait: each kind
//! (a stretch, wound healing, an extension, an aggregate) answers in its
//! own module, so that the command line, the estimates, the dry run,
//! `resume` and `export-tangent` ask the kind instead of matching on every
//! kind.
//!
//! The trait is object-safe: [`super::Scene::kind`] hands any scene's kind
//! out as `&dyn SceneKind`. What needs the layers above is asked through
//! interfaces those layers implement: a scene file is written through a
//! [`TemplateWriter`] and read through a [`TableReader`], a run folder is
//! filled through a [`super::RunFolder`] (a kind names its runner there).
//!
//! A kind outside the library (docs/CONTRIBUTING.md, `examples/ring.rs`)
//! is a [`super::Scene::Custom`]: it registers a [`KindEntry`] once
//! ([`register`]) — its scene-file table and keys, its built-in scenes —
//! and the scene file, `template`, `keys` and `run` find it there.

use crate::output::Frame;
use crate::pipeline::{self, Body, Hooks, Protocol, Remodel, SceneError, SceneHooks, StepObserver};
use crate::remodel::RestPolicy;
use crate::solver::NewtonOptions;
use crate::system::System;
use crate::tissue::TissueSpec;
use crate::tissue::points::Centres;

/// Bytes per node a run of a tissue in the plane or on a surface needs at
/// most, from docs/BENCHMARKS.md §6 and §9 (the peak of a solve over the
/// nodes, with a margin of 1.5; 10⁵ cells: 1.0 GB).
pub const BYTES_PER_TISSUE_NODE: f64 = 15e3;

/// Bytes per node a run of a 3D aggregate needs at most (10⁵ nodes: 7.7 GB;
/// its factor grows faster than its nodes, so large aggregates are
/// estimated by their factor too).
pub const BYTES_PER_AGGREGATE_NODE: f64 = 120e3;

/// A scene built up to its first step, with nothing solved: what a dry run
/// measures.
pub struct Prepared {
    /// Its nodes (cells).
    pub nodes: usize,
    /// Its system (pattern, ordering, symbolic analysis done).
    pub system: System,
    /// The initial state.
    pub state: Vec<f64>,
    /// The most Newton iterations a step may take: the iteration limit
    /// times the solves of a step cut to the deepest level
    /// (`2^(max_cuts + 1) − 1`).
    pub step_iterations: f64,
}

/// What the simulator needs to know of a kind of scene.
pub trait SceneKind: std::fmt::Debug + Send + Sync {
    /// The scene-file table that makes a scene of this kind (`loading`:
    /// a stretch; `wound`; `force`: an extension or an aggregate).
    fn table(&self) -> &'static str;

    /// Checks the scene's parameters (the checks its protocol makes before
    /// it builds anything).
    fn validate(&self) -> Result<(), SceneError>;

    /// Steps the scene runs.
    fn steps(&self) -> usize;

    /// What the scene does, in the words `monolayer validate` prints after
    /// the steps ("stretch 0.3 (0 held)").
    fn describe(&self) -> String;

    /// Whether the scene remodels its topology.
    fn remodels(&self) -> bool;

    /// Its nodes, from its parameters alone (no allocation).
    fn nodes(&self) -> usize;

    /// The bytes per node a run needs at most (the memory estimate).
    fn bytes_per_node(&self) -> f64 {
        BYTES_PER_TISSUE_NODE
    }

    /// The scene built up to its first step (a dry run): its body, model
    /// and system, with the errors of a run.
    fn prepare(&self) -> Result<Prepared, SceneError>;

    /// Runs the scene with the user's `hooks` and no observer (what
    /// `monolayer export-tangent` needs: its hook writes the step it
    /// wants).
    fn run_with_hooks(&self, hooks: &mut dyn SceneHooks) -> Result<(), SceneError>;

    /// The steps of the scene's last phase, the ones `resume --extend`
    /// adds to (a stretch's hold, a wound's healing; `None`: a scene
    /// without one).
    fn last_phase(&mut self) -> Option<&mut usize> {
        None
    }

    /// Writes the scene's tables into its scene file (what `monolayer
    /// template` prints; parsed back it gives the scene): its geometry,
    /// tissue, its own table and the shared ones. An error names a
    /// parameter the format does not have.
    fn write_template(&self, w: &mut dyn TemplateWriter) -> Result<(), String>;

    /// Why a run of the scene cannot write checkpoints (`None`: it can).
    fn no_checkpoints(&self) -> Option<&'static str> {
        None
    }

    /// The scene key whose value drives the loading, with its value
    /// (`loading.stretch (= 0.3)`): what the error of a tissue emptied by
    /// its loading names.
    fn load_key(&self) -> String;

    /// The phases of the scene as its step-count keys, `(table, key,
    /// steps)`: what keeps its duration in time when `tissue.dt` is
    /// overridden (none: a scene whose laws have no time).
    fn phases(&self) -> Vec<(&'static str, &'static str, usize)> {
        Vec::new()
    }

    /// The time step of the scene's laws (`None`: its laws have no time).
    fn time_step(&self) -> Option<f64> {
        None
    }

    /// The tissue's parameters, for a scene with a `[tissue]` of
    /// networks (the memory estimate counts their branches).
    fn tissue_spec(&self) -> Option<&TissueSpec> {
        None
    }

    /// Runs the scene into a run folder: the kind names its runner, `folder`
    /// runs it ([`super::RunFolder::rows`] for a kind of its own).
    fn run_in(&self, folder: &mut dyn super::RunFolder);
}

/// One step of a kind outside the library as a row of `series.csv`: its
/// values, in the order of the columns the kind names
/// ([`super::RunFolder::rows`]), all finite.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Row {
    /// Step, 1-based.
    pub step: usize,
    /// The frame's time (or load parameter).
    pub time: f64,
    /// Newton iterations of the step.
    pub iterations: usize,
    /// Numeric factorisations Newton attempted in the step.
    pub factorizations: usize,
    /// The values of the kind's columns.
    pub values: Vec<f64>,
}

/// What a kind of its own gives [`super::RunFolder::rows`]: its run, with
/// the hooks and the observer the folder passes ([`run_rows`]).
pub type RunRows<'a> =
    dyn FnMut(&mut dyn SceneHooks, &mut dyn RowObserver) -> Result<Rows, SceneError> + 'a;

/// A finished run of a kind of its own ([`run_rows`]): its rows and where
/// its wall time went.
#[derive(Clone, Debug)]
pub struct Rows {
    /// One row per step.
    pub rows: Vec<Row>,
    /// Loading and solving (s).
    pub solve_seconds: f64,
    /// Remodelling (s).
    pub remodel_seconds: f64,
    /// The remodelling by part.
    pub remodel_times: pipeline::RemodelTimes,
    /// The steps whose remodelling changed the topology.
    pub remodelled_steps: usize,
}

/// What a run folder does with the rows of a kind outside the library
/// (the recorder of `crate::run`): a frame and the progress after every
/// converged step, a line of `series.csv` after its remodelling.
pub trait RowObserver {
    /// A converged step: its frame, system, state and row.
    fn converged(&mut self, frame: Frame, system: &System, state: &[f64], row: &Row);
    /// The step's complete row.
    fn completed(&mut self, row: &Row);
}

/// Runs `protocol` with the user's `hooks`, showing `observer` every step
/// as the [`Row`] `row` makes of its record: what a kind of its own calls
/// in [`super::RunFolder::rows`]. Returns the rows and the run's times.
pub fn run_rows<P>(
    mut protocol: P,
    hooks: &mut dyn SceneHooks,
    observer: &mut dyn RowObserver,
    row: impl Fn(&P::Record) -> Row,
) -> Result<Rows, SceneError>
where
    P: Protocol,
    for<'h> dyn SceneHooks + 'h: Hooks<P::Body>,
{
    struct Observed<'a, F> {
        observer: &'a mut dyn RowObserver,
        row: F,
        rows: Vec<Row>,
    }
    impl<R, B: Body, F: Fn(&R) -> Row> StepObserver<R, B> for Observed<'_, F> {
        fn converged(&mut self, body: &B, system: &System, state: &[f64], record: &R) {
            let row = (self.row)(record);
            let frame = body.frame(system.model(), state, row.time);
            self.observer.converged(frame, system, state, &row);
        }
        fn completed(&mut self, record: &R) {
            let row = (self.row)(record);
            self.observer.completed(&row);
            self.rows.push(row);
        }
    }
    let mut rows = Observed {
        observer,
        row,
        rows: Vec::new(),
    };
    let run = pipeline::run(&mut protocol, hooks, &mut rows)?;
    Ok(Rows {
        rows: rows.rows,
        solve_seconds: run.solve_seconds,
        remodel_seconds: run.remodel_seconds,
        remodel_times: run.remodel_times,
        remodelled_steps: run.remodelled_steps,
    })
}

/// One key of a kind's own scene-file table, documented as
/// `monolayer keys` prints it and `monolayer template` comments it.
#[derive(Clone, Copy, Debug)]
pub struct KeyDoc {
    /// Its name in the table.
    pub name: &'static str,
    /// TOML type: `integer`, `float`, `string`, `bool`.
    pub kind: &'static str,
    /// The values accepted.
    pub range: &'static str,
    /// Its value when absent (`None`: required).
    pub default: Option<fn() -> String>,
    /// Its unit (`E/ℓ`; empty for a dimensionless value).
    pub unit: &'static str,
    /// What it means.
    pub meaning: &'static str,
}

/// Why a kind's table could not be read: the scene file's error (naming
/// the file, the key and its line), carried through the kind.
#[derive(Debug)]
pub struct ReadError(pub Box<dyn std::error::Error + Send + Sync>);

/// The values of a kind's own table in a scene file, as the scene file
/// reads them (`crate::scene_file`): every error names the key and its
/// line; a key the kind does not read is refused after it.
pub trait TableReader {
    /// The float `key`, finite and `ok` (`expected` says what is), or
    /// `default` when absent (`None`: required).
    fn float(
        &mut self,
        key: &str,
        default: Option<f64>,
        ok: &dyn Fn(f64) -> bool,
        expected: &str,
    ) -> Result<f64, ReadError>;
    /// The integer `key`, at least `min`, or `default` when absent
    /// (`None`: required).
    fn count(&mut self, key: &str, default: Option<usize>, min: usize) -> Result<usize, ReadError>;
}

/// A scene kind outside the library, registered once ([`register`]): the
/// scene file's table that makes it, its keys, and its built-in scenes.
pub trait KindEntry: Sync {
    /// The table that makes a scene of the kind (`ring`).
    fn table(&self) -> &'static str;
    /// What a scene of the kind is, for `monolayer keys`.
    fn what(&self) -> &'static str;
    /// The keys of its table.
    fn keys(&self) -> &'static [KeyDoc];
    /// Reads a scene of the kind from its table.
    fn read(&self, table: &mut dyn TableReader) -> Result<super::Custom, ReadError>;
    /// Its built-in scenes: name and what it is (`monolayer scenes`).
    fn scenes(&self) -> &'static [(&'static str, &'static str)];
    /// The built-in scene `name` (one of [`KindEntry::scenes`]).
    fn scene(&self, name: &str) -> Option<super::Custom>;
}

static KINDS: std::sync::RwLock<Vec<&'static dyn KindEntry>> = std::sync::RwLock::new(Vec::new());

/// Registers `entry` for this process: its table is read from scene
/// files, its keys are in `monolayer keys`, its scenes are built-in names.
/// An error when its table is one of the built-in kinds' or already
/// registered.
pub fn register(entry: &'static dyn KindEntry) -> Result<(), String> {
    let table = entry.table();
    if [
        "geometry", "tissue", "loading", "wound", "force", "remodel", "newton",
    ]
    .contains(&table)
    {
        return Err(format!("[{table}] is a table of the built-in scene files"));
    }
    let mut kinds = KINDS.write().map_err(|_| "the registry is poisoned")?;
    if kinds.iter().any(|k| k.table() == table) {
        return Err(format!(
            "a kind with the table [{table}] is registered already"
        ));
    }
    kinds.push(entry);
    Ok(())
}

/// The kinds registered in this process ([`register`]).
pub fn registered() -> Vec<&'static dyn KindEntry> {
    KINDS.read().map(|k| k.clone()).unwrap_or_default()
}

/// [`SceneKind::prepare`] of a scene run by `protocol`, whose body has
/// `nodes` nodes.
pub fn prepared<P: Protocol>(
    mut protocol: P,
    nodes: impl FnOnce(&P::Body) -> usize,
) -> Result<Prepared, SceneError> {
    let sim = pipeline::prepare(&mut protocol, &mut ())?;
    // the most Newton iterations a step may take: every (sub-)step of a
    // cut to the deepest level failing but the last
    let solves = 2f64.powi(protocol.max_cuts() as i32 + 1) - 1.0;
    Ok(Prepared {
        nodes: nodes(&sim.tissue),
        system: sim.system,
        state: sim.state,
        step_iterations: protocol.newton().max_iterations as f64 * solves,
    })
}

/// What a kind writes its scene file with ([`SceneKind::write_template`]):
/// the scene file's writer ([`crate::scene_file::template`]), which
/// comments every key it writes with its meaning, unit and range, and
/// writes the tables the kinds share.
pub trait TemplateWriter {
    /// Starts table `[table]`.
    fn table(&mut self, table: &str);
    /// `key = x` (the shortest text that reads back as `x`).
    fn float(&mut self, key: &str, x: f64);
    /// `key = n`.
    fn int(&mut self, key: &str, n: usize);
    /// `key = b`.
    fn bool(&mut self, key: &str, b: bool);
    /// `key = "s"`.
    fn string(&mut self, key: &str, s: &str);
    /// `key = value`, `value` a TOML literal (an array: `[1, 2]`,
    /// `[[0.0, 1.5], [2.0, 3.0]]`; floats as `{:?}` writes them, to read
    /// back bit for bit).
    fn literal(&mut self, key: &str, value: &str);
    /// The `[geometry]` keys of the cell centres: a file's path, or the
    /// grid's size (`grid_y`: `Some(None)` written commented as `grid`,
    /// `None` not written), lattice and perturbation.
    fn centres(
        &mut self,
        centres: &Centres,
        grid: usize,
        grid_y: Option<Option<usize>>,
        amplitude: f64,
        seed: u64,
    ) -> Result<(), String>;
    /// `[tissue]` and its networks' branches.
    fn tissue(&mut self, spec: &TissueSpec) -> Result<(), String>;
    /// The `[tissue]` of a cell-centred scene: one elastic nodal branch
    /// of stiffness `k`.
    fn cell_centred(&mut self, k: f64);
    /// `[remodel]` (a comment when `None`: a fixed topology).
    fn remodel(&mut self, remodel: Option<&Remodel>);
    /// The `policy` key of `[remodel]`.
    fn rest_policy(&mut self, policy: &RestPolicy);
    /// `[newton]`.
    fn newton(&mut self, newton: &NewtonOptions);
}
