//! TensorBoard event files, written by hand: TFRecord framing, CRC-32C and a few protobuf fields.
//!
//! `safeswim train` logs one row of scalars per training episode (`Metrics/EpRet`,
//! `Metrics/EpCost`, `Metrics/LagrangeMultiplier`, `Loss/Actor`, …) so that a stock
//! `tensorboard --logdir <run>` plots them. The format is small enough that a hand-written
//! encoder (no `prost`, no TensorFlow) is shorter than the dependency it would replace.
//!
//! # File layout
//!
//! An event file is a sequence of TFRecords; each record holds one serialized `Event` protobuf.
//! The first event carries only `file_version = "brain.Event:2"`; every later one carries one
//! `Summary` (or, on resume, a `SessionLog`).
//!
//! ```text
//! one record (offsets in bytes, n = data length):
//!
//!  0         8              12                12+n           16+n
//!  +---------+--------------+-----------------+--------------+
//!  | length  | length CRC   | data            | data CRC     |
//!  | u64 LE  | u32 LE       | n bytes: one    | u32 LE       |
//!  | (= n)   | masked crc32c| serialized Event| masked crc32c|
//!  |         | of bytes 0..8| protobuf        | of the data  |
//!  +---------+--------------+-----------------+--------------+
//!
//! masked_crc32c(x) = rotate_right(crc32c(x), 15) + 0xa282ead8   (wrapping u32 add)
//! crc32c           = CRC-32C (Castagnoli), reflected polynomial 0x82F63B78,
//!                    init 0xFFFFFFFF, final xor 0xFFFFFFFF
//! ```
//!
//! The framing is TensorFlow's `tensorflow/core/lib/io/record_writer.cc`; the mask is
//! `tensorflow/core/lib/hash/crc32c.h` (`Mask`).
//!
//! # Protobuf fields written
//!
//! Field numbers come from `tensorflow/core/util/event.proto` and
//! `tensorflow/core/framework/summary.proto` (TensorBoard ships the same messages as
//! `tensorboard/compat/proto/event.proto` and `summary.proto`):
//!
//! ```text
//! message Event {                        // event.proto
//!   double wall_time = 1;                //   wire type 1 (fixed64), tag byte 0x09
//!   int64  step      = 2;                //   wire type 0 (varint),  tag byte 0x10
//!   oneof what {
//!     string     file_version = 3;       //   wire type 2, tag byte 0x1a
//!     Summary    summary      = 5;       //   wire type 2, tag byte 0x2a
//!     SessionLog session_log  = 7;       //   wire type 2, tag byte 0x3a
//!   }
//! }
//! message SessionLog { SessionStatus status = 1; }   // event.proto; START = 1
//! message Summary {                      // summary.proto
//!   message Value {
//!     string tag = 1;                    //   wire type 2, tag byte 0x0a
//!     oneof value { float simple_value = 2; }  // wire type 5 (fixed32), tag byte 0x15
//!   }
//!   repeated Value value = 1;            //   wire type 2, tag byte 0x0a
//! }
//! ```
//!
//! Encoding is proto3-canonical, byte for byte what Python's `Event.SerializeToString()` gives:
//! fields in number order, `wall_time` and `step` left out when they are zero, and
//! `simple_value` always written (it sits in a `oneof`, so a missing one would mean "no value"
//! and TensorBoard would drop the scalar).
//!
//! # Crashes and resuming
//!
//! TensorBoard's loader reads records until the first one that is short or fails its CRC and
//! stops there (it treats it as "still being written"). So a crash loses at most the tail that
//! had not been [flushed](EventWriter::flush) yet, plus possibly one half-written record; all
//! earlier rows stay readable. [`EventWriter::open_append`] cuts such a torn tail off before
//! appending — appending behind it would hide every new row from TensorBoard.
//!
//! A resume looks like this:
//!
//! ```ignore
//! let mut tb = match tensorboard::list_event_files(&run_dir)?.pop() {
//!     Some(latest) => tensorboard::EventWriter::open_append(&latest)?,
//!     None => tensorboard::EventWriter::create(&run_dir, "train")?,
//! };
//! // Rows the crashed run wrote after its last checkpoint (steps >= resume_episode) are stale.
//! tb.add_session_start(resume_episode, tensorboard::wall_time_now())?;
//! ```
//!
//! Flushing after each episode row is cheap (one `write` system call of a few hundred bytes)
//! and is the caller's choice. [`EventWriter::flush`] hands the bytes to the operating system;
//! it does not `fsync`, so it protects against a crash of the process, not of the machine.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// The `file_version` string of the first event. TensorBoard parses the number after the colon;
/// version 2 turns on `SessionLog.START`-based purging of orphaned data after a restart.
pub const FILE_VERSION: &str = "brain.Event:2";

