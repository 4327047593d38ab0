"""Piecewise cubic curves through keys: basis matrix × geometry, evaluated in bulk.

Every segment between two keys is a cubic in the local parameter ``u ∈ [0, 1]``,
``p(u) = [u³ u² u 1] · M · G``, where ``M`` is one of the 4×4 basis matrices below and
``G`` the segment's geometry (4 rows of ``c`` channels). The product ``M @ G`` is the
segment's power-basis coefficients, which is all a :class:`Curve` stores; evaluation is
one ``searchsorted`` plus a Horner scheme over ``(n, c)`` arrays.

Segment modes (the mode of key ``i`` governs the segment ``i → i+1``):

``step``
    hold key ``i``'s value until key ``i+1`` (zero derivatives, a jump at the end).
``linear``
    lerp, C0.
``hermite``
    Hermite form with slopes ``m`` (value units per second); a NaN slope is automatic.
``bezier``
    Bezier with handles ``P0 + h/3·m_out(i)`` and ``P1 − h/3·m_in(i+1)``; broken
    tangents (``m_in ≠ m_out``) give C0, automatic or equal ones C1.
``catmull_rom``
    always automatic slopes: non-uniform Catmull-Rom (the derivative of the parabola
    through the key and its two neighbours), built in Hermite form; for uniform key
    spacing this is the ``CATMULL_ROM`` matrix.
``bspline``
    the smoothing option: approximating, C2 in time. A run of consecutive bspline
    segments over keys ``j..l`` is one cubic B-spline whose de Boor points are those keys,
    with knots at the key times; it starts at key ``j`` and ends at key ``l`` (mirror
    phantoms ``2·P_j − P_{j+1}`` and mirrored knots: the "natural" end, zero second
    derivative) and meets neighbouring modes C0 there. Uniform spans use ``BSPLINE``,
    non-uniform spans their Bezier points (blossoming) with ``BEZIER``.

Automatic slopes at the first and last key are zero by default (``ends="rest"``): a
curve holds its end values outside its keys, so a zero end slope is what keeps the joint
velocity continuous when a clip starts from and returns to rest. ``ends="parabola"``
takes the derivative of the parabola through the first/last three keys instead.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from inbetween.planner.arrays import frozen_array, true_runs
from inbetween.planner.errors import PlannerError

__all__ = [
    "BEZIER",
    "BSPLINE",
    "CATMULL_ROM",
    "HERMITE",
    "MODES",
    "Curve",
    "auto_slopes",
    "build_curve",
]


def _const(rows: list[list[float]], scale: float = 1.0) -> np.ndarray:
    return frozen_array(np.array(rows, dtype=float) * scale)


#: G = [P0, P1, P2, P3] (P1, P2 the handles).
BEZIER = _const([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 3, 0, 0], [1, 0, 0, 0]])
#: G = [P_{i-1}, P_i, P_{i+1}, P_{i+2}], tension 1/2.
CATMULL_ROM = _const([[-1, 3, -3, 1], [2, -5, 4, -1], [-1, 0, 1, 0], [0, 2, 0, 0]], 0.5)
#: G = [P0, P1, T0, T1] with T the tangents per unit u (h·m).
HERMITE = _const([[2, -2, 1, 1], [-3, 3, -2, -1], [0, 0, 1, 0], [1, 0, 0, 0]])
#: Uniform cubic B-spline, G = [P_{i-1}, P_i, P_{i+1}, P_{i+2}] de Boor points.
BSPLINE = _const([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 0, 3, 0], [1, 4, 1, 0]], 1.0 / 6.0)

MODES = ("step", "linear", "bezier", "catmull_rom", "hermite", "bspline")
_ENDS = ("rest", "parabola")
_CHUNK = 4096  # samples per evaluation block: keeps the (chunk, c) temporaries in L2 cache


@dataclass(frozen=True, eq=False)
class Curve:
    """A piecewise cubic over ``k`` keys and ``c`` channels.

    Attributes:
        times_s: key times, s, ``(k,)``, strictly increasing.
        coeffs: power-basis coefficients per segment in local ``u ∈ [0, 1]``,
            ``(k−1, 4, c)``, rows ``u³, u², u, 1``; ``u = (t − t_i) / (t_{i+1} − t_i)``.
        modes: the segment modes, ``k−1`` names from :data:`MODES`.
        key_values: the key values ``(k, c)``; held before the first and after the last
            key (the last one also ends a step segment).
    """

    times_s: np.ndarray
    coeffs: np.ndarray
    modes: tuple[str, ...]
    key_values: np.ndarray
    _tables: tuple[np.ndarray, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t, co, kv = (frozen_array(a) for a in (self.times_s, self.coeffs, self.key_values))
        k = t.shape[0]
        if co.shape[:2] != (k - 1, 4) or kv.shape != (k, co.shape[2]):
            raise PlannerError(
                f"curve shapes disagree: times {t.shape}, coeffs {co.shape}, keys {kv.shape}"
            )
        object.__setattr__(self, "times_s", t)
        object.__setattr__(self, "coeffs", co)
        object.__setattr__(self, "key_values", kv)
        object.__setattr__(self, "modes", tuple(self.modes))
        # Extended segment table: row 0 holds the first key before t0, row k the last one
        # from t_k on, so that the raw searchsorted index is the row, with no clipping.
        c = co.shape[2]
        inv_h = np.zeros(k + 1)
        inv_h[1:k] = 1.0 / np.diff(t)
        origin = np.concatenate([t[:1], t])
        value = np.zeros((k + 1, 4, c))
        value[1:k] = co
        value[0, 3], value[k, 3] = kv[0], kv[-1]
        s1, s2 = inv_h[:, None, None], (inv_h**2)[:, None, None]
        vel = value[:, :3] * np.array([3.0, 2.0, 1.0])[:, None] * s1
        acc = value[:, :2] * np.array([6.0, 2.0])[:, None] * s2
        # Per power a contiguous (k+1, c) table: gathers then land in contiguous buffers
        # and the Horner steps run as flat loops (a broadcast u would make them 6 wide).
        tables = (origin, inv_h, np.ascontiguousarray(value.transpose(1, 0, 2)),
                  np.ascontiguousarray(vel.transpose(1, 0, 2)),
                  np.ascontiguousarray(acc.transpose(1, 0, 2)))
        object.__setattr__(self, "_tables", tables)

    @property
    def n_channels(self) -> int:
        """Number of channels ``c``."""
        return int(self.coeffs.shape[2])

    def evaluate(self, t_s: np.ndarray, order: int = 2) -> tuple[np.ndarray, ...]:
        """Value and time derivatives at times ``t_s``.

        Args:
            t_s: sample times, s, ``(n,)``, any order, finite.
            order: highest derivative, 0, 1 or 2.

        Returns:
            ``(value,)``, ``(value, d/dt)`` or ``(value, d/dt, d²/dt²)``, each ``(n, c)``
            in value units, per s, per s². Before the first key and from the last key on
            the end values are held with zero derivatives; a sample exactly at a key
            belongs to the segment that key starts.
        """
        if order not in (0, 1, 2):
            raise PlannerError(f"curve derivative order must be 0, 1 or 2, got {order!r}")
        t = np.asarray(t_s, dtype=float)
        if t.ndim != 1:
            raise PlannerError(f"curve sample times must be (n,), got shape {t.shape}")
        origin, inv_h, *polys = self._tables
        n, c = t.shape[0], self.n_channels
        outs = tuple(np.empty((n, c)) for _ in range(order + 1))
        row = np.searchsorted(self.times_s, t, side="right")  # 0 … k: the table row
        m = min(n, _CHUNK)
        u_row, u_c, gathered = np.empty(m), np.empty((m, c)), np.empty((m, c))
        for lo in range(0, n, _CHUNK):
            hi = min(lo + _CHUNK, n)
            r = row[lo:hi]
            u = u_row[: hi - lo]
            np.subtract(t[lo:hi], origin.take(r, mode="clip"), out=u)
            u *= inv_h.take(r, mode="clip")
            uc = u_c[: hi - lo]
            uc[...] = np.repeat(u, c).reshape(-1, c)
            for out, poly in zip(outs, polys, strict=False):
                _horner(poly, r, uc, out[lo:hi], gathered[: hi - lo])
        return outs


def _horner(poly: np.ndarray, r: np.ndarray, u: np.ndarray, out: np.ndarray,
            g: np.ndarray) -> None:
    """``out = Σ_j poly[j, r] · u^(deg−j)`` in place; poly ``(deg+1, k+1, c)``, u ``(m, c)``."""
    np.take(poly[0], r, axis=0, out=out, mode="clip")
    for j in range(1, poly.shape[0]):
        out *= u
        np.take(poly[j], r, axis=0, out=g, mode="clip")
        out += g


def auto_slopes(
    times_s: np.ndarray, values: np.ndarray, *, monotone: bool = True, ends: str = "rest"
) -> np.ndarray:
    """Automatic key slopes: non-uniform Catmull-Rom, optionally monotone-limited.

    Interior key ``i``: ``m_i = (h_i·d_{i−1} + h_{i−1}·d_i) / (h_{i−1} + h_i)`` with ``h``
    the key spacings and ``d`` the secant slopes (the slope of the parabola through keys
    ``i−1, i, i+1``). End keys: zero (``ends="rest"``) or the end slope of the parabola
    through the first/last three keys (``"parabola"``; the secant for two keys).
    ``monotone`` (Fritsch–Carlson): zero slope at a local extremum or beside a flat
    secant, and ``|m| ≤ 3·|d|`` for both adjacent secants, so no segment overshoots its
    keys. Inputs are assumed valid (``build_curve`` checks them).

    Args:
        times_s: key times, s, ``(k,)``. values: ``(k, c)``.

    Returns:
        slopes ``(k, c)``, value units per s.
    """
    t, p = np.asarray(times_s, dtype=float), np.asarray(values, dtype=float)
    h = np.diff(t)[:, None]
    d = np.diff(p, axis=0) / h
    m = np.zeros_like(p)
    if p.shape[0] > 2:
        m[1:-1] = (h[1:] * d[:-1] + h[:-1] * d[1:]) / (h[:-1] + h[1:])
        if monotone:
            same = d[:-1] * d[1:] > 0
            cap = 3.0 * np.minimum(np.abs(d[:-1]), np.abs(d[1:]))
            m[1:-1] = np.where(same, np.clip(m[1:-1], -cap, cap), 0.0)
    if ends == "parabola":
        if p.shape[0] == 2:
            m[0] = m[-1] = d[0]
        else:
            m[0] = ((2 * h[0] + h[1]) * d[0] - h[0] * d[1]) / (h[0] + h[1])
            m[-1] = ((2 * h[-1] + h[-2]) * d[-1] - h[-1] * d[-2]) / (h[-1] + h[-2])
            if monotone:
                for i, di in ((0, d[0]), (-1, d[-1])):
                    m[i] = np.where(m[i] * di > 0, np.clip(m[i], -3 * np.abs(di), 3 * np.abs(di)),
                                    0.0)
    return m


def _check(
    times_s: np.ndarray,
    values: np.ndarray,
    modes: Sequence[str] | str,
    tangent_in: np.ndarray | None,
    tangent_out: np.ndarray | None,
    ends: str,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...], np.ndarray, np.ndarray]:
    t = np.array(times_s, dtype=float)
    p = np.array(values, dtype=float)
    if t.ndim != 1 or t.shape[0] < 2:
        raise PlannerError(f"key times must be (k,) with k >= 2, got shape {t.shape}")
    k = t.shape[0]
    if not np.all(np.isfinite(t)):
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise PlannerError(f"key {i}: time {t[i]} s is not finite")
    if not np.all(np.diff(t) > 0):
        i = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 1
        raise PlannerError(
            f"key {i}: time {t[i]:.9g} s is not after key {i - 1} at {t[i - 1]:.9g} s"
        )
    if p.ndim != 2 or p.shape[0] != k or p.shape[1] < 1:
        raise PlannerError(f"key values must be (k, c) with k = {k}, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        i, j = (int(x) for x in np.argwhere(~np.isfinite(p))[0])
        raise PlannerError(f"key {i}, channel {j}: value {p[i, j]} is not finite")
    names = (modes,) * (k - 1) if isinstance(modes, str) else tuple(modes)
    if len(names) != k - 1:
        raise PlannerError(f"{k} keys need {k - 1} segment modes, got {len(names)}")
    for i, name in enumerate(names):
        if name not in MODES:
            raise PlannerError(
                f"key {i}: unknown segment mode {name!r} (known: {', '.join(MODES)})"
            )
    if ends not in _ENDS:
        raise PlannerError(f"unknown end slope rule {ends!r} (known: {', '.join(_ENDS)})")
    slopes = []
    for label, m in (("tangent_in", tangent_in), ("tangent_out", tangent_out)):
        m = np.full(p.shape, np.nan) if m is None else np.array(m, dtype=float)
        if m.shape != p.shape:
            raise PlannerError(f"{label} must have the values' shape {p.shape}, got {m.shape}")
        if np.any(np.isinf(m)):
            i, j = (int(x) for x in np.argwhere(np.isinf(m))[0])
            raise PlannerError(
                f"key {i}, channel {j}: {label} {m[i, j]} is not finite (NaN means automatic)"
            )
        slopes.append(m)
    return t, p, names, slopes[0], slopes[1]


def build_curve(
    times_s: np.ndarray,
    values: np.ndarray,
    modes: Sequence[str] | str,
    *,
    tangent_in: np.ndarray | None = None,
    tangent_out: np.ndarray | None = None,
    monotone: bool = True,
    ends: str = "rest",
) -> Curve:
    """Build a piecewise cubic through keys.

    Args:
        times_s: key times, s, ``(k,)``, strictly increasing, ``k >= 2``.
        values: key values ``(k, c)`` (c channels: joints in rad, or xyz in m).
        modes: ``k−1`` names from :data:`MODES`, the mode of segment ``i`` (key ``i`` →
            ``i+1``); a single name applies to all segments.
        tangent_in, tangent_out: optional slopes arriving at / leaving each key,
            value units per s, ``(k, c)``; used by ``hermite`` and ``bezier``. NaN on one
            side takes the other side's slope (unified tangent); NaN on both is automatic.
            Given slopes are used as given, never limited.
        monotone: limit automatic slopes (Fritsch–Carlson) so no segment overshoots.
        ends: automatic slope at the first and last key, ``"rest"`` (zero) or
            ``"parabola"``; see :func:`auto_slopes`.

    Raises:
        PlannerError: bad shapes, non-finite or non-increasing times, unknown modes; the
            one-line message names the key index.
    """
    t, p, names, m_in, m_out = _check(times_s, values, modes, tangent_in, tangent_out, ends)
    k, c = p.shape
    auto = auto_slopes(t, p, monotone=monotone, ends=ends)
    m_in, m_out = np.where(np.isnan(m_in), m_out, m_in), np.where(np.isnan(m_out), m_in, m_out)
    m_in, m_out = np.where(np.isnan(m_in), auto, m_in), np.where(np.isnan(m_out), auto, m_out)
    h = np.diff(t)[:, None]
    p0, p1 = p[:-1], p[1:]
    mode = np.array(names)
    coeffs = np.zeros((k - 1, 4, c))
    step, lin = mode == "step", mode == "linear"
    coeffs[step, 3] = p0[step]
    coeffs[lin, 2], coeffs[lin, 3] = (p1 - p0)[lin], p0[lin]
    for name, s_out, s_in in (("catmull_rom", auto[:-1], auto[1:]),
                              ("hermite", m_out[:-1], m_in[1:])):
        s = mode == name
        g = np.stack([p0[s], p1[s], h[s] * s_out[s], h[s] * s_in[s]], axis=1)
        coeffs[s] = HERMITE @ g
    s = mode == "bezier"
    g = np.stack([p0[s], p0[s] + h[s] / 3 * m_out[:-1][s], p1[s] - h[s] / 3 * m_in[1:][s], p1[s]],
                 axis=1)
    coeffs[s] = BEZIER @ g
    for first, end in true_runs(mode == "bspline"):
        coeffs[first:end] = _bspline_run(t[first:end + 1], p[first:end + 1])
    return Curve(t, coeffs, names, p)


def _bspline_run(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Power coefficients ``(n−1, 4, c)`` of the C2 cubic B-spline with de Boor points p.

    Knots sit at the key times ``t`` (n,), de Boor point ``P_i`` centred on knot ``t_i``;
    mirrored knots and phantom points ``2·P_0 − P_1`` make the spline start at ``P_0`` with
    zero second derivative (likewise at the end). Span ``i`` depends on the knots
    ``t_{i−2} … t_{i+3}`` and the points ``P_{i−1} … P_{i+2}``.
    """
    n = t.shape[0]
    if n == 2:  # no third key to mirror: a uniform extension is symmetric about both ends
        ext = (t[1] - t[0]) * np.array([1.0, 2.0])
        tau = np.concatenate([t[0] - ext[::-1], t, t[1] + ext])
    else:
        tau = np.concatenate([2 * t[0] - t[2:0:-1], t, 2 * t[-1] - t[-2:-4:-1]])
    pts = np.concatenate([2 * p[:1] - p[1:2], p, 2 * p[-1:] - p[-2:-1]])
    s = np.arange(n - 1)
    g = np.stack([pts[s], pts[s + 1], pts[s + 2], pts[s + 3]], axis=1)  # (n−1, 4, c)
    a = np.stack([tau[s + j] for j in range(6)], axis=1)  # knots t_{i−2} … t_{i+3}
    gaps = np.diff(a, axis=1)
    uniform = np.all(np.abs(gaps - gaps[:, 2:3]) <= 1e-12 * gaps[:, 2:3], axis=1)
    out = BSPLINE @ g
    if not np.all(uniform):
        w = _bezier_from_deboor(a[~uniform])
        out[~uniform] = BEZIER @ (w @ g[~uniform])
    return out


