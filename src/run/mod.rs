//! Running a built-in scene end to end: the time series, the summary, the
//! ParaView frames and the pictures a user looks at (spec §11).
//!
//! This module holds what a run is (its options, errors and summary) and
//! its entry points; the built-in scenes (`registry.rs`), the outputs
//! written as it goes (`recorder.rs`, `columns.rs`, `pictures.rs`), the
//! estimates and dry run (`estimates.rs`), resuming (`resume.rs`) and the
//! per-kind runners (`runners.rs`) have files of their own.

mod columns;
mod estimates;
mod pictures;
mod recorder;
mod registry;
mod resume;
mod runners;
mod stop;

pub use columns::{COLUMN_DOCS, columns_markdown};
pub use estimates::{
    BRANCH_BYTES_PER_NODE, DryRun, EVENT_REMODEL_ITERATIONS, EVENT_STEPS, EVENTS_PER_STEP,
    FRAME_SECONDS_PER_NODE, PICTURE_SECONDS, PROBE_MIN_STEPS, PROBE_SECONDS, PROBE_SKIPPED,
    PROBE_STEPS, TYPICAL_STEP_ITERATIONS, disk_available, disk_estimate, dry_run, memory_available,
    memory_estimate, remodel_estimate,
};
pub use pictures::{
    COLOURED_QUANTITIES, ColourLimit, FigureLimits, PictureOptions, PictureStyle, shared_limits,
    tissue_figure,
};
pub use registry::{
    DEFAULT_SCENE, SCENES, all_scenes, builtin, builtin_with, names_scene_file, scene, scene_of,
    template,
};
pub use resume::resume_run;

use crate::output::Checkpoint;
use crate::output::{self, ImageFormats, RunDir, RunDirError, Status};
use crate::pipeline::SceneError;
use crate::pipeline::{self, SceneHooks};
use crate::scenes::Scene;
use columns::SeriesRow;
use estimates::{check_disk, check_memory};
use runners::Folder;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use stop::{Guarded, Stop, StopReason};

/// How far a run is: what its progress callback sees after every
/// converged step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepProgress {
    /// The step just converged.
    pub step: usize,
    /// Steps in all.
    pub total: usize,
    /// Its Newton iterations (sub-steps of a cut step summed).
    pub iterations: usize,
    /// The norm of its residual at the free DOFs, `‖g‖₂`.
    pub residual: f64,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// No such scene.
    #[error("unknown scene '{0}' (known: {known})", known = all_scenes().iter().map(|s| s.0).collect::<Vec<_>>().join(", "))]
    UnknownScene(String),
    /// The output folder could not be made.
    #[error("cannot create output folder {}: {source}", .path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The scene failed.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// An output could not be written.
    #[error(transparent)]
    Output(#[from] output::OutputError),
    /// The output folder cannot be taken for the run.
    #[error(transparent)]
    Dir(#[from] RunDirError),
    /// The scene is estimated to need more memory than is available.
    #[error("the scene ({nodes} nodes) is estimated to need {:.1} GB, more than the {:.1} GB available (--max-memory GB to run anyway)", .estimate / 1e9, .available / 1e9)]
    TooLarge {
        /// The estimate (bytes).
        estimate: f64,
        /// What is available (bytes).
        available: f64,
        /// The scene's nodes.
        nodes: usize,
    },
    /// The run's outputs are estimated to need more disk space than the
    /// output folder's file system has.
    #[error("{}: the run ({frames} frames of {nodes} nodes) is estimated to write {:.2} GB, more than the {:.2} GB free there (free some space, choose another --out, or write fewer frames with --frames-every)", .path.display(), .estimate / 1e9, .available / 1e9)]
    DiskFull {
        /// The output folder.
        path: PathBuf,
        /// The estimate (bytes).
        estimate: f64,
        /// What is free (bytes).
        available: f64,
        /// The frames it would write.
        frames: usize,
        /// The scene's nodes.
        nodes: usize,
    },
    /// The run was interrupted (SIGINT) after a step.
    #[error(
        "interrupted after step {step}: the folder holds every step up to it (manifest: interrupted)"
    )]
    Interrupted {
        /// The last step completed.
        step: usize,
    },
    /// A checkpoint cannot be read.
    #[error(transparent)]
    Checkpoint(#[from] output::CheckpointError),
    /// What a checkpoint or a resume asks for cannot be done.
    #[error("{0}")]
    Resume(String),
    /// An option of the run is out of its range.
    #[error("{0}")]
    BadOption(String),
    /// A step left the tissue without any element (or the scene has none
    /// to start with): the steps after it would simulate nothing.
    #[error("{what}")]
    Emptied {
        /// The step that emptied it (0: the start).
        step: usize,
        /// What happened, naming the scene key to change.
        what: String,
    },
    /// The run passed its time limit (checked after every step and, within
    /// a step, between Newton iterations and cut sub-steps).
    #[error(
        "time limit of {seconds} s reached after step {step}: the folder holds every step up to it{resume}"
    )]
    TimeLimit {
        /// The limit (s).
        seconds: f64,
        /// The last step completed.
        step: usize,
        /// How to continue it (a run that writes checkpoints), or empty.
        resume: String,
    },
}

