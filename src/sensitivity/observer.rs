//! The sensitivities as an observer of the pipeline: at every converged
//! step (before the commit) the [`Tracker`] advances and a scene's
//! [`ColumnDerivatives`] turn the state's derivatives into its columns'.

use super::{SensitivityRunError, StepDerivatives, Tracker};
use crate::pipeline::StepObserver;
use crate::system::System;
use std::io::Write;
use std::path::Path;

/// A scene's series columns and their derivatives.
pub trait ColumnDerivatives<B> {
    /// The columns, by their `series.csv` names.
    fn columns(&self) -> Vec<String>;

    /// The columns' values at the converged state `u` of `body`.
    fn values(&mut self, body: &B, system: &System, u: &[f64]) -> Vec<f64>;

    /// Their derivatives in one parameter, from the state's `d`.
    fn derivatives(
        &mut self,
        body: &B,
        system: &System,
        u: &[f64],
        d: &StepDerivatives,
    ) -> Vec<f64>;
}

/// One step of a sensitivity run.
#[derive(Clone, Debug, PartialEq)]
pub struct SensitivityRow {
    /// The step (1-based).
    pub step: usize,
    /// The columns' values.
    pub values: Vec<f64>,
    /// `d(column)/d(key)`, `[key][column]`; empty when not computed (the
    /// model changed: see [`SensitivityTable::stopped`]).
    pub derivatives: Vec<Vec<f64>>,
}

/// The sensitivities of a run: per step, the columns and their derivatives
/// in each key.
#[derive(Clone, Debug, PartialEq)]
pub struct SensitivityTable {
    /// The parameters' keys.
    pub keys: Vec<String>,
    /// The columns.
    pub columns: Vec<String>,
    /// One row per converged step.
    pub rows: Vec<SensitivityRow>,
    /// Why the derivatives stopped before the end, if they did.
    pub stopped: Option<String>,
}

impl SensitivityTable {
    /// The derivative of `column` in `key` at every step (`None` where not
    /// computed), if both exist.
    pub fn series(&self, key: &str, column: &str) -> Option<Vec<Option<f64>>> {
        let p = self.keys.iter().position(|k| k == key)?;
        let c = self.columns.iter().position(|k| k == column)?;
        Some(
            self.rows
                .iter()
                .map(|r| r.derivatives.get(p).map(|d| d[c]))
                .collect(),
        )
    }

    /// The values of `column` at every step.
    pub fn values(&self, column: &str) -> Option<Vec<f64>> {
        let c = self.columns.iter().position(|k| k == column)?;
        Some(self.rows.iter().map(|r| r.values[c]).collect())
    }

    /// Writes `sensitivities.csv`: `step`, the columns, then
    /// `d(column)/d(key)` for every key and column, then `status` (`ok`,
    /// or why a row's derivatives are empty).
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        let mut head = vec!["step".to_string()];
        head.extend(self.columns.iter().cloned());
        for k in &self.keys {
            for c in &self.columns {
                head.push(format!("d({c})/d({k})"));
            }
        }
        head.push("status".into());
        writeln!(f, "{}", head.join(","))?;
        for r in &self.rows {
            let mut cells = vec![r.step.to_string()];
            cells.extend(r.values.iter().map(|v| format!("{v:e}")));
            let status = if r.derivatives.is_empty() {
                for _ in 0..self.keys.len() * self.columns.len() {
                    cells.push(String::new());
                }
                format!(
                    "\"not computed: {}\"",
                    self.stopped.as_deref().unwrap_or("the model changed")
                )
            } else {
                for d in &r.derivatives {
                    cells.extend(d.iter().map(|v| format!("{v:e}")));
                }
                "ok".to_string()
            };
            cells.push(status);
            writeln!(f, "{}", cells.join(","))?;
        }
        f.flush()
    }
}

/// The observer: a [`Tracker`] and a scene's columns, rows collected.
pub struct SensitivityObserver<C> {
    tracker: Tracker,
    columns: C,
    rows: Vec<SensitivityRow>,
    error: Option<SensitivityRunError>,
}

impl<C> SensitivityObserver<C> {
    /// An observer of `tracker`'s parameters with `columns`.
    pub fn new(tracker: Tracker, columns: C) -> Self {
        Self {
            tracker,
            columns,
            rows: Vec::new(),
            error: None,
        }
    }

    /// The table, or the first error a step met.
    pub fn finish<B>(self) -> Result<SensitivityTable, SensitivityRunError>
    where
        C: ColumnDerivatives<B>,
    {
        if let Some(e) = self.error {
            return Err(e);
        }
        Ok(SensitivityTable {
            keys: self.tracker.params().map(|p| p.key.clone()).collect(),
            columns: self.columns.columns(),
            rows: self.rows,
            stopped: self.tracker.stopped().map(str::to_string),
        })
    }

    /// Whether a step failed (the run may stop).
    pub fn failed(&self) -> bool {
        self.error.is_some()
    }
}

impl<R, B, C: ColumnDerivatives<B>> StepObserver<R, B> for SensitivityObserver<C> {
    fn converged(&mut self, body: &B, system: &System, state: &[f64], _record: &R) {
        if self.error.is_some() {
            return;
        }
        let step = self.rows.len() + 1;
        let values = self.columns.values(body, system, state);
        let derivatives = match self.tracker.step(step, system, state) {
            Ok(Some(ds)) => ds
                .iter()
                .map(|d| self.columns.derivatives(body, system, state, d))
                .collect(),
            Ok(None) => Vec::new(),
            Err(e) => {
                self.error = Some(e);
                return;
            }
        };
        self.rows.push(SensitivityRow {
            step,
            values,
            derivatives,
        });
    }
}
