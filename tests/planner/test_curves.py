"""planner.curves against scipy's splines, its basis matrices, and each mode's continuity."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import BPoly, BSpline, CubicHermiteSpline, PchipInterpolator

from inbetween.planner.curves import (
    _CHUNK,
    BEZIER,
    BSPLINE,
    CATMULL_ROM,
    HERMITE,
    MODES,
    _bezier_from_deboor,
    auto_slopes,
    build_curve,
)
from inbetween.planner.errors import PlannerError

TOL = 1e-12


def _keys(seed: int, k: int = 9, c: int = 3, uniform: bool = False):
    rng = np.random.default_rng(seed)
    h = np.full(k - 1, 0.4) if uniform else rng.uniform(0.05, 1.5, k - 1)
    t = rng.uniform(-1, 1) + np.concatenate([[0.0], np.cumsum(h)])
    return t, rng.normal(size=(k, c))


def _inside(t: np.ndarray, n: int = 2000) -> np.ndarray:
    return np.linspace(t[0], t[-1], n, endpoint=False)


def _close(a: np.ndarray, b: np.ndarray, tol: float = TOL) -> None:
    scale = max(1.0, float(np.max(np.abs(b))))
    assert np.max(np.abs(a - b)) <= tol * scale, np.max(np.abs(a - b)) / scale


def _vs_scipy(curve, spline, ts: np.ndarray) -> None:
    for d, ours in enumerate(curve.evaluate(ts)):
        _close(ours, spline(ts, d))


def _left_limits(curve):
    """Value, slope and acceleration at the end (u = 1) of every segment, (k−1, c) each."""
    c3, c2, c1, c0 = np.moveaxis(curve.coeffs, 1, 0)
    h = np.diff(curve.times_s)[:, None]
    return c3 + c2 + c1 + c0, (3 * c3 + 2 * c2 + c1) / h, (6 * c3 + 2 * c2) / h**2


# --- the basis matrices ------------------------------------------------------------------


def test_basis_matrices_meet_their_definitions():
    p = np.array([[1.0], [-2.0], [4.0], [0.5]])
    basis = np.array([[0, 0, 0, 1], [1, 1, 1, 1]], dtype=float)  # [u³ u² u 1] at u = 0, 1
    slope = np.array([[0, 0, 1, 0], [3, 2, 1, 0]], dtype=float)
    _close(basis @ HERMITE @ p, p[:2])
    _close(slope @ HERMITE @ p, p[2:])
    _close(basis @ BEZIER @ p, p[[0, 3]])
    _close(slope @ BEZIER @ p, 3 * np.array([p[1] - p[0], p[3] - p[2]]))
    _close(basis @ CATMULL_ROM @ p, p[1:3])
    _close(slope @ CATMULL_ROM @ p, 0.5 * np.array([p[2] - p[0], p[3] - p[1]]))
    _close(basis @ BSPLINE @ p, np.array([p[0] + 4 * p[1] + p[2], p[1] + 4 * p[2] + p[3]]) / 6)


def test_nonuniform_bspline_weights_reduce_to_the_uniform_matrix():
    knots = np.array([[-2.0, -1.0, 0.0, 1.0, 2.0, 3.0]]) * 0.37 + 5.0
    _close(BEZIER @ _bezier_from_deboor(knots)[0], BSPLINE)


@pytest.mark.parametrize("ends", ["rest", "parabola"])
def test_uniform_catmull_rom_is_the_matrix_form(ends):
    t, p = _keys(1, uniform=True)
    curve = build_curve(t, p, "catmull_rom", monotone=False, ends=ends)
    first = p[1] if ends == "rest" else 3 * p[0] - 3 * p[1] + p[2]  # phantom key before P0
    last = p[-2] if ends == "rest" else 3 * p[-1] - 3 * p[-2] + p[-3]
    ext = np.concatenate([[first], p, [last]])
    for i in range(len(t) - 1):
        _close(curve.coeffs[i], CATMULL_ROM @ ext[i:i + 4])


# --- oracles -----------------------------------------------------------------------------


@pytest.mark.parametrize("monotone", [True, False])
@pytest.mark.parametrize("ends", ["rest", "parabola"])
@pytest.mark.parametrize("mode", ["catmull_rom", "hermite", "bezier"])
def test_automatic_tangents_match_cubic_hermite_spline(mode, ends, monotone):
    t, p = _keys(2)
    curve = build_curve(t, p, mode, monotone=monotone, ends=ends)
    m = auto_slopes(t, p, monotone=monotone, ends=ends)
    _vs_scipy(curve, CubicHermiteSpline(t, p, m), _inside(t))


def test_given_tangents_match_cubic_hermite_spline():
    t, p = _keys(3)
    m = np.random.default_rng(3).normal(size=p.shape) * 3
    for mode in ("hermite", "bezier"):
        curve = build_curve(t, p, mode, tangent_out=m)  # one side given: unified tangent
        _vs_scipy(curve, CubicHermiteSpline(t, p, m), _inside(t))


def test_broken_tangents_match_bernstein_polynomials():
    t, p = _keys(4)
    rng = np.random.default_rng(4)
    m_in, m_out = rng.normal(size=p.shape), rng.normal(size=p.shape)
    h = np.diff(t)[:, None]
    handles = np.stack([p[:-1], p[:-1] + h / 3 * m_out[:-1], p[1:] - h / 3 * m_in[1:], p[1:]])
    spline = BPoly(handles, t)
    for mode in ("bezier", "hermite"):
        curve = build_curve(t, p, mode, tangent_in=m_in, tangent_out=m_out)
        _vs_scipy(curve, spline, _inside(t))


def test_partly_given_tangents_fall_back_to_automatic():
    t, p = _keys(5)
    m = np.full(p.shape, np.nan)
    m[3, 1] = 2.5
    expected = auto_slopes(t, p)
    expected[3, 1] = 2.5
    curve = build_curve(t, p, "hermite", tangent_in=m)
    _vs_scipy(curve, CubicHermiteSpline(t, p, expected), _inside(t))


def test_monotone_parabola_ends_match_pchip_on_zigzag_keys():
    # Where every interior key is an extremum both rules give zero slopes there, and the
    # limited three-point end slopes are scipy's PCHIP end rule.
    rng = np.random.default_rng(6)
    t = np.cumsum(rng.uniform(0.1, 1.0, 8))
    p = (np.where(np.arange(8) % 2 == 0, 1.0, -1.0) * rng.uniform(0.5, 2.0, 8))[:, None]
    curve = build_curve(t, p, "catmull_rom", ends="parabola")
    _vs_scipy(curve, PchipInterpolator(t, p), _inside(t))


def _scipy_bspline(t: np.ndarray, p: np.ndarray) -> BSpline:
    if len(t) == 2:
        h = t[1] - t[0]
        tau = np.concatenate([t[0] - h * np.arange(3, 0, -1), t, t[1] + h * np.arange(1, 4)])
    else:
        # the outermost mirrored knots never reach [t0, t_end]; any increasing value will do
        lo = 2 * t[0] - t[min(3, len(t) - 1)] - 1.0
        hi = 2 * t[-1] - t[max(-4, -len(t))] + 1.0
        tau = np.concatenate([[lo], 2 * t[0] - t[2:0:-1], t, 2 * t[-1] - t[-2:-4:-1], [hi]])
    pts = np.concatenate([2 * p[:1] - p[1:2], p, 2 * p[-1:] - p[-2:-1]])
    return BSpline(tau, pts, 3)


@pytest.mark.parametrize("k", [2, 3, 4, 12])
@pytest.mark.parametrize("uniform", [True, False])
def test_bspline_matches_scipy_bspline(k, uniform):
    t, p = _keys(7 + k, k=k, uniform=uniform)
    curve = build_curve(t, p, "bspline")
    _vs_scipy(curve, _scipy_bspline(t, p), _inside(t))
    _close(curve.evaluate(t[:1])[0], p[:1])  # starts at the first key …
    _close(_left_limits(curve)[0][-1:], p[-1:])  # … and arrives at the last
    _close(curve.evaluate(t[:1])[2], np.zeros((1, p.shape[1])))  # natural end: p'' = 0


def test_bspline_runs_inside_mixed_modes_are_separate_splines():
    t, p = _keys(8, k=11)
    modes = ["linear", "bspline", "bspline", "bspline", "step", "bspline", "hermite",
             "bspline", "bspline", "bspline"]
    curve = build_curve(t, p, modes)
    for first, last in ((1, 4), (5, 6), (7, 10)):  # runs over keys first … last
        ts = _inside(t[first:last + 1], 500)
        spline = _scipy_bspline(t[first:last + 1], p[first:last + 1])
        for d, ours in enumerate(curve.evaluate(ts)):
            _close(ours, spline(ts, d))
    ts = _inside(t[:2], 100)
    _close(curve.evaluate(ts, 0)[0], np.stack([np.interp(ts, t, p[:, j]) for j in range(3)], 1))


def test_step_holds_and_linear_lerps():
    t, p = _keys(9, k=5)
    curve = build_curve(t, p, ["step", "linear", "step", "linear"])
    ts = _inside(t, 400)
    i = np.searchsorted(t, ts, side="right") - 1
    frac = ((ts - t[i]) / (t[i + 1] - t[i]))[:, None]
    lerp = p[i] + frac * (p[i + 1] - p[i])
    expected = np.where((i % 2 == 0)[:, None], p[i], lerp)
    value, vel, acc = curve.evaluate(ts)
    _close(value, expected)
    assert np.all(vel[i % 2 == 0] == 0) and np.all(acc == 0)
    _close(vel[i % 2 == 1], ((p[i + 1] - p[i]) / (t[i + 1] - t[i])[:, None])[i % 2 == 1])


# --- evaluation rules ----------------------------------------------------------------------


def test_outside_the_keys_holds_the_end_values_at_rest():
    t, p = _keys(10, k=4)
    curve = build_curve(t, p, ["hermite", "bezier", "step"])
    value, vel, acc = curve.evaluate(np.array([t[0] - 5, t[0] - 1e-9, t[-1], t[-1] + 7]))
    _close(value, p[[0, 0, -1, -1]])
    assert np.all(vel == 0) and np.all(acc == 0)


def test_a_key_belongs_to_the_segment_it_starts():
    t, p = _keys(11, k=4)
    curve = build_curve(t, p, ["linear", "step", "linear"])
    value, vel = curve.evaluate(t[1:3], order=1)
    _close(value, p[1:3])
    assert np.all(vel[0] == 0)  # t1 starts the step segment
    _close(vel[1], (p[3] - p[2]) / (t[3] - t[2]))  # t2 starts the last linear one
    before_t2 = curve.evaluate(np.array([np.nextafter(t[2], -np.inf)]), 0)[0]
    _close(before_t2[0], p[1])  # the step holds key 1 until key 2


def test_order_and_sample_order_do_not_change_the_result():
    t, p = _keys(12)
    curve = build_curve(t, p, ["bspline", "catmull_rom"] * 4)
    ts = np.random.default_rng(12).uniform(t[0] - 1, t[-1] + 1, 3 * _CHUNK + 17)
    full = curve.evaluate(ts)
    order = np.argsort(ts)
    for d, part in enumerate(curve.evaluate(ts[order])):
        np.testing.assert_array_equal(part, full[d][order])
    assert len(curve.evaluate(ts, 0)) == 1 and len(curve.evaluate(ts, 1)) == 2
    np.testing.assert_array_equal(curve.evaluate(ts, 1)[1], full[1])
    assert curve.evaluate(np.empty(0))[0].shape == (0, 3)


def test_curve_arrays_are_frozen_copies():
    t, p = _keys(13, k=3)
    curve = build_curve(t, p, "linear")
    p[0] = 99.0
    assert curve.key_values[0, 0] != 99.0
    with pytest.raises(ValueError):
        curve.coeffs[0, 0, 0] = 1.0


# --- continuity and derivatives --------------------------------------------------------


# mode → derivatives that must be continuous at its interior keys (same mode both sides)
PROMISE = {"linear": 1, "bezier": 2, "catmull_rom": 2, "hermite": 2, "bspline": 3}


@pytest.mark.parametrize("mode", sorted(PROMISE))
def test_continuity_at_every_key(mode):
    t, p = _keys(14, k=10)
    curve = build_curve(t, p, mode)
    left = _left_limits(curve)
    right = curve.evaluate(t[1:])
    for d in range(PROMISE[mode]):
        _close(right[d][:-1], left[d][:-1], 1e-10)
    _close(right[0][-1], left[0][-1])  # reaches the last key
    if mode != "bspline":
        _close(left[0], p[1:])  # interpolating modes pass through every key


def test_step_jumps_at_its_end():
    t, p = _keys(15, k=3)
    curve = build_curve(t, p, "step")
    left = _left_limits(curve)[0]
    _close(left, p[:-1])
    _close(curve.evaluate(t[1:])[0], p[1:])


def test_broken_bezier_is_only_c0_and_equal_tangents_are_c1():
    t, p = _keys(16, k=5)
    rng = np.random.default_rng(16)
    m_in, m_out = rng.normal(size=p.shape), rng.normal(size=p.shape)
    broken = build_curve(t, p, "bezier", tangent_in=m_in, tangent_out=m_out)
    _close(_left_limits(broken)[0], p[1:])
    _close(broken.evaluate(t[1:-1], 1)[1], m_out[1:-1])
    _close(_left_limits(broken)[1][:-1], m_in[1:-1])
    equal = build_curve(t, p, "bezier", tangent_in=m_in, tangent_out=m_in)
    _close(equal.evaluate(t[1:-1], 1)[1], _left_limits(equal)[1][:-1])


@pytest.mark.parametrize("mode", [m for m in MODES if m != "step"])
def test_derivatives_agree_with_finite_differences(mode):
    t, p = _keys(17, k=7)
    curve = build_curve(t, p, mode)
    i = np.arange(len(t) - 1)
    ts = (t[i] + np.array([[0.3], [0.55], [0.8]]) * (t[i + 1] - t[i])).ravel()
    eps = 1e-5
    v_lo, d_lo, _ = curve.evaluate(ts - eps)
    v_hi, d_hi, _ = curve.evaluate(ts + eps)
    _, vel, acc = curve.evaluate(ts)
    _close((v_hi - v_lo) / (2 * eps), vel, 1e-7)
    _close((d_hi - d_lo) / (2 * eps), acc, 1e-6)


# --- properties -----------------------------------------------------------------------------


@st.composite
def key_sets(draw):
    k = draw(st.integers(2, 9))
    gaps = draw(st.lists(st.floats(1e-3, 10.0), min_size=k - 1, max_size=k - 1))
    vals = draw(st.lists(st.floats(-1e3, 1e3), min_size=k, max_size=k))
    t = np.concatenate([[0.0], np.cumsum(gaps)])
    return t, np.array(vals)[:, None]


@settings(derandomize=True, max_examples=150, deadline=None)
@given(key_sets(), st.sampled_from(["catmull_rom", "hermite", "bezier"]),
       st.sampled_from(["rest", "parabola"]))
def test_monotone_automatic_tangents_never_overshoot(keys, mode, ends):
    t, p = keys
    curve = build_curve(t, p, mode, ends=ends)
    frac = np.linspace(0.0, 1.0, 101)
    ts = (t[:-1, None] + frac * np.diff(t)[:, None]).ravel()
    seg = np.repeat(np.arange(len(t) - 1), frac.size)
    value = curve.evaluate(ts, 0)[0][:, 0]
    lo = np.minimum(p[seg, 0], p[seg + 1, 0])
    hi = np.maximum(p[seg, 0], p[seg + 1, 0])
    slack = 1e-12 * max(1.0, float(np.max(np.abs(p))))
    assert np.all(value >= lo - slack) and np.all(value <= hi + slack)


@settings(derandomize=True, max_examples=60, deadline=None)
@given(key_sets())
def test_bspline_is_c2_for_any_key_spacing(keys):
    t, p = keys
    curve = build_curve(t, p, "bspline")
    left, right = _left_limits(curve), curve.evaluate(t[1:-1])
    value_scale = max(1.0, float(np.max(np.abs(p))))
    for d in range(3):
        # rounding in the coefficients is amplified by 1/h^d on the shortest segment
        scale = max(float(np.max(np.abs(left[d]))), value_scale / np.min(np.diff(t)) ** d)
        assert np.max(np.abs(right[d] - left[d][:-1]), initial=0.0) <= 1e-12 * scale
    _close(curve.evaluate(t[:1], 0)[0], p[:1], 1e-10)


# --- bad input --------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("times", "values", "modes", "kwargs", "match"),
    [
        ([0.0], [[1.0]], [], {}, "k >= 2"),
        ([0.0, 1.0, 1.0], [[0.0]] * 3, ["linear"] * 2, {}, "key 2: time"),
        ([0.0, np.nan], [[0.0]] * 2, ["linear"], {}, "key 1: time nan"),
        ([0.0, 1.0], [0.0, 1.0], ["linear"], {}, r"\(k, c\)"),
        ([0.0, 1.0], [[0.0], [np.inf]], ["linear"], {}, "key 1, channel 0"),
        ([0.0, 1.0, 2.0], [[0.0]] * 3, ["linear"], {}, "need 2 segment modes"),
        ([0.0, 1.0, 2.0], [[0.0]] * 3, ["linear", "cubic"], {}, "key 1: unknown segment mode"),
        ([0.0, 1.0], [[0.0]] * 2, ["hermite"], {"tangent_in": [[0.0]]}, "tangent_in must"),
        ([0.0, 1.0], [[0.0]] * 2, ["hermite"], {"tangent_out": [[0.0], [np.inf]]},
         "key 1, channel 0: tangent_out"),
        ([0.0, 1.0], [[0.0]] * 2, ["hermite"], {"ends": "free"}, "end slope rule"),
    ],
)
def test_bad_input_names_the_key(times, values, modes, kwargs, match):
    with pytest.raises(PlannerError, match=match) as err:
        build_curve(np.array(times), np.array(values), modes, **kwargs)
    assert "\n" not in str(err.value)


def test_bad_evaluation_arguments():
    curve = build_curve(np.array([0.0, 1.0]), np.zeros((2, 1)), "linear")
    with pytest.raises(PlannerError, match="order"):
        curve.evaluate(np.zeros(3), order=3)
    with pytest.raises(PlannerError, match=r"\(n,\)"):
        curve.evaluate(np.zeros((3, 1)))
