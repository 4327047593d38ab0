"""``inbetween record OUT.csv``: teach by demonstration, a take or poses."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._shared import (
    add_arm_arguments,
    add_hardware_argument,
    arm_hardware,
    load_cli_arm,
    print_json,
    raised_priority,
)

__all__ = ["add", "run"]


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "record", help="teach by demonstration: record the limp arm's joints (CSV, radians)",
        description="Torque off; sample every servo's position at --rate into OUT.csv "
        "(t,<joints>, radians, the format of 'inbetween plan'). With --poses, capture a pose "
        "at each Enter into a clip file instead (q finishes). --port virtual (the default) "
        "records the built-in virtual bus, whose servos a scripted hand sways about home.")
    p.add_argument("output", type=Path, help="the take (.csv)")
    p.add_argument("--port", default="virtual",
                   help="serial port (/dev/ttyUSB0, COM3, a pty) or 'virtual' (default)")
    p.add_argument("--baud", type=int, default=1_000_000, help="bits per second (1000000)")
    add_arm_arguments(p, "arm name or MJCF path (desk6)")
    add_hardware_argument(p)
    p.add_argument("--rate", type=float, default=100.0, help="samples per second (100)")
    p.add_argument("--latency-ms", type=float, default=None, metavar="MS",
                   help="read allowance beyond the wire time, ms (default: measured at "
                        "prepare from 20 pings to each servo)")
    p.add_argument("--max-outage-ms", type=float, default=500.0, metavar="MS",
                   help="end the take when a servo goes unread this long (500: the arm is "
                        "limp, so a busy machine's stall costs samples, not safety)")
    p.add_argument("--duration", type=float,
                   help="seconds to record (default: until Ctrl-C; 5 s on the virtual port)")
    p.add_argument("--poses", type=Path, metavar="CLIP.toml",
                   help="teach by poses: Enter captures a key, q finishes; writes this clip")
    p.add_argument("--reduce", type=float, metavar="TOL_DEG",
                   help="clean the take up and reduce it to keys within TOL_DEG (OUT.toml)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def run(args: argparse.Namespace) -> int:
    from inbetween.drivers.bus import DriverConfig
    from inbetween.drivers.record import RecordConfig
    from inbetween.planner import PlannerError
    from inbetween.record import record

    if args.latency_ms is not None and not 0 < args.latency_ms <= 1000:
        raise PlannerError(f"--latency-ms {args.latency_ms} outside (0, 1000] ms")
    if not args.max_outage_ms > 0:
        raise PlannerError(f"--max-outage-ms {args.max_outage_ms} must be positive")

    arm = load_cli_arm(args.arm or "desk6", args.ee)
    hardware = arm_hardware(arm, args.hardware)
    duration = args.duration
    if duration is None and args.port == "virtual":
        duration = 5.0  # the scripted hand never tires: end the demo take by itself
    tty = sys.stderr.isatty()

    def progress(elapsed_s: float, total_s: float) -> None:
        if tty and int(elapsed_s * 10) != int((elapsed_s - 1.0 / args.rate) * 10):
            end = f"/{total_s:.1f}" if total_s < float("inf") else ""
            sys.stderr.write(f"\rrecording {elapsed_s:6.1f}{end} s (Ctrl-C stops)")
            sys.stderr.flush()

    with raised_priority("record"):   # the samples' deadlines count from here
        result = record(
            args.output, hardware, arm, port=args.port,
            driver_config=DriverConfig(baud=args.baud, latency_ms=args.latency_ms),
            config=RecordConfig(rate_hz=args.rate, duration_s=duration,
                                max_outage_s=args.max_outage_ms / 1e3), poses_path=args.poses,
            reduce_tol_deg=args.reduce, progress=progress,
            say=(lambda line: print(line, file=sys.stderr)))
    if tty and args.poses is None:
        sys.stderr.write("\n")
    if args.json:
        print_json(result.to_dict())
    else:
        print(f"record on {arm.name} via {args.port}: {result.message}")
        part = result.take or result.poses
        for note in getattr(part, "notes", ()) + getattr(part, "rejected", ()):
            print(f"  note: {note}")
    if not result.ok:
        print(f"inbetween record: {result.message}", file=sys.stderr)
    return result.exit_code
