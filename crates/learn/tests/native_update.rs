//! The native update engine against burn's autodiff, the reference: on the same weights and
//! segment, every preset's losses and every parameter's gradient agree to 1e-5 relative; a
//! whole update moves the weights the same way; and the engine's results do not depend on how
//! many threads it uses.

mod common;

use burn::tensor::{Tensor, TensorData};
use common::grads::{norm, rel_diff};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use safeswim_core::{ACT_DIM, OBS_DIM};
use safeswim_learn::agent::{training_device, Agent};
use safeswim_learn::config::PpoConfig;
use safeswim_learn::native::NativeEngine;
use safeswim_learn::nets::{collect_params, MaskCache, NamedTensor};
use safeswim_learn::ppo::{ppo_update, segment_gradients, upper_bounds, EpisodeBatch, Optimizers, UpdateSettings};
use safeswim_learn::Preset;
use std::collections::BTreeMap;

const T: usize = 150;

fn optimizers(cfg: &PpoConfig, agent: &Agent) -> Optimizers {
    Optimizers::new(cfg.adam, agent.cost_critic_count())
}

/// An agent with `costs` cost critics.
fn agent_with(cfg: &PpoConfig, seed: u64, costs: usize) -> Agent {
    Agent::new(&cfg.network, seed, &training_device()).with_cost_critics(&cfg.network, seed, costs, &training_device())
}

/// An episode whose old log-probabilities lie within ±0.35 of the current policy's, so that
/// ratios fall on both sides of both clip bounds, with advantages of both signs and some zeros.
fn episode(agent: &Agent, cfg: &PpoConfig, period: usize, seed: u64) -> EpisodeBatch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let dev = training_device();
    let obs: Vec<f32> = (0..(T + 1) * OBS_DIM).map(|_| rng.random_range(-1.5..1.5)).collect();
    let mut masks = MaskCache::new(cfg.network.bands(), &dev);
    let x = Tensor::<3>::from_data(TensorData::new(obs.clone(), [1, T + 1, OBS_DIM]), &dev);
    let mean = agent.policy.mean_sequence(x, &mut masks).narrow(1, 0, T).reshape([T, ACT_DIM]);
    let mean_v = mean.clone().into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
    let sigma = cfg.network.log_std_init.exp() as f32;
    let actions: Vec<f32> =
        mean_v.iter().map(|&m| m + sigma * Distribution::<f64>::sample(&StandardNormal, &mut rng) as f32).collect();
    let a = Tensor::<2>::from_data(TensorData::new(actions.clone(), [T, ACT_DIM]), &dev);
    let logp = agent.policy.log_prob(mean, a).into_data().convert::<f32>().try_to_vec::<f32>().unwrap();
    let logp_old = logp.iter().map(|&l| f64::from(l) + rng.random_range(-0.35..0.35)).collect();
    let advantages =
        (0..T).map(|t| if t % 7 == 3 { 0.0 } else { StandardNormal.sample(&mut rng) }).collect::<Vec<f64>>();
    let adv_r: Vec<f64> = (0..T).map(|_| rng.random_range(-1.0..1.0)).collect();
    let adv_c: Vec<f64> = (0..T).map(|_| rng.random_range(-1.0..1.0)).collect();
    let upper = upper_bounds(cfg.step_clip, cfg.clip_eps, cfg.clip_eps_hi, 20, cfg.ep_warm, &adv_r, &[&adv_c]);
    EpisodeBatch {
        observations: obs,
        actions,
        logp_old,
        advantages,
        upper,
        returns_r: (0..T).map(|_| rng.random_range(-2.0..2.0)).collect(),
        returns_c: (0..agent.cost_critic_count())
            .map(|i| (0..T).map(|_| rng.random_range(0.0..3.0 * (i + 1) as f64)).collect())
            .collect(),
        period,
    }
}

