//! TOML documents parsed with errors a person reads once: the file, the line, the dotted key
//! and the parser's reason, on one line.
//!
//! `toml`'s own error prints a six-line snippet with the reason at the bottom. Every parameter
//! file, configuration, manifest and profile of the project is parsed through [`parse`], which
//! keeps the reason and replaces the snippet by its location.

use serde::de::DeserializeOwned;

/// Why a TOML document did not parse into its structure, located in the document.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}", self.render())]
pub struct TomlError {
    /// The file (or another name for the text, such as "embedded default").
    pub origin: String,
    /// 1-based line of the offending text, when the parser pointed at one.
    pub line: Option<usize>,
    /// Dotted key at that place, with its table (`servo.motor.hip.gear_ratio`), when there is one.
    pub key: Option<String>,
    /// The parser's reason, e.g. "unknown field `bogus`, expected one of …".
    pub reason: String,
}

impl TomlError {
    /// Locates `error`, which came from parsing `text`, in that text.
    pub fn new(error: &toml::de::Error, text: &str, origin: &str) -> Self {
        let reason = error.message().trim().replace('\n', " ");
        let (line, key) = match error.span() {
            Some(span) => {
                let start = span.start.min(text.len());
                let line = text[..start].matches('\n').count();
                (Some(line + 1), key_at(text, line))
            }
            None => (None, None),
        };
        TomlError { origin: origin.to_string(), line, key, reason }
    }

    fn render(&self) -> String {
        let mut at = self.origin.clone();
        if let Some(line) = self.line {
            at.push_str(&format!(", line {line}"));
        }
        if let Some(key) = &self.key {
            at.push_str(&format!(", key `{key}`"));
        }
        format!("{at}: {}", self.reason)
    }
}

/// Parses `text` (named `origin` in errors) into a `T`.
pub fn parse<T: DeserializeOwned>(text: &str, origin: &str) -> Result<T, TomlError> {
    toml::from_str(text).map_err(|e| TomlError::new(&e, text, origin))
}

/// The dotted key of line `index` (0-based): its table header's name, then the key left of `=`,
/// or the header itself on a header line. Quotes and spaces around key parts are dropped.
fn key_at(text: &str, index: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let here = lines.get(index)?.trim();
    if let Some(name) = header(here) {
        return Some(name);
    }
    let table = lines[..index].iter().rev().find_map(|l| header(l.trim()));
    let key = here.split_once('=').map(|(k, _)| dotted(k)).filter(|k| !k.is_empty());
    match (table, key) {
        (Some(t), Some(k)) => Some(format!("{t}.{k}")),
        (Some(t), None) => Some(t),
        (None, k) => k,
    }
}

/// The table name of a `[a.b]` or `[[a.b]]` line.
fn header(line: &str) -> Option<String> {
    let inner = line.strip_prefix('[')?;
    let inner = inner.strip_prefix('[').unwrap_or(inner);
    let end = inner.find(']')?;
    Some(dotted(&inner[..end]))
}

fn dotted(key: &str) -> String {
    key.split('.').map(|p| p.trim().trim_matches(|c| c == '"' || c == '\'')).collect::<Vec<_>>().join(".")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        name: String,
        servo: Servo,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Servo {
        gear: f64,
    }

    #[test]
    fn an_unknown_key_is_named_with_its_table_and_line() {
        let text = "name = 'x'\n\n[servo]\ngear = 1.0\nbogus = 1\n";
        let e = parse::<Doc>(text, "p.toml").unwrap_err();
        assert_eq!(e.line, Some(5));
        assert_eq!(e.key.as_deref(), Some("servo.bogus"));
        assert!(e.reason.starts_with("unknown field `bogus`"), "{}", e.reason);
        let shown = e.to_string();
        assert!(shown.starts_with("p.toml, line 5, key `servo.bogus`: unknown field `bogus`"), "{shown}");
        assert!(!shown.contains('\n'), "{shown}");
    }

    #[test]
    fn a_wrong_type_is_named_at_its_key() {
        let e = parse::<Doc>("name = 'x'\n[servo]\n\"gear\" = 'fast'\n", "q.toml").unwrap_err();
        assert_eq!((e.line, e.key.as_deref()), (Some(3), Some("servo.gear")));
        assert!(e.reason.contains("invalid type"), "{}", e.reason);
    }

    #[test]
    fn a_syntax_error_keeps_its_line_and_a_missing_table_has_none() {
        let e = parse::<Doc>("name = 'x'\n[servo\n", "r.toml").unwrap_err();
        assert_eq!(e.line, Some(2));
        let e = parse::<Doc>("name = 'x'\n", "s.toml").unwrap_err();
        assert!(e.reason.contains("missing field `servo`"), "{}", e.reason);
        assert!(!e.to_string().contains('\n'));
    }
}
