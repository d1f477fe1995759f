"""Compiled search of the sound method's per-contact scalings t_i (the numpy reference:
``methods._scaling.search_scalings`` with the objectives of ``methods.sound``), one grasp at a time,
grasps over the threads. Objectives: the inner ellipsoids' values c(t)^T S(t)^-1 c(t) (threshold
``S = sum t_i^2 M_i``, square-root sum ``S = (sum t_i R_i)^2``) and the certificate's optimal-weight
phi of the scaled contacts (``methods._weights.optimal_weights``, 30 iterations)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.driver import over_grasps
from ellipgrasp.methods._kernels.linalg import back, cholesky, dot, forward

#: Objective kinds.
THRESHOLD, SQRT, CERTIFICATE = 0, 1, 2
#: The certificate objective's weight iterations and tolerance (as the reference calls them).
WEIGHT_ITERATIONS = 30
WEIGHT_TOL = 1e-10


@njit(cache=True, nogil=True, error_model="numpy")
def _quad_inverse(S, c, D, L, y, x):
    """c^T S^-1 c (x = S^-1 c) by Cholesky; inf where S is not positive definite."""
    if not cholesky(S, L, D, 0.0, 0.0):
        return np.inf
    forward(L, c, y, D)
    back(L, y, x, D)
    return dot(c, x, D)


@njit(cache=True, nogil=True, error_model="numpy")
def _objective(kind, t, ci, Mi, Ri, c, S, R, L, y, x, beta, size, best_beta):
    """The objective of scalings t (m,) for one grasp: ci (m, D), Mi and Ri (m, D, D)."""
    m, D = ci.shape
    for a in range(D):
        c[a] = 0.0
        for i in range(m):
            c[a] += t[i] * ci[i, a]
    if kind == THRESHOLD:
        for a in range(D):
            for b in range(D):
                s = 0.0
                for i in range(m):
                    s += Mi[i, a, b] * (t[i] * t[i])
                S[a, b] = s
        value = _quad_inverse(S, c, D, L, y, x)
    elif kind == SQRT:
        for a in range(D):
            for b in range(D):
                s = 0.0
                for i in range(m):
                    s += t[i] * Ri[i, a, b]
                R[a, b] = s
        for a in range(D):
            for b in range(D):
                s = 0.0
                for k in range(D):
                    s += R[a, k] * R[k, b]
                S[a, b] = s
        value = _quad_inverse(S, c, D, L, y, x)
    else:
        value = _weights_phi(t, Mi, c, WEIGHT_ITERATIONS, S, L, y, x, beta, size, best_beta)
    return value if np.isfinite(value) else np.inf


@njit(cache=True, nogil=True, error_model="numpy")
def _weights_phi(t, Mi, c, iterations, S, L, y, x, beta, size, best_beta):
    """The optimal-weight iteration (``methods._weights.optimal_weights``) for the shapes t_i^2 M_i
    and centre c: returns the best phi, its weights in best_beta (m,)."""
    m, D = Mi.shape[0], Mi.shape[1]
    for i in range(m):
        beta[i] = 1.0 / m
        best_beta[i] = beta[i]
    best = -np.inf
    for _ in range(iterations):
        for a in range(D):
            for b in range(D):
                s = 0.0
                for i in range(m):
                    s += Mi[i, a, b] * (t[i] * t[i]) / beta[i]
                S[a, b] = s
        phi = _quad_inverse(S, c, D, L, y, x)
        gain = phi - best
        if gain > 0.0:
            best = phi
            best_beta[:] = beta
        if gain <= WEIGHT_TOL * abs(best) or not np.isfinite(phi):
            break
        total = 0.0
        for i in range(m):
            q = 0.0
            for a in range(D):
                r = 0.0
                for b in range(D):
                    r += Mi[i, a, b] * x[b]
                q += x[a] * r
            size[i] = np.sqrt(max(q * t[i] * t[i], 0.0))
            total += size[i]
        for i in range(m):
            target = max(size[i], 1e-6 * total) / total if total > 0.0 else beta[i]
            beta[i] = 0.5 * (beta[i] + target)
    return best


@njit(cache=True, nogil=True, error_model="numpy")
def _weights_range(b0, b1, shapes, c, iterations, beta_out, phi_out, S_out):
    """optimal_weights of grasps b0..b1-1: shapes (B, m, D, D), c (B, D) -> beta (B, m), phi (B,),
    S = sum_i shapes_i / beta_i (B, D, D)."""
    m, D = shapes.shape[1], shapes.shape[2]
    ones, y, x = np.ones(m), np.empty(D), np.empty(D)
    S, L = np.empty((D, D)), np.empty((D, D))
    beta, size = np.empty(m), np.empty(m)
    for g in range(b0, b1):
        phi_out[g] = _weights_phi(ones, shapes[g], c[g], iterations, S, L, y, x, beta, size, beta_out[g])
        for a in range(D):
            for b in range(D):
                s = 0.0
                for i in range(m):
                    s += shapes[g, i, a, b] / beta_out[g, i]
                S_out[g, a, b] = s
    return 0


def compiled_weights(shapes: np.ndarray, c: np.ndarray, iterations: int = 100):
    """``methods._weights.optimal_weights(shapes, c, iterations)`` compiled, for (B, m, D, D) shapes and
    (B, D) centres: (B, m) beta, (B,) phi, (B, D, D) inverse shape."""
    B, m, D = shapes.shape[:3]
    beta, phi, S = np.empty((B, m)), np.empty(B), np.empty((B, D, D))
    args = (np.ascontiguousarray(shapes, dtype=np.float64), np.ascontiguousarray(c, dtype=np.float64),
            int(iterations), beta, phi, S)
    over_grasps(_weights_range, B, args, grain=64)
    return beta, phi, S


@njit(cache=True, nogil=True, error_model="numpy")
def _normalise(t, lowest, m):
    top = t[0]
    for i in range(1, m):
        top = max(top, t[i])
    for i in range(m):
        t[i] = max(t[i] / top, lowest[i])


@njit(cache=True, nogil=True, error_model="numpy")
def _search_range(b0, b1, kind, ci, Mi, Ri, lowest, skip, rounds, out):
    """Scalings of grasps b0..b1-1 into out (B, m): the reference's rounds (every contact's t times
    f and over f from the same point, then every improving move at once; f -> sqrt(f) where nothing
    helped); t = 1 where ``skip`` (a flat GWS)."""
    B, m, D = ci.shape
    c, y, x = np.empty(D), np.empty(D), np.empty(D)
    S, R, L = np.empty((D, D)), np.empty((D, D)), np.empty((D, D))
    beta, size, best_beta = np.empty(m), np.empty(m), np.empty(m)
    t, trials, values = np.empty(m), np.empty((2 * m, m)), np.empty(2 * m)
    combined = np.empty(m)
    for g in range(b0, b1):
        for i in range(m):
            t[i] = max(1.0, lowest[g, i])
        if skip[g] or rounds == 0:
            out[g, :] = t
            if skip[g]:
                out[g, :] = 1.0
            continue
        args = (ci[g], Mi[g], Ri[g], c, S, R, L, y, x, beta, size, best_beta)
        value = _objective(kind, t, *args)
        factor = 2.0
        for _ in range(rounds):
            for i in range(m):
                for k in range(2):
                    trials[2 * i + k, :] = t
                    trials[2 * i + k, i] *= factor if k == 0 else 1.0 / factor
                    _normalise(trials[2 * i + k], lowest[g], m)
                    values[2 * i + k] = _objective(kind, trials[2 * i + k], *args)
            combined[:] = t
            for i in range(m):
                side = 0 if values[2 * i] <= values[2 * i + 1] else 1
                if values[2 * i + side] < value:
                    combined[i] *= factor if side == 0 else 1.0 / factor
            _normalise(combined, lowest[g], m)
            best = 0
            for j in range(1, 2 * m):
                if values[j] < values[best]:
                    best = j
            combined_value = _objective(kind, combined, *args)
            if combined_value < values[best]:
                if combined_value < value:
                    t[:] = combined
                    value = combined_value
                    continue
            elif values[best] < value:
                t[:] = trials[best]
                value = values[best]
                continue
            factor = np.sqrt(factor)
        out[g, :] = t
    return 0


def compiled_scalings(kind: int, ci, Mi, Ri, lowest, skip, rounds: int) -> np.ndarray:
    """(B, m) scalings for ci (B, m, D), Mi, Ri (B, m, D, D), lowest (B, m), skip (B,) bool."""
    B, m = ci.shape[:2]
    out = np.empty((B, m))
    args = (kind, *(np.ascontiguousarray(a, dtype=np.float64) for a in (ci, Mi, Ri, lowest)),
            np.ascontiguousarray(skip, dtype=np.bool_), int(rounds), out)
    over_grasps(_search_range, B, args, grain=8)
    return out