fn assert_grads_match(what: &str, native: &BTreeMap<String, NamedTensor>, burn: &BTreeMap<String, NamedTensor>) {
    assert_eq!(native.keys().collect::<Vec<_>>(), burn.keys().collect::<Vec<_>>(), "{what}: tensor sets differ");
    for (name, b) in burn {
        assert!(norm(&b.data) > 0.0, "{what}: burn's gradient of {name} is zero, the comparison would be vacuous");
        let r = rel_diff(&native[name], b);
        assert!(r <= 1e-5, "{what}: gradient of {name} differs by {r:.2e} relative");
    }
}

fn assert_close(what: &str, a: f64, b: f64) {
    assert!((a - b).abs() <= 1e-5 * b.abs().max(1e-3), "{what}: native {a} vs burn {b}");
}

/// Compares the two engines on one segment.
fn compare(cfg: &PpoConfig, period: usize, seg: std::ops::Range<usize>, seed: u64) {
    compare_with(cfg, period, seg, seed, 1)
}

/// Compares the two engines on one segment, with `costs` cost critics.
fn compare_with(cfg: &PpoConfig, period: usize, seg: std::ops::Range<usize>, seed: u64, costs: usize) {
    let agent = agent_with(cfg, seed, costs);
    let batch = episode(&agent, cfg, period, seed + 100);
    let s = UpdateSettings::from_config(cfg);
    let mut masks = MaskCache::new(cfg.network.bands(), &training_device());
    let (lb, gb) = segment_gradients(&agent, &batch, seg.clone(), &s, &mut masks).unwrap();
    let mut engine = NativeEngine::new(&cfg.network, 1);
    let (ln, gn) = engine.segment_gradients(&agent, &optimizers(cfg, &agent), &batch, seg.clone(), &s).unwrap();
    let what = format!("cycle {:?}, clip {:?}, H {period}, segment {seg:?}", cfg.cycle_loss, cfg.step_clip);
    assert_close(&format!("{what}: actor loss"), ln.actor, lb.actor);
    assert_close(&format!("{what}: step loss"), ln.step, lb.step);
    assert_eq!(ln.cycle.is_some(), lb.cycle.is_some(), "{what}: cycle loss present");
    if let (Some(a), Some(b)) = (ln.cycle, lb.cycle) {
        assert_close(&format!("{what}: cycle loss"), a, b);
    }
    assert_close(&format!("{what}: reward critic loss"), ln.vr, lb.vr);
    assert_close(&format!("{what}: cost critic loss"), ln.vc, lb.vc);
    assert_eq!((gn.len(), gb.len()), (2 + costs, 2 + costs), "{what}: one gradient set per network");
    for i in 0..2 + costs {
        assert_grads_match(&format!("{what}: network {i}"), &gn[i], &gb[i]);
    }
}

#[test]
fn several_cost_critics_agree_with_burn_each_on_its_own_targets() {
    let cfg = Preset::AcppoPid.apply(PpoConfig::default());
    compare_with(&cfg, 23, 69..138, 6, 3);
}

#[test]
fn every_presets_losses_and_gradients_equal_burns() {
    for preset in Preset::ALL {
        let cfg = preset.apply(PpoConfig::default());
        // First segment (no context), a segment with the full W − 1 context, with whole cycles
        // and a trailing partial one.
        compare(&cfg, 23, 0..69, 1);
        compare(&cfg, 23, 69..138, 2);
    }
}

#[test]
fn every_cycle_trust_region_agrees_with_burn() {
    use safeswim_learn::config::CycleClip;
    for form in [CycleClip::TwoSided, CycleClip::CycleSign, CycleClip::Literal] {
        // A large actor step first so that some log-ratios leave the clip.
        let cfg = PpoConfig { cycle_clip: form, cycle_eps: 0.05, ..Preset::AcppoPid.apply(PpoConfig::default()) };
        compare(&cfg, 23, 0..69, 7);
        compare(&cfg, 23, 69..138, 8);
    }
}

