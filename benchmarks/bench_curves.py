"""planner.curves evaluation against scipy's piecewise polynomials, side by side.

6 channels × 10⁶ samples (``--quick``: 10⁵) of a 20-key curve, sorted and unsorted sample
times: our ``catmull_rom`` against ``CubicHermiteSpline`` with the same slopes, our
``bezier`` (broken handles) against ``BPoly`` and ``BPoly`` converted to ``PPoly``.
Values only, plus one row with value + both derivatives; MS/s is millions of samples
per second. Best of a few runs; the ratio is scipy's time over ours (above 1: we are
faster); the max difference is relative to the value scale.
Run: ``python benchmarks/bench_curves.py [--quick]``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np
from scipy.interpolate import BPoly, CubicHermiteSpline, PPoly

from inbetween.planner.curves import auto_slopes, build_curve


def _best(fn: Callable[[], object], repeats: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(quick: bool = False) -> list[dict]:
    rng = np.random.default_rng(0)
    n, k, c = (100_000 if quick else 1_000_000), 20, 6
    repeats = 3 if quick else 5
    times = np.cumsum(rng.uniform(0.2, 1.0, k))
    values = rng.normal(size=(k, c))
    m_in, m_out = rng.normal(size=(k, c)), rng.normal(size=(k, c))
    h = np.diff(times)[:, None]

    catmull = build_curve(times, values, "catmull_rom")
    hermite = CubicHermiteSpline(times, values, auto_slopes(times, values))
    bezier = build_curve(times, values, "bezier", tangent_in=m_in, tangent_out=m_out)
    handles = np.stack([values[:-1], values[:-1] + h / 3 * m_out[:-1],
                        values[1:] - h / 3 * m_in[1:], values[1:]])
    bpoly = BPoly(handles, times)
    ppoly = PPoly.from_bernstein_basis(bpoly)
    scale = float(np.max(np.abs(values)))

    unsorted = rng.uniform(times[0], times[-1], n)
    samples = {"sorted": np.sort(unsorted), "unsorted": unsorted}
    cases = [
        ("catmull_rom vs CubicHermiteSpline", catmull, lambda t: (hermite(t),), 0),
        ("bezier vs BPoly", bezier, lambda t: (bpoly(t),), 0),
        ("bezier vs BPoly->PPoly", bezier, lambda t: (ppoly(t),), 0),
        ("catmull_rom value+d1+d2 vs CHS x3", catmull,
         lambda t: (hermite(t), hermite(t, 1), hermite(t, 2)), 2),
    ]
    rows = []
    header = (f"{'case':36s} {'times':9s} {'ours ms':>8s} {'scipy ms':>9s} {'ours MS/s':>10s} "
              f"{'scipy MS/s':>10s} {'ratio':>6s} {'max rel diff':>12s}")
    print(f"{c} channels x {n} samples, {k} keys")
    print(header)
    for label, curve, ref, order in cases:
        for kind, t in samples.items():
            ours_s, ours = _best(lambda curve=curve, t=t, order=order: curve.evaluate(t, order),
                                 repeats)
            bpoly_direct = "BPoly" in label and "PPoly" not in label
            scipy_s, theirs = _best(lambda ref=ref, t=t: ref(t), 1 if bpoly_direct else repeats)
            diff = max(float(np.max(np.abs(a - b))) / max(scale, float(np.max(np.abs(b))))
                       for a, b in zip(ours, theirs, strict=True))
            row = {"case": label, "times": kind, "n_samples": n, "n_channels": c,
                   "ours_ms": ours_s * 1e3, "scipy_ms": scipy_s * 1e3,
                   "ours_samples_per_s": n / ours_s, "scipy_samples_per_s": n / scipy_s,
                   "ratio": scipy_s / ours_s, "max_rel_diff": diff}
            rows.append(row)
            rates = f"{n / ours_s / 1e6:10.1f} {n / scipy_s / 1e6:10.1f}"
            print(f"{label:36s} {kind:9s} {row['ours_ms']:8.1f} {row['scipy_ms']:9.1f} {rates} "
                  f"{row['ratio']:6.2f} {diff:12.2e}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
