"""The emulated servos of ``safeswim rig emulate`` through ROBOTIS's own DYNAMIXEL SDK
(``pip install dynamixel-sdk``), as a lab's driver code would talk to a real XM430-W350.

The emulator is the ``safeswim`` binary at ``$SAFESWIM_BIN`` (CI sets it to the one its test
step built); without it these tests are skipped. Every expected number is the XM430-W350
e-Manual's (https://emanual.robotis.com/docs/en/dxl/x/xm430-w350/#control-table), and the error
codes are the Protocol 2.0 status packet's (https://emanual.robotis.com/docs/en/dxl/protocol2/).
"""

from __future__ import annotations

import os
import pathlib
import select
import subprocess
import time

import pytest

sdk = pytest.importorskip("dynamixel_sdk", reason="needs ROBOTIS's SDK: pip install dynamixel-sdk")

REPO = pathlib.Path(__file__).resolve().parents[3]
EXAMPLE = REPO / "crates" / "rig" / "examples" / "emulator.toml"
BUS_BAUD = 1_000_000  # the example rig file's bus.baud
IDS = (1, 2)  # its hip and knee

# Protocol 2.0 status packet, error field.
DATA_RANGE, DATA_LIMIT, ACCESS = 0x04, 0x06, 0x07


@pytest.fixture(scope="module")
def pty(tmp_path_factory):
    """Starts ``safeswim rig emulate`` on the example rig file; yields its pty path."""
    binary = os.environ.get("SAFESWIM_BIN")
    if not binary:
        pytest.skip("no safeswim binary: set SAFESWIM_BIN to a build of the safeswim CLI")
    if not pathlib.Path(binary).is_file():
        pytest.fail(f"SAFESWIM_BIN={binary} is not a file")
    tmp = tmp_path_factory.mktemp("emulator")
    config = tmp / "emulator.toml"
    # A free port for the emulated sensor: another emulator may hold the Net F/T's 49152.
    config.write_text(EXAMPLE.read_text().replace('"127.0.0.1:49152"', '"127.0.0.1:0"'))
    log = open(tmp / "stderr.log", "w+")
    proc = subprocess.Popen(
        [binary, "rig", "emulate", "--config", str(config), "--seconds", "300"],
        stdout=subprocess.PIPE,
        stderr=log,
    )
    try:
        # Raw reads of the pipe: a buffered readline may take several lines at once, which
        # select then no longer sees.
        fd, text, deadline = proc.stdout.fileno(), b"", time.monotonic() + 60
        while b"serving" not in text:
            ready, _, _ = select.select([fd], [], [], max(0.0, deadline - time.monotonic()))
            chunk = os.read(fd, 4096) if ready else b""
            if not chunk:
                log.seek(0)
                pytest.fail(f"the emulator did not start: {text.decode(errors='replace')}{log.read()}")
            text += chunk
        # "servo bus (Dynamixel 2.0, IDs 1 and 2): /dev/pts/3"
        lines = text.decode().splitlines()
        path = next(line for line in lines if line.startswith("servo bus")).rsplit(": ", 1)[1].strip()
        yield path
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


@pytest.fixture
def port(pty):
    """A PortHandler on the emulator's pty at the bus's baud rate, with a Protocol 2.0 handler."""
    p = sdk.PortHandler(pty)
    assert p.openPort()
    assert p.setBaudRate(BUS_BAUD)
    yield p, sdk.PacketHandler(2.0)
    p.closePort()


def ok(packet, comm, error):
    assert comm == sdk.COMM_SUCCESS, packet.getTxRxResult(comm)
    assert error == 0, packet.getRxPacketError(error)


def test_ping_answers_with_the_xm430_w350_model_number(port):
    p, ph = port
    for dxl_id in IDS:
        model, comm, error = ph.ping(p, dxl_id)
        ok(ph, comm, error)
        assert model == 1020  # Model Number (0)


