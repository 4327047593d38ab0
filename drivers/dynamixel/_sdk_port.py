"""The SDK's serial port, opened robustly, and single-item reads and writes with retries.

:class:`SdkPort` is ``dynamixel_sdk.PortHandler`` with a read deadline that a busy machine
cannot fool and that can be sized to the port (a measured allowance, see
:mod:`drivers.dynamixel._round_trip`); :class:`GivenSerialPort` talks through a pyserial-like
object it is handed (a :class:`SerialLike`, e.g. the virtual bus's ``VirtualSerial``) instead
of opening a device. :func:`open_port` sets the SDK's latency allowance and opens either at a
baud rate; :func:`set_low_latency` asks the serial port for low-latency mode.
:func:`read_item` / :func:`write_item` reach one control-table item of one servo, asking
again when a reply is lost, each try more patient than the last (:data:`PATIENT_MS`);
``read_item(..., confirm=True)`` takes a value only when two reads agree (what prepare reads
before it moves anything).
"""

from __future__ import annotations

import contextlib
import math
import select
import time
from collections.abc import Callable, Iterator
from typing import Any, Literal, Protocol, cast

import dynamixel_sdk
import dynamixel_sdk.port_handler as _sdk_port
from dynamixel_sdk.protocol2_packet_handler import Protocol2PacketHandler

from inbetween.drivers.errors import DriverError

from ._control_table import ControlTable
from ._replies import result_text

__all__ = [
    "CONFIRM_READS",
    "PATIENT_MS",
    "TRIES",
    "GivenSerialPort",
    "SdkPort",
    "SerialLike",
    "new_port",
    "open_port",
    "patience_ms",
    "patient_port",
    "port_label",
    "read_bytes",
    "read_item",
    "set_latency_timer",
    "set_low_latency",
    "write_bytes",
    "write_item",
]

TRIES = 3  # setup reads/writes and pings: a lost reply is asked again before giving up
CONFIRM_READS = 6  # a confirmed read: at most this many reads to find two that agree
# The least deadline of a setup read or write's 1st, 2nd, 3rd… try, ms. The cycle's deadline
# is sized for a stream, where a late reply costs one cycle and the failure budget allows
# for it; one setup exchange is cheap to wait for, and a reply late because the machine is
# busy (or the far end of a pseudo-terminal was descheduled) must not fail a prepare.
PATIENT_MS = (10.0, 30.0, 100.0)
# The longest a read waits for bytes before looking at its deadline again, s (bytes that
# arrive end the wait at once).
_IDLE_WAIT_S = 0.001


class SerialLike(Protocol):
    """What the SDK's port needs of a pyserial-like object (``serial.Serial``, the virtual
    bus's ``VirtualSerial``): reads that never block, writes, the bytes waiting, a reset of
    the input and a close. A ``baudrate`` attribute, a ``name`` and
    ``set_low_latency_mode`` are used where the object has them."""

    @property
    def in_waiting(self) -> int: ...

    def read(self, size: int = 1) -> bytes: ...

    def write(self, data: bytes) -> int | None: ...

    def reset_input_buffer(self) -> None: ...

    def close(self) -> None: ...


