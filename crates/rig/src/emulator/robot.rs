//! The whole quadruped, emulated: eight X-series servos on one pseudo-terminal and a tracker
//! that streams the body's planar pose over UDP, both driven in real time by any
//! [`RobotPlant`] (the quadruped simulator in the tests and in `safeswim rig emulate-robot`).
//!
//! - The plant thread advances the plant at its own period on the wall clock (skipping ahead
//!   after a long stall, as the emulated force sensor does), hands it the servos' goals and
//!   stores the joints and currents the servos report.
//! - The same thread sends one pose line (`t x y yaw`, [`crate::quad::tracker`]) every tracker
//!   period to the rig's `tracker.listen` address, unless [`Faults::tracker_silent`] is set.
//! - The operator is emulated by a file: while it is absent the body is held at its start (the
//!   operator's hands); the rig's release hook creates it (`touch`), its catch hook removes it
//!   (`rm -f`), which also puts the body back at the start. [`RobotEmulator::rig_config`] fills
//!   in both hooks.
//!
//! All eight servos are served on one pty: a rig file with several buses is emulated as one bus,
//! at the first bus's baud rate (each bus's rate must be an X-series one).

use super::servo_bus::BusEmulator;
use super::{Faults, Shared};
use crate::carriage::Hook;
use crate::dxl::ServoReading;
use crate::quad::config::{QuadRigConfig, ServoSlot, TrackerConfig};
use crate::quad::tracker::PoseSender;
use crate::RigError;
use safeswim_core::plant::RobotPlant;
use safeswim_core::JointPair;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The running robot emulator; dropping it stops it and removes its pty and release file.
pub struct RobotEmulator {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    pty_path: PathBuf,
    tracker_to: SocketAddr,
    release_file: PathBuf,
    _dir: tempfile::TempDir,
    faults: Arc<Faults>,
    config: QuadRigConfig,
}

impl std::fmt::Debug for RobotEmulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotEmulator").field("pty", &self.pty_path).field("tracker", &self.tracker_to).finish()
    }
}

/// Where the tracker's poses go: the rig's listen address (loopback for a wildcard host); a
/// port 0 is replaced by a free one.
fn tracker_target(t: Option<&TrackerConfig>) -> Result<SocketAddr, RigError> {
    let listen: SocketAddr = match t {
        Some(t) => t.listen.parse().map_err(|e| RigError::Invalid(format!("tracker.listen: {e}")))?,
        None => "127.0.0.1:0".parse().expect("literal"),
    };
    let ip = if listen.ip().is_unspecified() { "127.0.0.1".parse().expect("literal") } else { listen.ip() };
    let port = if listen.port() == 0 {
        let probe = std::net::UdpSocket::bind(SocketAddr::new(ip, 0))
            .map_err(|e| RigError::Io(format!("emulated tracker: {e}")))?;
        probe.local_addr().map_err(|e| RigError::Io(e.to_string()))?.port()
    } else {
        listen.port()
    };
    Ok(SocketAddr::new(ip, port))
}

fn limb_goals(slots: &[ServoSlot], goals: &[f64]) -> [JointPair; 4] {
    let mut out = [JointPair::default(); 4];
    for (s, &g) in slots.iter().zip(goals) {
        out[s.limb][s.joint] = g;
    }
    out
}

