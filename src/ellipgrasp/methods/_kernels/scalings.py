"""Compiled searches of per-contact scalings t_i (the numpy reference: ``methods._scaling.search_scalings``
with the objectives of ``methods.sound`` and ``methods.ellipsoid.best_scalings``), one grasp at a time,
grasps over the threads. Objectives, each the worst over the combinations j of one ellipsoid per
contact (one for the sound method's inner ellipsoids): c(t)^T S(t)^-1 c(t) with ``S = sum t_i^2 M_i``
(the threshold inner ellipsoid; divided by m: the paper's uniform weights), ``S = (sum t_i R_i)^2``
(square-root sum), or the optimal-weight phi of the scaled contacts (``methods._weights``)."""

from __future__ import annotations

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.driver import over_grasps
from ellipgrasp.methods._kernels.linalg import back, cholesky, dot, forward
from ellipgrasp.methods._kernels.weights import optimal_weights, weight_scratch
from ellipgrasp.methods._scaling import IMPROVE
from ellipgrasp.methods._weights import CERTIFICATE_ITERATIONS, NEWTON_ITERATIONS, SEARCH_ITERATIONS

#: Objective kinds: the sound method's three, the ellipsoid method's uniform and optimal weights.
THRESHOLD, SQRT, CERTIFICATE, UNIFORM, OPTIMAL = 0, 1, 2, 3, 4
#: The weight iterations of the certificate and of the ellipsoid objective (the references').
WEIGHT_ITERATIONS = {CERTIFICATE: CERTIFICATE_ITERATIONS, OPTIMAL: SEARCH_ITERATIONS}


@njit(cache=True, nogil=True, error_model="numpy")
def _quad_inverse(S, c, D, L, y, x):
    """c^T S^-1 c (x = S^-1 c) by Cholesky; inf where S is not positive definite."""
    if not cholesky(S, L, D, 0.0, 0.0):
        return np.inf
    forward(L, c, y, D)
    back(L, y, x, D)
    return dot(c, x, D)


@njit(cache=True, nogil=True, error_model="numpy")
def _combination_value(kind, iterations, t, cj, Mj, Rj, c, S, R, L, y, x, beta, w):
    """The objective of one combination: cj (m, D), Mj and Rj (m, D, D) its contacts' terms."""
    m, D = cj.shape
    for a in range(D):
        c[a] = 0.0
        for i in range(m):
            c[a] += t[i] * cj[i, a]
    if kind == OPTIMAL or kind == CERTIFICATE:
        return optimal_weights(Mj, t, c, iterations, beta, w)
    if kind == SQRT:
        for a in range(D):
            for b in range(D):
                s = 0.0
                for i in range(m):
                    s += t[i] * Rj[i, a, b]
                R[a, b] = s
        for a in range(D):
            for b in range(D):
                s = 0.0
                for k in range(D):
                    s += R[a, k] * R[k, b]
                S[a, b] = s
        return _quad_inverse(S, c, D, L, y, x)
    for a in range(D):
        for b in range(D):
            s = 0.0
            for i in range(m):
                s += Mj[i, a, b] * (t[i] * t[i])
            S[a, b] = s
    value = _quad_inverse(S, c, D, L, y, x)
    return value / m if kind == UNIFORM else value


@njit(cache=True, nogil=True, error_model="numpy")
def _objective(kind, iterations, t, ci, Mi, Ri, combos, cj, Mj, Rj, c, S, R, L, y, x, beta, w):
    """The worst combination's value for scalings t (m,) of one grasp: ci (m, k, D), Mi and Ri
    (m, k, D, D), combos (J, m); inf where some value is not finite."""
    J, m = combos.shape
    worst = -np.inf
    for j in range(J):
        for i in range(m):
            cj[i] = ci[i, combos[j, i]]
            Mj[i] = Mi[i, combos[j, i]]
            if kind == SQRT:
                Rj[i] = Ri[i, combos[j, i]]
        value = _combination_value(kind, iterations, t, cj, Mj, Rj, c, S, R, L, y, x, beta, w)
        if not np.isfinite(value):
            return np.inf
        worst = max(worst, value)
    return worst


@njit(cache=True, nogil=True, error_model="numpy")
def _weights_range(b0, b1, shapes, c, iterations, beta_out, phi_out, S_out):
    """optimal_weights of sums b0..b1-1: shapes (B, m, D, D), c (B, D) -> beta (B, m), phi (B,),
    S = sum_i shapes_i / beta_i (B, D, D)."""
    m, D = shapes.shape[1], shapes.shape[2]
    ones, w = np.ones(m), weight_scratch(m, D)
    for g in range(b0, b1):
        phi_out[g] = optimal_weights(shapes[g], ones, c[g], iterations, beta_out[g], w)
        S_out[g] = w.S
    return 0


