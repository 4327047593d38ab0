"""Slow in / slow out as a reparameterisation of time.

An easing function ``e(u)`` maps ``[0, 1]`` onto itself with ``e(0) = 0``, ``e(1) = 1``
and ``e' ≥ 0``. Easing a span ``[a, b)`` of a curve means evaluating it at the warped
time ``t' = a + (b − a)·e((t − a)/(b − a))`` instead of ``t``: the keys stay where they
are, only the timing between them changes. The chain rule then gives the velocity and
acceleration the servos see (:func:`apply_chain_rule`).

Names follow Penner: ``_in`` starts slow, ``_out`` ends slow, ``_in_out`` both
(``_in`` compressed into the first half, its mirror into the second). Every function
returns ``(e, de/du, d²e/du²)``. ``smoothstep`` has zero velocity at both ends,
``smootherstep`` also zero acceleration. The power ``_in_out`` families (quad … quint) have
an acceleration jump at ``u = 1/2``; ``sine_in_out`` does not.

``expo`` is normalised, ``e(u) = (2^(10u) − 1)/(2^10 − 1)``, so that it starts at exactly 0
(Penner's ``2^(10u − 10)`` starts at 2^−10 and jumps); the two differ by less than 1e-3.
``circ`` is left out on purpose: ``1 − √(1 − u²)`` has an infinite slope at ``u = 1``, a
velocity no servo can follow.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from inbetween.planner.errors import PlannerError

__all__ = ["EASINGS", "TimeWarp", "apply_chain_rule", "ease"]

Easing = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
_HALF_PI = 0.5 * np.pi
_EXPO = 10.0 * np.log(2.0)  # 2^(10u) = exp(_EXPO·u)


def _linear(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return u.copy(), np.ones_like(u), np.zeros_like(u)


def _smoothstep(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return u * u * (3 - 2 * u), 6 * u * (1 - u), 6 - 12 * u


def _smootherstep(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u2 = u * u
    return (u2 * u * (10 + u * (6 * u - 15)), 30 * u2 * (1 - u) ** 2,
            60 * u * (1 + u * (2 * u - 3)))


def _sine_in(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = _HALF_PI * u
    return 1 - np.cos(x), _HALF_PI * np.sin(x), _HALF_PI**2 * np.cos(x)


def _power_in(p: int) -> Easing:
    def e(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return u**p, p * u ** (p - 1), p * (p - 1) * u ** (p - 2)

    return e


def _expo_in(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    g = np.exp(_EXPO * u)
    s = 1.0 / (np.exp(_EXPO) - 1.0)
    return (g - 1) * s, _EXPO * g * s, _EXPO**2 * g * s


def _out(f: Easing) -> Easing:
    """The mirror ``1 − f(1 − u)``: ends slow where ``f`` starts slow."""

    def e(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        v, d1, d2 = f(1 - u)
        return 1 - v, d1, -d2

    return e


def _in_out(f: Easing) -> Easing:
    """``f`` on the first half, its mirror on the second, both scaled by 1/2."""

    def e(u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        first = u < 0.5
        x = np.where(first, 2 * u, 2 - 2 * u)
        v, d1, d2 = f(x)
        return np.where(first, 0.5 * v, 1 - 0.5 * v), d1, np.where(first, 2 * d2, -2 * d2)

    return e


def _family(name: str, f: Easing) -> dict[str, Easing]:
    return {f"{name}_in": f, f"{name}_out": _out(f), f"{name}_in_out": _in_out(f)}


EASINGS: dict[str, Easing] = {
    "linear": _linear,
    "smoothstep": _smoothstep,
    "smootherstep": _smootherstep,
    **_family("sine", _sine_in),
    **_family("quad", _power_in(2)),
    **_family("cubic", _power_in(3)),
    **_family("quart", _power_in(4)),
    **_family("quint", _power_in(5)),
    **_family("expo", _expo_in),
}


def _lookup(name: str, where: str = "") -> Easing:
    try:
        return EASINGS[name]
    except (KeyError, TypeError):
        raise PlannerError(
            f"{where}unknown easing {name!r} (known: {', '.join(EASINGS)})"
        ) from None


def ease(name: str, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The easing ``name`` at ``u``: ``(e, de/du, d²e/du²)``, each shaped like ``u``.

    ``u`` is the span fraction, dimensionless, in ``[0, 1]`` (outside it the formulas
    extend as they are). Raises PlannerError for an unknown name, listing the known ones.
    """
    return _lookup(name)(np.asarray(u, dtype=float))


