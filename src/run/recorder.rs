//! The outputs a run writes while it goes (frames, pictures at chosen
//! steps, the series, checkpoints), as the pipeline's step observer.

use super::columns::{COUNT_COLUMNS, SeriesRow, energy_column};
use super::pictures::{FigureLimits, draw_tissue, shared_limits};
use super::stop::Stop;
use super::{RunError, StepProgress};
use crate::output::Checkpoint;
use crate::output::{self, Column, Frame, PvdWriter, SeriesWriter};
use crate::pipeline::{Body, SavedSimulation, StepObserver};
use crate::system::System;
use std::path::Path;
use std::sync::atomic::Ordering;

/// The outputs of a run as it goes: a `.vtm` frame per converged step in
/// `frames.pvd`, a picture at the steps asked for, and `series.csv` a row
/// per completed step (after its remodelling), flushed as written — a run
/// that stops early keeps every finished step. The first write error is
/// kept, later outputs skipped, and the error returned by
/// [`Recorder::finish`].
///
/// A picture is drawn at its step in the colour ranges of its own frame
/// (a killed run keeps it), and drawn again at the end of the run — or
/// where it failed ([`Recorder::redraw_pictures`]) — in ranges shared by
/// all the pictures this process drew: one colour bar per quantity across
/// the stages.
pub(super) struct Recorder<'a> {
    out: &'a Path,
    pvd: PvdWriter,
    series: Option<SeriesWriter>,
    failure: Option<output::OutputError>,
    /// Pictures: (step, file stem, title) of the tissue at that step.
    pub(super) pictures: Vec<(usize, String, String)>,
    /// The pictures drawn so far: (file stem, title, frame), for drawing
    /// them again in shared colour ranges.
    drawn: Vec<(String, String, Frame)>,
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
    pub(super) fn create(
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
            pictures: stop
                .options
                .pictures
                .steps
                .iter()
                .map(|&k| (k, format!("tissue_step_{k:06}"), String::new()))
                .collect(),
            drawn: Vec::new(),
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
    pub(super) fn resume<R: SeriesRow + serde::Serialize + serde::de::DeserializeOwned, S>(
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
    pub(super) fn keep(&mut self, result: Result<(), output::OutputError>) {
        if let (Err(e), None) = (result, &self.failure) {
            self.failure = Some(e);
            self.stop.output_failed.store(true, Ordering::Relaxed);
        }
    }

    /// The series (created at the first row: its header names the model's
    /// other sets).
    pub(super) fn row<R: SeriesRow>(&mut self, record: &R) -> Result<(), output::OutputError> {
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
            let columns: Vec<Column> = record
                .required()
                .iter()
                .map(|&c| typed(Column::required(c)))
                .chain(
                    other
                        .iter()
                        .map(|(name, _)| Column::required(energy_column(name))),
                )
                .chain(
                    record
                        .optional()
                        .iter()
                        .map(|&c| typed(Column::optional(c))),
                )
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
        let at = record.required().len();
        // the energy of each set of the first row's model, by name (a set
        // missing from this step's model: an error, not a wrong column)
        let extra: Vec<Option<f64>> = series.columns()
            [at..at + (series.columns().len() - at - record.optional().len())]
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

    /// Whether a picture shows step `step`.
    fn pictured(&self, step: usize) -> bool {
        self.pictures.iter().any(|p| p.0 == step)
    }

    /// Draws the pictures of step `step` from its `frame` (in its own
    /// colour ranges), which becomes the last frame. A picture without a
    /// title (`--picture-steps`) is titled by its step and time.
    fn draw_step_pictures(&mut self, step: usize, frame: Frame) {
        let pictures: Vec<(String, String)> = self
            .pictures
            .iter()
            .filter(|p| p.0 == step)
            .map(|p| (p.1.clone(), p.2.clone()))
            .collect();
        let own = FigureLimits::default();
        for (stem, title) in pictures {
            let title = if title.is_empty() {
                format!("step {step} (t = {})", frame.time)
            } else {
                title
            };
            let how = (self.stop.options.formats, &self.stop.options.pictures);
            let drawn = draw_tissue(self.out, &stem, how, &frame, &title, &own);
            self.keep(drawn);
            self.drawn.push((stem, title, frame.clone()));
        }
        self.last_frame = Some(frame);
    }

    /// Draws the pictures drawn so far again, in the colour ranges of all
    /// of them and of the last frame ([`shared_limits`]): the end of a
    /// run, or where it failed. Returns those ranges (each picture's own
    /// when none was drawn, or after a write error) — those of a final
    /// picture the runner draws from the last frame.
    pub(super) fn redraw_pictures(&mut self) -> FigureLimits {
        if self.drawn.is_empty() || self.failure.is_some() {
            return FigureLimits::default();
        }
        let frames: Vec<&Frame> = self
            .drawn
            .iter()
            .map(|d| &d.2)
            .chain(self.last_frame.as_ref())
            .collect();
        let limits = match shared_limits(&frames) {
            Ok(limits) => limits,
            Err(what) => {
                let path = self.out.join(&self.drawn[0].0);
                self.keep(Err(output::OutputError::Invalid { path, what }));
                return FigureLimits::default();
            }
        };
        let how = (self.stop.options.formats, &self.stop.options.pictures);
        let redrawn = self.drawn.iter().try_for_each(|(stem, title, frame)| {
            draw_tissue(self.out, stem, how, frame, title, &limits)
        });
        self.keep(redrawn);
        limits
    }

    /// A resume from a checkpoint of the run's last step (a run killed
    /// after it, before its pictures, summary and manifest): no step runs,
    /// so the last frame — what the final pictures show — is drawn from
    /// the state the checkpoint kept, `time` being the last row's, and the
    /// pictures of that step are drawn again. That state is the one after
    /// the step's commit and remodelling (the frame in the folder is of it
    /// before them: the same for a fixed topology of elastic laws). Does
    /// nothing when a step ran.
    pub(super) fn ended_at_checkpoint<B: Body>(
        &mut self,
        tissue: &B,
        system: &System,
        state: &[f64],
        last_row: Option<(usize, f64)>,
    ) {
        let (Some((step, time)), None, None) = (last_row, &self.last_frame, &self.failure) else {
            return;
        };
        let mut frame = B::frame(tissue, system.model(), state, time);
        with_supports(&mut frame, system.reactions(state));
        self.draw_step_pictures(step, frame);
    }

    /// A converged `(step, iterations)` at `state` of `system`: the
    /// progress shown, its `frame` written (when due) and its pictures
    /// drawn.
    pub(super) fn step_converged(
        &mut self,
        system: &System,
        state: &[f64],
        (step, iterations): (usize, usize),
        frame: impl FnOnce() -> Frame,
    ) {
        // one residual: its free part's norm for the progress, its fixed
        // part the supports' reactions
        let g = system.residual(state);
        let free = system.assembler().free();
        let mut x = vec![0.0; free.len()];
        free.gather(&g, &mut x);
        (self.progress)(&StepProgress {
            step,
            total: self.total,
            iterations,
            residual: x.iter().map(|v| v * v).sum::<f64>().sqrt(),
        });
        if self.failure.is_some() {
            return;
        }
        let mut frame = frame();
        with_supports(&mut frame, system.reactions_from(&g));
        let every = self.stop.options.frames_every.unwrap_or(1);
        if step.is_multiple_of(every) || step >= self.total || self.pictured(step) {
            let written = self
                .pvd
                .write_frame(PvdWriter::frame_name("frame", step), &frame);
            self.keep(written.map(|_| ()));
        }
        self.draw_step_pictures(step, frame);
    }

    /// Whether an output failed (later ones are skipped).
    pub(super) fn failed(&self) -> bool {
        self.failure.is_some()
    }

    /// Ends the outputs: the pictures drawn again in shared colour ranges
    /// ([`Recorder::redraw_pictures`]), the series closed. Returns the
    /// last frame with those ranges, or the first write error.
    pub(super) fn finish(mut self) -> Result<(Option<Frame>, FigureLimits), RunError> {
        let limits = self.redraw_pictures();
        if let Some(series) = self.series.take() {
            let done = series.finish().map(|_| ());
            self.keep(done);
        }
        match self.failure {
            Some(e) => Err(e.into()),
            None => Ok((self.last_frame, limits)),
        }
    }
}

impl<R: SeriesRow + serde::Serialize, B: Body> StepObserver<R, B> for Recorder<'_> {
    fn converged(&mut self, tissue: &B, system: &System, state: &[f64], record: &R) {
        let frame = || B::frame(tissue, system.model(), state, record.time());
        self.step_converged(system, state, (record.step(), record.iterations()), frame);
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

/// Adds to `frame` the supports of `system` at state `u`: the nodes with a
/// constrained component and their reaction vectors (`reaction`, the
/// residual there: the force the tissue exerts on the support).
pub(super) fn with_supports(frame: &mut Frame, reactions: crate::system::Reactions) {
    let supports = reactions.by_node();
    let lift = |r: &[f64]| std::array::from_fn(|k| r.get(k).copied().unwrap_or(0.0));
    let reactions: Vec<[f64; 3]> = supports.iter().map(|(_, r)| lift(r)).collect();
    frame.supports = supports.iter().map(|&(i, _)| i as u32).collect();
    frame.support_fields = vec![
        output::Field::integer("node", frame.supports.iter().map(|&i| i as i32)),
        output::Field::vectors("reaction", &reactions),
    ];
}

/// A recorder that also keeps the rows it is told of: what a runner draws
/// its series pictures from when the run fails midway (the pipeline's
/// error carries no rows).
pub(super) struct Keeping<'r, 'a, R> {
    pub(super) recorder: &'r mut Recorder<'a>,
    /// The completed rows, in order.
    pub(super) rows: Vec<R>,
}

impl<R: SeriesRow + serde::Serialize + Clone, B: Body> StepObserver<R, B> for Keeping<'_, '_, R> {
    fn converged(&mut self, tissue: &B, system: &System, state: &[f64], record: &R) {
        StepObserver::<R, B>::converged(self.recorder, tissue, system, state, record);
    }

    fn completed(&mut self, record: &R) {
        self.rows.push(record.clone());
        StepObserver::<R, B>::completed(self.recorder, record);
    }

    fn checkpoint_wanted(&self, step: usize) -> bool {
        StepObserver::<R, B>::checkpoint_wanted(self.recorder, step)
    }

    fn checkpoint(&mut self, saved: SavedSimulation<B::Saved>) {
        StepObserver::<R, B>::checkpoint(self.recorder, saved);
    }
}
