//! Scenes from Python: the built-in list, templates, overrides, runs.
//!
//! A run is the command line's `monolayer run` — the same scene parsing,
//! overrides, folder transaction and outputs ([`run::run_scene_into`]) —
//! on a worker thread. The calling thread releases the GIL and waits; every
//! tenth of a second it takes the GIL back to see Ctrl-C (Python's signal
//! handler only marks it) and to hand the worker's progress to the
//! caller's callback. Ctrl-C, or an exception in the callback, asks the
//! run to stop after the step in progress: its folder is consistent (its
//! manifest says `interrupted`) and the exception is raised then.

use monolayer::aggregate::Aggregate;
use monolayer::output::{FieldKind, Frame};
use monolayer::pipeline::Hooks;
use monolayer::run::{self, RunError, RunOptions, StepProgress};
use monolayer::scene_file::{Override, SceneFileError};
use monolayer::scenes::wound::{Changes, PHASES, WoundControl, WoundStep};
use monolayer::system::System;
use monolayer::tissue::Tissue;
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

/// `[(name, description)]` of the built-in scenes.
#[pyfunction]
fn scenes() -> Vec<(&'static str, &'static str)> {
    run::SCENES.to_vec()
}

/// The scene file of built-in scene `name`.
#[pyfunction]
fn template(py: Python<'_>, name: &str) -> PyResult<String> {
    match run::template(name) {
        Some(Ok(text)) => Ok(text),
        Some(Err(e)) => Err(crate::error(py, "SceneError", e.to_string(), &[])),
        None => Err(crate::error(
            py,
            "SceneError",
            RunError::UnknownScene(name.into()).to_string(),
            &[],
        )),
    }
}

/// Every key a scene file may hold, as the Markdown table of
/// `monolayer keys`.
#[pyfunction]
fn keys_markdown() -> String {
    monolayer::scene_file::keys::markdown()
}

/// Every column a `series.csv` may hold, as a Markdown table.
#[pyfunction]
fn columns_markdown() -> String {
    run::columns_markdown()
}

/// A Python value as a TOML value: bool, int, float, str, a list, a dict
/// (a table); `what` names it in errors.
fn toml_value(py: Python<'_>, v: &Bound<'_, PyAny>, what: &str) -> PyResult<toml::Value> {
    use pyo3::types::{PyBool, PyFloat, PyInt, PyString};
    let bad = |why: &str| crate::error(py, "SceneError", format!("{what}: {why}"), &[]);
    Ok(if v.is_instance_of::<PyBool>() {
        toml::Value::Boolean(v.extract()?)
    } else if v.is_instance_of::<PyInt>() {
        toml::Value::Integer(v.extract().map_err(|_| bad("an integer beyond 64 bits"))?)
    } else if v.is_instance_of::<PyFloat>() {
        toml::Value::Float(v.extract()?)
    } else if v.is_instance_of::<PyString>() {
        toml::Value::String(v.extract()?)
    } else if let Ok(d) = v.cast::<PyDict>() {
        toml::Value::Table(toml_table(py, d, what)?)
    } else if let Ok(items) = v.try_iter() {
        let mut array = Vec::new();
        for (k, item) in items.enumerate() {
            array.push(toml_value(py, &item?, &format!("{what}[{k}]"))?);
        }
        toml::Value::Array(array)
    } else if let Ok(x) = v.call_method0("__float__").and_then(|f| f.extract::<f64>()) {
        // a numpy scalar
        toml::Value::Float(x)
    } else {
        return Err(bad(&format!(
            "a {} is not a scene-file value (bool, int, float, str, list, dict)",
            v.get_type().name()?
        )));
    })
}

/// A Python dict as a TOML table; `what` names it in errors.
fn toml_table(py: Python<'_>, d: &Bound<'_, PyDict>, what: &str) -> PyResult<toml::Table> {
    let mut table = toml::Table::new();
    for (k, item) in d.iter() {
        let k: String = k.extract().map_err(|_| {
            let why = format!("{what}: a table key that is not a string");
            crate::error(py, "SceneError", why, &[])
        })?;
        let value = toml_value(py, &item, &format!("{what}.{k}"))?;
        table.insert(k, value);
    }
    Ok(table)
}

