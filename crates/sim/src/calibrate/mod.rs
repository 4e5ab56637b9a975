//! Calibrating the towing-tank simulator against recorded episodes (system identification).
//!
//! The logged joint *commands* are replayed through the simulator ([`replay()`]), and the chosen
//! parameters ([`knob`]) are fitted so that the simulated joint angles and filtered force and
//! moment match the logged ones. Each channel's residual is divided by that channel's spread in
//! the training logs, so radians and newtons weigh alike; a constant sensor-frame bias of the
//! force/torque sensor (`fx`, `fz`, `my`) is a nuisance parameter, solved in closed form at every
//! evaluation.
//!
//! The fit is staged, as system identification does it:
//! 1. **linear least squares** for the parameters the forces are linear in once the motion is
//!    given (force and added-mass coefficients) and the bias, from a finite-difference
//!    Jacobian of the full simulator — exact but for the servos feeling the load, so two
//!    Gauss–Newton passes;
//! 2. **CMA-ES** (the `cmaes` crate) over every fitted parameter, scaled to its bounds, from the
//!    first stage's point; each evaluation replays the training episodes in parallel (rayon) and
//!    sums them in a fixed order, so the fit is the same bit for bit on any number of threads;
//! 3. **Gauss–Newton polish** from the best point, whose last Jacobian gives the uncertainty:
//!    the Gauss–Newton covariance `s²(JᵀJ)⁻¹` (white-residual assumption, a lower bound), and a
//!    bootstrap over training episodes (one linearised Gauss–Newton step per resample), whose
//!    95 % interval decides whether each parameter is identified.
//!
//! Every `holdout_every`-th episode is held out; the report gives each channel's RMSE and R² on
//! the training and held-out episodes, before and after calibration. A fit whose held-out R²
//! does not show the model explaining the logs, or whose parameters' effects are not independent,
//! says so ([`Calibration::identifiable`]) instead of presenting numbers; a single parameter the
//! data pin down poorly is flagged ([`Calibration::warnings`]).

pub mod knob;
pub mod log;
pub mod replay;

use knob::Knob;
use log::{Episode, FIRST_FORCE, N_CHANNELS};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use replay::{replay, Replay};
use safeswim_core::stats::quantile_sorted;
use serde::Serialize;

use crate::params::TowingTankParams;

/// Why a calibration was refused or failed. Nothing is fitted or written after any of these.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationError {
    /// An episode log could not be used.
    #[error("episode log {file}: {reason}")]
    Log {
        /// The file.
        file: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The logs as a set cannot be fitted (rates, lengths, count).
    #[error("{0}")]
    Input(String),
    /// A `--fit` key that cannot be fitted.
    #[error("cannot fit `{key}`: {reason}")]
    UnknownKey {
        /// The key.
        key: String,
        /// Why.
        reason: String,
    },
    /// Parameters that do not form a valid parameter set.
    #[error("invalid parameters: {0}")]
    Params(String),
    /// The simulator failed while replaying an episode.
    #[error("replaying {episode}: {reason}")]
    Simulation {
        /// The episode.
        episode: String,
        /// The simulator's error.
        reason: String,
    },
}

/// The settings of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationConfig {
    /// Knobs to fit ([`knob::default_keys`] when empty).
    pub keys: Vec<String>,
    /// Hold out every k-th episode (in the order given) for validation; 0 holds out none.
    pub holdout_every: usize,
    /// Start of each episode left out of the residuals while the replay settles (s).
    pub warmup_s: f64,
    /// Least usable log after the warm-up an episode must have (s): about two gait cycles.
    pub min_fit_s: f64,
    /// Evaluations (replays of the training set) CMA-ES may spend.
    pub max_evaluations: usize,
    /// Bootstrap resamples of the training episodes.
    pub bootstrap: usize,
    /// Seed of CMA-ES and of the bootstrap.
    pub seed: u64,
}

impl CalibrationConfig {
    /// The warm-up in control steps at `rate_hz`.
    fn warmup_steps(&self, rate_hz: f64) -> usize {
        (self.warmup_s * rate_hz).round() as usize
    }
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        Self {
            keys: Vec::new(),
            holdout_every: 5,
            warmup_s: 1.0,
            min_fit_s: 4.0,
            max_evaluations: 1000,
            bootstrap: 200,
            seed: 0,
        }
    }
}

/// The stages a calibration reports progress for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Stage 1, linear least squares.
    LeastSquares,
    /// Stage 2, CMA-ES.
    Cmaes,
    /// Stage 3, Gauss–Newton polish and uncertainty.
    Polish,
}

/// One fitted parameter of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedKnob {
    /// Knob name.
    pub key: String,
    /// What it is.
    pub meaning: String,
    /// Bounds.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
    /// Value in the base parameters.
    pub base: f64,
    /// Fitted value.
    pub value: f64,
    /// Gauss–Newton standard error (assumes white residuals; a lower bound).
    pub se_gauss_newton: f64,
    /// Bootstrap 95 % interval over training episodes.
    pub ci95: [f64; 2],
    /// Whether the value sits at a bound (within 1 % of the range).
    pub at_bound: bool,
    /// Whether the data pin it down: interval narrower than a quarter of the range, not at a bound.
    pub identified: bool,
}

