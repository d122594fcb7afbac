//! Scenes read from TOML files.
//!
//! [`parse`] and [`load`] turn a TOML description into a [`Scene`] — a
//! [`Stretch`] (a `[loading]` table) or a [`WoundHealing`] (a `[wound]`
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
//! ```toml
//! [geometry]            # required: a perturbed grid of grid × grid unit squares
//! grid = 10             # ≥ 1 (squares along x)
//! grid_y = 10           # ≥ 1, squares along y (default: grid)
//! amplitude = 0.1       # perturbation, fraction of the spacing, in [0, 0.5)
//! seed = 1              # ≥ 0
//! surface = "plane"     # plane | half-cylinder | tilted-plane (a stretch on a
//!                       # surface in space, MODEL.md §13; default plane)
//! tilt = 0.7            # tilted-plane only: its angle about x (radians)
//! grid_z = 4            # [force] only: a 3D aggregate (S2) of
//!                       # (grid+1)(grid_y+1)(grid_z+1) nodes, ≥ 1
//!
//! [tissue]              # required; every key below is optional (defaults shown)
//! area_penalty = 5.0    # λ_A ≥ 0; 0: no area elements (default 0)
//! xi_penalty = 1.0      # λ_ξ ≥ 0 (default 1)
//! relaxed = "none"      # none | boundary | all (default none)
//! tol_r = 0.54          # boundary filter, in (0, 1) (default 0.54)
//! dt = 1.0              # Δt > 0 (default 1)
//! theta = 0.5           # θ in (0, 1] (default 0.5)
//! vertex_prestrain = 0.0  # > −1 (default 0)
//! flip_hysteresis = 0.0 # remodelling hysteresis (rad), in [0, π) (default 0)
//! area_transfer = "keep-reference"  # keep-reference | keep-pressure (default keep-reference)
//!
//! [[tissue.nodal]]      # zero or more parallel branches; none: no nodal bars
//! k = 1.0               # stiffness ≥ 0 (required, except for a dashpot, which takes none)
//! law = "elastic"       # elastic | active | power | maxwell | dashpot
//! # active: gamma, eps_c; power: gamma, eps_c, n; maxwell, dashpot: eta —
//! # each required by its law and refused by the others.
//!
//! [[tissue.vertex]]     # zero or more parallel branches; none: no vertex bars
//! k = 0.1
//! law = "elastic"
//!
//! [loading]             # a stretch scene: this table, or [wound], is required
//! stretch = 0.3         # final extension, fraction of the width (> −1)
//! steps = 60            # load steps ≥ 1
//! hold_steps = 0        # steps held at the final extension (default 0)
//! clamped = false       # true: whole boundary clamped (default false: rollers)
//! ends_held = false     # true: both ends held in x and y (the right one
//!                       # moved in x) instead of rollers; always on a surface
//! max_cuts = 6          # automatic load-step cutting, halvings per step, 0…30 (default 6)
//!
//! [force]               # an extension scene (S1): one elastic nodal branch only,
//! total = 2.0           # the total end force on the right side at the last step
//! steps = 80            # ≥ 1; the left side clamped; [remodel] may only be
//!                       # policy = "refresh", map = "none" (re-triangulated);
//!                       # with grid_z (an aggregate) any policy, map = "none"
//!
//! [wound]               # a wound-healing scene (S7): the whole boundary clamped
//! contract_steps = 50   # steps of contraction before ablation, ≥ 0
//! ablated_cells = 5     # cells nearest the centre ablated, ≥ 1
//! interior_stiffness = 0.1  # stiffness factor of the wound interior, ≥ 0
//! ring_delay = 12       # steps after ablation before the ring contracts, ≥ 0
//! ring_factor = 5.0     # factor on the wound-ring vertex bars' ε_c, > 0
//! heal_steps = 40       # steps after that, ≥ 0
//!
//! [remodel]             # optional; absent: a fixed topology
//! policy = "refresh"    # refresh | keep | ltensor
//! map = "full"          # none | full | split | split-balanced | source-full | source-split
//!
//! [newton]              # optional; every key optional, defaults of NewtonOptions::source()
//! criterion = "both"    # both | residual | step: which tests must hold
//! residual_tol = 1e-10  # > 0: ‖g‖ ≤ residual_tol · force scale
//! step_tol = 1e-10      # > 0: last step ‖δ‖ ≤ step_tol · length_scale
//! force_scale = 1.0     # > 0 (a fixed scale; absent with relative = true)
//! relative = false      # true: the force scale is the gross force ‖Σ|g_e|‖
//! length_scale = 1.0    # > 0
//! max_iterations = 50   # ≥ 1
//! line_search = true
//! armijo = 1e-4         # in (0, 1)
//! min_step = 1e-10      # in (0, 1]
//! keep_factorization = 0.25 # in (0, 1): modified Newton (absent: full Newton)
//! ```
//!
//! The maps `full` and `split` are [`MapVariant::Consistent`],
//! `source-full` and `source-split` the source's formulation
//! [`MapVariant::Source`]. A branch is kept as written (a `k = 0` branch
//! builds bars of zero stiffness). A dashpot branch takes no `k` (its
//! [`Branch::k`] is 0).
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
//! assert_eq!(parse_scene(text, "s5.toml").unwrap(), Stretch::s5(1.0, 0.1, 5.0));
//!
//! let err = parse_scene(&text.replace("k = 0.1", "k = -0.1"), "s5.toml").unwrap_err();
//! assert!(err.to_string().contains("tissue.vertex[0].k"), "{err}");
//! assert!(err.to_string().contains("line 12"), "{err}");
//! ```

mod context;
mod convert;
mod raw;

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
        /// 1-based line of the key (or of the syntax error).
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
            SceneFileError::Invalid { line, .. } => Some(*line),
            SceneFileError::Io { .. } => None,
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
                if key.is_empty() {
                    write!(f, "{origin}, line {line}: {message}")
                } else {
                    write!(f, "{origin}, line {line}: `{key}`: {message}")
                }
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
    let text = read_scene_text(path)?;
    parse(&text, &path.display().to_string())
}

/// Parses the TOML text of a scene (see the [module docs](self) for the
/// format); `origin` names the text in errors (usually the file's path).
pub fn parse(text: &str, origin: &str) -> Result<Scene, SceneFileError> {
    let cx = Context { text, origin };
    let file: File = toml::from_str(text).map_err(|e| cx.toml_error(&e))?;
    file.into_scene(&cx)
}

/// [`load`] of a stretch scene; a wound scene is an error.
pub fn load_scene(path: &Path) -> Result<Stretch, SceneFileError> {
    let text = read_scene_text(path)?;
    parse_scene(&text, &path.display().to_string())
}

/// [`parse`] of a stretch scene; a wound scene is an error naming its
/// `[wound]` table.
pub fn parse_scene(text: &str, origin: &str) -> Result<Stretch, SceneFileError> {
    match parse(text, origin)? {
        Scene::Stretch(s) => Ok(s),
        other => {
            let table = if matches!(other, Scene::Wound(_)) {
                "wound"
            } else {
                "force"
            };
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
        assert_eq!(
            parse_scene(S5, "t.toml").unwrap(),
            Stretch::s5(1.0, 0.1, 5.0)
        );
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
