//! End-to-end behaviour of the training loop on the tiny oscillator env (tests/common): every
//! preset runs; same seed → same numbers; a resumed run equals an uninterrupted one bit for bit;
//! corrupt checkpoints are errors; imitation clones the demonstrations; several constraints each
//! get their own multiplier, and one that only monitors changes nothing.

mod common;

use common::{demonstrations, NoEffort, Oscillator, Push};
use safeswim_learn::checkpoint;
use safeswim_learn::config::{CostHandling, PpoConfig, StepClip, UpdateEngine};
use safeswim_learn::constraint::{ConstraintConfig, CostSignal};
use safeswim_learn::eval::{evaluate, inference_episode};
use safeswim_learn::imitation::imitate;
use safeswim_learn::log::EpisodeLog;
use safeswim_learn::model::ModelSnapshot;
use safeswim_learn::net_config::NetworkConfig;
use safeswim_learn::pid::{PidConfig, PidLagrangian};
use safeswim_learn::preset::Preset;
use safeswim_learn::rollout::CostModel;
use safeswim_learn::trainer::{periodic_eval_env_seed, Initialization, Trainer};
use safeswim_learn::LearnError;

const STEPS: usize = 60;

fn small_config(seed: u64) -> PpoConfig {
    let mut cfg = PpoConfig {
        seed,
        episodes: 4,
        epochs: 2,
        minibatch_steps: 30,
        cost_limit: 0.0,
        ep_warm: 1,
        // An evaluation after every episode: every log column is then finite and comparable.
        eval_every: 1,
        network: NetworkConfig {
            window: 8,
            d_model: 16,
            n_layers: 2,
            n_heads: 2,
            d_ff: 32,
            head_hidden: 16,
            max_seq_len: 128,
            ..NetworkConfig::default()
        },
        ..PpoConfig::default()
    };
    cfg.imitation.epochs = 3;
    cfg.imitation.chunk_steps = 30;
    cfg
}

fn model_for(cfg: &PpoConfig) -> ModelSnapshot {
    imitate(&demonstrations(2, STEPS), cfg).unwrap().0
}

fn trainer(cfg: PpoConfig) -> Trainer {
    let init = if cfg.il_init { Initialization::Imitation(Box::new(model_for(&cfg))) } else { Initialization::Scratch };
    Trainer::new(cfg, init).unwrap()
}

fn without_times(mut l: EpisodeLog) -> EpisodeLog {
    l.time_rollout_s = 0.0;
    l.time_update_s = 0.0;
    l
}

fn run(t: &mut Trainer, env: &mut Oscillator, n: usize) -> Vec<EpisodeLog> {
    (0..n).map(|_| without_times(t.run_episode(env).unwrap())).collect()
}

#[test]
fn every_preset_trains_and_logs_finite_numbers() {
    for p in Preset::ALL {
        let cfg = p.apply(small_config(1));
        let mut env = Oscillator::new(STEPS);
        let mut t = trainer(cfg.clone());
        let logs = run(&mut t, &mut env, 3);
        let pid = cfg.cost_handling == CostHandling::Lagrangian;
        for l in &logs {
            for (name, v) in l.columns() {
                // The PID's terms exist only where a PID runs; NaN elsewhere.
                if ["PID/P", "PID/I", "PID/D"].contains(&name.as_str()) {
                    assert_eq!(v.is_finite(), pid, "{p}: {name} = {v}");
                    continue;
                }
                assert!(v.is_finite(), "{p}: {name} = {v}");
            }
            assert_eq!(l.ep_len, STEPS);
            assert!(l.lagrange_multiplier >= 0.0);
            assert!((l.ep_avg_cost * STEPS as f64 - l.ep_cost).abs() < 1e-9);
        }
        // With d = 0 every episode violates: the Lagrangian presets must raise λ.
        if cfg.cost_handling == CostHandling::Lagrangian {
            assert!(logs[2].lagrange_multiplier > 0.0, "{p}: λ stayed 0");
        } else {
            assert!(logs.iter().all(|l| l.lagrange_multiplier == 0.0), "{p}");
        }
        assert_eq!(t.episode(), 3);
    }
}

