"""drivers.dynamixel._protocol against the e-Manual test vectors, the SDK's own codec, and random streams."""

from __future__ import annotations

import pytest
from dynamixel_sdk import PacketHandler
from hypothesis import given, settings
from hypothesis import strategies as st

from inbetween.drivers.dynamixel import (
    CrcError,
    Inst,
    Packet,
    PacketParser,
    crc16,
    fast_status_packet,
    instruction_packet,
    status_packet,
)
from inbetween.drivers.dynamixel._protocol import HEADER, stuff, unstuff

# (bytes before CRC, CRC_L CRC_H) from the examples of the ROBOTIS e-Manual (Protocol 2.0).
VECTORS = [
    ("FF FF FD 00 01 03 00 01", "19 4E"),
    ("FF FF FD 00 01 07 00 55 00 06 04 26", "65 5D"),
    ("FF FF FD 00 01 07 00 02 84 00 04 00", "1D 15"),
    ("FF FF FD 00 01 08 00 55 00 A6 00 00 00", "8C C0"),
    ("FF FF FD 00 01 09 00 03 74 00 00 02 00 00", "CA 89"),
    ("FF FF FD 00 01 04 00 55 00", "A1 0C"),
    ("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02", "CE FA"),
    ("FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00", "82 87"),
    ("FF FF FD 00 01 03 00 08", "2F 4E"),
    ("FF FF FD 00 FE 0D 00 92 01 90 00 02 00 02 92 00 01 00", "1A 05"),
]


def _hex(s: str) -> bytes:
    return bytes.fromhex(s)


def test_crc_check_value():
    assert crc16(b"123456789") == 0xFEE8


@pytest.mark.parametrize(("body", "crc"), VECTORS)
def test_e_manual_vectors(body, crc):
    raw = _hex(body)
    value = crc16(raw)
    assert bytes((value & 0xFF, value >> 8)) == _hex(crc)
    # Rebuilt from id/instruction/params, the packet is byte for byte the manual's.
    dxl_id, inst, params = raw[4], raw[7], raw[8:]
    built = status_packet(dxl_id, params[0], params[1:]) if inst == Inst.STATUS \
        else instruction_packet(dxl_id, inst, params)
    assert built == raw + _hex(crc)
    (ev,) = PacketParser().feed(built)
    assert isinstance(ev, Packet) and (ev.id, ev.instruction, ev.params) == (dxl_id, inst, params)


def test_crc_agrees_with_the_sdk():
    ph = PacketHandler(2.0)
    for n in range(0, 60, 7):
        data = bytes((i * 37 + n) & 0xFF for i in range(n))
        assert crc16(data) == ph.updateCRC(0, list(data), len(data))


def test_stuffing_round_trip_and_sdk():
    body = bytes([0x03, 0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x01, 0xFF, 0xFF, 0xFD, 0xFD])
    assert stuff(body) == bytes([0x03, 0x74, 0x00, 0xFF, 0xFF, 0xFD, 0xFD, 0x01,
                                 0xFF, 0xFF, 0xFD, 0xFD, 0xFD])
    assert unstuff(stuff(body)) == body
    pkt = instruction_packet(1, body[0], body[1:])
    assert HEADER not in pkt[4:]
    sdk = [0xFF, 0xFF, 0xFD, 0x00, 1, len(body) + 2, 0, *body, 0, 0]
    sdk = PacketHandler(2.0).addStuffing(sdk)
    assert bytes(sdk[:-2]) == pkt[:-2]
    (ev,) = PacketParser().feed(pkt)
    assert ev.params == body[1:]


def test_fast_status_layout_matches_the_sdk_reader():
    pkt = fast_status_packet([(1, 0, b"\x01\x02\x03\x04"), (2, 0x80, b"\x05\x06\x07\x08")])
    assert pkt[4] == 0xFE and pkt[7] == Inst.STATUS
    assert (pkt[5] | pkt[6] << 8) + 7 == len(pkt) == 8 + 2 * (4 + 4)
    assert crc16(pkt[:-2]) == pkt[-2] | pkt[-1] << 8          # the packet's own CRC
    first = pkt[:8 + 6]
    assert crc16(first) == pkt[14] | pkt[15] << 8             # each segment's running CRC
    assert pkt[8:10] == b"\x00\x01" and pkt[16:18] == b"\x80\x02"


def test_split_chunks_and_crc_error_then_recovery():
    good = instruction_packet(3, Inst.READ, bytes([0x84, 0, 4, 0]))
    bad = bytearray(good)
    bad[9] ^= 0x10
    p = PacketParser()
    events = []
    stream = b"\x00\xff" + bytes(bad) + b"junk\xff\xff" + good
    for k in range(len(stream)):
        events += p.feed(stream[k:k + 1])
    assert [type(e) for e in events] == [CrcError, Packet]
    assert events[0].id == 3 and events[1].raw == good and p.pending == 0


def test_truncated_packet_is_abandoned_for_the_next_header():
    good = instruction_packet(1, Inst.PING)
    long_write = instruction_packet(2, Inst.WRITE, bytes([116, 0]) + bytes(40))
    events = PacketParser().feed(long_write[:20] + good)
    assert [e.raw for e in events if isinstance(e, Packet)] == [good]


@settings(max_examples=300, derandomize=True, deadline=None)
@given(garbage=st.lists(st.binary(max_size=40), min_size=1, max_size=4),
       ids=st.lists(st.integers(0, 252), min_size=1, max_size=4),
       cut=st.integers(1, 16))
def test_random_streams_never_crash_and_recover(garbage, ids, cut):
    packets = [instruction_packet(i, Inst.WRITE, bytes([116, 0, i, 0xFF, 0xFF, 0xFD]))
               for i in ids]
    stream = b"".join(g + p for g, p in zip(garbage, packets, strict=False))
    stream += b"".join(packets[len(garbage):])
    parser = PacketParser()
    events = []
    for k in range(0, len(stream), cut):
        events += parser.feed(stream[k:k + cut])
    got = [e.raw for e in events if isinstance(e, Packet)]
    assert got == packets
    assert parser.pending == 0


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.binary(max_size=300))
def test_pure_garbage_is_bounded(data):
    parser = PacketParser()
    for ev in parser.feed(data):
        assert isinstance(ev, Packet | CrcError)
    after = parser.feed(b"\x00" * 8 + instruction_packet(7, Inst.PING))
    assert [e.id for e in after if isinstance(e, Packet)] == [7]