/// A scene given as a dict, as scene-file text.
#[pyfunction]
fn toml_text(py: Python<'_>, scene: &Bound<'_, PyDict>) -> PyResult<String> {
    toml::to_string(&toml_table(py, scene, "scene")?)
        .map_err(|e| crate::error(py, "SceneError", format!("scene: {e}"), &[]))
}

/// One override's value as a TOML literal (`0.05`, `"keep"`, `[1, 2]`).
#[pyfunction]
fn toml_literal(py: Python<'_>, key: &str, value: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(toml_value(py, value, key)?.to_string())
}

/// `key=value` overrides (the values already TOML literals) parsed as
/// `--set` parses them, then `--seed`.
fn overrides(py: Python<'_>, sets: &[String], seed: Option<u64>) -> PyResult<Vec<Override>> {
    let mut all = sets
        .iter()
        .map(|s| Override::parse(s))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| crate::error(py, "SceneError", e, &[]))?;
    all.extend(seed.map(Override::seed));
    Ok(all)
}

/// The error of reading a scene, as `SceneError` with the key and line
/// the scene-file error names.
fn scene_error(py: Python<'_>, e: Box<dyn std::error::Error + Send + Sync>) -> PyErr {
    let (key, line) = match e.downcast_ref::<SceneFileError>() {
        Some(f) => (f.key().map(str::to_string), f.line()),
        None => (None, None),
    };
    crate::error(
        py,
        "SceneError",
        e.to_string(),
        &[
            ("key", crate::optional(py, key)),
            ("line", crate::optional(py, line)),
        ],
    )
}

/// The scene `scene` names (a built-in name or a scene file's path) or
/// the scene file `text` (labelled `label`), overrides applied.
pub(crate) fn load(
    py: Python<'_>,
    scene: &str,
    text: Option<&str>,
    sets: &[String],
    seed: Option<u64>,
) -> PyResult<(String, monolayer::scenes::Scene)> {
    let all = overrides(py, sets, seed)?;
    match text {
        Some(text) => monolayer::scene_file::parse_with(text, &format!("scene {scene}"), &all)
            .map(|s| (scene.to_string(), s))
            .map_err(|e| scene_error(py, Box::new(e))),
        None => run::scene_of(scene, &all).map_err(|e| scene_error(py, e)),
    }
}

/// The scene as a scene file, after overrides (what a run of it would
/// write as `scene.toml`).
#[pyfunction]
#[pyo3(signature = (scene, text=None, sets=vec![], seed=None))]
fn scene_file(
    py: Python<'_>,
    scene: &str,
    text: Option<&str>,
    sets: Vec<String>,
    seed: Option<u64>,
) -> PyResult<String> {
    let (label, loaded) = load(py, scene, text, &sets, seed)?;
    monolayer::scene_file::template(&loaded, &format!("{label}, from Python."))
        .map_err(|e| crate::error(py, "SceneError", e.to_string(), &[]))
}

/// What a dry run finds (`monolayer validate`): sizes and estimates.
#[pyfunction]
#[pyo3(signature = (scene, text=None, sets=vec![], seed=None, max_memory=None, frames_every=None))]
fn validate<'py>(
    py: Python<'py>,
    scene: &str,
    text: Option<&str>,
    sets: Vec<String>,
    seed: Option<u64>,
    max_memory: Option<f64>,
    frames_every: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let (_, loaded) = load(py, scene, text, &sets, seed)?;
    let dry = py
        .detach(move || run::dry_run(&loaded, max_memory, frames_every))
        .map_err(|e| run_error(py, e, None))?;
    let d = PyDict::new(py);
    d.set_item("steps", dry.steps)?;
    d.set_item("nodes", dry.nodes)?;
    d.set_item("unknowns", dry.unknowns)?;
    d.set_item("tangent_nnz", dry.tangent_nnz)?;
    d.set_item("factor_nnz", dry.factor_nnz)?;
    d.set_item("memory", dry.memory)?;
    d.set_item("disk", dry.disk)?;
    d.set_item("step_iterations", dry.step_iterations)?;
    d.set_item("iteration_seconds", dry.iteration_seconds)?;
    d.set_item("setup_seconds", dry.setup_seconds)?;
    d.set_item("probed_steps", dry.probed_steps)?;
    d.set_item("step_seconds", dry.step_seconds)?;
    d.set_item("frame_seconds", dry.frame_seconds)?;
    d.set_item("remodel_seconds", dry.remodel_seconds)?;
    d.set_item("seconds", dry.seconds)?;
    Ok(d)
}

