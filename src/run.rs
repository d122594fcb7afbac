//! Running a built-in scene end to end: the time series, the summary, the
//! ParaView frames and the pictures a user looks at (spec §11).

use crate::model::Model;
use crate::output::Checkpoint;
use crate::output::{
    self, Colouring, Column, Frame, ImageFormats, Mark, PvdWriter, RunDir, RunDirError,
    SeriesWriter, Status, TissueFigure, write_summary_json,
};
use crate::pipeline::{
    self, Body, HookError, Hooks, Remodel, SavedSimulation, SceneError, SceneHooks, StepObserver,
};
use crate::remodel::{MapNetworks, MapVariant, Regularisation, RestPolicy};
use crate::scenes::Scene;
use crate::scenes::aggregate::{AggregateExtension, AggregateStep, run_aggregate_with_hooks};
use crate::scenes::extension::{Extension, ExtensionProtocol, ExtensionStep};
use crate::scenes::pull::S3Material;
use crate::scenes::stretch::{Stretch, StretchProtocol, StretchStep, Surface};
use crate::scenes::wound::{WoundHealing, WoundProtocol, WoundStep};
use crate::system::System;
use crate::tissue::Energies;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// The built-in scenes: name and what it is.
pub const SCENES: &[(&str, &str)] = &[
    (
        "s7",
        "S7 wound healing: 81 cells, contract 50 steps, ablate 5 cells, ring ε_c ×5 12 steps later; remodelled, split EPM (default)",
    ),
    (
        "s7-full",
        "S7 remodelled with the full Equilibrium-Preserving Map (the ring tension smeared into the nodal network)",
    ),
    ("s7-fixed", "S7 on a fixed topology (no remodelling)"),
    (
        "s1",
        "S1 cell-centred extension: 45 nodes, end force ramped over 80 steps, frozen topology",
    ),
    (
        "s1-remodel",
        "S1 on a Delaunay-updated topology (new bars stress-free)",
    ),
    (
        "s7-large",
        "S7 on the 20×20 grid (361 cells, 7 ablated), fixed topology",
    ),
    (
        "s5",
        "S5 hybrid stretch: 81 cells, k_D = 10 k_V, λ_A = 5 max(k), 30 % in 60 steps, fixed topology",
    ),
    (
        "s5-remodel",
        "S5 on a Delaunay-updated topology with the full Equilibrium-Preserving Map (no areas)",
    ),
    (
        "s5-split",
        "S5 on a Delaunay-updated topology with the split Equilibrium-Preserving Map (no areas)",
    ),
    (
        "s6",
        "S6 ξ-relaxation: 30 % in one step, k_D = k_V = 0.5, boundary vertices relaxed, λ_ξ = 1e-4",
    ),
    (
        "s8",
        "S8 stress relaxation of the hybrid network (power-law and double-branched bars), held 60 s",
    ),
    (
        "relax",
        "A held hybrid patch with active bars (γ = 0.5, ε_c = 0): the reaction relaxes to zero",
    ),
    (
        "s3",
        "S3 flat cell-centred monolayer (11×10), M1 elastic k = 0.8, pulled to u_x = 20, remodelled with relaxation (refresh)",
    ),
    (
        "s3-keep",
        "S3 with M1, remodelled without relaxation (new bars keep L = L_0)",
    ),
    (
        "s3-active",
        "S3 with M2 (active, γ = 0.01), refresh, then held 300 steps: the reaction relaxes towards zero",
    ),
    (
        "s2",
        "S2 3D cell aggregate: 225 nodes (9×5×5 lattice), end force ramped over 80 steps, frozen tetrahedralisation",
    ),
    (
        "s2-remodel",
        "S2 on a Delaunay-updated tetrahedralisation (new bars stress-free)",
    ),
    (
        "s4",
        "S4 curved monolayer: S3 on a half-cylinder (MLLE triangulation, soft modes penalised), M1, remodelled with relaxation (refresh)",
    ),
    (
        "s4-keep",
        "S4 with M1, remodelled without relaxation (new bars keep L = L_0)",
    ),
    ("s4-frozen", "S4 with M1 on a frozen topology"),
    (
        "s4-active",
        "S4 with M2 (active, γ = 0.01), refresh, then held 300 steps",
    ),
    (
        "s5-cylinder",
        "S5's hybrid stretch on a half-cylinder (vertex bars and cell areas in 3D; beyond the source)",
    ),
];

/// The scene `monolayer run` runs when none is named.
pub const DEFAULT_SCENE: &str = "s7";

/// The built-in scene a name stands for, of either kind.
pub fn builtin(name: &str) -> Option<Scene> {
    // the wound ring's vertex network has near-mechanisms: its maps are
    // regularised (docs/STABILITY.md, "The map's regularisation")
    let wound_remodel = |networks| {
        Some(Remodel {
            policy: RestPolicy::Refresh,
            map: Some((networks, MapVariant::Regularised(Regularisation::WOUND))),
        })
    };
    let wound = match name {
        "s7" => Some(WoundHealing::s7(10, 5, wound_remodel(MapNetworks::Split))),
        "s7-full" => Some(WoundHealing::s7(10, 5, wound_remodel(MapNetworks::Full))),
        "s7-fixed" => Some(WoundHealing::s7(10, 5, None)),
        "s7-large" => Some(WoundHealing::s7(20, 7, None)),
        _ => None,
    };
    match (wound, name) {
        (Some(w), _) => Some(Scene::Wound(w)),
        (None, "s1") => Some(Scene::Extension(Extension::s1(false))),
        (None, "s1-remodel") => Some(Scene::Extension(Extension::s1(true))),
        (None, "s2") => Some(Scene::Aggregate(AggregateExtension::s2(false))),
        (None, "s2-remodel") => Some(Scene::Aggregate(AggregateExtension::s2(true))),
        _ => scene(name).map(Scene::Stretch),
    }
}

/// The scene file of the built-in scene `name` (`None`: no such scene):
/// what `monolayer template` prints, headed by the scene's description.
pub fn template(name: &str) -> Option<Result<String, crate::scene_file::TemplateError>> {
    let scene = builtin(name)?;
    let what = SCENES.iter().find(|s| s.0 == name).map_or("", |s| s.1);
    Some(crate::scene_file::template(
        &scene,
        &format!("{name}: {what}\nWritten by `monolayer template {name}`."),
    ))
}

/// The built-in scene `name` with keys overridden (`--set`, `--seed`): its
/// scene file edited and parsed back; errors name the override or the line
/// of `monolayer template NAME`.
pub fn builtin_with(
    name: &str,
    overrides: &[crate::scene_file::Override],
) -> Result<Scene, Box<dyn std::error::Error + Send + Sync>> {
    let unknown = || RunError::UnknownScene(name.to_string());
    if overrides.is_empty() {
        return Ok(builtin(name).ok_or_else(unknown)?);
    }
    let text = template(name).ok_or_else(unknown)??;
    Ok(crate::scene_file::parse_with(
        &text,
        &format!("scene {name} (`monolayer template {name}`)"),
        overrides,
    )?)
}

/// Whether the scene argument `arg` names a scene file rather than a
/// built-in scene: a name ending in `.toml` or holding a path separator
/// always does; a built-in scene's name never does — a file `s7` in the
/// working directory does not replace the scene s7 (`./s7` is the file);
/// any other name does when `exists` (there is such a file).
pub fn names_scene_file(arg: &str, exists: impl FnOnce() -> bool) -> bool {
    if arg.ends_with(".toml") || arg.contains('/') || arg.contains(std::path::MAIN_SEPARATOR) {
        return true;
    }
    builtin(arg).is_none() && exists()
}

/// The scene `arg` names, with its label, `overrides` applied: a scene
/// file ([`names_scene_file`]; labelled by its stem), else a built-in
/// scene — as `monolayer run ARG` reads it.
pub fn scene_of(
    arg: &str,
    overrides: &[crate::scene_file::Override],
) -> Result<(String, Scene), Box<dyn std::error::Error + Send + Sync>> {
    let path = Path::new(arg);
    if names_scene_file(arg, || path.is_file()) {
        let label = path
            .file_stem()
            .map_or(arg.into(), |s| s.to_string_lossy().into_owned());
        Ok((label, crate::scene_file::load_with(path, overrides)?))
    } else {
        Ok((arg.to_string(), builtin_with(arg, overrides)?))
    }
}