impl RunError {
    /// The step a failed run stopped at, when the error knows it.
    pub fn step(&self) -> Option<usize> {
        match self {
            RunError::Scene(SceneError::Solve { step, .. } | SceneError::Map { step, .. })
            | RunError::Emptied { step, .. } => Some(*step),
            _ => None,
        }
    }
}

/// What a run wrote and measured.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    /// The scene.
    pub scene: String,
    /// Steps run.
    pub steps: usize,
    /// Wall time (s).
    pub seconds: f64,
    /// Peak resident memory of the process at the end of the run (bytes;
    /// Linux `VmHWM`): the run's own peak where nothing bigger ran in the
    /// process before it (a `monolayer run`), the process's so far
    /// otherwise (several runs in one Python session); absent where the
    /// system does not say.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_memory_bytes: Option<u64>,
    /// Where the wall time of the steps went.
    #[serde(flatten)]
    pub stages: StageTimes,
    /// Newton iterations in all.
    pub newton_iterations: usize,
    /// Numeric factorisations Newton attempted in all (see the series'
    /// `factorizations`).
    pub factorizations: usize,
    /// The final reaction `R_x` on the pulled (an extension's: clamped)
    /// side; none for a wound scene, whose boundary is clamped all round.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_reaction: Option<f64>,
    /// The final wound-area ratio `r_A` (wound scenes only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_wound_ratio: Option<f64>,
    /// The mean wound-ring tension while the ring contracts (wound scenes
    /// that got there only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub healing_ring_tension: Option<f64>,
    /// Remodelling events in all.
    pub remodelling_events: usize,
    /// The steps that left nodal triangles inverted or cells with area
    /// ≤ 0 (tissues in the plane); absent when none did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub inversions: Option<Inversions>,
    /// The files written.
    pub files: Vec<String>,
}

/// Peak resident memory of this process so far (Linux `VmHWM`, bytes);
/// `None` where the system does not say.
pub fn process_peak_memory() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Where the time of a run's steps went — of the steps this process ran
/// (a resumed run: those after its checkpoint). Wall times: they differ
/// from run to run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct StageTimes {
    /// Loading and solving: the predictor, Newton, cut sub-steps (s).
    pub solve_seconds: f64,
    /// Remodelling: re-triangulation, transfer, map, rebuild, and the
    /// checks of the steps that changed nothing (s).
    pub remodel_seconds: f64,
    /// `solve_seconds` over the steps' Newton iterations: the mean time
    /// of one iteration (s; none without an iteration).
    pub seconds_per_iteration: Option<f64>,
    /// `remodel_seconds` over the steps whose remodelling changed the
    /// topology (s; none when none did) — against `seconds_per_iteration`,
    /// what a topology change costs in Newton iterations.
    pub seconds_per_remodelled_step: Option<f64>,
    /// `remodel_seconds` by part: re-triangulation with transfer and new
    /// model, map, new system (s; none when no step remodelled).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remodel_stages: Option<pipeline::RemodelTimes>,
}

