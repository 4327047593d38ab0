"""A stream's failure budget, per servo, that fits a run of any length.

A failed exchange (a reply lost, corrupt, rejected as another request's, a bad Alert) is
charged to the servo whose reading it cost. The stream stops when one servo

* has failed ``max_consecutive`` feedback cycles in a row (by default as many as keep a
  silent servo from going unread for more than 100 ms at the stream's rate), or
* has failed more than ``max_share`` of the last ``window`` feedback cycles (20 % of the
  last second by default): a servo that answers only now and then is not streamed blind,

and never on a count over the whole run: a 30-minute show at 100 Hz (180,000 cycles) with
rare, spread-out failures runs to its end. :class:`FailureBudget` also keeps what the
summary reports: failures per servo, each servo's longest outage (cycles in a row, and the
time from its last reading before them to its next), and the largest share of any window.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypedDict

import numpy as np

__all__ = ["BudgetSummary", "BudgetVerdict", "FailureBudget", "default_max_consecutive",
           "window_cycles"]


def default_max_consecutive(max_outage_s: float, rate_hz: float, feedback_every: int) -> int:
    """Failed feedback cycles in a row that keep an outage within ``max_outage_s``.

    A servo that falls silent just after a good reading fails its next ``N`` feedback reads,
    one every ``feedback_every / rate_hz`` s, and the ``N``-th stops the stream: that is
    ``N`` read periods plus one read's deadline after the silence began, so ``N`` is one
    read period short of ``max_outage_s``.

    Args:
        max_outage_s: the longest a servo may go unread, s.
        rate_hz: the stream's rate, Hz.
        feedback_every: a read every this many cycles.

    Returns:
        ``N`` ≥ 1.
    """
    reads = max_outage_s * rate_hz / feedback_every
    return max(1, math.floor(reads + 1e-9) - 1)


def window_cycles(window_s: float, rate_hz: float, feedback_every: int) -> int:
    """The feedback cycles in a window of the failure budget.

    Args:
        window_s: the window, s.
        rate_hz: the stream's rate, Hz.
        feedback_every: a read every this many cycles.

    Returns:
        The reads in the window, at least 1.
    """
    return max(1, round(window_s * rate_hz / feedback_every))


@dataclass(frozen=True)
class BudgetVerdict:
    """A servo over its budget.

    Attributes:
        index: the servo's index in the budget's order.
        consecutive: its failed cycles in a row.
        in_window: its failed cycles in the current window.
        why: ``"consecutive"`` or ``"window"``: which rule it broke.
    """

    index: int
    consecutive: int
    in_window: int
    why: str


class BudgetSummary(TypedDict):
    """What :meth:`FailureBudget.summary` reports, each ``{servo's name: value}``.

    Attributes:
        failures: failed cycles.
        longest_run: the most failed cycles in a row.
        longest_outage_s: the longest time between two good readings, s.
        peak_share: the largest share of failed cycles any window held, 0..1.
    """

    failures: dict[str, int]
    longest_run: dict[str, int]
    longest_outage_s: dict[str, float]
    peak_share: dict[str, float]


class FailureBudget:
    """Per-servo failures of one stream, judged per feedback cycle.

    Args:
        n_servos: servos streamed.
        max_consecutive: failed cycles in a row that stop the stream.
        window: feedback cycles of the sliding window.
        max_share: the share of the window's cycles that may fail, 0..1.
        t0_s: the time of the last good reading of every servo before the first cycle, s
            (the stream's present-pose read; NaN: outages before a first good reading are
            not timed).
    """

    def __init__(self, n_servos: int, max_consecutive: int, window: int,
                 max_share: float, t0_s: float = math.nan) -> None:
        self.max_consecutive, self.window, self.max_share = max_consecutive, window, max_share
        self._limit = max_share * window
        self._ring = np.zeros((window, n_servos), dtype=bool)
        self._pos = 0
        self.in_window = np.zeros(n_servos, dtype=np.int64)
        self.consecutive = np.zeros(n_servos, dtype=np.int64)
        self.failures = np.zeros(n_servos, dtype=np.int64)
        self.longest_run = np.zeros(n_servos, dtype=np.int64)
        self.longest_outage_s = np.zeros(n_servos)
        self.peak_in_window = np.zeros(n_servos, dtype=np.int64)
        self._last_good_s = np.full(n_servos, t0_s)

    @property
    def peak_share(self) -> np.ndarray:
        """The largest share of failed cycles any window held, per servo, ``(n_servos,)``."""
        return self.peak_in_window / self.window

    def cycle(self, failed: np.ndarray, t_s: float) -> BudgetVerdict | None:
        """Charge one feedback cycle: ``failed`` ``(n_servos,)`` bool, the servos without a
        good reading; ``t_s`` the cycle's time, s. The servo over budget (the one with the
        most failures in a row first), or None."""
        ring, pos = self._ring, self._pos
        self.in_window += failed.astype(np.int64) - ring[pos]
        ring[pos] = failed
        self._pos = (pos + 1) % self.window
        np.maximum(self.peak_in_window, self.in_window, out=self.peak_in_window)
        if failed.any():
            self.failures += failed
            self.consecutive[failed] += 1
            np.maximum(self.longest_run, self.consecutive, out=self.longest_run)
        good = ~failed
        if good.any():
            self._close(good, t_s)
            self.consecutive[good] = 0
            self._last_good_s[good] = t_s
        return self._verdict()

    def extra(self, k: int) -> BudgetVerdict | None:
        """Charge a failed exchange of servo ``k`` beyond the cycle's read (a health read):
        it counts in a row and in the current window cell (once per cycle)."""
        self.failures[k] += 1
        self.consecutive[k] += 1
        self.longest_run[k] = max(self.longest_run[k], self.consecutive[k])
        cell = (self._pos - 1) % self.window
        if not self._ring[cell, k]:
            self._ring[cell, k] = True
            self.in_window[k] += 1
            self.peak_in_window[k] = max(self.peak_in_window[k], self.in_window[k])
        return self._verdict()

    def close(self, t_s: float) -> None:
        """End of the stream at ``t_s``, s: an outage still running counts to then."""
        self._close(self.consecutive > 0, t_s)

    def _close(self, mask: np.ndarray, t_s: float) -> None:
        ended = mask & (self.consecutive > 0) & np.isfinite(self._last_good_s)
        if ended.any():
            gap = t_s - self._last_good_s[ended]
            self.longest_outage_s[ended] = np.maximum(self.longest_outage_s[ended], gap)

    def verdict_of(self, k: int) -> BudgetVerdict | None:
        """Servo ``k``'s verdict if it is over its budget now, else None."""
        if self.consecutive[k] >= self.max_consecutive:
            why = "consecutive"
        elif self.in_window[k] > self._limit:
            why = "window"
        else:
            return None
        return BudgetVerdict(k, int(self.consecutive[k]), int(self.in_window[k]), why)

    def _verdict(self) -> BudgetVerdict | None:
        over_run = self.consecutive >= self.max_consecutive
        over_window = self.in_window > self._limit
        if not (over_run.any() or over_window.any()):
            return None
        k = int(np.argmax(np.where(over_run | over_window, self.consecutive + 1, 0)))
        return BudgetVerdict(k, int(self.consecutive[k]), int(self.in_window[k]),
                             "consecutive" if over_run[k] else "window")

    def summary(self, names: Sequence[str]) -> BudgetSummary:
        """``{figure: {name: value}}``: failures, longest run, longest outage (s), peak share."""
        return {
            "failures": {n: int(v) for n, v in zip(names, self.failures, strict=True)},
            "longest_run": {n: int(v) for n, v in zip(names, self.longest_run, strict=True)},
            "longest_outage_s": {n: float(v) for n, v in
                                 zip(names, self.longest_outage_s, strict=True)},
            "peak_share": {n: float(v) for n, v in zip(names, self.peak_share, strict=True)},
        }