/// The stretch scene a name stands for (`None` for other kinds).
pub fn scene(name: &str) -> Option<Stretch> {
    let remodel = |networks| {
        Some(Remodel {
            policy: RestPolicy::Refresh,
            map: Some((networks, MapVariant::Consistent)),
        })
    };
    Some(match name {
        "s5" => Stretch::s5(1.0, 0.1, 5.0),
        "s5-remodel" => Stretch {
            remodel: remodel(MapNetworks::Full),
            ..Stretch::s5(1.0, 0.1, 0.0)
        },
        "s5-split" => Stretch {
            remodel: remodel(MapNetworks::Split),
            ..Stretch::s5(1.0, 0.1, 0.0)
        },
        "s6" => Stretch::s6(0.5, Some(1e-4)),
        "s8" => Stretch::s8_hybrid(240),
        "relax" => Stretch::held_active(0.5, 0.0, 30),
        "s3" => Stretch::s3(S3Material::Elastic, Some(RestPolicy::Refresh)),
        "s3-keep" => Stretch::s3(S3Material::Elastic, Some(RestPolicy::Keep)),
        "s3-active" => Stretch::s3(S3Material::Active, Some(RestPolicy::Refresh)),
        "s4" => Stretch::s4(S3Material::Elastic, Some(RestPolicy::Refresh)),
        "s4-keep" => Stretch::s4(S3Material::Elastic, Some(RestPolicy::Keep)),
        "s4-frozen" => Stretch::s4(S3Material::Elastic, None),
        "s4-active" => Stretch::s4(S3Material::Active, Some(RestPolicy::Refresh)),
        "s5-cylinder" => Stretch::s5_cylinder(),
        _ => return None,
    })
}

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
    #[error("unknown scene '{0}' (known: {known})", known = SCENES.iter().map(|s| s.0).collect::<Vec<_>>().join(", "))]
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
    /// The run passed its time limit.
    #[error(
        "time limit of {seconds} s reached after step {step}: the folder holds every step up to it"
    )]
    TimeLimit {
        /// The limit (s).
        seconds: f64,
        /// The last step completed.
        step: usize,
    },
}

impl RunError {
    /// The step a failed run stopped at, when the error knows it.
    pub fn step(&self) -> Option<usize> {
        match self {
            RunError::Scene(SceneError::Solve { step, .. } | SceneError::Map { step, .. }) => {
                Some(*step)
            }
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
        let per = |seconds: f64, count: usize| (count > 0).then(|| seconds / count as f64);
        Self {
            solve_seconds: run.solve_seconds,
            remodel_seconds: run.remodel_seconds,
            seconds_per_iteration: per(run.solve_seconds, iterations),
            seconds_per_remodelled_step: per(run.remodel_seconds, run.remodelled_steps),
            remodel_stages: (run.remodelled_steps > 0).then_some(run.remodel_times),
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

/// A scene's row as a line of `series.csv`: its columns (required, then
/// optional), its values in that order, and the energies of the model's
/// other sets (a user's own elements), written as `energy_<set>` columns
/// between the two.
trait SeriesRow {
    /// Columns that hold a finite value in every row.
    const REQUIRED: &'static [&'static str];
    /// Columns that may be empty.
    const OPTIONAL: &'static [&'static str];
    /// The values, required then optional.
    fn values(&self) -> Vec<Option<f64>>;
    /// The row's energies, if the scene records them.
    fn energies(&self) -> Option<&Energies> {
        None
    }
    /// Step number (1-based).
    fn step(&self) -> usize;
    /// Its Newton iterations.
    fn iterations(&self) -> usize;
    /// The frame's time (or load parameter).
    fn time(&self) -> f64;
}

/// Every column a scene's `series.csv` may have: name, unit (see
/// [`crate::scene_file::keys::UNITS`]; `—` for a pure number), meaning.
/// `monolayer columns` prints it; the README's table is that text (a test
/// checks both, and that every column a scene writes is here).
pub const COLUMN_DOCS: &[(&str, &str, &str)] = &[
    ("step", "—", "step number, 1-based (integer)"),
    ("time", "T", "time at the end of the step, `step · Δt`"),
    (
        "phase",
        "—",
        "wound scenes: `contraction` (before the ablation), `wounded`, `ring` (the wound ring contracting)",
    ),
    (
        "u_x",
        "ℓ",
        "stretch scenes: the prescribed extension of the right side",
    ),
    (
        "reaction",
        "E/ℓ",
        "the total reaction `R_x` on the pulled side (extension scenes: on the clamped side)",
    ),
    (
        "force",
        "E/ℓ",
        "extension scenes: the total applied end force",
    ),
    (
        "displacement",
        "ℓ",
        "extension scenes: the mean `x` displacement of the loaded side (face)",
    ),
    (
        "wound_area",
        "ℓ²",
        "wound scenes: the area of the ablated cells (0 before the ablation)",
    ),
    (
        "wound_ratio",
        "—",
        "wound scenes: `r_A = A_wound / A_wound(t_ablation)` (empty before the ablation)",
    ),
    (
        "ring_tension",
        "E/ℓ",
        "wound scenes: the mean tension of the wound-ring vertex bars (0 before the ablation)",
    ),
    (
        "energy_nodal",
        "E",
        "energy of the nodal bars at the converged state",
    ),
    ("energy_vertex", "E", "energy of the vertex bars"),
    ("energy_area", "E", "energy of the cell-area penalties"),
    (
        "energy_xi",
        "E",
        "energy of the ξ-penalties of relaxed vertices",
    ),
    (
        "energy_*",
        "E",
        "the energy of an element set a user's hooks added (its name, spaces as `_`)",
    ),
    (
        "newton_iterations",
        "—",
        "Newton iterations of the step (summed over its sub-steps if it was cut)",
    ),
    (
        "factorizations",
        "—",
        "numeric factorisations of the tangent attempted in the step: a failed sub-step's, an indefinite tangent's shifted retries and the first step's predictor (`loading.predictor`) included; fewer than the iterations where a factorisation is kept (`newton.keep_factorization`)",
    ),
    (
        "e_nodal",
        "—",
        "`E_D`, the equilibrium measure of the nodal network: the mean over nodes of `‖Σ_j t_ij‖ / Σ_j ‖t_ij‖` (0: every node balanced by its nodal bars alone)",
    ),
    (
        "e_vertex",
        "—",
        "`E_V`, the same over vertices and their vertex-bar tractions (0: a pure vertex-model equilibrium)",
    ),
    (
        "max_area_change",
        "—",
        "the largest relative cell-area change `|A/A0 − 1|`",
    ),
    (
        "mean_area_change",
        "—",
        "the mean relative cell-area change `|A/A0 − 1|`",
    ),
    (
        "nodal_events",
        "—",
        "nodal bars born + died in the remodelling after the step",
    ),
    (
        "vertex_events",
        "—",
        "vertex bars born + died in the remodelling after the step",
    ),
    (
        "remodelling_events",
        "—",
        "wound scenes: bars born + died in the remodelling after the step",
    ),
    (
        "nodal_born_axial",
        "—",
        "of the nodal bars born, those along the stretch axis `x` in the initial configuration (`|Δx| ≥ |Δ⊥|`)",
    ),
    (
        "nodal_born_transversal",
        "—",
        "of the nodal bars born, those across it (on a cylinder: circumferential)",
    ),
    (
        "cuts",
        "—",
        "how many times a failed (sub-)step was halved (0: it converged at once)",
    ),
    ("bars", "—", "3D aggregates: the bars after the step"),
    (
        "map_error_before",
        "—",
        "the Equilibrium-Preserving Map's relative force error `‖g − r‖ / max(‖r‖, 1)` on the new topology before mapping (empty: no map ran)",
    ),
    ("map_error_after", "—", "the same after mapping"),
    (
        "map_weight",
        "—",
        "the regularised map's relative Tikhonov weight `a` its criterion chose (largest over a split map's problems; empty: no regularised map ran)",
    ),
    (
        "min_barycentric",
        "—",
        "the smallest barycentric coordinate of a relaxed vertex in its triangle (negative: one left it; empty: none relaxed)",
    ),
    (
        "inverted_triangles",
        "—",
        "nodal triangles inverted (or degenerate) in the plane (empty on a surface)",
    ),
    (
        "nonpositive_cells",
        "—",
        "cells with area ≤ 0 (turned inside out) in the plane (empty on a surface)",
    ),
];

/// [`COLUMN_DOCS`] as a Markdown table.
pub fn columns_markdown() -> String {
    let mut out = String::from("| column | unit | meaning |\n|---|---|---|\n");
    for (name, unit, meaning) in COLUMN_DOCS {
        out += &format!("| `{name}` | {unit} | {meaning} |\n");
    }
    out
}

/// The columns of `series.csv` that count (steps, iterations, events):
/// written as integers.
const COUNT_COLUMNS: &[&str] = &[
    "step",
    "newton_iterations",
    "factorizations",
    "nodal_events",
    "vertex_events",
    "remodelling_events",
    "nodal_born_axial",
    "nodal_born_transversal",
    "cuts",
    "bars",
    "inverted_triangles",
    "nonpositive_cells",
];

/// The column of a set's energy: `energy_` and its name, spaces as
/// underscores.
fn energy_column(set: &str) -> String {
    format!("energy_{}", set.replace(' ', "_"))
}

impl SeriesRow for StretchStep {
    const REQUIRED: &'static [&'static str] = &[
        "step",
        "time",
        "u_x",
        "reaction",
        "energy_nodal",
        "energy_vertex",
        "energy_area",
        "energy_xi",
        "newton_iterations",
        "factorizations",
        "e_nodal",
        "e_vertex",
        "max_area_change",
        "mean_area_change",
        "nodal_events",
        "vertex_events",
        "nodal_born_axial",
        "nodal_born_transversal",
        "cuts",
    ];
    const OPTIONAL: &'static [&'static str] = &[
        "map_error_before",
        "map_error_after",
        "map_weight",
        "min_barycentric",
        "inverted_triangles",
        "nonpositive_cells",
    ];

