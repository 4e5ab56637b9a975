//! Imitation on the native engine against burn's autodiff, the reference: on the same weights
//! and chunk, the behaviour-cloning and critic pre-fit losses and every parameter's gradient
//! agree to 1e-5 relative; whole imitations on either engine clone the demonstrations alike;
//! the native one is deterministic, keeps the log-std where it started and leaves the critics
//! alone without the pre-fit.

mod common;

use common::demonstrations;
use common::grads::{norm, rel_diff};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswim_core::{ACT_DIM, OBS_DIM};
use safeswim_learn::agent::{training_device, Agent};
use safeswim_learn::config::{PpoConfig, UpdateEngine};
use safeswim_learn::imitation::{chunk_gradients, imitate, ImitationChunk};
use safeswim_learn::native::NativeEngine;
use safeswim_learn::net_config::NetworkConfig;
use safeswim_learn::nets::{MaskCache, NamedTensor};
use std::collections::BTreeMap;

/// Every tensor of burn's set agrees; the native set has exactly the tensors of burn's and
/// the policy's `log_std`, which no imitation loss depends on (burn gives it no gradient, the
/// native engine a zero one).
fn assert_grads_match(what: &str, native: &BTreeMap<String, NamedTensor>, burn: &BTreeMap<String, NamedTensor>) {
    for (name, n) in native {
        if !burn.contains_key(name) {
            assert!(name == "log_std" && norm(&n.data) == 0.0, "{what}: {name} has a native gradient only");
        }
    }
    for (name, b) in burn {
        assert!(norm(&b.data) > 0.0, "{what}: burn's gradient of {name} is zero, the comparison would be vacuous");
        let n = native.get(name).unwrap_or_else(|| panic!("{what}: no native gradient of {name}"));
        let r = rel_diff(n, b);
        assert!(r <= 1e-5, "{what}: gradient of {name} differs by {r:.2e} relative");
    }
}

fn assert_close(what: &str, a: f64, b: f64) {
    assert!((a - b).abs() <= 1e-5 * b.abs().max(1e-3), "{what}: native {a} vs burn {b}");
}

/// A demonstration-like episode of `t` steps: observations and actions in the normalised
/// range, returns of the critics' scale.
struct Episode {
    obs: Vec<f32>,
    actions: Vec<f32>,
    ret_r: Vec<f64>,
    ret_c: Vec<f64>,
}

fn episode(t: usize, seed: u64) -> Episode {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    Episode {
        obs: (0..t * OBS_DIM).map(|_| rng.random_range(-1.5..1.5)).collect(),
        actions: (0..t * ACT_DIM).map(|_| rng.random_range(-1.0..1.0)).collect(),
        ret_r: (0..t).map(|_| rng.random_range(-2.0..2.0)).collect(),
        ret_c: (0..t).map(|_| rng.random_range(0.0..3.0)).collect(),
    }
}

/// Compares the two engines on steps `s..e` of an episode, with `W − 1` steps of context as
/// imitation cuts them, with and without the critic pre-fit.
fn compare(net: &NetworkConfig, s: usize, e: usize, seed: u64) {
    compare_at(&Agent::new(net, seed, &training_device()), net, s, e, seed)
}

/// [`compare`] at `agent`'s weights.
fn compare_at(agent: &Agent, net: &NetworkConfig, s: usize, e: usize, seed: u64) {
    let ep = episode(e + 5, seed + 100);
    let ctx = s.saturating_sub(net.window - 1);
    for prefit in [true, false] {
        let chunk = ImitationChunk {
            observations: &ep.obs[ctx * OBS_DIM..e * OBS_DIM],
            offset: s - ctx,
            actions: &ep.actions[s * ACT_DIM..e * ACT_DIM],
            returns: prefit.then(|| (&ep.ret_r[s..e], &ep.ret_c[s..e])),
        };
        let mut masks = MaskCache::new(net.bands(), &training_device());
        let (lb, gb) = chunk_gradients(agent, &chunk, &mut masks);
        let (ln, gn) = NativeEngine::new(net, 1).imitation_gradients(agent, &chunk).unwrap();
        let what = format!("window {}, steps {s}..{e}, pre-fit {prefit}", net.window);
        assert_close(&format!("{what}: BC loss"), ln.bc, lb.bc);
        assert_close(&format!("{what}: reward critic loss"), ln.vr, lb.vr);
        assert_close(&format!("{what}: cost critic loss"), ln.vc, lb.vc);
        let networks = if prefit { 3 } else { 1 };
        assert_eq!((gn.len(), gb.len()), (networks, networks), "{what}: one gradient set per trained network");
        for (i, (n, b)) in gn.iter().zip(&gb).enumerate() {
            assert_grads_match(&format!("{what}: network {i}"), n, b);
        }
    }
}

#[test]
fn bc_and_critic_prefit_losses_and_gradients_equal_burns() {
    let net = NetworkConfig::default();
    // The first chunk (no context), one with the full W − 1 steps of context, and a short last
    // chunk with context, as imitation's chunking of a 150-step demonstration gives them.
    compare(&net, 0, 64, 1);
    compare(&net, 64, 128, 2);
    compare(&net, 128, 150, 3);
}

