//! The emulated servos against the XM430-W350 e-Manual, through the rig's own bus codec over the
//! emulator's pseudo-terminal: control-table defaults, refused writes and their result codes,
//! Bulk Read and Bulk Write, the baud rate, and the rig file's baud check.
//!
//! Every expected number below is the e-Manual's, not the emulator's:
//! - control table: <https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#control-table>
//! - baud rate values: <https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#baud-rate8>
//! - result codes: <https://emanual.robotis.com/docs/en/dxl/protocol2/#error> (0x04 Data Range,
//!   0x05 Data Length, 0x06 Data Limit, 0x07 Access)

mod support;

use safeswim_rig::devices::ServoBus;
use safeswim_rig::dxl::control_table::{self as ct, Register};
use safeswim_rig::dxl::{DxlError, DynamixelBus, JointMap};
use safeswim_rig::emulator::{Emulator, Faults};
use safeswim_rig::serial::SerialPort;
use safeswim_rig::RigConfig;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::Duration;
use support::{tank_plant, test_config};

const DATA_RANGE: u8 = 0x04;
const DATA_LENGTH: u8 = 0x05;
const DATA_LIMIT: u8 = 0x06;
const ACCESS: u8 = 0x07;

/// Emulators over a fresh plant for `cfg`, with their faults.
fn emulate(cfg: &RigConfig, seed: u64) -> (Emulator, Arc<Faults>) {
    let faults = Arc::new(Faults::default());
    let emu = Emulator::start(cfg, tank_plant(seed), faults.clone()).expect("emulators start");
    (emu, faults)
}

/// The rig's driver on the emulator's pty, its port set to `baud`. No retries: a test that
/// expects silence should not wait for it three times.
fn bus_at(emu: &Emulator, cfg: &RigConfig, baud: u32) -> DynamixelBus<SerialPort> {
    let port = SerialPort::open(emu.pty_path(), baud).expect("the pty opens");
    DynamixelBus::new(port, vec![cfg.bus.hip, cfg.bus.knee], Duration::from_millis(300), 0)
}

fn le(bytes: &[u8], signed: bool) -> i64 {
    let mut b = [0u8; 8];
    b[..bytes.len()].copy_from_slice(bytes);
    let v = u64::from_le_bytes(b);
    let shift = 64 - 8 * bytes.len() as u32;
    if signed {
        ((v << shift) as i64) >> shift
    } else {
        v as i64
    }
}

fn read(bus: &mut DynamixelBus<SerialPort>, id: u8, reg: Register) -> i64 {
    let b = bus.read_block(id, reg).unwrap_or_else(|e| panic!("reading {reg:?} of servo {id}: {e}"));
    le(&b, false)
}

fn write(bus: &mut DynamixelBus<SerialPort>, id: u8, reg: Register, v: i64) -> Result<(), DxlError> {
    bus.write(id, reg, &v.to_le_bytes()[..reg.width as usize])
}

fn refused_with(r: Result<(), DxlError>) -> u8 {
    match r {
        Err(DxlError::Result { code, .. }) => code,
        other => panic!("expected a result code, got {other:?}"),
    }
}

