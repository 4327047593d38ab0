"""Servo limits: scan a motion on a dense grid for position, velocity, acceleration and jerk.

A *motion* is any callable ``sample(t_s) -> (q, qd, qdd)`` taking times ``(n,)`` in seconds
and returning three ``(n, n_joints)`` arrays (rad, rad/s, rad/s²) — the planner's exact
evaluator, or a :class:`~planner.trajectory.Trajectory` (its ``at_time`` is used).
:func:`check_limits` reports one :class:`Violation` per contiguous exceeded span per joint
per kind, with the worst value, its time, the limit and the span; ``planner.timing`` retimes
a motion that fails.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from inbetween.planner.arm import Arm
from inbetween.planner.errors import PlannerError
from inbetween.planner.trajectory import Trajectory

__all__ = ["KINDS", "LimitReport", "Motion", "Violation", "as_sampler", "check_limits"]

Motion = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
KINDS = ("position", "velocity", "acceleration", "jerk")
UNITS = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3"}
_OVER = 1.0 + 1e-9  # a value at its limit (to rounding) is not a violation


def _fmt(x: float) -> str:
    """Three significant digits, trailing zeros kept (5.21, 3.00, -0.142, 123, 4567)."""
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:#.3g}"


@dataclass(frozen=True)
class Violation:
    """One contiguous span over which one joint exceeds one limit.

    ``value`` is the worst (signed) value, reached at ``t_s``; ``limit`` is the limit it
    crosses (the bound for position, the positive magnitude otherwise); ``ratio`` is
    ``|value|/limit`` (for position: distance from mid-range over half the range); the span
    ``[t0_s, t1_s]`` is where the limit is exceeded (crossings interpolated between samples).
    """

    kind: str
    joint: str
    t_s: float
    value: float
    limit: float
    unit: str
    t0_s: float
    t1_s: float
    ratio: float

    def message(self) -> str:
        """One line: what, which joint, how far, when, against which limit."""
        if self.kind == "position":
            side = "upper" if self.value > self.limit else "lower"
            over = f"{_fmt(abs(self.value - self.limit))} rad over"
            lim = f"{side} limit {_fmt(self.limit)} rad"
        else:
            pct = 100.0 * (self.ratio - 1.0)
            over = f"{pct:.0f}% over" if pct >= 1.0 else f"{pct:.2g}% over"
            lim = f"limit {_fmt(self.limit)} {self.unit}"
        return (
            f"{self.kind} of {self.joint} reaches {_fmt(self.value)} {self.unit}"
            f" at t={self.t_s:.3f} s ({lim}, {over})"
            f" between {self.t0_s:.2f} s and {self.t1_s:.2f} s"
        )

    def __str__(self) -> str:
        return self.message()


@dataclass(frozen=True, eq=False)
class LimitReport:
    """The result of :func:`check_limits`.

    ``worst_ratio[joint][kind]`` is the largest value/limit over the grid (0 where the limit
    is infinite; position as in :class:`Violation`); ``jerk`` appears only when checked.

    Attributes:
        ok: no violation.
        violations: one :class:`Violation` per exceeded span per joint per kind, in time order.
        worst_ratio: joint → kind → the largest ratio of value to limit, dimensionless.
        joint_names: the joints checked, in the arm's order.
        t_start_s, t_end_s: the span scanned, s.
        grid_dt_s: the grid step, s.
        n_samples: the grid's number of times.
    """

    ok: bool
    violations: tuple[Violation, ...]
    worst_ratio: Mapping[str, Mapping[str, float]]
    joint_names: tuple[str, ...]
    t_start_s: float
    t_end_s: float
    grid_dt_s: float
    n_samples: int

    def summary(self) -> list[str]:
        """Readable lines: a verdict with the closest call, then one line per violation."""
        span = f"{self.t_start_s:.2f}-{self.t_end_s:.2f} s ({self.n_samples} samples)"
        if self.ok:
            joint, kind, r = max(
                ((j, k, r) for j, d in self.worst_ratio.items() for k, r in d.items()),
                key=lambda x: x[2], default=("-", "-", 0.0),
            )
            return [f"within limits over {span}; closest: {kind} of {joint} at {r:.0%} of limit"]
        head = f"{len(self.violations)} limit violation(s) over {span}"
        return [head, *(v.message() for v in self.violations)]

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data."""
        return {
            "ok": self.ok,
            "t_start_s": self.t_start_s, "t_end_s": self.t_end_s,
            "grid_dt_s": self.grid_dt_s, "n_samples": self.n_samples,
            "violations": [{**v.__dict__, "message": v.message()} for v in self.violations],
            "worst_ratio": {j: dict(d) for j, d in self.worst_ratio.items()},
        }