/// The fitted sensor bias on one channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedBias {
    /// Channel (`fx`, `fz`, `my`), sensor frame.
    pub channel: String,
    /// Value (N or N·m).
    pub value: f64,
    /// Gauss–Newton standard error.
    pub se_gauss_newton: f64,
    /// Bootstrap 95 % interval.
    pub ci95: [f64; 2],
}

/// Goodness of fit of one channel on one episode set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct ChannelScore {
    /// Root-mean-square residual (channel unit).
    pub rmse: f64,
    /// Fraction of the channel's variance the model explains, `1 − SSE/SST`.
    pub r2: f64,
}

/// How well one channel fits, before and after calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelFit {
    /// Channel name.
    pub channel: String,
    /// Its spread in the training logs, which divides its residuals.
    pub scale: f64,
    /// Base parameters, training episodes.
    pub train_base: ChannelScore,
    /// Calibrated, training episodes.
    pub train: ChannelScore,
    /// Base parameters, held-out episodes (training ones when none is held out).
    pub validation_base: ChannelScore,
    /// Calibrated, held-out episodes.
    pub validation: ChannelScore,
}

/// One episode used.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EpisodeUse {
    /// File name.
    pub name: String,
    /// Steps.
    pub steps: usize,
    /// Rows skipped for a missing or non-finite measurement.
    pub skipped_rows: usize,
    /// Rows whose command was missing (the previous one held).
    pub held_commands: usize,
}

/// Objective (mean squared scaled residual) after each stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StageCosts {
    /// Base parameters.
    pub base: f64,
    /// After linear least squares.
    pub least_squares: f64,
    /// After CMA-ES.
    pub cmaes: f64,
    /// After the Gauss–Newton polish (final).
    pub polish: f64,
}

/// Measured and simulated traces of one episode, for plots.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Episode name.
    pub episode: String,
    /// Time at the end of each step (s).
    pub time: Vec<f64>,
    /// Measured channels (`None` where skipped).
    pub measured: Vec<Option<[f64; N_CHANNELS]>>,
    /// Simulated with the base parameters (and their fitted bias).
    pub base: Vec<[f64; N_CHANNELS]>,
    /// Simulated with the calibrated parameters.
    pub calibrated: Vec<[f64; N_CHANNELS]>,
}

/// The outcome of a calibration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    /// Fitted parameters.
    pub knobs: Vec<FittedKnob>,
    /// Fitted sensor bias (not part of the parameter file: the simulator draws its bias at reset).
    pub bias: Vec<FittedBias>,
    /// Per-channel fit.
    pub channels: Vec<ChannelFit>,
    /// Objective per stage.
    pub cost: StageCosts,
    /// Replays of the training set spent.
    pub evaluations: usize,
    /// Training episodes.
    pub train: Vec<EpisodeUse>,
    /// Held-out episodes.
    pub validation: Vec<EpisodeUse>,
    /// Whether the fit means anything: the calibrated model explains the held-out logs and the
    /// fitted parameters' effects on them are independent. When false, the numbers are not a
    /// calibration.
    pub identifiable: bool,
    /// Why not, when it is not.
    pub problems: Vec<String>,
    /// Parameters the data pin down poorly (wide interval, or at a bound): their values are the
    /// fit's best estimate given the others, not measurements.
    pub warnings: Vec<String>,
    /// The calibrated parameter set.
    #[serde(skip)]
    pub params: TowingTankParams,
    /// Traces of the first held-out episode (or the first training one).
    #[serde(skip)]
    pub trace: Trace,
}

/// A calibration whose held-out R² (mean over channels) is below this explains too little of the
/// logs for its numbers to mean anything.
pub const MIN_EXPLAINED: f64 = 0.5;

/// Per-episode sums from which the cost with the bias solved out follows.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    /// Σ r² over the angle channels.
    angles: f64,
    /// Σ MᵀM, Σ Mᵀd, Σ dᵀd over the force channels (d: scaled residual without bias).
    mm: [[f64; 3]; 3],
    md: [f64; 3],
    dd: f64,
    /// Residual entries.
    n: usize,
}

impl Sums {
    fn add(&mut self, o: &Sums) {
        self.angles += o.angles;
        for i in 0..3 {
            for j in 0..3 {
                self.mm[i][j] += o.mm[i][j];
            }
            self.md[i] += o.md[i];
        }
        self.dd += o.dd;
        self.n += o.n;
    }

    /// The bias minimising the cost, and the cost (mean squared scaled residual) with it.
    fn solve(&self) -> ([f64; 3], f64) {
        let mm = Matrix3::from_fn(|i, j| self.mm[i][j]);
        let md = Vector3::from(self.md);
        let b = mm.try_inverse().map(|inv| -(inv * md)).unwrap_or_else(Vector3::zeros);
        let sse = self.angles + self.dd + 2.0 * b.dot(&md) + (b.transpose() * mm * b)[0];
        ([b[0], b[1], b[2]], sse.max(0.0) / self.n.max(1) as f64)
    }
}

