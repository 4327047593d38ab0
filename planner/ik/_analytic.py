"""Closed-form inverse kinematics for the common servo-arm families, found from the geometry.

The families are recognised from a chain's screw axes at ``q = 0`` (product of exponentials:
``world_from_ee(q) = exp(ξ₀q₀) ⋯ exp(ξₙ₋₁qₙ₋₁) · world_from_ee(0)``), read off the chain's
own forward kinematics and geometric Jacobian, never from an arm's name:

- **yaw-pitch** (OpenManipulator-X kind): joint 0 turns about an axis ``a``; joints 1…k
  (k = 2 or 3) turn about parallel axes perpendicular to ``a`` (the planar pitch chain); an
  optional last joint rolls about an axis in the pitch plane through the end-effector point.
  The pitch plane may be offset sideways from the yaw axis (shoulder offset). Branches: yaw
  front/back × elbow up/down (4). With three pitch joints the tool pitch (the sum of the
  pitch angles) is the free parameter: taken from the target's orientation for pose, axis
  and pitch tasks and from the seed for position-only tasks.
- **spherical wrist** (6 joints): joints 0-2 are a yaw-pitch chain placing the wrist centre
  (the common point of axes 3, 4, 5), joints 3-5 orient the tool (Paden–Kahan subproblems 2
  and 1). Branches: yaw front/back × elbow up/down × wrist flip (8).

Geometry that matches only within ``tol`` (1 mm, 1 mrad by default) is still treated as a
family: the closed form is then a seed that the numeric solver polishes. Chains that match
no family (prismatic joints, 7 joints, a wrist with offsets) return ``None`` from
:func:`detect` and are solved numerically.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["Family", "detect", "branches", "in_plane_angle", "nearest_branch", "rotation",
           "wrap_to_limits"]

_TWO_PI = 2.0 * np.pi
_PITCH_GRID = 32  # tool pitches tried for position-only tasks of three-pitch arms


@dataclass(frozen=True, eq=False)
class Family:
    """A recognised arm family and the geometry its closed form needs (world frame, q = 0).

    ``kind`` is ``"yaw_pitch"`` or ``"spherical_wrist"``; ``n_pitch`` the pitch joints after
    the yaw joint; ``roll`` whether a wrist-roll joint ends a yaw-pitch chain; ``origin`` a
    point on the yaw axis ``yaw_axis``; ``pitch_axis`` the common direction ``d`` of the pitch
    axes (``sigma`` ±1 each relative to it); ``plane_points`` the pitch axes' points in the
    pitch plane ``(k, 2)`` as (radial, height) coordinates; ``end_point`` the point the
    planar chain places (end effector or wrist centre) in world and ``end_plane`` in the
    plane; ``lateral_m`` its offset along ``d`` from the yaw axis; ``axes`` all joint axes
    ``(n, 3)``; ``world_from_ee0`` the end-effector pose at ``q = 0``.
    """

    kind: str
    n_joints: int
    n_pitch: int
    roll: bool
    origin: np.ndarray
    yaw_axis: np.ndarray
    pitch_axis: np.ndarray
    radial_axis: np.ndarray
    sigma: np.ndarray
    plane_points: np.ndarray
    end_point: np.ndarray
    end_plane: np.ndarray
    lateral_m: float
    axes: np.ndarray
    world_from_ee0: np.ndarray
    wrist_u: np.ndarray  # a unit vector perpendicular to the last axis (for subproblem 1)


# ``rotation`` and ``_skew`` are the closed form's own copies of ``planner.rotations``'
# ``matrix_from_axis_angle`` and its skew matrix, for one fixed unit axis ``(3,)``: K and K²
# once per axis instead of per angle, no normalisation, no small-angle series. On a desk6
# axis that is 7.7 µs against 40 µs per call (1.2 µs against 18 µs for the skew matrix), and
# ``branches`` makes a dozen such calls per solve; tests/planner/test_ik_analytic.py pins
# both to the shared functions.
def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation(axis: np.ndarray, angle_rad: np.ndarray) -> np.ndarray:
    """Rodrigues about one fixed unit ``axis (3,)``: ``angle (...)`` rad → ``(..., 3, 3)``."""
    k = _skew(np.asarray(axis, dtype=float))
    t = np.asarray(angle_rad, dtype=float)[..., None, None]
    return np.eye(3) + np.sin(t) * k + (1.0 - np.cos(t)) * (k @ k)


def _sp1(axis: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Paden–Kahan subproblem 1: the angle about the fixed unit ``axis (3,)`` turning
    ``p (..., 3)`` onto ``q (..., 3)`` (their parts perpendicular to the axis), rad."""
    sin_part = np.sum(q * (p @ _skew(axis).T), -1)  # axis · (p × q)
    cos_part = np.sum(p * q, -1) - (p @ axis) * (q @ axis)
    return np.arctan2(sin_part, cos_part)