/// The prefix TensorBoard's writers use; its readers pick up any file whose name contains
/// `tfevents`.
const FILE_PREFIX: &str = "events.out.tfevents.";

/// Bytes of framing around each record's data: length (8), length CRC (4), data CRC (4).
const FRAMING_BYTES: u64 = 16;

/// `SessionLog.SessionStatus.START` (event.proto).
const SESSION_STATUS_START: u64 = 1;

/// Writes one TensorBoard event file.
///
/// Records are buffered; call [`flush`](Self::flush) to hand them to the operating system
/// (dropping the writer flushes too, but silently ignores errors). After any I/O error the
/// writer refuses further writes, because the file may end in a half-written record: reopen it
/// with [`open_append`](Self::open_append), which repairs the tail.
#[derive(Debug)]
pub struct EventWriter {
    path: PathBuf,
    out: BufWriter<File>,
    /// Set after an I/O error: the file may end in a torn record, so appending is unsafe.
    failed: bool,
    dropped_tail_bytes: u64,
    /// Scratch buffers reused across records so per-episode logging does not allocate.
    event: Vec<u8>,
    record: Vec<u8>,
}

impl EventWriter {
    /// Creates `dir` (and its parents) if needed and a new event file in it, named like
    /// TensorBoard's own writers: `events.out.tfevents.<unix_seconds>.<hostname>`, followed by
    /// `.<run_name_hint>` when the hint is not empty. The seconds are zero-padded to ten digits
    /// so that name order is time order (TensorBoard reads a directory's files in name order).
    /// Characters other than ASCII letters, digits, `-`, `_` and `.` in the host name and hint
    /// become `_`; a missing host name becomes `safeswim`. If that name is taken (two writers in
    /// the same second), `.1`, `.2`, … is appended; an existing file is never overwritten.
    ///
    /// The first event (`file_version = "brain.Event:2"`) is written and flushed before this
    /// returns, so the file is a valid, loadable event file from the start.
    pub fn create(dir: &Path, run_name_hint: &str) -> io::Result<Self> {
        fs::create_dir_all(dir)?;
        let seconds = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
        let mut base = format!("{FILE_PREFIX}{seconds:010}.{}", host_name());
        let hint = sanitize_name_part(run_name_hint);
        if !hint.is_empty() {
            base.push('.');
            base.push_str(&hint);
        }
        let (path, file) = create_unique(dir, &base)?;
        let mut writer = Self::from_file(path, file, 0);
        writer.write_event(wall_time_now(), 0, What::FileVersion(FILE_VERSION))?;
        writer.flush()?;
        Ok(writer)
    }

