//! What the simulator asks of a scene kind, in one trait: each kind
//! (a stretch, wound healing, an extension, an aggregate) answers in its
//! own module, so that the command line, the estimates, the dry run,
//! `resume` and `export-tangent` ask the kind instead of matching on every
//! kind.
//!
//! The trait is object-safe: [`super::Scene::kind`] hands any scene's kind
//! out as `&dyn SceneKind`. It holds the questions the scenes layer can
//! answer; what needs the layers above (the scene file's tables, a run
//! folder's outputs) is asked of [`super::Scene`] by those layers.

use crate::pipeline::{self, Protocol, Remodel, SceneError, SceneHooks};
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
pub trait SceneKind: std::fmt::Debug {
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
