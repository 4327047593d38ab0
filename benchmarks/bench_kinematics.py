"""Batch forward kinematics + Jacobian of planner.kinematics against MuJoCo, side by side.

For the desk6 arm: the time per configuration of ``Chain.fk``, ``Chain.fk_and_jacobian``
(one batched call), the same called one configuration at a time, and MuJoCo's
``mj_kinematics + mj_comPos + mj_jacSite`` in a Python loop; ratios against MuJoCo.
Run: ``python benchmarks/bench_kinematics.py [--quick]``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import mujoco
import numpy as np

from inbetween.models import load_arm


def _per_call(fn: Callable[[], object], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(quick: bool = False) -> list[dict]:
    arm = load_arm("desk6")
    chain = arm.chain
    n = 1_000 if quick else 10_000
    n_loop = 200 if quick else 2_000
    repeats = 2 if quick else 5
    q = np.random.default_rng(0).uniform(arm.lower, arm.upper, size=(n, arm.n_joints))

    m = mujoco.MjModel.from_xml_path(arm.mjcf_path)
    d = mujoco.MjData(m)
    site = m.site(arm.ee).id
    jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))

    def mujoco_loop() -> None:
        for k in range(n_loop):
            d.qpos[:] = q[k]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jacp, jacr, site)

    def ours_single() -> None:
        for k in range(n_loop):
            chain.fk_and_jacobian(q[k])

    rows = [
        {"method": "MuJoCo mj_kinematics+mj_comPos+mj_jacSite, Python loop",
         "us_per_config": _per_call(mujoco_loop, repeats) / n_loop * 1e6},
        {"method": f"Chain.fk, one batch of {n}",
         "us_per_config": _per_call(lambda: chain.fk(q), repeats) / n * 1e6},
        {"method": f"Chain.fk_and_jacobian, one batch of {n}",
         "us_per_config": _per_call(lambda: chain.fk_and_jacobian(q), repeats) / n * 1e6},
        {"method": "Chain.fk_and_jacobian, one config per call",
         "us_per_config": _per_call(ours_single, repeats) / n_loop * 1e6},
    ]
    ref = rows[0]["us_per_config"]
    print(f"{'method':62s} {'us/config':>10s} {'vs MuJoCo':>10s}")
    for row in rows:
        row["speedup_vs_mujoco"] = ref / row["us_per_config"]
        print(f"{row['method']:62s} {row['us_per_config']:10.3f} {row['speedup_vs_mujoco']:9.2f}x")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
