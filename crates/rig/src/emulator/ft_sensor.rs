//! An emulated Net F/T: the RDT protocol on loopback UDP, its calibration page on loopback TCP,
//! and the plant advanced one step per sample in real time.
//!
//! Records are produced on the wall clock: every loop the thread steps the plant as many times
//! as milliseconds (sensor periods) have passed, and, while a client streams, sends one
//! datagram per step. A descheduled thread therefore sends a burst, as a real sensor behind a
//! congested switch would, but never loses or invents sensor time.

use super::{Faults, Plant, Shared};
use crate::rdt::codec::{Command, Record, Request};
use crate::rdt::Calibration;
use crate::RigError;
use safeswim_core::Wrench;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpListener, ToSocketAddrs, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Status word the emulator sets on a record whose reading is not a number (bit 31: error).
pub const STATUS_FAULT: u32 = 0x8000_0000;

/// One fault injector's own deterministic random stream: SplitMix64 (Steele, Lea & Flood,
/// "Fast splittable pseudorandom number generators", 2014).
#[derive(Debug, Clone)]
struct Stream(u64);

impl Stream {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// True with probability 1/`n` (`n` ≥ 1; the modulo bias is below 2⁻³²).
    fn one_in(&mut self, n: u64) -> bool {
        self.next_u64().is_multiple_of(n)
    }
}

/// The RDT network faults, [`Faults::rdt_drop_one_in`] and [`Faults::rdt_swap_one_in`]: which
/// records are lost and which are held back and sent after the next one.
///
/// Each fault draws from its own stream, once for every record whatever the other decided, so
/// the two are independent: a rule keyed on the sequence number made them dependent (every
/// multiple of 20 is one of 10, so drop 10 with swap 20 never reordered anything).
/// - Drop N: each record is lost with probability 1/N.
/// - Swap M: one in M of the records sent is held back, in the long run. The record after a
///   held one is always sent (it releases the held one), so a record is held with probability
///   q = 1/(M − 1) when none is held already; in the two-state chain (none held, one held) over
///   the sent records that holds q/(1 + q) = 1/M of them. M = 1 holds every other record, the
///   most there can be.
#[derive(Debug, Clone)]
pub(crate) struct Injector {
    drop: Stream,
    swap: Stream,
    held: Option<Record>,
}

impl Injector {
    /// Fixed seeds: a run with the same faults loses and reorders the same records.
    pub(crate) fn new() -> Self {
        Injector { drop: Stream(0x5EED_D509), swap: Stream(0x5EED_5A9F), held: None }
    }

    /// Forgets a held-back record (the stream was stopped or restarted).
    pub(crate) fn reset(&mut self) {
        self.held = None;
    }

    /// Passes record `r` through the faults (0 = off): returns what goes on the wire now, in
    /// order.
    pub(crate) fn pass(&mut self, r: Record, drop_one_in: u32, swap_one_in: u32) -> [Option<Record>; 2] {
        let lost = self.drop.one_in(drop_one_in.max(1) as u64) && drop_one_in > 0;
        let hold = self.swap.one_in((swap_one_in.max(2) - 1) as u64) && swap_one_in > 0;
        if lost {
            [None, None]
        } else if hold && self.held.is_none() {
            self.held = Some(r);
            [None, None]
        } else {
            [Some(r), self.held.take()]
        }
    }
}

/// The sensor emulator; [`SensorEmulator::run`] serves it until the stop flag is raised.
pub struct SensorEmulator {
    socket: UdpSocket,
    http: TcpListener,
    calibration: Calibration,
    period: Duration,
    plant: Box<dyn Plant>,
    shared: Arc<Mutex<Shared>>,
    faults: Arc<Faults>,
    client: Option<SocketAddr>,
    remaining: Option<u32>,
    rdt_sequence: u32,
    ft_sequence: u32,
    bias: Wrench,
    injector: Injector,
}

