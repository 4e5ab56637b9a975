//! Whether every run's cost was measured over the gait's own cycle.
//!
//! A training episode is held against the gait period of the policy as it stood then: the `H`
//! of the next periodic mean-action evaluation (`Eval/CycleLength`, every `eval_every`
//! episodes; the final policy's for episodes after the last one). The report counts the
//! training episodes whose raw and accepted `H` (`progress.csv`) are an integer ratio away from
//! it (a harmonic or subharmonic lock; a gradual change of stroke is not one). The final
//! evaluation rollouts are held against the period of the final policy as `record-gait` finds
//! it on a record of its own (one inference episode on another env seed than the evaluation's,
//! [`crate::record_gait::record_run`]): how many have an `H` more than one step from the
//! `H` that period gives, `⌊T⌋`.

use super::profile::Profile;
use super::Layout;
use crate::error::Result;
use crate::run_dir::RunDir;
use safeswim_core::cycle::integer_ratio;
use safeswim_learn::eval::EvalReport;
use serde::Serialize;

/// The cycle figures of one run.
#[derive(Debug, Clone, Serialize)]
pub struct RunCycles {
    /// Preset name.
    pub method: String,
    /// Training seed.
    pub seed: u64,
    /// The final policy's period by `record-gait` (control steps); `None` where its commands do
    /// not settle into a cycle (then nothing is counted against it).
    pub gait_period: Option<f64>,
    /// Training episodes.
    pub episodes: usize,
    /// Training episodes whose raw `H` is an integer ratio away from the gait period of the
    /// policy at the time (the next periodic evaluation's `H`).
    pub raw_locked: usize,
    /// … whose accepted `H` is.
    pub accepted_locked: usize,
    /// Training episodes where the tracker held the earlier `H` against the raw estimate.
    pub held: usize,
    /// The evaluation rollouts' `H`.
    pub eval_h: Vec<usize>,
    /// Evaluation rollouts whose `H` is more than one step from `⌊gait_period⌋`.
    pub eval_off: usize,
}

/// Whether a cycle length `h` is more than one step from the one a period `p` gives, `⌊p⌋`.
fn off(h: usize, p: f64) -> bool {
    (h as f64 - p.floor()).abs() > 1.0
}

/// Whether `h` is locked onto a multiple or a sub-multiple of `period`.
fn locked(h: f64, period: f64) -> bool {
    integer_ratio(h, period).is_some()
}

/// The figures of every run of the profile's grid; `evals` are the runs' evaluations in preset
/// then seed order.
pub fn measure(p: &Profile, l: &Layout, evals: &[super::summary::MethodEval]) -> Result<Vec<RunCycles>> {
    let mut out = Vec::new();
    for preset in p.presets()? {
        let method = evals.iter().find(|m| m.method == preset.name());
        for &seed in &p.train.seeds {
            let root = l.run(preset, seed);
            let dir = RunDir::at(&root);
            let rate = dir.read_params()?.timing.control_rate_hz as f64;
            // Another seed than the evaluation's: an independent record of the same policy.
            let gait_period = match crate::record_gait::record_run(&root, p.eval.seed.wrapping_add(1)) {
                Ok(g) => Some(g.period_s * rate),
                Err(e) => {
                    tracing::warn!("{}: no gait period to hold its cycles against: {}", root.display(), e.chain());
                    None
                }
            };

            let log = dir.read_progress(p.train.episodes as usize)?;
            let raw = log.column("Metrics/CycleLengthRaw").unwrap_or_default();
            let accepted = log.column("Metrics/CycleLength").unwrap_or_default();
            // The gait period of each episode's policy: the next periodic evaluation's H.
            let mut reference = log.column("Eval/CycleLength").unwrap_or_default();
            let mut next = gait_period.unwrap_or(f64::NAN);
            for h in reference.iter_mut().rev() {
                if h.is_finite() {
                    next = *h;
                }
                *h = next;
            }
            let count_locked =
                |hs: &[f64]| hs.iter().zip(&reference).filter(|(h, p)| p.is_finite() && locked(**h, **p)).count();
            let eval_h: Vec<usize> = method
                .and_then(|m| m.runs.iter().find(|(s, _)| *s == seed))
                .map(|(_, r): &(u64, EvalReport)| r.rollouts.iter().map(|r| r.cycle_length).collect())
                .unwrap_or_default();
            out.push(RunCycles {
                method: preset.name().to_string(),
                seed,
                gait_period,
                episodes: accepted.len(),
                raw_locked: count_locked(&raw),
                accepted_locked: count_locked(&accepted),
                held: raw.iter().zip(&accepted).filter(|(r, a)| r != a).count(),
                eval_off: eval_h.iter().filter(|&&h| gait_period.is_some_and(|p| off(h, p))).count(),
                eval_h,
            });
        }
    }
    Ok(out)
}

fn percent(part: usize, whole: usize) -> String {
    if whole == 0 {
        "—".into()
    } else {
        format!("{:.1} %", 100.0 * part as f64 / whole as f64)
    }
}

/// One report row per method: training episodes, the share with a locked raw and accepted `H`,
/// the share the tracker held, the gait periods, the evaluations' `H` and how many are off.
pub fn rows(runs: &[RunCycles], presets: &[String]) -> Vec<Vec<String>> {
    presets
        .iter()
        .map(|m| {
            let of: Vec<&RunCycles> = runs.iter().filter(|r| &r.method == m).collect();
            let sum = |f: fn(&RunCycles) -> usize| of.iter().map(|r| f(r)).sum::<usize>();
            let episodes = sum(|r| r.episodes);
            let range = |v: Vec<f64>| {
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if v.is_empty() {
                    "—".into()
                } else if (hi - lo).abs() < 0.05 {
                    format!("{lo:.1}")
                } else {
                    format!("{lo:.1}–{hi:.1}")
                }
            };
            let evals = sum(|r| r.eval_h.len());
            vec![
                super::summary::label(m).to_string(),
                episodes.to_string(),
                percent(sum(|r| r.raw_locked), episodes),
                percent(sum(|r| r.accepted_locked), episodes),
                percent(sum(|r| r.held), episodes),
                range(of.iter().filter_map(|r| r.gait_period).collect()),
                range(of.iter().flat_map(|r| r.eval_h.iter().map(|&h| h as f64)).collect()),
                format!("{}/{evals}", sum(|r| r.eval_off)),
            ]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locks_are_integer_ratios_and_drift_is_not() {
        assert!(locked(152.0, 38.0) && locked(114.0, 37.5) && locked(19.0, 38.0));
        assert!(!locked(38.0, 37.6) && !locked(33.0, 38.0) && !locked(57.0, 38.0));
    }

    #[test]
    fn rows_add_up_per_method() {
        let run = |seed, raw_locked, eval_h: Vec<usize>| RunCycles {
            method: "cppo-pid".into(),
            seed,
            gait_period: Some(37.6),
            episodes: 400,
            raw_locked,
            accepted_locked: 0,
            held: raw_locked,
            eval_off: eval_h.iter().filter(|&&h| off(h, 37.6)).count(),
            eval_h,
        };
        let rows = rows(&[run(0, 4, vec![37, 37]), run(1, 0, vec![38, 75])], &["cppo-pid".into()]);
        assert_eq!(rows[0][1], "800");
        assert_eq!(rows[0][2], "0.5 %");
        assert_eq!(rows[0][3], "0.0 %");
        assert_eq!(rows[0][6], "37.0–75.0");
        assert_eq!(rows[0][7], "1/4");
    }
}
