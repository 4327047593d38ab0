"""planner.arm.Arm: defaults for what an arm does not say, validation with messages naming
the arm and the joint, read-only copies of the arrays it is given, index()."""

from __future__ import annotations

import math

import numpy as np
import pytest

from inbetween.planner.arm import Arm
from inbetween.planner.errors import PlannerError


def test_defaults_fill_what_the_arm_does_not_say():
    arm = Arm("two", ("a", "b"), lower=None, upper=[1.0, 2.0])
    assert arm.n_joints == 2 and arm.chain is None and arm.mjcf_path is None and arm.ee is None
    np.testing.assert_array_equal(arm.lower, [-math.pi, -math.pi])
    np.testing.assert_array_equal(arm.upper, [1.0, 2.0])
    np.testing.assert_array_equal(arm.home, [0.0, 0.0])
    for limit in (arm.velocity_limit, arm.acceleration_limit, arm.effort_limit):
        assert limit.shape == (2,) and np.all(np.isposinf(limit))


def test_from_limits_passes_the_other_limits_through():
    arm = Arm.from_limits("t", ["a", "b", "c"], [-1, -1, -1], [1, 1, 1], home=[0.1, 0.2, 0.3],
                          velocity_limit=[2.0, 3.0, 4.0])
    assert arm.joint_names == ("a", "b", "c")
    np.testing.assert_array_equal(arm.home, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(arm.velocity_limit, [2.0, 3.0, 4.0])
    assert arm.lower.dtype == float


def test_arrays_are_copied_and_read_only():
    lower = np.array([-1.0, -2.0])
    home = [0.5, 0.0]
    arm = Arm.from_limits("t", ["a", "b"], lower, [1.0, 2.0], home=home)
    lower[0] = 9.0
    home[0] = 9.0
    assert arm.lower[0] == -1.0 and arm.home[0] == 0.5  # the caller's edits do not reach it
    for values in (arm.lower, arm.upper, arm.home, arm.velocity_limit):
        assert not values.flags.writeable
        with pytest.raises(ValueError):
            values[0] = 0.0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"joint_names": ("a", "a")}, r"arm t: joint names repeat: \('a', 'a'\)"),
        ({"lower": [0.0, 2.0]}, "arm t: joint b has lower limit 2 rad above its upper limit 1 rad"),
        ({"lower": [0.0, math.nan]}, "arm t: joint b has lower limit nan rad above"),
        ({"upper": [1.0, 1.0, 1.0]}, "expected 2 values, one per joint, got 3"),
        ({"home": [0.0]}, "expected 2 values, one per joint, got 1"),
    ],
)
def test_bad_arms_are_refused_naming_the_joint(kwargs, message):
    fields = {"name": "t", "joint_names": ("a", "b"), "lower": [-1.0, -1.0], "upper": [1.0, 1.0],
              **kwargs}
    with pytest.raises(PlannerError, match=message):
        Arm(**fields)


def test_index_names_the_joints_when_one_is_missing():
    arm = Arm.from_limits("t", ["a", "b"], [-1, -1], [1, 1])
    assert arm.index("b") == 1
    with pytest.raises(PlannerError, match="arm t has no joint 'z'; its joints are a, b"):
        arm.index("z")
