//! Sensitivities and fits from Python, through the library's own code.
//!
//! It exists so that `monolayer.sensitivities(…)` gives the table
//! `monolayer sensitivity` writes and `monolayer.fit(…)` the fit
//! `monolayer fit` makes, by construction: [`sensitivities`] is
//! [`monolayer::sensitivity::sensitivities`], [`fit`] is
//! `monolayer::fit::fit` over the same [`SceneForward`] (or S8's single
//! element, `s8-bar`), its files `monolayer::fit::write_outputs`. The
//! pandas tables and the result object are the Python half's
//! (`monolayer/_fit.py`). Both release the GIL while they run.

use monolayer::fit::{Data, FitError, FitResult, HeldBar, SceneForward};
use monolayer::scenes::Scene;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

/// The name of S8's single element (no scene file).
const S8_BAR: &str = "s8-bar";

/// The scene as `run` loads it ([`crate::scenes::load`]), validated before
/// the fit's first run.
fn load(
    py: Python<'_>,
    scene: &str,
    text: Option<&str>,
    sets: &[String],
    seed: Option<u64>,
) -> PyResult<(String, Scene)> {
    let loaded = crate::scenes::load(py, scene, text, sets, seed)?;
    loaded
        .1
        .validate()
        .map_err(|e| crate::error(py, "SceneError", e.to_string(), &[]))?;
    Ok(loaded)
}

/// A fit's error: bad input (data, bounds, column, a scene that cannot be
/// fitted) is a `SceneError`, a run that failed or a file not written a
/// `RunError`.
fn fit_error(py: Python<'_>, e: FitError) -> PyErr {
    let class = match e {
        FitError::Output(_) => "RunError",
        FitError::Model(ref m) if m.starts_with("the run at") => "RunError",
        _ => "SceneError",
    };
    crate::error(py, class, e.to_string(), &[])
}

/// The sensitivities of `scene` in `params` (comma-separated keys), as
/// `(keys, columns, steps, times, values, derivatives, stopped)`: per
/// step its columns' values and `d(column)/d(key)` key-major (`None`
/// where not computed).
#[pyfunction]
#[pyo3(signature = (scene, params, text=None, sets=vec![], seed=None))]
#[allow(clippy::type_complexity)]
fn sensitivities(
    py: Python<'_>,
    scene: &str,
    params: &str,
    text: Option<&str>,
    sets: Vec<String>,
    seed: Option<u64>,
) -> PyResult<(
    Vec<String>,
    Vec<String>,
    Vec<usize>,
    Vec<f64>,
    Vec<Vec<f64>>,
    Vec<Vec<Option<f64>>>,
    Option<String>,
)> {
    let (_, loaded) = load(py, scene, text, &sets, seed)?;
    let dt = match &loaded {
        Scene::Stretch(s) => s.spec.dt,
        _ => f64::NAN, // refused below
    };
    let table = py
        .detach(|| monolayer::sensitivity::sensitivities(&loaded, params, &mut ()))
        .map_err(|e| {
            use monolayer::sensitivity::SensitivityFailure as F;
            let class = match e {
                F::Key(_) | F::Unsupported(_) => "SceneError",
                _ => "RunError",
            };
            crate::error(py, class, e.to_string(), &[])
        })?;
    let cells = table.keys.len() * table.columns.len();
    let derivatives = table
        .rows
        .iter()
        .map(|r| {
            if r.derivatives.is_empty() {
                vec![None; cells]
            } else {
                r.derivatives.iter().flatten().map(|&d| Some(d)).collect()
            }
        })
        .collect();
    Ok((
        table.keys.clone(),
        table.columns.clone(),
        table.rows.iter().map(|r| r.step).collect(),
        table.rows.iter().map(|r| r.step as f64 * dt).collect(),
        table.rows.iter().map(|r| r.values.clone()).collect(),
        derivatives,
        table.stopped.clone(),
    ))
}

