//! Servos on one Dynamixel bus — the limb's two, or the quadruped's eight (or the share of them
//! one port carries): every control period is one Sync Write of every goal position and one
//! Sync Read of every velocity and position (and Present Current, where the servo has it).
//!
//! Transactions retry on a timeout or a corrupt answer (counted in [`BusStats`]); a status
//! packet with the hardware-alert bit set is answered by reading register 70 and reported as
//! [`DxlError::HardwareAlert`], a non-zero result code as [`DxlError::Result`].

use super::control_table::{self as ct, Register};
use super::error::DxlError;
use super::packet::{self, instruction, Decoder, BROADCAST_ID, ERROR_ALERT};
use crate::devices::{ServoBus, ServoInfo};
use crate::serial::SerialLink;
use safeswim_core::plant::LimbReading;
use safeswim_core::JointPair;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// How one joint maps onto its servo.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointMap {
    /// Servo ID on the bus (0..=252).
    pub id: u8,
    /// +1 when the joint angle grows with the servo position, −1 when the servo is mounted
    /// mirrored.
    #[serde(default = "one")]
    pub direction: i8,
    /// Servo position (ticks) at joint angle 0 rad.
    pub zero_offset: i32,
}

fn one() -> i8 {
    1
}

impl JointMap {
    /// Joint angle (rad) → servo position (ticks), rounded.
    pub fn to_ticks(&self, angle: f64) -> i32 {
        (self.zero_offset as f64 + self.direction as f64 * angle / ct::RAD_PER_TICK).round() as i32
    }

    /// Servo position (ticks) → joint angle (rad).
    pub fn to_angle(&self, ticks: i32) -> f64 {
        self.direction as f64 * (ticks - self.zero_offset) as f64 * ct::RAD_PER_TICK
    }

    /// Servo velocity (0.229 rpm units) → joint rate (rad/s).
    pub fn to_rate(&self, units: i32) -> f64 {
        self.direction as f64 * units as f64 * ct::RAD_S_PER_VELOCITY_UNIT
    }

    /// Present Current (2.69 mA units) → motor current (A) with the joint's sign.
    pub fn to_current(&self, units: i16) -> f64 {
        self.direction as f64 * units as f64 * ct::AMPERE_PER_CURRENT_UNIT
    }
}

/// What the bus recovered from, counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct BusStats {
    /// Transactions completed.
    pub transactions: u64,
    /// Retries after a timeout or a corrupt answer.
    pub retries: u64,
    /// Answers that did not arrive in time.
    pub timeouts: u64,
    /// Answers dropped for a bad CRC or framing.
    pub corrupt: u64,
    /// Status packets from another servo than the one awaited, skipped: late answers to a
    /// transaction that was already retried (a Sync Read whose first answer was corrupt leaves
    /// the later servos' answers of that round on the wire).
    pub stale: u64,
}

impl std::ops::Add for BusStats {
    type Output = BusStats;
    fn add(self, o: BusStats) -> BusStats {
        BusStats {
            transactions: self.transactions + o.transactions,
            retries: self.retries + o.retries,
            timeouts: self.timeouts + o.timeouts,
            corrupt: self.corrupt + o.corrupt,
            stale: self.stale + o.stale,
        }
    }
}

impl std::ops::Sub for BusStats {
    type Output = BusStats;
    /// The counts between two snapshots of the same bus (`later - earlier`).
    fn sub(self, o: BusStats) -> BusStats {
        BusStats {
            transactions: self.transactions - o.transactions,
            retries: self.retries - o.retries,
            timeouts: self.timeouts - o.timeouts,
            corrupt: self.corrupt - o.corrupt,
            stale: self.stale - o.stale,
        }
    }
}

/// One servo's present state in joint coordinates.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ServoReading {
    /// Joint angle (rad).
    pub angle: f64,
    /// Joint rate (rad/s).
    pub velocity: f64,
    /// Motor current (A, sign of the motor torque in servo coordinates), when it was read.
    pub current: Option<f64>,
}

