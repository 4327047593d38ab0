"""The standard IK benchmark on desk6: planner.ik (batched, one at a time) against ikpy.

TRAC-IK's method (Beeson and Ames, 2015): configurations drawn uniformly within
the joint limits, forward kinematics gives the target pose, full-pose IK from the mid-range
seed; success = position error < 1e-5 m and rotation error < 1e-5 rad, measured with our
forward kinematics for every solver; failed solves count in the time. Also a warm seed (the
solution of a neighbouring key: the true configuration moved by up to ±0.1 rad a joint) and
a dense 1,000-pose Cartesian path solved with continuity.

ikpy's chain is built link by link from the same geometry (our Chain's fixed transforms and
joint axes); its forward kinematics is checked against ours before timing. ikpy is slow
(milliseconds a solve), so it runs on a subset of the targets (300; 60 with ``--quick``).
Run: ``python benchmarks/bench_ik.py [--quick]``.
"""

from __future__ import annotations

import sys
import time
import warnings
from typing import Any

import numpy as np

from inbetween.models import load_arm
from inbetween.planner import ik
from inbetween.planner.ik._analytic import rotation
from inbetween.planner.ik._lm import mid_range
from inbetween.planner.rotations import rpy_from_matrix

TOL_M, TOL_RAD = 1e-5, 1e-5