    /// Opens an existing event file to continue it, e.g. after a crash.
    ///
    /// The file is checked record by record (lengths and both CRCs). Everything from the first
    /// short or corrupt record to the end — the torn tail a crash leaves — is cut off, because
    /// TensorBoard stops reading at that point and would never see records appended behind it.
    /// [`dropped_tail_bytes`](Self::dropped_tail_bytes) says how much was cut (0 after a clean
    /// shutdown). An empty file gets its `file_version` event written first.
    ///
    /// Refuses (with [`io::ErrorKind::InvalidData`], file untouched) a non-empty file in which
    /// not even the first record is valid: that is not an event file, and truncating it would
    /// destroy it. Do not open a file that another writer still has open.
    pub fn open_append(path: &Path) -> io::Result<Self> {
        let mut file = OpenOptions::new().read(true).write(true).open(path)?;
        let len = file.metadata()?.len();
        let (valid_len, records) = scan_valid_prefix(&file, len)?;
        if records == 0 && len > 0 {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("{}: not a TFRecord event file (its first record is invalid); left untouched", path.display()),
            ));
        }
        if valid_len < len {
            file.set_len(valid_len)?;
        }
        file.seek(SeekFrom::End(0))?;
        let mut writer = Self::from_file(path.to_path_buf(), file, len - valid_len);
        if records == 0 {
            writer.write_event(wall_time_now(), 0, What::FileVersion(FILE_VERSION))?;
            writer.flush()?;
        }
        Ok(writer)
    }

    /// The event file this writer appends to.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How many bytes of torn or corrupt tail [`open_append`](Self::open_append) cut off
    /// (0 for a writer from [`create`](Self::create) and after a clean shutdown).
    pub fn dropped_tail_bytes(&self) -> u64 {
        self.dropped_tail_bytes
    }

    /// Appends one scalar as its own event. `wall_time` is seconds since the Unix epoch (see
    /// [`wall_time_now`]); `step` is the x axis TensorBoard plots against (the episode index).
    #[allow(dead_code)] // the API of one scalar per event; `train` writes rows with add_scalars
    pub fn add_scalar(&mut self, tag: &str, value: f32, step: i64, wall_time: f64) -> io::Result<()> {
        self.add_scalars(step, wall_time, &[(tag, value)])
    }

    /// Appends one event whose summary carries several `(tag, value)` scalars at the same step:
    /// one record per episode row instead of one per metric. Does nothing if `values` is empty.
    /// Non-finite values are written as they are (TensorBoard shows NaN and infinities).
    pub fn add_scalars(&mut self, step: i64, wall_time: f64, values: &[(&str, f32)]) -> io::Result<()> {
        if values.is_empty() {
            return Ok(());
        }
        self.write_event(wall_time, step, What::Summary(values))
    }

    /// Appends a `SessionLog { status: START }` event at `step`, marking a restart.
    ///
    /// TensorBoard's `EventAccumulator` (with its default `purge_orphaned_data`) then discards
    /// every event with a step `>= step` that it read *before* this one, so rows a crashed run
    /// wrote after its last checkpoint do not zig-zag against the resumed run's rows. Readers
    /// that do not implement purging simply ignore this event.
    pub fn add_session_start(&mut self, step: i64, wall_time: f64) -> io::Result<()> {
        self.write_event(wall_time, step, What::SessionStart)
    }

    /// Hands all buffered records to the operating system (no `fsync`). After this returns `Ok`,
    /// a crash of the process loses none of the records written so far.
    pub fn flush(&mut self) -> io::Result<()> {
        self.check_usable()?;
        let result = self.out.flush();
        if result.is_err() {
            self.failed = true;
        }
        result
    }

    fn from_file(path: PathBuf, file: File, dropped_tail_bytes: u64) -> Self {
        Self {
            path,
            out: BufWriter::new(file),
            failed: false,
            dropped_tail_bytes,
            event: Vec::with_capacity(256),
            record: Vec::with_capacity(256 + FRAMING_BYTES as usize),
        }
    }

    fn check_usable(&self) -> io::Result<()> {
        if self.failed {
            return Err(io::Error::other(format!(
                "{}: an earlier write failed and the file may end in a torn record; \
                 reopen it with EventWriter::open_append",
                self.path.display()
            )));
        }
        Ok(())
    }

    fn write_event(&mut self, wall_time: f64, step: i64, what: What<'_>) -> io::Result<()> {
        self.check_usable()?;
        self.event.clear();
        encode_event(&mut self.event, wall_time, step, what);
        self.record.clear();
        frame_record(&mut self.record, &self.event);
        // One write_all per record: a crash can tear at most the record being written.
        let result = self.out.write_all(&self.record);
        if result.is_err() {
            self.failed = true;
        }
        result
    }
}

