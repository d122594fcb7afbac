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
    /// The scene's set-up timed on this machine (s): its tissue, model
    /// and system built, what a run does before its first step.
    pub setup_seconds: f64,
    /// The steps the dry run solved for real to time a step (at least
    /// [`PROBE_STEPS`]; 0 for a scene of fewer than [`PROBE_MIN_STEPS`]
    /// steps or one whose first steps fail).
    pub probed_steps: usize,
    /// One step's wall time (s): the median of the probed steps after the
    /// warm-up ([`PROBE_SKIPPED`]), as the run solves them (their Newton iterations,
    /// factorisations kept or not, predictor, the check for topology
    /// events); without a probe
    /// [`TYPICAL_STEP_ITERATIONS`] × `iteration_seconds`.
    pub step_seconds: f64,
    /// One frame's wall time (s): the median of the probed steps' frames
    /// after the warm-up, written as the run writes them; without a probe
    /// [`FRAME_SECONDS_PER_NODE`] × `nodes`.
    pub frame_seconds: f64,
    /// The remodelling the run is estimated to spend (s; 0 on a fixed
    /// topology): [`remodel_estimate`] of the step and the iteration.
    pub remodel_seconds: f64,
    /// The run's estimated wall time (s): its set-up, its steps, its
    /// remodelling, its frames and pictures ([`DryRun::seconds_of`]).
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
/// `max_memory` bytes), the tissue built and filtered (an empty one, or
/// one with no element, is an error), its model and the system (pattern,
/// ordering, symbolic analysis) — with the same errors as [`run_scene`],
/// and its time estimated from measured pieces: the set-up timed, one
/// Newton iteration timed, and the first steps of a scene of at least
/// [`PROBE_MIN_STEPS`] steps solved for real (at most a tenth of them,
/// about [`PROBE_SECONDS`]; no output of the run's, their frames written
/// to a scratch folder and timed). The disk estimate counts the frames of
/// a run with [`RunOptions::frames_every`] = `frames_every`.
///
/// [`run_scene`]: super::run_scene
pub fn dry_run(
    scene: &Scene,
    max_memory: Option<f64>,
    frames_every: Option<usize>,
) -> Result<DryRun, RunError> {
    let memory = check_memory(scene, max_memory)?;
    let every = frames_interval(frames_every)?;
    let started = Instant::now();
    let prepared = scene.kind().prepare()?;
    let setup = started.elapsed().as_secs_f64();
    if prepared.system.model().n_elements() == 0 {
        // what the run says before its first step
        let what = super::stop::empty_at_start(&scene.kind().load_key());
        return Err(RunError::Emptied { step: 0, what });
    }
    let iteration = iteration_seconds(&prepared.system, &prepared.state)?;
    let (nodes, step_iterations) = (prepared.nodes, prepared.step_iterations);
    let stats = prepared.system.linear().stats();
    // the probe builds its own: not both at once
    drop(prepared);
    let probe = probe_steps(scene, probe_limit(setup, iteration));
    let (probed_steps, step, frame) = match probe {
        Some(p) => (p.steps, p.step, p.frame),
        None => (0, TYPICAL_STEP_ITERATIONS * iteration, None),
    };
    let mut dry = DryRun {
        steps: scene.steps(),
        nodes,
        unknowns: stats.n,
        tangent_nnz: stats.nnz,
        factor_nnz: stats.factor_nnz,
        memory,
        disk: disk_estimate(scene, every),
        step_iterations,
        iteration_seconds: iteration,
        setup_seconds: setup,
        probed_steps,
        step_seconds: step,
        frame_seconds: frame.unwrap_or(nodes as f64 * FRAME_SECONDS_PER_NODE),
        remodel_seconds: 0.0,
        seconds: 0.0,
    };
    if scene.kind().remodels() {
        dry.remodel_seconds = remodel_estimate(scene.steps(), step, iteration);
    }
    dry.seconds = dry.seconds_of(frames_written(scene.steps(), every));
    Ok(dry)
}

impl DryRun {
    /// The run's estimated wall time (s) when it writes `frames` frames:
    /// `setup + steps × step + remodel + frames × frame +`
    /// [`PICTURE_SECONDS`].
    pub fn seconds_of(&self, frames: usize) -> f64 {
        self.setup_seconds
            + self.steps as f64 * self.step_seconds
            + self.remodel_seconds
            + frames as f64 * self.frame_seconds
            + PICTURE_SECONDS
    }
}

/// The first steps of the probe left untimed: the predictor's warm-up
/// (step 1 from the linearised response, step 2 along a secant; from step
/// 3 on the quadratic of [`crate::pipeline::PREDICTOR_HISTORY`] + 1
/// equilibria, what the run's later steps start from — S5 at 10⁴ cells:
/// 3, 3 and then 2 iterations a step), and cold caches.
pub const PROBE_SKIPPED: usize = crate::pipeline::PREDICTOR_HISTORY;

