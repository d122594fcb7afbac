//! The runner of each scene kind: its protocol run through the recorder,
//! then its pictures and its summary. A kind names its runner through the
//! run folder ([`Folder`], the [`RunFolder`] its `SceneKind::run_in`
//! sees); a kind outside the library runs through [`RunFolder::rows`].

use super::columns::{KindRow, SeriesRow};
use super::pictures::{draw_energies, draw_pictures, draw_tissue};
use super::recorder::{Keeping, Recorder};
use super::stop::Stop;
use super::{Inversions, RunError, RunSummary, StageTimes, StepProgress, process_peak_memory};
use crate::output::{self, Checkpoint, Colouring, TissueFigure, write_summary_json};
use crate::pipeline::{self, SceneHooks};
use crate::scenes::RunFolder;
use crate::scenes::aggregate::{AggregateExtension, run_aggregate_with_hooks};
use crate::scenes::extension::{Extension, ExtensionProtocol};
use crate::scenes::kind::{Row, RowObserver, RunRows};
use crate::scenes::stretch::{Stretch, StretchProtocol, StretchStep, Surface};
use crate::scenes::wound::{WoundHealing, WoundProtocol, WoundStep};
use std::path::Path;
use std::time::Instant;

/// A run folder taken for a run, as a kind sees it: the kind calls its
/// runner, which leaves the run's result here.
pub(super) struct Folder<'a> {
    pub(super) stop: &'a Stop,
    pub(super) name: &'a str,
    pub(super) out: &'a Path,
    /// The scene's steps in all.
    pub(super) steps: usize,
    pub(super) hooks: &'a mut dyn SceneHooks,
    pub(super) progress: &'a mut dyn FnMut(&StepProgress),
    /// The checkpoint the run continues from.
    pub(super) resume: Option<Checkpoint>,
    /// What the runner the kind called returned.
    pub(super) result: Option<Result<RunSummary, RunError>>,
}

impl RunFolder for Folder<'_> {
    fn stretch(&mut self, scene: &Stretch) {
        let (stop, name, out, resume) = (self.stop, self.name, self.out, self.resume.take());
        let run = run_stretch_scene(stop, name, scene, out, self.hooks, self.progress, resume);
        self.result = Some(run);
    }

    fn wound(&mut self, scene: &WoundHealing) {
        let (stop, name, out, resume) = (self.stop, self.name, self.out, self.resume.take());
        let run = run_wound_scene(stop, name, scene, out, self.hooks, self.progress, resume);
        self.result = Some(run);
    }

    fn extension(&mut self, scene: &Extension) {
        let (stop, name, out, resume) = (self.stop, self.name, self.out, self.resume.take());
        let run = run_extension_scene(stop, name, scene, out, self.hooks, self.progress, resume);
        self.result = Some(run);
    }

    fn aggregate(&mut self, scene: &AggregateExtension) {
        self.result = Some(match self.resume {
            None => run_aggregate_scene(
                self.stop,
                self.name,
                scene,
                self.out,
                self.hooks,
                self.progress,
            ),
            Some(_) => Err(RunError::Resume(
                crate::scenes::aggregate::NO_CHECKPOINTS.into(),
            )),
        });
    }

    fn rows(&mut self, columns: &'static [&'static str], run: &mut RunRows<'_>) {
        self.result = Some(
            if self.resume.is_some() || self.stop.checkpoints.is_some() {
                Err(RunError::Resume(format!(
                    "scene '{}' is of a kind registered outside the library, whose runs write no checkpoints: run it without --checkpoint-every",
                    self.name
                )))
            } else {
                run_kind_scene(self, columns, run)
            },
        );
    }
}

/// The recorder as a kind outside the library sees it: its rows written
/// under `step`, the kind's columns, `newton_iterations` and
/// `factorizations`.
struct KindRecorder<'r, 'a> {
    recorder: &'r mut Recorder<'a>,
    columns: Vec<&'static str>,
}

impl RowObserver for KindRecorder<'_, '_> {
    fn converged(
        &mut self,
        frame: output::Frame,
        system: &crate::system::System,
        state: &[f64],
        row: &Row,
    ) {
        let at = (row.step, row.iterations);
        self.recorder.step_converged(system, state, at, || frame);
    }

    fn completed(&mut self, row: &Row) {
        if !self.recorder.failed() {
            let columns = &self.columns;
            let written = self.recorder.row(&KindRow { row, columns });
            self.recorder.keep(written);
        }
    }
}

