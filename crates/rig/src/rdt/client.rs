//! The RDT client: streams records over UDP and hands them out in sensor order.
//!
//! UDP may drop or reorder datagrams. Records are held in a small reorder window keyed by
//! `rdt_sequence`: a record that arrives late but inside the window takes its place (counted as
//! reordered, nothing lost); a gap still open when the window is full, or when the stream pauses,
//! is declared lost and each missing sample is replaced by the last good reading (counted as
//! lost), so the sample count — the time base of the filter and of the decimation to the control
//! rate — stays aligned with the sensor's clock. A record with a non-zero status word, a
//! saturated channel or a non-finite value is replaced the same way and counted as invalid.

use super::codec::{Calibration, Command, RdtError, Record, Request};
use crate::devices::ForceTorqueSensor;
use crate::fd::wait_readable;
use safeswim_core::Wrench;
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::os::fd::AsFd;
use std::time::{Duration, Instant};

/// Where a sample came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    /// A healthy record.
    Good,
    /// Stands in for a lost record (last good reading repeated).
    Filled,
    /// Stands in for a record flagged by the sensor or out of range (last good reading repeated).
    Invalid,
}

/// One force/torque sample in sensor order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSample {
    /// Force/torque in the sensor frame (N, N·m), after the sensor's bias.
    pub wrench: Wrench,
    /// What the sample is.
    pub kind: SampleKind,
    /// `rdt_sequence` of the slot it fills.
    pub sequence: u32,
}

/// Counters of the stream, cumulative over the sensor's life.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SensorStats {
    /// Records received.
    pub received: u64,
    /// Samples handed out.
    pub delivered: u64,
    /// Records that never came (filled with the last good reading).
    pub lost: u64,
    /// Records that arrived out of order inside the window and were put back in place.
    pub reordered: u64,
    /// Records that arrived after their slot had been filled (dropped).
    pub late: u64,
    /// Duplicates dropped.
    pub duplicates: u64,
    /// Records with a non-zero status, a saturated channel or a non-finite value.
    pub invalid: u64,
    /// Datagrams of the wrong length.
    pub malformed: u64,
    /// Jumps of the sequence too far ahead to fill (a sensor restart, a long outage): the
    /// missing records are counted as lost but not filled, and counting restarts there.
    pub resyncs: u64,
}

/// The longest gap filled sample by sample; a longer jump is a resynchronisation.
const MAX_FILL: u32 = 2000;

/// A Net F/T (or OnRobot) sensor streaming RDT over UDP.
#[derive(Debug)]
pub struct RdtSensor {
    socket: UdpSocket,
    calibration: Calibration,
    rate_hz: f64,
    window: usize,
    saturation: i32,
    expected: Option<u32>,
    pending: Vec<Record>,
    ready: VecDeque<SensorSample>,
    last_good: Wrench,
    stats: SensorStats,
}

impl RdtSensor {
    /// Connects to `addr`; `window` is the reorder depth in records (0 = none); counts at or
    /// beyond ±`saturation` mark a channel saturated.
    pub fn connect(
        addr: SocketAddr,
        calibration: Calibration,
        rate_hz: f64,
        window: usize,
        saturation: i32,
    ) -> Result<Self, RdtError> {
        calibration.validate()?;
        let local: SocketAddr = if addr.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" }.parse().expect("valid address");
        let socket = UdpSocket::bind(local)?;
        socket.connect(addr)?;
        socket.set_nonblocking(true)?;
        // Room for about a second of records (≈ 1 kB of kernel memory each) if the loop lags.
        if let Err(e) = socket2::SockRef::from(&socket).set_recv_buffer_size(2 << 20) {
            tracing::warn!(
                "sensor socket: could not enlarge the receive buffer ({e}); a lagging loop may lose samples"
            );
        }
        Ok(RdtSensor {
            socket,
            calibration,
            rate_hz,
            window,
            saturation,
            expected: None,
            pending: Vec::with_capacity(window + 1),
            ready: VecDeque::with_capacity(4096),
            last_good: Wrench::ZERO,
            stats: SensorStats::default(),
        })
    }

    /// The calibration in use.
    pub fn calibration(&self) -> Calibration {
        self.calibration
    }

