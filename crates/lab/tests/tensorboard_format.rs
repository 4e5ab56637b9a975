//! Format tests for `safeswim_lab::tensorboard`, checked by the independent decoder of
//! `common/events.rs` (bitwise CRC-32C, protobuf wire parser, TFRecord reader), so a mistake in
//! the module is not repeated by its own reader.
//!
//! Set `SAFESWIM_TB_OUT=<dir>` to make `tensorboard_check_fixture` leave its run (an event file
//! plus `expected.json`) there for `tests/tensorboard_check.py`, TensorBoard's own reader.

mod common;

use common::events::*;
use safeswim_lab::tensorboard::{crc32c, list_event_files, masked_crc32c, wall_time_now, EventWriter};
use std::collections::BTreeMap;
use std::fs;
use std::io::Write;
use std::path::Path;

fn assert_file_version_event(event: &Event) {
    assert_eq!(event.file_version.as_deref(), Some("brain.Event:2"));
    assert_eq!(event.step, 0);
    assert!(event.summary.is_none() && event.session_status.is_none());
    let wall_time = f64::from_bits(event.wall_time_bits);
    assert!((wall_time - wall_time_now()).abs() < 600.0, "wall_time {wall_time} is not now");
}

fn scalar_event(step: i64, wall_time: f64, values: &[(&str, f32)]) -> Event {
    Event {
        // 0.0 is omitted on the wire and decodes as 0 bits, -0.0 is kept: bits either way.
        wall_time_bits: wall_time.to_bits(),
        step,
        file_version: None,
        summary: Some(values.iter().map(|&(t, v)| (t.to_owned(), Some(v.to_bits()))).collect()),
        session_status: None,
    }
}

fn hex(s: &str) -> Vec<u8> {
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(&s[i..i + 2], 16).expect("hex")).collect()
}

// ---------------------------------------------------------------------------------------------
// CRC-32C.
// ---------------------------------------------------------------------------------------------

#[test]
fn crc32c_check_values_and_rfc3720_vectors() {
    let ascending: Vec<u8> = (0..32).collect();
    let descending: Vec<u8> = (0..32).rev().collect();
    // RFC 3720, appendix B.4: an iSCSI SCSI Read (10) command PDU.
    let read_pdu = hex("01c00000000000000000000000000000\
         14000000000004000000001400000018\
         28000000000000000200000000000000");
    let vectors: [(&[u8], u32); 6] = [
        (b"123456789", 0xE306_9283),
        (&[0u8; 32], 0x8A91_36AA),
        (&[0xFFu8; 32], 0x62A8_AB43),
        (&ascending, 0x46DD_794E),
        (&descending, 0x113F_DB5C),
        (&read_pdu, 0xD996_3A56),
    ];
    for (data, expected) in vectors {
        assert_eq!(crc32c(data), expected, "table CRC of {data:02x?}");
        assert_eq!(crc32c_bitwise(data), expected, "bitwise CRC of {data:02x?}");
    }
}

#[test]
fn table_crc_matches_bitwise_crc_on_many_inputs() {
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut data = Vec::new();
    for len in 0..600 {
        data.clear();
        for _ in 0..len {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            data.push((state >> 56) as u8);
        }
        assert_eq!(crc32c(&data), crc32c_bitwise(&data), "length {len}");
        assert_eq!(masked_crc32c(&data), masked_bitwise(&data), "length {len}");
    }
}

#[test]
fn masked_crc_of_a_hand_built_record() {
    // Mask constants cross-checked with TensorBoard's pure-Python masked_crc32c.
    assert_eq!(masked_crc32c(b""), 0xa282_ead8);
    assert_eq!(masked_crc32c(b"123456789"), 0xc78a_b0e5);

    // Event { wall_time: 1700000000.25, file_version: "brain.Event:2" }, built byte by byte.
    let mut data = vec![0x09];
    data.extend_from_slice(&1_700_000_000.25f64.to_le_bytes());
    data.extend_from_slice(&[0x1a, 13]);
    data.extend_from_slice(b"brain.Event:2");
    let length = (data.len() as u64).to_le_bytes();
    let mut record = length.to_vec();
    record.extend_from_slice(&masked_crc32c(&length).to_le_bytes());
    record.extend_from_slice(&data);
    record.extend_from_slice(&masked_crc32c(&data).to_le_bytes());
    // The same record from TensorBoard's Python `Event.SerializeToString()` plus its
    // record_writer framing (tensorboard 2.22), pasted as hex.
    let golden = hex("1800000000000000a37f4b22\
         0900001040fc54d9411a0d627261696e2e4576656e743a32\
         338d2fe9");
    assert_eq!(record, golden);
    assert_eq!(masked_crc32c(&length), 0x224b_7fa3);
    assert_eq!(masked_crc32c(&data), 0xe92f_8d33);

    let parsed = read_records(&record);
    assert_eq!(parsed.tail, Tail::Clean);
    assert_eq!(parsed.records, vec![data]);
}