/// Every knob a preset sets shows in its logs, so a knob wired to nothing fails here: the cycle
/// loss is non-zero exactly when it is on, the widened upper clip bound covers no step under
/// the symmetric clip, every step under the fixed high clip and some but never all steps under
/// the conditional one (none before `ep_warm` = 1 episode), and the penalty changes what PPO
/// learns.
#[test]
fn every_preset_knob_shows_in_the_logs() {
    let mut ppo_returns = None;
    for p in Preset::ALL {
        let k = p.knobs();
        let logs = run(&mut trainer(p.apply(small_config(11))), &mut Oscillator::new(STEPS), 3);
        assert_eq!(logs.iter().any(|l| l.loss_cycle != 0.0), k.cycle_loss, "{p}: Loss/Loss_cycle");
        assert!(logs.iter().all(|l| l.loss_cycle == 0.0) || k.cycle_loss, "{p}");
        let high: Vec<f64> = logs.iter().map(|l| l.high_clip_fraction).collect();
        match k.step_clip {
            StepClip::Symmetric => assert!(high.iter().all(|&h| h == 0.0), "{p}: {high:?}"),
            StepClip::FixedHigh => assert!(high.iter().all(|&h| h == 1.0), "{p}: {high:?}"),
            StepClip::Conditional => {
                assert_eq!(high[0], 0.0, "{p}: no widening before ep_warm");
                assert!(high.iter().all(|&h| h < 1.0) && high.iter().any(|&h| h > 0.0), "{p}: {high:?}");
            }
        }
        let returns: Vec<f64> = logs.iter().map(|l| l.ep_ret).collect();
        match p {
            Preset::Ppo => ppo_returns = Some(returns),
            Preset::PpoPenalty => {
                let ppo = ppo_returns.as_ref().expect("ppo runs first in Preset::ALL");
                // Same seed, same first rollout; the penalised advantages then move the policy
                // elsewhere.
                assert_eq!(returns[0], ppo[0]);
                assert_ne!(returns[1..], ppo[1..], "the penalty changed nothing");
            }
            _ => {}
        }
    }
}

/// PPO from scratch on a task with a known answer (the reward is the hip action itself): the
/// return must rise. Every other test would pass with the surrogate's or the advantage's sign
/// flipped; this one would not.
#[test]
fn ppo_learns_a_toy_task_its_return_rises() {
    let mut cfg = Preset::Ppo.apply(small_config(3));
    cfg.il_init = false;
    cfg.episodes = 12;
    cfg.epochs = 4;
    cfg.eval_every = 0;
    // Exploration wide enough to find the gradient from scratch, and steps large enough to
    // follow it within a dozen episodes.
    cfg.network.log_std_init = -1.0;
    cfg.actor_lr = 2e-3;
    let mut t = Trainer::new(cfg, Initialization::Scratch).unwrap();
    let mut env = Push(Oscillator::new(STEPS));
    let returns: Vec<f64> = (0..12).map(|_| t.run_episode(&mut env).unwrap().ep_ret).collect();
    let first = returns[..3].iter().sum::<f64>() / 3.0;
    let last = returns[9..].iter().sum::<f64>() / 3.0;
    // The best return is STEPS (full hip action every step); a learner must close a good part
    // of the gap from where it started.
    assert!(last > first + 0.25 * (STEPS as f64 - first), "returns did not rise: {returns:?}");
}

#[test]
fn same_seed_same_numbers_and_another_seed_other_numbers() {
    let cfg = small_config(7);
    let a = run(&mut trainer(cfg.clone()), &mut Oscillator::new(STEPS), 3);
    let b = run(&mut trainer(cfg.clone()), &mut Oscillator::new(STEPS), 3);
    assert_eq!(a, b);
    let c = run(&mut trainer(small_config(8)), &mut Oscillator::new(STEPS), 3);
    assert_ne!(a, c);
}

/// Trains 4 episodes straight, and 2 + 2 with a checkpoint and a resume in between, on `engine`.
fn resume_equals_the_uninterrupted_run(engine: UpdateEngine) {
    resume_equals_the_uninterrupted_run_of(PpoConfig { update_engine: engine, ..small_config(3) });
}

