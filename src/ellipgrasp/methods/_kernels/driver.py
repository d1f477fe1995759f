"""The kernels' entry point: :func:`run` takes a flat batch, splits it over threads and returns the
rows of results; the per-thread work arrays travel as one :class:`Scratch`, the inputs as
one :class:`Inputs`."""

from __future__ import annotations

import os
from collections import namedtuple
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.combination import grasp_full, grasp_summary
from ellipgrasp.methods._kernels.lane_passes import first_pass, new_lanes, survivor_pass
from ellipgrasp.methods._kernels.terms import spatial_terms

#: Kernel modes: every value of every combination; verdict and d_min; verdict only.
FULL, SUMMARY, VERDICT = 0, 1, 2


#: The kernels' inputs: raw spatial contacts (spatial True: points, normals (B, m, 3), center (B, 3),
#: gamma (B,), cone model code and custom triples, mu, fmax, fmin, torsion (B, m; torsion 0 for a hard
#: contact), k ellipsoids per contact) or
#: given per-contact terms (spatial False: centers (B, m, k, D), shapes (B, m, k, D, D)); the unused
#: ones are small read-only placeholders.
Inputs = namedtuple("Inputs", ["spatial", "points", "normals", "center", "gamma", "model", "triples", "mu", "fmax",
                               "fmin", "torsion", "k", "centers", "shapes"])
#: One thread's work arrays: the per-contact terms being built, a combination's matrix, its factors and
#: vectors, and per combination (J) the summary mode's kept factors and bounds.
Scratch = namedtuple("Scratch", ["centers", "shapes", "GG", "gn", "pv", "S", "L", "W", "ta", "tb", "ct", "ip", "lr",
                                 "c", "y", "h", "z", "q", "u", "out", "Sj", "Lj", "cj", "hj", "zj", "ej", "hnj", "lbj",
                                 "Linv"])


@njit(cache=True, inline="always", error_model="numpy")
def new_scratch(J, m, k, D):
    """Work arrays for grasps with m contacts, k ellipsoids each, J combinations, wrench dimension D."""
    # ip, lr: two factorisations' scratch (the unshifted one, then the shifted ones of the roots)
    return Scratch(np.empty((m, k, D)), np.empty((m, k, D, D)), np.empty((6, 6)), np.empty(6), np.empty(3),
                   np.empty((D, D)), np.zeros((D, D)), np.empty((D, D)), np.empty(D), np.zeros(D), np.empty(D),
                   np.empty(2 * D), np.zeros(2 * D), np.empty(D), np.empty(D), np.empty(D), np.empty(D), np.empty(D),
                   np.empty(D), np.empty(5), np.empty((J, D, D)), np.zeros((J, D, D)), np.empty((J, D)),
                   np.empty((J, D)), np.empty((J, D)), np.empty(J), np.empty(J), np.empty(J), np.zeros((D, D)))


@njit(cache=True, nogil=True, error_model="numpy")
def _full_spatial_range(start, stop, x, combos, level, floor, mode, res, per):
    """FULL mode for spatial grasps start..stop-1 (terms built here, the 6x6 steps unrolled). Returns
    the number of grasps left to the reference (status 1)."""
    J, m = combos.shape
    w = new_scratch(J, m, x.k, 6)
    for b in range(start, stop):
        spatial_terms(x, b, w, 0, x.k)
        grasp_full(w.centers, w.shapes, combos, level, b, res, per, w, 6)
    return _flagged(res, start, stop)


@njit(cache=True, nogil=True, error_model="numpy")
def _summary_spatial_range(start, stop, x, combos, level, floor, mode, res, per):
    """SUMMARY or VERDICT mode for a few spatial grasps start..stop-1, one at a time (lanes would run
    mostly empty: their set-up costs more than a few grasps)."""
    J, m = combos.shape
    w = new_scratch(J, m, x.k, 6)
    for b in range(start, stop):
        spatial_terms(x, b, w, 0, x.k)
        grasp_summary(w.centers, w.shapes, combos, level, floor, b, res, mode == VERDICT, w, 6)
    return _flagged(res, start, stop)


@njit(cache=True, nogil=True, error_model="numpy")
def _terms_range(start, stop, x, combos, level, floor, mode, res, per):
    """Any mode for grasps start..stop-1 with given per-contact terms (other cone models and wrench
    spaces, D = 3 or 6)."""
    J, m = combos.shape
    D = x.centers.shape[3]
    w = new_scratch(J, m, x.k, D)
    for b in range(start, stop):
        if mode == FULL:
            grasp_full(x.centers[b], x.shapes[b], combos, level, b, res, per, w, D)
        else:
            grasp_summary(x.centers[b], x.shapes[b], combos, level, floor, b, res, mode == VERDICT, w, D)
    return _flagged(res, start, stop)


@njit(cache=True, nogil=True, error_model="numpy")
def _lane_range(start, stop, x, combos, level, floor, mode, res, per):
    """SUMMARY or VERDICT mode for spatial grasps start..stop-1, over lanes (lane_passes)."""
    J, m = combos.shape
    w = new_lanes(J, m, x.k)
    survivors = np.empty(stop - start, np.int64)
    count = first_pass(start, stop, x, combos, level, mode, res, w, survivors)
    survivor_pass(survivors, count, x, combos, level, floor, mode, res, w)
    return _flagged(res, start, stop)


@njit(cache=True, error_model="numpy")
def _flagged(res, start, stop):
    """How many of grasps start..stop-1 have status 1 (the last row of res)."""
    flagged = 0
    for b in range(start, stop):
        if res[res.shape[0] - 1, b] == 1.0:
            flagged += 1
    return flagged


