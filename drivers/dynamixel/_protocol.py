"""Dynamixel Protocol 2.0 framing: CRC-16, byte stuffing, packet building and parsing.

This is the emulator's side of the wire (the host side uses ``dynamixel_sdk``'s own
``PacketHandler``). A packet is ``FF FF FD 00 | ID | LEN_L LEN_H | INST | params | CRC_L CRC_H``
with ``LEN`` = stuffed params + 3; a status packet has ``INST`` = 0x55 and an error byte
before its params. Wherever ``FF FF FD`` occurs from ``INST`` to the last param an extra
``FD`` is inserted (stuffing), so a stuffed body never contains the header
``FF FF FD 00``; LEN and CRC cover the stuffed bytes.

:class:`PacketParser` takes a byte stream in chunks of any size and yields
:class:`Packet` and :class:`CrcError` events. It resynchronises on the next header after
garbage, a truncated packet (a new header where the pending one's body should be) or a
bad CRC (it rescans from the byte after the failed header).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import IntEnum

__all__ = [
    "ALERT_BIT",
    "BROADCAST_ID",
    "HEADER",
    "MAX_PACKET_LEN",
    "CrcError",
    "ErrorNum",
    "Inst",
    "Packet",
    "PacketParser",
    "crc16",
    "fast_status_packet",
    "instruction_packet",
    "status_packet",
    "stuff",
    "unstuff",
]

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
ALERT_BIT = 0x80
#: Largest LEN field accepted; a longer claim is taken for garbage (the SDK's own
#: transmit buffer is 4 KiB, an X-series receive buffer much smaller).
MAX_PACKET_LEN = 4096


class Inst(IntEnum):
    """Instruction codes of Protocol 2.0."""

    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    CLEAR = 0x10
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    FAST_SYNC_READ = 0x8A
    BULK_READ = 0x92
    BULK_WRITE = 0x93
    FAST_BULK_READ = 0x9A


class ErrorNum(IntEnum):
    """The number in bits 6..0 of a status packet's error byte."""

    NONE = 0
    RESULT_FAIL = 1
    INSTRUCTION = 2
    CRC = 3
    DATA_RANGE = 4
    DATA_LENGTH = 5
    DATA_LIMIT = 6
    ACCESS = 7


def _make_table() -> tuple[int, ...]:
    table = []
    for i in range(256):
        crc = i << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _make_table()


def crc16(data: bytes | bytearray | memoryview, crc: int = 0) -> int:
    """CRC-16 of Protocol 2.0 (poly 0x8005, init 0, not reflected).

    ``crc16(b"123456789") == 0xFEE8``.

    Args:
        data: the bytes to cover.
        crc: a running CRC to continue (the combined Fast Sync Read reply needs that);
            0 starts afresh.

    Returns:
        The CRC, 0..0xFFFF (sent low byte first).
    """
    table = _CRC_TABLE
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ table[((crc >> 8) ^ b) & 0xFF]
    return crc


def stuff(body: bytes) -> bytes:
    """Insert ``FD`` after every ``FF FF FD`` in ``body`` (INST + params)."""
    return body.replace(b"\xff\xff\xfd", b"\xff\xff\xfd\xfd")


def unstuff(body: bytes) -> bytes:
    """Inverse of :func:`stuff`: ``FF FF FD FD`` → ``FF FF FD``."""
    return body.replace(b"\xff\xff\xfd\xfd", b"\xff\xff\xfd")


def _frame(dxl_id: int, body: bytes) -> bytes:
    body = stuff(body)
    head = HEADER + bytes((dxl_id & 0xFF, (len(body) + 2) & 0xFF, (len(body) + 2) >> 8))
    pkt = head + body
    crc = crc16(pkt)
    return pkt + bytes((crc & 0xFF, crc >> 8))


def instruction_packet(dxl_id: int, instruction: int, params: bytes = b"") -> bytes:
    """A complete, stuffed instruction packet (what a host sends).

    Args:
        dxl_id: the servo ID addressed (0xFE: broadcast).
        instruction: the instruction code (:class:`Inst`).
        params: the parameters, unstuffed.

    Returns:
        The packet's bytes, header to CRC.
    """
    return _frame(dxl_id, bytes((instruction,)) + bytes(params))


