//! The X-series control table as the XM430-W350 e-Manual gives it
//! (<https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/>, "Control Table of EEPROM Area" and
//! "Control Table of RAM Area", firmware v45 and later): every register's address, width,
//! access, default and range, with the widths and units this crate uses. The XL430/XC430 share
//! the addresses; their defaults and ranges differ where noted.
//!
//! [`XM430_W350`] is the whole table from Model Number (0) to Present Temperature (146); the
//! emulated servo serves it and checks writes against it, and the constants below name the
//! registers the rig's driver and tests use.

/// One register: address and width in bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Register {
    /// Address in the control table.
    pub address: u16,
    /// Width in bytes (little-endian on the wire).
    pub width: u16,
}

impl Register {
    const fn new(address: u16, width: u16) -> Self {
        Register { address, width }
    }

    /// The address just past the register.
    pub fn end(&self) -> u16 {
        self.address + self.width
    }
}

/// Model number (EEPROM, read-only): e.g. 1020 for XM430-W350, 1060 for XL430-W250.
pub const MODEL_NUMBER: Register = Register::new(0, 2);
/// Model information (EEPROM, read-only).
pub const MODEL_INFORMATION: Register = Register::new(2, 4);
/// Firmware version (EEPROM, read-only).
pub const FIRMWARE_VERSION: Register = Register::new(6, 1);
/// ID (EEPROM), 0..=252.
pub const ID: Register = Register::new(7, 1);
/// Baud rate (EEPROM): an index into [`BAUD_RATES`].
pub const BAUD_RATE: Register = Register::new(8, 1);
/// Return delay time (EEPROM), 2 µs units.
pub const RETURN_DELAY_TIME: Register = Register::new(9, 1);
/// Drive mode (EEPROM): bit 0 reverse, bit 2 time-based profile, bit 3 torque on by goal update.
pub const DRIVE_MODE: Register = Register::new(10, 1);
/// Operating mode (EEPROM): 0 current, 1 velocity, 3 position, 4 extended position, 5
/// current-based position, 16 PWM.
pub const OPERATING_MODE: Register = Register::new(11, 1);
/// Secondary (shadow) ID (EEPROM); 253..=255 switch it off.
pub const SECONDARY_ID: Register = Register::new(12, 1);
/// Protocol type (EEPROM): 1 or 2.
pub const PROTOCOL_TYPE: Register = Register::new(13, 1);
/// Homing offset (EEPROM), signed, pulses added to the present position.
pub const HOMING_OFFSET: Register = Register::new(20, 4);
/// Moving threshold (EEPROM), 0.229 rpm: above it Moving (122) reads 1.
pub const MOVING_THRESHOLD: Register = Register::new(24, 4);
/// Temperature limit (EEPROM), °C.
pub const TEMPERATURE_LIMIT: Register = Register::new(31, 1);
/// Max voltage limit (EEPROM), 0.1 V.
pub const MAX_VOLTAGE_LIMIT: Register = Register::new(32, 2);
/// Min voltage limit (EEPROM), 0.1 V.
pub const MIN_VOLTAGE_LIMIT: Register = Register::new(34, 2);
/// PWM limit (EEPROM), 0.113 %: bounds Goal PWM (100).
pub const PWM_LIMIT: Register = Register::new(36, 2);
/// Current limit (EEPROM), 2.69 mA: bounds Goal Current (102).
pub const CURRENT_LIMIT: Register = Register::new(38, 2);
/// Velocity limit (EEPROM), 0.229 rpm: bounds Goal Velocity (104).
pub const VELOCITY_LIMIT: Register = Register::new(44, 4);
/// Max position limit (EEPROM), pulses: bounds Goal Position (116) in position control mode.
pub const MAX_POSITION_LIMIT: Register = Register::new(48, 4);
/// Min position limit (EEPROM), pulses.
pub const MIN_POSITION_LIMIT: Register = Register::new(52, 4);
/// Startup configuration (EEPROM, firmware v45+): bit 0 torque on at startup, bit 1 RAM restore.
pub const STARTUP_CONFIGURATION: Register = Register::new(60, 1);
/// Shutdown (EEPROM): which hardware errors turn the torque off.
pub const SHUTDOWN: Register = Register::new(63, 1);
/// Torque enable (RAM): 1 powers the motor, 0 lets it go limp. EEPROM writes need it off.
pub const TORQUE_ENABLE: Register = Register::new(64, 1);
/// LED (RAM).
pub const LED: Register = Register::new(65, 1);
/// Status return level (RAM): 0 answers Ping only, 1 Ping and reads, 2 everything.
pub const STATUS_RETURN_LEVEL: Register = Register::new(68, 1);
/// Registered instruction (RAM, read-only).
pub const REGISTERED_INSTRUCTION: Register = Register::new(69, 1);
/// Hardware error status (RAM, read-only): the bits behind a status packet's alert flag.
pub const HARDWARE_ERROR_STATUS: Register = Register::new(70, 1);
/// Velocity I gain (RAM).
pub const VELOCITY_I_GAIN: Register = Register::new(76, 2);
/// Velocity P gain (RAM).
pub const VELOCITY_P_GAIN: Register = Register::new(78, 2);
/// Position D gain (RAM).
pub const POSITION_D_GAIN: Register = Register::new(80, 2);
/// Position I gain (RAM).
pub const POSITION_I_GAIN: Register = Register::new(82, 2);
/// Position P gain (RAM).
pub const POSITION_P_GAIN: Register = Register::new(84, 2);
/// Feedforward 2nd gain (RAM).
pub const FEEDFORWARD_2ND_GAIN: Register = Register::new(88, 2);
/// Feedforward 1st gain (RAM).
pub const FEEDFORWARD_1ST_GAIN: Register = Register::new(90, 2);
/// Bus watchdog (RAM), in 20 ms units; 0 disables it. When it expires the servo stops and the
/// register reads −1 (0xFF) until it is written 0.
pub const BUS_WATCHDOG: Register = Register::new(98, 1);
/// Goal PWM (RAM), signed, within ±PWM Limit (36).
pub const GOAL_PWM: Register = Register::new(100, 2);
/// Goal current (RAM), signed, within ±Current Limit (38).
pub const GOAL_CURRENT: Register = Register::new(102, 2);
/// Goal velocity (RAM), signed, within ±Velocity Limit (44).
pub const GOAL_VELOCITY: Register = Register::new(104, 4);
/// Profile acceleration (RAM).
pub const PROFILE_ACCELERATION: Register = Register::new(108, 4);
/// Profile velocity (RAM).
pub const PROFILE_VELOCITY: Register = Register::new(112, 4);
/// Goal position (RAM), signed 4 bytes, 4096 ticks per revolution; within the position limits
/// (48, 52) in position control mode.
pub const GOAL_POSITION: Register = Register::new(116, 4);
/// Realtime tick (RAM, read-only), ms, wraps at 32 767.
pub const REALTIME_TICK: Register = Register::new(120, 2);
/// Moving (RAM, read-only).
pub const MOVING: Register = Register::new(122, 1);
/// Moving status (RAM, read-only): bit 0 in position, bit 1 profile ongoing, bit 3 following
/// error, bits 4–5 profile type.
pub const MOVING_STATUS: Register = Register::new(123, 1);
/// Present PWM (RAM, read-only), signed, 0.113 % per unit.
pub const PRESENT_PWM: Register = Register::new(124, 2);
/// Present current (RAM, read-only), signed 2 bytes, 2.69 mA per unit on the XM430/XM540/XH
/// series. The XL430 has Present Load (0.1 % of stall) at this address instead.
pub const PRESENT_CURRENT: Register = Register::new(126, 2);
/// Present velocity (RAM, read-only), signed 4 bytes, 0.229 rpm per unit.
pub const PRESENT_VELOCITY: Register = Register::new(128, 4);
/// Present position (RAM, read-only), signed 4 bytes, 4096 ticks per revolution.
pub const PRESENT_POSITION: Register = Register::new(132, 4);
/// Velocity trajectory (RAM, read-only), the profile's velocity.
pub const VELOCITY_TRAJECTORY: Register = Register::new(136, 4);
/// Position trajectory (RAM, read-only), the profile's position.
pub const POSITION_TRAJECTORY: Register = Register::new(140, 4);
/// Present input voltage (RAM, read-only), 0.1 V.
pub const PRESENT_INPUT_VOLTAGE: Register = Register::new(144, 2);
/// Present temperature (RAM, read-only), °C.
pub const PRESENT_TEMPERATURE: Register = Register::new(146, 1);

