"""planner.easing: end conditions, derivatives, monotonicity, time warps and the chain rule."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from inbetween.planner.curves import build_curve
from inbetween.planner.easing import EASINGS, TimeWarp, apply_chain_rule, ease
from inbetween.planner.errors import PlannerError

E, S = 10 * np.log(2.0), 1 / 1023.0  # expo: e = (exp(E·u) − 1)·S
PI2, PI24 = np.pi / 2, np.pi**2 / 4


def _ends_table() -> dict[str, tuple[float, float, float, float]]:
    """name → (e'(0), e'(1), e''(0), e''(1)), written out from the formulas."""
    table = {
        "linear": (1, 1, 0, 0),
        "smoothstep": (0, 0, 6, -6),
        "smootherstep": (0, 0, 0, 0),
        "sine_in": (0, PI2, PI24, 0),
        "sine_out": (PI2, 0, 0, -PI24),
        "sine_in_out": (0, 0, 2 * PI24, -2 * PI24),
        "expo_in": (E * S, E * 1024 * S, E**2 * S, E**2 * 1024 * S),
        "expo_out": (E * 1024 * S, E * S, -(E**2) * 1024 * S, -(E**2) * S),
        "expo_in_out": (E * S, E * S, 2 * E**2 * S, -2 * E**2 * S),
    }
    for name, p in (("quad", 2), ("cubic", 3), ("quart", 4), ("quint", 5)):
        acc0 = 2.0 if p == 2 else 0.0
        table[f"{name}_in"] = (0, p, acc0, p * (p - 1))
        table[f"{name}_out"] = (p, 0, -p * (p - 1), -acc0)
        table[f"{name}_in_out"] = (0, 0, 2 * acc0, -2 * acc0)
    return table


ENDS = _ends_table()


def test_every_easing_has_an_end_table_entry_and_no_circ():
    assert set(ENDS) == set(EASINGS)
    assert not any(name.startswith("circ") for name in EASINGS)


@pytest.mark.parametrize("name", sorted(EASINGS))
def test_end_conditions(name):
    e, d1, d2 = ease(name, np.array([0.0, 1.0]))
    np.testing.assert_allclose(e, [0.0, 1.0], rtol=0, atol=1e-15)
    v0, v1, a0, a1 = ENDS[name]
    np.testing.assert_allclose(d1, [v0, v1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(d2, [a0, a1], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", sorted(EASINGS))
def test_derivatives_agree_with_finite_differences(name):
    u = np.concatenate([np.linspace(0.02, 0.47, 40), np.linspace(0.53, 0.98, 40)])
    eps = 1e-6
    lo, hi, mid = ease(name, u - eps), ease(name, u + eps), ease(name, u)
    np.testing.assert_allclose((hi[0] - lo[0]) / (2 * eps), mid[1], rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose((hi[1] - lo[1]) / (2 * eps), mid[2], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("name", sorted(EASINGS))
def test_easings_are_monotone_maps_of_the_unit_interval(name):
    u = np.linspace(0.0, 1.0, 4001)
    e, d1, _ = ease(name, u)
    assert np.all(d1 >= 0) and np.all(np.diff(e) >= -1e-15)
    assert np.all((e >= -1e-15) & (e <= 1 + 1e-15))
    half = ease(name, np.array([np.nextafter(0.5, 0.0), 0.5]))  # in_out halves meet C1
    np.testing.assert_allclose(half[0][0], half[0][1], atol=1e-12)
    np.testing.assert_allclose(half[1][0], half[1][1], atol=1e-12)


def test_smooth_steps_are_the_textbook_polynomials():
    u = np.linspace(0, 1, 11)
    np.testing.assert_allclose(ease("smoothstep", u)[0], 3 * u**2 - 2 * u**3, atol=1e-15)
    np.testing.assert_allclose(
        ease("smootherstep", u)[0], 6 * u**5 - 15 * u**4 + 10 * u**3, atol=1e-15
    )
    np.testing.assert_allclose(ease("sine_in_out", u)[0], (1 - np.cos(np.pi * u)) / 2, atol=1e-15)


def test_unknown_easing_lists_the_known_ones():
    with pytest.raises(PlannerError, match="unknown easing 'circ_in'.*smoothstep"):
        ease("circ_in", np.zeros(1))


# --- time warps ---------------------------------------------------------------------------


def test_warp_is_identity_outside_spans_and_eases_inside():
    warp = TimeWarp([(1.0, 3.0, "smoothstep"), (3.0, 4.0, "quad_in"), (6.0, 7.0, "linear")])
    t = np.array([0.0, 1.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.5, 8.0])
    tw, w1, w2 = warp.apply(t)
    u = 0.75
    np.testing.assert_allclose(
        tw, [0.0, 1.0, 1 + 2 * (3 * u**2 - 2 * u**3), 3.0, 3.25, 4.0, 5.0, 6.5, 8.0], atol=1e-15
    )
    np.testing.assert_allclose(w1, [1, 0, 6 * u * (1 - u), 0, 1, 1, 1, 1, 1], atol=1e-15)
    np.testing.assert_allclose(w2, [0, 3, (6 - 12 * u) / 2, 2, 2, 0, 0, 0, 0], atol=1e-15)
    identity = TimeWarp(())
    np.testing.assert_array_equal(identity.apply(t)[0], t)


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(0.05, 2.0), st.floats(0.0, 1.0), st.sampled_from(sorted(EASINGS))),
             min_size=1, max_size=5)
)
def test_warps_are_continuous_monotone_and_stay_in_their_spans(parts):
    spans, t0 = [], 0.0
    for length, gap, name in parts:
        end = t0 + gap + length
        spans.append((t0 + gap, end, name))
        t0 = end  # the next span starts at this end exactly, not one rounding away
    warp = TimeWarp(spans)
    t = np.linspace(-0.5, t0 + 0.5, 5001)
    tw, w1, _ = warp.apply(t)
    assert np.all(np.diff(tw) >= -1e-12) and np.all(w1 >= 0)
    for a, b, _ in spans:
        inside = (t >= a) & (t < b)
        assert np.all((tw[inside] >= a - 1e-12) & (tw[inside] <= b + 1e-12))
        edge = warp.apply(np.array([a, np.nextafter(b, -np.inf), b]))[0]
        np.testing.assert_allclose(edge, [a, b, b], atol=1e-9)


@pytest.mark.parametrize(
    ("spans", "match"),
    [
        ([(0.0, 1.0, "smoothstep"), (0.5, 2.0, "linear")], "span 1: starts at 0.5 s, before span 0"),
        ([(2.0, 3.0, "linear"), (0.0, 1.0, "linear")], "span 1: starts at 0.0 s"),
        ([(1.0, 1.0, "linear")], "span 0: needs finite start < end"),
        ([(0.0, np.inf, "linear")], "span 0: needs finite"),
        ([(0.0, 1.0, "bounce")], "span 0: unknown easing 'bounce'"),
        ([(0.0, 1.0)], r"span 0: expected \(t_start_s, t_end_s, easing\)"),
    ],
)
def test_bad_spans_name_the_span(spans, match):
    with pytest.raises(PlannerError, match=match):
        TimeWarp(spans)


# --- the chain rule -------------------------------------------------------------------------


def test_chain_rule_matches_numerical_differentiation_of_the_composition():
    rng = np.random.default_rng(3)
    times = np.array([0.0, 0.7, 1.5, 2.0, 3.1])
    curve = build_curve(times, rng.normal(size=(5, 2)), ["bspline", "bspline", "hermite", "bezier"])
    warp = TimeWarp([(0.0, 1.5, "sine_in_out"), (1.5, 2.0, "cubic_out"), (2.2, 3.1, "expo_in")])
    t = np.linspace(0.01, 3.09, 400)
    t = t[np.min(np.abs(t[:, None] - np.array([0.75, 1.5, 2.0, 2.2])), axis=1) > 1e-3]
    value, vel, acc = apply_chain_rule(curve.evaluate, warp, t)
    eps = 1e-6
    lo = apply_chain_rule(curve.evaluate, warp, t - eps)
    hi = apply_chain_rule(curve.evaluate, warp, t + eps)
    np.testing.assert_allclose(value, curve.evaluate(warp.apply(t)[0], 0)[0], atol=0)
    np.testing.assert_allclose((hi[0] - lo[0]) / (2 * eps), vel, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose((hi[1] - lo[1]) / (2 * eps), acc, rtol=1e-5, atol=1e-5)


def test_slow_in_slow_out_starts_and_ends_a_segment_at_rest():
    curve = build_curve(np.array([0.0, 2.0]), np.array([[0.0], [1.0]]), "linear")
    warp = TimeWarp([(0.0, 2.0, "smootherstep")])
    value, vel, acc = apply_chain_rule(curve.evaluate, warp, np.array([0.0, 1.0, np.nextafter(2, 0)]))
    np.testing.assert_allclose(value[:, 0], [0.0, 0.5, 1.0], atol=1e-12)
    np.testing.assert_allclose(vel[[0, 2], 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(acc[[0, 2], 0], 0.0, atol=1e-12)
    np.testing.assert_allclose(vel[1, 0], 0.5 * 30 / 16, atol=1e-12)  # e'(1/2)=15/8, slope 1/2
