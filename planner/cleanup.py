"""A recorded take made usable: spikes out, dropouts filled, a uniform rate, noise filtered.

A take is what a recorder reads back from the servos: sample times ``(n,)`` with jitter
and the odd gap, joint positions ``(n, joints)`` in radians with the odd bad reading (a
spike: a garbled packet, a wrong byte) and missing readings (NaN: a servo that did not
answer). :func:`clean_take` works in four steps, each reported in the result:

1. **Spikes** — a Hampel test per joint: a sample further than ``spike_sigmas`` robust
   standard deviations (1.4826 × the median absolute deviation) from the median of the
   ``2·spike_half_window + 1`` samples around it, and further than ``spike_floor_deg`` (so
   that a noise-free take, whose MAD is ~0, keeps its samples), is removed.
2. **Dropouts** — NaN samples and removed spikes are filled by interpolation; runs of NaN
   samples and time gaps longer than ``max_gap_s`` are reported with their times.
3. **Resampling** — to a uniform rate (the take's median rate unless given) through a
   C1 cubic through the valid samples (Catmull-Rom slopes, so gaps are bridged by a cubic
   that meets the motion on both sides with its velocity).
4. **Filtering** — a Butterworth low-pass applied forwards then backwards (zero phase:
   the motion is not shifted in time). The forward-backward pass squares the magnitude
   response, so the single pass is designed at a corrected cut-off such that the *whole*
   filter is −3 dB (gain 1/√2) at ``cutoff_hz``. A sine at frequency ``f`` keeps the
   amplitude fraction :meth:`FilterReport.gain` ``(f) ≈ 1 / (1 + (f / f_d)^(2n))``, with
   ``f_d = cutoff_hz / (√2 − 1)^(1/(2n))`` the single-pass design cut-off and ``n`` the
   order (2 by default: the "fourth-order zero-lag" filter of gait analysis). Motion well
   below the cut-off keeps its amplitude: with the default 8 Hz, a 2 Hz move keeps 99.8 %,
   a 4 Hz one 97.6 %; noise above 8 Hz falls off as ``f^−4``. The ends are padded by odd
   reflection (as ``scipy.signal.filtfilt`` does) so the filter does not pull them towards zero.

No scipy here (the planner imports numpy only); the tests use scipy as the oracle.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from inbetween.planner.arrays import true_runs
from inbetween.planner.curves import build_curve
from inbetween.planner.errors import PlannerError
from inbetween.planner.trajectory import Trajectory

__all__ = ["CleanupResult", "FilterReport", "Gap", "Spike", "butterworth", "clean_take",
           "filtfilt"]

_MAD_TO_SIGMA = 1.4826  # the MAD of a normal distribution is 0.6745 σ


@dataclass(frozen=True)
class Spike:
    """A sample removed as an outlier: joint, time (s), the value read, the value put back (rad)."""

    joint: str
    time_s: float
    value: float
    replaced_by: float


@dataclass(frozen=True)
class Gap:
    """Missing data that was filled: ``kind`` is ``"dropout"`` (NaN readings of ``joint``) or
    ``"time"`` (no samples at all for longer than ``max_gap_s``; ``joint`` is ``"*"``).
    ``start_s``/``end_s`` are the last good sample before and the first good one after."""

    kind: str
    joint: str
    start_s: float
    end_s: float
    n_missing: int


@dataclass(frozen=True)
class FilterReport:
    """The zero-phase low-pass that was applied (``order == 0``: none)."""

    kind: str
    cutoff_hz: float
    order: int
    rate_hz: float
    design_cutoff_hz: float

    def gain(self, f_hz: float | np.ndarray) -> np.ndarray:
        """Amplitude kept by the whole forward-backward filter at ``f_hz`` (dimensionless).

        Computed from the digital filter's frequency response (bilinear transform), so it
        is exact for the samples, not only for the analogue prototype.
        """
        f = np.asarray(f_hz, dtype=float)
        if self.order == 0:
            return np.ones_like(f)
        b, a = butterworth(self.order, self.design_cutoff_hz, self.rate_hz)
        z = np.exp(-2j * np.pi * f / self.rate_hz)
        h = np.polyval(b[::-1], z) / np.polyval(a[::-1], z)
        return np.abs(h) ** 2


@dataclass(frozen=True, eq=False)
class CleanupResult:
    """What :func:`clean_take` made of a take, and what it did to it.

    Attributes:
        trajectory: the cleaned take, uniform rate, positions rad; velocities and
            accelerations by central differences of the filtered positions.
        spikes: every removed outlier, in time order per joint.
        gaps: every dropout run and long time gap that was filled.
        filter: the filter that was applied.
        rate_hz: the uniform sample rate of :attr:`trajectory`.
    """

    trajectory: Trajectory
    spikes: tuple[Spike, ...]
    gaps: tuple[Gap, ...]
    filter: FilterReport
    rate_hz: float

    def spikes_of(self, joint: str) -> tuple[Spike, ...]:
        """The spikes removed from one joint."""
        return tuple(s for s in self.spikes if s.joint == joint)


def butterworth(order: int, cutoff_hz: float, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Digital Butterworth low-pass ``(b, a)``, each ``(order + 1,)``, by the bilinear transform.

    The analogue cut-off is pre-warped so that the digital filter is −3 dB at ``cutoff_hz``
    (same coefficients as ``scipy.signal.butter(order, cutoff_hz, fs=rate_hz)``).
    """
    if not (isinstance(order, int) and order >= 1):
        raise PlannerError(f"filter order must be a positive integer, got {order!r}")
    if not (0 < cutoff_hz < rate_hz / 2):
        raise PlannerError(
            f"filter cut-off {cutoff_hz:g} Hz must lie between 0 and the Nyquist rate "
            f"{rate_hz / 2:g} Hz"
        )
    fs2 = 2.0 * rate_hz
    wc = fs2 * math.tan(math.pi * cutoff_hz / rate_hz)  # pre-warped, rad/s
    k = np.arange(order)
    poles = wc * np.exp(1j * np.pi * (2 * k + order + 1) / (2 * order))  # left half plane
    z_poles = (fs2 + poles) / (fs2 - poles)
    a = np.real(np.poly(z_poles))
    b = np.real(np.poly(-np.ones(order)))  # all zeros at z = −1
    b *= a.sum() / b.sum()  # unit gain at DC
    return b, a


