//! The compiled half of the `monolayer` Python package (`monolayer._native`).
//!
//! It exists so that a notebook can drive the simulator and the framework
//! without leaving Python: scenes run here with the GIL released (a worker
//! thread runs, the calling thread waits and answers Ctrl-C), results come
//! back as numpy arrays, and errors as the package's exception types
//! (defined in `monolayer/_errors.py`) carrying the command line's
//! messages. The public API, its docstrings and the pandas conversion live
//! in the Python half (`monolayer/__init__.py`); this module is its engine.

use pyo3::prelude::*;
use pyo3::types::PyDict;

mod fit;
mod network;
mod scenes;
mod series;
mod sweep;

/// Raises the package's exception `class` (of `monolayer._errors`) with
/// `message` and the keyword attributes `attrs`.
pub(crate) fn error<'py>(
    py: Python<'py>,
    class: &str,
    message: impl Into<String>,
    attrs: &[(&str, Bound<'py, PyAny>)],
) -> PyErr {
    let made = (|| -> PyResult<PyErr> {
        let kwargs = PyDict::new(py);
        for (k, v) in attrs {
            kwargs.set_item(k, v)?;
        }
        let value = py
            .import("monolayer._errors")?
            .getattr(class)?
            .call((message.into(),), Some(&kwargs))?;
        Ok(PyErr::from_value(value))
    })();
    made.unwrap_or_else(|e| e)
}

/// `value` as a Python object, `None` when absent.
pub(crate) fn optional<'py, T: IntoPyObject<'py>>(
    py: Python<'py>,
    value: Option<T>,
) -> Bound<'py, PyAny> {
    use pyo3::IntoPyObjectExt;
    match value.map(|v| v.into_bound_py_any(py)) {
        Some(Ok(v)) => v,
        _ => py.None().into_bound(py),
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    scenes::register(m)?;
    series::register(m)?;
    network::register(m)?;
    sweep::register(m)?;
    fit::register(m)?;
    Ok(())
}
