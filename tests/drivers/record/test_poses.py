"""drivers.record._poses on the virtual bus: a scripted hand holds poses between injected
capture events; the poses become the keys of an ordinary clip."""

from __future__ import annotations

import numpy as np
from record_rig import TICK_RAD, rig

from inbetween.drivers.record import record_poses
from inbetween.drivers.virtual import Fault
from inbetween.planner import load_clip, plan
from inbetween.planner.trajectory import Trajectory


def test_teach_by_poses_with_injected_events(desk6, tmp_path):
    arm, _ = desk6
    bus, hand, drv = rig(desk6)
    rng = np.random.default_rng(7)
    poses = [arm.home + rng.uniform(-0.4, 0.4, 6) for _ in range(3)]
    bad = arm.home.copy()
    bad[2] = arm.upper[2] + 0.2   # pushed past the elbow's limit: refused, not clamped
    said: list[str] = []

    def events():
        for k, pose in enumerate(poses):
            hand.hold(pose)
            yield ""
            if k == 0:
                yield "what"
                hand.hold(bad)
                yield "c"
        yield "q"
        hand.hold(arm.home)
        yield ""   # after q: never read

    times = iter([10.0, 11.0, 12.5, 14.0])
    r = record_poses(drv, events(), clip_arm="desk6", path=tmp_path / "poses.toml",
                     take_path=tmp_path / "poses.csv", say=said.append,
                     clock=lambda: next(times))
    assert r.ok and r.stop_reason == "finished" and r.exit_code == 0
    assert r.times_s == (0.0, 2.5, 4.0)   # the refused capture took 11.0
    assert len(r.rejected) == 1 and "elbow_pitch" in r.rejected[0]
    assert "outside its limits" in r.rejected[0]
    assert any("unknown command" in line for line in said)
    np.testing.assert_allclose(r.poses_rad, poses, atol=TICK_RAD / 2 + 1e-12)
    clip = load_clip(tmp_path / "poses.toml")
    assert [t.joint for t in clip.tracks] == list(arm.joint_names)
    for c, track in enumerate(clip.tracks):
        assert [k.time_s for k in track.keys] == [0.0, 2.5, 4.0]
        np.testing.assert_allclose([k.value for k in track.keys], r.poses_rad[:, c], atol=1e-9)
    traj = plan(clip, arm)   # an ordinary clip: it plans, through every pose
    for t, pose in zip(r.times_s, r.poses_rad, strict=True):
        np.testing.assert_allclose(traj.at_time(t)[0], pose, atol=1e-9)
    take = Trajectory.load_csv(tmp_path / "poses.csv")
    np.testing.assert_allclose(take.t, r.times_s)


def test_poses_interrupted_keep_the_poses_so_far(desk6, tmp_path):
    arm, _ = desk6
    bus, hand, drv = rig(desk6)

    def events():
        yield ""
        hand.hold(arm.home + 0.1)
        yield ""
        raise KeyboardInterrupt

    r = record_poses(drv, events(), clip_arm="desk6", path=tmp_path / "p.toml")
    assert r.stop_reason == "interrupted" and r.exit_code == 130
    assert len(r.times_s) == 2 and load_clip(tmp_path / "p.toml").tracks[0].keys[1].time_s >= 0


def test_poses_with_a_vanished_servo_say_which(desk6):
    arm, _ = desk6
    bus, hand, drv = rig(desk6)
    bus.inject(Fault("silent", servo_id=2))
    r = record_poses(drv, iter(["", "q"]), clip_arm="desk6")
    assert r.stop_reason == "fault" and r.clip is None and "servo ID 2" in r.message
