"""Key reduction: the fewest keys per joint that reproduce a take within a tolerance.

A cleaned take (:mod:`planner.cleanup`) has a sample every 10 ms; an animator wants a
handful of keys to edit. :func:`reduce_keys` fits each joint separately (separate keys per
attribute) with one of the foundation's curve modes and returns an ordinary
:class:`~planner.keyframes.Clip` whose curves, rebuilt exactly as :func:`planner.plan`
rebuilds them, stay within ``tolerance_deg`` of the take at every sample.

Per joint, keys are a subset of the samples:

1. **Refine** (Douglas–Peucker-like): start from the first and last sample; build the
   curve; in every interval between neighbouring keys where some sample is off by more
   than the tolerance, make the worst sample a key; repeat. It ends: a curve with every
   sample as a key passes through all of them.
2. **Prune**: try to remove each interior key in turn and keep it out when the curve still
   fits (only the samples between the second neighbours on either side can change, since
   an automatic slope depends on the key and its two neighbours).

With ``"hermite"`` or ``"bezier"`` each key carries the take's own slope at that sample
(``tangent_in = tangent_out``: C1), so every key also holds the motion's velocity (an
edited key keeps its speed); on smooth takes it keeps about as many keys as
``"catmull_rom"`` (``benchmarks/bench_reduce.py``), whose keys carry only values (monotone
automatic slopes, the project's default, never overshooting). ``"linear"`` and ``"step"``
are accepted too (a staircase take reduces to its steps).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from inbetween.planner.curves import build_curve
from inbetween.planner.errors import PlannerError
from inbetween.planner.keycurves import joint_track_curve
from inbetween.planner.keyframes import Clip, Key, Track
from inbetween.planner.trajectory import Trajectory

__all__ = ["JointReduction", "ReductionResult", "reduce_keys"]

_REDUCE_MODES = ("catmull_rom", "hermite", "bezier", "linear", "step")
_SLOPED = ("hermite", "bezier")


@dataclass(frozen=True)
class JointReduction:
    """One joint's fit: keys kept, and the worst error of the rebuilt curve (deg) and its time."""

    joint: str
    keys_kept: int
    n_samples: int
    worst_error_deg: float
    worst_time_s: float


@dataclass(frozen=True, eq=False)
class ReductionResult:
    """The reduced clip and how well it fits.

    Attributes:
        clip: an ordinary clip (times from 0: the take's first sample), ready for
            ``dumps_clip``, editing and ``plan``.
        joints: per joint, in the take's column order.
        tolerance_deg: the tolerance asked for.
        mode: the curve mode of every track.
        start_s: the take's first sample time (clip time 0), s.
        ok: every joint within the tolerance at every sample (always true unless the
            take itself is not reproducible, which it always is: the fit can keep every sample).
    """

    clip: Clip
    joints: tuple[JointReduction, ...]
    tolerance_deg: float
    mode: str
    start_s: float
    ok: bool

    @property
    def keys_kept(self) -> int:
        """Keys kept over all joints."""
        return sum(j.keys_kept for j in self.joints)

    @property
    def worst_error_deg(self) -> float:
        """The worst error of any joint, degrees."""
        return max(j.worst_error_deg for j in self.joints)


def _curve_error(t, y, slopes, keys, mode, monotone, lo=0, hi=None) -> np.ndarray:
    """|curve − take| at samples ``lo:hi`` for the keys at sample indices ``keys``."""
    kt = t[keys]
    tangent = None if slopes is None else slopes[keys][:, None]
    curve = build_curve(kt, y[keys][:, None], mode, tangent_in=tangent, tangent_out=tangent,
                        monotone=monotone)
    hi = t.shape[0] if hi is None else hi
    return np.abs(curve.evaluate(t[lo:hi], order=0)[0][:, 0] - y[lo:hi])


def _fit_joint(t, y, slopes, mode, tol, monotone) -> np.ndarray:
    """Sample indices of the kept keys (sorted) for one joint within ``tol`` rad."""
    n = t.shape[0]
    keys = np.array([0, n - 1])
    while True:
        err = _curve_error(t, y, slopes, keys, mode, monotone)
        bad = err > tol
        if not bad.any():
            break
        interval = np.searchsorted(keys, np.arange(n), side="right") - 1
        idx = np.flatnonzero(bad)
        # The worst bad sample of every interval: sort by interval, then by error, descending.
        order = np.lexsort((-err[idx], interval[idx]))
        idx, first = idx[order], np.ones(order.shape[0], dtype=bool)
        first[1:] = interval[idx[1:]] != interval[idx[:-1]]
        keys = np.union1d(keys, idx[first])
    # Prune: a key whose removal leaves the curve within tolerance goes.
    keep = list(keys)
    i = 1
    while i < len(keep) - 1:
        trial = keep[:i] + keep[i + 1:]
        lo, hi = keep[max(i - 2, 0)], keep[min(i + 2, len(keep) - 1)] + 1
        if _curve_error(t, y, slopes, np.array(trial), mode, monotone, lo, hi).max() <= tol:
            keep = trial
        else:
            i += 1
    return np.array(keep)


