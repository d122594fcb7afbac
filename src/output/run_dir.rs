//! A run's output folder as a transaction.
//!
//! * **Ownership.** A run takes its folder with [`RunDir::open`]: it
//!   refuses a folder another live run holds (an `flock` on the lock file,
//!   which holds that run's process id: the kernel releases it with the
//!   process, however it ends, so a dead run's lock is simply free) and one holding
//!   any file that is not the run's before it (unless forced, and then
//!   those files are left alone). The files of the run before it are those
//!   its manifest lists (with the manifest and a `scene.toml` a run wrote),
//!   or, after a run that ended without a manifest (killed: its lock left
//!   by a dead process), every file of this program's names; a file is
//!   never taken for a run's by its name alone. Taking the lock proves the
//!   folder writable before step 1.
//! * **Atomic files.** Every file but the streamed series is written to a
//!   hidden temporary name and renamed into place ([`write_atomically`]):
//!   a killed run leaves either the old file or the new one, never half of
//!   one. `frames.pvd` lists a frame only once its `.vtm` (written after its pieces) is in place.
//! * **The manifest** (`manifest.json`), written last and atomically by
//!   [`RunDir::finish`], says whether the folder is complete: `complete`,
//!   `failed` with the step and the cause, or `interrupted` after a step, the scene, a hash of its
//!   parameters, the program's version and the files of this run. A folder
//!   without a manifest holds a run that did not finish (killed): its
//!   series has every step completed, each row whole.

use super::{OutputError, io_error};
// what every writer of the output folder uses; its path of before
pub use super::write_atomically;
use std::fs::OpenOptions;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The manifest's file name.
pub const MANIFEST_FILE: &str = "manifest.json";
/// The lock's file name.
pub const LOCK_FILE: &str = ".monolayer.lock";

/// Why a folder cannot be taken for a run.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// Another run (alive) holds the folder.
    #[error("{}: in use by another run{}; wait for it, or use another folder", .path.display(), holder(*.pid))]
    Locked {
        /// The folder.
        path: PathBuf,
        /// The process holding it.
        pid: u32,
    },
    /// The folder holds files that are not the previous run's.
    #[error("{}: holds files no monolayer run wrote ({}) — the manifest of the run there does not list them; use another folder, or --force to run there anyway (they are left alone)", .path.display(), .files.join(", "))]
    Foreign {
        /// The folder.
        path: PathBuf,
        /// Some of those files.
        files: Vec<String>,
    },
    /// The folder cannot be created, read or written.
    #[error(transparent)]
    Io(#[from] OutputError),
}

/// " (process N)", or nothing when the lock names none yet (a run that
/// has just taken it).
fn holder(pid: u32) -> String {
    if pid == 0 {
        String::new()
    } else {
        format!(" (process {pid})")
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// Every step ran and every output was written.
    Complete,
    /// The run was interrupted after a step: every step up to it is in
    /// the folder.
    Interrupted {
        /// The last step completed.
        step: usize,
    },
    /// The run stopped: at a step (if known), for a cause.
    Failed {
        /// The step it stopped at.
        step: Option<usize>,
        /// Why, in the CLI's words.
        cause: String,
    },
}

/// The manifest of a finished run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// `complete`, `failed` or `interrupted`.
    pub status: String,
    /// The last step an interrupted run completed.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub interrupted_after_step: Option<usize>,
    /// The step a failed run stopped at.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub failed_at_step: Option<usize>,
    /// Why a run failed.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub cause: Option<String>,
    /// The scene's label.
    pub scene: String,
    /// A hash of the scene's parameters (FNV-1a of their full listing).
    pub scene_hash: String,
    /// The program's version.
    pub version: String,
    /// The files of this run, sorted.
    pub files: Vec<String>,
}

/// A folder taken for a run (see the module docs).
pub struct RunDir {
    path: PathBuf,
    scene: String,
    hash: String,
    /// The files not the previous run's that a forced run left alone, as
    /// they were then ([`stamp`]): not this run's unless it rewrote them.
    kept: Vec<(String, Option<(std::time::SystemTime, u64)>)>,
    /// The lock file, `flock`ed while the run holds the folder (released
    /// by the kernel when the process ends, however it ends).
    lock: Option<std::fs::File>,
}