#[test]
fn every_register_holds_the_xm430_w350_default() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 11);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    // (register, e-Manual default). Baud Rate (8) is the bus's: 1 Mbps is value 3 in the Baud
    // Rate table (0 = 9 600, 1 = 57 600, 2 = 115 200, 3 = 1 M, ... 7 = 4.5 M).
    let expected: [(Register, i64); 34] = [
        (ct::MODEL_NUMBER, 1020),
        (ct::BAUD_RATE, 3),
        (ct::RETURN_DELAY_TIME, 250),
        (ct::DRIVE_MODE, 0),
        (ct::OPERATING_MODE, 3),
        (ct::SECONDARY_ID, 255),
        (ct::PROTOCOL_TYPE, 2),
        (ct::HOMING_OFFSET, 0),
        (ct::MOVING_THRESHOLD, 10),
        (ct::TEMPERATURE_LIMIT, 80),
        (ct::MAX_VOLTAGE_LIMIT, 160),
        (ct::MIN_VOLTAGE_LIMIT, 95),
        (ct::PWM_LIMIT, 885),
        (ct::CURRENT_LIMIT, 1193),
        (ct::VELOCITY_LIMIT, 200),
        (ct::MAX_POSITION_LIMIT, 4095),
        (ct::MIN_POSITION_LIMIT, 0),
        (ct::STARTUP_CONFIGURATION, 0),
        (ct::SHUTDOWN, 52),
        (ct::TORQUE_ENABLE, 0),
        (ct::LED, 0),
        (ct::STATUS_RETURN_LEVEL, 2),
        (ct::REGISTERED_INSTRUCTION, 0),
        (ct::HARDWARE_ERROR_STATUS, 0),
        (ct::VELOCITY_I_GAIN, 1920),
        (ct::VELOCITY_P_GAIN, 100),
        (ct::POSITION_D_GAIN, 0),
        (ct::POSITION_I_GAIN, 0),
        (ct::POSITION_P_GAIN, 800),
        (ct::FEEDFORWARD_2ND_GAIN, 0),
        (ct::FEEDFORWARD_1ST_GAIN, 0),
        (ct::BUS_WATCHDOG, 0),
        (ct::PROFILE_ACCELERATION, 0),
        (ct::PROFILE_VELOCITY, 0),
    ];
    for j in [cfg.bus.hip, cfg.bus.knee] {
        for (reg, want) in expected {
            assert_eq!(read(&mut bus, j.id, reg), want, "servo {} register {}", j.id, reg.address);
        }
        assert_eq!(read(&mut bus, j.id, ct::ID), j.id as i64);
        // Present Input Voltage, 0.1 V units: the rig's 12.0 V supply, inside the Min/Max
        // Voltage Limit 9.5..16.0 V. Present Temperature, °C: inside the operating range
        // (-5..+80 °C) and below the Temperature Limit (80).
        assert_eq!(read(&mut bus, j.id, ct::PRESENT_INPUT_VOLTAGE), 120);
        let t = read(&mut bus, j.id, ct::PRESENT_TEMPERATURE);
        assert!((0..80).contains(&t), "{t} °C");
        // Goal Position starts where the horn is: within a few pulses of Present Position.
        let goal = le(&bus.read_block(j.id, ct::GOAL_POSITION).unwrap(), true);
        let pos = le(&bus.read_block(j.id, ct::PRESENT_POSITION).unwrap(), true);
        assert!((goal - pos).abs() < 20, "goal {goal}, present {pos}");
    }
}

#[test]
fn reads_spanning_several_registers_keep_working() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 12);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    let id = cfg.bus.hip.id;
    // Present Current (126), Velocity (128) and Position (132) in one read of 10 bytes.
    let block = bus.read_block(id, ct::STATE_WITH_CURRENT).unwrap();
    assert_eq!(block.len(), 10);
    let pos = le(&bus.read_block(id, ct::PRESENT_POSITION).unwrap(), true);
    assert!((le(&block[6..10], true) - pos).abs() < 20);
    // The whole table, 0..=146, reserved bytes included: Model Number 1020 at 0, Operating Mode 3
    // at 11, Max Position Limit 4095 at 48, Present Input Voltage 120 at 144.
    let all = bus.read_block(id, Register { address: 0, width: 147 }).unwrap();
    assert_eq!(le(&all[0..2], false), 1020);
    assert_eq!(all[11], 3);
    assert_eq!(le(&all[48..52], false), 4095);
    assert_eq!(le(&all[144..146], false), 120);
    // The driver's own Sync Read of the state still works.
    bus.read_state(true).unwrap();
}

#[test]
fn a_write_to_present_position_is_an_access_error() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 13);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    let id = cfg.bus.hip.id;
    // Present Position (132) is read-only (access R).
    assert_eq!(refused_with(write(&mut bus, id, ct::PRESENT_POSITION, 0)), ACCESS);
    // So are Model Number (0) and Hardware Error Status (70); reserved bytes (14) are undefined.
    assert_eq!(refused_with(write(&mut bus, id, ct::MODEL_NUMBER, 1)), ACCESS);
    assert_eq!(refused_with(write(&mut bus, id, ct::HARDWARE_ERROR_STATUS, 0)), ACCESS);
    assert_eq!(refused_with(bus.write(id, Register { address: 14, width: 1 }, &[0])), ACCESS);
    assert_eq!(read(&mut bus, id, ct::MODEL_NUMBER), 1020);
}

