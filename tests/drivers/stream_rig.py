"""A desk6 arm on the virtual bus with a tapped serial port, for the driver and stream tests.

The bus keeps the emulator's truth: every reply its servos meant to send, per instruction,
before any reply fault (:class:`TruthBus`); :func:`check_readings` wraps the arm's
``read_state`` so that a test can compare every reading it was given with the replies of the
very request it answered, and :func:`assert_goals_safe` checks every goal on the wire.
:class:`SimClock` and :class:`SimSerial` run the driver and the stream in simulated time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from inbetween.drivers.dynamixel import (
    DriverConfig,
    DynamixelArm,
    Feedback,
    Inst,
    Packet,
    PacketParser,
)
from inbetween.drivers.virtual import Fault, VirtualBus, VirtualSerial, VirtualServo
from inbetween.models import load_arm, load_hardware_map

BAUD_1M = 3  # Baud Rate item value for 1 Mbps
PRESENT_POSITION = 132


class SimClock:
    """Simulated time, s: each look at it takes ``tick_s`` (so a loop that waits on it
    ends), a sleep takes exactly what it is asked."""

    def __init__(self, t0: float = 1000.0, tick_s: float = 1e-6) -> None:
        self.t, self.tick_s = t0, tick_s

    def __call__(self) -> float:
        self.t += self.tick_s
        return self.t

    def sleep(self, s: float) -> None:
        self.t += max(0.0, s)


class TruthBus(VirtualBus):
    """A VirtualBus that keeps every reply its servos meant to send, by instruction number
    (``packets_seen`` when it was handled), before the reply faults touch it."""

    def __init__(self, *args, **kw) -> None:  # noqa: ANN002, ANN003
        self.truth: dict[int, list[bytes]] = {}
        super().__init__(*args, **kw)

    def reply(self, s, packet, now):  # noqa: ANN001, ANN201
        self.truth.setdefault(self.packets_seen, []).append(bytes(packet))
        super().reply(s, packet, now)

    def true_present_ticks(self, instruction: int, start: int, length: int,
                           at: int | None = None) -> dict[int, int]:
        """``{servo ID: Present Position}`` the servos answered instruction ``instruction``
        with: a Sync Read or Fast Sync Read of ``length`` bytes from address ``start``, the
        position at offset ``at`` of them (None: where Present Position is, a direct read)."""
        at = PRESENT_POSITION - start if at is None else at
        out = {}
        for raw in self.truth.get(instruction, []):
            (p,) = [e for e in PacketParser().feed(raw) if isinstance(e, Packet)]
            if p.id != 0xFE:
                out[p.id] = int.from_bytes(p.params[1 + at:5 + at], "little", signed=True)
                continue
            for k in range(0, len(p.params), length + 4):   # fast: ERR ID data CRC each
                data = p.params[k + 2:k + 2 + length]
                out[p.params[k + 1]] = int.from_bytes(data[at:at + 4], "little", signed=True)
        return out


class TapSerial(VirtualSerial):
    """A VirtualSerial that records every write with its bus time (``time.monotonic()``)."""

    def __init__(self, bus: VirtualBus, **kw) -> None:  # noqa: ANN003  (VirtualSerial's)
        super().__init__(bus, **kw)
        self.sent: list[tuple[float, bytes]] = []

    def write(self, data):  # noqa: ANN001, ANN201
        self.sent.append((self.bus.clock(), bytes(data)))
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
             servos: list[VirtualServo] | None = None, seed: int = 0,
             faults: list[Fault] | None = None, clock: SimClock | None = None,
             serial: type[TapSerial] | None = None,
             read_strategy: str | None = "indirect") -> Rig:
    """desk6 on a virtual bus at 1 Mbps; servos resting at ``start_rad`` (rad, (6,)).

    ``faults`` are on the bus from the start (prepare meets them too); with ``clock`` the
    bus, the driver and the stream run on it (a :class:`SimClock`; pass ``serial=SimSerial``
    so that waiting for a reply moves it on). ``read_strategy`` is the driver's where its
    config leaves it ``"auto"`` (None: auto, which picks Fast Sync Read of the indirect
    block on these servos): Sync Read by default, one frame per servo, so that a servo's
    reply faults hit that servo's frame (a Fast Sync Read's one combined frame meets only
    the faults of its first servo)."""
    hw = load_hardware_map("desk6")
    model_arm = load_arm("desk6")
    q = np.zeros(6) if start_rad is None else np.asarray(start_rad, dtype=float)
    if servos is None:
        servos = [VirtualServo(s.model, s.id, baud_index=BAUD_1M,
                               position_ticks=s.zero_ticks + s.direction * qi * 4096 / (2 * np.pi))
                  for s, qi in zip(hw.servos, q, strict=True)]
    bus = TruthBus(servos, wire_timing=wire_timing, seed=seed, clock=clock or time.monotonic)
    ser = (serial or TapSerial)(bus)
    for f in faults or ():
        bus.inject(f)
    kw = {"clock": clock, "sleep": clock.sleep} if clock is not None else {}
    config = config or DriverConfig()
    if config.read_strategy == "auto" and not config.fast_sync_read and read_strategy:
        config = replace(config, read_strategy=read_strategy)
    arm = DynamixelArm.from_hardware_map(hw, model_arm, ser, config, **kw)
    arm.open()
    if prepare:
        arm.prepare()
    return Rig(bus, ser, arm, model_arm, hw)


class SimSerial(TapSerial):
    """A TapSerial on a :class:`SimClock`: a read that finds nothing waits ``poll_s`` of
    simulated time (what a host polling the port would spend)."""

    poll_s = 20e-6

    def read(self, size: int = 1) -> bytes:
        data = super().read(size)
        if not data:
            self.bus.clock.sleep(self.poll_s)
        return data


def on_sim_clock(clock: SimClock, make_port: Callable[..., VirtualSerial]
                 ) -> Callable[..., SimSerial]:
    """``make_port`` (e.g. ``drivers.virtual.virtual_serial``) with its bus moved onto
    ``clock``: the clock first catches up with the bus's own time (its servos were set
    going on ``time.monotonic``, and the emulation never goes back), and the port is a
    :class:`SimSerial` onto that bus at the same baud. Pass ``clock`` and ``clock.sleep``
    to the driver too (``play(..., clock=, sleep=)``)."""

    def make(*args, **kw) -> SimSerial:  # noqa: ANN002, ANN003
        ser = make_port(*args, **kw)
        clock.t = max(clock.t, ser.bus.clock())
        ser.bus.clock = clock
        return SimSerial(ser.bus, port=ser.port, baudrate=ser.baudrate)

    return make


@dataclass
class ReadChecker:
    """Every Feedback the arm returned, with the instruction it answered."""

    rig: Rig
    reads: list[tuple[Feedback, int]] = field(default_factory=list)

    def accepted(self) -> int:
        """Readings accepted (servo × read) so far."""
        return sum(len(fb.ids) - len(fb.missing_ids) for fb, _ in self.reads)

    def wrong(self) -> list[str]:
        """Every accepted reading that differs from what the servo answered that request
        with, as ``"read k: servo ID i: reported t1 ticks, answered t2"``."""
        arm, bus = self.rig.arm, self.rig.bus
        out = []
        reader = arm._reader
        for r, (fb, instruction) in enumerate(self.reads):
            truth = bus.true_present_ticks(instruction, reader.start, reader.length,
                                           reader.block.slices["position"][0])
            reported = arm.goal_ticks(np.nan_to_num(fb.position_rad))
            for k, i in enumerate(fb.ids):
                if i in fb.missing_ids:
                    continue
                if i not in truth or truth[i] != reported[k]:
                    out.append(f"read {r}: servo ID {i}: reported {reported[k]} ticks, "
                               f"answered {truth.get(i)}")
        return out


def check_readings(rig: Rig) -> ReadChecker:
    """Wrap ``rig.arm.read_state`` so that each Feedback is kept with the number of the
    instruction (the Sync Read) it sent."""
    checker = ReadChecker(rig)
    original = rig.arm.read_state

    def read_state(check: bool = False) -> Feedback:
        fb = original(check=False)
        checker.reads.append((fb, rig.bus.packets_seen))
        if check and not fb.ok:
            raise AssertionError(fb.message(rig.arm.joint_names))
        return fb

    rig.arm.read_state = read_state
    return checker


def assert_goals_safe(rig: Rig, start_ticks: dict[int, int], slack_ticks: int = 2) -> int:
    """Every Sync Write of goals: the first within ``slack_ticks`` of where each servo
    rested (``start_ticks``), and no step between two faster than the joint's velocity
    limit allows in the time between them. Returns the goals checked."""
    writes = rig.ser.sync_writes()
    assert writes, "no goals were written"
    arm = rig.arm
    first = writes[0][1]
    for i, t in start_ticks.items():
        assert abs(first[i] - t) <= slack_ticks, (
            f"servo ID {i}: first goal {first[i]} ticks, it rests at {t}")
    t = np.array([w[0] for w in writes])
    q = np.array([[w[1][i] for i in arm.ids] for w in writes], dtype=float)
    allowed = (arm.velocity_limit * np.abs(arm._scale))[None, :] * np.diff(t)[:, None] \
        + slack_ticks
    steps = np.abs(np.diff(q, axis=0))
    bad = np.argwhere(steps > allowed)
    assert not len(bad), (f"goal jump at write {bad[0][0] + 1}, servo ID "
                          f"{arm.ids[bad[0][1]]}: {steps[tuple(bad[0])]:.0f} ticks")
    return q.size