/// A scene of a kind outside the library run by `run` into `folder`: the
/// series (its `columns`), summary, frames and `tissue_final.png`.
fn run_kind_scene(
    folder: &mut Folder<'_>,
    columns: &'static [&'static str],
    run: &mut RunRows<'_>,
) -> Result<RunSummary, RunError> {
    let (stop, name, out) = (folder.stop, folder.name, folder.out);
    let started = Instant::now();
    let mut recorder = Recorder::create(out, folder.steps, folder.progress, stop)?;
    let all = std::iter::once("step")
        .chain(columns.iter().copied())
        .chain(["newton_iterations", "factorizations"])
        .collect();
    let mut observer = KindRecorder {
        recorder: &mut recorder,
        columns: all,
    };
    let run = run(folder.hooks, &mut observer)?;
    let rows = &run.rows;
    let (last_frame, limits) = recorder.finish()?;
    let formats = stop.options.formats;
    if let Some(frame) = &last_frame {
        let title = format!("Scene {name}: final state");
        let how = (formats, &stop.options.pictures);
        draw_tissue(out, "tissue_final", how, frame, &title, &limits)?;
    }
    let summary = RunSummary {
        scene: name.to_string(),
        steps: rows.len(),
        seconds: started.elapsed().as_secs_f64(),
        peak_memory_bytes: process_peak_memory(),
        stages: StageTimes::from_parts(
            (run.solve_seconds, run.remodel_seconds),
            rows.iter().map(|r| r.iterations).sum(),
            (run.remodelled_steps, run.remodel_times),
        ),
        newton_iterations: rows.iter().map(|r| r.iterations).sum(),
        factorizations: rows.iter().map(|r| r.factorizations).sum(),
        final_reaction: None,
        final_wound_ratio: None,
        healing_ring_tension: None,
        remodelling_events: 0,
        inversions: None,
        files: [
            output::SERIES_FILE,
            output::SUMMARY_FILE,
            output::PVD_FILE,
            FRAME_FILES,
        ]
        .into_iter()
        .map(String::from)
        .chain(formats.files("tissue_final"))
        .collect(),
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

/// The frame files of a run, as the summary lists them: a multiblock per
/// step and its pieces (`frame_000012.vtm`, `frame_000012_cells.vtu`, …).
const FRAME_FILES: &str = "frame_*.vtm, frame_*_*.vtu";

/// The step and time of the last of `rows` (a resume's rows from its
/// checkpoint).
fn last_row<R: SeriesRow>(rows: &[R]) -> Option<(usize, f64)> {
    rows.last().map(|r| (r.step(), r.time()))
}

/// The stretch scene `scene`, labelled `name`: `reaction.png` and
/// `tissue_final.png` (cells coloured by area change) besides the series,
/// summary and frames.
pub(super) fn run_stretch_scene(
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
    let (mut steps, saved) = recorder.resume(resume)?;
    let mut keeping = Keeping {
        recorder: &mut recorder,
        rows: Vec::new(),
    };
    let k = &mut keeping;
    let ran = if scene.surface.is_plane() {
        pipeline::run_from(&mut StretchProtocol::<2>::new(scene), hooks, k, saved).map(|run| {
            k.recorder
                .ended_at_checkpoint(&run.tissue, &run.system, &run.state, last_row(&steps));
            let stages = StageTimes::of(&run);
            (run.steps, stages)
        })
    } else {
        pipeline::run_from(&mut StretchProtocol::<3>::new(scene), hooks, k, saved).map(|run| {
            k.recorder
                .ended_at_checkpoint(&run.tissue, &run.system, &run.state, last_row(&steps));
            let stages = StageTimes::of(&run);
            (run.steps, stages)
        })
    };
    let (done, stages) = match ran {
        Ok(done) => done,
        Err(e) => {
            // a failed run: its pictures from the steps it has (best
            // effort: the run's own error is the one to report)
            steps.append(&mut keeping.rows);
            recorder.redraw_pictures();
            let e = RunError::from(e);
            let failed = Some(e.step().unwrap_or(steps.len() + 1));
            let _ = draw_stretch_series((stop, name, failed), scene, out, &steps);
            return Err(e);
        }
    };
    steps.extend(done);
    let (last_frame, limits) = recorder.finish()?;
    let surface = match scene.surface {
        Surface::Plane => "",
        Surface::HalfCylinder => " (half-cylinder, projected on the x–y plane)",
        Surface::TiltedPlane { .. } => " (tilted plane, projected on the x–y plane)",
    };
    draw_stretch_series((stop, name, None), scene, out, &steps)?;
    let formats = stop.options.formats;
    if let Some(frame) = &last_frame {
        let title = format!("Scene {name}: final state{surface}");
        let how = (formats, &stop.options.pictures);
        draw_tissue(out, "tissue_final", how, frame, &title, &limits)?;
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

/// `reaction.png` (the reaction over the extension, or over time for a
/// held scene, the end of the ramp marked) and `energies.png` of the
/// stretch scene `scene`'s `steps` (all of a run, or those a failed run
/// completed, its titles saying where it `failed`).
fn draw_stretch_series(
    (stop, name, failed): (&Stop, &str, Option<usize>),
    scene: &Stretch,
    out: &Path,
    steps: &[StretchStep],
) -> Result<(), output::OutputError> {
    let held = scene.hold_steps > 0;
    let (minutes, x_label) = if held {
        stop.options.pictures.time_axis(scene.spec.dt)
    } else {
        (1.0, "extension u_x (ℓ)".to_string())
    };
    let x = |s: &StretchStep| if held { minutes * s.time } else { s.u_x };
    let points: Vec<(f64, f64)> = steps.iter().map(|s| (x(s), s.reaction)).collect();
    // a held scene: the end of the ramp is an event
    let ramp_end = steps
        .get(scene.steps.wrapping_sub(1))
        .filter(|_| held)
        .map(|s| (minutes * s.time, "stretch held"));
    let events: Vec<(f64, &str)> = ramp_end.into_iter().collect();
    let formats = stop.options.formats;
    let canvas = stop.options.pictures.style.series();
    let name = match failed {
        Some(step) => format!("{name} (failed at step {step})"),
        None => name.to_string(),
    };
    draw_pictures(out, "reaction", formats, |path| {
        output::plot_series_with_events(
            path,
            &format!("Scene {name}: total reaction on the pulled side"),
            &x_label,
            "reaction R_x (E/ℓ)",
            &[("R_x", points.clone())],
            &events,
            canvas,
        )
    })?;
    let energies = steps.iter().map(|s| (x(s), &s.energies));
    draw_energies(out, &name, (formats, canvas), &x_label, energies, &events)
}

/// The wound scene `scene`, labelled `name`: `wound_ratio.png` (`r_A` vs
/// time) and pictures of the tissue at ablation, when the ring starts
/// contracting and at the end, cells coloured by area change, besides the
/// series (with the wound-area ratio and the ring tension), summary and
/// frames.
pub(super) fn run_wound_scene(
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
        recorder.pictures.push((at, file.to_string(), title));
    }
    let (mut rows, saved) = recorder.resume(resume)?;
    let mut keeping = Keeping {
        recorder: &mut recorder,
        rows: Vec::new(),
    };
    let ran = pipeline::run_from(&mut WoundProtocol::new(scene), hooks, &mut keeping, saved);
    let mut run = match ran {
        Ok(run) => run,
        Err(e) => {
            // a failed run: its pictures from the steps it has (best
            // effort: the run's own error is the one to report)
            rows.append(&mut keeping.rows);
            recorder.redraw_pictures();
            let e = RunError::from(e);
            let failed = Some(e.step().unwrap_or(rows.len() + 1));
            let _ = draw_wound_series((stop, name, failed), scene, out, &rows);
            return Err(e);
        }
    };
    recorder.ended_at_checkpoint(&run.tissue, &run.system, &run.state, last_row(&rows));
    rows.append(&mut run.steps);
    run.steps = rows;
    recorder.finish()?;
    draw_wound_series((stop, name, None), scene, out, &run.steps)?;
    let formats = stop.options.formats;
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

/// `wound_ratio.png` (`r_A` over time, from 100 % at the ablation) and
/// `energies.png` of the wound scene `scene`'s `steps` (all of a run, or
/// those a failed run completed), the ablation and the ring's start
/// marked; the time in `T` or in minutes ([`PictureOptions::time_axis`]).
/// A run that `failed` at a step says so in the titles.
///
/// [`PictureOptions::time_axis`]: super::PictureOptions::time_axis
fn draw_wound_series(
    (stop, name, failed): (&Stop, &str, Option<usize>),
    scene: &WoundHealing,
    out: &Path,
    steps: &[WoundStep],
) -> Result<(), output::OutputError> {
    let (minutes, x_label) = stop.options.pictures.time_axis(scene.spec.dt);
    // r_A = 100 % at the ablation itself (the end of the contraction phase)
    let ablated_at = steps
        .iter()
        .rfind(|s| s.phase == 0)
        .map(|s| minutes * s.time);
    let ratio: Vec<(f64, f64)> = ablated_at
        .map(|t| (t, 100.0))
        .into_iter()
        .chain(
            steps
                .iter()
                .filter(|s| s.wound_ratio.is_finite())
                .map(|s| (minutes * s.time, 100.0 * s.wound_ratio)),
        )
        .collect();
    let ring_start = steps
        .iter()
        .find(|s| s.phase == 2)
        .map(|s| minutes * s.time);
    let ring_label = format!("ring contractility ×{}", scene.ring_factor);
    let events: Vec<(f64, &str)> = [
        ablated_at.map(|t| (t, "ablation")),
        ring_start.map(|t| (t, ring_label.as_str())),
    ]
    .into_iter()
    .flatten()
    .collect();
    let formats = stop.options.formats;
    let canvas = stop.options.pictures.style.series();
    let name = match failed {
        Some(step) => format!("{name} (failed at step {step})"),
        None => name.to_string(),
    };
    draw_pictures(out, "wound_ratio", formats, |path| {
        output::plot_series_with_events(
            path,
            &format!("Scene {name}: wound area after ablation"),
            &x_label,
            "r_A = A_wound / A_wound(ablation) (%)",
            &[("r_A", ratio.clone())],
            &events,
            canvas,
        )
    })?;
    let energies = steps.iter().map(|s| (minutes * s.time, &s.energies));
    draw_energies(out, &name, (formats, canvas), &x_label, energies, &events)
}

/// The extension scene `scene` (S1), labelled `name`: the series (step,
/// total force, mean displacement of the loaded side, neighbour changes,
/// Newton iterations), summary, frames (timed by the force) and
/// `force_displacement.png`.
pub(super) fn run_extension_scene(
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
    recorder.ended_at_checkpoint(&run.tissue, &run.system, &run.state, last_row(&steps));
    let stages = StageTimes::of(&run);
    steps.extend(run.steps);
    recorder.finish()?;
    let canvas = stop.options.pictures.style.series();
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
            canvas,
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
pub(super) fn run_aggregate_scene(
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
    let canvas = stop.options.pictures.style.series();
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
        output::plot_tissue(path, &top, &figure, stop.options.pictures.style.tissue()).map(|_| ())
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
            canvas,
        )
    })?;
    let compared = match scene.remodel {
        Some(_) => frozen_against_dynamic(name, scene, &run.steps, out, (formats, canvas))?,
        None => Vec::new(),
    };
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
        .chain(compared)
        .collect(),
    };
    write_summary_json(out.join(output::SUMMARY_FILE), &summary)?;
    Ok(summary)
}

/// The remodelled aggregate's displacement curve against that of the same
/// scene on a frozen topology (run here), as the source's Fig. 4.2:
/// `frozen_dynamic.png`, the legend giving the final ratio and whether the
/// dynamic curve ends above the frozen one, as in the source's Fig. 4.2b;
/// its files.
fn frozen_against_dynamic(
    name: &str,
    scene: &AggregateExtension,
    steps: &[crate::scenes::aggregate::AggregateStep],
    out: &Path,
    (formats, canvas): (crate::output::ImageFormats, output::Canvas),
) -> Result<Vec<String>, RunError> {
    let frozen = crate::scenes::aggregate::run_aggregate(&scene.frozen())?;
    let curve = |s: &[crate::scenes::aggregate::AggregateStep]| {
        s.iter()
            .map(|s| (s.force, s.displacement))
            .collect::<Vec<_>>()
    };
    let (dynamic, frozen) = (curve(steps), curve(&frozen.steps));
    let ratio = crate::scenes::aggregate::final_ratio(&dynamic, &frozen);
    let label = match ratio {
        Some(r) if r > 1.0 => format!(
            "Delaunay-updated (final: {r:.3} × frozen, above it as in the source's Fig. 4.2b)"
        ),
        Some(r) => format!(
            "Delaunay-updated (final: {r:.3} × frozen, not above it as in the source's Fig. 4.2b)"
        ),
        None => "Delaunay-updated".to_string(),
    };
    draw_pictures(out, "frozen_dynamic", formats, |path| {
        output::plot_series(
            path,
            &format!("Scene {name}: displacement vs force, frozen vs Delaunay-updated (Fig. 4.2)"),
            "total end force (E/ℓ)",
            "mean x displacement of the loaded face (ℓ)",
            &[
                ("frozen", frozen.clone()),
                (label.as_str(), dynamic.clone()),
            ],
            canvas,
        )
    })?;
    Ok(formats.files("frozen_dynamic"))
}