// ---------------------------------------------------------------------------------------------
// Writer.
// ---------------------------------------------------------------------------------------------

#[test]
fn writer_output_is_byte_identical_to_tensorboards_python_protobuf() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut w = EventWriter::create(dir.path(), "golden").expect("create");
    w.add_scalar("Metrics/EpRet", 2.5, 3, 1_700_000_000.25).expect("add_scalar");
    w.add_scalars(-7, 1_700_000_000.5, &[("Loss/Actor", 0.0), ("Metrics/EpCost", -1.25)]).expect("add_scalars");
    w.add_session_start(100, 1_700_000_001.0).expect("session start");
    w.flush().expect("flush");

    let bytes = fs::read(w.path()).expect("read");
    let first_len = 16 + u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
    // Generated with tensorboard.compat.proto.event_pb2 and the stub masked_crc32c.
    let golden = hex(concat!(
        "2300000000000000b09f7743",
        "0900001040fc54d94110032a160a140a0d4d6574726963732f45705265741500002040",
        "7fff8d9e",
        "40000000000000002817f495",
        "0900002040fc54d94110f9ffffffffffffffff012a2a0a110a0a4c6f73732f4163746f72",
        "15000000000a150a0e4d6574726963732f4570436f7374150000a0bf",
        "82da5676",
        "0f000000000000006d532b09",
        "0900004040fc54d94110643a020801",
        "964fcd1c",
    ));
    assert_eq!(&bytes[first_len..], &golden[..]);
}

#[test]
fn file_is_named_like_tensorboards_and_starts_with_file_version() {
    let dir = tempfile::tempdir().expect("tempdir");
    let nested = dir.path().join("runs/seed 3");
    let w = EventWriter::create(&nested, "train/seed 3").expect("create makes parent dirs");
    let name = w.path().file_name().expect("name").to_string_lossy().into_owned();
    let rest = name.strip_prefix("events.out.tfevents.").expect("prefix");
    let (seconds, rest) = rest.split_at(10);
    let seconds: u64 = seconds.parse().expect("ten-digit seconds");
    assert!((seconds as f64 - wall_time_now()).abs() < 600.0);
    let (host, hint) = rest[1..].rsplit_once('.').expect("host.hint");
    assert!(!host.is_empty());
    assert!(host.chars().all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c)));
    assert_eq!(hint, "train_seed_3");
    assert_eq!(w.dropped_tail_bytes(), 0);

    // The header event is on disk before the first row is written.
    let (events, tail) = decode_file(w.path());
    assert_eq!(tail, Tail::Clean);
    assert_eq!(events.len(), 1);
    assert_file_version_event(&events[0]);

    let unhinted = EventWriter::create(&nested, "").expect("create");
    let name = unhinted.path().file_name().expect("name").to_string_lossy().into_owned();
    assert!(!name.ends_with('.') && name.matches('.').count() >= 4, "{name}");
}

