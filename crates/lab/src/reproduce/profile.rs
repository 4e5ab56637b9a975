//! Reproduction profiles: how big each stage of `safeswim reproduce` is.
//!
//! Three are embedded: `paper` (the paper's protocol, 3 seeds), `rigorous` (the same with 10
//! seeds of every method) and `quick` (a few-minute smoke run of every stage, used in CI). A custom profile is a TOML file of the same shape
//! (`--profile-file FILE`); see `crates/lab/profiles/*.toml` for the documented originals.

use crate::error::{bail, Context, Result};
use safeswim_core::toml_text;
use safeswim_learn::preset::Preset;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The embedded `paper` profile.
pub const PAPER_TOML: &str = include_str!("../../profiles/paper.toml");
/// The embedded `rigorous` profile.
pub const RIGOROUS_TOML: &str = include_str!("../../profiles/rigorous.toml");
/// The embedded `quick` profile.
pub const QUICK_TOML: &str = include_str!("../../profiles/quick.toml");

/// Sizes of every stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Name shown in the report and used for the default output directory.
    pub name: String,
    /// Brute-force search.
    pub bf: BfStage,
    /// Training runs.
    pub train: TrainStage,
    /// Evaluation of trained models.
    pub eval: EvalStage,
    /// Quadruped free-swimming trials.
    pub swim: SwimStage,
    /// Optional two-constraint study: ACPPO-PID trained again on the same seeds with this
    /// constraint besides the lift one (a `[[constraints]]` entry of the learner config), and a
    /// report section comparing it with the lift-only runs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub second_constraint: Option<safeswim_learn::constraint::ConstraintConfig>,
    /// Optional robustness stage: every trained run over the embedded robustness sweep, one more
    /// training variant (ACPPO-PID with domain randomisation, on the same seeds) and a report
    /// section comparing the methods' violation rate and reward under the perturbations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robustness: Option<RobustnessStage>,
    /// Optional study of what each fix of the learner buys: the presets trained again with the
    /// old learner and with each fix alone, on the same seeds, and a report section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixes: Option<FixStage>,
    /// Optional training-margin study: the presets trained again with the PID regulating to
    /// `d − δ` for each δ, on the same seeds, and a report section.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin: Option<MarginStage>,
}

/// The study of the learner's fixes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixStage {
    /// Presets the study trains.
    pub presets: Vec<String>,
    /// The fixes, each as the overrides that undo it.
    pub fix: Vec<Fix>,
}

/// One fix of the learner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fix {
    /// Short name, used in run directories (`<preset>@only-<name>`).
    pub name: String,
    /// What the report calls it.
    pub label: String,
    /// Learner overrides (`--set` syntax) that give the learner as it was before the fix.
    pub old: Vec<String>,
    /// Presets the fix concerns (all of the stage's when omitted): a fix of the cycle loss
    /// does nothing to a method without one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub presets: Option<Vec<String>>,
}

/// The training-margin study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarginStage {
    /// Presets the study trains.
    pub presets: Vec<String>,
    /// Margins δ (N), each > 0; δ = 0 is the main grid.
    pub margins: Vec<f64>,
}

/// The robustness stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobustnessStage {
    /// Mean-action rollouts per level and run.
    pub rollouts: usize,
    /// Seed of the sweep's episodes.
    pub seed: u64,
    /// The randomised variant's `[randomize]` table (simulator parameters by dotted key).
    pub randomize: safeswim_core::randomize::Randomization,
}

/// Brute-force search and demonstrations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BfStage {
    /// Gaits sampled by LHS.
    pub samples: usize,
    /// Simulated seconds per gait.
    pub seconds: f64,
    /// Sampling seed.
    pub seed: u64,
    /// Highest-thrust gaits considered for demonstrations.
    pub top: usize,
    /// Demonstrations kept (lowest lift cost first).
    pub demos: usize,
}

