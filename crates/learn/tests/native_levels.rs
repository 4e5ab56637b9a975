//! Every dispatch level of the native engine (baseline, AVX2, AVX-512, those this CPU runs)
//! gives the same bits: a whole PPO update, a whole imitation and a run of control steps,
//! forced to each level in turn, end with identical weights, statistics and outputs.

mod common;

use common::demonstrations;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use safeswim_core::OBS_DIM;
use safeswim_learn::agent::{training_device, Agent};
use safeswim_learn::config::{PpoConfig, UpdateEngine};
use safeswim_learn::imitation::imitate;
use safeswim_learn::native::{available_levels, level, set_level, Level, NativeEngine, NativeNet, StepState};
use safeswim_learn::net_config::NetworkConfig;
use safeswim_learn::nets::collect_params;
use safeswim_learn::ppo::{upper_bounds, EpisodeBatch, Optimizers, UpdateSettings};
use std::sync::Mutex;

/// The level is process-wide: the tests here take turns at it.
static LEVEL: Mutex<()> = Mutex::new(());

/// `f` at each level this CPU runs; every result must equal the baseline's.
fn at_every_level<T: PartialEq + std::fmt::Debug>(what: &str, f: impl Fn() -> T) {
    let _turn = LEVEL.lock().unwrap_or_else(|e| e.into_inner());
    let levels = available_levels();
    eprintln!("{what}: levels {levels:?}");
    let mut first = None;
    for &l in &levels {
        set_level(Some(l)).unwrap();
        assert_eq!(level(), l);
        let got = f();
        match &first {
            None => first = Some(got),
            Some(want) => assert!(got == *want, "{what}: the {l:?} level differs from {:?}", levels[0]),
        }
    }
    set_level(None).unwrap();
}

/// The default network, and one whose head width (12) and sizes leave remainders at every
/// vector width.
fn networks() -> [NetworkConfig; 2] {
    [
        NetworkConfig::default(),
        NetworkConfig {
            window: 8,
            d_model: 24,
            n_layers: 2,
            n_heads: 2,
            d_ff: 40,
            head_hidden: 20,
            max_seq_len: 128,
            ..NetworkConfig::default()
        },
    ]
}

fn batch(agent: &Agent, cfg: &PpoConfig, t: usize, seed: u64) -> EpisodeBatch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let obs: Vec<f32> = (0..(t + 1) * OBS_DIM).map(|_| rng.random_range(-1.5..1.5)).collect();
    let actions: Vec<f32> = (0..t * safeswim_core::ACT_DIM).map(|_| rng.random_range(-1.0..1.0)).collect();
    let logp_old = (0..t).map(|_| rng.random_range(-3.0..0.0)).collect();
    let advantages = (0..t).map(|_| rng.random_range(-1.0..1.0)).collect();
    let adv_r: Vec<f64> = (0..t).map(|_| rng.random_range(-1.0..1.0)).collect();
    let adv_c: Vec<f64> = (0..t).map(|_| rng.random_range(-1.0..1.0)).collect();
    let upper = upper_bounds(cfg.step_clip, cfg.clip_eps, cfg.clip_eps_hi, 20, cfg.ep_warm, &adv_r, &[&adv_c]);
    EpisodeBatch {
        observations: obs,
        actions,
        logp_old,
        advantages,
        upper,
        returns_r: (0..t).map(|_| rng.random_range(-2.0..2.0)).collect(),
        returns_c: (0..agent.cost_critic_count())
            .map(|_| (0..t).map(|_| rng.random_range(0.0..3.0)).collect())
            .collect(),
        period: 20,
    }
}

#[test]
fn a_whole_ppo_update_has_the_same_bits_at_every_level() {
    for network in networks() {
        let cfg = PpoConfig { epochs: 2, network, ..PpoConfig::default() };
        let dev = training_device();
        let agent = Agent::new(&cfg.network, 3, &dev).with_cost_critics(&cfg.network, 3, 2, &dev);
        let b = batch(&agent, &cfg, 150, 4);
        let s = UpdateSettings::from_config(&cfg);
        at_every_level("ppo update", || {
            let mut opt = Optimizers::new(cfg.adam, agent.cost_critic_count());
            let mut e = NativeEngine::new(&cfg.network, 2);
            let (a, st) = e.update(agent.clone(), &mut opt, &b, &s, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
            let costs: Vec<_> = opt.cost_critics.iter().map(|o| o.to_named().unwrap()).collect();
            (collect_params(&a), opt.policy.to_named().unwrap(), costs, format!("{st:?}"))
        });
    }
}

#[test]
fn a_whole_imitation_has_the_same_bits_at_every_level() {
    let demos = demonstrations(2, 60);
    for network in networks() {
        let mut cfg = PpoConfig { seed: 7, update_engine: UpdateEngine::Native, network, ..PpoConfig::default() };
        cfg.imitation.epochs = 3;
        cfg.imitation.chunk_steps = 30;
        at_every_level("imitation", || {
            let (m, r) = imitate(&demos, &cfg).unwrap();
            (m.agent.to_named(), format!("{r:?}"))
        });
    }
}

#[test]
fn control_steps_have_the_same_bits_at_every_level() {
    for network in networks() {
        let cfg = PpoConfig { network, ..PpoConfig::default() };
        let agent = Agent::new(&cfg.network, 8, &training_device());
        let net = NativeNet::of_policy(&agent.policy, &cfg.network.bands()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let obs: Vec<f32> = (0..80 * OBS_DIM).map(|_| rng.random_range(-2.0..2.0)).collect();
        at_every_level("control steps", || {
            let mut st = StepState::default();
            obs.chunks_exact(OBS_DIM).flat_map(|o| net.step(o, &mut st).to_vec()).map(f32::to_bits).collect::<Vec<_>>()
        });
    }
}

#[test]
fn levels_parse_and_the_baseline_is_always_there() {
    assert_eq!(Level::parse("AVX512"), Some(Level::Avx512));
    assert_eq!(Level::parse("avx2"), Some(Level::Avx2));
    assert_eq!(Level::parse("scalar"), Some(Level::Scalar));
    assert_eq!(Level::parse("sse9"), None);
    assert_eq!(available_levels()[0], Level::Scalar);
}