fn resume_equals_the_uninterrupted_run_of(cfg: PpoConfig) {
    let engine = cfg.update_engine;
    let dir = tempfile::tempdir().unwrap();
    let (full_ckpt, half_ckpt) = (dir.path().join("full.safetensors"), dir.path().join("half.safetensors"));

    let mut full = trainer(cfg.clone());
    let mut env = Oscillator::new(STEPS);
    let logs_full = run(&mut full, &mut env, 4);
    full.save_checkpoint(&full_ckpt).unwrap();

    let mut first = trainer(cfg);
    let mut env = Oscillator::new(STEPS);
    let mut logs_resumed = run(&mut first, &mut env, 2);
    first.save_checkpoint(&half_ckpt).unwrap();
    drop(first);
    let mut resumed = Trainer::resume(&half_ckpt).unwrap();
    assert_eq!(resumed.episode(), 2);
    let want = if engine == UpdateEngine::Burn { "burn" } else { "native" };
    assert_eq!((full.update_engine(), resumed.update_engine()), (want, want));
    let mut env = Oscillator::new(STEPS);
    logs_resumed.extend(run(&mut resumed, &mut env, 2));
    assert_eq!(logs_full, logs_resumed);

    resumed.save_checkpoint(&half_ckpt).unwrap();
    let a = checkpoint::read(&full_ckpt).unwrap();
    let b = checkpoint::read(&half_ckpt).unwrap();
    assert_eq!(a.tensors, b.tensors, "weights or optimiser moments differ");
    assert_eq!(a.state, b.state, "PID, RNG, normaliser or counters differ");
}

#[test]
fn resumed_run_equals_the_uninterrupted_run_bit_for_bit() {
    resume_equals_the_uninterrupted_run(UpdateEngine::Native);
}

#[test]
fn resume_is_bit_exact_on_the_burn_engine_too() {
    resume_equals_the_uninterrupted_run(UpdateEngine::Burn);
}

/// A further constraint on the oscillator's actuator load (`τ_rms/τ_stall = 0.5·|θ̇|`).
fn load(limit: f64, pid: Option<PidConfig>) -> ConstraintConfig {
    ConstraintConfig { name: "load".into(), signal: CostSignal::TorqueRms, limit, pid }
}

#[test]
fn a_resumed_run_with_two_constraints_equals_the_uninterrupted_one_on_both_engines() {
    for engine in [UpdateEngine::Native, UpdateEngine::Burn] {
        let cfg = PpoConfig { update_engine: engine, constraints: vec![load(0.05, None)], ..small_config(4) };
        resume_equals_the_uninterrupted_run_of(cfg);
    }
}

/// Each constraint's λ is exactly what a scalar PID controller of its own gains makes of that
/// constraint's episode costs alone.
#[test]
fn the_vector_pid_equals_a_scalar_pid_run_per_constraint() {
    let gains = PidConfig { kp: 3.0, ki: 0.7, kd: 0.1, alpha_p: 0.5, d_delay: 2, ..PidConfig::default() };
    let cfg = PpoConfig { episodes: 5, constraints: vec![load(0.01, Some(gains))], ..small_config(6) };
    let logs = run(&mut trainer(cfg.clone()), &mut Oscillator::new(STEPS), 5);
    let (mut lift, mut load) = (PidLagrangian::new(cfg.pid), PidLagrangian::new(gains));
    for l in &logs {
        let [a, b] = &l.constraints[..] else { panic!("two constraints logged") };
        assert_eq!((a.name.as_str(), b.name.as_str()), ("lift", "load"));
        assert_eq!(a.ep_avg_cost, l.ep_avg_cost);
        assert_eq!(a.lagrange_multiplier, lift.update(a.ep_avg_cost, cfg.cost_limit).unwrap().lambda);
        assert_eq!(b.lagrange_multiplier, load.update(b.ep_avg_cost, 0.01).unwrap().lambda);
        assert_eq!(a.lagrange_multiplier, l.lagrange_multiplier);
        assert!(b.ep_avg_cost > 0.01, "the load limit is violated, so its λ must move");
    }
    assert!(logs.last().unwrap().constraints[1].lagrange_multiplier > 0.0);
}

