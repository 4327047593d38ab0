"""A desk6 arm on the virtual bus with a tapped serial port, for the driver and stream tests."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from inbetween.drivers.dynamixel import DriverConfig, DynamixelArm, Inst, Packet, PacketParser
from inbetween.drivers.virtual import Fault, VirtualBus, VirtualSerial, VirtualServo
from inbetween.models import load_arm, load_hardware_map

BAUD_1M = 3  # Baud Rate item value for 1 Mbps


class TapSerial(VirtualSerial):
    """A VirtualSerial that records every write with its ``time.monotonic()``."""

    def __init__(self, bus: VirtualBus) -> None:
        super().__init__(bus)
        self.sent: list[tuple[float, bytes]] = []

    def write(self, data):  # noqa: ANN001, ANN201
        self.sent.append((time.monotonic(), bytes(data)))
        return super().write(data)

    def packets(self) -> list[tuple[float, Packet]]:
        """Every instruction the host sent, decoded, with its send time."""
        out = []
        for t, data in self.sent:
            out += [(t, p) for p in PacketParser().feed(data) if isinstance(p, Packet)]
        return out

    def sync_writes(self) -> list[tuple[float, dict[int, int]]]:
        """Each Sync Write of 4-byte Goal Position (116) as ``(time, {id: ticks})``."""
        out = []
        for t, p in self.packets():
            if p.instruction != Inst.SYNC_WRITE:
                continue
            addr, length = p.params[0] | p.params[1] << 8, p.params[2] | p.params[3] << 8
            assert (addr, length) == (116, 4)
            body = p.params[4:]
            out.append((t, {body[k]: int.from_bytes(body[k + 1:k + 5], "little", signed=True)
                            for k in range(0, len(body), 5)}))
        return out


@dataclass
class Rig:
    bus: VirtualBus
    ser: TapSerial
    arm: DynamixelArm
    model_arm: object
    hardware: object

    def fault_soon(self, kind: str, servo_id: int, after: int = 20, **kw) -> None:  # noqa: ANN003
        """Inject a fault that starts ``after`` instruction packets from now."""
        self.bus.inject(Fault(kind, servo_id=servo_id,
                              after_packets=self.bus.packets_seen + after, **kw))


def make_rig(start_rad: np.ndarray | None = None, *, wire_timing: bool = False,
             config: DriverConfig | None = None, prepare: bool = True,
             servos: list[VirtualServo] | None = None) -> Rig:
    """desk6 on a virtual bus at 1 Mbps; servos resting at ``start_rad`` (rad, (6,))."""
    hw = load_hardware_map("desk6")
    model_arm = load_arm("desk6")
    q = np.zeros(6) if start_rad is None else np.asarray(start_rad, dtype=float)
    if servos is None:
        servos = [VirtualServo(s.model, s.id, baud_index=BAUD_1M,
                               position_ticks=s.zero_ticks + s.direction * qi * 4096 / (2 * np.pi))
                  for s, qi in zip(hw.servos, q, strict=True)]
    bus = VirtualBus(servos, wire_timing=wire_timing)
    ser = TapSerial(bus)
    arm = DynamixelArm.from_hardware_map(hw, model_arm, ser, config or DriverConfig())
    arm.open()
    if prepare:
        arm.prepare()
    return Rig(bus, ser, arm, model_arm, hw)