    fn values(&self) -> Vec<Option<f64>> {
        let e = &self.energies;
        let mut v: Vec<Option<f64>> = [
            self.step as f64,
            self.time,
            self.u_x,
            self.reaction,
            e.nodal,
            e.vertex,
            e.area,
            e.xi,
            self.iterations as f64,
            self.factorizations as f64,
            self.e_nodal,
            self.e_vertex,
            self.max_area_change,
            self.mean_area_change,
            self.nodal_events as f64,
            self.vertex_events as f64,
            self.born_axial as f64,
            self.born_transversal as f64,
            f64::from(self.cuts),
        ]
        .into_iter()
        .map(Some)
        .collect();
        v.push(self.map.as_ref().map(|m| m.error_before));
        v.push(self.map.as_ref().map(|m| m.error_after));
        v.push(self.map.as_ref().and_then(|m| m.weight));
        v.push(self.min_barycentric);
        v.push(self.inverted_triangles.map(|n| n as f64));
        v.push(self.nonpositive_cells.map(|n| n as f64));
        v
    }

    fn energies(&self) -> Option<&Energies> {
        Some(&self.energies)
    }

    fn step(&self) -> usize {
        self.step
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    fn time(&self) -> f64 {
        self.time
    }
}

impl SeriesRow for WoundStep {
    const REQUIRED: &'static [&'static str] = &[
        "step",
        "time",
        "phase",
        "wound_area",
        "ring_tension",
        "energy_nodal",
        "energy_vertex",
        "energy_area",
        "energy_xi",
        "newton_iterations",
        "factorizations",
        "e_nodal",
        "e_vertex",
        "remodelling_events",
        "inverted_triangles",
        "nonpositive_cells",
    ];
    const OPTIONAL: &'static [&'static str] = &[
        "wound_ratio",
        "map_error_before",
        "map_error_after",
        "map_weight",
        "min_barycentric",
    ];

    fn values(&self) -> Vec<Option<f64>> {
        let e = &self.energies;
        let mut v: Vec<Option<f64>> = [
            self.step as f64,
            self.time,
            f64::from(self.phase),
            self.wound_area,
            self.ring_tension,
            e.nodal,
            e.vertex,
            e.area,
            e.xi,
            self.iterations as f64,
            self.factorizations as f64,
            self.e_nodal,
            self.e_vertex,
            self.events as f64,
            self.inverted_triangles as f64,
            self.nonpositive_cells as f64,
        ]
        .into_iter()
        .map(Some)
        .collect();
        // no wound before ablation: empty cells, not NaN
        v.push(self.wound_ratio.is_finite().then_some(self.wound_ratio));
        v.push(self.map.as_ref().map(|m| m.error_before));
        v.push(self.map.as_ref().map(|m| m.error_after));
        v.push(self.map.as_ref().and_then(|m| m.weight));
        v.push(self.min_barycentric);
        v
    }

    fn energies(&self) -> Option<&Energies> {
        Some(&self.energies)
    }

    fn step(&self) -> usize {
        self.step
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    fn time(&self) -> f64 {
        self.time
    }
}

impl SeriesRow for ExtensionStep {
    const REQUIRED: &'static [&'static str] = &[
        "step",
        "force",
        "displacement",
        "nodal_events",
        "newton_iterations",
        "factorizations",
    ];
    const OPTIONAL: &'static [&'static str] = &[];

    fn values(&self) -> Vec<Option<f64>> {
        [
            self.step as f64,
            self.force,
            self.displacement,
            self.events as f64,
            self.iterations as f64,
            self.factorizations as f64,
        ]
        .into_iter()
        .map(Some)
        .collect()
    }

    fn step(&self) -> usize {
        self.step
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    /// The frames of S1 are timed by the force.
    fn time(&self) -> f64 {
        self.force
    }
}

/// The outputs of a run as it goes: a `.vtm` frame per converged step in
/// `frames.pvd`, a picture at the steps asked for, and `series.csv` a row
/// per completed step (after its remodelling), flushed as written — a run
/// that stops early keeps every finished step. The first write error is
/// kept, later outputs skipped, and the error returned by
/// [`Recorder::finish`].
struct Recorder<'a> {
    out: &'a Path,
    pvd: PvdWriter,
    series: Option<SeriesWriter>,
    failure: Option<output::OutputError>,
    /// Pictures: (step, file stem, title) of the tissue at that step.
    pictures: Vec<(usize, &'static str, String)>,
    last_frame: Option<Frame>,
    total: usize,
    progress: &'a mut dyn FnMut(&StepProgress),
    /// Told of the first write error: the run stops after that step.
    stop: &'a Stop,
    /// Checkpoints, if the run writes them.
    checkpoints: Option<Checkpoints>,
}

/// What a recorder keeps to write checkpoints.
struct Checkpoints {
    every: usize,
    scene: String,
    scene_file: String,
    /// The manifest's hash of the scene.
    scene_hash: String,
    /// The series' rows so far.
    rows: Vec<ciborium::Value>,
}

impl<'a> Recorder<'a> {
    /// Makes the output folder `out`.
    fn create(
        out: &'a Path,
        total: usize,
        progress: &'a mut dyn FnMut(&StepProgress),
        stop: &'a Stop,
    ) -> Result<Self, RunError> {
        std::fs::create_dir_all(out).map_err(|source| RunError::Folder {
            path: out.to_path_buf(),
            source,
        })?;
        Ok(Self {
            out,
            pvd: PvdWriter::new(out.join(output::PVD_FILE)),
            series: None,
            failure: None,
            pictures: Vec::new(),
            last_frame: None,
            total,
            progress,
            checkpoints: stop
                .checkpoints
                .as_ref()
                .map(|(every, scene, file, hash)| Checkpoints {
                    every: *every,
                    scene: scene.clone(),
                    scene_file: file.clone(),
                    scene_hash: hash.clone(),
                    rows: Vec::new(),
                }),
            stop,
        })
    }