#[test]
fn a_segment_shorter_than_a_cycle_and_the_entropy_bonus_agree_too() {
    let cfg = PpoConfig { entropy_coef: 0.01, ..Preset::AcppoPid.apply(PpoConfig::default()) };
    compare(&cfg, 100, 100..150, 3);
    compare(&cfg, 40, 40..120, 4);
}

#[test]
fn another_architecture_agrees_too() {
    // Three layers, two heads of width 16, other widths: the engine is not tied to the default.
    let mut cfg = Preset::AcppoPid.apply(PpoConfig::default());
    cfg.network.n_layers = 3;
    cfg.network.d_model = 32;
    cfg.network.n_heads = 2;
    cfg.network.d_ff = 48;
    cfg.network.head_hidden = 24;
    cfg.network.window = 20;
    compare(&cfg, 30, 60..120, 5);
}

fn deltas(before: &Agent, after: &Agent) -> BTreeMap<String, NamedTensor> {
    let (b, a) = (collect_params(before), collect_params(after));
    b.iter()
        .map(|(k, v)| {
            let d = a[k].data.iter().zip(&v.data).map(|(x, y)| x - y).collect();
            (k.clone(), NamedTensor { shape: v.shape.clone(), data: d })
        })
        .collect()
}

#[test]
fn a_whole_update_moves_the_weights_as_burns_does() {
    let cfg = PpoConfig {
        epochs: 2,
        target_kl: None,
        policy_std: safeswim_learn::config::PolicyStd::Learned,
        ..Preset::AcppoPid.apply(PpoConfig::default())
    };
    let agent = Agent::new(&cfg.network, 7, &training_device());
    let batch = episode(&agent, &cfg, 25, 8);
    let s = UpdateSettings::from_config(&cfg);
    let mut masks = MaskCache::new(cfg.network.bands(), &training_device());
    let (mut ob, mut on) = (optimizers(&cfg, &agent), optimizers(&cfg, &agent));
    let (ab, sb) =
        ppo_update(agent.clone(), &mut ob, &batch, &s, &mut masks, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    let mut engine = NativeEngine::new(&cfg.network, 1);
    let (an, sn) = engine.update(agent.clone(), &mut on, &batch, &s, &mut ChaCha8Rng::seed_from_u64(9)).unwrap();
    assert_eq!(sb.minibatches, sn.minibatches);
    assert_eq!(sb.epochs, sn.epochs);
    assert_eq!(ob.policy.steps(), on.policy.steps());
    for (what, a, b) in [("actor", sn.loss_actor, sb.loss_actor), ("vr", sn.loss_vr, sb.loss_vr)] {
        assert!((a - b).abs() <= 1e-3 * b.abs().max(1e-3), "{what} loss: native {a} vs burn {b}");
    }
    assert!((sn.clip_fraction - sb.clip_fraction).abs() < 0.02);
    // Adam turns each gradient into a step of about lr per element, so compare the steps.
    let (db, dn) = (deltas(&agent, &ab), deltas(&agent, &an));
    for (name, b) in &db {
        assert!(norm(&b.data) > 0.0, "{name} did not move");
        let r = rel_diff(&dn[name], b);
        assert!(r <= 1e-3, "{name}: the update differs by {r:.2e} relative");
    }
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let cfg = PpoConfig { epochs: 2, ..PpoConfig::default() };
    let agent = agent_with(&cfg, 11, 2);
    let batch = episode(&agent, &cfg, 30, 12);
    let s = UpdateSettings::from_config(&cfg);
    let run = |threads| {
        let mut opt = optimizers(&cfg, &agent);
        let mut e = NativeEngine::new(&cfg.network, threads);
        let (a, st) = e.update(agent.clone(), &mut opt, &batch, &s, &mut ChaCha8Rng::seed_from_u64(13)).unwrap();
        let costs: Vec<_> = opt.cost_critics.iter().map(|o| o.to_named().unwrap()).collect();
        (collect_params(&a), opt.policy.to_named().unwrap(), costs, st)
    };
    let one = run(1);
    for threads in [2, 3] {
        assert_eq!(run(threads), one, "{threads} threads");
    }
}

#[test]
fn native_control_steps_equal_burns_incremental_pass() {
    use safeswim_core::{JointPair, JointState, Observation, Wrench};
    use safeswim_learn::normalize::{NormalizerMode, ObsNormalizer};
    use safeswim_learn::runner::PolicyRunner;
    let cfg = PpoConfig::default();
    let agent = Agent::new(&cfg.network, 21, &training_device());
    let norm = ObsNormalizer::identity(NormalizerMode::Fixed);
    let mut native = PolicyRunner::new(&agent.policy, norm.clone(), cfg.network.bands()).unwrap();
    let mut burn = PolicyRunner::new_burn(&agent.policy, norm, cfg.network.bands()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let mut worst = 0.0f64;
    let mut scale = 0.0f64;
    // Past the window, so the caches drop their oldest entries; then a reset.
    for t in 0..90 {
        if t == 60 {
            native.reset();
            burn.reset();
        }
        let mut r = || rng.random_range(-1.0..1.0);
        let o = Observation {
            joints: JointState { angle: JointPair::new(1.5 + r(), 3.0 + r()), velocity: JointPair::new(r(), r()) },
            phase: [r(), r()],
            wrench: Wrench { fx: r(), fz: r(), my: 0.1 * r(), ..Wrench::ZERO },
        };
        let (a, b) = (native.mean_action(&o).unwrap(), burn.mean_action(&o).unwrap());
        for k in 0..ACT_DIM {
            worst = worst.max((a[k] - b[k]).abs());
            scale = scale.max(b[k].abs());
        }
    }
    assert!(scale > 1e-4, "outputs too small to compare: {scale}");
    assert!(worst <= 1e-5 * scale, "native step differs by {worst:.2e} (outputs up to {scale:.2e})");
    assert_eq!(native.action_std(), burn.action_std());
}

#[test]
fn the_native_episode_pass_equals_burns() {
    let cfg = PpoConfig::default();
    let agent = Agent::new(&cfg.network, 31, &training_device());
    let batch = episode(&agent, &cfg, 30, 32);
    let mut engine = NativeEngine::new(&cfg.network, 1);
    let pass = engine.evaluate(&agent, &batch.observations, &batch.actions, T).unwrap();
    let (logp, vr) = (pass.logp, pass.values_r);
    let dev = training_device();
    let mut masks = MaskCache::new(cfg.network.bands(), &dev);
    let x = Tensor::<3>::from_data(TensorData::new(batch.observations.clone(), [1, T + 1, OBS_DIM]), &dev);
    let want_vr = agent.reward_critic.value_sequence(x.clone(), &mut masks).into_data().try_to_vec::<f32>().unwrap();
    let mean = agent.policy.mean_sequence(x, &mut masks).narrow(1, 0, T).reshape([T, ACT_DIM]);
    let a = Tensor::<2>::from_data(TensorData::new(batch.actions.clone(), [T, ACT_DIM]), &dev);
    let want_logp = agent.policy.log_prob(mean, a).into_data().try_to_vec::<f32>().unwrap();
    assert_eq!((logp.len(), vr.len()), (T, T + 1));
    for (got, want) in [(logp, want_logp), (vr, want_vr)] {
        let scale = want.iter().fold(0.0f64, |m, &w| m.max(f64::from(w).abs()));
        for (g, &w) in got.iter().zip(&want) {
            assert!((g - f64::from(w)).abs() <= 1e-5 * scale, "{g} vs {w}");
        }
    }
}

#[test]
fn a_batch_without_a_target_for_every_cost_critic_is_refused_by_both_engines() {
    let cfg = PpoConfig { epochs: 1, ..PpoConfig::default() };
    let agent = agent_with(&cfg, 41, 2);
    let mut batch = episode(&agent, &cfg, 30, 42);
    batch.returns_c.pop();
    let s = UpdateSettings::from_config(&cfg);
    let mut engine = NativeEngine::new(&cfg.network, 1);
    let e = engine.update(agent.clone(), &mut optimizers(&cfg, &agent), &batch, &s, &mut ChaCha8Rng::seed_from_u64(1));
    assert!(e.unwrap_err().contains("2 cost critics but 1 cost targets"));
    let mut masks = MaskCache::new(cfg.network.bands(), &training_device());
    let mut opt = optimizers(&cfg, &agent);
    let e = ppo_update(agent, &mut opt, &batch, &s, &mut masks, &mut ChaCha8Rng::seed_from_u64(1)).unwrap_err();
    assert!(e.to_string().contains("1 cost targets"), "{e}");
}

#[test]
fn a_fixed_log_std_stays_put_and_the_minibatch_kl_stop_fires_alike_in_both_engines() {
    use safeswim_learn::config::{KlStop, PolicyStd};
    // A large step size so that the KL passes 1.5 × target within the update.
    let base = PpoConfig { epochs: 10, actor_lr: 3e-3, ..Preset::AcppoPid.apply(PpoConfig::default()) };
    for (std, stop) in [(PolicyStd::Fixed, KlStop::Minibatch), (PolicyStd::Learned, KlStop::Epoch)] {
        let cfg = PpoConfig { policy_std: std, kl_stop: stop, ..base.clone() };
        let agent = Agent::new(&cfg.network, 21, &training_device());
        let batch = episode(&agent, &cfg, 25, 22);
        let s = UpdateSettings::from_config(&cfg);
        let mut masks = MaskCache::new(cfg.network.bands(), &training_device());
        let (mut ob, mut on) = (optimizers(&cfg, &agent), optimizers(&cfg, &agent));
        let (ab, sb) =
            ppo_update(agent.clone(), &mut ob, &batch, &s, &mut masks, &mut ChaCha8Rng::seed_from_u64(23)).unwrap();
        let mut engine = NativeEngine::new(&cfg.network, 1);
        let (an, sn) = engine.update(agent.clone(), &mut on, &batch, &s, &mut ChaCha8Rng::seed_from_u64(23)).unwrap();
        let what = format!("{std:?}, {stop:?}");
        assert_eq!(
            (sb.minibatches, sb.epochs, sb.stopped_early),
            (sn.minibatches, sn.epochs, sn.stopped_early),
            "{what}"
        );
        assert!(sn.stopped_early, "{what}: the step size is large enough to trip the stop");
        let (db, dn) = (deltas(&agent, &ab), deltas(&agent, &an));
        let moved =
            |d: &BTreeMap<String, NamedTensor>| d.iter().any(|(k, v)| k.ends_with("log_std") && norm(&v.data) > 0.0);
        assert_eq!(moved(&db), std == PolicyStd::Learned, "{what}: burn's log-std");
        assert_eq!(moved(&dn), std == PolicyStd::Learned, "{what}: native log-std");
        if stop == KlStop::Minibatch {
            // The minibatch that tripped the stop was measured above 1.5 × target and is the
            // update's largest; the policy took one step fewer than the minibatches counted.
            let limit = 1.5 * cfg.target_kl.unwrap();
            assert!(sn.kl_max > limit && sb.kl_max > limit, "{what}: {} / {}", sn.kl_max, sb.kl_max);
            assert_eq!(on.policy.steps() + 1, sn.minibatches as u64, "{what}");
            assert_eq!(ob.policy.steps() + 1, sb.minibatches as u64, "{what}");
            assert_eq!(on.reward_critic.steps(), sn.minibatches as u64, "{what}: the critics step on it");
        } else {
            assert_eq!(on.policy.steps(), sn.minibatches as u64, "{what}");
        }
    }
}