impl StageTimes {
    /// Of a finished pipeline run.
    fn of<R: SeriesRow, B>(run: &pipeline::Run<R, B>) -> Self {
        let iterations: usize = run.steps.iter().map(|s| s.iterations()).sum();
        let (seconds, remodelled) = (
            (run.solve_seconds, run.remodel_seconds),
            run.remodelled_steps,
        );
        Self::from_parts(seconds, iterations, (remodelled, run.remodel_times))
    }

    /// Of `(solve, remodel)` seconds, the Newton iterations, and the steps
    /// that remodelled with the times of their remodelling.
    fn from_parts(
        (solve_seconds, remodel_seconds): (f64, f64),
        iterations: usize,
        (remodelled_steps, remodel_times): (usize, pipeline::RemodelTimes),
    ) -> Self {
        let per = |seconds: f64, count: usize| (count > 0).then(|| seconds / count as f64);
        Self {
            solve_seconds,
            remodel_seconds,
            seconds_per_iteration: per(solve_seconds, iterations),
            seconds_per_remodelled_step: per(remodel_seconds, remodelled_steps),
            remodel_stages: (remodelled_steps > 0).then_some(remodel_times),
        }
    }
}

/// The steps of a run that left the tissue inverted somewhere.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Inversions {
    /// How many steps.
    pub steps: usize,
    /// The first of them.
    pub first_step: usize,
    /// The most nodal triangles inverted at a step.
    pub max_inverted_triangles: usize,
    /// The most cells with area ≤ 0 at a step.
    pub max_nonpositive_cells: usize,
    /// At the last step: inverted triangles.
    pub final_inverted_triangles: usize,
    /// At the last step: cells with area ≤ 0.
    pub final_nonpositive_cells: usize,
}

impl Inversions {
    /// Of `(step, inverted triangles, non-positive cells)` per step; `None`
    /// when no step has any.
    pub fn of(steps: impl Iterator<Item = (usize, usize, usize)>) -> Option<Self> {
        let all: Vec<(usize, usize, usize)> = steps.collect();
        let bad: Vec<&(usize, usize, usize)> = all.iter().filter(|s| s.1 + s.2 > 0).collect();
        let first = bad.first()?;
        let last = all.last().copied().unwrap_or_default();
        Some(Self {
            steps: bad.len(),
            first_step: first.0,
            max_inverted_triangles: bad.iter().map(|s| s.1).max().unwrap_or(0),
            max_nonpositive_cells: bad.iter().map(|s| s.2).max().unwrap_or(0),
            final_inverted_triangles: last.1,
            final_nonpositive_cells: last.2,
        })
    }
}

/// Runs scene `name`, writing into `out`: `series.csv`, `summary.json`,
/// `frames.pvd` with one `.vtm` multiblock per step, and the scene's
/// pictures.
pub fn run_scene(
    name: &str,
    out: &Path,
    progress: impl FnMut(&StepProgress),
) -> Result<RunSummary, RunError> {
    let scene = builtin(name).ok_or_else(|| RunError::UnknownScene(name.to_string()))?;
    run_scene_with_hooks(name, &scene, out, &mut (), progress)
}

/// Runs `scene` (a built-in or one read from a file), labelled `name` in
/// titles and the summary, with the user's `hooks` (their own element sets
/// in every model the scene builds, their energies as `energy_<set>`
/// columns of `series.csv`), writing the outputs of [`run_scene`] — into a
/// folder that holds only monolayer runs' files ([`run_scene_into`] with
/// `force` runs among others).
pub fn run_scene_with_hooks(
    name: &str,
    scene: &Scene,
    out: &Path,
    hooks: &mut dyn SceneHooks,
    progress: impl FnMut(&StepProgress),
) -> Result<RunSummary, RunError> {
    run_scene_into(name, scene, out, hooks, progress, &RunOptions::default())
}

