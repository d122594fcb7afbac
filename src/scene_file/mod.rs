//! Scenes read from TOML files.
//!
//! [`parse`] and [`load`] turn a TOML description into a [`Scene`] — a
//! [`Stretch`] (a `[loading]` table) or a [`WoundHealing`](crate::scenes::wound::WoundHealing) (a `[wound]`
//! table), the same scene types as the built-in scenes, so a file adds no
//! new scene kind, only new parameters; [`parse_scene`] and [`load_scene`]
//! take stretch scenes only. Only what the file names is
//! simulated: no `[[tissue.vertex]]` table means no vertex bars, an
//! `area_penalty` of 0 means no area elements.
//!
//! Every problem — a TOML syntax error, an unknown key, a value of the wrong
//! type, a missing key or section, a value out of range (including the `nan`
//! and `inf` literals TOML accepts) — is a [`SceneFileError`] whose message
//! names the file, the key (`tissue.nodal[0].k`) and its line. Parsing never
//! panics.
//!
//! # Format
//!
//! Every table and key — type, accepted values, default, unit, meaning —
//! is in [`keys`], printed by `monolayer keys` as docs/SCENES.md;
//! [`template`] writes any scene as a commented file (`monolayer template
//! NAME`), and [`Override`]s (`--set table.key=value`) edit a file's keys
//! before it is parsed, checked as written ones.
//!
//! The maps `full` and `split` are [`MapVariant::Consistent`](crate::remodel::MapVariant::Consistent),
//! `source-full` and `source-split` the source's formulation
//! [`MapVariant::Source`](crate::remodel::MapVariant::Source). A branch is kept as written (a `k = 0` branch
//! builds bars of zero stiffness). A dashpot branch takes no `k` (its
//! [`Branch::k`](crate::tissue::Branch::k) is 0).
//!
//! ```
//! use monolayer::scene_file::parse_scene;
//! use monolayer::scenes::stretch::Stretch;
//!
//! let text = r#"
//! [geometry]
//! grid = 10
//! amplitude = 0.1
//! seed = 1
//! [tissue]
//! area_penalty = 5.0
//! [[tissue.nodal]]
//! k = 1.0
//! law = "elastic"
//! [[tissue.vertex]]
//! k = 0.1
//! law = "elastic"
//! [loading]
//! stretch = 0.3
//! steps = 60
//! "#;
//! // without a [newton] table, the source's full Newton at every size (the
//! // built-in S5 switches to modified Newton from 5 000 unknowns)
//! let source = Stretch {
//!     newton: monolayer::solver::NewtonOptions::source(),
//!     ..Stretch::s5(1.0, 0.1, 5.0)
//! };
//! assert_eq!(parse_scene(text, "s5.toml").unwrap(), source);
//!
//! let err = parse_scene(&text.replace("k = 0.1", "k = -0.1"), "s5.toml").unwrap_err();
//! assert!(err.to_string().contains("tissue.vertex[0].k"), "{err}");
//! assert!(err.to_string().contains("line 12"), "{err}");
//! ```

mod context;
mod convert;
mod custom;
pub mod keys;
mod lines;
mod overrides;
mod raw;
mod template;

pub use overrides::Override;
pub use template::{TemplateError, template};

use crate::scenes::Scene;
use crate::scenes::stretch::Stretch;
use context::Context;
use raw::File;
use std::fmt;
use std::path::{Path, PathBuf};

/// Largest `loading.max_cuts` (a step cut into 2^30 sub-steps is already
/// far below any meaningful increment).
const MAX_CUTS_LIMIT: u32 = 30;

/// The largest scene file read (bytes): a scene is a few dozen lines; a
/// bigger file is not one (and is not read into memory whole).
pub const MAX_SCENE_FILE_BYTES: u64 = 1 << 20;

/// The text of the scene file at `path`, at most
/// [`MAX_SCENE_FILE_BYTES`] long.
fn read_scene_text(path: &Path) -> Result<String, SceneFileError> {
    use std::io::Read;
    let io = |source| SceneFileError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(MAX_SCENE_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_SCENE_FILE_BYTES {
        return Err(io(std::io::Error::other(format!(
            "larger than {MAX_SCENE_FILE_BYTES} bytes: not a scene file"
        ))));
    }
    String::from_utf8(bytes).map_err(|_| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "not UTF-8 text",
        ))
    })
}