/// When a file was last written, and its length.
fn stamp(path: &Path) -> Option<(std::time::SystemTime, u64)> {
    std::fs::metadata(path)
        .ok()
        .and_then(|m| Some((m.modified().ok()?, m.len())))
}

/// Whether `name` is a file this program writes into a run folder.
pub fn is_run_file(name: &str) -> bool {
    let frame = name.starts_with("frame_") && (name.ends_with(".vtu") || name.ends_with(".vtm"));
    let temporary = name.starts_with(".tmp-");
    frame
        || temporary
        || name.ends_with(".png")
        || name.ends_with(".svg")
        || [
            super::SERIES_FILE,
            super::SUMMARY_FILE,
            super::PVD_FILE,
            MANIFEST_FILE,
            super::CHECKPOINT_FILE,
        ]
        .contains(&name)
}

/// Whether a `scene.toml` at `path` is a user's (there, and not written by
/// a run).
pub fn is_user_scene_file(path: &Path) -> bool {
    path.exists() && !written_scene_file(path)
}

/// Whether the `scene.toml` at `path` is one a run wrote (it starts with
/// [`super::SCENE_FILE_HEADER`]); a user's scene file of that name is not.
pub fn written_scene_file(path: &Path) -> bool {
    use std::io::Read;
    let expected = format!("# {}", super::SCENE_FILE_HEADER);
    let mut head = vec![0; expected.len()];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut head))
        .is_ok_and(|()| head == expected.as_bytes())
}

