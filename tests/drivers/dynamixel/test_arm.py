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


# -- replies that belong to other requests --------------------------------------------------

class _FirstOnly:
    """The first Sync Write of a tap (what prepare sent), for ``assert_goals_safe``."""

    def __init__(self, writes: list) -> None:
        self._writes = writes[:1]

    def sync_writes(self) -> list:
        return self._writes


REPLY_FAULTS = {
    "late": {"kind": "late"},
    "duplicate": {"kind": "duplicate"},
    "truncate": {"kind": "truncate"},
    "foreign": {"kind": "foreign"},
    "foreign length": {"kind": "foreign", "extra_bytes": -2},
}


@pytest.mark.parametrize("fast", [False, True], ids=["sync", "fast"])
@pytest.mark.parametrize("name", list(REPLY_FAULTS))
def test_no_wrong_value_is_taken_at_prepare_or_in_the_cycle(name, fast):
    """Prepare and 200 cycles with 5 % of the replies of every servo late, duplicated,
    truncated or foreign: every limit, the present pose, every goal written and every
    reading reported agree with the emulator's truth. On a simulated clock (the bus's and
    the driver's), so that which replies are hit and when they arrive is the seed's doing,
    not the machine's speed: the faults are met in every run."""
    from stream_rig import BAUD_1M, SimClock, SimSerial, assert_goals_safe, check_readings

    from inbetween.drivers.virtual import Fault, VirtualServo
    from inbetween.models import load_arm, load_hardware_map

    hw, model = load_hardware_map("desk6"), load_arm("desk6")
    start = np.array([0.3, -0.4, 0.5, -0.2, 0.6, -0.1])
    servos, limits = [], {}
    for s, q in zip(hw.servos, start, strict=True):
        v = VirtualServo(s.model, s.id, baud_index=BAUD_1M, position_ticks=ticks_from_rad(s, q))
        lo, hi = s.zero_ticks - 1500, s.zero_ticks + 1400   # narrower than the joints'
        v.set("Min Position Limit", lo)
        v.set("Max Position Limit", hi)
        limits[s.id] = (lo, hi)
        servos.append(v)
    rig = make_rig(start, servos=servos, prepare=False, seed=1,
                   config=DriverConfig(fast_sync_read=fast, watchdog_s=0),
                   faults=[Fault(probability=0.05, **REPLY_FAULTS[name])],
                   clock=SimClock(), serial=SimSerial)
    readings = check_readings(rig)
    rest = {i: rig.bus.servo(i).get("Present Position") for i in rig.arm.ids}
    rig.arm.prepare()
    for j, s in enumerate(rig.arm.servos):   # the limits are the servos' own, read right
        ends = sorted((limits[s.id][k] - s.zero_ticks) / rig.arm._scale[j] for k in (0, 1))
        assert rig.arm.lower[j] == pytest.approx(max(model.lower[j], ends[0]))
        assert rig.arm.upper[j] == pytest.approx(min(model.upper[j], ends[1]))
        assert rig.bus.servo(s.id).get("Drive Mode") & 1 == 0   # read-modify-write kept it
    commands = [start + 0.2 * np.sin(k / 15 + np.arange(6)) for k in range(200)]
    for q in commands:
        rig.arm.write_goals(q)
        rig.arm.read_state()
    assert readings.wrong() == []
    assert readings.accepted() > 0.6 * 6 * len(readings.reads)
    assert rig.bus._uses[0] > 0                                         # the faults were met
    assert sum(len(fb.missing_ids) for fb, _ in readings.reads) > 0   # and cost readings
    assert rig.arm.ph.mismatches > 0 or name == "truncate"
    # Every goal on the wire: prepare's is where the servos rest, then each one commanded.
    writes = rig.ser.sync_writes()
    assert_goals_safe(rig.__class__(rig.bus, _FirstOnly(writes), rig.arm, model, hw), rest)
    sent = [w[1] for w in writes[1:]]
    want = [dict(zip(rig.arm.ids, rig.arm.goal_ticks(np.clip(q, rig.arm.lower, rig.arm.upper))
                     .tolist(), strict=True)) for q in commands]
    assert sent == want