    /// Continues the outputs of the run `resume` is a checkpoint of: its
    /// rows back in the series (the same bytes), its frames back in the
    /// collection. Returns the rows and the simulation to continue from.
    fn resume<R: SeriesRow + serde::Serialize + serde::de::DeserializeOwned, S>(
        &mut self,
        resume: Option<Checkpoint>,
    ) -> Result<(Vec<R>, Option<SavedSimulation<S>>), RunError>
    where
        S: serde::de::DeserializeOwned,
    {
        let Some(c) = resume else {
            return Ok((Vec::new(), None));
        };
        let bad = |what: String| {
            RunError::Resume(format!(
                "the checkpoint does not fit the scene '{}': {what}",
                c.scene
            ))
        };
        let rows: Vec<R> = c
            .rows
            .iter()
            .map(output::checkpoint::from_value)
            .collect::<Result<_, _>>()
            .map_err(bad)?;
        let saved: SavedSimulation<S> =
            output::checkpoint::from_value(&c.simulation).map_err(bad)?;
        for row in &rows {
            self.row(row)?;
            if let Some(k) = &mut self.checkpoints {
                k.rows.push(output::checkpoint::to_value(row).map_err(bad)?);
            }
        }
        for (time, file) in &c.frames {
            self.pvd.add(*time, file.clone())?;
        }
        self.pvd.write()?;
        Ok((rows, Some(saved)))
    }

    /// Keeps the first error of an output written during the run (and
    /// stops the run after this step: what follows could not be written).
    fn keep(&mut self, result: Result<(), output::OutputError>) {
        if let (Err(e), None) = (result, &self.failure) {
            self.failure = Some(e);
            self.stop.output_failed.store(true, Ordering::Relaxed);
        }
    }

    /// The series (created at the first row: its header names the model's
    /// other sets).
    fn row<R: SeriesRow>(&mut self, record: &R) -> Result<(), output::OutputError> {
        let other = record.energies().map_or(&[][..], |e| &e.other[..]);
        if self.series.is_none() {
            let typed = |c: Column| {
                if COUNT_COLUMNS.contains(&c.name.as_str()) {
                    c.counting()
                } else if c.name == "phase" {
                    c.labelled(crate::scenes::wound::PHASES)
                } else {
                    c
                }
            };
            let columns: Vec<Column> = R::REQUIRED
                .iter()
                .map(|&c| typed(Column::required(c)))
                .chain(
                    other
                        .iter()
                        .map(|(name, _)| Column::required(energy_column(name))),
                )
                .chain(R::OPTIONAL.iter().map(|&c| typed(Column::optional(c))))
                .collect();
            self.series = Some(SeriesWriter::create(
                self.out.join(output::SERIES_FILE),
                columns,
            )?);
        }
        let Some(series) = self.series.as_mut() else {
            return Ok(());
        };
        let mut values = record.values();
        let at = R::REQUIRED.len();
        // the energy of each set of the first row's model, by name (a set
        // missing from this step's model: an error, not a wrong column)
        let extra: Vec<Option<f64>> = series.columns()
            [at..at + (series.columns().len() - at - R::OPTIONAL.len())]
            .iter()
            .map(|c| {
                other
                    .iter()
                    .find(|(name, _)| energy_column(name) == c.name)
                    .map(|e| e.1)
            })
            .collect();
        values.splice(at..at, extra);
        series.row_with(&values)
    }

    fn finish(mut self) -> Result<Option<Frame>, RunError> {
        if let Some(series) = self.series.take() {
            let done = series.finish().map(|_| ());
            self.keep(done);
        }
        match self.failure {
            Some(e) => Err(e.into()),
            None => Ok(self.last_frame),
        }
    }
}

impl<R: SeriesRow + serde::Serialize, B: Body> StepObserver<R, B> for Recorder<'_> {
    fn converged(&mut self, tissue: &B, system: &System, state: &[f64], record: &R) {
        // one residual: its free part's norm for the progress, its fixed
        // part the supports' reactions
        let g = system.residual(state);
        let free = system.assembler().free();
        let mut x = vec![0.0; free.len()];
        free.gather(&g, &mut x);
        (self.progress)(&StepProgress {
            step: record.step(),
            total: self.total,
            iterations: record.iterations(),
            residual: x.iter().map(|v| v * v).sum::<f64>().sqrt(),
        });
        if self.failure.is_some() {
            return;
        }
        let mut frame = B::frame(tissue, system.model(), state, record.time());
        with_supports(&mut frame, system.reactions_from(&g));
        let step = record.step();
        let pictures: Vec<(&'static str, String)> = self
            .pictures
            .iter()
            .filter(|p| p.0 == step)
            .map(|p| (p.1, p.2.clone()))
            .collect();
        let every = self.stop.options.frames_every.unwrap_or(1);
        if step.is_multiple_of(every) || step >= self.total || !pictures.is_empty() {
            let written = self
                .pvd
                .write_frame(PvdWriter::frame_name("frame", step), &frame);
            self.keep(written.map(|_| ()));
        }
        for (stem, title) in pictures {
            let drawn = draw_tissue(self.out, stem, self.stop.options.formats, &frame, &title);
            self.keep(drawn);
        }
        self.last_frame = Some(frame);
    }

    fn completed(&mut self, record: &R) {
        if self.failure.is_none() {
            let written = self.row(record);
            self.keep(written);
        }
        if let Some(k) = &mut self.checkpoints {
            match output::checkpoint::to_value(record) {
                Ok(v) => k.rows.push(v),
                Err(what) => {
                    let path = self.out.join(output::CHECKPOINT_FILE);
                    self.keep(Err(output::OutputError::Invalid { path, what }));
                }
            }
        }
    }

    fn checkpoint_wanted(&self, step: usize) -> bool {
        self.failure.is_none()
            && self
                .checkpoints
                .as_ref()
                .is_some_and(|k| step.is_multiple_of(k.every))
    }

    fn checkpoint(&mut self, saved: SavedSimulation<B::Saved>) {
        let Some(k) = &self.checkpoints else {
            return;
        };
        let path = self.out.join(output::CHECKPOINT_FILE);
        let written = output::checkpoint::to_value(&saved)
            .map_err(|what| output::OutputError::Invalid {
                path: path.clone(),
                what,
            })
            .and_then(|simulation| {
                Checkpoint::new(
                    &k.scene,
                    &k.scene_file,
                    &k.scene_hash,
                    saved.step,
                    k.rows.clone(),
                    self.pvd.entries().to_vec(),
                    simulation,
                )
                .write(&path)
            });
        self.keep(written);
    }
}

/// The frame files of a run, as the summary lists them: a multiblock per
/// step and its pieces (`frame_000012.vtm`, `frame_000012_cells.vtu`, …).
const FRAME_FILES: &str = "frame_*.vtm, frame_*_*.vtu";

/// The picture of a tissue frame — of what the frame has: cells by area
/// change on a diverging map (white: unchanged), each network's bars by
/// tension with its own colour bar, ablated cells hatched, the wound ring
/// outlined.
fn tissue_figure<'a>(frame: &Frame, title: &'a str) -> TissueFigure<'a> {
    let has = |fields: &[output::Field], name: &str| fields.iter().any(|f| f.name == name);
    TissueFigure {
        title,
        cells: has(&frame.cell_fields, "area_change")
            .then(|| Colouring::centred("area_change", "cells: area change A/A0 − 1")),
        nodal_bars: has(&frame.nodal_bar_fields, "tension")
            .then(|| Colouring::new("tension", "nodal-bar tension (E/ℓ)")),
        vertex_bars: has(&frame.vertex_bar_fields, "tension")
            .then(|| Colouring::new("tension", "vertex-bar tension (E/ℓ)")),
        hatched: has(&frame.cell_fields, "ablated").then_some(Mark {
            field: "ablated",
            legend: "ablated cells",
        }),
        outlined: has(&frame.vertex_bar_fields, "wound_ring").then_some(Mark {
            field: "wound_ring",
            legend: "wound ring",
        }),
    }
}

/// Draws picture `stem` into `out` in every format of `formats`
/// (`draw` once per file).
fn draw_pictures(
    out: &Path,
    stem: &str,
    formats: ImageFormats,
    mut draw: impl FnMut(&Path) -> Result<(), output::OutputError>,
) -> Result<(), output::OutputError> {
    formats
        .files(stem)
        .iter()
        .try_for_each(|file| draw(&out.join(file)))
}