impl SensorEmulator {
    /// Binds the RDT socket on `address` and the calibration page on an ephemeral loopback port.
    /// A Net F/T listens on UDP 49152; when that default is taken (another emulator, a real
    /// sensor's proxy) the emulator takes a free port on the same host and says so.
    pub(crate) fn bind(
        address: &str,
        calibration: Calibration,
        rate_hz: f64,
        plant: Box<dyn Plant>,
        shared: Arc<Mutex<Shared>>,
        faults: Arc<Faults>,
    ) -> Result<Self, RigError> {
        let io = |e: std::io::Error| RigError::Io(format!("emulated sensor: {e}"));
        let addr: SocketAddr = address
            .to_socket_addrs()
            .map_err(|e| RigError::Io(format!("emulated sensor: address {address:?}: {e}")))?
            .next()
            .ok_or_else(|| RigError::Io(format!("emulated sensor: address {address:?} resolves to nothing")))?;
        let socket = match UdpSocket::bind(addr) {
            Err(e) if e.kind() == std::io::ErrorKind::AddrInUse && addr.port() == crate::rdt::codec::DEFAULT_PORT => {
                let socket = UdpSocket::bind(SocketAddr::new(addr.ip(), 0)).map_err(io)?;
                tracing::warn!(
                    "UDP {addr} is in use; the emulated sensor serves on {} instead",
                    socket.local_addr().map_err(io)?
                );
                socket
            }
            other => other.map_err(|e| RigError::Io(format!("emulated sensor: binding {addr}: {e}")))?,
        };
        socket.set_nonblocking(true).map_err(io)?;
        let http = TcpListener::bind("127.0.0.1:0").map_err(io)?;
        http.set_nonblocking(true).map_err(io)?;
        Ok(SensorEmulator {
            socket,
            http,
            calibration,
            period: Duration::from_secs_f64(1.0 / rate_hz),
            plant,
            shared,
            faults,
            client: None,
            remaining: None,
            rdt_sequence: 0,
            ft_sequence: 0,
            bias: Wrench::ZERO,
            injector: Injector::new(),
        })
    }

    /// The RDT address.
    pub fn rdt_addr(&self) -> SocketAddr {
        self.socket.local_addr().expect("bound socket")
    }

    /// The calibration page's address.
    pub fn http_addr(&self) -> SocketAddr {
        self.http.local_addr().expect("bound listener")
    }

    fn serve_http(&mut self) {
        if let Ok((mut s, _)) = self.http.accept() {
            let _ = s.set_nonblocking(false);
            let _ = s.set_read_timeout(Some(Duration::from_millis(500)));
            // Read the request up to its blank line before answering.
            let (mut buf, mut n) = ([0u8; 1024], 0);
            while n < buf.len() && !buf[..n].windows(4).any(|w| w == b"\r\n\r\n") {
                match s.read(&mut buf[n..]) {
                    Ok(0) | Err(_) => break,
                    Ok(k) => n += k,
                }
            }
            let body = format!(
                "<?xml version=\"1.0\"?><netft><cfgcpf>{}</cfgcpf><cfgcpt>{}</cfgcpt></netft>",
                self.calibration.counts_per_force, self.calibration.counts_per_torque
            );
            let _ =
                write!(s, "HTTP/1.0 200 OK\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{body}", body.len());
        }
    }

    fn serve_requests(&mut self) {
        let mut buf = [0u8; 64];
        while let Ok((n, from)) = self.socket.recv_from(&mut buf) {
            let Ok(req) = Request::decode(&buf[..n]) else { continue };
            match req.command {
                Command::StartRealtime => {
                    self.client = Some(from);
                    self.remaining = (req.count > 0).then_some(req.count);
                    self.rdt_sequence = 0;
                    self.injector.reset();
                }
                Command::Stop => {
                    self.client = None;
                    self.injector.reset();
                }
                Command::SetSoftwareBias => self.bias = self.plant.still_reading(),
            }
        }
    }

    fn send(&mut self, r: Record) {
        if let Some(to) = self.client {
            let _ = self.socket.send_to(&r.encode(), to);
        }
    }

    fn emit(&mut self, reading: Wrench) {
        if self.client.is_none() || self.faults.rdt_silent.load(Ordering::SeqCst) {
            return;
        }
        self.rdt_sequence = self.rdt_sequence.wrapping_add(1);
        let mut status = 0;
        let burst =
            self.faults.rdt_nan_burst.fetch_update(Ordering::SeqCst, Ordering::SeqCst, |n| n.checked_sub(1)).is_ok();
        let counts = if burst || self.faults.rdt_nan.load(Ordering::SeqCst) || !reading.is_finite() {
            status = STATUS_FAULT;
            [0; 6]
        } else if self.faults.rdt_saturate.load(Ordering::SeqCst) {
            [i32::MAX; 6]
        } else {
            self.calibration.to_counts(&(reading - self.bias))
        };
        let r = Record { rdt_sequence: self.rdt_sequence, ft_sequence: self.ft_sequence, status, counts };
        let drop_n = self.faults.rdt_drop_one_in.load(Ordering::SeqCst);
        let swap_n = self.faults.rdt_swap_one_in.load(Ordering::SeqCst);
        for r in self.injector.pass(r, drop_n, swap_n).into_iter().flatten() {
            self.send(r);
        }
        if let Some(n) = &mut self.remaining {
            *n -= 1;
            if *n == 0 {
                self.client = None;
                self.remaining = None;
            }
        }
    }

