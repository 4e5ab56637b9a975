//! Packet framing of Dynamixel Protocol 2.0: encoding with byte stuffing, and a streaming
//! decoder that resynchronises on the header.
//!
//! ```text
//! instruction: FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM … | CRC_L CRC_H
//! status:      FF FF FD 00 | ID | LEN_L LEN_H | 0x55 | ERR | PARAM … | CRC_L CRC_H
//!              └─ header ─┘       LEN = bytes after it = 1 (INST) + params (+ ERR) + 2 (CRC)
//! ```
//!
//! Byte stuffing: inside INST…PARAM, every `FF FF FD` is followed by an extra `FD`, so the header
//! never appears inside a packet. LEN and the CRC cover the stuffed bytes. The decoder keeps a
//! fixed buffer and never allocates.

use super::crc;
use super::error::DxlError;

/// The packet header; the fourth byte is reserved and always 0.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// ID that addresses every servo (no status packet comes back, except for Ping/Sync Read).
pub const BROADCAST_ID: u8 = 0xFE;
/// The largest packet the decoder accepts (header to CRC, stuffed).
pub const MAX_PACKET: usize = 1024;

/// Instruction codes.
pub mod instruction {
    /// Ping: the servo answers with its model number and firmware version.
    pub const PING: u8 = 0x01;
    /// Read `len` bytes from `address`.
    pub const READ: u8 = 0x02;
    /// Write bytes at `address`.
    pub const WRITE: u8 = 0x03;
    /// Sync Read: the same block from several servos, each answering in turn.
    pub const SYNC_READ: u8 = 0x82;
    /// Sync Write: the same block to several servos, no answer.
    pub const SYNC_WRITE: u8 = 0x83;
    /// Bulk Read: a block of its own from each listed servo, each answering in turn.
    pub const BULK_READ: u8 = 0x92;
    /// Bulk Write: a block of its own to each listed servo, no answer.
    pub const BULK_WRITE: u8 = 0x93;
    /// Marks a status (response) packet.
    pub const STATUS: u8 = 0x55;
}

/// Bit 7 of a status packet's error byte: the servo has a hardware alert (see register 70).
pub const ERROR_ALERT: u8 = 0x80;

/// The result codes in the low 7 bits of a status packet's error byte (Protocol 2.0 e-Manual,
/// "Status Packet", Error).
pub mod result {
    /// The instruction could not be processed.
    pub const RESULT_FAIL: u8 = 0x01;
    /// Undefined instruction, or Action without Reg Write.
    pub const INSTRUCTION: u8 = 0x02;
    /// The packet's CRC did not match.
    pub const CRC: u8 = 0x03;
    /// The value is outside the register's own range.
    pub const DATA_RANGE: u8 = 0x04;
    /// The data is shorter (or longer) than the registers it addresses.
    pub const DATA_LENGTH: u8 = 0x05;
    /// The value is outside a limit another register sets (e.g. Goal Position beyond the
    /// position limits).
    pub const DATA_LIMIT: u8 = 0x06;
    /// A read-only or undefined address, or the EEPROM area while Torque Enable is 1.
    pub const ACCESS: u8 = 0x07;
}

/// Appends one packet to `out`: header, `id`, length, then `inst` and the concatenation of
/// `parts`, stuffed, then the CRC. `out` is cleared first; reuse it to avoid allocation.
pub fn encode(out: &mut Vec<u8>, id: u8, inst: u8, parts: &[&[u8]]) {
    out.clear();
    out.extend_from_slice(&HEADER);
    out.extend_from_slice(&[id, 0, 0]);
    let body_start = out.len();
    let mut window = [0u8; 3];
    for &b in std::iter::once(&inst).chain(parts.iter().flat_map(|p| p.iter())) {
        out.push(b);
        window = [window[1], window[2], b];
        if window == [0xFF, 0xFF, 0xFD] {
            out.push(0xFD);
            window = [0; 3];
        }
    }
    let len = (out.len() - body_start + 2) as u16;
    out[5..7].copy_from_slice(&len.to_le_bytes());
    let c = crc::crc16(out);
    out.extend_from_slice(&c.to_le_bytes());
}

/// Appends a status packet (instruction 0x55, then the error byte, then `params`).
pub fn encode_status(out: &mut Vec<u8>, id: u8, error: u8, params: &[u8]) {
    encode(out, id, instruction::STATUS, &[&[error], params]);
}