/// The event files in `dir` (names containing `tfevents`, TensorBoard's own test), sorted by
/// name — the order TensorBoard reads them in, and for files from [`EventWriter::create`] also
/// the order they were created in. The last one is the file to [`EventWriter::open_append`]
/// when resuming: TensorBoard does not go back to earlier files once it has moved on to a
/// later one. Subdirectories are not searched (TensorBoard treats them as separate runs).
pub fn list_event_files(dir: &Path) -> io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in fs::read_dir(dir)? {
        let entry = entry?;
        let is_event_file = entry.file_name().to_string_lossy().contains("tfevents");
        if is_event_file && entry.file_type()?.is_file() {
            files.push(entry.path());
        }
    }
    files.sort();
    Ok(files)
}

/// Seconds since the Unix epoch as `f64`, the unit of an event's `wall_time` (0 if the clock
/// is set before 1970).
pub fn wall_time_now() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// CRC-32C (Castagnoli): reflected polynomial 0x82F63B78, initial value and final xor
/// 0xFFFFFFFF — the checksum of iSCSI (RFC 3720) and of TFRecord. `crc32c(b"123456789")` is
/// 0xE3069283.
pub fn crc32c(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &byte in data {
        crc = CRC32C_TABLE[usize::from((crc as u8) ^ byte)] ^ (crc >> 8);
    }
    !crc
}

/// TFRecord's masked CRC: `crc32c(data).rotate_right(15) + 0xa282ead8` (wrapping). TensorFlow
/// masks stored CRCs because a CRC of data that itself contains CRCs is weak.
pub fn masked_crc32c(data: &[u8]) -> u32 {
    crc32c(data).rotate_right(15).wrapping_add(0xa282_ead8)
}

/// Byte-at-a-time table for the reflected Castagnoli polynomial, built at compile time.
/// Records are a few hundred bytes, so a slicing-by-8 table would buy nothing measurable.
const CRC32C_TABLE: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = i as u32;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0x82F6_3B78 } else { crc >> 1 };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
};

/// Appends the TFRecord framing of `data` (see the module docs) to `out`.
fn frame_record(out: &mut Vec<u8>, data: &[u8]) {
    let length = (data.len() as u64).to_le_bytes();
    out.extend_from_slice(&length);
    out.extend_from_slice(&masked_crc32c(&length).to_le_bytes());
    out.extend_from_slice(data);
    out.extend_from_slice(&masked_crc32c(data).to_le_bytes());
}

/// Walks the records of `file` (of length `len`) from the start and returns the byte length of
/// the longest prefix of complete, CRC-valid records and how many records it holds.
fn scan_valid_prefix(file: &File, len: u64) -> io::Result<(u64, u64)> {
    let mut reader = BufReader::new(file);
    let mut valid = 0u64;
    let mut records = 0u64;
    let mut data = Vec::new();
    loop {
        let remaining = len - valid;
        if remaining < FRAMING_BYTES {
            // Clean end of file (0 bytes left) or a record torn inside its framing.
            break;
        }
        let mut header = [0u8; 12];
        reader.read_exact(&mut header)?;
        let (length, length_crc) = header.split_at(8);
        if masked_crc32c(length) != u32::from_le_bytes([length_crc[0], length_crc[1], length_crc[2], length_crc[3]]) {
            break;
        }
        let mut length_bytes = [0u8; 8];
        length_bytes.copy_from_slice(length);
        let data_len = u64::from_le_bytes(length_bytes);
        // Compare against what is left before allocating: a torn record claims more than exists.
        if data_len > remaining - FRAMING_BYTES {
            break;
        }
        let Ok(data_len_usize) = usize::try_from(data_len) else {
            break;
        };
        data.resize(data_len_usize, 0);
        reader.read_exact(&mut data)?;
        let mut data_crc = [0u8; 4];
        reader.read_exact(&mut data_crc)?;
        if masked_crc32c(&data) != u32::from_le_bytes(data_crc) {
            break;
        }
        valid += FRAMING_BYTES + data_len;
        records += 1;
    }
    Ok((valid, records))
}