/// Rows of the bias map `M` (carriage-frame reading per unit sensor-frame bias) at one step.
fn bias_rows((s, c): (f64, f64)) -> [[f64; 3]; 3] {
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// The simulated channels of one step as the sensor with `bias` would read them.
fn with_bias(sim: &[f64; N_CHANNELS], rot: (f64, f64), bias: [f64; 3]) -> [f64; N_CHANNELS] {
    let rows = bias_rows(rot);
    let mut out = *sim;
    for (k, row) in rows.iter().enumerate() {
        out[FIRST_FORCE + k] += row[0] * bias[0] + row[1] * bias[1] + row[2] * bias[2];
    }
    out
}

/// The residuals at a point and their Jacobian, per episode.
struct Linearised {
    jac: Vec<DMatrix<f64>>,
    res: Vec<Vec<f64>>,
    /// Replays of the training set it took.
    evals: usize,
}

struct Problem<'a> {
    base: &'a TowingTankParams,
    knobs: &'a [Knob],
    scale: [f64; N_CHANNELS],
    warmup: usize,
}

impl Problem<'_> {
    fn params(&self, u: &[f64]) -> Result<TowingTankParams, CalibrationError> {
        let values: Vec<f64> = self.knobs.iter().zip(u).map(|(k, &u)| k.at(u)).collect();
        knob::apply(self.base, self.knobs, &values)
    }

    /// The scaled residual entries of one replayed step against its measurement, with `bias`.
    fn step_residual(
        &self,
        sim: &[f64; N_CHANNELS],
        m: &[f64; N_CHANNELS],
        rot: (f64, f64),
        bias: [f64; 3],
    ) -> [f64; N_CHANNELS] {
        let read = with_bias(sim, rot, bias);
        std::array::from_fn(|c| (read[c] - m[c]) / self.scale[c])
    }

    fn episode_sums(&self, rep: &Replay, ep: &Episode) -> Sums {
        let mut s = Sums::default();
        for t in self.warmup..ep.len() {
            let Some(m) = &ep.measured[t] else { continue };
            let sim = &rep.channels[t];
            for c in 0..FIRST_FORCE {
                s.angles += ((sim[c] - m[c]) / self.scale[c]).powi(2);
            }
            let rows = bias_rows(rep.rotation[t]);
            for (k, row) in rows.iter().enumerate() {
                let c = FIRST_FORCE + k;
                let w = 1.0 / self.scale[c];
                let d = (sim[c] - m[c]) * w;
                for i in 0..3 {
                    for j in 0..3 {
                        s.mm[i][j] += row[i] * row[j] * w * w;
                    }
                    s.md[i] += row[i] * w * d;
                }
                s.dd += d * d;
            }
            s.n += N_CHANNELS;
        }
        s
    }

    /// Replays every episode (in parallel) with `params`.
    fn replays(&self, params: &TowingTankParams, eps: &[&Episode]) -> Result<Vec<Replay>, CalibrationError> {
        eps.par_iter().map(|e| replay(params, e)).collect()
    }

    /// The cost with the bias solved out, and the bias, at `u`.
    fn cost(&self, u: &[f64], eps: &[&Episode]) -> Result<(f64, [f64; 3]), CalibrationError> {
        let p = self.params(u)?;
        let reps = self.replays(&p, eps)?;
        let mut total = Sums::default();
        for (rep, ep) in reps.iter().zip(eps) {
            total.add(&self.episode_sums(rep, ep));
        }
        let (b, j) = total.solve();
        Ok((j, b))
    }

    /// Scaled residual vectors, one per episode, at `params` with `bias`.
    fn residuals(&self, reps: &[Replay], eps: &[&Episode], bias: [f64; 3]) -> Vec<Vec<f64>> {
        reps.iter()
            .zip(eps)
            .map(|(rep, ep)| {
                let mut r = Vec::new();
                for t in self.warmup..ep.len() {
                    if let Some(m) = &ep.measured[t] {
                        r.extend(self.step_residual(&rep.channels[t], m, rep.rotation[t], bias));
                    }
                }
                r
            })
            .collect()
    }

    /// The bias columns of the Jacobian (exact: the bias enters linearly), per episode.
    fn bias_jacobian(&self, reps: &[Replay], eps: &[&Episode]) -> Vec<Vec<[f64; 3]>> {
        reps.iter()
            .zip(eps)
            .map(|(rep, ep)| {
                let mut rows = Vec::new();
                for t in self.warmup..ep.len() {
                    if ep.measured[t].is_some() {
                        let m = bias_rows(rep.rotation[t]);
                        rows.extend([[0.0; 3], [0.0; 3]]);
                        for (k, row) in m.iter().enumerate() {
                            let w = 1.0 / self.scale[FIRST_FORCE + k];
                            rows.push([row[0] * w, row[1] * w, row[2] * w]);
                        }
                    }
                }
                rows
            })
            .collect()
    }

    /// Per-episode Jacobians of the scaled residuals with respect to the knobs in `which` (in
    /// range units) and the bias, by finite differences of step `h` (central when `central`).
    /// Returns the Jacobians, the residuals at `u`, and the evaluations spent.
    fn jacobian(
        &self,
        u: &[f64],
        bias: [f64; 3],
        which: &[usize],
        eps: &[&Episode],
        central: bool,
    ) -> Result<Linearised, CalibrationError> {
        let h = 0.005;
        let reps0 = self.replays(&self.params(u)?, eps)?;
        let r0 = self.residuals(&reps0, eps, bias);
        let bias_cols = self.bias_jacobian(&reps0, eps);
        let cols = which.len() + 3;
        let mut jac: Vec<DMatrix<f64>> = r0.iter().map(|r| DMatrix::zeros(r.len(), cols)).collect();
        let mut evals = 1;
        for (col, &k) in which.iter().enumerate() {
            let residual_at = |x: f64| -> Result<Vec<Vec<f64>>, CalibrationError> {
                let mut v = u.to_vec();
                v[k] = x;
                Ok(self.residuals(&self.replays(&self.params(&v)?, eps)?, eps, bias))
            };
            let (lo, hi) = if central {
                ((u[k] - h).max(0.0), (u[k] + h).min(1.0))
            } else if u[k] + h <= 1.0 {
                (u[k], u[k] + h)
            } else {
                (u[k] - h, u[k])
            };
            let r_hi = if hi == u[k] {
                r0.clone()
            } else {
                evals += 1;
                residual_at(hi)?
            };
            let r_lo = if lo == u[k] {
                r0.clone()
            } else {
                evals += 1;
                residual_at(lo)?
            };
            for (e, j) in jac.iter_mut().enumerate() {
                for i in 0..r0[e].len() {
                    j[(i, col)] = (r_hi[e][i] - r_lo[e][i]) / (hi - lo);
                }
            }
        }
        for (e, j) in jac.iter_mut().enumerate() {
            for (i, row) in bias_cols[e].iter().enumerate() {
                for b in 0..3 {
                    j[(i, which.len() + b)] = row[b];
                }
            }
        }
        Ok(Linearised { jac, res: r0, evals })
    }
}

