"""The SDK's serial port, opened robustly, and single-item reads and writes with retries.

:class:`SdkPort` is ``dynamixel_sdk.PortHandler`` with a read deadline that a busy machine
cannot fool; :class:`GivenSerialPort` talks through a pyserial-like object it is handed (a
:class:`SerialLike`, e.g. the virtual bus's ``VirtualSerial``) instead of opening a device.
:func:`open_port` sets the SDK's latency allowance and opens either at a baud rate;
:func:`set_low_latency` asks the serial port for low-latency mode. :func:`read_item` /
:func:`write_item` reach one control-table item of one servo, asking again when a reply is
lost.
"""

from __future__ import annotations

import time
from typing import Protocol

import dynamixel_sdk
import dynamixel_sdk.port_handler as _sdk_port

from inbetween.drivers.errors import DriverError

from ._control_table import ControlTable
from ._sync_read import result_text

__all__ = [
    "TRIES",
    "GivenSerialPort",
    "SdkPort",
    "SerialLike",
    "new_port",
    "open_port",
    "port_label",
    "read_item",
    "set_latency_timer",
    "set_low_latency",
    "write_item",
]

TRIES = 3  # setup reads/writes and pings: a lost reply is asked again before giving up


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
    """The SDK's ``PortHandler`` with its read deadline made robust to a busy machine.

    The SDK's receive loop reads what has arrived and, when that is short of a packet,
    asks whether the deadline has passed. A process descheduled between the two (a few
    milliseconds on a loaded machine: more than the 2·LATENCY_TIMER + 2 ms allowance at a
    1 ms latency timer) finds the deadline passed while the rest of the reply already sits
    in the input buffer, and reports a timeout or a "corrupt" (partial) packet that was
    never lost. Here a deadline that has passed while bytes are waiting is not a timeout
    yet: the loop reads them first (at most ``_GRACE_READS`` times per packet). The clock is
    ``time.monotonic`` (the SDK's ``time.time`` jumps with the wall clock).
    """

    _GRACE_READS = 64

    def setPacketTimeout(self, packet_length: int) -> None:  # noqa: N802 (the SDK's name)
        self._grace = 0
        super().setPacketTimeout(packet_length)

    def setPacketTimeoutMillis(self, msec: float) -> None:  # noqa: N802
        self._grace = 0
        super().setPacketTimeoutMillis(msec)

    def isPacketTimeout(self) -> bool:  # noqa: N802
        timeout = self.packet_timeout
        if not super().isPacketTimeout():
            return False
        grace = getattr(self, "_grace", 0)
        try:
            waiting = self.getBytesAvailable() if self.ser is not None else 0
        except (OSError, ValueError):
            waiting = 0
        if waiting and grace < self._GRACE_READS:
            self._grace = grace + 1
            self.packet_timeout = timeout   # the SDK zeroes it on a timeout
            return False
        return True

    def getCurrentTime(self) -> float:  # noqa: N802
        return time.monotonic() * 1000.0   # ms, as the SDK's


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

    def setupPort(self, cflag_baud: int) -> bool:  # noqa: N802 (the SDK's name)
        self.ser = self._given
        try:
            self.ser.baudrate = self.baudrate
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


def write_item(ph: SdkPort, packets: dynamixel_sdk.PacketHandler, name: str, servo_id: int,
               table: ControlTable, item: str, value: int) -> None:
    """Write ``value`` (raw units; negative values wrap to the item's width) to one item of
    one servo; a lost status is asked again (``TRIES`` times), a servo's complaint is not.
    A DriverError names the port ``name``, the servo ID, the item and the value."""
    it = table.item(item)
    fn = {1: packets.write1ByteTxRx, 2: packets.write2ByteTxRx, 4: packets.write4ByteTxRx}[it.size]
    raw = int(value) & ((1 << (8 * it.size)) - 1)
    for _ in range(TRIES):
        res, err = fn(ph, servo_id, it.address, raw)
        if res == dynamixel_sdk.COMM_SUCCESS:
            break
    if res != dynamixel_sdk.COMM_SUCCESS or (err & 0x7F):
        raise DriverError(f"{name}: servo ID {servo_id}: write {item}={value}: "
                          f"{result_text(packets, res, err)}")


def read_item(ph: SdkPort, packets: dynamixel_sdk.PacketHandler, name: str, servo_id: int,
              table: ControlTable, item: str, signed: bool = False) -> int:
    """Read one item of one servo (raw units, two's complement when ``signed``), asked
    ``TRIES`` times; a DriverError names the port ``name``, the servo ID and the item."""
    it = table.item(item)
    fn = {1: packets.read1ByteTxRx, 2: packets.read2ByteTxRx, 4: packets.read4ByteTxRx}[it.size]
    for _ in range(TRIES):
        value, res, err = fn(ph, servo_id, it.address)
        if res == dynamixel_sdk.COMM_SUCCESS:
            break
    if res != dynamixel_sdk.COMM_SUCCESS or (err & 0x7F):
        raise DriverError(f"{name}: servo ID {servo_id}: read {item}: "
                          f"{result_text(packets, res, err)}")
    if signed and value >= 1 << (8 * it.size - 1):
        value -= 1 << (8 * it.size)
    return int(value)
