"""Tests of the round-trip measurement's stray rule (inbetween.drivers.dynamixel._round_trip)."""

from __future__ import annotations

import numpy as np

from inbetween.drivers.dynamixel._round_trip import _paced


def test_rare_late_replies_are_strays_and_a_slow_pace_is_not():
    rng = np.random.default_rng(7)
    quick = rng.uniform(0.4, 0.6, 120)
    with_strays = np.concatenate([quick, [30.0, 30.0, 10.1]])
    assert np.array_equal(_paced(with_strays), quick)
    # a quarter or more of the replies that slow are the port's pace (a USB latency timer
    # that holds some replies), not strays: the deadline must cover them
    bimodal = np.concatenate([quick[:90], np.full(30, 16.0)])
    assert np.array_equal(_paced(bimodal), bimodal)
    # a slow but steady responder has no strays however slow it is
    steady = rng.uniform(15.5, 16.5, 40)
    assert np.array_equal(_paced(steady), steady)