/// Addresses below this are the EEPROM area, locked while Torque Enable (64) is 1.
pub const EEPROM_END: u16 = 64;
/// One past the last address of [`XM430_W350`] (Present Temperature, 146).
pub const TABLE_END: u16 = 147;

/// The Baud Rate (8) register's values, in order: value `k` sets `BAUD_RATES[k]` bps
/// (X-series e-Manual, "Baud Rate(8)": 0 = 9 600 … 3 = 1 M … 7 = 4.5 M).
pub const BAUD_RATES: [u32; 8] = [9_600, 57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000];

/// The Baud Rate (8) value that selects `bps`, if the X series has it.
pub fn baud_register_value(bps: u32) -> Option<u8> {
    BAUD_RATES.iter().position(|&b| b == bps).map(|k| k as u8)
}

/// Who may write a register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Read-only: a write is an Access Error.
    Read,
    /// Readable and writable (EEPROM entries only with the torque off).
    ReadWrite,
}

/// What a written value must satisfy; a fixed range is a Data Range Error when broken, a
/// bound set by another register a Data Limit Error (Protocol 2.0 e-Manual, "Status Packet").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Range {
    /// No documented constraint (read-only registers, bit fields of any value).
    Any,
    /// `min..=max`.
    Span(i64, i64),
    /// One of these values.
    OneOf(&'static [i64]),
    /// Only these bits may be set.
    Bits(u8),
    /// Within ±(the value of that register).
    PlusMinus(Register),
    /// Goal Position: Min..=Max Position Limit (52, 48) in position control mode, ±1 048 575 in
    /// the extended and current-based position modes.
    GoalPosition,
}

