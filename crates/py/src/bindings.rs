//! The `safeswim._native` extension module (feature `extension-module`).
//!
//! Thin classes over [`TankCore`], [`TankBatch`] and [`QuadCore`]. Arrays cross the boundary as
//! `bytes` of native-endian `f64` (`numpy.frombuffer` reads them without a copy per element),
//! which works under the stable ABI where the buffer protocol does not (before Python 3.11).
//! Every step releases the GIL while Rust runs.

use crate::batch::TankBatch;
use crate::error::CoreError;
use crate::quad::{quad_observation_bounds, ActionMode, QuadCore, QuadStepOut, QUAD_COST_NAMES};
use crate::tank::{observation_bounds, tank_cost_names, tank_cost_signal, TankConfig, TankCore, TankStep};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use safeswim_core::cycle::GaitCycleDetector;
use safeswim_core::online_cycle::OnlineCycleConfig;
use safeswim_core::overrides::{apply, Override};
use safeswim_core::spectrum::{CycleDetectionConfig, CycleMethod};
use safeswim_core::JointPair;
use safeswim_sim::{QuadrupedParams, TowingTankParams};

fn value_err(e: impl ToString) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A call out of order is a `RuntimeError`, anything else a `ValueError`.
fn core_err(e: CoreError) -> PyErr {
    if e.is_out_of_order() {
        PyRuntimeError::new_err(e.to_string())
    } else {
        PyValueError::new_err(e.to_string())
    }
}

fn f64_bytes<'py>(py: Python<'py>, values: &[f64]) -> Bound<'py, PyBytes> {
    let mut out = Vec::with_capacity(values.len() * 8);
    for v in values {
        out.extend_from_slice(&v.to_ne_bytes());
    }
    PyBytes::new(py, &out)
}

fn read_f64s(bytes: &[u8], n: usize, what: &str) -> PyResult<Vec<f64>> {
    if bytes.len() != n * 8 {
        return Err(PyValueError::new_err(format!("{what}: expected {n} float64 values, got {} bytes", bytes.len())));
    }
    Ok(bytes.chunks_exact(8).map(|c| f64::from_ne_bytes(c.try_into().expect("8 bytes"))).collect())
}

fn to_overrides(pairs: Vec<(String, String)>) -> Vec<Override> {
    pairs.into_iter().map(|(k, v)| Override::new(k, v)).collect()
}

/// Limb parameters: the embedded default or `toml` text, then the overrides.
fn limb_params(toml: Option<&str>, overrides: Vec<(String, String)>) -> PyResult<TowingTankParams> {
    let base = match toml {
        Some(text) => TowingTankParams::from_toml_str(text, "params_toml").map_err(value_err)?,
        None => TowingTankParams::default(),
    };
    let p: TowingTankParams = apply(&base, &to_overrides(overrides)).map_err(value_err)?;
    p.validate().map_err(value_err)?;
    Ok(p)
}

fn cost_config(window: usize, warmup: usize, update_every: usize) -> OnlineCycleConfig {
    OnlineCycleConfig { window, warmup_steps: warmup, update_every, ..OnlineCycleConfig::default() }
}

/// A towing tank's configuration from the constructor's arguments; `cost` names the signal the
/// step's cost is.
#[allow(clippy::too_many_arguments)]
fn tank_config(
    params_toml: Option<&str>,
    overrides: Vec<(String, String)>,
    cost_window: usize,
    cost_warmup: usize,
    cost_update_every: usize,
    cost: &str,
    randomize_toml: Option<&str>,
) -> PyResult<TankConfig> {
    let randomize = match randomize_toml {
        None => Default::default(),
        Some(text) => toml::from_str(text).map_err(|e| PyValueError::new_err(format!("randomize: {e}")))?,
    };
    Ok(TankConfig {
        params: limb_params(params_toml, overrides)?,
        cost: cost_config(cost_window, cost_warmup, cost_update_every),
        cost_signal: tank_cost_signal(cost).map_err(value_err)?,
        randomize,
    })
}

fn tank_info<'py>(py: Python<'py>, s: &TankStep) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("cost", s.cost)?;
    d.set_item("costs", f64_bytes(py, &s.costs))?;
    d.set_item("filtered", f64_bytes(py, &s.filtered))?;
    d.set_item("raw", f64_bytes(py, &s.raw))?;
    d.set_item("truth", f64_bytes(py, &s.truth))?;
    d.set_item("command", f64_bytes(py, &s.command))?;
    d.set_item("motor_torque", f64_bytes(py, &s.motor_torque))?;
    d.set_item("motor_power", f64_bytes(py, &s.motor_power))?;
    d.set_item("cycle_steps", s.cycle_steps)?;
    d.set_item("cycle_detected", s.cycle_detected)?;
    if let Some(e) = s.error {
        d.set_item("error", e)?;
    }
    Ok(d)
}

