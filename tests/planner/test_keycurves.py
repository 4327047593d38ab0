"""planner.keycurves: per-key easing and ease spans become one time warp per track (at rest
at eased keys, continuous where easing meets an uneased neighbour, no overlaps, spans on
keys), and key marks say when the motion passes each key."""

from __future__ import annotations

import numpy as np
import pytest
from clip_rig import TEST3 as ARM
from clip_rig import clip as _clip

from inbetween.planner.errors import PlannerError
from inbetween.planner.pipeline import clip_motion, plan


def test_easing_brings_the_joint_to_rest_at_both_keys_of_the_segment():
    clip = _clip("[tracks.a]\nkeys = [[0, 0], { t = 1, deg = 40, ease = \"smoothstep\" }, [2, 0]]\n")
    _, qd, _ = clip_motion(clip, ARM).sample(np.array([1.0, 2.0 - 1e-12]))
    np.testing.assert_allclose(qd[:, 0], 0.0, atol=1e-9)



def test_overlapping_easing_is_an_error():
    clip = _clip('[tracks.a]\nkeys = [[0, 0], { t = 1, deg = 10, ease = "quad_in" }, [2, 0]]\n'
                 'spans = [{ from = 0.5, to = 1.5, ease = "smoothstep" }]\n')
    with pytest.raises(PlannerError, match="overlaps"):
        plan(clip, ARM)



@pytest.mark.parametrize("ease", ["smoothstep", "quad_in", "quad_out", "cubic_in_out", "sine_in", "expo_out"])
def test_velocity_is_continuous_where_easing_meets_an_uneased_neighbour(ease):
    clip = _clip(f'[tracks.a]\nkeys = [[0, 0], [0.6, 30], {{ t = 1.2, deg = 50, ease = "{ease}" }}, [2, 90], [2.5, 60]]\n')
    motion = clip_motion(clip, ARM)
    for key_s in (1.2, 2.0):
        _, qd, _ = motion.sample(np.array([key_s - 1e-9, key_s + 1e-9]))
        assert qd[0, 0] == pytest.approx(qd[1, 0], abs=1e-6)



def test_a_span_must_start_and_end_at_keys():
    clip = _clip('[tracks.a]\nkeys = [[0, 0], [1, 10], [2, 0]]\nspans = [{ from = 0.5, to = 2, ease = "smoothstep" }]\n')
    with pytest.raises(PlannerError, match="must start and end at key times; there is no key at 0.5 s"):
        plan(clip, ARM)



def test_key_marks_say_when_the_motion_passes_keys_inside_an_eased_span():
    from inbetween.planner.keycurves import key_marks

    clip = _clip('[tracks.a]\nkeys = [[0, 0], [1, 20], [2, -20], [3, 0]]\nspans = [{ from = 0, to = 3, ease = "smoothstep" }]\n')
    times, values = key_marks(clip)["a"]
    q, _, _ = clip_motion(clip, ARM).sample(times)
    np.testing.assert_allclose(q[:, 0], values, atol=1e-6)
    assert times[0] == 0 and times[-1] == 3 and times[1] > 1.0  # the slow start reaches key 1 later