/// FNV-1a, 64 bits, as 16 hex digits.
pub fn fnv1a(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The process id a lock's text names (0: none — a run that ended
/// without a manifest, or not a lock of ours).
fn lock_pid(text: &str) -> u32 {
    text.trim().parse::<u32>().unwrap_or(0)
}

fn process_alive(pid: u32) -> bool {
    pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists()
}

impl RunDir {
    /// Takes `path` for a run of scene `scene` whose parameters list as
    /// `parameters` (see the module docs); `force` runs in a folder that
    /// holds other files too (they are left alone).
    pub fn open(
        path: &Path,
        scene: &str,
        parameters: &str,
        force: bool,
    ) -> Result<Self, RunDirError> {
        // a run that ended without a manifest left its lock (its process
        // gone): its files are those of our names
        let (mut taken, previous) = Self::lock(path, scene, parameters)?;
        if let Err(e) = taken.clear(force, previous.is_some()) {
            taken.give_back(previous.as_deref());
            return Err(e);
        }
        Ok(taken)
    }

    /// Takes `path` back to continue its run after step `step` (`monolayer
    /// resume`): the manifest goes first (the folder is a run in progress
    /// again), then the indices the continued run rewrites (`frames.pvd`,
    /// `series.csv`, `summary.json`) and the frames after `step`; the
    /// frames up to it, the pictures, the scene file and the checkpoint
    /// stay.
    pub fn resume(
        path: &Path,
        scene: &str,
        parameters: &str,
        step: usize,
    ) -> Result<Self, RunDirError> {
        let (mut taken, previous) = Self::lock(path, scene, parameters)?;
        let later_frame = |name: &str| {
            name.strip_prefix("frame_")
                .and_then(|n| n.get(..6))
                .and_then(|n| n.parse::<usize>().ok())
                .is_some_and(|k| k > step)
        };
        let mut doomed: Vec<String> = std::fs::read_dir(path)
            .map_err(|e| io_error(path, e))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| {
                [
                    MANIFEST_FILE,
                    super::PVD_FILE,
                    super::SUMMARY_FILE,
                    super::SERIES_FILE,
                ]
                .contains(&n.as_str())
                    || later_frame(n)
                    || n.starts_with(".tmp-")
            })
            .collect();
        doomed.sort_by_key(|n| n != MANIFEST_FILE);
        for name in doomed {
            let file = path.join(&name);
            if let Err(e) = std::fs::remove_file(&file) {
                taken.give_back(previous.as_deref());
                return Err(io_error(&file, e).into());
            }
        }
        Ok(taken)
    }

    /// A folder taken but refused (files not the run's, one that cannot be
    /// removed): released as it was found — the lock file back to what the
    /// run before left in it (a killed run's pid: its files stay its), or
    /// gone when there was none.
    fn give_back(&mut self, previous: Option<&str>) {
        let lock = self.path.join(LOCK_FILE);
        let Some(previous) = previous else {
            let _ = std::fs::remove_file(&lock);
            self.lock = None;
            return;
        };
        if let Some(file) = &self.lock {
            let _ = file
                .set_len(0)
                .and_then(|()| (&*file).seek(std::io::SeekFrom::Start(0)))
                .and_then(|_| (&*file).write_all(previous.as_bytes()));
        }
        // released: no manifest to write, nothing for the drop to do
        self.lock = None;
    }

    /// Creates `path` if need be and takes its lock; with what the lock
    /// file held when it was there already (a run that ended without a
    /// manifest, killed, left it — with its pid, or empty if killed as it
    /// took it); `None` when this run made it.
    fn lock(
        path: &Path,
        scene: &str,
        parameters: &str,
    ) -> Result<(Self, Option<String>), RunDirError> {
        if path.exists() && !path.is_dir() {
            return Err(io_error(
                path,
                std::io::Error::other("it is a file, not a folder: name another output folder"),
            )
            .into());
        }
        std::fs::create_dir_all(path).map_err(|e| io_error(path, e))?;
        let lock = path.join(LOCK_FILE);
        let locked = |pid| RunDirError::Locked {
            path: path.to_path_buf(),
            pid,
        };
        // the lock is an `flock` on the lock file, which the kernel
        // releases with its process: a dead run's is free, a live run's
        // refuses. The file a finishing run unlinks (holding it) may have
        // been opened by a run starting meanwhile, which then locks a file
        // no longer in the folder: it tries again on the folder's one
        for _ in 0..64 {
            let (file, existed) = match OpenOptions::new()
                .read(true)
                .write(true)
                .create_new(true)
                .open(&lock)
            {
                Ok(file) => (file, false),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    match OpenOptions::new().read(true).write(true).open(&lock) {
                        Ok(file) => (file, true),
                        // unlinked meanwhile (a run finished): again
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                        Err(e) => return Err(io_error(&lock, e).into()),
                    }
                }
                Err(e) => return Err(io_error(&lock, e).into()),
            };
            match rustix::fs::flock(&file, rustix::fs::FlockOperation::NonBlockingLockExclusive) {
                Ok(()) => {}
                Err(e) if e == rustix::io::Errno::WOULDBLOCK => {
                    let text = std::fs::read_to_string(&lock).unwrap_or_default();
                    return Err(locked(lock_pid(&text)));
                }
                Err(e) => return Err(io_error(&lock, e.into()).into()),
            }
            let same = match (rustix::fs::fstat(&file), rustix::fs::stat(&lock)) {
                (Ok(held), Ok(named)) => held.st_dev == named.st_dev && held.st_ino == named.st_ino,
                _ => false,
            };
            if !same {
                continue;
            }
            // a run that ended without a manifest (killed) left its pid
            let mut previous = String::new();
            let _ = (&file).read_to_string(&mut previous);
            // written over, then cut to length: never empty once it held a
            // pid (a run killed here leaves a lock that still says killed)
            let pid = format!("{}\n", std::process::id());
            (&file)
                .seek(std::io::SeekFrom::Start(0))
                .and_then(|_| (&file).write_all(pid.as_bytes()))
                .and_then(|()| file.set_len(pid.len() as u64))
                .map_err(|e| io_error(&lock, e))?;
            return Ok((
                Self {
                    path: path.to_path_buf(),
                    scene: scene.to_string(),
                    hash: fnv1a(parameters),
                    kept: Vec::new(),
                    lock: Some(file),
                },
                existed.then_some(previous),
            ));
        }
        Err(locked(0))
    }

    /// Removes the previous run's files (see the module docs); refuses a
    /// folder with others unless `force` (they stay).
    fn clear(&mut self, force: bool, killed: bool) -> Result<(), RunDirError> {
        // the previous run's files: those its manifest lists, or after a
        // run killed (no manifest, its lock left) those of our names
        let manifest: Option<Manifest> = std::fs::read_to_string(self.path.join(MANIFEST_FILE))
            .ok()
            .and_then(|text| serde_json::from_str(&text).ok());
        let listed = |name: &str| match &manifest {
            Some(m) => name == MANIFEST_FILE || m.files.iter().any(|f| f == name),
            None => killed && is_run_file(name),
        };
        let entries = std::fs::read_dir(&self.path).map_err(|e| io_error(&self.path, e))?;
        let mut ours = Vec::new();
        let mut foreign = Vec::new();
        for entry in entries {
            let entry = entry.map_err(|e| io_error(&self.path, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            // the lock, and the drafts of runs racing for it (those of a
            // process gone, killed as it took the lock, go)
            if let Some(draft) = name.strip_prefix(LOCK_FILE) {
                let pid = draft.rsplit('-').nth(1).and_then(|p| p.parse::<u32>().ok());
                if pid.is_some_and(|p| !process_alive(p)) {
                    let _ = std::fs::remove_file(entry.path());
                }
                continue;
            }
            let scene_file = name == super::SCENE_FILE && written_scene_file(&entry.path());
            let temporary = name.starts_with(".tmp-") && is_run_file(&name);
            if (listed(&name) || scene_file || temporary)
                && entry.file_type().is_ok_and(|t| t.is_file())
            {
                ours.push(name);
            } else {
                foreign.push(name);
            }
        }
        if !foreign.is_empty() && !force {
            foreign.sort();
            foreign.truncate(5);
            return Err(RunDirError::Foreign {
                path: self.path.clone(),
                files: foreign,
            });
        }
        self.kept = foreign
            .into_iter()
            .map(|name| {
                let stamp = stamp(&self.path.join(&name));
                (name, stamp)
            })
            .collect();
        // the indices first (manifest, collection, summary), then what they
        // list: a run killed while clearing never leaves an index naming
        // a file already gone
        let rank = |n: &String| match n.as_str() {
            MANIFEST_FILE => 0,
            super::PVD_FILE => 1,
            super::SUMMARY_FILE => 2,
            _ => 3,
        };
        ours.sort_by_key(rank);
        for name in ours {
            let file = self.path.join(&name);
            std::fs::remove_file(&file).map_err(|e| io_error(&file, e))?;
        }
        Ok(())
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the manifest (atomically) with `status` and this run's files
    /// — every file of this program's names now in the folder, but those
    /// a forced run left alone and did not rewrite — and releases the
    /// folder.
    pub fn finish(mut self, status: &Status) -> Result<Manifest, OutputError> {
        let left_alone = |name: &str| {
            self.kept
                .iter()
                .any(|(n, s)| n == name && *s == stamp(&self.path.join(name)))
        };
        let mut files: Vec<String> = std::fs::read_dir(&self.path)
            .map_err(|e| io_error(&self.path, e))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| is_run_file(n) && !n.starts_with(".tmp-") && n != MANIFEST_FILE)
            .filter(|n| !left_alone(n))
            .collect();
        files.sort();
        let (status_text, failed_at_step, cause, interrupted_after_step) = match status {
            Status::Complete => ("complete", None, None, None),
            Status::Failed { step, cause } => ("failed", *step, Some(cause.clone()), None),
            Status::Interrupted { step } => ("interrupted", None, None, Some(*step)),
        };
        let manifest = Manifest {
            status: status_text.into(),
            interrupted_after_step,
            failed_at_step,
            cause,
            scene: self.scene.clone(),
            scene_hash: self.hash.clone(),
            version: env!("CARGO_PKG_VERSION").into(),
            files,
        };
        let path = self.path.join(MANIFEST_FILE);
        write_atomically(&path, |tmp| super::write_summary_json(tmp, &manifest))?;
        // unlinked while locked, then released (a run that opened it
        // meanwhile sees it is no longer the folder's and tries again)
        let _ = std::fs::remove_file(self.path.join(LOCK_FILE));
        self.lock = None;
        Ok(manifest)
    }
}

impl Drop for RunDir {
    /// A run dropped without [`RunDir::finish`] (a panic unwinding)
    /// releases its lock; no manifest: the folder reads as unfinished (and
    /// the next run there refuses its files, but a `scene.toml` it wrote,
    /// unless forced).
    fn drop(&mut self) {
        // still held (not finished, not given back): unlinked while locked
        if self.lock.take().is_some() && !self.path.join(MANIFEST_FILE).exists() {
            let _ = std::fs::remove_file(self.path.join(LOCK_FILE));
        }
    }
}
