//! The experiment pipeline for Python: training runs, their evaluation and the trained policy
//! stepped one control step at a time, all on [`safeswim_lab`] (the library the `safeswim`
//! binary drives), so a run started from Python is the run `safeswim train` makes.
//!
//! - [`train_spec`]: a [`TrainSpec`] from the arguments of `safeswim.train` (preset by name);
//! - [`run_session`]: a [`Session`] trained to its end, with a callback after every episode
//!   that may stop it (Ctrl-C in Python): the episode's checkpoint is written before the
//!   callback runs, so a stopped run resumes from it;
//! - [`run_with_progress`]: a long stage (the paper's reproduction) on a thread of its own, its
//!   [`Progress`] calls handed to the caller's thread, which may stop it (Ctrl-C in Python);
//!   [`release_own_leases`] then frees the runs it was training for a rerun in the same process;
//! - [`TrainedPolicy`]: a run's policy in inference mode (the mean action, clipped to
//!   `[-1, 1]` as [`safeswim_learn::eval::inference_episode`] clips it), the parameters of the
//!   env it trained in, and its episode-level cost model, the one `eval` judges a rollout by.

use safeswim_core::{JointPair, JointState, Observation, Wrench, ACT_DIM, OBS_DIM};
use safeswim_lab::error::{Context, LabError, Result};
use safeswim_lab::progress::Progress;
use safeswim_lab::reproduce::profile::Profile;
use safeswim_lab::reproduce::{ProfileChoice, ReproduceOptions};
use safeswim_lab::run_dir::{RunDir, RunInfo};
use safeswim_lab::sweep::state;
use safeswim_lab::train::{Session, StartFiles, TrainSpec};
use safeswim_learn::config::PpoConfig;
use safeswim_learn::log::EpisodeLog;
use safeswim_learn::model::ModelSnapshot;
use safeswim_learn::preset::Preset;
use safeswim_learn::rollout::{CostModel, EpisodeCost};
use safeswim_learn::runner::PolicyRunner;
use safeswim_sim::TowingTankParams;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

/// The inputs of `safeswim.train` that name files; `None` is the CLI's default.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrainFiles {
    /// Learner configuration (TOML).
    pub config: Option<PathBuf>,
    /// Simulator parameter file (TOML).
    pub params: Option<PathBuf>,
    /// Demonstrations (`bf-search`'s `demonstrations.json`).
    pub demos: Option<PathBuf>,
    /// Imitation model (`imitate`'s `model.ckpt`).
    pub il: Option<PathBuf>,
    /// Run directory.
    pub out: Option<PathBuf>,
}

/// The [`TrainSpec`] of `safeswim train --algo <preset> --seed <seed> …`: the preset by its
/// command-line name, `sets` as `KEY=VALUE` overrides, every file the CLI's default when not
/// given.
pub fn train_spec(
    preset: &str,
    seed: u64,
    episodes: Option<u64>,
    sets: Vec<String>,
    files: TrainFiles,
) -> Result<TrainSpec> {
    let preset: Preset = preset.parse().map_err(LabError::invalid)?;
    let defaults = StartFiles::default();
    Ok(TrainSpec {
        preset,
        seed,
        episodes,
        config: files.config,
        sets,
        start: StartFiles {
            params: files.params,
            demos: files.demos.unwrap_or(defaults.demos),
            il: files.il.unwrap_or(defaults.il),
        },
        out: files.out,
        rig: None,
    })
}

/// Why [`run_session`] returned before the run's end.
#[derive(Debug)]
pub enum TrainStop<E> {
    /// The lab failed (the last checkpoint stays valid).
    Lab(LabError),
    /// The callback asked to stop after an episode, whose checkpoint is written.
    Stopped(E),
}

/// The marker a stopping callback unwinds with (not a panic: no hook runs).
struct StopAfterEpisode;

