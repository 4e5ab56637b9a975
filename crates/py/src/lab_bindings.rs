//! The experiment pipeline in `safeswim._native` (feature `extension-module`): `train`,
//! `evaluate`, `reproduce`, `eval_env_seed` and the `Policy` class, thin over [`crate::lab`] and
//! [`safeswim_lab`]. Training and evaluation run with the GIL released; the GIL is taken back
//! after every episode to check for signals (Ctrl-C) and to call the progress callback; a
//! reproduction runs on a thread of its own while this one checks for signals and calls back.

use crate::error::lab_py_err;
use crate::lab::{
    release_own_leases, reproduce_root, run_session, run_with_progress, train_spec, ProgressEvent, TrainFiles,
    TrainStop, TrainedPolicy,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use safeswim_core::{JointPair, OBS_DIM};
use safeswim_lab::reproduce::{ProfileChoice, ReproduceOptions};
use safeswim_lab::train::{Session, TrainPlan};
use safeswim_learn::log::EpisodeLog;
use std::path::PathBuf;

/// The dict the progress callback receives after every episode: the short keys `episode`
/// (0-based, as `Train/Episode`), `episodes` (the run's total), `reward`, `cost` (average per
/// step), `lambda`, then every column of the episode's `progress.csv` row by its name.
fn episode_dict<'py>(py: Python<'py>, log: &EpisodeLog, episodes: u64) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("episode", log.episode)?;
    d.set_item("episodes", episodes)?;
    d.set_item("reward", log.ep_ret)?;
    d.set_item("cost", log.ep_avg_cost)?;
    d.set_item("lambda", log.lagrange_multiplier)?;
    for (name, value) in log.columns() {
        d.set_item(name, value)?;
    }
    Ok(d)
}

/// Trains a run (see `safeswim.train`); returns its directory.
#[pyfunction]
#[pyo3(signature = (
    preset="acppo-pid", seed=0, episodes=None, config=None, sets=Vec::new(), params=None, demos=None, il=None,
    out=None, resume=None, threads=0, progress=None,
))]
#[allow(clippy::too_many_arguments)]
fn train(
    py: Python<'_>,
    preset: &str,
    seed: u64,
    episodes: Option<u64>,
    config: Option<PathBuf>,
    sets: Vec<String>,
    params: Option<PathBuf>,
    demos: Option<PathBuf>,
    il: Option<PathBuf>,
    out: Option<PathBuf>,
    resume: Option<PathBuf>,
    threads: usize,
    progress: Option<Py<PyAny>>,
) -> PyResult<PathBuf> {
    let mut session = match resume {
        Some(root) => py.detach(|| Session::resume(&root, None)),
        None => {
            let spec = train_spec(preset, seed, episodes, sets, TrainFiles { config, params, demos, il, out })
                .map_err(lab_py_err)?;
            py.detach(|| Session::start(&TrainPlan::resolve(&spec)?))
        }
    }
    .map_err(lab_py_err)?;
    session.set_threads(threads).map_err(lab_py_err)?;
    let total = session.episodes();
    let outcome = py.detach(|| {
        run_session(&mut session, |log| {
            Python::attach(|py| {
                py.check_signals()?;
                if let Some(f) = &progress {
                    f.call1(py, (episode_dict(py, log, total)?,))?;
                }
                Ok::<(), PyErr>(())
            })
        })
    });
    match outcome {
        Ok(()) => Ok(session.dir().root().to_path_buf()),
        Err(TrainStop::Lab(e)) => Err(lab_py_err(e)),
        Err(TrainStop::Stopped(e)) => Err(e),
    }
}

