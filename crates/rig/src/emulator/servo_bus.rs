//! Emulated XM430-W350 servos (the limb's two, the quadruped's eight) on a pseudo-terminal,
//! Dynamixel Protocol 2.0: the host opens the pty's slave path as if it were a U2D2 adapter; the
//! emulator answers on the master side.
//!
//! **Control table.** Every register from Model Number (0) to Present Temperature (146) has the
//! address, width, access and factory default of the XM430-W350 e-Manual
//! (<https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#control-table>, listed in
//! [`ct::XM430_W350`]), except ID (7) and Baud Rate (8), which are the rig's: each servo has the
//! ID its joint maps to, and Baud Rate reads the value of the configured bus rate. Reads may span
//! several registers and the reserved bytes between them (which read 0), up to address 146.
//!
//! **Writes** are checked as a servo checks them, and a refused write changes nothing (the
//! result codes of the Protocol 2.0 status packet):
//! - a read-only or reserved address, any EEPROM address (< 64) while Torque Enable is 1, or an
//!   EEPROM address through the Secondary ID → Access Error (0x07);
//! - data that starts inside a register or stops inside one → Data Length Error (0x05);
//! - a value outside the register's own range (Operating Mode 2, Velocity Limit 2 000, …) →
//!   Data Range Error (0x04);
//! - a goal outside the bound another register sets (Goal Position outside Min/Max Position
//!   Limit in position control mode, Goal Velocity beyond ±Velocity Limit, Goal Current beyond
//!   ±Current Limit, Goal PWM beyond ±PWM Limit) → Data Limit Error (0x06);
//! - torque on while a hardware error is latched, or a goal while the bus watchdog has tripped
//!   → Access Error (the e-Manual's Bus Watchdog example answers the latter with a Data Range
//!   Error while calling the goals read-only; the emulator keeps the Access Error the rig's
//!   tests and driver expect).
//!
//! **What the stored values do.** The plant is a position-controlled joint, so the servo drives
//! its goal only with the torque on, in a position mode (3, 4 or 5) and with the watchdog not
//! tripped; in the other modes (current, velocity, PWM) the joint holds where it is — those
//! control laws are not emulated. Homing Offset (20) is added to the present position and taken
//! off the goal. Status Return Level (68) decides which instructions are answered. A new ID (7)
//! takes effect at once (the status packet of that write still carries the old one); a new Baud
//! Rate (8) makes the servo listen at that rate; Protocol Type (13) 1 makes it deaf to Protocol
//! 2.0. Drive Mode bit 3 (torque on by goal update) is honoured; bit 0 (reverse) and bit 2
//! (time-based profile), the gains, the profile registers, the voltage and temperature limits,
//! Return Delay Time, Startup Configuration and Shutdown are stored and read back only (answers
//! come as soon as the pty carries them; a hardware error always turns the torque off).
//!
//! **Live registers.** Realtime Tick counts ms; Present Position, Velocity and Current come from
//! the plant; Present PWM is the DC-motor estimate `885·(I/I_stall + ω/ω_no-load)` from the
//! XM430-W350 figures at 12 V (2.3 A stall, 46 rpm no load); Moving is |Present Velocity| above
//! Moving Threshold; Moving Status has In-Position within [`IN_POSITION_PULSES`] in the position
//! modes and the profile type of bits 4–5; Position Trajectory is the goal and Velocity
//! Trajectory 0, as with no profile; Present Input Voltage is the configured supply and Present
//! Temperature [`PRESENT_TEMPERATURE`].
//!
//! **Instructions:** Ping, Read, Write, Sync Read, Sync Write, Bulk Read, Bulk Write (others:
//! Instruction Error). In a Sync or Bulk Read each servo answers after the one before it, so a
//! servo that stays silent — absent, silenced by a fault, at another baud rate, or with Status
//! Return Level 0 — silences the ones after it in that read, as on a real bus.
//!
//! **Baud rate.** A real UART at the wrong rate sees framing garbage. The pty's master and slave
//! share one termios, so before decoding what arrived the emulator reads the speed the host set
//! on its port; bytes sent at a rate no servo listens at are discarded and nothing is answered.
//!
//! **Bus watchdog.** As on the X series: with the torque on and no packet for its period the
//! servo stops where it is, Profile Acceleration and Velocity become 0, the register reads 0xFF
//! and goal writes are refused until it is written 0.

