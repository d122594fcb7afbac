//! # The files a run writes (spec §11)
//!
//! * [`SeriesWriter`] — the time series as CSV (`series.csv`), one row per
//!   step, numbers written so that they read back exactly;
//!   [`write_summary_json`] — a run's summary as JSON;
//! * [`write_vtm`] — one snapshot ([`Frame`]) for ParaView as a VTK XML
//!   multiblock of one unstructured grid per kind of element ([`PIECES`]),
//!   and [`PvdWriter`] — the `.pvd` time collection of them;
//! * [`plot_series_with_events`] and [`plot_tissue`] — PNG or SVG pictures
//!   ([`ImageFormats`]): time series as lines with a legend and their
//!   events marked, and the tissue with its cells and bars coloured by
//!   fields of their own, each with its colour bar, marked cells hatched
//!   and marked bars outlined;
//! * [`RunDir`] — a run's folder as a transaction: owned and locked,
//!   cleared of the run before it, every file renamed into place, a
//!   manifest written last saying whether the run is complete.
//!
//! The layer knows nothing of tissues: it takes plain data ([`Frame`],
//! `f64` rows, `(x, y)` points), so any scene can feed it.
//!
//! Nothing here panics on bad data or writes a NaN: every writer returns an
//! [`OutputError`] that names the file and the problem (the column and row
//! of a non-finite value, the field whose length is wrong, …).

pub mod checkpoint;
mod frame;
mod plot;
pub mod run_dir;
mod series;
mod vtk;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

pub use checkpoint::{CHECKPOINT_FILE, Checkpoint, CheckpointError};
pub use frame::{Field, FieldKind, Frame, FrameError};
pub use plot::{
    Canvas, Colouring, DEFAULT_PLOT_SIZE, Mark, ONE_COLUMN_MM, PAPER_DPI, TWO_COLUMN_MM,
    TissueFigure, TissueView, colour_range, plot_frame, plot_series, plot_series_with_events,
    plot_tissue,
};
pub use run_dir::{LOCK_FILE, MANIFEST_FILE, Manifest, RunDir, RunDirError, Status};
pub(crate) use series::quote;
pub use series::{Column, SeriesWriter, write_summary_json};
pub use vtk::{PIECES, PvdWriter, piece_file, write_vtm};

/// The formats a run writes its pictures in (PNG by default).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageFormats {
    /// PNG (raster).
    pub png: bool,
    /// SVG (vector: for papers, editable).
    pub svg: bool,
}

impl Default for ImageFormats {
    fn default() -> Self {
        Self {
            png: true,
            svg: false,
        }
    }
}

impl ImageFormats {
    /// Reads a comma-separated list of formats: `png`, `svg`, `png,svg`;
    /// `none`: no pictures (the series, summary and frames only).
    pub fn parse(text: &str) -> Result<Self, String> {
        let mut formats = Self {
            png: false,
            svg: false,
        };
        if text.trim().eq_ignore_ascii_case("none") {
            return Ok(formats);
        }
        for name in text.split(',').map(str::trim) {
            match name.to_ascii_lowercase().as_str() {
                "png" => formats.png = true,
                "svg" => formats.svg = true,
                _ => {
                    return Err(format!(
                        "unknown picture format `{name}`: expected png, svg, png,svg or none"
                    ));
                }
            }
        }
        Ok(formats)
    }

    /// The file extensions, PNG first.
    pub fn extensions(&self) -> Vec<&'static str> {
        [(self.png, "png"), (self.svg, "svg")]
            .into_iter()
            .filter_map(|(on, ext)| on.then_some(ext))
            .collect()
    }

    /// The files of picture `stem` (`reaction` → `reaction.png`, …).
    pub fn files(&self, stem: &str) -> Vec<String> {
        self.extensions()
            .into_iter()
            .map(|ext| format!("{stem}.{ext}"))
            .collect()
    }
}

/// The conventional name of a run's time series.
pub const SERIES_FILE: &str = "series.csv";
/// The conventional name of a run's summary.
pub const SUMMARY_FILE: &str = "summary.json";

/// The scene a run ran, as a scene file (`monolayer run` of it repeats the
/// run).
pub const SCENE_FILE: &str = "scene.toml";

