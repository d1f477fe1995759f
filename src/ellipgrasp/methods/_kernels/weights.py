"""Compiled optimal weights of a Minkowski sum's outer ellipsoid (the numpy reference:
``methods._weights.optimal_weights``, the same Newton iteration on the simplex step for step), one
sum at a time, for contact shapes scaled by t_i^2 (the scaling searches call it with their trial t)."""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ellipgrasp.methods._kernels.linalg import back, cholesky, dot, forward
from ellipgrasp.methods._weights import CONVERGED_GAIN, FLOOR, FULL_STEP_GAIN, MAX_STEP

#: One sum's work arrays: S, its factor L, v and x (D); the trial weights, the direction, a face's
#: solution, the held and floored weights, g and q (m); y_i = M_i x and z_i = S^-1 y_i (m, D); the
#: Hessian (m, m); the KKT system (m + 1, m + 2), its right side last; the trial's x and S.
WeightScratch = namedtuple("WeightScratch", ["S", "L", "v", "x", "trial", "d", "new", "held", "at", "g", "q", "Y",
                                             "Z", "H", "K", "tx", "tS"])


@njit(cache=True, error_model="numpy")
def weight_scratch(m, D):
    """Work arrays for a sum of m contact ellipsoids in dimension D."""
    return WeightScratch(np.zeros((D, D)), np.zeros((D, D)), np.zeros(D), np.zeros(D), np.zeros(m), np.zeros(m),
                         np.zeros(m), np.zeros(m, np.bool_), np.zeros(m, np.bool_), np.zeros(m), np.zeros(m),
                         np.zeros((m, D)), np.zeros((m, D)), np.zeros((m, m)), np.zeros((m + 1, m + 2)), np.zeros(D),
                         np.zeros((D, D)))


@njit(cache=True, error_model="numpy")
def phi_of(Mi, t, beta, c, S, L, v, x):
    """phi = c^T S^-1 c with S = sum_i t_i^2 M_i / beta_i (into S, x = S^-1 c); NaN where S is not
    positive definite (a flat sum: the reference's pseudo-inverse, a case the callers leave alone)."""
    m, D = Mi.shape[0], Mi.shape[1]
    for a in range(D):
        for b in range(a + 1):
            s = 0.0
            for i in range(m):
                s += Mi[i, a, b] * (t[i] * t[i] / beta[i])
            S[a, b] = s
            S[b, a] = s
    if not cholesky(S, L, D, 0.0, 0.0):
        return np.nan
    forward(L, c, v, D)
    back(L, v, x, D)
    return dot(c, x, D)


@njit(cache=True, error_model="numpy")
def _solve_kkt(K, n):
    """Gaussian elimination with partial pivoting of the n x n system K[:, :n] u = K[:, n], in place
    (u into K[:, n]); False where a pivot is exactly zero (singular)."""
    for col in range(n):
        p = col
        for r in range(col + 1, n):
            if abs(K[r, col]) > abs(K[p, col]):
                p = r
        if K[p, col] == 0.0:
            return False
        if p != col:
            for k in range(n + 1):
                K[p, k], K[col, k] = K[col, k], K[p, k]
        for r in range(col + 1, n):
            f = K[r, col] / K[col, col]
            for k in range(col, n + 1):
                K[r, k] -= f * K[col, k]
    for r in range(n - 1, -1, -1):
        s = K[r, n]
        for k in range(r + 1, n):
            s -= K[r, k] * K[k, n]
        K[r, n] = s / K[r, r]
    return True


@njit(cache=True, error_model="numpy")
def derivatives(Mi, t, beta, w):
    """The reference's ``derivatives`` for one sum (x and L current in w): g, q (m,) and H (m, m)."""
    m, D = Mi.shape[0], Mi.shape[1]
    for i in range(m):
        scale = t[i] * t[i]
        for a in range(D):
            s = 0.0
            for b in range(D):
                s += Mi[i, a, b] * w.x[b]
            w.Y[i, a] = s * scale
        w.q[i] = max(dot(w.Y[i], w.x, D), 0.0)
        w.g[i] = w.q[i] / (beta[i] * beta[i])
        forward(w.L, w.Y[i], w.v, D)
        back(w.L, w.v, w.Z[i], D)
    for i in range(m):
        diagonal = 0.0
        for j in range(m):
            if j != i:
                h = 2.0 * dot(w.Y[i], w.Z[j], D) / (beta[i] * beta[i] * beta[j] * beta[j])
                w.H[i, j] = h
                diagonal -= h * beta[j]
        w.H[i, i] = diagonal / beta[i]


@njit(cache=True, error_model="numpy")
def face_solution(w, m):
    """The reference's ``face_solution`` with the held weights w.held (the constraint's entries
    scaled by H's largest entry, as there): d into w.new; returns (lambda, ok)."""
    K = w.K
    scale = 0.0
    for i in range(m):
        for j in range(m):
            scale = max(scale, abs(w.H[i, j]))
    if not scale > 0.0:  # zero or NaN
        scale = 1.0
    for i in range(m + 1):
        for j in range(m + 2):
            K[i, j] = 0.0
    for i in range(m):
        if w.held[i]:
            K[i, i] = scale
            continue
        for j in range(m):
            if not w.held[j]:
                K[i, j] = w.H[i, j]
        K[i, m] = scale
        K[m, i] = scale
        K[i, m + 1] = -w.g[i]
    if not _solve_kkt(K, m + 1):
        return 0.0, False
    for i in range(m):
        w.new[i] = K[i, m + 1]
        if not np.isfinite(w.new[i]):
            return 0.0, False
    return K[m, m + 1] * scale, True


