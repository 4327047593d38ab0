"""The stream's cycle log: one CSV row per cycle, written as it happens.

Columns: ``cycle, phase, t_planned_s, t_send_s, t_clip_s`` (seconds since the stream's
first deadline; ``t_clip_s`` is the trajectory time sampled, empty during the soft start),
then ``cmd_<joint>`` (rad, the goals sent after clamping), ``meas_<joint>`` (rad, empty
in cycles without feedback), and ``clamped`` (the joints clamped in that cycle, ``;``
separated). Rows are flushed every ``flush_every`` cycles and the file is fsync'd on
close, so a process that dies loses at most the rows since the last flush.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["CycleLog", "RowLog", "read_log"]


class RowLog:
    """Append-only CSV: the header is on disk at once, whole rows are flushed every
    ``flush_every`` rows (a 64 KiB buffer holds them between flushes, so a flush writes
    whole lines only), and :meth:`close` fsyncs. A process that dies loses at most the
    rows since the last flush; the file never holds a row torn by a flush.
    Also the writer of recorded takes (:mod:`drivers.record`).

    Args:
        path: the CSV to write (replaced if it exists).
        header: the column names, written at once.
        flush_every: flush every this many rows (1: every row).
    """

    def __init__(self, path: str | Path, header: Sequence[str], flush_every: int = 1) -> None:
        self.path = Path(path)
        self.flush_every = flush_every
        self.rows = 0
        self._f = open(self.path, "w", buffering=1 << 16, newline="")
        self._f.write(",".join(header) + "\n")
        self._f.flush()

    def write_row(self, line: str) -> None:
        """One row, without its newline."""
        self._f.write(line + "\n")
        self.rows += 1
        if self.rows % self.flush_every == 0:
            self._f.flush()

    def close(self) -> None:
        """Flush, fsync and close (idempotent)."""
        if self._f.closed:
            return
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()


class CycleLog(RowLog):
    """Append-only CSV writer of stream cycles (see the module docstring for the columns).

    Args:
        path: the CSV to write (replaced if it exists).
        joint_names: the joints, in the order of the ``cmd_``/``meas_`` columns.
        flush_every: flush every this many cycles (1: every cycle).
    """

    def __init__(self, path: str | Path, joint_names: Sequence[str], flush_every: int = 1) -> None:
        self.joint_names = tuple(joint_names)
        head = ["cycle", "phase", "t_planned_s", "t_send_s", "t_clip_s"]
        head += [f"cmd_{j}" for j in self.joint_names] + [f"meas_{j}" for j in self.joint_names]
        super().__init__(path, head + ["clamped"], flush_every)
        self._blank = "," * (len(self.joint_names) - 1)

    def write(self, cycle: int, phase: str, t_planned_s: float, t_send_s: float,
              t_clip_s: float, cmd_rad: np.ndarray, meas_rad: np.ndarray | None,
              clamped: np.ndarray | None) -> None:
        """One row; ``cmd_rad``/``meas_rad`` are ``(n_joints,)`` radians (``meas`` may be None)."""
        cmd = ",".join(f"{x:.9g}" for x in cmd_rad.tolist())
        meas = (",".join(f"{x:.9g}" for x in meas_rad.tolist()) if meas_rad is not None
                else self._blank)
        clip = "" if math.isnan(t_clip_s) else f"{t_clip_s:.6f}"
        which = (";".join(j for j, c in zip(self.joint_names, clamped.tolist(), strict=True) if c)
                 if clamped is not None and clamped.any() else "")
        self.write_row(f"{cycle},{phase},{t_planned_s:.6f},{t_send_s:.6f},{clip},{cmd},{meas},{which}")


def read_log(path: str | Path) -> dict[str, np.ndarray | list[str]]:
    """Read a cycle log back: numeric columns as float arrays (NaN where empty), ``phase``
    and ``clamped`` as lists of strings. A torn last line (a crash mid-write) is dropped.

    Args:
        path: a CSV written by :class:`CycleLog`.
    Returns:
        ``{column: values}``, one value per row: ``(n_rows,)`` float arrays (times s, angles
        rad), lists of strings for ``phase`` and ``clamped``.
    """
    lines = Path(path).read_text().splitlines()
    head = lines[0].split(",")
    rows = [r.split(",") for r in lines[1:]]
    if rows and len(rows[-1]) != len(head):
        rows = rows[:-1]
    out: dict[str, np.ndarray | list[str]] = {}
    for c, name in enumerate(head):
        col = [r[c] for r in rows]
        if name in ("phase", "clamped"):
            out[name] = col
        else:
            out[name] = np.array([float(v) if v else math.nan for v in col])
    return out