/// Trains `session` to its configured end, calling `on_episode` after every episode (after its
/// log row and checkpoint are written). When `on_episode` returns an error the run stops there
/// and the error comes back as [`TrainStop::Stopped`]; `session` is then left at that episode.
pub fn run_session<E>(
    session: &mut Session,
    mut on_episode: impl FnMut(&EpisodeLog) -> std::result::Result<(), E>,
) -> std::result::Result<(), TrainStop<E>> {
    let mut stop = None;
    // `Session::run_to_end` drives the episodes; the only way out of its loop between two
    // episodes is to unwind out of the callback. `resume_unwind` skips the panic hook, and
    // everything the episode wrote is complete by then.
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        session.run_to_end(|log| {
            if let Err(e) = on_episode(log) {
                stop = Some(e);
                resume_unwind(Box::new(StopAfterEpisode));
            }
        })
    }));
    match outcome {
        Ok(Ok(())) => Ok(()),
        Ok(Err(e)) => Err(TrainStop::Lab(e)),
        Err(payload) if payload.is::<StopAfterEpisode>() => {
            Err(TrainStop::Stopped(stop.expect("the callback stored its error before unwinding")))
        }
        Err(payload) => resume_unwind(payload),
    }
}

/// One call a long stage made on its [`Progress`], as [`run_with_progress`] hands it over.
#[derive(Debug, Clone, PartialEq)]
pub enum ProgressEvent {
    /// [`Progress::start`]: a phase of this many units begins.
    Start(u64),
    /// [`Progress::set_length`].
    Length(u64),
    /// [`Progress::advance`]: this many more units are done.
    Advance(u64),
    /// [`Progress::set_position`].
    Position(u64),
    /// [`Progress::message`].
    Message(String),
    /// [`Progress::finish`].
    Finish,
}

/// A [`Progress`] that sends every call to the thread that waits on the work, and unwinds the
/// calling stage (out of any worker thread) once that thread asked to stop.
struct ChannelProgress {
    events: mpsc::Sender<ProgressEvent>,
    stop: AtomicBool,
}

impl ChannelProgress {
    fn send(&self, e: ProgressEvent) {
        if self.stop.load(Ordering::SeqCst) {
            resume_unwind(Box::new(StopAfterEpisode));
        }
        // The receiver outlives the work: a send cannot fail while it runs.
        let _ = self.events.send(e);
    }
}

impl Progress for ChannelProgress {
    fn start(&self, len: u64) {
        self.send(ProgressEvent::Start(len));
    }
    fn set_length(&self, len: u64) {
        self.send(ProgressEvent::Length(len));
    }
    fn advance(&self, n: u64) {
        self.send(ProgressEvent::Advance(n));
    }
    fn set_position(&self, pos: u64) {
        self.send(ProgressEvent::Position(pos));
    }
    fn message(&self, msg: &str) {
        self.send(ProgressEvent::Message(msg.to_string()));
    }
    fn finish(&self) {
        self.send(ProgressEvent::Finish);
    }
}

/// How often [`run_with_progress`] calls back while no progress arrives (for Ctrl-C).
pub const PROGRESS_TICK: Duration = Duration::from_millis(100);

