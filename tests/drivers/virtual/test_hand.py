"""drivers.virtual._hand: the scripted hand moves limp servos on the virtual bus to the pose it holds
(to within half a tick), and sway stays inside the limits, starts at rest at home, and its
velocity is the derivative of its position."""

from __future__ import annotations

import numpy as np
import pytest
from record_rig import TICK_RAD, rig

from inbetween.drivers.errors import DriverError
from inbetween.drivers.virtual import sway


def test_hand_moves_limp_servos_and_sway_stays_inside_the_limits(desk6):
    arm, _ = desk6
    motion = sway(arm, period_s=2.0)
    t = np.linspace(0, 6, 6001)
    q, qd, qdd = motion(t)
    assert np.all(q >= arm.lower) and np.all(q <= arm.upper)
    np.testing.assert_allclose(q[0], arm.home)  # starts from rest at home
    np.testing.assert_allclose(qd[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(qd[1:-1], np.gradient(q, t, axis=0)[1:-1], atol=1e-3)
    # the smoothstep ramp's acceleration steps where it ends (t = 1 s): compare elsewhere
    smooth = np.abs(t - 1.0) > 2.5e-3
    smooth[[0, -1]] = False
    np.testing.assert_allclose(qdd[smooth], np.gradient(qd, t, axis=0)[smooth], atol=1e-2)
    bus, hand, drv = rig(desk6)
    pose = arm.home + np.array([0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    hand.hold(pose)
    fb = drv.read_state(check=True)
    assert np.max(np.abs(fb.position_rad - pose)) <= TICK_RAD / 2 + 1e-12
    with pytest.raises(DriverError, match="6 joint angles"):
        hand.hold(np.zeros(4))