def _lfilter(b: np.ndarray, a: np.ndarray, x: np.ndarray, zi: np.ndarray) -> np.ndarray:
    """Direct form II transposed along axis 0; ``x (n, c)``, ``zi (order, c)``."""
    y = np.empty_like(x)
    z = zi.copy()
    order = z.shape[0]
    b0 = b[0]
    bb, aa = b[1:, None], a[1:, None]
    for i in range(x.shape[0]):
        xi = x[i]
        yi = b0 * xi + z[0]
        y[i] = yi
        z[:-1] = z[1:] + bb[:-1] * xi - aa[:-1] * yi
        z[order - 1] = bb[-1] * xi - aa[-1] * yi
    return y


def _lfilter_zi(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Initial state ``(order,)`` of a step response at rest (unit input held forever)."""
    n = a.shape[0] - 1
    companion = np.zeros((n, n))
    companion[0] = -a[1:]
    companion[1:, :-1] = np.eye(n - 1)
    return np.linalg.solve(np.eye(n) - companion.T, b[1:] - a[1:] * b[0])


def filtfilt(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Zero-phase filtering of ``x (n, c)`` along time: forwards, then backwards.

    Odd reflection pads ``3·max(len(a), len(b))`` samples at each end and the filter
    starts in its steady state, as ``scipy.signal.filtfilt`` does by default.
    """
    b, a = np.asarray(b, dtype=float) / a[0], np.asarray(a, dtype=float) / a[0]
    x = np.asarray(x, dtype=float)
    pad = 3 * max(a.shape[0], b.shape[0])
    if x.shape[0] <= pad:
        raise PlannerError(
            f"zero-phase filtering needs more than {pad} samples, the take has {x.shape[0]}"
        )
    ext = np.concatenate([2 * x[:1] - x[pad:0:-1], x, 2 * x[-1:] - x[-2:-pad - 2:-1]])
    zi = _lfilter_zi(b, a)[:, None]
    y = _lfilter(b, a, ext, zi * ext[:1])
    y = _lfilter(b, a, y[::-1], zi * y[-1:])[::-1]
    return y[pad:-pad]


def _hampel(q: np.ndarray, half: int, sigmas: float, floor: float) -> np.ndarray:
    """Outlier mask ``(n, c)`` of a Hampel test over ``2·half + 1`` samples (NaN ignored)."""
    padded = np.pad(q, ((half, half), (0, 0)), mode="constant", constant_values=np.nan)
    win = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1, axis=0)  # (n, c, w)
    with warnings.catch_warnings():  # "All-NaN slice": a window of dropouts is expected
        warnings.simplefilter("ignore", RuntimeWarning)
        med = np.nanmedian(win, axis=2)
        mad = np.nanmedian(np.abs(win - med[..., None]), axis=2)
    dev = np.abs(q - med)
    return np.isfinite(dev) & (dev > np.maximum(sigmas * _MAD_TO_SIGMA * mad, floor))