/// Runs `work` on a thread of its own and calls `on_event` on this one: with every progress
/// event `work` reports, from whichever thread, and with `None` at least every
/// [`PROGRESS_TICK`] (a chance to check for Ctrl-C). When `on_event` fails, `work` is stopped at
/// its next progress call (unwound from there, the way a panic would be) and, once it has
/// ended, the failure comes back as [`TrainStop::Stopped`]; what `work` wrote until then stays
/// (a reproduction resumes from it).
pub fn run_with_progress<T: Send, E>(
    work: impl FnOnce(&dyn Progress) -> Result<T> + Send,
    mut on_event: impl FnMut(Option<ProgressEvent>) -> std::result::Result<(), E>,
) -> std::result::Result<T, TrainStop<E>> {
    let (events, rx) = mpsc::channel();
    let progress = ChannelProgress { events, stop: AtomicBool::new(false) };
    let mut stopped: Option<E> = None;
    let outcome = std::thread::scope(|scope| {
        let progress = &progress;
        let worker = scope.spawn(move || catch_unwind(AssertUnwindSafe(|| work(progress))));
        let mut deliver = |event: Option<ProgressEvent>, stopped: &mut Option<E>| {
            if stopped.is_none() {
                if let Err(e) = on_event(event) {
                    *stopped = Some(e);
                    progress.stop.store(true, Ordering::SeqCst);
                }
            }
        };
        loop {
            match rx.recv_timeout(PROGRESS_TICK) {
                Ok(event) => deliver(Some(event), &mut stopped),
                Err(_) if worker.is_finished() => break,
                Err(_) => deliver(None, &mut stopped),
            }
        }
        // What the work reported just before it ended.
        while let Ok(event) = rx.try_recv() {
            deliver(Some(event), &mut stopped);
        }
        worker.join().expect("the worker's panics are caught")
    });
    match (outcome, stopped) {
        (_, Some(e)) => Err(TrainStop::Stopped(e)),
        (Ok(Ok(v)), None) => Ok(v),
        (Ok(Err(e)), None) => Err(TrainStop::Lab(e)),
        (Err(payload), None) => resume_unwind(payload),
    }
}

/// Where the reproduction `options` describes writes: its `out`, else
/// `runs/reproduce/<profile name>` (as [`safeswim_lab::reproduce::reproduce`] chooses).
pub fn reproduce_root(options: &ReproduceOptions) -> Result<PathBuf> {
    if let Some(out) = &options.out {
        return Ok(out.clone());
    }
    let profile = match &options.profile {
        ProfileChoice::Named(name) => Profile::named(name)?,
        ProfileChoice::File(f) => Profile::load(f)?,
    };
    Ok(PathBuf::from("runs/reproduce").join(profile.name))
}

/// Removes the leases (`sweep_task.json`) that this process left on the training runs under
/// `root`, and returns how many. A run stopped by unwinding out of its progress call never
/// releases its lease, and a lease of a live process looks like a task still training: a rerun
/// from the same process (Python's, after Ctrl-C) would skip those runs for two minutes
/// ([`safeswim_lab::sweep::state::STALE_AFTER`]). Without the lease the run is *interrupted*,
/// and the rerun resumes it from its checkpoint, as after a killed process. Call it only once
/// this process trains nothing under `root` any more.
pub fn release_own_leases(root: &Path) -> usize {
    fn walk(dir: &Path, depth: usize, me: &(u32, String), released: &mut usize) {
        if let Some(lease) = state::read_lease(dir) {
            if lease.state == state::LeaseState::Running
                && (lease.pid, &lease.host) == (me.0, &me.1)
                && std::fs::remove_file(dir.join(state::LEASE)).is_ok()
            {
                *released += 1;
            }
        }
        if depth == 0 {
            return;
        }
        for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                walk(&entry.path(), depth - 1, me, released);
            }
        }
    }
    let mut released = 0;
    walk(root, 3, &(std::process::id(), state::host_name()), &mut released);
    released
}

/// The observation whose [`Observation::to_array`] is `a` (the channels of
/// [`safeswim_core::OBS_CHANNELS`]; the wrench's unobserved `fy`, `mx`, `mz` are zero, which
/// nothing downstream of the array reads).
pub fn observation_from_array(a: &[f64; OBS_DIM]) -> Observation {
    Observation {
        joints: JointState { angle: JointPair::new(a[0], a[1]), velocity: JointPair::new(a[2], a[3]) },
        phase: [a[4], a[5]],
        wrench: Wrench { fx: a[6], fz: a[7], my: a[8], ..Wrench::default() },
    }
}

/// The parameters of the env a run trained in: its `params.toml` with the phase clock and the
/// reset pose of its `run.json` (what [`safeswim_lab::learning::make_env`] sets on the
/// simulator).
pub fn run_env_params(params: &TowingTankParams, info: &RunInfo) -> Result<TowingTankParams> {
    let mut p = params.clone();
    p.observation.phase_clock_hz = info.phase_clock_hz;
    p.reset = info.reset_pose;
    p.validate().context("the run's environment")?;
    Ok(p)
}