/// Draws picture `stem` of the tissue `frame` ([`tissue_figure`]) in
/// every format of `formats`.
fn draw_tissue(
    out: &Path,
    stem: &str,
    formats: ImageFormats,
    frame: &Frame,
    title: &str,
) -> Result<(), output::OutputError> {
    let figure = tissue_figure(frame, title);
    draw_pictures(out, stem, formats, |path| {
        output::plot_tissue(path, frame, &figure, output::DEFAULT_PLOT_SIZE).map(|_| ())
    })
}

/// Draws `energies.png` (and the other formats): the energy of each
/// network of `steps` (`(x, energies)`) over `x`, the events marked.
fn draw_energies<'s>(
    out: &Path,
    name: &str,
    formats: ImageFormats,
    x_label: &str,
    steps: impl Iterator<Item = (f64, &'s crate::tissue::Energies)>,
    events: &[(f64, &str)],
) -> Result<(), output::OutputError> {
    let energies = energy_series(steps);
    draw_pictures(out, "energies", formats, |path| {
        output::plot_series_with_events(
            path,
            &format!("Scene {name}: energy of each network"),
            x_label,
            "energy (E)",
            &energies,
            events,
            output::DEFAULT_PLOT_SIZE,
        )
    })
}

/// The energy of each network over `x`, for a picture: the networks whose
/// energy is not 0 throughout, the hooks' sets after the tissue's.
fn energy_series<'s>(
    steps: impl Iterator<Item = (f64, &'s crate::tissue::Energies)>,
) -> Vec<(String, Vec<(f64, f64)>)> {
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (x, e) in steps {
        let tissue = [
            ("nodal bars", e.nodal),
            ("vertex bars", e.vertex),
            ("cell areas", e.area),
            ("ξ-penalties", e.xi),
        ];
        let other = e.other.iter().map(|(name, v)| (name.as_str(), *v));
        for (name, v) in tissue.into_iter().chain(other) {
            match series.iter_mut().find(|s| s.0 == name) {
                Some(s) => s.1.push((x, v)),
                None => series.push((name.to_string(), vec![(x, v)])),
            }
        }
    }
    series.retain(|(_, points)| points.iter().any(|p| p.1 != 0.0));
    series
}

/// Adds to `frame` the supports of `system` at state `u`: the nodes with a
/// constrained component and their reaction vectors (`reaction`, the
/// residual there: the force the tissue exerts on the support).
fn with_supports(frame: &mut Frame, reactions: crate::system::Reactions) {
    let supports = reactions.by_node();
    let lift = |r: &[f64]| std::array::from_fn(|k| r.get(k).copied().unwrap_or(0.0));
    let reactions: Vec<[f64; 3]> = supports.iter().map(|(_, r)| lift(r)).collect();
    frame.supports = supports.iter().map(|&(i, _)| i as u32).collect();
    frame.support_fields = vec![
        output::Field::integer("node", frame.supports.iter().map(|&i| i as i32)),
        output::Field::vectors("reaction", &reactions),
    ];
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
    /// The run's estimated wall time: steps × [`TYPICAL_STEP_ITERATIONS`]
    /// × an iteration (s; outputs and remodelling not counted).
    pub seconds: f64,
}

/// Bytes per node a run needs at most, from docs/BENCHMARKS.md §6 and §9
/// (the peak of a solve over the nodes, with a margin of 1.5): a tissue in
/// the plane or on a surface (10⁵ cells: 1.0 GB), a 3D aggregate (10⁵
/// nodes: 7.7 GB; its factor grows faster than its nodes, so large
/// aggregates are estimated by their factor too).
const BYTES_PER_TISSUE_NODE: f64 = 15e3;
const BYTES_PER_AGGREGATE_NODE: f64 = 120e3;

/// The nodes of `scene`, from its parameters alone (no allocation).
fn scene_nodes(scene: &Scene) -> usize {
    let grid = |nx: usize, ny: usize| nx.saturating_add(1).saturating_mul(ny.saturating_add(1));
    match scene {
        Scene::Stretch(s) => s.centres.count(s.grid, s.grid_y.unwrap_or(s.grid)),
        Scene::Wound(w) => w.centres.count(w.grid, w.grid),
        Scene::Extension(e) => grid(e.nx, e.ny),
        Scene::Aggregate(a) => a.lattice.iter().fold(1usize, |n, &k| n.saturating_mul(k)),
    }
}

/// The memory `scene` is estimated to need (bytes), from its size.
pub fn memory_estimate(scene: &Scene) -> f64 {
    let per_node = match scene {
        Scene::Aggregate(_) => BYTES_PER_AGGREGATE_NODE,
        _ => BYTES_PER_TISSUE_NODE,
    };
    scene_nodes(scene) as f64 * per_node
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
fn check_disk(scene: &Scene, out: &Path, options: &RunOptions) -> Result<f64, RunError> {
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
fn check_memory(scene: &Scene, limit: Option<f64>) -> Result<f64, RunError> {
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
    use crate::pipeline::Protocol;
    use crate::pipeline::prepare;
    use crate::scenes::aggregate::AggregateProtocol;
    use crate::scenes::extension::ExtensionProtocol;
    use crate::scenes::stretch::StretchProtocol;
    use crate::scenes::wound::WoundProtocol;
    let memory = check_memory(scene, max_memory)?;
    let every = frames_interval(frames_every)?;
    // the most Newton iterations a step may take: every (sub-)step of a
    // cut to the deepest level failing but the last
    macro_rules! prepared {
        ($protocol:expr) => {{
            let mut protocol = $protocol;
            let sim = prepare(&mut protocol, &mut ())?;
            let solves = 2f64.powi(protocol.max_cuts() as i32 + 1) - 1.0;
            let budget = protocol.newton().max_iterations as f64 * solves;
            let iteration = iteration_seconds(&sim.system, &sim.state)?;
            (sim.tissue.nodes.len(), sim.system, budget, iteration)
        }};
    }
    let (nodes, system, step_iterations, iteration) = match scene {
        Scene::Stretch(s) if s.surface.is_plane() => prepared!(StretchProtocol::<2>::new(s)),
        Scene::Stretch(s) => prepared!(StretchProtocol::<3>::new(s)),
        Scene::Wound(w) => prepared!(WoundProtocol::new(w)),
        Scene::Extension(e) => prepared!(ExtensionProtocol::new(e)),
        Scene::Aggregate(a) => prepared!(AggregateProtocol::new(a)),
    };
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
        seconds: scene.steps() as f64 * TYPICAL_STEP_ITERATIONS * iteration,
    })
}

/// Newton iterations a step of the built-in scenes takes on average
/// (docs/BENCHMARKS.md: S5 3.4, S7 2–3, S8 2; more with remodelling storms
/// or cut steps) — the dry run's time estimate assumes this many.
pub const TYPICAL_STEP_ITERATIONS: f64 = 4.0;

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
}

/// What ends a run after its current step: an interruption, the time
/// limit, an output that could not be written.
struct Stop {
    options: RunOptions,
    /// Checkpoints: every how many steps, the scene's label, file and hash.
    checkpoints: Option<(usize, String, String, String)>,
    started: Instant,
    output_failed: AtomicBool,
    /// Why the run stopped, and after which step.
    stopped: std::sync::Mutex<Option<(StopReason, usize)>>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum StopReason {
    Interrupted,
    TimeLimit(f64),
    OutputFailed,
}

impl Stop {
    fn new(options: &RunOptions) -> Self {
        Self {
            options: options.clone(),
            checkpoints: None,
            started: Instant::now(),
            output_failed: AtomicBool::new(false),
            stopped: std::sync::Mutex::new(None),
        }
    }