/// The member of `Event`'s `oneof what` that an event carries.
#[derive(Clone, Copy, Debug)]
enum What<'a> {
    FileVersion(&'a str),
    Summary(&'a [(&'a str, f32)]),
    SessionStart,
}

// Protobuf wire types (https://protobuf.dev/programming-guides/encoding/).
const WIRE_VARINT: u32 = 0;
const WIRE_FIXED64: u32 = 1;
const WIRE_LEN: u32 = 2;
const WIRE_FIXED32: u32 = 5;

// Field numbers, from tensorflow/core/util/event.proto and tensorflow/core/framework/summary.proto.
const EVENT_WALL_TIME: u32 = 1;
const EVENT_STEP: u32 = 2;
const EVENT_FILE_VERSION: u32 = 3;
const EVENT_SUMMARY: u32 = 5;
const EVENT_SESSION_LOG: u32 = 7;
const SESSION_LOG_STATUS: u32 = 1;
const SUMMARY_VALUE: u32 = 1;
const VALUE_TAG: u32 = 1;
const VALUE_SIMPLE_VALUE: u32 = 2;

/// Serializes an `Event` into `out`, proto3-canonically (fields in number order, zero
/// `wall_time`/`step` omitted), matching Python protobuf's `SerializeToString` byte for byte.
fn encode_event(out: &mut Vec<u8>, wall_time: f64, step: i64, what: What<'_>) {
    // Bit test, not `!= 0.0`: proto3 writes -0.0 (it is not the default value's bit pattern).
    if wall_time.to_bits() != 0 {
        put_key(out, EVENT_WALL_TIME, WIRE_FIXED64);
        out.extend_from_slice(&wall_time.to_le_bytes());
    }
    if step != 0 {
        put_key(out, EVENT_STEP, WIRE_VARINT);
        // int64 is encoded as the two's-complement u64 (negative steps take 10 bytes).
        put_varint(out, step as u64);
    }
    match what {
        What::FileVersion(version) => put_bytes(out, EVENT_FILE_VERSION, version.as_bytes()),
        What::Summary(values) => {
            // Lengths are computed up front so nested messages are written in one pass.
            let summary_len: usize = values.iter().map(|(tag, _)| len_delimited_size(value_size(tag))).sum();
            put_key(out, EVENT_SUMMARY, WIRE_LEN);
            put_varint(out, summary_len as u64);
            for &(tag, value) in values {
                put_key(out, SUMMARY_VALUE, WIRE_LEN);
                put_varint(out, value_size(tag) as u64);
                put_bytes(out, VALUE_TAG, tag.as_bytes());
                // Always written, even 0.0: it is a oneof member, so absence means "no value".
                put_key(out, VALUE_SIMPLE_VALUE, WIRE_FIXED32);
                out.extend_from_slice(&value.to_le_bytes());
            }
        }
        What::SessionStart => {
            put_key(out, EVENT_SESSION_LOG, WIRE_LEN);
            put_varint(out, 1 + varint_size(SESSION_STATUS_START) as u64);
            put_key(out, SESSION_LOG_STATUS, WIRE_VARINT);
            put_varint(out, SESSION_STATUS_START);
        }
    }
}

/// Encoded size of one `Summary.Value { tag, simple_value }` body.
fn value_size(tag: &str) -> usize {
    len_delimited_size(tag.len()) + 1 + 4
}

/// Size of a length-delimited field with a one-byte key and a `len`-byte body.
fn len_delimited_size(len: usize) -> usize {
    1 + varint_size(len as u64) + len
}

