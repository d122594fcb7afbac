//! Sweeps from Python, through the command line's own sweep code.
//!
//! It exists so that `monolayer.sweep(…, executor=…)` can spread a sweep's
//! points over any `concurrent.futures.Executor` (Dask, Ray, loky) and
//! still give the table `monolayer sweep` writes, by construction rather
//! than by a second implementation: the points are [`Sweep::points`], a
//! point runs as the command line's shard `index/count` runs it
//! ([`sweep::run`]: the same scene, refusal record, folder and
//! `sweep.json`), and the table is [`sweep::collect`]'s `sweep.csv`. Only
//! the scheduling is Python's. Every function releases the GIL while it
//! works, so a Dask worker's other threads (its heartbeat) keep running.

use monolayer::sweep::{self, Sweep, SweepError};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

/// The sweep file `text` parsed as `monolayer sweep` parses it (`origin`
/// names it in errors; a base scene file is relative to `dir`).
fn parse(py: Python<'_>, text: &str, origin: &str, dir: &Path) -> PyResult<Sweep> {
    Sweep::parse(text, origin, dir).map_err(|e| error(py, e, None))
}

/// A sweep's error as the package's exception: a malformed sweep is a
/// `SceneError`, the rest (files, points not run or failed) a `RunError`
/// with the sweep's folder `out`.
fn error(py: Python<'_>, e: SweepError, out: Option<&Path>) -> PyErr {
    let class = match e {
        SweepError::Invalid { .. } => "SceneError",
        _ => "RunError",
    };
    let out = crate::optional(py, out.map(|p| p.display().to_string()));
    crate::error(py, class, e.to_string(), &[("out", out)])
}

/// `(base, grid, points)` of a sweep file's text: the base as resolved
/// (a built-in name or the scene file's path), whether it is a grid, and
/// every point as `(index, folder name, [(key, TOML literal)])` in the
/// command line's order.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn sweep_points(
    py: Python<'_>,
    text: &str,
    origin: &str,
    dir: PathBuf,
) -> PyResult<(String, bool, Vec<(usize, String, Vec<(String, String)>)>)> {
    let sweep = parse(py, text, origin, &dir)?;
    let points = sweep
        .points()
        .into_iter()
        .map(|p| (p.index, p.name, p.values))
        .collect();
    Ok((sweep.base, sweep.grid, points))
}

/// Runs point `index` of the sweep (`text`, `origin`, `dir` as for
/// [`sweep_points`]) into its folder under `out`, as `monolayer sweep
/// --shard index/count --jobs 1` would (`count`: the number of points,
/// checked), its run's solvers on `threads` threads. Returns `(completed,
/// message)`: the steps and seconds of a completed run, the error of a
/// failed one (its folder's manifest says it too). A point that fails is
/// a result, not an exception; an exception is a sweep that cannot run.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
fn sweep_run_point(
    py: Python<'_>,
    text: &str,
    origin: &str,
    dir: PathBuf,
    out: PathBuf,
    index: usize,
    count: usize,
    threads: usize,
) -> PyResult<(bool, String)> {
    let sweep = parse(py, text, origin, &dir)?;
    if sweep.count() != count || index >= count {
        let message = format!(
            "point {index} of {count}: the sweep has {} points (its file changed since the points were listed?)",
            sweep.count()
        );
        return Err(crate::error(py, "SceneError", message, &[]));
    }
    let ran = py.detach(|| {
        sweep::run(
            &sweep,
            &out,
            (index, count),
            threads.max(1),
            &|_: &sweep::Outcome| {},
        )
    });
    let outcomes = ran.map_err(|e| error(py, e, Some(&out)))?;
    match outcomes.into_iter().next().map(|o| o.result) {
        Some(Ok(s)) => Ok((true, format!("{} steps, {:.2} s", s.steps, s.seconds))),
        Some(Err(e)) => Ok((false, e)),
        None => Err(crate::error(
            py,
            "RunError",
            format!("point {index} of {count}: not run (a bug: please report it)"),
            &[],
        )),
    }
}

/// Collects the sweep folder `out` into `sweep.csv` (and `sweep.png`), as
/// `monolayer sweep --collect` does. Returns `(table path, None)`, or
/// `(table path, message)` when points did not complete (the table is
/// written, their status column says so); raises when points have not run
/// or ran another sweep's scene.
#[pyfunction]
fn sweep_collect(py: Python<'_>, out: PathBuf) -> PyResult<(String, Option<String>)> {
    match py.detach(|| sweep::collect(&out)) {
        Ok(table) => Ok((table.display().to_string(), None)),
        Err(e @ SweepError::Failed { .. }) => Ok((
            out.join(sweep::TABLE_FILE).display().to_string(),
            Some(e.to_string()),
        )),
        Err(e) => Err(error(py, e, Some(&out))),
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sweep_points, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_run_point, m)?)?;
    m.add_function(wrap_pyfunction!(sweep_collect, m)?)?;
    Ok(())
}