    fn send(&self, command: Command) -> Result<(), RdtError> {
        self.socket.send(&Request { command, count: 0 }.encode())?;
        Ok(())
    }

    fn drain_socket(&mut self) {
        let mut buf = [0u8; 64];
        while self.socket.recv(&mut buf).is_ok() {}
    }

    fn convert(&mut self, r: &Record) -> SensorSample {
        let sat = r.counts.iter().any(|&c| c >= self.saturation || c <= -self.saturation);
        let w = self.calibration.to_wrench(&r.counts);
        if r.status != 0 || sat || !w.is_finite() {
            self.stats.invalid += 1;
            return SensorSample { wrench: self.last_good, kind: SampleKind::Invalid, sequence: r.rdt_sequence };
        }
        self.last_good = w;
        SensorSample { wrench: w, kind: SampleKind::Good, sequence: r.rdt_sequence }
    }

    fn commit(&mut self, r: Record) {
        let s = self.convert(&r);
        self.ready.push_back(s);
        self.expected = Some(r.rdt_sequence.wrapping_add(1));
    }

    /// Commits pending records that are next in line.
    fn drain_pending(&mut self) {
        while let Some(exp) = self.expected {
            match self.pending.iter().position(|p| p.rdt_sequence == exp) {
                Some(i) => {
                    let r = self.pending.swap_remove(i);
                    self.commit(r);
                }
                None => break,
            }
        }
    }

    /// Declares the oldest gap lost: fills it and commits what follows it.
    fn close_gap(&mut self) {
        let Some(exp) = self.expected else { return };
        let Some(next) = self.pending.iter().map(|p| p.rdt_sequence.wrapping_sub(exp)).min() else { return };
        for k in 0..next {
            self.ready.push_back(SensorSample {
                wrench: self.last_good,
                kind: SampleKind::Filled,
                sequence: exp.wrapping_add(k),
            });
        }
        self.stats.lost += next as u64;
        self.expected = Some(exp.wrapping_add(next));
        self.drain_pending();
    }

    fn accept(&mut self, r: Record) {
        self.stats.received += 1;
        let exp = *self.expected.get_or_insert(r.rdt_sequence);
        let d = r.rdt_sequence.wrapping_sub(exp) as i32;
        if d < 0 {
            if self.pending.iter().any(|p| p.rdt_sequence == r.rdt_sequence) {
                self.stats.duplicates += 1;
            } else {
                self.stats.late += 1;
            }
        } else if d == 0 {
            if !self.pending.is_empty() {
                self.stats.reordered += 1;
            }
            self.commit(r);
            self.drain_pending();
        } else if self.pending.iter().any(|p| p.rdt_sequence == r.rdt_sequence) {
            self.stats.duplicates += 1;
        } else if d as u32 > MAX_FILL {
            self.stats.lost += d as u64;
            self.stats.resyncs += 1;
            self.pending.clear();
            self.commit(r);
        } else {
            self.pending.push(r);
            if self.pending.len() > self.window {
                self.close_gap();
            }
        }
    }