@njit(cache=True, error_model="numpy")
def qp_direction(w, m):
    """The reference's ``qp_direction`` (w.at: the weights at the floor): d into w.d; False where a
    face's system is singular."""
    for i in range(m):
        w.d[i] = 0.0
        w.held[i] = w.at[i]
    for _ in range(2 * m + 1):
        lam, ok = face_solution(w, m)
        if not ok:
            return False
        first, ratio = -1, np.inf
        for i in range(m):
            if w.at[i] and not w.held[i] and w.new[i] < 0.0:
                r = w.d[i] / (w.d[i] - w.new[i])
                if r < ratio:
                    first, ratio = i, r
        if first >= 0:
            part = min(max(ratio, 0.0), 1.0)
            for i in range(m):
                w.d[i] += part * (w.new[i] - w.d[i])
            w.d[first] = 0.0
            w.held[first] = True
            continue
        worst, top = -1, -np.inf
        for i in range(m):
            w.d[i] = w.new[i]
            if w.held[i] and w.at[i]:
                r = w.g[i] + lam
                for j in range(m):
                    r += w.H[i, j] * w.new[j]
                if r > top:
                    worst, top = i, r
        if not top > 0.0:
            break
        w.held[worst] = False
    return True


@njit(cache=True, error_model="numpy")
def _active_direction(Mi, t, beta, w, floor):
    """The reference's ``_active_direction``: the direction into w.d; returns the gain."""
    m = beta.shape[0]
    derivatives(Mi, t, beta, w)
    for i in range(m):
        w.at[i] = beta[i] <= floor
    gain, top = 0.0, 0.0
    ok = qp_direction(w, m)
    for i in range(m):
        top = max(top, abs(w.d[i]))
    shrink = max(1.0, top / MAX_STEP)
    for i in range(m):
        w.d[i] /= shrink
        gain += w.g[i] * w.d[i]
    if ok and gain > 0.0:
        return gain
    total = 0.0  # the fixed-point step
    for i in range(m):
        total += np.sqrt(max(w.q[i], 0.0))
    floored = 0.0  # the targets' sum, to renormalise them: the step stays on the simplex
    for i in range(m):
        floored += max(np.sqrt(max(w.q[i], 0.0)), 1e-6 * total)
    gain = 0.0
    for i in range(m):
        size = np.sqrt(max(w.q[i], 0.0))
        target = max(size, 1e-6 * total) / floored if total > 0.0 else beta[i]
        w.d[i] = target - beta[i]
        gain += w.g[i] * w.d[i]
    return gain


@njit(cache=True, error_model="numpy")
def _step(beta, d, alpha, floor, out):
    """The reference's ``_stepped``: beta + alpha d, a weight whose limit the step reaches on the floor."""
    for i in range(beta.shape[0]):
        limit = (beta[i] - floor) / -d[i] if d[i] < 0.0 else np.inf
        out[i] = floor if limit <= alpha else max(beta[i] + alpha * d[i], floor)


@njit(cache=True, error_model="numpy")
def start_weights(Mi, t, beta):
    """The reference's ``start_weights`` for the shapes t_i^2 M_i, into beta (m,)."""
    m, D = Mi.shape[0], Mi.shape[1]
    total = 0.0
    for i in range(m):
        trace = 0.0
        for a in range(D):
            trace += Mi[i, a, a] * (t[i] * t[i])
        beta[i] = np.sqrt(max(trace, 0.0))
        total += beta[i]
    norm = 0.0
    for i in range(m):
        beta[i] = max(beta[i] / total if total > 0.0 else 1.0 / m, FLOOR / m)
        norm += beta[i]
    for i in range(m):
        beta[i] /= norm


@njit(cache=True, error_model="numpy")
def optimal_weights(Mi, t, c, iterations, beta, w):
    """The reference's ``optimal_weights`` for shapes t_i^2 M_i (Mi (m, D, D), t (m,)) and centre c
    (D,): the weights into beta (m,), S = sum_i t_i^2 M_i / beta_i into w.S; returns phi (NaN where
    the start weights already give a singular S)."""
    m, D = Mi.shape[0], Mi.shape[1]
    floor = FLOOR / m
    start_weights(Mi, t, beta)
    phi = phi_of(Mi, t, beta, c, w.S, w.L, w.v, w.x)
    if not np.isfinite(phi):
        return phi
    for _ in range(iterations):
        gain = _active_direction(Mi, t, beta, w, floor)
        alpha = 1.0
        for i in range(m):
            if w.d[i] < 0.0:
                alpha = min(alpha, (beta[i] - floor) / -w.d[i])
        full = gain <= FULL_STEP_GAIN * abs(phi) and alpha == 1.0
        accepted = False
        for _ in range(41):  # the first try, then up to 40 halvings
            _step(beta, w.d, alpha, floor, w.trial)
            p = phi_of(Mi, t, w.trial, c, w.tS, w.L, w.v, w.tx)
            if full or p > phi:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            break
        previous, phi = phi, p
        for i in range(m):
            beta[i] = w.trial[i]
        for a in range(D):
            w.x[a] = w.tx[a]
            for b in range(D):
                w.S[a, b] = w.tS[a, b]
        if gain <= CONVERGED_GAIN * abs(previous) or not np.isfinite(phi):
            break
    return phi
