//! Single-window policy inference: what runs at every control step.
//!
//! A [`PolicyRunner`] holds the policy, the normaliser and the per-layer key/value caches of
//! the running episode. Each call pushes one observation through every encoder layer at the
//! cost of one position per layer; the result equals the banded pass over the window of the
//! last `W` observations (fewer at the episode start, no padding), which is what training
//! computes (tests `tests/sequence_pass.rs`, `tests/native_update.rs`). The step runs on the
//! native passes ([`crate::native::step`]), about five times faster than burn's
//! ([`crate::nets::SequenceEncoder::step`]), which remains for a policy the native layout
//! does not fit.

use crate::agent::inference_device;
use crate::error::{LearnError, Result};
use crate::native::{NativeNet, StepState};
use crate::nets::params::read_f32;
use crate::nets::{PolicyNet, StepCache};
use crate::normalize::ObsNormalizer;
use burn::module::Module;
use burn::tensor::{Device, Tensor, TensorData};
use safeswim_core::{Observation, ACT_DIM, OBS_DIM};

/// Which implementation runs the steps, with its episode state.
#[derive(Debug)]
enum StepEngine {
    Native { net: Box<NativeNet>, state: Box<StepState> },
    Burn { policy: Box<PolicyNet>, cache: StepCache, bands: Vec<usize>, device: Device },
}

/// The policy, its normaliser and the inference state of the running episode.
#[derive(Debug)]
pub struct PolicyRunner {
    engine: StepEngine,
    action_std: [f64; ACT_DIM],
    normalizer: ObsNormalizer,
    std: [f64; OBS_DIM],
    row: Vec<f32>,
}

impl PolicyRunner {
    /// A runner for `policy` (copied to the inference device) whose encoder layers use the
    /// causal `bands` (see [`crate::net_config::NetworkConfig::bands`]).
    pub fn new(policy: &PolicyNet, normalizer: ObsNormalizer, bands: Vec<usize>) -> Result<Self> {
        let engine = match NativeNet::of_policy(policy, &bands) {
            Ok(net) => StepEngine::Native { net: Box::new(net), state: Box::default() },
            Err(reason) => {
                tracing::debug!("policy steps on burn: the native layout does not fit ({reason})");
                Self::burn_engine(policy, bands)
            }
        };
        Self::with_engine(policy, normalizer, engine)
    }

    /// A runner on burn's incremental pass, the reference the native step is tested against.
    pub fn new_burn(policy: &PolicyNet, normalizer: ObsNormalizer, bands: Vec<usize>) -> Result<Self> {
        Self::with_engine(policy, normalizer, Self::burn_engine(policy, bands))
    }

    fn burn_engine(policy: &PolicyNet, bands: Vec<usize>) -> StepEngine {
        let device = inference_device();
        StepEngine::Burn {
            policy: Box::new(policy.valid().to_device(&device)),
            cache: StepCache::default(),
            bands,
            device,
        }
    }

    fn with_engine(policy: &PolicyNet, normalizer: ObsNormalizer, engine: StepEngine) -> Result<Self> {
        let v = read_f32(policy.log_std.val(), "the policy's log-std")?;
        if v.len() != ACT_DIM {
            return Err(LearnError::Shape { what: "the policy's log-std", expected: ACT_DIM, got: v.len() });
        }
        let action_std = std::array::from_fn(|k| (v[k] as f64).exp());
        let std = normalizer.std();
        Ok(PolicyRunner { engine, action_std, normalizer, std, row: Vec::with_capacity(OBS_DIM) })
    }

    /// Forgets the episode's observations.
    pub fn reset(&mut self) {
        match &mut self.engine {
            StepEngine::Native { state, .. } => state.clear(),
            StepEngine::Burn { cache, .. } => cache.clear(),
        }
    }

    /// The normaliser in use.
    pub fn normalizer(&self) -> &ObsNormalizer {
        &self.normalizer
    }

    /// The policy's σ per action component.
    pub fn action_std(&self) -> [f64; ACT_DIM] {
        self.action_std
    }

    /// Feeds `obs` (the next observation of the episode) and returns the policy's mean action
    /// for the window ending at it (normalised units, not clipped). Non-finite outputs are an
    /// error.
    pub fn mean_action(&mut self, obs: &Observation) -> Result<[f64; ACT_DIM]> {
        self.row.clear();
        self.normalizer.normalize_into(&obs.to_array(), &self.std, &mut self.row);
        let mut mean = [f64::NAN; ACT_DIM];
        match &mut self.engine {
            StepEngine::Native { net, state } => {
                let out = net.step(&self.row, state);
                for (m, &o) in mean.iter_mut().zip(out) {
                    *m = f64::from(o);
                }
            }
            StepEngine::Burn { policy, cache, bands, device } => {
                let x = Tensor::<3>::from_data(TensorData::new(self.row.clone(), [1, 1, OBS_DIM]), &*device);
                let out = policy.mean_step(x, cache, bands);
                let v = read_f32(out, "the policy's mean action")?;
                for (m, &o) in mean.iter_mut().zip(&v) {
                    *m = f64::from(o);
                }
            }
        }
        if !mean.iter().all(|x| x.is_finite()) {
            return Err(LearnError::NonFinite { what: "policy mean action", episode: 0 });
        }
        Ok(mean)
    }
}
