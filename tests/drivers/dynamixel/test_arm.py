"""drivers.dynamixel on the virtual bus: prepare, the cycle's packets, clamps, faults,
reboot and the end states."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from stream_rig import make_rig

from inbetween.drivers.dynamixel import DriverConfig, smooth_move, ticks_from_rad
from inbetween.drivers.errors import DriverError
from inbetween.drivers.virtual._servo import HW_OVERLOAD


def _servo(rig, i):  # noqa: ANN001, ANN202
    return rig.bus.servo(i)


# -- pure pieces --------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6))
def test_goal_ticks_match_drivers_units(q):
    rig = make_rig(prepare=False)
    ticks = rig.arm.goal_ticks(np.array(q))
    want = [int(ticks_from_rad(s, qi)) for s, qi in zip(rig.arm.servos, q, strict=True)]
    assert ticks.tolist() == want


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       st.lists(st.floats(-3, 3), min_size=3, max_size=3),
       st.floats(0.05, 1.0))
def test_smooth_move_respects_speed_fraction_and_ends(q0, q1, fraction):
    vmax = np.array([1.0, 2.0, np.inf])
    duration, q_at = smooth_move(np.array(q0), np.array(q1), vmax, fraction)
    np.testing.assert_allclose(q_at(0.0), q0)
    np.testing.assert_allclose(q_at(duration), q1)
    np.testing.assert_allclose(q_at(duration + 5.0), q1)
    if duration > 0:
        s = np.linspace(0, duration, 2001)
        q = np.array([q_at(x) for x in s])
        speed = np.abs(np.diff(q, axis=0)) / np.diff(s)[:, None]
        limit = fraction * np.where(np.isfinite(vmax), vmax, 0.5)
        assert np.all(speed.max(axis=0) <= limit * (1 + 1e-6) + 1e-9)
        # The slowest-allowed joint reaches its limit: the move is no slower than it must be.
        assert np.max(speed.max(axis=0) / limit) > 0.99


# -- prepare and the cycle ----------------------------------------------------------------


def test_prepare_sets_up_every_servo_and_does_not_move():
    start = np.array([0.3, -0.2, 0.5, 0.1, -0.4, 0.2])
    rig = make_rig(start, config=DriverConfig(return_delay_us=0))
    for s, q in zip(rig.arm.servos, start, strict=True):
        v = _servo(rig, s.id)
        assert v.get("Return Delay Time") == 0
        assert v.get("Operating Mode") == 3
        assert v.get("Profile Velocity") == 0
        assert v.get("Torque Enable") == 1
        assert v.get("Bus Watchdog") == 0
        assert abs(v.get("Goal Position") - int(ticks_from_rad(s, q))) <= 1
    np.testing.assert_allclose(rig.arm.read_state(check=True).position_rad, start, atol=2e-3)


def test_profile_sized_to_the_period():
    rig = make_rig(config=DriverConfig(profile="period", profile_period_s=0.01))
    v = _servo(rig, 1)
    assert v.get("Drive Mode") & 4 and v.get("Profile Velocity") == 10


def test_one_sync_write_carries_every_goal():
    rig = make_rig()
    rig.ser.sent.clear()
    q = np.array([0.1, 0.2, -0.3, 0.4, -0.5, 0.6])
    sent = rig.arm.write_goals(q)
    writes = rig.ser.sync_writes()
    assert len(writes) == 1 and len(rig.ser.packets()) == 1
    assert writes[0][1] == dict(zip(rig.arm.ids, rig.arm.goal_ticks(q).tolist(), strict=True))
    np.testing.assert_array_equal(sent, q)


def test_every_clamp_is_counted_and_the_limit_is_sent():
    rig = make_rig()
    upper = rig.arm.upper.copy()
    q = np.zeros(6)
    q[2] = upper[2] + 0.5
    q[4] = -10.0
    for _ in range(3):
        sent = rig.arm.write_goals(q)
    assert rig.arm.clamp_counts.tolist() == [0, 0, 3, 0, 3, 0]
    assert rig.arm.last_clamped.tolist() == [False, False, True, False, True, False]
    assert sent[2] == upper[2] and sent[4] == rig.arm.lower[4]
    goals = rig.ser.sync_writes()[-1][1]
    assert goals[3] == int(ticks_from_rad(rig.arm.servos[2], upper[2]))


def test_read_state_decodes_position_and_velocity():
    rig = make_rig()
    rig.arm.write_goals(np.full(6, 0.2))
    time.sleep(0.15)
    fb = rig.arm.read_state(check=True)
    np.testing.assert_allclose(fb.position_rad, 0.2, atol=5e-3)
    assert np.all(np.isfinite(fb.velocity_rad_s)) and np.all(np.isfinite(fb.effort_raw))


def test_fast_sync_read_reads_the_same():
    rig = make_rig(np.full(6, -0.3), config=DriverConfig(fast_sync_read=True))
    fb = rig.arm.read_state(check=True)
    np.testing.assert_allclose(fb.position_rad, -0.3, atol=2e-3)
    assert any(p.instruction == 0x8A for _, p in rig.ser.packets())


@pytest.mark.parametrize("fast", [False, True])
def test_alert_bit_is_visible_and_names_the_servo(fast):
    rig = make_rig(config=DriverConfig(fast_sync_read=fast))
    _servo(rig, 5).raise_hardware_error(HW_OVERLOAD)
    fb = rig.arm.read_state()
    assert not fb.ok and fb.alert_ids == (5,)
    assert "servo ID 5 (joint wrist_pitch) reports a hardware error" in fb.message(
        rig.arm.joint_names)
    assert rig.arm.hardware_error(5) == HW_OVERLOAD
    with pytest.raises(DriverError, match="servo ID 5"):
        rig.arm.read_state(check=True)


def test_silent_servo_is_named():
    rig = make_rig()
    rig.fault_soon("silent", 3, after=0)
    fb = rig.arm.read_state()
    assert not fb.ok and fb.failed_id == 3
    assert "servo ID 3 (joint elbow_pitch) did not answer" in fb.message(rig.arm.joint_names)


def test_silent_ids_are_the_servos_that_miss_a_ping_and_joint_of_names_their_joint():
    rig = make_rig()
    assert rig.arm.silent_ids() == ()
    rig.fault_soon("silent", 3, after=0)
    rig.fault_soon("silent", 6, after=0)
    assert rig.arm.silent_ids() == (3, 6)
    assert [rig.arm.joint_of(i) for i in (3, 6)] == ["elbow_pitch", "tool_roll"]
    with pytest.raises(ValueError):
        rig.arm.joint_of(99)


def test_reboot_clears_a_hardware_error_and_restores_torque():
    rig = make_rig(np.full(6, 0.25))
    _servo(rig, 2).raise_hardware_error(HW_OVERLOAD)  # Shutdown has overload: torque drops
    assert _servo(rig, 2).get("Torque Enable") == 0
    rig.arm.reboot(2)
    v = _servo(rig, 2)
    assert v.get("Hardware Error Status") == 0 and v.get("Torque Enable") == 1
    fb = rig.arm.read_state(check=True)
    np.testing.assert_allclose(fb.position_rad, 0.25, atol=3e-3)


def test_health_reads_the_hardware_error_and_a_tripped_watchdog_in_one_read():
    rig = make_rig()
    table = rig.arm.tables[2]
    status, watchdog = table.item("Hardware Error Status"), table.item("Bus Watchdog")
    assert rig.arm.health(3) == (0, False)  # disarmed: the status byte alone
    rig.arm.arm_watchdog()
    assert rig.arm.watchdog_ms == 100 and _servo(rig, 3).get("Bus Watchdog") == 5
    rig.ser.sent.clear()
    assert rig.arm.health(3) == (0, False)
    _servo(rig, 3).set("Bus Watchdog", 0xFF)  # what a tripped X-series servo reads: -1
    _servo(rig, 3).raise_hardware_error(HW_OVERLOAD)
    assert rig.arm.health(3) == (HW_OVERLOAD, True)
    reads = [p for _, p in rig.ser.packets()]
    assert [p.instruction for p in reads] == [0x02, 0x02] and {p.id for p in reads} == {3}
    start = min(status.address, watchdog.address)
    length = max(status.address, watchdog.address) + 1 - start
    assert all(list(p.params) == [start & 0xFF, start >> 8, length, 0] for p in reads)
    rig.arm.finish("hold")  # clears the watchdog: disarmed again
    assert rig.arm.watchdog_ms == 0 and _servo(rig, 3).get("Bus Watchdog") == 0


# -- end states ---------------------------------------------------------------------------


def test_context_manager_holds_after_an_error():
    rig = make_rig(config=DriverConfig(end_state="hold"))
    rig.arm.arm_watchdog()
    q = np.full(6, 0.1)
    with pytest.raises(RuntimeError), rig.arm:
        rig.arm.write_goals(q)
        raise RuntimeError("boom")
    for s in rig.arm.servos:
        v = _servo(rig, s.id)
        assert v.get("Torque Enable") == 1 and v.get("Bus Watchdog") == 0
        assert v.get("Goal Position") == int(ticks_from_rad(s, 0.1))
    assert not rig.arm.port.is_open


def test_limp_turns_every_torque_off_even_if_one_servo_is_gone():
    rig = make_rig(config=DriverConfig(end_state="limp"))
    rig.fault_soon("silent", 4, after=0)
    report = rig.arm.finish()
    assert not report.ok and any("servo ID 4" in n for n in report.notes)
    for i in (1, 2, 3, 5, 6):
        assert _servo(rig, i).get("Torque Enable") == 0


def test_home_moves_slowly_then_holds():
    rig = make_rig(np.zeros(6), config=DriverConfig(end_state="home", home_speed_fraction=1.0,
                                                     home_rate_hz=200))
    rig.ser.sent.clear()
    report = rig.arm.finish()
    assert report.ok
    writes = rig.ser.sync_writes()
    home = rig.model_arm.home
    assert writes[-1][1] == dict(zip(rig.arm.ids, rig.arm.goal_ticks(home).tolist(), strict=True))
    t = np.array([w[0] for w in writes])
    q = np.array([[w[1][i] for i in rig.arm.ids] for w in writes], dtype=float)
    step_rad = np.abs(np.diff(q, axis=0)) * (2 * math.pi / 4096)
    allowed = rig.arm.velocity_limit * np.diff(t)[:, None] + 2 * (2 * math.pi / 4096)
    assert np.all(step_rad <= allowed)
    assert _servo(rig, 3).get("Torque Enable") == 1