/// The fewest steps the dry run solves for real, to time a step as the
/// run solves it: [`PROBE_SKIPPED`] and two timed.
pub const PROBE_STEPS: usize = PROBE_SKIPPED + 2;

/// The fewest steps a scene needs for the dry run to solve
/// [`PROBE_STEPS`] of them: at most a tenth of its run.
pub const PROBE_MIN_STEPS: usize = 10 * PROBE_STEPS;

/// The wall time after which the probe stops adding steps (s): it solves
/// [`PROBE_STEPS`], then more while it has taken less than this, up to a
/// tenth of the run (on a shared machine one step's time varies by 2×).
pub const PROBE_SECONDS: f64 = 0.5;

/// The wall time after which the probe abandons the step under way (s):
/// [`PROBE_SECONDS`] and 20 times the set-up and an iteration — so that a
/// step that takes far longer than its iterations should (cut over and
/// over: `newton.max_iterations = 1`, `loading.max_cuts = 30`) cannot hold
/// `validate` up; the estimate then falls back on the measured iteration.
fn probe_limit(setup: f64, iteration: f64) -> f64 {
    PROBE_SECONDS + 20.0 * (setup + iteration)
}

/// The hooks of the dry run's probe: every step's wall time, and a
/// frame of each written as the run writes it (its residual and
/// reactions, the frame built and written with `frames.pvd`) into a
/// scratch folder, timed apart; the run ended after `steps`, or after
/// [`PROBE_STEPS`] once [`PROBE_SECONDS`] have passed.
struct Probe {
    started: Instant,
    /// When the step under way started (the last frame written).
    step_started: Instant,
    steps: usize,
    /// The wall time after which a step under way is abandoned (s).
    limit: f64,
    step_seconds: Vec<f64>,
    frame_seconds: Vec<f64>,
    /// The scratch folder the frames are written to, one at a time (each
    /// removed once timed); `None`: no frame written.
    scratch: Option<std::path::PathBuf>,
}

impl<B: crate::pipeline::Body> crate::pipeline::Hooks<B> for Probe {
    fn cancelled(&mut self, _: usize) -> bool {
        self.started.elapsed().as_secs_f64() > self.limit
    }

    fn after_step(
        &mut self,
        step: usize,
        tissue: &B,
        system: &System,
        state: &[f64],
    ) -> std::ops::ControlFlow<()> {
        self.step_seconds
            .push(self.step_started.elapsed().as_secs_f64());
        let writing = Instant::now();
        let g = system.residual(state);
        let mut frame = tissue.frame(system.model(), state, step as f64);
        super::recorder::with_supports(&mut frame, system.reactions_from(&g));
        if let Some(scratch) = &self.scratch {
            let dir = scratch.join(step.to_string());
            let mut pvd = crate::output::PvdWriter::new(dir.join(crate::output::PVD_FILE));
            let name = crate::output::PvdWriter::frame_name("frame", step);
            let written =
                std::fs::create_dir_all(&dir).is_ok() && pvd.write_frame(name, &frame).is_ok();
            if written {
                self.frame_seconds.push(writing.elapsed().as_secs_f64());
            }
            let _ = std::fs::remove_dir_all(&dir);
        }
        self.step_started = Instant::now();
        let (done, now) = (
            self.step_seconds.len(),
            self.started.elapsed().as_secs_f64(),
        );
        if (done >= PROBE_STEPS && now >= PROBE_SECONDS) || done >= self.steps {
            std::ops::ControlFlow::Break(())
        } else {
            std::ops::ControlFlow::Continue(())
        }
    }
}

/// The median of `times` after the first [`PROBE_SKIPPED`]; `None`
/// without one.
fn median_after_warm_up(times: &[f64]) -> Option<f64> {
    let mut rest = times
        .get(PROBE_SKIPPED..)
        .filter(|r| !r.is_empty())?
        .to_vec();
    rest.sort_by(f64::total_cmp);
    Some(rest[rest.len() / 2])
}

/// What the probe measured: the steps solved, one step's and one frame's
/// wall time (s; the medians after the warm-up, [`PROBE_SKIPPED`]).
struct Probed {
    steps: usize,
    step: f64,
    frame: Option<f64>,
}

