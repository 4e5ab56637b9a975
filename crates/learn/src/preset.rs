//! The eight methods of the paper as presets: each sets the four knobs of [`PpoConfig`] and
//! nothing else.
//!
//! | preset | cost handling | step clip | cycle loss | IL init |
//! |---|---|---|---|---|
//! | `ppo` | ignore | symmetric | off | yes |
//! | `ppo-penalty` | penalty `r − 0.5c` | symmetric | off | yes |
//! | `cppo-pid` | PID Lagrangian | symmetric | off | yes |
//! | `cppo-pid-h` | PID Lagrangian | fixed `[1−ε, 1+ε_hi]` | off | yes |
//! | `acppo-pid` | PID Lagrangian | conditional | on | yes |
//! | `acppo-pid-no-cycle` | PID Lagrangian | conditional | off | yes |
//! | `acppo-pid-no-asym` | PID Lagrangian | symmetric | on | yes |
//! | `acppo-pid-no-il` | PID Lagrangian | conditional | on | no |
//!
//! ```
//! use safeswim_learn::config::PpoConfig;
//! use safeswim_learn::preset::Preset;
//! let p: Preset = "cppo-pid-h".parse().unwrap();
//! let cfg = p.apply(PpoConfig::default());
//! assert_eq!(cfg.step_clip, safeswim_learn::config::StepClip::FixedHigh);
//! assert_eq!(cfg.clip_eps_hi, PpoConfig::default().clip_eps_hi);
//! ```

use crate::config::{CostHandling, PpoConfig, StepClip};
use std::fmt;
use std::str::FromStr;

/// A method of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Preset {
    /// PPO without cost.
    Ppo,
    /// PPO with the reward penalised by `0.5·c`.
    PpoPenalty,
    /// CPPO-PID.
    CppoPid,
    /// CPPO-PID with a fixed widened upper clip.
    CppoPidH,
    /// ACPPO-PID, the paper's method.
    AcppoPid,
    /// ACPPO-PID without the cycle loss.
    AcppoPidNoCycle,
    /// ACPPO-PID without the asymmetric clip.
    AcppoPidNoAsym,
    /// ACPPO-PID from scratch (no imitation).
    AcppoPidNoIl,
}

/// The four knobs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Knobs {
    /// Cost handling.
    pub cost_handling: CostHandling,
    /// Step clip.
    pub step_clip: StepClip,
    /// Cycle loss on.
    pub cycle_loss: bool,
    /// Start from imitation.
    pub il_init: bool,
}

impl Preset {
    /// All presets, in the paper's order.
    pub const ALL: [Preset; 8] = [
        Preset::Ppo,
        Preset::PpoPenalty,
        Preset::CppoPid,
        Preset::CppoPidH,
        Preset::AcppoPid,
        Preset::AcppoPidNoCycle,
        Preset::AcppoPidNoAsym,
        Preset::AcppoPidNoIl,
    ];

    /// The preset's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Ppo => "ppo",
            Preset::PpoPenalty => "ppo-penalty",
            Preset::CppoPid => "cppo-pid",
            Preset::CppoPidH => "cppo-pid-h",
            Preset::AcppoPid => "acppo-pid",
            Preset::AcppoPidNoCycle => "acppo-pid-no-cycle",
            Preset::AcppoPidNoAsym => "acppo-pid-no-asym",
            Preset::AcppoPidNoIl => "acppo-pid-no-il",
        }
    }

    /// The preset's knob settings.
    pub fn knobs(self) -> Knobs {
        use CostHandling::*;
        use StepClip::*;
        let k = |cost_handling, step_clip, cycle_loss, il_init| Knobs { cost_handling, step_clip, cycle_loss, il_init };
        match self {
            Preset::Ppo => k(Ignore, Symmetric, false, true),
            Preset::PpoPenalty => k(Penalty, Symmetric, false, true),
            Preset::CppoPid => k(Lagrangian, Symmetric, false, true),
            Preset::CppoPidH => k(Lagrangian, FixedHigh, false, true),
            Preset::AcppoPid => k(Lagrangian, Conditional, true, true),
            Preset::AcppoPidNoCycle => k(Lagrangian, Conditional, false, true),
            Preset::AcppoPidNoAsym => k(Lagrangian, Symmetric, true, true),
            Preset::AcppoPidNoIl => k(Lagrangian, Conditional, true, false),
        }
    }

    /// `cfg` with this preset's knobs; every other field is kept.
    pub fn apply(self, mut cfg: PpoConfig) -> PpoConfig {
        let k = self.knobs();
        cfg.cost_handling = k.cost_handling;
        cfg.step_clip = k.step_clip;
        cfg.cycle_loss = k.cycle_loss;
        cfg.il_init = k.il_init;
        cfg
    }
}

impl fmt::Display for Preset {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown preset name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown preset {0:?}; expected one of ppo, ppo-penalty, cppo-pid, cppo-pid-h, acppo-pid, acppo-pid-no-cycle, acppo-pid-no-asym, acppo-pid-no-il")]
pub struct UnknownPreset(pub String);

impl FromStr for Preset {
    type Err = UnknownPreset;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Preset::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| UnknownPreset(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_differ_only_in_their_knobs() {
        let base = PpoConfig { epochs: 3, cost_limit: 0.31, ..PpoConfig::default() };
        for p in Preset::ALL {
            let mut c = p.apply(base.clone());
            assert_eq!(p.name().parse::<Preset>().unwrap(), p);
            c.cost_handling = base.cost_handling;
            c.step_clip = base.step_clip;
            c.cycle_loss = base.cycle_loss;
            c.il_init = base.il_init;
            assert_eq!(c, base, "{p} changed more than its knobs");
        }
        assert!("acppo".parse::<Preset>().is_err());
    }

    #[test]
    fn ablations_each_remove_one_component_of_acppo_pid() {
        let full = Preset::AcppoPid.knobs();
        assert_eq!(Preset::AcppoPidNoCycle.knobs(), Knobs { cycle_loss: false, ..full });
        assert_eq!(Preset::AcppoPidNoAsym.knobs(), Knobs { step_clip: StepClip::Symmetric, ..full });
        assert_eq!(Preset::AcppoPidNoIl.knobs(), Knobs { il_init: false, ..full });
    }
}