class SdkPort(dynamixel_sdk.PortHandler):
    """The SDK's ``PortHandler`` with its read deadline made robust to a busy machine and
    sized to the port.

    The SDK's receive loop reads what has arrived and, when that is short of a packet,
    asks whether the deadline has passed. A process descheduled between the two (a few
    milliseconds on a loaded machine: more than the 2·LATENCY_TIMER + 2 ms allowance at a
    1 ms latency timer) finds the deadline passed while the rest of the reply already sits
    in the input buffer, and reports a timeout or a "corrupt" (partial) packet that was
    never lost. Here a deadline that has passed while bytes are waiting is not a timeout
    yet: the loop reads them first (at most ``_GRACE_READS`` times per packet). The clock is
    :attr:`clock` (``time.monotonic``: the SDK's ``time.time`` jumps with the wall clock).

    With :attr:`allowance_ms` set (measured at prepare, or given), a deadline is the wire
    time of the reply and of every byte written since the last deadline (a Sync Write
    just before a Sync Read is still on the line), plus a Return Delay Time per reply, plus
    the allowance; None keeps the SDK's ``tx_time·bytes + 2·LATENCY_TIMER + 2`` ms.

    With :attr:`stretch_ms` set (a stream's period leaves room: ``DynamixelArm.pace``), a
    deadline that passes with the reply not yet whole is stretched once by that much: a reply
    that is late but comes (a busy machine's pty or USB worker held it) is taken, and
    :meth:`overrun_ms` says how late it was.

    Attributes:
        clock: the time source, s.
        allowance_ms: the port's round trip beyond the wire, ms (None: the SDK's formula).
        return_delay_ms: each servo's Return Delay Time, ms.
        timed_out: the last deadline passed (set by the read loop, cleared by a new one).
        least_deadline_ms: no deadline is shorter, ms (0 but inside :meth:`patient`).
        stretch_ms: how far past its deadline a read may wait for a reply still coming, ms.
        stretched: the current deadline was stretched.
    """

    _GRACE_READS = 64

    def __init__(self, port_name: str) -> None:
        super().__init__(port_name)
        self.clock: Callable[[], float] = time.monotonic
        self.allowance_ms: float | None = None
        self.return_delay_ms = 0.0
        self.timed_out = False
        self.least_deadline_ms = 0.0
        self.stretch_ms = 0.0
        self.stretched = False
        self._tx_pending = 0
        self._grace = 0

    @contextlib.contextmanager
    def patient(self, least_ms: float) -> Iterator[None]:
        """Within the block no read deadline is shorter than ``least_ms`` ms."""
        saved, self.least_deadline_ms = self.least_deadline_ms, least_ms
        try:
            yield
        finally:
            self.least_deadline_ms = saved

    def readPort(self, length: int) -> bytes:  # noqa: N802 (the SDK's name)
        assert self.ser is not None   # the SDK reads only from an open port
        data = self.ser.read(length)
        if not data:
            self._await_bytes()
        return data

    def _await_bytes(self) -> None:
        """Block until bytes arrive or the deadline passes (at most ``_IDLE_WAIT_S``), where
        the port is a file: the SDK's receive loop would spin, and a process spinning at
        real-time priority starves its CPU's kernel worker, the one that carries its own
        request over a pty or a USB adapter (seen on a busy 2-core machine: every request
        reached the servos only after the 35 ms deadline had passed)."""
        fileno = getattr(self.ser, "fileno", None)
        if fileno is None:
            return
        try:
            fd = fileno()
        except (OSError, ValueError, AttributeError):
            return
        left_s = (self.packet_timeout - self.getTimeSinceStart()) * 1e-3
        try:
            select.select([fd], [], [], min(_IDLE_WAIT_S, max(0.0, left_s)))
        except (OSError, ValueError):
            pass

    def writePort(self, packet: list[int] | bytes) -> int | None:  # noqa: N802 (the SDK's name)
        self._tx_pending += len(packet)
        return super().writePort(packet)

    def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802
        self.set_deadline(packet_length)

    def setPacketTimeoutMillis(self, msec: float) -> None:  # noqa: N802
        self._grace, self.timed_out, self.stretched = 0, False, False
        super().setPacketTimeoutMillis(max(msec, self.least_deadline_ms))

    def overrun_ms(self) -> float:
        """How far past its unstretched deadline the current read has gone, ms (0: within
        it, or not stretched)."""
        if not self.stretched or self.timed_out:
            return 0.0
        return max(0.0, self.getTimeSinceStart() - (self.packet_timeout - self.stretch_ms))

    def deadline_ms(self, reply_bytes: int, replies: int = 1) -> float:
        """The deadline of ``replies`` replies of ``reply_bytes`` bytes in all after the bytes
        written so far, ms (the SDK's formula while :attr:`allowance_ms` is None)."""
        if self.allowance_ms is None:
            return self.tx_time_per_byte * reply_bytes + 2.0 * _sdk_port.LATENCY_TIMER + 2.0
        return (self.tx_time_per_byte * (reply_bytes + self._tx_pending)
                + replies * self.return_delay_ms + self.allowance_ms)

    def set_deadline(self, reply_bytes: int, replies: int = 1) -> None:
        """Start the deadline of ``replies`` replies of ``reply_bytes`` bytes in all."""
        ms = self.deadline_ms(reply_bytes, replies)
        self._tx_pending = 0
        self.setPacketTimeoutMillis(ms)

    def isPacketTimeout(self) -> bool:  # noqa: N802
        timeout = self.packet_timeout
        if not super().isPacketTimeout():
            return False
        grace = self._grace
        try:
            waiting = self.getBytesAvailable() if self.ser is not None else 0
        except (OSError, ValueError):
            waiting = 0
        if waiting and grace < self._GRACE_READS:
            self._grace = grace + 1
            self.packet_timeout = timeout   # the SDK zeroes it on a timeout
            return False
        if self.stretch_ms > 0 and not self.stretched:
            self.stretched = True
            self.packet_timeout = timeout + self.stretch_ms
            return False
        self.timed_out = True
        return True

    def getCurrentTime(self) -> float:  # noqa: N802
        return self.clock() * 1000.0   # ms, as the SDK's