    /// Receives every datagram waiting in the socket.
    fn receive_available(&mut self) -> Result<usize, RdtError> {
        let mut buf = [0u8; 64];
        let mut n = 0;
        loop {
            match self.socket.recv(&mut buf) {
                Ok(len) => {
                    n += 1;
                    match Record::decode(&buf[..len]) {
                        Ok(r) => self.accept(r),
                        Err(_) => self.stats.malformed += 1,
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(n),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                // A refused port (ICMP) shows up as an error on the next recv: treat as silence.
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => return Ok(n),
                Err(e) => return Err(e.into()),
            }
        }
    }
}

impl ForceTorqueSensor for RdtSensor {
    fn start(&mut self) -> Result<(), RdtError> {
        self.drain_socket();
        self.expected = None;
        self.pending.clear();
        self.ready.clear();
        self.send(Command::StartRealtime)
    }

    fn bias(&mut self) -> Result<(), RdtError> {
        self.send(Command::SetSoftwareBias)
    }

    fn stop(&mut self) -> Result<(), RdtError> {
        self.send(Command::Stop)?;
        self.drain_socket();
        self.pending.clear();
        self.ready.clear();
        self.expected = None;
        Ok(())
    }

    fn next_sample(&mut self, timeout: Duration) -> Result<Option<SensorSample>, RdtError> {
        let deadline = Instant::now() + timeout;
        // A gap is waited for at most this long once newer records are buffered behind it.
        let gap_wait = Duration::from_secs_f64((self.window.max(1) as f64 / self.rate_hz).max(0.002));
        loop {
            if let Some(s) = self.ready.pop_front() {
                self.stats.delivered += 1;
                return Ok(Some(s));
            }
            self.receive_available()?;
            if !self.ready.is_empty() {
                continue;
            }
            let now = Instant::now();
            if now >= deadline {
                if !self.pending.is_empty() {
                    self.close_gap();
                    continue;
                }
                return Ok(None);
            }
            let wait = if self.pending.is_empty() { deadline - now } else { gap_wait.min(deadline - now) };
            if !wait_readable(self.socket.as_fd(), wait)? && !self.pending.is_empty() {
                self.close_gap();
            }
        }
    }

    fn buffered(&self) -> usize {
        self.ready.len()
    }

    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    fn stats(&self) -> SensorStats {
        self.stats
    }
}

/// Reads the calibration from the sensor's web server (`GET /netftapi2.xml`, as on the Net F/T).
pub fn fetch_calibration(host: &str, port: u16, timeout: Duration) -> Result<Calibration, RdtError> {
    let addr = (host, port)
        .to_socket_addrs()?
        .next()
        .ok_or_else(|| RdtError::Calibration(format!("cannot resolve {host}")))?;
    let mut s = TcpStream::connect_timeout(&addr, timeout)?;
    s.set_read_timeout(Some(timeout))?;
    s.set_write_timeout(Some(timeout))?;
    s.write_all(format!("GET /netftapi2.xml HTTP/1.0\r\nHost: {host}\r\n\r\n").as_bytes())?;
    let mut body = String::new();
    s.read_to_string(&mut body)?;
    super::codec::parse_calibration_xml(&body)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sensor on loopback and a fake server that sends records with the given sequence numbers.
    fn stream(seqs: &[u32], window: usize) -> (RdtSensor, Vec<SensorSample>) {
        let server = UdpSocket::bind("127.0.0.1:0").unwrap();
        let cal = Calibration { counts_per_force: 1000.0, counts_per_torque: 1000.0 };
        let mut s = RdtSensor::connect(server.local_addr().unwrap(), cal, 1000.0, window, i32::MAX - 1).unwrap();
        s.start().unwrap();
        let mut buf = [0u8; 16];
        let (_, client) = server.recv_from(&mut buf).unwrap();
        for &q in seqs {
            let r = Record { rdt_sequence: q, ft_sequence: q, status: 0, counts: [q as i32 * 1000, 0, 0, 0, 0, 0] };
            server.send_to(&r.encode(), client).unwrap();
        }
        let mut out = Vec::new();
        while let Some(x) = s.next_sample(Duration::from_millis(300)).unwrap() {
            out.push(x);
        }
        (s, out)
    }

    #[test]
    fn reordered_records_are_put_back_and_gaps_filled_in_order() {
        let (s, out) = stream(&[1, 2, 4, 3, 5, 8, 9, 9, 2], 4);
        let seqs: Vec<u32> = out.iter().map(|x| x.sequence).collect();
        assert_eq!(seqs, [1, 2, 3, 4, 5, 6, 7, 8, 9]);
        let kinds: Vec<SampleKind> = out.iter().map(|x| x.kind).collect();
        use SampleKind::{Filled as F, Good as G};
        assert_eq!(kinds, [G, G, G, G, G, F, F, G, G]);
        // A filled sample repeats the last good reading: 5 N.
        assert_eq!(out[5].wrench.fx, 5.0);
        assert_eq!(out[3].wrench.fx, 4.0);
        let st = s.stats();
        assert_eq!((st.reordered, st.lost, st.duplicates + st.late), (1, 2, 2), "{st:?}");
    }

    #[test]
    fn a_huge_jump_is_a_resync_not_a_flood() {
        let (s, out) = stream(&[1, 2, 1_000_000, 1_000_001], 4);
        assert_eq!(out.len(), 4);
        assert_eq!(s.stats().resyncs, 1);
    }
}
