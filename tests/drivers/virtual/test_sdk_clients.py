"""The maker's library as the client: our own flows, written with ``dynamixel_sdk``'s
PortHandler, PacketHandler (Protocol 2.0) and group classes, against the virtual bus served
on a pseudo-terminal, as a program of the user's would drive real servos over a USB adapter.

Served in process (:func:`serve_pty`) except for one flow over the real
``inbetween bus --pty`` command in a process of its own. Addresses, model numbers and baud
numbers are the e-Manual's (X-series control table), written out here as a client writes
them, not taken from the project's tables.

A busy machine may keep the serving thread (or process) off the CPU for a while: the SDK is
given a generous read deadline (its latency timer, below), and a servo is waited for by
polling its Present Position until it is within the moving threshold of its goal, with a
timeout of seconds. No test asserts on how long anything took."""

from __future__ import annotations

import contextlib
import time

import dynamixel_sdk.port_handler as sdk_port
import pytest
from dynamixel_sdk import (
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupBulkRead,
    GroupBulkWrite,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)
from virtual_rig import bus_command

from inbetween.drivers.virtual import VirtualBus, VirtualServo, serve_pty

# X-series control table (e-Manual)
ID, BAUD_RATE, RETURN_DELAY, MOVING_THRESHOLD, OPERATING_MODE = 7, 8, 9, 24, 11
TORQUE, LED, GOAL_VELOCITY, GOAL, MOVING, PRESENT = 64, 65, 104, 116, 122, 132
INDIRECT_ADDRESS_1, INDIRECT_ADDRESS_6 = 168, 178      # Indirect Address n at 168 + 2(n-1)
INDIRECT_DATA_1, INDIRECT_DATA_6 = 224, 229            # Indirect Data n at 224 + (n-1)
BAUD_NUM = {57600: 1, 1_000_000: 3}
XM430_W350, XL430_W250 = 1020, 1060                    # Model Number
VELOCITY, EXTENDED_POSITION = 1, 4                     # Operating Mode
THRESHOLD = 20          # ticks: "at the goal", as ROBOTIS's examples take it
TIMEOUT_S = 10.0        # for a servo to reach a goal (about 0.7 s from one end to the other)
LATENCY_TIMER_MS = 250  # the SDK's read deadline: 2 x this + the bytes' time
_POLL_STEP_S = 0.05     # the servos' own time that passes between two polls, s


@pytest.fixture(autouse=True)
def _patient_reads(monkeypatch):
    monkeypatch.setattr(sdk_port, "LATENCY_TIMER", LATENCY_TIMER_MS)


def servo(dxl_id: int, model: str = "xm430_w350") -> VirtualServo:
    """A servo at 1 Mbps (the bus command's default Baud Rate)."""
    return VirtualServo(model, dxl_id, baud_index=BAUD_NUM[1_000_000])


@contextlib.contextmanager
def served(*servos: VirtualServo):
    """``servos`` on a virtual bus served on a pty; yields the SDK's port, opened at
    1 Mbps."""
    path, stop = serve_pty(VirtualBus(servos, clock=bus_clock))
    port = PortHandler(path)
    try:
        assert port.openPort() and port.setBaudRate(1_000_000)
        yield port
    finally:
        port.closePort()
        stop()


ph = PacketHandler(2.0)


def ok(result: tuple[int, int]) -> None:
    """A write's ``(comm result, servo error)``: delivered, and no error in the status."""
    assert result == (COMM_SUCCESS, 0), (ph.getTxRxResult(result[0]),
                                         ph.getRxPacketError(result[1]))


def read(port, dxl_id: int, address: int, size: int) -> int:
    value, comm, error = {1: ph.read1ByteTxRx, 2: ph.read2ByteTxRx,
                          4: ph.read4ByteTxRx}[size](port, dxl_id, address)
    ok((comm, error))
    return value


def read_bytes(port, address: int, size: int, dxl_id: int = 1) -> list[int]:
    data, comm, error = ph.readTxRx(port, dxl_id, address, size)
    ok((comm, error))
    return list(data)