#: The kernel of each path: spatial FULL, given terms, spatial SUMMARY / VERDICT over lanes (or one
#: grasp at a time for fewer than LANES_FROM grasps). Each
#: releases the GIL, so that threads run them on parts of a batch side by side (see :func:`run`).
PATHS = {"full_spatial": _full_spatial_range, "terms": _terms_range, "lanes": _lane_range,
         "summary_spatial": _summary_spatial_range}

#: Spatial verdict and verdict + d_min batches below this size run one grasp at a time (a lane group's
#: set-up costs about as much as 30 to 100 grasps one at a time, fewer for force-closure-heavy batches).
LANES_FROM = 48

#: Threads for batches (numba's thread count: the cores, or NUMBA_NUM_THREADS).
THREADS = max(1, int(getattr(numba.config, "NUMBA_NUM_THREADS", 1)))
_POOL: list[ThreadPoolExecutor] = []
# A forked child has none of the parent's threads: it starts a pool of its own (else its batches
# would wait forever on the parent's queue).
os.register_at_fork(after_in_child=_POOL.clear)


def _threaded(kernel, B: int, args: tuple, grain: int = 256) -> int:
    """kernel(start, stop, *args) over parts of 0..B-1 on :data:`THREADS` threads (four parts per
    thread, so that uneven parts even out, each of at least ``grain`` items); returns the summed
    flagged counts. Threads instead of a numba prange: a parallel function re-optimises every kernel
    it calls when it is compiled, which cost up to half a minute more on a machine's first batch."""
    if not _POOL:
        _POOL.append(ThreadPoolExecutor(THREADS, thread_name_prefix="ellipgrasp"))
    parts = min(4 * THREADS, max(1, B // grain))
    bounds = [B * i // parts for i in range(parts + 1)]
    futures = [_POOL[0].submit(kernel, bounds[i], bounds[i + 1], *args) for i in range(parts)]
    return sum(int(f.result()) for f in futures)


def over_grasps(kernel, B: int, args: tuple, grain: int = 1) -> int:
    """kernel(0, B, *args), its items over the threads (parts of at least ``grain``) when there are
    several and several threads: for kernels whose items each take microseconds or more."""
    if B > 1 and THREADS > 1:
        return _threaded(kernel, B, args, grain=grain)
    return int(kernel(0, B, *args))


#: Below this many grasps the serial kernel runs (no thread start-up).
PARALLEL_FROM = 512


MODELS = {"paper": 0, "single": 1, "custom": 2}


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


#: Unused arguments (the kernels never write them). Every read-only input is passed read-only (the
#: grasp's arrays are), so that numba compiles one signature for every path instead of one per mix.
_PLACEHOLDERS = tuple(_readonly(np.zeros((1,) * n)) for n in (2, 3, 4, 5))


_NO_PER = np.zeros((4, 1, 1))


_NO_TRIPLES = _readonly(np.zeros((1, 3)))


def run(combos, mode, arrays=None, cone=None, centers=None, shapes=None, floor=-np.inf):
    """Run a kernel on a flat batch.

    Spatial wrench space: ``arrays`` (points (B, m, 3), normals (B, m, 3), center (B, 3),
    torque_scale (B,), friction, max_force, min_force, torsion (B, m)) and the EllipsoidCone ``cone`` (terms
    built in the kernel). Otherwise the per-contact terms centers (B, m, k, D) and shapes
    (B, m, k, D, D). ``floor`` (SUMMARY only): force-closure grasps whose d_min is certainly below
    it get an upper bound of d_min below it (the smallest d1) instead of d_min (see grasp_summary).

    Returns
    -------
    res : (6, B) for FULL (rows fc, d_min, d1, d2, distance, status), (3, B) otherwise (rows fc,
        quality, status); per : (4, B, J) for FULL (rows e, d1, d2, distance); flagged : int, the
        number of grasps with status 1 (to be recomputed by the reference).
    """
    spatial = arrays is not None
    B, m = (arrays[0].shape[:2] if spatial else centers.shape[:2])
    J = len(combos)
    res = np.empty((6 if mode == FULL else 3, B))
    per = np.empty((4, B, J)) if mode == FULL else _NO_PER
    d2, d3, d4, d5 = _PLACEHOLDERS
    if spatial:
        triples = (_readonly(np.array(cone.ellipsoids, dtype=np.float64).reshape(-1, 3)) if cone.name == "custom"
                   else _NO_TRIPLES)
        points, normals, center, torque_scale, friction, max_force, min_force, torsion = arrays
        inputs = Inputs(True, points, normals, center, torque_scale, MODELS[cone.name], triples, friction, max_force,
                        min_force, torsion, cone.count, d4, d5)
    else:
        inputs = Inputs(False, d3, d3, d2, _NO_TRIPLES[0], 0, _NO_TRIPLES, d2, d2, d2, d2, centers.shape[2],
                        _readonly(np.ascontiguousarray(centers)), _readonly(np.ascontiguousarray(shapes)))
    args = (inputs, combos, float(m), float(floor), mode, res, per)
    kernel = PATHS["terms" if not spatial else "full_spatial" if mode == FULL else
                   "lanes" if B >= LANES_FROM else "summary_spatial"]
    flagged = _threaded(kernel, B, args) if B >= PARALLEL_FROM and THREADS > 1 else kernel(0, B, *args)
    return res, per, flagged
