//! Running a built-in scene end to end: the time series, the summary, the
//! ParaView frames and the pictures a user looks at (spec §11).

use crate::output::{self, Column, PvdWriter, SeriesWriter, write_summary_json};
use crate::remodel::{MapNetworks, MapVariant, RestPolicy};
use crate::scenes::Scene;
use crate::scenes::extension::{Extension, run_extension_with};
use crate::scenes::pull::S3Material;
use crate::scenes::stretch::{Remodel, SceneError, Stretch, StretchStep, run_stretch_with};
use crate::scenes::wound::{WoundHealing, WoundStep, run_wound};
use std::path::{Path, PathBuf};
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
];

/// The scene `monolayer run` runs when none is named.
pub const DEFAULT_SCENE: &str = "s7";

/// The built-in scene a name stands for, of either kind.
pub fn builtin(name: &str) -> Option<Scene> {
    let remodel = |networks| {
        Some(Remodel {
            policy: RestPolicy::Refresh,
            map: Some((networks, MapVariant::Consistent)),
        })
    };
    let wound = match name {
        "s7" => Some(WoundHealing::s7(10, 5, remodel(MapNetworks::Split))),
        "s7-full" => Some(WoundHealing::s7(10, 5, remodel(MapNetworks::Full))),
        "s7-fixed" => Some(WoundHealing::s7(10, 5, None)),
        "s7-large" => Some(WoundHealing::s7(20, 7, None)),
        _ => None,
    };
    match (wound, name) {
        (Some(w), _) => Some(Scene::Wound(w)),
        (None, "s1") => Some(Scene::Extension(Extension::s1(false))),
        (None, "s1-remodel") => Some(Scene::Extension(Extension::s1(true))),
        _ => scene(name).map(Scene::Stretch),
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
        _ => return None,
    })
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
    /// Of which remodelling (s).
    pub remodel_seconds: f64,
    /// Newton iterations in all.
    pub newton_iterations: usize,
    /// The final reaction (0 for a clamped wound scene).
    pub final_reaction: f64,
    /// The final wound-area ratio `r_A` (wound scenes only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub final_wound_ratio: Option<f64>,
    /// Remodelling events in all.
    pub remodelling_events: usize,
    /// The files written.
    pub files: Vec<String>,
}

const COLUMNS: &[&str] = &[
    "step",
    "time",
    "u_x",
    "reaction",
    "energy_nodal",
    "energy_vertex",
    "energy_area",
    "energy_xi",
    "newton_iterations",
    "e_nodal",
    "e_vertex",
    "max_area_change",
    "mean_area_change",
    "nodal_events",
    "vertex_events",
    "cuts",
];

fn row(s: &StretchStep) -> Vec<Option<f64>> {
    let e = &s.energies;
    let mut v: Vec<Option<f64>> = [
        s.step as f64,
        s.time,
        s.u_x,
        s.reaction,
        e.nodal,
        e.vertex,
        e.area,
        e.xi,
        s.iterations as f64,
        s.e_nodal,
        s.e_vertex,
        s.max_area_change,
        s.mean_area_change,
        s.nodal_events as f64,
        s.vertex_events as f64,
        f64::from(s.cuts),
    ]
    .into_iter()
    .map(Some)
    .collect();
    v.push(s.map.as_ref().map(|m| m.error_before));
    v.push(s.map.as_ref().map(|m| m.error_after));
    v
}

/// Runs scene `name`, writing into `out`: `series.csv`, `summary.json`,
/// `frames.pvd` with one `.vtu` per step, `reaction.png` and
/// `tissue_final.png` (cells coloured by area change).
pub fn run_scene(
    name: &str,
    out: &Path,
    progress: impl FnMut(usize, usize),
) -> Result<RunSummary, RunError> {
    match builtin(name).ok_or_else(|| RunError::UnknownScene(name.to_string()))? {
        Scene::Stretch(scene) => run_stretch_scene(name, &scene, out, progress),
        Scene::Wound(scene) => run_wound_scene(name, &scene, out, progress),
        Scene::Extension(scene) => run_extension_scene(name, &scene, out, progress),
    }
}

