"""Rotations: quaternions ``quat_wxyz`` (as MuJoCo), matrices, rotation vectors, roll-pitch-yaw.

Conventions (all functions are batched over leading dimensions and broadcast like numpy):

- A quaternion is ``(..., 4)`` ordered ``(w, x, y, z)``; inputs are normalised, outputs are
  unit. ``q`` and ``-q`` are the same rotation; converters from matrices return ``w >= 0``.
- A rotation matrix is ``(..., 3, 3)``; it maps vectors of the rotated frame into the
  reference frame (``world_from_body``), so ``R @ v_body = v_world``.
- A rotation vector (``rotvec``) is ``(..., 3)``: axis times angle in radians, ``|rotvec| <= π``.
- Roll-pitch-yaw ``rpy`` is ``(..., 3)`` radians ``(roll, pitch, yaw)``: roll about x, pitch
  about y, yaw about z, all about the *fixed* reference axes, applied in that order, so
  ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (scipy's extrinsic ``"xyz"``). Pitch is returned in
  ``[-π/2, π/2]``; at gimbal lock (``|pitch| = π/2``) roll is set to 0 and yaw carries the
  rest.

Interpolate rotations with :func:`slerp` or :func:`squad`, never by blending matrices.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "angular_velocity_from_quat_derivative",
    "axis_angle_from_quat",
    "matrix_from_axis_angle",
    "matrix_from_quat",
    "matrix_from_rotvec",
    "matrix_from_rpy",
    "quat_conjugate",
    "quat_continuous",
    "quat_from_axis_angle",
    "quat_from_matrix",
    "quat_from_rotvec",
    "quat_from_rpy",
    "quat_multiply",
    "quat_normalize",
    "rotvec_from_matrix",
    "rotvec_from_quat",
    "rpy_from_matrix",
    "rpy_from_quat",
    "slerp",
    "slerp_angular_velocity",
    "squad",
    "squad_controls",
]

_EPS = 1e-12


def quat_normalize(quat_wxyz: np.ndarray) -> np.ndarray:
    """``(..., 4)`` → ``(..., 4)`` unit quaternions (same sign)."""
    q = np.asarray(quat_wxyz, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_conjugate(quat_wxyz: np.ndarray) -> np.ndarray:
    """``(..., 4)`` → ``(..., 4)``: the inverse rotation of a unit quaternion."""
    q = np.array(quat_wxyz, dtype=float)
    q[..., 1:] *= -1.0
    return q


def quat_multiply(a_wxyz: np.ndarray, b_wxyz: np.ndarray) -> np.ndarray:
    """Hamilton product ``a ⊗ b`` (rotation ``b`` first, then ``a``), ``(..., 4)`` each."""
    a = np.asarray(a_wxyz, dtype=float)
    b = np.asarray(b_wxyz, dtype=float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def matrix_from_quat(quat_wxyz: np.ndarray) -> np.ndarray:
    """``(..., 4)`` quaternions (normalised here) → ``(..., 3, 3)`` rotation matrices."""
    w, x, y, z = np.moveaxis(quat_normalize(quat_wxyz), -1, 0)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    rows = [
        [1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)],
        [2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)],
        [2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def quat_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` rotation matrices → ``(..., 4)`` unit quaternions with ``w >= 0``.

    Shepperd's method: the largest of ``w, x, y, z`` is taken from the diagonal, the others
    from off-diagonal sums, so the result is accurate for every angle including π.
    """
    m = np.asarray(matrix, dtype=float)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    trace = m00 + m11 + m22
    # candidates: 4·w², 4·x², 4·y², 4·z² (each times the same scale) per branch
    cand = np.stack(
        [
            np.stack([1 + trace, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                      m[..., 1, 0] - m[..., 0, 1]], axis=-1),
            np.stack([m[..., 2, 1] - m[..., 1, 2], 1 + m00 - m11 - m22,
                      m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]], axis=-1),
            np.stack([m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0],
                      1 - m00 + m11 - m22, m[..., 1, 2] + m[..., 2, 1]], axis=-1),
            np.stack([m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0],
                      m[..., 1, 2] + m[..., 2, 1], 1 - m00 - m11 + m22], axis=-1),
        ],
        axis=-2,
    )  # (..., 4 branches, 4 components)
    diag = np.stack([1 + trace, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22],
                    axis=-1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = quat_normalize(q)
    return np.where(q[..., :1] < 0, -q, q)


def quat_from_axis_angle(axis: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Axis ``(..., 3)`` (normalised here) and angle ``(...)`` rad → ``(..., 4)``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    half = 0.5 * np.asarray(angle_rad, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * a], axis=-1)


def quat_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Exponential map: rotation vectors ``(..., 3)`` rad → unit quaternions ``(..., 4)``."""
    v = np.asarray(rotvec, dtype=float)
    angle = np.linalg.norm(v, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(θ/2)/θ, with its series below 1e-4 rad (error < 1e-17)
    small = angle < 1e-4
    safe = np.where(small, 1.0, angle)
    k = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / safe)
    return np.concatenate([np.cos(half), k * v], axis=-1)


def rotvec_from_quat(quat_wxyz: np.ndarray) -> np.ndarray:
    """Logarithm map: ``(..., 4)`` → rotation vectors ``(..., 3)`` with angle in ``[0, π]``.

    Accurate near 0 (series) and near π (``atan2`` of the vector norm, never ``acos``).
    """
    q = quat_normalize(quat_wxyz)
    q = np.where(q[..., :1] < 0, -q, q)
    w = q[..., :1]
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    small = s < 1e-6
    safe_s = np.where(small, 1.0, s)
    # 2·atan2(s, w)/s → 2/w · (1 − s²/(3w²)) as s → 0 (w → 1 there)
    w_small = np.where(small, w, 1.0)
    series = 2.0 / w_small * (1.0 - s**2 / (3.0 * w_small**2))
    k = np.where(small, series, 2.0 * np.arctan2(s, w) / safe_s)
    return k * v


def axis_angle_from_quat(quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(..., 4)`` → (unit axis ``(..., 3)``, angle ``(...)`` rad in ``[0, π]``).

    For the identity the axis is ``(1, 0, 0)`` by convention.
    """
    rv = rotvec_from_quat(quat_wxyz)
    angle = np.linalg.norm(rv, axis=-1)
    safe = np.where(angle > _EPS, angle, 1.0)[..., None]
    axis = np.where(angle[..., None] > _EPS, rv / safe, np.array([1.0, 0.0, 0.0]))
    return axis, angle


def matrix_from_rotvec(rotvec: np.ndarray) -> np.ndarray:
    """Exponential map: rotation vectors ``(..., 3)`` rad → ``(..., 3, 3)`` (Rodrigues)."""
    v = np.asarray(rotvec, dtype=float)
    theta = np.linalg.norm(v, axis=-1)[..., None, None]
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(theta) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(theta)) / safe**2)
    k = _skew(v)
    return np.eye(3) + a * k + b * (k @ k)


