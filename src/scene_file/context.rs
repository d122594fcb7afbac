//! Spans and errors: every conversion error of a scene file names its key
//! and the line it is on.

use super::SceneFileError;
use super::lines::{Tables, line_key};
use super::overrides::{Override, Source};
use super::raw::{F, I, S};
use toml::Spanned;

pub(super) struct Context<'a> {
    pub(super) text: &'a str,
    pub(super) origin: &'a str,
    /// Where each line of `text` comes from, when overrides edited it.
    pub(super) sources: &'a [Source],
    pub(super) overrides: &'a [Override],
    /// The folder a relative path in the file is relative to (the file's).
    pub(super) dir: &'a std::path::Path,
}

impl Context<'_> {
    /// 1-based line of byte `offset`.
    pub(super) fn line_of(&self, offset: usize) -> usize {
        let end = floor_char_boundary(self.text, offset);
        1 + self.text[..end].matches('\n').count()
    }

    pub(super) fn error(
        &self,
        key: &str,
        line: usize,
        message: impl Into<String>,
    ) -> SceneFileError {
        // a line of the edited text: the file's line, or the override's
        let (origin, line) = match self.sources.get(line.wrapping_sub(1)) {
            None => (self.origin.to_string(), line),
            Some(Source::File(n)) => (self.origin.to_string(), *n),
            Some(Source::Set(k)) => (format!("{} ({})", self.origin, self.overrides[*k]), 0),
        };
        SceneFileError::Invalid {
            origin,
            key: key.to_string(),
            line,
            message: message.into(),
        }
    }

    pub(super) fn at<T>(
        &self,
        key: &str,
        value: &Spanned<T>,
        message: impl Into<String>,
    ) -> SceneFileError {
        self.error(key, self.line_of(value.span().start), message)
    }

    /// A float in range.
    pub(super) fn float(
        &self,
        key: &str,
        v: &F,
        ok: impl Fn(f64) -> bool,
        expected: &str,
    ) -> Result<f64, SceneFileError> {
        let x = *v.get_ref();
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.at(key, v, format!("{x} is out of range (expected {expected})")))
        }
    }

    /// An optional float in range, `default` when absent.
    pub(super) fn float_or(
        &self,
        key: &str,
        v: &Option<F>,
        default: f64,
        ok: impl Fn(f64) -> bool,
        expected: &str,
    ) -> Result<f64, SceneFileError> {
        v.as_ref()
            .map_or(Ok(default), |v| self.float(key, v, ok, expected))
    }

    /// A count `≥ min`.
    pub(super) fn count(&self, key: &str, v: &I, min: i64) -> Result<usize, SceneFileError> {
        let x = *v.get_ref();
        if x >= min {
            usize::try_from(x).map_err(|_| self.at(key, v, format!("{x} is too large")))
        } else {
            Err(self.at(
                key,
                v,
                format!("{x} is out of range (expected an integer ≥ {min})"),
            ))
        }
    }

    /// One of `names`.
    pub(super) fn choice<T: Copy>(
        &self,
        key: &str,
        v: &S,
        names: &[(&str, T)],
    ) -> Result<T, SceneFileError> {
        names
            .iter()
            .find(|(name, _)| name == v.get_ref())
            .map(|&(_, t)| t)
            .ok_or_else(|| {
                let known: Vec<String> = names.iter().map(|(n, _)| format!("\"{n}\"")).collect();
                self.at(
                    key,
                    v,
                    format!(
                        "unknown value \"{}\" (expected one of {})",
                        v.get_ref(),
                        known.join(", ")
                    ),
                )
            })
    }

    /// The line of table `[name]`'s header (1 if the file has none).
    pub(super) fn table_line(&self, name: &str) -> usize {
        self.text
            .lines()
            .position(|l| l.trim() == format!("[{name}]"))
            .map_or(1, |k| k + 1)
    }

    /// A deserialisation or syntax error of the toml crate, with the key
    /// recovered from its span.
    pub(super) fn toml_error(&self, e: &toml::de::Error) -> SceneFileError {
        let message = plain_types(e.message().trim());
        let Some(span) = e.span() else {
            return self.error("", 1, message);
        };
        let start = floor_char_boundary(self.text, span.start);
        let mut key = key_at(self.text, start);
        if let Some(field) = backticked(&message, "missing field `") {
            // the required sections are the only required keys of that name
            key = if ["geometry", "tissue", "loading"].contains(&field) {
                field.to_string()
            } else {
                join(&key, field)
            };
        } else if let Some(field) = backticked(&message, "unknown field `")
            && !key.ends_with(field)
        {
            key = join(&key, field);
        }
        self.error(&key, self.line_of(start), message)
    }
}

/// A parser's message in a user's words: Rust's type names (`expected
/// f64`) as what a scene file writes.
fn plain_types(message: &str) -> String {
    let mut plain = message.to_string();
    for (rust, words) in [
        ("f64", "a number"),
        ("f32", "a number"),
        ("i64", "a whole number"),
        ("u64", "a whole number ≥ 0"),
        ("usize", "a whole number ≥ 0"),
        ("u32", "a whole number ≥ 0"),
        ("a boolean", "true or false"),
    ] {
        plain = plain.replace(&format!("expected {rust}"), &format!("expected {words}"));
    }
    plain
}

fn floor_char_boundary(text: &str, offset: usize) -> usize {
    let mut i = offset.min(text.len());
    while !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn join(table: &str, key: &str) -> String {
    if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    }
}

/// The text between `prefix` and the next backtick of `message`.
fn backticked<'m>(message: &'m str, prefix: &str) -> Option<&'m str> {
    let rest = &message[message.find(prefix)? + prefix.len()..];
    Some(&rest[..rest.find('`')?])
}

/// The dotted key at byte `offset` of `text`: the table header in force
/// (array tables indexed, `tissue.nodal[1]`) and the key of the line, if the
/// offset is on a `key = value` line.
fn key_at(text: &str, offset: usize) -> String {
    let mut tables = Tables::default();
    let mut line_start = 0;
    for line in text.split_inclusive('\n') {
        if line_start > offset {
            break;
        }
        let on_line = offset < line_start + line.len() || line_start + line.len() == text.len();
        if !tables.header(line)
            && on_line
            && let Some(key) = line_key(line)
        {
            return join(&tables.table, &key);
        }
        if on_line {
            break;
        }
        line_start += line.len();
    }
    tables.table
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_at_finds_tables_and_array_indices() {
        let text = "[a]\nx = 1\n[[b.c]]\ny = 2\n[[b.c]]\nz = 3\n";
        assert_eq!(key_at(text, text.find("x =").unwrap() + 4), "a.x");
        assert_eq!(key_at(text, text.find("y =").unwrap()), "b.c[0].y");
        assert_eq!(key_at(text, text.find("z =").unwrap() + 4), "b.c[1].z");
        assert_eq!(key_at(text, text.find("[[b.c]]\nz").unwrap()), "b.c[1]");
    }
}
