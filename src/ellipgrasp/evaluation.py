"""One entry point for every way of judging a grasp: :func:`evaluate`, the method registry and streams.

The result record, :class:`Evaluation`, is defined in :mod:`ellipgrasp.result` (below the methods,
which return it) and re-exported here.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from ellipgrasp.choices import Method
from ellipgrasp.grasp import Grasp
from ellipgrasp.methods.ellipsoid import evaluate_ellipsoid
from ellipgrasp.methods.exact import evaluate_exact
from ellipgrasp.methods.polyhedral import evaluate_polyhedral
from ellipgrasp.methods.sound import evaluate_sound
from ellipgrasp.result import Evaluation

__all__ = ["METHODS", "Evaluation", "evaluate", "evaluate_stream", "method_options"]

#: Method name -> function(grasp, **options) -> Evaluation.
METHODS: dict[str, Callable[..., Evaluation]] = {
    "ellipsoid": evaluate_ellipsoid,
    "polyhedral": evaluate_polyhedral,
    "exact": evaluate_exact,
    "sound": evaluate_sound,
}


def method_options(method: str) -> dict[str, Any]:
    """The options a method takes, with their defaults."""
    if method not in METHODS:
        listed = " | ".join(repr(name) for name in METHODS)
        raise ValueError(f"method must be one of {listed}; got {method!r}.")
    return dict(_signature_defaults(method))


@functools.cache
def _signature_defaults(method: str) -> tuple[tuple[str, Any], ...]:
    parameters = list(inspect.signature(METHODS[method]).parameters.values())[1:]
    return tuple((p.name, p.default) for p in parameters)


@functools.cache
def _option_names(method: str) -> frozenset[str]:
    return frozenset(name for name, _ in _signature_defaults(method))


def evaluate(grasp: Grasp, method: Method = "ellipsoid", **options: Any) -> Evaluation:
    """Judge grasps: force closure and quality by the chosen method.

    Parameters
    ----------
    grasp : Grasp
        One grasp or a batch (leading dimensions).
    method : ``"ellipsoid"`` (the paper's method, default), ``"polyhedral"`` (qhull baseline),
        ``"exact"`` (true circular cones: SOCP verdict, support-function epsilon with a certified
        lower bound) or ``"sound"`` (inner ellipsoids: never optimistic against ``"exact"``).
    **options
        The method's options. ``"ellipsoid"``: ``cone="paper" | "single" | [(offset, tangential,
        normal), ...]``, ``space="wrench" | "force"``, ``confocal="exact" | "paper"``.
        ``"polyhedral"``: ``sides=6``, ``norm="linf" | "l1"``, ``space``, ``test="hull" | "lp"`` (no hull: L1 distance),
        ``circumscribed=False``.

    Returns
    -------
    Evaluation with ``force_closure`` (bool, batch shape), ``quality`` (float, batch shape; d_min
    or epsilon) and the method's extras.
    """
    if method not in METHODS:
        method_options(method)  # raises the message naming the methods
    if options:
        allowed = _option_names(method)
        unknown = sorted(set(options) - allowed)
        if unknown:
            listed = ", ".join(name for name, _ in _signature_defaults(method))
            raise ValueError(f"option {unknown[0]!r} is not an option of method {method!r}; expected one of: {listed}.")
    if not isinstance(grasp, Grasp):
        raise ValueError(f"grasp must be an ellipgrasp.Grasp; got {type(grasp).__name__}.")
    return METHODS[method](grasp, **options)


def evaluate_stream(grasps: Iterable[Grasp], method: Method = "ellipsoid", **options: Any) -> Iterator[Evaluation]:
    """Evaluate an iterable of grasp batches one at a time (for data sets larger than memory).

    Each item of ``grasps`` is a Grasp (a chunk of the data set); one Evaluation is yielded per
    chunk, so memory holds one chunk and its results at a time.
    """
    for chunk in grasps:
        yield evaluate(chunk, method, **options)
