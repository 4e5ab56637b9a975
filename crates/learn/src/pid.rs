//! The PID Lagrange multiplier λ of CPPO-PID (Stooke, Achiam & Abbeel, 2020).
//!
//! Once per episode the trainer feeds the episode's average cost per step `J_C` and the limit
//! `d`; the error is `g_k = J_C − d`. Two forms ([`PidForm`]):
//!
//! **Positional** (default) — Stooke et al.'s full update, as OmniSafe's `PIDLagrangian`
//! computes it:
//!
//! ```text
//! I  ← max(0, I + K_I·g)                         (I starts at λ_init)
//! P  ← α_p·P + (1 − α_p)·g                       (EMA of the error)
//! C  ← α_d·C + (1 − α_d)·J_C                     (EMA of the cost)
//! D  =  max(0, C − C_{k − d_delay})              (C_j = 0 before the first update)
//! λ  =  max(0, K_P·P + I + K_D·D)                (then capped at λ_max if set)
//! ```
//!
//! With `α_p = α_d = 0` and `d_delay = 1` this is the plain PID `K_P g + K_I Σg + K_D Δg`
//! (with the integral kept non-negative).
//!
//! **Incremental** — the update as printed in the paper:
//! `λ_{k+1} = [λ_k + K_P g_k + K_I Σ_{i≤k} g_i + K_D (g_k − g_{k−1})]_+`, with no derivative
//! term at the first update. It integrates the error twice, so the same gains act far more
//! strongly than in the positional form.
//!
//! The paper cites Stooke et al. and most likely ran OmniSafe's code, which is the positional
//! form although its docstring prints the incremental formula; hence the default.
//!
//! **Default gains for this problem** come from a measurement of the plant, not from tuning
//! the results: `safeswim pid-plant` (procedure in [`crate::pid_design`], numbers in
//! docs/decisions.md) trained CPPO-PID with λ held at 1.0 and 1.5 on ten seeds, fitted the
//! cost's answer (gain −0.33 N per unit λ, lag 82, dead time 12 episodes, with the actor's
//! learning rate decaying over the run and the interpolated half-cycle cost) and its noise, and
//! SIMC gave `K_P = 7.603`, `K_I = 0.0927`, `K_D = 11.231` for the filters `α_p = α_d = 0.8`, `d_delay = 5`. Every PID
//! method uses them.

use crate::error::{LearnError, Result};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Which PID update to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PidForm {
    /// Stooke et al. / OmniSafe (default).
    #[default]
    Positional,
    /// As printed in the paper.
    Incremental,
}

/// Gains and filters of the multiplier.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PidConfig {
    /// Update form. Default: `positional`.
    pub form: PidForm,
    /// Proportional gain `K_P`. Default: 7.603 (measured plant, see the module docs).
    pub kp: f64,
    /// Integral gain `K_I` per episode. Default: 0.0927.
    pub ki: f64,
    /// Derivative gain `K_D`. Default: 11.231.
    pub kd: f64,
    /// EMA factor `α_p` of the proportional error (positional form). Default: 0.8.
    pub alpha_p: f64,
    /// EMA factor `α_d` of the cost for the derivative (positional form). Default: 0.8.
    pub alpha_d: f64,
    /// Derivative delay `d_delay` in updates (positional form), ≥ 1. Default: 5.
    pub d_delay: usize,
    /// Initial λ (and initial integral in the positional form), ≥ 0. Default: 0.
    pub lambda_init: f64,
    /// Upper bound on λ, where the output saturates. Default: 9 — the actor's advantage
    /// `Ā^r − λĀ^c` is scaled away by Adam, so λ acts through the cost's share λ/(1 + λ) of its
    /// direction, and at 9 the reward keeps a tenth: beyond it a larger λ changes little.
    pub lambda_max: Option<f64>,
    /// Conditional integration: while λ sits at `lambda_max`, a positive error is not
    /// integrated, so the integral cannot wind up beyond what the output can use and λ leaves
    /// the bound as soon as the error turns. Default: `true`. (At the lower bound the integral's
    /// own projection to ≥ 0 applies, as in Stooke et al.; freezing it there too would let the
    /// noise ratchet it up, since only positive errors would then be integrated.)
    pub anti_windup: bool,
    /// Training margin δ ≥ 0 (same unit as the cost): the controller regulates the cost to
    /// `d − δ`, while the limit d is still what a run is judged against. Default: 0.
    pub margin: f64,
}

