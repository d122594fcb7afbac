//! A scene of a kind registered from outside the library
//! ([`crate::scenes::kind::register`]): its file is its own table alone,
//! read through the [`TableReader`] the kind is given, with the errors of
//! every scene file (the key and its line).

use super::SceneFileError;
use super::context::Context;
use crate::scenes::Scene;
use crate::scenes::kind::{KindEntry, ReadError, TableReader};
use std::collections::{BTreeMap, BTreeSet};
use toml::{Spanned, Value};

/// The registered kind whose table `text` has, if it has one.
pub(super) fn kind_of(text: &str) -> Option<&'static dyn KindEntry> {
    let kinds = crate::scenes::kind::registered();
    if kinds.is_empty() {
        return None;
    }
    let table: toml::Table = toml::from_str(text).ok()?;
    kinds.into_iter().find(|k| table.contains_key(k.table()))
}

/// The tables of a file, each key with its span.
type Tables = BTreeMap<String, Spanned<BTreeMap<String, Spanned<Value>>>>;

/// Reads the scene of `kind` from the text of `cx`: its table, and no
/// other table or key.
pub(super) fn read(cx: &Context<'_>, kind: &dyn KindEntry) -> Result<Scene, SceneFileError> {
    let table = kind.table();
    let file: Tables = toml::from_str(cx.text).map_err(|e| cx.toml_error(&e))?;
    if let Some(other) = file.keys().find(|name| *name != table) {
        return Err(cx.error(
            other,
            cx.table_line(other),
            format!("a [{table}] scene has the table [{table}] only"),
        ));
    }
    let values = file.get(table).map(Spanned::get_ref);
    let empty = BTreeMap::new();
    let mut reader = Reader {
        cx,
        table,
        values: values.unwrap_or(&empty),
        read: BTreeSet::new(),
    };
    let scene = kind.read(&mut reader).map_err(|e| reader.error(e))?;
    if let Some((key, v)) = reader
        .values
        .iter()
        .find(|(key, _)| !reader.read.contains(key.as_str()))
    {
        let known: Vec<&str> = kind.keys().iter().map(|k| k.name).collect();
        return Err(cx.at(
            &format!("{table}.{key}"),
            v,
            format!(
                "unknown key `{key}` (the keys of [{table}]: {})",
                known.join(", ")
            ),
        ));
    }
    Ok(Scene::Custom(scene))
}

/// The values of a kind's table, and the keys the kind has read.
struct Reader<'c, 'a> {
    cx: &'c Context<'a>,
    table: &'static str,
    values: &'c BTreeMap<String, Spanned<Value>>,
    read: BTreeSet<String>,
}

impl Reader<'_, '_> {
    /// `key`'s value (marked read), or the error of a missing key when it
    /// has no `default`.
    fn value<T>(
        &mut self,
        key: &str,
        default: Option<T>,
    ) -> Result<Result<&Spanned<Value>, T>, ReadError> {
        self.read.insert(key.to_string());
        match (self.values.get(key), default) {
            (Some(v), _) => Ok(Ok(v)),
            (None, Some(d)) => Ok(Err(d)),
            (None, None) => Err(wrap(self.cx.error(
                &format!("{}.{key}", self.table),
                self.cx.table_line(self.table),
                format!("missing key `{key}`"),
            ))),
        }
    }

    /// The scene file's error a [`ReadError`] carries, or one naming the
    /// table for an error of the kind's own.
    fn error(&self, e: ReadError) -> SceneFileError {
        match e.0.downcast::<SceneFileError>() {
            Ok(e) => *e,
            Err(other) => self.cx.error(
                self.table,
                self.cx.table_line(self.table),
                other.to_string(),
            ),
        }
    }
}

fn wrap(e: SceneFileError) -> ReadError {
    ReadError(Box::new(e))
}

impl TableReader for Reader<'_, '_> {
    fn float(
        &mut self,
        key: &str,
        default: Option<f64>,
        ok: &dyn Fn(f64) -> bool,
        expected: &str,
    ) -> Result<f64, ReadError> {
        let (cx, full) = (self.cx, format!("{}.{key}", self.table));
        let v = match self.value(key, default)? {
            Ok(v) => v,
            Err(d) => return Ok(d),
        };
        let x = match v.get_ref() {
            Value::Float(x) => *x,
            Value::Integer(n) => *n as f64,
            other => {
                let found = other.type_str();
                return Err(wrap(cx.at(
                    &full,
                    v,
                    format!("expected a number, found {found}"),
                )));
            }
        };
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            let message = format!("{x} is out of range (expected {expected})");
            Err(wrap(cx.at(&full, v, message)))
        }
    }

    fn count(&mut self, key: &str, default: Option<usize>, min: usize) -> Result<usize, ReadError> {
        let (cx, full) = (self.cx, format!("{}.{key}", self.table));
        let v = match self.value(key, default)? {
            Ok(v) => v,
            Err(d) => return Ok(d),
        };
        match v.get_ref() {
            Value::Integer(n) if usize::try_from(*n).is_ok_and(|n| n >= min) => Ok(*n as usize),
            Value::Integer(n) => Err(wrap(cx.at(
                &full,
                v,
                format!("{n} is out of range (expected an integer ≥ {min})"),
            ))),
            other => {
                let found = other.type_str();
                Err(wrap(cx.at(
                    &full,
                    v,
                    format!("expected a whole number, found {found}"),
                )))
            }
        }
    }
}
