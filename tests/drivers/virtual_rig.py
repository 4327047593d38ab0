"""The virtual bus behind the official dynamixel_sdk, on a fake clock: what the tests of
drivers.virtual, drivers.virtual._servo and drivers.virtual._instructions build on."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys

from dynamixel_sdk import PacketHandler, PortHandler

from inbetween.drivers.virtual import VirtualBus, VirtualServo, attach

GOAL, PRESENT, TORQUE = 116, 132, 64


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def make(models=("xm430_w350",), **kw):
    """``(bus, port, packet_handler, clock)``: servos of ``models`` at IDs 1.. and 1 Mbps."""
    clock = FakeClock()
    servos = [VirtualServo(m, i + 1, baud_index=3) for i, m in enumerate(models)]
    bus = VirtualBus(servos, clock=clock, **kw)
    return bus, attach(PortHandler("virtual"), bus), PacketHandler(2.0), clock


def raw(bus, packet: bytes) -> bytes:
    """What ``bus`` answers to ``packet``, bytes on the wire."""
    bus.write(packet)
    return bus.read(4096)


@contextlib.contextmanager
def bus_command(*options: str):
    """``inbetween bus --pty --json OPTIONS`` in a process of its own; yields its JSON line
    and ends it with SIGTERM (exit 0 expected)."""
    proc = subprocess.Popen([sys.executable, "-m", "inbetween", "bus", "--pty", "--json",
                             *options], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        line = proc.stdout.readline()
        assert line, proc.stderr.read()
        yield json.loads(line)
    finally:
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
        assert proc.returncode == 0, err
