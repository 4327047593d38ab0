"""A scripted hand for the virtual bus: it moves the arm's joints the way a person's hand
moves a limp arm while it is taught by demonstration.

A :class:`ScriptedHand` is a :class:`drivers.virtual.Plant`: coupled to a
:class:`~drivers.virtual.VirtualBus` (:func:`attach_hand`), it sets the coupled servos'
present position and velocity at every instruction the bus handles, from a script of time
(a sampler such as ``planner.clip_motion(clip, arm).sample``, or :func:`sway` for the demo),
or holds a pose given by :meth:`ScriptedHand.hold`. The hand ignores the servos' goals: it
is stronger than any holding torque, which is why a take is recorded with torque off.
"""

from __future__ import annotations

import math

import numpy as np

from inbetween.drivers.errors import DriverError
from inbetween.models import HardwareMap
from inbetween.planner import Arm
from inbetween.planner.trajectory import Sampler

from ._bus import VirtualBus
from ._port import VirtualSerial

__all__ = ["ScriptedHand", "attach_hand", "sway"]


class ScriptedHand:
    """Joints ``(n_joints,)`` that follow ``motion`` from the hand's start, or rest at ``rest_rad``.

    Args:
        rest_rad: where the hand holds the arm before a motion starts (rad, ``(n_joints,)``).
        motion: a :data:`~inbetween.planner.trajectory.Sampler`; its time 0 is :attr:`start_s`.
        start_s: bus time (s) at which ``motion`` starts; None: the first time the bus
            advances the hand.
    Attributes:
        position_rad, velocity_rad_s, effort_nm: the joints now (what the bus reports).
        start_s: bus time of the motion's start (set on the first advance if not given).
        t_s: the last bus time the hand was advanced to.
    """

    def __init__(self, rest_rad: np.ndarray, motion: Sampler | None = None,
                 start_s: float | None = None) -> None:
        self.position_rad = np.array(rest_rad, dtype=float).reshape(-1)
        n = self.position_rad.shape[0]
        self.velocity_rad_s = np.zeros(n)
        self.effort_nm = np.zeros(n)
        self.motion = motion
        self.start_s = start_s
        self.t_s: float | None = None

    def hold(self, q_rad: np.ndarray) -> None:
        """Stop any motion and hold the joints at ``q_rad`` (rad, ``(n_joints,)``)."""
        q = np.array(q_rad, dtype=float).reshape(-1)
        if q.shape != self.position_rad.shape:
            raise DriverError(f"hand: a pose needs {self.position_rad.shape[0]} joint angles, "
                              f"got {q.shape[0]}")
        self.motion = None
        self.position_rad = q
        self.velocity_rad_s = np.zeros_like(q)

    def follow(self, motion: Sampler, start_s: float) -> None:
        """Follow ``motion`` from bus time ``start_s``."""
        self.motion, self.start_s = motion, start_s

    def advance(self, t_s: float, goal_rad: np.ndarray) -> None:
        """Move to bus time ``t_s``; ``goal_rad`` (the servos' goals) is ignored."""
        self.t_s = t_s
        if self.motion is None:
            return
        if self.start_s is None:
            self.start_s = t_s
        q, qd, _ = self.motion(np.array([t_s - self.start_s]))
        self.position_rad = np.array(q, dtype=float).reshape(-1)
        self.velocity_rad_s = np.array(qd, dtype=float).reshape(-1)


def attach_hand(bus: VirtualBus | VirtualSerial, hardware: HardwareMap, arm: Arm,
                hand: ScriptedHand) -> None:
    """Couple ``hand`` to the servos of ``hardware`` (a ``HardwareMap``) on ``bus`` (a
    ``VirtualBus``, or a ``VirtualSerial`` whose ``bus`` it is), in ``arm.joint_names`` order.

    Args:
        bus: the virtual bus, or a port onto it.
        hardware: the hardware map naming each joint's servo.
        arm: the arm (its joint names, in the order of the hand's ``(n_joints,)`` arrays).
        hand: the hand; it replaces any plant coupled before.
    """
    target = bus.bus if isinstance(bus, VirtualSerial) else bus
    by_joint = {s.joint: s for s in hardware.servos}
    missing = [j for j in arm.joint_names if j not in by_joint]
    if missing:
        raise DriverError(f"hand: the hardware map has no servo for joint(s) {', '.join(missing)}")
    if hand.position_rad.shape[0] != len(arm.joint_names):
        raise DriverError(f"hand: {hand.position_rad.shape[0]} joints for an arm of "
                          f"{len(arm.joint_names)}")
    target.couple(hand, {by_joint[j].id: (k, by_joint[j]) for k, j in enumerate(arm.joint_names)})


def sway(arm: Arm, *, period_s: float = 4.0, amplitude_rad: float = 0.35) -> Sampler:
    """The demo's hand motion: every joint swings about the arm's home pose,
    ``q_j(t) = home_j + a_j·sin(2πt/T + φ_j)·s(t)``, with ``φ_j = j·π/3``, ``a_j`` at most
    ``amplitude_rad`` and 80 % of the room to the nearer limit, and ``s(t)`` a smoothstep
    ramp over the first second so the hand starts from rest at home (its acceleration steps
    where the ramp ends, at t = 1 s).

    Args:
        arm: the arm (home pose and joint limits, rad).
        period_s: the swing's period, s.
        amplitude_rad: the largest swing about home, rad.

    Returns:
        A :data:`~inbetween.planner.trajectory.Sampler` (exact positions, rad, velocities,
        rad/s, and accelerations, rad/s², each ``(n_times, n_joints)``).
    """
    home = np.asarray(arm.home, dtype=float)
    room = np.minimum(home - np.asarray(arm.lower), np.asarray(arm.upper) - home)
    amp = np.minimum(amplitude_rad, 0.8 * np.maximum(room, 0.0))
    phase = np.arange(home.shape[0]) * math.pi / 3.0
    w = 2.0 * math.pi / period_s

    def sample(t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.maximum(np.asarray(t_s, dtype=float).reshape(-1, 1), 0.0)
        u = np.minimum(t, 1.0)
        moving = t < 1.0
        ramp = u * u * (3.0 - 2.0 * u)
        dramp = np.where(moving, 6.0 * u * (1.0 - u), 0.0)
        ddramp = np.where(moving, 6.0 - 12.0 * u, 0.0)
        s, c = np.sin(w * t + phase), np.cos(w * t + phase)
        q = home + amp * s * ramp
        qd = amp * (w * c * ramp + s * dramp)
        qdd = amp * (-w * w * s * ramp + 2.0 * w * c * dramp + s * ddramp)
        return q, qd, qdd

    return sample