def in_plane_angle(fam: Family, v: np.ndarray) -> np.ndarray:
    """The angle of vector ``v (..., 3)`` in the zero-yaw pitch plane (radial → up), rad."""
    return np.arctan2(v @ fam.yaw_axis, v @ fam.radial_axis)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _parallel(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return bool(np.linalg.norm(np.cross(a, b)) < tol)


class _Kinematic(Protocol):
    """What :func:`detect` reads of a chain (a ``planner.kinematics.Chain`` has it)."""

    @property
    def n_joints(self) -> int: ...

    def fk_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


def detect(chain: _Kinematic, tol: float = 1e-3) -> Family | None:
    """The closed-form family of ``chain`` or ``None`` (then only the numeric solver applies).

    Uses ``chain.n_joints`` and ``chain.fk_and_jacobian(q)`` at ``q = 0`` only. ``tol`` is
    both metres (points on axes) and radians (parallel/perpendicular axes).
    """
    n = int(chain.n_joints)
    if n < 3 or n > 6:
        return None
    world_from_ee0, jac = chain.fk_and_jacobian(np.zeros(n))
    world_from_ee0 = np.array(world_from_ee0, dtype=float)
    jac = np.asarray(jac, dtype=float)
    p_ee = world_from_ee0[:3, 3]
    axes = jac[3:].T.copy()
    if np.any(np.abs(np.linalg.norm(axes, axis=1) - 1.0) > 1e-9):
        return None  # a prismatic (or otherwise non-revolute) joint
    # J_v column = ω × (p_ee − o): the foot of the perpendicular from p_ee onto each axis
    points = p_ee + np.cross(axes, jac[:3].T)
    a0, d = axes[0], axes[1]
    if abs(a0 @ d) > tol:
        return None
    k = 1
    while 1 + k < n and _parallel(axes[1 + k], d, tol):
        k += 1
    sigma = np.sign(axes[1 : 1 + k] @ d)
    rest = n - 1 - k
    radial = np.cross(a0, d)
    wrist_u = np.zeros(3)
    if n == 6 and k == 2:
        kind, roll = "spherical_wrist", False
        w = axes[3:6]
        if _parallel(w[0], w[1], tol) or _parallel(w[1], w[2], tol):
            return None
        proj = np.eye(3)[None] - w[:, :, None] * w[:, None, :]
        centre = np.linalg.solve(proj.sum(0), np.einsum("kij,kj->i", proj, points[3:6]))
        dist = np.linalg.norm((proj @ (centre - points[3:6])[:, :, None])[..., 0], axis=1)
        if np.any(dist > tol):
            return None
        end = centre
        wrist_u = _unit(np.cross(w[2], w[1]))
    elif k in (2, 3) and rest in (0, 1):
        kind, roll, end = "yaw_pitch", rest == 1, p_ee
        if roll:
            r = axes[-1]
            off = (p_ee - points[-1]) - r * (r @ (p_ee - points[-1]))
            if abs(r @ d) > tol or np.linalg.norm(off) > tol:
                return None
            wrist_u = d
    else:
        return None
    rel = points[1 : 1 + k] - points[0]
    plane = np.stack([rel @ radial, rel @ a0], -1)
    e_rel = end - points[0]
    return Family(
        kind=kind, n_joints=n, n_pitch=k, roll=roll, origin=points[0], yaw_axis=a0,
        pitch_axis=d, radial_axis=radial, sigma=sigma, plane_points=plane, end_point=end,
        end_plane=np.array([e_rel @ radial, e_rel @ a0]), lateral_m=float(e_rel @ d),
        axes=axes, world_from_ee0=world_from_ee0, wrist_u=wrist_u,
    )


def _yaw(fam: Family, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Yaw branches (front, back) placing world point ``p (..., 3)`` in the pitch plane.

    Returns ``theta0 (..., 2)``, the in-plane target ``(..., 2, 2)`` (radial, height), the
    cosine between the plane's radial direction and the horizontal direction to the target
    ``(..., 2)``, and ``ok (..., 2)`` (False when the target lies inside the lateral offset).
    """
    v = p - fam.origin
    x, y, z = v @ fam.radial_axis, -(v @ fam.pitch_axis), v @ fam.yaw_axis
    s = fam.lateral_m
    rho2 = x * x + y * y
    ok = rho2 >= s * s - 1e-12
    r_abs = np.sqrt(np.maximum(rho2 - s * s, 0.0))
    r = np.stack([r_abs, -r_abs], -1)
    theta0 = np.arctan2(y, x)[..., None] - np.arctan2(-s, r)
    target = np.stack([r, np.broadcast_to(z[..., None], r.shape)], -1)
    cos_radial = r / np.sqrt(np.maximum(rho2, 1e-300))[..., None]
    return theta0, target, cos_radial, np.stack([ok, ok], -1)


def _two_link(
    p1: np.ndarray, l1: np.ndarray, l2: np.ndarray, target: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planar 2R: in-plane angles ``(phi1, phi2)`` each ``(..., 2)`` (elbow ±) and ``ok``."""
    a, b = np.hypot(*l1), np.hypot(*l2)
    w = target - p1
    c = (np.sum(w * w, -1) - a * a - b * b) / (2.0 * a * b)
    ok = np.abs(c) <= 1.0 + 1e-9
    psi = np.arccos(np.clip(c, -1.0, 1.0))
    psi = np.stack([psi, -psi], -1)
    ang1 = np.arctan2(l1[1], l1[0])
    phi2 = psi - (np.arctan2(l2[1], l2[0]) - ang1)
    phi1 = np.arctan2(w[..., 1], w[..., 0])[..., None] - (
        ang1 + np.arctan2(b * np.sin(psi), a + b * np.cos(psi))
    )
    return phi1, phi2, np.stack([ok, ok], -1)


def _planar(
    fam: Family, target2: np.ndarray, total: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """Pitch angles ``(..., 2 elbow, k)`` (joint angles, not in-plane) and ``ok (..., 2)``.

    ``target2 (..., 2)`` is the in-plane end point; ``total (...)`` the in-plane tool angle
    (sum of in-plane pitch angles) for three pitch joints.
    """
    pts = fam.plane_points
    if fam.n_pitch == 2:
        phi1, phi2, ok = _two_link(pts[0], pts[1] - pts[0], fam.end_plane - pts[1], target2)
        phis = [phi1, phi2]
    else:
        assert total is not None
        l3 = fam.end_plane - pts[2]
        c, s = np.cos(total), np.sin(total)
        wrist = target2 - np.stack([c * l3[0] - s * l3[1], s * l3[0] + c * l3[1]], -1)
        phi1, phi2, ok = _two_link(pts[0], pts[1] - pts[0], pts[2] - pts[1], wrist)
        phis = [phi1, phi2, total[..., None] - phi1 - phi2]
    return np.stack(phis, -1) * fam.sigma, ok


def _wrist(
    fam: Family, world_from_wrist_rot: np.ndarray, seed_roll: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Angles of axes 3-5 ``(..., 2 flips, 3)`` realising rotation ``(..., 3, 3)``; ``ok``."""
    w3, w4, w5 = fam.axes[3], fam.axes[4], fam.axes[5]
    q = world_from_wrist_rot @ w5
    k = w3 @ w4
    a3q, a4p = q @ w3, w5 @ w4
    alpha = (a3q - k * a4p) / (1.0 - k * k)
    beta = (a4p - k * a3q) / (1.0 - k * k)
    cross = _skew(w3) @ w4
    g2 = (1.0 - alpha**2 - beta**2 - 2.0 * alpha * beta * k) / (cross @ cross)
    ok = g2 >= -1e-9
    g = np.sqrt(np.maximum(g2, 0.0))
    g = np.stack([g, -g], -1)
    c = alpha[..., None, None] * w3 + beta[..., None, None] * w4 + g[..., None] * cross
    th4 = _sp1(w4, w5, c)
    th3 = _sp1(w3, c, q[..., None, :])
    # at the wrist singularity (c on axis 3) axis 3 is free: keep the seed's roll (minimal change)
    degenerate = np.linalg.norm(c - w3 * (c @ w3)[..., None], axis=-1) < 1e-9
    th3 = np.where(degenerate, seed_roll[..., None], th3)
    r34 = rotation(w3, th3) @ rotation(w4, th4)
    r5 = np.swapaxes(r34, -1, -2) @ world_from_wrist_rot[..., None, :, :]
    th5 = _sp1(w5, fam.wrist_u, r5 @ fam.wrist_u)
    return np.stack([th3, th4, th5], -1), np.stack([ok, ok], -1)


def branches(
    fam: Family,
    world_from_target: np.ndarray,
    q0: np.ndarray,
    kind: str,
    tool_axis_ee: np.ndarray,
    pitch_rad: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """All closed-form solutions: ``q (..., n_branches, n)`` and ``ok (..., n_branches)``.

    ``world_from_target (..., 4, 4)``; ``q0 (..., n)`` the seed (free parameters, the wrist
    singularity); ``kind`` the task (``"pose"``, ``"position"``, ``"position+pitch"``,
    ``"position+axis"``); ``pitch_rad (...)`` the target tool pitch for ``"position+pitch"``
    (radians from horizontal in the vertical plane through the yaw axis and the target).
    ``ok`` is False where the branch cannot reach the point; joint limits are not applied here.
    """
    rot_t, p_t = world_from_target[..., :3, :3], world_from_target[..., :3, 3]
    rot_m = fam.world_from_ee0[:3, :3]
    rot_rel = rot_t @ rot_m.T  # = Π exp(ω_i q_i) (rotation part)
    if fam.kind == "spherical_wrist":
        p_end = np.einsum("...ij,j->...i", rot_rel, fam.end_point - fam.world_from_ee0[:3, 3]) + p_t
    else:
        p_end = p_t
    theta0, target2, cos_radial, ok_yaw = _yaw(fam, p_end)  # (..., 2)
    total = None
    if fam.n_pitch == 3:
        yaw_rot = rotation(fam.yaw_axis, theta0)  # (..., 2, 3, 3)
        if kind == "position":
            # the tool pitch is free: the seed's (minimal change) or, where that cannot
            # reach, the nearest of a grid of pitches
            grid = np.linspace(-np.pi, np.pi, _PITCH_GRID, endpoint=False)
            seed_total = np.asarray(q0[..., 1:4] @ fam.sigma)
            cand = np.concatenate([seed_total[..., None], np.broadcast_to(
                grid, seed_total.shape + grid.shape)], -1)  # (..., G + 1)
            g = cand.shape[-1]
            total = np.repeat(cand[..., None, :], 2, -2).reshape(cand.shape[:-1] + (2 * g,))
            theta0 = np.repeat(theta0, g, -1)
            target2 = np.repeat(target2, g, -2)
            ok_yaw = np.repeat(ok_yaw, g, -1)
        elif kind == "position+pitch":
            assert pitch_rad is not None
            psi = np.arctan2(np.abs(cos_radial) * np.sin(pitch_rad)[..., None],
                             np.sign(cos_radial) * np.cos(pitch_rad)[..., None])
            total = psi - in_plane_angle(fam, rot_m @ tool_axis_ee)
        else:
            yaw_t = np.swapaxes(yaw_rot, -1, -2)
            if kind == "position+axis":
                u = rot_m @ tool_axis_ee
                v = (yaw_t @ (rot_t @ tool_axis_ee)[..., None, :, None])[..., 0]
            else:
                u = fam.axes[-1] if fam.roll else fam.radial_axis
                v = (yaw_t @ rot_rel[..., None, :, :]) @ u
            total = _sp1(fam.pitch_axis, u, v)
    pitch, ok_pl = _planar(fam, target2, total)  # (..., 2 yaw, 2 elbow, k)
    shape = pitch.shape[:-3] + (2 * pitch.shape[-3],)
    cols = [np.broadcast_to(theta0[..., None, None], pitch.shape[:-1] + (1,)), pitch]
    ok = (ok_yaw[..., :, None] & ok_pl).reshape(shape)
    if fam.kind == "spherical_wrist":
        q3 = np.concatenate(cols, -1).reshape(shape + (3,))
        r123 = rotation(fam.yaw_axis, q3[..., 0]) @ rotation(
            fam.pitch_axis, q3[..., 1:3] @ fam.sigma
        )
        wrist_rot = np.swapaxes(r123, -1, -2) @ rot_rel[..., None, :, :]
        seed_roll = np.broadcast_to(q0[..., 3, None], shape)
        q_w, ok_w = _wrist(fam, wrist_rot, seed_roll)  # (..., 4, 2, 3)
        q = np.concatenate([np.broadcast_to(q3[..., None, :], q_w.shape), q_w], -1)
        return q.reshape(shape[:-1] + (8, 6)), (ok[..., None] & ok_w).reshape(shape[:-1] + (8,))
    if fam.roll:
        if kind == "pose":
            tot = pitch @ fam.sigma  # (..., 2, 2)
            pre = rotation(fam.yaw_axis, theta0[..., None]) @ rotation(fam.pitch_axis, tot)
            rem = np.swapaxes(pre, -1, -2) @ rot_rel[..., None, None, :, :]
            d = fam.pitch_axis
            roll = _sp1(fam.axes[-1], d, rem @ d)
        else:
            roll = np.broadcast_to(q0[..., -1, None, None], pitch.shape[:-1])
        cols.append(roll[..., None])
    q = np.concatenate(cols, -1).reshape(shape + (fam.n_joints,))
    if kind in ("pose", "position+axis"):
        # fewer than six joints: the other yaw branch points the tool elsewhere; keep only
        # the branches whose orientation is (as near as any branch gets to) the target's
        pitch_sum = q[..., 1 : 1 + fam.n_pitch] @ fam.sigma
        rot = rotation(fam.yaw_axis, q[..., 0]) @ rotation(fam.pitch_axis, pitch_sum)
        if fam.roll:
            rot = rot @ rotation(fam.axes[-1], q[..., -1])
        if kind == "pose":
            err = np.linalg.norm(rot - rot_rel[..., None, :, :], axis=(-2, -1))
        else:
            achieved = rot @ (rot_m @ tool_axis_ee)
            err = np.linalg.norm(achieved - (rot_t @ tool_axis_ee)[..., None, :], axis=-1)
        ok &= err <= np.min(np.where(ok, err, np.inf), -1, keepdims=True) + 1e-6
    return q, ok


def wrap_to_limits(q: np.ndarray, q_ref: np.ndarray, lower: np.ndarray, upper: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Each angle of ``q (..., n)`` moved by whole turns to the copy nearest ``q_ref`` (broadcast
    against ``q``), then by one more turn into ``[lower, upper]`` where that copy lies outside;
    not clipped. Returns it and ``inside (...)``: every joint within the limits (1e-9 rad slack).
    """
    q = q + _TWO_PI * np.round((q_ref - q) / _TWO_PI)
    # the same 1e-9 rad slack as the inside test: a copy a hair beyond a limit is inside,
    # and turning it by a whole turn would throw it out of the limits
    q = np.where(q > upper + 1e-9, q - _TWO_PI, q)
    q = np.where(q < lower - 1e-9, q + _TWO_PI, q)
    return q, np.all((q >= lower - 1e-9) & (q <= upper + 1e-9), -1)


def nearest_branch(
    q_branches: np.ndarray,
    ok: np.ndarray,
    q_ref: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The branch nearest ``q_ref (..., n)`` (minimal change) among those inside the limits.

    Each angle is first moved by whole turns to the copy nearest ``q_ref`` that lies in
    ``[lower, upper]``. Returns ``q (..., n)`` (``q_ref`` where no branch qualifies) and
    ``found (...)``.
    """
    ref = q_ref[..., None, :]
    q, inside = wrap_to_limits(q_branches, ref, lower, upper)
    inside = inside & ok
    q = np.clip(q, lower, upper)
    dist = np.where(inside, np.sum((q - ref) ** 2, -1), np.inf)
    best = np.argmin(dist, -1)
    chosen = np.take_along_axis(q, best[..., None, None], -2)[..., 0, :]
    found = np.any(inside, -1)
    return np.where(found[..., None], chosen, q_ref), found