    /// Serves until `stop` is raised.
    pub fn run(mut self, stop: &AtomicBool) {
        let start = Instant::now();
        let mut stepped: u64 = 0;
        while !stop.load(Ordering::SeqCst) {
            self.serve_requests();
            self.serve_http();
            let due = (start.elapsed().as_secs_f64() / self.period.as_secs_f64()) as u64;
            // After a long stall, skip ahead instead of simulating a backlog in a burst.
            if due > stepped + 500 {
                stepped = due - 500;
            }
            while stepped < due {
                let goal = self.shared.lock().expect("emulator state").limb_goal();
                let (limb, reading) = self.plant.advance(goal);
                self.shared.lock().expect("emulator state").set_limb(limb);
                self.ft_sequence = self.ft_sequence.wrapping_add(1);
                self.emit(reading);
                stepped += 1;
            }
            std::thread::sleep(Duration::from_micros(300));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Passes records 1..=n through an injector; returns the sequence numbers sent, in order,
    /// and how many records went out of order (a held-back record arrives after a later one:
    /// one descent per swap).
    fn run(n: u32, drop_one_in: u32, swap_one_in: u32) -> (Vec<u32>, usize) {
        let mut inj = Injector::new();
        let mut sent = Vec::new();
        for k in 1..=n {
            let r = Record { rdt_sequence: k, ft_sequence: k, status: 0, counts: [0; 6] };
            sent.extend(inj.pass(r, drop_one_in, swap_one_in).into_iter().flatten().map(|r| r.rdt_sequence));
        }
        // A record still held at the end would go out with the next one: count it as sent.
        sent.extend(inj.held.take().map(|r| r.rdt_sequence));
        let swaps = sent.windows(2).filter(|w| w[1] < w[0]).count();
        (sent, swaps)
    }

    /// Within `k` binomial standard deviations of `trials · p`.
    fn near(count: usize, trials: usize, p: f64, k: f64) -> bool {
        let mean = trials as f64 * p;
        let sd = (trials as f64 * p * (1.0 - p)).sqrt();
        (count as f64 - mean).abs() <= k * sd
    }

    /// Drop 10 and swap 20 together: each fault keeps its own rate. Drops are Binomial(20 000,
    /// 1/10): mean 2 000, sd 42. Swaps are one in 20 of the ~18 000 sent: mean ~900; their
    /// count is a two-state Markov chain whose variance is below the binomial sd of 29 (a swap
    /// cannot follow a swap), so the binomial bound is conservative. 4 sd is what a correct
    /// injector passes for all but ~1 seed in 15 000; the old rule keyed on the sequence number
    /// gave 0 swaps here.
    #[test]
    fn drop_and_swap_keep_their_own_rates_together() {
        let n = 20_000;
        let (sent, swaps) = run(n, 10, 20);
        let drops = n as usize - sent.len();
        assert!(near(drops, n as usize, 0.1, 4.0), "{drops} drops");
        assert!(near(swaps, sent.len(), 1.0 / 20.0, 4.0), "{swaps} swaps of {} sent", sent.len());
        // The dropped records are the same ones as with the drop alone: the swap draws never
        // shift the drop stream.
        let (alone, _) = run(n, 10, 0);
        let mut sorted = sent.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, alone);
    }

    #[test]
    fn drop_alone_loses_one_in_n_and_reorders_nothing() {
        let n = 20_000;
        let (sent, swaps) = run(n, 10, 0);
        assert!(near(n as usize - sent.len(), n as usize, 0.1, 4.0), "{} drops", n as usize - sent.len());
        assert_eq!(swaps, 0);
    }

    #[test]
    fn swap_alone_reorders_one_in_m_and_loses_nothing() {
        let n = 20_000;
        let (sent, swaps) = run(n, 0, 20);
        assert_eq!(sent.len(), n as usize);
        assert!(near(swaps, n as usize, 1.0 / 20.0, 4.0), "{swaps} swaps");
        // Every record arrives, each at most one place late.
        let mut sorted = sent.clone();
        sorted.sort_unstable();
        assert!(sorted.iter().copied().eq(1..=n));
        assert!(sent.iter().enumerate().all(|(i, &s)| (s as i64 - 1 - i as i64).abs() <= 1));
    }

    #[test]
    fn faults_off_pass_every_record_in_order() {
        let (sent, swaps) = run(1000, 0, 0);
        assert!(sent.iter().copied().eq(1..=1000));
        assert_eq!(swaps, 0);
    }
}
