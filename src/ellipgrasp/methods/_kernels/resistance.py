"""The ellipsoid model's directional resistance in compiled code: for each grasp, direction and
combination ellipsoid ``{(w - c)^T S^-1 (w - c) <= level}``, the exit of the ray ``w = t p`` in the
eigenbasis of S, the smallest over the combinations (the numpy reference is
``methods.resistance._ray_exits``; docs/method.md#directional-resistance)."""

from __future__ import annotations

import numba
import numpy as np

from ellipgrasp.methods._kernels.driver import over_grasps


@numba.njit(cache=True, nogil=True)
def _exit(lam, V, c, p, level, flat_tol, span_tol):
    """One combination's exit along p: 0 where the origin is not inside or p leaves a flat span."""
    D = lam.shape[0]
    top = max(lam[D - 1], 1e-300)
    scale = np.sqrt(np.sum(c * c)) + 1e-300
    a = 0.0
    b = 0.0
    e = 0.0
    for k in range(D):
        ck = 0.0
        pk = 0.0
        for r in range(D):
            ck += V[r, k] * c[r]
            pk += V[r, k] * p[r]
        if lam[k] <= flat_tol * top:
            if abs(ck) > span_tol * scale or abs(pk) > span_tol:
                return 0.0
            continue
        a += pk * pk / lam[k]
        b += pk * ck / lam[k]
        e += ck * ck / lam[k]
    if not e < level or not a > 0.0:
        return 0.0
    return (b + np.sqrt(max(b * b - a * (e - level), 0.0))) / a


@numba.njit(cache=True, nogil=True)
def _exits_range(start, stop, c, S, level, P, flat_tol, span_tol, out):
    """out[b, n] for b in start..stop-1: the smallest exit over the combinations (0 flagged)."""
    J = c.shape[1]
    N = P.shape[1]
    for b in range(start, stop):
        for n in range(N):
            out[b, n] = np.inf
        for j in range(J):
            lam, V = np.linalg.eigh(S[b, j])
            for n in range(N):
                out[b, n] = min(out[b, n], _exit(lam, V, c[b, j], P[b, n], level, flat_tol, span_tol))
    return 0


def ray_exits(c: np.ndarray, S: np.ndarray, level: float, P: np.ndarray, flat_tol: float, span_tol: float) -> np.ndarray:
    """c (B, J, D), S (B, J, D, D), P (B, N, D) -> (B, N): the largest t with t p in every
    combination ellipsoid (0 where the origin is outside one, or p leaves a flat one)."""
    B, N = P.shape[:2]
    out = np.empty((B, N))
    args = (np.ascontiguousarray(c), np.ascontiguousarray(S), float(level), np.ascontiguousarray(P), float(flat_tol),
            float(span_tol), out)
    over_grasps(_exits_range, B, args, grain=64)
    return out
