"""The studio's JSON: compact bytes with numpy arrays as lists, short rounded numbers,
angles in degrees (``None`` where unlimited), and plans decimated to what the page draws."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import orjson

__all__ = ["MAX_SAMPLES", "decimate", "deg_list", "dumps", "rounded"]

#: the most samples the page is sent of a plan or a simulation (decimated beyond)
MAX_SAMPLES = 2000


def deg_list(x: np.ndarray) -> list[float | None]:
    """Radians → degrees as a list, ``None`` where infinite (unlimited or unknown)."""
    return [None if not math.isfinite(v) else round(math.degrees(v), 6) for v in x.tolist()]


def decimate(n: int) -> np.ndarray:
    """Indices of at most :data:`MAX_SAMPLES` samples of ``n``, both ends kept."""
    if n <= MAX_SAMPLES:
        return np.arange(n)
    return np.unique(np.round(np.linspace(0, n - 1, MAX_SAMPLES)).astype(int))


def rounded(a: np.ndarray, digits: int) -> np.ndarray:
    """``a`` as float64 rounded to ``digits`` decimals (short numbers in the JSON)."""
    return np.round(np.asarray(a, dtype=float), digits)


def _plain(obj: Any) -> Any:
    """What orjson does not write itself: a strided numpy array, a numpy scalar."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot write {type(obj).__name__} as JSON")


def dumps(obj: Any) -> bytes:
    """``obj`` as compact JSON bytes; numpy arrays are written as (nested) lists."""
    return orjson.dumps(obj, default=_plain, option=orjson.OPT_SERIALIZE_NUMPY)
