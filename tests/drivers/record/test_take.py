"""drivers.record on the virtual bus: a scripted hand moves the limp servos along a known
motion and the take must match it (the hand: test_hand.py; reducing takes: test_capture.py;
teach by poses: test_record_poses.py). The takes run on a simulated clock (the bus's, the
hand's, the driver's): what a sample holds and when does not depend on the machine's load;
the killed recorder is a real process in real time."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from record_rig import TICK_RAD, rig

from inbetween.drivers.errors import DriverError
from inbetween.drivers.record import RecordConfig, record_take
from inbetween.drivers.virtual import Fault, sway
from inbetween.models import load_arm
from inbetween.planner.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[3]


def motion_error(take: Trajectory, summary, hand, motion) -> np.ndarray:
    """|recorded − scripted| per sample and joint, rad, at the samples' bus times."""
    q_true = motion(take.t + summary.t0_s - hand.start_s)[0]
    return np.abs(take.q - q_true)


# -- takes --------------------------------------------------------------------------------


def test_take_of_a_known_motion_is_complete_and_matches_it(desk6, tmp_path):
    arm, _ = desk6
    motion = sway(arm, period_s=1.5)
    bus, hand, drv = rig(desk6, motion, sim_clock=True)
    rate, duration = 200.0, 0.6
    s = record_take(drv, tmp_path / "take.csv", RecordConfig(rate_hz=rate, duration_s=duration))
    assert s.ok and s.stop_reason == "completed" and s.exit_code == 0
    take = Trajectory.load_csv(tmp_path / "take.csv")
    assert take.joint_names == arm.joint_names
    assert take.t.shape[0] == s.samples
    assert s.samples + s.missed_deadlines + s.skipped_samples == int(duration * rate) + 1
    # every sample on the deadline grid (within the read's own jitter)
    k = np.rint(take.t * rate)
    assert np.all(np.abs(take.t - k / rate) < 0.5 / rate)
    err = motion_error(take, s, hand, motion)
    # tick rounding plus the motion during the time between the clock read and the bus
    assert np.median(err) < TICK_RAD
    assert np.percentile(err, 95) < 4 * TICK_RAD
    assert np.ptp(take.q, axis=0).max() > 0.1  # it moved
    # the arm is limp: a hand can move it
    assert all(bus.servo(i).get("Torque Enable") == 0 for i in drv.ids)


def test_interrupted_take_keeps_every_finished_sample(desk6, tmp_path):
    arm, _ = desk6
    inner = sway(arm, period_s=1.5)
    cut_s = 0.6   # after the setup (prepare), however a loaded machine stretches it

    def motion(t):  # Ctrl-C arrives while a read is under way
        if t[0] > cut_s:
            raise KeyboardInterrupt
        return inner(t)

    bus, hand, drv = rig(desk6, motion, sim_clock=True)
    s = record_take(drv, tmp_path / "take.csv", RecordConfig(rate_hz=200.0, duration_s=2.0))
    assert s.stop_reason == "interrupted" and s.exit_code == 130 and not s.ok
    take = Trajectory.load_csv(tmp_path / "take.csv")
    assert take.t.shape[0] == s.samples
    cut_take = cut_s - (s.t0_s - hand.start_s)   # the cut in the take's time
    # every sample up to the one being read when the interrupt came
    assert take.t[-1] <= cut_take and take.t[-1] > cut_take - 2 / 200.0
    assert s.samples + s.missed_deadlines >= math.floor(cut_take * 200.0)
    assert np.median(motion_error(take, s, hand, inner)) < TICK_RAD


def test_killed_recorder_leaves_a_readable_take(tmp_path):
    """A hard crash (SIGKILL, nothing closed) loses at most the samples since the last
    flush (``flush_s`` of them, 10 at 200 Hz): the file holds whole rows, every sample the
    recorder had told of but those. The recorder prints each sample's time as it takes it;
    it is stopped (SIGSTOP) before it is killed, so what it told and what is on disk are of
    the same moment, however slowly a busy machine ran it."""
    out = tmp_path / "take.csv"
    script = (
        "from inbetween.record import record\n"
        "from inbetween.drivers.record import RecordConfig\n"
        "from inbetween.models import load_arm, load_hardware_map\n"
        "arm, hw = load_arm('omx4'), load_hardware_map('omx4')\n"
        f"record({str(out)!r}, hw, arm, config=RecordConfig(rate_hz=200, duration_s=20,"
        " flush_s=0.05), progress=lambda t, total: print(repr(t), flush=True))\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True,
                            cwd=ROOT)
    told: list[float] = []   # the time of each sample taken, s, in the take's time

    def tell(line: str) -> None:
        t = float(line)
        if t > 0 and (not told or t != told[-1]):   # (a skipped sample repeats the last)
            told.append(t)

    try:
        for line in proc.stdout:
            tell(line)
            if len(told) >= 65:   # some flushes in, and a part of the next interval
                break
        os.kill(proc.pid, signal.SIGSTOP)
        os.waitpid(proc.pid, os.WUNTRACED)   # stopped: the file is as the kill finds it
        take = Trajectory.load_csv(out)       # readable: whole rows only
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        for line in proc.stdout.read().splitlines():   # what it told before it stopped
            tell(line)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
    assert take.joint_names == load_arm("omx4").joint_names
    on_disk = take.t.shape[0]
    flush_every = 10   # rows: 0.05 s at 200 Hz
    # a flush every 10 rows: all of them but the last, unflushed ones; none it had not taken
    # (the last row may be one it wrote and had not yet told)
    assert len(told) - flush_every < on_disk <= len(told) + 1
    assert on_disk % flush_every == 0
    np.testing.assert_allclose(take.t, told[:on_disk], atol=1e-6)


