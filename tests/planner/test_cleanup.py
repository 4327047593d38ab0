"""planner.cleanup: a known motion with noise, spikes, dropouts and jitter comes back clean,
in time (zero phase), with every repair reported; the filter against scipy."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as ss

from inbetween.planner.cleanup import butterworth, clean_take, filtfilt
from inbetween.planner.errors import PlannerError
from inbetween.planner.trajectory import Trajectory

RATE = 100.0


def smooth_motion(t: np.ndarray) -> np.ndarray:
    """Two joints of slow, smooth motion (rad), (n, 2): a reach and a sway."""
    reach = 0.6 * (1 - np.cos(2 * np.pi * 0.25 * t)) / 2
    sway = 0.3 * np.sin(2 * np.pi * 0.5 * t + 0.3)
    return np.stack([reach, sway], axis=1)


def recorded_take(seed=0, duration_s=8.0):
    """Jittered times, 0.1° noise, three spikes, a NaN run and a 60 ms hole in the clock."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, duration_s, 1 / RATE)
    t = t + rng.uniform(-1.5e-3, 1.5e-3, t.shape)
    keep = ~((t > 5.0) & (t < 5.06))  # the recorder stalled: no samples at all
    t = t[keep]
    q = smooth_motion(t) + rng.normal(0, math.radians(0.1), (t.shape[0], 2))
    spikes = {(150, 0): 0.4, (151, 0): 0.38, (420, 1): -0.5}
    for (i, j), v in spikes.items():
        q[i, j] += v
    q[300:306, 1] = np.nan  # the servo did not answer for 6 reads
    return t, q, spikes


@pytest.fixture(scope="module")
def cleaned():
    t, q, spikes = recorded_take()
    return t, q, spikes, clean_take(t, q, joint_names=("reach", "sway"))


def test_butterworth_and_filtfilt_match_scipy():
    for order, fc in ((1, 3.0), (2, 8.0), (4, 20.0)):
        b, a = butterworth(order, fc, RATE)
        b_ref, a_ref = ss.butter(order, fc, fs=RATE)
        np.testing.assert_allclose(b, b_ref, atol=1e-14)
        np.testing.assert_allclose(a, a_ref, atol=1e-14)
        x = np.random.default_rng(order).normal(size=(400, 3)).cumsum(axis=0)
        np.testing.assert_allclose(filtfilt(b, a, x), ss.filtfilt(b_ref, a_ref, x, axis=0),
                                   atol=1e-9)


def test_motion_comes_back_within_tolerance(cleaned):
    t, q, _, result = cleaned
    traj = result.trajectory
    assert result.rate_hz == RATE
    np.testing.assert_allclose(np.diff(traj.t), 1 / RATE, atol=1e-12)
    assert traj.t[0] == t[0] and traj.t[-1] == pytest.approx(t[-1], abs=1 / RATE)
    err = np.abs(traj.q - smooth_motion(traj.t))
    # 0.1° noise in, far less out; the spikes and holes leave no trace. The odd reflection
    # pins each end to its (noisy) end sample, so the first and last 0.2 s keep some noise.
    assert np.degrees(err.max()) < 0.25
    assert np.degrees(err[20:-20].max()) < 0.2
    assert np.degrees(np.sqrt(np.mean(err**2))) < 0.05  # noise in: 0.1° RMS
    np.testing.assert_allclose(traj.qd, np.gradient(traj.q, traj.t, axis=0))


def test_spikes_are_found_and_reported(cleaned):
    t, _, spikes, result = cleaned
    found = {(s.joint, s.time_s) for s in result.spikes}
    expected = {(("reach", "sway")[j], float(t[i])) for (i, j) in spikes}
    assert found == expected
    for s in result.spikes:
        truth = smooth_motion(np.array([s.time_s]))[0, ("reach", "sway").index(s.joint)]
        assert abs(s.value - truth) > 0.3  # the bad reading
        assert abs(s.replaced_by - truth) < math.radians(0.5)  # what was put back
    assert len(result.spikes_of("reach")) == 2 and len(result.spikes_of("sway")) == 1


def test_dropouts_and_time_gaps_are_reported(cleaned):
    t, _, _, result = cleaned
    kinds = {(g.kind, g.joint): g for g in result.gaps}
    assert set(kinds) == {("dropout", "sway"), ("time", "*")}
    drop = kinds[("dropout", "sway")]
    assert drop.n_missing == 6 and drop.start_s == t[299] and drop.end_s == t[306]
    hole = kinds[("time", "*")]
    assert 4.99 < hole.start_s < 5.0 and 5.06 < hole.end_s < 5.075
    assert hole.n_missing == 6


