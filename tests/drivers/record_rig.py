"""desk6 on the virtual bus with a scripted hand coupled to it: the rig of the recording
tests (``test_record.py``, ``test_record_poses.py``)."""

from __future__ import annotations

import math

from stream_rig import SimClock, on_sim_clock

from inbetween.drivers.dynamixel import DriverConfig, DynamixelArm
from inbetween.drivers.virtual import ScriptedHand, attach_hand, virtual_serial

TICK_RAD = 2 * math.pi / 4096


def rig(desk6, motion=None, *, start_rad=None, sim_clock=False):
    """desk6 on a virtual bus with a hand coupled to it; the arm opened, not prepared.
    ``sim_clock``: the bus, the hand and the driver (so a take, whose time is the arm's)
    run on a :class:`stream_rig.SimClock`, so that a busy machine changes nothing."""
    arm, hw = desk6
    clock = SimClock() if sim_clock else None
    make = on_sim_clock(clock, virtual_serial) if sim_clock else virtual_serial
    ser = make(hw, arm, start_rad=start_rad)
    hand = ScriptedHand(arm.home if start_rad is None else start_rad)
    attach_hand(ser, hw, arm, hand)
    # A 10 ms latency allowance (the SDK's default is 16): a loaded test host that pauses
    # the process between two reads of a reply must not look like a silent servo.
    # Sync Read of the indirect block: a servo's reply faults hit its own frame (a Fast Sync
    # Read's combined frame meets only its first servo's).
    kw = {"clock": clock, "sleep": clock.sleep} if sim_clock else {}
    drv = DynamixelArm.from_hardware_map(hw, arm, ser, DriverConfig(latency_timer_ms=10.0,
                                                                    read_strategy="indirect"),
                                         **kw)
    drv.open()
    if motion is not None:
        hand.follow(motion, ser.bus.clock())
    return ser.bus, hand, drv