impl RobotEmulator {
    /// Starts the servos of `cfg` and a tracker at `tracker_hz` over `plant`, whose limbs must
    /// already rest where the servos should report them.
    pub fn start(
        cfg: &QuadRigConfig,
        mut plant: Box<dyn RobotPlant>,
        faults: Arc<Faults>,
        tracker_hz: f64,
    ) -> Result<RobotEmulator, RigError> {
        cfg.validate()?;
        if !(tracker_hz.is_finite() && tracker_hz > 0.0) {
            return Err(RigError::Invalid(format!("tracker rate {tracker_hz} Hz")));
        }
        let slots = cfg.slots();
        let limbs = plant.limbs();
        let present: Vec<ServoReading> = slots.iter().map(|s| ServoReading::of_limb(&limbs[s.limb], s.joint)).collect();
        let shared = Arc::new(Mutex::new(Shared { goals: present.iter().map(|r| r.angle).collect(), present }));
        // One pty carries every servo, so all listen at the rate of the rig file written for it
        // (the first bus's); the XM430-W350's recommended supply is 12.0 V.
        let bus = BusEmulator::open(
            slots.iter().map(|s| s.map).collect(),
            cfg.bus[0].baud,
            12.0,
            shared.clone(),
            faults.clone(),
        )?;
        let pty_path = bus.path().to_path_buf();
        let tracker_to = tracker_target(cfg.tracker.as_ref())?;
        let sender = PoseSender::new(tracker_to).map_err(|e| RigError::Io(format!("emulated tracker: {e}")))?;
        let dir = tempfile::Builder::new()
            .prefix("safeswim-robot-")
            .tempdir()
            .map_err(|e| RigError::Io(format!("robot emulator: {e}")))?;
        let release_file = dir.path().join("released");
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();
        let s = stop.clone();
        threads.push(
            std::thread::Builder::new()
                .name("emulated-robot-bus".into())
                .spawn(move || bus.run(&s))
                .map_err(|e| RigError::Io(e.to_string()))?,
        );
        let (s, f, file) = (stop.clone(), faults.clone(), release_file.clone());
        threads.push(
            std::thread::Builder::new()
                .name("emulated-robot".into())
                .spawn(move || {
                    let period = plant.period_s();
                    let tracker_period = 1.0 / tracker_hz;
                    let start = Instant::now();
                    let (mut stepped, mut sent) = (0u64, 0u64);
                    while !s.load(Ordering::SeqCst) {
                        let elapsed = start.elapsed().as_secs_f64();
                        let due = (elapsed / period) as u64;
                        if due > stepped + 200 {
                            stepped = due - 200;
                        }
                        if stepped < due {
                            plant.hold(!file.exists());
                        }
                        while stepped < due {
                            let goals = limb_goals(&slots, &shared.lock().expect("emulator state").goals);
                            plant.advance(goals);
                            let limbs = plant.limbs();
                            let mut sh = shared.lock().expect("emulator state");
                            for (p, slot) in sh.present.iter_mut().zip(&slots) {
                                *p = ServoReading::of_limb(&limbs[slot.limb], slot.joint);
                            }
                            stepped += 1;
                        }
                        let tracker_due = (elapsed / tracker_period) as u64;
                        if tracker_due > sent {
                            sent = tracker_due;
                            if !f.tracker_silent.load(Ordering::SeqCst) {
                                let [x, y, yaw] = plant.planar_pose();
                                let _ = sender.send(elapsed, x, y, yaw);
                            }
                        }
                        std::thread::sleep(Duration::from_micros(500));
                    }
                })
                .map_err(|e| RigError::Io(e.to_string()))?,
        );
        let mut config = cfg.clone();
        let mut bus_cfg = cfg.bus[0].clone();
        bus_cfg.port = pty_path.display().to_string();
        config.bus = vec![bus_cfg];
        for l in [&mut config.limbs.p1, &mut config.limbs.p2, &mut config.limbs.p3, &mut config.limbs.p4]
            .into_iter()
            .flatten()
        {
            l.bus = None;
        }
        let timeout_ms = cfg.tracker.as_ref().map(|t| t.timeout_ms).unwrap_or(500);
        config.tracker = Some(TrackerConfig { listen: tracker_to.to_string(), timeout_ms });
        let quoted = shell_quote(&release_file);
        config.trial.release = Hook::Command(format!("touch {quoted}"));
        config.trial.catch = Hook::Command(format!("rm -f {quoted}"));
        Ok(RobotEmulator { stop, threads, pty_path, tracker_to, release_file, _dir: dir, faults, config })
    }

    /// Path of the pseudo-terminal the servos answer on.
    pub fn pty_path(&self) -> &Path {
        &self.pty_path
    }

    /// Where the emulated tracker sends its poses.
    pub fn tracker_addr(&self) -> SocketAddr {
        self.tracker_to
    }

    /// The file whose presence releases the body.
    pub fn release_file(&self) -> &Path {
        &self.release_file
    }

    /// The faults to switch.
    pub fn faults(&self) -> Arc<Faults> {
        self.faults.clone()
    }

    /// The rig file with this emulator's port, tracker address and release/catch hooks.
    pub fn rig_config(&self) -> QuadRigConfig {
        self.config.clone()
    }
}

fn shell_quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', r"'\''"))
}

impl Drop for RobotEmulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}
