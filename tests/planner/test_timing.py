"""planner.timing: retiming keeps the authored timing outside the offending stretch."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from inbetween.planner.arm import Arm
from inbetween.planner.errors import PlannerError
from inbetween.planner.limits import check_limits
from inbetween.planner.timing import TimeMap, retime, sample
from inbetween.planner.trajectory import Trajectory

KEYS = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


def make_arm(vel=(10.0, 2.0), acc=(30.0, 30.0), upper=(3.0, 3.0)):
    return Arm.from_limits("test2", ["shoulder", "elbow_pitch"], (-3.0, -3.0), upper,
                           velocity_limit=vel, acceleration_limit=acc, effort_limit=None)


def bump(t, start=2.0, length=1.0, height=1.0, base_rate=0.8):
    """Shoulder: a slow sine throughout; elbow: sin² bump over one key interval (peak qd = pi)."""
    t = np.asarray(t, dtype=float)
    u = np.clip((t - start) / length, 0.0, 1.0)
    inside = (t >= start) & (t <= start + length)
    w = 2 * np.pi / length
    q1 = np.where(inside, height * np.sin(np.pi * u) ** 2, 0.0)
    qd1 = np.where(inside, height * w / 2 * np.sin(w * (t - start)), 0.0)
    qdd1 = np.where(inside, height * w * w / 2 * np.cos(w * (t - start)), 0.0)
    q0 = 1.5 * np.sin(base_rate * t)
    qd0 = 1.5 * base_rate * np.cos(base_rate * t)
    qdd0 = -1.5 * base_rate**2 * np.sin(base_rate * t)
    return np.stack([q0, q1], -1), np.stack([qd0, qd1], -1), np.stack([qdd0, qdd1], -1)


def sine(t, a=1.0, w=3.0):
    t = np.asarray(t, dtype=float)
    z = np.zeros_like(t)
    return (np.stack([z, a * np.sin(w * t)], -1), np.stack([z, a * w * np.cos(w * t)], -1),
            np.stack([z, -a * w * w * np.sin(w * t)], -1))


def test_local_retime_passes_and_keeps_timing_outside_the_stretch():
    arm = make_arm()
    res = retime(bump, arm, key_times_s=KEYS)
    assert not res.report_before.ok and res.ok and res.why == ""
    (s,) = res.stretches
    assert (s.t0_s, s.t1_s) == (2.0, 3.0) and s.reason == "velocity of elbow_pitch"
    assert s.k == pytest.approx(math.pi / 2.0 / 0.98)  # peak pi rad/s to 98 % of 2 rad/s
    # an independent dense re-check of the retimed motion, in new time
    tau = np.linspace(0.0, res.duration_s, 20001)
    again = check_limits(lambda x: sample(res, bump, x), arm, t_start_s=0.0,
                         t_end_s=res.duration_s, grid_dt_s=2.5e-4)
    assert again.ok
    tm = res.time_map
    added = res.duration_s - 5.0
    assert tm.new_from_authored(np.array([0.0, 1.0])).tolist() == [0.0, 1.0]  # exactly
    after_keys = tm.new_from_authored(np.array([4.0, 5.0]))
    np.testing.assert_allclose(after_keys, [4.0 + added, 5.0 + added], rtol=0, atol=1e-12)
    # the motion itself is untouched before the first blend and shifted by `added` after the last
    before, after = tau[tau < 1.5], tau[tau > 3.5 + added]
    for got, want in zip(sample(res, bump, before), bump(before), strict=True):
        np.testing.assert_array_equal(got, want)
    for got, want in zip(sample(res, bump, after), bump(after - added), strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_sample_applies_the_chain_rule():
    res = retime(bump, make_arm(), key_times_s=KEYS)
    tau = np.linspace(0.0, res.duration_s, 40001)
    q, qd, qdd = sample(res, bump, tau)
    # finite differences of the sampled curve in new time agree with the chain rule's
    # derivatives, T'' term included (the blends are where it matters)
    inner = slice(2, -2)
    np.testing.assert_allclose(np.gradient(q, tau, axis=0)[inner], qd[inner], atol=2e-4)
    fd = np.gradient(qd, tau, axis=0)
    smooth = np.abs(tau - res.time_map.new_from_authored(2.0)) > 1e-3  # qdd of sin² jumps at keys
    smooth &= np.abs(tau - res.time_map.new_from_authored(3.0)) > 1e-3
    np.testing.assert_allclose(fd[inner][smooth[inner]], qdd[inner][smooth[inner]], atol=2e-3)


def test_uniform_retime_scales_velocity_acceleration_and_jerk():
    arm = make_arm(acc=(math.inf, math.inf))
    res = retime(sine, arm, key_times_s=[0.0, 2.0, 4.0], mode="uniform", jerk_limit=1e3)
    (s,) = res.stretches
    k = s.k
    assert (s.t0_s, s.t1_s) == (0.0, 4.0) and k == pytest.approx(3.0 / 2.0 / 0.98)
    assert res.ok and res.duration_s == pytest.approx(4.0 * k)
    t = np.linspace(0.0, 4.0, 4001)
    q, qd, qdd = sample(res, sine, k * t)
    q0, qd0, qdd0 = sine(t)
    np.testing.assert_allclose(q, q0, atol=1e-12)
    np.testing.assert_allclose(qd, qd0 / k, atol=1e-12)
    np.testing.assert_allclose(qdd, qdd0 / k**2, atol=1e-11)
    jerk = res.report_after.worst_ratio["elbow_pitch"]["jerk"]
    jerk_before = res.report_before.worst_ratio["elbow_pitch"]["jerk"]
    assert jerk == pytest.approx(jerk_before / k**3, rel=1e-4)


def test_acceleration_and_jerk_limits_are_retimed_by_their_power():
    arm = make_arm(vel=(10.0, 10.0), acc=(100.0, 5.0))
    res = retime(sine, arm, key_times_s=[0.0, 4.0], mode="uniform")
    assert res.ok and res.stretches[0].k == pytest.approx(math.sqrt(9.0 / 5.0 / 0.98))
    assert res.stretches[0].reason == "acceleration of elbow_pitch"
    arm = make_arm(vel=(10.0, 10.0), acc=(100.0, 100.0))
    res = retime(sine, arm, key_times_s=[0.0, 4.0], mode="uniform", jerk_limit=[1e3, 10.0])
    assert res.ok and res.stretches[0].k == pytest.approx((27.0 / 10.0 / 0.98) ** (1 / 3), rel=1e-5)
    local = retime(bump, make_arm(vel=(10.0, 10.0), acc=(30.0, 12.0)), key_times_s=KEYS)
    assert local.ok and [(s.t0_s, s.t1_s) for s in local.stretches] == [(2.0, 3.0)]


def test_a_blend_that_overshoots_is_absorbed_into_the_stretch():
    # a short interval [1, 1.04] before the stretch leaves no room for a gentle blend while
    # the shoulder moves fast: its qd·T'' term would exceed 10 rad/s², so the short interval
    # is slowed too and the blend moves into [0, 1]
    def motion(t):
        q, qd, qdd = bump(t, start=1.04, length=0.96, height=0.15, base_rate=0.0)
        t = np.asarray(t, dtype=float)
        q[:, 0], qd[:, 0], qdd[:, 0] = 1.9 * t, 1.9, 0.0
        qd[:, 1] += 1.9
        q[:, 1] += 1.9 * t
        return q, qd, qdd

    arm = Arm.from_limits("fast", ["shoulder", "elbow_pitch"], (-9, -9), (9, 9),
                          velocity_limit=(2.0, 2.0), acceleration_limit=(10.0, 10.0),
                          effort_limit=None)
    res = retime(motion, arm, key_times_s=[0.0, 1.0, 1.04, 2.0, 3.0])
    assert res.ok, res.why
    spans = [(s.t0_s, s.t1_s) for s in res.stretches]
    assert (1.0, 1.04) in spans and (1.04, 2.0) in spans and res.passes >= 2
    assert "blend" in next(s.reason for s in res.stretches if s.t0_s == 1.0)


def test_strict_refuses_with_the_first_violation():
    arm = make_arm()
    first = check_limits(bump, arm, t_start_s=0.0, t_end_s=5.0).violations[0].message()
    with pytest.raises(PlannerError) as e:
        retime(bump, arm, key_times_s=KEYS, strict=True)
    assert str(e.value).startswith(first) and "strict" in str(e.value)
    slow = retime(sine, make_arm(vel=(10.0, 10.0), acc=(100.0, 100.0)), key_times_s=[0, 4],
                  strict=True)
    assert slow.ok and slow.stretches == () and slow.duration_s == 4.0


def test_position_violation_cannot_be_retimed_and_says_so():
    arm = make_arm(upper=(3.0, 0.9))
    res = retime(bump, arm, key_times_s=KEYS)
    assert not res.ok
    assert "position of elbow_pitch" in res.why and "cannot fix a position limit" in res.why
    assert {v.kind for v in res.report_after.violations} == {"position"}  # the speed is fixed


def test_trajectory_input_and_bad_arguments():
    t = np.linspace(0.0, 5.0, 2001)
    traj = Trajectory(t=t, q=bump(t)[0], qd=bump(t)[1], qdd=bump(t)[2],
                      joint_names=("shoulder", "elbow_pitch"))
    res = retime(traj, make_arm(), key_times_s=KEYS)
    assert res.ok and [(s.t0_s, s.t1_s) for s in res.stretches] == [(2.0, 3.0)]
    with pytest.raises(PlannerError, match="two finite key times"):
        retime(bump, make_arm(), key_times_s=[1.0])
    with pytest.raises(PlannerError, match="mode"):
        retime(bump, make_arm(), key_times_s=KEYS, mode="fast")
    with pytest.raises(PlannerError, match="margin"):
        retime(bump, make_arm(), key_times_s=KEYS, margin=1.5)


@st.composite
def time_maps(draw):
    n = draw(st.integers(1, 6))
    widths = draw(st.lists(st.floats(0.01, 3.0), min_size=n, max_size=n))
    ks = draw(st.lists(st.floats(0.2, 20.0), min_size=n + 1, max_size=n + 1))
    t0 = draw(st.floats(-5.0, 5.0))
    breaks = t0 + np.concatenate([[0.0], np.cumsum(widths)])
    return TimeMap(breaks, np.array(ks[:-1]), np.array(ks[1:]))


@settings(max_examples=60, deadline=None)
@given(time_maps())
def test_time_map_is_monotone_covers_the_span_and_inverts(tm):
    b = tm.breaks_s
    tau0, tau1 = b[0], b[0] + tm.duration_s
    tau = np.linspace(tau0, tau1, 2001)
    t, d1, d2 = tm.authored_from_new(tau)
    assert np.all(np.diff(t) > 0) and np.all(d1 > 0)
    assert t[0] == pytest.approx(b[0], abs=1e-12) and t[-1] == pytest.approx(b[-1], rel=1e-12)
    scale = 1 + tm.duration_s
    np.testing.assert_allclose(tm.new_from_authored(t), tau, rtol=0, atol=1e-9 * scale)
    # Central differences of the map itself; the step shrinks with the narrowest interval,
    # whose blend has the largest higher derivatives.
    h = 1e-6 * min(1.0, float(np.min(np.diff(b))) / 0.1)
    inner = slice(1, -1)
    dtau_dt = (tm.new_from_authored(t + h) - tm.new_from_authored(t - h)) / (2 * h)
    np.testing.assert_allclose(1.0 / d1[inner], dtau_dt[inner], rtol=1e-5)
    fd2 = (tm.authored_from_new(tau + h)[1] - tm.authored_from_new(tau - h)[1]) / (2 * h)
    np.testing.assert_allclose(d2[inner], fd2[inner], rtol=1e-4, atol=1e-5 * np.abs(d2).max())


@settings(max_examples=15, deadline=None)
@given(st.floats(0.5, 3.0), st.floats(1.0, 6.0), st.floats(1.0, 4.0), st.floats(5.0, 80.0))
def test_local_retime_of_random_sines_passes_a_dense_recheck(a, w, vel, acc):
    arm = make_arm(vel=(10.0, vel), acc=(100.0, acc), upper=(3.0, 3.5))
    res = retime(lambda t: sine(t, a, w), arm, key_times_s=[0.0, 0.7, 1.5, 2.2, 3.0])
    assert res.ok, res.why
    again = check_limits(lambda x: sample(res, lambda t: sine(t, a, w), x), arm, t_start_s=0.0,
                         t_end_s=res.duration_s, grid_dt_s=3e-4)
    assert again.ok, again.summary()
