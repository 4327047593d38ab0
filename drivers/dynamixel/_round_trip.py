"""The port's round trip, measured, and the read deadline and stream rate it allows.

A read's deadline must cover the bytes on the wire (the request, the replies, anything
written just before that is still on the line), each servo's Return Delay Time, and what
the port adds: the USB adapter's latency timer (1 ms in low-latency mode, 16 ms by default
on FTDI), the OS, a pseudo-terminal's relay. The last part differs by orders of magnitude
between ports, so it is measured: :func:`measure_round_trip` pings every servo (20 times by
default) with a generous deadline, and the allowance is ``margin ×`` the 99th percentile of
what each round trip took beyond its wire time and return delay, never less than
``floor_ms``. :func:`cycle_figures` turns an allowance into the cycle's read deadline and
the highest rate at which a cycle (goals out, feedback in) fits its period.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import dynamixel_sdk
import numpy as np
from dynamixel_sdk.protocol2_packet_handler import Protocol2PacketHandler

from ._sdk_port import SdkPort

__all__ = ["CycleFigures", "RoundTrip", "cycle_figures", "measure_round_trip", "read_wire_ms"]

_PING_BYTES = 10 + 14          # a Ping and its status (model L/H, firmware)
_MEASURE_DEADLINE_MS = 100.0   # a reply later than this counts as lost, not as a sample
_SETTLE_S = 0.02   # after a lost ping: time for replies still in flight to land, s
# A reply slower than this many times the median, plus the slack, is a stray late reply (a
# servo that once answered late), not the port's pace, while fewer than a quarter of the
# replies are that slow: the stream tells such a reply by its Realtime Tick at the cost of one
# reading, and a deadline sized on it would make every cycle wait that long.
_STRAY_FACTOR, _STRAY_SLACK_MS, _STRAY_SHARE = 3.0, 2.0, 0.25


@dataclass(frozen=True)
class RoundTrip:
    """Pings timed from the write to the reply's last byte.

    Attributes:
        pings: pings sent.
        answered: pings answered (the others are not in the figures).
        rtt_p50_ms, rtt_p99_ms, rtt_max_ms: the round trips, ms (the 99th percentile
            without the strays, the maximum with them).
        latency_p99_ms: the 99th percentile of each round trip less its wire time and
            Return Delay Time: what the port adds, ms.
        margin: the factor applied to ``latency_p99_ms``.
        floor_ms: the least allowance, ms.
        allowance_ms: ``max(margin × latency_p99_ms, floor_ms)``: a read's deadline beyond
            its wire time and return delays, ms.
        reads, reads_answered: the cycle's own reads timed (a responder may answer a Sync
            Read of six servos far slower than a ping), and how many were answered.
        read_latency_p99_ms: the 99th percentile of those reads less their wire time and
            return delays, ms (NaN: none timed), strays left out; ``latency_p99_ms`` is the
            larger of the two.
        pings_stray, reads_stray: answered pings and reads left out of the 99th percentiles
            as stray late replies (slower than 3 × the median + 2 ms, while fewer than a
            quarter are).
    """

    pings: int
    answered: int
    rtt_p50_ms: float
    rtt_p99_ms: float
    rtt_max_ms: float
    latency_p99_ms: float
    margin: float
    floor_ms: float
    allowance_ms: float
    reads: int = 0
    reads_answered: int = 0
    read_latency_p99_ms: float = float("nan")
    pings_stray: int = 0
    reads_stray: int = 0


def measure_round_trip(port: SdkPort, ph: Protocol2PacketHandler, ids: Sequence[int], *,
                       pings_per_servo: int = 20, margin: float = 2.0,
                       floor_ms: float = 1.0, cycle_read: Callable[[], bool] | None = None,
                       cycle_read_wire_ms: float = 0.0, cycle_reads: int = 10) -> RoundTrip:
    """Ping each of ``ids`` ``pings_per_servo`` times, round robin, then time
    ``cycle_reads`` of the read the stream will use, and size the allowance from the slower.

    Pings and reads run with a 100 ms deadline (a slow port is measured, not cut off); the
    port's own allowance is left as it was.

    Args:
        port: the open port (its clock times the pings; its ``return_delay_ms`` is
            subtracted).
        ph: the packet handler.
        ids: the servos to ping.
        pings_per_servo: pings to each servo.
        margin: the factor on the 99th percentile.
        floor_ms: the least allowance, ms.
        cycle_read: one read of the stream's feedback, True when every servo answered (None:
            pings only).
        cycle_read_wire_ms: that read's wire time and return delays, ms.
        cycle_reads: how many of it to time.

    Returns:
        The figures; ``answered`` 0 when nothing answered (the allowance is then the floor).
    """
    saved = port.allowance_ms
    port.allowance_ms = _MEASURE_DEADLINE_MS
    rtt: list[float] = []
    sent = 0
    try:
        for _ in range(pings_per_servo):
            for servo_id in ids:
                t0 = port.clock()
                _, res, _ = ph.ping(port, servo_id)
                t1 = port.clock()
                sent += 1
                if res == dynamixel_sdk.COMM_SUCCESS:
                    rtt.append((t1 - t0) * 1e3)
                else:
                    _settle(port)
        read_ms = _time_reads(port, cycle_read, cycle_reads if rtt else 0)
    finally:
        port.allowance_ms = saved
    if not rtt:
        return RoundTrip(sent, 0, np.nan, np.nan, np.nan, np.nan, margin, floor_ms, floor_ms)
    a = np.array(rtt)
    wire_ms = port.tx_time_per_byte * _PING_BYTES + port.return_delay_ms
    pings = _paced(a)
    p50, p99 = float(np.median(a)), float(np.percentile(pings, 99))
    latency = max(0.0, p99 - wire_ms)
    read_latency, reads = np.nan, np.array(read_ms)
    if read_ms:
        reads = _paced(reads)
        read_latency = max(0.0, float(np.percentile(reads, 99)) - cycle_read_wire_ms)
        latency = max(latency, read_latency)
    n_reads = cycle_reads if cycle_read is not None else 0
    return RoundTrip(sent, len(rtt), p50, p99, float(a.max()), latency, margin, floor_ms,
                     max(margin * latency, floor_ms), n_reads, len(read_ms), read_latency,
                     len(a) - len(pings), len(read_ms) - len(reads))


def _paced(ms: np.ndarray) -> np.ndarray:
    """``ms`` without its stray late replies (see ``_STRAY_FACTOR``)."""
    paced = ms[ms <= _STRAY_FACTOR * np.median(ms) + _STRAY_SLACK_MS]
    return paced if len(ms) - len(paced) < _STRAY_SHARE * len(ms) else ms


def _settle(port: SdkPort) -> None:
    # A reply that came after its request gave up takes the next request's place: let the
    # late ones land and drop them, so one late reply costs one sample, not every one after.
    time.sleep(_SETTLE_S)
    port.clearPort()


def _time_reads(port: SdkPort, read: Callable[[], bool] | None, n: int) -> list[float]:
    """``n`` calls of ``read`` timed on the port's clock, ms (the answered ones)."""
    out: list[float] = []
    if read is None:
        return out
    for _ in range(n):
        t0 = port.clock()
        ok = read()
        t1 = port.clock()
        if ok:
            out.append((t1 - t0) * 1e3)
        else:
            _settle(port)
    return out