/// Runs (or resumes) the paper's reproduction (see `safeswim.reproduce`); returns its directory.
/// `progress` gets a dict per progress event of the stages: `event` (`start`, `length`,
/// `advance`, `position`, `message`, `finish`), and the phase's `position`, `length` and
/// `message` after it.
#[pyfunction]
#[pyo3(signature = (profile="paper", profile_file=None, out=None, threads=0, params=None, progress=None))]
fn reproduce(
    py: Python<'_>,
    profile: &str,
    profile_file: Option<PathBuf>,
    out: Option<PathBuf>,
    threads: usize,
    params: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<PathBuf> {
    let options = ReproduceOptions {
        profile: match profile_file {
            Some(f) => ProfileChoice::File(f),
            None => ProfileChoice::Named(profile.to_string()),
        },
        out,
        threads,
        params,
    };
    let (mut position, mut length, mut message) = (0u64, 0u64, String::new());
    let outcome = py.detach(|| {
        run_with_progress(
            |p| safeswim_lab::reproduce::reproduce(&options, p),
            |event| {
                Python::attach(|py| {
                    py.check_signals()?;
                    let (Some(f), Some(event)) = (&progress, event) else { return Ok(()) };
                    let name = match event {
                        ProgressEvent::Start(n) => {
                            (position, length) = (0, n);
                            "start"
                        }
                        ProgressEvent::Length(n) => {
                            length = n;
                            "length"
                        }
                        ProgressEvent::Advance(n) => {
                            position += n;
                            "advance"
                        }
                        ProgressEvent::Position(n) => {
                            position = n;
                            "position"
                        }
                        ProgressEvent::Message(m) => {
                            message = m;
                            "message"
                        }
                        ProgressEvent::Finish => "finish",
                    };
                    let d = PyDict::new(py);
                    d.set_item("event", name)?;
                    d.set_item("position", position)?;
                    d.set_item("length", length)?;
                    d.set_item("message", &message)?;
                    f.call1(py, (d,))?;
                    Ok::<(), PyErr>(())
                })
            },
        )
    });
    match outcome {
        Ok(done) => Ok(done.root),
        Err(TrainStop::Lab(e)) => Err(lab_py_err(e)),
        Err(TrainStop::Stopped(e)) => {
            // The runs it was training resume at the next call, not in two minutes.
            if let Ok(root) = reproduce_root(&options) {
                release_own_leases(&root);
            }
            Err(e)
        }
    }
}

/// Evaluates the run in `run_dir` and writes its `eval.json`; returns that report as JSON text.
#[pyfunction]
#[pyo3(signature = (run_dir, rollouts=3, seed=0))]
fn evaluate(py: Python<'_>, run_dir: PathBuf, rollouts: usize, seed: u64) -> PyResult<String> {
    let (_, _, report) =
        py.detach(|| safeswim_lab::eval::evaluate_run(&run_dir, rollouts, seed, None)).map_err(lab_py_err)?;
    serde_json::to_string(&report).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The env seed of evaluation rollout `i` under the evaluation seed `seed`.
#[pyfunction]
fn eval_env_seed(seed: u64, i: usize) -> u64 {
    safeswim_learn::eval::eval_env_seed(seed, i)
}

/// A trained run's policy in inference mode (see `safeswim.Policy`).
#[pyclass(module = "safeswim._native", name = "Policy")]
pub struct PyPolicy {
    inner: TrainedPolicy,
}

#[pymethods]
impl PyPolicy {
    #[new]
    fn new(py: Python<'_>, run_dir: PathBuf) -> PyResult<Self> {
        let inner = py.detach(|| TrainedPolicy::load(&run_dir)).map_err(lab_py_err)?;
        Ok(PyPolicy { inner })
    }

    /// The mean action, clipped to [-1, 1], for 9 float64 observation values in bytes.
    fn act(&mut self, py: Python<'_>, obs: &[u8]) -> PyResult<(f64, f64)> {
        if obs.len() != OBS_DIM * 8 {
            return Err(PyValueError::new_err(format!(
                "observation: expected {OBS_DIM} float64 values, got {} bytes",
                obs.len()
            )));
        }
        let mut o = [0.0; OBS_DIM];
        for (v, c) in o.iter_mut().zip(obs.chunks_exact(8)) {
            *v = f64::from_ne_bytes(c.try_into().expect("8 bytes"));
        }
        let inner = &mut self.inner;
        let a = py.detach(|| inner.act(&o)).map_err(lab_py_err)?;
        Ok((a[0], a[1]))
    }

    /// Starts a new episode: clears the context window (KV cache).
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// The parameters of the env the run trained in, as TOML (phase clock and reset pose set).
    fn env_params_toml(&self) -> String {
        self.inner.env_params().to_toml_string()
    }

    /// `(average cost, H, detected)` of an episode as `eval` judges it.
    fn episode_cost(&self, fz: Vec<f64>, commands: Vec<(f64, f64)>) -> PyResult<(f64, usize, bool)> {
        if commands.len() != fz.len() {
            return Err(PyValueError::new_err(format!(
                "{} commands for {} lift samples: give one (hip, knee) pair per step",
                commands.len(),
                fz.len()
            )));
        }
        let commands: Vec<JointPair> = commands.into_iter().map(|(h, k)| JointPair::new(h, k)).collect();
        let c = self.inner.episode_cost(&fz, &commands);
        Ok((c.average(), c.period_steps, c.detected))
    }

    /// The run directory.
    #[getter]
    fn run_dir(&self) -> PathBuf {
        self.inner.root().to_path_buf()
    }

    /// The run's preset.
    #[getter]
    fn algo(&self) -> &str {
        &self.inner.info().algo
    }

    /// The run's master seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.info().seed
    }

    /// The phase clock of the run's env (Hz).
    #[getter]
    fn phase_clock_hz(&self) -> f64 {
        self.inner.info().phase_clock_hz
    }

    /// The pose (hip, knee) every episode of the run starts from.
    #[getter]
    fn reset_pose(&self) -> (f64, f64) {
        let p = self.inner.info().reset_pose;
        (p.hip, p.knee)
    }

    /// Control steps per episode of the run's env.
    #[getter]
    fn episode_steps(&self) -> usize {
        self.inner.env_params().timing.episode_steps
    }

    /// Episodes the run is configured for.
    #[getter]
    fn episodes(&self) -> u64 {
        self.inner.config().episodes
    }
}

/// Adds the pipeline's functions and classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPolicy>()?;
    m.add_function(wrap_pyfunction!(train, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce, m)?)?;
    m.add_function(wrap_pyfunction!(eval_env_seed, m)?)?;
    let defaults = safeswim_lab::train::StartFiles::default();
    m.add("DEFAULT_DEMOS", defaults.demos.to_string_lossy().into_owned())?;
    m.add("DEFAULT_IL", defaults.il.to_string_lossy().into_owned())?;
    m.add("PRESETS", safeswim_learn::preset::Preset::ALL.map(|p| p.name()).to_vec())?;
    Ok(())
}
