//! `--set table.key=value` and `--seed N`: keys of a scene file replaced
//! (or added) before it is parsed.
//!
//! The override edits the file's text — the key's line replaced, or a line
//! added under its table (the table added at the end if the file has
//! none) — and the parser reads the edited text as any file, so an
//! overridden value is checked exactly as a written one. Each line of the
//! edited text remembers where it came from: an error on a line of the file
//! names the file's line, an error on an overridden key names the `--set`.

use super::SceneFileError;
use super::convert::wound::{RING, SELECTORS};
use super::lines::{Tables, line_key};
use std::fmt;

/// One `--set table.key=value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The table (`tissue`, `tissue.nodal[0]` for the first nodal branch).
    pub table: String,
    /// The key in it.
    pub name: String,
    /// The value as a TOML literal (a bare word becomes a string).
    pub value: String,
}

impl Override {
    /// Parses `table.key=value` (`tissue.dt=0.05`, `remodel.map=split`,
    /// `tissue.nodal[0].k=0.5`). A value that is not a TOML literal is a
    /// string: `policy=keep` means `policy = "keep"`.
    pub fn parse(arg: &str) -> Result<Self, String> {
        let bad = |why: &str| format!("--set {arg}: {why} (expected table.key=value)");
        let (path, value) = arg.split_once('=').ok_or_else(|| bad("no `=`"))?;
        let (path, value) = (path.trim(), value.trim());
        let (table, name) = path
            .rsplit_once('.')
            .ok_or_else(|| bad("the key names no table"))?;
        let word = |s: &str| {
            !s.is_empty()
                && s.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        let (base, index) = split_index(table).ok_or_else(|| bad("a malformed table index"))?;
        if !word(name) || !base.split('.').all(word) || index.is_some_and(|_| base.is_empty()) {
            return Err(bad("a malformed key"));
        }
        if value.is_empty() {
            return Err(bad("no value"));
        }
        let literal = toml::from_str::<toml::Table>(&format!("v = {value}")).is_ok();
        let value = if literal {
            value.to_string()
        } else {
            toml::Value::String(value.to_string()).to_string()
        };
        Ok(Override {
            table: table.to_string(),
            name: name.to_string(),
            value,
        })
    }

    /// `--seed n`: `geometry.seed = n`.
    pub fn seed(n: u64) -> Self {
        Override {
            table: "geometry".into(),
            name: "seed".into(),
            value: n.to_string(),
        }
    }

    /// The dotted key (`tissue.nodal[0].k`).
    pub fn key(&self) -> String {
        format!("{}.{}", self.table, self.name)
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "--set {}={}", self.key(), self.value)
    }
}

/// `tissue.nodal[1]` → (`tissue.nodal`, Some(1)); `tissue` → (`tissue`,
/// None); `None` if the index is malformed.
fn split_index(table: &str) -> Option<(&str, Option<usize>)> {
    match table.strip_suffix(']') {
        None => (!table.contains('[')).then_some((table, None)),
        Some(rest) => {
            let (base, index) = rest.split_once('[')?;
            Some((base, Some(index.parse().ok()?)))
        }
    }
}

/// Where a line of the edited text comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Source {
    /// Line `n` (1-based) of the file.
    File(usize),
    /// The override of that index.
    Set(usize),
}

/// The lines of a text with the table each is in and its key, if it is a
/// `key = value` line: `(table, key)`; headers have no key.
fn scan(lines: &[(String, Source)]) -> Vec<(String, Option<String>)> {
    let mut tables = Tables::default();
    lines
        .iter()
        .map(|(line, _)| {
            let key = if tables.header(line) {
                None
            } else {
                line_key(line)
            };
            (tables.table.clone(), key)
        })
        .collect()
}

/// An override of one of the keys that exclude each other ([`SELECTORS`]
/// of the ablated cells, [`RING`] of the ring factor) replaces the file's
/// choice: the file's lines of the others go (`--set wound.cells=[45]` on
/// s7 drops its `ablated_cells`). Two overrides of exclusive keys stay,
/// and the parser names both.
fn drop_alternatives(lines: &mut Vec<(String, Source)>, o: &Override) {
    if o.table != "wound" {
        return;
    }
    let Some(groups) = [SELECTORS, RING]
        .into_iter()
        .find(|gs| gs.iter().any(|g| g.contains(&o.name.as_str())))
    else {
        return;
    };
    let others: Vec<&str> = groups
        .iter()
        .filter(|g| !g.contains(&o.name.as_str()))
        .flat_map(|g| g.iter().copied())
        .collect();
    let scanned = scan(lines);
    let keep: Vec<bool> = scanned
        .iter()
        .zip(lines.iter())
        .map(|((table, key), (_, source))| {
            !(table == "wound"
                && matches!(source, Source::File(_))
                && key.as_deref().is_some_and(|k| others.contains(&k)))
        })
        .collect();
    let mut keep = keep.into_iter();
    lines.retain(|_| keep.next().unwrap_or(true));
}

