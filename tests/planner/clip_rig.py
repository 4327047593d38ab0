"""Shared pieces of the planner's clip tests: small arms, clips from TOML text, and checks
of a motion's derivatives and continuity."""

from __future__ import annotations

import numpy as np

from inbetween.planner.arm import Arm
from inbetween.planner.clipfile import loads_clip
from inbetween.planner.keyframes import Clip

#: three joints at ±2 rad, home (0, 0.1, 0): the arm of the keys-and-easing tests
TEST3 = Arm.from_limits("test3", ["a", "b", "c"], [-2.0, -2.0, -2.0], [2.0, 2.0, 2.0],
                        home=[0.0, 0.1, 0.0])

#: three joints at ±3 rad, home (0.1, −0.2, 0.3): the arm of the blending tests
ARM3 = Arm.from_limits("arm3", ("a", "b", "c"), [-3, -3, -3], [3, 3, 3], home=[0.1, -0.2, 0.3])


def clip(body: str, **header) -> Clip:
    """A clip for ``test3`` at 200 fps from the TOML ``body`` (tracks), source ``t.toml``."""
    head = {"arm": '"test3"', "fps": 200, **header}
    text = "".join(f"{k} = {v}\n" for k, v in head.items()) + body
    return loads_clip(text, source="t.toml")


REACH_LOOK = """
arm = "arm3"
duration_s = 4

[poses.reach]
a = 40
b = -30

[poses.look]
b = 20
c = 60

[weights.reach]
keys = [[0, 0], { t = 1, w = 1, ease = "smoothstep" }, [3, 0]]

[weights.look]
mode = "bezier"
keys = [[0, 0], [2, 0.5], [4, 1]]

[tracks.c_free]
keys = [[0, 0], [1, 10]]
"""


def reach_look_clip() -> Clip:
    """Two poses with animated weights on ``arm3`` (``REACH_LOOK`` without its free track)."""
    return loads_clip(REACH_LOOK.replace("[tracks.c_free]\nkeys = [[0, 0], [1, 10]]\n", ""),
                      source="rl.toml")


def fd_check(motion, t, h=1e-5, rtol=1e-4, atol=1e-6):
    """Velocity and acceleration of ``motion`` against central differences of its lower order."""
    q, qd, qdd = motion.sample(t)
    qp, qdp, _ = motion.sample(t + h)
    qm, qdm, _ = motion.sample(t - h)
    np.testing.assert_allclose(qd, (qp - qm) / (2 * h), rtol=rtol, atol=atol)
    np.testing.assert_allclose(qdd, (qdp - qdm) / (2 * h), rtol=rtol, atol=atol * 100)


def assert_continuous(motion, t_join, eps=1e-7, c0=1e-5, c1=1e-4):
    """Position and velocity on either side of ``t_join`` agree."""
    q, qd, _ = motion.sample(np.array([t_join - eps, t_join + eps]))
    assert np.abs(q[1] - q[0]).max() < c0, (t_join, q)
    assert np.abs(qd[1] - qd[0]).max() < c1, (t_join, qd)
