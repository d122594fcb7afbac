//! Parameter sweeps: a base scene and keys with lists of values, run as
//! independent points — here in parallel, or spread over machines by
//! shards — and collected into one table.
//!
//! A sweep file:
//!
//! ```toml
//! base = "s5"              # a built-in scene, or a scene file (relative to this file)
//! mode = "grid"            # grid: every combination (default); zip: the i-th values together
//! [keys]                   # any scene key (`monolayer keys`), as for --set
//! "tissue.dt" = [0.5, 1.0]
//! "geometry.seed" = { from = 1, to = 3 }              # integers from..=to
//! "loading.stretch" = { from = 0.1, to = 0.3, count = 3 }  # evenly spaced floats
//! ```
//!
//! Points are numbered in a fixed order (keys sorted by name; in grid mode
//! the last key varies fastest); each runs into its own folder named by its
//! values (`tissue.dt=0.5,geometry.seed=1`), as `monolayer run` would. A
//! shard `K/N` (0 ≤ K < N) runs the points whose number is `K` modulo `N`,
//! so that a job array (`--shard $SLURM_ARRAY_TASK_ID/N`) or GNU parallel
//! covers a sweep with no scheduler of ours; [`collect`] then reads every
//! point's folder into `sweep.csv` (a row per point: its values, its status,
//! its summary) and `sweep.png`. The table holds no wall time, so it is the
//! same however the points were spread. Since the table is read from the
//! folders, every point's outcome is in its folder — a point refused before
//! its run too — and two points of one folder (a value listed twice) are
//! refused when the sweep is read.

use crate::output::{self, OutputError};
use crate::run::{RunOptions, RunSummary, preflight, run_scene_into};
use crate::scene_file::Override;
use crate::scenes::Scene;
use std::path::{Path, PathBuf};

/// The file a sweep writes into its folder: the points (so that
/// [`collect`] needs nothing else).
pub const POINTS_FILE: &str = "sweep.json";
/// The combined table.
pub const TABLE_FILE: &str = "sweep.csv";
/// The comparison plot.
pub const PLOT_FILE: &str = "sweep.png";

/// Why a sweep could not be read, run or collected.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep file is malformed.
    #[error("{origin}: {message}")]
    Invalid {
        /// The file.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// A file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// An output could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Points of the sweep have no run in the folder.
    #[error("{dir}: {} of {total} points not run yet: {}", .missing.len(), .missing.join(", "))]
    Missing {
        /// The sweep's folder.
        dir: String,
        /// The points' folders.
        missing: Vec<String>,
        /// All points.
        total: usize,
    },
    /// Points' folders hold the run of another sweep's scene.
    #[error("{dir}: {} of {total} points ran the scene of another sweep (its base or values changed since they ran): {}; run them again (their --shard, or the whole sweep) before --collect", .mixed.len(), .mixed.join(", "))]
    Mixed {
        /// The sweep's folder.
        dir: String,
        /// The points' folders.
        mixed: Vec<String>,
        /// All points.
        total: usize,
    },
    /// Points of the sweep ran and did not complete.
    #[error("{dir}: {} of {total} points did not complete: {} (the status column of {TABLE_FILE} and each one's manifest.json say why)", .failed.len(), .failed.join(", "))]
    Failed {
        /// The sweep's folder.
        dir: String,
        /// The points' folders.
        failed: Vec<String>,
        /// All points.
        total: usize,
    },
}

/// A parsed sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// The base scene: a built-in name, or a scene file's path (resolved).
    pub base: String,
    /// The keys and their values (TOML literals), sorted by key.
    pub keys: Vec<(String, Vec<String>)>,
    /// Every combination (`true`), or the i-th values together.
    pub grid: bool,
}

/// One point of a sweep.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Point {
    /// Its number (0-based).
    pub index: usize,
    /// Its folder, named by its values.
    pub name: String,
    /// `(key, value)` per swept key.
    pub values: Vec<(String, String)>,
}