/// `text` with `overrides` applied, and the source of each of its lines.
pub(super) fn apply(
    text: &str,
    overrides: &[Override],
) -> Result<(String, Vec<Source>), SceneFileError> {
    let mut lines: Vec<(String, Source)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (l.to_string(), Source::File(i + 1)))
        .collect();
    for (k, o) in overrides.iter().enumerate() {
        drop_alternatives(&mut lines, o);
        let assignment = (format!("{} = {}", o.name, o.value), Source::Set(k));
        let scanned = scan(&lines);
        let at_key = scanned
            .iter()
            .position(|(t, key)| *t == o.table && key.as_deref() == Some(&o.name));
        let header = scanned
            .iter()
            .position(|(t, key)| *t == o.table && key.is_none());
        match (at_key, header) {
            (Some(i), _) => lines[i] = assignment,
            (None, Some(h)) => lines.insert(h + 1, assignment),
            (None, None) => {
                let (base, index) = split_index(&o.table).unwrap_or((&o.table, None));
                let header = match index {
                    None => format!("[{base}]"),
                    Some(i) => {
                        let have = scanned
                            .iter()
                            .filter(|(t, key)| {
                                key.is_none()
                                    && t.strip_prefix(base).is_some_and(|r| r.starts_with('['))
                            })
                            .map(|(t, _)| t)
                            .collect::<std::collections::BTreeSet<_>>()
                            .len();
                        if i != have {
                            return Err(SceneFileError::Invalid {
                                origin: o.to_string(),
                                key: o.key(),
                                line: 0,
                                message: format!(
                                    "the scene has {have} [[{base}]] table(s): \
                                     [{i}] can only be a new last one ([{have}])"
                                ),
                            });
                        }
                        format!("[[{base}]]")
                    }
                };
                lines.push((String::new(), Source::Set(k)));
                lines.push((header, Source::Set(k)));
                lines.push(assignment);
            }
        }
    }
    let sources = lines.iter().map(|(_, s)| *s).collect();
    let mut text: String = lines
        .into_iter()
        .map(|(l, _)| l)
        .collect::<Vec<_>>()
        .join("\n");
    text.push('\n');
    Ok((text, sources))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(arg: &str) -> Override {
        Override::parse(arg).unwrap()
    }

    #[test]
    fn values_are_literals_or_strings() {
        assert_eq!(set("tissue.dt=0.05").value, "0.05");
        assert_eq!(set("remodel.map=split").value, "\"split\"");
        assert_eq!(set("remodel.map=\"split\"").value, "\"split\"");
        assert_eq!(set("loading.clamped=true").value, "true");
        let o = set("tissue.nodal[1].k=2");
        assert_eq!(
            (o.table.as_str(), o.name.as_str()),
            ("tissue.nodal[1]", "k")
        );
        for bad in [
            "dt=1",
            "tissue.dt",
            "tissue.dt=",
            "tissue.nodal[x].k=1",
            ".k=1",
            "a b.c=1",
        ] {
            assert!(Override::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn keys_are_replaced_added_or_put_in_new_tables() {
        let text = "[a]\nx = 1 # c\n[[b]]\ny = 2\n";
        let (t, s) = apply(text, &[set("a.x=5")]).unwrap();
        assert_eq!(t, "[a]\nx = 5\n[[b]]\ny = 2\n");
        assert_eq!(s[1], Source::Set(0));
        assert_eq!(s[3], Source::File(4));
        let (t, s) = apply(text, &[set("a.z=5"), set("b[0].y=3"), set("c.w=1")]).unwrap();
        assert_eq!(t, "[a]\nz = 5\nx = 1 # c\n[[b]]\ny = 3\n\n[c]\nw = 1\n");
        assert_eq!(s[2], Source::File(2));
        let (t, _) = apply(text, &[set("b[1].y=3")]).unwrap();
        assert!(t.ends_with("[[b]]\ny = 2\n\n[[b]]\ny = 3\n"), "{t}");
        let e = apply(text, &[set("b[2].y=3")]).unwrap_err();
        assert!(e.to_string().contains("1 [[b]] table"), "{e}");
    }
}
