"""Ports onto a :class:`drivers.virtual.VirtualBus`: in-process or a pseudo-terminal.

* :class:`VirtualSerial` has the part of pyserial's ``Serial`` API that
  ``dynamixel_sdk.PortHandler`` uses; :func:`attach` plugs it into a ``PortHandler``
  without a tty.
* :func:`serve_pty` opens a pseudo-terminal in raw mode and serves the bus on it from a
  thread: any program that opens the slave path by name (the SDK's own
  ``PortHandler(path)``, a terminal tool) talks to the virtual servos.
"""

from __future__ import annotations

import os
import select
import threading
import tty
from collections.abc import Callable

import dynamixel_sdk
import numpy as np

from inbetween.drivers.dynamixel import baud_index, ticks_from_rad
from inbetween.drivers.errors import DriverError
from inbetween.drivers.sim import SimPlant
from inbetween.models import HardwareMap
from inbetween.planner import Arm

from ._bus import VirtualBus
from ._servo import VirtualServo

__all__ = ["VirtualSerial", "attach", "serve_pty"]


class VirtualSerial:
    """A pyserial-like port whose other end is ``bus``.

    ``baudrate`` is the host's baud: setting it tells the bus (servos at another Baud
    Rate item hear nothing). ``timeout`` is accepted and ignored: reads never block,
    as with the SDK's ``timeout=0``.

    Args:
        bus: the virtual bus at the other end.
        port: the port's name (``port`` and ``name`` as pyserial has them).
        baudrate: the host's baud, bits per second; told to the bus at once.
    """

    def __init__(self, bus: VirtualBus, port: str = "virtual", baudrate: int = 1_000_000) -> None:
        self.bus = bus
        self.port = port
        self.name = port
        self.timeout: float | None = 0
        self.write_timeout: float | None = None
        self.bytesize = 8
        self.parity = "N"
        self.stopbits = 1
        self.is_open = True
        self._baudrate = baudrate
        bus.host_baud_bps = baudrate

    @property
    def baudrate(self) -> int:
        return self._baudrate

    @baudrate.setter
    def baudrate(self, value: int) -> None:
        self._baudrate = int(value)
        self.bus.host_baud_bps = int(value)

    def _check_open(self) -> None:
        if not self.is_open:
            raise DriverError(f"virtual port {self.port}: closed")

    def write(self, data: bytes | bytearray | list[int]) -> int:
        self._check_open()
        return self.bus.write(bytes(data))

    def read(self, size: int = 1) -> bytes:
        self._check_open()
        return self.bus.read(size)

    @property
    def in_waiting(self) -> int:
        return self.bus.in_waiting

    def reset_input_buffer(self) -> None:
        self.bus.reset_input()

    def reset_output_buffer(self) -> None:
        pass  # writes are delivered at once

    def flush(self) -> None:
        pass

    def open(self) -> None:
        self.is_open = True

    def close(self) -> None:
        self.is_open = False


def attach(port_handler: dynamixel_sdk.PortHandler,
           bus_or_serial: VirtualBus | VirtualSerial) -> dynamixel_sdk.PortHandler:
    """Make a ``dynamixel_sdk.PortHandler`` talk to a virtual bus; returns the handler.

    Replaces its ``setupPort`` (which would open ``serial.Serial``) so that
    ``openPort()``/``setBaudRate()`` keep working: they set the baud and the SDK's
    per-byte transmit time from which its read timeouts are computed.

    Args:
        port_handler: the SDK's port, open or not; it is opened at its baud here.
        bus_or_serial: the bus (a :class:`VirtualSerial` named after the handler's port is
            made for it) or a port onto one.

    Returns:
        ``port_handler``, open onto the bus.
    """
    ser = bus_or_serial if isinstance(bus_or_serial, VirtualSerial) \
        else VirtualSerial(bus_or_serial, port=port_handler.getPortName() or "virtual")

    def setup_port(cflag_baud: int) -> bool:
        ser.baudrate = port_handler.baudrate
        ser.open()
        port_handler.ser = ser
        port_handler.is_open = True
        ser.reset_input_buffer()
        port_handler.tx_time_per_byte = (1000.0 / port_handler.baudrate) * 10.0
        return True

    port_handler.setupPort = setup_port
    setup_port(port_handler.baudrate)
    return port_handler


def serve_pty(bus: VirtualBus, *, poll_s: float = 0.0005) -> tuple[str, Callable[[], None]]:
    """Serve ``bus`` on a new pseudo-terminal; ``(slave path, stop)``.

    A daemon thread copies what the client writes into the bus and the bus's replies
    back. ``stop()`` ends the thread and closes the terminal. The host's baud is not
    visible through a pty, so every servo hears the client whatever its Baud Rate.

    Args:
        bus: the virtual bus to serve.
        poll_s: how long the thread waits for the client's bytes before it passes on
            the bus's replies, s.

    Returns:
        ``(slave path, stop)``: the path a client opens (``/dev/pts/…``) and the function
        that stops serving.
    """
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    bus.host_baud_bps = None
    stopping = threading.Event()

    def pump() -> None:
        while not stopping.is_set():
            try:
                readable, _, _ = select.select([master], [], [], poll_s)
            except (OSError, ValueError):
                return
            if readable:
                try:
                    data = os.read(master, 4096)
                except OSError:   # no client has the slave open right now
                    data = b""
                    stopping.wait(poll_s)
                if data:
                    bus.write(data)
            waiting = bus.in_waiting
            if waiting:
                try:
                    os.write(master, bus.read(waiting))
                except OSError:
                    pass

    thread = threading.Thread(target=pump, name=f"virtual-bus {path}", daemon=True)
    thread.start()

    def stop() -> None:
        stopping.set()
        thread.join(timeout=1.0)
        for fd in (master, slave):
            try:
                os.close(fd)
            except OSError:
                pass

    return path, stop


def virtual_serial(hardware: HardwareMap, arm: Arm, *, baud: int = 1_000_000,
                   start_rad: np.ndarray | None = None, sim: bool = False,
                   wire_timing: bool = True) -> VirtualSerial:
    """A serial port onto a virtual bus with the servos of ``hardware`` (a HardwareMap).

    Args:
        hardware: ``models.load_hardware_map(...)``.
        arm: ``models.load_arm(...)`` (home pose; the MJCF for ``sim``).
        baud: bits per second of the host and the servos.
        start_rad: where the servos rest at power-on, rad, ``(n_joints,)`` (default home).
        sim: couple the bus to the MuJoCo arm (:class:`drivers.sim.SimPlant`).
        wire_timing: replies take their bytes' time on the wire (10 bits a byte at ``baud``).

    Returns:
        The port, at ``baud``; its ``bus`` is the :class:`~drivers.virtual.VirtualBus`.
    """
    index = baud_index(baud, "virtual bus")
    q = np.array(arm.home if start_rad is None else start_rad, dtype=float)
    by_joint = {s.joint: s for s in hardware.servos}
    specs = [by_joint[j] for j in arm.joint_names]
    servos = [VirtualServo(s.model, s.id, baud_index=index,
                           position_ticks=float(ticks_from_rad(s, qi)))
              for s, qi in zip(specs, q, strict=True)]
    bus = VirtualBus(servos, wire_timing=wire_timing)
    if sim:
        bus.couple(SimPlant(arm, q0=q), {s.id: (j, s) for j, s in enumerate(specs)})
    return VirtualSerial(bus, port="virtual", baudrate=baud)
