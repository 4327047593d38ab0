"""Streaming against the virtual bus with wire timing: 1 Mbps, Return Delay 0, six servos.

Side by side in one run:

* the wire's limit for one cycle (Sync Write of six 4-byte goals + Sync Read of six 4-byte
  positions: 44 + 20 + 6 × 15 bytes at 10 bits a byte, ≈ 650 Hz);
* bare SDK calls (``GroupSyncWrite.changeParam`` ×6 + ``txPacket``, ``GroupSyncRead.txRxPacket``
  + ``getData`` ×6) free-running: cycles per second;
* our :class:`~drivers.dynamixel.DynamixelArm` cycle (``write_goals`` + ``read_state``:
  radians → ticks, clamping, error bytes kept) free-running on the same bus;
* our :func:`~drivers.stream.stream` scheduled at 90 % and 100 % of the wire limit;
* jitter (send time − deadline) of :func:`~drivers.stream.stream` at 100 Hz and 200 Hz;
* the demo's stream in real time: :func:`inbetween.play.play` with ``sim=True`` (``play
  --sim``: the bus with wire timing, its servos driven by the MuJoCo arm) at 100 Hz, the
  rate achieved and the deadlines missed (the demo's test runs it on a simulated clock).

Run: ``python benchmarks/bench_stream.py [--quick]``. Goals: ≥ 90 % of the wire limit,
≤ 1.2× the bare SDK's per-cycle time, p99 jitter ≤ 1 ms; the demo's stream > 95 Hz with at
most 1 % of its deadlines missed (on a quiet machine).
"""

from __future__ import annotations

import sys
import time

import dynamixel_sdk
import numpy as np

from inbetween.drivers.dynamixel import DriverConfig, DynamixelArm
from inbetween.drivers.stream import StreamConfig, stream
from inbetween.drivers.virtual import virtual_serial
from inbetween.models import load_arm, load_hardware_map
from inbetween.planner.trajectory import Trajectory
from inbetween.play import play

BAUD = 1_000_000
PLAY_SIM = "play --sim 100 Hz (the demo's stream)"


def _wire_limit_hz(n: int, data_len: int = 4) -> float:
    sync_write = 14 + n * (1 + data_len)
    sync_read = 14 + n
    replies = n * (11 + data_len)
    return BAUD / (10.0 * (sync_write + sync_read + replies))


def _rig(position_only: bool = True) -> tuple[DynamixelArm, object]:
    hw, arm = load_hardware_map("desk6"), load_arm("desk6")
    ser = virtual_serial(hw, arm, baud=BAUD, wire_timing=True)
    drv = DynamixelArm.from_hardware_map(
        hw, arm, ser, DriverConfig(baud=BAUD, return_delay_us=0, read_velocity=not position_only,
                                   watchdog_s=0.0))
    drv.open()
    drv.prepare()
    return drv, arm


def _bare_sdk_rate(drv: DynamixelArm, cycles: int) -> float:
    port, ph = drv.port, drv.ph
    table = drv.tables[0]  # every desk6 servo has these items at the same addresses
    goal_at, present_at = (table.item(n).address for n in ("Goal Position", "Present Position"))
    gsw = dynamixel_sdk.GroupSyncWrite(port, ph, goal_at, 4)
    gsr = dynamixel_sdk.GroupSyncRead(port, ph, present_at, 4)
    goal = drv.goal_ticks(drv.home).tolist()
    for i, g in zip(drv.ids, goal, strict=True):
        gsw.addParam(i, list(g.to_bytes(4, "little")))
        gsr.addParam(i)
    t0 = time.perf_counter()
    for k in range(cycles):
        for i, g in zip(drv.ids, goal, strict=True):
            gsw.changeParam(i, list((g + (k & 1)).to_bytes(4, "little")))
        gsw.txPacket()
        if gsr.txRxPacket() == dynamixel_sdk.COMM_SUCCESS:  # a rare timeout on a busy machine
            [gsr.getData(i, present_at, 4) for i in drv.ids]
    return cycles / (time.perf_counter() - t0)


def _our_rate(drv: DynamixelArm, cycles: int) -> float:
    q = drv.home.copy()
    t0 = time.perf_counter()
    for k in range(cycles):
        drv.write_goals(q + (k & 1) * 1e-3)
        drv.read_state()
    return cycles / (time.perf_counter() - t0)


def _traj(arm: object, seconds: float) -> Trajectory:
    t = np.linspace(0.0, seconds, 200)
    q = arm.home + 0.2 * np.sin(2 * np.pi * t[:, None] / seconds)
    return Trajectory.from_positions(t, q, arm.joint_names)