def _take_arrays(take, q, joint_names) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    if isinstance(take, Trajectory):
        t, q, names = take.t, take.q, take.joint_names
    else:
        t = take
        if q is None:
            raise PlannerError("a take given as times needs its positions q (n, joints)")
        q = np.asarray(q, dtype=float)
        q = q.reshape(-1, 1) if q.ndim == 1 else q
        names = joint_names
    t = np.array(t, dtype=float).reshape(-1)
    q = np.array(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != t.shape[0]:
        raise PlannerError(f"take positions must be (n, joints) with n = {t.shape[0]}, "
                           f"got shape {q.shape}")
    if names is None:
        names = tuple(f"joint{j}" for j in range(q.shape[1]))
    names = tuple(names)
    if len(names) != q.shape[1]:
        raise PlannerError(f"{len(names)} joint names for {q.shape[1]} columns of positions")
    if t.shape[0] < 4:
        raise PlannerError(f"a take needs at least 4 samples, got {t.shape[0]}")
    if not np.all(np.isfinite(t)):
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise PlannerError(f"take sample {i}: time {t[i]} s is not finite")
    if not np.all(np.diff(t) > 0):
        i = int(np.flatnonzero(~(np.diff(t) > 0))[0]) + 1
        raise PlannerError(f"take sample {i}: time {t[i]:.6g} s is not after {t[i - 1]:.6g} s")
    if np.any(np.isinf(q)):
        i, j = np.argwhere(np.isinf(q))[0]
        raise PlannerError(f"take sample {i} (t={t[i]:.6g} s), joint {names[j]}: value is infinite")
    return t, q, names


def clean_take(
    take: Trajectory | np.ndarray,
    q: np.ndarray | None = None,
    *,
    joint_names: Sequence[str] | None = None,
    rate_hz: float | None = None,
    cutoff_hz: float | None = 8.0,
    order: int = 2,
    spike_half_window: int = 4,
    spike_sigmas: float = 4.0,
    spike_floor_deg: float = 1.0,
    max_gap_s: float | None = None,
) -> CleanupResult:
    """Remove spikes, fill dropouts, resample uniformly and filter a recorded take.

    Args:
        take: a :class:`Trajectory` (its ``t`` and ``q`` are used), or the sample times,
            s, ``(n,)``, strictly increasing, with ``q``.
        q: positions, rad, ``(n, joints)`` (NaN: a missing reading), when ``take`` is times.
        joint_names: names of the columns of ``q`` (default ``joint0 …``).
        rate_hz: the uniform output rate; default the take's mean rate over its regular
            steps (shorter than 1.5 median steps), rounded to 0.1 Hz.
        cutoff_hz: the −3 dB frequency of the whole zero-phase filter, Hz; ``None``: no
            filtering.
        order: order of the single Butterworth pass (the zero-phase filter has twice it).
        spike_half_window: samples either side of the tested one in the Hampel window.
        spike_sigmas: threshold in robust standard deviations.
        spike_floor_deg: a deviation below this is never a spike, degrees.
        max_gap_s: time gaps longer than this are reported (default 2.5 median periods).

    Returns:
        a :class:`CleanupResult`. Raises PlannerError for bad input (one line naming the
        sample and joint) or a joint with fewer than 2 valid samples.
    """
    t, q, names = _take_arrays(take, q, joint_names)
    steps = np.diff(t)
    dt = float(np.median(steps))
    # The mean of the regular steps: jitter cancels in it, holes in the clock are left out.
    regular = float(np.mean(steps[steps < 1.5 * dt]))
    rate = float(round(1.0 / regular, 1)) if rate_hz is None else float(rate_hz)
    if not (math.isfinite(rate) and rate > 0):
        raise PlannerError(f"rate_hz must be a positive number, got {rate_hz!r}")
    gap_limit = 2.5 * dt if max_gap_s is None else float(max_gap_s)

    bad = _hampel(q, spike_half_window, spike_sigmas, math.radians(spike_floor_deg))
    missing = np.isnan(q)
    gaps: list[Gap] = []
    for i in np.flatnonzero(np.diff(t) > gap_limit).tolist():
        gaps.append(Gap("time", "*", float(t[i]), float(t[i + 1]),
                        int(round((t[i + 1] - t[i]) / dt)) - 1))
    tu = t[0] + np.arange(int(math.floor((t[-1] - t[0]) * rate + 1e-9)) + 1) / rate
    out = np.empty((tu.shape[0], q.shape[1]))
    spikes: list[Spike] = []
    for j, name in enumerate(names):
        valid = ~(missing[:, j] | bad[:, j])
        if valid.sum() < 2:
            raise PlannerError(f"take joint {name}: fewer than 2 valid samples")
        for a, b in true_runs(missing[:, j]):
            start = float(t[a - 1]) if a > 0 else float(t[0])
            end = float(t[b]) if b < t.shape[0] else float(t[-1])
            gaps.append(Gap("dropout", name, start, end, b - a))
        curve = build_curve(t[valid], q[valid, j:j + 1], "catmull_rom", monotone=False,
                            ends="parabola")
        if bad[:, j].any():
            idx = np.flatnonzero(bad[:, j])
            fill = curve.evaluate(t[idx], order=0)[0][:, 0]
            spikes += [Spike(name, float(t[i]), float(q[i, j]), float(v))
                       for i, v in zip(idx, fill)]
        out[:, j] = curve.evaluate(tu, order=0)[0][:, 0]

    if cutoff_hz is None:
        report = FilterReport("none", math.inf, 0, rate, math.inf)
    else:
        # Two passes square |H|: design the single pass so that |H(cutoff)|² = 1/√2.
        correction = (2.0 ** (1.0 / 2.0) - 1.0) ** (1.0 / (2 * order))
        design = _corrected_cutoff(cutoff_hz, rate, correction)
        b, a = butterworth(order, design, rate)
        out = filtfilt(b, a, out)
        report = FilterReport(f"butterworth zero-phase (forward-backward, order {2 * order})",
                              float(cutoff_hz), order, rate, design)
    traj = Trajectory.from_positions(tu, out, names)
    gaps.sort(key=lambda g: (g.start_s, g.joint))
    return CleanupResult(traj, tuple(spikes), tuple(gaps), report, rate)


def _corrected_cutoff(cutoff_hz: float, rate_hz: float, correction: float) -> float:
    """Single-pass cut-off (Hz) that makes the forward-backward pair −3 dB at ``cutoff_hz``.

    Done on the pre-warped (analogue) frequency so it holds for the digital filter exactly.
    """
    if not (0 < cutoff_hz < rate_hz / 2):
        raise PlannerError(
            f"filter cut-off {cutoff_hz:g} Hz must lie between 0 and the Nyquist rate "
            f"{rate_hz / 2:g} Hz"
        )
    warped = math.tan(math.pi * cutoff_hz / rate_hz) / correction
    design = math.atan(warped) * rate_hz / math.pi
    if not design < rate_hz / 2 * 0.999:
        raise PlannerError(
            f"filter cut-off {cutoff_hz:g} Hz is too close to the Nyquist rate {rate_hz / 2:g} Hz"
        )
    return design
