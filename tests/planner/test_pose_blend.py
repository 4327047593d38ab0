"""planner.pose_blend: q = rest + Σ w_i (pose_i − rest) from a clip's poses and weights and
from plain dicts; derivatives against finite differences; errors; the blend example."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from clip_rig import ARM3 as ARM
from clip_rig import fd_check, reach_look_clip

from inbetween.planner.blend import ramp
from inbetween.planner.errors import PlannerError
from inbetween.planner.keycurves import joint_track_curve
from inbetween.planner.pipeline import clip_motion, plan
from inbetween.planner.pose_blend import clip_pose_blend, pose_blend


def test_pose_blend_is_the_blend_shape_sum():
    clip = reach_look_clip()
    motion = clip_motion(clip, ARM)
    t = np.linspace(0, 4, 81)
    q, qd, qdd = motion.sample(t)
    w_reach = plan(clip.with_tracks(()), ARM)  # a clip of weights alone plans too
    assert w_reach.q.shape[1] == 3
    rest = ARM.home
    reach = np.radians([40, -30, 0]) + np.array([0, 0, rest[2]])  # c not in reach: rest
    look = np.array([rest[0], *np.radians([20, 60])])
    blend = clip_pose_blend(clip, rest, ARM.joint_names)
    assert blend.joint_names == ("a", "b", "c") and blend.pose_names == ("reach", "look")
    wr = [f.__self__ for f in blend.weights]  # the TrackCurves of the weights
    w1 = wr[0].sample(t)[0][:, 0]
    w2 = wr[1].sample(t)[0][:, 0]
    expected = rest + w1[:, None] * (reach - rest) + w2[:, None] * (look - rest)
    np.testing.assert_allclose(q, expected, atol=1e-12)
    # Key values where both weights are known: t=1 reach fully, look at 0.25·… (bezier).
    at1 = motion.sample(np.array([1.0]))[0][0]
    assert at1[0] == pytest.approx(math.radians(40))
    fd_check(motion, np.linspace(0.05, 3.95, 60))
    assert np.isfinite(qd).all() and np.isfinite(qdd).all()



def test_pose_blend_function_and_its_errors():
    fade = ramp(0.0, 1.0)
    blend = pose_blend({"x": 0.5, "y": 0.0}, {"up": {"x": 1.5}}, {"up": fade},
                       joint_names=("x", "y"), duration_s=1.0)
    q, qd, _ = blend.sample(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(q[:, 0], [0.5, 1.0, 1.5])
    np.testing.assert_allclose(q[:, 1], 0.0)
    assert qd[1, 0] == pytest.approx(1.0 * 30 * 0.25**2)  # smootherstep' (1/2) = 30/16
    fd_check(blend, np.linspace(0.01, 0.99, 30))
    cases = [
        (({"x": 0}, {"up": {"x": 1}}, {"up": fade}), "rest pose has no joint 'y'"),
        (([0, 0, 0], {"up": {"x": 1}}, {"up": fade}), "rest has 3 angles for 2 joints"),
        (([0, 0], {"up": {"x": 1}}, {"down": fade, "up": fade}), "weight 'down' names no pose"),
        (([0, 0], {"up": {"x": 1}, "dn": {"y": 1}}, {"up": fade}), "pose 'dn' has no weight"),
        (([0, 0], {"up": {"z": 1}}, {"up": fade}), "names joint 'z'"),
        (([0, 0], {"up": {"x": math.nan}}, {"up": fade}), "joint x: nan is not finite"),
        (([0, 0], {}, {}), "no poses"),
    ]
    for args, message in cases:
        with pytest.raises(PlannerError, match=message):
            pose_blend(*args, joint_names=("x", "y"), duration_s=1.0)



def test_example_values_on_desk6():
    from inbetween.models import load_arm
    from inbetween.planner.clipfile import load_clip

    clip = load_clip(Path(__file__).resolve().parents[2] / "examples" / "blend.toml")
    arm = load_arm("desk6")
    q = clip_motion(clip, arm).sample(np.array([0.0, 3.5]))[0]
    np.testing.assert_allclose(q[0], arm.home, atol=1e-12)
    # Both weights are 1 at 3.5 s: the poses' deltas add on the home pose (wrist_pitch is
    # in both); tool_roll follows its own track.
    expected = np.radians([45, 55, 30, 0, 90 + (60 - 90) + (105 - 90), 0])
    np.testing.assert_allclose(q[1, :5], expected[:5], atol=1e-12)
    tool = next(t for t in clip.tracks if t.joint == "tool_roll")
    assert q[1, 5] == pytest.approx(joint_track_curve(clip, tool).sample(np.array([3.5]))[0][0, 0])
