"""planner.retarget: Cartesian clips re-solved on the other built-in arm (compared by FK of
both plans along the path), unreachable keys reported, joint clips through a name map with
the limits checked."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from inbetween.models import load_arm
from inbetween.planner import (
    Clip,
    EffectorKey,
    EffectorTrack,
    Key,
    PlannerError,
    Track,
    load_clip,
    plan,
)
from inbetween.planner.clipfile import dumps_clip, loads_clip
from inbetween.planner.retarget import load_joint_map, retarget
from inbetween.planner.rotations import matrix_from_rpy

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
OMX_AXIS, DESK_AXIS = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)   # each arm's tool axis in its ee frame


@pytest.fixture(scope="module")
def arms():
    return load_arm("omx4"), load_arm("desk6")


def tool(arm, q, axis):
    """Tool points (n, 3) m and tool axes (n, 3) of ``arm`` at joint angles ``q (n, joints)``."""
    world_from_ee = arm.chain.fk(q)
    return world_from_ee[:, :3, 3], world_from_ee[:, :3, :3] @ np.asarray(axis)


def pitch_deg(axis: np.ndarray) -> np.ndarray:
    return np.degrees(np.arcsin(np.clip(axis[..., 2], -1, 1)))


def test_cartesian_clip_traces_the_same_path_on_both_arms(arms):
    omx, desk = arms
    clip = load_clip(EXAMPLES / "retarget_omx4.toml")
    r = retarget(clip, desk, source_tool_axis_ee=OMX_AXIS, tool_axis_ee=DESK_AXIS)
    assert r.ok and r.problems() == [] and r.task == "position+pitch"
    assert r.clip.arm == "desk6" and "desk6" in r.clip.source
    assert len(r.keys) == len(clip.effector.keys)
    a, b = plan(clip, omx), plan(r.clip, desk)
    np.testing.assert_allclose(a.t, b.t)
    p_omx, ax_omx = tool(omx, a.q, OMX_AXIS)
    p_desk, ax_desk = tool(desk, b.q, DESK_AXIS)
    # the same end-effector path, along the whole dense path (IK tolerance 1e-5 m a pose)
    assert np.max(np.linalg.norm(p_omx - p_desk, axis=1)) < 1e-4
    # at the keys the tools point the same way (the pitch task; each arm measures it in the
    # vertical plane through its own first joint: omx4's sits 12 mm forward of desk6's)
    frame = np.rint(np.array([k.time_s for k in clip.effector.keys]) * clip.fps).astype(int)
    np.testing.assert_allclose(pitch_deg(ax_omx[frame]), pitch_deg(ax_desk[frame]), atol=0.25)
    np.testing.assert_allclose(pitch_deg(ax_omx[frame]), [-30, -60, -75, -60, -30], atol=0.05)
    # and back again: the round trip gives the original key orientations
    back = retarget(r.clip, omx, source_tool_axis_ee=DESK_AXIS, tool_axis_ee=OMX_AXIS)
    assert back.ok
    for k0, k1 in zip(clip.effector.keys, back.clip.effector.keys, strict=True):
        np.testing.assert_allclose(matrix_from_rpy(np.array(k1.rpy)),
                                   matrix_from_rpy(np.array(k0.rpy)), atol=1e-12)
        assert k1.position_m == k0.position_m


def test_full_pose_clip_gets_a_task_the_4_joint_arm_can_do_and_reports_unreachable_keys(arms):
    omx, _ = arms
    clip = load_clip(EXAMPLES / "pick_place.toml")
    r = retarget(clip, omx, tool_axis_ee=OMX_AXIS)
    assert r.task == "position+pitch" and "became 'position+pitch'" in r.notes[0]
    assert r.clip.effector.task == "position+pitch"
    assert r.keys[0].reachable  # the home-ish start is in reach
    bad = r.unreachable
    assert bad and not r.ok and len(r.problems()) == len(bad)
    for k, line in zip(bad, r.problems(), strict=True):
        assert k.position_error_m > 1e-5 or k.rotation_error_rad > 1e-5
        assert f"effector key {k.index} (t={k.time_s:g} s)" in line and "short" in line
        assert "\n" not in line
    with pytest.raises(PlannerError, match=r"effector (key|path)"):
        plan(r.clip, omx)  # plan refuses what retarget reported
    # an explicit task wins
    assert retarget(clip, omx, task="position").task == "position"


def test_a_key_beyond_reach_is_out_of_reach_by_its_distance(arms):
    omx, desk = arms
    keys = (EffectorKey(0.0, (0.20, 0.0, 0.20)), EffectorKey(1.0, (0.60, 0.0, 0.20)),
            EffectorKey(2.0, (0.20, 0.05, 0.15)))
    clip = Clip(arm="desk6", effector=EffectorTrack(keys=keys, task="position"))
    r = retarget(clip, omx)
    assert [k.reachable for k in r.keys] == [True, False, True]
    far = r.keys[1]
    assert far.reason == "out_of_reach"
    # omx4's reach from its shoulder is 0.130 + 0.124 + 0.126 m (+0.024 offset): well short
    shoulder = np.array([0.012, 0.0, 0.1065])
    assert far.position_error_m > np.linalg.norm(np.array(far.target_m) - shoulder) - 0.41


def test_workspace_offset_and_scale_move_the_targets(arms):
    omx, desk = arms
    keys = (EffectorKey(0.0, (0.30, 0.0, 0.30)), EffectorKey(1.0, (0.40, 0.10, 0.20)))
    clip = Clip(arm="desk6", effector=EffectorTrack(keys=keys, task="position", solve="path"))
    assert not retarget(clip, omx).ok
    r = retarget(clip, omx, scale=0.5, offset_m=(0.05, 0.0, 0.05))
    np.testing.assert_allclose([k.target_m for k in r.keys], [[0.2, 0, 0.2], [0.25, 0.05, 0.15]],
                               atol=1e-12)
    assert r.ok
    traj = plan(r.clip, omx)
    p, _ = tool(omx, traj.q[[0, -1]], OMX_AXIS)
    np.testing.assert_allclose(p, [[0.2, 0, 0.2], [0.25, 0.05, 0.15]], atol=1e-4)
    with pytest.raises(PlannerError, match="scale"):
        retarget(clip, omx, scale=0.0)
    with pytest.raises(PlannerError, match="offset_m"):
        retarget(clip, omx, offset_m=(0.0, 1.0))


def test_retargeted_clip_survives_the_clip_file(arms):
    _, desk = arms
    r = retarget(load_clip(EXAMPLES / "retarget_omx4.toml"), desk,
                 source_tool_axis_ee=OMX_AXIS, tool_axis_ee=DESK_AXIS)
    again = loads_clip(dumps_clip(r.clip))
    assert again.arm == "desk6"
    np.testing.assert_allclose(plan(again, desk).q, plan(r.clip, desk).q, atol=1e-6)


# -- joint clips --------------------------------------------------------------------------


def joint_clip(values_deg: dict[str, list[float]]) -> Clip:
    tracks = tuple(Track(j, tuple(Key(float(i), math.radians(v)) for i, v in enumerate(vals)))
                   for j, vals in values_deg.items())
    return Clip(arm="desk6", tracks=tracks, source="test.toml")


def test_joint_clip_through_a_name_map_plays_the_same_angles(arms):
    omx, desk = arms
    clip = joint_clip({"base_yaw": [0, 30, -20], "shoulder_pitch": [0, -30, 10],
                       "elbow_pitch": [10, 40, 0], "tool_roll": [0, 90, 0]})
    with pytest.raises(PlannerError, match=r"track tool_roll: arm omx4 has no joint 'tool_roll'"):
        retarget(clip, omx)
    r = retarget(clip, omx, joint_map={"tool_roll": ""})
    assert r.ok and r.dropped == ("tool_roll",) and r.task is None
    assert r.joint_map == {"base_yaw": "base_yaw", "shoulder_pitch": "shoulder_pitch",
                           "elbow_pitch": "elbow_pitch"}
    a, b = plan(clip, desk), plan(r.clip, omx)
    for j in r.joint_map.values():
        np.testing.assert_allclose(b.q[:, omx.index(j)], a.q[:, desk.index(j)], atol=1e-12)
    # a renaming map: the elbow's keys drive omx4's wrist
    r2 = retarget(clip, omx, joint_map={"elbow_pitch": "wrist_pitch", "tool_roll": None})
    b2 = plan(r2.clip, omx)
    np.testing.assert_allclose(b2.q[:, omx.index("wrist_pitch")], a.q[:, desk.index("elbow_pitch")],
                               atol=1e-12)


def test_a_key_outside_the_new_limits_is_an_error_naming_track_key_and_limit(arms):
    omx, desk = arms
    wave = load_clip(EXAMPLES / "wave.toml")   # its keys fit omx4's limits too
    r = retarget(wave, omx)
    assert r.ok and r.clip.arm == "omx4"
    assert plan(r.clip, omx).q.shape[1] == omx.n_joints
    deep = joint_clip({"shoulder_pitch": [0, 10], "elbow_pitch": [0, 30, -60]})  # desk6: fine
    plan(deep, desk)
    with pytest.raises(PlannerError) as e:
        retarget(deep, omx)   # omx4's elbow stops at -54 deg
    msg = str(e.value)
    assert msg.startswith("test.toml: track elbow_pitch key 2 (t=2 s): -60.000 deg is outside "
                          "arm omx4's limits of elbow_pitch [-54.000, 79.183] deg")
    assert "\n" not in msg
    mapped = joint_clip({"elbow_pitch": [0, 130]})
    with pytest.raises(PlannerError, match=r"track elbow_pitch -> wrist_pitch key 1 .* 130\.000 "
                                           r"deg is outside arm omx4's limits of wrist_pitch"):
        retarget(mapped, omx, joint_map={"elbow_pitch": "wrist_pitch"})


def test_bad_maps_are_refused(arms, tmp_path):
    omx, _ = arms
    clip = joint_clip({"base_yaw": [0, 10], "elbow_pitch": [0, 10]})
    with pytest.raises(PlannerError, match="track elbow_pitch -> base_yaw: track base_yaw is "
                                           "mapped to base_yaw too"):
        retarget(clip, omx, joint_map={"elbow_pitch": "base_yaw"})
    with pytest.raises(PlannerError, match="the clip has no track 'wrist'"):
        retarget(clip, omx, joint_map={"wrist": "wrist_pitch"})
    with pytest.raises(PlannerError, match="need an effector track"):
        retarget(clip, omx, task="position")
    path = tmp_path / "map.toml"
    path.write_text('[joints]\nelbow_pitch = "wrist_pitch"\nbase_yaw = ""\n')
    assert load_joint_map(path) == {"elbow_pitch": "wrist_pitch", "base_yaw": None}
    r = retarget(clip, omx, joint_map=load_joint_map(path))
    assert [t.joint for t in r.clip.tracks] == ["wrist_pitch"] and r.dropped == ("base_yaw",)
    path.write_text("[joints]\nelbow_pitch = 3\n")
    with pytest.raises(PlannerError, match="joints elbow_pitch: expected a joint name"):
        load_joint_map(path)
    path.write_text("elbow_pitch = 'x'\n")
    with pytest.raises(PlannerError, match="one table"):
        load_joint_map(path)
    with pytest.raises(PlannerError, match="no such joint map"):
        load_joint_map(tmp_path / "missing.toml")
