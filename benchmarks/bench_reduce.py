"""Key reduction of a 60 s take at 100 Hz (6 joints), side by side with uniform keys.

The take: per joint a dozen smooth moves (smootherstep reaches of random size and length)
plus 0.1° noise, cleaned by ``planner.cleanup.clean_take`` (its time is one row). Then
``reduce_keys`` at 0.5° in every mode: time, keys kept per joint, worst error (measured by
``reduce_keys`` on the clip's own curves). The baseline is the fewest *evenly spaced* keys
(every k-th sample, same mode) that meet the same tolerance; the ratio says how many times
fewer keys the reduction keeps. ``--quick``: a 20 s take.
Run: ``python benchmarks/bench_reduce.py [--quick]``.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from inbetween.planner.cleanup import clean_take
from inbetween.planner.curves import build_curve
from inbetween.planner.reduce import reduce_keys

JOINTS = ("base_yaw", "shoulder_pitch", "elbow_pitch", "wrist_roll", "wrist_pitch", "tool_roll")
TOLERANCE_DEG = 0.5


def _take(duration_s: float, rate_hz: float = 100.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.arange(0, duration_s + 1e-9, 1 / rate_hz)
    q = np.zeros((t.shape[0], 6))
    for j in range(6):
        for _ in range(int(duration_s / 5)):
            a = rng.uniform(0, duration_s - 3)
            u = np.clip((t - a) / rng.uniform(0.6, 3.0), 0, 1)
            q[:, j] += rng.uniform(-0.6, 0.6) * u**3 * (10 - 15 * u + 6 * u * u)
    return t, q + rng.normal(0, math.radians(0.1), q.shape)


def _uniform_keys(t: np.ndarray, y: np.ndarray, qd: np.ndarray, mode: str) -> int:
    """The fewest evenly spaced keys (every k-th sample and the last) within the tolerance."""
    tol = math.radians(TOLERANCE_DEG)
    n = t.shape[0]

    def fits(step: int) -> bool:
        idx = np.unique(np.append(np.arange(0, n, step), n - 1))
        slopes = qd[idx][:, None] if mode in ("hermite", "bezier") else None
        curve = build_curve(t[idx], y[idx][:, None], mode, tangent_in=slopes,
                            tangent_out=slopes)
        return bool(np.abs(curve.evaluate(t, order=0)[0][:, 0] - y).max() <= tol)

    lo, hi = 1, n - 1  # fits(1) holds; find the largest step that fits (nearly monotone)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    step = hi if fits(hi) else lo
    return int(np.unique(np.append(np.arange(0, n, step), n - 1)).shape[0])


def main(quick: bool = False) -> list[dict]:
    duration = 20.0 if quick else 60.0
    t, raw = _take(duration)
    t0 = time.perf_counter()
    cleaned = clean_take(t, raw, joint_names=JOINTS)
    clean_s = time.perf_counter() - t0
    traj = cleaned.trajectory
    rows = []
    print(f"take: {duration:g} s at 100 Hz, 6 joints, {traj.t.shape[0]} samples; "
          f"clean_take {clean_s * 1e3:.0f} ms; tolerance {TOLERANCE_DEG}°")
    print(f"{'mode':<12} {'time ms':>8} {'keys/joint':<26} {'total':>5} {'worst °':>8} "
          f"{'uniform':>7} {'ratio':>6}")
    for mode in ("catmull_rom", "hermite", "linear"):
        best = math.inf
        for _ in range(1 if quick else 3):
            t0 = time.perf_counter()
            result = reduce_keys(traj, arm="desk6", tolerance_deg=TOLERANCE_DEG, mode=mode)
            best = min(best, time.perf_counter() - t0)
        uniform = sum(_uniform_keys(traj.t, traj.q[:, j], traj.qd[:, j], mode) for j in range(6))
        per_joint = [j.keys_kept for j in result.joints]
        row = {
            "mode": mode, "duration_s": duration, "samples": int(traj.t.shape[0]),
            "time_s": best, "keys_per_joint": per_joint, "keys_total": result.keys_kept,
            "worst_error_deg": result.worst_error_deg, "uniform_keys_total": uniform,
            "ratio_uniform_over_reduced": uniform / result.keys_kept, "clean_s": clean_s,
        }
        rows.append(row)
        ratio = row["ratio_uniform_over_reduced"]
        print(f"{mode:<12} {best * 1e3:8.1f} {str(per_joint):<26} {result.keys_kept:5d} "
              f"{result.worst_error_deg:8.4f} {uniform:7d} {ratio:6.1f}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