impl Default for PidConfig {
    fn default() -> Self {
        PidConfig {
            form: PidForm::Positional,
            kp: 7.603,
            ki: 0.0927,
            kd: 11.231,
            alpha_p: 0.8,
            alpha_d: 0.8,
            d_delay: 5,
            lambda_init: 0.0,
            lambda_max: Some(9.0),
            anti_windup: true,
            margin: 0.0,
        }
    }
}

impl PidConfig {
    /// OmniSafe's CPPOPID settings (K_P 0.1, K_I 0.01, K_D 0.01, α_p = α_d = 0.95,
    /// d_delay 10, λ_0 = 0.001), for comparisons with published runs.
    pub fn omnisafe() -> Self {
        PidConfig {
            form: PidForm::Positional,
            kp: 0.1,
            ki: 0.01,
            kd: 0.01,
            alpha_p: 0.95,
            alpha_d: 0.95,
            d_delay: 10,
            lambda_init: 0.001,
            lambda_max: None,
            anti_windup: false,
            margin: 0.0,
        }
    }

    /// Checks ranges; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, reason: &str| Err(LearnError::InvalidConfig { field, reason: reason.into() });
        for (field, v) in [("pid.kp", self.kp), ("pid.ki", self.ki), ("pid.kd", self.kd)] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, "gains must be finite and ≥ 0");
            }
        }
        for (field, v) in [("pid.alpha_p", self.alpha_p), ("pid.alpha_d", self.alpha_d)] {
            if !(0.0..1.0).contains(&v) {
                return bad(field, "EMA factors must lie in [0, 1)");
            }
        }
        if self.d_delay == 0 {
            return bad("pid.d_delay", "must be ≥ 1");
        }
        if !(self.lambda_init.is_finite() && self.lambda_init >= 0.0) {
            return bad("pid.lambda_init", "must be finite and ≥ 0");
        }
        if self.lambda_max.is_some_and(|m| m.is_nan() || m < self.lambda_init) {
            return bad("pid.lambda_max", "must be ≥ lambda_init");
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return bad("pid.margin", "must be finite and ≥ 0");
        }
        Ok(())
    }
}

/// What one update computed, for the log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidTerms {
    /// Error `g = J_C − d`.
    pub error: f64,
    /// Proportional term before its gain (EMA of `g`, or `g` itself in the incremental form).
    pub p: f64,
    /// Integral term (after its gain in the positional form; `Σg` in the incremental form).
    pub i: f64,
    /// Derivative term before its gain.
    pub d: f64,
    /// What each term adds to λ (positional: `K_P·P`, `I`, `K_D·D`; incremental: the
    /// increments `K_P·g`, `K_I·Σg`, `K_D·Δg`), for the log.
    pub contributions: [f64; 3],
    /// The new λ.
    pub lambda: f64,
}

/// The multiplier and its controller state; everything needed to resume exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PidLagrangian {
    /// Gains and form.
    pub config: PidConfig,
    /// Current λ.
    pub lambda: f64,
    /// Positional: integral `I`. Incremental: `Σ g`.
    pub integral: f64,
    /// Positional: EMA of the error.
    pub p_ema: f64,
    /// Positional: EMA of the cost.
    pub cost_ema: f64,
    /// Positional: the last `d_delay` values of the cost EMA (oldest first).
    pub cost_history: VecDeque<f64>,
    /// Incremental: the previous error.
    pub prev_error: Option<f64>,
    /// Updates applied.
    pub updates: u64,
}