def test_a_silent_servo_loses_only_its_own_reading():
    from stream_rig import check_readings

    rig = make_rig(np.full(6, 0.2))
    readings = check_readings(rig)
    rig.fault_soon("silent", 4, after=0)
    fb = rig.arm.read_state()
    assert fb.missing_ids == (4,) and fb.failed_id == 4 and not fb.ok
    assert np.isnan(fb.position_rad[3]) and np.all(np.isfinite(np.delete(fb.position_rad, 3)))
    assert readings.wrong() == [] and readings.accepted() == 5


def test_an_alert_bit_with_a_clean_status_is_not_a_hardware_error_at_prepare():
    from inbetween.drivers.virtual import Fault

    rig = make_rig(np.full(6, 0.1), prepare=False)
    rig.bus.inject(Fault("alert", servo_id=2, count=1, after_packets=rig.bus.packets_seen + 200))
    rig.arm.prepare()   # the bad reply costs a read; the pose is read again
    assert rig.arm.torque_on
    np.testing.assert_allclose(rig.arm.read_state(check=True).position_rad, 0.1, atol=2e-3)


def test_prepare_measures_the_round_trip_and_notes_the_deadline_and_rate():
    rig = make_rig(read_strategy=None)
    rt, cycle = rig.arm.round_trip, rig.arm.cycle
    assert rt is not None and rt.pings == 6 * 20 and rt.answered == rt.pings
    assert rt.allowance_ms == pytest.approx(max(2 * rt.latency_p99_ms, 1.0))
    assert rig.arm.port.allowance_ms == rt.allowance_ms
    # 1 Mbps, the indirect block (tick, current, velocity, position: 12 bytes) by Sync Read
    # (a reply per servo): 44 + 20 + 6 × (11 + 12) bytes a cycle at 10 µs each.
    assert rig.arm.read_plan.strategy == "indirect"
    assert cycle.wire_ms == pytest.approx(2.02)
    assert cycle.deadline_ms == pytest.approx(cycle.wire_ms + rt.allowance_ms)
    assert cycle.max_rate_hz == pytest.approx(1e3 / (2.02 + rt.latency_p99_ms))
    note = next(n for n in rig.arm.notes if "round trip" in n)
    assert f"cycles fit up to {cycle.max_rate_hz:.0f} Hz" in note
    given = make_rig(config=DriverConfig(latency_ms=3.0), read_strategy=None)
    assert given.arm.round_trip is None and given.arm.port.allowance_ms == 3.0
    assert given.arm.cycle.max_rate_hz == pytest.approx(1e3 / (2.02 + 3.0))


def test_prepare_sizes_the_deadline_from_the_cycle_s_read_not_pings_alone(monkeypatch):
    """A responder whose Sync Read of six servos answers 4 ms late while its pings answer at
    once (another emulator, a slow adapter): prepare times the cycle's own read beside the
    pings and sizes the deadline from the slower, so the stream's reads do not fail (sized
    from pings it was about 1 ms: every read missed it). Simulated time throughout."""
    import stream_rig
    from stream_rig import SimClock, SimSerial

    from inbetween.drivers.dynamixel import Inst
    from inbetween.drivers.stream import StreamConfig, stream
    from inbetween.planner import Trajectory

    slow_s = 0.004
    handle, reply = stream_rig.TruthBus._handle, stream_rig.TruthBus.reply

    def handle_noting(self, ev, now):  # noqa: ANN001, ANN202
        self.instruction = ev.instruction
        handle(self, ev, now)

    def reply_slowly(self, s, packet, now):  # noqa: ANN001, ANN202
        reads = (Inst.SYNC_READ, Inst.FAST_SYNC_READ)
        reply(self, s, packet, now + (slow_s if getattr(self, "instruction", 0) in reads
                                      else 0.0))

    monkeypatch.setattr(stream_rig.TruthBus, "_handle", handle_noting)
    monkeypatch.setattr(stream_rig.TruthBus, "reply", reply_slowly)
    rig = make_rig(clock=SimClock(), serial=SimSerial)
    rt = rig.arm.round_trip
    assert rt.rtt_p99_ms < 1.0 and rt.reads == 10 and rt.reads_answered == 10
    assert rt.latency_p99_ms == rt.read_latency_p99_ms > 1.0   # pings alone: the 1 ms floor
    assert rt.allowance_ms == pytest.approx(2 * rt.read_latency_p99_ms)
    assert rig.arm.port.deadline_ms(0) + rig.arm._read_wire_ms() > slow_s * 1e3
    t = np.linspace(0.0, 0.5, 51)
    q = np.tile(rig.arm.home, (51, 1)) + 0.05 * np.sin(t)[:, None]
    summary = stream(rig.arm, Trajectory.from_positions(t, q, rig.arm.joint_names),
                     StreamConfig(rate_hz=100.0))
    assert summary.ok and summary.read_failures == 0, summary.message


