"""The cycle's read: one Sync Read (or Fast Sync Read) that keeps every servo's error byte.

The SDK's ``GroupSyncRead`` drops each status packet's ERR byte, so the Alert bit (a
hardware fault) is invisible through it, and it gives up at the first silent servo without
saying which. :class:`SyncReader` sends the same instruction through the SDK's
``PacketHandler.syncReadTx`` and collects the replies with ``readRx`` (or
``fastSyncReadRx``) itself: the wire traffic and the cost are the same, the result says
which servo was silent or raised its Alert.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import dynamixel_sdk
import numpy as np

from ._control_table import Item

__all__ = ["Feedback", "SyncReader", "describe_hardware_error", "result_text"]

_HW_ERROR_BITS = {0: "input voltage", 2: "overheating", 3: "motor encoder",
                  4: "electrical shock", 5: "overload"}


def describe_hardware_error(bits: int) -> str:
    """Hardware Error Status bits in words: ``0x24`` → ``"overheating, overload"``.

    Args:
        bits: the Hardware Error Status item (bit 0 input voltage, 2 overheating,
            3 motor encoder, 4 electrical shock, 5 overload).

    Returns:
        The set bits' names, comma-separated; ``"none"`` for 0.
    """
    words = [w for b, w in _HW_ERROR_BITS.items() if bits & (1 << b)]
    return ", ".join(words) or (f"unknown bits 0x{bits:02X}" if bits else "none")


def result_text(ph: dynamixel_sdk.PacketHandler, result: int, error: int) -> str:
    """The SDK's words for a communication result and a status ERR byte."""
    if result != dynamixel_sdk.COMM_SUCCESS:
        return ph.getTxRxResult(result)
    if error & 0x80:
        return "hardware alert (read Hardware Error Status)"
    return ph.getRxPacketError(error) if error else "ok"


@dataclass(frozen=True, eq=False)
class Feedback:
    """One read of the arm. Arrays are ``(n_servos,)`` in the arm's joint order.

    Attributes:
        ok: every servo answered, none with its Alert bit or an error number.
        position_rad: joint angles, rad (NaN for servos that did not answer).
        velocity_rad_s: joint velocities, rad/s (NaN when not read).
        effort_raw: Present Current (XM: 2.69 mA units) or Present Load (XL: 0.1 %), raw.
        error: each servo's status ERR byte (bit 7 = Alert), ``-1`` where none came.
        failed_id: the first servo that did not answer (None if all did, or if a Fast Sync
            Read's combined reply was lost and nobody can be named).
        result: the SDK's communication result (``COMM_SUCCESS`` = 0 …).
        time_s: ``time.monotonic()`` when the read completed.
        ids: the servo IDs, in the order of the arrays.
    """

    ok: bool
    position_rad: np.ndarray
    velocity_rad_s: np.ndarray
    effort_raw: np.ndarray
    error: np.ndarray
    failed_id: int | None
    result: int
    time_s: float
    ids: tuple[int, ...]

    @property
    def alert_ids(self) -> tuple[int, ...]:
        """Servos whose status carried the Alert bit (a hardware error)."""
        pairs = zip(self.ids, self.error.tolist(), strict=True)
        return tuple(i for i, e in pairs if e >= 0 and e & 0x80)

    def message(self, joint_names: Sequence[str] | None = None) -> str:
        """One line: which servo and what went wrong (``"ok"`` when nothing did)."""
        def name(i: int) -> str:
            j = self.ids.index(i)
            return f"servo ID {i}" + (f" (joint {joint_names[j]})" if joint_names else "")

        if self.failed_id is not None:
            what = {dynamixel_sdk.COMM_RX_TIMEOUT: "did not answer",
                    dynamixel_sdk.COMM_RX_CORRUPT: "sent a corrupt reply"}.get(
                        self.result, f"read failed ({self.result})")
            return f"{name(self.failed_id)} {what}"
        if self.result != dynamixel_sdk.COMM_SUCCESS:
            return f"sync read of servos {list(self.ids)} failed (result {self.result})"
        if self.alert_ids:
            return ", ".join(f"{name(i)} reports a hardware error" for i in self.alert_ids)
        bad = [(i, e) for i, e in zip(self.ids, self.error.tolist(), strict=True) if e > 0]
        if bad:
            return ", ".join(f"{name(i)} status error {e & 0x7F}" for i, e in bad)
        return "ok"