/// A failed run as `RunError` (with the step it stopped at and its
/// folder), a `SceneError` for an unknown scene or an invalid parameter.
fn run_error(py: Python<'_>, e: RunError, out: Option<&PathBuf>) -> PyErr {
    let class = match &e {
        RunError::UnknownScene(_) => "SceneError",
        RunError::Scene(
            monolayer::pipeline::SceneError::Parameter { .. }
            | monolayer::pipeline::SceneError::Invalid { .. },
        ) => "SceneError",
        _ => "RunError",
    };
    let step = match &e {
        RunError::Interrupted { step } | RunError::TimeLimit { step, .. } => Some(*step),
        e => e.step(),
    };
    let attrs = [
        ("step", crate::optional(py, step)),
        (
            "out",
            crate::optional(py, out.map(|p| p.display().to_string())),
        ),
    ];
    crate::error(py, class, e.to_string(), &attrs)
}

/// Which steps' frames a run keeps in memory.
#[derive(Clone)]
enum Wanted {
    All,
    Steps(Vec<usize>),
}

impl Wanted {
    fn wants(&self, step: usize) -> bool {
        match self {
            Wanted::All => true,
            Wanted::Steps(s) => s.contains(&step),
        }
    }
}

/// The hooks of a Python run: the frames asked for, kept as they pass,
/// and the per-step callback of a steered wound run.
struct Frames {
    wanted: Option<Wanted>,
    kept: Vec<(usize, Frame)>,
    steer: Option<Steer>,
}

/// A wound run steered by `on_step(step, state)`: called after every
/// converged step (the worker thread takes the GIL), its returned changes
/// go to the scene's [`WoundControl`], which the wound protocol applies at
/// the start of the next step (no pipeline hook may change the
/// simulation). An exception, or a change it cannot make, stops the run
/// after the step (as Ctrl-C does) and is raised.
struct Steer {
    callback: Py<PyAny>,
    control: WoundControl,
    /// Branches of the nodal and vertex networks (what `tissue.nodal[i].k`
    /// may name).
    branches: [usize; 2],
    interrupt: Arc<AtomicBool>,
    failed: Option<PyErr>,
}

/// The keys an `on_step` callback may change.
const STEERED: &str = "wound.ring_factor, tissue.nodal[i].k, tissue.vertex[i].k";

impl Steer {
    fn step(&mut self, step: usize, tissue: &Tissue, state: &[f64]) {
        if self.failed.is_some() {
            return;
        }
        let done = Python::attach(|py| -> PyResult<()> {
            let d = PyDict::new(py);
            d.set_item("step", step)?;
            let row = self.control.row().filter(|r| r.step == step);
            d.set_item("time", crate::optional(py, row.as_ref().map(|r| r.time)))?;
            d.set_item(
                "row",
                crate::optional(py, row.as_ref().map(|r| row_dict(py, r)).transpose()?),
            )?;
            let n = tissue.nodes.len();
            let nodes: Vec<f64> = (0..n)
                .flat_map(|i| tissue.node_position(state, i))
                .collect();
            d.set_item("nodes", PyArray1::from_vec(py, nodes).reshape([n, 2])?)?;
            let cells = tissue.topology.cells();
            let ids: Vec<i64> = cells.iter().map(|c| i64::from(c.node)).collect();
            d.set_item("cell_id", PyArray1::from_vec(py, ids))?;
            d.set_item(
                "cell_area",
                PyArray1::from_vec(py, tissue.cell_areas(state)),
            )?;
            let back = self.callback.call1(py, (step, d))?;
            let back = back.bind(py);
            if back.is_none() {
                return Ok(());
            }
            let bad = |why: String| {
                crate::error(
                    py,
                    "SceneError",
                    format!("on_step at step {step}: {why}"),
                    &[],
                )
            };
            let changes = back.cast::<PyDict>().map_err(|_| {
                bad(format!(
                    "returned a {}: expected None or a dict {{key: value}} of {STEERED}",
                    back.get_type().name().map_or("?".into(), |n| n.to_string())
                ))
            })?;
            let mut c = Changes::default();
            for (key, value) in changes.iter() {
                let key: String = key
                    .extract()
                    .map_err(|_| bad("a key that is not a string".into()))?;
                let value: f64 = value
                    .extract()
                    .ok()
                    .filter(|v: &f64| v.is_finite() && *v > 0.0)
                    .ok_or_else(|| bad(format!("{key} = {value}: expected a finite number > 0")))?;
                let branch = |network: &str, n: usize| -> PyResult<usize> {
                    key.strip_prefix(&format!("tissue.{network}["))
                        .and_then(|r| r.strip_suffix("].k"))
                        .and_then(|i| i.parse::<usize>().ok())
                        .filter(|&i| i < n)
                        .ok_or_else(|| bad(format!("{key}: the {network} network has {n} branch(es), tissue.{network}[0…{}].k", n.saturating_sub(1))))
                };
                if key == "wound.ring_factor" {
                    c.ring_factor = Some(value);
                } else if key.starts_with("tissue.nodal[") {
                    c.nodal_k.push((branch("nodal", self.branches[0])?, value));
                } else if key.starts_with("tissue.vertex[") {
                    c.vertex_k
                        .push((branch("vertex", self.branches[1])?, value));
                } else {
                    return Err(bad(format!(
                        "{key} is not a parameter a callback changes (it changes {STEERED})"
                    )));
                }
            }
            self.control.change(c);
            Ok(())
        });
        if let Err(e) = done {
            self.failed = Some(e);
            self.interrupt.store(true, Ordering::Relaxed);
        }
    }
}