/// Stacks per-episode blocks into `JᵀJ` and `Jᵀr`.
fn normal_equations(
    jac: &[DMatrix<f64>],
    res: &[Vec<f64>],
    pick: impl Iterator<Item = usize>,
) -> (DMatrix<f64>, DVector<f64>) {
    let cols = jac[0].ncols();
    let (mut h, mut g) = (DMatrix::zeros(cols, cols), DVector::zeros(cols));
    for e in pick {
        let r = DVector::from_column_slice(&res[e]);
        h += jac[e].tr_mul(&jac[e]);
        g += jac[e].tr_mul(&r);
    }
    (h, g)
}

/// The Gauss–Newton step `−(JᵀJ + μ·diag)⁻¹ Jᵀr` (None if singular).
fn gauss_newton_step(h: &DMatrix<f64>, g: &DVector<f64>, damping: f64) -> Option<DVector<f64>> {
    let mut a = h.clone();
    for i in 0..a.nrows() {
        a[(i, i)] += damping * h[(i, i)].max(1e-12);
    }
    a.cholesky().map(|c| -c.solve(g))
}

/// Checks the episode set and splits it into training and held-out episodes.
fn split<'a>(
    episodes: &'a [Episode],
    base: &TowingTankParams,
    cfg: &CalibrationConfig,
) -> Result<(Vec<&'a Episode>, Vec<&'a Episode>), CalibrationError> {
    if episodes.is_empty() {
        return Err(CalibrationError::Input("no episodes to fit".into()));
    }
    let rate = base.timing.control_rate_hz as f64;
    let first = &episodes[0];
    if let Some(other) = episodes.iter().find(|e| (e.rate_hz - first.rate_hz).abs() > 0.02 * first.rate_hz) {
        return Err(CalibrationError::Input(format!(
            "mixed control rates: {} is at {:.2} Hz, {} at {:.2} Hz; calibrate logs of one rate together",
            first.name, first.rate_hz, other.name, other.rate_hz
        )));
    }
    if (first.rate_hz - rate).abs() > 0.02 * rate {
        return Err(CalibrationError::Input(format!(
            "the logs are at {:.2} Hz but the parameter file's control rate is {rate} Hz (timing.control_rate_hz)",
            first.rate_hz
        )));
    }
    let warmup = cfg.warmup_steps(rate);
    let need = (cfg.min_fit_s * rate).ceil() as usize;
    for e in episodes {
        let have = e.valid_after(warmup);
        if have < need {
            return Err(CalibrationError::Input(format!(
                "episode {} is too short to identify anything: {have} usable rows after the {} s warm-up \
                 ({} skipped for missing or non-finite values), at least {need} ({} s) needed",
                e.name, cfg.warmup_s, e.skipped_rows, cfg.min_fit_s
            )));
        }
    }
    let held = |i: usize| cfg.holdout_every > 0 && (i + 1).is_multiple_of(cfg.holdout_every);
    let train: Vec<&Episode> = episodes.iter().enumerate().filter(|(i, _)| !held(*i)).map(|(_, e)| e).collect();
    let validation: Vec<&Episode> = episodes.iter().enumerate().filter(|(i, _)| held(*i)).map(|(_, e)| e).collect();
    if cfg.holdout_every > 0 && validation.is_empty() {
        return Err(CalibrationError::Input(format!(
            "{} episode(s) leave none to hold out at every {}th; give more logs or --holdout 0",
            episodes.len(),
            cfg.holdout_every
        )));
    }
    if train.is_empty() {
        return Err(CalibrationError::Input("every episode is held out; nothing is left to fit".into()));
    }
    Ok((train, validation))
}

