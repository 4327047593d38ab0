"""Round trips per second through dynamixel_sdk against the in-process virtual bus,
next to what a 1 Mbps wire allows for the same packets (return delay 0).

ratio = emulator rate / wire rate; above 1 the emulator is never the bus's bottleneck.
Run: ``python benchmarks/bench_virtual_bus.py [--quick]``.
"""

from __future__ import annotations

import sys
import time

from dynamixel_sdk import COMM_SUCCESS, GroupSyncRead, GroupSyncWrite, PacketHandler, PortHandler

from inbetween.drivers.virtual import VirtualBus, VirtualServo, attach

BAUD = 1_000_000
N_SERVOS = 6


def _wire_s(n_bytes: int) -> float:
    return n_bytes * 10.0 / BAUD


def _check(case: str, comm: int) -> None:
    if comm != COMM_SUCCESS:
        raise RuntimeError(f"bench_virtual_bus: {case} returned comm result {comm}, "
                           f"expected COMM_SUCCESS ({COMM_SUCCESS})")


def main(quick: bool = False) -> list[dict]:
    bus = VirtualBus([VirtualServo("xm430_w350", i, baud_index=3) for i in range(1, 7)])
    port = attach(PortHandler("virtual"), bus)
    ph = PacketHandler(2.0)
    ids = range(1, N_SERVOS + 1)
    sr = GroupSyncRead(port, ph, 132, 4)
    sw = GroupSyncWrite(port, ph, 116, 4)
    for i in ids:
        sr.addParam(i)
        sw.addParam(i, list((2048).to_bytes(4, "little")))

    # Checked with ``if``, not ``assert``: under ``python -O`` an assert would skip the call.
    def ping() -> None:
        _check("ping", ph.ping(port, 1)[1])

    def sync_read() -> None:
        _check("sync_read", sr.txRxPacket())

    def sync_write() -> None:
        _check("sync_write", sw.txPacket())

    cases = [
        ("ping", ping, 10 + 14),
        ("sync_read_6x4", sync_read, 14 + N_SERVOS + N_SERVOS * (11 + 4)),
        ("sync_write_6x4", sync_write, 14 + N_SERVOS * 5),
    ]
    duration_s = 0.3 if quick else 2.0
    rows = []
    for name, fn, n_bytes in cases:
        fn()
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < duration_s:
            fn()
            n += 1
        rate = n / (time.perf_counter() - t0)
        wire = 1.0 / _wire_s(n_bytes)
        rows.append({"case": name, "bytes": n_bytes, "emulator_hz": round(rate, 1),
                     "wire_1mbps_hz": round(wire, 1), "ratio": round(rate / wire, 2)})
    print(f"{'case':<16}{'bytes':>6}{'emulator Hz':>14}{'1 Mbps wire Hz':>16}{'ratio':>8}")
    for r in rows:
        print(f"{r['case']:<16}{r['bytes']:>6}{r['emulator_hz']:>14.0f}"
              f"{r['wire_1mbps_hz']:>16.0f}{r['ratio']:>8.2f}")
    return rows


if __name__ == "__main__":
    main(quick="--quick" in sys.argv)
