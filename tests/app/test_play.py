"""inbetween.play on the virtual bus: scan, prepare, stream, the progress bar, and play --sim's
coupling to MuJoCo (the ``inbetween play`` / ``scan`` commands: tests/planner/test_cli_servos.py)."""

from __future__ import annotations

import json

import numpy as np
from stream_rig import SimClock, on_sim_clock

import inbetween.play as play_module
from inbetween.drivers.dynamixel import DriverConfig, scan
from inbetween.drivers.stream import StreamConfig, read_log
from inbetween.drivers.virtual import virtual_serial
from inbetween.models import load_arm, load_hardware_map
from inbetween.planner.trajectory import Trajectory
from inbetween.play import play, progress_bar


def test_play_on_the_virtual_bus_scans_prepares_and_streams(tmp_path):
    hw, arm = load_hardware_map("desk6"), load_arm("desk6")
    t = np.linspace(0, 0.3, 31)
    traj = Trajectory.from_positions(t, arm.home + 0.05 * np.sin(10 * t)[:, None], arm.joint_names)
    calls = []
    result = play(traj, hw, arm, driver_config=DriverConfig(end_state="limp"),
                  stream_config=StreamConfig(rate_hz=200, log_path=tmp_path / "l.csv"),
                  progress=lambda *a: calls.append(a))
    assert result.ok and result.exit_code == 0 and result.scan.ok
    assert result.summary.cycles == len(read_log(tmp_path / "l.csv")["cycle"]) == len(calls)
    assert json.loads(json.dumps(result.to_dict()))["stream"]["end_state"] == "limp"


def test_scan_compares_with_the_map():
    hw, arm = load_hardware_map("desk6"), load_arm("desk6")
    result = scan(virtual_serial(hw, arm), ids=range(1, 9), hardware=hw)
    assert result.ok and [s.id for s in result.found] == [1, 2, 3, 4, 5, 6]
    other = scan(virtual_serial(hw, arm), ids=range(1, 9), hardware=load_hardware_map("omx4"))
    assert not other.ok and set(other.unexpected) == {1, 2, 3, 4, 5, 6}


def test_progress_bar_draws_one_line(tmp_path):
    out = (tmp_path / "bar.txt").open("w+")
    draw = progress_bar(out, width=10)
    for k in range(11):
        draw("clip", k * 0.1, 1.0)
    out.seek(0)
    text = out.read()
    assert text.endswith("\n") and "[##########]" in text and "1.00/1.00 s" in text


def test_play_with_sim_reads_back_the_mujoco_arm_following_the_plan(tmp_path, monkeypatch):
    """What ``inbetween play --sim`` runs: the bus with wire timing, coupled to MuJoCo desk6.
    Bus times come from the instructions' end on the wire and from reads in between; the
    plant must take all of them (it once stepped half a step past one and refused the next).
    On a simulated clock (the bus's, the driver's and the stream's): every cycle is on time
    however busy the machine, so each of the 81 clip samples is streamed and read back."""
    clock = SimClock()
    monkeypatch.setattr(play_module, "virtual_serial", on_sim_clock(clock, virtual_serial))
    hw, arm = load_hardware_map("desk6"), load_arm("desk6")
    t = np.linspace(0.0, 0.8, 81)
    wave = np.sin(np.pi * t / 0.8)[:, None] ** 2 * np.radians([15, 10, -15, 20, 15, 20])
    traj = Trajectory.from_positions(t, arm.home + wave, arm.joint_names)
    log = tmp_path / "sim.csv"
    # Half speed to the first pose: at full speed the shoulder, sagged while torque was off,
    # reaches the clip 4-5 degrees behind (more the longer prepare took), too close to 5.
    result = play(traj, hw, arm, sim=True,
                  stream_config=StreamConfig(rate_hz=100, log_path=log,
                                             soft_start_speed_fraction=0.5),
                  clock=clock, sleep=clock.sleep)
    assert result.ok, result.message
    assert result.summary.missed_deadlines == 0
    rows = read_log(log)
    clip = np.asarray(rows["phase"]) == "clip"
    assert clip.sum() == 81
    for name in arm.joint_names:
        cmd = np.asarray(rows[f"cmd_{name}"])[clip]
        meas = np.asarray(rows[f"meas_{name}"])[clip]
        assert np.all(np.isfinite(meas))
        # Each read follows its goal at once, so the arm is behind by about a cycle's motion,
        # plus its sag under gravity (the shoulder's, at first, from the torque-off setup).
        err = np.abs(meas - cmd)
        assert err.max() < np.radians(5) and err.mean() < np.radians(2.5), (name, err.max())
    moved = np.ptp(np.asarray(rows["meas_elbow_pitch"])[clip])
    assert moved > np.radians(12)   # the physics really moved the arm
