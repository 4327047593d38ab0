"""drivers.virtual._servo through the official dynamixel_sdk: motion at the speed limit,
profiles, operating modes and direction, the bus watchdog, hardware errors, temperature."""

from __future__ import annotations

import numpy as np
import pytest
from dynamixel_sdk import COMM_SUCCESS
from virtual_rig import GOAL, PRESENT, TORQUE, make

from inbetween.drivers.dynamixel import ErrorNum
from inbetween.drivers.virtual import Fault

pytestmark = pytest.mark.usefixtures("fast_latency_timer")


@pytest.mark.parametrize(("model", "rpm"), [("xm430_w350", 46), ("xl430_w250", 61),
                                            ("xl330_m288", 103), ("xm540_w270", 30)])
def test_step_goal_is_speed_limited(model, rpm):
    bus, port, ph, clock = make((model,))
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    ph.write4ByteTxRx(port, 1, GOAL, 4000)
    clock.t += 0.1
    moved = ph.read4ByteTxRx(port, 1, PRESENT)[0] - 2048
    v_max = min(rpm, bus.servo(1).get("Velocity Limit") * 0.229) * 4096 / 60
    assert moved == pytest.approx(0.1 * v_max, rel=0.03)
    assert ph.read1ByteTxRx(port, 1, 122)[0] == 1           # Moving
    clock.t += 5.0
    assert ph.read4ByteTxRx(port, 1, PRESENT)[0] == 4000
    assert ph.read1ByteTxRx(port, 1, 122)[0] == 0
    assert ph.read1ByteTxRx(port, 1, 123)[0] & 1            # in position


def test_profile_velocity_and_acceleration():
    bus, port, ph, clock = make()
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    ph.write4ByteTxRx(port, 1, 112, 50)                      # 50 × 0.229 rpm
    ph.write4ByteTxRx(port, 1, 108, 10)                      # 10 × 214.577 rpm²
    ph.write4ByteTxRx(port, 1, GOAL, 4000)
    clock.t += 0.1
    pos = ph.read4ByteTxRx(port, 1, PRESENT)[0]
    a = 10 * 214.577 * 4096 / 3600
    assert pos - 2048 == pytest.approx(0.5 * a * 0.1**2, abs=2)
    clock.t += 1.0
    vel = np.int32(ph.read4ByteTxRx(port, 1, 128)[0])
    assert vel == 50
    assert ph.read1ByteTxRx(port, 1, 123)[0] >> 4 == 3       # trapezoidal profile


def test_velocity_mode_direction_and_homing():
    bus, port, ph, clock = make()
    s = bus.servo(1)
    ph.write4ByteTxRx(port, 1, 20, 100)                     # homing offset
    assert ph.read4ByteTxRx(port, 1, PRESENT)[0] == 2148
    ph.write1ByteTxRx(port, 1, 10, 1)                       # reverse
    ph.write1ByteTxRx(port, 1, 11, 1)                       # velocity mode
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    ph.write4ByteTxRx(port, 1, 104, 100)
    start_motor = s.motor_ticks
    clock.t += 1.0
    bus.advance()
    assert s.motor_ticks < start_motor                       # reversed shaft
    gained = ph.read4ByteTxRx(port, 1, PRESENT)[0] - (4096 - 2048 + 100)
    assert gained == pytest.approx(100 * 0.229 * 4096 / 60, rel=0.03)


def test_bus_watchdog():
    bus, port, ph, clock = make()
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    ph.write1ByteTxRx(port, 1, 98, 5)                       # 100 ms
    ph.write4ByteTxRx(port, 1, GOAL, 4000)
    clock.t += 0.05
    assert ph.write4ByteTxRx(port, 1, GOAL, 4000) == (COMM_SUCCESS, 0)
    clock.t += 0.2
    assert ph.read1ByteTxRx(port, 1, 98)[0] == 0xFF
    stopped = ph.read4ByteTxRx(port, 1, PRESENT)[0]
    assert ph.write4ByteTxRx(port, 1, GOAL, 3000) == (COMM_SUCCESS, ErrorNum.DATA_RANGE)
    clock.t += 0.5
    assert ph.read4ByteTxRx(port, 1, PRESENT)[0] == stopped
    ph.write1ByteTxRx(port, 1, 98, 0)
    assert ph.write4ByteTxRx(port, 1, GOAL, 3000) == (COMM_SUCCESS, 0)


