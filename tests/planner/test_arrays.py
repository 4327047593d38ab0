"""planner.arrays: read-only copies, as the frozen results hold, and runs of a mask."""

from __future__ import annotations

import numpy as np
import pytest

from inbetween.planner.arrays import frozen_array, true_runs


def test_a_read_only_copy_of_the_given_dtype():
    source = np.arange(6.0).reshape(2, 3)
    out = frozen_array(source)
    source[0, 0] = 99.0
    assert out[0, 0] == 0.0 and out.shape == (2, 3) and out.dtype == float
    with pytest.raises(ValueError, match="read-only"):
        out[0, 0] = 1.0
    ints = frozen_array([1, 2, 3], dtype=np.int64)
    assert ints.dtype == np.int64 and not ints.flags.writeable
    assert source.flags.writeable  # the caller's array is left writable


def test_true_runs_are_slice_bounds_of_each_run():
    mask = np.array([True, True, False, True, False, False, True])
    assert true_runs(mask) == [(0, 2), (3, 4), (6, 7)]
    assert true_runs(np.zeros(4, bool)) == []
    assert true_runs(np.ones(3, bool)) == [(0, 3)]
    assert true_runs(np.zeros(0, bool)) == []