#[test]
fn every_scalar_reads_back_exactly() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut w = EventWriter::create(dir.path(), "roundtrip").expect("create");
    let special = [
        0.0f32,
        -0.0,
        1.0,
        -1.0,
        f32::MIN_POSITIVE,
        1.0e-45, // smallest subnormal
        f32::MAX,
        f32::MIN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::NAN,
        f32::from_bits(0x7fc0_1234), // NaN with a payload
        std::f32::consts::PI,
    ];
    let steps = [0i64, 1, -1, 127, 128, 300, i64::from(i32::MAX), i64::MAX, i64::MIN];
    let tags = ["Metrics/EpRet", "Metrics/EpCost", "Loss/Actor", "Métriques/λ", ""];
    let long_tag = "T".repeat(300); // two-byte length varints
    let mut expected = Vec::new();
    for (i, &value) in special.iter().enumerate() {
        let step = steps[i % steps.len()];
        let wall_time = 1_700_000_000.0 + i as f64 * 0.125;
        let tag = tags[i % tags.len()];
        w.add_scalar(tag, value, step, wall_time).expect("add_scalar");
        expected.push(scalar_event(step, wall_time, &[(tag, value)]));
    }
    let mut state = 99u32;
    for episode in 0..500i64 {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        let ret = f32::from_bits(state & 0x7f7f_ffff) * if state & 1 == 0 { 1.0 } else { -1.0 };
        let row = [
            ("Metrics/EpRet", ret),
            ("Metrics/EpCost", episode as f32 * 0.5),
            ("Metrics/LagrangeMultiplier", 1.0 / (episode as f32 + 1.0)),
            (long_tag.as_str(), -(episode as f32)),
        ];
        let wall_time = wall_time_now();
        w.add_scalars(episode, wall_time, &row).expect("add_scalars");
        expected.push(scalar_event(episode, wall_time, &row));
    }
    w.add_scalars(5, 1.0, &[]).expect("empty row is a no-op");
    // wall_time 0.0 and -0.0: proto3 omits the first, keeps the second.
    w.add_scalar("zero_time", 1.0, 2, 0.0).expect("add");
    expected.push(scalar_event(2, 0.0, &[("zero_time", 1.0)]));
    w.add_scalar("neg_zero_time", 1.0, 2, -0.0).expect("add");
    expected.push(scalar_event(2, -0.0, &[("neg_zero_time", 1.0)]));
    w.flush().expect("flush");

    let (events, tail) = decode_file(w.path());
    assert_eq!(tail, Tail::Clean);
    assert_file_version_event(&events[0]);
    assert_eq!(events.len(), expected.len() + 1);
    for (i, (got, want)) in events[1..].iter().zip(&expected).enumerate() {
        assert_eq!(got, want, "event {i}");
    }
}

fn write_rows(w: &mut EventWriter, episodes: std::ops::Range<i64>, offset: f32) -> Vec<Event> {
    let mut expected = Vec::new();
    for episode in episodes {
        let row = [("Metrics/EpRet", episode as f32 + offset), ("Metrics/EpCost", (episode as f32).sqrt())];
        let wall_time = 1_700_000_000.0 + episode as f64;
        w.add_scalars(episode, wall_time, &row).expect("add_scalars");
        w.flush().expect("flush");
        expected.push(scalar_event(episode, wall_time, &row));
    }
    expected
}

#[test]
fn truncated_trailing_record_is_detected_and_earlier_records_survive() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut w = EventWriter::create(dir.path(), "torn").expect("create");
    let expected = write_rows(&mut w, 0..4, 0.0);
    let path = w.path().to_path_buf();
    drop(w);
    let bytes = fs::read(&path).expect("read");
    let parsed = read_records(&bytes);
    assert_eq!(parsed.tail, Tail::Clean);
    let last_len = 16 + parsed.records.last().expect("records").len();
    let last_start = bytes.len() - last_len;

    // Cut inside the length, its CRC, the data, and the data CRC.
    for keep in [1, 7, 8, 11, 12, 13, last_len / 2, last_len - 4, last_len - 1] {
        let torn = &bytes[..last_start + keep];
        let parsed = read_records(torn);
        assert_eq!(parsed.tail, Tail::Truncated { offset: last_start }, "keep {keep}");
        assert_eq!(parsed.records.len(), expected.len(), "keep {keep}"); // header + 3 rows
        for (record, want) in parsed.records[1..].iter().zip(&expected) {
            assert_eq!(&parse_event(record).expect("parse"), want);
        }
    }

    // A flipped bit is a corrupt record, not a truncated one, and stops the reader there too.
    let mut flipped = bytes.clone();
    flipped[last_start + 14] ^= 0x10;
    assert_eq!(read_records(&flipped).tail, Tail::Corrupt { offset: last_start, what: "data crc" });
    let mut flipped = bytes;
    flipped[last_start + 2] ^= 0x01;
    assert_eq!(read_records(&flipped).tail, Tail::Corrupt { offset: last_start, what: "length crc" });
}

#[test]
fn appending_after_reopening_keeps_earlier_records_valid() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut w = EventWriter::create(dir.path(), "resume").expect("create");
    let mut expected = write_rows(&mut w, 0..5, 0.0);
    let path = w.path().to_path_buf();
    drop(w);
    let before = fs::read(&path).expect("read");

    let mut w = EventWriter::open_append(&path).expect("open_append");
    assert_eq!(w.dropped_tail_bytes(), 0);
    assert_eq!(w.path(), path);
    w.add_session_start(5, 1_700_000_005.0).expect("session start");
    expected.push(Event {
        wall_time_bits: 1_700_000_005.0f64.to_bits(),
        step: 5,
        session_status: Some(1),
        ..Event::default()
    });
    expected.extend(write_rows(&mut w, 5..9, 0.0));
    drop(w);

    let after = fs::read(&path).expect("read");
    assert_eq!(&after[..before.len()], &before[..], "earlier bytes untouched");
    let (events, tail) = decode_file(&path);
    assert_eq!(tail, Tail::Clean);
    assert_file_version_event(&events[0]);
    assert_eq!(events.iter().filter(|e| e.file_version.is_some()).count(), 1);
    assert_eq!(&events[1..], &expected[..]);
}

