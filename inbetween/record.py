"""A capture session, what ``inbetween record`` calls: open the port (or build the virtual
bus, moved by a scripted hand), scan, record a take or poses, and optionally clean the take
up and reduce it to keys.

``port="virtual"`` builds the virtual bus of the arm's hardware map
(:func:`drivers.virtual.virtual_serial`) with a :class:`~drivers.virtual.ScriptedHand`
coupled to its servos, so that a take on it shows motion: by default the hand sways every
joint about the home pose (:func:`drivers.virtual.sway`); ``hand_motion`` gives another
script.

With ``reduce_tol_deg``, the take is read back from its file (what a crash would have
kept), cleaned up (:func:`planner.cleanup.clean_take`: spikes, dropouts, zero-phase
low-pass) and reduced to the fewest keys within the tolerance
(:func:`planner.reduce.reduce_keys`); the clip is written next to the take
(``take.csv`` → ``take.toml``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from inbetween.drivers.bus import DriverConfig, ScanResult, arm_on_bus
from inbetween.drivers.record import (
    PosesResult,
    RecordConfig,
    TakeProgress,
    TakeSummary,
    record_poses,
    record_take,
    terminal_events,
)
from inbetween.drivers.virtual import ScriptedHand, attach_hand, sway, virtual_serial
from inbetween.models import HardwareMap
from inbetween.planner import Arm
from inbetween.planner.cleanup import clean_take
from inbetween.planner.clipfile import save_clip
from inbetween.planner.reduce import reduce_keys
from inbetween.planner.trajectory import Sampler, Trajectory

__all__ = ["RecordResult", "ReducedTake", "record", "reduce_take"]


@dataclass(frozen=True)
class ReducedTake:
    """A take made into keys: the clip file, keys kept, the worst error against the
    cleaned take (deg), and what the clean-up removed."""

    path: str
    keys_kept: int
    samples: int
    worst_error_deg: float
    tolerance_deg: float
    spikes: int
    gaps: int


def reduce_take(take_path: str | Path, arm_name: str, tolerance_deg: float,
                clip_path: str | Path | None = None, *, mode: str = "catmull_rom",
                cutoff_hz: float | None = 8.0) -> ReducedTake:
    """Clean up the take in ``take_path`` (CSV ``t,<joints…>``, s, rad) and reduce it to
    keys within ``tolerance_deg``; write the clip to ``clip_path`` (default: the take's
    path with ``.toml``). Raises ``PlannerError`` for a take too short to reduce."""
    take_path = Path(take_path)
    out = Path(clip_path) if clip_path is not None else take_path.with_suffix(".toml")
    raw = Trajectory.load_csv(take_path)
    cleaned = clean_take(raw, cutoff_hz=cutoff_hz)
    reduced = reduce_keys(cleaned.trajectory, arm=arm_name, tolerance_deg=tolerance_deg,
                          mode=mode, name=out.stem)
    save_clip(reduced.clip, out)
    return ReducedTake(str(out), reduced.keys_kept, int(cleaned.trajectory.t.shape[0]),
                       reduced.worst_error_deg, float(tolerance_deg), len(cleaned.spikes),
                       len(cleaned.gaps))


@dataclass(frozen=True)
class RecordResult:
    """A capture session: the scan, then the take or the poses (None when the scan failed),
    and the reduction of the take when asked for."""

    port: str
    scan: ScanResult
    take: TakeSummary | None = None
    poses: PosesResult | None = None
    reduced: ReducedTake | None = None

    @property
    def _part(self) -> TakeSummary | PosesResult | None:
        return self.take if self.take is not None else self.poses

    @property
    def ok(self) -> bool:
        part = self._part
        return self.scan.ok and part is not None and part.ok

    @property
    def exit_code(self) -> int:
        part = self._part
        return 1 if part is None else part.exit_code

    @property
    def message(self) -> str:
        part = self._part
        if part is None:
            return "; ".join(self.scan.problems())
        if self.reduced is None:
            return part.message
        r = self.reduced
        return (f"{part.message}; reduced to {r.keys_kept} keys (worst "
                f"{r.worst_error_deg:.3f} deg of {r.tolerance_deg:g}) -> {r.path}")

    def to_dict(self) -> dict[str, Any]:
        return {"ok": self.ok, "port": self.port, "message": self.message,
                "scan": self.scan.to_dict(),
                "take": self.take.to_dict() if self.take is not None else None,
                "poses": self.poses.to_dict() if self.poses is not None else None,
                "reduced": vars(self.reduced) if self.reduced is not None else None}


def record(
    path: str | Path,
    hardware: HardwareMap,
    arm: Arm,
    *,
    port: str | Any = "virtual",
    driver_config: DriverConfig | None = None,
    config: RecordConfig | None = None,
    poses_path: str | Path | None = None,
    events: Iterable[str] | None = None,
    hand_motion: Sampler | None = None,
    reduce_tol_deg: float | None = None,
    progress: TakeProgress | None = None,
    say: Callable[[str], None] | None = None,
) -> RecordResult:
    """Scan the arm on ``port``, then record a take to ``path`` (CSV ``t,<joints…>``, s,
    rad), or, with ``poses_path``, capture poses from ``events`` (default: the terminal)
    into that clip file (each pose also a row of ``path``). ``reduce_tol_deg`` reduces a
    take to a clip beside it. The arm is left limp.

    Args:
        hardware, arm: ``models.load_hardware_map(...)``, ``models.load_arm(...)``.
        port: ``"virtual"``, a port name, or a pyserial-like object.
        hand_motion: the virtual hand's script (default :func:`drivers.virtual._hand.sway`).
    """
    cfg = driver_config or DriverConfig()
    name = port if isinstance(port, str) else "serial"
    if port == "virtual":
        target = virtual_serial(hardware, arm, baud=cfg.baud)
        attach_hand(target, hardware, arm,
                    ScriptedHand(arm.home, hand_motion if hand_motion is not None else sway(arm)))
    else:
        target = port
    drv = arm_on_bus(hardware, arm, target, cfg)
    with drv:
        found = drv.scan()
        if not found.ok:
            return RecordResult(name, found)
        if poses_path is not None:
            poses = record_poses(drv, events if events is not None else terminal_events(),
                                 clip_arm=arm.name, path=poses_path, take_path=path, say=say)
            return RecordResult(name, found, poses=poses)
        take = record_take(drv, path, config, progress=progress)
    reduced = None
    if reduce_tol_deg is not None and take.samples >= 3:
        reduced = reduce_take(path, arm.name, reduce_tol_deg)
    return RecordResult(name, found, take=take, reduced=reduced)