#[test]
fn goal_position_5000_is_outside_the_position_limits() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 14);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    let id = cfg.bus.hip.id;
    let before = read(&mut bus, id, ct::GOAL_POSITION);
    // Position control mode: Goal Position must lie in Min Position Limit (0) ..= Max Position
    // Limit (4095); beyond a limit another register sets is a Data Limit Error.
    assert_eq!(refused_with(write(&mut bus, id, ct::GOAL_POSITION, 5000)), DATA_LIMIT);
    assert_eq!(refused_with(write(&mut bus, id, ct::GOAL_POSITION, -1)), DATA_LIMIT);
    assert_eq!(read(&mut bus, id, ct::GOAL_POSITION), before, "a refused write changes nothing");
    write(&mut bus, id, ct::GOAL_POSITION, 4095).unwrap();
    // A narrower Max Position Limit narrows the goals.
    write(&mut bus, id, ct::MAX_POSITION_LIMIT, 3000).unwrap();
    assert_eq!(read(&mut bus, id, ct::MAX_POSITION_LIMIT), 3000);
    assert_eq!(refused_with(write(&mut bus, id, ct::GOAL_POSITION, 3001)), DATA_LIMIT);
    write(&mut bus, id, ct::GOAL_POSITION, 2999).unwrap();
    // Max Position Limit's own range is 0..=4095: 5000 there is a Data Range Error.
    assert_eq!(refused_with(write(&mut bus, id, ct::MAX_POSITION_LIMIT, 5000)), DATA_RANGE);
    // Extended position control mode (4): Goal Position spans -1 048 575..=1 048 575.
    write(&mut bus, id, ct::OPERATING_MODE, 4).unwrap();
    write(&mut bus, id, ct::GOAL_POSITION, 5000).unwrap();
    assert_eq!(read(&mut bus, id, ct::GOAL_POSITION), 5000);
    assert_eq!(refused_with(write(&mut bus, id, ct::GOAL_POSITION, 1_048_576)), DATA_RANGE);
    // Goal Velocity within ±Velocity Limit (200): 201 is a Data Limit Error.
    assert_eq!(refused_with(write(&mut bus, id, ct::GOAL_VELOCITY, 201)), DATA_LIMIT);
    write(&mut bus, id, ct::GOAL_VELOCITY, -200).unwrap();
}

#[test]
fn operating_mode_is_locked_while_the_torque_is_on_and_stored_when_it_is_off() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 15);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    let id = cfg.bus.hip.id;
    write(&mut bus, id, ct::TORQUE_ENABLE, 1).unwrap();
    // "Data in the EEPROM Area can only be written when Torque Enable(64) is '0'": Access Error.
    assert_eq!(refused_with(write(&mut bus, id, ct::OPERATING_MODE, 1)), ACCESS);
    assert_eq!(refused_with(write(&mut bus, id, ct::MAX_POSITION_LIMIT, 3000)), ACCESS);
    assert_eq!(read(&mut bus, id, ct::OPERATING_MODE), 3);
    assert_eq!(read(&mut bus, id, ct::MAX_POSITION_LIMIT), 4095);
    // RAM stays writable with the torque on.
    write(&mut bus, id, ct::LED, 1).unwrap();
    write(&mut bus, id, ct::TORQUE_ENABLE, 0).unwrap();
    write(&mut bus, id, ct::OPERATING_MODE, 1).unwrap();
    assert_eq!(read(&mut bus, id, ct::OPERATING_MODE), 1);
    // Operating Mode takes 0, 1, 3, 4, 5 and 16 only.
    assert_eq!(refused_with(write(&mut bus, id, ct::OPERATING_MODE, 2)), DATA_RANGE);
    assert_eq!(read(&mut bus, id, ct::OPERATING_MODE), 1);
    write(&mut bus, id, ct::OPERATING_MODE, 3).unwrap();
    // Torque Enable is 0 or 1.
    assert_eq!(refused_with(write(&mut bus, id, ct::TORQUE_ENABLE, 2)), DATA_RANGE);
}