use super::{Faults, Shared};
use crate::dxl::control_table::{self as ct, Access, Entry, Range, Register};
use crate::dxl::packet::{self, instruction, result, Decoder, BROADCAST_ID, ERROR_ALERT};
use crate::dxl::JointMap;
use crate::fd::wait_readable;
use crate::RigError;
use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::{AsFd, AsRawFd, FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Model number the emulated servos report (XM430-W350).
pub const MODEL: u16 = 1020;
/// Firmware version they report (v45 and later have Startup Configuration and Drive Mode bit 3).
pub const FIRMWARE: u8 = 48;
/// Present Temperature (146) the servos report (°C): a servo at rest in a lab.
pub const PRESENT_TEMPERATURE: u8 = 30;
/// Goal–present deviation (pulses) within which Moving Status reports In-Position. The
/// e-Manual calls it "a predefined value" without giving it; 20 pulses is 1.8°.
pub const IN_POSITION_PULSES: i64 = 20;
/// XM430-W350 at 12 V (e-Manual, Specifications): stall current (A), for Present PWM.
const STALL_CURRENT_A: f64 = 2.3;
/// XM430-W350 at 12 V: no-load speed (rpm), for Present PWM.
const NO_LOAD_RPM: f64 = 46.0;

const TABLE: usize = ct::TABLE_END as usize;

/// Which instructions a servo answers at each Status Return Level (68): 0 Ping only, 1 Ping
/// and reads, 2 everything.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Answers {
    Ping = 0,
    Read = 1,
    All = 2,
}

/// How an instruction's ID addresses a servo.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Target {
    Primary,
    Broadcast,
    /// Its Secondary ID (12): RAM writes only, never a status packet.
    Secondary,
}

#[derive(Debug, Clone)]
struct Servo {
    /// The joint's mapping (direction, zero offset); the ID in effect is register 7.
    map: JointMap,
    /// The stored registers; the live ones are filled in by [`BusEmulator::table`].
    regs: [u8; TABLE],
    tripped: bool,
}

fn decode(bytes: &[u8], signed: bool) -> i64 {
    let mut b = [0u8; 8];
    b[..bytes.len()].copy_from_slice(bytes);
    let v = u64::from_le_bytes(b);
    if signed && !bytes.is_empty() {
        let shift = 64 - 8 * bytes.len() as u32;
        ((v << shift) as i64) >> shift
    } else {
        v as i64
    }
}

impl Servo {
    fn new(map: JointMap, baud_value: u8, present_ticks: i32) -> Self {
        let mut s = Servo { map, regs: [0; TABLE], tripped: false };
        for e in ct::XM430_W350 {
            if let Some(d) = e.default {
                s.set(e.register, d);
            }
        }
        s.set(ct::FIRMWARE_VERSION, FIRMWARE as i64);
        s.set(ct::ID, map.id as i64);
        s.set(ct::BAUD_RATE, baud_value as i64);
        // At power-on the goals allow full output and the goal position is where the horn is.
        s.set(ct::GOAL_PWM, s.get(ct::PWM_LIMIT));
        s.set(ct::GOAL_CURRENT, s.get(ct::CURRENT_LIMIT));
        s.set(ct::GOAL_VELOCITY, 0);
        s.set(ct::GOAL_POSITION, present_ticks as i64);
        s
    }

    fn get(&self, r: Register) -> i64 {
        let signed = ct::entry_at(r.address).is_some_and(|e| e.signed);
        decode(&self.regs[r.address as usize..r.end() as usize], signed)
    }

    fn set(&mut self, r: Register, v: i64) {
        let w = r.width as usize;
        self.regs[r.address as usize..r.end() as usize].copy_from_slice(&v.to_le_bytes()[..w]);
    }

    fn id(&self) -> u8 {
        self.regs[ct::ID.address as usize]
    }

    fn torque(&self) -> bool {
        self.regs[ct::TORQUE_ENABLE.address as usize] == 1
    }

    fn mode(&self) -> u8 {
        self.regs[ct::OPERATING_MODE.address as usize]
    }

