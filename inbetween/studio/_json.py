"""The studio's JSON: compact bytes with numpy arrays as lists, short rounded numbers,
angles in degrees (``None`` where unlimited), and plans decimated to what the page draws;
and the strict reader of what a request or a WebSocket message sends (:func:`loads_request`).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import orjson

from ._errors import StudioError

__all__ = ["MAX_JSON_DEPTH", "MAX_JSON_INT", "MAX_SAMPLES", "decimate", "deg_list", "dumps",
           "loads_request", "rounded"]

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


#: the deepest a request's JSON may nest (a clip's deepest value is 5 levels down)
MAX_JSON_DEPTH = 32
#: the largest whole number a request may hold in magnitude (2**53: exact as a float)
MAX_JSON_INT = 2 ** 53
_INT_DIGITS = len(str(MAX_JSON_INT))


def _int(text: str) -> int:
    digits = text.lstrip("-")
    if len(digits) > _INT_DIGITS or abs(int(text)) > MAX_JSON_INT:
        shown = text if len(text) <= 24 else f"{text[:12]}… ({len(digits)} digits)"
        raise StudioError(f"{shown} is too large a whole number (at most {MAX_JSON_INT} in "
                          "magnitude)")
    return int(text)


def _float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise StudioError(f"{text[:40]} is out of the range of a number (a float64)")
    return value


def _constant(name: str) -> float:
    raise StudioError(f"{name} is not a number JSON allows")


def loads_request(raw: bytes | str, what: str = "request body") -> Any:
    """A request's (or a WebSocket message's) JSON, strictly: UTF-8, no ``NaN`` or
    ``Infinity`` or number beyond a float64, whole numbers within :data:`MAX_JSON_INT`,
    nesting within :data:`MAX_JSON_DEPTH`, no string holding a NUL character.

    Raises:
        StudioError: 400 with one line saying what is wrong (prefixed by ``what``).
    """
    try:
        text = raw.decode("utf-8") if isinstance(raw, bytes) else raw
        obj = json.loads(text, parse_int=_int, parse_float=_float, parse_constant=_constant)
    except StudioError as e:
        raise StudioError(f"{what}: {e}") from None
    except UnicodeDecodeError as e:
        raise StudioError(f"{what} is not JSON: not UTF-8 ({e.reason} at byte {e.start})"
                          ) from None
    except json.JSONDecodeError as e:
        raise StudioError(f"{what} is not JSON: {e}") from None
    except RecursionError:
        raise StudioError(f"{what}: nested deeper than {MAX_JSON_DEPTH} levels") from None
    except ValueError as e:     # a number the reader refuses (e.g. too many digits)
        raise StudioError(f"{what}: {' '.join(str(e).split())[:120]}") from None
    _check_tree(obj, what)
    return obj


def _check_tree(obj: Any, what: str) -> None:
    """Depth and NUL checks of parsed JSON, without recursion."""
    stack: list[tuple[Any, int, str]] = [(obj, 1, "")]
    while stack:
        value, depth, where = stack.pop()
        if isinstance(value, (dict, list)):
            if depth > MAX_JSON_DEPTH:
                raise StudioError(f"{what}: nested deeper than {MAX_JSON_DEPTH} levels "
                                  f"(at {where[:60] or 'the top'})")
            items = value.items() if isinstance(value, dict) else enumerate(value)
            for key, item in items:
                if isinstance(key, str) and "\x00" in key:
                    raise StudioError(f"{what}: a name holds a NUL character (at "
                                      f"{where or 'the top'})")
                stack.append((item, depth + 1, f"{where}.{key}" if where else str(key)))
        elif isinstance(value, str) and "\x00" in value:
            raise StudioError(f"{what}: {where or 'the value'}: the string holds a NUL "
                              "character")