def test_zero_phase_shift_on_a_sine():
    t = np.arange(0, 10, 1 / RATE)
    f = 1.0
    clean = np.sin(2 * np.pi * f * t)[:, None]
    noisy = clean + np.random.default_rng(3).normal(0, 0.05, clean.shape)
    out = clean_take(t, noisy, cutoff_hz=5.0).trajectory.q[:, 0]
    mid = slice(100, -100)
    a, b = out[mid] - out[mid].mean(), clean[mid, 0] - clean[mid, 0].mean()
    lags = np.arange(-20, 21)
    xc = [np.dot(np.roll(a, k), b) for k in lags]
    assert lags[int(np.argmax(xc))] == 0
    # A causal filter of the same order would lag by tens of milliseconds.
    bb, aa = ss.butter(4, 5.0, fs=RATE)
    causal = ss.lfilter(bb, aa, noisy[:, 0])
    c = causal[mid] - causal[mid].mean()
    assert abs(lags[int(np.argmax([np.dot(np.roll(c, k), b) for k in lags]))]) >= 3


def test_reported_gain_is_the_amplitude_kept():
    t = np.arange(0, 12, 1 / RATE)
    for f in (1.0, 4.0, 8.0, 15.0):
        result = clean_take(t, np.sin(2 * np.pi * f * t)[:, None], cutoff_hz=8.0)
        amp = np.ptp(result.trajectory.q[200:-200, 0]) / 2
        assert amp == pytest.approx(float(result.filter.gain(f)), rel=2e-3, abs=1e-3)
    assert float(result.filter.gain(8.0)) == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    assert result.filter.order == 2 and result.filter.cutoff_hz == 8.0


def test_clean_take_without_noise_changes_nothing_much():
    t = np.arange(0, 6, 1 / RATE)
    q = smooth_motion(t)
    result = clean_take(Trajectory.from_positions(t, q, ("a", "b")), cutoff_hz=None)
    assert result.spikes == () and result.gaps == ()
    assert result.filter.order == 0 and float(result.filter.gain(20.0)) == 1.0
    np.testing.assert_allclose(result.trajectory.q, q, atol=1e-12)
    assert result.trajectory.joint_names == ("a", "b")


def test_resamples_to_a_given_rate():
    t = np.sort(np.random.default_rng(1).uniform(0, 4, 300))
    result = clean_take(t, smooth_motion(t), rate_hz=50.0, cutoff_hz=None)
    traj = result.trajectory
    np.testing.assert_allclose(np.diff(traj.t), 0.02, atol=1e-12)
    assert np.abs(traj.q - smooth_motion(traj.t)).max() < 1e-3


@pytest.mark.parametrize(
    "args, kwargs, message",
    [
        ((np.arange(10.0),), {}, "needs its positions"),
        ((np.arange(10.0), np.zeros((9, 1))), {}, "must be (n, joints) with n = 10"),
        ((np.arange(3.0), np.zeros((3, 1))), {}, "at least 4 samples"),
        ((np.array([0, 1, 1, 2, 3.0]), np.zeros((5, 1))), {}, "sample 2: time 1 s is not after"),
        ((np.arange(10.0), np.zeros((10, 2))), {"joint_names": ("a",)}, "1 joint names for 2"),
        ((np.arange(10.0), np.full((10, 1), np.nan)), {}, "joint0: fewer than 2 valid"),
        ((np.arange(10.0) / 100, np.zeros((10, 1))), {"cutoff_hz": 60.0}, "Nyquist rate 50 Hz"),
        ((np.arange(50.0) / 100, np.zeros((50, 1))), {"rate_hz": -1.0}, "rate_hz must be"),
    ],
)
def test_bad_takes_are_one_line_errors(args, kwargs, message):
    with pytest.raises(PlannerError) as e:
        clean_take(*args, **kwargs)
    assert message in str(e.value) and "\n" not in str(e.value)


def test_inf_reading_names_sample_and_joint():
    q = np.zeros((10, 2))
    q[4, 1] = np.inf
    with pytest.raises(PlannerError, match=r"sample 4 \(t=4 s\), joint b: value is infinite"):
        clean_take(np.arange(10.0), q, joint_names=("a", "b"))
