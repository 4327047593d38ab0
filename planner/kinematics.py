"""Forward kinematics and the geometric Jacobian of a serial chain, as nested transforms.

A :class:`Chain` is built from a body tree the way MuJoCo builds one: each body sits at a
fixed ``parent_from_body`` (pos, quat), and its joints act in order, a hinge at anchor ``p``
about axis ``a`` (body frame) being ``Trans(p) · Rot(a, q − ref) · Trans(−p)`` and a slide
``Trans(a · (q − ref))``. :meth:`Chain.from_links` folds every fixed transform into one 4×4
per joint, in a frame whose origin is the joint's anchor and whose z axis is the joint's
axis, so that

    world_from_ee = world_from_base @ F[0] @ M(q0) @ F[1] @ M(q1) @ … @ M(q_{n−1}) @ F[n]

with ``M`` a rotation about z (hinge) or a translation along z (slide). Batch FK is then a
column mix and one matmul per joint, vectorised over any number of configurations.

Frames (``X_from_Y`` maps coordinates in ``Y`` to coordinates in ``X``):

- ``world``: MuJoCo's world frame. ``base``: the frame of the parent of the first body that
  carries a joint (the arm's fixed base; the world itself if the arm hangs off the world).
- ``joint i``: origin at joint i's anchor, z along its axis, after its motion.
- ``body i``: the MuJoCo body frame of the body that carries joint i, with the motion of
  joint i and of earlier joints of the same body applied (for a body with one joint this is
  MuJoCo's ``xpos``/``xmat`` of that body).
- ``ee``: the end-effector site (or body) frame.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from inbetween.planner.arrays import frozen_array
from inbetween.planner.errors import PlannerError
from inbetween.planner.rotations import matrix_from_quat

__all__ = ["Chain", "JointSpec", "LinkSpec", "transform"]

HINGE = "hinge"
SLIDE = "slide"
_BIG_BATCH = 64  # from here on the column-mix sweep beats building every joint's 4×4 first


def transform(pos: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
              quat_wxyz: Sequence[float] | np.ndarray = (1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
    """A ``(4, 4)`` homogeneous transform from a position (m) and a quaternion (normalised)."""
    out = np.eye(4)
    out[:3, :3] = matrix_from_quat(np.asarray(quat_wxyz, dtype=float))
    out[:3, 3] = np.asarray(pos, dtype=float)
    return out


@dataclass(frozen=True)
class JointSpec:
    """One joint of a body, in the body frame: ``kind`` "hinge" or "slide", ``axis`` (3,)
    (normalised here), ``anchor`` (3,) m, ``ref`` the joint value (rad or m) of the body's
    authored pose (MuJoCo's ``qpos0``)."""

    name: str
    kind: str
    axis: tuple[float, float, float]
    anchor: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ref: float = 0.0


@dataclass(frozen=True)
class LinkSpec:
    """A body: its name, ``parent_from_body`` position (m) and quaternion, and its joints."""

    name: str
    pos: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]
    joints: tuple[JointSpec, ...] = ()


