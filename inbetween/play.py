"""Play a trajectory on an arm's servos, or on the built-in virtual bus: what ``inbetween play``,
``inbetween scan`` and the demo call.

``port="virtual"`` builds a :class:`~drivers.virtual.VirtualBus` from the arm's hardware map
(one emulated servo per joint, at the map's IDs and models, resting at the arm's home pose,
with wire timing at the chosen baud), optionally coupled to the MuJoCo arm
(:class:`drivers.sim.SimPlant`) so that the servos' present values come from physics.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TextIO

from inbetween.drivers.bus import DriverConfig, ScanResult, arm_on_bus
from inbetween.drivers.stream import StreamConfig, StreamProgress, StreamSummary, stream
from inbetween.drivers.virtual import virtual_serial
from inbetween.models import HardwareMap
from inbetween.planner import Arm
from inbetween.planner.trajectory import Trajectory

__all__ = ["PlayResult", "play", "progress_bar"]


@dataclass(frozen=True)
class PlayResult:
    """A play: the scan, and the stream's summary (None when the scan found problems)."""

    port: str
    scan: ScanResult
    summary: StreamSummary | None

    @property
    def ok(self) -> bool:
        return self.scan.ok and self.summary is not None and self.summary.ok

    @property
    def exit_code(self) -> int:
        if self.summary is None:
            return 1
        return self.summary.exit_code

    @property
    def message(self) -> str:
        if self.summary is None:
            return "; ".join(self.scan.problems())
        return self.summary.message

    def to_dict(self) -> dict[str, Any]:
        return {"ok": self.ok, "port": self.port, "message": self.message,
                "scan": self.scan.to_dict(),
                "stream": self.summary.to_dict() if self.summary is not None else None}


def play(trajectory: Trajectory, hardware: HardwareMap, arm: Arm, *, port: str | Any = "virtual",
         driver_config: DriverConfig | None = None, stream_config: StreamConfig | None = None,
         sim: bool = False, progress: StreamProgress | None = None,
         clock: Callable[[], float] = time.monotonic,
         sleep: Callable[[float], None] = time.sleep) -> PlayResult:
    """Scan, prepare and stream ``trajectory`` to the arm on ``port``; never raises for a
    fault of the bus or Ctrl-C (the result says); the arm ends in the configured end state.

    ``port``: ``"virtual"``, a port name, or a pyserial-like object. ``clock`` (s) and
    ``sleep`` are the driver's and so the stream's time: a simulation passes its own, with a
    port whose bus runs on that clock.
    """
    cfg = driver_config or DriverConfig()
    target = virtual_serial(hardware, arm, baud=cfg.baud, sim=sim) if port == "virtual" else port
    name = port if isinstance(port, str) else "serial"
    drv = arm_on_bus(hardware, arm, target, cfg, clock=clock, sleep=sleep)
    with drv:
        found = drv.scan()
        if not found.ok:
            return PlayResult(name, found, None)
        drv.prepare()
        summary = stream(drv, trajectory, stream_config, progress)
    return PlayResult(name, found, summary)


def progress_bar(file: TextIO = sys.stderr, width: int = 30) -> StreamProgress:
    """A progress callback that redraws one line on ``file`` (about 10 times a second)."""
    state = {"last": -1.0}

    def draw(phase: str, elapsed_s: float, total_s: float) -> None:
        if elapsed_s - state["last"] < 0.1 and elapsed_s < total_s:
            return
        state["last"] = elapsed_s
        frac = min(1.0, elapsed_s / total_s) if total_s > 0 else 1.0
        fill = round(frac * width)
        label = "soft start" if phase == "soft_start" else "playing"
        file.write(f"\r[{'#' * fill}{'.' * (width - fill)}] {elapsed_s:6.2f}/{total_s:.2f} s "
                   f"{label:<10}")
        if frac >= 1.0:
            file.write("\n")
        file.flush()

    return draw