/// A wound step's row as a dict of its `series.csv` columns (the
/// remodelling's not yet counted; an empty cell is `None`).
fn row_dict<'py>(py: Python<'py>, r: &WoundStep) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let e = &r.energies;
    d.set_item("step", r.step)?;
    d.set_item("time", r.time)?;
    d.set_item("phase", PHASES.get(usize::from(r.phase)).copied())?;
    d.set_item("wound_area", r.wound_area)?;
    d.set_item(
        "wound_ratio",
        crate::optional(py, Some(r.wound_ratio).filter(|x| x.is_finite())),
    )?;
    d.set_item("ring_tension", r.ring_tension)?;
    for (k, v) in [
        ("energy_nodal", e.nodal),
        ("energy_vertex", e.vertex),
        ("energy_area", e.area),
        ("energy_xi", e.xi),
    ] {
        d.set_item(k, v)?;
    }
    d.set_item("newton_iterations", r.iterations)?;
    d.set_item("factorizations", r.factorizations)?;
    d.set_item("e_nodal", r.e_nodal)?;
    d.set_item("e_vertex", r.e_vertex)?;
    d.set_item("inverted_triangles", r.inverted_triangles)?;
    d.set_item("nonpositive_cells", r.nonpositive_cells)?;
    d.set_item("min_barycentric", crate::optional(py, r.min_barycentric))?;
    Ok(d)
}

impl Frames {
    fn keep(&mut self, step: usize, frame: impl FnOnce() -> Frame) -> ControlFlow<()> {
        if self.wanted.as_ref().is_some_and(|w| w.wants(step)) {
            self.kept.push((step, frame()));
        }
        ControlFlow::Continue(())
    }
}

macro_rules! keep_frames {
    ($body:ty) => {
        impl Hooks<$body> for Frames {
            fn after_step(
                &mut self,
                step: usize,
                tissue: &$body,
                system: &System,
                state: &[f64],
            ) -> ControlFlow<()> {
                self.keep(step, || tissue.frame(system.model(), state, 0.0))
            }
        }
    };
}

impl Hooks<Tissue> for Frames {
    fn after_step(
        &mut self,
        step: usize,
        tissue: &Tissue,
        system: &System,
        state: &[f64],
    ) -> ControlFlow<()> {
        if let Some(s) = &mut self.steer {
            s.step(step, tissue, state);
        }
        self.keep(step, || tissue.frame(system.model(), state, 0.0))
    }
}

keep_frames!(Tissue<3>);
keep_frames!(Aggregate);