def _take(take, joint_names) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[str, ...]]:
    qd = None
    if isinstance(take, Trajectory):
        t, q, names, qd = take.t, take.q, take.joint_names, take.qd
    else:
        try:
            t, q = take
        except (TypeError, ValueError):
            raise PlannerError("a take is a Trajectory or a pair (t (n,), q (n, joints))") from None
        names = None
    t = np.array(t, dtype=float).reshape(-1)
    q = np.array(q, dtype=float)
    q = q.reshape(-1, 1) if q.ndim == 1 else q
    if q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise PlannerError(
            f"take positions must be (n, joints) with n = {t.shape[0]}, got shape {q.shape}"
        )
    if t.shape[0] < 2:
        raise PlannerError(f"a take needs at least 2 samples, got {t.shape[0]}")
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)):
        raise PlannerError("take times must be finite and strictly increasing")
    if not np.all(np.isfinite(q)):
        i, j = np.argwhere(~np.isfinite(q))[0]
        raise PlannerError(
            f"take sample {i} (t={t[i]:.6g} s), column {j}: value {q[i, j]} is not finite "
            "(clean the take first: planner.cleanup.clean_take)"
        )
    if joint_names is not None:
        names = tuple(joint_names)
    if names is None:
        raise PlannerError("joint_names are needed for a take given as arrays")
    if len(names) != q.shape[1]:
        raise PlannerError(f"{len(names)} joint names for {q.shape[1]} columns of positions")
    if qd is None:
        qd = np.gradient(q, t, axis=0) if t.shape[0] > 2 else np.zeros_like(q)
    return t, q, np.asarray(qd, dtype=float), tuple(names)


def reduce_keys(
    take: Trajectory | tuple[np.ndarray, np.ndarray],
    *,
    arm: str,
    tolerance_deg: float = 0.5,
    mode: str = "catmull_rom",
    joint_names: Sequence[str] | None = None,
    fps: float | None = None,
    name: str = "",
) -> ReductionResult:
    """Fit the fewest keys per joint that reproduce ``take`` within ``tolerance_deg``.

    Args:
        take: a :class:`Trajectory` (its velocities give the hermite/bezier slopes) or
            ``(t, q)``: times, s, ``(n,)``, strictly increasing; positions, rad,
            ``(n, joints)``, finite (clean a recorded take first).
        arm: the arm name or MJCF path the clip names.
        tolerance_deg: the largest allowed error at any sample, degrees.
        mode: ``"catmull_rom"``, ``"hermite"``, ``"bezier"``, ``"linear"`` or ``"step"``.
        joint_names: the columns' joints (default: the trajectory's).
        fps: the clip's frame rate (default: the take's mean rate, to 0.1 Hz).
        name: the clip's name.

    Returns:
        a :class:`ReductionResult`; errors are measured on the clip's own curves
        (``joint_track_curve``, what ``plan`` uses) at the take's sample times.
    """
    if mode not in _REDUCE_MODES:
        raise PlannerError(f"unknown reduction mode {mode!r}; known: {', '.join(_REDUCE_MODES)}")
    if not (math.isfinite(tolerance_deg) and tolerance_deg > 0):
        raise PlannerError(f"tolerance_deg must be a positive number, got {tolerance_deg!r}")
    t, q, qd, names = _take(take, joint_names)
    start = float(t[0])
    # Key times from 0, rounded to the nanosecond so the clip file reads cleanly.
    rel = np.round(t - start, 9)
    if not np.all(np.diff(rel) > 0):
        raise PlannerError("take samples closer than 1 ns cannot be keys")
    rate = float(round((rel.shape[0] - 1) / rel[-1], 1)) if fps is None else float(fps)
    tol = math.radians(tolerance_deg)
    fit_tol = tol * (1 - 1e-9)  # headroom for the degree round trip of the clip file
    sloped = mode in _SLOPED
    tracks = []
    for j, joint in enumerate(names):
        slopes = qd[:, j] if sloped else None
        kept = _fit_joint(rel, q[:, j], slopes, mode, fit_tol, monotone=True)
        keys = tuple(
            Key(float(rel[i]), float(q[i, j]),
                tangent_in=float(slopes[i]) if slopes is not None else None,
                tangent_out=float(slopes[i]) if slopes is not None else None)
            for i in kept
        )
        tracks.append(Track(joint=joint, keys=keys, mode=mode))
    clip = Clip(arm=arm, fps=rate, tracks=tuple(tracks), name=name, source=name or "<reduced>")
    reports = []
    for j, track in enumerate(clip.tracks):
        err = np.abs(joint_track_curve(clip, track).sample(rel)[0][:, 0] - q[:, j])
        worst = int(np.argmax(err))
        reports.append(JointReduction(track.joint, len(track.keys), rel.shape[0],
                                      math.degrees(float(err[worst])), float(rel[worst])))
    ok = all(r.worst_error_deg <= tolerance_deg for r in reports)
    return ReductionResult(clip, tuple(reports), float(tolerance_deg), mode, start, ok)
