"""planner.rotations against scipy.spatial.transform.Rotation and MuJoCo's mju_* functions."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from inbetween.planner import rotations as r

RNG = np.random.default_rng(7)
N = 500


def _quats(n: int = N) -> np.ndarray:
    q = RNG.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-12) -> None:
    """Quaternions equal up to sign."""
    d = np.abs(np.sum(a * b, axis=-1))
    np.testing.assert_allclose(d, 1.0, atol=atol)


def _scipy(q_wxyz: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.roll(q_wxyz, -1, axis=-1))  # scipy is (x, y, z, w)


def test_matrix_from_quat_matches_scipy_and_mujoco() -> None:
    q = _quats()
    m = r.matrix_from_quat(q)
    np.testing.assert_allclose(m, _scipy(q).as_matrix(), atol=1e-14)
    for k in range(20):
        out = np.zeros(9)
        mujoco.mju_quat2Mat(out, q[k])
        np.testing.assert_allclose(m[k].ravel(), out, atol=1e-14)
    # non-unit input is normalised
    np.testing.assert_allclose(r.matrix_from_quat(3.0 * q[:5]), m[:5], atol=1e-14)


def test_quat_from_matrix_round_trip_and_sign() -> None:
    q = _quats()
    back = r.quat_from_matrix(r.matrix_from_quat(q))
    assert np.all(back[:, 0] >= 0)
    _same_rotation(back, q)
    for k in range(20):
        out = np.zeros(4)
        mujoco.mju_mat2Quat(out, r.matrix_from_quat(q[k]).ravel())
        _same_rotation(back[k], out)


@pytest.mark.parametrize("axis", [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (1, -2, 3)])
def test_half_turns_are_exact(axis: tuple[float, ...]) -> None:
    a = np.array(axis, float) / np.linalg.norm(axis)
    for angle in (np.pi, np.pi - 1e-9, 1e-9, 0.0):
        m = Rotation.from_rotvec(a * angle).as_matrix()
        np.testing.assert_allclose(r.matrix_from_quat(r.quat_from_matrix(m)), m, atol=1e-14)
        rv = r.rotvec_from_matrix(m)
        np.testing.assert_allclose(np.linalg.norm(rv), angle, atol=1e-12)
        np.testing.assert_allclose(r.matrix_from_rotvec(rv), m, atol=1e-14)


def test_multiply_conjugate() -> None:
    a, b = _quats(), _quats()
    ab = r.quat_multiply(a, b)
    _same_rotation(ab, np.roll((_scipy(a) * _scipy(b)).as_quat(), 1, axis=-1))
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, a[0], b[0])
    np.testing.assert_allclose(ab[0], out, atol=1e-15)
    ident = r.quat_multiply(a, r.quat_conjugate(a))
    np.testing.assert_allclose(ident, np.tile([1.0, 0, 0, 0], (N, 1)), atol=1e-15)


def test_exp_log_maps() -> None:
    rv = RNG.normal(size=(N, 3))
    rv *= (RNG.uniform(0, np.pi, N) / np.linalg.norm(rv, axis=1))[:, None]
    rv[:5] *= 1e-9  # tiny angles take the series branch
    np.testing.assert_allclose(r.matrix_from_rotvec(rv), Rotation.from_rotvec(rv).as_matrix(),
                               atol=1e-14)
    q = r.quat_from_rotvec(rv)
    _same_rotation(q, np.roll(Rotation.from_rotvec(rv).as_quat(), 1, axis=-1))
    np.testing.assert_allclose(r.rotvec_from_quat(q), rv, atol=1e-12)
    np.testing.assert_allclose(r.rotvec_from_matrix(r.matrix_from_rotvec(rv)), rv, atol=1e-10)
    axis, angle = r.axis_angle_from_quat(q)
    np.testing.assert_allclose(axis * angle[:, None], rv, atol=1e-12)
    np.testing.assert_allclose(r.quat_from_axis_angle(axis, angle), q, atol=1e-12)
    np.testing.assert_allclose(r.matrix_from_axis_angle(2 * axis, angle),
                               r.matrix_from_rotvec(rv), atol=1e-14)
    out = np.zeros(4)
    mujoco.mju_axisAngle2Quat(out, axis[7], angle[7])
    np.testing.assert_allclose(q[7], out, atol=1e-14)
    axis0, angle0 = r.axis_angle_from_quat(np.array([1.0, 0, 0, 0]))
    assert angle0 == 0.0 and np.allclose(axis0, [1, 0, 0])


def test_rpy_is_extrinsic_xyz() -> None:
    rpy = RNG.uniform([-np.pi, -np.pi / 2, -np.pi], [np.pi, np.pi / 2, np.pi], size=(N, 3))
    m = r.matrix_from_rpy(rpy)
    np.testing.assert_allclose(m, Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-14)
    roll, pitch, yaw = rpy[0]
    rx = Rotation.from_rotvec([roll, 0, 0]).as_matrix()
    ry = Rotation.from_rotvec([0, pitch, 0]).as_matrix()
    rz = Rotation.from_rotvec([0, 0, yaw]).as_matrix()
    np.testing.assert_allclose(m[0], rz @ ry @ rx, atol=1e-14)
    np.testing.assert_allclose(r.rpy_from_matrix(m), rpy, atol=1e-10)
    np.testing.assert_allclose(r.matrix_from_quat(r.quat_from_rpy(rpy)), m, atol=1e-14)
    np.testing.assert_allclose(r.rpy_from_quat(r.quat_from_rpy(rpy)), rpy, atol=1e-10)


def test_rpy_at_gimbal_lock() -> None:
    for pitch in (np.pi / 2, -np.pi / 2):
        m = r.matrix_from_rpy(np.array([0.3, pitch, -0.8]))
        rpy = r.rpy_from_matrix(m)
        assert rpy[0] == 0.0
        np.testing.assert_allclose(rpy[1], pitch, atol=1e-8)
        np.testing.assert_allclose(r.matrix_from_rpy(rpy), m, atol=1e-12)


def test_slerp_matches_scipy_and_takes_short_way() -> None:
    q0, q1 = _quats(2)
    u = np.linspace(0, 1, 11)
    ours = r.slerp(q0, q1, u)
    assert ours.shape == (11, 4)
    theirs = Slerp([0, 1], _scipy(np.stack([q0, q1])))(u)
    _same_rotation(ours, np.roll(theirs.as_quat(), 1, axis=-1))
    _same_rotation(r.slerp(q0, -q1, u), ours)  # a flipped key changes nothing
    np.testing.assert_allclose(ours[0], q0, atol=1e-15)
    # batched over key pairs too: (5, 4) keys with (5,) fractions
    a, b, uu = _quats(5), _quats(5), RNG.uniform(size=5)
    batch = r.slerp(a, b, uu)
    for k in range(5):
        _same_rotation(batch[k], r.slerp(a[k], b[k], uu[k]))
    # constant angular speed: equal steps in u give equal angles
    steps = r.rotvec_from_quat(r.quat_multiply(r.quat_conjugate(ours[:-1]), ours[1:]))
    np.testing.assert_allclose(np.linalg.norm(steps, axis=1), np.linalg.norm(steps[0]), atol=1e-12)
    same = r.slerp(q0, q0, u)
    np.testing.assert_allclose(same, np.tile(q0, (11, 1)), atol=1e-15)


def test_angular_velocity_helpers() -> None:
    q0, q1 = _quats(2)
    omega = r.slerp_angular_velocity(q0, q1)
    h = 1e-6
    u = 0.37
    qa, qb = r.slerp(q0, q1, u - h), r.slerp(q0, q1, u + h)
    qdot = (qb - qa) / (2 * h)
    q = r.slerp(q0, q1, u)
    np.testing.assert_allclose(r.angular_velocity_from_quat_derivative(q, qdot), omega, atol=1e-7)


def test_squad_interpolates_keys_with_continuous_velocity() -> None:
    keys = r.quat_from_rpy(np.array([[0, 0, 0], [0.5, 0.2, 1.0], [0.1, -0.6, 2.0],
                                     [-0.4, 0.3, 2.5]]))
    keys[2] *= -1  # a sign flip in the file must not make the path go the long way
    s = r.squad_controls(keys)
    assert s.shape == keys.shape
    _same_rotation(s[0], keys[0])
    _same_rotation(s[-1], keys[-1])
    aligned = r.quat_continuous(keys)
    for i in range(3):
        ends = r.squad(aligned[i], aligned[i + 1], s[i], s[i + 1], np.array([0.0, 1.0]))
        _same_rotation(ends[0], keys[i])
        _same_rotation(ends[1], keys[i + 1])
    # C1 at interior keys: the one-sided angular velocities agree (uniform key spacing)
    h = 1e-6
    for i in (1, 2):
        before = r.squad(aligned[i - 1], aligned[i], s[i - 1], s[i], np.array([1 - h, 1.0]))
        after = r.squad(aligned[i], aligned[i + 1], s[i], s[i + 1], np.array([0.0, h]))
        w_before = r.rotvec_from_quat(r.quat_multiply(before[1], r.quat_conjugate(before[0])))
        w_after = r.rotvec_from_quat(r.quat_multiply(after[1], r.quat_conjugate(after[0])))
        np.testing.assert_allclose(w_before / h, w_after / h, atol=1e-4)
    # two keys: squad is slerp
    u = np.linspace(0, 1, 7)
    s2 = r.squad_controls(keys[:2])
    _same_rotation(r.squad(keys[0], keys[1], s2[0], s2[1], u), r.slerp(keys[0], keys[1], u))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-4, 4), min_size=4, max_size=4))
def test_quat_matrix_round_trip_property(values: list[float]) -> None:
    q = np.array(values)
    if np.linalg.norm(q) < 1e-3:
        return
    q = q / np.linalg.norm(q)
    _same_rotation(r.quat_from_matrix(r.matrix_from_quat(q)), q, atol=1e-12)
    np.testing.assert_allclose(r.matrix_from_quat(r.quat_from_rotvec(r.rotvec_from_quat(q))),
                               r.matrix_from_quat(q), atol=1e-12)