/// The first words of a run's [`SCENE_FILE`] (after `# `): a `scene.toml`
/// that does not start with them is a user's file, and a run leaves it
/// alone.
pub const SCENE_FILE_HEADER: &str = "The scene of the run ";
/// The conventional name of a run's time collection of frames.
pub const PVD_FILE: &str = "frames.pvd";

/// Why an output file could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The file could not be created or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// A value to write is NaN or infinite.
    #[error("{}: non-finite value {value} in column `{column}` at data row {row} (line {} of the file)", .path.display(), .row + 2)]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The column.
        column: String,
        /// The data row (0-based; the header is not a data row).
        row: usize,
        /// The value.
        value: f64,
    },
    /// What was asked cannot be written: a row or a header that does not
    /// fit the file's columns, a plot's data or size, a collection entry.
    #[error("{}: {what}", .path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What does not fit.
        what: String,
    },
    /// The frame to write is inconsistent (see [`Frame::validate`]).
    #[error("{}: {source}", .path.display())]
    Frame {
        /// The file.
        path: PathBuf,
        /// What is wrong with the frame.
        source: FrameError,
    },
    /// A plot asks for a field the frame does not have.
    #[error("{}: the frame has no field `{field}` on its {elements} (it has: {})", .path.display(), list(.available))]
    UnknownField {
        /// The file.
        path: PathBuf,
        /// The field asked for.
        field: String,
        /// The elements it was asked on (`"cells"`, `"vertex bars"`, …).
        elements: &'static str,
        /// The fields the frame has on them.
        available: Vec<String>,
    },
    /// The VTK writer failed.
    #[error("{}: VTK: {message}", .path.display())]
    Vtk {
        /// The file.
        path: PathBuf,
        /// vtkio's message.
        message: String,
    },
    /// The plotting library failed.
    #[error("{}: plotting: {message}", .path.display())]
    Plot {
        /// The file.
        path: PathBuf,
        /// plotters' message.
        message: String,
    },
    /// The JSON serialiser failed.
    #[error("{}: JSON: {source}", .path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// serde_json's error.
        source: serde_json::Error,
    },
}

impl OutputError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            OutputError::Io { path, .. }
            | OutputError::NonFinite { path, .. }
            | OutputError::Invalid { path, .. }
            | OutputError::Frame { path, .. }
            | OutputError::UnknownField { path, .. }
            | OutputError::Vtk { path, .. }
            | OutputError::Plot { path, .. }
            | OutputError::Json { path, .. } => path,
        }
    }
}

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "none".to_string()
    } else {
        names
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The I/O error of `path`.
fn io_error(path: &Path, source: std::io::Error) -> OutputError {
    OutputError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Creates (truncates) `path` for buffered writing.
fn create(path: &Path) -> Result<BufWriter<File>, OutputError> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| io_error(path, e))
}

/// Writes a file at `path` through `write`, which is handed a hidden
/// temporary path in the same folder (ending like `path`, so that a writer
/// choosing the format by extension picks the same), then renames it into
/// place. On error the temporary file is removed.
pub fn write_atomically<T>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<T, OutputError>,
) -> Result<T, OutputError> {
    let name = path
        .file_name()
        .map_or_else(|| "out".into(), |n| n.to_string_lossy().into_owned());
    let temporary = path.with_file_name(format!(".tmp-{}-{name}", std::process::id()));
    match write(&temporary) {
        Ok(value) => {
            std::fs::rename(&temporary, path).map_err(|e| io_error(path, e))?;
            Ok(value)
        }
        Err(e) => {
            let _ = std::fs::remove_file(&temporary);
            Err(e)
        }
    }
}

/// The time of step `step` of length `dt`, `step · dt` rounded to 12
/// significant digits: the product's round-off (`3 × 0.05 =
/// 0.15000000000000002`) is gone, so a decimal `Δt` gives decimal times in
/// the series and the collection, while any two distinct step times of a
/// run (at most 10⁷ steps) stay distinct.
pub fn step_time(step: usize, dt: f64) -> f64 {
    let t = step as f64 * dt;
    format!("{t:.11e}").parse().unwrap_or(t)
}

/// `x` written so that it parses back to the same `f64` (Rust's shortest
/// round-trip representation: `0.1`, `1.0`, `1e-7`, `-2.5e300`).
fn format_f64(x: f64) -> String {
    format!("{x:?}")
}