/// One decoded packet, borrowed from the [`Decoder`] until its next call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet<'a> {
    /// ID in the header.
    pub id: u8,
    /// Instruction byte (0x55 for status packets).
    pub instruction: u8,
    /// Unstuffed bytes after the instruction (for a status packet: the error byte, then data).
    pub params: &'a [u8],
}

impl Packet<'_> {
    /// For a status packet: its error byte (0 when the packet has none).
    pub fn error(&self) -> u8 {
        self.params.first().copied().unwrap_or(0)
    }

    /// For a status packet: its data after the error byte.
    pub fn data(&self) -> &[u8] {
        self.params.get(1..).unwrap_or(&[])
    }
}

/// Counters of what the decoder threw away while resynchronising.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecoderStats {
    /// Bytes skipped before a header.
    pub skipped_bytes: u64,
    /// Packets dropped for a bad CRC.
    pub crc_errors: u64,
    /// Packets dropped for a bad length or stuffing.
    pub malformed: u64,
}

/// A streaming packet decoder over a fixed buffer.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: Box<[u8; MAX_PACKET * 2]>,
    len: usize,
    params: Box<[u8; MAX_PACKET]>,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// An empty decoder.
    pub fn new() -> Self {
        Decoder {
            buf: Box::new([0; MAX_PACKET * 2]),
            len: 0,
            params: Box::new([0; MAX_PACKET]),
            stats: Default::default(),
        }
    }

    /// Space left for [`Decoder::feed`].
    pub fn free(&self) -> usize {
        self.buf.len() - self.len
    }

    /// Appends received bytes; returns how many were taken (fewer when the buffer is full: call
    /// [`Decoder::next_packet`] to drain it, then feed the rest).
    pub fn feed(&mut self, bytes: &[u8]) -> usize {
        let n = bytes.len().min(self.free());
        self.buf[self.len..self.len + n].copy_from_slice(&bytes[..n]);
        self.len += n;
        n
    }

    /// The buffer to read into directly; commit what was read with [`Decoder::commit`].
    pub fn spare(&mut self) -> &mut [u8] {
        let len = self.len;
        &mut self.buf[len..]
    }

    /// Marks `n` bytes written into [`Decoder::spare`] as received.
    pub fn commit(&mut self, n: usize) {
        self.len = (self.len + n).min(self.buf.len());
    }

    /// Forgets every buffered byte (e.g. before a new transaction).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// What was discarded so far.
    pub fn stats(&self) -> DecoderStats {
        self.stats
    }

    fn consume(&mut self, n: usize) {
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
    }

    /// The next complete packet in the buffer, `Ok(None)` when more bytes are needed, or the error
    /// of a corrupt packet (which has then been skipped, so calling again continues).
    pub fn next_packet(&mut self) -> Result<Option<Packet<'_>>, DxlError> {
        {
            // Find the header; keep a possible partial header at the end.
            let start = self.buf[..self.len].windows(4).position(|w| w == HEADER);
            match start {
                Some(0) => {}
                Some(s) => {
                    self.stats.skipped_bytes += s as u64;
                    self.consume(s);
                }
                None => {
                    let keep = self.len.min(3);
                    let drop = self.len - keep;
                    if drop > 0 {
                        self.stats.skipped_bytes += drop as u64;
                        self.consume(drop);
                    }
                    return Ok(None);
                }
            }
            if self.len < 7 {
                return Ok(None);
            }
            let id = self.buf[4];
            let len = u16::from_le_bytes([self.buf[5], self.buf[6]]) as usize;
            // At least INST + CRC, and a whole packet must fit the buffer.
            if len < 3 || 7 + len > MAX_PACKET {
                self.stats.malformed += 1;
                self.consume(1);
                return Err(DxlError::Malformed("length field out of range"));
            }
            let total = 7 + len;
            if self.len < total {
                return Ok(None);
            }
            let expected = crc::crc16(&self.buf[..total - 2]);
            let got = u16::from_le_bytes([self.buf[total - 2], self.buf[total - 1]]);
            if expected != got {
                self.stats.crc_errors += 1;
                self.consume(1);
                return Err(DxlError::ChecksumMismatch { id, expected, got });
            }
            let instruction = self.buf[7];
            // Unstuff the rest of the body into `params`.
            let mut window = [0u8; 3];
            window[2] = instruction;
            let mut n = 0;
            let mut bad = false;
            for &b in &self.buf[8..total - 2] {
                if window == [0xFF, 0xFF, 0xFD] {
                    if b == 0xFD {
                        window = [0; 3];
                        continue;
                    }
                    // An unstuffed FF FF FD inside a packet is not valid.
                    bad = true;
                    break;
                }
                self.params[n] = b;
                n += 1;
                window = [window[1], window[2], b];
            }
            self.consume(total);
            if bad {
                self.stats.malformed += 1;
                return Err(DxlError::Malformed("unstuffed FF FF FD inside a packet"));
            }
            Ok(Some(Packet { id, instruction, params: &self.params[..n] }))
        }
    }
}

