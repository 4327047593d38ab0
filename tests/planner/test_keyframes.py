"""planner.keyframes: a Clip validates itself (times, values, modes, easing, spans, poses and
weights) and against an arm (joints exist, keys and poses within the limits); messages name
the file, the place and the value."""

from __future__ import annotations

import math

import pytest
from clip_rig import REACH_LOOK, reach_look_clip
from clip_rig import TEST3 as ARM
from clip_rig import clip as _clip

from inbetween.planner.arm import Arm
from inbetween.planner.clipfile import loads_clip
from inbetween.planner.errors import PlannerError
from inbetween.planner.keyframes import (
    Clip,
    EffectorKey,
    EffectorTrack,
    Key,
    Pose,
    Track,
    WeightTrack,
)
from inbetween.planner.pipeline import clip_motion, plan


def test_a_key_outside_the_limits_names_track_key_value_and_limit():
    clip = _clip("[tracks.c]\nkeys = [[0, 0], [1, 150]]\n")
    with pytest.raises(PlannerError, match=r"t.toml: track c key 1 \(t=1 s\): 150.000 deg is outside"):
        plan(clip, ARM)



def test_unknown_joint_lists_the_arms_joints():
    clip = _clip("[tracks.z]\nkeys = [[0, 0]]\n")
    with pytest.raises(PlannerError, match="track z: arm test3 has no such joint; its joints are a, b, c"):
        plan(clip, ARM)


def test_pose_joints_are_checked_against_the_arm():
    clip = reach_look_clip()
    small = Arm.from_limits("small", ("a", "b", "c"), [-0.5, -3, -3], [0.5, 3, 3])
    with pytest.raises(PlannerError, match=r"rl.toml: pose reach a: 40.000 deg is outside the "
                                           r"joint's limits \[-28.648, 28.648\] deg"):
        clip_motion(clip, small)
    other = Arm.from_limits("other", ("a", "b"), [-3, -3], [3, 3])
    with pytest.raises(PlannerError, match="rl.toml: pose look c: arm other has no such joint"):
        clip_motion(clip, other)


@pytest.mark.parametrize(
    "text, message",
    [
        ('arm = "a"\n[tracks.j]\nkeys = [[0, 1], [0, 2]]', "track j key 1: time 0 s does not come after"),
        ('arm = "a"\n[tracks.j]\nkeys = [[0, nan]]', "track j key 0: value is not finite: nan"),
        ('arm = "a"\n[tracks.j]\nkeys = [[0, 1], { t = 1, deg = 2, mode = "spline" }]',
         "track j key 1: unknown mode 'spline'"),
        ('arm = "a"\n[tracks.j]\nkeys = [[0, 1], { t = 1, deg = 2, ease = "bouncy" }]',
         "track j key 1: unknown ease 'bouncy'"),
        ('arm = "a"\nduration_s = 0.5\n[tracks.j]\nkeys = [[0, 1], [1, 2]]', "ends before the last key"),
        ('arm = "a"\nfps = -1\n[tracks.j]\nkeys = [[0, 1]]', "fps: must be a positive number"),
        ('arm = "a"\n[tracks.j]\nkeys = [[0, 1], [2, 1]]\nspans = [{ from = 1, to = 3, ease = "quad_in" }]',
         "track j ease span 0: must satisfy"),
        ('arm = "a"', "the clip has no tracks"),
        ('arm = "a"\n[effector]\nsolve = "fast"\nkeys = [{ t = 0, xyz_m = [0, 0, 0] }]',
         "solve must be 'keys' or 'path'"),
    ],
)
def test_invalid_clips_name_the_file_the_place_and_the_value(text, message):
    with pytest.raises(PlannerError) as e:
        loads_clip(text, source="bad.toml")
    assert str(e.value).startswith("bad.toml: ")
    assert message in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "edit, message",
    [
        (("[weights.look]", "[weights.gaze]"), "rl.toml: weights gaze: no such pose [poses.gaze]; "
                                               "poses: reach, look"),
        (("[0, 0], [2, 0.5]", "[0, 0], [0, 0.5]"), "rl.toml: weights look key 1: time 0 s does not come"),
        (("[4, 1]]", "[4, 1.5]]"), "rl.toml: weights look key 2: weight 1.5 is outside [0, 1]"),
        (('mode = "bezier"', 'mode = "wobbly"'), "rl.toml: weights look: unknown mode 'wobbly'"),
        (("[tracks.c_free]", "[tracks.c]"), "rl.toml: track c: the joint is keyed by its own track and also blended by pose look ([weights.look]); remove one of them"),
    ],
)
def test_invalid_poses_and_weights_name_their_place(edit, message):
    text = REACH_LOOK.replace(*edit)
    if "[tracks.c]" not in text:
        text = text.replace("[tracks.c_free]\nkeys = [[0, 0], [1, 10]]\n", "")
    with pytest.raises(PlannerError) as e:
        loads_clip(text, source="rl.toml")
    assert message in str(e.value) and "\n" not in str(e.value)