#[test]
fn a_write_shorter_or_longer_than_its_register_is_a_data_length_error() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 16);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    let id = cfg.bus.hip.id;
    let before = read(&mut bus, id, ct::GOAL_POSITION);
    // 2 bytes of the 4-byte Goal Position (the e-Manual's own example of a Data Length Error).
    assert_eq!(refused_with(bus.write(id, ct::GOAL_POSITION, &[0, 8])), DATA_LENGTH);
    // Starting inside the register.
    assert_eq!(refused_with(bus.write(id, Register { address: 118, width: 2 }, &[0, 0])), DATA_LENGTH);
    assert_eq!(read(&mut bus, id, ct::GOAL_POSITION), before);
    // Profile Acceleration, Profile Velocity and Goal Position (108..120) in one write: whole
    // registers, accepted.
    let mut data = 0u32.to_le_bytes().to_vec();
    data.extend_from_slice(&0u32.to_le_bytes());
    data.extend_from_slice(&2048i32.to_le_bytes());
    bus.write(id, ct::PROFILE_ACCELERATION, &data).unwrap();
    assert_eq!(read(&mut bus, id, ct::GOAL_POSITION), 2048);
}

#[test]
fn bulk_read_answers_each_servo_its_own_block_in_order() {
    let cfg = test_config();
    let (emu, faults) = emulate(&cfg, 17);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    let (a, b) = (cfg.bus.hip.id, cfg.bus.knee.id);
    // The e-Manual's Bulk Read example: Present Input Voltage (144, 2 bytes) from the first and
    // Present Temperature (146, 1 byte) from the second; then Model Number (0) and Operating
    // Mode (11) in the other order.
    let got = bus.bulk_read(&[(a, ct::PRESENT_INPUT_VOLTAGE), (b, ct::PRESENT_TEMPERATURE)]).unwrap();
    assert_eq!(got.len(), 2);
    assert_eq!(le(&got[0], false), 120);
    assert_eq!(got[1].len(), 1);
    let got = bus.bulk_read(&[(b, ct::MODEL_NUMBER), (a, ct::OPERATING_MODE)]).unwrap();
    assert_eq!((le(&got[0], false), le(&got[1], false)), (1020, 3));
    // A silent servo silences the ones after it: no stale answer from the second arrives.
    faults.dxl_silent_id.store(a, Ordering::SeqCst);
    let err = bus.bulk_read(&[(a, ct::MODEL_NUMBER), (b, ct::MODEL_NUMBER)]).unwrap_err();
    assert!(matches!(err, DxlError::Timeout { id, .. } if id == a), "{err}");
    assert_eq!(bus.stats().stale, 0);
    // Listed after the answering one, the silent servo only loses its own answer.
    let err = bus.bulk_read(&[(b, ct::MODEL_NUMBER), (a, ct::MODEL_NUMBER)]).unwrap_err();
    assert!(matches!(err, DxlError::Timeout { id, .. } if id == a), "{err}");
}

#[test]
fn bulk_write_sets_each_servo_its_own_register() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 18);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    let (a, b) = (cfg.bus.hip.id, cfg.bus.knee.id);
    // As the e-Manual's Bulk Write example: Max Voltage Limit (32, 2 bytes) to the first,
    // Temperature Limit (31, 1 byte) to the second, here 15.0 V and 70 °C.
    bus.bulk_write(&[(a, 32, &150u16.to_le_bytes()), (b, 31, &[70])]).unwrap();
    assert_eq!(read(&mut bus, a, ct::MAX_VOLTAGE_LIMIT), 150);
    assert_eq!(read(&mut bus, b, ct::TEMPERATURE_LIMIT), 70);
    // Each servo got only its own: the defaults 80 °C and 16.0 V elsewhere.
    assert_eq!(read(&mut bus, a, ct::TEMPERATURE_LIMIT), 80);
    assert_eq!(read(&mut bus, b, ct::MAX_VOLTAGE_LIMIT), 160);
    // A goal outside the limits is refused silently, the other servo's goal taken.
    bus.bulk_write(&[(a, 116, &2100i32.to_le_bytes()), (b, 116, &5000i32.to_le_bytes())]).unwrap();
    assert_eq!(read(&mut bus, a, ct::GOAL_POSITION), 2100);
    assert_ne!(read(&mut bus, b, ct::GOAL_POSITION), 5000);
}

