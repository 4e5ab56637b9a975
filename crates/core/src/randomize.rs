//! Domain randomisation: simulator parameters drawn afresh for every episode.
//!
//! A [`Randomization`] names numeric simulator parameters by their dotted keys, each with a
//! [`Distribution`]. Its draws for an episode are a pure function of the episode's env seed, so
//! a run that is killed and resumed draws the same values again, bit for bit. In a learner
//! config:
//!
//! ```toml
//! [randomize]
//! "hydro.coefficients.drag_mean" = { dist = "uniform", low = 1.2, high = 1.6 }
//! "hydro.folding.time_constant" = { dist = "log_uniform", low = 0.04, high = 0.12 }
//! "carriage.speed" = { dist = "normal", mean = 0.15, std = 0.01, low = 0.12, high = 0.18 }
//! ```

use crate::overrides::Override;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution as _, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// How one parameter is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "dist", rename_all = "snake_case", deny_unknown_fields)]
pub enum Distribution {
    /// Uniform on `[low, high]`.
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// `exp(U(ln low, ln high))`: uniform in the logarithm, for scale-like parameters (`low > 0`).
    LogUniform {
        /// Lower bound (> 0).
        low: f64,
        /// Upper bound.
        high: f64,
    },
    /// Normal with `mean` and `std`, truncated to `[low, high]` by drawing again.
    Normal {
        /// Mean.
        mean: f64,
        /// Standard deviation (> 0).
        std: f64,
        /// Lower bound.
        low: f64,
        /// Upper bound.
        high: f64,
    },
}

/// Why a `[randomize]` table was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("randomize.\"{key}\": {reason}")]
pub struct RandomizeError {
    /// The parameter key.
    pub key: String,
    /// Why.
    pub reason: String,
}

/// Redraws of a truncated normal before it gives up and clamps; a truncation that keeps less
/// than about 1 % of the mass would be a uniform in disguise, so that many never happen in practice.
const MAX_REDRAWS: usize = 1000;

impl Distribution {
    /// The bounds every draw lies in.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Distribution::Uniform { low, high }
            | Distribution::LogUniform { low, high }
            | Distribution::Normal { low, high, .. } => (low, high),
        }
    }

    fn validate(&self) -> Result<(), String> {
        let (low, high) = self.bounds();
        if !(low.is_finite() && high.is_finite() && low <= high) {
            return Err(format!("needs finite bounds with low ≤ high, got [{low}, {high}]"));
        }
        match *self {
            Distribution::LogUniform { low, .. } if low <= 0.0 => Err(format!("log_uniform needs low > 0, got {low}")),
            Distribution::Normal { mean, std, low, high } => {
                if !(std.is_finite() && std > 0.0) {
                    Err(format!("std must be positive, got {std}"))
                } else if !(low..=high).contains(&mean) {
                    Err(format!("mean {mean} lies outside [{low}, {high}]"))
                } else {
                    Ok(())
                }
            }
            _ => Ok(()),
        }
    }

    /// One draw.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            Distribution::Uniform { low, high } => low + (high - low) * rng.random::<f64>(),
            Distribution::LogUniform { low, high } => (low.ln() + (high.ln() - low.ln()) * rng.random::<f64>()).exp(),
            Distribution::Normal { mean, std, low, high } => {
                for _ in 0..MAX_REDRAWS {
                    let z: f64 = StandardNormal.sample(rng);
                    let x = mean + std * z;
                    if (low..=high).contains(&x) {
                        return x;
                    }
                }
                mean.clamp(low, high)
            }
        }
    }
}

/// Parameters drawn per episode, by dotted key, in key order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Randomization(pub BTreeMap<String, Distribution>);

/// Keeps the randomisation stream apart from every other use of the same env seed.
const STREAM: u64 = 0xD04A_12A4_D000_0001;

impl Randomization {
    /// Whether nothing is randomised.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Checks every distribution (the keys are checked where they are applied).
    pub fn validate(&self) -> Result<(), RandomizeError> {
        for (key, d) in &self.0 {
            if key.trim().is_empty() {
                return Err(RandomizeError { key: key.clone(), reason: "empty key".into() });
            }
            d.validate().map_err(|reason| RandomizeError { key: key.clone(), reason })?;
        }
        Ok(())
    }

