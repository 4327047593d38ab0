"""drivers.virtual._port: the in-process serial double, and the pty (the
``inbetween bus --pty`` command: tests/planner/test_cli_servos.py)."""

from __future__ import annotations

import dynamixel_sdk.port_handler as sdk_port
import pytest
from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, PacketHandler, PortHandler

from inbetween.drivers.errors import DriverError
from inbetween.drivers.virtual import VirtualBus, VirtualSerial, VirtualServo, attach, serve_pty


@pytest.fixture(autouse=True)
def _fast_timeouts(monkeypatch):
    monkeypatch.setattr(sdk_port, "LATENCY_TIMER", 2)


def _bus(n=3):
    return VirtualBus([VirtualServo("xm430_w350", i, baud_index=3) for i in range(1, n + 1)])


def test_virtual_serial_api():
    ser = VirtualSerial(_bus())
    assert ser.is_open and ser.in_waiting == 0 and ser.baudrate == 1_000_000
    ser.write(bytes.fromhex("FFFFFD0001030001194E"))
    assert ser.in_waiting == 14
    ser.reset_input_buffer()
    assert ser.read(100) == b""
    ser.close()
    with pytest.raises(DriverError, match="closed"):
        ser.write(b"\x00")


def test_attach_keeps_sdk_baud_and_timeouts():
    port = attach(PortHandler("virtual"), _bus())
    ph = PacketHandler(2.0)
    assert port.openPort() and port.tx_time_per_byte == pytest.approx(0.01)
    assert ph.ping(port, 3)[1] == COMM_SUCCESS
    assert port.setBaudRate(57600)            # servos stay at 1 Mbps: silence
    assert ph.ping(port, 3)[1] != COMM_SUCCESS
    assert port.setBaudRate(1_000_000) and ph.ping(port, 3)[1] == COMM_SUCCESS


def test_sdk_through_a_pseudo_terminal(monkeypatch):
    # The pty is served by a thread that must win the GIL to answer: on a busy machine allow
    # it a generous deadline rather than the autouse 6 ms.
    monkeypatch.setattr(sdk_port, "LATENCY_TIMER", 50)
    path, stop = serve_pty(_bus())
    try:
        port = PortHandler(path)
        assert port.openPort()
        ph = PacketHandler(2.0)
        assert ph.ping(port, 2) == (1020, COMM_SUCCESS, 0)
        assert ph.write4ByteTxRx(port, 2, 116, 1234) == (COMM_SUCCESS, 0)
        sr = GroupSyncRead(port, ph, 116, 4)
        for i in (1, 2, 3):
            sr.addParam(i)
        assert sr.txRxPacket() == COMM_SUCCESS and sr.getData(2, 116, 4) == 1234
        port.closePort()
    finally:
        stop()
