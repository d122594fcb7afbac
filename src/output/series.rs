//! Time series as CSV, summaries as JSON.

use super::{OutputError, create, format_f64, io_error};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A column of a [`SeriesWriter`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Column {
    /// The header.
    pub name: String,
    /// `true`: a non-finite value (or `None`) is written as an empty cell
    /// ("not available"); `false`: it is an error.
    pub optional: bool,
    /// `true`: a count — written as an integer (`12`, not `12.0`), so that
    /// a reader types the column as one; a value that is not a whole number
    /// is an error.
    pub count: bool,
    /// A categorical column: the value is an index into these labels, and
    /// the label is written (`contraction`, not `0`).
    pub labels: Option<&'static [&'static str]>,
}

impl Column {
    /// A column that must hold a finite value in every row.
    pub fn required(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            optional: false,
            count: false,
            labels: None,
        }
    }

    /// A column whose missing values (non-finite or `None`) are written as
    /// empty cells.
    pub fn optional(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            optional: true,
            count: false,
            labels: None,
        }
    }

    /// This column as a count (whole numbers, written as integers).
    pub fn counting(mut self) -> Self {
        self.count = true;
        self
    }

    /// This column as categorical: value `i` is written as `labels[i]`;
    /// any other value is an error.
    pub fn labelled(mut self, labels: &'static [&'static str]) -> Self {
        self.labels = Some(labels);
        self
    }
}

impl From<&str> for Column {
    fn from(name: &str) -> Self {
        Column::required(name)
    }
}

impl From<String> for Column {
    fn from(name: String) -> Self {
        Column::required(name)
    }
}

/// Writes a time series as CSV: a header of column names, then one row of
/// numbers per step.
///
/// Numbers are written in Rust's shortest round-trip form (`0.1`, `1e-7`),
/// so they parse back to the same `f64`. Each row is flushed as it is
/// written, so a run that stops early leaves every finished step on disk.
#[derive(Debug)]
pub struct SeriesWriter {
    path: PathBuf,
    columns: Vec<Column>,
    out: BufWriter<File>,
    rows: usize,
    line: String,
}

impl SeriesWriter {
    /// Creates (truncates) the file at `path` and writes the header.
    ///
    /// Errors: no column, an empty or repeated column name, or the file
    /// cannot be created.
    pub fn create<C: Into<Column>>(
        path: impl AsRef<Path>,
        columns: impl IntoIterator<Item = C>,
    ) -> Result<Self, OutputError> {
        let path = path.as_ref().to_path_buf();
        let columns: Vec<Column> = columns.into_iter().map(Into::into).collect();
        let shape = |what: String| OutputError::Invalid {
            path: path.clone(),
            what,
        };
        if columns.is_empty() {
            return Err(shape("a series needs at least one column".into()));
        }
        for (k, c) in columns.iter().enumerate() {
            if c.name.is_empty() {
                return Err(shape(format!("column {k} has an empty name")));
            }
            if columns[..k].iter().any(|d| d.name == c.name) {
                return Err(shape(format!("two columns are named `{}`", c.name)));
            }
        }
        let mut out = create(&path)?;
        let header: Vec<String> = columns.iter().map(|c| quote(&c.name)).collect();
        writeln!(out, "{}", header.join(","))
            .and_then(|()| out.flush())
            .map_err(|e| io_error(&path, e))?;
        Ok(Self {
            path,
            columns,
            out,
            rows: 0,
            line: String::new(),
        })
    }

    /// Writes one row, a value per column.
    ///
    /// A non-finite value is an error naming its column and row, unless the
    /// column is [optional](Column::optional): then it is an empty cell.
    /// Nothing is written if the row is rejected.
    pub fn row(&mut self, values: &[f64]) -> Result<(), OutputError> {
        self.write_row(values.len(), |k| Some(values[k]))
    }

    /// Writes one row where `None` marks a missing value: allowed (an empty
    /// cell) in an optional column, an error in a required one, as is a
    /// non-finite value.
    pub fn row_with(&mut self, values: &[Option<f64>]) -> Result<(), OutputError> {
        self.write_row(values.len(), |k| values[k])
    }

