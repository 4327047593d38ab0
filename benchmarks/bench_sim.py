"""Validation throughput on desk6: ours (controls + rollout + checks) next to a bare rollout.

A 10 s clip (every joint moving, no contact) is validated with ``drivers.sim.validate``; the
same controls go through a bare ``mujoco.rollout`` of the same model in the same run, so the
ratio is the overhead of building the controls, reading the results and checking them.
Then batches of 1, 16 and 64 clips on 2 threads (``validate_many``) against a bare threaded
rollout of the same batch. Simulated time includes the 0.5 s settle after the clip.

    python benchmarks/bench_sim.py [--quick]
"""

from __future__ import annotations

import sys
import time

import mujoco
import mujoco.rollout
import numpy as np

from inbetween.drivers.sim import SimConfig, SimModel, simulate, validate, validate_many
from inbetween.models import load_arm
from inbetween.planner.trajectory import Trajectory

GOAL_X_REAL_TIME = 300.0
GOAL_OVERHEAD = 1.5


def _clip(arm, duration_s: float = 10.0, phase: float = 0.0) -> Trajectory:
    t = np.linspace(0.0, duration_s, int(duration_s * 100) + 1)
    amp = np.array([0.8, 0.25, 0.3, 1.0, 0.5, 1.5])
    period = np.array([5.0, 4.0, 3.3, 2.5, 2.0, 2.9])
    ramp = np.sin(np.pi * t / duration_s)[:, None] ** 2  # starts and ends at rest
    q = arm.home + ramp * amp * np.sin(2 * np.pi * t[:, None] / period + phase)
    return Trajectory.from_positions(t, q, arm.joint_names)


def _best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main(quick: bool = False) -> list[dict]:
    arm = load_arm("desk6")
    config = SimConfig()
    traj = _clip(arm)
    result = simulate(arm, traj, config=config)
    if result.contacts:  # contacts would time a different simulation than the bare rollout
        raise RuntimeError(f"bench_sim: the benchmark clip touches something "
                           f"({len(result.contacts)} contacts); it must not")
    sim_s = float(result.times_s[-1] - result.times_s[0]) + result.timestep_s
    sm = SimModel(arm)
    m = sm.model
    ctrl = sm.controls(result.q_cmd, result.qd_cmd, sm.ff_s())[None]
    init = sm.initial_state(traj.q[0])[None]
    data = mujoco.MjData(m)
    repeat = 3 if quick else 9

    ours = _best(lambda: validate(arm, traj, config=config), repeat)
    bare = _best(lambda: mujoco.rollout.rollout(m, data, init, ctrl), repeat)
    rows = [{
        "case": "1 clip", "clips": 1, "threads": 1, "ours_ms": 1e3 * ours, "bare_ms": 1e3 * bare,
        "ours_x_real_time": sim_s / ours, "bare_x_real_time": sim_s / bare,
        "overhead": ours / bare,
    }]
    for n in (1, 4) if quick else (1, 16, 64):
        trajs = [_clip(arm, phase=0.1 * i) for i in range(n)]
        ctrl_n = np.repeat(ctrl, n, axis=0)
        init_n = np.repeat(init, n, axis=0)
        datas = [mujoco.MjData(m) for _ in range(2)]

        def bare_n(ctrl_n=ctrl_n, init_n=init_n, datas=datas, n=n) -> None:
            with mujoco.rollout.Rollout(nthread=2) as pool:
                pool.rollout([m] * n, datas, init_n, ctrl_n)

        rep = 1 if n >= 64 else max(2, repeat // 3)
        ours_n = _best(lambda trajs=trajs: validate_many(arm, trajs, config=config, nthread=2), rep)
        bare_t = _best(bare_n, rep)
        rows.append({
            "case": f"{n} clips, 2 threads", "clips": n, "threads": 2, "ours_ms": 1e3 * ours_n,
            "bare_ms": 1e3 * bare_t, "ours_x_real_time": n * sim_s / ours_n,
            "bare_x_real_time": n * sim_s / bare_t, "overhead": ours_n / bare_t,
        })

    print(f"desk6, {traj.duration:.0f} s clip (+{config.settle_s} s settle), "
          f"{result.times_s.size} steps of {result.timestep_s * 1e3:.0f} ms")
    print(f"{'case':<22}{'ours ms':>10}{'bare ms':>10}{'ours ×RT':>10}{'bare ×RT':>10}"
          f"{'overhead':>10}")
    for r in rows:
        print(f"{r['case']:<22}{r['ours_ms']:>10.1f}{r['bare_ms']:>10.1f}"
              f"{r['ours_x_real_time']:>10.0f}{r['bare_x_real_time']:>10.0f}"
              f"{r['overhead']:>9.2f}×")
    one = rows[0]
    speed_ok = "met" if one["ours_x_real_time"] >= GOAL_X_REAL_TIME else "NOT met"
    overhead_ok = "met" if one["overhead"] <= GOAL_OVERHEAD else "NOT met"
    print(f"goal: ≥ {GOAL_X_REAL_TIME:.0f}× real time for one clip ({speed_ok}), "
          f"overhead ≤ {GOAL_OVERHEAD}× ({overhead_ok})")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
