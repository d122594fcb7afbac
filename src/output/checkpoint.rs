//! A run's checkpoint: the file `monolayer resume` continues a run from.
//!
//! `run --checkpoint-every N` writes `checkpoint.cbor` into the run's folder
//! after every `N`-th completed step (remodelling done), atomically (a
//! killed run leaves the previous checkpoint or the new one). It holds
//! the scene as a scene file, the rows of the series so far, the frames
//! listed in `frames.pvd`, and the simulation itself
//! ([`crate::pipeline::SavedSimulation`]: topology, state, every element's
//! parameters and history, the solvers' orderings) — nothing that depends
//! on a factorisation. The format is CBOR (RFC 8949: `cbor2` reads it in
//! Python), every number kept bit for bit; it is versioned, and a file of
//! another format or program version is refused with both named: a
//! restart is bitwise identical to the uninterrupted run only with the
//! program that wrote it.

use super::{OutputError, write_atomically};
use ciborium::Value;
use std::path::{Path, PathBuf};

/// The checkpoint's file name in a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.cbor";

/// The checkpoint format this program writes and reads (2: the previous
/// step's state, for the load-step predictor; 3: the previous two).
pub const CHECKPOINT_FORMAT: u32 = 3;

/// What a checkpoint file starts with.
const MAGIC: &str = "monolayer checkpoint";

/// A checkpoint, as written to and read from [`CHECKPOINT_FILE`].
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Checkpoint {
    /// `"monolayer checkpoint"`: what marks a file as one.
    pub magic: String,
    /// [`CHECKPOINT_FORMAT`] of the program that wrote it.
    pub format: u32,
    /// The version of the program that wrote it.
    pub version: String,
    /// The scene's label.
    pub scene: String,
    /// The scene as a scene file (overrides included).
    pub scene_file: String,
    /// The last step completed.
    pub step: usize,
    /// The series' rows up to it.
    pub rows: Vec<Value>,
    /// The frames `frames.pvd` lists up to it: `(time, file)`.
    pub frames: Vec<(f64, String)>,
    /// The simulation ([`crate::pipeline::SavedSimulation`] of the scene's
    /// body).
    pub simulation: Value,
}

/// Why a checkpoint cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    /// No checkpoint, or it cannot be read.
    #[error("{}: {source} (a run writes one with --checkpoint-every N)", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// Not a checkpoint of this program, or damaged.
    #[error("{}: not a monolayer checkpoint, or damaged: {what}", .path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// Written by another format or program version.
    #[error(
        "{}: written by monolayer {version} (checkpoint format {format}); this is monolayer {} (format {}) — resume it with the version that wrote it",
        .path.display(),
        env!("CARGO_PKG_VERSION"),
        CHECKPOINT_FORMAT
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// The program version that wrote it.
        version: String,
        /// Its format.
        format: u64,
    },
}

impl Checkpoint {
    /// A checkpoint by this program.
    pub fn new(
        scene: &str,
        scene_file: &str,
        step: usize,
        rows: Vec<Value>,
        frames: Vec<(f64, String)>,
        simulation: Value,
    ) -> Self {
        Self {
            magic: MAGIC.into(),
            format: CHECKPOINT_FORMAT,
            version: env!("CARGO_PKG_VERSION").into(),
            scene: scene.into(),
            scene_file: scene_file.into(),
            step,
            rows,
            frames,
            simulation,
        }
    }

    /// Writes it to `path`, atomically.
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        write_atomically(path, |tmp| {
            let io = |source| OutputError::Io {
                path: path.to_path_buf(),
                source,
            };
            let file = std::fs::File::create(tmp).map_err(io)?;
            let mut out = std::io::BufWriter::new(file);
            ciborium::into_writer(self, &mut out).map_err(|e| OutputError::Invalid {
                path: path.to_path_buf(),
                what: e.to_string(),
            })?;
            let file = out.into_inner().map_err(|e| io(e.into_error()))?;
            file.sync_all().map_err(io)
        })
    }

    /// Reads the checkpoint at `path`: the magic, then the format and the
    /// program version, then the rest.
    pub fn read(path: &Path) -> Result<Self, CheckpointError> {
        let invalid = |what: String| CheckpointError::Invalid {
            path: path.to_path_buf(),
            what,
        };
        let file = std::fs::File::open(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let value: Value = ciborium::from_reader(std::io::BufReader::new(file))
            .map_err(|e| invalid(e.to_string()))?;
        let field = |name: &str| {
            value
                .as_map()
                .and_then(|m| m.iter().find(|(k, _)| k.as_text() == Some(name)))
                .map(|(_, v)| v.clone())
        };
        if field("magic").and_then(|m| m.into_text().ok()).as_deref() != Some(MAGIC) {
            return Err(invalid("no checkpoint header".into()));
        }
        let format = field("format")
            .and_then(|f| f.as_integer())
            .and_then(|f| u64::try_from(f).ok())
            .ok_or_else(|| invalid("no format number".into()))?;
        let version = field("version")
            .and_then(|v| v.into_text().ok())
            .ok_or_else(|| invalid("no program version".into()))?;
        if format != u64::from(CHECKPOINT_FORMAT) || version != env!("CARGO_PKG_VERSION") {
            return Err(CheckpointError::Version {
                path: path.to_path_buf(),
                version,
                format,
            });
        }
        value.deserialized().map_err(|e| invalid(e.to_string()))
    }
}

/// `value` as CBOR's data model holds it.
pub fn to_value<T: serde::Serialize>(value: &T) -> Result<Value, String> {
    Value::serialized(value).map_err(|e| e.to_string())
}

/// A `T` from its CBOR value.
pub fn from_value<T: serde::de::DeserializeOwned>(value: &Value) -> Result<T, String> {
    value.deserialized().map_err(|e| e.to_string())
}
