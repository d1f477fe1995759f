"""Input checks shared by the public entry points; one message form everywhere."""

from __future__ import annotations

from typing import Any, Iterable

import numpy as np


def as_float_array(value: Any, name: str) -> np.ndarray:
    """Return ``value`` as a float64 array, or raise ValueError naming ``name``."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of numbers; got {type(value).__name__}.") from None
    return array


def require_finite(array: np.ndarray, name: str) -> None:
    """Raise ValueError when ``array`` holds NaN or inf."""
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite; got NaN or inf.")


def require_choice(value: Any, name: str, choices: Iterable[str]) -> str:
    """Raise ValueError unless ``value`` is one of ``choices``."""
    choices = tuple(choices)
    if value not in choices:
        listed = " | ".join(repr(c) for c in choices)
        raise ValueError(f"{name} must be one of {listed}; got {value!r}.")
    return value


def require_positive_float(value: Any, name: str, what: str = "number") -> float:
    """Raise ValueError unless ``value`` is a finite real number > 0 (``what`` names its kind)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = np.nan
    if isinstance(value, bool) or not np.isfinite(number) or number <= 0.0:
        raise ValueError(f"{name} must be a finite {what} > 0; got {value!r}.")
    return number


def require_positive_int(value: Any, name: str, minimum: int = 1) -> int:
    """Raise ValueError unless ``value`` is an integer >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r}.")
    return int(value)


def broadcast_or_raise(array: np.ndarray, shape: tuple[int, ...], name: str, expected: str) -> np.ndarray:
    """Broadcast ``array`` to ``shape`` or raise ValueError with the expected form."""
    try:
        return np.broadcast_to(array, shape)
    except ValueError:
        raise ValueError(f"{name} must be broadcastable to {expected} {shape}; got {array.shape}.") from None
