"""The two passes of a chunk of spatial grasps over lanes (numba): the first combination (every contact's
first ellipsoid) of every grasp in contiguous lanes, which rejects most grasps of a random workload; then
the survivors, gathered into full lanes, through every combination, a lane group leaving at the first
combination where none of its grasps is undecided. Same results as combination.grasp_summary, grasp by
grasp: res[:, b] = [fc, quality, status]; d2 (pruned) runs lane by lane on the scalar roots."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels import lane_roots
from ellipgrasp.methods._kernels.lanes import (
    ALIVE,
    BEST,
    C_,
    COLS,
    D1,
    HH,
    LB,
    OK,
    PACKED,
    ROWS,
    S_,
    SLOTS,
    E,
    V,
    factor_combination,
    lane_terms,
    summary_terms,
)
from ellipgrasp.methods._kernels.pole import centre_distance

#: Kernel modes (driver.SUMMARY, driver.VERDICT).
SUMMARY, VERDICT = 1, 2

#: A thread's lane work arrays (V = lanes.V grasps side by side): the lanes' grasp indices (V,), the
#: work array W (SLOTS, V), the terms C (m, k, 6, V) and M (m, k, 21, V), per combination the matrices
#: Sj (J, 21, V), centres cj (J, 6, V) and distance bounds lbj (J, V) kept for d2, d2's work array
#: R (lane_roots.SLOTS, V), and the queue of (lane, combination) pairs whose d2 is needed: pv, pj (V J,),
#: their prepared state Q (lane_roots.QSLOTS, V J) and their d2 (V J,).
#: S6 (6, 6): one lane's matrix unpacked.
Lanes = namedtuple("Lanes", ["idx", "W", "C", "M", "Sj", "cj", "lbj", "R", "pv", "pj", "Q", "d2", "S6"])


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def new_lanes(J, m, k):
    """Lane work arrays for m contacts, k ellipsoids each, J combinations."""
    return Lanes(np.zeros(V, np.int64), np.zeros((SLOTS, V)), np.zeros((m, k, 6, V)), np.zeros((m, k, PACKED, V)),
                 np.empty((J, PACKED, V)), np.empty((J, 6, V)), np.empty((J, V)), np.zeros((lane_roots.SLOTS, V)),
                 np.zeros(V * J, np.int64), np.zeros(V * J, np.int64), np.zeros((lane_roots.QSLOTS, V * J)),
                 np.empty(V * J), np.zeros((6, 6)))


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def first_pass(start, stop, x, combos, level, mode, res, w, survivors):
    """The first combination of grasps start..stop-1 in contiguous lanes; rejected grasps are done
    (with the rejection margin in SUMMARY mode), the others' indices go to ``survivors``. Returns
    how many survived."""
    kept = 0
    W, idx = w.W, w.idx
    for first in range(start, stop, V):
        n = min(V, stop - first)
        for v in range(V):
            idx[v] = first + v if v < n else first
            W[OK, v] = 1.0
        lane_terms(x, idx, W, w.C, w.M, 0, 1)
        factor_combination(W, w.C, w.M, combos, 0)
        if mode == SUMMARY:
            summary_terms(W, level)
        for v in range(n):
            b = first + v
            if W[OK, v] == 0.0:
                res[2, b] = 1.0
            elif W[E, v] >= level:
                res[0, b] = 0.0
                res[2, b] = 0.0
                if mode == SUMMARY:
                    norm = np.sqrt(W[HH, v])
                    res[1, b] = -(W[E, v] - level) / (2.0 * norm) if norm > 0.0 else 0.0
                    if norm == 0.0:
                        res[2, b] = 1.0
            else:
                survivors[kept] = b
                kept += 1
    return kept


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def survivor_pass(survivors, count, x, combos, level, floor, mode, res, w):
    """Every combination of the grasps survivors[:count], V at a time."""
    J = combos.shape[0]
    W, idx = w.W, w.idx
    for first in range(0, count, V):
        n = min(V, count - first)
        for v in range(V):
            idx[v] = survivors[first + v] if v < n else survivors[first]
            W[OK, v] = 1.0
            W[ALIVE, v] = 1.0 if v < n else 0.0
            W[BEST, v] = np.inf
        lane_terms(x, idx, W, w.C, w.M, 0, x.k)
        for j in range(J):
            factor_combination(W, w.C, w.M, combos, j)
            if mode == VERDICT:
                left = _verdict_step(W, idx, n, level, res)
            else:
                summary_terms(W, level)
                _keep(W, w, j)
                left = _summary_step(W, w, j, n, level, res)
            if left == 0:
                break
        if mode == SUMMARY:
            _pruned_d2(w, n, J, level, floor)
        for v in range(n):
            if W[ALIVE, v] == 1.0:
                b = idx[v]
                res[0, b] = 1.0
                res[1, b] = W[BEST, v]
                res[2, b] = 0.0 if res[1, b] != -np.inf else 1.0


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _verdict_step(W, idx, n, level, res):
    """Decide the lanes that fail this combination (or its factorisation); returns how many are left."""
    left = 0
    for v in range(n):
        if W[ALIVE, v] == 0.0:
            continue
        b = idx[v]
        if W[OK, v] == 0.0:
            res[2, b] = 1.0
            W[ALIVE, v] = 0.0
        elif W[E, v] >= level:
            res[0, b] = 0.0
            res[2, b] = 0.0
            W[ALIVE, v] = 0.0
        else:
            left += 1
    return left


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _keep(W, w, j):
    """Keep combination j's matrix, centre and distance bound for d2."""
    nv = W.shape[1]
    for p in range(PACKED):
        for v in range(nv):
            w.Sj[j, p, v] = W[S_ + p, v]
    for r in range(6):
        for v in range(nv):
            w.cj[j, r, v] = W[C_ + r, v]
    for v in range(nv):
        w.lbj[j, v] = W[LB, v]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _summary_step(W, w, j, n, level, res):
    """:func:`_verdict_step` with the rejection margin and the smallest d1 so far in W[BEST]; a
    combination centred on the origin takes d1 = d2 along its shortest axis (pole.centre_distance),
    one centred next to it is left to the reference."""
    left = 0
    for v in range(n):
        if W[ALIVE, v] == 0.0:
            continue
        b = w.idx[v]
        e = W[E, v]
        norm = np.sqrt(W[HH, v])
        if W[OK, v] == 1.0 and norm == 0.0:
            for p in range(PACKED):
                w.S6[ROWS[p], COLS[p]] = W[S_ + p, v]
            W[BEST, v] = min(W[BEST, v], centre_distance(w.S6, level))
            w.lbj[j, v] = np.inf
            left += 1
        elif W[OK, v] == 0.0 or norm == 0.0 or e < 1e-8 * level:
            res[2, b] = 1.0
            W[ALIVE, v] = 0.0
        elif e >= level:
            res[0, b] = 0.0
            res[1, b] = -(e - level) / (2.0 * norm)
            res[2, b] = 0.0
            W[ALIVE, v] = 0.0
        else:
            W[BEST, v] = min(W[BEST, v], W[D1, v])
            left += 1
    return left


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _pruned_d2(w, n, J, level, floor):
    """W[BEST] of every force-closure lane becomes its d_min: the smallest of its d1 and of the d2 of
    every combination whose distance bound is below its smallest d1 (d2 >= distance >= bound, so the
    others cannot be smaller); -inf where a d2 must go to the reference; lanes whose d1 is below
    ``floor`` keep it."""
    W, pv, pj, R = w.W, w.pv, w.pj, w.R
    count = 0
    for v in range(n):
        if W[ALIVE, v] == 0.0 or not W[BEST, v] >= floor:
            continue
        for j in range(J):
            if w.lbj[j, v] < W[BEST, v]:
                pv[count], pj[count] = v, j
                count += 1
    if count == 0:
        return
    for first in range(0, count, V):
        for q in range(V):
            k = first + q if first + q < count else first
            v, j = pv[k], pj[k]
            for p in range(PACKED):
                r, col = ROWS[p], COLS[p]
                R[lane_roots.M_ + 6 * r + col, q] = w.Sj[j, p, v]
                R[lane_roots.M_ + 6 * col + r, q] = w.Sj[j, p, v]
            for r in range(6):
                R[lane_roots.CT + r, q] = w.cj[j, r, v]
        lane_roots.prepare_pairs(R, w.Q, first, min(V, count - first))
    lane_roots.iterate_pairs(R, w.Q, count, level, w.d2)
    for k in range(count):
        v = pv[k]
        W[BEST, v] = -np.inf if w.d2[k] == -np.inf else min(W[BEST, v], w.d2[k])
