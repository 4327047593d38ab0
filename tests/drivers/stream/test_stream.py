"""drivers.stream on the virtual bus: what goes on the wire, when; soft start; end states;
every injected fault ends safely with a message naming the servo; clamps; the log after an
interrupted run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from stream_rig import SimClock, SimSerial, make_rig

from inbetween.drivers.dynamixel import DriverConfig, rad_from_ticks
from inbetween.drivers.stream import StreamConfig, read_log, sleep_until, stream
from inbetween.drivers.stream._stream import _PositionLookup
from inbetween.planner.trajectory import Trajectory

RATE = 200.0
TICK = 2 * math.pi / 4096
NAMES = ("base_yaw", "shoulder_pitch", "elbow_pitch", "wrist_roll", "wrist_pitch", "tool_roll")


def _on_sim(*args, **kw):  # noqa: ANN002, ANN003, ANN202
    """``make_rig`` on a simulated clock (the bus's, the driver's, the stream's): what goes on
    the wire when is the stream's doing, not a busy machine's."""
    return make_rig(*args, clock=SimClock(), serial=SimSerial, **kw)


def _wave(duration_s: float = 0.4, amplitude: float = 0.3, offset: np.ndarray | None = None,
          n: int = 41) -> Trajectory:
    t = np.linspace(0.0, duration_s, n)
    phase = np.arange(6) * 0.5
    q = amplitude * np.sin(2 * np.pi * t[:, None] / duration_s + phase)
    q = q - q[0] + (np.zeros(6) if offset is None else offset)
    return Trajectory.from_positions(t, q, NAMES)


def _decoded(rig, writes):  # noqa: ANN001, ANN202
    """(times, goals in rad (n, 6)) of Sync Writes."""
    t = np.array([w[0] for w in writes])
    q = np.array([[float(rad_from_ticks(s, w[1][s.id])) for s in rig.arm.servos]
                  for w in writes])
    return t, q


def test_wire_carries_the_planned_positions_at_the_planned_times(tmp_path):
    """On a simulated clock: the schedule is the stream's doing, not the machine's load."""
    traj = _wave()
    rig = _sim_rig(start_rad=traj.q[0])
    rig.ser.sent.clear()
    log_path = tmp_path / "log.csv"
    summary = stream(rig.arm, traj, StreamConfig(rate_hz=RATE, log_path=log_path))
    assert summary.ok and summary.stop_reason == "completed" and summary.exit_code == 0, \
        summary.message
    assert summary.soft_start_s == pytest.approx(0.0, abs=1e-3)
    log = read_log(log_path)
    t_wire, q_wire = _decoded(rig, rig.ser.sync_writes())
    assert len(t_wire) == summary.cycles == len(log["cycle"])
    # Each packet's goals are the trajectory sampled at the logged send time, to one tick.
    clip = ~np.isnan(log["t_clip_s"])
    q_plan = traj.at_time(log["t_clip_s"][clip])[0]
    assert np.max(np.abs(q_wire[clip] - q_plan)) <= TICK
    # ...and the sample time is the send time: the wire timestamps follow t_send_s.
    rel = t_wire - t_wire[0]
    assert np.max(np.abs(rel - (log["t_send_s"] - log["t_send_s"][0]))) < 2e-3
    # The packets are on the absolute schedule: every one sent within 0.1 ms of its time.
    late = log["t_send_s"] - log["t_planned_s"]
    assert np.all((late >= 0) & (late < 1e-4)) and summary.missed_deadlines == 0
    assert summary.cycles == round(traj.duration * RATE) + 1
    np.testing.assert_allclose(q_wire[-1], traj.q[-1], atol=TICK)


def test_soft_start_never_jumps_and_reaches_the_first_pose(tmp_path):
    start = np.array([0.6, -0.5, 0.8, -0.7, 0.5, -0.6])
    traj = _wave(0.2, amplitude=0.02)
    rig = _on_sim(start)
    rig.ser.sent.clear()
    cfg = StreamConfig(rate_hz=RATE, soft_start_speed_fraction=0.8, log_path=tmp_path / "l.csv")
    summary = stream(rig.arm, traj, cfg)
    assert summary.ok, summary.message
    t, q = _decoded(rig, rig.ser.sync_writes())
    np.testing.assert_allclose(q[0], start, atol=3 * TICK)  # starts where the arm is
    log = read_log(tmp_path / "l.csv")
    first_clip = log["phase"].index("clip")
    assert first_clip > 10
    vmax = rig.arm.velocity_limit
    steps = np.abs(np.diff(q[:first_clip + 1], axis=0))
    assert np.all(steps <= 0.8 * vmax * np.diff(t[:first_clip + 1])[:, None] + 2 * TICK)
    expected = 1.875 * np.max(np.abs(traj.q[0] - start) / (0.8 * vmax))
    assert summary.soft_start_s == pytest.approx(expected, rel=0.05)
    assert log["t_send_s"][first_clip] >= summary.soft_start_s
    np.testing.assert_allclose(q[first_clip], traj.q[0], atol=0.01)


@pytest.mark.parametrize("end", ["hold", "limp", "home"])
def test_stream_leaves_the_configured_end_state(end):
    rig = _on_sim(config=DriverConfig(home_speed_fraction=1.0, home_rate_hz=RATE))
    summary = stream(rig.arm, _wave(0.15, 0.2), StreamConfig(rate_hz=RATE, end_state=end))
    assert summary.ok and summary.end_state == end
    torque = [rig.bus.servo(i).get("Torque Enable") for i in rig.arm.ids]
    watchdog = [rig.bus.servo(i).get("Bus Watchdog") for i in rig.arm.ids]
    assert torque == ([0] * 6 if end == "limp" else [1] * 6)
    assert watchdog == [0] * 6  # cleared, so that a held pose stays held
    goals = rig.ser.sync_writes()[-1][1]
    target = rig.model_arm.home if end == "home" else _wave(0.15, 0.2).q[-1]
    assert goals == dict(zip(rig.arm.ids, rig.arm.goal_ticks(target).tolist(), strict=True))


FAULTS = [
    ("drop", {}, "silent", "servo ID 3 (joint elbow_pitch) did not answer"),
    ("corrupt", {}, None, "servo ID 3 (joint elbow_pitch)"),
    ("delay", {"delay_s": 0.05}, None, "servo ID 3 (joint elbow_pitch)"),
    ("silent", {}, "silent", "servo ID 3 (joint elbow_pitch) did not answer"),
    ("hardware_error", {"error_bits": 0x20}, "hardware",
     "servo ID 3 (joint elbow_pitch) reports a hardware error: overload"),
]


@pytest.mark.parametrize(("kind", "kw", "fault_kind", "text"), FAULTS, ids=[f[0] for f in FAULTS])
def test_every_bus_fault_stops_safely_naming_the_servo(tmp_path, kind, kw, fault_kind, text):
    rig = _on_sim(config=DriverConfig(end_state="limp"))
    rig.fault_soon(kind, 3, after=40, **kw)
    summary = stream(rig.arm, _wave(1.0), StreamConfig(rate_hz=RATE, log_path=tmp_path / "l.csv"))
    assert not summary.ok and summary.stop_reason == "fault" and summary.exit_code == 1
    fault = summary.faults[0]
    assert fault.servo_id == 3 and fault.joint == "elbow_pitch"
    assert fault_kind is None or fault.kind == fault_kind
    assert text in fault.message and text in summary.message
    assert summary.cycles < 0.9 * RATE  # stopped early
    for i in (1, 2, 4, 5, 6):  # limp: every servo that still listens has its torque off
        assert rig.bus.servo(i).get("Torque Enable") == 0
    assert len(read_log(tmp_path / "l.csv")["cycle"]) == summary.cycles


@pytest.mark.parametrize("end", ["limp", "hold"])
def test_a_stalled_host_trips_every_watchdog_and_the_stop_names_every_servo(tmp_path, end):
    rig = _on_sim(config=DriverConfig(end_state=end, watchdog_s=0.1))
    stalled: list[int] = []

    def progress(phase, elapsed, total):  # noqa: ANN001, ANN202
        if elapsed > 0.1 and not stalled:
            stalled.append(len(rig.ser.sync_writes()))
            rig.bus.clock.sleep(0.3)  # no instruction for 300 ms: every 100 ms watchdog trips

    log_path = tmp_path / "l.csv"
    summary = stream(rig.arm, _wave(1.0), StreamConfig(rate_hz=RATE, error_poll_s=0.1,
                                                       log_path=log_path), progress=progress)
    assert not summary.ok and summary.stop_reason == "fault" and summary.exit_code == 1
    # The stall tripped every servo's watchdog: the stop names each of them, not the first.
    assert [f.servo_id for f in summary.faults] == list(rig.arm.ids)
    for fault in summary.faults:
        assert fault.kind == "watchdog" and fault.joint == rig.arm.joint_of(fault.servo_id)
        text = (f"servo ID {fault.servo_id} (joint {fault.joint}): bus watchdog tripped (no "
                f"instruction for more than 100 ms); the servo stopped")
        assert fault.message.startswith(text) and text in summary.message
        assert "; the host was late: it sent nothing for " in fault.message   # it stalled
    assert summary.message.startswith(f"stopped at cycle {summary.faults[0].cycle}: ")
    # Found within one round of the poll after the stall (6 servos, one every 0.1/6 s).
    assert summary.cycles < 0.9 * RATE
    log = read_log(log_path)
    assert len(log["cycle"]) == summary.cycles and list(log["cycle"]) == sorted(log["cycle"])
    assert log_path.read_text().endswith("\n")
    # The end state is reached: the watchdog cleared, so the servos take goals again.
    torque = [rig.bus.servo(i).get("Torque Enable") for i in rig.arm.ids]
    assert torque == ([0] * 6 if end == "limp" else [1] * 6)
    assert [rig.bus.servo(i).get("Bus Watchdog") for i in rig.arm.ids] == [0] * 6


def test_a_watchdog_tripped_by_a_late_bus_says_the_host_was_not_late():
    """The host knows when it sent: when a servo's watchdog trips although the host's goals
    were never further apart than the watchdog, the stop says the bus was late (here the
    bus loses 300 ms of the host's instructions, as a descheduled server of a pty would), on
    simulated time."""
    rig = _sim_rig(config=DriverConfig(watchdog_s=0.1))
    held: list[bool] = []

    def progress(phase, elapsed, total):  # noqa: ANN001, ANN202
        if elapsed > 0.1 and not held:
            held.append(True)
            for s in rig.bus.servos:
                s.last_instruction_s -= 0.3

    summary = stream(rig.arm, _wave(1.0), StreamConfig(rate_hz=RATE, error_poll_s=0.1),
                     progress=progress)
    assert summary.stop_reason == "fault" and summary.faults
    for fault in summary.faults:
        assert fault.kind == "watchdog"
        assert "; the host was not late (its goals at most " in fault.message
        assert "the bus or the far end of its port held them back" in fault.message


def test_a_normal_stream_with_the_watchdog_armed_polls_it_and_never_trips():
    rig = _on_sim(config=DriverConfig(watchdog_s=0.1))
    rig.ser.sent.clear()
    summary = stream(rig.arm, _wave(0.4), StreamConfig(rate_hz=RATE, error_poll_s=0.1))
    assert summary.ok and summary.exit_code == 0 and not summary.faults
    table = rig.arm.tables[0]
    start = min(table.item(n).address for n in ("Hardware Error Status", "Bus Watchdog"))
    polled = {p.id for _, p in rig.ser.packets()
              if p.instruction == 0x02 and p.params[0] | p.params[1] << 8 == start}
    assert polled == set(rig.arm.ids)  # every servo's watchdog was read, none had tripped


def test_a_transient_fault_is_retried_and_the_stream_completes():
    rig = _on_sim()
    rig.fault_soon("drop", 2, after=30, count=2)
    summary = stream(rig.arm, _wave(0.3), StreamConfig(rate_hz=RATE))
    assert summary.ok and summary.read_failures == 2
    assert any("servo ID 2" in n for n in summary.notes)


def test_clamps_are_counted_logged_and_never_exceeded(tmp_path):
    traj = _wave(0.3, amplitude=0.5, offset=np.array([0, 1.6, 0, 0, 0, 0]))
    rig = _on_sim(traj.q[0].clip(rig_lower := -1.75, 1.75))
    summary = stream(rig.arm, traj, StreamConfig(rate_hz=RATE, log_path=tmp_path / "l.csv"))
    assert rig_lower < 0 and summary.ok
    assert summary.clamps["shoulder_pitch"] > 0
    assert sum(v for k, v in summary.clamps.items() if k != "shoulder_pitch") == 0
    log = read_log(tmp_path / "l.csv")
    clamped_rows = [c for c in log["clamped"] if c]
    assert len(clamped_rows) == summary.clamps["shoulder_pitch"]
    assert set(clamped_rows) == {"shoulder_pitch"}
    _, q = _decoded(rig, rig.ser.sync_writes())
    assert q[:, 1].max() <= rig.arm.upper[1] + TICK
    assert "clamps" in summary.message and str(summary.clamps["shoulder_pitch"]) in summary.message


def test_interrupted_run_leaves_a_complete_log_and_the_end_state(tmp_path):
    rig = _on_sim(config=DriverConfig(end_state="limp"))
    calls = []

    def progress(phase, elapsed, total):  # noqa: ANN001, ANN202
        calls.append((phase, elapsed, total))
        if elapsed > 0.1:
            raise KeyboardInterrupt

    log_path = tmp_path / "log.csv"
    summary = stream(rig.arm, _wave(1.0), StreamConfig(rate_hz=RATE, log_path=log_path),
                     progress=progress)
    assert summary.stop_reason == "interrupted" and summary.exit_code == 130 and not summary.ok
    log = read_log(log_path)
    assert len(log["cycle"]) == summary.cycles == len(calls)
    assert list(log["cycle"]) == sorted(log["cycle"])
    assert not any(np.isnan(log["cmd_base_yaw"]))
    assert log_path.read_text().endswith("\n")
    assert all(rig.bus.servo(i).get("Torque Enable") == 0 for i in rig.arm.ids)
    assert calls[-1][2] == pytest.approx(1.0, abs=1e-3)


def test_feedback_every_k_cycles_and_summary_json(tmp_path):
    rig = _on_sim()
    summary = stream(rig.arm, _wave(0.2), StreamConfig(rate_hz=RATE, feedback_every=4,
                                                       log_path=tmp_path / "l.csv"))
    log = read_log(tmp_path / "l.csv")
    has = ~np.isnan(log["meas_base_yaw"])
    assert list(np.flatnonzero(has)) == [k for k in range(len(has)) if log["cycle"][k] % 4 == 0]
    d = json.loads(json.dumps(summary.to_dict()))
    assert d["ok"] and set(d["tracking_rms_rad"]) == set(NAMES)
    assert d["jitter_p99_ms"] >= d["jitter_p50_ms"] >= 0


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 30), st.integers(0, 2**31))
def test_cycle_sampler_equals_trajectory_at_time(n, seed):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.01, 0.3, n))
    traj = Trajectory.from_positions(t, rng.normal(size=(n, 6)), NAMES)
    sample = _PositionLookup(traj)
    for x in rng.uniform(t[0] - 0.2, t[-1] + 0.2, 50):
        np.testing.assert_allclose(sample(float(x)), traj.at_time(x)[0], atol=1e-12)


def test_sleep_until_sleeps_short_of_the_deadline_then_spins_to_it():
    now = [10.0]
    slept: list[float] = []

    def clock() -> float:
        now[0] += 1e-4  # each look at the clock takes 0.1 ms
        return now[0]

    def sleep(s: float) -> None:
        slept.append(s)
        now[0] += s

    at = sleep_until(10.05, 0.01, clock, sleep)
    assert slept == [pytest.approx(0.05 - 1e-4 - 0.01)]
    assert 10.05 <= at < 10.05 + 1e-4 and at == now[0]
    assert sleep_until(9.0, 0.01, clock, sleep) == now[0] and len(slept) == 1  # late: no wait


# -- budgets that fit long runs, deadlines that fit the port, replies matched ---------------

def _sim_rig(seed: int = 3, **kw):  # noqa: ANN003, ANN202
    return _on_sim(seed=seed, **kw)


def _long_wave(seconds: float) -> Trajectory:
    t = np.linspace(0.0, seconds, int(seconds * 10) + 1)
    q = 0.3 * np.sin(2 * np.pi * t[:, None] / 12 + np.arange(6) * 0.5)
    return Trajectory.from_positions(t, q - q[0], NAMES)


# Simulated seconds of the long runs below: 2000 cycles at 100 Hz, twenty of the budget's
# 1 s windows (what a longer run repeats), with about 240 late replies (40 combined ones).
LONG_S = 20.0


def test_a_long_stream_with_late_replies_runs_to_its_end_in_simulated_time():
    """20 simulated seconds at 100 Hz (2000 cycles, twenty of the budget's windows) with 2 % of
    the replies 25–35 ms late: the stream completes; each late reply costs its servo about
    one reading. The budget has no whole-run count, so a longer run at the same rate of
    faults ends the same way (the 30-minute run is in benchmarks/bench_long_run.py)."""
    from inbetween.drivers.virtual import Fault

    rig = _sim_rig(faults=[Fault("late", probability=0.02, delay_s=0.025, delay_max_s=0.035)])
    summary = stream(rig.arm, _long_wave(LONG_S), StreamConfig(rate_hz=100.0, spin_s=0.0))
    assert summary.ok and summary.cycles == LONG_S * 100 + 1, summary.message
    share = np.array(list(summary.failures_by_joint.values())) / summary.cycles
    assert np.all((share > 0.01) & (share < 0.06))
    assert max(summary.peak_failure_share.values()) < 0.2       # the window's limit
    assert max(summary.longest_outage_cycles.values()) < 9      # the in-a-row limit
    assert summary.read_failures > 100


@pytest.mark.parametrize("strategy", ["indirect", None])
def test_replies_exactly_30_ms_late_are_never_taken_and_each_costs_one_reading(strategy):
    """20 simulated seconds at 100 Hz with 2 % of the replies exactly three periods late:
    each lands in its own servo's slot of a later read, where only its Realtime Tick tells
    it from the answer. Every reading reported is that very request's answer (the
    emulator's truth), and the failed readings are about one per late reply (beside the
    rare reads that lose two replies at once). Sync Read of the indirect block, and the
    default (Fast Sync Read of it: a late combined reply costs every servo that reading)."""
    from stream_rig import check_readings

    from inbetween.drivers.virtual import Fault

    rig = _sim_rig(faults=[Fault("late", probability=0.02, delay_s=0.03)],
                   read_strategy=strategy)
    readings = check_readings(rig)
    late_at_prepare = rig.bus._uses[0]
    summary = stream(rig.arm, _long_wave(LONG_S), StreamConfig(rate_hz=100.0, spin_s=0.0))
    assert summary.ok and summary.cycles == LONG_S * 100 + 1, summary.message
    assert readings.wrong() == []
    stale = sum(fb.stale for fb, _ in readings.reads)
    late = rig.bus._uses[0] - late_at_prepare
    lost = sum(len(fb.missing_ids) for fb, _ in readings.reads)
    n_replies = 1 if strategy is None else 6     # replies to one read
    assert stale > 0.8 * late                    # nearly every late reply met a later read
    # one reading each (every servo's, if fast), beside the reads that lose two at once:
    # seeds 3-15 gave 1.05-1.25 readings per late reply
    assert lost < 1.35 * late * 6 / n_replies
    assert max(summary.longest_outage_cycles.values()) <= 2


@pytest.mark.parametrize("strategy", ["sync", "indirect", "fast_indirect"])
def test_a_servo_that_restarts_mid_stream_stops_it_naming_the_servo(strategy):
    """A brownout reboots servo 4 (torque off, its Realtime Tick from 0, an indirect
    mapping cleared): its answers still come, the stream stops on the restart within two
    reads and takes no reading of the cleared block."""
    rig = _sim_rig(read_strategy=strategy)
    reboot_at = rig.bus.clock.t + 1.0
    original = rig.bus.advance

    def advance() -> None:
        if rig.bus.clock.t >= reboot_at and not getattr(rig, "rebooted", False):
            rig.rebooted = True
            rig.bus.servo(4).reboot()
        original()

    rig.bus.advance = advance
    from stream_rig import check_readings

    readings = check_readings(rig)
    original_read = rig.arm.read_state

    def read_state(check: bool = False):  # noqa: ANN202
        rig.bus.advance()
        return original_read(check)

    rig.arm.read_state = read_state
    summary = stream(rig.arm, _long_wave(3.0), StreamConfig(rate_hz=100.0, spin_s=0.0))
    fault = summary.faults[0]
    assert fault.kind == "restarted" and fault.servo_id == 4, summary.message
    assert "servo ID 4 (joint wrist_roll) restarted" in fault.message
    stopped_at = rig.ser.sync_writes()[-1][0]
    assert 0 < stopped_at - reboot_at <= 0.03
    assert readings.wrong() == []


@pytest.mark.parametrize("rate_hz", [50.0, 100.0, 200.0])
def test_a_servo_that_goes_silent_is_stopped_on_within_100_ms(rate_hz):
    from inbetween.drivers.virtual import Fault

    clock_rig = _sim_rig()
    silent_at = clock_rig.bus.clock.t + 1.2345   # simulated s, anywhere in a cycle
    clock_rig.bus.inject(Fault("silent", servo_id=4, at_s=silent_at))
    summary = stream(clock_rig.arm, _long_wave(5.0), StreamConfig(rate_hz=rate_hz, spin_s=0.0))
    fault = summary.faults[0]
    assert fault.kind == "silent" and fault.servo_id == 4 and "did not answer" in fault.message
    stopped_at = clock_rig.ser.sync_writes()[-1][0]   # the last goal before the end state
    assert 0 < stopped_at - silent_at <= 0.1
    assert summary.longest_outage_s["wrist_roll"] <= 0.1 + 1 / rate_hz


def test_a_responder_that_answers_in_1_to_5_ms_streams_at_100_hz_without_a_retry():
    """The deadline is sized from the measured round trip (the SDK's 1 ms allowance would
    miss most of these replies)."""
    from inbetween.drivers.virtual import Fault

    # On a simulated clock: the replies' lateness is the fault's, not the machine's load.
    rig = _sim_rig(faults=[Fault("latency", delay_s=0.001, delay_max_s=0.005)], seed=2)
    rt = rig.arm.round_trip
    assert 4.0 < rt.rtt_p99_ms and rt.allowance_ms > 2 * 4.0
    summary = stream(rig.arm, _wave(1.5), StreamConfig(rate_hz=100.0, spin_s=0.0))
    assert summary.ok and summary.read_failures == 0, summary.message
    assert not [n for n in summary.notes if "retried" in n]


def test_late_replies_in_real_time_cost_readings_not_the_run():
    """The shorter real-time run of the long simulated one: 3 s at 100 Hz, 2 % of the
    replies 30 ms late; no reading reported is another request's."""
    from stream_rig import check_readings

    from inbetween.drivers.virtual import Fault

    # No watchdog: a loaded machine's scheduler may hold this process back for 100 ms (a
    # host stall, which the watchdog tests cover, not the point here).
    rig = make_rig(faults=[Fault("late", probability=0.02, delay_s=0.03)], seed=4,
                   config=DriverConfig(watchdog_s=0))
    readings = check_readings(rig)
    summary = stream(rig.arm, _long_wave(3.0), StreamConfig(rate_hz=100.0))
    assert summary.ok, summary.message
    share = np.array(list(summary.failures_by_joint.values())) / summary.cycles
    assert 0 < share.max() < 0.2 and max(summary.peak_failure_share.values()) <= 0.2
    assert readings.wrong() == []


STREAM_FAULTS = {
    "late": {"kind": "late"},
    "duplicate": {"kind": "duplicate"},
    "truncate": {"kind": "truncate"},
    "foreign": {"kind": "foreign"},
    "foreign length": {"kind": "foreign", "extra_bytes": 3},
}


@pytest.mark.parametrize("name", list(STREAM_FAULTS))
def test_no_wrong_goal_or_reading_under_replies_of_other_requests(tmp_path, name):
    """Prepare and a stream with 3 % of every servo's replies late (after its deadline),
    duplicated, truncated or foreign: the soft start begins where the servos truly rest and
    no goal jumps; every reading reported (and logged) is what the servos answered to that
    very request."""
    from stream_rig import assert_goals_safe, check_readings

    from inbetween.drivers.virtual import Fault

    start = np.array([0.4, -0.3, 0.2, -0.5, 0.3, -0.2])
    rig = _on_sim(start, prepare=False, seed=1, config=DriverConfig(watchdog_s=0),
                   faults=[Fault(probability=0.03, **STREAM_FAULTS[name])])
    rest = {i: rig.bus.servo(i).get("Present Position") for i in rig.arm.ids}
    readings = check_readings(rig)
    rig.arm.prepare()
    # A clip well within the joints' speeds: a goal step beyond them is the driver's doing.
    summary = stream(rig.arm, _wave(1.0, amplitude=0.1),
                     StreamConfig(rate_hz=RATE, log_path=tmp_path / "l.csv"))
    assert summary.ok, summary.message
    assert readings.wrong() == []
    assert sum(len(fb.missing_ids) for fb, _ in readings.reads) > 0
    assert assert_goals_safe(rig, rest) > 100
    log = read_log(tmp_path / "l.csv")
    meas = np.column_stack([log[f"meas_{j}"] for j in NAMES])
    logged = meas[~np.isnan(meas)]
    reported = np.concatenate([fb.position_rad[~np.isnan(fb.position_rad)]
                               for fb, _ in readings.reads[-len(log["cycle"]):]])
    assert logged.size and set(np.round(logged, 6)) <= set(np.round(reported, 6))


def test_an_alert_bit_with_a_clean_status_is_a_bad_reply_within_the_budget():
    from inbetween.drivers.virtual import Fault

    rig = _on_sim()
    rig.fault_soon("alert", 3, after=30, count=3)
    summary = stream(rig.arm, _wave(0.4), StreamConfig(rate_hz=RATE))
    # (an Alert bit on a write's status costs nothing: a write only looks at the error number)
    assert summary.ok and 1 <= summary.failures_by_joint["elbow_pitch"] <= 3, summary.message
    assert sum(summary.failures_by_joint.values()) == summary.failures_by_joint["elbow_pitch"]
    rig = _on_sim()
    rig.bus.inject(Fault("alert", servo_id=3, after_packets=rig.bus.packets_seen + 30))
    summary = stream(rig.arm, _wave(1.0), StreamConfig(rate_hz=RATE))
    fault = summary.faults[0]
    assert fault.servo_id == 3 and fault.kind == "status"
    assert "an Alert bit with a clean Hardware Error Status (a bad reply)" in fault.message


def test_one_tripped_watchdog_names_that_servo_only():
    rig = _on_sim(config=DriverConfig(watchdog_s=0.1))
    calls = []

    def progress(phase, elapsed, total):  # noqa: ANN001, ANN202
        calls.append(elapsed)
        if len(calls) == 20:
            rig.bus.servo(5).set("Bus Watchdog", 0xFF)   # what a tripped servo reads

    summary = stream(rig.arm, _wave(1.0), StreamConfig(rate_hz=RATE, error_poll_s=0.1),
                     progress=progress)
    assert [(f.kind, f.servo_id) for f in summary.faults] == [("watchdog", 5)]