/// A trained run's policy in inference mode, with what is needed to act in its env.
pub struct TrainedPolicy {
    root: PathBuf,
    info: RunInfo,
    config: PpoConfig,
    env_params: TowingTankParams,
    runner: PolicyRunner,
}

impl TrainedPolicy {
    /// Loads the policy of the run in `run_dir` from its last checkpoint.
    pub fn load(run_dir: &Path) -> Result<Self> {
        let dir = RunDir::at(run_dir);
        let info = dir.read_info()?;
        let config = dir.read_config()?;
        let params = dir.read_params()?;
        let checkpoint = dir.checkpoint();
        let model = ModelSnapshot::load(&checkpoint)
            .with_context(|| format!("loading the checkpoint {}", checkpoint.display()))?;
        let runner = model.runner()?;
        let env_params = run_env_params(&params, &info)?;
        Ok(TrainedPolicy { root: run_dir.to_path_buf(), info, config, env_params, runner })
    }

    /// The run directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The run's `run.json`.
    pub fn info(&self) -> &RunInfo {
        &self.info
    }

    /// The run's learner configuration.
    pub fn config(&self) -> &PpoConfig {
        &self.config
    }

    /// The parameters of the env the run trained in (see [`run_env_params`]).
    pub fn env_params(&self) -> &TowingTankParams {
        &self.env_params
    }

    /// Starts a new episode: clears the policy's context window (its KV cache).
    pub fn reset(&mut self) {
        self.runner.reset();
    }

    /// The mean action for the observation `obs` ([`Observation::to_array`] order), each value
    /// clipped to `[-1, 1]`: the action `eval` steps the env with. Feeds `obs` into the
    /// context window, so call it once per control step.
    pub fn act(&mut self, obs: &[f64; OBS_DIM]) -> Result<[f64; ACT_DIM]> {
        let a = self.runner.mean_action(&observation_from_array(obs))?;
        Ok(a.map(|v| v.clamp(-1.0, 1.0)))
    }