/// One entry of the control table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// Name as the e-Manual gives it.
    pub name: &'static str,
    /// Address and width.
    pub register: Register,
    /// Who may write it.
    pub access: Access,
    /// Whether the value is signed (two's complement, little-endian).
    pub signed: bool,
    /// Factory default; `None` where the e-Manual gives "-" (a live value or one set at startup).
    pub default: Option<i64>,
    /// What a write must satisfy.
    pub range: Range,
}

const fn rw(name: &'static str, register: Register, default: i64, range: Range) -> Entry {
    Entry { name, register, access: Access::ReadWrite, signed: false, default: Some(default), range }
}

const fn ro(name: &'static str, register: Register, default: Option<i64>, signed: bool) -> Entry {
    Entry { name, register, access: Access::Read, signed, default, range: Range::Any }
}

const fn goal(name: &'static str, register: Register, range: Range) -> Entry {
    Entry { name, register, access: Access::ReadWrite, signed: true, default: None, range }
}

/// Gains: 0..=16 383.
const GAIN: Range = Range::Span(0, 16_383);

/// The XM430-W350 control table from address 0 to 146, in address order (e-Manual,
/// <https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#control-table>). Addresses not listed
/// (14–19, 28–30, 56–59, 61–62, 66–67, 71–75, 86–87, 92–97, 99) are reserved.
pub const XM430_W350: &[Entry] = &[
    ro("Model Number", MODEL_NUMBER, Some(1020), false),
    ro("Model Information", MODEL_INFORMATION, None, false),
    ro("Firmware Version", FIRMWARE_VERSION, None, false),
    rw("ID", ID, 1, Range::Span(0, 252)),
    rw("Baud Rate", BAUD_RATE, 1, Range::Span(0, 7)),
    rw("Return Delay Time", RETURN_DELAY_TIME, 250, Range::Span(0, 254)),
    rw("Drive Mode", DRIVE_MODE, 0, Range::Bits(0x0D)),
    rw("Operating Mode", OPERATING_MODE, 3, Range::OneOf(&[0, 1, 3, 4, 5, 16])),
    rw("Secondary(Shadow) ID", SECONDARY_ID, 255, Range::Span(0, 255)),
    rw("Protocol Type", PROTOCOL_TYPE, 2, Range::Span(1, 2)),
    Entry {
        name: "Homing Offset",
        register: HOMING_OFFSET,
        access: Access::ReadWrite,
        signed: true,
        default: Some(0),
        range: Range::Span(-1_044_479, 1_044_479),
    },
    rw("Moving Threshold", MOVING_THRESHOLD, 10, Range::Span(0, 1023)),
    rw("Temperature Limit", TEMPERATURE_LIMIT, 80, Range::Span(0, 100)),
    rw("Max Voltage Limit", MAX_VOLTAGE_LIMIT, 160, Range::Span(95, 160)),
    rw("Min Voltage Limit", MIN_VOLTAGE_LIMIT, 95, Range::Span(95, 160)),
    rw("PWM Limit", PWM_LIMIT, 885, Range::Span(0, 885)),
    rw("Current Limit", CURRENT_LIMIT, 1193, Range::Span(0, 1193)),
    rw("Velocity Limit", VELOCITY_LIMIT, 200, Range::Span(0, 1023)),
    rw("Max Position Limit", MAX_POSITION_LIMIT, 4095, Range::Span(0, 4095)),
    rw("Min Position Limit", MIN_POSITION_LIMIT, 0, Range::Span(0, 4095)),
    rw("Startup Configuration", STARTUP_CONFIGURATION, 0, Range::Bits(0x03)),
    // Bits 0 (input voltage), 2 (overheating), 3 (encoder), 4 (electrical shock), 5 (overload).
    rw("Shutdown", SHUTDOWN, 52, Range::Bits(0x3D)),
    rw("Torque Enable", TORQUE_ENABLE, 0, Range::Span(0, 1)),
    rw("LED", LED, 0, Range::Span(0, 1)),
    rw("Status Return Level", STATUS_RETURN_LEVEL, 2, Range::Span(0, 2)),
    ro("Registered Instruction", REGISTERED_INSTRUCTION, Some(0), false),
    ro("Hardware Error Status", HARDWARE_ERROR_STATUS, Some(0), false),
    rw("Velocity I Gain", VELOCITY_I_GAIN, 1920, GAIN),
    rw("Velocity P Gain", VELOCITY_P_GAIN, 100, GAIN),
    rw("Position D Gain", POSITION_D_GAIN, 0, GAIN),
    rw("Position I Gain", POSITION_I_GAIN, 0, GAIN),
    rw("Position P Gain", POSITION_P_GAIN, 800, GAIN),
    rw("Feedforward 2nd Gain", FEEDFORWARD_2ND_GAIN, 0, GAIN),
    rw("Feedforward 1st Gain", FEEDFORWARD_1ST_GAIN, 0, GAIN),
    // 0 off (and clears a tripped watchdog), 1..=127 on; −1 is only ever read.
    rw("Bus Watchdog", BUS_WATCHDOG, 0, Range::Span(0, 127)),
    goal("Goal PWM", GOAL_PWM, Range::PlusMinus(PWM_LIMIT)),
    goal("Goal Current", GOAL_CURRENT, Range::PlusMinus(CURRENT_LIMIT)),
    goal("Goal Velocity", GOAL_VELOCITY, Range::PlusMinus(VELOCITY_LIMIT)),
    // Time-based profiles (Drive Mode bit 2) allow 0..=32 737 here; the wider bound is checked.
    rw("Profile Acceleration", PROFILE_ACCELERATION, 0, Range::Span(0, 32_767)),
    rw("Profile Velocity", PROFILE_VELOCITY, 0, Range::Span(0, 32_767)),
    goal("Goal Position", GOAL_POSITION, Range::GoalPosition),
    ro("Realtime Tick", REALTIME_TICK, None, false),
    ro("Moving", MOVING, Some(0), false),
    ro("Moving Status", MOVING_STATUS, Some(0), false),
    ro("Present PWM", PRESENT_PWM, None, true),
    ro("Present Current", PRESENT_CURRENT, None, true),
    ro("Present Velocity", PRESENT_VELOCITY, None, true),
    ro("Present Position", PRESENT_POSITION, None, true),
    ro("Velocity Trajectory", VELOCITY_TRAJECTORY, None, true),
    ro("Position Trajectory", POSITION_TRAJECTORY, None, true),
    ro("Present Input Voltage", PRESENT_INPUT_VOLTAGE, None, false),
    ro("Present Temperature", PRESENT_TEMPERATURE, None, false),
];