/// Runs `scene` (a built-in or one read from a file), labelled `name` in
/// titles and the summary, writing the same outputs as [`run_scene`].
pub fn run_stretch_scene(
    name: &str,
    scene: &Stretch,
    out: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut frames = Frames::create(out)?;
    let mut last_frame = None;
    let total = scene.steps + scene.hold_steps;
    let run = run_stretch_with(scene, &mut |tissue, model, u, step| {
        last_frame = frames.write(tissue.frame(model, u, step.time), step.step);
        progress(step.step, total);
    })?;
    frames.finish()?;
    write_series(
        out,
        COLUMNS,
        &["map_error_before", "map_error_after"],
        run.steps.iter().map(row),
    )?;
    let points: Vec<(f64, f64)> = run
        .steps
        .iter()
        .map(|s| {
            (
                if scene.hold_steps > 0 { s.time } else { s.u_x },
                s.reaction,
            )
        })
        .collect();
    let x_label = if scene.hold_steps > 0 {
        "time"
    } else {
        "extension u_x (cell spacings)"
    };
    output::plot_series(
        out.join("reaction.png"),
        &format!("Scene {name}: total reaction on the pulled side"),
        x_label,
        "reaction R_x (force units)",
        &[("R_x", points)],
        output::DEFAULT_PLOT_SIZE,
    )?;
    if let Some(frame) = &last_frame {
        output::plot_frame(
            out.join("tissue_final.png"),
            frame,
            Some("area_change"),
            &format!("Scene {name}: final state, cells coloured by area change A/A0 − 1"),
            output::DEFAULT_PLOT_SIZE,
        )?;
    }
    let summary = RunSummary {
        scene: name.to_string(),
        steps: run.steps.len(),
        seconds: started.elapsed().as_secs_f64(),
        remodel_seconds: run.remodel_seconds,
        newton_iterations: run.steps.iter().map(|s| s.iterations).sum(),
        final_reaction: run.steps.last().map_or(0.0, |s| s.reaction),
        final_wound_ratio: None,
        remodelling_events: run
            .steps
            .iter()
            .map(|s| s.nodal_events + s.vertex_events)
            .sum(),
        files: vec![
            output::SERIES_FILE.into(),
            output::SUMMARY_FILE.into(),
            output::PVD_FILE.into(),
            "frame_*.vtu".into(),
            "reaction.png".into(),
            "tissue_final.png".into(),
        ],
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

const WOUND_COLUMNS: &[&str] = &[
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
    "e_nodal",
    "e_vertex",
    "remodelling_events",
];

fn wound_row(s: &WoundStep) -> Vec<Option<f64>> {
    let e = &s.energies;
    let mut v: Vec<Option<f64>> = [
        s.step as f64,
        s.time,
        f64::from(s.phase),
        s.wound_area,
        s.ring_tension,
        e.nodal,
        e.vertex,
        e.area,
        e.xi,
        s.iterations as f64,
        s.e_nodal,
        s.e_vertex,
        s.events as f64,
    ]
    .into_iter()
    .map(Some)
    .collect();
    // no wound before ablation: empty cells, not NaN
    v.push(s.wound_ratio.is_finite().then_some(s.wound_ratio));
    v.push(s.map.as_ref().map(|m| m.error_before));
    v.push(s.map.as_ref().map(|m| m.error_after));
    v
}

/// Runs the wound scene `scene`, labelled `name`, writing into `out`:
/// `series.csv` (with the wound-area ratio and the ring tension),
/// `summary.json`, `frames.pvd` with one `.vtu` per step,
/// `wound_ratio.png` (`r_A` vs time) and pictures of the tissue at
/// ablation, when the ring starts contracting and at the end, cells
/// coloured by area change.
pub fn run_wound_scene(
    name: &str,
    scene: &WoundHealing,
    out: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut frames = Frames::create(out)?;
    let ablation = scene.contract_steps + 1;
    let ring = ablation + scene.ring_delay;
    let pictures = [
        (ablation, "tissue_ablation.png", "ablated"),
        (ring, "tissue_ring.png", "ring contractility up"),
        (scene.steps(), "tissue_final.png", "end"),
    ];
    let total = scene.steps();
    let run = run_wound(scene, &mut |tissue, model, u, step| {
        let frame = frames.write(tissue.frame(model, u, step.time), step.step);
        for (at, file, what) in pictures {
            if let (true, Some(frame)) = (step.step == at, &frame) {
                let title = format!(
                    "{name}, step {at} (t = {:.2}, {what}): cells coloured by A/A0 − 1",
                    step.time
                );
                frames.keep(output::plot_frame(
                    out.join(file),
                    frame,
                    Some("area_change"),
                    &title,
                    output::DEFAULT_PLOT_SIZE,
                ));
            }
        }
        progress(step.step, total);
    })?;
    frames.finish()?;
    write_series(
        out,
        WOUND_COLUMNS,
        &["wound_ratio", "map_error_before", "map_error_after"],
        run.steps.iter().map(wound_row),
    )?;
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
    output::plot_series(
        out.join("wound_ratio.png"),
        &format!(
            "Scene {name}: wound area after ablation (ring contractility ×{} from t = {ring_start:.2})",
            scene.ring_factor
        ),
        &format!("time t (time units; Δt = {})", scene.spec.dt),
        "wound-area ratio r_A = A_wound / A_wound(ablation) (%)",
        &[("r_A", ratio)],
        output::DEFAULT_PLOT_SIZE,
    )?;
    let summary = RunSummary {
        scene: name.to_string(),
        steps: run.steps.len(),
        seconds: started.elapsed().as_secs_f64(),
        remodel_seconds: run.remodel_seconds,
        newton_iterations: run.steps.iter().map(|s| s.iterations).sum(),
        final_reaction: 0.0,
        final_wound_ratio: run.steps.last().map(|s| s.wound_ratio),
        remodelling_events: run.steps.iter().map(|s| s.events).sum(),
        files: vec![
            output::SERIES_FILE.into(),
            output::SUMMARY_FILE.into(),
            output::PVD_FILE.into(),
            "frame_*.vtu".into(),
            "wound_ratio.png".into(),
            "tissue_ablation.png".into(),
            "tissue_ring.png".into(),
            "tissue_final.png".into(),
        ],
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

/// Runs the extension scene `scene` (S1), labelled `name`, writing into
/// `out`: `series.csv` (step, total force, mean displacement of the loaded
/// side, neighbour changes, Newton iterations), `summary.json`,
/// `frames.pvd` with one `.vtu` per step (its time: the force) and
/// `force_displacement.png`.
pub fn run_extension_scene(
    name: &str,
    scene: &Extension,
    out: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<RunSummary, RunError> {
    let started = Instant::now();
    let mut frames = Frames::create(out)?;
    let steps = run_extension_with(scene, &mut |tissue, model, u, step| {
        frames.write(tissue.frame(model, u, step.force), step.step);
        progress(step.step, scene.steps);
    })?;
    frames.finish()?;
    write_series(
        out,
        &[
            "step",
            "force",
            "displacement",
            "nodal_events",
            "newton_iterations",
        ],
        &[],
        steps.iter().map(|s| {
            [
                s.step as f64,
                s.force,
                s.displacement,
                s.events as f64,
                s.iterations as f64,
            ]
            .into_iter()
            .map(Some)
            .collect()
        }),
    )?;
    output::plot_series(
        out.join("force_displacement.png"),
        &format!(
            "Scene {name}: end force vs extension ({} topology)",
            if scene.remodel {
                "Delaunay-updated"
            } else {
                "frozen"
            }
        ),
        "mean x displacement of the loaded side (cell spacings)",
        "total end force (force units)",
        &[(
            "F",
            steps.iter().map(|s| (s.displacement, s.force)).collect(),
        )],
        output::DEFAULT_PLOT_SIZE,
    )?;
    let summary = RunSummary {
        scene: name.to_string(),
        steps: steps.len(),
        seconds: started.elapsed().as_secs_f64(),
        remodel_seconds: 0.0,
        newton_iterations: steps.iter().map(|s| s.iterations).sum(),
        final_reaction: steps.last().map_or(0.0, |s| s.force),
        final_wound_ratio: None,
        remodelling_events: steps.iter().map(|s| s.events).sum(),
        files: vec![
            output::SERIES_FILE.into(),
            output::SUMMARY_FILE.into(),
            output::PVD_FILE.into(),
            "frame_*.vtu".into(),
            "force_displacement.png".into(),
        ],
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

/// The ParaView frames of a run, written as it goes (a `.vtu` per converged
/// step in a `.pvd` collection); the first write error is kept, later
/// frames skipped, and the error returned by [`Frames::finish`].
struct Frames {
    pvd: PvdWriter,
    failure: Option<output::OutputError>,
}

impl Frames {
    /// Makes the output folder `out`.
    fn create(out: &Path) -> Result<Self, RunError> {
        std::fs::create_dir_all(out).map_err(|source| RunError::Folder {
            path: out.to_path_buf(),
            source,
        })?;
        Ok(Self {
            pvd: PvdWriter::new(out.join(output::PVD_FILE)),
            failure: None,
        })
    }

    /// Writes `frame` as step `step`; hands it back unless writing failed
    /// (now or before).
    fn write(&mut self, frame: output::Frame, step: usize) -> Option<output::Frame> {
        if self.failure.is_some() {
            return None;
        }
        let written = self
            .pvd
            .write_frame(PvdWriter::frame_name("frame", step), &frame);
        self.keep(written.map(|_| ()));
        self.failure.is_none().then_some(frame)
    }

    /// Keeps the first error of another output written during the run.
    fn keep(&mut self, result: Result<(), output::OutputError>) {
        if let (Err(e), None) = (result, &self.failure) {
            self.failure = Some(e);
        }
    }

    fn finish(self) -> Result<(), RunError> {
        self.failure.map_or(Ok(()), |e| Err(e.into()))
    }
}

/// Writes `series.csv` in `out` after the run (a step's remodelling events
/// are known only after the observer has seen its converged state).
fn write_series(
    out: &Path,
    required: &[&str],
    optional: &[&str],
    rows: impl Iterator<Item = Vec<Option<f64>>>,
) -> Result<(), RunError> {
    let columns: Vec<Column> = required
        .iter()
        .map(|&c| Column::required(c))
        .chain(optional.iter().map(|&c| Column::optional(c)))
        .collect();
    let mut series = SeriesWriter::create(out.join(output::SERIES_FILE), columns)?;
    for row in rows {
        series.row_with(&row)?;
    }
    series.finish()?;
    Ok(())
}
