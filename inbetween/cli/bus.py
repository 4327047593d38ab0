"""``inbetween bus --pty``: serve virtual Dynamixel servos on a pseudo-terminal."""

from __future__ import annotations

import argparse
import json
import sys

from ._shared import parse_ids

__all__ = ["add", "run"]


def add(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bus", help="serve virtual Dynamixel servos on a pseudo-terminal")
    p.add_argument("--pty", action="store_true", required=True,
                   help="serve on a pseudo-terminal; its path is the first line of output")
    p.add_argument("--ids", type=parse_ids, default=list(range(1, 7)), help="servo IDs (1-6)")
    p.add_argument("--model", default="xm430-w350", help="servo model (xm430-w350)")
    p.add_argument("--baud", type=int, default=1_000_000, help="servos' baud rate (1000000)")
    p.add_argument("--json", action="store_true", help="print the path line as JSON")


def run(args: argparse.Namespace) -> int:
    import signal
    import threading

    from inbetween.drivers.dynamixel import baud_index
    from inbetween.drivers.virtual import VirtualBus, VirtualServo, serve_pty

    index = baud_index(args.baud, "bus --baud")
    bus = VirtualBus([VirtualServo(args.model, i, baud_index=index) for i in args.ids])
    path, stop = serve_pty(bus)
    if args.json:
        sys.stdout.write(json.dumps({"path": path, "ids": args.ids, "model": args.model,
                                     "baud": args.baud}) + "\n")
    else:
        sys.stdout.write(path + "\n")
    sys.stdout.flush()
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    try:
        while not done.wait(0.2):
            pass
    finally:
        stop()
    return 0
