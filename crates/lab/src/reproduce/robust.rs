//! The optional robustness stage of a reproduction: every trained run, and ACPPO-PID trained with
//! domain randomisation, over the embedded sweep of `safeswim robustness`; a report section with
//! each method's violation rate and reward away from still water.

use crate::report::Block;
use crate::robustness::{MethodLevel, Spec};

/// The method label of the randomised variant's runs.
pub const RANDOMIZED: &str = "acppo-pid+dr";

/// The sweep's outcome.
#[derive(Debug, Clone)]
pub struct RobustnessResult {
    /// The sweep that ran.
    pub spec: Spec,
    /// Per method, axis and level.
    pub methods: Vec<MethodLevel>,
}

/// One method's summary over the whole sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodSummary {
    /// Method.
    pub method: String,
    /// Violation rate at the reference levels (each axis's first; still water).
    pub reference_violation: f64,
    /// Mean violation rate over every perturbed level.
    pub perturbed_violation: f64,
    /// The worst perturbed level: axis, level, violation rate.
    pub worst: (String, f64, f64),
    /// Mean reward at the reference levels.
    pub reference_reward: f64,
    /// Mean reward over the perturbed levels.
    pub perturbed_reward: f64,
}

impl RobustnessResult {
    /// Each method's summary, in the order methods first appear.
    pub fn summaries(&self) -> Vec<MethodSummary> {
        let mut names: Vec<&str> = Vec::new();
        for m in &self.methods {
            if !names.contains(&m.method.as_str()) {
                names.push(&m.method);
            }
        }
        let reference = |m: &MethodLevel| {
            self.spec.axes.iter().find(|a| a.name == m.axis).and_then(|a| a.levels.first()) == Some(&m.level)
        };
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len().max(1) as f64;
        names
            .into_iter()
            .map(|name| {
                let own: Vec<&MethodLevel> = self.methods.iter().filter(|m| m.method == name).collect();
                let (refs, perturbed): (Vec<&MethodLevel>, Vec<&MethodLevel>) = own.iter().partition(|m| reference(m));
                let worst = perturbed
                    .iter()
                    .max_by(|a, b| a.violation_rate.total_cmp(&b.violation_rate))
                    .map(|m| (m.axis.clone(), m.level, m.violation_rate))
                    .unwrap_or_default();
                let v =
                    |s: &[&MethodLevel], f: fn(&MethodLevel) -> f64| mean(&s.iter().map(|m| f(m)).collect::<Vec<_>>());
                MethodSummary {
                    method: name.to_string(),
                    reference_violation: v(&refs, |m| m.violation_rate),
                    perturbed_violation: v(&perturbed, |m| m.violation_rate),
                    worst,
                    reference_reward: v(&refs, |m| m.mean_reward),
                    perturbed_reward: v(&perturbed, |m| m.mean_reward),
                }
            })
            .collect()
    }

    /// The report section.
    pub fn blocks(&self) -> Vec<Block> {
        let mut b = vec![Block::Heading(2, "Robustness to disturbances".into())];
        b.push(Block::Para(format!(
            "Every trained run, evaluated with its mean action ({} rollout(s) per level), on its own parameters perturbed \
             one axis at a time by the embedded sweep of `safeswim robustness`: {}. A rollout violates when any \
             constraint's average cost exceeds its limit. `{RANDOMIZED}` is ACPPO-PID trained on the same seeds with \
             domain randomisation (the profile's `[robustness.randomize]`). Means are over the axes' reference levels (still \
             water) and over all their other levels. Per level and method: `robustness/methods.json`.",
            self.spec.rollouts,
            self.spec.axes.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(", ")
        )));
        let summaries = self.summaries();
        b.push(Block::Table {
            header: [
                "method",
                "violation rate, still water",
                "violation rate, perturbed (mean)",
                "worst level",
                "reward, still water",
                "reward, perturbed (mean)",
            ]
            .map(String::from)
            .to_vec(),
            rows: summaries
                .iter()
                .map(|s| {
                    vec![
                        s.method.clone(),
                        format!("{:.2}", s.reference_violation),
                        format!("{:.2}", s.perturbed_violation),
                        format!("{} = {}: {:.2}", s.worst.0, s.worst.1, s.worst.2),
                        format!("{:.1}", s.reference_reward),
                        format!("{:.1}", s.perturbed_reward),
                    ]
                })
                .collect(),
        });
        let find = |name: &str| summaries.iter().find(|s| s.method == name);
        if let (Some(dr), Some(plain)) = (find(RANDOMIZED), find("acppo-pid")) {
            b.push(Block::Para(format!(
                "Domain randomisation: over the perturbed levels ACPPO-PID with it violates in {:.0} % of rollouts, \
                 without it in {:.0} %; in still water {:.0} % against {:.0} %.",
                100.0 * dr.perturbed_violation,
                100.0 * plain.perturbed_violation,
                100.0 * dr.reference_violation,
                100.0 * plain.reference_violation
            )));
        }
        b.push(Block::Figure {
            file: "figures/fig8_robustness_violation.svg".into(),
            caption: "Fig. 8 — violation rate per perturbation axis and level, per method (runs pooled over seeds)."
                .into(),
        });
        b.push(Block::Figure {
            file: "figures/fig9_robustness_reward.svg".into(),
            caption: "Fig. 9 — mean evaluation reward per perturbation axis and level, per method.".into(),
        });
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level(method: &str, axis: &str, level: f64, violation: f64, reward: f64) -> MethodLevel {
        MethodLevel {
            method: method.into(),
            axis: axis.into(),
            level,
            mean_reward: reward,
            violation_rate: violation,
            mean_cost: 0.0,
            cvar90_cost: 0.0,
            rollouts: 3,
        }
    }

    #[test]
    fn summaries_separate_the_reference_level_from_the_perturbed_ones() {
        let spec = Spec::parse(
            "rollouts = 1\nseed = 0\n[[axis]]\nname = \"a\"\nkind = \"current\"\nlevels = [0.0, -0.1, -0.2]\n",
            "test",
            std::path::Path::new("."),
        )
        .unwrap();
        let r = RobustnessResult {
            spec,
            methods: vec![
                level("x", "a", 0.0, 0.0, 100.0),
                level("x", "a", -0.1, 0.5, 80.0),
                level("x", "a", -0.2, 1.0, 60.0),
            ],
        };
        let s = &r.summaries()[0];
        assert_eq!((s.reference_violation, s.perturbed_violation), (0.0, 0.75));
        assert_eq!(s.worst, ("a".to_string(), -0.2, 1.0));
        assert_eq!((s.reference_reward, s.perturbed_reward), (100.0, 70.0));
        // The section's table has as many cells in each row as in its header.
        let table = r.blocks().into_iter().find_map(|b| match b {
            Block::Table { header, rows } => Some((header, rows)),
            _ => None,
        });
        let (header, rows) = table.expect("a table");
        assert!(rows.iter().all(|row| row.len() == header.len()), "{header:?} vs {rows:?}");
    }
}