def test_one_stray_late_read_at_prepare_does_not_size_the_deadline(monkeypatch):
    """One of the ten timed reads is answered 30 ms late (a servo that once answered late,
    not the responder's pace): it is counted as a stray and left out, so the deadline stays
    sized on the other nine and the note says so. Simulated time throughout."""
    import stream_rig
    from stream_rig import SimClock, SimSerial

    from inbetween.drivers.dynamixel import Inst

    handle, reply = stream_rig.TruthBus._handle, stream_rig.TruthBus.reply
    reads_seen = []

    def handle_noting(self, ev, now):  # noqa: ANN001, ANN202
        self.instruction = ev.instruction
        if ev.instruction in (Inst.SYNC_READ, Inst.FAST_SYNC_READ):
            reads_seen.append(now)
        handle(self, ev, now)

    def reply_one_late(self, s, packet, now):  # noqa: ANN001, ANN202
        late = (getattr(self, "instruction", 0) in (Inst.SYNC_READ, Inst.FAST_SYNC_READ)
                and len(reads_seen) == 3)
        reply(self, s, packet, now + (0.03 if late else 0.0))

    monkeypatch.setattr(stream_rig.TruthBus, "_handle", handle_noting)
    monkeypatch.setattr(stream_rig.TruthBus, "reply", reply_one_late)
    rig = make_rig(clock=SimClock(), serial=SimSerial)
    rt = rig.arm.round_trip
    assert rt.reads == rt.reads_answered == 10 and rt.reads_stray == 1
    assert rt.read_latency_p99_ms < 1.0 and rt.allowance_ms < 2.5
    assert any("1 stray late replies left out" in n for n in rig.arm.notes)


@pytest.mark.parametrize("paced", [True, False])
def test_a_stream_takes_replies_later_than_its_measured_deadline_and_widens_it(paced):
    """The machine gets busy after prepare: every reply comes 3 ms late, past the 1 ms
    allowance measured on a quiet moment but well within a 10 ms period. Paced (as the
    stream paces the arm), the reads take them and the allowance widens once, with a note;
    without pacing (the driver before), every read fails and the stream stops. Simulated
    time throughout."""
    from stream_rig import SimClock, SimSerial

    from inbetween.drivers.stream import StreamConfig, stream
    from inbetween.drivers.virtual import Fault
    from inbetween.planner import Trajectory

    rig = make_rig(clock=SimClock(), serial=SimSerial)
    assert rig.arm.port.allowance_ms == pytest.approx(1.0)
    rig.bus.inject(Fault("latency", delay_s=0.003))
    if not paced:
        rig.arm.pace = lambda rate_hz: None
    t = np.linspace(0.0, 1.0, 11)
    q = np.tile(rig.arm.home, (11, 1)) + 0.05 * np.sin(t)[:, None]
    summary = stream(rig.arm, Trajectory.from_positions(t, q, rig.arm.joint_names),
                     StreamConfig(rate_hz=100.0))
    widened = [n for n in summary.notes if "were taken: the allowance widened" in n]
    if paced:
        assert summary.ok and summary.read_failures == 0, summary.message
        assert len(widened) == 1 and "from 1.00 to" in widened[0]
        assert 1.5 < rig.arm.port.allowance_ms <= rig.arm._paced.cap_ms < 8.0
    else:
        assert not summary.ok and not widened
