//! Adam with state keyed by parameter path, so it can be checkpointed and resumed exactly.
//!
//! burn's `ModuleOptimizer` keys its state by `ParamId`, drawn at random whenever a network is
//! built; a network rebuilt from a checkpoint gets new ids. This optimiser instead keys the first
//! and second moments by the parameter's module path, stores them as plain `f32` tensors, and
//! applies the global-norm clip factor ([`crate::optim::clip`]) to the gradient before the
//! moments see it. The update is PyTorch's Adam (no weight decay, no AMSGrad):
//!
//! ```text
//! m ← β₁ m + (1−β₁) g        v ← β₂ v + (1−β₂) g²
//! θ ← θ − lr · (m / (1−β₁ᵗ)) / (sqrt(v / (1−β₂ᵗ)) + ε)
//! ```

use crate::nets::params::{read_f32, NamedTensor, PathStack};
use burn::module::{Module, ModuleMapper, Param};
use burn::optim::GradientsParams;
use burn::tensor::{Tensor, TensorData};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Adam hyperparameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdamConfig {
    /// First-moment decay β₁. Default: 0.9.
    pub beta1: f64,
    /// Second-moment decay β₂. Default: 0.999.
    pub beta2: f64,
    /// Denominator offset ε. Default: 1e-8 (PyTorch; OmniSafe and CleanRL use 1e-5 or 1e-8).
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig { beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

#[derive(Debug, Clone)]
struct Moments {
    m: Tensor<1>,
    v: Tensor<1>,
}

/// Adam state of one network: step count and per-parameter moments.
#[derive(Debug, Clone)]
pub struct Adam {
    config: AdamConfig,
    step: u64,
    moments: BTreeMap<String, Moments>,
}

impl Adam {
    /// Fresh state (no step taken).
    pub fn new(config: AdamConfig) -> Self {
        Adam { config, step: 0, moments: BTreeMap::new() }
    }

    /// The hyperparameters.
    pub fn config(&self) -> AdamConfig {
        self.config
    }

    /// Number of updates applied.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// One update of `module` with `grads` scaled by `grad_scale` (the clip factor) and step
    /// size `lr`. Parameters without a gradient are left unchanged.
    pub fn step<M: Module>(&mut self, module: M, grads: GradientsParams, grad_scale: f64, lr: f64) -> M {
        self.step += 1;
        let t = self.step as i32;
        let c = self.config;
        let mut mapper = AdamMapper {
            path: PathStack::default(),
            grads,
            moments: &mut self.moments,
            grad_scale,
            lr,
            beta1: c.beta1,
            beta2: c.beta2,
            eps: c.eps,
            bc1: 1.0 - c.beta1.powi(t),
            bc2: 1.0 - c.beta2.powi(t),
        };
        module.map(&mut mapper)
    }

    /// The state as named tensors (`m.<path>`, `v.<path>`) and the step count, for checkpoints.
    pub fn to_named(&self) -> crate::error::Result<(u64, BTreeMap<String, NamedTensor>)> {
        let mut out = BTreeMap::new();
        for (path, mo) in &self.moments {
            for (kind, t) in [("m", &mo.m), ("v", &mo.v)] {
                let data = read_f32(t.clone(), "Adam moments")?;
                out.insert(format!("{kind}.{path}"), NamedTensor { shape: vec![data.len()], data });
            }
        }
        Ok((self.step, out))
    }

    /// Rebuilds the state written by [`to_named`](Self::to_named). Every `m.` entry needs its
    /// `v.` twin of the same length.
    pub fn from_named(
        config: AdamConfig,
        step: u64,
        named: &BTreeMap<String, NamedTensor>,
        device: &burn::tensor::Device,
    ) -> Result<Self, String> {
        let mut moments = BTreeMap::new();
        for (key, m) in named {
            let Some(path) = key.strip_prefix("m.") else {
                if key.starts_with("v.") {
                    continue;
                }
                return Err(format!("unexpected optimiser tensor {key}"));
            };
            let v = named.get(&format!("v.{path}")).ok_or(format!("missing v.{path}"))?;
            if v.data.len() != m.data.len() {
                return Err(format!("moment lengths differ for {path}"));
            }
            let mk = |d: &NamedTensor| Tensor::<1>::from_data(TensorData::new(d.data.clone(), [d.data.len()]), device);
            moments.insert(path.to_string(), Moments { m: mk(m), v: mk(v) });
        }
        let n_v = named.keys().filter(|k| k.starts_with("v.")).count();
        if n_v != moments.len() {
            return Err("second moments without first moments".into());
        }
        Ok(Adam { config, step, moments })
    }
}

struct AdamMapper<'a> {
    path: PathStack,
    grads: GradientsParams,
    moments: &'a mut BTreeMap<String, Moments>,
    grad_scale: f64,
    lr: f64,
    beta1: f64,
    beta2: f64,
    eps: f64,
    bc1: f64,
    bc2: f64,
}

impl ModuleMapper for AdamMapper<'_> {
    fn enter_module(&mut self, name: &str, _: &str) {
        self.path.push(name);
    }
    fn exit_module(&mut self, _: &str, _: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let Some(grad) = self.grads.remove::<D>(param.id) else {
            return param;
        };
        let path = self.path.joined();
        let shape = grad.dims();
        let n: usize = shape.iter().product();
        let g = grad.inner().reshape([n]).mul_scalar(self.grad_scale);
        let (m, v) = match self.moments.remove(&path) {
            Some(mo) if mo.m.dims()[0] == n => (
                mo.m.mul_scalar(self.beta1) + g.clone().mul_scalar(1.0 - self.beta1),
                mo.v.mul_scalar(self.beta2) + g.powi_scalar(2).mul_scalar(1.0 - self.beta2),
            ),
            _ => (g.clone().mul_scalar(1.0 - self.beta1), g.powi_scalar(2).mul_scalar(1.0 - self.beta2)),
        };
        let denom = v.clone().div_scalar(self.bc2).sqrt().add_scalar(self.eps);
        let delta = m.clone().div_scalar(self.bc1).div(denom).mul_scalar(self.lr).reshape(shape);
        self.moments.insert(path, Moments { m, v });
        param.map(|t| {
            let (rg, ad) = (t.is_require_grad(), t.is_autodiff());
            let updated = t.inner() - delta;
            let updated = if ad { updated.autodiff() } else { updated };
            updated.set_require_grad(rg)
        })
    }
}