/// Training runs: every preset × every seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainStage {
    /// Preset names.
    pub presets: Vec<String>,
    /// Master seeds.
    pub seeds: Vec<u64>,
    /// Episodes per run.
    pub episodes: u64,
    /// Learner overrides (`key=value`) for imitation and every run.
    pub sets: Vec<String>,
}

/// Evaluation rollouts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalStage {
    /// Inference-mode rollouts per trained model (and of BF).
    pub rollouts: usize,
    /// Seed of the evaluation episodes.
    pub seed: u64,
    /// Periodic mean-action evaluations at the end of each run whose mean is the run's
    /// end-of-training score, beside the final snapshot (≥ 5). Default: 5.
    #[serde(default = "default_last_evals")]
    pub last_evals: usize,
}

fn default_last_evals() -> usize {
    5
}

/// Gait transfer and free-swimming trials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwimStage {
    /// Representative gaits per method (the best seeds by evaluation reward).
    pub gaits_per_method: usize,
    /// Trials per gait.
    pub trials: usize,
    /// Seconds per trial.
    pub seconds: f64,
    /// Seed of the trials' start disturbances.
    pub seed: u64,
}

impl Profile {
    /// Parses and validates a profile.
    pub fn from_toml(text: &str) -> Result<Self> {
        Self::parse(text, "profile")
    }