    /// The values of the episode whose env seed is `seed`, in key order.
    pub fn sample(&self, seed: u64) -> Vec<(String, f64)> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ STREAM);
        self.0.iter().map(|(k, d)| (k.clone(), d.sample(&mut rng))).collect()
    }

    /// `values` as overrides of the parameter file (written to round-trip exactly).
    pub fn overrides(values: &[(String, f64)]) -> Vec<Override> {
        values.iter().map(|(k, v)| Override::new(k.clone(), format!("{v:?}"))).collect()
    }

    /// Each parameter's lower and upper bounds as two override sets, for checking before a run
    /// that both ends make a valid parameter file.
    pub fn extremes(&self) -> [Vec<(String, f64)>; 2] {
        [
            self.0.iter().map(|(k, d)| (k.clone(), d.bounds().0)).collect(),
            self.0.iter().map(|(k, d)| (k.clone(), d.bounds().1)).collect(),
        ]
    }

    /// The `progress.csv` column of each parameter: `Randomize/<key>`.
    pub fn columns(&self) -> Vec<String> {
        self.0.keys().map(|k| format!("Randomize/{k}")).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Randomization {
        #[derive(Deserialize)]
        struct Cfg {
            randomize: Randomization,
        }
        toml::from_str::<Cfg>(text).unwrap().randomize
    }

    #[test]
    fn draws_follow_their_distributions_and_stay_in_bounds() {
        let r = table(
            r#"[randomize]
            "a" = { dist = "uniform", low = 1.0, high = 3.0 }
            "b" = { dist = "log_uniform", low = 0.01, high = 1.0 }
            "c" = { dist = "normal", mean = 0.15, std = 0.01, low = 0.14, high = 0.18 }"#,
        );
        r.validate().unwrap();
        let n = 20_000;
        let draws: Vec<Vec<(String, f64)>> = (0..n).map(|s| r.sample(s)).collect();
        let col = |i: usize| draws.iter().map(|d| d[i].1).collect::<Vec<f64>>();
        let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
        let (a, b, c) = (col(0), col(1), col(2));
        assert!(a.iter().all(|v| (1.0..=3.0).contains(v)) && (mean(&a) - 2.0).abs() < 0.02);
        // Log-uniform: the logarithm is uniform, its mean halfway between ln 0.01 and ln 1.
        let logs: Vec<f64> = b.iter().map(|v| v.ln()).collect();
        assert!((mean(&logs) - 0.5 * 0.01f64.ln()).abs() < 0.03, "{}", mean(&logs));
        // Normal truncated at −1σ and +3σ: mean μ + σ(φ(−1) − φ(3))/(Φ(3) − Φ(−1)) = 0.15 + 0.00283.
        assert!(c.iter().all(|v| (0.14..=0.18).contains(v)));
        assert!((mean(&c) - 0.152_83).abs() < 0.000_3, "{}", mean(&c));
        assert_eq!(r.sample(7), r.sample(7), "a draw is a function of the seed");
        assert_ne!(r.sample(7), r.sample(8));
        assert_eq!(r.columns(), ["Randomize/a", "Randomize/b", "Randomize/c"]);
    }

    #[test]
    fn bad_distributions_are_refused_by_key() {
        let err = |text: &str| table(&format!("[randomize]\n{text}")).validate().unwrap_err().to_string();
        assert!(err(r#""x" = { dist = "uniform", low = 2.0, high = 1.0 }"#).contains("randomize.\"x\""));
        assert!(err(r#""x" = { dist = "log_uniform", low = 0.0, high = 1.0 }"#).contains("low > 0"));
        assert!(err(r#""x" = { dist = "normal", mean = 5.0, std = 1.0, low = 0.0, high = 1.0 }"#).contains("outside"));
        let unknown = toml::from_str::<BTreeMap<String, Randomization>>("[randomize]\nx = { dist = \"beta\" }");
        assert!(unknown.is_err());
    }
}
