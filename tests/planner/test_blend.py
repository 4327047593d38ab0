"""planner.blend: layers, crossfades and loops: formulas, derivatives against finite
differences, continuity (position and velocity) at every join, errors. Pose blending is
tested in test_pose_blend.py."""

from __future__ import annotations

import math

import numpy as np
import pytest
from clip_rig import ARM3 as ARM
from clip_rig import assert_continuous, fd_check

from inbetween.planner.blend import additive_layer, crossfade, loop_motion, ramp, to_trajectory
from inbetween.planner.clipfile import dumps_clip, loads_clip
from inbetween.planner.errors import PlannerError
from inbetween.planner.keyframes import Clip, Key, Pose, Track, WeightTrack
from inbetween.planner.pipeline import clip_motion


def two_clips():
    wave = loads_clip('arm = "arm3"\n[tracks.a]\nkeys = [[0, 0], [1, 30], [2, -20], [3, 10]]\n'
                      '[tracks.b]\nkeys = [[0, 0], [3, 45]]\n', source="a.toml")
    reach = loads_clip('arm = "arm3"\n[tracks.a]\nkeys = [[0, 50], [2, 0]]\n'
                       '[tracks.c]\nkeys = [[0, 0], [1, -40], [2.5, 20]]\n', source="b.toml")
    return clip_motion(wave, ARM), clip_motion(reach, ARM)


# -- looping weights -------------------------------------------------------------------------


def test_a_looping_weight_clip_round_trips():
    clip = Clip(arm="arm3", loop=True, duration_s=2.0, poses=(Pose("p", (("a", 1.0),)),),
                weights=(WeightTrack("p", (Key(0.0, 0.0), Key(1.0, 1.0, ease="smoothstep"))),))
    back = loads_clip(dumps_clip(clip))
    assert back.weights == clip.weights and back.loop
    looped = loop_motion(clip_motion(back, ARM), n_loops=3)
    for k in (1, 2):
        assert_continuous(looped, 2.0 * k)


# -- layers, crossfades, loops ------------------------------------------------------------------


def test_additive_layer_adds_a_faded_wave():
    base, wave = two_clips()
    fade = ramp(0.5, 1.5, "smoothstep")
    layered = additive_layer(base, wave, fade, start_s=0.25, reference=np.zeros(3))
    assert layered.duration_s == max(base.duration_s, 0.25 + wave.duration_s)
    t = np.linspace(0, 3.5, 71)
    b, l_ = base.sample(t)[0], wave.sample(t - 0.25)[0]
    w = fade(t)[0][:, None]
    np.testing.assert_allclose(layered.sample(t)[0], b + w * l_, atol=1e-12)
    fd_check(layered, np.linspace(0.03, 3.4, 50))
    for t_join in (0.5, 1.5):
        assert_continuous(layered, t_join)
    constant = additive_layer(base, wave, 0.5)
    np.testing.assert_allclose(constant.sample(t)[0], b + 0.5 * wave.sample(t)[0], atol=1e-12)
    with pytest.raises(PlannerError, match="reference has 2 angles for 3 joints"):
        additive_layer(base, wave, reference=[0, 0])


@pytest.mark.parametrize("ease", ["smoothstep", "smootherstep", "sine_in_out"])
def test_crossfade_is_continuous_in_position_and_velocity(ease):
    a, b = two_clips()
    fade = crossfade(a, b, 1.0, ease=ease)
    assert fade.start_s == pytest.approx(2.0) and fade.duration_s == pytest.approx(4.5)
    t = np.linspace(0, 4.5, 91)
    q = fade.sample(t)[0]
    before, after = t <= 2.0, t >= 3.0
    np.testing.assert_allclose(q[before], a.sample(t[before])[0], atol=1e-12)
    np.testing.assert_allclose(q[after], b.sample(t[after] - 2.0)[0], atol=1e-12)
    for t_join in (2.0, 3.0):
        assert_continuous(fade, t_join)
    fd_check(fade, np.linspace(0.02, 4.4, 60))
    if ease == "smootherstep":
        # C2: the fade adds no acceleration jump; the clips' own (Catmull-Rom keys are C1)
        # pass through: a's key at 2 s where w = 0, b's key at its 1 s where w = 1.
        e = 1e-7
        qdd = fade.sample(np.array([2.0 - e, 2.0 + e, 3.0 - e, 3.0 + e]))[2]
        qa = a.sample(np.array([2.0 - e, 2.0 + e]))[2]
        qb = b.sample(np.array([1.0 - e, 1.0 + e]))[2]
        np.testing.assert_allclose(qdd[1] - qdd[0], qa[1] - qa[0], atol=1e-4)
        np.testing.assert_allclose(qdd[3] - qdd[2], qb[1] - qb[0], atol=1e-4)