/// A constraint with limit ∞ only monitors: its cost is logged, its λ stays 0 and the policy,
/// the reward critic and the lift's cost critic come out bit for bit as without it.
#[test]
fn a_constraint_with_an_infinite_limit_leaves_training_identical() {
    let base = small_config(9);
    let monitored = PpoConfig { constraints: vec![load(f64::INFINITY, None)], ..base.clone() };
    let active = PpoConfig { constraints: vec![load(0.0, None)], ..base.clone() };
    let mut t0 = trainer(base);
    let mut t1 = trainer(monitored);
    let a = run(&mut t0, &mut Oscillator::new(STEPS), 4);
    let b = run(&mut t1, &mut Oscillator::new(STEPS), 4);
    // Every column but the cost critics' summed loss and the per-constraint ones is equal.
    let training = |l: &EpisodeLog| EpisodeLog { loss_cost_critic: 0.0, constraints: Vec::new(), ..l.clone() };
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(training(x), training(y));
        assert_eq!(y.constraints[1].lagrange_multiplier, 0.0);
        assert!(y.constraints[1].pid_error.is_nan());
        assert!(y.constraints[1].ep_avg_cost > 0.0, "the monitored cost is still measured");
    }
    let (m0, m1) = (t0.model().agent, t1.model().agent);
    let named = |a: &safeswim_learn::agent::Agent| a.to_named();
    let (n0, n1) = (named(&m0), named(&m1));
    let lift_critic = n0.keys().filter(|k| k.starts_with("cost_critic.")).count();
    assert_eq!(n1.len(), n0.len() + lift_critic, "one more critic, of the lift critic's size");
    for (k, v) in &n0 {
        assert_eq!(Some(v), n1.get(k), "{k}");
    }
    // The knob is live: the same constraint with a limit that binds changes the training.
    let c = run(&mut trainer(active), &mut Oscillator::new(STEPS), 4);
    assert!(c[3].constraints[1].lagrange_multiplier > 0.0);
    assert_ne!(training(&a[3]), training(&c[3]));
}

#[test]
fn an_effort_constraint_on_an_env_without_effort_is_a_clear_error() {
    let cfg = PpoConfig { constraints: vec![load(0.2, None)], ..small_config(2) };
    let mut t = trainer(cfg);
    let e = t.run_episode(&mut NoEffort(Oscillator::new(STEPS))).unwrap_err().to_string();
    assert!(e.contains("\"load\"") && e.contains("torque_rms") && e.contains("no motor effort"), "{e}");
    // The lift-only run needs no effort.
    trainer(small_config(2)).run_episode(&mut NoEffort(Oscillator::new(STEPS))).unwrap();
}

/// The periodic evaluation is the mean-action episode of the policy just updated, on its own
/// seed stream, and leaves the training it interleaves with untouched.
#[test]
fn periodic_evaluation_is_the_mean_action_episode_and_changes_no_training_number() {
    // Bits, so that a NaN (the closure of a cycle longer than these short episodes) compares.
    let training_columns = |l: &EpisodeLog| {
        l.columns()
            .into_iter()
            .filter(|(k, _)| !k.starts_with("Eval/"))
            .map(|(k, v)| (k, v.to_bits()))
            .collect::<Vec<_>>()
    };
    let quiet = PpoConfig { eval_every: 0, ..small_config(5) };
    let every_2 = PpoConfig { eval_every: 2, ..small_config(5) };
    let a = run(&mut trainer(quiet), &mut Oscillator::new(STEPS), 4);
    let mut t = trainer(every_2.clone());
    let mut env = Oscillator::new(STEPS);
    let mut b = Vec::new();
    for k in 0..4u64 {
        let log = without_times(t.run_episode(&mut env).unwrap());
        if (k + 1) % 2 == 0 {
            // An independent evaluation of the model as it stands after this update.
            let trace = inference_episode(
                &mut t.model().runner().unwrap(),
                &mut Oscillator::new(STEPS),
                periodic_eval_env_seed(5, k),
            )
            .unwrap();
            let cost = CostModel::new(every_2.cycle_detection, every_2.fallback_period_steps)
                .evaluate(&trace.fz, &trace.commands);
            assert_eq!(log.eval_ep_ret, trace.episode_reward, "episode {k}");
            assert_eq!(log.eval_ep_cost, cost.total());
            assert_eq!(log.eval_ep_avg_cost, cost.average());
        } else {
            assert!(log.eval_ep_ret.is_nan() && log.eval_ep_cost.is_nan() && log.eval_ep_avg_cost.is_nan());
        }
        b.push(log);
    }
    for (x, y) in a.iter().zip(&b) {
        assert!(x.eval_ep_ret.is_nan());
        assert_eq!(training_columns(x), training_columns(y));
    }
}

#[test]
fn corrupt_or_wrong_checkpoints_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("c.safetensors");
    let cfg = small_config(4);
    let mut t = trainer(cfg.clone());
    run(&mut t, &mut Oscillator::new(STEPS), 1);
    t.save_checkpoint(&p).unwrap();
    let bytes = std::fs::read(&p).unwrap();
    for cut in [0, 7, 100, bytes.len() / 2, bytes.len() - 3] {
        std::fs::write(&p, &bytes[..cut]).unwrap();
        assert!(matches!(Trainer::resume(&p), Err(LearnError::Checkpoint { .. })), "cut at {cut}");
    }
    assert!(matches!(Trainer::resume(&dir.path().join("missing")), Err(LearnError::Io { .. })));
    // An imitation checkpoint is a model, not a resumable run.
    model_for(&cfg).save(&p, serde_json::json!({})).unwrap();
    assert!(matches!(Trainer::resume(&p), Err(LearnError::Checkpoint { .. })));
    // A model whose architecture differs from the config is refused.
    let mut other = cfg.clone();
    other.network.d_ff = 24;
    let e = Trainer::new(other, Initialization::Imitation(Box::new(ModelSnapshot::load(&p).unwrap()))).unwrap_err();
    assert!(e.to_string().contains("network"), "{e}");
}

