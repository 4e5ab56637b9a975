//! Device emulators on real transports, for tests and for trying the rig software without a rig:
//! a Dynamixel X-series bus on a pseudo-terminal ([`servo_bus`]), an RDT force/torque server on
//! loopback UDP with the Net F/T calibration page on loopback TCP ([`ft_sensor`]), both driven
//! by any [`Plant`] the caller passes in (the towing-tank simulator in the tests), with
//! [`Faults`] that can be switched on and off while they run.
//!
//! The plant advances in real time, one step per sensor sample (1 ms at 1 kHz), on the sensor
//! thread; the bus thread reads its joint state and hands it the servos' goals. The whole
//! quadruped — eight servos and a pose tracker over a [`RobotPlant`] — is [`robot`].

pub mod ft_sensor;
pub mod robot;
pub mod servo_bus;

use crate::config::RigConfig;
use crate::dxl::ServoReading;
use crate::rdt::Calibration;
use crate::RigError;
use safeswim_core::plant::LimbReading;
use safeswim_core::{JointPair, JointState};
use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

pub use robot::RobotEmulator;
pub use safeswim_core::plant::{Plant, RobotPlant};

/// Faults to inject, switchable at run time. Zero / false means healthy.
#[derive(Debug, Default)]
pub struct Faults {
    /// Drop one RDT record in N, at random (a fixed seed of its own, independent of the swap).
    pub rdt_drop_one_in: AtomicU32,
    /// Hold back one sent RDT record in N, at random (a fixed seed of its own), and send it after
    /// the next one (reordering).
    pub rdt_swap_one_in: AtomicU32,
    /// Readings become NaN: the sensor flags them in the status word (counts 0).
    pub rdt_nan: AtomicBool,
    /// The next N readings are NaN (flagged in the status word), then healthy again.
    pub rdt_nan_burst: AtomicU32,
    /// Readings saturate at the top of the count range.
    pub rdt_saturate: AtomicBool,
    /// The sensor stops sending records.
    pub rdt_silent: AtomicBool,
    /// The servos stop answering.
    pub dxl_silent: AtomicBool,
    /// Non-zero: the servos raise this Hardware Error Status (alert bit in every status packet).
    pub dxl_hardware_error: AtomicU8,
    /// Corrupt the CRC of one status packet in N.
    pub dxl_corrupt_one_in: AtomicU32,
    /// Non-zero: only the servo with this ID raises `dxl_hardware_error` (0: every servo).
    pub dxl_alert_id: AtomicU8,
    /// Non-zero: the servo with this ID stops answering (and takes no writes).
    pub dxl_silent_id: AtomicU8,
    /// The emulated tracker stops sending poses.
    pub tracker_silent: AtomicBool,
}

impl Faults {
    /// Everything healthy again.
    pub fn clear(&self) {
        for a in [&self.rdt_drop_one_in, &self.rdt_swap_one_in, &self.rdt_nan_burst, &self.dxl_corrupt_one_in] {
            a.store(0, Ordering::SeqCst);
        }
        for b in [&self.rdt_nan, &self.rdt_saturate, &self.rdt_silent, &self.dxl_silent, &self.tracker_silent] {
            b.store(false, Ordering::SeqCst);
        }
        for b in [&self.dxl_hardware_error, &self.dxl_alert_id, &self.dxl_silent_id] {
            b.store(0, Ordering::SeqCst);
        }
    }
}

/// State the bus emulator shares with the thread that steps the plant, one slot per servo.
#[derive(Debug, Clone)]
pub(crate) struct Shared {
    /// Goal each servo's joint tracks (rad).
    pub goals: Vec<f64>,
    /// Each servo's joint after the last plant step.
    pub present: Vec<ServoReading>,
}