impl ServoReading {
    /// What the servo of joint `joint` (0 hip, 1 knee) of limb `l` reports; a NaN current is
    /// one that was not read.
    pub fn of_limb(l: &LimbReading, joint: usize) -> Self {
        let current = l.current[joint];
        ServoReading {
            angle: l.joints.angle[joint],
            velocity: l.joints.velocity[joint],
            current: (!current.is_nan()).then_some(current),
        }
    }

    /// Writes this reading into joint `joint` (0 hip, 1 knee) of `l`, NaN for a current not read.
    pub fn into_limb(self, l: &mut LimbReading, joint: usize) {
        l.joints.angle[joint] = self.angle;
        l.joints.velocity[joint] = self.velocity;
        l.current[joint] = self.current.unwrap_or(f64::NAN);
    }
}

/// Bytes of the largest register block one servo returns in a Sync Read (current, velocity,
/// position: 10).
const MAX_BLOCK: usize = 16;

/// A Dynamixel Protocol 2.0 bus with a set of servos, each mapped onto one joint.
pub struct DynamixelBus<L: SerialLink> {
    link: L,
    joints: Vec<JointMap>,
    timeout: Duration,
    retries: u32,
    decoder: Decoder,
    tx: Vec<u8>,
    params: Vec<u8>,
    /// Each servo's last Sync Read answer: its error byte and data.
    rx: Vec<(u8, [u8; MAX_BLOCK])>,
    stats: BusStats,
}

impl<L: SerialLink> std::fmt::Debug for DynamixelBus<L> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DynamixelBus").field("joints", &self.joints).field("stats", &self.stats).finish()
    }
}

impl<L: SerialLink> DynamixelBus<L> {
    /// A bus over `link` for the servos `joints`, in the order goals are given and readings
    /// returned (the limb: hip, knee); each answer is awaited for `timeout`, and a failed
    /// transaction is tried `retries` more times.
    pub fn new(link: L, joints: Vec<JointMap>, timeout: Duration, retries: u32) -> Self {
        let n = joints.len();
        DynamixelBus {
            link,
            joints,
            timeout,
            retries,
            decoder: Decoder::new(),
            tx: Vec::with_capacity(64 + 5 * n),
            params: Vec::with_capacity(32 + 5 * n),
            rx: vec![(0, [0; MAX_BLOCK]); n],
            stats: BusStats::default(),
        }
    }

    /// The servos, in order.
    pub fn joints(&self) -> &[JointMap] {
        &self.joints
    }

    /// Pings every servo in order.
    pub fn ping_each(&mut self) -> Result<Vec<ServoInfo>, DxlError> {
        (0..self.joints.len()).map(|k| self.ping(self.joints[k].id)).collect()
    }

    /// Powers (`true`) or releases every motor. Every servo is written even when one fails (a
    /// safe stop must release the ones that answer); the first error is returned.
    pub fn set_torque_each(&mut self, on: bool) -> Result<(), DxlError> {
        let mut first = Ok(());
        for k in 0..self.joints.len() {
            let r = self.write(self.joints[k].id, ct::TORQUE_ENABLE, &[on as u8]);
            first = first.and(r);
        }
        first
    }

    /// Arms every servo's bus watchdog (`Duration::ZERO` disarms it and clears a tripped one);
    /// like [`Self::set_torque_each`], every servo is tried and the first error returned.
    pub fn set_watchdog_each(&mut self, timeout: Duration) -> Result<(), DxlError> {
        let units = (timeout.as_secs_f64() / ct::WATCHDOG_UNIT_S).ceil().clamp(0.0, 127.0) as u8;
        let mut first = Ok(());
        for k in 0..self.joints.len() {
            let id = self.joints[k].id;
            // A tripped watchdog reads −1 and must be cleared with 0 before a new value takes.
            let mut r = self.write(id, ct::BUS_WATCHDOG, &[0]);
            if units > 0 && r.is_ok() {
                r = self.write(id, ct::BUS_WATCHDOG, &[units]);
            }
            first = first.and(r);
        }
        first
    }

