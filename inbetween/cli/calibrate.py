"""``inbetween calibrate``: measure zero offsets and directions into a hardware map."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from inbetween.drivers import DriverError

from ._shared import (
    add_arm_arguments,
    add_hardware_argument,
    arm_hardware,
    load_cli_arm,
    print_json,
)

__all__ = ["add", "run"]


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate", help="write a hardware map for a real arm: zero ticks and directions",
        description="Scan the map's IDs, torque off, then read every servo at the arm's zero "
        "pose (zero_ticks) and as you move each joint a little in its positive direction "
        "(direction); writes a hardware map for --hardware. On --port virtual the servos are "
        "mounted off zero and a scripted hand follows the prompts.")
    p.add_argument("--port", required=True,
                   help="serial port (/dev/ttyUSB0, COM3, a pty) or 'virtual'")
    add_arm_arguments(p, "arm name or MJCF path (default: the map's arm, else desk6)")
    add_hardware_argument(p, "start from this map (IDs, models, gear ratios), not the arm's")
    p.add_argument("-o", "--output", type=Path, required=True, help="the new map (.toml)")
    p.add_argument("--baud", type=int, default=1_000_000, help="bits per second (1000000)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from inbetween.calibrate import calibrate
    from inbetween.drivers.bus import DriverConfig
    from inbetween.models import load_hardware_map

    if args.output.suffix != ".toml":
        raise DriverError(f"-o {args.output}: a hardware map is a .toml file")
    source = load_hardware_map(args.hardware) if args.hardware else None
    arm = load_cli_arm(args.arm or (source.arm if source else "desk6"), args.ee)
    hardware = arm_hardware(arm, args.hardware)
    result = calibrate(hardware, arm, args.port, output=args.output,
                       driver_config=DriverConfig(baud=args.baud),
                       say=lambda line: print(line, file=sys.stderr))
    if args.json:
        print_json(result.to_dict())
    else:
        print(f"calibrate {arm.name} via {args.port}: {result.message}")
        for s in result.hardware.servos if result.hardware else ():
            print(f"  {s.joint:<16} ID {s.id:>3}  zero_ticks {s.zero_ticks:>5}  "
                  f"direction {s.direction:+d}  (moved {result.change_ticks[s.joint]:+d} ticks)")
        for note in result.notes:
            print(f"  note: {note}")
    if not result.ok:
        print(f"inbetween calibrate: {result.message}", file=sys.stderr)
    return result.exit_code