#[test]
fn another_architecture_agrees_too() {
    // Three layers, two heads of width 16, other widths, a window longer than the chunk's start.
    let net = NetworkConfig {
        n_layers: 3,
        d_model: 32,
        n_heads: 2,
        d_ff: 48,
        head_hidden: 24,
        window: 20,
        ..NetworkConfig::default()
    };
    compare(&net, 10, 50, 4);
    compare(&net, 50, 90, 5);
}

const STEPS: usize = 60;

#[test]
fn trained_weights_agree_too() {
    // Away from the initialisation (the policy's output layer starts small): the weights after
    // a few epochs of imitation.
    let mut cfg = small_config(13, UpdateEngine::Burn);
    cfg.network = NetworkConfig { max_seq_len: 256, ..NetworkConfig::default() };
    cfg.imitation.epochs = 4;
    let model = imitate(&demonstrations(2, 150), &cfg).unwrap().0;
    compare_at(&model.agent, &cfg.network, 0, 64, 14);
    compare_at(&model.agent, &cfg.network, 64, 128, 15);
}

fn small_config(seed: u64, engine: UpdateEngine) -> PpoConfig {
    let mut cfg = PpoConfig {
        seed,
        update_engine: engine,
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
    cfg.imitation.epochs = 60;
    cfg.imitation.chunk_steps = 30;
    cfg
}

#[test]
fn native_imitation_clones_the_demonstrations_as_burns_does() {
    let demos = demonstrations(2, STEPS);
    let (_, native) = imitate(&demos, &small_config(5, UpdateEngine::Native)).unwrap();
    let (_, burn) = imitate(&demos, &small_config(5, UpdateEngine::Burn)).unwrap();
    for (what, r) in [("native", &native), ("burn", &burn)] {
        let (first, last) = (r.bc_loss[0], *r.bc_loss.last().unwrap());
        assert!(last < 0.2 * first, "{what}: BC loss {first} → {last}");
        assert!(r.reward_critic_loss > 0.0 && r.cost_critic_loss > 0.0, "{what}: the critics were fitted");
    }
    // Same initial weights, same chunk order: the first epoch's losses differ by rounding only,
    // and the curves stay together.
    let r0 = (native.bc_loss[0] - burn.bc_loss[0]).abs() / burn.bc_loss[0];
    assert!(r0 < 1e-4, "first epoch: native {} vs burn {}", native.bc_loss[0], burn.bc_loss[0]);
    for (k, (n, b)) in native.bc_loss.iter().zip(&burn.bc_loss).enumerate() {
        assert!((n - b).abs() <= 0.05 * b, "epoch {k}: native {n} vs burn {b}");
    }
    for (what, n, b) in [
        ("reward critic", native.reward_critic_loss, burn.reward_critic_loss),
        ("cost critic", native.cost_critic_loss, burn.cost_critic_loss),
    ] {
        assert!((n - b).abs() <= 0.05 * b, "{what}: native {n} vs burn {b}");
    }
}

#[test]
fn native_imitation_is_deterministic() {
    let demos = demonstrations(2, STEPS);
    let mut cfg = small_config(9, UpdateEngine::Native);
    cfg.imitation.epochs = 5;
    let (a, ra) = imitate(&demos, &cfg).unwrap();
    let (b, rb) = imitate(&demos, &cfg).unwrap();
    assert_eq!(a.agent.to_named(), b.agent.to_named(), "weights differ");
    assert_eq!(ra, rb);
    // `auto` is the native engine.
    let (c, rc) = imitate(&demos, &PpoConfig { update_engine: UpdateEngine::Auto, ..cfg.clone() }).unwrap();
    assert_eq!(c.agent.to_named(), a.agent.to_named(), "auto differs from native");
    assert_eq!(rc, ra);
    let (d, _) = imitate(&demos, &PpoConfig { seed: 10, ..cfg }).unwrap();
    assert_ne!(d.agent.to_named(), a.agent.to_named(), "another seed gives the same weights");
}

#[test]
fn the_log_std_stays_put_and_without_prefit_the_critics_do_too() {
    let demos = demonstrations(2, STEPS);
    for engine in [UpdateEngine::Native, UpdateEngine::Burn] {
        let mut cfg = small_config(11, engine);
        cfg.imitation.epochs = 3;
        cfg.imitation.critic_prefit = false;
        let initial = Agent::new(&cfg.network, cfg.seed, &training_device()).to_named();
        let (model, report) = imitate(&demos, &cfg).unwrap();
        let after = model.agent.to_named();
        for (name, t) in &initial {
            let policy_weight = name.starts_with("policy.") && !name.ends_with("log_std");
            if policy_weight {
                assert_ne!(after[name], *t, "{engine:?}: {name} did not move");
            } else {
                assert_eq!(after[name], *t, "{engine:?}: {name} moved");
            }
        }
        assert_eq!((report.reward_critic_loss, report.cost_critic_loss), (0.0, 0.0), "{engine:?}");
    }
}