def _errors(chain: Any, q: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = chain.fk(q)
    dp = np.linalg.norm(t[..., :3, 3] - targets[..., :3, 3], axis=-1)
    rel = np.swapaxes(t[..., :3, :3], -1, -2) @ targets[..., :3, :3]
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return dp, np.arccos(cos)


def _ok(chain: Any, q: np.ndarray, targets: np.ndarray, lower: np.ndarray,
        upper: np.ndarray) -> np.ndarray:
    dp, dr = _errors(chain, q, targets)
    inside = np.all((q >= lower - 1e-9) & (q <= upper + 1e-9), axis=-1)
    return (dp < TOL_M) & (dr < TOL_RAD) & inside


def ikpy_chain(arm: Any) -> Any:
    """ikpy's chain of ``arm`` from our Chain's fixed transforms (joint axes are z there)."""
    from ikpy.chain import Chain as IkpyChain
    from ikpy.link import OriginLink, URDFLink

    ch = arm.chain
    links: list[Any] = [OriginLink()]
    for i, name in enumerate(ch.joint_names):
        t = ch.world_from_base @ ch.fixed[0] if i == 0 else ch.fixed[i]
        links.append(URDFLink(
            name=name, origin_translation=t[:3, 3], origin_orientation=rpy_from_matrix(t[:3, :3]),
            rotation=np.array([0.0, 0.0, 1.0]),
            bounds=(arm.lower[i] - ch.q_ref[i], arm.upper[i] - ch.q_ref[i])))
    t = ch.fixed[-1]
    links.append(URDFLink(name="ee", origin_translation=t[:3, 3],
                          origin_orientation=rpy_from_matrix(t[:3, :3]), joint_type="fixed"))
    mask = [False] + [True] * ch.n_joints + [False]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return IkpyChain(links, active_links_mask=mask)


def _ikpy_solve(chain: Any, arm: Any, targets: np.ndarray,
                seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q_ref = arm.chain.q_ref
    out = np.empty_like(seeds)
    times = np.empty(len(targets))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for k in range(len(targets)):
            full = np.concatenate([[0.0], seeds[k] - q_ref, [0.0]])
            t0 = time.perf_counter()
            sol = chain.inverse_kinematics_frame(targets[k], initial_position=full,
                                                 orientation_mode="all")
            times[k] = time.perf_counter() - t0
            out[k] = np.asarray(sol)[1:-1] + q_ref
    return out, times


def _ours_single(arm: Any, targets: np.ndarray, seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    out = np.empty_like(seeds)
    times = np.empty(len(targets))
    for k in range(len(targets)):
        t0 = time.perf_counter()
        out[k] = ik.solve(arm, targets[k], seeds[k]).q
        times[k] = time.perf_counter() - t0
    return out, times


def _row(method: str, seed: str, n: int, ok: np.ndarray, mean_s: float,
         p95_s: float | None) -> dict:
    return {"method": method, "seed": seed, "n": n, "success_rate": float(np.mean(ok)),
            "mean_ms": mean_s * 1e3, "p95_ms": None if p95_s is None else p95_s * 1e3}


def dense_path(arm: Any, m: int = 1000) -> tuple[np.ndarray, np.ndarray]:
    """A smooth closed Cartesian path around a pose of desk6 (a figure of eight, tilting)."""
    qc = np.array([0.3, 0.0, 1.5, 0.5, 1.0, 0.3])
    t0 = arm.chain.fk(qc)
    s = np.linspace(0.0, 2.0 * np.pi, m)
    path = np.repeat(t0[None], m, 0)
    path[:, 0, 3] += 0.04 * np.sin(s)
    path[:, 1, 3] += 0.04 * np.sin(2 * s)
    path[:, 2, 3] += 0.02 * (1 - np.cos(s))
    turn = rotation(np.array([0.0, 1.0, 0.0]), 0.3 * np.sin(s)) @ rotation(
        np.array([0.0, 0.0, 1.0]), 0.5 * np.sin(2 * s))
    path[:, :3, :3] = turn @ t0[:3, :3]
    return path, qc


def main(quick: bool = False) -> list[dict]:
    arm = load_arm("desk6")
    ch = arm.chain
    n = 500 if quick else 10_000
    n_ikpy = 60 if quick else 300
    rng = np.random.default_rng(0)
    q_true = rng.uniform(arm.lower, arm.upper, size=(n, arm.n_joints))
    targets = ch.fk(q_true)
    mid = mid_range(arm.lower, arm.upper)
    cold = np.broadcast_to(mid, q_true.shape).copy()
    warm = np.clip(q_true + rng.uniform(-0.1, 0.1, q_true.shape), arm.lower, arm.upper)

    pychain = ikpy_chain(arm)
    probe = rng.uniform(arm.lower, arm.upper, size=(50, arm.n_joints))
    fk_gap = max(float(np.abs(pychain.forward_kinematics(np.concatenate([[0], p - ch.q_ref, [0]]))
                              - ch.fk(p)).max()) for p in probe)
    if fk_gap > 1e-9:
        raise RuntimeError(f"bench_ik: ikpy's FK disagrees with ours by {fk_gap:.3g}; "
                           "not timing it")

    rows: list[dict] = []
    ik.solve(arm, targets[:10])  # warm the caches (family detection)
    for label, seeds in (("cold (mid-range)", cold), ("warm (neighbour key)", warm)):
        t0 = time.perf_counter()
        res = ik.solve(arm, targets, seeds)
        total = time.perf_counter() - t0
        ok = _ok(ch, res.q, targets, arm.lower, arm.upper)
        rows.append(_row("ours, one batched call", label, n, ok, total / n, None))
        t0 = time.perf_counter()
        res = ik.solve(arm, targets, seeds, analytic=False)
        total = time.perf_counter() - t0
        ok = _ok(ch, res.q, targets, arm.lower, arm.upper)
        rows.append(_row("ours, batched, numeric only (LM + restarts)", label, n, ok, total / n,
                         None))
        q1, times = _ours_single(arm, targets, seeds)
        rows.append(_row("ours, one target at a time", label, n,
                         _ok(ch, q1, targets, arm.lower, arm.upper), float(times.mean()),
                         float(np.percentile(times, 95))))
        qp, times = _ikpy_solve(pychain, arm, targets[:n_ikpy], seeds[:n_ikpy])
        rows.append(_row("ikpy 4.2 inverse_kinematics_frame(orientation_mode='all')", label,
                         n_ikpy, _ok(ch, qp, targets[:n_ikpy], arm.lower, arm.upper),
                         float(times.mean()), float(np.percentile(times, 95))))

    path, qc = dense_path(arm)
    ik.solve_path(arm, path[:5], qc)
    for method, analytic in (
            ("ours, solve_path (closed form, branch nearest the previous pose)", True),
            ("ours, solve_path numeric only (LM warm-started pose by pose)", False)):
        t0 = time.perf_counter()
        pres = ik.solve_path(arm, path, qc, analytic=analytic)
        total = time.perf_counter() - t0
        rows.append({"method": method, "seed": "path of 1,000 poses", "n": len(path),
                     "success_rate": float(np.mean(pres.success)),
                     "mean_ms": total / len(path) * 1e3, "p95_ms": None,
                     "path_total_ms": total * 1e3, "max_joint_step_rad": pres.max_joint_step_rad,
                     "discontinuities": int(pres.discontinuities.size)})
    _print(rows, fk_gap)
    return rows


def _print(rows: list[dict], fk_gap: float) -> None:
    print(f"desk6 IK, success = position < {TOL_M:g} m and rotation < {TOL_RAD:g} rad "
          f"(ikpy FK vs ours: {fk_gap:.1e})")
    print(f"{'method':<62} {'seed':<22} {'n':>6} {'success':>8} {'mean ms':>9} {'p95 ms':>8}")
    for r in rows:
        p95 = "" if r["p95_ms"] is None else f"{r['p95_ms']:.3f}"
        print(f"{r['method']:<62} {r['seed']:<22} {r['n']:>6} {100 * r['success_rate']:>7.2f}% "
              f"{r['mean_ms']:>9.4f} {p95:>8}")
    for seed in ("cold (mid-range)", "warm (neighbour key)"):
        by = {r["method"]: r for r in rows if r["seed"] == seed}
        ikpy_ms = next(r["mean_ms"] for m, r in by.items() if m.startswith("ikpy"))
        for m, r in by.items():
            if not m.startswith("ikpy"):
                print(f"  {seed}: ikpy / {m}: {ikpy_ms / r['mean_ms']:.1f}x")
    for r in rows:
        if "path_total_ms" in r:
            print(f"  {r['method']}: whole path {r['path_total_ms']:.1f} ms, "
                  f"largest joint step {r['max_joint_step_rad']:.4f} rad, "
                  f"{r['discontinuities']} discontinuities, success {100 * r['success_rate']:.1f}%")


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