/// Per-channel scores of `params` (with `bias`) on `eps`.
fn scores(
    problem: &Problem,
    params: &TowingTankParams,
    eps: &[&Episode],
    bias: [f64; 3],
) -> Result<[ChannelScore; N_CHANNELS], CalibrationError> {
    let reps = problem.replays(params, eps)?;
    let (mut sse, mut sum, mut sum2, mut n) = ([0.0; N_CHANNELS], [0.0; N_CHANNELS], [0.0; N_CHANNELS], 0usize);
    for (rep, ep) in reps.iter().zip(eps) {
        for t in problem.warmup..ep.len() {
            let Some(m) = &ep.measured[t] else { continue };
            let r = problem.step_residual(&rep.channels[t], m, rep.rotation[t], bias);
            for c in 0..N_CHANNELS {
                let raw = r[c] * problem.scale[c];
                sse[c] += raw * raw;
                sum[c] += m[c];
                sum2[c] += m[c] * m[c];
            }
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    Ok(std::array::from_fn(|c| {
        let sst = (sum2[c] - sum[c] * sum[c] / n).max(1e-300);
        ChannelScore { rmse: (sse[c] / n).sqrt(), r2: 1.0 - sse[c] / sst }
    }))
}

/// Fits `cfg.keys` of `base` to `episodes`. `progress(stage, done, total)` is called as the fit
/// goes (evaluations of the training set).
pub fn calibrate(
    base: &TowingTankParams,
    episodes: &[Episode],
    cfg: &CalibrationConfig,
    progress: &(dyn Fn(Stage, usize, usize) + Sync),
) -> Result<Calibration, CalibrationError> {
    let knobs = resolve_knobs(base, cfg)?;
    let (train, validation) = split(episodes, base, cfg)?;
    let rate = base.timing.control_rate_hz as f64;
    let warmup = cfg.warmup_steps(rate);
    let scale = channel_scales(&train, warmup);
    let problem = Problem { base, knobs: &knobs, scale, warmup };
    let mut fit = Fit::start(&problem, &train, progress)?;

    // Stage 1: least squares on the linear knobs and the bias.
    let cost_ls = fit.least_squares()?;

    // Stage 2: CMA-ES over all knobs, in range units, from the least-squares point.
    let cost_cmaes = fit.cmaes(cfg, cost_ls)?;

    // Stage 3: damped Gauss–Newton polish over every knob and the bias.
    let cost = fit.polish(cost_cmaes)?;

    // Uncertainty at the final point: central differences, then the bootstrap.
    let spread = fit.uncertainty(cfg)?;
    let mut problems = Vec::new();
    if spread.covariance.is_none() {
        problems.push("the parameters' effects on the logs are not independent (singular Gauss–Newton Hessian)".into());
    }
    let Fit { u, bias, base_cost, base_bias, evaluations, .. } = fit;
    let values: Vec<f64> = knobs.iter().zip(&u).map(|(k, &x)| k.at(x)).collect();
    let fitted = fitted_knobs(&knobs, &u, &values, &spread);
    let warnings = knob_warnings(&fitted);
    let fitted_bias = fitted_biases(bias, knobs.len(), &spread);

    let calibrated = knob::apply(base, &knobs, &values)?;
    let channels = channel_fits(&problem, &calibrated, &train, &validation, base_bias, bias)?;
    if let Some(why) = unexplained(&channels) {
        problems.insert(0, why);
    }
    let check = if validation.is_empty() { &train } else { &validation };
    let trace = episode_trace(base, &calibrated, check[0], rate, base_bias, bias)?;
    Ok(Calibration {
        knobs: fitted,
        bias: fitted_bias,
        channels,
        cost: StageCosts { base: base_cost, least_squares: cost_ls, cmaes: cost_cmaes, polish: cost },
        evaluations,
        train: episode_uses(&train),
        validation: episode_uses(&validation),
        identifiable: problems.is_empty(),
        problems,
        warnings,
        params: calibrated,
        trace,
    })
}

/// The knobs `cfg.keys` names (the defaults when none), each at most once.
fn resolve_knobs(base: &TowingTankParams, cfg: &CalibrationConfig) -> Result<Vec<Knob>, CalibrationError> {
    let keys = if cfg.keys.is_empty() { knob::default_keys(base) } else { cfg.keys.clone() };
    let mut knobs: Vec<Knob> = Vec::new();
    for k in &keys {
        if knobs.iter().any(|o| &o.key == k) {
            return Err(CalibrationError::UnknownKey { key: k.clone(), reason: "named twice".into() });
        }
        knobs.push(Knob::resolve(k, base)?);
    }
    Ok(knobs)
}

/// Each channel's spread over the training logs after the warm-up, which scales its residuals.
fn channel_scales(train: &[&Episode], warmup: usize) -> [f64; N_CHANNELS] {
    let mut scale = [0.0; N_CHANNELS];
    let (mut s, mut s2, mut n) = ([0.0; N_CHANNELS], [0.0; N_CHANNELS], 0.0);
    for e in train {
        for m in e.measured.iter().skip(warmup).flatten() {
            for c in 0..N_CHANNELS {
                s[c] += m[c];
                s2[c] += m[c] * m[c];
            }
            n += 1.0;
        }
    }
    // Floors: a channel that never moves still needs a finite weight.
    let floor = [1e-3, 1e-3, 1e-3, 1e-3, 1e-5];
    for c in 0..N_CHANNELS {
        scale[c] = ((s2[c] - s[c] * s[c] / n) / n).max(0.0).sqrt().max(floor[c]);
    }
    scale
}

/// Gauss–Newton passes of the polish (the uncertainty's Jacobian is one more progress step).
const POLISH_PASSES: usize = 3;

/// The staged fit on the training episodes: the point reached, its bias and the replays spent.
struct Fit<'a> {
    problem: &'a Problem<'a>,
    train: &'a [&'a Episode],
    progress: &'a (dyn Fn(Stage, usize, usize) + Sync),
    /// Knob positions in range units.
    u: Vec<f64>,
    bias: [f64; 3],
    /// The cost and bias of the base parameters.
    base_cost: f64,
    base_bias: [f64; 3],
    /// Replays of the training set spent.
    evaluations: usize,
}

