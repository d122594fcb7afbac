//! `series.csv` read back into typed columns, exactly.
//!
//! The writer (`monolayer::output::SeriesWriter`) writes a count as an
//! integer (`12`), a real number in Rust's shortest round-trip form (always
//! with a `.` or an exponent: `1.0`, `1e-7`), a categorical value as its
//! label, and a missing value as an empty cell. So each column's type is
//! read off its cells: integers, reals, or labels. Numbers are parsed by
//! Rust, which gives back the very `f64` that was written (a CSV reader's
//! fast path need not).

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyList;

/// What a column's cells hold.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Integer,
    Real,
    Label,
}

fn kind_of(cell: &str) -> Kind {
    let integer = !cell.is_empty()
        && cell
            .trim_start_matches('-')
            .bytes()
            .all(|b| b.is_ascii_digit())
        && cell.parse::<i64>().is_ok();
    if integer {
        Kind::Integer
    } else if cell.parse::<f64>().is_ok() {
        Kind::Real
    } else {
        Kind::Label
    }
}

/// The columns of a series: `(name, kind, values, missing)` with kind
/// `"int"` (values int64, missing a bool mask or None), `"float"` (float64,
/// NaN where missing) or `"category"` (a list of str, None where missing).
#[pyfunction]
fn read_series(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Bound<'_, PyList>> {
    let failed = |e: &dyn std::fmt::Display| {
        crate::error(
            py,
            "MonolayerError",
            format!("cannot read {}: {e}", path.display()),
            &[],
        )
    };
    let mut reader = csv::Reader::from_path(&path).map_err(|e| failed(&e))?;
    let names: Vec<String> = reader
        .headers()
        .map_err(|e| failed(&e))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut cells: Vec<Vec<String>> = vec![Vec::new(); names.len()];
    for record in reader.records() {
        let record = record.map_err(|e| failed(&e))?;
        for (column, cell) in cells.iter_mut().zip(record.iter()) {
            column.push(cell.to_string());
        }
    }
    let out = PyList::empty(py);
    for (name, column) in names.iter().zip(&cells) {
        let kind = column
            .iter()
            .filter(|c| !c.is_empty())
            .map(|c| kind_of(c))
            .max()
            .unwrap_or(Kind::Real);
        let missing: Vec<bool> = column.iter().map(|c| c.is_empty()).collect();
        let any_missing = missing.iter().any(|&m| m);
        let mask = any_missing.then(|| PyArray1::from_vec(py, missing).into_any());
        let item = match kind {
            Kind::Integer => {
                let values: Vec<i64> = column.iter().map(|c| c.parse().unwrap_or(0)).collect();
                (
                    name.as_str(),
                    "int",
                    PyArray1::from_vec(py, values).into_any(),
                    mask,
                )
            }
            Kind::Real => {
                let values: Vec<f64> = column
                    .iter()
                    .map(|c| c.parse().unwrap_or(f64::NAN))
                    .collect();
                (
                    name.as_str(),
                    "float",
                    PyArray1::from_vec(py, values).into_any(),
                    None,
                )
            }
            Kind::Label => {
                let values: Vec<Option<&str>> = column
                    .iter()
                    .map(|c| (!c.is_empty()).then_some(c.as_str()))
                    .collect();
                (
                    name.as_str(),
                    "category",
                    PyList::new(py, values)?.into_any(),
                    None,
                )
            }
        };
        out.append(item)?;
    }
    Ok(out)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_series, m)?)
}