def test_hardware_error_alert_shutdown_and_reboot():
    bus, port, ph, _ = make(("xm430_w350", "xm430_w350"))
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    bus.inject(Fault("hardware_error", servo_id=1, error_bits=0x20))
    model, result, err = ph.ping(port, 1)
    assert err & 0x80 and ph.ping(port, 2)[2] == 0
    assert ph.read1ByteTxRx(port, 1, 70)[0] == 0x20
    assert ph.read1ByteTxRx(port, 1, TORQUE)[0] == 0
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    assert ph.read1ByteTxRx(port, 1, TORQUE)[0] == 0         # refused until reboot
    ph.reboot(port, 1)
    assert ph.write1ByteTxRx(port, 1, TORQUE, 1) == (COMM_SUCCESS, 0)
    assert ph.read1ByteTxRx(port, 1, TORQUE) == (1, COMM_SUCCESS, 0)


def test_temperature_rises_and_overheating_shuts_down():
    bus, port, ph, clock = make()
    s = bus.servo(1)
    ph.write1ByteTxRx(port, 1, TORQUE, 1)
    s.measured = (s.motor_ticks, 0.0, s.spec.stall_torque_nm)   # held at stall
    t0 = ph.read1ByteTxRx(port, 1, 146)[0]
    for _ in range(20):
        clock.t += 60.0
        s.advance(clock.t)
    assert s.get("Present Temperature") > t0 + 20
    assert s.get("Hardware Error Status") & 0x04 and s.get("Torque Enable") == 0
    assert 118 <= ph.read2ByteTxRx(port, 1, 144)[0] <= 122   # 12 V ± noise


def _catch_up_segments(monkeypatch, pause_s):
    """How many pieces of motion six servos' catch-up over ``pause_s`` s of host silence
    took (torque on, goals 300–1800 ticks away, no profile), and where they ended."""
    from inbetween.drivers.virtual._servo import VirtualServo as Servo

    count = [0]
    piece = Servo._position_segment

    def counted(self, *a):
        count[0] += 1
        return piece(self, *a)

    monkeypatch.setattr(Servo, "_position_segment", counted)
    bus, port, ph, clock = make(("xm430_w350",) * 6)
    for i in range(1, 7):
        ph.write1ByteTxRx(port, i, TORQUE, 1)
        ph.write4ByteTxRx(port, i, GOAL, 2048 + 300 * i)
    count[0] = 0
    clock.t += pause_s
    bus.advance()
    return count[0], [s.get("Present Position") for s in bus.servos]


def test_catching_up_a_long_silence_costs_what_a_short_one_does(monkeypatch):
    """A real servo answers at once however long the host was silent: the emulation's
    catch-up is in closed form (cruise, the lag's approach, rest), so a minute of silence
    costs no more pieces than 50 ms (they used to be up to 1000 sub-steps per servo)."""
    short, _ = _catch_up_segments(monkeypatch, 0.05)
    long, at = _catch_up_segments(monkeypatch, 60.0)
    assert long <= short + 6 * 2 and long <= 6 * 4
    assert at == [2048 + 300 * i for i in range(1, 7)]


@pytest.mark.parametrize("seed", range(6))
def test_one_long_catch_up_moves_as_many_short_ones(seed):
    """Independent of how often the host asks, the motion is the same: one advance over a
    seeded random span agrees with 1 ms advances over it, within a tick (profiles with and
    without acceleration, position and velocity mode)."""
    rng = np.random.default_rng(seed)
    pv, pa = int(rng.choice([0, 40, 200])), int(rng.choice([0, 5, 60]))
    mode = 1 if seed % 3 == 2 else 3
    goal, velocity = int(rng.integers(0, 4096)), int(rng.integers(-150, 150))
    span_s = float(rng.uniform(0.05, 1.5))
    ends = []
    for step_s in (span_s, 0.001):
        bus, port, ph, clock = make()
        s = bus.servo(1)
        ph.write1ByteTxRx(port, 1, 11, mode)
        ph.write1ByteTxRx(port, 1, TORQUE, 1)
        ph.write4ByteTxRx(port, 1, 112, pv)
        ph.write4ByteTxRx(port, 1, 108, pa)
        if mode == 1:
            ph.write4ByteTxRx(port, 1, 104, velocity & 0xFFFFFFFF)
        else:
            ph.write4ByteTxRx(port, 1, GOAL, goal)
        t0 = clock.t
        for k in range(1, round(span_s / step_s) + 1):
            s.advance(t0 + min(span_s, k * step_s))
        s.advance(t0 + span_s)
        ends.append(s.motor_ticks)
    assert ends[0] == pytest.approx(ends[1], abs=1.0)