def signed(value: int) -> int:
    """A 4-byte register as the servo means it (Present Position may be negative)."""
    return value - (1 << 32) if value >= 1 << 31 else value


def le32(value: int) -> list[int]:
    return list((value & 0xFFFFFFFF).to_bytes(4, "little"))


# The in-process buses' clock: real time plus the motion time that until() lets pass at once
# (the servos move as they would have in that time; nobody waits for it).
_skipped_s = [0.0]


def bus_clock() -> float:
    return time.monotonic() + _skipped_s[0]


def until(poll, reached, what: str):
    """``poll()`` again and again until ``reached(value)``; the value. Between two polls the
    in-process buses' servos move on by ``_POLL_STEP_S`` of their own time (the bus of the
    ``inbetween bus`` command, in its own process, moves in real time). Fails after
    TIMEOUT_S of the servos' time."""
    deadline = time.monotonic() + TIMEOUT_S
    while True:
        value = poll()
        if reached(value):
            return value
        assert time.monotonic() < deadline, f"{what}: still {value} after {TIMEOUT_S} s"
        _skipped_s[0] += _POLL_STEP_S
        time.sleep(0.001)   # a poll interval: the serving thread gets the interpreter


def near(position: int, goal: int) -> bool:
    return abs(signed(position) - goal) <= THRESHOLD


# -- ping --------------------------------------------------------------------------------

def test_ping_and_broadcast_ping_report_each_servos_model():
    servos = (servo(1), servo(2), servo(3, "xl430_w250"))
    with served(*servos) as port:
        assert ph.ping(port, 1) == (XM430_W350, COMM_SUCCESS, 0)
        assert ph.ping(port, 3) == (XL430_W250, COMM_SUCCESS, 0)
        assert ph.ping(port, 4)[1] == COMM_RX_TIMEOUT          # nobody at ID 4
        found, comm = ph.broadcastPing(port)
        assert comm == COMM_SUCCESS
        assert found == {s.id: [model, s.get("Firmware Version")]
                         for s, model in zip(servos, (XM430_W350, XM430_W350, XL430_W250))}


# -- read and write ----------------------------------------------------------------------

def test_read_write_goal_position_each_goal_reached():
    with served(servo(1)) as port:
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 1))
        assert read(port, 1, TORQUE, 1) == 1
        for goal in (0, 4095, 1024):
            ok(ph.write4ByteTxRx(port, 1, GOAL, goal))
            assert read(port, 1, GOAL, 4) == goal
            until(lambda: read(port, 1, PRESENT, 4), lambda p, g=goal: near(p, g),
                  f"ID 1 to {goal}")
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 0))


def test_sync_write_and_sync_read_move_several_servos():
    ids = (1, 2, 3)
    with served(*(servo(i) for i in ids)) as port:
        for i in ids:
            ok(ph.write1ByteTxRx(port, i, TORQUE, 1))
        write = GroupSyncWrite(port, ph, GOAL, 4)
        sync = GroupSyncRead(port, ph, PRESENT, 4)
        for i in ids:
            assert sync.addParam(i)
        for goals in ({1: 500, 2: 2500, 3: 3500}, {1: 3500, 2: 100, 3: 2048}):
            write.clearParam()
            for i, goal in goals.items():
                assert write.addParam(i, le32(goal))
            assert write.txPacket() == COMM_SUCCESS
            assert [read(port, i, GOAL, 4) for i in ids] == [goals[i] for i in ids]

            def positions():
                assert sync.txRxPacket() == COMM_SUCCESS
                assert all(sync.isAvailable(i, PRESENT, 4) for i in ids)
                return {i: sync.getData(i, PRESENT, 4) for i in ids}

            until(positions, lambda ps, gs=goals: all(near(ps[i], gs[i]) for i in ids),
                  f"to {goals}")