impl Sweep {
    /// Reads a sweep file (see the [module docs](self)).
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(
            &text,
            &path.display().to_string(),
            path.parent().unwrap_or(Path::new(".")),
        )
    }

    /// Parses a sweep's text; a base scene file is relative to `dir`.
    pub fn parse(text: &str, origin: &str, dir: &Path) -> Result<Self, SweepError> {
        let bad = |message: String| SweepError::Invalid {
            origin: origin.to_string(),
            message,
        };
        let table: toml::Table = toml::from_str(text).map_err(|e| bad(e.message().to_string()))?;
        for key in table.keys() {
            if !["base", "mode", "keys"].contains(&key.as_str()) {
                return Err(bad(format!(
                    "unknown key `{key}` (expected base, mode, [keys])"
                )));
            }
        }
        let base = match table.get("base") {
            Some(toml::Value::String(s)) => s.clone(),
            _ => {
                return Err(bad(
                    "`base` must name a built-in scene or a scene file".into()
                ));
            }
        };
        // as `monolayer run` reads its argument (`run::scene_of`)
        let path = dir.join(&base);
        let base = if crate::run::names_scene_file(&base, || path.is_file()) {
            if !path.is_file() {
                return Err(bad(format!("base `{base}`: no file {}", path.display())));
            }
            path.display().to_string()
        } else if crate::run::builtin(&base).is_some() {
            base
        } else {
            return Err(bad(format!(
                "base `{base}` is neither a built-in scene nor a file ({})",
                path.display()
            )));
        };
        let grid = match table.get("mode").map(|v| v.as_str()) {
            None | Some(Some("grid")) => true,
            Some(Some("zip")) => false,
            _ => return Err(bad("`mode` must be \"grid\" or \"zip\"".into())),
        };
        let Some(toml::Value::Table(keys)) = table.get("keys") else {
            return Err(bad("no [keys] table: nothing to sweep".into()));
        };
        let mut swept = Vec::new();
        for (key, value) in keys {
            let values = values_of(value).map_err(|why| bad(format!("keys.\"{key}\": {why}")))?;
            if let Some((a, b)) = equal_values(&values) {
                return Err(bad(format!(
                    "keys.\"{key}\": the values {a} and {b} are the same value, which would run one point twice: list each value once"
                )));
            }
            // the key and each value as an override (checked when run)
            for v in &values {
                Override::parse(&format!("{key}={v}")).map_err(bad)?;
            }
            swept.push((key.clone(), values));
        }
        if swept.is_empty() {
            return Err(bad("[keys] is empty: nothing to sweep".into()));
        }
        swept.sort_by(|a, b| a.0.cmp(&b.0));
        if !grid && swept.iter().any(|(_, v)| v.len() != swept[0].1.len()) {
            let lengths: Vec<String> = swept
                .iter()
                .map(|(k, v)| format!("{k}: {}", v.len()))
                .collect();
            return Err(bad(format!(
                "mode = \"zip\" takes lists of one length ({})",
                lengths.join(", ")
            )));
        }
        let sweep = Sweep {
            base,
            keys: swept,
            grid,
        };
        let n = sweep.count();
        if n > MAX_POINTS {
            return Err(bad(format!("{n} points; a sweep has at most {MAX_POINTS}")));
        }
        // two points of one name would run into one folder
        let mut names: Vec<(String, usize)> = sweep
            .points()
            .into_iter()
            .map(|p| (p.name, p.index))
            .collect();
        names.sort();
        if let Some(w) = names.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(bad(format!(
                "points {} and {} are the same point ({}), which would run into one folder: list each value once",
                w[0].1, w[1].1, w[0].0
            )));
        }
        Ok(sweep)
    }

    /// The number of points.
    pub fn count(&self) -> usize {
        if self.grid {
            self.keys
                .iter()
                .try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()))
                .unwrap_or(usize::MAX)
        } else {
            self.keys[0].1.len()
        }
    }

    /// Every point, numbered.
    pub fn points(&self) -> Vec<Point> {
        (0..self.count())
            .map(|index| {
                let mut rest = index;
                let mut values: Vec<(String, String)> = Vec::with_capacity(self.keys.len());
                // grid: mixed radix, the last key fastest
                for (key, vals) in self.keys.iter().rev() {
                    let i = if self.grid {
                        let i = rest % vals.len();
                        rest /= vals.len();
                        i
                    } else {
                        index
                    };
                    values.push((key.clone(), vals[i].clone()));
                }
                values.reverse();
                let name = values
                    .iter()
                    .map(|(k, v)| format!("{k}={}", v.trim_matches('"')))
                    .collect::<Vec<_>>()
                    .join(",")
                    .replace(['/', '\\', ' '], "_");
                Point {
                    index,
                    name,
                    values,
                }
            })
            .collect()
    }

    /// The hash of `point`'s scene, as its run's manifest gives it
    /// (`scene_hash`); a point whose scene cannot be made has the hash
    /// its refusal records.
    pub fn scene_hash(&self, point: &Point) -> String {
        output::run_dir::fnv1a(
            &self
                .scene(point)
                .map(|s| format!("{s:?}"))
                .unwrap_or_default(),
        )
    }

    /// The scene of `point`: the base with the point's values set.
    pub fn scene(&self, point: &Point) -> Result<Scene, String> {
        let overrides: Vec<Override> = point
            .values
            .iter()
            .map(|(k, v)| Override::parse(&format!("{k}={v}")))
            .collect::<Result<_, _>>()?;
        crate::run::scene_of(&self.base, &overrides)
            .map(|(_, scene)| scene)
            .map_err(|e| e.to_string())
    }
}