/// How a run is run: its folder, its limits, its interruption.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Run in a folder that holds files no run wrote (left alone).
    pub force: bool,
    /// Stop after the step that passes this many seconds of wall time
    /// (a failed run, its folder consistent).
    pub time_limit: Option<f64>,
    /// Set (by a SIGINT handler, or any thread) to stop after the step in
    /// progress: the folder is written consistently, its manifest says
    /// `interrupted`.
    pub interrupt: Option<Arc<AtomicBool>>,
    /// The memory (bytes) a run may be estimated to need; `None`: what the
    /// machine has available.
    pub max_memory: Option<f64>,
    /// The formats of the pictures (PNG by default).
    pub formats: ImageFormats,
    /// The disk space (bytes) the outputs may be estimated to take;
    /// `None`: what the output folder's file system has free.
    pub max_disk: Option<f64>,
    /// Write a checkpoint (`checkpoint.cbor`) after every this many
    /// completed steps, to continue the run from ([`resume_run`]).
    pub checkpoint_every: Option<usize>,
    /// Write a ParaView frame after every this many steps only (and after
    /// the last step, and at the steps the pictures show); `None`: after
    /// every step. At 10⁵ cells a frame is ~75 MB.
    pub frames_every: Option<usize>,
    /// The pictures: extra pictured steps, colour limits, size, time unit.
    pub pictures: PictureOptions,
}

/// [`run_scene_with_hooks`] with the folder taken as a transaction
/// ([`RunDir`]): refused if another run holds it, or if it holds files no
/// run wrote (unless [`RunOptions::force`]); the previous run's files
/// removed first; a `manifest.json` written last saying `complete`,
/// `failed` with the step and the cause, or `interrupted` after a step
/// (the error is returned too). The run stops after a step when
/// interrupted, past its time limit, or when an output could not be
/// written.
pub fn run_scene_into(
    name: &str,
    scene: &Scene,
    out: &Path,
    hooks: &mut dyn SceneHooks,
    mut progress: impl FnMut(&StepProgress),
    options: &RunOptions,
) -> Result<RunSummary, RunError> {
    let template = preflight(name, scene, out, options)?;
    let dir = RunDir::open(out, name, &format!("{scene:?}"), options.force)?;
    run_in(
        name,
        scene,
        template,
        dir,
        hooks,
        &mut progress,
        options,
        None,
    )
}

/// Every check a run of `scene` into `out` makes before it takes the
/// folder (memory, the scene, disk, checkpoints): a refused run changes
/// nothing. Returns the scene as a scene file (`scene_template`).
pub fn preflight(
    name: &str,
    scene: &Scene,
    out: &Path,
    options: &RunOptions,
) -> Result<Option<String>, RunError> {
    check_memory(scene, options.max_memory)?;
    options
        .pictures
        .check(scene.steps())
        .map_err(RunError::BadOption)?;
    // the disk estimate multiplies steps: only of a valid scene
    scene.validate()?;
    check_disk(scene, out, options)?;
    scene_template(name, scene, options)
}

/// The scene as a scene file, checked to be one a checkpoint can keep when
/// the run writes checkpoints.
fn scene_template(
    name: &str,
    scene: &Scene,
    options: &RunOptions,
) -> Result<Option<String>, RunError> {
    let template = crate::scene_file::template(
        scene,
        &format!(
            "{}'{name}' in this folder (`monolayer run scene.toml` repeats it).",
            output::SCENE_FILE_HEADER
        ),
    )
    .ok();
    if let Some(every) = options.checkpoint_every {
        checkpointable(scene, every, &template)?;
    }
    Ok(template)
}

