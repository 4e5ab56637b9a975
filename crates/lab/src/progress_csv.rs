//! `progress.csv`: one row per training episode, rewritten atomically after every episode.
//!
//! Rewriting the whole file each episode (a few tens of kilobytes at most) keeps it valid at
//! any instant; on resume the rows of episodes the checkpoint does not cover are dropped, so
//! the file of a resumed run equals that of an uninterrupted one.

use crate::error::{bail, Context, Result};
use safeswim_core::io::write_atomic;
use std::path::{Path, PathBuf};

/// The per-episode table of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct ProgressLog {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

fn format_row(row: &[f64]) -> String {
    row.iter().map(|v| format!("{v}")).collect::<Vec<_>>().join(",")
}

impl ProgressLog {
    /// A new, empty log with the given columns.
    pub fn new(path: &Path, header: Vec<String>) -> Self {
        ProgressLog { path: path.to_path_buf(), header, rows: Vec::new() }
    }

    /// Reads an existing log, keeping only the first `keep` rows (the episodes a checkpoint
    /// covers). Its header must equal `header`.
    pub fn resume(path: &Path, header: Vec<String>, keep: usize) -> Result<Self> {
        let mut log = ProgressLog::new(path, header);
        if !path.exists() {
            if keep > 0 {
                bail!("{} is missing but the checkpoint covers {keep} episodes", path.display());
            }
            return Ok(log);
        }
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut lines = text.lines();
        let found: Vec<String> = lines.next().unwrap_or("").split(',').map(str::to_string).collect();
        if found != log.header {
            bail!("{} has other columns than this build writes; refusing to mix them", path.display());
        }
        for (i, line) in lines.take(keep).enumerate() {
            let row = line
                .split(',')
                .map(|v| v.parse::<f64>())
                .collect::<Result<Vec<f64>, _>>()
                .with_context(|| format!("{} row {} is not numeric", path.display(), i + 1))?;
            if row.len() != log.header.len() {
                bail!("{} row {} has {} values for {} columns", path.display(), i + 1, row.len(), log.header.len());
            }
            log.rows.push(row);
        }
        if log.rows.len() < keep {
            bail!("{} has {} rows but the checkpoint covers {keep} episodes", path.display(), log.rows.len());
        }
        Ok(log)
    }

    /// Appends a row and rewrites the file atomically.
    pub fn push(&mut self, row: Vec<f64>) -> Result<()> {
        debug_assert_eq!(row.len(), self.header.len());
        self.rows.push(row);
        self.write()
    }

    /// Writes the file atomically.
    pub fn write(&self) -> Result<()> {
        let mut text = self.header.join(",");
        text.push('\n');
        for r in &self.rows {
            text.push_str(&format_row(r));
            text.push('\n');
        }
        write_atomic(&self.path, text.as_bytes()).with_context(|| format!("writing {}", self.path.display()))
    }

    /// The rows so far.
    pub fn rows(&self) -> &[Vec<f64>] {
        &self.rows
    }

    /// One column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// The file it was read from or is written to.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The column `name`, or an error naming the file and the missing column.
    pub fn require(&self, name: &str) -> Result<Vec<f64>> {
        self.column(name).with_context(|| format!("{}: no column {name}", self.path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resume_keeps_exactly_the_checkpointed_rows() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("progress.csv");
        let header = vec!["a".to_string(), "b".to_string()];
        let mut log = ProgressLog::new(&p, header.clone());
        for i in 0..5 {
            log.push(vec![i as f64, 0.1 * i as f64]).unwrap();
        }
        let back = ProgressLog::resume(&p, header.clone(), 3).unwrap();
        assert_eq!(back.rows(), &log.rows()[..3]);
        // Values survive the text round trip bit for bit.
        assert_eq!(back.column("b").unwrap()[2].to_bits(), (0.1f64 * 2.0).to_bits());
        assert!(ProgressLog::resume(&p, header.clone(), 9).is_err());
        assert!(ProgressLog::resume(&p, vec!["x".into(), "b".into()], 1).is_err());
    }
}