/// A field's values as numpy: float64, int32 for an integer field, `(n, 3)`
/// for a vector field.
fn field_array<'py>(
    py: Python<'py>,
    values: &[f64],
    kind: FieldKind,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(match kind {
        FieldKind::Real => PyArray1::from_vec(py, values.to_vec()).into_any(),
        FieldKind::Integer => {
            PyArray1::from_vec(py, values.iter().map(|&v| v as i32).collect()).into_any()
        }
        FieldKind::Vector => PyArray1::from_vec(py, values.to_vec())
            .reshape([values.len() / 3, 3])?
            .into_any(),
    })
}

fn fields<'py>(
    py: Python<'py>,
    fields: &[monolayer::output::Field],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for f in fields {
        d.set_item(&f.name, field_array(py, &f.values, f.kind)?)?;
    }
    Ok(d)
}

fn points<'py>(py: Python<'py>, p: &[[f64; 3]]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = p.iter().flatten().copied().collect();
    Ok(PyArray1::from_vec(py, flat)
        .reshape([p.len(), 3])?
        .into_any())
}

fn indices<'py, const N: usize>(py: Python<'py>, p: &[[u32; N]]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<i64> = p.iter().flatten().map(|&i| i64::from(i)).collect();
    Ok(PyArray1::from_vec(py, flat)
        .reshape([p.len(), N])?
        .into_any())
}

/// A frame as a dict of numpy arrays (the keys of [`Frame`]; cells as a
/// list of vertex-index arrays).
fn frame_dict<'py>(py: Python<'py>, step: usize, f: &Frame) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", step)?;
    d.set_item("nodes", points(py, &f.nodes)?)?;
    d.set_item("nodal_bars", indices(py, &f.nodal_bars)?)?;
    d.set_item("vertices", points(py, &f.vertices)?)?;
    d.set_item("vertex_bars", indices(py, &f.vertex_bars)?)?;
    d.set_item("tetrahedra", indices(py, &f.tetrahedra)?)?;
    let cells = PyList::empty(py);
    for c in &f.cells {
        cells.append(PyArray1::from_vec(
            py,
            c.iter().map(|&i| i64::from(i)).collect(),
        ))?;
    }
    d.set_item("cells", cells)?;
    d.set_item("nodal_bar_fields", fields(py, &f.nodal_bar_fields)?)?;
    d.set_item("vertex_bar_fields", fields(py, &f.vertex_bar_fields)?)?;
    d.set_item("cell_fields", fields(py, &f.cell_fields)?)?;
    d.set_item("vertex_fields", fields(py, &f.vertex_fields)?)?;
    d.set_item("node_fields", fields(py, &f.node_fields)?)?;
    Ok(d)
}

