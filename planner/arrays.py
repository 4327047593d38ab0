"""Small array helpers shared by the planner: read-only copies and runs of a mask.

A frozen dataclass that holds a numpy array is only frozen if the array is too: the planner
copies each array it is given (so the caller's later edits do not reach it) and marks the
copy read-only (so nobody edits it in place). :func:`frozen_array` keeps that rule in one
place; :func:`true_runs` finds the stretches where a boolean mask holds (spline segments of
one mode, dropouts of a take).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, DTypeLike

__all__ = ["frozen_array", "true_runs"]


def frozen_array(values: ArrayLike, dtype: DTypeLike = float) -> np.ndarray:
    """A read-only copy of ``values`` as an array of ``dtype`` (float by default)."""
    out = np.array(values, dtype=dtype)
    out.setflags(write=False)
    return out


def true_runs(mask: ArrayLike) -> list[tuple[int, int]]:
    """The maximal runs of True in a 1-D boolean ``mask``, in order.

    Args:
        mask: ``(n,)`` booleans.

    Returns:
        ``(first, stop)`` index pairs, ``stop`` one past the run's last index (a slice's
        bounds); empty when no entry is True.
    """
    edges = np.diff(np.concatenate([[0], np.asarray(mask, dtype=bool).astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()
    return list(zip(starts, stops, strict=True))
