//! Running a built-in scene end to end: the time series, the summary, the
//! ParaView frames and the pictures a user looks at (spec §11).

use crate::output::{self, Column, PvdWriter, SeriesWriter, write_summary_json};
use crate::remodel::{MapNetworks, MapVariant, RestPolicy};
use crate::scenes::stretch::{Remodel, SceneError, Stretch, StretchStep, run_stretch_with};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The built-in scenes: name and what it is.
pub const SCENES: &[(&str, &str)] = &[
    (
        "s5",
        "S5 hybrid stretch: 81 cells, k_D = 10 k_V, λ_A = 5 max(k), 30 % in 60 steps, fixed topology (default)",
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
];

/// The scene a name stands for.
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
    /// The final reaction.
    pub final_reaction: f64,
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
    let scene = scene(name).ok_or_else(|| RunError::UnknownScene(name.to_string()))?;
    run_stretch_scene(name, &scene, out, progress)
}

/// Runs `scene` (a built-in or one read from a file), labelled `name` in
/// titles and the summary, writing the same outputs as [`run_scene`].
pub fn run_stretch_scene(
    name: &str,
    scene: &Stretch,
    out: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<RunSummary, RunError> {
    std::fs::create_dir_all(out).map_err(|source| RunError::Folder {
        path: out.to_path_buf(),
        source,
    })?;
    let started = Instant::now();
    let mut columns: Vec<Column> = COLUMNS.iter().map(|&c| Column::required(c)).collect();
    columns.push(Column::optional("map_error_before"));
    columns.push(Column::optional("map_error_after"));
    let mut series = SeriesWriter::create(out.join(output::SERIES_FILE), columns)?;
    let mut pvd = PvdWriter::new(out.join(output::PVD_FILE));
    let mut last_frame = None;
    let mut failure: Option<output::OutputError> = None;
    let total = scene.steps + scene.hold_steps;
    let run = run_stretch_with(scene, &mut |tissue, model, u, step| {
        if failure.is_some() {
            return;
        }
        let frame = tissue.frame(model, u, step.time);
        let result = series.row_with(&row(step)).and_then(|_| {
            pvd.write_frame(PvdWriter::frame_name("frame", step.step), &frame)
                .map(|_| ())
        });
        if let Err(e) = result {
            failure = Some(e);
        }
        last_frame = Some(frame);
        progress(step.step, total);
    })?;
    if let Some(e) = failure {
        return Err(e.into());
    }
    series.finish()?;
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
