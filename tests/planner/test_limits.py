"""planner.limits: dense limit checks against analytic motions with known peaks."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from inbetween.planner.arm import Arm
from inbetween.planner.errors import PlannerError
from inbetween.planner.limits import check_limits
from inbetween.planner.trajectory import Trajectory

A, W = 1.0, 3.0  # elbow_pitch: q = A sin(W t); peak |qd| = A W at t = n pi / W


def make_arm(vel=(10.0, 2.0), acc=(math.inf, math.inf), lower=(-3.0, -3.0), upper=(3.0, 3.0)):
    return Arm.from_limits("test2", ["shoulder", "elbow_pitch"], lower, upper,
                           velocity_limit=vel, acceleration_limit=acc, effort_limit=None)


def sine(t):
    t = np.asarray(t, dtype=float)
    q = np.stack([0.3 * np.sin(t), A * np.sin(W * t)], axis=-1)
    qd = np.stack([0.3 * np.cos(t), A * W * np.cos(W * t)], axis=-1)
    qdd = np.stack([-0.3 * np.sin(t), -A * W * W * np.sin(W * t)], axis=-1)
    return q, qd, qdd


def test_velocity_violation_names_joint_time_value_and_span():
    report = check_limits(sine, make_arm(), t_start_s=0.0, t_end_s=4.0)
    assert not report.ok
    peaks = np.arange(0, 4.0, math.pi / W)  # 0, 1.047, 2.094, 3.142 (and a partial span at 4 s)
    vs = report.violations
    assert {v.joint for v in vs} == {"elbow_pitch"} and {v.kind for v in vs} == {"velocity"}
    assert len(vs) == len(peaks) + 1  # one per contiguous span, not one per sample
    half = math.acos(2.0 / (A * W)) / W  # |A W cos(W t)| > 2 within +-half of each peak
    for v, tp in zip(vs, peaks, strict=False):
        assert v.t_s == pytest.approx(tp, abs=1e-4)
        assert abs(v.value) == pytest.approx(A * W, rel=1e-8)
        assert v.limit == 2.0 and v.unit == "rad/s"
        assert v.ratio == pytest.approx(A * W / 2.0, rel=1e-8)
        assert v.t0_s == pytest.approx(max(0.0, tp - half), abs=1e-6)
        assert v.t1_s == pytest.approx(tp + half, abs=1e-6)
    assert report.worst_ratio["elbow_pitch"]["velocity"] == pytest.approx(1.5, rel=1e-8)
    assert report.worst_ratio["shoulder"]["velocity"] == pytest.approx(0.03, rel=1e-6)
    assert report.worst_ratio["shoulder"]["acceleration"] == 0.0  # inf limit


def test_message_reads_as_one_line():
    v = check_limits(sine, make_arm(), t_start_s=0.0, t_end_s=4.0).violations[1]
    assert v.message() == (
        "velocity of elbow_pitch reaches -3.00 rad/s at t=1.047 s (limit 2.00 rad/s, 50% over)"
        " between 0.77 s and 1.33 s"
    )


def test_acceleration_peaks_at_quarter_periods():
    arm = make_arm(vel=(10.0, 10.0), acc=(100.0, 8.0))
    report = check_limits(sine, arm, t_start_s=0.0, t_end_s=2.0)
    peaks = (np.arange(2) + 0.5) * math.pi / W
    assert [v.kind for v in report.violations] == ["acceleration"] * 2
    for v, tp in zip(report.violations, peaks, strict=True):
        assert v.t_s == pytest.approx(tp, abs=1e-4)
        assert abs(v.value) == pytest.approx(A * W * W, rel=1e-8)
        assert v.unit == "rad/s^2"


def test_jerk_by_finite_differences():
    arm = make_arm(vel=(10.0, 10.0))
    report = check_limits(sine, arm, t_start_s=0.5, t_end_s=2.5, jerk_limit=[100.0, 20.0])
    vs = report.violations  # jerk = -A W^3 cos(W t): |.| = 27 at t = pi/W and 2 pi/W
    assert len(vs) == 2
    for v, tp in zip(vs, (math.pi / W, 2 * math.pi / W), strict=True):
        assert v.kind == "jerk" and v.joint == "elbow_pitch" and v.limit == 20.0
        assert v.t_s == pytest.approx(tp, abs=2e-3)
        assert abs(v.value) == pytest.approx(A * W**3, rel=1e-5)
        assert v.value * math.cos(W * tp) < 0
    assert "jerk" not in check_limits(sine, arm, t_start_s=0, t_end_s=1).worst_ratio["shoulder"]


def test_position_violation_reports_the_bound():
    arm = make_arm(vel=(10.0, 10.0), upper=(3.0, 0.8))
    (v,) = check_limits(sine, arm, t_start_s=0.0, t_end_s=1.0).violations
    assert v.kind == "position" and v.joint == "elbow_pitch" and v.limit == 0.8
    assert v.value == pytest.approx(A, rel=1e-8)
    assert v.t_s == pytest.approx(math.pi / 2 / W, abs=1e-4)
    assert v.t0_s == pytest.approx(math.asin(0.8) / W, abs=1e-5)
    assert "upper limit 0.800 rad" in v.message() and "0.200 rad over" in v.message()


def test_value_at_the_limit_passes():
    report = check_limits(sine, make_arm(vel=(10.0, A * W)), t_start_s=0.0, t_end_s=3.0)
    assert report.ok and report.violations == ()
    assert report.summary()[0].startswith("within limits")


def test_trajectory_columns_matched_by_name_and_to_dict_is_json():
    t = np.linspace(0.0, 4.0, 801)
    q, qd, qdd = sine(t)
    traj = Trajectory(t=t, q=q[:, ::-1], qd=qd[:, ::-1], qdd=qdd[:, ::-1],
                      joint_names=("elbow_pitch", "shoulder"))
    report = check_limits(traj, make_arm())
    assert report.t_end_s == 4.0 and {v.joint for v in report.violations} == {"elbow_pitch"}
    data = json.loads(json.dumps(report.to_dict()))
    assert data["ok"] is False and data["violations"][0]["message"].startswith("velocity of")
    other = Arm.from_limits("x", ["wrist"], [-1], [1], velocity_limit=None,
                            acceleration_limit=None, effort_limit=None)
    with pytest.raises(PlannerError, match="no joint 'wrist'"):
        check_limits(traj, other)


def test_bad_input_is_one_clear_error():
    def nan_motion(t):
        q, qd, qdd = sine(t)
        qd[len(t) // 2, 1] = np.nan
        return q, qd, qdd

    with pytest.raises(PlannerError, match="qd is not finite at t=.* joint elbow_pitch"):
        check_limits(nan_motion, make_arm(), t_start_s=0.0, t_end_s=1.0)
    with pytest.raises(PlannerError, match="shape"):
        check_limits(lambda t: tuple(a[:, :1] for a in sine(t)), make_arm(), t_start_s=0,
                     t_end_s=1)
    with pytest.raises(PlannerError, match="empty"):
        check_limits(sine, make_arm(), t_start_s=1.0, t_end_s=1.0)
    with pytest.raises(PlannerError, match="needs t_start_s"):
        check_limits(sine, make_arm())