/// Feeds `bytes` to a fresh decoder in pieces of `chunk` bytes and checks what it accepts: every
/// packet must re-encode to a packet that decodes to the same id, instruction and parameters.
/// Returns how many packets were accepted, or what broke. The fuzz target and the stable
/// property test both check the decoder through this.
pub fn check_stream_round_trip(bytes: &[u8], chunk: usize) -> Result<usize, String> {
    let mut d = Decoder::new();
    let mut out = Vec::new();
    let mut accepted = 0;
    for piece in bytes.chunks(chunk.max(1)) {
        let mut rest = piece;
        while !rest.is_empty() {
            let n = d.feed(rest);
            rest = &rest[n..];
            loop {
                match d.next_packet() {
                    Ok(Some(p)) => {
                        let (id, inst, params) = (p.id, p.instruction, p.params.to_vec());
                        encode(&mut out, id, inst, &[&params]);
                        let mut again = Decoder::new();
                        again.feed(&out);
                        let q = match again.next_packet() {
                            Ok(Some(q)) => q,
                            other => return Err(format!("re-encoded packet {out:02X?} did not decode: {other:?}")),
                        };
                        if (q.id, q.instruction, q.params) != (id, inst, &params[..]) {
                            return Err(format!("packet (id {id}, inst {inst:#04x}) re-decoded differently"));
                        }
                        accepted += 1;
                    }
                    Ok(None) => break,
                    Err(_) => {}
                }
            }
            if n == 0 && d.free() == 0 {
                d.clear();
            }
        }
    }
    Ok(accepted)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn packet(id: u8, inst: u8, params: &[u8]) -> Vec<u8> {
        let mut v = Vec::new();
        encode(&mut v, id, inst, &[params]);
        v
    }

    #[test]
    fn ping_id1_is_byte_exact() {
        assert_eq!(packet(1, instruction::PING, &[]), [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]);
    }

    /// Protocol 2.0 e-Manual, Read example: ID 1 reads 4 bytes of Present Position (132).
    #[test]
    fn read_present_position_is_byte_exact() {
        assert_eq!(
            packet(1, instruction::READ, &[0x84, 0x00, 0x04, 0x00]),
            [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15]
        );
    }

    /// Protocol 2.0 e-Manual, Write example: ID 1, goal position (116) = 512.
    #[test]
    fn write_goal_position_is_byte_exact() {
        assert_eq!(
            packet(1, instruction::WRITE, &[0x74, 0x00, 0x00, 0x02, 0x00, 0x00]),
            [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x09, 0x00, 0x03, 0x74, 0x00, 0x00, 0x02, 0x00, 0x00, 0xCA, 0x89]
        );
    }

    /// Protocol 2.0 e-Manual, Ping example: the status of ID 1, model 1030 (0x0406), firmware 38.
    #[test]
    fn ping_status_is_byte_exact() {
        let mut v = Vec::new();
        encode_status(&mut v, 1, 0, &[0x06, 0x04, 0x26]);
        assert_eq!(v, [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x55, 0x00, 0x06, 0x04, 0x26, 0x65, 0x5D]);
    }

    /// Protocol 2.0 e-Manual, Sync Read example: IDs 1 and 2, present position (132), 4 bytes.
    #[test]
    fn sync_read_is_byte_exact() {
        assert_eq!(
            packet(BROADCAST_ID, instruction::SYNC_READ, &[0x84, 0x00, 0x04, 0x00, 0x01, 0x02]),
            [0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x09, 0x00, 0x82, 0x84, 0x00, 0x04, 0x00, 0x01, 0x02, 0xCE, 0xFA]
        );
    }

    /// Protocol 2.0 e-Manual, Sync Write example: goal position 150 to ID 1 and 170 to ID 2.
    #[test]
    fn sync_write_is_byte_exact() {
        let params = [0x74, 0x00, 0x04, 0x00, 0x01, 0x96, 0x00, 0x00, 0x00, 0x02, 0xAA, 0x00, 0x00, 0x00];
        assert_eq!(
            packet(BROADCAST_ID, instruction::SYNC_WRITE, &params),
            [
                0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x11, 0x00, 0x83, 0x74, 0x00, 0x04, 0x00, 0x01, 0x96, 0x00, 0x00, 0x00,
                0x02, 0xAA, 0x00, 0x00, 0x00, 0x82, 0x87
            ]
        );
    }

    /// Protocol 2.0 e-Manual, Bulk Read example: 2 bytes of Present Input Voltage (144) from ID
    /// 1 and 1 byte of Present Temperature (146) from ID 2.
    #[test]
    fn bulk_read_is_byte_exact() {
        let params = [0x01, 0x90, 0x00, 0x02, 0x00, 0x02, 0x92, 0x00, 0x01, 0x00];
        assert_eq!(
            packet(BROADCAST_ID, instruction::BULK_READ, &params),
            [
                0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x0D, 0x00, 0x92, 0x01, 0x90, 0x00, 0x02, 0x00, 0x02, 0x92, 0x00, 0x01,
                0x00, 0x1A, 0x05
            ]
        );
    }

    /// Protocol 2.0 e-Manual, Bulk Write example: Max Voltage Limit (32) = 160 to ID 1 and
    /// Temperature Limit (31) = 80 to ID 2.
    #[test]
    fn bulk_write_is_byte_exact() {
        let params = [0x01, 0x20, 0x00, 0x02, 0x00, 0xA0, 0x00, 0x02, 0x1F, 0x00, 0x01, 0x00, 0x50];
        assert_eq!(
            packet(BROADCAST_ID, instruction::BULK_WRITE, &params),
            [
                0xFF, 0xFF, 0xFD, 0x00, 0xFE, 0x10, 0x00, 0x93, 0x01, 0x20, 0x00, 0x02, 0x00, 0xA0, 0x00, 0x02, 0x1F,
                0x00, 0x01, 0x00, 0x50, 0xB7, 0x68
            ]
        );
    }

    #[test]
    fn stuffing_inserts_fd_after_the_header_pattern_and_round_trips() {
        let params = [0x10, 0xFF, 0xFF, 0xFD, 0xFD, 0xFF, 0xFF, 0xFD];
        let v = packet(3, instruction::WRITE, &params);
        // Body: 03 10 FF FF FD [FD] FD FF FF FD [FD]; LEN = 11 + 2.
        assert_eq!(&v[5..7], &[13, 0]);
        assert_eq!(&v[7..18], &[0x03, 0x10, 0xFF, 0xFF, 0xFD, 0xFD, 0xFD, 0xFF, 0xFF, 0xFD, 0xFD]);
        let mut d = Decoder::new();
        d.feed(&v);
        let p = d.next_packet().unwrap().unwrap();
        assert_eq!((p.id, p.instruction, p.params), (3, instruction::WRITE, &params[..]));
    }

    #[test]
    fn decoder_resynchronises_after_noise_and_a_corrupt_packet() {
        let good = packet(1, instruction::PING, &[]);
        let mut bad = good.clone();
        bad[8] ^= 0x01;
        let mut d = Decoder::new();
        d.feed(&[0x00, 0xFF, 0x12]);
        d.feed(&bad);
        d.feed(&good[..5]);
        assert!(matches!(d.next_packet(), Err(DxlError::ChecksumMismatch { id: 1, .. })));
        assert_eq!(d.next_packet().unwrap(), None);
        d.feed(&good[5..]);
        let p = d.next_packet().unwrap().unwrap();
        assert_eq!(p.id, 1);
        assert_eq!(d.stats().crc_errors, 1);
        assert!(d.stats().skipped_bytes >= 3);
    }

    #[test]
    fn status_error_bits_are_exposed() {
        let mut v = Vec::new();
        encode_status(&mut v, 2, ERROR_ALERT | 4, &[1, 2]);
        let mut d = Decoder::new();
        d.feed(&v);
        let p = d.next_packet().unwrap().unwrap();
        assert_eq!(p.error(), 0x84);
        assert_eq!(p.data(), &[1, 2]);
    }
}