class GivenSerialPort(SdkPort):
    """A PortHandler that talks through a serial object it is handed instead of opening one.

    Args:
        ser: the pyserial-like object to talk through; opening the port sets its
            ``baudrate`` (where it has one) and resets its input.
        name: the port's name, as the SDK and messages call it.
    """

    def __init__(self, ser: SerialLike, name: str) -> None:
        super().__init__(name)
        self._given = ser

    def setupPort(self, cflag_baud: int) -> Literal[True]:  # noqa: N802 (the SDK's name)
        self.ser = self._given
        try:   # SerialLike leaves ``baudrate`` out: set where the object has one
            cast(Any, self.ser).baudrate = self.baudrate
        except (AttributeError, ValueError):
            pass
        self.is_open = True
        self.ser.reset_input_buffer()
        self.tx_time_per_byte = (1000.0 / self.baudrate) * 10.0
        return True


def set_latency_timer(latency_timer_ms: float) -> None:
    """Set the SDK's per-read allowance for USB latency, ms.

    A module global of the SDK, read by every ``setPacketTimeout``: the read timeout is
    ``tx_time·bytes + 2·LATENCY_TIMER + 2`` ms.

    Args:
        latency_timer_ms: the allowance, ms (the adapter's latency timer; the SDK's
            default is 16).
    """
    _sdk_port.LATENCY_TIMER = latency_timer_ms


def port_label(port: str | SerialLike) -> str:
    """What messages call ``port``: its name, a serial object's ``name``, else ``"serial"``.

    Args:
        port: a port name (``/dev/ttyUSB0``) or a pyserial-like object.

    Returns:
        The label.
    """
    return port if isinstance(port, str) else getattr(port, "name", None) or "serial"


def new_port(port: str | SerialLike, name: str) -> SdkPort:
    """An unopened :class:`SdkPort` for a port name, or a :class:`GivenSerialPort` for a
    pyserial-like object; ``name`` is what messages call it.

    Args:
        port: a port name (``/dev/ttyUSB0``, ``COM3``) or a pyserial-like object.
        name: what the SDK and messages call a given object (a name is its own label).

    Returns:
        The unopened port handler (open it with ``setBaudRate``).
    """
    return SdkPort(port) if isinstance(port, str) else GivenSerialPort(port, name)


def open_port(port: str | SerialLike, name: str, baud: int, latency_timer_ms: float) -> SdkPort:
    """Set the SDK's latency allowance (ms) and open ``port`` (a name or a pyserial-like
    object) at ``baud`` bits per second; a DriverError naming ``name`` if it cannot.

    Args:
        port: a port name or a pyserial-like object.
        name: what messages call the port.
        baud: bits per second (one of the SDK's standard rates).
        latency_timer_ms: the SDK's per-read allowance for USB latency, ms.

    Returns:
        The open port handler.
    """
    set_latency_timer(latency_timer_ms)
    ph = new_port(port, name)
    try:
        opened = ph.setBaudRate(baud)
    except (OSError, ValueError) as e:  # serial.SerialException is an OSError
        raise DriverError(f"{name}: cannot open: {e}") from None
    if not opened:
        raise DriverError(f"{name}: the SDK refuses {baud} baud")
    return ph


