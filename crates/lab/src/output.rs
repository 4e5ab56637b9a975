//! Writing run outputs: output directories, CSV tables and JSON documents, all atomically.

use crate::error::{Context, Result};
use safeswim_core::io::write_atomic;
use serde::Serialize;
use std::path::Path;

/// Creates `dir` (and parents) if needed.
pub fn ensure_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating output directory {}", dir.display()))
}

/// Writes a CSV with `header` and `rows` to `path` atomically.
pub fn write_csv<R>(path: &Path, header: &[String], rows: impl IntoIterator<Item = R>) -> Result<()>
where
    R: IntoIterator,
    R::Item: AsRef<[u8]>,
{
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for row in rows {
        w.write_record(row)?;
    }
    let bytes = w.into_inner().context("finishing CSV")?;
    write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
}

/// Writes `value` as pretty JSON to `path` atomically.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)?;
    text.push('\n');
    write_atomic(path, text.as_bytes()).with_context(|| format!("writing {}", path.display()))
}

/// The JSON document at `path`, or `T::default()` when the file does not exist yet; a file that
/// exists but does not parse is an error naming it.
pub fn read_json_or_default<T: serde::de::DeserializeOwned + Default>(path: &Path) -> Result<T> {
    match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text).with_context(|| format!("malformed {}", path.display())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(T::default()),
        Err(e) => Err(e).with_context(|| format!("reading {}", path.display())),
    }
}

/// Formats a float for CSV with enough digits to round-trip.
pub fn num(x: f64) -> String {
    format!("{x}")
}