    fn write_row(
        &mut self,
        len: usize,
        value: impl Fn(usize) -> Option<f64>,
    ) -> Result<(), OutputError> {
        if len != self.columns.len() {
            return Err(OutputError::Invalid {
                path: self.path.clone(),
                what: format!(
                    "data row {} has {len} values, but there are {} columns",
                    self.rows,
                    self.columns.len()
                ),
            });
        }
        self.line.clear();
        for (k, column) in self.columns.iter().enumerate() {
            if k > 0 {
                self.line.push(',');
            }
            match value(k) {
                Some(x) if column.labels.is_some() && x.is_finite() => {
                    let labels = column.labels.unwrap_or_default();
                    let label = (x >= 0.0 && x.fract() == 0.0)
                        .then(|| labels.get(x as usize))
                        .flatten()
                        .ok_or_else(|| OutputError::Invalid {
                            path: self.path.clone(),
                            what: format!(
                                "column `{}` holds one of {} labels, but data row {} holds {x}",
                                column.name,
                                labels.len(),
                                self.rows
                            ),
                        })?;
                    self.line.push_str(&quote(label));
                }
                Some(x) if column.count && x.is_finite() => {
                    if x.fract() != 0.0 || x.abs() > 9.007_199_254_740_992e15 {
                        return Err(OutputError::Invalid {
                            path: self.path.clone(),
                            what: format!(
                                "column `{}` counts, but data row {} holds {x}",
                                column.name, self.rows
                            ),
                        });
                    }
                    self.line.push_str(&format!("{}", x as i64));
                }
                Some(x) if x.is_finite() => self.line.push_str(&format_f64(x)),
                _ if column.optional => {}
                v => {
                    return Err(OutputError::NonFinite {
                        path: self.path.clone(),
                        column: column.name.clone(),
                        row: self.rows,
                        value: v.unwrap_or(f64::NAN),
                    });
                }
            }
        }
        self.line.push('\n');
        self.out
            .write_all(self.line.as_bytes())
            .and_then(|()| self.out.flush())
            .map_err(|e| io_error(&self.path, e))?;
        self.rows += 1;
        Ok(())
    }

    /// The number of data rows written.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The columns.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes and closes the file, reporting a late I/O error (dropping the
    /// writer would ignore it).
    pub fn finish(mut self) -> Result<PathBuf, OutputError> {
        self.out.flush().map_err(|e| io_error(&self.path, e))?;
        Ok(self.path)
    }
}

/// A CSV cell: quoted if it holds a comma, a quote or a line break.
pub(crate) fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Writes `value` (e.g. a [`serde_json::Value`], or any serialisable
/// summary) as pretty-printed JSON to `path`.
///
/// JSON has no NaN: serde_json writes a non-finite `f64` as `null`. The
/// file is written under a temporary name and renamed into place.
pub fn write_summary_json<T: serde::Serialize + ?Sized>(
    path: impl AsRef<Path>,
    value: &T,
) -> Result<(), OutputError> {
    let path = path.as_ref();
    super::write_atomically(path, |tmp| {
        let mut out = File::create(tmp)
            .map(std::io::BufWriter::new)
            .map_err(|e| io_error(path, e))?;
        serde_json::to_writer_pretty(&mut out, value).map_err(|source| {
            if source.is_io() {
                io_error(path, std::io::Error::other(source.to_string()))
            } else {
                OutputError::Json {
                    path: path.to_path_buf(),
                    source,
                }
            }
        })?;
        out.write_all(b"\n")
            .and_then(|()| out.flush())
            .map_err(|e| io_error(path, e))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_with_commas_are_quoted() {
        assert_eq!(quote("a"), "a");
        assert_eq!(quote("a,b"), "\"a,b\"");
        assert_eq!(quote("say \"x\""), "\"say \"\"x\"\"\"");
    }

    #[test]
    fn counts_are_written_as_integers_and_fractions_refused() {
        let dir = std::env::temp_dir().join(format!("monolayer-counts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.csv");
        let mut w = SeriesWriter::create(
            &path,
            [Column::required("step").counting(), Column::required("x")],
        )
        .unwrap();
        w.row(&[3.0, 1.0]).unwrap();
        assert!(w.row(&[2.5, 1.0]).is_err());
        w.finish().unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "step,x\n3,1.0\n");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_rejected_row_writes_nothing() {
        let dir = std::env::temp_dir().join(format!("monolayer-series-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("series.csv");
        let mut w = SeriesWriter::create(&path, ["a", "b"]).unwrap();
        w.row(&[1.0, 2.0]).unwrap();
        assert!(w.row(&[1.0, f64::NAN]).is_err());
        assert!(w.row(&[1.0]).is_err());
        assert!(w.row_with(&[Some(1.0), None]).is_err());
        w.row(&[3.0, 4.0]).unwrap();
        assert_eq!(w.rows(), 2);
        w.finish().unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "a,b\n1.0,2.0\n3.0,4.0\n"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