    /// One Sync Write of every servo's goal position, `angles[k]` (rad) for servo `k`.
    pub fn write_goals(&mut self, angles: &[f64]) -> Result<(), DxlError> {
        debug_assert_eq!(angles.len(), self.joints.len());
        let reg = ct::GOAL_POSITION;
        self.params.clear();
        self.params.extend_from_slice(&reg.address.to_le_bytes());
        self.params.extend_from_slice(&reg.width.to_le_bytes());
        for (j, &a) in self.joints.iter().zip(angles) {
            self.params.push(j.id);
            self.params.extend_from_slice(&j.to_ticks(a).to_le_bytes());
        }
        self.send(BROADCAST_ID, instruction::SYNC_WRITE)?;
        self.stats.transactions += 1;
        Ok(())
    }

    /// One Sync Read of every servo's velocity and position — and Present Current (register
    /// 126, 2.69 mA units on the XM/XH series) when `with_current` — into `out[k]` for servo `k`.
    pub fn read_states(&mut self, out: &mut [ServoReading], with_current: bool) -> Result<(), DxlError> {
        debug_assert_eq!(out.len(), self.joints.len());
        let reg = if with_current { ct::STATE_WITH_CURRENT } else { ct::STATE_BLOCK };
        self.sync_read(reg)?;
        let skip = if with_current { 2 } else { 0 };
        for ((o, (_, b)), j) in out.iter_mut().zip(&self.rx).zip(&self.joints) {
            let vel = i32::from_le_bytes([b[skip], b[skip + 1], b[skip + 2], b[skip + 3]]);
            let pos = i32::from_le_bytes([b[skip + 4], b[skip + 5], b[skip + 6], b[skip + 7]]);
            *o = ServoReading {
                angle: j.to_angle(pos),
                velocity: j.to_rate(vel),
                current: with_current.then(|| j.to_current(i16::from_le_bytes([b[0], b[1]]))),
            };
        }
        Ok(())
    }

    /// Counters so far.
    pub fn stats(&self) -> BusStats {
        self.stats
    }

    fn send(&mut self, id: u8, inst: u8) -> Result<(), DxlError> {
        self.link.discard_input()?;
        self.decoder.clear();
        packet::encode(&mut self.tx, id, inst, &[&self.params]);
        self.link.write_all(&self.tx)?;
        Ok(())
    }

    /// Waits for the status packet of `id`; copies its data into `out` (which must have the
    /// exact length expected) and returns its error byte.
    fn receive(&mut self, id: u8, out: &mut [u8]) -> Result<u8, DxlError> {
        let deadline = Instant::now() + self.timeout;
        loop {
            match self.decoder.next_packet() {
                Ok(Some(p)) => {
                    if p.instruction != instruction::STATUS {
                        continue; // an echo of our own instruction on a half-duplex adapter
                    }
                    if p.id != id {
                        // Discarding the input before each instruction cannot catch answers
                        // still in flight; skip them as the DynamixelSDK does, until the
                        // awaited servo answers or the deadline passes.
                        self.stats.stale += 1;
                        continue;
                    }
                    if p.data().len() != out.len() {
                        return Err(DxlError::WrongLength { id, expected: out.len(), got: p.data().len() });
                    }
                    out.copy_from_slice(p.data());
                    return Ok(p.error());
                }
                Ok(None) => {}
                Err(e) => return Err(e),
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(DxlError::Timeout { id, timeout_ms: self.timeout.as_millis() as u64 });
            }
            let n = self.link.read_timeout(self.decoder.spare(), deadline - now)?;
            self.decoder.commit(n);
        }
    }

    /// Turns a status error byte into an error, reading register 70 on a hardware alert.
    fn check_error(&mut self, id: u8, error: u8) -> Result<(), DxlError> {
        if error & ERROR_ALERT != 0 {
            let status = self.read_raw(id, ct::HARDWARE_ERROR_STATUS, false).map(|b| b[0]).unwrap_or(0xFF);
            return Err(DxlError::HardwareAlert { id, status });
        }
        if error & 0x7F != 0 {
            return Err(DxlError::Result { id, code: error & 0x7F });
        }
        Ok(())
    }