#[test]
fn imitation_clones_the_demonstrations_and_round_trips_through_a_file() {
    let mut cfg = small_config(5);
    cfg.imitation.epochs = 60;
    let demos = demonstrations(2, STEPS);
    let (model, report) = imitate(&demos, &cfg).unwrap();
    let first = report.bc_loss[0];
    let last = *report.bc_loss.last().unwrap();
    assert!(last < 0.2 * first, "BC loss {first} → {last}");

    // The runner reproduces the demonstrated actions from the demonstrated observations.
    let mut runner = model.runner().unwrap();
    let d = &demos.demos[0];
    let mut err = 0.0;
    for (o, a) in d.observations.iter().zip(&d.actions) {
        let obs = observation(o);
        let m = runner.mean_action(&obs).unwrap();
        err += (m[0] - a[0]).powi(2) + (m[1] - a[1]).powi(2);
    }
    let mse = err / (2.0 * d.steps() as f64);
    assert!(mse < 2.0 * last + 1e-3, "runner MSE {mse} vs training loss {last}");

    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("il.safetensors");
    model.save(&p, serde_json::to_value(&report).unwrap()).unwrap();
    let back = ModelSnapshot::load(&p).unwrap();
    assert_eq!(back.agent.to_named(), model.agent.to_named());
    assert_eq!(back.normalizer, model.normalizer);
    let mut r2 = back.runner().unwrap();
    runner.reset();
    for o in d.observations.iter().take(20) {
        assert_eq!(runner.mean_action(&observation(o)).unwrap(), r2.mean_action(&observation(o)).unwrap());
    }
}

fn observation(o: &[f64; 9]) -> safeswim_core::Observation {
    use safeswim_core::{JointPair, JointState, Observation, Wrench};
    Observation {
        joints: JointState { angle: JointPair::new(o[0], o[1]), velocity: JointPair::new(o[2], o[3]) },
        phase: [o[4], o[5]],
        wrench: Wrench { fx: o[6], fz: o[7], my: o[8], ..Wrench::ZERO },
    }
}

#[test]
fn evaluation_uses_the_mean_action_and_is_reproducible() {
    let cfg = small_config(6);
    let model = model_for(&cfg);
    let mut env = Oscillator::new(STEPS);
    let a = evaluate(&mut model.runner().unwrap(), &mut env, 3, 42, cfg.cycle_detection, 40).unwrap();
    let b = evaluate(&mut model.runner().unwrap(), &mut env, 3, 42, cfg.cycle_detection, 40).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.rollouts.len(), 3);
    assert!(a.rollouts.iter().all(|r| r.steps == STEPS));
    // Different env seeds give different noise, hence (slightly) different rewards.
    assert!(a.reward_std > 0.0);
}

#[test]
fn training_refuses_an_env_of_another_action_scale() {
    let mut cfg = small_config(2);
    cfg.il_init = true;
    let mut model = model_for(&cfg);
    if let Some(f) = model.frame.as_mut() {
        f.max_step_rad *= 2.0;
    }
    let mut t = Trainer::new(cfg, Initialization::Imitation(Box::new(model))).unwrap();
    assert!(matches!(t.run_episode(&mut Oscillator::new(STEPS)), Err(LearnError::EnvSpec(_))));
}

/// FNV-1a over the bits of every training number of the logs (the columns of commit 0891020)
/// and of the final weights.
fn digest(logs: &[EpisodeLog], t: &Trainer) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |x: u64| {
        for b in x.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for l in logs {
        for (k, v) in l.columns() {
            let added_since = [
                "Metrics/CycleLengthRaw",
                "Metrics/CycleConfidence",
                "Metrics/CycleClosure",
                "Eval/CycleLength",
                "PID/P",
                "PID/I",
                "PID/D",
                "Train/KLMax",
                "Train/LargeKLShare",
                "Train/StoppedEarly",
                "Train/LR",
            ];
            if !k.starts_with("Time/") && !added_since.contains(&k.as_str()) {
                eat(v.to_bits());
            }
        }
    }
    for (_, t) in t.model().agent.to_named() {
        for v in t.data {
            eat(v.to_bits() as u64);
        }
    }
    h
}

