"""``ellipgrasp warmup``: compile every kernel path once, ahead of time. numba compiles a kernel on its
first call and caches the machine code (next to the package, or in the user's cache folder where the
package folder is not writable), so after this no call pays for compilation; a path already in the
cache loads in a fraction of a second."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from functools import partial

import numpy as np

from ellipgrasp.evaluation import evaluate
from ellipgrasp.methods.ellipsoid import ellipsoid_force_closure
from ellipgrasp.methods.resistance import resistance
from ellipgrasp.testing import random_grasps

#: Batches from this size run on every core (a separate kernel from the one-grasp path).
BATCH = 2_000


def warmup_paths() -> list[tuple[str, Callable[[], object]]]:
    """(name, call) for every compiled path: every value, verdict + d_min, verdict only, and the
    per-contact-term path of other cone models and wrench spaces; one grasp and a batch each; and
    the exact and sound methods' compiled searches and the options beyond the paper (a few grasps:
    their kernels do not depend on the batch size)."""
    one, many = random_grasps(1, 4, seed=0), random_grasps(BATCH, 4, seed=1)
    paths: list[tuple[str, Callable[[], object]]] = []
    for size, grasps in (("one grasp", one), (f"{BATCH:,} grasps", many)):
        paths += [(f"every value, {size}", partial(evaluate, grasps)),
                  (f"verdict + d_min, {size}", partial(evaluate, grasps, early_rejection=True)),
                  (f"verdict only, {size}", partial(ellipsoid_force_closure, grasps)),
                  (f"force space, every value, {size}", partial(evaluate, grasps, space="force")),
                  (f"force space, verdict + d_min, {size}", partial(evaluate, grasps, space="force",
                                                                     early_rejection=True))]
    few = many[:2]
    paths += [("exact method's direction search", partial(evaluate, few, "exact", samples=100, rounds=2)),
              ("sound method's scaling searches", partial(evaluate, few, "sound")),
              ("optimal weights, scalings and refinement (preset 'accurate')",
               partial(evaluate, few, preset="accurate")),
              ("optimal weights, verdict + d_min", partial(evaluate, few, weights="optimal", early_rejection=True)),
              ("refined quality", partial(evaluate, few, refine=True)),
              ("directional resistance, ellipsoid", partial(resistance, few, np.eye(6), "ellipsoid"))]
    return paths


def warm_up(show: bool = True) -> dict[str, float]:
    """Run every path once; returns the seconds each took (compilation or a cache load)."""
    seconds = {}
    for name, call in warmup_paths():
        start = time.perf_counter()
        call()
        seconds[name] = time.perf_counter() - start
        if show:
            print(f"{name}: {seconds[name]:.1f} s", file=sys.stderr, flush=True)
    return seconds


__all__ = ["warm_up", "warmup_paths"]