/// Why a scene file could not be read.
#[derive(Debug)]
pub enum SceneFileError {
    /// The file could not be read.
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not a valid scene.
    Invalid {
        /// The file (or whatever `origin` was given to [`parse_scene`]).
        origin: String,
        /// The key at fault (`tissue.nodal[0].k`); empty for a syntax error
        /// outside any key.
        key: String,
        /// 1-based line of the key (or of the syntax error); 0 when the
        /// value at fault is an [`Override`] (`origin` then names it).
        line: usize,
        /// What is wrong.
        message: String,
    },
}

impl SceneFileError {
    /// The key at fault, if the error is about one.
    pub fn key(&self) -> Option<&str> {
        match self {
            SceneFileError::Invalid { key, .. } if !key.is_empty() => Some(key),
            _ => None,
        }
    }

    /// The 1-based line of the error, if it is in the file's text.
    pub fn line(&self) -> Option<usize> {
        match self {
            SceneFileError::Invalid { line, .. } if *line > 0 => Some(*line),
            _ => None,
        }
    }
}

impl fmt::Display for SceneFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SceneFileError::Io { path, source } => {
                write!(f, "cannot read scene file {}: {source}", path.display())
            }
            SceneFileError::Invalid {
                origin,
                key,
                line,
                message,
            } => {
                write!(f, "{origin}")?;
                if *line > 0 {
                    write!(f, ", line {line}")?;
                }
                if !key.is_empty() {
                    write!(f, ": `{key}`")?;
                }
                write!(f, ": {message}")
            }
        }
    }
}

impl std::error::Error for SceneFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            SceneFileError::Io { source, .. } => Some(source),
            SceneFileError::Invalid { .. } => None,
        }
    }
}

/// Reads the scene file at `path` (see the [module docs](self) for the
/// format); errors name the file by its path.
pub fn load(path: &Path) -> Result<Scene, SceneFileError> {
    load_with(path, &[])
}