fn varint_size(mut value: u64) -> usize {
    let mut size = 1;
    while value >= 0x80 {
        value >>= 7;
        size += 1;
    }
    size
}

fn put_varint(out: &mut Vec<u8>, mut value: u64) {
    while value >= 0x80 {
        out.push((value as u8 & 0x7f) | 0x80);
        value >>= 7;
    }
    out.push(value as u8);
}

/// Writes a field key. All field numbers here are below 16, so every key is one byte.
fn put_key(out: &mut Vec<u8>, field: u32, wire_type: u32) {
    put_varint(out, u64::from((field << 3) | wire_type));
}

fn put_bytes(out: &mut Vec<u8>, field: u32, bytes: &[u8]) {
    put_key(out, field, WIRE_LEN);
    put_varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

/// Creates `dir/base`, or `dir/base.1`, `dir/base.2`, … if taken, without overwriting anything.
fn create_unique(dir: &Path, base: &str) -> io::Result<(PathBuf, File)> {
    const ATTEMPTS: u32 = 1000;
    for attempt in 0..ATTEMPTS {
        let name = if attempt == 0 { base.to_owned() } else { format!("{base}.{attempt}") };
        let path = dir.join(name);
        match OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(file) => return Ok((path, file)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::new(
        io::ErrorKind::AlreadyExists,
        format!("{}: {ATTEMPTS} event files named {base}* already exist", dir.display()),
    ))
}

/// The machine's host name for the file name (TensorBoard's convention, so runs copied
/// together from several machines do not collide), or `safeswim` when it cannot be found.
fn host_name() -> String {
    // No libc dependency: Linux exposes the host name as a file; shells often export it.
    let raw = fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .or_else(|| std::env::var("COMPUTERNAME").ok())
        .unwrap_or_default();
    let name = sanitize_name_part(raw.trim());
    if name.is_empty() {
        "safeswim".to_owned()
    } else {
        name
    }
}

/// Keeps a file-name component portable: ASCII letters, digits, `-`, `_`, `.`; anything else
/// becomes `_`. Capped at 64 characters so odd inputs cannot produce over-long names.
fn sanitize_name_part(raw: &str) -> String {
    raw.chars()
        .take(64)
        .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') { c } else { '_' })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_check_value() {
        assert_eq!(crc32c(b"123456789"), 0xE306_9283);
        assert_eq!(crc32c(b""), 0);
    }

    #[test]
    fn varints_match_the_protobuf_encoding() {
        let cases: [(u64, &[u8]); 5] = [
            (0, &[0x00]),
            (1, &[0x01]),
            (127, &[0x7f]),
            (300, &[0xac, 0x02]),
            (u64::MAX, &[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01]),
        ];
        for (value, expected) in cases {
            let mut out = Vec::new();
            put_varint(&mut out, value);
            assert_eq!(out, expected, "varint of {value}");
            assert_eq!(varint_size(value), expected.len(), "varint size of {value}");
        }
    }

    #[test]
    fn precomputed_lengths_match_encoded_lengths() {
        // A 200-byte tag makes the Value length and the Summary length two-byte varints.
        let long_tag = "x".repeat(200);
        let values = [("a", 1.0f32), (long_tag.as_str(), -2.0)];
        let mut out = Vec::new();
        encode_event(&mut out, 1.0, 1, What::Summary(&values));
        // key(1) + f64(8) + key(1) + varint 1 (1) + key(1) + summary length varint + body.
        let body: usize = values.iter().map(|(t, _)| len_delimited_size(value_size(t))).sum();
        assert_eq!(out.len(), 1 + 8 + 1 + 1 + 1 + varint_size(body as u64) + body);
    }

    #[test]
    fn names_are_sanitized() {
        assert_eq!(sanitize_name_part("run 1/α:b"), "run_1___b");
        assert_eq!(sanitize_name_part("ok-name_1.2"), "ok-name_1.2");
        assert_eq!(sanitize_name_part(&"y".repeat(100)).len(), 64);
        assert!(!host_name().is_empty());
    }
}