/// The most points a sweep may have.
pub const MAX_POINTS: usize = 100_000;

/// A key's values: a list, or `{ from, to }` (integers) / `{ from, to,
/// count }` (evenly spaced floats), as TOML literals.
fn values_of(value: &toml::Value) -> Result<Vec<String>, String> {
    let literal = |v: &toml::Value| match v {
        toml::Value::Float(x) => format!("{x:?}"),
        other => other.to_string(),
    };
    match value {
        toml::Value::Array(items) if !items.is_empty() => Ok(items.iter().map(literal).collect()),
        toml::Value::Array(_) => Err("an empty list".into()),
        toml::Value::Table(t) => {
            let known = ["from", "to", "count"];
            if let Some(k) = t.keys().find(|k| !known.contains(&k.as_str())) {
                return Err(format!("unknown `{k}` in a range (from, to, count)"));
            }
            match (t.get("from"), t.get("to"), t.get("count")) {
                (Some(toml::Value::Integer(a)), Some(toml::Value::Integer(b)), None) => {
                    // (the width of a range of user numbers may overflow)
                    match b.checked_sub(*a) {
                        Some(w) if (0..MAX_POINTS as i64).contains(&w) => {
                            Ok((*a..=*b).map(|i| i.to_string()).collect())
                        }
                        _ => Err(format!(
                            "the range {a}..={b} is empty or has more than {MAX_POINTS} values"
                        )),
                    }
                }
                (Some(a), Some(b), Some(toml::Value::Integer(n))) => {
                    let (a, b) = (number(a)?, number(b)?);
                    if *n < 2 || *n > MAX_POINTS as i64 {
                        return Err(format!("count = {n}: expected 2…{MAX_POINTS}"));
                    }
                    if !(b - a).is_finite() {
                        return Err(format!(
                            "the range from {a:e} to {b:e} is wider than the largest number ({:e})",
                            f64::MAX
                        ));
                    }
                    let n = *n as usize;
                    Ok((0..n)
                        .map(|i| {
                            let x = a + (b - a) * i as f64 / (n - 1) as f64;
                            format!("{x:?}")
                        })
                        .collect())
                }
                _ => Err("a range is { from, to } (integers) or { from, to, count }".into()),
            }
        }
        other => Ok(vec![literal(other)]),
    }
}

/// Two of `values` (TOML literals), written differently, that parse to
/// the same value — numbers compared as numbers (`1` and `1.0`) — if any,
/// in their order.
fn equal_values(values: &[String]) -> Option<(&str, &str)> {
    // a key per value that is equal for equal values: an integer, or a
    // float that is one, as that integer; other floats by their bits
    // (0.0 and -0.0 as the integer 0); the rest by their TOML text
    let canonical = |v: &str| {
        let parsed = toml::from_str::<toml::Table>(&format!("v = {v}"))
            .ok()
            .and_then(|mut t| t.remove("v"));
        match parsed {
            Some(toml::Value::Integer(i)) => format!("i{i}"),
            Some(toml::Value::Float(f))
                if f.fract() == 0.0 && (f as i64) as f64 == f && f.abs() < 9.2e18 =>
            {
                format!("i{}", f as i64)
            }
            Some(toml::Value::Float(f)) => format!("f{:x}", f.to_bits()),
            Some(other) => format!("v{other}"),
            None => format!("t{v}"),
        }
    };
    let mut keyed: Vec<(String, usize)> = values
        .iter()
        .enumerate()
        .map(|(k, v)| (canonical(v), k))
        .collect();
    keyed.sort();
    keyed
        .windows(2)
        // (a value written twice alike is the points' names' check)
        .find(|w| w[0].0 == w[1].0 && values[w[0].1] != values[w[1].1])
        .map(|w| (values[w[0].1].as_str(), values[w[1].1].as_str()))
}

