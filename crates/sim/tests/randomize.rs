//! Domain randomisation on the towing tank: draws per reset, from the reset's seed, within what
//! a parameter file allows.

use safeswim_core::randomize::{Distribution, Randomization};
use safeswim_core::{Action, Env};
use safeswim_sim::{TowingTank, TowingTankParams};

fn spec(key: &str, d: Distribution) -> Randomization {
    Randomization([(key.to_string(), d)].into_iter().collect())
}

#[test]
fn every_reset_draws_from_its_seed_and_the_physics_follows() {
    let mut env = TowingTank::new(TowingTankParams::default().without_sensor_noise()).unwrap();
    env.set_randomization(spec("carriage.speed", Distribution::Uniform { low: 0.05, high: 0.3 })).unwrap();
    let mut episode = |seed: u64| {
        env.reset(seed).unwrap();
        let drawn = env.episode_params();
        let fx: f64 = (0..40).map(|_| env.step(Action::new(0.0, 0.0)).unwrap().filtered.fx).sum::<f64>() / 40.0;
        (drawn[0].1, fx, env.params().carriage.speed)
    };
    let (a, b, again) = (episode(1), episode(2), episode(1));
    assert_eq!(a, again, "the same seed draws the same speed and the same episode");
    assert_ne!(a.0, b.0);
    assert_eq!(a.0, a.2, "the drawn value is the one simulated");
    // A still limb only drags: the faster tow drags it back harder.
    let (slow, fast) = if a.0 < b.0 { (a, b) } else { (b, a) };
    assert!(fast.1 < slow.1, "drag at {} m/s {} N vs at {} m/s {} N", fast.0, fast.1, slow.0, slow.1);
}

#[test]
fn a_distribution_reaching_outside_the_valid_range_is_refused_up_front() {
    let mut env = TowingTank::new(TowingTankParams::default()).unwrap();
    // drag_mean is bounded to [1.0, 1.8] for calibration and validation.
    let err = env
        .set_randomization(spec("hydro.coefficients.drag_mean", Distribution::Uniform { low: 1.2, high: 2.5 }))
        .unwrap_err();
    assert!(err.to_string().contains("drag_mean"), "{err}");
    let err = env.set_randomization(spec("hydro.nonsense", Distribution::Uniform { low: 0.0, high: 1.0 })).unwrap_err();
    assert!(err.to_string().contains("hydro.nonsense"), "{err}");
    // Switching randomisation off restores the base parameters; a refused table changes nothing.
    env.set_randomization(spec("carriage.speed", Distribution::Uniform { low: 0.1, high: 0.2 })).unwrap();
    assert!(env.set_randomization(spec("carriage.speed", Distribution::Uniform { low: -1.0, high: 0.2 })).is_err());
    env.reset(3).unwrap();
    assert_eq!(env.episode_params()[0].0, "carriage.speed", "the earlier table still draws");
    env.set_randomization(Randomization::default()).unwrap();
    assert_eq!(env.params(), &TowingTankParams::default());
    assert!(env.episode_params().is_empty());
}
