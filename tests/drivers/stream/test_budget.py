"""drivers.stream._budget: the failure budget per servo, in a row and over a sliding window,
never over the whole run; the figures the summary reports, against counts done by hand."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from inbetween.drivers.stream import FailureBudget, default_max_consecutive


@pytest.mark.parametrize(("rate_hz", "every", "n"), [(100, 1, 9), (200, 1, 19), (50, 1, 4),
                                                      (100, 2, 4), (10, 1, 1), (1000, 1, 99)])
def test_the_default_in_a_row_keeps_an_outage_within_100_ms(rate_hz, every, n):
    assert default_max_consecutive(0.1, rate_hz, every) == n
    # Silent just after a good read: N reads later, one read period apart, it stops.
    assert n * every / rate_hz <= 0.1


def test_n_failures_in_a_row_stop_and_a_good_reading_resets_the_count():
    b = FailureBudget(3, max_consecutive=4, window=100, max_share=0.5, t0_s=0.0)
    fail = np.array([False, True, False])
    for k in range(3):
        assert b.cycle(fail, 0.01 + k * 0.01) is None
    assert b.cycle(np.zeros(3, bool), 0.04) is None          # servo 1 answered again
    for k in range(3):
        assert b.cycle(fail, 0.05 + k * 0.01) is None
    verdict = b.cycle(fail, 0.08)
    assert verdict is not None and (verdict.index, verdict.consecutive, verdict.why) == (
        1, 4, "consecutive")
    assert b.failures.tolist() == [0, 7, 0] and b.longest_run.tolist() == [0, 4, 0]
    assert b.longest_outage_s.tolist() == pytest.approx([0.0, 0.04, 0.0])  # 0.0 → 0.04 s
    b.close(0.09)
    assert b.longest_outage_s[1] == pytest.approx(0.05)      # 0.04 → the end


def test_more_than_the_share_of_the_window_stops_even_when_spread_out():
    b = FailureBudget(1, max_consecutive=10, window=100, max_share=0.2)
    verdicts = [b.cycle(np.array([k % 4 == 0]), k * 0.01) for k in range(200)]
    first = next(k for k, v in enumerate(verdicts) if v is not None)
    # One in four fails: the 21st failure in the first window is at cycle 80.
    assert first == 80 and verdicts[first].why == "window" and verdicts[first].in_window == 21


def test_a_long_run_with_rare_failures_never_stops():
    """A 5-minute show at 100 Hz: 30,000 cycles (300 of the windows), each servo failing 2 %
    of its readings at random: no stop, though the run's total (some 600 a servo) is far
    above any whole-run count; nothing in the budget grows with the run, so a longer one
    ends the same way (the 30-minute stream: benchmarks/bench_long_run.py)."""
    rng = np.random.default_rng(13)
    b = FailureBudget(6, max_consecutive=9, window=100, max_share=0.2)
    failed = rng.random((30_000, 6)) < 0.02
    assert all(b.cycle(f, k * 0.01) is None for k, f in enumerate(failed))
    assert b.failures.tolist() == failed.sum(axis=0).tolist() and b.failures.min() > 500
    assert 0.02 < b.peak_share.max() < 0.2


def test_figures_match_counts_done_by_hand():
    rng = np.random.default_rng(5)
    failed = rng.random((500, 2)) < 0.3
    b = FailureBudget(2, max_consecutive=10**6, window=50, max_share=1.0)
    failed[0] = False   # the first reading is good: outages are measured from it
    for k, f in enumerate(failed):
        b.cycle(f, k * 0.01)
    b.close(5.0)
    for j in range(2):
        col = failed[:, j]
        runs = [len(list(g)) for bad, g in itertools.groupby(col.tolist()) if bad]
        assert b.longest_run[j] == max(runs)
        window = np.convolve(col, np.ones(50, int))[:len(col)]
        assert b.peak_in_window[j] == window.max()
        good = np.flatnonzero(~col) * 0.01
        gaps = np.diff(np.r_[good, 5.0 if col[-1] else good[-1]])
        longest = max((g for g in gaps if g > 0.0101), default=0.0)
        assert b.longest_outage_s[j] == pytest.approx(longest)


def test_a_failed_health_read_counts_once_in_its_cycle():
    b = FailureBudget(2, max_consecutive=3, window=10, max_share=0.1)
    b.cycle(np.array([True, False]), 0.0)
    assert b.extra(0) is None and b.in_window.tolist() == [1, 0]   # same cycle: one cell
    assert b.consecutive.tolist() == [2, 0] and b.failures.tolist() == [2, 0]
    verdict = b.extra(0)
    assert verdict is not None and verdict.why == "consecutive"