/// Runs a scene into `out` (see the module doc); returns the summary's
/// JSON text and the frames asked for (`frames`: None, "all" or a list of
/// steps) as dicts.
#[pyfunction]
#[pyo3(signature = (scene, out, text=None, sets=vec![], seed=None, frames=None, progress=None, force=false, time_limit=None, max_memory=None, formats=None, frames_every=None, on_step=None))]
#[allow(clippy::too_many_arguments)]
fn run_scene<'py>(
    py: Python<'py>,
    scene: &str,
    out: PathBuf,
    text: Option<&str>,
    sets: Vec<String>,
    seed: Option<u64>,
    frames: Option<Bound<'py, PyAny>>,
    progress: Option<Bound<'py, PyAny>>,
    force: bool,
    time_limit: Option<f64>,
    max_memory: Option<f64>,
    formats: Option<&str>,
    frames_every: Option<usize>,
    on_step: Option<Bound<'py, PyAny>>,
) -> PyResult<(String, Bound<'py, PyList>)> {
    let (label, mut loaded) = load(py, scene, text, &sets, seed)?;
    let interrupt = Arc::new(AtomicBool::new(false));
    let steer = match (on_step, &mut loaded) {
        (None, _) => None,
        (Some(f), monolayer::scenes::Scene::Wound(w)) => {
            let control = WoundControl::new();
            w.control = Some(control.clone());
            let branches = [w.spec.nodal.branches.len(), w.spec.vertex.branches.len()];
            Some(Steer {
                callback: f.unbind(),
                control,
                branches,
                interrupt: interrupt.clone(),
                failed: None,
            })
        }
        (Some(_), other) => {
            let why = format!(
                "on_step: a per-step callback steers wound scenes (s7 and its variants); {} is not one",
                other.kind().describe()
            );
            return Err(crate::error(py, "SceneError", why, &[]));
        }
    };
    let wanted = match &frames {
        None => None,
        Some(f) if f.extract::<String>().is_ok_and(|s| s == "all") => Some(Wanted::All),
        Some(f) => Some(Wanted::Steps(f.extract::<Vec<usize>>().map_err(|_| {
            crate::error(
                py,
                "SceneError",
                "frames: expected None, \"all\" or a list of step numbers",
                &[],
            )
        })?)),
    };
    if let Some(t) = time_limit.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(crate::error(
            py,
            "SceneError",
            format!("time_limit {t}: expected a number of seconds > 0"),
            &[],
        ));
    }
    let formats = monolayer::output::ImageFormats::parse(formats.unwrap_or("png"))
        .map_err(|e| crate::error(py, "SceneError", format!("formats: {e}"), &[]))?;
    let options = RunOptions {
        force,
        time_limit,
        interrupt: Some(interrupt.clone()),
        max_memory,
        formats,
        frames_every,
        ..RunOptions::default()
    };
    let (tx, mut rx) = mpsc::channel::<StepProgress>();
    // why the caller stopped the run: Ctrl-C or the callback's exception
    let mut stopped: Option<PyErr> = None;
    let (result, kept, failed) = std::thread::scope(|s| {
        let worker = s.spawn(|| {
            let tx = tx;
            let mut hooks = Frames {
                wanted,
                kept: Vec::new(),
                steer,
            };
            let result = run::run_scene_into(
                &label,
                &loaded,
                &out,
                &mut hooks,
                |p: &StepProgress| {
                    let _ = tx.send(*p);
                },
                &options,
            );
            (result, hooks.kept, hooks.steer.and_then(|s| s.failed))
        });
        loop {
            let (back, message) = py.detach(move || {
                let m = rx.recv_timeout(Duration::from_millis(100));
                (rx, m)
            });
            rx = back;
            let mut failed = None;
            match message {
                Ok(p) => {
                    if let Some(callback) = progress.as_ref().filter(|_| stopped.is_none()) {
                        let args = (p.step, p.total, p.iterations, p.residual);
                        failed = callback.call1(args).err();
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            if let Some(e) = failed.or_else(|| py.check_signals().err()) {
                interrupt.store(true, Ordering::Relaxed);
                stopped.get_or_insert(e);
            }
        }
        // the worker has dropped its sender: it is done
        py.detach(|| worker.join())
    })
    .map_err(|_| {
        crate::error(
            py,
            "RunError",
            "the run panicked (a bug: please report it)",
            &[],
        )
    })?;
    // the callback's exception is why the run stopped
    if let Some(e) = failed {
        return Err(e);
    }
    match (result, stopped) {
        // the run stopped after a step, its folder consistent; the
        // message says what the folder holds
        (result, Some(e)) if e.is_instance_of::<PyKeyboardInterrupt>(py) => {
            let message = match result {
                Ok(_) => format!(
                    "interrupted as the run ended: {} holds the complete run",
                    out.display()
                ),
                Err(e) => format!("{e} ({})", out.display()),
            };
            return Err(PyKeyboardInterrupt::new_err(message));
        }
        (_, Some(e)) => return Err(e),
        (Err(e), None) => return Err(run_error(py, e, Some(&out))),
        (Ok(_), None) => {}
    }
    let text = std::fs::read_to_string(out.join("summary.json")).map_err(|e| {
        crate::error(
            py,
            "RunError",
            format!("cannot read {}: {e}", out.join("summary.json").display()),
            &[],
        )
    })?;
    let list = PyList::empty(py);
    for (step, f) in &kept {
        list.append(frame_dict(py, *step, f)?)?;
    }
    Ok((text, list))
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DEFAULT_SCENE", run::DEFAULT_SCENE)?;
    m.add_function(wrap_pyfunction!(scenes, m)?)?;
    m.add_function(wrap_pyfunction!(template, m)?)?;
    m.add_function(wrap_pyfunction!(keys_markdown, m)?)?;
    m.add_function(wrap_pyfunction!(columns_markdown, m)?)?;
    m.add_function(wrap_pyfunction!(scene_file, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(run_scene, m)?)?;
    m.add_function(wrap_pyfunction!(toml_text, m)?)?;
    m.add_function(wrap_pyfunction!(toml_literal, m)?)?;
    Ok(())
}