def status_packet(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A complete, stuffed status packet (what a servo answers).

    Args:
        dxl_id: the answering servo's ID.
        error: the ERR byte (bit 7 the Alert, bits 6..0 an :class:`ErrorNum`).
        params: the data returned, unstuffed.

    Returns:
        The packet's bytes, header to CRC.
    """
    return _frame(dxl_id, bytes((Inst.STATUS, error)) + bytes(params))


def fast_status_packet(segments: Iterable[tuple[int, int, bytes]]) -> bytes:
    """The one combined reply to Fast Sync/Bulk Read: ID 0xFE, then per servo
    ``ERR ID data CRC_L CRC_H`` where each CRC runs over the packet from its first byte,
    so the last one is the packet's own CRC.

    The reply is not stuffed: ``dynamixel_sdk`` reads it without removing stuffing.

    Args:
        segments: ``(servo_id, error, data)`` in reply order: each servo's ID, ERR byte
            and the bytes it returns.

    Returns:
        The packet's bytes, header to the last CRC.
    """
    segs = [(i, e, bytes(d)) for i, e, d in segments]
    length = 1 + sum(len(d) + 4 for _, _, d in segs)  # INST + segments; the last CRC ends it
    out = bytearray(HEADER + bytes((BROADCAST_ID, length & 0xFF, length >> 8, Inst.STATUS)))
    crc = crc16(out)
    for dxl_id, error, data in segs:
        chunk = bytes((error, dxl_id)) + data
        crc = crc16(chunk, crc)
        out += chunk + bytes((crc & 0xFF, crc >> 8))
        crc = crc16(out[-2:], crc)
    return bytes(out)


@dataclass(frozen=True)
class Packet:
    """A parsed packet that passed its CRC.

    Attributes:
        id: the servo ID (0xFE: broadcast).
        instruction: the instruction code (:class:`Inst`; 0x55 for a status packet).
        params: the parameters, unstuffed; for a status packet ``params[0]`` is the error
            byte.
        raw: the packet as it was on the wire, stuffed, header to CRC.
    """

    id: int
    instruction: int
    params: bytes
    raw: bytes


@dataclass(frozen=True)
class CrcError:
    """A complete frame whose CRC did not match.

    Attributes:
        id: the servo ID byte as received.
        instruction: the instruction byte as received.
        raw: the frame as it was on the wire, header to (bad) CRC.
    """

    id: int
    instruction: int
    raw: bytes


class PacketParser:
    """Incremental Protocol 2.0 parser: ``feed(chunk)`` returns the events completed by it.

    Never raises on any input; memory stays bounded by :data:`MAX_PACKET_LEN`."""

    def __init__(self) -> None:
        self._buf = bytearray()

    @property
    def pending(self) -> int:
        """Bytes held back waiting for the rest of a packet (or of a header)."""
        return len(self._buf)

    def clear(self) -> None:
        """Drop everything buffered (the port's input was reset)."""
        self._buf.clear()

    def feed(self, data: bytes | bytearray) -> list[Packet | CrcError]:
        """Append ``data`` to the stream; the packets and CRC errors it completes, in order."""
        buf = self._buf
        buf += data
        events: list[Packet | CrcError] = []
        while True:
            start = buf.find(HEADER)
            if start < 0:
                # Keep a possible partial header (up to 3 bytes) for the next chunk.
                keep = next((k for k in (3, 2, 1) if buf.endswith(HEADER[:k])), 0)
                del buf[: len(buf) - keep]
                return events
            del buf[:start]
            if len(buf) < 7:
                return events
            length = buf[5] | (buf[6] << 8)
            if buf[4] == 0xFF or length < 3 or length > MAX_PACKET_LEN:
                del buf[:1]
                continue
            total = length + 7
            if len(buf) < total:
                # A stuffed body never holds a header: one inside the claimed body means
                # this packet was truncated (or was garbage) and a new one began.
                if buf.find(HEADER, 7, max(7, total - 2)) >= 0:
                    del buf[:1]
                    continue
                return events
            raw = bytes(buf[:total])
            crc = raw[-2] | (raw[-1] << 8)
            if crc16(memoryview(raw)[:-2]) != crc:
                events.append(CrcError(raw[4], raw[7], raw))
                del buf[:1]  # rescan from inside: the real next packet may start there
                continue
            del buf[:total]
            events.append(Packet(raw[4], raw[7], unstuff(raw[8:-2]), raw))
