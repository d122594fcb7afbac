//! A scene file's text read line by line: the table in force at each line
//! and the key a line assigns — what the overrides need to find the line
//! they replace, and the errors to name the key at an offset.

/// The table in force, read line by line: `[a]` is `a`, the `[[b.c]]`
/// tables are `b.c[0]`, `b.c[1]`, … in order.
#[derive(Default)]
pub(super) struct Tables {
    /// The table of the last line read (empty before the first header).
    pub(super) table: String,
    arrays: Vec<(String, usize)>,
}

impl Tables {
    /// Reads `line`: whether it is a table header (its table is then in
    /// force).
    pub(super) fn header(&mut self, line: &str) -> bool {
        let trimmed = line.trim();
        if let Some(inner) = trimmed.strip_prefix("[[") {
            let name = clean(inner.split("]]").next().unwrap_or(""));
            let index = match self.arrays.iter_mut().find(|(n, _)| *n == name) {
                Some((_, count)) => {
                    *count += 1;
                    *count - 1
                }
                None => {
                    self.arrays.push((name.clone(), 1));
                    0
                }
            };
            self.table = format!("{name}[{index}]");
            true
        } else if let Some(inner) = trimmed.strip_prefix('[') {
            self.table = clean(inner.split(']').next().unwrap_or(""));
            true
        } else {
            false
        }
    }
}

/// The key of a `key = value` line (`None` for a comment or a line
/// without one).
pub(super) fn line_key(line: &str) -> Option<String> {
    let trimmed = line.trim();
    if trimmed.starts_with('#') {
        return None;
    }
    trimmed.find('=').map(|eq| clean(&trimmed[..eq]))
}

/// A key as written, without quotes and spaces around dots.
fn clean(key: &str) -> String {
    key.split('.')
        .map(|part| part.trim().trim_matches('"').trim_matches('\''))
        .collect::<Vec<_>>()
        .join(".")
}