/// The entry at exactly `address`, if a register starts there.
pub fn entry_at(address: u16) -> Option<&'static Entry> {
    XM430_W350.iter().find(|e| e.register.address == address)
}

/// The entry whose bytes include `address`, if any (none for a reserved address).
pub fn entry_containing(address: u16) -> Option<&'static Entry> {
    XM430_W350.iter().find(|e| (e.register.address..e.register.end()).contains(&address))
}

/// Goal Position's bound in the extended and current-based position modes (±256 rev).
pub const EXTENDED_POSITION_SPAN: i64 = 1_048_575;
/// Operating Mode (11): position control.
pub const MODE_POSITION: u8 = 3;
/// Operating Mode (11): extended position control (multi-turn).
pub const MODE_EXTENDED_POSITION: u8 = 4;
/// Operating Mode (11): current-based position control.
pub const MODE_CURRENT_POSITION: u8 = 5;

/// Ticks per revolution of the position registers.
pub const TICKS_PER_REV: f64 = 4096.0;
/// rad per position tick.
pub const RAD_PER_TICK: f64 = std::f64::consts::TAU / TICKS_PER_REV;
/// rpm per velocity unit.
pub const RPM_PER_VELOCITY_UNIT: f64 = 0.229;
/// rad/s per velocity unit (0.229 rpm).
pub const RAD_S_PER_VELOCITY_UNIT: f64 = RPM_PER_VELOCITY_UNIT * std::f64::consts::TAU / 60.0;
/// A per Present Current unit (XM430 e-Manual: 2.69 mA).
pub const AMPERE_PER_CURRENT_UNIT: f64 = 0.00269;
/// PWM units at 100 % duty (PWM Limit's maximum; 0.113 % per unit).
pub const PWM_FULL_SCALE: f64 = 885.0;
/// Seconds per bus-watchdog unit.
pub const WATCHDOG_UNIT_S: f64 = 0.020;

