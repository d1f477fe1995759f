"""Unit-free evaluation: every method computes on a normalised grasp and reports in the user's units.

Per grasp, forces are divided by ``F`` = the power of two nearest the largest ``max_force``, and
lengths by ``L`` = the power of two nearest the largest coordinate of ``points - center``, with
``torque_scale`` multiplied by ``L`` so that the torque rows ``torque_scale * (p - center) x f`` are
unchanged. Division by a power of two is exact in floating point, so the normalised problem is the
user's problem, bit for bit, with forces and lengths of order 1: every tolerance inside a method is
then relative, verdicts do not depend on the force or length unit, and qualities (wrench units)
are the normalised ones times ``F``, exactly.

Supported magnitudes: ``max_force`` (and ``min_force`` where > 0) within ``[1e-300, 1e300]`` and,
inside one grasp, within a factor 1e250 of the grasp's largest; anything else is a ValueError.
"""

from __future__ import annotations

import functools
import inspect
import math
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from ellipgrasp.grasp import Grasp
from ellipgrasp.result import Evaluation

#: Smallest and largest force magnitudes accepted (force units).
FORCE_RANGE = (1e-300, 1e300)
#: Largest torque arm torque_scale * |p - center| accepted (its square must stay far from overflow).
MAX_TORQUE_ARM = 1e100
#: Largest ratio between the largest max_force of a grasp and any of its nonzero force bounds.
FORCE_SPREAD = 1e250


def power_of_two(values: np.ndarray) -> np.ndarray:
    """The power of two nearest each positive value (1 where the value is 0); same shape."""
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 0:  # one grasp: math.frexp is the cheap path
        return np.asarray(_one_power_of_two(float(values)))
    mantissa, exponent = np.frexp(np.where(values > 0.0, values, 1.0))
    return np.ldexp(1.0, exponent - (mantissa < np.sqrt(0.5)).astype(np.int64))


def _check_force_range(grasp: Grasp, largest: np.ndarray) -> None:
    """ValueError unless the force bounds lie in the supported range (``largest``: (...) the largest
    max_force of each grasp). Whole-batch extremes first: the per-grasp test only where they fail."""
    if not largest.size:
        return
    low, high = float(largest.min()), float(largest.max())
    if low < FORCE_RANGE[0] or high > FORCE_RANGE[1]:
        raise ValueError(f"max_force must lie within [{FORCE_RANGE[0]:g}, {FORCE_RANGE[1]:g}] (float64's range with "
                         f"room for the computation); got {low:.3g} .. {high:.3g}.")
    for name in ("max_force", "min_force"):
        value = getattr(grasp, name)
        positive = value[value > 0.0] if name == "min_force" else value
        if not positive.size or float(positive.min()) * FORCE_SPREAD >= high:
            continue
        small = (value > 0.0) & (value < largest[..., None] / FORCE_SPREAD)
        if np.any(small):
            raise ValueError(f"{name} must lie within a factor {FORCE_SPREAD:g} of the grasp's largest max_force; "
                             f"got {float(np.min(value[small])):.3g} beside {high:.3g}.")


def _row_max(values: np.ndarray, axes: int) -> np.ndarray:
    """Maximum over the last ``axes`` axes; column by column where they are short (numpy's reduction
    over a short last axis costs about 35 ns a row, the column loop a few)."""
    lead = values.shape[:values.ndim - axes]
    rows: np.ndarray = values.reshape(lead + (math.prod(values.shape[values.ndim - axes:]),))  # -1 fails on size 0
    if rows.shape[-1] > 32 or rows.shape[-1] == 0:
        return np.max(rows, axis=-1)
    out = rows[..., 0].copy()
    for k in range(1, rows.shape[-1]):
        np.maximum(out, rows[..., k], out=out)
    return out


