//! The serial port a servo bus talks through, on the `serial2` crate: raw 8N1, no flow control,
//! reads bounded by a timeout. `serial2` sets arbitrary baud rates where the platform allows
//! (termios2 on Linux, `IOSSIOSPEED` on macOS, COM ports on Windows), so the Dynamixel rates
//! above 230 400 baud work everywhere; it opens USB–RS485 adapters (U2D2, FTDI) and the bus
//! emulator's pseudo-terminal alike.

use std::io;
use std::path::Path;
use std::time::Duration;

/// The byte pipe a servo bus talks through.
pub trait SerialLink: Send {
    /// Writes every byte.
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// Reads what is available into `buf`, waiting at most `timeout` for the first byte; returns
    /// 0 on timeout.
    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;
    /// Drops any bytes received but not yet read (stale answers before a new transaction).
    fn discard_input(&mut self) -> io::Result<()>;
}

/// A serial port.
#[derive(Debug)]
pub struct SerialPort {
    port: serial2::SerialPort,
    timeout: Duration,
}

impl SerialPort {
    /// Opens `path` (e.g. `/dev/ttyUSB0`, `COM3`) in raw 8N1 mode at `baud`.
    pub fn open(path: &Path, baud: u32) -> io::Result<SerialPort> {
        let port = serial2::SerialPort::open(path, |mut s: serial2::Settings| {
            s.set_raw();
            s.set_baud_rate(baud)?;
            s.set_char_size(serial2::CharSize::Bits8);
            s.set_stop_bits(serial2::StopBits::One);
            s.set_parity(serial2::Parity::None);
            s.set_flow_control(serial2::FlowControl::None);
            Ok(s)
        })?;
        // A Dynamixel transaction answers within milliseconds; the write bound only matters for
        // an adapter that stopped draining.
        let mut port = SerialPort { port, timeout: Duration::ZERO };
        port.port.set_write_timeout(Duration::from_secs(2))?;
        Ok(port)
    }
}

impl SerialLink for SerialPort {
    fn write_all(&mut self, bytes: &[u8]) -> io::Result<()> {
        self.port.write_all(bytes)
    }

    fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if timeout != self.timeout {
            self.port.set_read_timeout(timeout)?;
            self.timeout = timeout;
        }
        match self.port.read(buf) {
            Ok(n) => Ok(n),
            Err(e) if matches!(e.kind(), io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock) => Ok(0),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(e),
        }
    }

    fn discard_input(&mut self) -> io::Result<()> {
        self.port.discard_input_buffer()
    }
}