def test_crossfade_velocity_includes_the_weight_term():
    """The w'(b − a) term: a fade between two still poses still moves."""
    hold_a = clip_motion(loads_clip('arm = "arm3"\n[tracks.a]\nkeys = [[0, 0], [1, 0]]\n'), ARM)
    hold_b = clip_motion(loads_clip('arm = "arm3"\n[tracks.a]\nkeys = [[0, 1], [1, 1]]\n'), ARM)
    fade = crossfade(hold_a, hold_b, 2.0, start_s=0.0, ease="smoothstep")
    _, qd, _ = fade.sample(np.array([1.0]))
    assert qd[0, 0] == pytest.approx(math.radians(1) * 1.5 / 2.0)  # smoothstep'(½) = 1.5


def test_crossfade_errors():
    a, b = two_clips()
    with pytest.raises(PlannerError, match="ease 'linear' does not start and end at rest"):
        crossfade(a, b, 1.0, ease="linear")
    with pytest.raises(PlannerError, match="overlap_s must be a positive number"):
        crossfade(a, b, 0.0)
    with pytest.raises(PlannerError, match="unknown ease 'bouncy'"):
        crossfade(a, b, 1.0, ease="bouncy")


def test_a_looping_clip_joins_without_a_jump():
    clip = loads_clip('arm = "arm3"\nloop = true\nduration_s = 2\n'
                      '[tracks.a]\nkeys = [[0, 0], [0.5, 30], [1.2, -20]]\n'
                      '[tracks.b]\nmode = "hermite"\nkeys = [[0, 10], [1, 40]]\n', source="l.toml")
    motion = clip_motion(clip, ARM)
    looped = loop_motion(motion, n_loops=4)
    assert looped.duration_s == 8.0 and looped.joint_names == ARM.joint_names
    for k in (1, 2, 3):
        assert_continuous(looped, 2.0 * k)
    # Every repeat is the clip itself, and the velocity at the joins is not trivially zero.
    t = np.linspace(0, 1.99, 50)
    for k in range(4):
        np.testing.assert_allclose(looped.sample(t + 2.0 * k)[0], motion.sample(t)[0], atol=1e-9)
    assert np.abs(looped.sample(np.array([2.0]))[1]).max() > 0.1
    fd_check(looped, np.linspace(0.013, 7.9, 80))
    # After the last repeat the end pose holds.
    end = looped.sample(np.array([8.0, 9.0]))[0]
    np.testing.assert_allclose(end[0], end[1])
    traj = to_trajectory(looped, 50.0)
    assert traj.t[-1] == 8.0 and traj.t.shape[0] == 401 and traj.joint_names == ARM.joint_names


def test_a_clip_that_does_not_loop_is_refused():
    a, _ = two_clips()
    with pytest.raises(PlannerError) as e:
        loop_motion(a, n_loops=2)
    message = str(e.value)
    assert message.startswith("loop: joint b: the position jumps by 45 deg at the join (t=3 s)")
    # The same motion may repeat without the check, if the caller wants the jump.
    assert loop_motion(a, n_loops=2, check=False).duration_s == 6.0
    with pytest.raises(PlannerError, match="n_loops must be a positive integer"):
        loop_motion(a, n_loops=0)


def test_a_velocity_jump_at_the_join_is_refused():
    clip = Clip(arm="arm3", tracks=(Track("a", (Key(0.0, 0.0), Key(1.0, 1.0), Key(2.0, 0.0)),
                                          mode="linear"),))
    with pytest.raises(PlannerError, match="joint a: the velocity jumps by -114.6 deg/s"):
        loop_motion(clip_motion(clip, ARM))


def test_ramp_and_to_trajectory_errors():
    with pytest.raises(PlannerError, match=r"needs finite start < end, got \[1, 1\] s"):
        ramp(1.0, 1.0)
    with pytest.raises(PlannerError, match="unknown ease 'nope'"):
        ramp(0.0, 1.0, "nope")
    a, b = two_clips()
    traj = to_trajectory(crossfade(a, b, 0.5), 100.0)
    assert traj.duration == pytest.approx(2.5 + 2.5)