def test_bulk_write_and_bulk_read_of_different_items_on_different_servos():
    """ID 1's Goal Position with ID 2's LED in one Bulk Write; ID 1's Present Position with
    ID 2's LED in one Bulk Read."""
    with served(servo(1), servo(2)) as port:
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 1))
        bulk = GroupBulkRead(port, ph)
        assert bulk.addParam(1, PRESENT, 4) and bulk.addParam(2, LED, 1)
        for goal, led in ((4095, 1), (0, 0), (3000, 1)):
            write = GroupBulkWrite(port, ph)
            assert write.addParam(1, GOAL, 4, le32(goal)) and write.addParam(2, LED, 1, [led])
            assert write.txPacket() == COMM_SUCCESS

            def state():
                assert bulk.txRxPacket() == COMM_SUCCESS
                assert bulk.isAvailable(1, PRESENT, 4) and bulk.isAvailable(2, LED, 1)
                assert not bulk.isAvailable(2, PRESENT, 4)   # not asked of ID 2
                return bulk.getData(1, PRESENT, 4), bulk.getData(2, LED, 1)

            _, lit = until(state, lambda s, g=goal: near(s[0], g), f"ID 1 to {goal}")
            assert lit == led
            assert (read(port, 1, GOAL, 4), read(port, 1, LED, 1)) == (goal, 0)
            assert (read(port, 2, GOAL, 4), read(port, 2, TORQUE, 1)) == (2048, 0)


# -- the fast reads ----------------------------------------------------------------------

def test_fast_sync_read_follows_several_servos_to_their_goals():
    ids = (1, 2)
    with served(*(servo(i) for i in ids)) as port:
        for i in ids:
            ok(ph.write1ByteTxRx(port, i, TORQUE, 1))
        fast = GroupSyncRead(port, ph, PRESENT, 4)
        for i in ids:
            assert fast.addParam(i)
        for goals in ({1: 0, 2: 4095}, {1: 4095, 2: 0}):
            write = GroupSyncWrite(port, ph, GOAL, 4)
            for i, goal in goals.items():
                assert write.addParam(i, le32(goal))
            assert write.txPacket() == COMM_SUCCESS

            def positions():
                assert fast.fastSyncRead() == COMM_SUCCESS
                return {i: fast.getData(i, PRESENT, 4) for i in ids}

            until(positions, lambda ps, gs=goals: all(near(ps[i], gs[i]) for i in ids),
                  f"to {goals}")
        for i in ids:   # at rest: the fast reply and one servo's own reply agree
            ok(ph.write1ByteTxRx(port, i, TORQUE, 0))
        assert fast.fastSyncRead() == COMM_SUCCESS
        assert {i: fast.getData(i, PRESENT, 4) for i in ids} == \
            {i: read(port, i, PRESENT, 4) for i in ids}


def test_fast_bulk_read_of_different_items_on_different_servos():
    with served(servo(1), servo(2)) as port:
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 1))
        fast = GroupBulkRead(port, ph)
        assert fast.addParam(1, PRESENT, 4) and fast.addParam(2, LED, 1)
        for goal, led in ((4095, 1), (0, 0)):
            write = GroupBulkWrite(port, ph)
            assert write.addParam(1, GOAL, 4, le32(goal)) and write.addParam(2, LED, 1, [led])
            assert write.txPacket() == COMM_SUCCESS

            def state():
                assert fast.fastBulkRead() == COMM_SUCCESS
                assert fast.isAvailable(1, PRESENT, 4) and fast.isAvailable(2, LED, 1)
                return fast.getData(1, PRESENT, 4), fast.getData(2, LED, 1)

            _, lit = until(state, lambda s, g=goal: near(s[0], g), f"ID 1 to {goal}")
            assert lit == led


# -- indirect addresses ------------------------------------------------------------------