def _z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation whose z column is the unit vector ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclass(frozen=True, eq=False)
class Chain:
    """A serial kinematic chain, world → end effector. Build it with :meth:`from_links`.

    Attributes:
        joint_names: the chain's joints, root first; ``n_joints`` of them.
        joint_kinds: "hinge" or "slide" per joint.
        world_from_base: ``(4, 4)`` the fixed base placement (see the module doc).
        fixed: ``(n_joints + 1, 4, 4)``: ``base_from_joint0`` (at zero motion),
            ``joint{i−1}_from_joint{i}`` (motion of i−1 applied, not of i), ``joint{n−1}_from_ee``.
        joint_from_body: ``(n_joints, 4, 4)``: body frame of joint i's body in joint i's frame.
        body_from_ee: ``(4, 4)`` the end-effector offset in its body (a site's pos/quat).
        axes, anchors: ``(n_joints, 3)`` each joint's unit axis and anchor (m) in its body frame.
        q_ref: ``(n_joints,)`` the joint values of the authored pose (MuJoCo ``qpos0``).
        body_names: the body of each joint. ``base``: the base body's name. ``ee``: the
            end-effector's name.
        lower, upper: ``(n_joints,)`` the joint limits, rad (m for a slide); ``-inf``/``+inf``
            where a joint has none (a continuous hinge), the default. IK takes them as its
            default limits.
    """

    joint_names: tuple[str, ...]
    joint_kinds: tuple[str, ...]
    world_from_base: np.ndarray
    fixed: np.ndarray
    joint_from_body: np.ndarray
    body_from_ee: np.ndarray
    axes: np.ndarray
    anchors: np.ndarray
    q_ref: np.ndarray
    body_names: tuple[str, ...]
    base: str = "world"
    ee: str = "ee"
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    _world_from_joint0: np.ndarray = field(init=False, repr=False)
    _hinge: tuple[bool, ...] = field(init=False, repr=False)
    _hinge_idx: np.ndarray = field(init=False, repr=False)
    _slide_idx: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for name, shape in (("world_from_base", (4, 4)), ("fixed", (n + 1, 4, 4)),
                            ("joint_from_body", (n, 4, 4)), ("body_from_ee", (4, 4)),
                            ("axes", (n, 3)), ("anchors", (n, 3)), ("q_ref", (n,))):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != shape:
                raise PlannerError(f"chain {self.ee}: {name} has shape {value.shape}, "
                                   f"expected {shape}")
            object.__setattr__(self, name, frozen_array(value))
        self._freeze_limits(n)
        bad = [k for k in self.joint_kinds if k not in (HINGE, SLIDE)]
        if len(self.joint_kinds) != n or bad:
            raise PlannerError(f"chain {self.ee}: joint kinds must be hinge/slide per joint, "
                               f"got {self.joint_kinds}")
        first = frozen_array(self.world_from_base @ self.fixed[0])
        object.__setattr__(self, "_world_from_joint0", first)
        object.__setattr__(self, "_hinge", tuple(k == HINGE for k in self.joint_kinds))
        hinge = np.array(self._hinge, dtype=bool)
        object.__setattr__(self, "_hinge_idx", np.flatnonzero(hinge))
        object.__setattr__(self, "_slide_idx", np.flatnonzero(~hinge))

    def _freeze_limits(self, n: int) -> None:
        """Check and freeze ``lower``/``upper`` (None: unlimited), so that ``replace`` works."""
        for name, default in (("lower", -math.inf), ("upper", math.inf)):
            given = getattr(self, name)
            value = np.full(n, default) if given is None else np.array(given, dtype=float)
            if value.shape != (n,) or np.any(np.isnan(value)):
                raise PlannerError(f"chain {self.ee}: {name} limits need {n} numbers (one per "
                                   f"joint), got {np.asarray(given).tolist()}")
            object.__setattr__(self, name, frozen_array(value))
        assert self.lower is not None and self.upper is not None
        bad = np.flatnonzero(~(self.lower <= self.upper))
        if bad.size:
            j = bad[0]
            raise PlannerError(f"chain {self.ee}: joint {self.joint_names[j]} lower limit "
                               f"{self.lower[j]:.6g} is above its upper limit {self.upper[j]:.6g}")

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_links(
        cls,
        links: Sequence[LinkSpec],
        body_from_ee: np.ndarray | None = None,
        ee: str | None = None,
        world_from_root: np.ndarray | None = None,
        lower: Sequence[float] | np.ndarray | None = None,
        upper: Sequence[float] | np.ndarray | None = None,
    ) -> Chain:
        """The chain through ``links`` (root first, each the child of the one before).

        ``world_from_root`` places the parent of ``links[0]`` (identity: the world itself);
        ``body_from_ee`` (4, 4) places the end effector in the last link (identity: the body).
        Links before the first joint become part of ``world_from_base``. ``lower``/``upper``
        ``(n_joints,)`` rad (m for slides) are the joint limits (default: none, ±inf).
        """
        pending = np.eye(4) if world_from_root is None else np.asarray(world_from_root, float)
        world_from_base: np.ndarray | None = None
        base = "world"
        names: list[str] = []
        kinds: list[str] = []
        fixed: list[np.ndarray] = []
        j_from_b: list[np.ndarray] = []
        axes: list[np.ndarray] = []
        anchors: list[np.ndarray] = []
        refs: list[float] = []
        bodies: list[str] = []
        for k, link in enumerate(links):
            if world_from_base is None and link.joints:
                world_from_base, pending = pending, np.eye(4)
                base = links[k - 1].name if k else "world"
            pending = pending @ transform(link.pos, link.quat_wxyz)
            for joint in link.joints:
                axis = np.asarray(joint.axis, dtype=float)
                norm = float(np.linalg.norm(axis))
                if not norm > 1e-12 or not math.isfinite(norm):
                    raise PlannerError(f"joint {joint.name}: axis {tuple(axis)} has no direction")
                if joint.kind not in (HINGE, SLIDE):
                    raise PlannerError(f"joint {joint.name}: kind {joint.kind!r} is not hinge "
                                       f"or slide")
                axis = axis / norm
                body_from_joint = np.eye(4)
                body_from_joint[:3, :3] = _z_to(axis)
                body_from_joint[:3, 3] = joint.anchor
                fixed.append(pending @ body_from_joint)
                inverse = np.eye(4)
                inverse[:3, :3] = body_from_joint[:3, :3].T
                inverse[:3, 3] = -body_from_joint[:3, :3].T @ body_from_joint[:3, 3]
                j_from_b.append(inverse)
                pending = inverse
                names.append(joint.name)
                kinds.append(joint.kind)
                axes.append(axis)
                anchors.append(np.asarray(joint.anchor, dtype=float))
                refs.append(float(joint.ref))
                bodies.append(link.name)
        if world_from_base is None:
            raise PlannerError(f"chain to {ee or 'the end effector'} has no joints")
        ee_offset = np.eye(4) if body_from_ee is None else np.asarray(body_from_ee, float)
        fixed.append(pending @ ee_offset)
        return cls(
            joint_names=tuple(names), joint_kinds=tuple(kinds), world_from_base=world_from_base,
            fixed=np.stack(fixed), joint_from_body=np.stack(j_from_b), body_from_ee=ee_offset,
            axes=np.stack(axes), anchors=np.stack(anchors), q_ref=np.array(refs),
            body_names=tuple(bodies), base=base,
            ee=ee or (links[-1].name if links else "ee"),
            lower=None if lower is None else np.asarray(lower, dtype=float),
            upper=None if upper is None else np.asarray(upper, dtype=float),
        )

    def with_base(self, world_from_base: np.ndarray) -> Chain:
        """The same chain with its base placed at ``world_from_base`` (4, 4)."""
        return replace(self, world_from_base=np.asarray(world_from_base, dtype=float))

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    # ----------------------------------------------------------------- kinematics
    def _flat(self, q: np.ndarray) -> tuple[np.ndarray, tuple[int, ...]]:
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.n_joints:
            raise PlannerError(f"chain {self.ee}: q has shape {q.shape}, expected "
                               f"(..., {self.n_joints}) for joints {', '.join(self.joint_names)}")
        lead = q.shape[:-1]
        return q.reshape(-1, self.n_joints) - self.q_ref, lead

    def _motions(self, q: np.ndarray, after: np.ndarray) -> np.ndarray:
        """``M(q_i) @ after[i]`` for every joint at once: flat ``q`` (N, n), ``after`` (n, 4, 4)
        → (N, n, 4, 4). A rotation about z mixes rows 0 and 1; a slide along z adds to row 2."""
        out = np.array(np.broadcast_to(after, q.shape + (4, 4)))
        h, sl = self._hinge_idx, self._slide_idx
        if h.size:
            qh = q[:, h, None]
            c, s = np.cos(qh), np.sin(qh)
            r0, r1 = after[h, 0], after[h, 1]
            out[:, h, 0] = c * r0 - s * r1
            out[:, h, 1] = s * r0 + c * r1
        if sl.size:
            out[:, sl, 2] += q[:, sl, None] * after[sl, 3]
        return out

    def _sweep(self, q: np.ndarray, keep: bool) -> tuple[np.ndarray, list[np.ndarray]]:
        """Run the chain on flat ``q`` (N, n): ``world_from_ee`` as (N, 3, 4) and, if ``keep``,
        every ``world_from_joint i`` (N, 3, 4) before its motion (its z axis and origin, the
        joint's world axis and anchor, are the same after it)."""
        n_batch = q.shape[0]
        t = np.broadcast_to(self._world_from_joint0[:3], (n_batch, 3, 4))
        frames: list[np.ndarray] = []
        if n_batch < _BIG_BATCH:
            # few configurations: all motions in one vectorised step, then a matmul per joint
            steps = self._motions(q, self.fixed[1:])
            for i in range(self.n_joints):
                if keep:
                    frames.append(t)
                t = t @ steps[:, i]
            return t, frames
        # many: mix two columns per joint in place, then one BLAS call (N·3, 4) @ (4, 4)
        c_all, s_all = np.cos(q), np.sin(q)
        for i in range(self.n_joints):
            if keep:
                frames.append(t)
            moved = np.array(t)
            if self._hinge[i]:
                c, s = c_all[:, i, None], s_all[:, i, None]
                moved[:, :, 0] = c * t[:, :, 0] + s * t[:, :, 1]
                moved[:, :, 1] = c * t[:, :, 1] - s * t[:, :, 0]
            else:
                moved[:, :, 3] += q[:, i, None] * t[:, :, 2]
            t = (moved.reshape(-1, 4) @ self.fixed[i + 1]).reshape(n_batch, 3, 4)
        return t, frames

    @staticmethod
    def _homogeneous(t: np.ndarray, lead: tuple[int, ...]) -> np.ndarray:
        out = np.zeros(t.shape[:-2] + (4, 4))
        out[..., :3, :] = t
        out[..., 3, 3] = 1.0
        return out.reshape(lead + t.shape[1:-2] + (4, 4))

    def fk(self, q: np.ndarray) -> np.ndarray:
        """``world_from_ee``: joint values ``q (..., n_joints)`` (rad / m) → ``(..., 4, 4)``."""
        qf, lead = self._flat(q)
        t, _ = self._sweep(qf, keep=False)
        return self._homogeneous(t, lead)

    def fk_all(self, q: np.ndarray) -> np.ndarray:
        """Frames along the chain: ``q (..., n_joints)`` → ``(..., n_joints + 1, 4, 4)``.

        Entry ``i < n_joints`` is ``world_from_body i`` (the body carrying joint i, moved by
        joint i and the joints before it; MuJoCo's ``xpos``/``xmat`` for a one-joint body);
        the last entry is ``world_from_ee``.
        """
        qf, lead = self._flat(q)
        t, frames = self._sweep(qf, keep=True)
        to_body = self._motions(qf, self.joint_from_body)
        bodies = [f @ to_body[:, i] for i, f in enumerate(frames)]
        out = np.stack(bodies + [t], axis=1)
        return self._homogeneous(out, lead)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """Geometric Jacobian at the end-effector point, world frame: ``(..., 6, n_joints)``.

        Rows 0–2: linear velocity of the ee point (m/s per unit q̇), rows 3–5: angular
        velocity (rad/s per unit q̇); MuJoCo's ``mj_jacSite`` ``jacp`` stacked on ``jacr``.
        """
        return self.fk_and_jacobian(q)[1]

    def fk_and_jacobian(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``world_from_ee (..., 4, 4)`` and the Jacobian ``(..., 6, n_joints)`` in one pass."""
        qf, lead = self._flat(q)
        t, frames = self._sweep(qf, keep=True)
        axes_origins = np.stack(frames, axis=-1)  # (N, 3, 4, n): column 2 axis, 3 anchor
        z = axes_origins[:, :, 2]
        lever = t[:, :, 3, None] - axes_origins[:, :, 3]
        jac = np.empty((qf.shape[0], 6, self.n_joints))
        # z × lever, written out: np.cross costs more than the whole product on small batches
        jac[:, 0] = z[:, 1] * lever[:, 2] - z[:, 2] * lever[:, 1]
        jac[:, 1] = z[:, 2] * lever[:, 0] - z[:, 0] * lever[:, 2]
        jac[:, 2] = z[:, 0] * lever[:, 1] - z[:, 1] * lever[:, 0]
        jac[:, 3:] = z
        if self._slide_idx.size:
            jac[:, :3, self._slide_idx] = z[:, :, self._slide_idx]
            jac[:, 3:, self._slide_idx] = 0.0
        return self._homogeneous(t, lead), jac.reshape(lead + (6, self.n_joints))