def _clip_in_code(arm, **fields):
    return Clip(arm, source="c.toml", **fields)


def _track(joint="a", *times):
    return Track(joint, tuple(Key(t, 0.1 * i) for i, t in enumerate(times or (0.0, 1.0))))


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: _clip_in_code("x", tracks=(_track("a"), _track("a"))), "track a: the joint has two tracks"),
        (lambda: _clip_in_code("x", tracks=(Track("a", ()),)), "track a: has no keys"),
        (lambda: _clip_in_code("x", tracks=(_track("a", -0.5, 1.0),)), "track a key 0: time -0.5 s is before the clip's start"),
        (lambda: _clip_in_code("x", tracks=(Track("a", (Key(0.0, 0.0, tangent_out=math.inf),)),)),
         "track a key 0: tangent_out is not finite: inf"),
        (lambda: _clip_in_code("x", duration_s=math.nan, tracks=(_track(),)), "duration_s: must be a positive number"),
        (lambda: _clip_in_code("x", poses=(Pose("p", ()),), weights=(WeightTrack("p", (Key(0.0, 0.0),)),)),
         "pose p: names no joint"),
        (lambda: _clip_in_code("x", poses=(Pose("p", (("a", 1.0),)), Pose("p", (("b", 1.0),))),
                      weights=(WeightTrack("p", (Key(0.0, 0.0),)),)), "pose p: two poses have this name"),
        (lambda: _clip_in_code("x", poses=(Pose("p", (("a", 1.0),)),),
                      weights=(WeightTrack("p", (Key(0.0, 0.0),)), WeightTrack("p", (Key(0.0, 1.0),)))),
         "weights p: the pose has two weight tracks"),
        (lambda: _clip_in_code("x", effector=EffectorTrack((EffectorKey(0.0, (0.1, 0, 0.2), (0, 0, 0)),
                                                   EffectorKey(1.0, (0.2, 0, 0.2)))),
                      tracks=()), "effector key 1: either every effector key has rpy_deg or none has"),
        (lambda: _clip_in_code("x", tracks=(Track("a", (Key(0.0, 0.0), Key(1.0, 0.0)), mode="wobbly"),)),
         "track a: unknown mode 'wobbly'"),
    ],
)
def test_a_clip_built_in_code_is_validated_too(make, message):
    with pytest.raises(PlannerError) as e:
        make()
    assert str(e.value).startswith("c.toml: ") and message in str(e.value)
    assert "\n" not in str(e.value)


def test_derived_lengths_blended_joints_and_with_tracks():
    c = reach_look_clip()
    assert c.last_key_s == 4.0 and c.length_s == 4.0 and c.blended_joints == ("a", "b", "c")
    short = Clip("x", tracks=(_track("a", 0.0, 1.5),), duration_s=2.5)
    assert short.last_key_s == 1.5 and short.length_s == 2.5
    assert Clip("x", tracks=(_track("a", 0.0, 1.5),)).length_s == 1.5
    moved = short.with_tracks((_track("b", 0.0, 2.0),))
    assert [t.joint for t in moved.tracks] == ["b"] and moved.duration_s == 2.5
    with pytest.raises(PlannerError, match="duration_s: 2.5 s ends before the last key at 3 s"):
        short.with_tracks((_track("b", 0.0, 3.0),))  # validated again