    /// [`Self::from_toml`] for the text of `origin`, which errors name.
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        let p: Profile = toml_text::parse(text, origin).context("malformed reproduction profile")?;
        p.validate()?;
        Ok(p)
    }

    /// The embedded profile `name` (`quick`, `paper` or `rigorous`).
    pub fn named(name: &str) -> Result<Self> {
        match name {
            "paper" => Self::from_toml(PAPER_TOML),
            "rigorous" => Self::from_toml(RIGOROUS_TOML),
            "quick" => Self::from_toml(QUICK_TOML),
            other => {
                bail!("unknown profile {other:?}: expected quick, paper or rigorous (or pass --profile-file FILE)")
            }
        }
    }

    /// Reads a profile file.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading profile {}", path.display()))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// The presets, parsed.
    pub fn presets(&self) -> Result<Vec<Preset>> {
        self.train.presets.iter().map(|s| s.parse::<Preset>().map_err(|e| crate::error::invalid!("{e}"))).collect()
    }

    /// Checks every size.
    pub fn validate(&self) -> Result<()> {
        let b = &self.bf;
        if b.samples == 0 || b.top == 0 || b.demos == 0 || b.demos > b.top || b.top > b.samples {
            bail!("profile [bf]: need 1 ≤ demos ≤ top ≤ samples (got {} / {} / {})", b.demos, b.top, b.samples);
        }
        if !(b.seconds.is_finite() && b.seconds > 0.0) {
            bail!("profile [bf]: seconds must be positive, got {}", b.seconds);
        }
        let t = &self.train;
        if t.presets.is_empty() || t.seeds.is_empty() || t.episodes == 0 {
            bail!("profile [train]: presets, seeds and episodes must not be empty or zero");
        }
        self.presets()?;
        let mut seeds = t.seeds.clone();
        seeds.sort_unstable();
        seeds.dedup();
        if seeds.len() != t.seeds.len() {
            bail!("profile [train]: seeds repeat: {:?}", t.seeds);
        }
        if let Some(c) = &self.second_constraint {
            safeswim_learn::constraint::validate(std::slice::from_ref(c)).context("profile [second_constraint]")?;
            if !c.limit.is_finite() {
                bail!("profile [second_constraint]: the study needs a finite limit, got {}", c.limit);
            }
        }
        if let Some(r) = &self.robustness {
            if r.rollouts == 0 || r.randomize.is_empty() {
                bail!("profile [robustness]: rollouts must be at least 1 and [robustness.randomize] must name a parameter");
            }
            r.randomize.validate().context("profile [robustness.randomize]")?;
        }
        if self.eval.rollouts == 0 {
            bail!("profile [eval]: rollouts must be at least 1");
        }
        if self.eval.last_evals < 5 {
            bail!("profile [eval]: last_evals must be at least 5, got {}", self.eval.last_evals);
        }
        let known = |stage: &str, names: &[String]| -> Result<()> {
            for n in names {
                let pr: Preset = n.parse().map_err(|e| crate::error::invalid!("profile [{stage}]: {e}"))?;
                if !t.presets.iter().any(|q| q == pr.name()) {
                    bail!("profile [{stage}]: {n} is not one of [train] presets");
                }
            }
            Ok(())
        };
        if let Some(f) = &self.fixes {
            known("fixes", &f.presets)?;
            if f.fix.is_empty() {
                bail!("profile [fixes]: name at least one [[fixes.fix]]");
            }
            for x in &f.fix {
                if x.name.is_empty() || !x.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
                    bail!("profile [[fixes.fix]]: name {:?} must be letters, digits and '-'", x.name);
                }
                if x.old.is_empty() {
                    bail!("profile [[fixes.fix]] {}: `old` must undo the fix with at least one override", x.name);
                }
                known("fixes.fix", x.presets.as_deref().unwrap_or(&[]))?;
            }
        }
        if let Some(m) = &self.margin {
            known("margin", &m.presets)?;
            if m.margins.is_empty() || !m.margins.iter().all(|&d| d.is_finite() && d > 0.0 && d < 1.0) {
                bail!("profile [margin]: margins must be a non-empty list of values in (0, 1) N, got {:?}", m.margins);
            }
        }
        let s = &self.swim;
        if s.gaits_per_method == 0 || s.trials == 0 || !(s.seconds.is_finite() && s.seconds > 0.0) {
            bail!("profile [swim]: gaits_per_method, trials and seconds must be positive");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_profiles_parse_and_the_paper_one_is_the_paper_protocol() {
        let p = Profile::named("paper").unwrap();
        assert_eq!(p.train.presets.len(), 8);
        assert_eq!((p.train.seeds.len(), p.train.episodes, p.eval.rollouts), (3, 400, 3));
        assert_eq!((p.swim.gaits_per_method, p.swim.trials, p.swim.seconds), (2, 3, 6.0));
        assert!(p.bf.samples >= 5000);
        // `rigorous` is `paper` with ten seeds: seeds 0-2 are then the paper's own runs.
        let r = Profile::named("rigorous").unwrap();
        assert_eq!(r.train.seeds, (0..10).collect::<Vec<u64>>());
        assert_eq!(
            Profile { name: p.name.clone(), train: TrainStage { seeds: p.train.seeds.clone(), ..r.train }, ..r },
            p
        );
        let c = p.second_constraint.as_ref().expect("the paper profile runs the two-constraint study");
        assert_eq!((c.name.as_str(), c.signal.name(), c.limit), ("load", "torque_rms", 0.2));
        let q = Profile::named("quick").unwrap();
        assert_eq!(q.presets().unwrap().len(), 8, "quick runs every method too");
        assert!(Profile::named("slow").is_err());
    }

    #[test]
    fn bad_profiles_are_refused() {
        let bad = PAPER_TOML.replace("episodes = 400", "episodes = 0");
        assert!(Profile::from_toml(&bad).is_err());
        let bad = PAPER_TOML.replace("\"ppo\",", "\"ppo\", \"ppo2\",");
        assert!(Profile::from_toml(&bad).is_err());
        let bad = PAPER_TOML.replace("seeds = [0, 1, 2]", "seeds = [0, 0]");
        assert!(Profile::from_toml(&bad).is_err());
        assert!(Profile::from_toml("name = 'x'").is_err());
        let bad = PAPER_TOML.replace("limit = 0.2", "limit = -0.2");
        assert!(Profile::from_toml(&bad).unwrap_err().chain().contains("second_constraint"));
        let bad = PAPER_TOML.replace("signal = \"torque_rms\"", "signal = \"heave\"");
        assert!(Profile::from_toml(&bad).is_err());
    }
}