def test_indirect_addresses_map_goal_and_led_in_and_present_and_moving_out():
    """Indirect Data 1-5 ← Goal Position (4 bytes) and LED; Indirect Data 6-10 → Present
    Position (4 bytes) and Moving, written and read as one block each with Sync Write and
    Sync Read."""
    with served(servo(1)) as port:
        targets = [GOAL + k for k in range(4)] + [LED]
        sources = [PRESENT + k for k in range(4)] + [MOVING]
        for k, address in enumerate(targets):   # torque off: the mapping can be written
            ok(ph.write2ByteTxRx(port, 1, INDIRECT_ADDRESS_1 + 2 * k, address))
        for k, address in enumerate(sources):
            ok(ph.write2ByteTxRx(port, 1, INDIRECT_ADDRESS_6 + 2 * k, address))
        assert [read(port, 1, INDIRECT_ADDRESS_1 + 2 * k, 2) for k in range(5)] == targets
        assert [read(port, 1, INDIRECT_ADDRESS_6 + 2 * k, 2) for k in range(5)] == sources
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 1))
        write = GroupSyncWrite(port, ph, INDIRECT_DATA_1, 5)
        block = GroupSyncRead(port, ph, INDIRECT_DATA_6, 5)
        assert block.addParam(1)

        def state():
            assert block.txRxPacket() == COMM_SUCCESS
            return block.getData(1, INDIRECT_DATA_6, 4), block.getData(1, INDIRECT_DATA_6 + 4, 1)

        for goal, led in ((0, 1), (4095, 0), (1000, 1)):
            write.clearParam()
            assert write.addParam(1, le32(goal) + [led])
            assert write.txPacket() == COMM_SUCCESS
            assert (read(port, 1, GOAL, 4), read(port, 1, LED, 1)) == (goal, led)
            until(state, lambda s, g=goal: near(s[0], g) and s[1] == 0,
                  f"to {goal}, and stopped")
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 0))
        # at rest: the indirect blocks hold the bytes of the items they map
        assert state() == (read(port, 1, PRESENT, 4), read(port, 1, MOVING, 1))
        assert read_bytes(port, INDIRECT_DATA_1, 5) == \
            read_bytes(port, GOAL, 4) + read_bytes(port, LED, 1)
        # Moving through the mapping: turning on in Velocity Control Mode
        ok(ph.write1ByteTxRx(port, 1, OPERATING_MODE, VELOCITY))
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 1))
        ok(ph.write4ByteTxRx(port, 1, GOAL_VELOCITY, 100))
        until(state, lambda s: s[1] == 1, "Moving, read through Indirect Data 10")
        assert read(port, 1, MOVING, 1) == 1
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 0))


# -- clear multi-turn, factory reset, reboot --------------------------------------------

def test_clear_multi_turn_folds_a_multi_turn_position_into_one_turn():
    goal = 4096 + 1500   # one turn and a bit, in Extended Position Control Mode
    with served(servo(1)) as port:
        ok(ph.write1ByteTxRx(port, 1, OPERATING_MODE, EXTENDED_POSITION))
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 1))
        ok(ph.write4ByteTxRx(port, 1, GOAL, goal))
        until(lambda: read(port, 1, PRESENT, 4), lambda p: near(p, goal), f"ID 1 to {goal}")
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 0))   # the shaft stays where it is
        before = signed(read(port, 1, PRESENT, 4))
        assert before > 4095 and read(port, 1, MOVING, 1) == 0
        ok(ph.clearMultiTurn(port, 1))
        after = signed(read(port, 1, PRESENT, 4))
        assert 0 <= after < 4096 and after == before % 4096 and near(after, 1500)


def test_factory_reset_returns_the_servo_to_57600_and_id_1():
    """0xFF resets everything (ID 3 becomes 1), 0x01 all but the ID (ID 5 stays 5); both
    leave 1 Mbps for the factory 57600 bps, with the EEPROM's values back to the default."""
    with served(servo(3), servo(5)) as port:
        for i in (3, 5):
            ok(ph.write1ByteTxRx(port, i, RETURN_DELAY, 0))
            ok(ph.write4ByteTxRx(port, i, MOVING_THRESHOLD, 30))
        ok(ph.factoryReset(port, 5, 0x01))
        ok(ph.factoryReset(port, 3, 0xFF))
        assert [ph.ping(port, i)[1] for i in (1, 3, 5)] == [COMM_RX_TIMEOUT] * 3
        assert port.setBaudRate(57600)
        assert ph.ping(port, 3)[1] == COMM_RX_TIMEOUT
        for i in (1, 5):
            assert ph.ping(port, i) == (XM430_W350, COMM_SUCCESS, 0)
            assert [read(port, i, ID, 1), read(port, i, BAUD_RATE, 1)] == [i, BAUD_NUM[57600]]
            assert [read(port, i, RETURN_DELAY, 1), read(port, i, MOVING_THRESHOLD, 4)] == \
                [250, 10]


