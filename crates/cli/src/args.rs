//! Options several commands share, as clap groups to `#[command(flatten)]`: one spelling and one
//! help text for `--params`, `--seed` and `--out`.

use clap::Args;
use std::path::PathBuf;

/// `--params FILE`.
#[derive(Debug, Clone, Default, Args)]
pub struct ParamsArg {
    /// Simulator parameter file (TOML, e.g. the `calibrated.toml` of `safeswim calibrate`); the
    /// embedded default when omitted.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
}

/// `--seed N`.
#[derive(Debug, Clone, Copy, Default, Args)]
pub struct SeedArg {
    /// Seed of everything random in the command; the same seed and inputs give the same
    /// numbers, bit for bit.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// `--out DIR`.
#[derive(Debug, Clone, Default, Args)]
pub struct OutArg {
    /// Output directory; when omitted, a directory under `runs/` named after the command (the
    /// command's description says which).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}
