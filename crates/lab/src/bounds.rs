//! The ranges of the stages' durations, counts and sizes, checked before a stage writes
//! anything; the refusals name the option as the command line spells it.
//!
//! A duration is at most a day ([`DAY_SECONDS`]) unless the environment variable
//! [`MAX_SECONDS_VAR`] raises the limit: a day of 20 Hz control steps is 1.7 million steps,
//! longer than any experiment of the paper by four orders of magnitude, and a slip of the
//! keyboard (`1e7` for `1e2`) otherwise runs for days or allocates until the machine gives out.
//! Counts get ranges of the same spirit: far beyond use, far below harm.

use crate::error::{bail, Result};
use std::fmt::Display;
use std::ops::RangeInclusive;

/// The longest duration a stage accepts unless [`MAX_SECONDS_VAR`] says otherwise (s).
pub const DAY_SECONDS: f64 = 86_400.0;
/// The environment variable that raises (or lowers) the duration limit, in seconds.
pub const MAX_SECONDS_VAR: &str = "SAFESWIM_MAX_SECONDS";
/// The most worker threads a stage starts (`0` means one per core).
pub const MAX_THREADS: usize = 1024;
/// Episodes of a training run, rollouts of an evaluation, trials of a swim: at most a million.
pub const MAX_REPEATS: u64 = 1_000_000;

/// The duration limit in force: [`DAY_SECONDS`], or [`MAX_SECONDS_VAR`] when it is set.
pub fn max_seconds() -> Result<f64> {
    match std::env::var(MAX_SECONDS_VAR) {
        Err(_) => Ok(DAY_SECONDS),
        Ok(text) => match text.trim().parse::<f64>() {
            Ok(limit) if limit.is_finite() && limit > 0.0 => Ok(limit),
            _ => bail!("{MAX_SECONDS_VAR} must be a positive number of seconds, got {text:?}"),
        },
    }
}

/// Checks a duration `option` (as the command line spells it, e.g. `--seconds`): more than 0
/// and at most [`max_seconds`].
pub fn duration(option: &str, seconds: f64) -> Result<()> {
    let limit = max_seconds()?;
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= limit) {
        bail!("{option} must be more than 0 and at most {limit} s ({}), got {seconds:?}", limit_note(limit));
    }
    Ok(())
}

/// [`duration`] where 0 has a meaning of its own (no duration: run until stopped, no warm-up).
pub fn duration_or_zero(option: &str, seconds: f64) -> Result<()> {
    let limit = max_seconds()?;
    if !(seconds.is_finite() && (0.0..=limit).contains(&seconds)) {
        bail!("{option} must be between 0 and {limit} s ({}), got {seconds:?}", limit_note(limit));
    }
    Ok(())
}

fn limit_note(limit: f64) -> String {
    let day = if limit == DAY_SECONDS { "a day; " } else { "" };
    format!("{day}{MAX_SECONDS_VAR} sets the limit")
}

/// Checks a count `option` against `range`.
pub fn count<N: Copy + Into<u64> + Display>(option: &str, n: N, range: RangeInclusive<u64>) -> Result<()> {
    if !range.contains(&n.into()) {
        bail!("{option} must be between {} and {}, got {n}", range.start(), range.end());
    }
    Ok(())
}

/// [`count`] for `usize` options.
pub fn count_usize(option: &str, n: usize, range: RangeInclusive<u64>) -> Result<()> {
    count(option, n as u64, range)
}

/// Checks a worker-thread `option`: 0 (one per core) to [`MAX_THREADS`].
pub fn threads(option: &str, n: usize) -> Result<()> {
    count_usize(option, n, 0..=MAX_THREADS as u64)
}

/// Checks a real-valued `option` (a rate, a size) against the closed range `lo..=hi`, `lo`
/// itself excluded when `open_low`.
pub fn real(option: &str, x: f64, lo: f64, hi: f64, open_low: bool) -> Result<()> {
    let low_ok = if open_low { x > lo } else { x >= lo };
    if !(x.is_finite() && low_ok && x <= hi) {
        let from = if open_low { "more than" } else { "at least" };
        bail!("{option} must be {from} {lo} and at most {hi}, got {x:?}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_day_is_accepted_and_anything_past_it_or_not_a_duration_is_refused() {
        std::env::remove_var(MAX_SECONDS_VAR);
        assert!(duration("--seconds", DAY_SECONDS).is_ok());
        assert!(duration("--seconds", 0.05).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e308, DAY_SECONDS + 1.0] {
            let e = duration("--seconds", bad).unwrap_err().to_string();
            assert!(e.starts_with("--seconds must be"), "{e}");
        }
        assert!(duration_or_zero("--seconds", 0.0).is_ok());
        assert!(duration_or_zero("--seconds", -0.5).is_err());
    }

    #[test]
    fn counts_and_reals_keep_to_their_ranges() {
        assert!(count("--n", 1u32, 1..=3).is_ok() && count("--n", 3u32, 1..=3).is_ok());
        assert!(count("--n", 0u32, 1..=3).is_err() && count("--n", u64::MAX, 1..=3).is_err());
        assert!(threads("--threads", 0).is_ok() && threads("--threads", MAX_THREADS + 1).is_err());
        assert!(real("--fps", 30.0, 0.0, 240.0, true).is_ok());
        assert!(real("--fps", 0.0, 0.0, 240.0, true).is_err() && real("--fps", 0.0, 0.0, 240.0, false).is_ok());
        assert!(real("--fps", f64::NAN, 0.0, 240.0, false).is_err());
    }
}