/// Fits `params` (`key=lo:hi[:start],…`) of `scene` to the series
/// `times`, `values` (and `sigmas`) of `column`, as `monolayer fit` does;
/// with `out`, its files are written there. Returns the result as a dict.
#[pyfunction]
#[pyo3(signature = (scene, times, values, sigmas, column, params, text=None, sets=vec![], seed=None, out=None))]
#[allow(clippy::too_many_arguments)]
fn fit<'py>(
    py: Python<'py>,
    scene: &str,
    times: Vec<f64>,
    values: Vec<f64>,
    sigmas: Option<Vec<f64>>,
    column: &str,
    params: &str,
    text: Option<&str>,
    sets: Vec<String>,
    seed: Option<u64>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let data = Data::new(times, values, sigmas, "data").map_err(|e| fit_error(py, e))?;
    let params = monolayer::fit::parse_params(params).map_err(|e| fit_error(py, e))?;
    let (label, result, scene_file): (String, FitResult, Option<String>) =
        if scene == S8_BAR && text.is_none() {
            if !sets.is_empty() || seed.is_some() {
                return Err(crate::error(
                    py,
                    "SceneError",
                    "`s8-bar` (S8's single element) has no scene keys to override: fit its bar.k, \
                 bar.gamma, bar.eps_c, bar.n",
                    &[],
                ));
            }
            if column != "stress" {
                return Err(crate::error(
                    py,
                    "SceneError",
                    format!(
                        "column: `{column}` is not a column of `s8-bar`: its one column is `stress`"
                    ),
                    &[],
                ));
            }
            let mut bar = HeldBar::s8();
            let r = py
                .detach(|| monolayer::fit::fit(&mut bar, &params, &data))
                .map_err(|e| fit_error(py, e))?;
            (S8_BAR.to_string(), r, None)
        } else {
            let (label, loaded) = load(py, scene, text, &sets, seed)?;
            let mut forward = SceneForward::new(&loaded, column).map_err(|e| fit_error(py, e))?;
            let r = py
                .detach(|| monolayer::fit::fit(&mut forward, &params, &data))
                .map_err(|e| fit_error(py, e))?;
            let header = format!(
                "scene '{label}' with {} fitted by monolayer.fit to {} points of `{column}`",
                r.keys.join(", "),
                data.times.len()
            );
            let text = forward
                .scene_file(&r.keys, &r.values, &header)
                .map_err(|e| fit_error(py, e))?;
            (label, r, Some(text))
        };
    let d = PyDict::new(py);
    if let Some(dir) = &out {
        let title = format!("{label}: {column}, data and fit");
        let written =
            monolayer::fit::write_outputs(&result, dir, column, &title, scene_file.as_deref())
                .map_err(|e| fit_error(py, e))?;
        let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        d.set_item("written", names)?;
    }
    d.set_item("label", label)?;
    d.set_item("column", column)?;
    d.set_item("keys", result.keys.clone())?;
    d.set_item("start", result.start.clone())?;
    d.set_item("values", result.values.clone())?;
    d.set_item("stderr", crate::optional(py, result.stderr.clone()))?;
    d.set_item(
        "correlation",
        crate::optional(py, result.correlation.clone()),
    )?;
    d.set_item("singular_values", result.singular_values.clone())?;
    d.set_item("rank_deficient", result.rank_deficient)?;
    d.set_item("max_correlation", result.max_correlation)?;
    d.set_item("identifiable", result.identifiable())?;
    d.set_item("warnings", result.warnings.clone())?;
    d.set_item("iterations", result.iterations)?;
    d.set_item("evaluations", result.evaluations)?;
    d.set_item("termination", result.termination.clone())?;
    d.set_item("rss", result.rss)?;
    d.set_item("s2", result.s2)?;
    d.set_item("data_times", result.data.times.clone())?;
    d.set_item("data_values", result.data.values.clone())?;
    d.set_item("data_sigmas", result.data.sigmas.clone())?;
    d.set_item("model", result.model.clone())?;
    d.set_item("curve_times", result.curve.times.clone())?;
    d.set_item("curve_values", result.curve.values.clone())?;
    d.set_item("scene_file", crate::optional(py, scene_file))?;
    Ok(d)
}

/// The data file `path` read as `monolayer fit --data` reads it:
/// `(times, values, sigmas or None)`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn read_fit_data(
    py: Python<'_>,
    path: PathBuf,
) -> PyResult<(Vec<f64>, Vec<f64>, Option<Vec<f64>>)> {
    let text = std::fs::read_to_string(&path).map_err(|e| {
        crate::error(
            py,
            "SceneError",
            format!("data: cannot read the data file {}: {e}", path.display()),
            &[],
        )
    })?;
    let weighted = Data::parse(&text, &path.display().to_string()).map_err(|e| fit_error(py, e))?;
    // σ = 1 everywhere is what a file without the column gives
    let has_sigma = text
        .lines()
        .map(str::trim)
        .find(|l| {
            !l.is_empty()
                && !l.starts_with('#')
                && l.split(',').all(|c| c.trim().parse::<f64>().is_ok())
        })
        .is_some_and(|l| l.split(',').count() == 3);
    let sigmas = has_sigma.then_some(weighted.sigmas);
    Ok((weighted.times, weighted.values, sigmas))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_fit_data, m)?)?;
    m.add_function(wrap_pyfunction!(sensitivities, m)?)?;
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    Ok(())
}