/// The single-constraint run is the trainer's from before several constraints existed, bit for
/// bit: the digests were computed by this same test with the code of commit 0891020 (the last
/// one before `[[constraints]]`), on both engines. The learner's later fixes are undone by the
/// overrides the reproduction's "old learner" uses (its `[fixes]` stage), so this also shows
/// that those overrides give the old learner exactly. Imitation ran on burn then; the initial
/// model is imitated on burn here too, whichever engine trains (the native imitation rounds
/// differently and has its own tests, `tests/native_imitation.rs`). The native digest was
/// taken again, both of them, when the native engine's `exp`, `tanh` and softmax became
/// polynomials with fixed-order lane sums (docs/decisions.md, "Vectorised exp and tanh"): that
/// rounds differently from libm, and the rollouts' control steps run on the native step on
/// either update engine, so from then on both digests are that code's, not commit 0891020's
/// bit for bit.
#[test]
fn the_single_constraint_run_is_bit_identical_to_the_trainer_before_several_constraints() {
    for (engine, want) in
        [(UpdateEngine::Native, 0x5744_357f_8c70_690a_u64), (UpdateEngine::Burn, 0x186f_eba3_49aa_17a2)]
    {
        // The cycle rule of that time, and only the columns it logged.
        let mut cfg = PpoConfig {
            update_engine: engine,
            cycle_clip: safeswim_learn::config::CycleClip::Literal,
            kl_stop: safeswim_learn::config::KlStop::Epoch,
            policy_std: safeswim_learn::config::PolicyStd::Learned,
            actor_lr_schedule: safeswim_learn::config::LrSchedule::Constant,
            ..small_config(3)
        };
        cfg.pid = safeswim_learn::pid::PidConfig {
            kp: 1.0,
            ki: 0.2,
            kd: 0.5,
            anti_windup: false,
            lambda_max: Some(1e9),
            ..cfg.pid
        };
        cfg.cycle_detection.method = safeswim_core::spectrum::CycleMethod::Fundamental;
        cfg.cycle_detection.half_cycle_lag = safeswim_core::cost::HalfCycleLag::Floor;
        let il = model_for(&PpoConfig { update_engine: UpdateEngine::Burn, ..cfg.clone() });
        let mut t = Trainer::new(cfg, Initialization::Imitation(Box::new(il))).unwrap();
        let logs = run(&mut t, &mut Oscillator::new(STEPS), 4);
        assert_eq!(digest(&logs, &t), want, "{engine:?}");
    }
}

/// The actor's schedule reaches the update: the first update is the constant rate's, the
/// logged rate follows `lr · (1 − k/E)`, and from the second update on the weights part ways.
#[test]
fn the_linear_actor_schedule_acts_from_the_second_update() {
    use safeswim_learn::config::LrSchedule;
    let weights = |t: &Trainer| -> Vec<f32> { t.model().agent.to_named().into_values().flat_map(|t| t.data).collect() };
    let base = small_config(5);
    let mut linear = trainer(PpoConfig { actor_lr_schedule: LrSchedule::Linear, ..base.clone() });
    let mut constant = trainer(PpoConfig { actor_lr_schedule: LrSchedule::Constant, ..base.clone() });
    let (mut env_l, mut env_c) = (Oscillator::new(STEPS), Oscillator::new(STEPS));
    let (first_l, first_c) = (run(&mut linear, &mut env_l, 1), run(&mut constant, &mut env_c, 1));
    assert_eq!(first_l, first_c);
    assert_eq!(weights(&linear), weights(&constant));
    let (rest_l, rest_c) = (run(&mut linear, &mut env_l, 3), run(&mut constant, &mut env_c, 3));
    for (k, (l, c)) in first_l.iter().chain(&rest_l).zip(first_c.iter().chain(&rest_c)).enumerate() {
        let left = (base.episodes - k as u64) as f64 / base.episodes as f64;
        assert!((l.actor_lr - base.actor_lr * left).abs() < 1e-15, "episode {k}: {}", l.actor_lr);
        assert_eq!(c.actor_lr, base.actor_lr, "episode {k}");
    }
    assert_ne!(weights(&linear), weights(&constant));
}