def test_read_failures_are_retried_within_the_sample(desk6, tmp_path):
    arm, _ = desk6
    bus, hand, drv = rig(desk6, sway(arm), sim_clock=True)
    samples = []

    def stop():  # ten samples into the take, two of servo 3's replies get lost
        samples.append(1)
        if len(samples) == 10:
            bus.inject(Fault("drop", servo_id=3, count=2))
        return False

    s = record_take(drv, tmp_path / "take.csv", RecordConfig(rate_hz=200.0, duration_s=0.3),
                    stop=stop)
    assert s.ok and s.read_failures >= 2 and s.skipped_samples == 0
    assert s.samples + s.missed_deadlines == 61


def test_vanishing_servo_stops_the_take_and_keeps_the_data(desk6, tmp_path):
    arm, _ = desk6
    bus, hand, drv = rig(desk6, sway(arm), sim_clock=True)
    samples = []

    def stop():  # noqa: ANN202  (40 samples in: after the setup, however long it took)
        samples.append(1)
        if len(samples) == 40:
            bus.inject(Fault("silent", servo_id=5))
        return False

    s = record_take(drv, tmp_path / "take.csv", RecordConfig(rate_hz=200.0, duration_s=3.0),
                    stop=stop)
    assert s.stop_reason == "fault" and s.exit_code == 1 and not s.ok
    assert s.fault_servo_id == 5
    assert "servo ID 5 (joint wrist_pitch) stopped answering" in s.message
    assert "\n" not in s.message and "kept" in s.message
    take = Trajectory.load_csv(tmp_path / "take.csv")
    # every sample before the servo went silent is kept, and none after: the 40th is at
    # least 39 periods in; a busy machine's stalls move it on only by deadlines counted as
    # missed (and a read started up to two periods late before any is counted)
    assert take.t.shape[0] == s.samples == 40
    assert 39 / 200.0 <= take.t[-1] < (41 + s.missed_deadlines) / 200.0


def test_rare_failures_over_a_take_never_add_up_to_its_end(desk6, tmp_path):
    """The budget is the stream's: 3 % of the replies late (one lost sample now and then,
    far more than the old whole-take count of 50 over a long take) cost samples, never the
    take; the summary says how many per joint and the longest outage."""
    arm, _ = desk6
    bus, hand, drv = rig(desk6, sway(arm), sim_clock=True)
    bus.inject(Fault("late", probability=0.03, delay_s=0.03))
    s = record_take(drv, tmp_path / "take.csv",
                    RecordConfig(rate_hz=100.0, duration_s=2.0, retries=0))
    assert s.ok, s.message
    lost = sum(s.failures_by_joint.values())
    assert lost > 0 and s.read_failures >= s.skipped_samples > 0
    assert set(s.longest_outage_s) == set(arm.joint_names)
    assert max(s.longest_outage_s.values()) > 0   # (s: a loaded machine's stalls stretch it)


def test_a_servo_whose_readings_keep_failing_ends_the_take_within_the_outage(desk6, tmp_path):
    """A servo that answers pings but whose every read reply is corrupt: 9 samples in a
    row lost at 100 Hz (within a 100 ms outage allowed) end the take, naming it; the
    samples stay."""
    arm, _ = desk6
    bus, hand, drv = rig(desk6, sway(arm), sim_clock=True)
    drv.silent_ids = lambda: ()   # its pings (truncated too here) would name it at once
    samples = []

    def stop():  # noqa: ANN202
        samples.append(1)
        if len(samples) == 20:
            bus.inject(Fault("truncate", servo_id=2, keep_bytes=9))
        return False

    s = record_take(drv, tmp_path / "take.csv",
                    RecordConfig(rate_hz=100.0, duration_s=3.0, retries=1, max_outage_s=0.1),
                    stop=stop)
    assert s.stop_reason == "fault" and s.fault_servo_id == 2, s.message
    assert "servo ID 2 (joint shoulder_pitch)" in s.fault and "9 samples in a row lost" in s.fault
    assert s.failures_by_joint["shoulder_pitch"] == 9
    assert Trajectory.load_csv(tmp_path / "take.csv").t.shape[0] == s.samples >= 19


def test_record_config_refuses_bad_values():
    with pytest.raises(DriverError, match="rate_hz"):
        RecordConfig(rate_hz=0)
    with pytest.raises(DriverError, match="duration_s"):
        RecordConfig(duration_s=-1)
