//! What a run is estimated to need before it starts — memory, disk, time —
//! and the dry run that checks a scene without solving a step.

use super::{RunError, RunOptions};
use crate::pipeline::SceneError;
use crate::scenes::Scene;
use crate::system::System;
use std::path::Path;
use std::time::Instant;

/// What a dry run found: the sizes a run would work on.
#[derive(Clone, Debug, PartialEq)]
pub struct DryRun {
    /// Steps.
    pub steps: usize,
    /// Nodes (cells).
    pub nodes: usize,
    /// Unknowns (free DOFs).
    pub unknowns: usize,
    /// Stored entries of the tangent (lower triangle).
    pub tangent_nnz: usize,
    /// Stored entries of its Cholesky factor (from the symbolic analysis).
    pub factor_nnz: usize,
    /// The memory the run is estimated to need (bytes).
    pub memory: f64,
    /// The disk space its outputs are estimated to take (bytes).
    pub disk: f64,
    /// The most Newton iterations a step may take: the iteration limit
    /// times the solves of a step cut to the deepest level
    /// (`2^(max_cuts + 1) − 1`).
    pub step_iterations: f64,
    /// One Newton iteration at the initial state, timed on this machine
    /// (assembly, factorisation, solve; s).
    pub iteration_seconds: f64,
    /// The run's estimated wall time (s): its Newton iterations, its
    /// remodelling, its frames and pictures.
    pub seconds: f64,
}

/// The nodes of `scene`, from its parameters alone (no allocation).
fn scene_nodes(scene: &Scene) -> usize {
    scene.kind().nodes()
}

/// The memory `scene` is estimated to need (bytes), from its size: its
/// kind's bytes per node, and [`BRANCH_BYTES_PER_NODE`] per node for each
/// branch of a network beyond its first (each is an element per bar).
pub fn memory_estimate(scene: &Scene) -> f64 {
    let per_node = scene.kind().bytes_per_node();
    let branches = extra_branches(scene) as f64 * BRANCH_BYTES_PER_NODE;
    scene_nodes(scene) as f64 * (per_node + branches)
}

/// Bytes per node of each `[[tissue.nodal]]` or `[[tissue.vertex]]`
/// branch beyond its network's first: a bar element per bar (≈ 2.7 bars a
/// node in a network) with its state, its tangent's scatter map and its
/// assembly buffers, ≈ 270 bytes a bar — measured on S5 (121 nodes, 320
/// nodal bars) with 2 000 and 8 000 extra nodal branches: 84 and 86 kB a
/// branch, 0.18 and 0.70 GB in all (issue 39: 29 933 branches were
/// estimated at 0.00 GB and took 2.56 GB).
pub const BRANCH_BYTES_PER_NODE: f64 = 750.0;

/// The branches of `scene`'s networks beyond each network's first.
fn extra_branches(scene: &Scene) -> usize {
    let Some(spec) = scene.kind().tissue_spec() else {
        return 0;
    };
    [&spec.nodal, &spec.vertex]
        .iter()
        .map(|n| n.branches.len().saturating_sub(1))
        .sum()
}

/// The memory available to a run (bytes): `MemAvailable` of
/// `/proc/meminfo`, or `None` where there is none.
pub fn memory_available() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// Bytes a run writes per node and step: a frame's pieces, ~0.8 kB per
/// node measured on S5 and S7 (81 cells: 89 and 94 kB a frame), with a
/// margin.
const FRAME_BYTES_PER_NODE: f64 = 1e3;
/// Bytes of a run's other files (pictures, series, summary), at most.
const OTHER_BYTES: f64 = 10e6;

/// The disk space the outputs of `scene` are estimated to take (bytes),
/// a ParaView frame written every `frames_every` steps
/// ([`RunOptions::frames_every`]).
pub fn disk_estimate(scene: &Scene, frames_every: usize) -> f64 {
    frames_written(scene.steps(), frames_every) as f64
        * scene_nodes(scene) as f64
        * FRAME_BYTES_PER_NODE
        + OTHER_BYTES
}