fn number(v: &toml::Value) -> Result<f64, String> {
    match v {
        toml::Value::Float(x) if x.is_finite() => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(format!("{other} is not a finite number")),
    }
}

/// What a point's run ended as.
#[derive(Debug)]
pub struct Outcome {
    /// The point.
    pub point: Point,
    /// Its summary, or the error that ended it.
    pub result: Result<RunSummary, String>,
}

/// Runs the points of shard `k` of `n` (all of them for `(0, 1)`) into
/// `out`, `jobs` at a time, writing [`POINTS_FILE`]; an unsharded sweep is
/// then collected ([`collect`]). A point that fails is an outcome, not an
/// error: its folder's manifest says why — also for a point refused before
/// its run (its scene invalid, too large), whose folder holds just that
/// manifest (`record_refusal`).
pub fn run(
    sweep: &Sweep,
    out: &Path,
    (k, n): (usize, usize),
    jobs: usize,
    progress: &(dyn Fn(&Outcome) + Sync),
) -> Result<Vec<Outcome>, SweepError> {
    if n == 0 || k >= n {
        return Err(SweepError::Invalid {
            origin: "--shard".into(),
            message: format!("{k}/{n}: expected K/N with 0 ≤ K < N"),
        });
    }
    std::fs::create_dir_all(out).map_err(|source| SweepError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let points = sweep.points();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| SweepError::Invalid {
            origin: "--jobs".into(),
            message: e.to_string(),
        })?;
    use rayon::prelude::*;
    // each point's scene hash: what `collect` checks its folder's run by
    let hashes: Vec<String> =
        pool.install(|| points.par_iter().map(|p| sweep.scene_hash(p)).collect());
    let list = serde_json::json!({
        "base": sweep.base,
        "keys": sweep.keys.iter().map(|(k, _)| k).collect::<Vec<_>>(),
        "points": points,
        "scene_hashes": hashes,
    });
    // every shard writes the same list (atomically): no shard waits for another
    output::write_summary_json(out.join(POINTS_FILE), &list)?;
    let mine: Vec<&Point> = points.iter().filter(|p| p.index % n == k).collect();
    let outcomes: Vec<Outcome> = pool.install(|| {
        mine.par_iter()
            .map(|point| {
                let (folder, options) = (out.join(&point.name), RunOptions::default());
                let scene = sweep.scene(point);
                let parameters = scene.as_ref().map(|s| format!("{s:?}")).unwrap_or_default();
                let checked = scene.and_then(|scene| {
                    preflight(&point.name, &scene, &folder, &options)
                        .map(|_| scene)
                        .map_err(|e| e.to_string())
                });
                let result = match checked {
                    Ok(scene) => {
                        run_scene_into(&point.name, &scene, &folder, &mut (), |_| {}, &options)
                            .map_err(|e| e.to_string())
                    }
                    Err(cause) => Err(record_refusal(&folder, &point.name, &parameters, cause)),
                };
                let outcome = Outcome {
                    point: (*point).clone(),
                    result,
                };
                progress(&outcome);
                outcome
            })
            .collect()
    });
    // the outcomes tell the points that failed
    if n == 1 {
        match collect(out) {
            Ok(_) | Err(SweepError::Failed { .. }) => {}
            Err(e) => return Err(e),
        }
    }
    Ok(outcomes)
}

/// Records in the point's folder `out` (taken as its run would take it)
/// that its run `name` (of a scene listed as `parameters`, empty if it
/// could not be made) was refused before its first step: a manifest
/// saying `failed`, with `cause`. Returns the cause, with why it could not
/// be recorded if so.
fn record_refusal(out: &Path, name: &str, parameters: &str, cause: String) -> String {
    let status = output::Status::Failed {
        step: None,
        cause: cause.clone(),
    };
    match output::RunDir::open(out, name, parameters, false)
        .and_then(|dir| dir.finish(&status).map_err(output::RunDirError::from))
    {
        Ok(_) => cause,
        Err(e) => format!("{cause} (not recorded in its folder: {e})"),
    }
}