/// One towing-tank environment (see `safeswim.envs.TowingTankEnv`).
#[pyclass(module = "safeswim._native", name = "TowingTank")]
pub struct PyTowingTank {
    core: TankCore,
}

#[pymethods]
impl PyTowingTank {
    #[new]
    #[pyo3(signature = (
        params_toml=None, overrides=Vec::new(), cost_window=256, cost_warmup=80, cost_update_every=10, cost="lift",
        randomize_toml=None,
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params_toml: Option<&str>,
        overrides: Vec<(String, String)>,
        cost_window: usize,
        cost_warmup: usize,
        cost_update_every: usize,
        cost: &str,
        randomize_toml: Option<&str>,
    ) -> PyResult<Self> {
        let cfg =
            tank_config(params_toml, overrides, cost_window, cost_warmup, cost_update_every, cost, randomize_toml)?;
        Ok(PyTowingTank { core: TankCore::new(cfg).map_err(value_err)? })
    }

    /// Names of `info["costs"]`, in order.
    #[getter]
    fn cost_names(&self) -> Vec<&'static str> {
        tank_cost_names().to_vec()
    }

    /// The parameters domain randomisation drew for the current episode, `(key, value)`.
    fn episode_params(&self) -> Vec<(String, f64)> {
        safeswim_core::Env::episode_params(self.core.env())
    }

    /// Name of the signal the step's cost is.
    #[getter]
    fn cost_name(&self) -> &'static str {
        self.core.cost_signal().name()
    }

    /// Starts an episode; returns the observation as 9 float64 in bytes.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyBytes>> {
        let core = &mut self.core;
        let obs = py.detach(|| core.reset(seed)).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(f64_bytes(py, &obs))
    }

    /// One step; returns `(obs bytes, reward, cost, terminated, truncated, info dict)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        hip: f64,
        knee: f64,
    ) -> PyResult<(Bound<'py, PyBytes>, f64, f64, bool, bool, Bound<'py, PyDict>)> {
        let core = &mut self.core;
        let s = py.detach(|| core.step([hip, knee])).map_err(core_err)?;
        Ok((f64_bytes(py, &s.obs), s.reward, s.cost, s.terminated, s.truncated, tank_info(py, &s)?))
    }

    /// `(low, high)` of the observation, float64 bytes each.
    fn observation_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyBytes>, Bound<'py, PyBytes>) {
        let (lo, hi) = observation_bounds(self.core.env().params());
        (f64_bytes(py, &lo), f64_bytes(py, &hi))
    }

    /// Control steps per episode.
    #[getter]
    fn episode_steps(&self) -> usize {
        self.core.env().params().timing.episode_steps
    }

    /// Control rate (Hz).
    #[getter]
    fn control_rate_hz(&self) -> f64 {
        self.core.env().params().timing.control_rate_hz as f64
    }

    /// The parameters in force, as TOML.
    fn params_toml(&self) -> String {
        self.core.env().params().to_toml_string()
    }

    /// The limb now as `height × width × 3` RGB bytes (side view).
    fn render_rgb<'py>(&self, py: Python<'py>, width: u32, height: u32) -> PyResult<Bound<'py, PyBytes>> {
        check_size(width, height)?;
        let core = &self.core;
        let rgb = py.detach(|| core.render_rgb(width, height));
        Ok(PyBytes::new(py, &rgb))
    }
}

/// Frames between 16 and 4096 pixels a side.
fn check_size(width: u32, height: u32) -> PyResult<()> {
    if (16..=4096).contains(&width) && (16..=4096).contains(&height) {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!("frame size must be 16 to 4096 px a side, got {width} × {height}")))
    }
}

/// `n` towing-tank environments stepped in one call (see `safeswim.vector.TowingTankVec`).
#[pyclass(module = "safeswim._native", name = "TowingTankBatch")]
pub struct PyTowingTankBatch {
    batch: TankBatch,
}