def _read_wire_bytes(n_servos: int, read_bytes: int, fast: bool) -> int:
    """The bytes of a (Fast) Sync Read's request and its replies."""
    request = 14 + n_servos
    return request + (8 + n_servos * (read_bytes + 4) if fast else n_servos * (11 + read_bytes))


def read_wire_ms(n_servos: int, read_bytes: int, *, fast: bool, tx_ms_per_byte: float,
                 return_delay_ms: float) -> float:
    """A cycle's read alone on the wire (request and replies) with the Return Delay Times, ms
    (arguments as :func:`cycle_figures`)."""
    return (tx_ms_per_byte * _read_wire_bytes(n_servos, read_bytes, fast)
            + n_servos * return_delay_ms)


@dataclass(frozen=True)
class CycleFigures:
    """What one cycle (a Sync Write of goals, then a Sync Read of feedback) takes.

    Attributes:
        wire_ms: the cycle's bytes on the wire, ms.
        deadline_ms: the read's deadline after its request is written, ms.
        max_rate_hz: the highest rate at which a cycle fits its period (wire, return
            delays and the port's p99 latency), Hz.
    """

    wire_ms: float
    deadline_ms: float
    max_rate_hz: float


def cycle_figures(n_servos: int, goal_bytes: int, read_bytes: int, *, fast: bool,
                  tx_ms_per_byte: float, return_delay_ms: float, allowance_ms: float,
                  latency_ms: float) -> CycleFigures:
    """The cycle's wire time, read deadline and highest rate.

    Args:
        n_servos: servos in the cycle.
        goal_bytes: bytes of each goal (4 for Goal Position).
        read_bytes: bytes read from each servo (4 for Present Position, 10 with velocity
            and current).
        fast: Fast Sync Read (one combined reply) instead of Sync Read.
        tx_ms_per_byte: the wire time of a byte, ms (10 bits at the baud).
        return_delay_ms: each servo's Return Delay Time, ms.
        allowance_ms: the read allowance beyond the wire, ms.
        latency_ms: what the port adds to a round trip (its p99), ms.

    Returns:
        The figures.
    """
    sync_write = 14 + n_servos * (1 + goal_bytes)
    wire = tx_ms_per_byte * (sync_write + _read_wire_bytes(n_servos, read_bytes, fast))
    delays = n_servos * return_delay_ms
    deadline = wire + delays + allowance_ms
    return CycleFigures(wire, deadline, 1e3 / (wire + delays + latency_ms))
