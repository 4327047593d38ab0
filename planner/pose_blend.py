"""Pose blending: blend shapes for arms.

Named poses ``P_i`` (joint angles) are mixed
relative to a rest pose ``R`` (the arm's home pose in a clip) with animated weights
``w_i(t)``: ``q = R + Σ_i w_i (P_i − R)``, the blend-shape form (a weight of 1 reaches the
pose, 0 leaves it out; weights are not normalised to sum 1, so poses that move different
joints combine freely). Since ``q`` is linear in the weights, ``q̇ = Σ ẇ_i (P_i − R)`` and
``q̈ = Σ ẅ_i (P_i − R)`` (the chain rule through the weight curves).

:func:`pose_blend` builds one from named poses and weight functions (e.g.
:func:`planner.blend.ramp`); :func:`clip_pose_blend` from a clip's ``[poses.*]`` and
``[weights.*]``. A :class:`PoseBlend` is a motion (``sample(t) -> (q, qd, qdd)``) that
the layers, crossfades and loops of :mod:`planner.blend` combine like any other.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from inbetween.planner.blend import Samples, WeightFn, as_times, weight_columns
from inbetween.planner.errors import PlannerError
from inbetween.planner.keycurves import weight_track_curve
from inbetween.planner.keyframes import Clip

__all__ = ["PoseBlend", "clip_pose_blend", "pose_blend"]


@dataclass(frozen=True, eq=False)
class PoseBlend:
    """``q = rest + Σ_i w_i(t) (pose_i − rest)`` over ``joint_names``.

    Attributes:
        joint_names: the blended joints, column order.
        duration_s: the motion's length, s.
        pose_names: the poses, in the order of the rows of ``deltas``.
        rest: the rest pose, rad, ``(joints,)``.
        deltas: ``pose_i − rest``, rad, ``(poses, joints)``.
        weights: one weight function per pose.
    """

    joint_names: tuple[str, ...]
    duration_s: float
    pose_names: tuple[str, ...]
    rest: np.ndarray
    deltas: np.ndarray
    weights: tuple[WeightFn, ...]

    def sample(self, t_s: np.ndarray) -> Samples:
        """Positions, velocities, accelerations at ``t_s (n,)``, each ``(n, joints)``."""
        t = as_times(t_s)
        parts = [weight_columns(fn, t) for fn in self.weights]
        w, wd, wdd = (np.concatenate([p[k] for p in parts], axis=1) for k in range(3))
        return self.rest + w @ self.deltas, wd @ self.deltas, wdd @ self.deltas

    __call__ = sample


def pose_blend(
    rest: Mapping[str, float] | Sequence[float],
    poses: Mapping[str, Mapping[str, float]],
    weights: Mapping[str, WeightFn],
    *,
    joint_names: Sequence[str],
    duration_s: float,
) -> PoseBlend:
    """Blend named poses with animated weights (the blend-shape form, relative to ``rest``).

    Args:
        rest: the rest pose, rad: joint → angle, or ``(joints,)`` in ``joint_names`` order.
        poses: pose name → {joint → angle, rad}; a joint a pose does not name stays at rest
            in that pose (its delta is 0).
        weights: pose name → weight function ``w(t) -> (w, ẇ, ẅ)``; one per pose.
        joint_names: the joints of the result, column order.
        duration_s: the motion's length, s.

    Returns:
        A :class:`PoseBlend` over ``joint_names``: ``sample(t (n,))`` gives ``(n, joints)``
        positions, velocities, accelerations in rad, rad/s, rad/s².
    """
    names = tuple(joint_names)
    if isinstance(rest, Mapping):
        missing = [j for j in names if j not in rest]
        if missing:
            raise PlannerError(f"pose blend: the rest pose has no joint {missing[0]!r}")
        rest_q = np.array([rest[j] for j in names], dtype=float)
    else:
        rest_q = np.array(rest, dtype=float).reshape(-1)
        if rest_q.shape != (len(names),):
            raise PlannerError(f"pose blend: rest has {rest_q.shape[0]} angles for "
                               f"{len(names)} joints")
    extra = sorted(set(weights) - set(poses))
    if extra:
        raise PlannerError(f"pose blend: weight {extra[0]!r} names no pose; poses: "
                           f"{', '.join(poses)}")
    unweighted = [p for p in poses if p not in weights]
    if unweighted:
        raise PlannerError(f"pose blend: pose {unweighted[0]!r} has no weight")
    if not poses:
        raise PlannerError("pose blend: no poses")
    deltas = np.zeros((len(poses), len(names)))
    for i, (pose, angles) in enumerate(poses.items()):
        for joint, value in angles.items():
            if joint not in names:
                raise PlannerError(f"pose blend: pose {pose!r} names joint {joint!r}, not one "
                                   f"of {', '.join(names)}")
            if not math.isfinite(value):
                raise PlannerError(f"pose blend: pose {pose!r} joint {joint}: {value!r} is "
                                   "not finite")
            deltas[i, names.index(joint)] = value - rest_q[names.index(joint)]
    rest_q.setflags(write=False)
    deltas.setflags(write=False)
    return PoseBlend(names, float(duration_s), tuple(poses), rest_q, deltas,
                     tuple(weights[p] for p in poses))


def clip_pose_blend(clip: Clip, rest: Sequence[float] | np.ndarray,
                    joint_names: Sequence[str]) -> PoseBlend | None:
    """The pose blend of a clip's ``[poses.*]`` and ``[weights.*]``, over the joints it moves.

    ``rest`` ``(len(joint_names),)`` rad is the arm's home pose (in ``joint_names`` order);
    the result's columns are :attr:`Clip.blended_joints`. ``None`` when nothing is weighted.
    Poses without a weight track take no part.
    """
    columns = clip.blended_joints
    if not columns:
        return None
    names = tuple(joint_names)
    home = np.asarray(rest, dtype=float).reshape(-1)
    tracks = {w.pose: w for w in clip.weights}
    poses = {p.name: dict(p.joints) for p in clip.poses if p.name in tracks}
    weights = {}
    for pose in poses:
        curve = weight_track_curve(clip, tracks[pose])
        weights[pose] = curve.sample
    return pose_blend([home[names.index(j)] for j in columns], poses, weights,
                      joint_names=columns, duration_s=clip.length_s)