def unit_scales(grasp: Grasp, batch_wide: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Force scale F and length scale L of each grasp, (...) powers of two (see the module docstring).

    ``batch_wide``: one force scale for the whole batch (for options in absolute force units).
    """
    return _scales(grasp, batch_wide)[:2]


def _one_scale(grasp: Grasp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_scales` of one grasp (batch shape ()), on Python floats: a few microseconds instead of
    the batch path's numpy reductions (the one-grasp call's largest cost after the kernel)."""
    forces = grasp.max_force.tolist()
    largest = max(forces)
    if not FORCE_RANGE[0] <= largest <= FORCE_RANGE[1]:
        _check_force_range(grasp, np.asarray(largest))  # raises the batch path's message
    floor = largest / FORCE_SPREAD
    if min(forces) < floor or any(0.0 < f < floor for f in grasp.min_force.tolist()):
        _check_force_range(grasp, np.asarray(largest))
    relative = grasp.points - grasp.center
    arm = max(abs(value) for row in relative.tolist() for value in row)
    return np.asarray(_one_power_of_two(largest)), np.asarray(_one_power_of_two(arm)), relative


def _one_power_of_two(value: float) -> float:
    """:func:`power_of_two` of one Python float."""
    mantissa, exponent = math.frexp(value if value > 0.0 else 1.0)
    return math.ldexp(1.0, exponent - (mantissa < _SQRT_HALF))


_SQRT_HALF = math.sqrt(0.5)


def _scales(grasp: Grasp, batch_wide: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`unit_scales` and the (..., m, d) contact positions relative to ``center`` it measured."""
    if grasp.points.ndim == 2:
        return _one_scale(grasp)
    largest = _row_max(grasp.max_force, 1)
    _check_force_range(grasp, largest)
    if batch_wide:
        largest = np.full(largest.shape, np.max(largest) if largest.size else 1.0)
    relative = grasp.points - grasp.center[..., None, :]
    arm = _row_max(np.abs(relative), 2)  # the largest coordinate: no overflow
    return power_of_two(largest), power_of_two(arm), relative


def to_unit_free(grasp: Grasp, batch_wide: bool = False) -> tuple[Grasp, np.ndarray]:
    """The normalised grasp and its (...) force scale F: one pass of :func:`unit_scales` and
    :func:`normalised`."""
    F, L, relative = _scales(grasp, batch_wide)
    return normalised(grasp, F, L, relative), F


def normalised(grasp: Grasp, force_scale: np.ndarray, length_scale: np.ndarray,
               relative: np.ndarray | None = None) -> Grasp:
    """The grasp in units of ``force_scale`` and ``length_scale`` (batch-shaped), reference point at 0
    (``relative``: ``points - center`` where already computed)."""
    if grasp.points.ndim == 2:
        return _normalised_one(grasp, float(force_scale), float(length_scale), relative)
    F = force_scale[..., None]
    L = length_scale[..., None, None]
    with np.errstate(over="ignore"):
        gamma = grasp.torque_scale * length_scale
    if not np.all(np.isfinite(gamma)) or np.any(gamma > MAX_TORQUE_ARM):
        _torque_arm_error(float(np.max(gamma)))
    points = (grasp.points - grasp.center[..., None, :] if relative is None else relative) / L
    return grasp._replace(points=points, center=np.zeros(grasp.center.shape), torque_scale=gamma,
                          max_force=grasp.max_force / F, min_force=grasp.min_force / F,
                          torsion=grasp.torsion / length_scale[..., None] if grasp.has_soft_contacts else None)


def _normalised_one(grasp: Grasp, force_scale: float, length_scale: float, relative: np.ndarray | None) -> Grasp:
    """:func:`normalised` of one grasp with Python-float scales (the batch path's broadcasting and
    reductions cost tens of microseconds a call). The scales are powers of two, so multiplying by
    their reciprocals is the same exact division."""
    gamma = float(grasp.torque_scale) * length_scale  # a Python float overflows to inf, never raises
    if not gamma <= MAX_TORQUE_ARM:  # also NaN
        _torque_arm_error(gamma)
    per_force, per_length = 1.0 / force_scale, 1.0 / length_scale
    points = (grasp.points - grasp.center if relative is None else relative) * per_length
    return grasp._replace(points=points, center=_ORIGIN[grasp.dim], torque_scale=np.asarray(gamma),
                          max_force=grasp.max_force * per_force, min_force=grasp.min_force * per_force,
                          torsion=grasp.torsion * per_length if grasp.has_soft_contacts else None)


def _torque_arm_error(largest: float) -> None:
    raise ValueError(f"torque_scale times the largest contact distance from center must be <= {MAX_TORQUE_ARM:g} "
                     f"(squared in the wrench-space shapes); got {largest:.3g}.")


def _readonly_zeros(n: int) -> np.ndarray:
    zeros = np.zeros(n)
    zeros.setflags(write=False)
    return zeros


#: The reference point of a normalised grasp, by dimension (shared read-only arrays).
_ORIGIN = {2: _readonly_zeros(2), 3: _readonly_zeros(3)}


def _rescaled(value: Any, force_scale: np.ndarray | float) -> Any:
    """value (batch shape, possibly with trailing axes) times the force scale (a Python float for
    one grasp: the cheap path)."""
    value = np.asarray(value)
    if isinstance(force_scale, float):
        return value * force_scale
    return value * force_scale.reshape(force_scale.shape + (1,) * (value.ndim - force_scale.ndim))


def unit_free(force_extras: Iterable[str] = (), scale_options: Callable[[dict, float], dict | None] | None = None,
              show_option: Callable[[str, Any], Any] = lambda key, value: value):
    """Decorator for ``evaluate_<method>(grasp, **options) -> Evaluation``: run the method on the
    normalised grasp and multiply ``quality`` and the named extras (force units) by F.

    ``scale_options(options, F) -> options``: for options given in absolute force units (a custom
    cone's triples); return None where there are none. With such options one batch-wide F is used,
    and the result's ``options`` record them as given, through ``show_option(key, value)``.
    """
    force_extras = tuple(force_extras)

    def decorate(method: Callable[..., Evaluation]) -> Callable[..., Evaluation]:
        signature = inspect.signature(method)

        @functools.wraps(method)
        def wrapper(grasp: Grasp, *args: Any, **options: Any) -> Evaluation:
            if not isinstance(grasp, Grasp):
                raise ValueError(f"grasp must be an ellipgrasp.Grasp; got {type(grasp).__name__}.")
            if args:  # positional options: named by the signature (keyword calls skip this cost)
                try:
                    bound = signature.bind(grasp, *args, **options)
                except TypeError as error:
                    raise ValueError(f"{method.__name__}: {error}.") from None
                options = dict(list(bound.arguments.items())[1:])
            given = options
            batch_wide = scale_options is not None and scale_options(options, 1.0) is not None
            unit_grasp, F = to_unit_free(grasp, batch_wide)
            if batch_wide and scale_options is not None:
                options = scale_options(options, float(F.reshape(-1)[0]) if F.size else 1.0) or options
            result = method(unit_grasp, **options)
            recorded = dict(result.options)
            for key in given:  # options in force units are reported as given
                if options[key] is not given[key] and key in recorded:
                    recorded[key] = show_option(key, given[key])
            extras = dict(result.extras)
            scale = float(F) if F.ndim == 0 else F
            for key in force_extras:
                if key in extras:
                    extras[key] = _rescaled(extras[key], scale)
            return Evaluation(result.force_closure, _rescaled(result.quality, scale), result.method, recorded, extras)

        return wrapper

    return decorate