def matrix_from_axis_angle(axis: ArrayLike, angle_rad: ArrayLike) -> np.ndarray:
    """Axis ``(..., 3)`` (normalised here) and angle ``(...)`` rad → ``(..., 3, 3)``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    return matrix_from_rotvec(a * np.asarray(angle_rad, dtype=float)[..., None])


def rotvec_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """Logarithm map: ``(..., 3, 3)`` → rotation vectors ``(..., 3)``, robust at 0 and π."""
    return rotvec_from_quat(quat_from_matrix(matrix))


def matrix_from_rpy(rpy_rad: np.ndarray) -> np.ndarray:
    """``(..., 3)`` (roll, pitch, yaw) rad → ``(..., 3, 3)``: ``Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    r, p, y = np.moveaxis(np.asarray(rpy_rad, dtype=float), -1, 0)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rows = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def rpy_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` → (roll, pitch, yaw) rad, ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.

    Pitch in ``[-π/2, π/2]``, roll and yaw in ``(-π, π]``; at gimbal lock roll is 0.
    """
    m = np.asarray(matrix, dtype=float)
    cp = np.hypot(m[..., 0, 0], m[..., 1, 0])
    pitch = np.arctan2(-m[..., 2, 0], cp)
    lock = cp < 1e-9
    roll = np.where(lock, 0.0, np.arctan2(m[..., 2, 1], m[..., 2, 2]))
    yaw = np.where(lock, np.arctan2(-m[..., 0, 1], m[..., 1, 1]),
                   np.arctan2(m[..., 1, 0], m[..., 0, 0]))
    return np.stack([roll, pitch, yaw], axis=-1)


def quat_from_rpy(rpy_rad: np.ndarray) -> np.ndarray:
    """``(..., 3)`` (roll, pitch, yaw) rad → ``(..., 4)``; convention of :func:`matrix_from_rpy`."""
    r, p, y = np.moveaxis(0.5 * np.asarray(rpy_rad, dtype=float), -1, 0)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    q = np.stack(
        [
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ],
        axis=-1,
    )
    return np.where(q[..., :1] < 0, -q, q)


def rpy_from_quat(quat_wxyz: np.ndarray) -> np.ndarray:
    """``(..., 4)`` → (roll, pitch, yaw) rad; see :func:`rpy_from_matrix`."""
    return rpy_from_matrix(matrix_from_quat(quat_wxyz))


def quat_continuous(quats_wxyz: np.ndarray) -> np.ndarray:
    """A sequence ``(n, ..., 4)`` with signs flipped so consecutive dots are ``>= 0``.

    The rotations are unchanged; interpolating the result takes the short way between keys.
    """
    q = quat_normalize(quats_wxyz).copy()
    for i in range(1, q.shape[0]):
        flip = np.sum(q[i] * q[i - 1], axis=-1, keepdims=True) < 0
        q[i] = np.where(flip, -q[i], q[i])
    return q


def slerp(q0_wxyz: np.ndarray, q1_wxyz: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Spherical linear interpolation on the shortest arc.

    ``q0, q1``: ``(..., 4)``; ``u``: fraction ``(...)``, broadcast against the quaternions'
    leading shape (``q0, q1`` of shape ``(4,)`` with ``u`` of shape ``(n,)`` give ``(n, 4)``).
    ``u = 0`` gives ``q0``, ``u = 1`` gives ``±q1``; the angular speed is constant in ``u``.
    """
    q0 = quat_normalize(q0_wxyz)
    q1 = quat_normalize(q1_wxyz)
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)
    # q0 ⊗ exp(u · log(q0* ⊗ q1)): exact for every angle, no division by sin(Ω)
    rel = rotvec_from_quat(quat_multiply(quat_conjugate(q0), q1))
    uu = np.asarray(u, dtype=float)[..., None]
    return quat_multiply(q0, quat_from_rotvec(uu * rel))


def slerp_angular_velocity(q0_wxyz: np.ndarray, q1_wxyz: np.ndarray) -> np.ndarray:
    """World-frame angular velocity of :func:`slerp` per unit ``u``, ``(..., 3)`` rad.

    Divide by the segment's duration (s) for rad/s; it is constant along the segment.
    """
    q0 = quat_normalize(q0_wxyz)
    q1 = quat_normalize(q1_wxyz)
    return rotvec_from_quat(quat_multiply(q1, quat_conjugate(q0)))


def angular_velocity_from_quat_derivative(quat_wxyz: np.ndarray, qdot: np.ndarray) -> np.ndarray:
    """World-frame angular velocity ``ω = 2 · vec(q̇ ⊗ q*)`` for unit ``q`` ``(..., 4)`` and its
    time derivative ``q̇`` ``(..., 4)`` (1/s) → ``(..., 3)`` rad/s."""
    return 2.0 * quat_multiply(qdot, quat_conjugate(quat_wxyz))[..., 1:]


def squad_controls(quats_wxyz: np.ndarray) -> np.ndarray:
    """Inner control quaternions of squad for a key sequence ``(n, ..., 4)`` → ``(n, ..., 4)``.

    ``s_i = q_i ⊗ exp(−(log(q_i* ⊗ q_{i+1}) + log(q_i* ⊗ q_{i−1})) / 4)``; the end keys are
    their own controls. The keys are first made sign-continuous (:func:`quat_continuous`); the
    controls belong to those signs. Segment ``i`` is then
    ``squad(q_i, q_{i+1}, s_i, s_{i+1}, u)``, C¹ across keys for evenly spaced key times.
    """
    q = quat_continuous(quats_wxyz)
    s = q.copy()
    if q.shape[0] > 2:
        mid = q[1:-1]
        inv = quat_conjugate(mid)
        # rotvec = 2·log(q) and exp(L) = quat_from_rotvec(2L): the factors of 2 cancel
        a = rotvec_from_quat(quat_multiply(inv, q[2:]))
        b = rotvec_from_quat(quat_multiply(inv, q[:-2]))
        s[1:-1] = quat_multiply(mid, quat_from_rotvec(-(a + b) / 4.0))
    return s


def squad(
    q0_wxyz: np.ndarray, q1_wxyz: np.ndarray, s0_wxyz: np.ndarray, s1_wxyz: np.ndarray,
    u: np.ndarray,
) -> np.ndarray:
    """Spherical quadrangle interpolation between keys ``q0, q1`` with controls ``s0, s1``.

    ``squad = slerp(slerp(q0, q1, u), slerp(s0, s1, u), 2u(1 − u))``; shapes as in
    :func:`slerp`. Passes through ``q0`` at ``u = 0`` and ``q1`` at ``u = 1``.
    """
    uu = np.asarray(u, dtype=float)
    return slerp(slerp(q0_wxyz, q1_wxyz, uu), slerp(s0_wxyz, s1_wxyz, uu), 2.0 * uu * (1.0 - uu))


def _skew(v: np.ndarray) -> np.ndarray:
    x, y, z = np.moveaxis(v, -1, 0)
    o = np.zeros_like(x)
    return np.stack(
        [np.stack([o, -z, y], -1), np.stack([z, o, -x], -1), np.stack([-y, x, o], -1)], -2
    )
