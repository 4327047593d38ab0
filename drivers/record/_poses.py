"""Teach by poses: the user moves the limp arm and presses Enter to capture a key.

:func:`record_poses` makes the arm limp (:func:`drivers.record.go_limp`), reads a pose
through :class:`drivers.record.PositionReader` at every capture event (``q`` finishes), and
makes each pose one key per joint at the time it was captured (the first at 0 s); the
result is an ordinary clip (:func:`planner.save_clip`). A pose outside the joint limits is
refused and said, never clamped. The events come from any iterator (:func:`terminal_events`
reads a terminal), so tests drive it without one.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from inbetween.drivers.bus import BusArm
from inbetween.drivers.errors import DriverError
from inbetween.drivers.stream import RowLog
from inbetween.planner.clipfile import save_clip
from inbetween.planner.keyframes import DEFAULT_MODE, Clip, Key, Track

from ._take import PositionReader, RecordConfig, go_limp, take_row

__all__ = ["PosesResult", "record_poses", "terminal_events"]

_CAPTURE = ("", "c", "capture")
_FINISH = ("q", "quit", "done")


@dataclass(frozen=True, eq=False)
class PosesResult:
    """Poses captured as keys.

    Attributes:
        clip: one track per joint, one key per pose (None when no pose was captured).
        times_s: the poses' times in the clip, s (the first at 0).
        poses_rad: the poses, rad, ``(n_poses, n_joints)``.
        rejected: one line per pose refused (a joint outside its limits).
        stop_reason: ``finished`` (``q`` or the end of the events), ``interrupted`` or
            ``fault``; ``fault`` says what.
        fault: one line on what stopped the capture, when ``stop_reason`` is ``fault``.
        path: the clip file written, if any.
    """

    clip: Clip | None
    times_s: tuple[float, ...]
    poses_rad: np.ndarray
    rejected: tuple[str, ...]
    stop_reason: str
    fault: str | None = None
    path: str | None = None

    @property
    def ok(self) -> bool:
        return self.stop_reason == "finished" and self.clip is not None

    @property
    def exit_code(self) -> int:
        return 0 if self.ok else 130 if self.stop_reason == "interrupted" else 1

    @property
    def message(self) -> str:
        n = len(self.times_s)
        where = f" -> {self.path}" if self.path else ""
        head = (f"captured {n} pose(s) over {self.times_s[-1]:.2f} s{where}" if n
                else "no pose captured")
        if self.fault:
            return f"{head}; stopped: {self.fault}"
        return head + ("; interrupted" if self.stop_reason == "interrupted" else "")

    def to_dict(self) -> dict[str, Any]:
        return {"ok": self.ok, "message": self.message, "stop_reason": self.stop_reason,
                "poses": len(self.times_s), "times_s": list(self.times_s),
                "poses_deg": np.degrees(self.poses_rad).round(3).tolist(),
                "rejected": list(self.rejected), "fault": self.fault, "path": self.path}


def record_poses(
    arm: BusArm,
    events: Iterable[str],
    *,
    clip_arm: str,
    path: str | Path | None = None,
    take_path: str | Path | None = None,
    fps: float = 100.0,
    mode: str = DEFAULT_MODE,
    retries: int = 3,
    say: Callable[[str], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> PosesResult:
    """Make ``arm`` limp; capture a pose at every capture event until a finish event.

    Args:
        arm: an open arm (left limp).
        events: strings: ``""``/``"c"``/``"capture"`` capture the pose now, ``"q"``/``"quit"``
            finish; the end of the iterator finishes too. The iterator may block (a
            terminal) and may move the arm between events (a test's hand).
        clip_arm: the arm name the clip names (``"desk6"``).
        path: write the clip here (``save_clip``) when given.
        take_path: also write every pose as a row ``t,<joints…>`` (s, rad) as it is captured.
        fps, mode: the clip's frame rate and the tracks' interpolation mode.
        retries: re-reads of one capture before its servo is judged gone.
        say: gets one line per captured or refused pose (for the terminal).
        clock: the time source of the poses' times, s.
    Returns:
        the poses (``poses_rad`` ``(n_poses, n_joints)`` rad at ``times_s`` s), the clip made
        of them, the refusals and how the capture ended.

    A pose with a joint outside ``arm.lower``/``arm.upper`` is refused (and said), never
    clamped. Never raises for a bus fault or Ctrl-C: the result says, with the poses so far.
    """
    rejected: list[str] = []
    attempts = 0
    reader = PositionReader(arm, RecordConfig(retries=retries), clock)
    log = RowLog(take_path, ["t", *arm.joint_names], 1) if take_path is not None else None
    times: list[float] = []
    poses: list[np.ndarray] = []
    stop_reason, fault = "finished", None
    t_first: float | None = None
    tell = say or (lambda line: None)
    try:
        go_limp(arm)
        for event in events:
            word = event.strip().lower()
            if word in _FINISH:
                break
            if word not in _CAPTURE:
                tell(f"unknown command {event.strip()!r}: Enter captures the pose, q finishes")
                continue
            attempts += 1
            got = reader.read()
            if got is None and reader.fault is not None:
                stop_reason, fault = "fault", reader.fault
                break
            if got is None:
                tell(f"capture {attempts}: the read failed ({reader.notes[-1]}); capture again")
                continue
            t_read, q = got
            outside = np.flatnonzero((q < arm.lower) | (q > arm.upper))
            if outside.size:
                j = int(outside[0])
                line = (f"capture {attempts}: joint {arm.joint_names[j]} at "
                        f"{math.degrees(q[j]):.2f} deg is outside its limits "
                        f"[{math.degrees(arm.lower[j]):.2f}, {math.degrees(arm.upper[j]):.2f}] "
                        "deg; not captured (move it back and capture again)")
                rejected.append(line)
                tell(line)
                continue
            t_first = t_read if t_first is None else t_first
            t = round(t_read - t_first, 3)
            if times and t <= times[-1]:
                t = times[-1] + 0.001  # two captures within a millisecond: keep them apart
            times.append(t)
            poses.append(q)
            if log is not None:
                log.write_row(take_row(t, q))
            tell(f"pose {len(poses)} at {t:.2f} s: "
                 + ", ".join(f"{n} {math.degrees(v):.1f}" for n, v in zip(arm.joint_names, q,
                                                                        strict=True)))
    except KeyboardInterrupt:
        stop_reason = "interrupted"
    except DriverError as e:
        stop_reason, fault = "fault", str(e)
    finally:
        if log is not None:
            log.close()
    q_all = np.array(poses).reshape(len(poses), len(arm.joint_names))
    clip = None
    if poses:
        name = Path(path).stem if path is not None else "poses"
        tracks = tuple(
            Track(joint=j, keys=tuple(Key(t, float(q_all[i, c])) for i, t in enumerate(times)),
                  mode=mode)
            for c, j in enumerate(arm.joint_names))
        clip = Clip(arm=clip_arm, fps=fps, tracks=tracks, source=str(path or "<poses>"),
                    name=name)
        if path is not None:
            save_clip(clip, path)
    return PosesResult(clip, tuple(times), q_all, tuple(rejected), stop_reason, fault,
                       str(path) if path is not None and clip is not None else None)


def terminal_events(file_in: TextIO | None = None,
                    file_out: TextIO | None = None) -> Iterator[str]:
    """Events from a terminal: one line per Enter (prompted on ``file_out``, default standard
    error) from ``file_in`` (default standard input); ends at EOF.

    Args:
        file_in: where the lines come from (default ``sys.stdin``).
        file_out: where the prompt goes (default ``sys.stderr``).
    Yields:
        each line read, without its newline (``""`` for a bare Enter).
    """
    lines_in: TextIO = file_in if file_in is not None else sys.stdin
    prompt_out: TextIO = file_out if file_out is not None else sys.stderr
    while True:
        prompt_out.write("move the arm; Enter captures the pose, q + Enter finishes > ")
        prompt_out.flush()
        line = lines_in.readline()
        if not line:
            return
        yield line.rstrip("\n")