def test_reboot_resets_ram_keeps_eeprom_and_leaves_the_shaft_in_place():
    with served(servo(1)) as port:
        ok(ph.write4ByteTxRx(port, 1, MOVING_THRESHOLD, 30))   # EEPROM: torque still off
        ok(ph.write1ByteTxRx(port, 1, TORQUE, 1))
        ok(ph.write1ByteTxRx(port, 1, LED, 1))
        ok(ph.write4ByteTxRx(port, 1, GOAL, 3000))
        until(lambda: read(port, 1, PRESENT, 4), lambda p: near(p, 3000), "ID 1 to 3000")
        ok(ph.reboot(port, 1))
        assert ph.ping(port, 1) == (XM430_W350, COMM_SUCCESS, 0)
        assert [read(port, 1, TORQUE, 1), read(port, 1, LED, 1)] == [0, 0]
        assert read(port, 1, MOVING_THRESHOLD, 4) == 30
        assert near(read(port, 1, PRESENT, 4), 3000)


# -- two buses ---------------------------------------------------------------------------

def test_two_buses_on_two_ptys_driven_at_once():
    """One servo on each bus (ID 1 on the first, ID 2 on the second), each port hearing
    only its own; both moved in the same loop, to opposite ends."""
    with served(servo(1)) as first, served(servo(2)) as second:
        ports = {1: first, 2: second}
        assert ph.ping(first, 1)[:2] == (XM430_W350, COMM_SUCCESS)
        assert ph.ping(second, 2)[:2] == (XM430_W350, COMM_SUCCESS)
        assert ph.ping(first, 2)[1] == COMM_RX_TIMEOUT
        assert ph.ping(second, 1)[1] == COMM_RX_TIMEOUT
        for i, port in ports.items():
            ok(ph.write1ByteTxRx(port, i, TORQUE, 1))
        for goals in ({1: 0, 2: 4095}, {1: 4095, 2: 0}):
            for i, port in ports.items():
                ok(ph.write4ByteTxRx(port, i, GOAL, goals[i]))
            until(lambda: {i: read(port, i, PRESENT, 4) for i, port in ports.items()},
                  lambda ps, gs=goals: all(near(ps[i], gs[i]) for i in ports), f"to {goals}")


# -- the command -------------------------------------------------------------------------

def test_the_bus_command_serves_servos_the_sdk_finds_and_moves():
    with bus_command("--ids", "1-2", "--model", "xm430_w350", "--no-wire-timing") as info:
        assert info["ids"] == [1, 2] and info["baud"] == 1_000_000
        port = PortHandler(info["path"])
        try:
            assert port.openPort() and port.setBaudRate(info["baud"])
            found, comm = ph.broadcastPing(port)
            assert comm == COMM_SUCCESS and {i: v[0] for i, v in found.items()} == \
                {1: XM430_W350, 2: XM430_W350}
            for i in (1, 2):
                ok(ph.write1ByteTxRx(port, i, TORQUE, 1))
            write = GroupSyncWrite(port, ph, GOAL, 4)
            sync = GroupSyncRead(port, ph, PRESENT, 4)
            goals = {1: 1000, 2: 3000}
            for i, goal in goals.items():
                assert write.addParam(i, le32(goal)) and sync.addParam(i)
            assert write.txPacket() == COMM_SUCCESS

            def positions():
                assert sync.txRxPacket() == COMM_SUCCESS
                return {i: sync.getData(i, PRESENT, 4) for i in goals}

            until(positions, lambda ps: all(near(ps[i], goals[i]) for i in goals),
                  f"to {goals}")
            for i in (1, 2):
                ok(ph.write1ByteTxRx(port, i, TORQUE, 0))
        finally:
            port.closePort()