/// The spread of the fitted knobs and bias: Gauss–Newton covariance and bootstrap draws.
struct Uncertainty {
    /// `s²(JᵀJ)⁻¹` over knobs (range units) then bias; `None` when `JᵀJ` is singular.
    covariance: Option<DMatrix<f64>>,
    /// Sorted bootstrap draws of each knob (range units), then of each bias channel.
    draws: Vec<Vec<f64>>,
}

impl Uncertainty {
    /// Gauss–Newton standard error of entry `i` (infinite without a covariance).
    fn se(&self, i: usize) -> f64 {
        self.covariance.as_ref().map_or(f64::INFINITY, |c| c[(i, i)].max(0.0).sqrt())
    }

    /// Bootstrap 95 % interval of entry `i` (NaN without draws).
    fn ci(&self, i: usize) -> [f64; 2] {
        match self.draws[i].as_slice() {
            [] => [f64::NAN; 2],
            d => [quantile_sorted(d, 0.025), quantile_sorted(d, 0.975)],
        }
    }
}

impl<'a> Fit<'a> {
    /// Starts at the base parameters (clamped into range), with their cost and bias.
    fn start(
        problem: &'a Problem<'a>,
        train: &'a [&'a Episode],
        progress: &'a (dyn Fn(Stage, usize, usize) + Sync),
    ) -> Result<Self, CalibrationError> {
        let u: Vec<f64> = problem.knobs.iter().map(|k| k.position(k.base).clamp(0.0, 1.0)).collect();
        let (base_cost, base_bias) = problem.cost(&u, train)?;
        Ok(Fit { problem, train, progress, u, bias: base_bias, base_cost, base_bias, evaluations: 1 })
    }

    /// Stage 1: two Gauss–Newton passes on the linear knobs and the bias, each kept if it helps; returns the cost.
    fn least_squares(&mut self) -> Result<f64, CalibrationError> {
        let (problem, train, progress) = (self.problem, self.train, self.progress);
        let linear: Vec<usize> = (0..problem.knobs.len()).filter(|&i| problem.knobs[i].linear).collect();
        let mut cost_ls = self.base_cost;
        if !linear.is_empty() {
            for pass in 0..2 {
                progress(Stage::LeastSquares, pass, 2);
                let Linearised { jac, res, evals: n } = problem.jacobian(&self.u, self.bias, &linear, train, false)?;
                self.evaluations += n;
                let (h, g) = normal_equations(&jac, &res, 0..train.len());
                let Some(step) = gauss_newton_step(&h, &g, 1e-9) else { break };
                let mut trial = self.u.clone();
                for (col, &k) in linear.iter().enumerate() {
                    trial[k] = (self.u[k] + step[col]).clamp(0.0, 1.0);
                }
                let (c, b) = problem.cost(&trial, train)?;
                self.evaluations += 1;
                if c < cost_ls {
                    self.u = trial;
                    cost_ls = c;
                    self.bias = b;
                }
            }
        }
        progress(Stage::LeastSquares, 2, 2);
        Ok(cost_ls)
    }

    /// Stage 2: CMA-ES over every knob from the current point, moving to the best point found; returns its cost.
    fn cmaes(&mut self, cfg: &CalibrationConfig, cost_ls: f64) -> Result<f64, CalibrationError> {
        let (problem, train, progress) = (self.problem, self.train, self.progress);
        let failed = 1e6 * (1.0 + self.base_cost);
        let objective = |x: &cmaes::DVector<f64>| -> f64 {
            let clamped: Vec<f64> = x.iter().map(|v| v.clamp(0.0, 1.0)).collect();
            let outside: f64 = x.iter().zip(&clamped).map(|(a, b)| (a - b).powi(2)).sum();
            match problem.cost(&clamped, train) {
                Ok((c, _)) => c * (1.0 + 1e3 * outside),
                Err(_) => failed,
            }
        };
        let mut state = cmaes::CMAESOptions::new(self.u.clone(), 0.1)
            .seed(cfg.seed)
            .max_function_evals(cfg.max_evaluations.max(1))
            .tol_fun(1e-12)
            .build(objective)
            .map_err(|e| CalibrationError::Input(format!("CMA-ES options: {e:?}")))?;
        let mut best_u = self.u.clone();
        let mut best_cost = cost_ls;
        loop {
            let done = state.next();
            progress(Stage::Cmaes, state.function_evals().min(cfg.max_evaluations), cfg.max_evaluations);
            if let Some(ind) = state.overall_best_individual() {
                if ind.value < best_cost {
                    best_cost = ind.value;
                    best_u = ind.point.iter().map(|v| v.clamp(0.0, 1.0)).collect();
                }
            }
            if done.is_some() {
                break;
            }
        }
        self.evaluations += state.function_evals();
        drop(state);
        let (cost_cmaes, b) = problem.cost(&best_u, train)?;
        self.evaluations += 1;
        self.u = best_u;
        self.bias = b;
        Ok(cost_cmaes)
    }

    /// Stage 3: damped Gauss–Newton passes over every knob and the bias from cost `cost`; returns the cost reached.
    fn polish(&mut self, mut cost: f64) -> Result<f64, CalibrationError> {
        let (problem, train, progress) = (self.problem, self.train, self.progress);
        let p = problem.knobs.len();
        let all: Vec<usize> = (0..p).collect();
        let mut damping = 1e-3;
        for pass in 0..POLISH_PASSES {
            progress(Stage::Polish, pass, POLISH_PASSES + 1);
            let Linearised { jac, res, evals: n } = problem.jacobian(&self.u, self.bias, &all, train, false)?;
            self.evaluations += n;
            let (h, g) = normal_equations(&jac, &res, 0..train.len());
            let Some(step) = gauss_newton_step(&h, &g, damping) else { break };
            let trial: Vec<f64> = (0..p).map(|k| (self.u[k] + step[k]).clamp(0.0, 1.0)).collect();
            let (c, b) = problem.cost(&trial, train)?;
            self.evaluations += 1;
            if c < cost {
                self.u = trial;
                cost = c;
                self.bias = b;
                damping *= 0.1;
            } else {
                damping *= 10.0;
            }
        }
        Ok(cost)
    }

    /// The Gauss–Newton covariance at the final point (central differences) and the bootstrap draws.
    fn uncertainty(&mut self, cfg: &CalibrationConfig) -> Result<Uncertainty, CalibrationError> {
        let (problem, train, progress) = (self.problem, self.train, self.progress);
        let p = problem.knobs.len();
        let all: Vec<usize> = (0..p).collect();
        progress(Stage::Polish, POLISH_PASSES, POLISH_PASSES + 1);
        let Linearised { jac, res, evals: n } = problem.jacobian(&self.u, self.bias, &all, train, true)?;
        self.evaluations += n;
        progress(Stage::Polish, POLISH_PASSES + 1, POLISH_PASSES + 1);
        let (h, _) = normal_equations(&jac, &res, 0..train.len());
        let rss: f64 = res.iter().flatten().map(|r| r * r).sum();
        let n_res: usize = res.iter().map(Vec::len).sum();
        let dof = n_res.saturating_sub(p + 3).max(1) as f64;
        let svd = h.clone().svd(false, false);
        let (smax, smin) = (svd.singular_values.max(), svd.singular_values.min());
        let covariance = if smin > 1e-12 * smax { h.clone().try_inverse().map(|inv| inv * (rss / dof)) } else { None };
        let draws = self.bootstrap(cfg, &jac, &res);
        Ok(Uncertainty { covariance, draws })
    }

    /// Bootstrap over training episodes: one linearised Gauss–Newton step per resample; each entry's draws sorted.
    fn bootstrap(&self, cfg: &CalibrationConfig, jac: &[DMatrix<f64>], res: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let (p, n_train) = (self.problem.knobs.len(), self.train.len());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x5eed_b007);
        let mut draws: Vec<Vec<f64>> = vec![Vec::new(); p + 3];
        for _ in 0..cfg.bootstrap {
            let pick: Vec<usize> = (0..n_train).map(|_| rng.random_range(0..n_train)).collect();
            let (hb, gb) = normal_equations(jac, res, pick.into_iter());
            if let Some(step) = gauss_newton_step(&hb, &gb, 1e-9) {
                for i in 0..p {
                    draws[i].push((self.u[i] + step[i]).clamp(0.0, 1.0));
                }
                for b in 0..3 {
                    draws[p + b].push(self.bias[b] + step[p + b]);
                }
            }
        }
        for d in &mut draws {
            d.sort_by(f64::total_cmp);
        }
        draws
    }
}