/// Present velocity (128) and present position (132) are adjacent: one Sync Read of 8 bytes
/// from 128 returns both.
pub const STATE_BLOCK: Register = Register { address: 128, width: 8 };

/// Present current (126), velocity (128) and position (132) are adjacent: one Sync Read of 10
/// bytes from 126 returns all three.
pub const STATE_WITH_CURRENT: Register = Register { address: 126, width: 10 };

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_in_address_order_without_overlaps_and_ends_at_146() {
        for w in XM430_W350.windows(2) {
            assert!(w[0].register.end() <= w[1].register.address, "{} overlaps {}", w[0].name, w[1].name);
        }
        assert_eq!(XM430_W350.last().unwrap().register.end(), TABLE_END);
        assert!(XM430_W350.iter().all(|e| e.register.width == 1 || e.register.width == 2 || e.register.width == 4));
    }

    #[test]
    fn every_writable_default_lies_in_its_own_range() {
        for e in XM430_W350.iter().filter(|e| e.access == Access::ReadWrite) {
            let Some(d) = e.default else { continue };
            let ok = match e.range {
                Range::Any | Range::PlusMinus(_) | Range::GoalPosition => true,
                Range::Span(lo, hi) => (lo..=hi).contains(&d),
                Range::OneOf(v) => v.contains(&d),
                Range::Bits(mask) => d & !(mask as i64) == 0,
            };
            assert!(ok, "{} default {d}", e.name);
        }
    }

    #[test]
    fn baud_values_follow_the_x_series_table() {
        // e-Manual, Baud Rate(8): 0 = 9 600, 1 = 57 600, 3 = 1 M, 7 = 4.5 M.
        assert_eq!(baud_register_value(9_600), Some(0));
        assert_eq!(baud_register_value(57_600), Some(1));
        assert_eq!(baud_register_value(1_000_000), Some(3));
        assert_eq!(baud_register_value(4_500_000), Some(7));
        assert_eq!(baud_register_value(38_400), None);
    }
}
