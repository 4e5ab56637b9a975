//! The optional two-constraint study of a reproduction: ACPPO-PID trained once more on the
//! profile's seeds with a second constraint (`[second_constraint]` of the profile), evaluated
//! with the mean action like every method, and set against the lift-only ACPPO-PID runs of the
//! main grid. Both are judged on both costs: the evaluation reports every cost signal whatever a
//! run was trained with.

use super::summary::{interval, seed_summary};
use crate::error::{Context, Result};
use crate::report::Block;
use crate::run_dir::RunDir;
use safeswim_learn::constraint::{ConstraintConfig, LIFT};
use safeswim_learn::eval::EvalReport;

/// One seed: the lift-only and the two-constraint run.
#[derive(Debug, Clone)]
pub struct StudySeed {
    /// Training seed.
    pub seed: u64,
    /// Mean-action evaluation of the lift-only ACPPO-PID run.
    pub lift_only: EvalReport,
    /// Mean-action evaluation of the two-constraint run.
    pub both: EvalReport,
    /// λ of the lift and of the second constraint after the two-constraint run's last episode.
    pub final_lambdas: [f64; 2],
}

/// What the study found.
#[derive(Debug, Clone)]
pub struct StudyResult {
    /// The second constraint.
    pub constraint: ConstraintConfig,
    /// The lift limit d.
    pub cost_limit: f64,
    /// Per seed.
    pub seeds: Vec<StudySeed>,
}

/// λ of every constraint after the last episode of the run in `dir`.
pub fn final_lambdas(dir: &RunDir, episodes: u64, second: &str) -> Result<[f64; 2]> {
    let log = dir.read_progress(episodes as usize)?;
    let last = |name: &str| -> Result<f64> {
        let col = format!("Metrics/LagrangeMultiplier/{name}");
        log.require(&col)?.last().copied().with_context(|| format!("{}: no episode logged", dir.root().display()))
    };
    Ok([last(LIFT)?, last(second)?])
}

/// A signal's average cost in an evaluation (NaN when the evaluation has no such signal).
fn signal(r: &EvalReport, name: &str) -> f64 {
    r.signal_cost_mean.get(name).copied().unwrap_or(f64::NAN)
}

impl StudyResult {
    /// The signal name of the second constraint.
    fn second(&self) -> &'static str {
        self.constraint.signal.name()
    }

    /// Seeds whose evaluation keeps the lift within d and the second cost within its limit.
    fn within_both(&self, pick: impl Fn(&StudySeed) -> &EvalReport) -> usize {
        self.seeds
            .iter()
            .filter(|s| {
                let r = pick(s);
                r.cost_mean <= self.cost_limit && signal(r, self.second()) <= self.constraint.limit
            })
            .count()
    }

    /// The report's section.
    pub fn blocks(&self) -> Vec<Block> {
        let c = &self.constraint;
        let (name, sig, n) = (&c.name, self.second(), self.seeds.len());
        let mut out = vec![
            Block::Heading(2, format!("Two constraints: lift and {name}")),
            Block::Para(format!(
                "ACPPO-PID trained once more on the same {n} seed(s) with a second constraint, `{name}`: the \
                 `{sig}` cost ({}) at most {} on average, with its own cost critic and multiplier; the lift limit \
                 stays d = {} N. Both variants are evaluated with the mean action and judged on both costs — the \
                 lift-only runs were never told about `{name}`. λ is each constraint's multiplier after the last \
                 training episode.",
                c.signal.unit(),
                c.limit,
                self.cost_limit
            )),
        ];
        let rows = self
            .seeds
            .iter()
            .map(|s| {
                vec![
                    s.seed.to_string(),
                    format!("{:.2}", s.lift_only.reward_mean),
                    format!("{:.3}", s.lift_only.cost_mean),
                    format!("{:.3}", signal(&s.lift_only, sig)),
                    format!("{:.2}", s.both.reward_mean),
                    format!("{:.3}", s.both.cost_mean),
                    format!("{:.3}", signal(&s.both, sig)),
                    format!("{:.3}", s.final_lambdas[0]),
                    format!("{:.3}", s.final_lambdas[1]),
                ]
            })
            .collect();
        out.push(Block::Table {
            header: [
                "seed".to_string(),
                "lift only: reward".into(),
                "lift (N)".into(),
                sig.to_string(),
                format!("lift + {name}: reward"),
                "lift (N)".into(),
                sig.to_string(),
                "λ lift".into(),
                format!("λ {name}"),
            ]
            .to_vec(),
            rows,
        });
        let summary = |label: &str, pick: &dyn Fn(&StudySeed) -> &EvalReport| -> String {
            let scores = |f: &dyn Fn(&EvalReport) -> f64| self.seeds.iter().map(|s| f(pick(s))).collect::<Vec<f64>>();
            let ci = |v: Vec<f64>, digits| {
                seed_summary(&v)
                    .map_or("—".to_string(), |(m, _, ci)| format!("{m:.*} {}", digits, interval(&ci, digits)))
            };
            format!(
                "{label}: reward {}, lift {} N, {sig} {}; within both limits in {} of {n} seed(s)",
                ci(scores(&|r| r.reward_mean), 1),
                ci(scores(&|r| r.cost_mean), 3),
                ci(scores(&|r| signal(r, sig)), 3),
                self.within_both(|s| pick(s))
            )
        };
        out.push(Block::List(vec![
            summary("lift only", &|s| &s.lift_only),
            summary(&format!("lift + {name}"), &|s| &s.both),
        ]));
        out.push(Block::Para(
            "Means over seeds with their 95 % stratified-bootstrap intervals, as in the statistics above.".into(),
        ));
        out
    }
}
