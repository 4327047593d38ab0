"""plan(): keys are hit, easing stops at keys, derivatives are consistent, loops join, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from clip_rig import TEST3 as ARM
from clip_rig import clip as _clip

from inbetween.planner.arm import Arm
from inbetween.planner.errors import PlannerError
from inbetween.planner.pipeline import clip_motion, plan, plan_retimed
from inbetween.planner.trajectory import sample_times


def test_keys_are_hit_and_untracked_joints_hold_home():
    clip = _clip("[tracks.a]\nkeys = [[0, 0], [0.5, 40], [1, -20], [2, 10]]\n")
    traj = plan(clip, ARM)
    assert traj.joint_names == ("a", "b", "c")
    assert traj.t[0] == 0 and traj.t[-1] == 2.0 and traj.t.shape == (401,)
    for t, deg in [(0, 0), (0.5, 40), (1, -20), (2, 10)]:
        i = int(round(t * 200))
        assert traj.q[i, 0] == pytest.approx(math.radians(deg), abs=1e-12)
    np.testing.assert_array_equal(traj.q[:, 1], 0.1)
    np.testing.assert_array_equal(traj.qd[:, 1:], 0.0)


def test_velocity_and_acceleration_are_the_derivatives_of_position():
    clip = _clip(
        "[tracks.a]\nkeys = [[0, 0], { t = 0.7, deg = 40, ease = \"smoothstep\" }, [1.5, -20], [2, 10]]\n"
        "[tracks.b]\nmode = \"bezier\"\nkeys = [[0, 0], { t = 1, deg = 30, in_deg_s = 0, out_deg_s = 10 }, [2, 0]]\n"
        "spans = [{ from = 1, to = 2, ease = \"cubic_in_out\" }]\n"
    )
    motion = clip_motion(clip, ARM)
    t = np.linspace(0.01, 1.99, 997)
    h = 1e-6
    q, qd, qdd = motion.sample(t)
    qp, qdp, _ = motion.sample(t + h)
    qm, qdm, _ = motion.sample(t - h)
    away = np.min(np.abs(t[:, None] - np.array([0.0, 0.7, 1.0, 1.5, 2.0])[None]), axis=1) > 2 * h
    np.testing.assert_allclose(((qp - qm) / (2 * h))[away], qd[away], atol=1e-6)
    np.testing.assert_allclose(((qdp - qdm) / (2 * h))[away], qdd[away], atol=1e-4)


def test_a_looping_clip_joins_its_end_to_its_start_in_position_and_velocity():
    clip = _clip("[tracks.a]\nkeys = [[0, 10], [0.5, 40], [1.2, -30]]\n", loop="true", duration_s=2.0)
    q, qd, _ = clip_motion(clip, ARM).sample(np.array([0.0, 2.0 - 1e-12]))
    assert q[0, 0] == pytest.approx(q[1, 0], abs=1e-12)
    assert qd[0, 0] == pytest.approx(qd[1, 0], abs=1e-9)
    assert qd[0, 0] != 0.0


def test_an_overshoot_between_keys_is_refused_not_clamped():
    clip = _clip('[tracks.a]\nmode = "bezier"\nkeys = [[0, 100], { t = 1, deg = 110, out_deg_s = 800 }, [2, 100]]\n')
    with pytest.raises(PlannerError, match="track a: the curve reaches .* beyond the joint's limit 114.592 deg"):
        plan(clip, ARM)


def test_sample_times_end_exactly_at_the_duration():
    np.testing.assert_allclose(sample_times(1.0, 4), [0, 0.25, 0.5, 0.75, 1.0])
    assert sample_times(1.01, 4)[-1] == 1.01


def test_plan_retimed_slows_only_the_stretch_that_is_too_fast():
    fast = Arm.from_limits("slow3", ["a", "b", "c"], [-2.0] * 3, [2.0] * 3, velocity_limit=[1.0] * 3,
                           acceleration_limit=[20.0] * 3)
    clip = _clip("[tracks.a]\nkeys = [[0, 0], [1, 0], [2, 20], [2.3, 80], [3.3, 80]]\n")
    traj, result = plan_retimed(clip, fast)
    assert result.ok, result.why
    assert result.duration_s > 3.3
    assert np.max(np.abs(traj.qd[:, 0])) <= 1.0
    # Before the fast stretch the animator's timing is kept exactly.
    n = int(np.sum(traj.t <= 0.7))
    np.testing.assert_allclose(traj.q[:n, 0], plan(clip, fast).q[:n, 0], atol=1e-12)
    assert result.stretches and all(s.t0_s >= 1.0 for s in result.stretches)
    assert any(s.t0_s == pytest.approx(2.0) and s.t1_s == pytest.approx(2.3) for s in result.stretches)


def test_strict_timing_refuses_with_the_joint_and_the_limit():
    slow = Arm.from_limits("slow3", ["a", "b", "c"], [-2.0] * 3, [2.0] * 3, velocity_limit=[1.0] * 3)
    clip = _clip("[tracks.a]\nkeys = [[0, 0], [0.2, 60]]\n")
    with pytest.raises(PlannerError, match="velocity of a reaches .* rad/s .*limit 1.00 rad/s"):
        plan_retimed(clip, slow, strict=True)