@dataclass(frozen=True, eq=False)
class TimeWarp:
    """Eased time spans: ``(t_start_s, t_end_s, easing_name)``, sorted, not overlapping.

    Per-segment easing is a span from key ``i`` to key ``i+1``; easing over several keys
    is one span over them. Spans are half-open ``[t_start_s, t_end_s)`` like curve
    segments; outside every span time is unchanged. An empty warp is the identity.
    """

    spans: tuple[tuple[float, float, str], ...]

    def __post_init__(self) -> None:
        spans: list[tuple[float, float, str]] = []
        for i, span in enumerate(self.spans):
            try:
                a, b, name = span
                a, b = float(a), float(b)
            except (TypeError, ValueError):
                raise PlannerError(
                    f"easing span {i}: expected (t_start_s, t_end_s, easing), got {span!r}"
                ) from None
            if not (np.isfinite(a) and np.isfinite(b) and a < b):
                raise PlannerError(f"easing span {i}: needs finite start < end, got [{a}, {b}] s")
            if spans and a < spans[-1][1]:
                raise PlannerError(
                    f"easing span {i}: starts at {a} s, before span {i - 1} ends at "
                    f"{spans[-1][1]} s (spans must be sorted and not overlap)"
                )
            _lookup(name, f"easing span {i}: ")
            spans.append((a, b, name))
        object.__setattr__(self, "spans", tuple(spans))

    def apply(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Warped times and their derivatives.

        Args:
            t_s: times, s, ``(n,)``.

        Returns:
            ``(t_warped_s, dtw_dt, d2tw_dt2)``, each ``(n,)``: s, dimensionless, 1/s.
        """
        t = np.asarray(t_s, dtype=float)
        tw, w1, w2 = t.copy(), np.ones_like(t), np.zeros_like(t)
        if not self.spans:
            return tw, w1, w2
        starts = np.array([s[0] for s in self.spans])
        span = np.searchsorted(starts, t, side="right") - 1
        for i, (a, b, name) in enumerate(self.spans):
            inside = np.flatnonzero((span == i) & (t < b))
            if inside.size == 0:
                continue
            length = b - a
            e, d1, d2 = EASINGS[name]((t[inside] - a) / length)
            tw[inside] = a + length * e
            w1[inside] = d1
            w2[inside] = d2 / length
        return tw, w1, w2


def apply_chain_rule(
    evaluate: Callable[..., Sequence[np.ndarray]], warp: TimeWarp, t_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A curve evaluated through a time warp: ``(value, velocity, acceleration)``.

    ``evaluate(t)`` returns ``(p, dp/dt, d²p/dt²)``, each ``(n, c)`` (e.g.
    ``Curve.evaluate``). With ``t' = warp(t)``: ``v = p'(t')·w1`` and
    ``a = p''(t')·w1² + p'(t')·w2``.

    Args:
        t_s: times, s, ``(n,)``.

    Returns:
        three ``(n, c)`` arrays: value, per s, per s².
    """
    tw, w1, w2 = warp.apply(t_s)
    p, dp, ddp = evaluate(tw)[:3]
    w1c, w2c = w1[:, None], w2[:, None]
    return p, dp * w1c, ddp * w1c**2 + dp * w2c