/// Reads every point's folder of the sweep in `dir` into [`TABLE_FILE`]
/// and [`PLOT_FILE`]; points not run yet (no manifest) are an error naming
/// them, after the table of the others is written, and so are points whose
/// run did not complete (after the whole table is written). Points whose
/// run is of another scene than the sweep's (their manifest's
/// `scene_hash`: a shard run again after the sweep changed) are refused,
/// named, before any table is written: one table holds one sweep.
pub fn collect(dir: &Path) -> Result<PathBuf, SweepError> {
    let read = |path: &Path| {
        std::fs::read_to_string(path).map_err(|source| SweepError::Io {
            path: path.to_path_buf(),
            source,
        })
    };
    let list_path = dir.join(POINTS_FILE);
    let list: serde_json::Value =
        serde_json::from_str(&read(&list_path)?).map_err(|e| SweepError::Invalid {
            origin: list_path.display().to_string(),
            message: e.to_string(),
        })?;
    let points: Vec<Point> =
        serde_json::from_value(list["points"].clone()).map_err(|e| SweepError::Invalid {
            origin: list_path.display().to_string(),
            message: e.to_string(),
        })?;
    let hashes: Vec<String> = serde_json::from_value(list["scene_hashes"].clone())
        .ok()
        .filter(|h: &Vec<String>| h.len() == points.len())
        .ok_or_else(|| SweepError::Invalid {
            origin: list_path.display().to_string(),
            message: "no scene hash for each point (written by an earlier monolayer): run the sweep again".into(),
        })?;
    let mut mixed = Vec::new();
    for (p, hash) in points.iter().zip(&hashes) {
        let manifest: Option<serde_json::Value> =
            std::fs::read_to_string(dir.join(&p.name).join(output::MANIFEST_FILE))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok());
        if let Some(m) = manifest
            && m["scene_hash"].as_str() != Some(hash.as_str())
        {
            mixed.push(p.name.clone());
        }
    }
    if !mixed.is_empty() {
        return Err(SweepError::Mixed {
            dir: dir.display().to_string(),
            total: points.len(),
            mixed,
        });
    }
    let keys: Vec<String> = points
        .first()
        .map(|p| p.values.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let mut csv = String::from("point");
    for k in &keys {
        csv += &format!(",{k}");
    }
    csv += ",status,steps,newton_iterations,factorizations,remodelling_events,final_reaction,\
            final_wound_ratio,healing_ring_tension\n";
    let (mut missing, mut failed) = (Vec::new(), Vec::new());
    let mut plotted: Vec<(String, f64, f64)> = Vec::new();
    let mut wound = false;
    for p in &points {
        let folder = dir.join(&p.name);
        let manifest: Option<serde_json::Value> =
            std::fs::read_to_string(folder.join("manifest.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok());
        let Some(manifest) = manifest else {
            missing.push(p.name.clone());
            continue;
        };
        let status = manifest["status"].as_str().unwrap_or("unknown").to_string();
        if status != "complete" {
            failed.push(p.name.clone());
        }
        let summary: serde_json::Value = std::fs::read_to_string(folder.join(output::SUMMARY_FILE))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .filter(|_| status == "complete")
            .unwrap_or(serde_json::Value::Null);
        csv += &p.index.to_string();
        for (_, v) in &p.values {
            csv += &format!(",{}", output::quote(v.trim_matches('"')));
        }
        let field = |name: &str| match &summary[name] {
            serde_json::Value::Null => String::new(),
            v => v.to_string(),
        };
        csv += &format!(
            ",{status},{},{},{},{},{},{},{}\n",
            field("steps"),
            field("newton_iterations"),
            field("factorizations"),
            field("remodelling_events"),
            field("final_reaction"),
            field("final_wound_ratio"),
            field("healing_ring_tension")
        );
        // the plot: the headline value against the first key
        wound |= summary["final_wound_ratio"].is_number();
        let headline = summary["final_wound_ratio"]
            .as_f64()
            .or(summary["final_reaction"].as_f64());
        if let (Some(y), Some(x)) = (headline, p.values[0].1.parse::<f64>().ok()) {
            let rest: Vec<String> = p.values[1..]
                .iter()
                .map(|(k, v)| format!("{k}={}", v.trim_matches('"')))
                .collect();
            plotted.push((rest.join(", "), x, y));
        }
    }
    let table = dir.join(TABLE_FILE);
    crate::output::write_atomically(&table, |tmp| {
        std::fs::write(tmp, &csv).map_err(|source| OutputError::Io {
            path: table.clone(),
            source,
        })
    })?;
    if !plotted.is_empty() {
        let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
        for (label, x, y) in plotted {
            match series.iter_mut().find(|(l, _)| *l == label) {
                Some((_, pts)) => pts.push((x, y)),
                None => series.push((label, vec![(x, y)])),
            }
        }
        let y_label = if wound {
            "final wound-area ratio r_A"
        } else {
            "final reaction (E/ℓ)"
        };
        let plot = dir.join(PLOT_FILE);
        output::plot_series(
            &plot,
            &format!("sweep over {}", keys.first().map_or("", String::as_str)),
            keys.first().map_or("", String::as_str),
            y_label,
            &series,
            output::DEFAULT_PLOT_SIZE,
        )?;
    }
    if !missing.is_empty() {
        return Err(SweepError::Missing {
            dir: dir.display().to_string(),
            total: points.len(),
            missing,
        });
    }
    if !failed.is_empty() {
        return Err(SweepError::Failed {
            dir: dir.display().to_string(),
            total: points.len(),
            failed,
        });
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_and_zip_points_are_numbered_and_named() {
        let text = "base = \"s5\"\n[keys]\n\"tissue.dt\" = [0.5, 1.0]\n\"geometry.seed\" = { from = 1, to = 3 }\n";
        let s = Sweep::parse(text, "t", Path::new(".")).unwrap();
        let p = s.points();
        assert_eq!(p.len(), 6);
        // keys sorted: geometry.seed, tissue.dt; the last fastest
        assert_eq!(p[0].name, "geometry.seed=1,tissue.dt=0.5");
        assert_eq!(p[1].name, "geometry.seed=1,tissue.dt=1.0");
        assert_eq!(p[5].name, "geometry.seed=3,tissue.dt=1.0");
        let zip = text.replace("[keys]", "mode = \"zip\"\n[keys]");
        let e = Sweep::parse(&zip, "t", Path::new(".")).unwrap_err();
        assert!(e.to_string().contains("one length"), "{e}");
        let zip = zip.replace("to = 3 }", "to = 2 }");
        let p = Sweep::parse(&zip, "t", Path::new(".")).unwrap().points();
        assert_eq!(p.len(), 2);
        assert_eq!(p[1].name, "geometry.seed=2,tissue.dt=1.0");
        let spaced =
            "base = \"s5\"\n[keys]\n\"loading.stretch\" = { from = 0.1, to = 0.3, count = 3 }\n";
        let p = Sweep::parse(spaced, "t", Path::new(".")).unwrap().points();
        assert_eq!(p[2].values[0].1, "0.3");
        for bad in [
            "base = \"nope\"\n[keys]\na.b = [1]\n",
            "base = \"s5\"\n",
            "base = \"s5\"\n[keys]\n\"a.b\" = []\n",
            "base = \"s5\"\nmode = \"all\"\n[keys]\n\"a.b\" = [1]\n",
            "base = \"s5\"\n[keys]\nnotable = [1]\n",
            "base = \"s5\"\n[keys]\n\"a.b\" = { from = 3, to = 1 }\n",
        ] {
            assert!(Sweep::parse(bad, "t", Path::new(".")).is_err(), "{bad}");
        }
    }

    /// A range too long for any sweep, or whose width overflows, is an
    /// error naming its key — never a panic or an allocation that fails.
    #[test]
    fn huge_ranges_are_errors_naming_the_key() {
        for range in [
            "{ from = -9223372036854775808, to = 9223372036854775807 }",
            "{ from = -9000000000000000000, to = 9000000000000000000 }",
            "{ from = 0, to = 9223372036854775807 }",
            "{ from = -1.7e308, to = 1.7e308, count = 3 }",
            "{ from = -9e18, to = 9e18 }",
        ] {
            let text = format!("base = \"s5\"\n[keys]\n\"geometry.seed\" = {range}\n");
            let e = Sweep::parse(&text, "t", Path::new("."))
                .unwrap_err()
                .to_string();
            assert!(e.contains("keys.\"geometry.seed\""), "{range}: {e}");
        }
    }

    /// Two values of a key that parse to the same number are one point,
    /// refused naming both.
    #[test]
    fn equal_values_of_a_key_are_refused_naming_both() {
        for (list, first, second) in [("[1, 1.0]", "1", "1.0"), ("[2.5, 3, 3.0]", "3", "3.0")] {
            let text = format!("base = \"s5\"\n[keys]\n\"tissue.dt\" = {list}\n");
            let e = Sweep::parse(&text, "t", Path::new("."))
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("keys.\"tissue.dt\"") && e.contains(first) && e.contains(second),
                "{list}: {e}"
            );
        }
        let distinct = "base = \"s5\"\n[keys]\n\"tissue.dt\" = [1, 1.5]\n";
        assert_eq!(
            Sweep::parse(distinct, "t", Path::new(".")).unwrap().count(),
            2
        );
    }
}