    fn retryable(e: &DxlError) -> bool {
        matches!(e, DxlError::Timeout { .. } | DxlError::ChecksumMismatch { .. } | DxlError::Malformed(_))
    }

    fn count(&mut self, e: &DxlError) {
        match e {
            DxlError::Timeout { .. } => self.stats.timeouts += 1,
            DxlError::ChecksumMismatch { .. } | DxlError::Malformed(_) => self.stats.corrupt += 1,
            _ => {}
        }
    }

    /// Sends `inst` to `id` with the parameters in `self.params` and waits for its status
    /// packet, retrying timeouts and corrupt answers up to `retries` times (each counted);
    /// returns the status error byte with the data copied into `out`.
    fn transact(&mut self, id: u8, inst: u8, out: &mut [u8]) -> Result<u8, DxlError> {
        let mut attempt = 0;
        loop {
            self.send(id, inst)?;
            if let Some(err) = self.receive_or_retry(id, out, &mut attempt)? {
                self.stats.transactions += 1;
                return Ok(err);
            }
        }
    }

    /// [`Self::receive`] under the retry rule every transaction shares: a failure is counted;
    /// a timeout or corrupt answer with a retry left is `Ok(None)` (the caller sends again),
    /// any other failure is returned.
    fn receive_or_retry(&mut self, id: u8, out: &mut [u8], attempt: &mut u32) -> Result<Option<u8>, DxlError> {
        match self.receive(id, out) {
            Ok(err) => Ok(Some(err)),
            Err(e) => {
                self.count(&e);
                if Self::retryable(&e) && *attempt < self.retries {
                    self.stats.retries += 1;
                    *attempt += 1;
                    Ok(None)
                } else {
                    Err(e)
                }
            }
        }
    }

    /// Reads up to 8 bytes of one register from one servo; `check` turns alert bits into errors.
    fn read_raw(&mut self, id: u8, reg: Register, check: bool) -> Result<[u8; 8], DxlError> {
        let mut out = [0u8; 8];
        let n = reg.width as usize;
        self.params.clear();
        self.params.extend_from_slice(&reg.address.to_le_bytes());
        self.params.extend_from_slice(&reg.width.to_le_bytes());
        let err = self.transact(id, instruction::READ, &mut out[..n])?;
        if check {
            self.check_error(id, err)?;
        }
        Ok(out)
    }

    /// Writes `data` at `reg` of servo `id` and checks its status packet.
    pub fn write(&mut self, id: u8, reg: Register, data: &[u8]) -> Result<(), DxlError> {
        self.params.clear();
        self.params.extend_from_slice(&reg.address.to_le_bytes());
        self.params.extend_from_slice(data);
        let err = self.transact(id, instruction::WRITE, &mut [])?;
        self.check_error(id, err)
    }

    /// Reads one register (at most 8 bytes) of one servo.
    pub fn read(&mut self, id: u8, reg: Register) -> Result<[u8; 8], DxlError> {
        if reg.width > 8 {
            return Err(DxlError::Malformed("a read wider than 8 bytes needs read_block"));
        }
        self.read_raw(id, reg, true)
    }

    /// Reads a block of any width (one register or several adjacent ones) from one servo.
    pub fn read_block(&mut self, id: u8, reg: Register) -> Result<Vec<u8>, DxlError> {
        let mut out = vec![0u8; reg.width as usize];
        self.params.clear();
        self.params.extend_from_slice(&reg.address.to_le_bytes());
        self.params.extend_from_slice(&reg.width.to_le_bytes());
        let err = self.transact(id, instruction::READ, &mut out)?;
        self.check_error(id, err)?;
        Ok(out)
    }