/// The pictures a run draws of its tissue at most (their steps always have
/// a frame).
const PICTURED_STEPS: usize = 3;

/// The frames a run of `steps` steps writes at most, one every
/// `frames_every` steps: those, the last step's and the pictured steps'.
fn frames_written(steps: usize, frames_every: usize) -> usize {
    let every = frames_every.max(1);
    if every == 1 {
        steps
    } else {
        (steps / every + 1 + PICTURED_STEPS).min(steps)
    }
}

/// The space free to this user on the file system of `path` (its nearest
/// existing ancestor, for a folder still to be made), or `None` where it
/// cannot be found.
pub fn disk_available(path: &Path) -> Option<f64> {
    let absolute = std::path::absolute(path).ok()?;
    let existing = absolute.ancestors().find(|p| p.exists())?;
    let stat = rustix::fs::statvfs(existing).ok()?;
    Some(stat.f_bavail as f64 * stat.f_frsize as f64)
}

/// Refuses a run into `out` whose outputs, a frame every
/// `options.frames_every` steps (≥ 1), are estimated not to fit the space
/// free there (`options.max_disk` instead, if given), before step 1.
pub(super) fn check_disk(scene: &Scene, out: &Path, options: &RunOptions) -> Result<f64, RunError> {
    let every = frames_interval(options.frames_every)?;
    let estimate = disk_estimate(scene, every);
    match options.max_disk.or_else(|| disk_available(out)) {
        Some(available) if estimate > available => Err(RunError::DiskFull {
            path: out.to_path_buf(),
            estimate,
            available,
            frames: frames_written(scene.steps(), every),
            nodes: scene_nodes(scene),
        }),
        _ => Ok(estimate),
    }
}

/// The interval of [`RunOptions::frames_every`] (1: every step), refused
/// if 0.
fn frames_interval(frames_every: Option<usize>) -> Result<usize, RunError> {
    match frames_every {
        Some(0) => Err(RunError::BadOption(
            "--frames-every: the interval must be ≥ 1 step".into(),
        )),
        every => Ok(every.unwrap_or(1)),
    }
}

/// Refuses a scene estimated to need more memory than `limit` (default:
/// what the machine has available), before anything is allocated.
pub(super) fn check_memory(scene: &Scene, limit: Option<f64>) -> Result<f64, RunError> {
    let estimate = memory_estimate(scene);
    match limit.or_else(memory_available) {
        Some(available) if estimate > available => Err(RunError::TooLarge {
            estimate,
            available,
            nodes: scene_nodes(scene),
        }),
        _ => Ok(estimate),
    }
}

/// A dry run of `scene`: every check a run makes before its first step —
/// its parameters, the memory it needs against what is available (or
/// `max_memory` bytes), the tissue built and filtered (an empty one is an
/// error), its model and the system (pattern, ordering, symbolic
/// analysis) — with the same errors as [`run_scene`], and no step solved.
/// The disk estimate counts the frames of a run with
/// [`RunOptions::frames_every`] = `frames_every`.
pub fn dry_run(
    scene: &Scene,
    max_memory: Option<f64>,
    frames_every: Option<usize>,
) -> Result<DryRun, RunError> {
    let memory = check_memory(scene, max_memory)?;
    let every = frames_interval(frames_every)?;
    let prepared = scene.kind().prepare()?;
    if prepared.system.model().n_elements() == 0 {
        // what the run says before its first step
        let what = super::stop::empty_at_start(&scene.kind().load_key());
        return Err(RunError::Emptied { step: 0, what });
    }
    let iteration = iteration_seconds(&prepared.system, &prepared.state)?;
    let (nodes, system) = (prepared.nodes, prepared.system);
    let step_iterations = prepared.step_iterations;
    let stats = system.linear().stats();
    Ok(DryRun {
        steps: scene.steps(),
        nodes,
        unknowns: stats.n,
        tangent_nnz: stats.nnz,
        factor_nnz: stats.factor_nnz,
        memory,
        disk: disk_estimate(scene, every),
        step_iterations,
        iteration_seconds: iteration,
        seconds: time_estimate(scene, nodes, every, iteration),
    })
}