class SyncReader:
    """Reads ``items`` (contiguous control-table items shared by all servos) of ``ids``.

    ``zero_ticks`` and ``scale`` (ticks per rad, signed) convert positions; ``vel_unit``
    (rad/s per raw unit at the servo) and ``gear_ratio`` (signed by direction) velocities.
    """

    def __init__(self, port: dynamixel_sdk.PortHandler, ph: dynamixel_sdk.PacketHandler,
                 ids: Sequence[int], items: dict[str, Item], *, fast: bool,
                 zero_ticks: np.ndarray, scale: np.ndarray, vel_unit: np.ndarray,
                 gear_ratio: np.ndarray) -> None:
        self.port, self.ph, self.ids, self.fast = port, ph, list(ids), fast
        self.start = min(it.address for it in items.values())
        self.length = max(it.address + it.size for it in items.values()) - self.start
        self._slices = {key: (it.address - self.start, it.address - self.start + it.size)
                        for key, it in items.items()}
        self._zero, self._scale = zero_ticks, scale
        self._vel = vel_unit / gear_ratio
        self._tx = dynamixel_sdk.COMM_SUCCESS

    def _decode(self, chunks: list[Any], name: str) -> np.ndarray:
        a, b = self._slices[name]
        return np.array([int.from_bytes(bytes(c[a:b]), "little", signed=True) if c is not None
                         else 0 for c in chunks], dtype=float)

    def read(self) -> Feedback:
        """Send the read and collect every reply; never raises for a servo's failure."""
        ph, port, n = self.ph, self.port, len(self.ids)
        chunks: list[Any] = [None] * n
        errors = np.full(n, -1, dtype=np.int64)
        failed: int | None = None
        result = ph.syncReadTx(port, self.start, self.length, self.ids, n, self.fast)
        if result == dynamixel_sdk.COMM_SUCCESS and self.fast:
            raw, result, _ = ph.fastSyncReadRx(
                port, dynamixel_sdk.BROADCAST_ID, (self.length + 4) * n)
            if result == dynamixel_sdk.COMM_SUCCESS:
                o, where = 0, {i: k for k, i in enumerate(self.ids)}
                for _ in range(n):
                    k = where.get(raw[o + 1]) if o + 1 < len(raw) else None
                    if k is None:
                        result = dynamixel_sdk.COMM_RX_CORRUPT
                        break
                    errors[k] = raw[o]
                    chunks[k] = raw[o + 2:o + 2 + self.length]
                    o += self.length + 4
        elif result == dynamixel_sdk.COMM_SUCCESS:
            for k, servo_id in enumerate(self.ids):
                data, result, err = ph.readRx(port, servo_id, self.length)
                if result != dynamixel_sdk.COMM_SUCCESS:
                    failed = servo_id
                    break
                chunks[k], errors[k] = data, err
        got = np.array([c is not None for c in chunks])
        pos = (self._decode(chunks, "position") - self._zero) / self._scale
        pos[~got] = np.nan
        if "velocity" in self._slices:
            vel = self._decode(chunks, "velocity") * self._vel
            vel[~got] = np.nan
            effort = self._decode(chunks, "effort")
        else:
            vel = np.full(n, np.nan)
            effort = np.full(n, np.nan)
        ok = result == dynamixel_sdk.COMM_SUCCESS and bool(got.all()) and not np.any(errors > 0)
        return Feedback(ok, pos, vel, effort, errors, failed, result, time.monotonic(),
                        tuple(self.ids))