def test_registers_read_as_the_e_manual_gives_them(port):
    p, ph = port
    for dxl_id in IDS:
        value, comm, error = ph.read1ByteTxRx(p, dxl_id, 11)
        ok(ph, comm, error)
        assert value == 3  # Operating Mode (11): position control
        value, comm, error = ph.read1ByteTxRx(p, dxl_id, 8)
        ok(ph, comm, error)
        assert value == 3  # Baud Rate (8): 3 is 1 Mbps, the bus's rate
        value, comm, error = ph.read4ByteTxRx(p, dxl_id, 48)
        ok(ph, comm, error)
        assert value == 4095  # Max Position Limit (48)
        value, comm, error = ph.read2ByteTxRx(p, dxl_id, 144)
        ok(ph, comm, error)
        assert value == 120  # Present Input Voltage (144), 0.1 V: the rig's 12.0 V supply
        value, comm, error = ph.read1ByteTxRx(p, dxl_id, 146)
        ok(ph, comm, error)
        assert 0 <= value < 80  # Present Temperature (146), °C, below Temperature Limit (80)


def test_a_write_to_present_position_is_an_access_error(port):
    p, ph = port
    comm, error = ph.write4ByteTxRx(p, 1, 132, 0)  # Present Position (132) is read-only
    assert comm == sdk.COMM_SUCCESS, ph.getTxRxResult(comm)
    assert error & 0x7F == ACCESS, ph.getRxPacketError(error)


def test_goal_position_5000_is_refused(port):
    p, ph = port
    before, comm, error = ph.read4ByteTxRx(p, 1, 116)
    ok(ph, comm, error)
    # Goal Position (116) in position control mode: Min (0) ..= Max Position Limit (4095).
    comm, error = ph.write4ByteTxRx(p, 1, 116, 5000)
    assert comm == sdk.COMM_SUCCESS, ph.getTxRxResult(comm)
    assert error & 0x7F == DATA_LIMIT, ph.getRxPacketError(error)
    after, comm, error = ph.read4ByteTxRx(p, 1, 116)
    ok(ph, comm, error)
    assert after == before


def test_group_bulk_write_and_bulk_read(port):
    p, ph = port
    # RAM registers, so the module's other tests see the defaults: LED (65) on one servo,
    # Profile Velocity (112, 4 bytes) on the other.
    write = sdk.GroupBulkWrite(p, ph)
    assert write.addParam(1, 65, 1, [1])
    assert write.addParam(2, 112, 4, [sdk.DXL_LOBYTE(100), sdk.DXL_HIBYTE(100), 0, 0])
    assert write.txPacket() == sdk.COMM_SUCCESS
    read = sdk.GroupBulkRead(p, ph)
    assert read.addParam(1, 65, 1)
    assert read.addParam(2, 112, 4)
    assert read.txRxPacket() == sdk.COMM_SUCCESS
    assert read.isAvailable(1, 65, 1) and read.isAvailable(2, 112, 4)
    assert read.getData(1, 65, 1) == 1
    assert read.getData(2, 112, 4) == 100
    # The e-Manual's Bulk Read example: Present Input Voltage (144) and Present Temperature (146).
    read = sdk.GroupBulkRead(p, ph)
    assert read.addParam(1, 144, 2)
    assert read.addParam(2, 146, 1)
    assert read.txRxPacket() == sdk.COMM_SUCCESS
    assert read.getData(1, 144, 2) == 120
    assert 0 <= read.getData(2, 146, 1) < 80
    # Back to the defaults (LED 0, Profile Velocity 0).
    write.clearParam()
    assert write.addParam(1, 65, 1, [0])
    assert write.addParam(2, 112, 4, [0, 0, 0, 0])
    assert write.txPacket() == sdk.COMM_SUCCESS


def test_a_port_at_another_baud_rate_gets_no_answer(port):
    p, ph = port
    # 57 600 bps, the X series' factory default, is not the bus's 1 Mbps.
    assert p.setBaudRate(57_600)
    _, comm, _ = ph.ping(p, 1)
    assert comm == sdk.COMM_RX_TIMEOUT, ph.getTxRxResult(comm)
    assert p.setBaudRate(BUS_BAUD)
    model, comm, error = ph.ping(p, 1)
    ok(ph, comm, error)
    assert model == 1020