    /// One Bulk Read (instruction 0x92): block `reads[k].1` from servo `reads[k].0`, each servo
    /// answering after the one before it, as in a Sync Read; returns the blocks in that order.
    /// A corrupt or missing answer retries the whole read; a servo's error is returned after
    /// every answer arrived.
    pub fn bulk_read(&mut self, reads: &[(u8, Register)]) -> Result<Vec<Vec<u8>>, DxlError> {
        let mut attempt = 0;
        'retry: loop {
            self.params.clear();
            for (id, reg) in reads {
                self.params.push(*id);
                self.params.extend_from_slice(&reg.address.to_le_bytes());
                self.params.extend_from_slice(&reg.width.to_le_bytes());
            }
            self.send(BROADCAST_ID, instruction::BULK_READ)?;
            let mut answers = Vec::with_capacity(reads.len());
            for &(id, reg) in reads {
                let mut block = vec![0u8; reg.width as usize];
                match self.receive_or_retry(id, &mut block, &mut attempt)? {
                    Some(err) => answers.push((id, err, block)),
                    None => continue 'retry,
                }
            }
            self.stats.transactions += 1;
            for (id, err, _) in &answers {
                self.check_error(*id, *err)?;
            }
            return Ok(answers.into_iter().map(|(_, _, b)| b).collect());
        }
    }

    /// One Bulk Write (instruction 0x93): `writes[k].2` at address `writes[k].1` of servo
    /// `writes[k].0`, each its own register and length. No servo answers a Bulk Write.
    pub fn bulk_write(&mut self, writes: &[(u8, u16, &[u8])]) -> Result<(), DxlError> {
        self.params.clear();
        for (id, address, data) in writes {
            self.params.push(*id);
            self.params.extend_from_slice(&address.to_le_bytes());
            self.params.extend_from_slice(&(data.len() as u16).to_le_bytes());
            self.params.extend_from_slice(data);
        }
        self.send(BROADCAST_ID, instruction::BULK_WRITE)?;
        self.stats.transactions += 1;
        Ok(())
    }

    /// Pings one servo; returns its model number and firmware version.
    pub fn ping(&mut self, id: u8) -> Result<ServoInfo, DxlError> {
        let mut out = [0u8; 3];
        self.params.clear();
        let err = self.transact(id, instruction::PING, &mut out)?;
        self.check_error(id, err)?;
        Ok(ServoInfo { id, model: u16::from_le_bytes([out[0], out[1]]), firmware: out[2] })
    }

    /// Sync Read of `reg` (at most [`MAX_BLOCK`] bytes) from every servo, each answering in
    /// order, into `self.rx`.
    fn sync_read(&mut self, reg: Register) -> Result<(), DxlError> {
        let n = reg.width as usize;
        let mut attempt = 0;
        'retry: loop {
            self.params.clear();
            self.params.extend_from_slice(&reg.address.to_le_bytes());
            self.params.extend_from_slice(&reg.width.to_le_bytes());
            self.params.extend(self.joints.iter().map(|j| j.id));
            self.send(BROADCAST_ID, instruction::SYNC_READ)?;
            for k in 0..self.joints.len() {
                let id = self.joints[k].id;
                let mut block = [0u8; MAX_BLOCK];
                match self.receive_or_retry(id, &mut block[..n], &mut attempt)? {
                    Some(err) => self.rx[k] = (err, block),
                    None => continue 'retry,
                }
            }
            self.stats.transactions += 1;
            for k in 0..self.joints.len() {
                self.check_error(self.joints[k].id, self.rx[k].0)?;
            }
            return Ok(());
        }
    }
}

/// The limb: servo 0 is the hip, servo 1 the knee.
impl<L: SerialLink> ServoBus for DynamixelBus<L> {
    fn ping_all(&mut self) -> Result<Vec<ServoInfo>, DxlError> {
        self.ping_each()
    }

    fn set_torque(&mut self, on: bool) -> Result<(), DxlError> {
        self.set_torque_each(on)
    }

    fn set_watchdog(&mut self, timeout: Duration) -> Result<(), DxlError> {
        self.set_watchdog_each(timeout)
    }

    fn write_goal(&mut self, goal: JointPair) -> Result<(), DxlError> {
        self.write_goals(&[goal.hip, goal.knee])
    }

    fn read_state(&mut self, with_current: bool) -> Result<LimbReading, DxlError> {
        let mut r = [ServoReading::default(); 2];
        self.read_states(&mut r, with_current)?;
        let mut limb = LimbReading::default();
        for (j, reading) in r.into_iter().enumerate() {
            reading.into_limb(&mut limb, j);
        }
        Ok(limb)
    }