/// [`load`] with keys overridden (`--set`, `--seed`).
pub fn load_with(path: &Path, overrides: &[Override]) -> Result<Scene, SceneFileError> {
    let text = read_scene_text(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    parse_in(&text, &path.display().to_string(), overrides, dir)
}

/// Parses the TOML text of a scene (see the [module docs](self) for the
/// format); `origin` names the text in errors (usually the file's path).
pub fn parse(text: &str, origin: &str) -> Result<Scene, SceneFileError> {
    parse_with(text, origin, &[])
}

/// [`parse`] of `text` with `overrides` applied first: an error on a line
/// of the text names its line, an error on an overridden value names the
/// override.
pub fn parse_with(
    text: &str,
    origin: &str,
    overrides: &[Override],
) -> Result<Scene, SceneFileError> {
    parse_in(text, origin, overrides, Path::new("."))
}

/// [`parse_with`] of a file in folder `dir` (a relative `geometry.nodes`
/// is relative to it).
///
/// Phases are lengths of physical time: an override of `tissue.dt` keeps
/// each phase's duration (its steps × the Δt of the scene before the
/// override), its steps rescaled ([`phases_kept`]) unless overridden too.
fn parse_in(
    text: &str,
    origin: &str,
    overrides: &[Override],
    dir: &Path,
) -> Result<Scene, SceneFileError> {
    let is_dt = |o: &Override| o.table == "tissue" && o.name == "dt";
    let Some(dt_set) = overrides.iter().rposition(is_dt) else {
        return parse_exactly(text, origin, overrides, dir);
    };
    let others: Vec<Override> = overrides.iter().filter(|o| !is_dt(o)).cloned().collect();
    let before = parse_exactly(text, origin, &others, dir)?;
    let after = parse_exactly(text, origin, overrides, dir)?;
    let kept = phases_kept(&before, &after, overrides, &overrides[dt_set])?;
    if kept.is_empty() {
        return Ok(after);
    }
    let all: Vec<Override> = overrides.iter().cloned().chain(kept).collect();
    parse_exactly(text, origin, &all, dir)
}

/// The overrides that keep the phases of `before` (the scene without the
/// `tissue.dt` override `dt_set`) as long in time in `after` (with it):
/// each phase's steps times `Δt_before / Δt_after`, for every phase whose
/// steps are not overridden themselves. An error, naming the phase, its
/// duration and the new Δt, when that is not a whole number of steps (to
/// 1e-9 relative: `50 × 0.05 / 0.025` is 100).
fn phases_kept(
    before: &Scene,
    after: &Scene,
    overrides: &[Override],
    dt_set: &Override,
) -> Result<Vec<Override>, SceneFileError> {
    let (Some(old), Some(new)) = (before.kind().time_step(), after.kind().time_step()) else {
        return Ok(Vec::new());
    };
    if old == new {
        return Ok(Vec::new());
    }
    let mut kept = Vec::new();
    for (table, name, steps) in before.kind().phases() {
        if overrides.iter().any(|o| o.table == table && o.name == name) {
            continue;
        }
        let exact = steps as f64 * old / new;
        let whole = exact.round();
        if (exact - whole).abs() > 1e-9 * exact.max(1.0) || !whole.is_finite() || whole >= 1e15 {
            return Err(SceneFileError::Invalid {
                origin: dt_set.to_string(),
                key: dt_set.key(),
                line: 0,
                message: format!(
                    "phases keep their duration when tissue.dt changes: `{table}.{name}` lasts {} ({steps} steps of Δt = {old}), {exact:.4} steps of Δt = {new}, not a whole number; choose a Δt that divides it, or set {table}.{name} too",
                    steps as f64 * old
                ),
            });
        }
        if whole as usize != steps {
            kept.push(Override {
                table: table.into(),
                name: name.into(),
                value: format!("{}", whole as usize),
            });
        }
    }
    Ok(kept)
}

/// [`parse_in`] with the overrides applied as they are (no phase kept).
fn parse_exactly(
    text: &str,
    origin: &str,
    overrides: &[Override],
    dir: &Path,
) -> Result<Scene, SceneFileError> {
    let (edited, sources) = if overrides.is_empty() {
        (text.to_string(), Vec::new())
    } else {
        overrides::apply(text, overrides)?
    };
    let cx = Context {
        text: &edited,
        origin,
        sources: &sources,
        overrides,
        dir,
    };
    if let Some(kind) = custom::kind_of(&edited) {
        return custom::read(&cx, kind);
    }
    let file: File = toml::from_str(&edited)
        .map_err(|e| second_scene_table(&cx).unwrap_or_else(|| cx.toml_error(&e)))?;
    file.into_scene(&cx)
}

/// The tables that make a scene's kind, with what each makes.
const SCENE_TABLES: &[(&str, &str)] = &[
    ("loading", "a stretch"),
    ("wound", "wound healing"),
    ("force", "an extension"),
];

/// A text with two of the tables `[loading]`, `[wound]`, `[force]` (say a
/// `--set wound.ablated_cells=3` on a stretch scene): the error naming the
/// later one, rather than the keys it misses.
fn second_scene_table(cx: &Context<'_>) -> Option<SceneFileError> {
    let table: toml::Table = toml::from_str(cx.text).ok()?;
    let mut present: Vec<&(&str, &str)> = SCENE_TABLES
        .iter()
        .filter(|(name, _)| table.contains_key(*name))
        .collect();
    present.sort_by_key(|(name, _)| cx.table_line(name));
    let [(first, kind), (second, _), ..] = present[..] else {
        return None;
    };
    Some(cx.error(
        second,
        cx.table_line(second),
        format!(
            "a [{first}] scene ({kind}) has no [{second}] table (a scene has one of the tables \
             [loading], [wound], [force])"
        ),
    ))
}

/// [`load`] of a stretch scene; a wound scene is an error.
pub fn load_scene(path: &Path) -> Result<Stretch, SceneFileError> {
    match load(path)? {
        Scene::Stretch(s) => Ok(s),
        _ => {
            let text = read_scene_text(path)?;
            parse_scene(&text, &path.display().to_string())
        }
    }
}

/// [`parse`] of a stretch scene; a wound scene is an error naming its
/// `[wound]` table.
pub fn parse_scene(text: &str, origin: &str) -> Result<Stretch, SceneFileError> {
    match parse(text, origin)? {
        Scene::Stretch(s) => Ok(s),
        other => {
            let table = other.kind().table();
            Err(SceneFileError::Invalid {
                origin: origin.to_string(),
                key: table.into(),
                line: text
                    .lines()
                    .position(|l| l.trim_start().starts_with(&format!("[{table}]")))
                    .map_or(1, |k| k + 1),
                message: format!("a [{table}] scene where a stretch scene is expected"),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S5: &str = r#"
[geometry]
grid = 10
amplitude = 0.1
seed = 1
[tissue]
area_penalty = 5.0
[[tissue.nodal]]
k = 1.0
law = "elastic"
[[tissue.vertex]]
k = 0.1
law = "elastic"
[loading]
stretch = 0.3
steps = 60
"#;

    fn err(text: &str) -> SceneFileError {
        parse_scene(text, "t.toml").unwrap_err()
    }

    #[test]
    fn minimal_s5_parses() {
        // no [newton] table: the source's full Newton at every size
        let source = Stretch {
            newton: crate::solver::NewtonOptions::source(),
            ..Stretch::s5(1.0, 0.1, 5.0)
        };
        assert_eq!(parse_scene(S5, "t.toml").unwrap(), source);
    }

    #[test]
    fn errors_name_origin_key_and_line() {
        let e = err(&S5.replace("k = 0.1", "k = -0.1"));
        assert_eq!(e.key(), Some("tissue.vertex[0].k"));
        assert_eq!(e.line(), Some(12));
        let s = e.to_string();
        assert!(s.contains("t.toml") && s.contains("line 12"), "{s}");

        let e = err(&S5.replace("seed = 1", "seed = 1\ncolour = 2"));
        assert_eq!(e.key(), Some("geometry.colour"), "{e}");
        assert_eq!(e.line(), Some(6), "{e}");

        let e = err(&S5.replace("steps = 60", "steps = \"sixty\""));
        assert_eq!(e.key(), Some("loading.steps"), "{e}");
        assert_eq!(e.line(), Some(16), "{e}");
    }

    #[test]
    fn a_missing_section_is_not_put_in_the_first_table() {
        let text = S5.trim_start();
        let text = &text[..text.find("[loading]").unwrap()];
        let e = err(text);
        assert_eq!(e.key(), Some("loading"), "{e}");
        let e = err("[geometry]\ngrid = 1\namplitude = 0.0\nseed = 1\n");
        assert_eq!(e.key(), Some("tissue"), "{e}");
    }

    #[test]
    fn integers_are_accepted_as_floats() {
        let text = S5
            .replace("k = 1.0", "k = 1")
            .replace("stretch = 0.3", "stretch = 0");
        let scene = parse_scene(&text, "t.toml").unwrap();
        assert_eq!(scene.spec.nodal.branches[0].k, 1.0);
        assert_eq!(scene.stretch, 0.0);
    }

    #[test]
    fn law_parameters_are_checked_against_the_law() {
        let power = S5.replace(
            "k = 1.0\nlaw = \"elastic\"",
            "k = 1.0\nlaw = \"power\"\ngamma = 1.0\neps_c = 0.0",
        );
        let e = err(&power);
        assert_eq!(e.key(), Some("tissue.nodal[0].n"), "{e}");
        assert_eq!(e.line(), Some(10), "{e}");
        let e = err(&power.replace("eps_c = 0.0", "eps_c = 0.0\nn = -1.0"));
        assert_eq!(e.key(), Some("tissue.nodal[0].n"), "{e}");
        assert_eq!(e.line(), Some(13), "{e}");
        let e = err(&S5.replace(
            "law = \"elastic\"\n[[tissue.vertex]]",
            "law = \"elastic\"\neta = 1.0\n[[tissue.vertex]]",
        ));
        assert_eq!(e.key(), Some("tissue.nodal[0].eta"), "{e}");
        assert_eq!(e.line(), Some(11), "{e}");
    }
}