impl Shared {
    /// The limb's state, its motors idle: slot 0 the hip, slot 1 the knee.
    fn limb(joints: JointState) -> Self {
        let mut s = Shared { goals: vec![joints.angle.hip, joints.angle.knee], present: vec![Default::default(); 2] };
        s.set_limb(LimbReading { joints, current: JointPair::default() });
        s
    }

    /// The limb's goal.
    pub fn limb_goal(&self) -> JointPair {
        JointPair::new(self.goals[0], self.goals[1])
    }

    /// Stores the limb's joints and motor currents.
    pub fn set_limb(&mut self, l: LimbReading) {
        for (j, p) in self.present.iter_mut().enumerate().take(2) {
            *p = ServoReading::of_limb(&l, j);
        }
    }
}

/// The running emulators; dropping it stops them and removes their pty and sockets.
pub struct Emulator {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    pty_path: PathBuf,
    rdt_addr: SocketAddr,
    http_addr: SocketAddr,
    faults: Arc<Faults>,
    config: RigConfig,
}

impl std::fmt::Debug for Emulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Emulator").field("pty", &self.pty_path).field("rdt", &self.rdt_addr).finish()
    }
}

impl Emulator {
    /// Starts the emulators for the servos and sensor of `cfg` over `plant`. The servos listen
    /// at `bus.baud` and read `bus.motor.supply_voltage` as their input voltage. The sensor's
    /// calibration is the config's (or 10⁶ counts per unit when it has none; the calibration
    /// page serves it either way).
    pub fn start(cfg: &RigConfig, plant: Box<dyn Plant>, faults: Arc<Faults>) -> Result<Emulator, RigError> {
        let stop = Arc::new(AtomicBool::new(false));
        let joints = plant.joints();
        let shared = Arc::new(Mutex::new(Shared::limb(joints)));
        let calibration =
            cfg.sensor.calibration.unwrap_or(Calibration { counts_per_force: 1e6, counts_per_torque: 1e6 });
        let bus = servo_bus::BusEmulator::open(
            vec![cfg.bus.hip, cfg.bus.knee],
            cfg.bus.baud,
            cfg.bus.motor.supply_voltage,
            shared.clone(),
            faults.clone(),
        )?;
        let pty_path = bus.path().to_path_buf();
        let sensor = ft_sensor::SensorEmulator::bind(
            &cfg.sensor.address,
            calibration,
            cfg.sensor.rate_hz,
            plant,
            shared,
            faults.clone(),
        )?;
        let (rdt_addr, http_addr) = (sensor.rdt_addr(), sensor.http_addr());
        let mut threads = Vec::new();
        let s = stop.clone();
        threads.push(
            std::thread::Builder::new()
                .name("emulated-servo-bus".into())
                .spawn(move || bus.run(&s))
                .map_err(|e| RigError::Io(e.to_string()))?,
        );
        let s = stop.clone();
        threads.push(
            std::thread::Builder::new()
                .name("emulated-ft-sensor".into())
                .spawn(move || sensor.run(&s))
                .map_err(|e| RigError::Io(e.to_string()))?,
        );
        let mut config = cfg.clone();
        config.bus.port = pty_path.display().to_string();
        config.sensor.address = rdt_addr.to_string();
        config.sensor.http_port = http_addr.port();
        Ok(Emulator { stop, threads, pty_path, rdt_addr, http_addr, faults, config })
    }

    /// Path of the pseudo-terminal the servo bus answers on.
    pub fn pty_path(&self) -> &std::path::Path {
        &self.pty_path
    }

    /// Address of the RDT server.
    pub fn rdt_addr(&self) -> SocketAddr {
        self.rdt_addr
    }

    /// Address of the calibration page.
    pub fn http_addr(&self) -> SocketAddr {
        self.http_addr
    }

    /// The faults to switch.
    pub fn faults(&self) -> Arc<Faults> {
        self.faults.clone()
    }

    /// The configuration with this emulator's port and addresses filled in.
    pub fn rig_config(&self) -> RigConfig {
        self.config.clone()
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}