#[test]
fn open_append_cuts_a_torn_tail_before_appending() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut w = EventWriter::create(dir.path(), "crash").expect("create");
    let mut expected = write_rows(&mut w, 0..3, 0.0);
    let path = w.path().to_path_buf();
    drop(w);
    let clean_len = fs::metadata(&path).expect("stat").len();

    for torn_bytes in [5usize, 12, 20, 40] {
        // A crash mid-write: the start of a record that never got finished.
        let mut half = Vec::new();
        half.extend_from_slice(&30u64.to_le_bytes());
        half.extend_from_slice(&masked_crc32c(&30u64.to_le_bytes()).to_le_bytes());
        half.extend_from_slice(&[0xAB; 30]);
        half.truncate(torn_bytes);
        fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .and_then(|mut f| f.write_all(&half))
            .expect("append torn bytes");
        let (_, tail) = decode_file(&path);
        assert!(matches!(tail, Tail::Truncated { .. } | Tail::Corrupt { .. }), "{tail:?}");

        let mut w = EventWriter::open_append(&path).expect("open_append");
        assert_eq!(w.dropped_tail_bytes(), torn_bytes as u64);
        let start = expected.len() as i64;
        expected.extend(write_rows(&mut w, start..start + 1, 10.0));
        drop(w);
        let (events, tail) = decode_file(&path);
        assert_eq!(tail, Tail::Clean, "torn {torn_bytes}");
        assert_eq!(&events[1..], &expected[..], "torn {torn_bytes}");
    }
    assert!(fs::metadata(&path).expect("stat").len() > clean_len);
}

#[test]
fn open_append_handles_empty_and_refuses_foreign_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    // A crash right after the file was created, before its first record reached the disk.
    let empty = dir.path().join("events.out.tfevents.0000000001.host");
    fs::write(&empty, b"").expect("write");
    let mut w = EventWriter::open_append(&empty).expect("open empty");
    w.add_scalar("a", 1.0, 1, 2.0).expect("add");
    w.flush().expect("flush");
    let (events, tail) = decode_file(&empty);
    assert_eq!(tail, Tail::Clean);
    assert_file_version_event(&events[0]);
    assert_eq!(events[1], scalar_event(1, 2.0, &[("a", 1.0)]));

    let foreign = dir.path().join("notes.txt");
    let text = b"this is not an event file, and is longer than sixteen bytes";
    fs::write(&foreign, text).expect("write");
    let err = EventWriter::open_append(&foreign).expect_err("foreign file refused");
    assert_eq!(err.kind(), std::io::ErrorKind::InvalidData);
    assert_eq!(fs::read(&foreign).expect("read"), text, "left untouched");

    let missing = EventWriter::open_append(&dir.path().join("missing")).expect_err("missing");
    assert_eq!(missing.kind(), std::io::ErrorKind::NotFound);
}

#[cfg(target_os = "linux")]
#[test]
fn write_errors_are_returned_not_panicked() {
    let full = Path::new("/dev/full");
    if !full.exists() {
        return;
    }
    // /dev/full reads as empty, so open_append writes the header and fails on its flush.
    let err = EventWriter::open_append(full).expect_err("ENOSPC");
    assert_eq!(err.raw_os_error(), Some(28), "{err}");
}

#[test]
fn list_event_files_finds_event_files_in_creation_order() {
    let dir = tempfile::tempdir().expect("tempdir");
    assert!(list_event_files(dir.path()).expect("list").is_empty());
    let first = EventWriter::create(dir.path(), "same").expect("create");
    let second = EventWriter::create(dir.path(), "same").expect("create, same second");
    assert_ne!(first.path(), second.path(), "an existing file is never reused");
    fs::write(dir.path().join("expected.json"), b"{}").expect("write");
    fs::create_dir(dir.path().join("sub.tfevents.dir")).expect("mkdir");
    let listed = list_event_files(dir.path()).expect("list");
    assert_eq!(listed, vec![first.path().to_path_buf(), second.path().to_path_buf()]);
    assert!(list_event_files(&dir.path().join("missing")).is_err());
}

// ---------------------------------------------------------------------------------------------
// Fixture for TensorBoard's own reader.
// ---------------------------------------------------------------------------------------------

