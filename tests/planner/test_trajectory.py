"""Trajectory: construction checks, sampling between frames, CSV and NPZ round trips."""

from __future__ import annotations

import numpy as np
import pytest

from inbetween.planner.errors import PlannerError
from inbetween.planner.trajectory import Trajectory


def _sine(n: int = 201) -> Trajectory:
    t = np.linspace(0.0, 2.0, n)
    q = np.stack([np.sin(t), np.cos(2 * t)], axis=1)
    qd = np.stack([np.cos(t), -2 * np.sin(2 * t)], axis=1)
    qdd = np.stack([-np.sin(t), -4 * np.cos(2 * t)], axis=1)
    return Trajectory(t=t, q=q, qd=qd, qdd=qdd, joint_names=("a", "b"))


def test_at_time_matches_the_samples_and_interpolates_smoothly():
    traj = _sine()
    q, qd, _ = traj.at_time(traj.t)
    np.testing.assert_allclose(q, traj.q, atol=1e-15)
    np.testing.assert_allclose(qd, traj.qd, atol=1e-15)
    mid = 0.5 * (traj.t[:-1] + traj.t[1:])
    q_mid, _, _ = traj.at_time(mid)
    exact = np.stack([np.sin(mid), np.cos(2 * mid)], axis=1)
    # Cubic Hermite on exact velocities: error ~ h^4, h = 0.01
    assert np.max(np.abs(q_mid - exact)) < 1e-8


def test_at_time_holds_the_ends_with_zero_velocity_and_keeps_batch_shape():
    traj = _sine()
    q, qd, qdd = traj.at_time(np.array([[-1.0, 5.0]]))
    assert q.shape == (1, 2, 2)
    np.testing.assert_allclose(q[0, 0], traj.q[0])
    np.testing.assert_allclose(q[0, 1], traj.q[-1])
    assert not qd.any() and not qdd.any()


def test_csv_round_trip(tmp_path):
    traj = _sine()
    path = tmp_path / "t.csv"
    traj.save_csv(path)
    assert path.read_text().splitlines()[0] == "t,a,b"
    back = Trajectory.load_csv(path)
    assert back.joint_names == ("a", "b")
    np.testing.assert_array_equal(back.t, traj.t)
    np.testing.assert_array_equal(back.q, traj.q)


def test_npz_round_trip(tmp_path):
    traj = _sine()
    traj.save_npz(tmp_path / "t.npz")
    back = Trajectory.load_npz(tmp_path / "t.npz")
    for name in ("t", "q", "qd", "qdd"):
        np.testing.assert_array_equal(getattr(back, name), getattr(traj, name))


def test_bad_trajectories_are_refused_with_the_place():
    t = np.array([0.0, 1.0, 1.0])
    with pytest.raises(PlannerError, match="sample 2"):
        Trajectory.from_positions(t, np.zeros((3, 1)), ["a"])
    q = np.zeros((3, 1))
    q[1, 0] = np.nan
    with pytest.raises(PlannerError, match="joint a"):
        Trajectory.from_positions([0.0, 1.0, 2.0], q, ["a"])
    with pytest.raises(PlannerError, match="shape"):
        Trajectory(t=[0, 1], q=np.zeros((2, 2)), qd=np.zeros((2, 2)), qdd=np.zeros((2, 1)),
                   joint_names=("a", "b"))


def test_arrays_are_copied_and_read_only():
    q = np.zeros((2, 1))
    traj = Trajectory.from_positions([0.0, 1.0], q, ["a"])
    q[0, 0] = 5.0
    assert traj.q[0, 0] == 0.0
    with pytest.raises(ValueError):
        traj.q[0, 0] = 1.0


def test_then_joins_seamless_motions_and_refuses_a_jump():
    a = Trajectory.from_positions(np.linspace(0, 1, 11), np.zeros((11, 2)), ["a", "b"])
    b = Trajectory.from_positions(np.linspace(5, 6, 11), np.zeros((11, 2)), ["a", "b"])
    ab = a.then(b)
    assert ab.t.shape == (21,) and ab.t[-1] == pytest.approx(2.0)
    jump = Trajectory.from_positions(np.linspace(0, 1, 11), np.full((11, 2), 0.5), ["a", "b"])
    with pytest.raises(PlannerError, match=r"position jump of 0.5 rad on joint a at t=1.000 s \(tolerance 0.001\)"):
        a.then(jump)


def test_at_speed_stretches_time_and_scales_the_derivatives():
    traj = _sine()
    half = traj.at_speed(0.5)
    assert half.duration == pytest.approx(2 * traj.duration)
    np.testing.assert_array_equal(half.q, traj.q)
    np.testing.assert_allclose(half.qd, 0.5 * traj.qd)
    np.testing.assert_allclose(half.qdd, 0.25 * traj.qdd)
    with pytest.raises(PlannerError, match="speed must be a positive number"):
        traj.at_speed(0.0)
