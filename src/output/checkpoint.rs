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
//!
//! A damaged checkpoint is refused, never resumed into another run: the
//! file is a small CBOR map — the magic, the format, the version, a CRC-32
//! (`crc32fast`) of the checkpoint and the checkpoint itself as one byte
//! string (its CBOR) — and the checkpoint is read only when its CRC-32 is
//! the one written (a CRC-32 tells every change of up to 3 bits, and every
//! burst of up to 32, from the content written). The checkpoint carries
//! the hash of its scene as the run's manifest gives it (`scene_hash`),
//! checked against its scene file when resumed.

use super::{OutputError, write_atomically};
use ciborium::Value;
use std::path::{Path, PathBuf};

/// The checkpoint's file name in a run folder.
pub const CHECKPOINT_FILE: &str = "checkpoint.cbor";

/// The checkpoint format this program writes and reads (2: the previous
/// step's state, for the load-step predictor; 3: the previous two; 4: a
/// checksum, and the scene's hash).
pub const CHECKPOINT_FORMAT: u32 = 4;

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
    /// The scene's hash, as the run's manifest gives it (`scene_hash`).
    pub scene_hash: String,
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
        scene_hash: &str,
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
            scene_hash: scene_hash.into(),
            step,
            rows,
            frames,
            simulation,
        }
    }

    /// Writes it to `path`, atomically: the header, the checksum, then the
    /// checkpoint (see the module docs).
    pub fn write(&self, path: &Path) -> Result<(), OutputError> {
        let invalid = |what: String| OutputError::Invalid {
            path: path.to_path_buf(),
            what,
        };
        let mut body = Vec::new();
        ciborium::into_writer(self, &mut body).map_err(|e| invalid(e.to_string()))?;
        let file = Value::Map(vec![
            (Value::from("magic"), Value::from(MAGIC)),
            (Value::from("format"), Value::from(CHECKPOINT_FORMAT)),
            (
                Value::from("version"),
                Value::from(env!("CARGO_PKG_VERSION")),
            ),
            (Value::from("crc32"), Value::from(crc32fast::hash(&body))),
            (Value::from("checkpoint"), Value::Bytes(body)),
        ]);
        write_atomically(path, |tmp| {
            let io = |source| OutputError::Io {
                path: path.to_path_buf(),
                source,
            };
            let out = std::fs::File::create(tmp).map_err(io)?;
            let mut out = std::io::BufWriter::new(out);
            ciborium::into_writer(&file, &mut out).map_err(|e| invalid(e.to_string()))?;
            let out = out.into_inner().map_err(|e| io(e.into_error()))?;
            out.sync_all().map_err(io)
        })
    }

    /// Reads the checkpoint at `path`: the magic, then the format and the
    /// program version, then the checksum, then the checkpoint. A file
    /// damaged anywhere is refused.
    pub fn read(path: &Path) -> Result<Self, CheckpointError> {
        let invalid = |what: String| CheckpointError::Invalid {
            path: path.to_path_buf(),
            what,
        };
        let bytes = std::fs::read(path).map_err(|source| CheckpointError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut rest = bytes.as_slice();
        let value: Value = ciborium::from_reader(&mut rest).map_err(|e| invalid(in_words(&e)))?;
        if !rest.is_empty() {
            return Err(invalid(format!("{} bytes after its end", rest.len())));
        }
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
        let crc = field("crc32")
            .and_then(|c| c.as_integer())
            .and_then(|c| u32::try_from(c).ok())
            .ok_or_else(|| invalid("no checksum".into()))?;
        let body = field("checkpoint")
            .and_then(|b| b.into_bytes().ok())
            .ok_or_else(|| invalid("no checkpoint after its header".into()))?;
        if crc32fast::hash(&body) != crc {
            return Err(invalid(
                "its checksum (CRC-32) is not the one written: it changed since".into(),
            ));
        }
        let checkpoint: Self =
            ciborium::from_reader(body.as_slice()).map_err(|e| invalid(in_words(&e)))?;
        if checkpoint.magic != MAGIC
            || u64::from(checkpoint.format) != format
            || checkpoint.version != version
        {
            return Err(invalid("its header and its checkpoint disagree".into()));
        }
        Ok(checkpoint)
    }
}

/// A CBOR reader's error in words (not its debug text).
fn in_words<T: std::fmt::Display>(e: &ciborium::de::Error<T>) -> String {
    use ciborium::de::Error;
    match e {
        Error::Io(e) => format!("the file ends early (truncated?): {e}"),
        Error::Syntax(at) => format!("not CBOR at byte {at}"),
        Error::Semantic(Some(at), what) => format!("{what} (at byte {at})"),
        Error::Semantic(None, what) => what.clone(),
        Error::RecursionLimitExceeded => "nested too deeply".into(),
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