    /// The episode-level cycle and cost `eval` reports for an episode with lift `fz` and joint
    /// commands `commands` (one per step): the run's cycle detection and fallback period.
    pub fn episode_cost(&self, fz: &[f64], commands: &[JointPair]) -> EpisodeCost {
        CostModel::new(self.config.cycle_detection, self.config.fallback_period_steps).evaluate(fz, commands)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tank::{TankConfig, TankCore};
    use safeswim_core::Env;
    use safeswim_lab::train::TrainPlan;

    #[test]
    fn an_observation_round_trips_through_its_array() {
        let a = [0.1, -0.2, 0.3, -0.4, 0.5, 0.866, -1.25, 2.5, 0.0625];
        assert_eq!(observation_from_array(&a).to_array(), a);
        let mut env = TankCore::new(TankConfig::new(TowingTankParams::default())).unwrap();
        env.reset(4).unwrap();
        let obs = env.step([0.3, -0.7]).unwrap().obs;
        assert_eq!(observation_from_array(&obs).to_array(), obs);
    }

    #[test]
    fn unknown_presets_are_refused_by_name() {
        let e = train_spec("acppo", 0, None, vec![], TrainFiles::default()).unwrap_err();
        assert_eq!(e.kind(), safeswim_lab::error::ErrorKind::Invalid);
        assert!(e.chain().contains("unknown preset \"acppo\""), "{}", e.chain());
        let s = train_spec("cppo-pid", 2, Some(5), vec!["gamma=0.9".into()], TrainFiles::default()).unwrap();
        assert_eq!((s.preset, s.seed, s.episodes), (Preset::CppoPid, 2, Some(5)));
        assert_eq!(s.start, StartFiles::default());
    }

    /// Progress from worker threads reaches the caller's thread in order per thread; a failing
    /// callback stops the work at its next progress call and comes back as `Stopped`.
    #[test]
    fn progress_from_worker_threads_reaches_the_caller_which_may_stop_the_work() {
        use rayon::prelude::*;
        let caller = std::thread::current().id();
        let mut seen = Vec::new();
        let done = run_with_progress(
            |p| {
                p.start(40);
                (0..40).into_par_iter().for_each(|_| p.advance(1));
                p.message("half");
                p.finish();
                Ok(7)
            },
            |e| {
                assert_eq!(std::thread::current().id(), caller);
                seen.extend(e);
                Ok::<(), ()>(())
            },
        );
        assert!(matches!(done, Ok(7)));
        assert_eq!(seen.first(), Some(&ProgressEvent::Start(40)));
        assert_eq!(seen.iter().filter(|e| **e == ProgressEvent::Advance(1)).count(), 40);
        assert_eq!(&seen[41..], [ProgressEvent::Message("half".into()), ProgressEvent::Finish]);

        let reached = AtomicBool::new(false);
        let mut calls = 0;
        let stopped = run_with_progress(
            |p| {
                for i in 0..1000 {
                    p.set_position(i);
                    std::thread::sleep(Duration::from_millis(1));
                }
                reached.store(true, Ordering::SeqCst);
                Ok(())
            },
            |e| {
                calls += 1;
                match e {
                    Some(ProgressEvent::Position(3)) => Err("stop"),
                    _ => Ok(()),
                }
            },
        );
        assert!(matches!(stopped, Err(TrainStop::Stopped("stop"))));
        assert!(!reached.load(Ordering::SeqCst), "the work ran on after the stop");
        assert!(calls >= 4);

        // A failure of the work itself, and the ticks while nothing is reported.
        let mut ticks = 0;
        let failed = run_with_progress(
            |_| -> Result<()> {
                std::thread::sleep(PROGRESS_TICK * 3);
                Err(LabError::invalid("no"))
            },
            |e| {
                ticks += usize::from(e.is_none());
                Ok::<(), ()>(())
            },
        );
        assert!(matches!(failed, Err(TrainStop::Lab(e)) if e.chain() == "no"));
        assert!(ticks >= 1);
    }

    #[test]
    fn only_this_process_running_leases_are_released() {
        let tmp = tempfile::tempdir().unwrap();
        let lease = |dir: &str, pid: u32, failed: bool| {
            let d = tmp.path().join("train").join(dir);
            std::fs::create_dir_all(&d).unwrap();
            let l = state::Lease {
                state: if failed { state::LeaseState::Failed } else { state::LeaseState::Running },
                host: state::host_name(),
                pid,
                token: 1,
                via: "local".into(),
                started: 0.0,
                heartbeat: state::unix_now(),
                error: None,
            };
            std::fs::write(d.join(state::LEASE), serde_json::to_string(&l).unwrap()).unwrap();
            d
        };
        let me = std::process::id();
        let (mine, failed, other) = (lease("a-s0", me, false), lease("b-s0", me, true), lease("c-s0", 1, false));
        assert!(matches!(state::status(&mine, state::STALE_AFTER), state::Status::Running { .. }));
        assert_eq!(release_own_leases(tmp.path()), 1);
        assert!(matches!(state::status(&mine, state::STALE_AFTER), state::Status::Pending));
        assert!(failed.join(state::LEASE).exists() && other.join(state::LEASE).exists());
        let named =
            ReproduceOptions { profile: ProfileChoice::Named("quick".into()), out: None, threads: 0, params: None };
        assert_eq!(reproduce_root(&named).unwrap(), Path::new("runs/reproduce/quick"));
        let out = ReproduceOptions { out: Some("x".into()), ..named };
        assert_eq!(reproduce_root(&out).unwrap(), Path::new("x"));
    }

    /// A tiny run from scratch: 48-step episodes, a small network.
    fn plan(out: &Path, episodes: u64) -> TrainPlan {
        let mut params = TowingTankParams::default();
        params.timing.episode_steps = 48;
        let mut config = Preset::AcppoPidNoIl.apply(PpoConfig::default());
        config.episodes = episodes;
        config.seed = 5;
        config.network.d_model = 16;
        config.network.d_ff = 32;
        config.network.head_hidden = 16;
        config.network.n_heads = 2;
        config.validate().unwrap();
        TrainPlan {
            preset: Preset::AcppoPidNoIl,
            config,
            params,
            phase_clock_hz: 0.45,
            reset_pose: JointPair::new(0.9, 1.5),
            il: None,
            rig: None,
            out: out.to_path_buf(),
        }
    }

    /// A run stopped by its callback after episode 1 and resumed ends where a straight run ends;
    /// the trained policy stepped through the Python env's core reproduces `eval`'s rollout.
    #[test]
    fn a_stopped_run_resumes_and_its_policy_acts_as_eval_does() {
        let tmp = tempfile::tempdir().unwrap();
        let straight = tmp.path().join("straight");
        let mut s = Session::start(&plan(&straight, 3)).unwrap();
        s.set_threads(1).unwrap();
        run_session::<()>(&mut s, |_| Ok(())).unwrap();

        let stopped = tmp.path().join("stopped");
        let mut s = Session::start(&plan(&stopped, 3)).unwrap();
        let mut seen = Vec::new();
        let r = run_session(&mut s, |log| {
            seen.push(log.episode);
            if log.episode == 1 {
                Err("stop")
            } else {
                Ok(())
            }
        });
        assert!(matches!(r, Err(TrainStop::Stopped("stop"))));
        assert_eq!((seen, s.episode()), (vec![0, 1], 2));
        drop(s);
        let mut s = Session::resume(&stopped, None).unwrap();
        run_session::<()>(&mut s, |_| Ok(())).unwrap();
        let read = |d: &Path| std::fs::read(d.join("checkpoint.ckpt")).unwrap();
        assert!(read(&straight) == read(&stopped), "the resumed run's checkpoint differs");

        let (_, _, report) = safeswim_lab::eval::evaluate_run(&straight, 2, 9, None).unwrap();
        let mut policy = TrainedPolicy::load(&straight).unwrap();
        // The Python env's core, built from the policy's parameters as `Policy.make_env` builds
        // it (their TOML text), against the lab's env for `eval`.
        let text = policy.env_params().to_toml_string();
        let params = TowingTankParams::from_toml_str(&text, "env").unwrap();
        assert_eq!(&params, policy.env_params());
        let mut lab_env = safeswim_lab::learning::make_env(
            &policy.env_params().clone(),
            policy.info().phase_clock_hz,
            policy.info().reset_pose,
        )
        .unwrap();
        for (i, rollout) in report.rollouts.iter().enumerate() {
            let seed = safeswim_learn::eval::eval_env_seed(9, i);
            assert_eq!(rollout.env_seed, seed);
            let mut env = TankCore::new(TankConfig::new(params.clone())).unwrap();
            policy.reset();
            let mut obs = env.reset(seed).unwrap();
            assert_eq!(obs, lab_env.reset(seed).unwrap().to_array(), "rollout {i}: reset");
            let (mut reward, mut fz, mut commands) = (0.0, vec![], vec![]);
            loop {
                let a = policy.act(&obs).unwrap();
                let s = env.step(a).unwrap();
                assert_eq!(s.obs, lab_env.step(JointPair::new(a[0], a[1])).unwrap().observation.to_array());
                reward += s.reward;
                fz.push(s.filtered[2]);
                commands.push(JointPair::new(s.command[0], s.command[1]));
                obs = s.obs;
                if s.truncated || s.terminated {
                    break;
                }
            }
            let cost = policy.episode_cost(&fz, &commands);
            assert_eq!(fz.len(), rollout.steps);
            assert_eq!(reward, rollout.episode_reward, "rollout {i}: reward");
            assert_eq!(cost.average(), rollout.average_cost, "rollout {i}: average cost");
            assert_eq!(cost.period_steps, rollout.cycle_length, "rollout {i}: cycle");
        }
    }
}