def _play_sim_row(seconds: float) -> dict:
    """The demo's stream: ``play(..., sim=True)`` at 100 Hz in real time, in numbers."""
    hw, arm = load_hardware_map("desk6"), load_arm("desk6")
    s = play(_traj(arm, seconds), hw, arm, sim=True,
             stream_config=StreamConfig(rate_hz=100.0)).summary
    return {"what": PLAY_SIM, "rate_hz": s.achieved_rate_hz, "target_hz": 100.0,
            "cycles": s.cycles, "jitter_p50_ms": s.jitter_p50_ms,
            "jitter_p99_ms": s.jitter_p99_ms, "jitter_max_ms": s.jitter_max_ms,
            "missed": s.missed_deadlines, "read_failures": s.read_failures, "ok": s.ok}


def main(quick: bool = False) -> list[dict]:
    cycles = 300 if quick else 2000
    seconds = 1.0 if quick else 4.0
    limit = _wire_limit_hz(6)
    rows: list[dict] = [{"what": "wire limit (write + read, 4-byte items)", "rate_hz": limit,
                         "cycle_ms": 1e3 / limit}]
    drv, arm = _rig(position_only=True)
    bare, ours = [], []
    for _ in range(3):  # interleaved, best of three: the machine is shared
        bare.append(_bare_sdk_rate(drv, cycles))
        ours.append(_our_rate(drv, cycles))
    # The emulated wire is half duplex and counts every byte, the host's too (44 + 20 + 90
    # bytes a cycle, as on a real wire), so no free-running rate can beat the limit. What a
    # cycle takes beyond the wire time is the host's overhead (Python, the SDK, the emulator);
    # on a real wire the cycle is that wire time plus the same overhead ("real-wire
    # projection", here equal to the measured rate).
    emulated_ms = 1e3 / limit
    for label, rate in (("bare SDK GroupSyncWrite + GroupSyncRead", max(bare)),
                        ("DynamixelArm write_goals + read_state", max(ours))):
        overhead_ms = 1e3 / rate - emulated_ms
        projected = 1e3 / (1e3 / limit + overhead_ms)
        rows.append({"what": label, "rate_hz": rate, "cycle_ms": 1e3 / rate,
                     "of_wire": rate / limit, "host_overhead_ms": overhead_ms,
                     "real_wire_projection_hz": projected, "projection_of_wire": projected / limit})
    rows[-1]["vs_bare_time"] = (1 / max(ours)) / (1 / max(bare))
    rows[-1]["overhead_vs_bare"] = rows[-1]["host_overhead_ms"] / rows[-2]["host_overhead_ms"]
    drv.finish("hold")
    drv.close()

    for label, rate, position_only in (("stream at 90% of wire", 0.9 * limit, True),
                                       ("stream at 100% of wire", limit, True),
                                       ("stream 100 Hz (pos+vel+current)", 100.0, False),
                                       ("stream 200 Hz (pos+vel+current)", 200.0, False)):
        drv, arm = _rig(position_only=position_only)
        s = stream(drv, _traj(arm, seconds), StreamConfig(rate_hz=rate, error_poll_s=0.5))
        drv.close()
        rows.append({"what": label, "rate_hz": s.achieved_rate_hz, "target_hz": rate,
                     "of_wire": s.achieved_rate_hz / limit if position_only else None,
                     "jitter_p50_ms": s.jitter_p50_ms, "jitter_p99_ms": s.jitter_p99_ms,
                     "jitter_max_ms": s.jitter_max_ms, "missed": s.missed_deadlines,
                     "read_failures": s.read_failures, "ok": s.ok})

    rows.append(_play_sim_row(seconds))

    print(f"{'what':<42} {'rate Hz':>8} {'cycle ms':>8} {'of wire':>7} {'us/bare':>7} "
          f"{'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} {'missed':>6} {'host ms':>7} {'proj.':>6}")
    for r in rows:
        def f(key: str, fmt: str, r: dict = r) -> str:
            v = r.get(key)
            return format(v, fmt) if isinstance(v, int | float) else "-"
        print(f"{r['what']:<42} {f('rate_hz', '8.1f')} {f('cycle_ms', '8.3f')} "
              f"{f('of_wire', '7.1%')} {f('vs_bare_time', '7.2f')} {f('jitter_p50_ms', '7.3f')} "
              f"{f('jitter_p99_ms', '7.3f')} {f('jitter_max_ms', '7.3f')} {f('missed', '6d')} "
              f"{f('host_overhead_ms', '7.3f')} {f('projection_of_wire', '6.1%')}")
    print("us/bare: our cycle time / bare SDK's; host ms: time beyond the emulated wire; "
          "proj.: rate on a real 1 Mbps wire (full wire time + host time) as a share of the limit")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
