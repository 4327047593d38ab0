"""``inbetween play CLIP``: stream a clip to servos (default: the virtual bus)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from inbetween.planner import PlannerError

from ._shared import (
    add_clip_arguments,
    add_hardware_argument,
    arm_hardware,
    plan_clip,
    print_json,
    raised_priority,
)

__all__ = ["add", "run"]


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("play", help="stream a clip to servos (default: the virtual bus)")
    add_clip_arguments(p)
    p.add_argument("--loop", type=int, default=1, metavar="N",
                   help="play the clip N times in a row (it must end where it starts)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="play faster or slower: 0.5 is half speed, for a careful first run")
    p.add_argument("--port", default="virtual",
                   help="serial port (/dev/ttyUSB0, COM3, a pty) or 'virtual' (default)")
    p.add_argument("--baud", type=int, default=1_000_000, help="bits per second (1000000)")
    add_hardware_argument(p)
    p.add_argument("--rate", type=float, default=100.0, help="goal packets per second (100)")
    p.add_argument("--latency-ms", type=float, default=None, metavar="MS",
                   help="read allowance beyond the wire time, ms (default: measured at "
                        "prepare from 20 pings to each servo)")
    p.add_argument("--max-outage-ms", type=float, default=100.0, metavar="MS",
                   help="stop when a servo goes unread this long (100)")
    p.add_argument("--end", choices=("hold", "limp", "home"), default="hold",
                   help="how to leave the arm: hold the last pose, limp, or home (hold)")
    p.add_argument("--log", type=Path, help="CSV log of every cycle")
    p.add_argument("--sim", action="store_true",
                   help="virtual port: couple the servos to the MuJoCo arm")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from inbetween.drivers.bus import DriverConfig
    from inbetween.drivers.stream import StreamConfig
    from inbetween.play import play, progress_bar

    clip, arm, once = plan_clip(args)
    hardware = arm_hardware(arm, args.hardware)
    if args.loop < 1:
        raise PlannerError(f"--loop must be at least 1, got {args.loop}")
    once = once.at_speed(args.speed)
    traj = once
    for _ in range(args.loop - 1):
        try:
            traj = traj.then(once)
        except PlannerError as e:
            raise PlannerError(f"{args.clip}: --loop {args.loop}: the clip does not end where "
                               f"it starts ({e}); set loop = true in the clip") from None
    if args.latency_ms is not None and not 0 < args.latency_ms <= 1000:
        raise PlannerError(f"--latency-ms {args.latency_ms} outside (0, 1000] ms")
    if not args.max_outage_ms > 0:
        raise PlannerError(f"--max-outage-ms {args.max_outage_ms} must be positive")
    with raised_priority("play"):   # planned: from here on the stream's deadlines count
        result = play(
            traj, hardware, arm, port=args.port,
            driver_config=DriverConfig(baud=args.baud, end_state=args.end,
                                       latency_ms=args.latency_ms),
            stream_config=StreamConfig(rate_hz=args.rate, log_path=args.log,
                                       max_outage_s=args.max_outage_ms / 1e3),
            sim=args.sim, progress=progress_bar() if sys.stderr.isatty() else None)
    if args.json:
        print_json(result.to_dict())
    else:
        s = result.summary
        print(f"played {args.clip} on {arm.name} via {args.port}: {result.message}")
        if s is not None:
            print(f"  rate {s.achieved_rate_hz:.1f} Hz of {s.rate_hz:g}; jitter p50/p95/p99/max "
                  f"{s.jitter_p50_ms:.3f}/{s.jitter_p95_ms:.3f}/{s.jitter_p99_ms:.3f}/"
                  f"{s.jitter_max_ms:.3f} ms; worst tracking "
                  f"{max(s.tracking_max_rad.values(), default=0.0):.4f} rad")
            clamped = {j: c for j, c in s.clamps.items() if c}
            if clamped:
                print(f"  clamped to joint limits (cycles): {clamped}")
            failed = {j: c for j, c in s.failures_by_joint.items() if c}
            if failed:
                worst = max(s.longest_outage_s, key=lambda j: s.longest_outage_s[j])
                print(f"  failed readings per joint: {failed}; longest outage "
                      f"{s.longest_outage_s[worst] * 1e3:.0f} ms ({worst})")
            for note in s.notes:
                print(f"  note: {note}")
    if not result.ok:
        print(f"inbetween play: {result.message}", file=sys.stderr)
    return result.exit_code