    /// Whether the run stops after `step`.
    fn check(&self, step: usize) -> ControlFlow<()> {
        let interrupted = self
            .options
            .interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed));
        let reason = if self.output_failed.load(Ordering::Relaxed) {
            Some(StopReason::OutputFailed)
        } else if interrupted {
            Some(StopReason::Interrupted)
        } else {
            self.options
                .time_limit
                .filter(|&t| self.started.elapsed().as_secs_f64() >= t)
                .map(StopReason::TimeLimit)
        };
        match reason {
            Some(r) => {
                if let Ok(mut s) = self.stopped.lock() {
                    *s = Some((r, step));
                }
                ControlFlow::Break(())
            }
            None => ControlFlow::Continue(()),
        }
    }

    fn stopped(&self) -> Option<(StopReason, usize)> {
        self.stopped.lock().ok().and_then(|s| *s)
    }
}

/// The user's hooks, and the stop checked after every step.
struct Guarded<'a> {
    hooks: &'a mut dyn SceneHooks,
    stop: &'a Stop,
}

macro_rules! guarded_hooks {
    ($body:ty) => {
        impl Hooks<$body> for Guarded<'_> {
            fn add_elements(
                &mut self,
                tissue: &$body,
                state: &[f64],
                model: &mut Model,
            ) -> Result<(), HookError> {
                Hooks::<$body>::add_elements(self.hooks, tissue, state, model)
            }

            fn after_step(
                &mut self,
                step: usize,
                tissue: &$body,
                system: &crate::system::System,
                state: &[f64],
            ) -> ControlFlow<()> {
                Hooks::<$body>::after_step(self.hooks, step, tissue, system, state)?;
                self.stop.check(step)
            }
        }
    };
}

