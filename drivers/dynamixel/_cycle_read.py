"""How the cycle reads its feedback: the strategies, their bytes on the wire, the choice.

Each cycle reads from every servo its Present Position (and Present Velocity and Present
Current or Load) and its Realtime Tick (:mod:`drivers.dynamixel._ticks`). Four ways:

* ``sync``: a Sync Read (0x82) of the items where they are, 120–135 with what lies
  between (16 bytes a servo); one status frame per servo, ``11 + L`` bytes each;
* ``fast_sync``: the same bytes by Fast Sync Read (0x8A): one combined frame of
  ``8 + N·(L + 4)`` bytes;
* ``indirect``: the items mapped byte by byte, in order, to Indirect Data 1… through
  Indirect Address 1… (the e-Manual's Indirect Address 1–20 at 168 → Indirect Data 1–20 at
  224; writable only while torque is off, which prepare ensures), then a Sync Read of just
  those bytes (12 a servo: tick 2, current 2, velocity 4, position 4);
* ``fast_indirect``: the indirect bytes by Fast Sync Read.

:func:`plan_read` picks the one with the fewest bytes on the wire that every servo's
firmware supports: Fast Sync Read needs firmware 45 or later on X430/X540 servos (46 on
XL330/XC330, whose firmware added it later); indirect addressing needs Indirect Address 1
and Indirect Data 1 at the same addresses on every servo, with room for the block.
:func:`wire_limit_hz` is the highest cycle rate the wire allows for a strategy (a Sync Write
of the goals, the read's request and its replies at 10 bits a byte, plus the servos' Return
Delay Times).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from inbetween.drivers.errors import DriverError

from ._control_table import ControlTable, Item
from ._round_trip import cycle_figures
from ._sync_read import ReadBlock

__all__ = ["STRATEGIES", "ReadPlan", "fast_sync_min_firmware", "feedback_items",
           "indirect_block", "plan_read", "wire_limit_hz"]

STRATEGIES = ("sync", "fast_sync", "indirect", "fast_indirect")
#: What ``"auto"`` chooses from: the strategies whose servos each send their own reply.
AUTO_STRATEGIES = ("sync", "indirect")
_INDIRECT_ENTRIES = 20   # Indirect Address 1–20 → Indirect Data 1–20 (one contiguous block)


def fast_sync_min_firmware(model_name: str) -> int:
    """The first firmware version of ``model_name`` (``"xm430_w350"``) that answers Fast
    Sync Read: 46 on XL330/XC330, 45 on the other X-series servos."""
    return 46 if model_name.startswith(("xl330", "xc330")) else 45


def feedback_items(table: ControlTable, velocity: bool) -> dict[str, Item]:
    """The items one servo's feedback reads: ``position``, and with ``velocity`` also
    ``velocity`` and ``effort`` (Present Current, or Present Load on XL430/XC430), and
    ``tick`` (Realtime Tick) where the model has it."""
    items = {"position": table.item("Present Position")}
    if velocity:
        items["velocity"] = table.item("Present Velocity")
        items["effort"] = table.item("Present Current" if table.has("Present Current")
                                     else "Present Load")
    if table.has("Realtime Tick"):
        items["tick"] = table.item("Realtime Tick")
    return items


def indirect_block(table: ControlTable, items: dict[str, Item]) -> tuple[ReadBlock, bytes] | None:
    """The items mapped to Indirect Data 1… in address order: the block to read and the
    bytes to write at Indirect Address 1 (2 per mapped byte, little-endian addresses);
    None where the model has no indirect block or the items do not fit it."""
    if not (table.has("Indirect Address 1") and table.has("Indirect Data 1")):
        return None
    ordered = sorted(items.items(), key=lambda kv: kv[1].address)
    n_bytes = sum(it.size for _, it in ordered)
    if n_bytes > _INDIRECT_ENTRIES:
        return None
    slices, addresses, at = {}, [], 0
    for key, it in ordered:
        slices[key] = (at, at + it.size)
        addresses += range(it.address, it.address + it.size)
        at += it.size
    data = b"".join(a.to_bytes(2, "little") for a in addresses)
    return ReadBlock(table.item("Indirect Data 1").address, n_bytes, slices, dict(items)), data


@dataclass(frozen=True)
class ReadPlan:
    """The cycle's read as chosen at prepare.

    Attributes:
        strategy: one of :data:`STRATEGIES`.
        block: what each servo is asked for.
        fast: by Fast Sync Read.
        indirect_map: bytes to write at Indirect Address 1 of every servo (empty: none).
        indirect_address: the address of Indirect Address 1 (0: none).
        why: one line on the choice (what was left out and why).
    """

    strategy: str
    block: ReadBlock
    fast: bool
    indirect_map: bytes
    indirect_address: int
    why: str


def _shared(blocks: Sequence[ReadBlock]) -> bool:
    first = blocks[0]
    return all((b.start, b.length, b.slices) == (first.start, first.length, first.slices)
               for b in blocks)


def plan_read(tables: Sequence[ControlTable], firmware: Sequence[int], ids: Sequence[int], *,
              velocity: bool, strategy: str = "auto", return_delay_ms: float = 0.0,
              tx_ms_per_byte: float = 0.01, goal_bytes: int = 4) -> ReadPlan:
    """The read of every servo's feedback: ``strategy`` if given, else the fastest on the
    wire of :data:`AUTO_STRATEGIES` that every servo supports.

    Args:
        tables: each servo's control table, in the arm's order.
        firmware: each servo's Firmware Version.
        ids: their IDs (for messages).
        velocity: read velocity and current/load beside the position.
        strategy: ``"auto"`` or one of :data:`STRATEGIES` (a DriverError names the servo
            that cannot do it).
        return_delay_ms: each servo's Return Delay Time, ms (ranks the strategies).
        tx_ms_per_byte: a byte's time on the wire, ms.
        goal_bytes: bytes of each goal in the cycle's Sync Write.

    Returns:
        The plan.
    """
    per_servo = [feedback_items(t, velocity) for t in tables]
    direct = [ReadBlock.of_items(items) for items in per_servo]
    indirect = [indirect_block(t, items) for t, items in zip(tables, per_servo, strict=True)]
    # The blocks without the Nones: the same list as ``indirect`` whenever an indirect
    # strategy is possible, the only case in which it is read.
    mapped = [b for b in indirect if b is not None]
    can: dict[str, str] = {}     # strategy: why not ("" = can)
    if not _shared(direct):
        can["sync"] = "the feedback items sit at different addresses on different servos"
    else:
        can["sync"] = ""
    old = [(i, t.model_name, f) for i, t, f in zip(ids, tables, firmware, strict=True)
           if f < fast_sync_min_firmware(t.model_name)]
    no_fast = (f"servo ID {old[0][0]} ({old[0][1]}) has firmware {old[0][2]}; Fast Sync Read "
               f"needs {fast_sync_min_firmware(old[0][1])} or later") if old else ""
    can["fast_sync"] = can["sync"] or no_fast
    if any(b is None for b in indirect):
        k = [b is None for b in indirect].index(True)
        can["indirect"] = f"servo ID {ids[k]} ({tables[k].model_name}) has no room for an " \
                          f"indirect block of the feedback"
    elif not _shared([b[0] for b in mapped]) or len({b[1] for b in mapped}) != 1 or len(
            {t.item("Indirect Address 1").address for t in tables}) != 1:
        can["indirect"] = "the indirect blocks sit at different addresses on different servos"
    else:
        can["indirect"] = ""
    can["fast_indirect"] = can["indirect"] or no_fast
    n = len(tables)

    def block_of(s: str) -> ReadBlock:
        return mapped[0][0] if s.endswith("indirect") else direct[0]

    def rate(s: str) -> float:
        return wire_limit_hz(s, n, block_of(s).length, tx_ms_per_byte=tx_ms_per_byte,
                             return_delay_ms=return_delay_ms, goal_bytes=goal_bytes)

    if strategy != "auto":
        if strategy not in STRATEGIES:
            raise DriverError(f"read strategy {strategy!r} is not 'auto' or one of {STRATEGIES}")
        if can[strategy]:
            raise DriverError(f"cannot read feedback by {strategy}: {can[strategy]}")
        chosen, why = strategy, "as configured"
    else:
        # Fast Sync Read only when asked for: its one combined reply loses every servo's
        # reading when any part of it is late or short (over a pty, 20 % of the cycles timed
        # out where the per-servo replies of Sync Read all came), for at most 20 % more rate.
        able = [s for s in AUTO_STRATEGIES if not can[s]]
        if not able:
            raise DriverError(f"servos {list(ids)}: no way to read the feedback of all in one "
                              f"packet: {can['sync']}")
        chosen = max(able, key=rate)
        left = [f"{s} ({can[s]})" for s in AUTO_STRATEGIES if can[s]]
        why = ("the fastest on the wire with a reply per servo"
               + (f"; not {'; '.join(left)}" if left else ""))
    indirect_map = mapped[0][1] if chosen.endswith("indirect") else b""
    address = tables[0].item("Indirect Address 1").address if indirect_map else 0
    return ReadPlan(chosen, block_of(chosen), chosen.startswith("fast"), indirect_map, address,
                    f"{why}: {block_of(chosen).length} bytes a servo, wire limit "
                    f"{rate(chosen):.0f} Hz")


def wire_limit_hz(strategy: str, n_servos: int, read_bytes: int, *, tx_ms_per_byte: float = 0.01,
                  return_delay_ms: float = 0.0, goal_bytes: int = 4) -> float:
    """The highest rate of cycles (a Sync Write of ``goal_bytes`` goals, then the read of
    ``read_bytes`` from each of ``n_servos`` servos by ``strategy``) that the wire carries:
    every byte at ``tx_ms_per_byte`` (10 bits at the baud; 0.01 ms at 1 Mbps) and each
    servo's Return Delay Time ``return_delay_ms``, Hz."""
    fig = cycle_figures(n_servos, goal_bytes, read_bytes, fast=strategy.startswith("fast"),
                        tx_ms_per_byte=tx_ms_per_byte, return_delay_ms=return_delay_ms,
                        allowance_ms=0.0, latency_ms=0.0)
    return fig.max_rate_hz
