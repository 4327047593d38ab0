"""Layering, crossfades and loops of motions, and the weights that fade them.

A *motion* is anything with ``sample(t (n,)) -> (q, qd, qdd)``, each ``(n, joints)`` in
rad, rad/s, rad/s², and ``duration_s`` (and usually ``joint_names``):
:class:`~planner.pipeline.ClipMotion` is one. Every combinator here returns a motion of the
same kind, exact (no resampling), so retiming, simulation and streaming consume it as they
consume a clip; :func:`to_trajectory` samples one into a :class:`Trajectory`.

**Pose blending** (blend shapes: named poses mixed by animated weights) is
:mod:`planner.pose_blend`; its weights are the weight functions of this module.

**Additive layer.** ``q = b(t) + w(t)·l(t − t₀)``: a small motion ``l`` (offsets, rad, e.g.
a wave around zero) on top of a base ``b``, faded by ``w``; the derivatives by the product
rule, ``q̇ = ḃ + ẇ l + w l̇`` and ``q̈ = b̈ + ẅ l + 2 ẇ l̇ + w l̈``.

**Crossfade.** From ``a`` to ``b`` (started at ``t₀``) over ``[t₀, t₀ + T]`` with a weight
``w`` rising 0 → 1: ``q = (1 − w) a + w b``, ``q̇ = (1 − w) ȧ + w ḃ + ẇ (b − a)``,
``q̈ = (1 − w) ä + w b̈ + 2 ẇ (ḃ − ȧ) + ẅ (b − a)``. With smoothstep (C1: ``ẇ = 0`` at both
ends) position and velocity are continuous at both joins; smootherstep (the default, C2)
keeps the acceleration continuous too.

**Loops.** :func:`loop_motion` plays a motion ``n`` times, sampling it at ``t mod period``;
a looping clip (``loop = true``) returns to its first pose with the same velocity, so every
join is continuous (checked unless ``check=False``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from inbetween.planner.easing import EASINGS
from inbetween.planner.errors import PlannerError
from inbetween.planner.trajectory import Trajectory, sample_times

__all__ = [
    "AdditiveLayer",
    "Crossfade",
    "LoopedMotion",
    "Motion",
    "Ramp",
    "Samples",
    "WeightFn",
    "additive_layer",
    "as_times",
    "crossfade",
    "loop_motion",
    "ramp",
    "to_trajectory",
    "weight_columns",
]

Samples = tuple[np.ndarray, np.ndarray, np.ndarray]
#: ``w(t (n,)) -> (w, ẇ, ẅ)``: arrays of shape ``(n,)`` or ``(n, 1)``, dimensionless, 1/s, 1/s².
WeightFn = Callable[[np.ndarray], Samples]


class Motion(Protocol):
    """What the combinators consume and return."""

    duration_s: float

    def sample(self, t_s: np.ndarray) -> Samples: ...


def as_times(t_s: np.ndarray) -> np.ndarray:
    """``t_s`` as a flat float array, s, ``(n,)``."""
    return np.asarray(t_s, dtype=float).reshape(-1)


def weight_columns(fn: WeightFn, t: np.ndarray) -> Samples:
    """``fn(t)`` as three ``(n, 1)`` columns ``(w, ẇ, ẅ)``, for ``t`` of shape ``(n,)``."""
    def column(x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float).reshape(t.shape[0], 1)

    w, wd, wdd = fn(t)
    return column(w), column(wd), column(wdd)


@dataclass(frozen=True)
class Ramp:
    """A weight that holds ``start_value`` until ``start_s``, eases to ``end_value`` by ``end_s``,
    then holds it. ``ease`` is an easing name (``smoothstep``: C1, ``smootherstep``: C2)."""

    start_s: float
    end_s: float
    ease: str = "smootherstep"
    start_value: float = 0.0
    end_value: float = 1.0

    def __call__(self, t_s: np.ndarray) -> Samples:
        t = as_times(t_s)
        length = self.end_s - self.start_s
        u = np.clip((t - self.start_s) / length, 0.0, 1.0)
        e, d1, d2 = EASINGS[self.ease](u)
        inside = (t > self.start_s) & (t < self.end_s)
        span = self.end_value - self.start_value
        return (self.start_value + span * e, np.where(inside, span * d1 / length, 0.0),
                np.where(inside, span * d2 / length**2, 0.0))


def ramp(start_s: float, end_s: float, ease: str = "smootherstep", *, start_value: float = 0.0,
         end_value: float = 1.0) -> Ramp:
    """A weight easing from ``start_value`` to ``end_value`` over ``[start_s, end_s]``, s."""
    if not (math.isfinite(start_s) and math.isfinite(end_s) and start_s < end_s):
        raise PlannerError(f"ramp: needs finite start < end, got [{start_s:g}, {end_s:g}] s")
    if ease not in EASINGS:
        raise PlannerError(f"ramp: unknown ease {ease!r}; known: {', '.join(EASINGS)}")
    return Ramp(float(start_s), float(end_s), ease, float(start_value), float(end_value))


@dataclass(frozen=True, eq=False)
class AdditiveLayer:
    """``q = base(t) + w(t) · (layer(t − start_s) − reference)``; see :func:`additive_layer`."""

    base: Motion
    layer: Motion
    weight: WeightFn
    start_s: float
    reference: np.ndarray
    duration_s: float

    def sample(self, t_s: np.ndarray) -> Samples:
        """Positions, velocities, accelerations at ``t_s (n,)``, each ``(n, joints)``."""
        t = as_times(t_s)
        b, bd, bdd = self.base.sample(t)
        lq, ld, ldd = self.layer.sample(t - self.start_s)
        lq = lq - self.reference
        w, wd, wdd = weight_columns(self.weight, t)
        return (b + w * lq, bd + wd * lq + w * ld, bdd + wdd * lq + 2 * wd * ld + w * ldd)

    __call__ = sample

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(getattr(self.base, "joint_names", ()))


def additive_layer(
    base: Motion,
    layer: Motion,
    weight: WeightFn | float = 1.0,
    *,
    start_s: float = 0.0,
    reference: Sequence[float] | np.ndarray | None = None,
) -> AdditiveLayer:
    """Add ``layer`` (offsets, started at ``start_s``) on top of ``base``, scaled by ``weight``.

    Args:
        base, layer: motions over the same joints (``(n, joints)`` samples).
        weight: a weight function ``w(t) -> (w, ẇ, ẅ)`` (e.g. :func:`ramp`) or a constant.
        start_s: when the layer's time 0 falls on the base's clock, s.
        reference: subtracted from the layer's positions to make them offsets, rad,
            ``(joints,)``; default zeros (a layer keyed as offsets). For a layer clip on an
            arm, its home pose is the natural reference.

    The result lasts as long as the longer of the two.

    Returns:
        An :class:`AdditiveLayer`, a motion over the base's joints: ``sample(t (n,))`` gives
        ``(n, joints)`` positions, velocities, accelerations in rad, rad/s, rad/s²;
        ``duration_s`` is ``max(base, start_s + layer)``, s.
    """
    n_base = _width(base)
    if _width(layer) != n_base:
        raise PlannerError(f"additive layer: the layer has {_width(layer)} joints, the base "
                           f"{n_base}")
    ref = np.zeros(n_base) if reference is None else np.array(reference, dtype=float).reshape(-1)
    if ref.shape != (n_base,):
        raise PlannerError(f"additive layer: reference has {ref.shape[0]} angles for "
                           f"{n_base} joints")
    if not callable(weight):
        value = float(weight)
        weight = _Constant(value)
    duration = max(float(base.duration_s), float(start_s) + float(layer.duration_s))
    return AdditiveLayer(base, layer, weight, float(start_s), ref, duration)


@dataclass(frozen=True)
class _Constant:
    value: float

    def __call__(self, t_s: np.ndarray) -> Samples:
        t = as_times(t_s)
        return np.full(t.shape, self.value), np.zeros(t.shape), np.zeros(t.shape)


def _width(motion: Motion) -> int:
    return int(motion.sample(np.zeros(1))[0].shape[1])


@dataclass(frozen=True, eq=False)
class Crossfade:
    """``(1 − w) a + w b(t − start_s)`` with ``w`` easing 0 → 1 over the overlap; see
    :func:`crossfade`."""

    a: Motion
    b: Motion
    start_s: float
    weight: Ramp
    duration_s: float

    def sample(self, t_s: np.ndarray) -> Samples:
        """Positions, velocities, accelerations at ``t_s (n,)``, each ``(n, joints)``."""
        t = as_times(t_s)
        a, ad, add = self.a.sample(t)
        b, bd, bdd = self.b.sample(t - self.start_s)
        w, wd, wdd = weight_columns(self.weight, t)
        d, dd = b - a, bd - ad
        return (a + w * d, ad + w * dd + wd * d, add + w * (bdd - add) + 2 * wd * dd + wdd * d)

    __call__ = sample

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(getattr(self.a, "joint_names", ()))


def crossfade(a: Motion, b: Motion, overlap_s: float, *, start_s: float | None = None,
              ease: str = "smootherstep") -> Crossfade:
    """From ``a`` to ``b`` with an overlap of ``overlap_s`` seconds.

    ``b`` starts (its time 0) at ``start_s``, by default ``a.duration_s − overlap_s`` so the
    fade ends where ``a`` ends; the weight of ``b`` eases from 0 to 1 over
    ``[start_s, start_s + overlap_s]``. ``a`` must be defined (hold) past its end if the
    overlap reaches beyond it, as a clip's motion does. The result lasts until ``b`` ends.
    ``ease`` must start and end with zero slope for a continuous velocity (``smoothstep``,
    ``smootherstep``, ``sine_in_out``, …); ``linear`` is refused.

    Args:
        a, b: motions over the same joints (``(n, joints)`` samples, rad).
        overlap_s: the length of the fade, s, > 0.
        start_s: when ``b``'s time 0 falls on ``a``'s clock, s (default: as above).
        ease: the easing name of ``b``'s weight.

    Returns:
        A :class:`Crossfade`, a motion over the same joints: ``sample(t (n,))`` gives
        ``(n, joints)`` rad, rad/s, rad/s²; ``duration_s`` ends where ``b`` ends, s.
    """
    if not (math.isfinite(overlap_s) and overlap_s > 0):
        raise PlannerError(f"crossfade: overlap_s must be a positive number, got {overlap_s!r}")
    start = float(a.duration_s) - overlap_s if start_s is None else float(start_s)
    if ease not in EASINGS:
        raise PlannerError(f"crossfade: unknown ease {ease!r}; known: {', '.join(EASINGS)}")
    slopes = EASINGS[ease](np.array([0.0, 1.0]))[1]
    if np.abs(slopes).max() > 1e-9:
        raise PlannerError(f"crossfade: ease {ease!r} does not start and end at rest (slopes "
                           f"{slopes[0]:g}, {slopes[1]:g}); the velocity would jump")
    if _width(a) != _width(b):
        raise PlannerError(f"crossfade: {_width(a)} joints fade into {_width(b)}")
    return Crossfade(a, b, start, ramp(start, start + overlap_s, ease),
                     max(start + float(b.duration_s), start + overlap_s))


@dataclass(frozen=True, eq=False)
class LoopedMotion:
    """``motion`` played ``n_loops`` times back to back; see :func:`loop_motion`."""

    motion: Motion
    period_s: float
    n_loops: int

    @property
    def duration_s(self) -> float:
        return self.period_s * self.n_loops

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(getattr(self.motion, "joint_names", ()))

    def sample(self, t_s: np.ndarray) -> Samples:
        """Positions, velocities, accelerations at ``t_s (n,)``, each ``(n, joints)``.

        Before 0 the first pose, from the end on the last pose are held (the inner
        motion's own samples there).
        """
        t = as_times(t_s)
        local = np.mod(t, self.period_s)
        local = np.where(t < 0, t, local)
        local = np.where(t >= self.duration_s, t - self.duration_s + self.period_s, local)
        return self.motion.sample(local)

    __call__ = sample


def loop_motion(motion: Motion, duration_s: float | None = None, n_loops: int = 2, *,
                check: bool = True, tolerance: float = 1e-6) -> LoopedMotion:
    """Repeat ``motion`` (period ``duration_s``, default its own) ``n_loops`` times.

    With ``check`` the join is verified: the end pose equals the start pose and the velocity
    arriving at the end equals the one leaving the start, within ``tolerance`` (rad, rad/s);
    otherwise a one-line error names the joint and the jump (make the clip ``loop = true``).

    Args:
        motion: the motion to repeat (``(n, joints)`` samples, rad).
        duration_s: the period, s (default: ``motion.duration_s``).
        n_loops: how many times to play it, ≥ 1.
        check: verify that the join is continuous.
        tolerance: the largest jump allowed at the join, rad (position) and rad/s (velocity).

    Returns:
        A :class:`LoopedMotion` lasting ``n_loops × period`` s, sampled like ``motion``.
    """
    period = float(motion.duration_s if duration_s is None else duration_s)
    if not (math.isfinite(period) and period > 0):
        raise PlannerError(f"loop: the period must be a positive number of s, got {period!r}")
    if not (isinstance(n_loops, int) and n_loops >= 1):
        raise PlannerError(f"loop: n_loops must be a positive integer, got {n_loops!r}")
    if check:
        eps = 1e-9 * max(period, 1.0)
        q, qd, _ = motion.sample(np.array([0.0, period, period - eps]))
        names = tuple(getattr(motion, "joint_names", ())) or tuple(
            f"column {j}" for j in range(q.shape[1]))
        for label, jump, unit in (("position", q[1] - q[0], "deg"),
                                  ("velocity", qd[2] - qd[0], "deg/s")):
            j = int(np.argmax(np.abs(jump)))
            if abs(jump[j]) > tolerance:
                raise PlannerError(
                    f"loop: joint {names[j]}: the {label} jumps by {math.degrees(jump[j]):.4g} "
                    f"{unit} at the join (t={period:g} s); make the clip loop (loop = true) "
                    "or end it as it starts"
                )
    return LoopedMotion(motion, period, n_loops)


def to_trajectory(motion: Motion, fps: float, joint_names: Sequence[str] | None = None
                  ) -> Trajectory:
    """Sample ``motion`` at ``fps`` from 0 to its duration (inclusive) into a Trajectory.

    Args:
        motion: the motion (``(n, joints)`` samples in rad, rad/s, rad/s²).
        fps: frames per second, 1/s.
        joint_names: the column names (default: ``motion.joint_names``).

    Returns:
        A :class:`Trajectory`: ``t (n,)`` s, ``q``, ``qd``, ``qdd`` ``(n, joints)`` in rad,
        rad/s, rad/s².
    """
    if joint_names is None:
        # a Motion need not name its joints; the built ones (clip motions, blends) do
        joint_names = getattr(motion, "joint_names", None)
        if joint_names is None:
            raise PlannerError("to_trajectory: the motion names no joints; pass joint_names")
    names = tuple(joint_names)
    t = sample_times(float(motion.duration_s), fps)
    q, qd, qdd = motion.sample(t)
    return Trajectory(t=t, q=q, qd=qd, qdd=qdd, joint_names=names)
