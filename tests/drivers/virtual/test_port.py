"""drivers.virtual._port: the in-process serial double, and the pty with the host's speed
read from its termios (the ``inbetween bus --pty`` command: tests/app/cli/test_bus_pty.py)."""

from __future__ import annotations

import os
import time
import tty

import dynamixel_sdk.port_handler as sdk_port
import pytest
import serial
from dynamixel_sdk import (
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)

from inbetween.drivers.dynamixel import baud_index, scan_bauds
from inbetween.drivers.errors import DriverError
from inbetween.drivers.virtual import VirtualBus, VirtualSerial, VirtualServo, attach, serve_pty
from inbetween.drivers.virtual._port import pty_baud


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


@pytest.mark.parametrize("baud", [57600, 1_000_000, 4_000_000, 250_000, 4_500_000])
def test_the_speed_set_on_the_slave_is_read_on_the_master(baud):
    # Linux keeps one termios for both ends of a pty; pyserial sets a standard rate with
    # tcsetattr (B57600 …) and another one (250000, 4.5 Mbps) with termios2 (BOTHER).
    master, slave = os.openpty()
    tty.setraw(slave)
    try:
        with serial.Serial(os.ttyname(slave), baud, timeout=0):
            assert pty_baud(master) == baud
    finally:
        os.close(master)
        os.close(slave)


def _ping_at(port, ph, baud, dxl_id):
    assert port.setBaudRate(baud)
    return ph.ping(port, dxl_id)[1]


def test_servos_answer_only_at_their_own_baud_over_the_pty(monkeypatch):
    # A generous deadline, as for the pty test above: a busy machine may stall the thread.
    monkeypatch.setattr(sdk_port, "LATENCY_TIMER", 30)
    bus = VirtualBus([VirtualServo("xm430_w350", 1, baud_index=baud_index(57600, "t")),
                      VirtualServo("xl430_w250", 2, baud_index=baud_index(1_000_000, "t"))])
    path, stop = serve_pty(bus)
    port, ph = PortHandler(path), PacketHandler(2.0)
    try:
        assert port.openPort()
        assert [_ping_at(port, ph, 57600, i) for i in (1, 2)] == [COMM_SUCCESS, COMM_RX_TIMEOUT]
        assert [_ping_at(port, ph, 1_000_000, i) for i in (1, 2)] == \
            [COMM_RX_TIMEOUT, COMM_SUCCESS]
        # A baud change: the servo answers at its old rate, then listens at the new one.
        assert _ping_at(port, ph, 57600, 1) == COMM_SUCCESS
        assert ph.write1ByteTxRx(port, 1, 8, baud_index(2_000_000, "t")) == (COMM_SUCCESS, 0)
        assert _ping_at(port, ph, 57600, 1) == COMM_RX_TIMEOUT
        assert _ping_at(port, ph, 2_000_000, 1) == COMM_SUCCESS
        # A factory reset (all but the ID) brings the Baud Rate back to 57600.
        assert _ping_at(port, ph, 1_000_000, 2) == COMM_SUCCESS
        assert ph.factoryReset(port, 2, 0x01) == (COMM_SUCCESS, 0)
        assert _ping_at(port, ph, 1_000_000, 2) == COMM_RX_TIMEOUT
        assert _ping_at(port, ph, 57600, 2) == COMM_SUCCESS
        port.closePort()
        # The project's baud search, through the pty by name, finds each at its rate.
        result = scan_bauds(path, ids=(1, 2), latency_timer_ms=30.0)
        assert [(b, s.id) for b, s in result.found] == [(57600, 2), (2_000_000, 1)]
    finally:
        stop()


def test_a_sync_read_after_a_long_host_silence_is_answered_at_once(monkeypatch):
    """The issue's reproduction with the SDK as client: torque on six servos, one Sync Write
    of goals, 1.2 s of silence (the bus clock jumps: nothing sleeps), then a Sync Read. It
    is answered with the servos at their goals, and the read after it gets its own answer
    (a late reply used to slip into it). The deadline is the generous one of the other pty
    tests (a busy machine stalls the server's thread); that the catch-up costs no more after
    a long silence than after a short one, whatever the machine, is
    ``test_servo.test_catching_up_a_long_silence_costs_what_a_short_one_does``."""
    monkeypatch.setattr(sdk_port, "LATENCY_TIMER", 50)
    offset = [0.0]
    servos = [VirtualServo("xm430_w350", i, baud_index=3) for i in range(1, 7)]
    bus = VirtualBus(servos, clock=lambda: time.monotonic() + offset[0], wire_timing=True)
    path, stop = serve_pty(bus)
    try:
        port = PortHandler(path)
        assert port.openPort() and port.setBaudRate(1_000_000)
        ph = PacketHandler(2.0)
        for i in range(1, 7):
            assert ph.write1ByteTxRx(port, i, 64, 1)[0] == COMM_SUCCESS
        sw = GroupSyncWrite(port, ph, 116, 4)
        for i in range(1, 7):
            sw.addParam(i, list((2048 + 300 * i).to_bytes(4, "little")))
        assert sw.txPacket() == COMM_SUCCESS
        # the silence starts once the server has passed the goals on (its thread may not have
        # read them yet when txPacket returns)
        waited_until = time.monotonic() + 10.0
        while (any(s.get("Goal Position") != 2048 + 300 * s.id for s in servos)
               and time.monotonic() < waited_until):
            time.sleep(0.001)
        offset[0] += 1.2
        sr = GroupSyncRead(port, ph, 132, 4)
        for i in range(1, 7):
            sr.addParam(i)
        assert sr.txRxPacket() == COMM_SUCCESS
        assert [sr.getData(i, 132, 4) for i in range(1, 7)] == [2048 + 300 * i
                                                               for i in range(1, 7)]
        assert ph.read1ByteTxRx(port, 1, 70) == (0, COMM_SUCCESS, 0)   # its own answer
        port.closePort()
    finally:
        stop()


def test_the_server_excuses_its_own_hold_ups_from_the_watchdog():
    """A descheduled server finds the host's bytes late: its run-queue wait (or, where the
    system does not tell it, how late its timed waits ended) is excused before it passes
    them on, so a host that wrote in time does not trip the Bus Watchdog."""
    from inbetween.drivers.virtual._port import _StallMeter

    meter = _StallMeter()
    assert meter.take() >= 0.0
    x = sum(i * i for i in range(200_000))   # some work: run-queue time never goes back
    assert x > 0 and meter.take() >= 0.0
    meter.close()
    blind = _StallMeter("/nonexistent/schedstat")   # where the system does not tell
    blind.woke(0.05, 0.12)
    blind.woke(0.05, 0.04)        # woken early (bytes came): not late
    assert blind.take() == pytest.approx(0.07) and blind.take() == 0.0
    blind.close()