#[test]
fn a_client_at_another_baud_rate_hears_nothing() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 19);
    let id = cfg.bus.hip.id;
    // The bus runs at 1 Mbps; 57 600 (the X series' factory default) is another rate.
    let mut wrong = bus_at(&emu, &cfg, 57_600);
    assert!(matches!(wrong.ping(id), Err(DxlError::Timeout { .. })));
    drop(wrong);
    let mut right = bus_at(&emu, &cfg, 1_000_000);
    assert_eq!(right.ping(id).unwrap().model, 1020);
    drop(right);
    // A bus configured at 57 600 reads Baud Rate 1 and is deaf at 1 Mbps.
    let mut slow = test_config();
    slow.bus.baud = 57_600;
    let (emu, _) = emulate(&slow, 20);
    let mut fast = bus_at(&emu, &slow, 1_000_000);
    assert!(matches!(fast.ping(id), Err(DxlError::Timeout { .. })));
    drop(fast);
    let mut bus = bus_at(&emu, &slow, 57_600);
    assert_eq!(read(&mut bus, id, ct::BAUD_RATE), 1);
}

#[test]
fn a_new_baud_rate_or_id_takes_effect() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 21);
    let (a, b) = (cfg.bus.hip.id, cfg.bus.knee.id);
    let mut bus = bus_at(&emu, &cfg, 1_000_000);
    // ID 9 for the second servo: the write's status still comes from its old ID.
    write(&mut bus, b, ct::ID, 9).unwrap();
    assert_eq!(bus.ping(9).unwrap().model, 1020);
    assert!(matches!(bus.ping(b), Err(DxlError::Timeout { .. })));
    // Baud Rate 1 (57 600 bps) for it: deaf at 1 Mbps from then on, the first servo not.
    write(&mut bus, 9, ct::BAUD_RATE, 1).unwrap();
    assert!(matches!(bus.ping(9), Err(DxlError::Timeout { .. })));
    assert_eq!(bus.ping(a).unwrap().model, 1020);
    drop(bus);
    let mut slow = DynamixelBus::new(
        SerialPort::open(emu.pty_path(), 57_600).unwrap(),
        Vec::<JointMap>::new(),
        Duration::from_millis(300),
        0,
    );
    assert_eq!(slow.ping(9).unwrap().model, 1020);
    assert!(matches!(slow.ping(a), Err(DxlError::Timeout { .. })));
}

#[test]
fn status_return_level_1_leaves_writes_unanswered() {
    let cfg = test_config();
    let (emu, _) = emulate(&cfg, 22);
    let mut bus = bus_at(&emu, &cfg, cfg.bus.baud);
    let id = cfg.bus.hip.id;
    // Level 1 answers Ping and Read only: the write that sets it gets no status packet.
    assert!(matches!(write(&mut bus, id, ct::STATUS_RETURN_LEVEL, 1), Err(DxlError::Timeout { .. })));
    assert_eq!(read(&mut bus, id, ct::STATUS_RETURN_LEVEL), 1);
    assert_eq!(bus.ping(id).unwrap().model, 1020);
    assert!(matches!(write(&mut bus, id, ct::LED, 1), Err(DxlError::Timeout { .. })));
    assert_eq!(read(&mut bus, id, ct::LED), 1);
}

#[test]
fn a_baud_rate_outside_the_x_series_table_is_a_config_error() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/emulator.toml")).unwrap();
    assert!(text.contains("baud = 1000000"));
    let e =
        RigConfig::from_toml_str(&text.replace("baud = 1000000", "baud = 12345"), "bad baud").unwrap_err().to_string();
    assert!(!e.contains('\n'), "{e}");
    assert!(e.contains("bus.baud") && e.contains("12345"), "{e}");
    for allowed in ["9600", "57600", "115200", "1000000", "2000000", "3000000", "4000000", "4500000"] {
        assert!(e.contains(allowed), "{e}");
        let ok = RigConfig::from_toml_str(&text.replace("baud = 1000000", &format!("baud = {allowed}")), "baud");
        assert!(ok.is_ok(), "{allowed}: {:?}", ok.err());
    }
    // 38 400 is a common UART rate but not one the X series' Baud Rate (8) can select.
    assert!(RigConfig::from_toml_str(&text.replace("baud = 1000000", "baud = 38400"), "baud").is_err());
}
