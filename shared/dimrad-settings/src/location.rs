//! Lines and keys of a settings file, for errors: which line a byte of the
//! file is on, which section and key a line sets, and on which line a
//! dotted key is set.

use std::fmt;

/// A settings file and, when known, a line of it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Location {
    /// The file's name.
    pub file: String,
    /// The line, from 1.
    pub line: Option<usize>,
}

impl Location {
    /// `file`, at `line` when known.
    pub fn new(file: &str, line: Option<usize>) -> Self {
        Self {
            file: file.to_owned(),
            line,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}", self.file),
            None => f.write_str(&self.file),
        }
    }
}

/// The line (from 1) of byte `offset` of `text`.
pub(crate) fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// What one line of a settings file is.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Entry {
    /// A table header: `[dimensioning.tracking]` gives `dimensioning.tracking`.
    Header(String),
    /// `key = value` below the last header: the dotted key from the top of
    /// the file, and the value as written.
    Key { path: String, value: String },
}

/// Every line's entry (`None`: blank, a comment, or the continuation of
/// a value), in order.
fn entries(text: &str) -> impl Iterator<Item = Option<Entry>> + '_ {
    let mut header = String::new();
    text.lines().map(move |line| {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            return None;
        }
        if let Some(rest) = line.strip_prefix('[') {
            let name = rest.trim_start_matches('[');
            let name = name.split(']').next().unwrap_or_default();
            header = normalise_key(name);
            return Some(Entry::Header(header.clone()));
        }
        let (key, value) = line.split_once('=')?;
        let key = normalise_key(key);
        let value = value.trim();
        let value = if value.starts_with(['"', '\'']) {
            value
        } else {
            value.split('#').next().unwrap_or_default().trim()
        };
        let path = if header.is_empty() {
            key
        } else {
            format!("{header}.{key}")
        };
        Some(Entry::Key {
            path,
            value: value.to_owned(),
        })
    })
}

/// `a . "b"` as `a.b`.
fn normalise_key(key: &str) -> String {
    key.split('.')
        .map(|part| part.trim().trim_matches(['"', '\'']))
        .collect::<Vec<_>>()
        .join(".")
}

/// TOML's `message` about `line` of `text`, prefixed with what that line
/// sets: `section.key = value: message`, or `[section]: message` for a
/// table header (whose unknown name is an unknown section).
pub(crate) fn describe(text: &str, line: Option<usize>, message: &str) -> String {
    let entry = line.and_then(|line| entries(text).nth(line - 1).flatten());
    match entry {
        Some(Entry::Header(name)) => format!(
            "[{name}]: {}",
            message.replacen("unknown field", "unknown section", 1)
        ),
        Some(Entry::Key { path, value }) => format!("{path} = {value}: {message}"),
        None => message.to_owned(),
    }
}

/// The line that sets the dotted key `key` (`None`: the file leaves it at
/// its default).
pub(crate) fn line_of_key(text: &str, key: &str) -> Option<usize> {
    entries(text)
        .position(|entry| matches!(entry, Some(Entry::Key { path, .. }) if path == key))
        .map(|index| index + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str =
        "# c\n[dimensioning.tracking]\nwindow = 64 # frames\n\n[ dsq ]\nx = \"a # b\"\n";

    #[test]
    fn keys_are_found_below_their_header() {
        assert_eq!(line_of_key(TEXT, "dimensioning.tracking.window"), Some(3));
        assert_eq!(line_of_key(TEXT, "dsq.x"), Some(6));
        assert_eq!(line_of_key(TEXT, "window"), None);
    }

    #[test]
    fn a_line_is_described_by_its_key_and_value() {
        assert_eq!(
            describe(TEXT, Some(3), "invalid"),
            "dimensioning.tracking.window = 64: invalid"
        );
        assert_eq!(
            describe(TEXT, Some(5), "unknown field `dsq`"),
            "[dsq]: unknown section `dsq`"
        );
        assert_eq!(describe(TEXT, Some(6), "m"), "dsq.x = \"a # b\": m");
        assert_eq!(describe(TEXT, Some(1), "m"), "m");
        assert_eq!(line_of(TEXT, 0), 1);
        assert_eq!(line_of(TEXT, TEXT.len() + 5), 7);
    }
}