guarded_hooks!(crate::tissue::Tissue);
guarded_hooks!(crate::tissue::Tissue<3>);
guarded_hooks!(crate::aggregate::Aggregate);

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
/// nothing. Returns the scene as a scene file ([`scene_template`]).
pub fn preflight(
    name: &str,
    scene: &Scene,
    out: &Path,
    options: &RunOptions,
) -> Result<Option<String>, RunError> {
    check_memory(scene, options.max_memory)?;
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

/// Continues the run in folder `out` from its checkpoint
/// (`checkpoint.cbor`, written with [`RunOptions::checkpoint_every`]),
/// `extend` steps longer than the folder's scene (added to the last phase:
/// a stretch's hold, a wound's healing) — a failed, killed or finished
/// run. What cannot be resumed ([`resumed_scene`]) is refused before the
/// folder is touched. The folder is taken back ([`RunDir::resume`]): the
/// frames after the checkpoint's step go, the series and the collection
/// are rewritten from the checkpoint, and the steps after it run as the
/// uninterrupted run would have run them: its series, summary (wall times
/// aside) and frames are bitwise those of a run of the extended scene from
/// the start.
pub fn resume_run(
    out: &Path,
    extend: usize,
    hooks: &mut dyn SceneHooks,
    mut progress: impl FnMut(&StepProgress),
    options: &RunOptions,
) -> Result<RunSummary, RunError> {
    let checkpoint = Checkpoint::read(&out.join(output::CHECKPOINT_FILE))?;
    let scene = resumed_scene(out, &checkpoint, extend)?;
    let name = checkpoint.scene.clone();
    let template = preflight(&name, &scene, out, options)?;
    let dir = RunDir::resume(out, &name, &format!("{scene:?}"), checkpoint.step)?;
    run_in(
        &name,
        &scene,
        template,
        dir,
        hooks,
        &mut progress,
        options,
        Some(checkpoint),
    )
}

/// The steps of a scene's last phase, the ones `resume --extend` adds to
/// (a stretch's hold, a wound's healing; `None`: a scene without one).
fn last_phase(scene: &mut Scene) -> Option<&mut usize> {
    match scene {
        Scene::Stretch(s) => Some(&mut s.hold_steps),
        Scene::Wound(w) => Some(&mut w.heal_steps),
        _ => None,
    }
}

/// The scene a resume of the run in `out` from `checkpoint` runs: the
/// folder's — its `scene.toml` (a run extended before is as long as it
/// became; the checkpoint's scene when the folder has none written by a
/// run) — `extend` steps longer. Refused, with the cause: a checkpoint of
/// another run (its scene differs from the folder's but for a shorter last
/// phase, or from the one the folder's manifest names), and a resume with
/// nothing to run (a complete run not extended, or no step after the
/// checkpoint's).
fn resumed_scene(out: &Path, checkpoint: &Checkpoint, extend: usize) -> Result<Scene, RunError> {
    let refuse = |why: String| Err(RunError::Resume(format!("{}: {why}", out.display())));
    let parse = |text: &str, what: &str| {
        crate::scene_file::parse(text, what).map_err(|e| RunError::Resume(format!("{what}: {e}")))
    };
    let saved = parse(&checkpoint.scene_file, "the checkpoint's scene")?;
    if output::run_dir::fnv1a(&format!("{saved:?}")) != checkpoint.scene_hash {
        return refuse(format!(
            "{}: its scene file does not read back as the scene it was written of (nothing was changed)",
            output::CHECKPOINT_FILE
        ));
    }
    let file = out.join(output::SCENE_FILE);
    let mut scene = if output::run_dir::written_scene_file(&file) {
        let text = std::fs::read_to_string(&file).map_err(|source| {
            RunError::Output(output::OutputError::Io {
                path: file.clone(),
                source,
            })
        })?;
        parse(&text, &file.display().to_string())?
    } else {
        saved.clone()
    };
    // the folder's scene is the checkpoint's, its last phase as long or
    // longer
    let mut expected = saved;
    if let (Some(theirs), Some(ours)) = (last_phase(&mut expected), last_phase(&mut scene)) {
        *theirs = (*theirs).max(*ours);
    }
    if format!("{expected:?}") != format!("{scene:?}") {
        return refuse(format!(
            "{} is not of this folder's run: its scene is not the one of {} (nothing was changed)",
            output::CHECKPOINT_FILE,
            output::SCENE_FILE
        ));
    }
    let manifest: Option<output::Manifest> =
        match std::fs::read_to_string(out.join(output::MANIFEST_FILE)) {
            Ok(text) => Some(serde_json::from_str(&text).map_err(|e| {
                RunError::Resume(format!(
                    "{}: {e}",
                    out.join(output::MANIFEST_FILE).display()
                ))
            })?),
            Err(_) => None,
        };
    if let Some(m) = &manifest {
        if m.scene_hash != output::run_dir::fnv1a(&format!("{scene:?}")) {
            return refuse(format!(
                "{} is not of this folder's run: its scene is not the one {} names (nothing was changed)",
                output::CHECKPOINT_FILE,
                output::MANIFEST_FILE
            ));
        }
        if m.status == "complete" && extend == 0 {
            return refuse(format!(
                "the run is complete ({} steps): nothing to continue (--extend N adds N steps)",
                scene.steps()
            ));
        }
    }
    match last_phase(&mut scene) {
        Some(steps) => *steps = steps.saturating_add(extend),
        None if extend > 0 => {
            return Err(RunError::Resume(
                "--extend: only a stretch (its hold) or a wound (its healing) can be extended"
                    .into(),
            ));
        }
        None => {}
    }
    if checkpoint.step >= scene.steps() {
        return refuse(format!(
            "the checkpoint is of step {}, the scene has {} steps: nothing to continue (--extend N adds N steps)",
            checkpoint.step,
            scene.steps()
        ));
    }
    Ok(scene)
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
    let mut guarded = Guarded { hooks, stop: &stop };
    let hooks: &mut dyn SceneHooks = &mut guarded;
    let p = progress;
    let r = resume;
    let mut result = match scene {
        Scene::Stretch(s) => run_stretch_scene(&stop, name, s, out, hooks, p, r),
        Scene::Wound(w) => run_wound_scene(&stop, name, w, out, hooks, p, r),
        Scene::Extension(e) => run_extension_scene(&stop, name, e, out, hooks, p, r),
        Scene::Aggregate(a) => match r {
            None => run_aggregate_scene(&stop, name, a, out, hooks, p),
            Some(_) => Err(RunError::Resume(AGGREGATE_CHECKPOINTS.into())),
        },
    };
    match (stop.stopped(), &result) {
        (Some((StopReason::Interrupted, step)), Ok(_)) => {
            result = Err(RunError::Interrupted { step })
        }
        (Some((StopReason::TimeLimit(seconds), step)), Ok(_)) => {
            result = Err(RunError::TimeLimit { seconds, step })
        }
        _ => {}
    }
    if let (Ok(summary), Some(_)) = (&mut result, &scene_file) {
        summary.files.insert(0, output::SCENE_FILE.to_string());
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

/// What a 3D aggregate cannot do yet.
const AGGREGATE_CHECKPOINTS: &str =
    "checkpoints of a 3D aggregate are not supported yet (its tetrahedralisation is not saved)";

/// Whether a checkpoint of `scene` can keep it as its scene file
/// `template` (which must give the scene back exactly): an error for a
/// scene that cannot be checkpointed.
fn checkpointable(scene: &Scene, every: usize, template: &Option<String>) -> Result<(), RunError> {
    let refuse = |why: String| Err(RunError::Resume(format!("--checkpoint-every: {why}")));
    if every == 0 {
        return refuse("the interval must be ≥ 1 step".into());
    }
    if matches!(scene, Scene::Aggregate(_)) {
        return refuse(AGGREGATE_CHECKPOINTS.into());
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

/// The stretch scene `scene`, labelled `name`: `reaction.png` and
/// `tissue_final.png` (cells coloured by area change) besides the series,
/// summary and frames.
fn run_stretch_scene(
    stop: &Stop,
    name: &str,
    scene: &Stretch,
    out: &Path,
    hooks: &mut dyn SceneHooks,
    progress: &mut dyn FnMut(&StepProgress),
    resume: Option<Checkpoint>,
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut recorder = Recorder::create(out, scene.steps + scene.hold_steps, progress, stop)?;
    let r = &mut recorder;
    let (mut steps, (done, stages)) = if scene.surface.is_plane() {
        let (rows, saved) = r.resume(resume)?;
        let run = pipeline::run_from(&mut StretchProtocol::<2>::new(scene), hooks, r, saved)?;
        let stages = StageTimes::of(&run);
        (rows, (run.steps, stages))
    } else {
        let (rows, saved) = r.resume(resume)?;
        let run = pipeline::run_from(&mut StretchProtocol::<3>::new(scene), hooks, r, saved)?;
        let stages = StageTimes::of(&run);
        (rows, (run.steps, stages))
    };
    steps.extend(done);
    let last_frame = recorder.finish()?;
    let surface = match scene.surface {
        Surface::Plane => "",
        Surface::HalfCylinder => " (half-cylinder, projected on the x–y plane)",
        Surface::TiltedPlane { .. } => " (tilted plane, projected on the x–y plane)",
    };
    let points: Vec<(f64, f64)> = steps
        .iter()
        .map(|s| {
            (
                if scene.hold_steps > 0 { s.time } else { s.u_x },
                s.reaction,
            )
        })
        .collect();
    let held = scene.hold_steps > 0;
    let x_label = if held {
        format!("time t (T; Δt = {})", scene.spec.dt)
    } else {
        "extension u_x (ℓ)".to_string()
    };
    // a held scene: the end of the ramp is an event
    let ramp_end = steps
        .get(scene.steps.wrapping_sub(1))
        .filter(|_| held)
        .map(|s| (s.time, "stretch held"));
    let events: Vec<(f64, &str)> = ramp_end.into_iter().collect();
    let formats = stop.options.formats;
    draw_pictures(out, "reaction", formats, |path| {
        output::plot_series_with_events(
            path,
            &format!("Scene {name}: total reaction on the pulled side"),
            &x_label,
            "reaction R_x (E/ℓ)",
            &[("R_x", points.clone())],
            &events,
            output::DEFAULT_PLOT_SIZE,
        )
    })?;
    let x = |s: &StretchStep| if held { s.time } else { s.u_x };
    let energies = steps.iter().map(|s| (x(s), &s.energies));
    draw_energies(out, name, formats, &x_label, energies, &events)?;
    if let Some(frame) = &last_frame {
        let title = format!("Scene {name}: final state{surface}");
        draw_tissue(out, "tissue_final", formats, frame, &title)?;
    }
    let summary = RunSummary {
        scene: name.to_string(),
        steps: steps.len(),
        seconds: started.elapsed().as_secs_f64(),
        peak_memory_bytes: process_peak_memory(),
        stages,
        newton_iterations: steps.iter().map(|s| s.iterations).sum(),
        factorizations: steps.iter().map(|s| s.factorizations).sum(),
        final_reaction: steps.last().map(|s| s.reaction),
        final_wound_ratio: None,
        healing_ring_tension: None,
        remodelling_events: steps.iter().map(|s| s.nodal_events + s.vertex_events).sum(),
        inversions: Inversions::of(steps.iter().map(|s| {
            let count = |n: Option<usize>| n.unwrap_or(0);
            (
                s.step,
                count(s.inverted_triangles),
                count(s.nonpositive_cells),
            )
        })),
        files: vec![
            output::SERIES_FILE.into(),
            output::SUMMARY_FILE.into(),
            output::PVD_FILE.into(),
            FRAME_FILES.into(),
        ]
        .into_iter()
        .chain(
            ["reaction", "energies", "tissue_final"]
                .iter()
                .flat_map(|s| formats.files(s)),
        )
        .collect(),
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

/// The wound scene `scene`, labelled `name`: `wound_ratio.png` (`r_A` vs
/// time) and pictures of the tissue at ablation, when the ring starts
/// contracting and at the end, cells coloured by area change, besides the
/// series (with the wound-area ratio and the ring tension), summary and
/// frames.
fn run_wound_scene(
    stop: &Stop,
    name: &str,
    scene: &WoundHealing,
    out: &Path,
    hooks: &mut dyn SceneHooks,
    progress: &mut dyn FnMut(&StepProgress),
    resume: Option<Checkpoint>,
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut recorder = Recorder::create(out, scene.steps(), progress, stop)?;
    let ablation = scene.contract_steps + 1;
    let ring = ablation + scene.ring_delay;
    let dt = scene.spec.dt;
    for (at, file, what) in [
        (ablation, "tissue_ablation", "ablated"),
        (ring, "tissue_ring", "ring contractility up"),
        (scene.steps(), "tissue_final", "end"),
    ] {
        let title = format!(
            "{name}, step {at} (t = {}, {what})",
            output::step_time(at, dt)
        );
        recorder.pictures.push((at, file, title));
    }
    let (mut rows, saved) = recorder.resume(resume)?;
    let mut run = pipeline::run_from(&mut WoundProtocol::new(scene), hooks, &mut recorder, saved)?;
    rows.append(&mut run.steps);
    run.steps = rows;
    recorder.finish()?;
    // r_A = 100 % at the ablation itself (the end of the contraction phase)
    let ablated_at = run.steps.iter().rfind(|s| s.phase == 0).map(|s| s.time);
    let ratio: Vec<(f64, f64)> = ablated_at
        .map(|t| (t, 100.0))
        .into_iter()
        .chain(
            run.steps
                .iter()
                .filter(|s| s.wound_ratio.is_finite())
                .map(|s| (s.time, 100.0 * s.wound_ratio)),
        )
        .collect();
    let ring_start = run
        .steps
        .iter()
        .find(|s| s.phase == 2)
        .map(|s| s.time)
        .unwrap_or(f64::NAN);
    let ring_label = format!("ring contractility ×{}", scene.ring_factor);
    let events: Vec<(f64, &str)> = [
        ablated_at.map(|t| (t, "ablation")),
        ring_start
            .is_finite()
            .then_some((ring_start, ring_label.as_str())),
    ]
    .into_iter()
    .flatten()
    .collect();
    let x_label = format!("time t (T; Δt = {})", scene.spec.dt);
    let formats = stop.options.formats;
    draw_pictures(out, "wound_ratio", formats, |path| {
        output::plot_series_with_events(
            path,
            &format!("Scene {name}: wound area after ablation"),
            &x_label,
            "wound-area ratio r_A = A_wound / A_wound(ablation) (%)",
            &[("r_A", ratio.clone())],
            &events,
            output::DEFAULT_PLOT_SIZE,
        )
    })?;
    let energies = run.steps.iter().map(|s| (s.time, &s.energies));
    draw_energies(out, name, formats, &x_label, energies, &events)?;
    let summary = RunSummary {
        scene: name.to_string(),
        steps: run.steps.len(),
        seconds: started.elapsed().as_secs_f64(),
        peak_memory_bytes: process_peak_memory(),
        stages: StageTimes::of(&run),
        newton_iterations: run.steps.iter().map(|s| s.iterations).sum(),
        factorizations: run.steps.iter().map(|s| s.factorizations).sum(),
        final_reaction: None,
        final_wound_ratio: run.steps.last().map(|s| s.wound_ratio),
        healing_ring_tension: crate::scenes::wound::mean_healing_ring_tension(&run.steps),
        remodelling_events: run.steps.iter().map(|s| s.events).sum(),
        inversions: Inversions::of(
            run.steps
                .iter()
                .map(|s| (s.step, s.inverted_triangles, s.nonpositive_cells)),
        ),
        files: vec![
            output::SERIES_FILE.into(),
            output::SUMMARY_FILE.into(),
            output::PVD_FILE.into(),
            FRAME_FILES.into(),
        ]
        .into_iter()
        .chain(
            [
                "wound_ratio",
                "energies",
                "tissue_ablation",
                "tissue_ring",
                "tissue_final",
            ]
            .iter()
            .flat_map(|s| formats.files(s)),
        )
        .collect(),
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

/// The extension scene `scene` (S1), labelled `name`: the series (step,
/// total force, mean displacement of the loaded side, neighbour changes,
/// Newton iterations), summary, frames (timed by the force) and
/// `force_displacement.png`.
fn run_extension_scene(
    stop: &Stop,
    name: &str,
    scene: &Extension,
    out: &Path,
    hooks: &mut dyn SceneHooks,
    progress: &mut dyn FnMut(&StepProgress),
    resume: Option<Checkpoint>,
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut recorder = Recorder::create(out, scene.steps, progress, stop)?;
    let (mut steps, saved) = recorder.resume(resume)?;
    let protocol = &mut ExtensionProtocol::new(scene);
    let run = pipeline::run_from(protocol, hooks, &mut recorder, saved)?;
    let stages = StageTimes::of(&run);
    steps.extend(run.steps);
    recorder.finish()?;
    let points: Vec<(f64, f64)> = steps.iter().map(|s| (s.displacement, s.force)).collect();
    draw_pictures(out, "force_displacement", stop.options.formats, |path| {
        output::plot_series(
            path,
            &format!(
                "Scene {name}: end force vs extension ({} topology)",
                if scene.remodel {
                    "Delaunay-updated"
                } else {
                    "frozen"
                }
            ),
            "mean x displacement of the loaded side (ℓ)",
            "total end force (E/ℓ)",
            &[("F", points.clone())],
            output::DEFAULT_PLOT_SIZE,
        )
    })?;
    let summary = RunSummary {
        scene: name.to_string(),
        steps: steps.len(),
        seconds: started.elapsed().as_secs_f64(),
        peak_memory_bytes: process_peak_memory(),
        stages,
        newton_iterations: steps.iter().map(|s| s.iterations).sum(),
        factorizations: steps.iter().map(|s| s.factorizations).sum(),
        final_reaction: steps.last().map(|s| s.force),
        final_wound_ratio: None,
        healing_ring_tension: None,
        remodelling_events: steps.iter().map(|s| s.events).sum(),
        inversions: None,
        files: vec![
            output::SERIES_FILE.into(),
            output::SUMMARY_FILE.into(),
            output::PVD_FILE.into(),
            FRAME_FILES.into(),
        ]
        .into_iter()
        .chain(stop.options.formats.files("force_displacement"))
        .collect(),
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

/// The aggregate scene `scene` (S2), labelled `name`: the series (step,
/// force, mean displacement of the loaded face, reaction, bar events,
/// bars, Newton iterations), summary, frames (bars, tetrahedra, Voronoi
/// cells; timed by the force) and `displacement.png` — the mean
/// displacement of the loaded face vs the force, with the 2D S1's of the
/// same topology update beside it.
fn run_aggregate_scene(
    stop: &Stop,
    name: &str,
    scene: &AggregateExtension,
    out: &Path,
    hooks: &mut dyn SceneHooks,
    progress: &mut dyn FnMut(&StepProgress),
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut recorder = Recorder::create(out, scene.steps, progress, stop)?;
    let run = run_aggregate_with_hooks(scene, hooks, &mut recorder)?;
    recorder.finish()?;
    let formats = stop.options.formats;
    let top = run
        .tissue
        .top_view(run.system.model(), &run.state, run.steps.len() as f64);
    let title = format!("Scene {name}: final state seen from +z");
    let figure = TissueFigure {
        title: &title,
        cells: Some(Colouring::centred(
            "strain",
            "hull triangles: mean bar strain",
        )),
        ..TissueFigure::default()
    };
    draw_pictures(out, "aggregate_final", formats, |path| {
        output::plot_tissue(path, &top, &figure, output::DEFAULT_PLOT_SIZE).map(|_| ())
    })?;
    let s1 = crate::scenes::extension::run_extension(&Extension::s1(scene.remodel.is_some()))?;
    // the force as a fraction of the final force: the ramp's fraction,
    // step / steps, when the final force is 0 (a ramp to no force)
    let relative = |points: Vec<(f64, f64)>| {
        let (end, n) = (points.last().map_or(1.0, |p| p.0), points.len() as f64);
        points
            .into_iter()
            .enumerate()
            .map(|(k, (f, d))| {
                if end == 0.0 {
                    ((k + 1) as f64 / n, d)
                } else {
                    (f / end, d)
                }
            })
            .collect::<Vec<_>>()
    };
    let s2: Vec<(f64, f64)> = relative(
        run.steps
            .iter()
            .map(|s| (s.force, s.displacement))
            .collect(),
    );
    let s1: Vec<(f64, f64)> = relative(s1.iter().map(|s| (s.force, s.displacement)).collect());
    draw_pictures(out, "displacement", formats, |path| {
        output::plot_series(
            path,
            &format!(
                "Scene {name}: loaded-face displacement vs force ({} topology), beside S1 (2D)",
                if scene.remodel.is_some() {
                    "Delaunay-updated"
                } else {
                    "frozen"
                }
            ),
            "force / final force",
            "mean x displacement of the loaded side (ℓ)",
            &[("S2 (3D)", s2.clone()), ("S1 (2D)", s1.clone())],
            output::DEFAULT_PLOT_SIZE,
        )
    })?;
    let summary = RunSummary {
        scene: name.to_string(),
        steps: run.steps.len(),
        seconds: started.elapsed().as_secs_f64(),
        peak_memory_bytes: process_peak_memory(),
        stages: StageTimes::of(&run),
        newton_iterations: run.steps.iter().map(|s| s.iterations).sum(),
        factorizations: run.steps.iter().map(|s| s.factorizations).sum(),
        final_reaction: run.steps.last().map(|s| s.reaction),
        final_wound_ratio: None,
        healing_ring_tension: None,
        remodelling_events: run.steps.iter().map(|s| s.events).sum(),
        inversions: None,
        files: vec![
            output::SERIES_FILE.into(),
            output::SUMMARY_FILE.into(),
            output::PVD_FILE.into(),
            FRAME_FILES.into(),
        ]
        .into_iter()
        .chain(
            ["displacement", "aggregate_final"]
                .iter()
                .flat_map(|s| formats.files(s)),
        )
        .collect(),
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

impl SeriesRow for AggregateStep {
    const REQUIRED: &'static [&'static str] = &[
        "step",
        "force",
        "displacement",
        "reaction",
        "nodal_events",
        "bars",
        "newton_iterations",
        "factorizations",
    ];
    const OPTIONAL: &'static [&'static str] = &[];

    fn values(&self) -> Vec<Option<f64>> {
        [
            self.step as f64,
            self.force,
            self.displacement,
            self.reaction,
            self.events as f64,
            self.bars as f64,
            self.iterations as f64,
            self.factorizations as f64,
        ]
        .into_iter()
        .map(Some)
        .collect()
    }

    fn step(&self) -> usize {
        self.step
    }

    fn iterations(&self) -> usize {
        self.iterations
    }

    /// The frames of S2 are timed by the force.
    fn time(&self) -> f64 {
        self.force
    }
}
