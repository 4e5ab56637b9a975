//! Global-norm gradient clipping.
//!
//! PPO implementations (CleanRL, OmniSafe, SB3) clip the *global* norm of all gradients of a
//! network, `‖g‖ = sqrt(Σ_params Σ g²)`, scaling every gradient by `min(1, c/‖g‖)` so the update
//! keeps its direction. burn's built-in `GradientClipping::Norm` clips each tensor separately,
//! which changes the direction; hence this module.

use crate::nets::collect_grads;
use burn::module::Module;
use burn::optim::GradientsParams;

/// `sqrt(Σ g²)` over every gradient of `module`'s parameters present in `grads`.
pub fn global_grad_norm<M: Module>(module: &M, grads: &GradientsParams) -> f64 {
    let sum: f64 = collect_grads(module, grads)
        .values()
        .map(|g| g.data.iter().map(|&x| f64::from(x) * f64::from(x)).sum::<f64>())
        .sum();
    sum.sqrt()
}

/// The factor `min(1, max_norm / norm)` that brings a gradient of global norm `norm` to at most
/// `max_norm`. `None` for `max_norm` disables clipping (factor 1). A zero norm gives 1.
pub fn clip_factor(norm: f64, max_norm: Option<f64>) -> f64 {
    match max_norm {
        Some(c) if norm > c && norm > 0.0 => c / norm,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_only_shrinks_and_only_above_the_limit() {
        assert_eq!(clip_factor(0.3, Some(0.5)), 1.0);
        assert_eq!(clip_factor(2.0, Some(0.5)), 0.25);
        assert_eq!(clip_factor(2.0, None), 1.0);
        assert_eq!(clip_factor(0.0, Some(0.5)), 1.0);
    }
}