/// [`run_scene_into`] in the folder taken, from the start or from
/// `resume`.
#[allow(clippy::too_many_arguments)]
fn run_in(
    name: &str,
    scene: &Scene,
    template: Option<String>,
    dir: RunDir,
    hooks: &mut dyn SceneHooks,
    progress: &mut dyn FnMut(&StepProgress),
    options: &RunOptions,
    resume: Option<Checkpoint>,
) -> Result<RunSummary, RunError> {
    let out = &dir.path().to_path_buf();
    // the scene as a file: `monolayer run out/…/scene.toml` runs it again
    // (overrides included); a scene the format cannot express has none, and
    // a user's scene.toml left in the folder (--force) is kept
    let user_file = output::run_dir::is_user_scene_file(&out.join(output::SCENE_FILE));
    let mut stop = Stop::new(options);
    if let (Some(every), Some(text)) = (options.checkpoint_every, &template) {
        let hash = output::run_dir::fnv1a(&format!("{scene:?}"));
        stop.checkpoints = Some((every, name.to_string(), text.clone(), hash));
    }
    let scene_file = template.filter(|_| !user_file);
    if let Some(text) = &scene_file {
        let path = out.join(output::SCENE_FILE);
        output::run_dir::write_atomically(&path, |tmp| {
            std::fs::write(tmp, text).map_err(|source| output::OutputError::Io {
                path: path.clone(),
                source,
            })
        })?;
    }
    let mut guarded = Guarded {
        hooks,
        stop: &stop,
        load_key: scene.kind().load_key(),
        step: resume.as_ref().map_or(0, |c| c.step),
        step_end: Vec::new(),
        remodelling: None,
    };
    // the kind names its runner
    let mut folder = Folder {
        stop: &stop,
        name,
        out,
        steps: scene.steps(),
        hooks: &mut guarded,
        progress,
        resume,
        result: None,
    };
    scene.kind().run_in(&mut folder);
    let mut result = folder.result.unwrap_or_else(|| {
        Err(RunError::BadOption(format!(
            "the kind of scene '{name}' named no runner (its SceneKind::run_in calls none of the RunFolder's)"
        )))
    });
    // stopped after a step, or within one (the first step of this process
    // abandoned: a cancelled solve)
    let stopped_within = matches!(
        &result,
        Err(RunError::Scene(SceneError::Solve {
            source: crate::solver::SolveError::Cancelled { .. },
            ..
        }))
    );
    match stop.stopped() {
        Some((StopReason::Emptied, step)) => {
            if let Err(RunError::Scene(SceneError::Hook(what))) = &result {
                let what = what.to_string();
                result = Err(RunError::Emptied { step, what })
            }
        }
        Some((StopReason::Interrupted, step)) if result.is_ok() || stopped_within => {
            result = Err(RunError::Interrupted { step })
        }
        Some((StopReason::TimeLimit(seconds), step)) if result.is_ok() || stopped_within => {
            let resume = stop
                .checkpoints
                .as_ref()
                .map(|c| step - step % c.0)
                .filter(|&at| at > 0)
                .map(|at| {
                    format!(
                        "; `monolayer resume {}` continues it from the checkpoint of step {at}",
                        out.display()
                    )
                })
                .unwrap_or_default();
            result = Err(RunError::TimeLimit {
                seconds,
                step,
                resume,
            })
        }
        _ => {}
    }
    // the files the runner's summary could not know: the scene file and
    // the steps pictured at the user's request (`--picture-steps`), in
    // summary.json as in the manifest
    if let Ok(summary) = &mut result {
        let listed = summary.files.len();
        if scene_file.is_some() {
            summary.files.insert(0, output::SCENE_FILE.to_string());
        }
        let extra = options.pictures.steps.iter();
        let files = extra.flat_map(|k| options.formats.files(&format!("tissue_step_{k:06}")));
        summary.files.extend(files);
        if summary.files.len() != listed {
            output::write_summary_json(out.join(output::SUMMARY_FILE), &*summary)?;
        }
    }
    let status = match &result {
        Ok(_) => Status::Complete,
        Err(RunError::Interrupted { step }) => Status::Interrupted { step: *step },
        Err(e) => Status::Failed {
            step: e.step().or(stop.stopped().map(|s| s.1)),
            cause: e.to_string(),
        },
    };
    dir.finish(&status)?;
    result
}

/// Whether a checkpoint of `scene` can keep it as its scene file
/// `template` (which must give the scene back exactly): an error for a
/// scene that cannot be checkpointed.
fn checkpointable(scene: &Scene, every: usize, template: &Option<String>) -> Result<(), RunError> {
    let refuse = |why: String| Err(RunError::Resume(format!("--checkpoint-every: {why}")));
    if every == 0 {
        return refuse("the interval must be ≥ 1 step".into());
    }
    if let Some(why) = scene.kind().no_checkpoints() {
        return refuse(why.into());
    }
    let Some(text) = template else {
        return refuse(
            "the scene cannot be written as a scene file, which a checkpoint keeps".into(),
        );
    };
    let back = crate::scene_file::parse(text, "the scene file")
        .map_err(|e| RunError::Resume(e.to_string()))?;
    if format!("{back:?}") != format!("{scene:?}") {
        return refuse("the scene's file does not give the scene back exactly".into());
    }
    Ok(())
}