/// Newton iterations a step of the built-in scenes takes on average
/// (docs/BENCHMARKS.md: S5 2, S7 remodelled 6.7, S7-large 4.9; more with
/// remodelling storms or cut steps) — the dry run's time estimate assumes
/// this many.
pub const TYPICAL_STEP_ITERATIONS: f64 = 4.0;

/// What remodelling adds to a step, in Newton iterations of the system
/// timed at the initial state: the remodel stage (re-triangulation, map,
/// new system) and the extra iterations of the steps after a topology
/// change — S7 remodelled: 0.26 s of remodelling and 2.7 iterations a step
/// more than [`TYPICAL_STEP_ITERATIONS`] over 102 steps, at the dry run's
/// ≈ 0.3 ms an iteration, ≈ 12 (issue 38 measures the remodel stage alone
/// at 6.6× an iteration on S5 at 10⁵ cells).
pub const REMODEL_ITERATIONS: f64 = 10.0;

/// The wall time of writing a frame, per node (s): building it, its
/// pieces formatted and written — S5 (121 nodes) and S7-large (≈ 400
/// nodes) measured 4.5 and 7.5 ms a frame on the reference machine,
/// pictures included.
pub const FRAME_SECONDS_PER_NODE: f64 = 20e-6;

/// The pictures and summary a run draws at its end (s): ≈ 0.1 s on the
/// reference machine for the built-in scenes.
pub const PICTURE_SECONDS: f64 = 0.1;

/// A run's estimated wall time (s): its steps' Newton iterations
/// ([`TYPICAL_STEP_ITERATIONS`], plus [`REMODEL_ITERATIONS`] when it
/// remodels) at `iteration` s each, its frames (one every `every` steps,
/// [`FRAME_SECONDS_PER_NODE`]) and its pictures ([`PICTURE_SECONDS`]).
/// Within 2× of the measured run for S5, S7 and S7-large on the
/// reference machine (issue 39: measured/estimated 0.83, 1.45, 1.2).
fn time_estimate(scene: &Scene, nodes: usize, every: usize, iteration: f64) -> f64 {
    let steps = scene.steps() as f64;
    let remodel = if scene.kind().remodels() {
        REMODEL_ITERATIONS
    } else {
        0.0
    };
    let frames = frames_written(scene.steps(), every) as f64;
    steps * (TYPICAL_STEP_ITERATIONS + remodel) * iteration
        + frames * nodes as f64 * FRAME_SECONDS_PER_NODE
        + PICTURE_SECONDS
}

/// The wall time of one Newton iteration of `system` at `u`, measured:
/// the tangent assembled, factorised (shifted if not positive definite)
/// and solved — what a run repeats at every iteration; the fastest of
/// three (the first pays for cold caches).
fn iteration_seconds(system: &System, u: &[f64]) -> Result<f64, RunError> {
    use crate::solver::LinearSolver;
    let assembler = system.assembler();
    let mut linear =
        crate::solver::SparseCholesky::with_ordering_of(assembler.pattern(), system.linear())
            .map_err(|e| {
                RunError::Scene(SceneError::Setup(crate::system::SetupError::Symbolic(e)))
            })?;
    let mut g = vec![0.0; u.len()];
    let mut values = vec![0.0; assembler.nnz()];
    let mut b = vec![1.0; assembler.free().len()];
    let mut fastest = f64::INFINITY;
    for _ in 0..3 {
        let started = Instant::now();
        assembler.assemble(system.model(), u, &mut g, None, Some(&mut values));
        if linear
            .factorize(&values, assembler.diagonal(), false)
            .is_some()
        {
            linear.solve_in_place(&mut b);
        }
        fastest = fastest.min(started.elapsed().as_secs_f64());
    }
    Ok(fastest)
}
