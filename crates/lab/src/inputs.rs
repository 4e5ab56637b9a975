//! Resolving what the user typed into the objects a run needs: parameter files and gaits.

use crate::error::{bail, Context, Result};
use safeswim_core::gait::SinusoidalGait;
use safeswim_core::toml_text;
use safeswim_sim::TowingTankParams;
use std::path::Path;

/// The simulator parameters: the embedded default, or the TOML file the user named.
pub fn load_params(path: Option<&Path>) -> Result<TowingTankParams> {
    match path {
        None => Ok(TowingTankParams::default()),
        Some(p) => TowingTankParams::load(p).map_err(crate::error::LabError::from),
    }
}

/// A gait file as `bf-search` writes it (`bf_gait.json`): the gait plus its metrics.
#[derive(serde::Deserialize)]
struct Wrapped {
    gait: SinusoidalGait,
}

/// Resolves `--gait`: a path to a JSON or TOML file (a bare gait, or an object with a `gait`
/// field such as `bf_gait.json`), or an inline gait: `amp_hip=…,amp_knee=…,…` or the values alone
/// (`A_H,A_K,f,phi[,offset_hip,offset_knee]`, see [`SinusoidalGait`]'s `FromStr`).
pub fn resolve_gait(arg: &str) -> Result<SinusoidalGait> {
    let path = Path::new(arg);
    let gait = if path.is_file() {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading gait file {arg}"))?;
        let is_toml = path.extension().is_some_and(|e| e == "toml");
        if is_toml {
            toml_text::parse::<SinusoidalGait>(&text, arg)
                .or_else(|_| toml_text::parse::<Wrapped>(&text, arg).map(|w| w.gait))
                .context("not a valid gait (TOML)")?
        } else {
            serde_json::from_str::<SinusoidalGait>(&text)
                .or_else(|_| serde_json::from_str::<Wrapped>(&text).map(|w| w.gait))
                .with_context(|| format!("gait file {arg} is not a valid gait (JSON)"))?
        }
    } else if arg.contains(',') {
        arg.parse::<SinusoidalGait>().with_context(|| format!("invalid --gait {arg:?}"))?
    } else {
        bail!(
            "--gait {arg:?} is neither an existing file nor a gait such as \
             amp_hip=0.8,amp_knee=0.5,freq_hz=0.5,phase=2.0,offset_hip=1.6,offset_knee=2.9 or 0.8,0.5,0.5,2.0"
        );
    };
    gait.validate().with_context(|| format!("invalid gait from {arg:?}"))?;
    Ok(gait)
}