#[pymethods]
impl PyTowingTankBatch {
    #[new]
    #[pyo3(signature = (
        n, params_toml=None, overrides=Vec::new(), cost_window=256, cost_warmup=80, cost_update_every=10,
        parallel=false, cost="lift", randomize_toml=None,
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n: usize,
        params_toml: Option<&str>,
        overrides: Vec<(String, String)>,
        cost_window: usize,
        cost_warmup: usize,
        cost_update_every: usize,
        parallel: bool,
        cost: &str,
        randomize_toml: Option<&str>,
    ) -> PyResult<Self> {
        let cfg =
            tank_config(params_toml, overrides, cost_window, cost_warmup, cost_update_every, cost, randomize_toml)?;
        Ok(PyTowingTankBatch { batch: TankBatch::new(n, cfg, parallel).map_err(value_err)? })
    }

    /// Names of the columns of the `costs` output, in order.
    #[getter]
    fn cost_names(&self) -> Vec<&'static str> {
        tank_cost_names().to_vec()
    }

    /// Resets every environment, env `i` with seed `seeds[i]`; returns `n × 9` float64 bytes.
    fn reset<'py>(&mut self, py: Python<'py>, seeds: Vec<u64>) -> PyResult<Bound<'py, PyBytes>> {
        let batch = &mut self.batch;
        let obs = py.detach(|| batch.reset(&seeds)).map_err(value_err)?;
        Ok(f64_bytes(py, &obs))
    }

    /// Steps every environment with `actions` (`n × 2` float64 bytes), autoresetting the ones
    /// whose episode ended at the previous call (next-step mode). Returns bytes of
    /// `(obs n×9, reward n, cost n, terminated n, truncated n, filtered n×6, raw n×6,
    /// cycle_steps n, autoreset n, costs n×4)`, flags as 0.0/1.0.
    #[allow(clippy::type_complexity)]
    fn step<'py>(&mut self, py: Python<'py>, actions: &[u8]) -> PyResult<Vec<Bound<'py, PyBytes>>> {
        let n = self.batch.len();
        let a = read_f64s(actions, 2 * n, "actions")?;
        let batch = &mut self.batch;
        py.detach(|| batch.step(&a)).map_err(value_err)?;
        let o = self.batch.outputs();
        Ok([
            &o.obs,
            &o.reward,
            &o.cost,
            &o.terminated,
            &o.truncated,
            &o.filtered,
            &o.raw,
            &o.cycle_steps,
            &o.autoreset,
            &o.costs,
        ]
        .iter()
        .map(|v| f64_bytes(py, v))
        .collect())
    }

    /// `(low, high)` of one environment's observation.
    fn observation_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyBytes>, Bound<'py, PyBytes>) {
        let (lo, hi) = observation_bounds(self.batch.params());
        (f64_bytes(py, &lo), f64_bytes(py, &hi))
    }

    /// Number of environments.
    fn __len__(&self) -> usize {
        self.batch.len()
    }

    /// Control steps per episode.
    #[getter]
    fn episode_steps(&self) -> usize {
        self.batch.params().timing.episode_steps
    }
}

/// The free-swimming quadruped (see `safeswim.envs.QuadrupedSwimEnv`).
#[pyclass(module = "safeswim._native", name = "Quadruped")]
pub struct PyQuadruped {
    core: QuadCore,
    limb: TowingTankParams,
    body: QuadrupedParams,
}