def set_low_latency(ph: SdkPort, name: str) -> str | None:
    """Ask ``ph``'s serial port for low-latency mode (Linux FTDI/ACM); a note saying why
    not where the port or the platform does not offer it, else None."""
    setter = getattr(ph.ser, "set_low_latency_mode", None)
    if setter is None:
        return f"{name}: low-latency mode not offered by this port"
    try:
        setter(True)
    except (NotImplementedError, ValueError, OSError) as e:
        return f"{name}: low-latency mode unsupported here ({e})"
    return None


def patience_ms(try_index: int) -> float:
    """The least deadline of a setup exchange's try ``try_index`` (0 the first), ms."""
    return PATIENT_MS[min(try_index, len(PATIENT_MS) - 1)]


def patient_port(ph: dynamixel_sdk.PortHandler,
                 least_ms: float) -> contextlib.AbstractContextManager:
    """``ph.patient(least_ms)``; nothing for the SDK's own PortHandler (its deadline stands)."""
    return ph.patient(least_ms) if isinstance(ph, SdkPort) else contextlib.nullcontext()


def write_item(ph: SdkPort, packets: Protocol2PacketHandler, name: str, servo_id: int,
               table: ControlTable, item: str, value: int) -> None:
    """Write ``value`` (raw units; negative values wrap to the item's width) to one item of
    one servo; a lost or mismatched status is asked again (``TRIES`` times), a servo's
    complaint is not. A DriverError names the port ``name``, the servo ID, the item and the
    value."""
    it = table.item(item)
    fn = {1: packets.write1ByteTxRx, 2: packets.write2ByteTxRx, 4: packets.write4ByteTxRx}[it.size]
    raw = int(value) & ((1 << (8 * it.size)) - 1)
    res, err = dynamixel_sdk.COMM_TX_FAIL, 0   # set by the first try (TRIES >= 1)
    for k in range(TRIES):
        with patient_port(ph, patience_ms(k)):
            res, err = fn(ph, servo_id, it.address, raw)
        if res == dynamixel_sdk.COMM_SUCCESS:
            break
    if res != dynamixel_sdk.COMM_SUCCESS or (err & 0x7F):
        raise DriverError(f"{name}: servo ID {servo_id}: write {item}={value}: "
                          f"{result_text(packets, res, err)}")


def write_bytes(ph: SdkPort, packets: Protocol2PacketHandler, name: str, servo_id: int,
                address: int, data: bytes, what: str) -> None:
    """Write ``data`` at ``address`` of one servo in one Write, then read it back until two
    reads agree with it (asked again when a reply is lost); a DriverError names the port
    ``name``, the servo ID and ``what`` was written."""
    res, err = dynamixel_sdk.COMM_TX_FAIL, 0   # set by the first try (TRIES >= 1)
    for k in range(TRIES):
        with patient_port(ph, patience_ms(k)):
            res, err = packets.writeTxRx(ph, servo_id, address, len(data), list(data))
        if res == dynamixel_sdk.COMM_SUCCESS:
            break
    if res != dynamixel_sdk.COMM_SUCCESS or (err & 0x7F):
        raise DriverError(f"{name}: servo ID {servo_id}: write {what}: "
                          f"{result_text(packets, res, err)}")
    agree = 0
    for k in range(CONFIRM_READS):
        back, res, err = read_bytes(ph, packets, servo_id, address, len(data), try_index=k)
        if back is not None and back != bytes(data):
            raise DriverError(f"{name}: servo ID {servo_id}: {what} reads back "
                              f"{back.hex(' ')}, {bytes(data).hex(' ')} was written")
        agree += back is not None
        if agree == 2:
            return
    raise DriverError(f"{name}: servo ID {servo_id}: {what}: no two reads confirm it: "
                      f"{result_text(packets, res, err)}")


