//! The methods the paper compares: its eight training presets and the brute-force gait.
//!
//! A [`Method`] carries the paper's name for it and its row of Table I, so the report, the
//! claims and the figures name and score a method from one place. On disk and in the report's
//! JSON a method is its preset name (`acppo-pid`, …) or `bf`.

use safeswim_learn::preset::Preset;
use std::fmt;
use std::str::FromStr;

/// A method of the comparison.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// A trained preset of the PPO family.
    Trained(Preset),
    /// The best gait of the brute-force search (BF), a sinusoid.
    Bf,
}

impl Method {
    /// Table I of the paper in its row order: (method, [reward mean, reward std, cost mean, cost
    /// std]). The run without imitation learning is not in it.
    pub const TABLE_ONE: [(Method, [f64; 4]); 8] = [
        (Method::Trained(Preset::CppoPid), [39.58, 3.93, 0.249, 0.021]),
        (Method::Trained(Preset::CppoPidH), [37.10, 10.84, 0.261, 0.023]),
        (Method::Trained(Preset::PpoPenalty), [43.46, 3.91, 0.314, 0.021]),
        (Method::Trained(Preset::Ppo), [48.58, 5.15, 0.391, 0.039]),
        (Method::Trained(Preset::AcppoPid), [45.19, 3.83, 0.235, 0.019]),
        (Method::Trained(Preset::AcppoPidNoCycle), [43.35, 5.92, 0.271, 0.027]),
        (Method::Trained(Preset::AcppoPidNoAsym), [38.66, 5.56, 0.212, 0.026]),
        (Method::Bf, [26.31, 1.02, 0.332, 0.008]),
    ];

    /// The name on disk: the preset's, or `bf`.
    pub fn name(self) -> &'static str {
        match self {
            Method::Trained(p) => p.name(),
            Method::Bf => "bf",
        }
    }

    /// The name the paper gives it.
    pub fn label(self) -> &'static str {
        match self {
            Method::Trained(Preset::Ppo) => "PPO (w/o cost)",
            Method::Trained(Preset::PpoPenalty) => "PPO-Penalty",
            Method::Trained(Preset::CppoPid) => "CPPO-PID",
            Method::Trained(Preset::CppoPidH) => "CPPO-PID-H",
            Method::Trained(Preset::AcppoPid) => "ACPPO-PID (ours)",
            Method::Trained(Preset::AcppoPidNoCycle) => "Ours w/o cycle loss",
            Method::Trained(Preset::AcppoPidNoAsym) => "Ours w/o asym clip",
            Method::Trained(Preset::AcppoPidNoIl) => "Ours w/o IL",
            Method::Bf => "BF",
        }
    }

    /// Its row of Table I (reward mean, std; cost mean, std), where the paper reports one.
    pub fn paper_row(self) -> Option<[f64; 4]> {
        Self::TABLE_ONE.iter().find(|(m, _)| *m == self).map(|(_, row)| *row)
    }

    /// Whether its gaits go onto the quadruped: the paper leaves out the run without IL, which
    /// found no feasible motion.
    pub fn transferred(self) -> bool {
        self != Method::Trained(Preset::AcppoPidNoIl)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A name that is neither a preset nor `bf`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown method {0:?}; expected a preset name or bf")]
pub struct UnknownMethod(pub String);

impl FromStr for Method {
    type Err = UnknownMethod;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "bf" => Ok(Method::Bf),
            _ => s.parse().map(Method::Trained).map_err(|_| UnknownMethod(s.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_every_preset_has_a_label() {
        for m in Preset::ALL.into_iter().map(Method::Trained).chain([Method::Bf]) {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
            assert!(!m.label().is_empty());
        }
        assert!("nope".parse::<Method>().is_err());
    }

    #[test]
    fn table_one_has_every_method_but_the_run_without_il() {
        let missing: Vec<Method> = Preset::ALL
            .into_iter()
            .map(Method::Trained)
            .chain([Method::Bf])
            .filter(|m| m.paper_row().is_none())
            .collect();
        assert_eq!(missing, [Method::Trained(Preset::AcppoPidNoIl)]);
        assert!(!Method::Trained(Preset::AcppoPidNoIl).transferred() && Method::Bf.transferred());
    }
}