    fn position_mode(&self) -> bool {
        matches!(self.mode(), ct::MODE_POSITION | ct::MODE_EXTENDED_POSITION | ct::MODE_CURRENT_POSITION)
    }

    fn baud(&self) -> u32 {
        ct::BAUD_RATES[self.regs[ct::BAUD_RATE.address as usize] as usize]
    }

    fn homing(&self) -> i64 {
        self.get(ct::HOMING_OFFSET)
    }

    fn answers(&self, what: Answers) -> bool {
        self.regs[ct::STATUS_RETURN_LEVEL.address as usize] >= what as u8
    }
}

/// The bus emulator; [`BusEmulator::run`] serves it until the stop flag is raised.
pub struct BusEmulator {
    master: File,
    _slave: OwnedFd,
    path: PathBuf,
    servos: Vec<Servo>,
    shared: Arc<Mutex<Shared>>,
    faults: Arc<Faults>,
    decoder: Decoder,
    params: Vec<u8>,
    tx: Vec<u8>,
    replies: u64,
    last_packet: Instant,
    started: Instant,
    input_voltage: u16,
    /// The speed the host's port is set to, read when its last bytes arrived.
    line_bps: u32,
}

impl BusEmulator {
    /// Opens a pseudo-terminal pair for servos mapped as `maps` on a bus at `baud` bps (an X-series
    /// rate), powered at `supply_v` volts; servo `k` reads and drives slot `k` of the shared state.
    pub(crate) fn open(
        maps: Vec<JointMap>,
        baud: u32,
        supply_v: f64,
        shared: Arc<Mutex<Shared>>,
        faults: Arc<Faults>,
    ) -> Result<Self, RigError> {
        let baud_value = ct::baud_register_value(baud)
            .ok_or_else(|| RigError::Invalid(format!("emulated servos: {baud} bps is not an X-series baud rate")))?;
        let (mut m, mut s) = (-1, -1);
        // SAFETY: openpty writes two descriptors; name, termios and winsize may be null.
        let r =
            unsafe { libc::openpty(&mut m, &mut s, std::ptr::null_mut(), std::ptr::null_mut(), std::ptr::null_mut()) };
        if r != 0 {
            return Err(RigError::Io(format!("openpty: {}", std::io::Error::last_os_error())));
        }
        // SAFETY: both descriptors were just created and are owned here.
        let (master, slave) = unsafe { (OwnedFd::from_raw_fd(m), OwnedFd::from_raw_fd(s)) };
        let mut name = [0 as libc::c_char; 128];
        // SAFETY: the buffer is valid for its length.
        if unsafe { libc::ttyname_r(slave.as_raw_fd(), name.as_mut_ptr(), name.len()) } != 0 {
            return Err(RigError::Io("ttyname_r failed on the pty slave".into()));
        }
        // SAFETY: ttyname_r NUL-terminated the buffer.
        let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }.to_string_lossy().into_owned();
        // SAFETY: valid descriptor; O_NONBLOCK on the master.
        unsafe {
            let fl = libc::fcntl(master.as_raw_fd(), libc::F_GETFL);
            libc::fcntl(master.as_raw_fd(), libc::F_SETFL, fl | libc::O_NONBLOCK);
        }
        let present = shared.lock().expect("emulator state").present.clone();
        let servos =
            maps.into_iter().zip(present).map(|(map, p)| Servo::new(map, baud_value, map.to_ticks(p.angle))).collect();
        let now = Instant::now();
        Ok(BusEmulator {
            master: File::from(master),
            _slave: slave,
            path: PathBuf::from(path),
            servos,
            shared,
            faults,
            decoder: Decoder::new(),
            params: Vec::with_capacity(packet::MAX_PACKET),
            tx: Vec::with_capacity(64),
            replies: 0,
            last_packet: now,
            started: now,
            input_voltage: (supply_v * 10.0).round().clamp(0.0, u16::MAX as f64) as u16,
            line_bps: 0,
        })
    }

    /// The pty slave path a host opens.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Serves until `stop` is raised.
    pub fn run(mut self, stop: &AtomicBool) {
        while !stop.load(Ordering::SeqCst) {
            self.check_watchdog();
            match wait_readable(self.master.as_fd(), Duration::from_millis(5)) {
                Ok(true) => {}
                Ok(false) => continue,
                Err(_) => break,
            }
            let n = match (&self.master).read(self.decoder.spare()) {
                Ok(n) => n,
                Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted) => 0,
                // EIO: no process has the slave open right now; wait for one.
                Err(_) => {
                    std::thread::sleep(Duration::from_millis(5));
                    continue;
                }
            };
            if n == 0 {
                continue;
            }
            self.line_bps = line_speed(&self.master).unwrap_or(0);
            if !self.servos.iter().any(|s| s.baud() == self.line_bps) {
                // Sent at a rate no servo listens at: garbage on every UART, never a packet.
                self.decoder.clear();
                continue;
            }
            self.decoder.commit(n);
            loop {
                let mut params = std::mem::take(&mut self.params);
                let (id, inst) = match self.decoder.next_packet() {
                    Ok(Some(p)) => {
                        params.clear();
                        params.extend_from_slice(p.params);
                        (p.id, p.instruction)
                    }
                    Ok(None) => {
                        self.params = params;
                        break;
                    }
                    Err(_) => {
                        self.params = params;
                        continue; // a real servo ignores corrupt packets
                    }
                };
                self.last_packet = Instant::now();
                if !self.faults.dxl_silent.load(Ordering::SeqCst) {
                    self.handle(id, inst, &params);
                }
                self.params = params;
            }
        }
    }

    /// Whether servo `k` hears the host: same baud rate, Protocol 2.0.
    fn hears(&self, k: usize) -> bool {
        let s = &self.servos[k];
        s.baud() == self.line_bps && s.regs[ct::PROTOCOL_TYPE.address as usize] == 2
    }

    /// The servo that hears the host and has primary ID `id`.
    fn index(&self, id: u8) -> Option<usize> {
        (0..self.servos.len()).find(|&k| self.servos[k].id() == id && self.hears(k))
    }

    fn target(&self, k: usize, id: u8) -> Option<Target> {
        if !self.hears(k) {
            return None;
        }
        let s = &self.servos[k];
        let secondary = s.regs[ct::SECONDARY_ID.address as usize];
        if id == BROADCAST_ID {
            Some(Target::Broadcast)
        } else if s.id() == id {
            Some(Target::Primary)
        } else if secondary < 253 && secondary == id {
            Some(Target::Secondary)
        } else {
            None
        }
    }

    fn check_watchdog(&mut self) {
        let idle = self.last_packet.elapsed().as_secs_f64();
        let mut changed = false;
        for k in 0..self.servos.len() {
            let s = &self.servos[k];
            let period = s.regs[ct::BUS_WATCHDOG.address as usize] as f64 * ct::WATCHDOG_UNIT_S;
            // The watchdog only watches while the torque is on (e-Manual, Bus Watchdog(98)).
            if period > 0.0 && s.torque() && !s.tripped && idle > period {
                let stop_at = self.present_of(k).0 as i64 + s.homing();
                let s = &mut self.servos[k];
                s.tripped = true;
                s.set(ct::GOAL_POSITION, stop_at);
                s.set(ct::PROFILE_ACCELERATION, 0);
                s.set(ct::PROFILE_VELOCITY, 0);
                changed = true;
            }
        }
        if changed {
            self.push_goals();
        }
    }

    /// (position ticks without the homing offset, velocity units, current units) of servo `k`
    /// from the plant.
    fn present_of(&self, k: usize) -> (i32, i32, i16) {
        let p = self.shared.lock().expect("emulator state").present[k];
        let m = &self.servos[k].map;
        let d = m.direction as f64;
        let current = (d * p.current.unwrap_or(0.0) / ct::AMPERE_PER_CURRENT_UNIT)
            .round()
            .clamp(i16::MIN as f64, i16::MAX as f64) as i16;
        (m.to_ticks(p.angle), (d * p.velocity / ct::RAD_S_PER_VELOCITY_UNIT).round() as i32, current)
    }

    /// Hands the plant the goals; a servo that does not drive its goal holds where it is.
    fn push_goals(&mut self) {
        let targets: Vec<f64> = (0..self.servos.len())
            .map(|k| {
                let s = &self.servos[k];
                let ticks = if s.torque() && !s.tripped && s.position_mode() {
                    (s.get(ct::GOAL_POSITION) - s.homing()).clamp(i32::MIN as i64, i32::MAX as i64) as i32
                } else {
                    self.present_of(k).0
                };
                s.map.to_angle(ticks)
            })
            .collect();
        let mut sh = self.shared.lock().expect("emulator state");
        for (g, t) in sh.goals.iter_mut().zip(targets) {
            *g = t;
        }
    }

    /// The Hardware Error Status servo `k` raises: the injected one, on every servo or on the
    /// one `dxl_alert_id` names.
    fn hardware_error(&self, k: usize) -> u8 {
        let only = self.faults.dxl_alert_id.load(Ordering::SeqCst);
        if only != 0 && only != self.servos[k].id() {
            return 0;
        }
        self.faults.dxl_hardware_error.load(Ordering::SeqCst)
    }

    /// Whether servo `k` has stopped answering (`dxl_silent_id`).
    fn silent(&self, k: usize) -> bool {
        let id = self.faults.dxl_silent_id.load(Ordering::SeqCst);
        id != 0 && id == self.servos[k].id()
    }

    /// Servo `k`'s whole control table as a read sees it now.
    fn table(&self, k: usize) -> [u8; TABLE] {
        let s = &self.servos[k];
        let mut t = s.clone();
        t.regs[ct::HARDWARE_ERROR_STATUS.address as usize] = self.hardware_error(k);
        if s.tripped {
            t.regs[ct::BUS_WATCHDOG.address as usize] = 0xFF;
        }
        t.set(ct::REALTIME_TICK, (self.started.elapsed().as_millis() % 32_768) as i64);
        let (raw, vel, cur) = self.present_of(k);
        let pos = raw as i64 + s.homing();
        let driven = s.torque() && !s.tripped;
        let moving = (vel as i64).abs() > s.get(ct::MOVING_THRESHOLD);
        t.set(ct::MOVING, moving as i64);
        let goal = s.get(ct::GOAL_POSITION);
        let in_position = driven && s.position_mode() && (goal - pos).abs() <= IN_POSITION_PULSES;
        // Bits 4–5, the profile type: 00 none (step), 01 rectangular, 11 trapezoidal.
        let profile = match (s.get(ct::PROFILE_VELOCITY), s.get(ct::PROFILE_ACCELERATION)) {
            (0, _) => 0b00,
            (_, 0) => 0b01,
            _ => 0b11,
        };
        t.set(ct::MOVING_STATUS, (profile << 4) | in_position as i64);
        let pwm = if driven {
            let amps = cur as f64 * ct::AMPERE_PER_CURRENT_UNIT;
            let rpm = vel as f64 * ct::RPM_PER_VELOCITY_UNIT;
            (ct::PWM_FULL_SCALE * (amps / STALL_CURRENT_A + rpm / NO_LOAD_RPM)).round()
        } else {
            0.0
        };
        let pwm_limit = s.get(ct::PWM_LIMIT) as f64;
        t.set(ct::PRESENT_PWM, pwm.clamp(-pwm_limit, pwm_limit) as i64);
        t.set(ct::PRESENT_CURRENT, cur as i64);
        t.set(ct::PRESENT_VELOCITY, vel as i64);
        t.set(ct::PRESENT_POSITION, pos);
        t.set(ct::VELOCITY_TRAJECTORY, 0);
        t.set(ct::POSITION_TRAJECTORY, if driven && s.position_mode() { goal } else { pos });
        t.set(ct::PRESENT_INPUT_VOLTAGE, self.input_voltage as i64);
        t.set(ct::PRESENT_TEMPERATURE, PRESENT_TEMPERATURE as i64);
        t.regs
    }

    /// Sends servo `k`'s status packet under `id` (the ID it had when the instruction came).
    fn reply_as(&mut self, k: usize, id: u8, error: u8, data: &[u8]) {
        if self.silent(k) {
            return;
        }
        let hw = self.hardware_error(k);
        let error = if hw != 0 { error | ERROR_ALERT } else { error };
        packet::encode_status(&mut self.tx, id, error, data);
        self.replies += 1;
        let n = self.faults.dxl_corrupt_one_in.load(Ordering::SeqCst) as u64;
        if n > 0 && self.replies.is_multiple_of(n) {
            let last = self.tx.len() - 1;
            self.tx[last] ^= 0x5A;
        }
        let _ = write_within(&self.master, &self.tx, Duration::from_secs(2));
    }

    fn reply(&mut self, k: usize, error: u8, data: &[u8]) {
        let id = self.servos[k].id();
        self.reply_as(k, id, error, data);
    }

    /// `len` bytes from `addr` of servo `k`, or the result code that refuses the read.
    fn read_block(&self, k: usize, addr: u16, len: u16) -> Result<Vec<u8>, u8> {
        if len == 0 {
            return Err(result::DATA_LENGTH);
        }
        let end = addr as usize + len as usize;
        if end > TABLE {
            return Err(result::ACCESS); // beyond Present Temperature: not emulated
        }
        Ok(self.table(k)[addr as usize..end].to_vec())
    }

    /// Answers one read of servo `k` (Read, Sync Read, Bulk Read); false when it stays silent.
    fn answer_read(&mut self, k: usize, addr: u16, len: u16) -> bool {
        if self.silent(k) || !self.servos[k].answers(Answers::Read) {
            return false;
        }
        match self.read_block(k, addr, len) {
            Ok(d) => self.reply(k, 0, &d),
            Err(code) => self.reply(k, code, &[]),
        }
        true
    }

    /// Checks a write of `data` at `addr` to servo `k` against the control table; returns the
    /// registers it covers with their new values, or the result code that refuses it.
    fn check_write(&self, k: usize, addr: u16, data: &[u8], target: Target) -> Result<Vec<(Entry, i64)>, u8> {
        let s = &self.servos[k];
        if data.is_empty() {
            return Err(result::DATA_LENGTH);
        }
        let end = addr as usize + data.len();
        if end > TABLE {
            return Err(result::ACCESS);
        }
        let mut covered = Vec::new();
        let mut a = addr;
        while (a as usize) < end {
            let Some(e) = ct::entry_at(a) else {
                return Err(if ct::entry_containing(a).is_some() { result::DATA_LENGTH } else { result::ACCESS });
            };
            if e.access == Access::Read {
                return Err(result::ACCESS);
            }
            if e.register.end() as usize > end {
                return Err(result::DATA_LENGTH);
            }
            let at = (a - addr) as usize;
            covered.push((*e, decode(&data[at..at + e.register.width as usize], e.signed)));
            a = e.register.end();
        }
        let goals = [ct::GOAL_PWM, ct::GOAL_CURRENT, ct::GOAL_VELOCITY, ct::GOAL_POSITION];
        for (e, v) in &covered {
            let r = e.register;
            // The EEPROM area is locked while the torque is on, and never writable through the
            // Secondary ID.
            if r.address < ct::EEPROM_END && (s.torque() || target == Target::Secondary) {
                return Err(result::ACCESS);
            }
            if r == ct::TORQUE_ENABLE && *v == 1 && self.hardware_error(k) != 0 {
                return Err(result::ACCESS); // torque cannot come back while a hardware error is latched
            }
            if s.tripped && goals.contains(&r) {
                return Err(result::ACCESS);
            }
        }
        for (e, v) in &covered {
            let v = *v;
            let code = match e.range {
                Range::Any => None,
                Range::Span(lo, hi) => (!(lo..=hi).contains(&v)).then_some(result::DATA_RANGE),
                Range::OneOf(ok) => (!ok.contains(&v)).then_some(result::DATA_RANGE),
                Range::Bits(mask) => (v & !(mask as i64) != 0).then_some(result::DATA_RANGE),
                Range::PlusMinus(limit) => (v.abs() > s.get(limit)).then_some(result::DATA_LIMIT),
                Range::GoalPosition if s.mode() == ct::MODE_POSITION => {
                    let (lo, hi) = (s.get(ct::MIN_POSITION_LIMIT), s.get(ct::MAX_POSITION_LIMIT));
                    (!(lo..=hi).contains(&v)).then_some(result::DATA_LIMIT)
                }
                Range::GoalPosition => (v.abs() > ct::EXTENDED_POSITION_SPAN).then_some(result::DATA_RANGE),
            };
            if let Some(c) = code {
                return Err(c);
            }
        }
        Ok(covered)
    }

    /// Applies a write to servo `k` if the servo accepts it; returns the status result code.
    fn write_block(&mut self, k: usize, addr: u16, data: &[u8], target: Target) -> u8 {
        if self.silent(k) {
            return 0; // a servo that has gone from the bus takes nothing either
        }
        let covered = match self.check_write(k, addr, data, target) {
            Ok(c) => c,
            Err(code) => return code,
        };
        let hw = self.hardware_error(k);
        let s = &mut self.servos[k];
        s.regs[addr as usize..addr as usize + data.len()].copy_from_slice(data);
        for (e, v) in covered {
            if e.register == ct::BUS_WATCHDOG && v == 0 {
                s.tripped = false;
            }
            let is_goal = matches!(e.range, Range::PlusMinus(_) | Range::GoalPosition);
            // Drive Mode bit 3, torque on by goal update.
            if is_goal && s.regs[ct::DRIVE_MODE.address as usize] & 0x08 != 0 && hw == 0 {
                s.set(ct::TORQUE_ENABLE, 1);
            }
        }
        self.push_goals();
        0
    }

    fn handle(&mut self, id: u8, inst: u8, p: &[u8]) {
        // The X series drops torque when a hardware error shuts it down.
        let mut dropped = false;
        for k in 0..self.servos.len() {
            if self.hardware_error(k) != 0 && self.servos[k].torque() {
                self.servos[k].set(ct::TORQUE_ENABLE, 0);
                dropped = true;
            }
        }
        if dropped {
            self.push_goals();
        }
        let u16le = |i: usize| p.get(i..i + 2).map(|b| u16::from_le_bytes([b[0], b[1]]));
        match inst {
            instruction::PING => {
                for k in 0..self.servos.len() {
                    // Every Status Return Level answers a Ping; the Secondary ID never does.
                    if matches!(self.target(k, id), Some(Target::Primary | Target::Broadcast))
                        && self.servos[k].answers(Answers::Ping)
                    {
                        let mut d = MODEL.to_le_bytes().to_vec();
                        d.push(FIRMWARE);
                        self.reply(k, 0, &d);
                    }
                }
            }
            instruction::READ => {
                let (Some(k), Some(addr), Some(len)) = (self.index(id), u16le(0), u16le(2)) else { return };
                self.answer_read(k, addr, len);
            }
            instruction::WRITE => {
                let Some(addr) = u16le(0) else { return };
                for k in 0..self.servos.len() {
                    let Some(target) = self.target(k, id) else { continue };
                    let before = self.servos[k].id();
                    let code = self.write_block(k, addr, &p[2..], target);
                    if target == Target::Primary && self.servos[k].answers(Answers::All) {
                        self.reply_as(k, before, code, &[]);
                    }
                }
            }
            instruction::SYNC_READ => {
                let (Some(addr), Some(len)) = (u16le(0), u16le(2)) else { return };
                for &sid in p.get(4..).unwrap_or(&[]) {
                    // The servos after a silent one wait for its answer in vain.
                    let Some(k) = self.index(sid) else { break };
                    if !self.answer_read(k, addr, len) {
                        break;
                    }
                }
            }
            instruction::BULK_READ => {
                for item in p.chunks_exact(5) {
                    let (sid, addr, len) =
                        (item[0], u16::from_le_bytes([item[1], item[2]]), u16::from_le_bytes([item[3], item[4]]));
                    let Some(k) = self.index(sid) else { break };
                    if !self.answer_read(k, addr, len) {
                        break;
                    }
                }
            }
            instruction::SYNC_WRITE => {
                let (Some(addr), Some(len)) = (u16le(0), u16le(2)) else { return };
                let len = len as usize;
                let mut rest = p.get(4..).unwrap_or(&[]);
                while rest.len() > len {
                    let (sid, data) = (rest[0], &rest[1..1 + len]);
                    if let Some(k) = self.index(sid) {
                        self.write_block(k, addr, data, Target::Primary);
                    }
                    rest = &rest[1 + len..];
                }
            }
            instruction::BULK_WRITE => {
                let mut rest = p;
                while rest.len() >= 5 {
                    let (sid, addr) = (rest[0], u16::from_le_bytes([rest[1], rest[2]]));
                    let len = u16::from_le_bytes([rest[3], rest[4]]) as usize;
                    let Some(data) = rest.get(5..5 + len) else { break };
                    if let Some(k) = self.index(sid) {
                        self.write_block(k, addr, data, Target::Primary);
                    }
                    rest = &rest[5 + len..];
                }
            }
            _ => {
                if let Some(k) = self.index(id) {
                    if self.servos[k].answers(Answers::All) {
                        self.reply(k, result::INSTRUCTION, &[]);
                    }
                }
            }
        }
    }
}