impl PidLagrangian {
    /// A controller that has seen nothing: `λ = λ_init`.
    pub fn new(config: PidConfig) -> Self {
        let integral = match config.form {
            PidForm::Positional => config.lambda_init,
            PidForm::Incremental => 0.0,
        };
        PidLagrangian {
            config,
            lambda: config.lambda_init,
            integral,
            p_ema: 0.0,
            cost_ema: 0.0,
            cost_history: VecDeque::from([0.0]),
            prev_error: None,
            updates: 0,
        }
    }

    /// The current multiplier.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// One update from the episode's average cost per step `j_c` against the limit
    /// `cost_limit` (the controller aims at `cost_limit − margin`). A non-finite cost leaves the
    /// state unchanged and is an error.
    pub fn update(&mut self, j_c: f64, cost_limit: f64) -> Result<PidTerms> {
        if !j_c.is_finite() {
            return Err(LearnError::NonFinite { what: "episode cost", episode: self.updates });
        }
        let c = self.config;
        let g = j_c - (cost_limit - c.margin);
        // Conditional integration: no positive error is integrated while λ is held at its cap.
        let frozen = c.anti_windup && g > 0.0 && c.lambda_max.is_some_and(|m| self.lambda >= m);
        let terms = match c.form {
            PidForm::Positional => {
                if !frozen {
                    self.integral = (self.integral + c.ki * g).max(0.0);
                }
                self.p_ema = c.alpha_p * self.p_ema + (1.0 - c.alpha_p) * g;
                self.cost_ema = c.alpha_d * self.cost_ema + (1.0 - c.alpha_d) * j_c;
                let oldest = self.cost_history.front().copied().unwrap_or(0.0);
                let d = (self.cost_ema - oldest).max(0.0);
                self.lambda = (c.kp * self.p_ema + self.integral + c.kd * d).max(0.0);
                self.cost_history.push_back(self.cost_ema);
                while self.cost_history.len() > c.d_delay {
                    self.cost_history.pop_front();
                }
                let contributions = [c.kp * self.p_ema, self.integral, c.kd * d];
                PidTerms { error: g, p: self.p_ema, i: self.integral, d, contributions, lambda: 0.0 }
            }
            PidForm::Incremental => {
                if !frozen {
                    self.integral += g;
                }
                let d = g - self.prev_error.unwrap_or(g);
                self.prev_error = Some(g);
                let contributions = [c.kp * g, c.ki * self.integral, c.kd * d];
                self.lambda = (self.lambda + contributions[0] + contributions[1] + contributions[2]).max(0.0);
                PidTerms { error: g, p: g, i: self.integral, d, contributions, lambda: 0.0 }
            }
        };
        if let Some(max) = c.lambda_max {
            self.lambda = self.lambda.min(max);
        }
        self.updates += 1;
        Ok(PidTerms { lambda: self.lambda, ..terms })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plain(form: PidForm) -> PidConfig {
        PidConfig { form, kp: 1.0, ki: 0.5, kd: 2.0, alpha_p: 0.0, alpha_d: 0.0, d_delay: 1, ..PidConfig::default() }
    }

    #[test]
    fn positional_plain_pid_on_a_fixed_cost_sequence() {
        // d = 0.3; J_C = 0.5, 0.4, 0.2, 0.1 → g = 0.2, 0.1, −0.1, −0.2.
        let mut pid = PidLagrangian::new(plain(PidForm::Positional));
        let lambdas: Vec<f64> = [0.5, 0.4, 0.2, 0.1, 0.1].iter().map(|&j| pid.update(j, 0.3).unwrap().lambda).collect();
        // I: 0.1, 0.15, 0.10, ≈0, 0 (the last one clamped from −0.1);
        // D = max(0, ΔJ_C) with J_C,−1 = 0: 0.5, 0, 0, 0, 0.
        // λ = g + I + 2D: 0.2+0.1+1.0 = 1.3; 0.1+0.15 = 0.25; −0.1+0.10 → 0; −0.2 → 0; −0.2 → 0.
        let want = [1.3, 0.25, 0.0, 0.0, 0.0];
        for (k, (l, w)) in lambdas.iter().zip(want).enumerate() {
            assert!((l - w).abs() < 1e-12, "update {k}: {l} vs {w}");
        }
        assert_eq!(pid.integral, 0.0, "the integral is projected to ≥ 0");
    }

    #[test]
    fn incremental_form_as_printed_in_the_paper() {
        let mut pid = PidLagrangian::new(plain(PidForm::Incremental));
        let got: Vec<f64> = [0.5, 0.4, 0.2].iter().map(|&j| pid.update(j, 0.3).unwrap().lambda).collect();
        // k=0: 0 + 0.2 + 0.5·0.2 + 0 = 0.3
        // k=1: 0.3 + 0.1 + 0.5·0.3 + 2·(−0.1) = 0.35
        // k=2: 0.35 − 0.1 + 0.5·0.2 + 2·(−0.2) = −0.05 → projected to 0
        let want = [0.3, 0.35, 0.0];
        for (l, w) in got.iter().zip(want) {
            assert!((l - w).abs() < 1e-12, "{l} vs {w}");
        }
    }

    #[test]
    fn lambda_stays_non_negative_and_under_its_cap() {
        let mut pid = PidLagrangian::new(PidConfig { lambda_max: Some(0.7), ..PidConfig::default() });
        for k in 0..50 {
            let j = if k < 25 { 2.0 } else { 0.0 };
            let l = pid.update(j, 0.3).unwrap().lambda;
            assert!((0.0..=0.7).contains(&l), "λ = {l}");
        }
        assert!(pid.update(f64::NAN, 0.3).is_err());
    }

    #[test]
    fn conditional_integration_stops_the_windup_at_the_cap() {
        // Integral only (K_I 0.5), cap 0.7. Ten episodes of g = +1, then g = −0.5.
        let run = |anti_windup| {
            let cfg = PidConfig { kp: 0.0, kd: 0.0, lambda_max: Some(0.7), anti_windup, ..plain(PidForm::Positional) };
            let mut pid = PidLagrangian::new(cfg);
            let costs = std::iter::repeat_n(1.3, 10).chain(std::iter::repeat_n(-0.2, 20));
            costs.map(|j| pid.update(j, 0.3).unwrap().lambda).collect::<Vec<f64>>()
        };
        // With it: I = 0.5, 1.0 (λ reaches the cap), then frozen; after the turn I = 0.75
        // (λ still 0.7) and 0.5 (λ = 0.5): the cap is left on the second episode.
        let with = run(true);
        assert!((with[11] - 0.5).abs() < 1e-12, "{:?}", &with[9..13]);
        // Without: I = 5 after ten episodes and falls by 0.25 a step: λ stays at 0.7 until
        // I < 0.7, 18 episodes after the turn.
        let without = run(false);
        assert_eq!(without[10 + 16], 0.7);
        assert!(without[10 + 17] < 0.7, "{:?}", &without[24..]);
    }

    #[test]
    fn the_margin_moves_the_setpoint_not_the_limit() {
        let cfg = PidConfig { margin: 0.05, ..plain(PidForm::Positional) };
        let mut pid = PidLagrangian::new(cfg);
        let t = pid.update(0.28, 0.3).unwrap();
        assert!((t.error - 0.03).abs() < 1e-15, "g = J − (d − δ) = 0.28 − 0.25: {}", t.error);
        assert!(PidConfig { margin: -0.1, ..PidConfig::default() }.validate().is_err());
        // The contributions add up to λ.
        let t = pid.update(0.5, 0.3).unwrap();
        assert!((t.contributions.iter().sum::<f64>() - t.lambda).abs() < 1e-12);
    }
}
