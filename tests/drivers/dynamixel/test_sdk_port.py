"""drivers.dynamixel._sdk_port.SdkPort: a reply whose bytes have arrived is read even when the reader
was descheduled past the SDK's read deadline (regression: spurious 'corrupt reply'); setup
reads and writes wait for a late reply, a stream's reads do not."""

from __future__ import annotations

import time

import numpy as np
import pytest

from inbetween.drivers.dynamixel import DriverConfig, DynamixelArm, load_control_table
from inbetween.drivers.dynamixel._replies import MatchedPacketHandler
from inbetween.drivers.dynamixel._sdk_port import (
    PATIENT_MS,
    new_port,
    read_bytes,
    read_item,
    write_item,
)
from inbetween.drivers.errors import DriverError
from inbetween.drivers.virtual import Fault, VirtualBus, VirtualSerial, VirtualServo


class _DescheduledSerial:
    """A port onto the virtual bus whose reader is descheduled now and then: every
    ``every``-th read that finds bytes waiting takes only part of them (a short read, as a
    real port gives whenever a reply is still arriving) and then the process "sleeps" past
    the SDK's read deadline (2·LATENCY_TIMER + 2 ms + the bytes) before it looks at the
    clock. The rest of the reply is waiting meanwhile, as on a real port. Counting reads
    that find bytes, not short reads, makes the race happen however fast the machine is."""

    def __init__(self, ser, every: int, stall_s: float) -> None:  # noqa: ANN001
        self._ser, self.every, self.stall_s = ser, every, stall_s
        self.stalls = 0
        self._reads = 0

    def __getattr__(self, name):  # noqa: ANN001, ANN204
        return getattr(self._ser, name)

    @property
    def baudrate(self) -> int:
        return self._ser.baudrate

    @baudrate.setter
    def baudrate(self, value: int) -> None:
        self._ser.baudrate = value

    def read(self, size: int = 1) -> bytes:
        waiting = self._ser.in_waiting
        if size > 1 and waiting > 1:
            self._reads += 1
            if self._reads % self.every == 0:
                data = self._ser.read(min(size, waiting) // 2)
                self.stalls += 1
                time.sleep(self.stall_s)
                return data
        return self._ser.read(size)


def test_thousands_of_cycles_on_a_busy_machine_without_a_fault_or_a_retry():
    """``inbetween play`` once reported "servo ID 6 sent a corrupt reply" a few times in a
    thousand cycles without any fault injected: the SDK's read loop checked its deadline
    after a short read, and a reader descheduled in between gave up on a reply that had
    arrived. :class:`drivers.dynamixel._sdk_port.SdkPort` reads the waiting bytes first."""
    from inbetween.drivers.stream import StreamConfig, stream
    from inbetween.drivers.virtual import virtual_serial
    from inbetween.models import load_arm, load_hardware_map
    from inbetween.planner.trajectory import Trajectory

    hw, arm = load_hardware_map("desk6"), load_arm("desk6")
    baud = 4_000_000
    ser = _DescheduledSerial(virtual_serial(hw, arm, baud=baud, wire_timing=True),
                             every=500, stall_s=0.006)
    # Sync Read: a frame per servo, the most reads for a stall to fall between.
    drv = DynamixelArm.from_hardware_map(hw, arm, ser, DriverConfig(baud=baud, watchdog_s=0,
                                                                    read_strategy="sync"))
    n = 2000
    t = np.linspace(0.0, 1.0, 101)
    traj = Trajectory.from_positions(t, arm.home + 0.1 * np.sin(2 * np.pi * t)[:, None],
                                     arm.joint_names)
    t0 = time.perf_counter()
    with drv:
        drv.prepare()
        # The stream's loop (sample, Sync Write, Sync Read, judge, poll an error register
        # every 20th cycle) free-running, then the stream itself for a short clip.
        for k in range(n):
            drv.write_goals(traj.at_time(np.array([k * 1e-3 % 1.0]))[0][0])
            fb = drv.read_state()
            assert fb.ok, f"cycle {k}: {fb.message(drv.joint_names)}"
            if k % 20 == 19:
                assert drv.hardware_error(drv.ids[k // 20 % 6]) == 0
        summary = stream(drv, traj, StreamConfig(rate_hz=200))
    print(f"{n} cycles in {time.perf_counter() - t0:.2f} s, {ser.stalls} stalls")
    assert ser.stalls >= 20                      # the race was really exercised
    assert summary.ok and summary.read_failures == 0, summary.message
    assert not [n for n in summary.notes if "retried" in n]


def _slow_responder(delay_s: float):  # noqa: ANN202
    """``(port, packets, table, clock)``: one XM430 at ID 1 whose every reply reaches the host
    ``delay_s`` late (a busy machine, or the far end of a pseudo-terminal descheduled), on a
    port whose stream deadline was sized for a quick round trip (1 ms beyond the wire). The
    bus and the port share a simulated clock; a read that finds nothing lets 0.1 ms pass."""
    from virtual_rig import FakeClock

    clock = FakeClock()
    bus = VirtualBus([VirtualServo("xm430_w350", 1, baud_index=3)], clock=clock)
    bus.inject(Fault("latency", delay_s=delay_s))
    port = new_port(_SteppedSerial(VirtualSerial(bus), clock, 0.0, idle_s=1e-4), "slow")
    port.clock = clock
    assert port.setBaudRate(1_000_000)
    port.allowance_ms = 1.0
    return port, MatchedPacketHandler(), load_control_table("xm430_w350"), clock


def test_setup_reads_and_writes_wait_for_a_late_reply_where_a_streams_read_does_not():
    port, packets, table, clock = _slow_responder(0.006)   # later than the stream's deadline
    data, _, _ = read_bytes(port, packets, 1, table.item("Present Position").address, 4,
                            try_index=None)
    assert data is None   # between a stream's cycles the measured deadline stands
    clock.t += 0.02       # the late reply lands and is dropped by the next request
    write_item(port, packets, "slow", 1, table, "Profile Velocity", 0)
    assert read_item(port, packets, "slow", 1, table, "Return Delay Time", confirm=True) == 250
    assert port.least_deadline_ms == 0.0   # the patience ends with the exchange
    assert PATIENT_MS[0] > 6.0


def test_a_setup_read_gives_up_after_its_most_patient_try():
    port, packets, table, clock = _slow_responder(sum(PATIENT_MS[:3]))   # never in time
    t0 = clock()
    with pytest.raises(DriverError, match="slow: servo ID 1: read Firmware Version"):
        read_item(port, packets, "slow", 1, table, "Firmware Version")
    waited_ms = (clock() - t0) * 1e3
    assert waited_ms >= sum(PATIENT_MS[:3]) - 1.0   # every try waited its least deadline


class _SteppedSerial:
    """A port onto the virtual bus whose every request is written ``step_s`` later on the
    simulated clock than the last (the servo moves between the reads); a read that finds
    nothing lets ``idle_s`` pass (a deadline passes)."""

    def __init__(self, ser, clock, step_s: float, idle_s: float = 0.001) -> None:  # noqa: ANN001
        self._ser, self._clock, self.step_s, self.idle_s = ser, clock, step_s, idle_s

    def __getattr__(self, name):  # noqa: ANN001, ANN204
        return getattr(self._ser, name)

    def write(self, data):  # noqa: ANN001, ANN201
        self._clock.t += self.step_s
        return self._ser.write(data)

    def read(self, size: int = 1) -> bytes:
        got = self._ser.read(size)
        if not got:
            self._clock.t += self.idle_s
        return got


def _moving_servo(ticks_s: float):  # noqa: ANN202
    """``(port, packets, table, bus)``: one XM430 turning at about ``ticks_s`` ticks/s
    (velocity mode), each request 20 ms after the last on a simulated clock."""
    from virtual_rig import FakeClock

    clock = FakeClock()
    bus = VirtualBus([VirtualServo("xm430_w350", 1, baud_index=3)], clock=clock)
    s = bus.servo(1)
    s.set("Operating Mode", 1)
    s.set("Torque Enable", 1)
    s.set("Goal Velocity", round(ticks_s / (0.229 * 4096 / 60)))
    port = new_port(_SteppedSerial(VirtualSerial(bus), clock, 0.02), "moving")
    port.clock = clock
    assert port.setBaudRate(1_000_000)
    return port, MatchedPacketHandler(), load_control_table("xm430_w350"), bus


def test_a_moving_servo_s_position_is_confirmed_within_its_speed_times_the_interval():
    """Prepare reads the present pose of an arm that may sag or be held: two answers agree
    when they differ by no more than the speed limit × the time between them (+1 tick);
    equal answers are demanded only of a value that cannot move."""
    port, packets, table, _ = _moving_servo(300.0)   # ~6 ticks between reads
    with pytest.raises(DriverError, match="no two of 6 answers agree"):
        read_item(port, packets, "moving", 1, table, "Present Position", signed=True,
                  confirm=True)
    got = read_item(port, packets, "moving", 1, table, "Present Position", signed=True,
                    confirm=True, drift_per_s=400.0)
    assert got > 2048


def test_a_confirmed_moving_position_still_refuses_another_request_s_reply():
    """A reply of another request (here: a read of Present Velocity held back until the
    next reply, so it arrives as the first answer) is far outside what the servo can move:
    it does not agree with the next answer, and the value taken is a position."""
    port, packets, table, bus = _moving_servo(300.0)
    bus.inject(Fault("late", servo_id=1, count=1))   # held: read as the next answer
    read_bytes(port, packets, 1, table.item("Present Velocity").address, 4, try_index=None)
    got = read_item(port, packets, "moving", 1, table, "Present Position", signed=True,
                    confirm=True, drift_per_s=400.0)
    assert abs(got - bus.servo(1).get("Present Position")) <= 10


def test_a_stretched_deadline_takes_a_late_reply_and_says_how_late():
    """A stream's period leaves room (``stretch_ms``): a reply 6 ms late, past the 1 ms
    allowance, is taken and the port says how far past its deadline it came; one later than
    the stretch still times out."""
    port, packets, table, _ = _slow_responder(0.006)
    address = table.item("Present Position").address
    port.stretch_ms = 10.0
    data, _, _ = read_bytes(port, packets, 1, address, 4, try_index=None)
    assert data is not None and port.stretched and not port.timed_out
    assert 4.0 < port.overrun_ms() < 10.0
    port.stretch_ms = 2.0
    data, _, _ = read_bytes(port, packets, 1, address, 4, try_index=None)
    assert data is None and port.timed_out and port.overrun_ms() == 0.0


def test_a_read_on_a_file_waits_for_bytes_instead_of_spinning(monkeypatch):
    """On a port that is a file (a pty here) a read with nothing arriving waits in select()
    until bytes come or 1 ms passes, instead of asking the port thousands of times: a
    process spinning at real-time priority starves the kernel worker that carries its own
    request. The count of looks, not a duration, is what is checked."""
    import os
    import select as select_module
    import tty

    from inbetween.drivers.dynamixel._sdk_port import SdkPort

    master, slave = os.openpty()
    tty.setraw(slave)
    waits = []
    real_select = select_module.select

    def counted(r, w, x, timeout=None):  # noqa: ANN001, ANN202
        if r and timeout is not None:   # not pyserial's own wait to write
            waits.append(timeout)
        return real_select(r, w, x, timeout)

    monkeypatch.setattr(select_module, "select", counted)
    port = SdkPort(os.ttyname(slave))
    try:
        assert port.openPort() and port.setBaudRate(1_000_000)
        port.allowance_ms = 20.0
        data, _, _ = read_bytes(port, MatchedPacketHandler(), 1, 132, 4, try_index=None)
        assert data is None and port.timed_out
        assert 0 < len(waits) <= 40 and max(waits) <= 0.001
    finally:
        port.closePort()
        os.close(master)
        os.close(slave)