/// The output speed (bps) the host set on the pty. Master and slave share one termios (the
/// master's TCGETS reads the slave's), so this is the rate the host's serial port was opened at.
#[cfg(all(
    any(target_os = "linux", target_os = "android"),
    not(any(target_arch = "powerpc", target_arch = "powerpc64"))
))]
fn line_speed(master: &File) -> Option<u32> {
    // TCGETS2's c_ospeed holds the rate in bps whether it was set with a Bxxx constant or with
    // BOTHER (as `serial2` does); cfgetospeed would only see BOTHER.
    // SAFETY: termios2 is plain data; TCGETS2 fills it.
    let mut t: libc::termios2 = unsafe { std::mem::zeroed() };
    // SAFETY: a valid descriptor and a pointer to a termios2 that outlives the call.
    let r = unsafe { libc::ioctl(master.as_raw_fd(), libc::TCGETS2, &mut t as *mut libc::termios2) };
    (r == 0).then_some(t.c_ospeed)
}

/// The output speed (bps) the host set on the pty (see the Linux version).
#[cfg(not(all(
    any(target_os = "linux", target_os = "android"),
    not(any(target_arch = "powerpc", target_arch = "powerpc64"))
)))]
fn line_speed(master: &File) -> Option<u32> {
    // SAFETY: termios is plain data; tcgetattr fills it.
    let mut t: libc::termios = unsafe { std::mem::zeroed() };
    // SAFETY: a valid descriptor and a pointer to a termios that outlives the call.
    if unsafe { libc::tcgetattr(master.as_raw_fd(), &mut t) } != 0 {
        return None;
    }
    // SAFETY: t was filled by tcgetattr.
    let speed = unsafe { libc::cfgetospeed(&t) };
    speed_bps(speed)
}