def _bezier_from_deboor(a: np.ndarray) -> np.ndarray:
    """Per span ``(s, 4, 4)`` weights: Bezier points = W @ de Boor points, by blossoming.

    ``a`` (s, 6) are the knots ``t_{i−2} … t_{i+3}`` of span ``[t_i, t_{i+1}]``; de Boor
    point ``P_j`` is the blossom ``f(t_{j−1}, t_j, t_{j+1})``.
    """
    am2, am1, a0, a1, a2, a3 = (a[:, j] for j in range(6))
    w = np.zeros((a.shape[0], 4, 4))
    v1 = (a2 - a0) / (a2 - am1)  # b1 = f(a0, a0, a1)
    v2 = (a2 - a1) / (a2 - am1)  # b2 = f(a0, a1, a1)
    w[:, 1, 1], w[:, 1, 2] = v1, 1 - v1
    w[:, 2, 1], w[:, 2, 2] = v2, 1 - v2
    x = (a1 - a0) / (a1 - am2)  # f(a_-1, a0, a0) from P_{i−1}, P_i
    y = (a1 - a0) / (a1 - am1)  # b0 = f(a0, a0, a0)
    w[:, 0, 0], w[:, 0, 1] = y * x, y * (1 - x)
    w[:, 0] += (1 - y)[:, None] * w[:, 1]
    z = (a3 - a1) / (a3 - a0)  # f(a1, a1, a2) from P_{i+1}, P_{i+2}
    q = (a2 - a1) / (a2 - a0)  # b3 = f(a1, a1, a1)
    w[:, 3] = q[:, None] * w[:, 2]
    w[:, 3, 2] += (1 - q) * z
    w[:, 3, 3] += (1 - q) * (1 - z)
    return w