    fn stats(&self) -> BusStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_map_round_trips_and_honours_direction() {
        let m = JointMap { id: 1, direction: -1, zero_offset: 3000 };
        assert_eq!(m.to_ticks(0.0), 3000);
        assert_eq!(m.to_ticks(std::f64::consts::FRAC_PI_2), 3000 - 1024);
        assert!((m.to_angle(m.to_ticks(1.234)) - 1.234).abs() <= ct::RAD_PER_TICK / 2.0);
        assert!((m.to_rate(100) + 100.0 * ct::RAD_S_PER_VELOCITY_UNIT).abs() < 1e-12);
    }

    /// A link that answers each instruction with a scripted list of status packets and, like
    /// a real adapter, can deliver bytes *after* the host discarded its input.
    struct Scripted {
        /// Per instruction written: bytes that arrive only after the next discard, and the
        /// answer to this instruction.
        script: std::collections::VecDeque<(Vec<u8>, Vec<u8>)>,
        late: Vec<u8>,
        inbox: std::collections::VecDeque<u8>,
    }

    impl SerialLink for Scripted {
        fn write_all(&mut self, _bytes: &[u8]) -> std::io::Result<()> {
            self.inbox.extend(std::mem::take(&mut self.late));
            if let Some((late, now)) = self.script.pop_front() {
                self.inbox.extend(now);
                self.late = late;
            }
            Ok(())
        }
        fn read_timeout(&mut self, buf: &mut [u8], _timeout: Duration) -> std::io::Result<usize> {
            let n = buf.len().min(self.inbox.len());
            for (b, x) in buf.iter_mut().zip(self.inbox.drain(..n)) {
                *b = x;
            }
            Ok(n)
        }
        fn discard_input(&mut self) -> std::io::Result<()> {
            self.inbox.clear();
            Ok(())
        }
    }

    fn status(id: u8, vel: i32, pos: i32) -> Vec<u8> {
        let mut data = vel.to_le_bytes().to_vec();
        data.extend_from_slice(&pos.to_le_bytes());
        let mut out = Vec::new();
        packet::encode_status(&mut out, id, 0, &data);
        out
    }

    #[test]
    fn a_late_answer_from_a_retried_sync_read_is_skipped_not_taken_for_another_servo() {
        let joints = vec![
            JointMap { id: 1, direction: 1, zero_offset: 2048 },
            JointMap { id: 2, direction: 1, zero_offset: 2048 },
        ];
        let mut corrupt = status(1, 0, 2048);
        *corrupt.last_mut().unwrap() ^= 0x5A;
        // Round 1: servo 1's answer is corrupt; servo 2's answer to that round is still on
        // the wire when the host retries. Round 2: both answer afresh.
        let script =
            [(status(2, 0, 9999), corrupt), (Vec::new(), [status(1, 10, 2148), status(2, -10, 1948)].concat())];
        let link = Scripted { script: script.into_iter().collect(), late: Vec::new(), inbox: Default::default() };
        let mut bus = DynamixelBus::new(link, joints, Duration::from_millis(5), 2);
        let mut out = [ServoReading::default(); 2];
        bus.read_states(&mut out, false).unwrap();
        assert_eq!(out[0].angle, 100.0 * ct::RAD_PER_TICK);
        assert_eq!(out[1].angle, -100.0 * ct::RAD_PER_TICK);
        let s = bus.stats();
        assert_eq!((s.corrupt, s.retries, s.stale, s.transactions), (1, 1, 1, 1), "{s:?}");
    }

    #[test]
    fn bus_stats_of_a_run_are_the_difference_of_two_snapshots() {
        let a = BusStats { transactions: 7, retries: 3, timeouts: 2, corrupt: 1, stale: 4 };
        let b = BusStats { transactions: 1, retries: 1, timeouts: 1, corrupt: 1, stale: 1 };
        assert_eq!((a + b) - b, a);
    }
}