/// On the BSDs and macOS a speed_t is the rate in bps.
#[cfg(not(any(target_os = "linux", target_os = "android")))]
fn speed_bps(speed: libc::speed_t) -> Option<u32> {
    u32::try_from(speed).ok()
}

/// On Linux without termios2 a speed_t is a Bxxx constant.
#[cfg(all(any(target_os = "linux", target_os = "android"), any(target_arch = "powerpc", target_arch = "powerpc64")))]
fn speed_bps(speed: libc::speed_t) -> Option<u32> {
    Some(match speed {
        libc::B9600 => 9_600,
        libc::B57600 => 57_600,
        libc::B115200 => 115_200,
        libc::B1000000 => 1_000_000,
        libc::B2000000 => 2_000_000,
        libc::B3000000 => 3_000_000,
        libc::B4000000 => 4_000_000,
        _ => return None,
    })
}

/// Writes all of `bytes` to the non-blocking pty master, waiting while its buffer is full, for
/// at most `limit` (a host that stopped reading must not stall the emulator).
fn write_within(mut master: &File, mut bytes: &[u8], limit: Duration) -> std::io::Result<()> {
    let deadline = Instant::now() + limit;
    while !bytes.is_empty() {
        match master.write(bytes) {
            Ok(n) => bytes = &bytes[n..],
            Err(e)
                if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted)
                    && Instant::now() < deadline =>
            {
                std::thread::sleep(Duration::from_micros(200));
            }
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_registers_sign_extend_and_unsigned_ones_do_not() {
        assert_eq!(decode(&[0xFF, 0xFF], true), -1);
        assert_eq!(decode(&[0xFF, 0xFF], false), 65_535);
        assert_eq!(decode(&(-5000i32).to_le_bytes(), true), -5000);
        assert_eq!(decode(&[0x88, 0x13, 0, 0], false), 5000);
    }
}