#[pymethods]
impl PyQuadruped {
    #[new]
    #[pyo3(signature = (
        action_mode="pairs", params_toml=None, overrides=Vec::new(), quad_toml=None, quad_overrides=Vec::new(),
        cost_window=256, cost_warmup=80, cost_update_every=10, cost="lift",
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        action_mode: &str,
        params_toml: Option<&str>,
        overrides: Vec<(String, String)>,
        quad_toml: Option<&str>,
        quad_overrides: Vec<(String, String)>,
        cost_window: usize,
        cost_warmup: usize,
        cost_update_every: usize,
        cost: &str,
    ) -> PyResult<Self> {
        let limb = limb_params(params_toml, overrides)?;
        let base = match quad_toml {
            Some(text) => QuadrupedParams::from_toml_str(text, "quad_params_toml").map_err(value_err)?,
            None => QuadrupedParams::default(),
        };
        let body: QuadrupedParams = apply(&base, &to_overrides(quad_overrides)).map_err(value_err)?;
        body.validate().map_err(value_err)?;
        let mode = ActionMode::parse(action_mode).map_err(PyValueError::new_err)?;
        let estimator = cost_config(cost_window, cost_warmup, cost_update_every);
        let core = QuadCore::new(&limb, body.clone(), mode, estimator).map_err(value_err)?;
        let core = core.with_cost(cost).map_err(value_err)?;
        Ok(PyQuadruped { core, limb, body })
    }

    /// The trial now as RGB bytes, the tank from above over the tank from the side; returns
    /// `(bytes, height)` for frames `width` pixels wide.
    fn render_rgb<'py>(&self, py: Python<'py>, width: u32) -> PyResult<(Bound<'py, PyBytes>, u32)> {
        check_size(width, 16)?;
        let core = &self.core;
        let (rgb, height) = py.detach(|| core.render_rgb(width));
        Ok((PyBytes::new(py, &rgb), height))
    }

    /// Names of `info["costs"]`, in order.
    #[getter]
    fn cost_names(&self) -> Vec<&'static str> {
        QUAD_COST_NAMES.to_vec()
    }

    /// Name of the signal the step's cost is.
    #[getter]
    fn cost_name(&self) -> &'static str {
        self.core.cost_name()
    }

    /// Starts a trial; returns 28 float64 in bytes.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyBytes>> {
        let core = &mut self.core;
        let obs = py.detach(|| core.reset(seed)).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok(f64_bytes(py, &obs))
    }

    /// One step with `action` (float64 bytes, 4 or 8 values); returns
    /// `(obs bytes, reward, cost, terminated, truncated, info dict)`.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &[u8],
    ) -> PyResult<(Bound<'py, PyBytes>, f64, f64, bool, bool, Bound<'py, PyDict>)> {
        let a = read_f64s(action, self.core.mode().dim(), "action")?;
        let core = &mut self.core;
        let s: QuadStepOut = py.detach(|| core.step(&a)).map_err(core_err)?;
        let d = PyDict::new(py);
        d.set_item("cost", s.cost)?;
        d.set_item("costs", f64_bytes(py, &s.costs))?;
        d.set_item("propulsor", f64_bytes(py, &s.propulsor))?;
        d.set_item("motor_torque", f64_bytes(py, &s.motor_torque))?;
        d.set_item("motor_power", f64_bytes(py, &s.motor_power))?;
        d.set_item("wall_contact", s.wall_contact)?;
        d.set_item("cycle_steps", s.cycle_steps)?;
        d.set_item("cycle_detected", s.cycle_detected)?;
        if let Some(e) = s.error {
            d.set_item("error", e)?;
        }
        Ok((f64_bytes(py, &s.obs), s.reward, s.cost, s.terminated, s.truncated, d))
    }

    /// `(low, high)` of the observation.
    fn observation_bounds<'py>(&self, py: Python<'py>) -> (Bound<'py, PyBytes>, Bound<'py, PyBytes>) {
        let (lo, hi) = quad_observation_bounds(&self.limb, &self.body);
        (f64_bytes(py, &lo), f64_bytes(py, &hi))
    }

    /// Number of action values (4 or 8).
    #[getter]
    fn action_dim(&self) -> usize {
        self.core.mode().dim()
    }

    /// Control steps per episode.
    #[getter]
    fn episode_steps(&self) -> usize {
        self.core.episode_steps()
    }
}

/// The episode-level cycle and costs the trainer computes after an episode (the gait's cycle of
/// the joint `commands`, `(hip, knee)` pairs of the same steps, or of `fz` alone when none are
/// given; fallback `fallback_period_steps` when nothing oscillates): `(H, detected, costs)`, the
/// costs with the lag `P/2` of the refined period, interpolated between samples.
/// `method` is `"periodicity"` (default), `"fundamental"` or `"dominant"`.
#[pyfunction]
#[pyo3(signature = (fz, commands=None, fallback_period_steps=40, sample_rate_hz=20.0, method="periodicity"))]
fn episode_cost(
    fz: Vec<f64>,
    commands: Option<Vec<[f64; 2]>>,
    fallback_period_steps: usize,
    sample_rate_hz: f64,
    method: &str,
) -> PyResult<(usize, bool, Vec<f64>)> {
    let method = match method {
        "periodicity" => CycleMethod::Periodicity,
        "fundamental" => CycleMethod::Fundamental,
        "dominant" => CycleMethod::Dominant,
        other => {
            return Err(PyValueError::new_err(format!(
                "unknown cycle method {other:?}: expected \"periodicity\", \"fundamental\" or \"dominant\""
            )))
        }
    };
    let commands: Vec<JointPair> =
        commands.unwrap_or_default().into_iter().map(|[h, k]| JointPair::new(h, k)).collect();
    if !commands.is_empty() && commands.len() != fz.len() {
        return Err(PyValueError::new_err(format!(
            "{} commands for {} lift samples: give one (hip, knee) pair per step",
            commands.len(),
            fz.len()
        )));
    }
    let cfg = CycleDetectionConfig { sample_rate_hz, method, ..CycleDetectionConfig::default() };
    let (h, period, detected) = match GaitCycleDetector::new(cfg).detect(&fz, &commands) {
        Ok(c) => (c.period_steps, c.period, true),
        Err(_) => {
            let h = fallback_period_steps.max(2);
            (h, h as f64, false)
        }
    };
    Ok((h, detected, safeswim_core::cost::half_cycle_costs(&fz, period, cfg.half_cycle_lag)))
}

/// The native module.
#[pymodule]
#[pyo3(name = "_native")]
fn native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTowingTank>()?;
    m.add_class::<PyTowingTankBatch>()?;
    m.add_class::<PyQuadruped>()?;
    m.add_function(wrap_pyfunction!(episode_cost, m)?)?;
    crate::lab_bindings::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("OBS_CHANNELS", safeswim_core::OBS_CHANNELS.to_vec())?;
    Ok(())
}
