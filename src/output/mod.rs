//! # The files a run writes (spec §11)
//!
//! * [`SeriesWriter`] — the time series as CSV (`series.csv`), one row per
//!   step, numbers written so that they read back exactly;
//!   [`write_summary_json`] — a run's summary as JSON;
//! * [`write_vtu`] — one snapshot ([`Frame`]) as a VTK XML unstructured grid
//!   for ParaView, and [`PvdWriter`] — the `.pvd` time collection of them;
//! * [`plot_series`] and [`plot_frame`] — PNG (or SVG) pictures: time series
//!   as lines with a legend, and the tissue coloured by a cell field;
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

mod frame;
mod plot;
pub mod run_dir;
mod series;
mod vtk;

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

pub use frame::{Field, Frame, FrameError};
pub use plot::{DEFAULT_PLOT_SIZE, plot_frame, plot_series};
pub use run_dir::{LOCK_FILE, MANIFEST_FILE, Manifest, RunDir, RunDirError, Status};
pub(crate) use series::quote;
pub use series::{Column, SeriesWriter, write_summary_json};
pub use vtk::{PvdWriter, write_vtu};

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
    #[error("{}: the frame has no cell field `{field}` (it has: {})", .path.display(), list(.available))]
    UnknownField {
        /// The file.
        path: PathBuf,
        /// The field asked for.
        field: String,
        /// The cell fields the frame has.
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

/// `x` written so that it parses back to the same `f64` (Rust's shortest
/// round-trip representation: `0.1`, `1.0`, `1e-7`, `-2.5e300`).
fn format_f64(x: f64) -> String {
    format!("{x:?}")
}
