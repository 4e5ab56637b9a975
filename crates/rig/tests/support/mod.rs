//! Shared by the hardware-in-the-loop tests: the towing-tank plant and a rig over the emulators.

#![allow(dead_code)]

use safeswim_core::Action;
use safeswim_rig::emulator::{Emulator, Faults};
use safeswim_rig::{RigConfig, RigEnv};
use safeswim_sim::{TankPlant, TowingTankParams};
use std::sync::Arc;

/// The towing-tank plant on the default parameters.
pub fn tank_plant(seed: u64) -> Box<TankPlant> {
    Box::new(TankPlant::new(&TowingTankParams::default(), seed).expect("the default plant builds"))
}

/// The emulator config with short episodes and waits, so each test takes a few seconds.
pub fn test_config() -> RigConfig {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/emulator.toml")).unwrap();
    let mut c = RigConfig::from_toml_str(&text, "emulator.toml").unwrap();
    // Tests run side by side: each emulator takes its own free port.
    c.sensor.address = "127.0.0.1:0".into();
    c.control.episode_steps = 40;
    c.control.settle_s = 0.1;
    c.control.reset_speed = 3.0;
    c.safety.hold_s = 0.1;
    c
}

/// Emulators over a fresh plant, and a rig opened on them.
pub fn rig_with(cfg: RigConfig) -> (Emulator, RigEnv, Arc<Faults>) {
    let faults = Arc::new(Faults::default());
    let emu = Emulator::start(&cfg, tank_plant(1), faults.clone()).expect("emulators start");
    let env = RigEnv::open(emu.rig_config()).expect("rig opens on the emulators");
    (emu, env, faults)
}

/// A sinusoidal paddling action at 0.5 Hz.
pub fn paddle(k: usize) -> Action {
    let t = k as f64 / 20.0;
    let w = std::f64::consts::TAU * 0.5;
    Action::new(0.6 * (w * t).cos(), 0.4 * (w * t + 1.0).cos())
}