/// The report's row of each knob at positions `u` (values `values`), with its uncertainty.
fn fitted_knobs(knobs: &[Knob], u: &[f64], values: &[f64], spread: &Uncertainty) -> Vec<FittedKnob> {
    knobs
        .iter()
        .enumerate()
        .map(|(i, k)| {
            let [lo, hi] = spread.ci(i);
            let ci95 = [k.at(lo), k.at(hi)];
            let at_bound = !(0.01..=0.99).contains(&u[i]);
            let narrow = (hi - lo).is_finite() && hi - lo <= 0.25;
            FittedKnob {
                key: k.key.clone(),
                meaning: k.meaning(),
                min: k.min,
                max: k.max,
                base: k.base,
                value: values[i],
                se_gauss_newton: spread.se(i) * k.range(),
                ci95,
                at_bound,
                identified: narrow && !at_bound && spread.covariance.is_some(),
            }
        })
        .collect()
}

/// One warning per knob the data do not pin down: at a bound, or with a wide interval.
fn knob_warnings(fitted: &[FittedKnob]) -> Vec<String> {
    let mut warnings = Vec::new();
    for k in fitted.iter().filter(|k| !k.identified) {
        warnings.push(if k.at_bound {
            format!("`{}` ran into a bound of its range [{}, {}]", k.key, k.min, k.max)
        } else {
            format!("`{}` is poorly determined: its 95 % interval spans more than a quarter of its range", k.key)
        });
    }
    warnings
}