/// `scene` solved for real with no output of the run's (built again from
/// its start) for [`PROBE_STEPS`] steps or more (see [`PROBE_SECONDS`]),
/// at most a tenth of its steps, a frame of each written into a scratch
/// folder (one on disk at a time, where the temporary folder has room for
/// four) that is removed after; a step under way after `limit` s is
/// abandoned. `None` for a scene of fewer than
/// [`PROBE_MIN_STEPS`] steps, or when its first steps do not solve (the
/// run will say why; the estimate falls back on the measured iteration).
fn probe_steps(scene: &Scene, limit: f64) -> Option<Probed> {
    if scene.steps() < PROBE_MIN_STEPS {
        return None;
    }
    static PROBES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let scratch =
        std::env::temp_dir().join(format!("monolayer-dry-run-{}-{n}", std::process::id()));
    // one frame on disk at a time, where there is room for a few
    let room = disk_available(&std::env::temp_dir())
        .is_some_and(|free| free > 4.0 * scene_nodes(scene) as f64 * FRAME_BYTES_PER_NODE);
    let frames = room && std::fs::create_dir_all(&scratch).is_ok();
    let mut probe = Probe {
        started: Instant::now(),
        step_started: Instant::now(),
        steps: scene.steps() / 10,
        limit,
        step_seconds: Vec::new(),
        frame_seconds: Vec::new(),
        scratch: frames.then(|| scratch.clone()),
    };
    let solved = scene.kind().run_with_hooks(&mut probe);
    let _ = std::fs::remove_dir_all(&scratch);
    solved.ok()?;
    Some(Probed {
        steps: probe.step_seconds.len(),
        step: median_after_warm_up(&probe.step_seconds)?,
        frame: median_after_warm_up(&probe.frame_seconds),
    })
}

/// Topology events a remodelled step takes on average, expected: what
/// the first steps cannot show (a wound remodels once its ring contracts,
/// after step 62 of 102). Measured on the built-in remodelled scenes
/// (events / steps, 2026-12-25): S7 582 / 102 = 5.7, S7-large-remodel
/// 590 / 102 = 5.8, S4 500 / 100 = 5.0, S3 454 / 100 = 4.5, S5-split
/// 70 / 60 = 1.2, S7-full 114 / 102 = 1.1, S5-remodel 62 / 60 = 1.0,
/// S3-keep 1 117 / 100 = 11, S1-remodel 4 / 80 = 0.05: the median, 4.5,
/// rounded down. A wound's events are on its edge, not in proportion to
/// its cells (S7 and S7-large-remodel have 81 and 361).
pub const EVENTS_PER_STEP: f64 = 4.0;

/// What an event solves again, in steps of the probe: the step is split
/// at the event into two solves, each converging in about a step's Newton
/// iterations (their count hardly depends on how far the load moves), so
/// one solve more. An upper bound: the run's solve time beyond `steps ×
/// step`, over its events, measured 0.7 steps an event on S7, 0.55 on
/// S3, 0.5 on S4 and 0.3 on S7-large-remodel (the predictor and the
/// factorisation kept shorten the solves after an event).
pub const EVENT_STEPS: f64 = 1.0;

/// What an event's re-triangulation, map and new system cost, in Newton
/// iterations timed at the initial state (the run's remodelling seconds
/// over its events, over the dry run's iteration, measured 2026-12-25):
/// S7 0.44 ms / 0.20 ms = 2.2, S7-large-remodel 2.1 / 1.11 = 1.9,
/// S7-full 0.75 / 0.14 = 5.3, S4 0.30 / 0.12 = 2.5, S3-keep 2.3, S3 1.4,
/// S5-split 1.6, S5-remodel 1.5: about 2.
pub const EVENT_REMODEL_ITERATIONS: f64 = 2.0;

/// The remodelling of a run of `steps` steps of `step` s each, at
/// `iteration` s a Newton iteration: [`EVENTS_PER_STEP`] events a step,
/// each [`EVENT_STEPS`] of a step solved again and
/// [`EVENT_REMODEL_ITERATIONS`] iterations' worth of remodelling.
pub fn remodel_estimate(steps: usize, step: f64, iteration: f64) -> f64 {
    steps as f64 * EVENTS_PER_STEP * (EVENT_STEPS * step + EVENT_REMODEL_ITERATIONS * iteration)
}

/// Newton iterations a step of the built-in scenes takes on average
/// (docs/BENCHMARKS.md: S5 2, S7 remodelled 6.7, S7-large 4.9; more with
/// remodelling storms or cut steps) — what the dry run's time estimate
/// assumes for a scene too short to probe ([`PROBE_MIN_STEPS`]).
pub const TYPICAL_STEP_ITERATIONS: f64 = 4.0;

/// The wall time of writing a frame, per node (s), for a scene too short
/// to probe ([`PROBE_MIN_STEPS`]; a probe times its frames): building it,
/// its pieces formatted and written — S5 (121 nodes) and S7-large (≈ 400
/// nodes) measured 4.5 and 7.5 ms a frame on the reference machine,
/// pictures included.
pub const FRAME_SECONDS_PER_NODE: f64 = 20e-6;

/// The pictures and summary a run draws at its end (s): ≈ 0.1 s on the
/// reference machine for the built-in scenes.
pub const PICTURE_SECONDS: f64 = 0.1;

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