def read_bytes(ph: dynamixel_sdk.PortHandler, packets: Protocol2PacketHandler, servo_id: int,
               address: int, length: int, *,
               try_index: int | None = 0) -> tuple[bytes | None, int, int]:
    """One Read of ``length`` bytes at ``address``, as patient as try ``try_index`` (0 the
    first) of a setup exchange, or at the port's own deadline (``None``: a read between a
    stream's cycles): ``(data, result, error)``; ``data`` is None unless the servo answered
    with exactly that many bytes and no error number."""
    with patient_port(ph, 0.0 if try_index is None else patience_ms(try_index)):
        data, res, err = packets.readTxRx(ph, servo_id, address, length)
    if res != dynamixel_sdk.COMM_SUCCESS or (err & 0x7F) or len(data) != length:
        return None, res, err
    return bytes(data), res, err


def _agree(a: int, b: int, drift: float) -> bool:
    """Two answers agree: equal, or within ``drift`` (what the value can have moved between
    them) and one for rounding."""
    return a == b or (drift > 0 and abs(a - b) <= drift + 1)


def read_item(ph: SdkPort, packets: Protocol2PacketHandler, name: str, servo_id: int,
              table: ControlTable, item: str, signed: bool = False, *,
              confirm: bool = False, patient: bool = True, drift_per_s: float = 0.0) -> int:
    """Read one item of one servo (raw units, two's complement when ``signed``).

    Without ``confirm`` the first good answer is taken (asked ``TRIES`` times); with it, the
    value is taken only when two answers agree, asked at most ``CONFIRM_READS`` times: a
    reply that slipped past the matching (the same ID and length as the answer, from an
    earlier request) cannot set it alone. A value that may change between the reads (the
    present position of an arm that sags or is moved by hand) agrees when the two differ by
    no more than ``drift_per_s`` × the time between them, plus one for rounding. A
    DriverError names the port ``name``, the servo ID, the item and what went wrong.

    Args:
        ph: the open port.
        packets: the packet handler (a :class:`MatchedPacketHandler` matches replies).
        name: what messages call the port.
        servo_id: the servo.
        table: its control table.
        item: the item's name (``"Min Position Limit"``).
        signed: decode two's complement.
        confirm: require two agreeing reads.
        patient: each try more patient than the last (:data:`PATIENT_MS`); False: at the
            port's own deadline (a read between a stream's cycles).
        drift_per_s: how fast the value can change, units/s (a servo's speed limit in
            ticks/s for its Present Position); 0: two answers must be equal.

    Returns:
        The value.
    """
    it = table.item(item)
    clock = ph.clock if isinstance(ph, SdkPort) else time.monotonic
    seen: list[int] = []
    seen_s = -math.inf
    res, err = dynamixel_sdk.COMM_SUCCESS, 0
    for k in range(CONFIRM_READS if confirm else TRIES):
        data, res, err = read_bytes(ph, packets, servo_id, it.address, it.size,
                                    try_index=k if patient else None)
        if res == dynamixel_sdk.COMM_SUCCESS and (err & 0x7F):
            break   # the servo's complaint: asking again gets the same
        if data is None:
            continue
        value, at_s = int.from_bytes(data, "little", signed=signed), clock()
        if not confirm or (seen and _agree(seen[-1], value, drift_per_s * (at_s - seen_s))):
            return value
        seen.append(value)
        seen_s = at_s
    if len(seen) > 1:
        raise DriverError(f"{name}: servo ID {servo_id}: read {item}: no two of "
                          f"{CONFIRM_READS} answers agree ({', '.join(map(str, seen))})")
    if seen:
        raise DriverError(f"{name}: servo ID {servo_id}: read {item}: one answer ({seen[0]}) "
                          f"in {CONFIRM_READS} tries, none to confirm it: "
                          f"{result_text(packets, res, err)}")
    raise DriverError(f"{name}: servo ID {servo_id}: read {item}: "
                      f"{result_text(packets, res, err)}")