/// The report's rows of the sensor bias, whose entries follow the `p` knobs in `spread`.
fn fitted_biases(bias: [f64; 3], p: usize, spread: &Uncertainty) -> Vec<FittedBias> {
    ["fx", "fz", "my"]
        .iter()
        .enumerate()
        .map(|(b, name)| FittedBias {
            channel: name.to_string(),
            value: bias[b],
            se_gauss_newton: spread.se(p + b),
            ci95: spread.ci(p + b),
        })
        .collect()
}

/// Each channel's scores, base and calibrated, on the training and the held-out (else training) episodes.
fn channel_fits(
    problem: &Problem,
    calibrated: &TowingTankParams,
    train: &[&Episode],
    validation: &[&Episode],
    base_bias: [f64; 3],
    bias: [f64; 3],
) -> Result<Vec<ChannelFit>, CalibrationError> {
    let base = problem.base;
    let s_train_base = scores(problem, base, train, base_bias)?;
    let s_train = scores(problem, calibrated, train, bias)?;
    // Without held-out episodes the training scores are the check: not computed twice.
    let (s_val_base, s_val) = if validation.is_empty() {
        (s_train_base, s_train)
    } else {
        (scores(problem, base, validation, base_bias)?, scores(problem, calibrated, validation, bias)?)
    };
    Ok((0..N_CHANNELS)
        .map(|c| ChannelFit {
            channel: log::CHANNELS[c].to_string(),
            scale: problem.scale[c],
            train_base: s_train_base[c],
            train: s_train[c],
            validation_base: s_val_base[c],
            validation: s_val[c],
        })
        .collect())
}

/// The problem to report when the calibrated model explains too little of the held-out logs.
fn unexplained(channels: &[ChannelFit]) -> Option<String> {
    let explained = channels.iter().map(|c| c.validation.r2).sum::<f64>() / N_CHANNELS as f64;
    (explained.is_nan() || explained < MIN_EXPLAINED).then(|| {
        format!(
            "the calibrated model explains {:.0} % of the held-out logs' variance (mean R² over channels), \
             below the {:.0} % a fit needs to mean anything",
            100.0 * explained.max(-9.99),
            100.0 * MIN_EXPLAINED
        )
    })
}

/// Measured and simulated (base and calibrated, each with its bias) traces of episode `ep`.
fn episode_trace(
    base: &TowingTankParams,
    calibrated: &TowingTankParams,
    ep: &Episode,
    rate: f64,
    base_bias: [f64; 3],
    bias: [f64; 3],
) -> Result<Trace, CalibrationError> {
    let (rep_base, rep_cal) = (replay(base, ep)?, replay(calibrated, ep)?);
    let read = |rep: &Replay, b: [f64; 3]| -> Vec<[f64; N_CHANNELS]> {
        rep.channels.iter().zip(&rep.rotation).map(|(ch, &rot)| with_bias(ch, rot, b)).collect()
    };
    Ok(Trace {
        episode: ep.name.clone(),
        time: (1..=ep.len()).map(|k| k as f64 / rate).collect(),
        measured: ep.measured.clone(),
        base: read(&rep_base, base_bias),
        calibrated: read(&rep_cal, bias),
    })
}

/// What the report says of each episode used.
fn episode_uses(eps: &[&Episode]) -> Vec<EpisodeUse> {
    eps.iter()
        .map(|e| EpisodeUse {
            name: e.name.clone(),
            steps: e.len(),
            skipped_rows: e.skipped_rows,
            held_commands: e.held_commands,
        })
        .collect()
}