def as_sampler(motion: Motion | Trajectory, arm: Arm) -> Motion:
    """``motion`` as a callable in ``arm``'s joint order (Trajectory columns matched by name)."""
    if not isinstance(motion, Trajectory):
        return motion
    missing = [j for j in arm.joint_names if j not in motion.joint_names]
    if missing:
        raise PlannerError(
            f"trajectory has no joint {missing[0]!r} of arm {arm.name}; "
            f"its joints are {', '.join(motion.joint_names)}"
        )
    cols = [motion.joint_names.index(j) for j in arm.joint_names]
    if cols == list(range(len(cols))) and len(cols) == motion.n_joints:
        return motion.at_time

    def reordered(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        q, qd, qdd = motion.at_time(t)
        return q[:, cols], qd[:, cols], qdd[:, cols]

    return reordered


def _evaluate(motion: Motion, t: np.ndarray, arm: Arm) -> tuple[np.ndarray, ...]:
    out = tuple(np.asarray(a, dtype=float) for a in motion(t))
    for name, a in zip(("q", "qd", "qdd"), out, strict=True):
        if a.shape != (t.shape[0], arm.n_joints):
            raise PlannerError(
                f"motion returned {name} of shape {a.shape}, expected {(t.shape[0], arm.n_joints)}"
            )
        bad = np.argwhere(~np.isfinite(a))
        if bad.size:
            i, j = bad[0]
            raise PlannerError(
                f"motion {name} is not finite at t={t[i]:.6g} s, joint {arm.joint_names[j]}"
            )
    return out


def _limit(kind: str, arm: Arm, jerk: np.ndarray) -> np.ndarray:
    """The magnitude limit ``(n_joints,)`` of a derivative kind (jerk: the one given)."""
    return {"velocity": arm.velocity_limit, "acceleration": arm.acceleration_limit}.get(kind, jerk)


def _ratios(kind: str, x: np.ndarray, arm: Arm, jerk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ratio, exceeded) arrays ``(n, joints)`` for one kind."""
    if kind == "position":
        lo, hi = arm.lower, arm.upper
        half = (hi - lo) / 2.0
        finite = np.isfinite(half) & (half > 0)
        half_eff = np.where(finite, half, 1.0)  # an unbounded or zero range: excess in rad + 1
        mid = np.where(finite, (np.where(finite, hi, 0.0) + np.where(finite, lo, 0.0)) / 2.0, 0.0)
        excess = np.maximum(x - hi, lo - x)
        exceeded = excess > 1e-9 * np.maximum(1.0, np.abs(np.where(x > hi, hi, lo)))
        within = np.where(finite, np.abs(x - mid) / half_eff, 0.0)
        return np.where(exceeded, 1.0 + np.maximum(excess, 0.0) / half_eff, within), exceeded
    ratio = np.abs(x) / _limit(kind, arm, jerk)
    return ratio, ratio > _OVER


def check_limits(
    motion: Motion | Trajectory,
    arm: Arm,
    *,
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    grid_dt_s: float = 1e-3,
    jerk_limit: float | Sequence[float] | np.ndarray | None = None,
) -> LimitReport:
    """Scan ``motion`` on a dense grid against ``arm``'s limits.

    Args:
        motion: ``sample(t_s (n,)) -> (q, qd, qdd)`` each ``(n, n_joints)`` in the arm's joint
            order, or a :class:`Trajectory` (columns matched to the arm by joint name).
        arm: position limits (rad), ``velocity_limit`` (rad/s), ``acceleration_limit``
            (rad/s²); ``inf`` limits are not checked.
        t_start_s, t_end_s: the span to scan, s (default: a Trajectory's own span).
        grid_dt_s: the grid step, s (the grid holds both ends).
        jerk_limit: rad/s³, a scalar or ``(n_joints,)``; jerk (finite differences of ``qdd``
            on the grid) is checked only when given.
    Returns:
        A :class:`LimitReport`; each peak of q, qd, qdd is refined on a finer local grid.
    """
    sampler = as_sampler(motion, arm)
    if t_start_s is None or t_end_s is None:
        if not isinstance(motion, Trajectory):
            raise PlannerError("check_limits needs t_start_s and t_end_s for a callable motion")
        t_start_s = float(motion.t[0]) if t_start_s is None else t_start_s
        t_end_s = float(motion.t[-1]) if t_end_s is None else t_end_s
    t0, t1 = float(t_start_s), float(t_end_s)
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise PlannerError(f"check_limits: span {t0:.6g} s to {t1:.6g} s is empty or not finite")
    if not grid_dt_s > 0:
        raise PlannerError(f"check_limits: grid_dt_s must be positive, got {grid_dt_s}")
    n = max(3, int(math.ceil((t1 - t0) / grid_dt_s - 1e-9)) + 1)
    t = np.linspace(t0, t1, n)
    dt = (t1 - t0) / (n - 1)
    q, qd, qdd = _evaluate(sampler, t, arm)
    kinds: list[tuple[str, np.ndarray]] = [("position", q), ("velocity", qd), ("acceleration", qdd)]
    jerk = np.full(arm.n_joints, np.inf)
    if jerk_limit is not None:
        jerk = np.broadcast_to(np.asarray(jerk_limit, dtype=float), (arm.n_joints,)).copy()
        if not np.all(jerk > 0):
            raise PlannerError(f"check_limits: jerk limits must be positive, got {jerk}")
        kinds.append(("jerk", np.gradient(qdd, t, axis=0, edge_order=2)))

    worst = {j: {} for j in arm.joint_names}
    found: list[Violation] = []
    for kind, x in kinds:
        ratio, exceeded = _ratios(kind, x, arm, jerk)
        for j, name in enumerate(arm.joint_names):
            worst[name][kind] = float(ratio[:, j].max())
        edges = np.diff(np.concatenate([np.zeros((1, arm.n_joints), bool), exceeded,
                                        np.zeros((1, arm.n_joints), bool)]).astype(np.int8), axis=0)
        for j in range(arm.n_joints):
            starts = np.flatnonzero(edges[:, j] == 1).tolist()
            ends = np.flatnonzero(edges[:, j] == -1).tolist()
            r = ratio[:, j]
            for a, b in zip(starts, ends, strict=True):  # exceeded on samples a .. b-1
                i = a + int(np.argmax(r[a:b]))
                found.append(_violation(kind, arm, j, x[:, j], r, t, a, b - 1, i, jerk))
    found = _refine(found, sampler, arm, dt)
    for v in found:
        worst[v.joint][v.kind] = max(worst[v.joint][v.kind], v.ratio)
    found.sort(key=lambda v: (v.t0_s, KINDS.index(v.kind), arm.joint_names.index(v.joint)))
    return LimitReport(
        ok=not found, violations=tuple(found),
        worst_ratio=MappingProxyType({j: MappingProxyType(d) for j, d in worst.items()}),
        joint_names=arm.joint_names, t_start_s=t0, t_end_s=t1, grid_dt_s=dt, n_samples=n,
    )


def _violation(kind: str, arm: Arm, j: int, x: np.ndarray, r: np.ndarray, t: np.ndarray,
               a: int, b: int, i: int, jerk: np.ndarray) -> Violation:
    def crossing(inside: int, outside: int) -> float:
        if outside < 0 or outside >= t.shape[0]:
            return float(t[inside])
        ro, ri = r[outside], r[inside]  # the ratio passes 1 between the two samples
        f = (1.0 - ro) / (ri - ro) if ri != ro else 1.0
        return float(t[outside] + np.clip(f, 0.0, 1.0) * (t[inside] - t[outside]))

    value = float(x[i])
    if kind == "position":
        limit = float(arm.upper[j] if value > arm.upper[j] else arm.lower[j])
    else:
        limit = float(_limit(kind, arm, jerk)[j])
    return Violation(kind, arm.joint_names[j], float(t[i]), value, limit, UNITS[kind],
                     crossing(a, a - 1), crossing(b, b + 1), float(r[i]))


def _refine(found: list[Violation], motion: Motion, arm: Arm, dt: float) -> list[Violation]:
    """Move each q/qd/qdd peak to the best of 41 exact samples within ±1 grid step."""
    todo = [v for v in found if v.kind != "jerk"]
    if not todo:
        return found
    offsets = np.linspace(-dt, dt, 41)
    tt = np.concatenate([np.clip(v.t_s + offsets, v.t0_s, v.t1_s) for v in todo])
    out = _evaluate(motion, tt, arm)
    refined = {}
    no_jerk = np.full(arm.n_joints, np.inf)
    for k, v in enumerate(todo):
        j = arm.joint_names.index(v.joint)
        rows = slice(k * 41, (k + 1) * 41)
        x = out[KINDS.index(v.kind)][rows]
        r = _ratios(v.kind, x, arm, no_jerk)[0][:, j]
        i = int(np.argmax(r))
        if r[i] > v.ratio:
            refined[id(v)] = Violation(v.kind, v.joint, float(tt[rows][i]), float(x[i, j]),
                                       v.limit, v.unit, v.t0_s, v.t1_s, float(r[i]))
    return [refined.get(id(v), v) for v in found]
