//! An event-file decoder written from the format description alone (bitwise CRC-32C,
//! TFRecord framing, protobuf wire parser), so that a mistake in `safeswim_lab::tensorboard` is not
//! repeated by the reader that checks it.

use std::fs;
use std::path::Path;

/// CRC-32C one bit at a time, straight from the definition (no table).
pub fn crc32c_bitwise(data: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &byte in data {
        crc ^= u32::from(byte);
        for _ in 0..8 {
            let lsb = crc & 1;
            crc >>= 1;
            if lsb == 1 {
                crc ^= 0x82F6_3B78;
            }
        }
    }
    crc ^ 0xFFFF_FFFF
}

/// The TFRecord mask, spelled as in TensorFlow's crc32c.h (not `rotate_right`, so the test does
/// not share the module's spelling).
#[allow(clippy::manual_rotate)]
pub fn mask(crc: u32) -> u32 {
    ((crc >> 15) | (crc << 17)).wrapping_add(0xa282_ead8)
}

pub fn masked_bitwise(data: &[u8]) -> u32 {
    mask(crc32c_bitwise(data))
}

/// How a TFRecord stream ended.
#[derive(Debug, PartialEq)]
pub enum Tail {
    /// Ended exactly after a complete record.
    Clean,
    /// The last record is cut short: a crash during the write.
    Truncated { offset: usize },
    /// A record is complete but a CRC does not match.
    Corrupt { offset: usize, what: &'static str },
}

pub struct Records {
    /// Payloads of the complete records.
    pub records: Vec<Vec<u8>>,
    /// How the stream ended.
    pub tail: Tail,
}

pub fn le_u32(b: &[u8]) -> u32 {
    u32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

pub fn read_records(bytes: &[u8]) -> Records {
    let mut records = Vec::new();
    let mut pos = 0usize;
    let tail = loop {
        let rest = &bytes[pos..];
        if rest.is_empty() {
            break Tail::Clean;
        }
        if rest.len() < 12 {
            break Tail::Truncated { offset: pos };
        }
        if masked_bitwise(&rest[..8]) != le_u32(&rest[8..12]) {
            break Tail::Corrupt { offset: pos, what: "length crc" };
        }
        let mut len8 = [0u8; 8];
        len8.copy_from_slice(&rest[..8]);
        let len = u64::from_le_bytes(len8) as usize;
        if rest.len() < 12 + len + 4 {
            break Tail::Truncated { offset: pos };
        }
        let data = &rest[12..12 + len];
        if masked_bitwise(data) != le_u32(&rest[12 + len..16 + len]) {
            break Tail::Corrupt { offset: pos, what: "data crc" };
        }
        records.push(data.to_vec());
        pos += 16 + len;
    };
    Records { records, tail }
}

#[derive(Debug)]
pub enum Field<'a> {
    Varint(u64),
    Fixed64([u8; 8]),
    Bytes(&'a [u8]),
    Fixed32([u8; 4]),
}

pub fn read_varint(buf: &[u8], pos: &mut usize) -> Result<u64, String> {
    let mut value = 0u64;
    for shift in (0..70).step_by(7) {
        let byte = *buf.get(*pos).ok_or("varint runs past the end")?;
        *pos += 1;
        value |= u64::from(byte & 0x7f) << shift;
        if byte & 0x80 == 0 {
            return Ok(value);
        }
    }
    Err("varint longer than 10 bytes".into())
}

pub fn take<'a>(buf: &'a [u8], pos: &mut usize, n: usize) -> Result<&'a [u8], String> {
    let end = pos.checked_add(n).ok_or("length overflow")?;
    let slice = buf.get(*pos..end).ok_or("field runs past the end")?;
    *pos = end;
    Ok(slice)
}

/// Splits a protobuf message into `(field number, value)` pairs, in order.
pub fn fields(buf: &[u8]) -> Result<Vec<(u64, Field<'_>)>, String> {
    let mut out = Vec::new();
    let mut pos = 0;
    while pos < buf.len() {
        let key = read_varint(buf, &mut pos)?;
        let field = match key & 7 {
            0 => Field::Varint(read_varint(buf, &mut pos)?),
            1 => Field::Fixed64(take(buf, &mut pos, 8)?.try_into().map_err(|_| "fixed64")?),
            2 => {
                let n = read_varint(buf, &mut pos)? as usize;
                Field::Bytes(take(buf, &mut pos, n)?)
            }
            5 => Field::Fixed32(take(buf, &mut pos, 4)?.try_into().map_err(|_| "fixed32")?),
            w => return Err(format!("unexpected wire type {w}")),
        };
        out.push((key >> 3, field));
    }
    Ok(out)
}

#[derive(Debug, Default, PartialEq)]
pub struct Event {
    /// `wall_time`'s bits.
    pub wall_time_bits: u64,
    /// `step`.
    pub step: i64,
    /// `file_version`, on the first event.
    pub file_version: Option<String>,
    /// `(tag, simple_value bits)`; `None` when a value has no `simple_value`.
    pub summary: Option<Vec<(String, Option<u32>)>>,
    /// `SessionLog.status`, on a restart marker.
    pub session_status: Option<u64>,
}

pub fn parse_event(data: &[u8]) -> Result<Event, String> {
    let mut event = Event::default();
    for (number, field) in fields(data)? {
        match (number, field) {
            (1, Field::Fixed64(b)) => event.wall_time_bits = u64::from_le_bytes(b),
            (2, Field::Varint(v)) => event.step = v as i64,
            (3, Field::Bytes(b)) => {
                event.file_version = Some(String::from_utf8(b.to_vec()).map_err(|e| e.to_string())?)
            }
            (5, Field::Bytes(summary)) => {
                let values = event.summary.get_or_insert_with(Vec::new);
                for (n, value) in fields(summary)? {
                    let (1, Field::Bytes(value)) = (n, value) else {
                        return Err(format!("Summary field {n} unexpected"));
                    };
                    let mut tag = String::new();
                    let mut simple = None;
                    for (n, f) in fields(value)? {
                        match (n, f) {
                            (1, Field::Bytes(t)) => tag = String::from_utf8(t.to_vec()).map_err(|e| e.to_string())?,
                            (2, Field::Fixed32(v)) => simple = Some(u32::from_le_bytes(v)),
                            (n, f) => return Err(format!("Value field {n} {f:?} unexpected")),
                        }
                    }
                    values.push((tag, simple));
                }
            }
            (7, Field::Bytes(log)) => {
                for (n, f) in fields(log)? {
                    match (n, f) {
                        (1, Field::Varint(status)) => event.session_status = Some(status),
                        (n, f) => return Err(format!("SessionLog field {n} {f:?} unexpected")),
                    }
                }
            }
            (n, f) => return Err(format!("Event field {n} {f:?} unexpected")),
        }
    }
    Ok(event)
}

pub fn decode_file(path: &Path) -> (Vec<Event>, Tail) {
    let bytes = fs::read(path).expect("read event file");
    let records = read_records(&bytes);
    let events = records.records.iter().map(|r| parse_event(r).expect("event parses")).collect();
    (events, records.tail)
}
