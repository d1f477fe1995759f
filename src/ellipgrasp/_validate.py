"""Input checks shared by the public entry points; one message form everywhere.

Every check raises ValueError (TypeError never escapes a public function for a bad value) with a
message that names the argument and what was expected, e.g. "points must have shape (..., m, 3);
got (10, 4)."
"""

from __future__ import annotations

import numbers
from collections.abc import Iterable
from typing import Any

import numpy as np

#: numpy dtype kinds accepted as numbers: signed and unsigned integers, floats.
_NUMBER_KINDS = "iuf"


def _kind_name(array: np.ndarray) -> str:
    return {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "M": "datetimes",
            "m": "time deltas", "V": "raw records", "O": "Python objects"}.get(array.dtype.kind, str(array.dtype))


def as_float_array(value: Any, name: str) -> np.ndarray:
    """Return ``value`` as a float64 array, or raise ValueError naming ``name``.

    Accepted: real numbers (Python or numpy ints and floats, nested lists of them, arrays of
    integer or float dtype). Rejected: booleans, complex numbers, strings, datetimes, masked
    arrays, ragged lists, None, and numbers too large for float64 (Python ints beyond 1.8e308).
    """
    if isinstance(value, np.ma.MaskedArray):
        raise ValueError(f"{name} must be a plain array of real numbers; got a masked array (use .filled()).")
    if value is None:
        raise ValueError(f"{name} must be an array of real numbers; got None.")
    if isinstance(value, (list, tuple)) and _holds_bool(value):
        raise ValueError(f"{name} must be an array of real numbers; got booleans.")
    try:
        array = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a rectangular array of real numbers; got a ragged or invalid "
                         f"{type(value).__name__}.") from None
    if array.dtype.kind == "O":
        array = _object_to_float(array, name)
    elif array.dtype.kind not in _NUMBER_KINDS:
        raise ValueError(f"{name} must be an array of real numbers; got {_kind_name(array)}.")
    with np.errstate(over="ignore"):
        return np.asarray(array, dtype=np.float64)


def _holds_bool(items: list | tuple) -> bool:
    """Whether a nested list holds a bool (numpy would silently read True as 1.0)."""
    stack = [items]
    while stack:
        for item in stack.pop():
            if isinstance(item, (bool, np.bool_)):
                return True
            if isinstance(item, (list, tuple)):
                stack.append(item)
    return False


def _object_to_float(array: np.ndarray, name: str) -> np.ndarray:
    """Convert an object array of Python numbers (e.g. ints too large for int64) to float64."""
    out = np.empty(array.shape, dtype=np.float64)
    for index, item in np.ndenumerate(array):
        if isinstance(item, (bool, np.bool_)) or not isinstance(item, numbers.Real):
            raise ValueError(f"{name} must be an array of real numbers; got an element of type {type(item).__name__}.")
        try:
            out[index] = float(item)
        except OverflowError:
            raise ValueError(f"{name} must hold numbers that float64 can represent (|x| < 1.8e308); "
                             f"got an integer with {len(str(abs(item)))} digits.") from None
    return out


def require_finite(array: np.ndarray, name: str) -> np.ndarray:
    """``array`` itself; ValueError when it holds NaN or inf."""
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite; got NaN or inf.")
    return array


def require_choice(value: Any, name: str, choices: Iterable[str]) -> str:
    """Raise ValueError unless ``value`` is one of ``choices``."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        listed = " | ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {listed}; got {value!r}.")
    return value


def require_bool(value: Any, name: str) -> bool:
    """Raise ValueError unless ``value`` is True or False (numpy booleans too; not 0, 1 or "no")."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False; got {value!r}.")
    return bool(value)


def require_positive_float(value: Any, name: str, what: str = "number") -> float:
    """Raise ValueError unless ``value`` is a finite real number > 0 (``what`` names its kind)."""
    number = np.nan
    if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
        try:
            number = float(value)
        except OverflowError:
            number = np.inf
    if not np.isfinite(number) or number <= 0.0:
        raise ValueError(f"{name} must be a finite {what} > 0; got {value!r}.")
    return number


def require_int(value: Any, name: str, minimum: int = 1, maximum: int | None = None) -> int:
    """Raise ValueError unless ``value`` is an integer in ``[minimum, maximum]`` (no bools, no floats)."""
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if ok and value >= minimum and (maximum is None or value <= maximum):
        return int(value)
    bound = f">= {minimum}" if maximum is None else f"between {minimum} and {maximum:,}"
    raise ValueError(f"{name} must be an integer {bound}; got {value!r}.")


def require_positive_int(value: Any, name: str, minimum: int = 1, maximum: int | None = None) -> int:
    """Raise ValueError unless ``value`` is an integer >= ``minimum`` (and <= ``maximum`` if given)."""
    return require_int(value, name, minimum, maximum)


def require_seed(value: Any, name: str = "seed", allow_none: bool = False) -> int | None:
    """Raise ValueError unless ``value`` is an integer >= 0 (what ``np.random.default_rng`` takes), or
    None where ``allow_none`` (fresh entropy)."""
    if value is None and allow_none:
        return None
    return require_int(value, name, minimum=0)


#: Most grasps one sampling call may draw (memory stays within a few GiB).
MAX_SAMPLED_GRASPS = 10_000_000


def broadcast_or_raise(array: np.ndarray, shape: tuple[int, ...], name: str, expected: str) -> np.ndarray:
    """Broadcast ``array`` to ``shape`` or raise ValueError with the expected form."""
    try:
        return np.broadcast_to(array, shape)
    except ValueError:
        raise ValueError(f"{name} must be broadcastable to {expected} {shape}; got {array.shape}.") from None