def compiled_weights(shapes: np.ndarray, c: np.ndarray, iterations: int = NEWTON_ITERATIONS):
    """``methods._weights.optimal_weights(shapes, c, iterations)`` compiled, for (..., m, D, D) shapes
    and (..., D) centres: (..., m) beta, (...) phi, (..., D, D) inverse shape."""
    lead, (m, D) = shapes.shape[:-3], shapes.shape[-3:-1]
    B = int(np.prod(lead))
    beta, phi, S = np.empty((B, m)), np.empty(B), np.empty((B, D, D))
    args = (np.ascontiguousarray(shapes.reshape((B, m, D, D)), dtype=np.float64),
            np.ascontiguousarray(c.reshape((B, D)), dtype=np.float64), int(iterations), beta, phi, S)
    over_grasps(_weights_range, B, args, grain=64)
    return beta.reshape(lead + (m,)), phi.reshape(lead), S.reshape(lead + (D, D))


@njit(cache=True, nogil=True, error_model="numpy")
def _normalise(t, lowest, m):
    top = t[0]
    for i in range(1, m):
        top = max(top, t[i])
    for i in range(m):
        t[i] = max(t[i] / top, lowest[i])


@njit(cache=True, inline="always", error_model="numpy")
def _lower(a, b):
    """The reference's ``_scaling.lower`` for two floats."""
    return a < b - IMPROVE * abs(b) if np.isfinite(b) else a < b


@njit(cache=True, nogil=True, error_model="numpy")
def _search_range(b0, b1, kind, iterations, ci, Mi, Ri, combos, lowest, skip, rounds, out):
    """Scalings of grasps b0..b1-1 into out (B, m): the reference's rounds (every contact's t times
    f and over f from the same point, then every improving move at once; f -> sqrt(f) where nothing
    helped); t = 1 where ``skip`` (a flat GWS). ci (B, m, k, D), Mi and Ri (B, m, k, D, D)."""
    B, m, k, D = ci.shape
    c, y, x = np.empty(D), np.empty(D), np.empty(D)
    S, R, L = np.empty((D, D)), np.empty((D, D)), np.empty((D, D))
    cj, Mj, Rj = np.empty((m, D)), np.empty((m, D, D)), np.empty((m, D, D))
    beta, w = np.empty(m), weight_scratch(m, D)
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
        args = (ci[g], Mi[g], Ri[g], combos, cj, Mj, Rj, c, S, R, L, y, x, beta, w)
        value = _objective(kind, iterations, t, *args)
        factor = 2.0
        for _ in range(rounds):
            for i in range(m):
                for side in range(2):
                    trials[2 * i + side, :] = t
                    trials[2 * i + side, i] *= factor if side == 0 else 1.0 / factor
                    _normalise(trials[2 * i + side], lowest[g], m)
                    values[2 * i + side] = _objective(kind, iterations, trials[2 * i + side], *args)
            combined[:] = t
            for i in range(m):
                side = 1 if _lower(values[2 * i + 1], values[2 * i]) else 0
                if _lower(values[2 * i + side], value):
                    combined[i] *= factor if side == 0 else 1.0 / factor
            _normalise(combined, lowest[g], m)
            best = 0
            for j in range(1, 2 * m):
                if _lower(values[j], values[best]):
                    best = j
            combined_value = _objective(kind, iterations, combined, *args)
            if _lower(combined_value, values[best]):
                if _lower(combined_value, value):
                    t[:] = combined
                    value = combined_value
                    continue
            elif _lower(values[best], value):
                t[:] = trials[best]
                value = values[best]
                continue
            factor = np.sqrt(factor)
        out[g, :] = t
    return 0


def _single(m: int) -> np.ndarray:
    """The one-combination table (1, m) of the sound method's inner ellipsoids."""
    return np.zeros((1, m), dtype=np.intp)


def compiled_scalings(kind: int, ci, Mi, Ri, lowest, skip, rounds: int, combos=None) -> np.ndarray:
    """(B, m) scalings for ci (B, m, D) or (B, m, k, D), Mi, Ri (B, m, D, D) or (B, m, k, D, D),
    lowest (B, m), skip (B,) bool; ``combos`` (J, m) for k > 1 (the ellipsoid objectives); Ri is
    read by SQRT only (pass Mi otherwise)."""
    ci, Mi, Ri = (np.asarray(a, dtype=np.float64) for a in (ci, Mi, Ri))
    if ci.ndim == 3:
        ci, Mi, Ri = ci[:, :, None], Mi[:, :, None], Ri[:, :, None]
    B, m = ci.shape[:2]
    combos = _single(m) if combos is None else np.ascontiguousarray(combos, dtype=np.intp)
    out = np.empty((B, m))
    args = (kind, int(WEIGHT_ITERATIONS.get(kind, 0)), *(np.ascontiguousarray(a) for a in (ci, Mi, Ri)), combos,
            np.ascontiguousarray(lowest, dtype=np.float64), np.ascontiguousarray(skip, dtype=np.bool_), int(rounds),
            out)
    over_grasps(_search_range, B, args, grain=8)
    return out