/// Writes a realistic crash-and-resume run and its expected TensorBoard view. With
/// `SAFESWIM_TB_OUT=<dir>` it goes to `<dir>` (emptied of earlier event files first), for
/// `python3 crates/cli/tests/tensorboard_check.py <dir>`.
#[test]
fn tensorboard_check_fixture() {
    let scratch = tempfile::tempdir().expect("tempdir");
    let dir = match std::env::var_os("SAFESWIM_TB_OUT") {
        Some(out) => {
            let out = Path::new(&out).to_path_buf();
            fs::create_dir_all(&out).expect("mkdir SAFESWIM_TB_OUT");
            for old in list_event_files(&out).expect("list") {
                fs::remove_file(old).expect("remove old event file");
            }
            out
        }
        None => scratch.path().to_path_buf(),
    };

    const TAGS: [&str; 5] =
        ["Metrics/EpRet", "Metrics/EpCost", "Metrics/LagrangeMultiplier", "Loss/Actor", "Loss/Critic"];
    fn row(episode: i64, run: u32) -> [(&'static str, f32); 5] {
        let e = episode as f32;
        let mut values =
            [e * 1.5 + run as f32 * 1000.0, (e * 0.37).sin() * 25.0, (1.0 + e).ln(), -1.0 / (1.0 + e), e * e * 1.0e-3];
        // Edge values TensorBoard must keep: zero, negative zero, subnormal, huge, NaN, inf.
        match episode {
            3 => values[3] = 0.0,
            4 => values[3] = -0.0,
            5 => values[4] = 1.0e-40,
            6 => values[0] = f32::MAX,
            7 => values[3] = f32::NAN,
            8 => values[4] = f32::INFINITY,
            _ => {}
        }
        std::array::from_fn(|i| (TAGS[i], values[i]))
    }
    let wall = |episode: i64, run: u32| 1_700_000_000.0 + episode as f64 * 2.5 + run as f64 * 1.0e4;
    // expected[tag] = [(step, value bits, wall_time)] as TensorBoard should show them.
    let mut expected: BTreeMap<&str, Vec<(i64, u32, f64)>> = BTreeMap::new();

    // Run 0 logs episodes 0..20 (flushed each episode), checkpoints at 15, then crashes
    // half-way through writing episode 20.
    let mut w = EventWriter::create(&dir, "train").expect("create");
    for episode in 0..20 {
        w.add_scalars(episode, wall(episode, 0), &row(episode, 0)).expect("add");
        w.flush().expect("flush");
        if episode < 15 {
            for (tag, value) in row(episode, 0) {
                expected.entry(tag).or_default().push((episode, value.to_bits(), wall(episode, 0)));
            }
        }
    }
    let path = w.path().to_path_buf();
    drop(w);
    let mut torn = Vec::new();
    let torn_data = [0x09u8; 40];
    torn.extend_from_slice(&(torn_data.len() as u64).to_le_bytes());
    torn.extend_from_slice(&masked_crc32c(&torn[..8]).to_le_bytes());
    torn.extend_from_slice(&torn_data[..17]);
    fs::OpenOptions::new().append(true).open(&path).and_then(|mut f| f.write_all(&torn)).expect("simulate crash");

    // Run 1 resumes from the episode-15 checkpoint: its rows for 15..30 replace run 0's.
    let resume = list_event_files(&dir).expect("list").pop().expect("an event file");
    assert_eq!(resume, path);
    let mut w = EventWriter::open_append(&resume).expect("open_append");
    assert_eq!(w.dropped_tail_bytes(), torn.len() as u64);
    w.add_session_start(15, wall(15, 1)).expect("session start");
    for episode in 15..30 {
        w.add_scalars(episode, wall(episode, 1), &row(episode, 1)).expect("add");
        w.flush().expect("flush");
        for (tag, value) in row(episode, 1) {
            expected.entry(tag).or_default().push((episode, value.to_bits(), wall(episode, 1)));
        }
    }
    drop(w);

    let (events, tail) = decode_file(&path);
    assert_eq!(tail, Tail::Clean);
    assert_eq!(events.len(), 1 + 20 + 1 + 15);

    let json = serde_json::json!({
        "event_files": 1,
        "records": events.len(),
        "scalars": expected
            .iter()
            .map(|(tag, rows)| {
                let rows: Vec<_> = rows
                    .iter()
                    .map(|&(step, bits, wall_time)| serde_json::json!([step, bits, wall_time]))
                    .collect();
                (tag.to_string(), serde_json::Value::Array(rows))
            })
            .collect::<serde_json::Map<_, _>>(),
    });
    let text = serde_json::to_string_pretty(&json).expect("json");
    fs::write(dir.join("expected.json"), text).expect("write expected.json");
}
